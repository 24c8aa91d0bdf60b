/* hil_fuzz_proxy.c - a proxy FMU (loaded with dlopen, FMI 2) stepping against a
 * real hil-target whose replies cross a wire that lies.
 *
 *   hil_fuzz_proxy --dir UNZIPPED --id ID --token T --vr-host N --vr-port N
 *                  --vr-deadline N --vr-corrupt N --vr-stale N --frames N [--burst B]
 *                  [--seed S] [--key-file F --vr-key-file N --vr-auth N]
 *
 * A relay thread owns the UDP address the proxy talks to. It hands each
 * request to the target's real frame handling (hil_target.c, included, on a
 * socket pair) and, before the target's reply, sends the proxy B frames made
 * from the replies: bit flips, truncations, extensions, wrong counts, magic,
 * version or type with a matching CRC, random bytes, and valid frames that
 * are not the awaited reply (other session, other sequence number, other
 * type, replays of older replies). wire_model.c (the protocol written again)
 * says which are corrupt and which stale; after every step the proxy's
 * corrupt_total and stale_total outputs must equal those counts, the step
 * must return OK, and it must not take longer than the proxy's deadline.
 * A request the proxy repeats (setup resends after 50 ms without a reply)
 * makes the target's cached reply arrive twice; such repeats are counted and
 * allowed for in stale_total, and reported. With --key-file the target, the
 * proxy and wire_model.c share the key; the relay then also sends the awaited
 * reply itself with other values, without a MAC or with another key's, and
 * corrupt_total + auth_failed_total must equal the bad frames sent.
 *
 * --v2, --v3 or --v4 [--vr-version N --vr-input N --vr-output N]: the target offers
 * up to that version (compact frames relative to bases, steps ahead; 3, 4: values
 * predicted from the bases' history; the handshake stays version 1). wire_model.c does not read version 2, so its replies are
 * lied about in ways whose class is known by construction: bit flips,
 * truncations, extensions and random bytes are bad frames whatever the
 * layout (the CRC-32 or the MAC catches them); older replies again and
 * replies with another sequence number, session or type (CRC made to match)
 * are stale or bad, as the proxy's decoder finds them relative to its bases
 * (keyed: bad, their MAC no longer matches). Every injected frame must be
 * counted once; the sure bad ones as bad. With --vr-input and --vr-output the
 * driver sets the input to a new value and reads the output before each step,
 * so that steps are made ahead and kept (an OUTPUTS exchange with AHEAD, then
 * doStep without one); --vr-version: the session must be of that version. */
#define main hil_target_main
static int fuzz_version = 1; /* without --v2 to --v4, wire_model.c's version: the proxy falls back to it */
#define HIL_TARGET_VERSION_MAX fuzz_version
#include "hil_target.c"
#undef main

#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdarg.h>

#include "fmi_api.h"
#include "wire_model.h"

#define KEEP 32

typedef struct {
    Server s;
    int udp, pair; /* the proxy's peer; the driver's end of the target's socket pair */
    struct sockaddr_storage proxy;
    socklen_t proxy_len;
    long burst;
    uint64_t rng;
    uint8_t old[KEEP][WM_MAX_FRAME];
    size_t old_n[KEEP];
    int n_old;
    long corrupt, stale, injected, repeats, requests;
    long unsure;                                /* version 2: stale or bad, as decoded */
    long ahead, kept; /* version 2 requests: OUTPUTS asking for a step ahead; with KEEP */
    long snap_corrupt, snap_stale, snap_unsure; /* as of the last reply sent */
    uint32_t last_seq;
    HilKey key;
    volatile int stop;
    char finding[512];
} Relay;

static uint64_t rnd(Relay *r) {
    r->rng ^= r->rng << 13;
    r->rng ^= r->rng >> 7;
    r->rng ^= r->rng << 17;
    return r->rng;
}
static size_t below(Relay *r, size_t n) { return n ? (size_t)(rnd(r) % n) : 0; }

static void to_proxy(Relay *r, const uint8_t *p, size_t n) {
    if (sendto(r->udp, p, n, 0, (struct sockaddr *)&r->proxy, r->proxy_len) != (ssize_t)n)
        snprintf(r->finding, sizeof r->finding, "sendto the proxy: %s", strerror(errno));
}

/* Bytes changed or lost on the way (kind 0: 1 to 8 bits flipped, 1: cut short,
 * 2: 1 to 16 random bytes added): the frame's new size. */
static size_t damage(Relay *r, uint8_t *out, size_t n, int kind) {
    if (kind == 0) {
        int k = 1 + (int)below(r, 8);
        for (int i = 0; i < k; i++) {
            size_t bit = below(r, n * 8);
            out[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        return n;
    }
    if (kind == 1) return below(r, n);
    size_t k = 1 + below(r, 16);
    for (size_t i = 0; i < k; i++) out[n + i] = (uint8_t)rnd(r);
    return n + k;
}

/* One frame made from the reply rep (n bytes), sent to the proxy and
 * classified: corrupt, or valid but not the reply to req. */
static void inject(Relay *r, const WmFrame *req, const uint8_t *rep, size_t n) {
    static uint8_t out[WM_MAX_FRAME + 128];
    WmFrame f;
    size_t m = n;
    memcpy(out, rep, n);
    int kind = (int)below(r, 10);
    switch (kind) {
    case 0:
    case 1:
    case 2: m = damage(r, out, n, kind); break;
    case 3: {
        size_t at = below(r, 2) ? 6 : WM_HEADER + 8u * (size_t)(out[6] | out[7] << 8);
        unsigned v = (unsigned)(out[at] | out[at + 1] << 8) + 1u + (unsigned)below(r, 600);
        out[at] = (uint8_t)v;
        out[at + 1] = (uint8_t)(v >> 8);
        wm_fix_crc(out, n);
        break;
    }
    case 4: {
        size_t at = below(r, 4);
        out[at] = at == 3 ? (uint8_t)(8 + below(r, 248)) : (uint8_t)(out[at] ^ (1 + below(r, 255)));
        wm_fix_crc(out, n);
        break;
    }
    case 5:
        m = below(r, 20) == 0 ? WM_MAX_FRAME + 1 + below(r, 64) : below(r, 200);
        for (size_t i = 0; i < m; i++) out[i] = (uint8_t)rnd(r);
        break;
    case 6: /* an older reply again */
        if (r->n_old) {
            size_t i = below(r, (size_t)r->n_old);
            memcpy(out, r->old[i], r->old_n[i]);
            m = r->old_n[i];
            break;
        }
        /* fall through */
    default: /* the reply with another session, sequence number or type, CRC matching */
        if (!wm_parse(rep, n, &f)) {
            snprintf(r->finding, sizeof r->finding, "the target sent an invalid reply");
            return;
        }
        if (r->key.n && below(r, 4) == 0) { /* keyed: the reply itself, forged */
            uint8_t other[32];
            for (unsigned i = 0; i < f.n_values; i++) f.values[i] += 1.0;
            for (size_t i = 0; i < sizeof other; i++) other[i] = (uint8_t)rnd(r);
            wm_set_key(other, below(r, 2) ? sizeof other : 0); /* another key, or none */
            m = wm_build(&f, out);
            wm_set_key(r->key.bytes, r->key.n);
            break;
        }
        switch (below(r, 3)) {
        case 0: f.session ^= 1u + (uint32_t)below(r, 0xfffffffe); break;
        case 1: f.seq += 1u + (uint32_t)below(r, 1000); break;
        default: f.type = 1u + (unsigned)below(r, 7); break;
        }
        m = wm_build(&f, out);
    }
    int valid = wm_parse(out, m, &f);
    unsigned want = req->type == HIL_HELLO ? HIL_WELCOME : HIL_REPLY;
    if (valid && f.type == want && f.seq == req->seq &&
        (req->type == HIL_HELLO || f.session == req->session))
        return; /* would be taken as the reply itself: not a lie a CRC can catch */
    to_proxy(r, out, m);
    r->injected++;
    if (valid) r->stale++;
    else r->corrupt++;
}

static void put_le32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

/* Version 4 frames with LAST on a base and no MAC carry the sequence number's low 8
 * bits only (PROTOCOL.md, "Version 4"). */
static int short_seq(const uint8_t *b) {
    return (b[0] & 0xF0u) == HIL_V4_TAG && (b[0] & 0x08u) && (b[2] & 0x40u) &&
           !(b[1] & HIL_FLAG_MAC);
}

/* The same for a version 2 reply: classes known by construction (the head of
 * this file). Its header: 0xC0 + type, flags, fields, sequence number (4; 1 when
 * short), the session's low 16 bits; the CRC-32 then the MAC (keyed) at its end. */
static void inject_v2(Relay *r, const uint8_t *rep, size_t n) {
    static uint8_t out[WM_MAX_FRAME + 128];
    size_t m = n, tail = 4 + (r->key.n ? HIL_MAC_SIZE : 0);
    int sure = 1;
    memcpy(out, rep, n);
    int kind = (int)below(r, 8);
    switch (kind) {
    case 0:
    case 1:
    case 2: m = damage(r, out, n, kind); break;
    case 3:
        m = below(r, 200);
        for (size_t i = 0; i < m; i++) out[i] = (uint8_t)rnd(r);
        break;
    case 4: /* an older reply again */
        if (r->n_old) {
            size_t i = below(r, (size_t)r->n_old);
            memcpy(out, r->old[i], r->old_n[i]);
            m = r->old_n[i];
            sure = 0;
            break;
        }
        /* fall through */
    default: { /* another sequence number, session or type; the CRC made to match */
        int brief = short_seq(out), at_session = brief ? 4 : 7;
        uint32_t seq = (uint32_t)out[3] | (uint32_t)out[4] << 8 | (uint32_t)out[5] << 16 |
                       (uint32_t)out[6] << 24;
        if (n < (brief ? 6u : 9u) + tail) {
            snprintf(r->finding, sizeof r->finding, "the target sent a %zu-byte reply", n);
            return;
        }
        switch (below(r, 3)) {
        case 0:
            if (brief) out[3] = (uint8_t)(out[3] + 1u + below(r, 255));
            else put_le32(out + 3, seq + 1u + (uint32_t)below(r, 1000));
            break;
        case 1: {
            uint16_t x = (uint16_t)(1u + below(r, 0xfffe));
            out[at_session] ^= (uint8_t)x;
            out[at_session + 1] ^= (uint8_t)(x >> 8);
            break;
        }
        default: /* not a REPLY (version 3: its bit LAST kept) */
            out[0] = (uint8_t)((rep[0] & 0xF0u) != HIL_V2_TAG ? (rep[0] & 0xF8u) | (1u + below(r, 6))
                                                              : HIL_V2_TAG + 1u + below(r, 6));
            break;
        }
        put_le32(out + n - tail, hil_crc32(out, n - tail));
        sure = r->key.n != 0; /* keyed: the MAC no longer matches */
    }
    }
    if (m == n && memcmp(out, rep, n) == 0) return; /* flips that undid each other */
    to_proxy(r, out, m);
    r->injected++;
    if (sure) r->corrupt++;
    else r->unsure++;
}

/* A request's sequence number: version 1 frames through wire_model.c, version
 * 2 from their header (the relay does not decode their values). */
static int request_seq(const uint8_t *b, size_t n, WmFrame *req) {
    uint8_t tag = b[0] & 0xF0u; /* 0xC0 + type, or 0xD0 / 0xE0 + LAST + type */
    if (n >= 9 && (tag == HIL_V2_TAG || tag == HIL_V3_TAG || tag == HIL_V4_TAG)) {
        memset(req, 0, sizeof *req);
        req->type = (unsigned)(b[0] & (tag == HIL_V2_TAG ? 0x0Fu : 0x07u));
        req->seq = short_seq(b) ? b[3] /* tells a repeat from the next request all the same */
                                : (uint32_t)b[3] | (uint32_t)b[4] << 8 | (uint32_t)b[5] << 16 |
                                      (uint32_t)b[6] << 24;
        return 1;
    }
    return wm_parse(b, n, req);
}

static void *relay_main(void *arg) {
    Relay *r = arg;
    static uint8_t buf[WM_MAX_FRAME + 1], rep[WM_MAX_FRAME];
    while (!r->stop && !r->finding[0]) {
        struct pollfd pf = {r->udp, POLLIN, 0};
        if (poll(&pf, 1, 50) <= 0) continue;
        r->proxy_len = sizeof r->proxy;
        ssize_t n =
            recvfrom(r->udp, buf, sizeof buf, 0, (struct sockaddr *)&r->proxy, &r->proxy_len);
        WmFrame req;
        if (n < 0 || !request_seq(buf, (size_t)n, &req)) {
            snprintf(r->finding, sizeof r->finding, "the proxy sent an invalid frame");
            break;
        }
        int repeat = r->requests > 0 && req.seq == r->last_seq;
        if (buf[0] > HIL_V2_TAG && !repeat) {
            r->ahead += req.type == HIL_OUTPUTS && (buf[1] & HIL_FLAG_AHEAD);
            r->kept += (buf[1] & HIL_FLAG_KEEP) != 0;
        }
        r->last_seq = req.seq;
        r->requests++;
        if (send(r->pair, buf, (size_t)n, 0) != n) break;
        if (serve_once(&r->s, 0.5) != 0) break;
        ssize_t k = recv(r->pair, rep, sizeof rep, MSG_DONTWAIT);
        if (k <= 0) continue; /* the target dropped it (an older request) */
        if (repeat) {
            r->repeats++;
            r->stale++; /* one of the two copies of this reply will be stale */
        } else {
            int v2 = rep[0] >= HIL_V2_TAG; /* a WELCOME is version 1 in either session */
            for (long i = 0; i < r->burst; i++) {
                if (v2) inject_v2(r, rep, (size_t)k);
                else inject(r, &req, rep, (size_t)k);
            }
        }
        int slot = r->n_old < KEEP ? r->n_old++ : (int)below(r, KEEP);
        memcpy(r->old[slot], rep, (size_t)k);
        r->old_n[slot] = (size_t)k;
        __atomic_store_n(&r->snap_corrupt, r->corrupt, __ATOMIC_SEQ_CST);
        __atomic_store_n(&r->snap_stale, r->stale, __ATOMIC_SEQ_CST);
        __atomic_store_n(&r->snap_unsure, r->unsure, __ATOMIC_SEQ_CST);
        to_proxy(r, rep, (size_t)k);
    }
    return NULL;
}

static long opt_long(int argc, char **argv, const char *name, long dflt) {
    for (int i = 1; i + 1 < argc; i++)
        if (!strcmp(argv[i], name)) return atol(argv[i + 1]);
    return dflt;
}
static const char *opt_str(int argc, char **argv, const char *name) {
    for (int i = 1; i + 1 < argc; i++)
        if (!strcmp(argv[i], name)) return argv[i + 1];
    return NULL;
}

int main(int argc, char **argv) {
    static Relay r;
    const char *dir = opt_str(argc, argv, "--dir"), *id = opt_str(argc, argv, "--id"),
               *token = opt_str(argc, argv, "--token"), *why;
    long frames = opt_long(argc, argv, "--frames", 100000);
    uint32_t vr_host = (uint32_t)opt_long(argc, argv, "--vr-host", -1),
             vr_port = (uint32_t)opt_long(argc, argv, "--vr-port", -1),
             vr_out[3] = {(uint32_t)opt_long(argc, argv, "--vr-corrupt", -1),
                          (uint32_t)opt_long(argc, argv, "--vr-stale", -1),
                          (uint32_t)opt_long(argc, argv, "--vr-auth", -1)};
    const char *key_file = opt_str(argc, argv, "--key-file");
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--v2") || !strcmp(argv[i], "--v3") || !strcmp(argv[i], "--v4"))
            fuzz_version = argv[i][3] - '0';
    long vr_version = opt_long(argc, argv, "--vr-version", -1),
         vr_in = opt_long(argc, argv, "--vr-input", -1), vr_y = opt_long(argc, argv, "--vr-output", -1);
    r.burst = opt_long(argc, argv, "--burst", 20);
    r.rng = (uint64_t)opt_long(argc, argv, "--seed", 1) * 0x2545F4914F6CDD1Dull + 7;
    if (!dir || !id || !token) {
        fprintf(stderr, "usage: see the head of hil_fuzz_proxy.c\n");
        return 2;
    }
    int sp[2];
    if (target_load(&r.s.target, HIL_DEFAULT_RESOURCES, 0, &why) != 0) {
        fprintf(stderr, "hil_fuzz_proxy: %s\n", why);
        return 2;
    }
    if (socketpair(AF_UNIX, SOCK_DGRAM, 0, sp) != 0) return 2;
    hil_link_init(&r.s.link);
    if (key_file) {
        char kerr[600];
        if (hil_key_file(&r.key, key_file, kerr, sizeof kerr) != 0) {
            fprintf(stderr, "hil_fuzz_proxy: %s\n", kerr);
            return 2;
        }
        r.s.link.key = r.key;
        wm_set_key(r.key.bytes, r.key.n);
    }
    r.s.link.fd = sp[0];
    fcntl(sp[0], F_SETFL, O_NONBLOCK);
    r.pair = sp[1];
    r.s.faults.until = 0x7fffffffL;
    r.s.faults.crash_after = -1;
    r.s.faults.rng = r.rng;
    struct sockaddr_in a = {0};
    socklen_t len = sizeof a;
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    r.udp = socket(AF_INET, SOCK_DGRAM, 0);
    int big = 1 << 22;
    setsockopt(r.udp, SOL_SOCKET, SO_SNDBUF, &big, sizeof big);
    if (r.udp < 0 || bind(r.udp, (struct sockaddr *)&a, sizeof a) != 0) return 2;
    getsockname(r.udp, (struct sockaddr *)&a, &len);
    pthread_t th;
    pthread_create(&th, NULL, relay_main, &r);

    char err[4600];
    FmiApi *f = fmi_open(dir, id, token, 2, err, sizeof err);
    if (!f) {
        fprintf(stderr, "hil_fuzz_proxy: %s\n", err);
        return 2;
    }
    /* A deadline of 1 s instead of the 5 ms default: the wire lies, the host is not real time. */
    uint32_t vr_deadline = (uint32_t)opt_long(argc, argv, "--vr-deadline", -1);
    int status = fmi_set_string(f, vr_host, "127.0.0.1");
    if (status == 0) status = fmi_set_real(f, vr_deadline, 1.0);
    if (status == 0) status = fmi_set_int(f, 'I', vr_port, ntohs(a.sin_port));
    if (status == 0 && key_file)
        status = fmi_set_string(f, (uint32_t)opt_long(argc, argv, "--vr-key-file", -1), key_file);
    if (status == 0) status = fmi_enter_init(f, 0.0);
    if (status == 0) status = fmi_exit_init(f);
    if (status != 0) {
        fprintf(stderr, "FINDING: the proxy did not initialize (%d): %s\n", status,
                fmi_last_log(f));
        return 1;
    }
    int32_t version = 0;
    if (vr_version >= 0 && (fmi_get_ints(f, (uint32_t[]){(uint32_t)vr_version}, 1, &version) != 0 ||
                            version != fuzz_version)) {
        fprintf(stderr, "FINDING: the session is version %d, not %d\n", version, fuzz_version);
        return 1;
    }
    double t = 0.0, t0 = hil_now(), worst = 0.0;
    long steps = 0;
    int32_t counts[3] = {0, 0, 0};
    const char *problem = NULL;
    while (!problem && __atomic_load_n(&r.injected, __ATOMIC_SEQ_CST) < frames) {
        double s0 = hil_now(), y;
        if (vr_in >= 0 && vr_y >= 0) { /* a new input, then the output: a step made ahead */
            status = fmi_set_real(f, (uint32_t)vr_in, (double)below(&r, 2001) / 1000.0 - 1.0);
            if (status == 0) status = fmi_get_reals(f, (uint32_t[]){(uint32_t)vr_y}, 1, &y);
            if (status != 0) {
                problem = "setting the input or reading the output did not return OK";
                break;
            }
        }
        status = fmi_do_step(f, t, 0.012);
        double took = hil_now() - s0;
        worst = fmax(worst, took);
        if (took > 2.0) problem = "a step took longer than its 1 s deadline plus a second";
        t += 0.012;
        steps++;
        if (status != 0 || problem) {
            if (!problem) problem = "a step did not return OK";
            break;
        }
        if (fmi_get_ints(f, vr_out, key_file ? 3 : 2, counts) != 0)
            problem = "reading the counters failed";
        counts[0] += counts[2]; /* bad frames: corrupt, or (keyed) without a valid MAC */
        long want_c = __atomic_load_n(&r.snap_corrupt, __ATOMIC_SEQ_CST);
        long want_s = __atomic_load_n(&r.snap_stale, __ATOMIC_SEQ_CST);
        long rep = __atomic_load_n(&r.repeats, __ATOMIC_SEQ_CST);
        long unsure = __atomic_load_n(&r.snap_unsure, __ATOMIC_SEQ_CST);
        /* each frame counted once: the bad ones as bad, the others (version 2: those
         * only the decoder can class) as stale or bad; a repeat's copy as stale or not */
        if (!problem && (counts[0] < want_c || counts[0] > want_c + unsure))
            problem = "corrupt_total + auth_failed_total differs from the frames sent";
        if (!problem && (counts[1] > want_s + unsure || counts[1] < want_s - rep))
            problem = "stale_total differs from the frames sent";
        if (!problem && (counts[0] + counts[1] > want_c + want_s + unsure ||
                         counts[0] + counts[1] < want_c + want_s + unsure - rep))
            problem = "corrupt_total + stale_total differs from the frames sent";
        if (problem)
            fprintf(stderr, "corrupt_total %d (sent %ld), stale_total %d (sent %ld, %ld repeats), "
                    "%ld either\n", counts[0], want_c, counts[1], want_s, rep, unsure);
        if (r.finding[0]) problem = r.finding;
    }
    r.stop = 1;
    pthread_join(th, NULL);
    if (problem) {
        fprintf(stderr, "FINDING proxy after %ld injected frames, step %ld: %s (status %d; %s)\n",
                r.injected, steps, problem, status, fmi_last_log(f));
        return 1;
    }
    fmi_terminate(f);
    fmi_close(f);
    printf("hil_fuzz_proxy datagram%s version %d: %ld frames injected (%ld corrupt, %ld stale, "
           "%ld either), counters exact, %ld steps all OK (slowest %.1f ms), %ld repeated "
           "requests, %ld steps asked ahead, %ld kept, 0 findings, %.2f s\n",
           key_file ? " keyed" : "", fuzz_version, r.injected, r.corrupt,
           r.stale - r.repeats, r.unsure, steps, worst * 1e3, r.repeats, r.ahead, r.kept,
           hil_now() - t0);
    return 0;
}
