/* hil_fuzz_target.c - the hil-target's frame handling fed mutated and random
 * frames, with the real decoder, link and request handling of hil_target.c
 * (included below, its main renamed) on one end of a socket pair.
 *
 *   hil_fuzz_target --frames N [--serial] [--seed S] [--burst B]
 *
 * The driver plays a proxy: it opens a session (HELLO, CONFIG, INIT), then
 * before every STEP sends B frames made from the frames it sent before:
 *   bit flips, truncations and extensions (CRC left wrong), wrong counts,
 *   magic, version or type (CRC made to match), random bytes, content with a
 *   matching CRC but another session, replays of this session's requests and
 *   of earlier sessions'; over --serial also COBS errors (overruns, missing
 *   and extra delimiters, overlong runs).
 * wire_model.c (PROTOCOL.md again, written apart from protocol.c) says which
 * of them are bad frames; after each one the target's bad-frame count must
 * have grown by exactly that, every reply it sends must be the one the
 * protocol asks for, each call must return within its wait plus a second,
 * and the STEP after the burst must be answered as if nothing had happened.
 * Every 250 steps the session is replaced by a new one, so that old
 * sessions' frames can be replayed. Exit 0 with a summary, 1 on a finding.
 *
 * --v2, --v3, --v4: the sessions speak protocol version 2, 3 or 4 (compact frames against the
 * last exchanges, steps ahead kept or undone, whole-value requests). Each
 * step is a STEP, or an OUTPUTS with a step ahead that the next request keeps
 * or not; the injected frames are version 2 ones damaged, naming a base the
 * target does not hold, of another session, replayed (the last one: the
 * cached reply; an older one: dropped), keyed with another key, and version 1
 * frames of other sessions. Besides the checks above, every reply to a proper
 * request must equal, bit for bit, what a second target that never saw an
 * injected frame answers to the same requests (its Target fed directly). */
#define main hil_target_main
#include "hil_target.c"
#undef main

#include <arpa/inet.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdarg.h>

#include "wire_model.h"

#define HISTORY      64
#define OLD_SESSIONS 8

typedef struct {
    Server *s;
    int fd; /* the driver's end */
    int serial;
    uint64_t rng;
    uint32_t seq, session;
    uint32_t old_sessions[OLD_SESSIONS];
    int n_old;
    uint8_t hist[HISTORY][WM_MAX_FRAME];
    size_t hist_n[HISTORY];
    int n_hist;
    uint8_t old_req[HISTORY][WM_MAX_FRAME]; /* requests of earlier sessions */
    size_t old_req_n[HISTORY];
    int n_old_req;
    uint8_t last_reply[WM_MAX_FRAME];
    size_t last_reply_n;
    uint8_t rxbuf[2 * WM_MAX_FRAME + 64];
    size_t rx_len;
    long injected, expected_bad, valid_injected, steps, sessions;
    double t;
    WmFrame inputs; /* the inputs frame template (start values) */
    HilKey key;     /* --key: the link's key, also wire_model's */
    long busy;      /* HELLOs refused while the session ran */
    double heard;   /* when the driver last made the target hear its session (target's clock) */
    long stalled;   /* HELLOs taken over because the host stalled us past the takeover time */
    /* --v2, --v3 */
    int version; /* of the compact sessions, 2 or 3; 1: version 1 sessions */
    Target ref; /* the same requests, no wire: what every reply must say */
    struct {
        int valid, older_valid;
        uint32_t seq, older_seq; /* the last exchange's request, and the one before */
        double in[HIL_IFACE_MAX], out[HIL_IFACE_MAX], time, h;
        int depth; /* version 3: the last exchange's history (PROTOCOL.md, "Version 3") */
        HilHistory hist_in, hist_out;
    } base;
    int ahead, keep;  /* a step ahead made by the last request; to be kept by the next */
    uint8_t last_req[WM_MAX_FRAME]; /* the last proper request */
    size_t last_req_n;
    uint32_t ahead_seq;
    long kept, undone, whole;
} Driver;

static void fail(Driver *d, const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "FINDING hil-target%s after %ld injected frames, step %ld: ",
            d->serial ? " (serial)" : " (datagram)", d->injected, d->steps);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    exit(1);
}

static uint64_t rnd(Driver *d) {
    d->rng ^= d->rng << 13;
    d->rng ^= d->rng >> 7;
    d->rng ^= d->rng << 17;
    return d->rng;
}
static size_t below(Driver *d, size_t n) { return n ? (size_t)(rnd(d) % n) : 0; }

/* ---- the wire, driver side ------------------------------------------------ */

static void write_raw(Driver *d, const uint8_t *p, size_t n) {
    while (n > 0 || !d->serial) { /* a datagram may be empty */
        ssize_t w = d->serial ? write(d->fd, p, n) : send(d->fd, p, n, 0);
        if (w < 0 && errno == EAGAIN) {
            serve_once(d->s, 0.001); /* let the target read */
            continue;
        }
        if (w < 0) fail(d, "write: %s", strerror(errno));
        if (!d->serial) return;
        p += w;
        n -= (size_t)w;
    }
}

/* A frame as its transport carries it: a datagram, or COBS and a 0x00. */
static void send_frame(Driver *d, const uint8_t *p, size_t n) {
    if (!d->serial) {
        write_raw(d, p, n);
        return;
    }
    static uint8_t buf[WM_MAX_FRAME * 2 + 16];
    size_t m = wm_cobs_encode(p, n, buf);
    buf[m++] = 0;
    write_raw(d, buf, m);
}

/* Let the target take everything there is to read, each call timed. */
static void pump(Driver *d) {
    for (;;) {
        struct pollfd pf = {d->s->link.fd, POLLIN, 0};
        int pending = d->s->link.serial && memchr(d->s->link.rx, 0, d->s->link.rx_len) != NULL;
        if (!pending && poll(&pf, 1, 0) <= 0) return;
        double t0 = hil_now();
        if (serve_once(d->s, 0.05) != 0) fail(d, "the target's link failed: %s", strerror(errno));
        if (hil_now() - t0 > 1.05) fail(d, "a call waiting 0.05 s took %.3f s", hil_now() - t0);
        if (d->serial && !pending && poll(&pf, 1, 0) <= 0 &&
            !memchr(d->s->link.rx, 0, d->s->link.rx_len))
            return;
    }
}

/* The next frame the target sent, or 0 when there is none. */
static int next_reply(Driver *d, uint8_t *out, size_t *n) {
    for (;;) {
        if (d->serial) {
            uint8_t *z = memchr(d->rxbuf, 0, d->rx_len);
            if (z) {
                size_t k = (size_t)(z - d->rxbuf);
                size_t m = wm_cobs_decode(d->rxbuf, k, out, WM_MAX_FRAME);
                memmove(d->rxbuf, z + 1, d->rx_len - k - 1);
                d->rx_len -= k + 1;
                if (m == (size_t)-1) fail(d, "the target sent bytes that are no COBS frame");
                *n = m;
                return 1;
            }
            ssize_t r = read(d->fd, d->rxbuf + d->rx_len, sizeof d->rxbuf - d->rx_len);
            if (r <= 0) return 0;
            d->rx_len += (size_t)r;
            continue;
        }
        ssize_t r = recv(d->fd, out, WM_MAX_FRAME, 0);
        if (r < 0) return 0;
        *n = (size_t)r;
        return 1;
    }
}

/* ---- proper requests ------------------------------------------------------- */

static void remember(Driver *d, const uint8_t *p, size_t n) {
    int i = d->n_hist < HISTORY ? d->n_hist++ : (int)below(d, HISTORY);
    memcpy(d->hist[i], p, n);
    d->hist_n[i] = n;
}

/* Send a request, let the target answer, and return its one reply. */
static void request(Driver *d, WmFrame *req, WmFrame *rep) {
    static uint8_t buf[WM_MAX_FRAME], in[WM_MAX_FRAME];
    req->seq = ++d->seq;
    req->session = req->type == HIL_HELLO ? 0 : d->session;
    size_t n = wm_build(req, buf);
    remember(d, buf, n);
    long bad = d->s->bad_frames;
    send_frame(d, buf, n);
    pump(d);
    if (d->s->bad_frames != bad) fail(d, "a valid request was counted as a bad frame");
    size_t m;
    if (!next_reply(d, in, &m)) fail(d, "no reply to request type %u seq %u", req->type, req->seq);
    if (!wm_parse(in, m, rep)) fail(d, "the reply to type %u is no valid frame", req->type);
    if (rep->seq != req->seq || (req->type != HIL_HELLO && rep->session != d->session))
        fail(d, "reply seq %u session %u to request seq %u session %u", rep->seq, rep->session,
             req->seq, d->session);
    if (rep->status > FMU_WARNING)
        fail(d, "request type %u refused with status %u: %.*s", req->type, rep->status,
             (int)rep->text_len, rep->text);
    memcpy(d->last_reply, in, m);
    d->last_reply_n = m;
    if (next_reply(d, in, &m)) fail(d, "two replies to one request of type %u", req->type);
}

/* Whether a HELLO sent as busy may rightly have taken the session over: the
 * session was last heard (d->heard) longer ago than the takeover time, on the
 * target's own clock. That happens when the host stalls this process between
 * the two (measured: a 150 ms SIGSTOP there does it), never by the target. */
static int stalled_past_takeover(const Driver *d, const WmFrame *welcome) {
    return welcome->type == HIL_WELCOME && !(welcome->flags & HIL_FLAG_BUSY) &&
           welcome->session != 0 && hil_now() - d->heard > takeover_after(d->s);
}

static void open_session(Driver *d);

/* The target gave the session to the other HELLO after a stall: ours is gone,
 * so open a new one as after any silence. */
static void reopen_after_stall(Driver *d) {
    d->stalled++;
    fprintf(stderr, "hil_fuzz_target: the host stalled this driver %.3f s (takeover after %.3f s): "
            "the other HELLO got the session, as it should; opening a new one\n",
            hil_now() - d->heard, takeover_after(d->s));
    open_session(d);
}

#include "hil_fuzz_target_v2.c" /* version 2 and 3 sessions (--v2, --v3) */

static void open_session(Driver *d) {
    Target *t = &d->s->target;
    WmFrame req, rep;
    for (int i = 0; i < d->n_hist && d->n_old_req < HISTORY; i++) { /* keep a few for replays */
        memcpy(d->old_req[d->n_old_req], d->hist[i], d->hist_n[i]);
        d->old_req_n[d->n_old_req++] = d->hist_n[i];
    }
    if (d->session && d->n_old < OLD_SESSIONS) d->old_sessions[d->n_old++] = d->session;
    /* A new session only after the old one fell silent past the takeover time:
     * the driver sets the clock of its last frame back instead of sleeping. */
    if (d->session) d->s->session_last = hil_now() - 2.0 * takeover_after(d->s);
    d->n_hist = 0;
    memset(&req, 0, sizeof req);
    req.type = HIL_HELLO;
    req.h_bits = t->iface.hash;
    if (d->version >= 2) { /* the version range 1 to 2 or 3 */
        req.flags = HIL_FLAG_V2;
        req.values[0] = 1.0, req.values[1] = (double)d->version;
        req.n_values = 2;
    }
    request(d, &req, &rep);
    if (rep.type != HIL_WELCOME || rep.session == 0) fail(d, "HELLO not welcomed");
    if (d->version >= 2 && !(rep.flags & HIL_FLAG_V2)) fail(d, "a version 2 HELLO got a version 1 session");
    if (d->version >= 2 &&
        (d->version >= 3) != (rep.n_values == 1 && rep.values[0] == (double)d->version))
        fail(d, "a HELLO for 1 to %d got a WELCOME of %u values", d->version, rep.n_values);
    d->session = rep.session;
    d->sessions++;
    memset(&req, 0, sizeof req); /* CONFIG: the start values, safe outputs 0 */
    req.type = HIL_CONFIG;
    for (size_t i = 0; i < t->iface.n_params; i++)
        req.values[i] = hil_get_number(&t->m.v, t->iface.params[i]);
    req.n_values = (unsigned)(t->iface.n_params + t->iface.n_outputs);
    for (size_t i = 0; i < t->iface.n_strings; i++) {
        const char *s = (const char *)&t->m.v + t->iface.strings[i]->offset;
        size_t k = strlen(s) + 1;
        memcpy(req.text + req.text_len, s, k);
        req.text_len += (unsigned)k;
    }
    if (d->version >= 2) { /* CONFIG and INIT in the session's version */
        v2_open(d, &req);
        return;
    }
    request(d, &req, &rep);
    memset(&d->inputs, 0, sizeof d->inputs);
    for (size_t i = 0; i < t->iface.n_inputs; i++)
        d->inputs.values[i] = hil_get_number(&t->m.v, t->iface.inputs[i]);
    d->inputs.n_values = (unsigned)t->iface.n_inputs;
    req = d->inputs;
    req.type = HIL_INIT;
    d->t = 0.0;
    request(d, &req, &rep);
    if (rep.n_values != t->iface.n_outputs) fail(d, "INIT reply has %u outputs", rep.n_values);
}

static void step(Driver *d) {
    WmFrame req = d->inputs, rep;
    double h = 0.012;
    req.type = HIL_STEP;
    memcpy(&req.time_bits, &d->t, 8);
    memcpy(&req.h_bits, &h, 8);
    request(d, &req, &rep);
    if (rep.n_values != d->s->target.iface.n_outputs || !(rep.flags & HIL_FLAG_HAS_OUTPUTS))
        fail(d, "STEP reply without the outputs");
    for (unsigned i = 0; i < rep.n_values; i++)
        if (!isfinite(rep.values[i])) fail(d, "STEP reply output %u is %g", i, rep.values[i]);
    d->t += h;
    d->steps++;
}

/* ---- mutations --------------------------------------------------------------- */

typedef enum { BAD, NO_SESSION, REPLAY, BUSY } Expect;

/* Build one injected frame in out (its bytes before transport framing).
 * Returns what the target must do with it. */
static Expect mutate(Driver *d, uint8_t *out, size_t *n, int *raw_stream) {
    size_t pick_i = below(d, (size_t)d->n_hist), sn = d->hist_n[pick_i];
    const uint8_t *src = d->hist[pick_i];
    memcpy(out, src, sn);
    *n = sn;
    *raw_stream = 0;
    WmFrame f;
    switch (below(d, d->serial ? 12 : 11)) {
    case 0: { /* 1..8 bit flips, CRC left as it was */
        int k = 1 + (int)below(d, 8);
        for (int i = 0; i < k; i++) {
            size_t bit = below(d, sn * 8);
            out[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        break;
    }
    case 1: /* truncated */ *n = below(d, sn); break;
    case 2: { /* extended with random bytes */
        size_t k = 1 + below(d, 16);
        for (size_t i = 0; i < k; i++) out[sn + i] = (uint8_t)rnd(d);
        *n = sn + k;
        break;
    }
    case 3: { /* a count that disagrees with the size, CRC made to match */
        size_t at = below(d, 2) ? 6 : WM_HEADER + 8u * (size_t)(out[6] | out[7] << 8);
        uint16_t wrong = (uint16_t)(out[at] | out[at + 1] << 8);
        wrong = (uint16_t)(wrong + 1 + below(d, 600));
        out[at] = (uint8_t)wrong;
        out[at + 1] = (uint8_t)(wrong >> 8);
        wm_fix_crc(out, sn);
        break;
    }
    case 4: { /* wrong magic, version or type, CRC made to match */
        size_t at = below(d, 4);
        out[at] = at == 3 ? (uint8_t)(below(d, 2) ? 0 : 8 + below(d, 248))
                          : (uint8_t)(out[at] ^ (1 + below(d, 255)));
        wm_fix_crc(out, sn);
        break;
    }
    case 5: { /* random bytes of a random size */
        size_t k = below(d, 20) == 0 ? WM_MAX_FRAME + 1 + below(d, 64) : below(d, 200);
        for (size_t i = 0; i < k; i++) out[i] = (uint8_t)rnd(d);
        *n = k;
        break;
    }
    case 6: { /* other content, matching CRC, but a session the target does not run */
        if (!wm_parse(src, sn, &f)) fail(d, "history holds a bad frame");
        f.type = HIL_CONFIG + (unsigned)below(d, 4); /* CONFIG, INIT, OUTPUTS, STEP */
        f.seq = (uint32_t)rnd(d);
        do f.session = (uint32_t)rnd(d);
        while (f.session == d->session);
        if (below(d, 4) == 0) f.session = 0;
        if (below(d, 2))
            for (unsigned i = 0; i < f.n_values; i++) f.values[i] = (double)(int64_t)rnd(d);
        *n = wm_build(&f, out);
        return NO_SESSION;
    }
    case 7: /* a request of this session again */ return REPLAY;
    case 8: { /* a request of an earlier session again */
        if (d->n_old_req == 0) return REPLAY;
        size_t i = below(d, (size_t)d->n_old_req);
        memcpy(out, d->old_req[i], d->old_req_n[i]);
        *n = d->old_req_n[i];
        if (wm_parse(out, *n, &f) && f.type != HIL_HELLO) return NO_SESSION;
        memcpy(out, src, sn); /* an old HELLO would open a session: replay this one's */
        *n = sn;
        return REPLAY;
    }
    case 9: { /* another proxy's HELLO while the session runs: refused as busy */
        memset(&f, 0, sizeof f);
        f.type = HIL_HELLO;
        f.seq = (uint32_t)rnd(d);
        f.h_bits = d->s->target.iface.hash;
        *n = wm_build(&f, out);
        d->s->session_last = d->heard = hil_now(); /* its proxy was heard just now */
        return BUSY;
    }
    case 10: { /* a frame as a sender without the key makes it */
        if (!wm_parse(src, sn, &f)) fail(d, "history holds a bad frame");
        if (d->key.n == 0) { /* unkeyed link: a frame that claims a MAC */
            out[5] |= WM_FLAG_MAC;
            wm_fix_crc(out, sn);
            for (size_t i = 0; i < WM_MAC; i++) out[sn + i] = (uint8_t)rnd(d);
            *n = sn + WM_MAC;
            return BAD;
        }
        uint8_t other[32];
        for (size_t i = 0; i < sizeof other; i++) other[i] = (uint8_t)rnd(d);
        wm_set_key(other, below(d, 2) ? sizeof other : 0); /* another key, or none */
        *n = wm_build(&f, out);
        wm_set_key(d->key.bytes, d->key.n);
        return BAD;
    }
    default: { /* serial: COBS-level damage, sent as raw stream bytes */
        static uint8_t enc[WM_MAX_FRAME * 2 + 16];
        size_t m = wm_cobs_encode(out, sn, enc);
        switch (below(d, 4)) {
        case 0: enc[below(d, m)] = (uint8_t)(m + 1 + below(d, 200)); break; /* code overruns */
        case 1: enc[1 + below(d, m - 1)] = 0; break;                        /* extra delimiter */
        case 2: m = 1 + below(d, m); break;                                 /* cut short */
        default:                                                            /* overlong run */
            m = sizeof d->s->link.rx + below(d, 300);
            for (size_t i = 0; i < m; i++) enc[i] = (uint8_t)(1 + below(d, 255));
        }
        enc[m++] = 0;
        memcpy(out, enc, m);
        *n = m;
        *raw_stream = 1;
        return BAD;
    }
    }
    return BAD;
}

/* Over a stream: how many bad frames the target must count for these bytes
 * (each chunk before a 0x00 that is not empty and not a valid frame). */
static long stream_bad(const uint8_t *p, size_t n, int *valid) {
    static uint8_t frame[WM_MAX_FRAME];
    long bad = 0;
    *valid = 0;
    size_t start = 0;
    WmFrame f;
    for (size_t i = 0; i < n; i++) {
        if (p[i] != 0) continue;
        size_t k = i - start;
        if (k > 0) {
            size_t m =
                k >= HIL_MAX_COBS ? (size_t)-1 : wm_cobs_decode(p + start, k, frame, WM_MAX_FRAME);
            if (m != (size_t)-1 && m > 0 && wm_parse(frame, m, &f)) (*valid)++;
            else bad++;
        }
        start = i + 1;
    }
    return bad;
}

static void inject(Driver *d) {
    static uint8_t buf[WM_MAX_FRAME * 2 + 400], in[WM_MAX_FRAME];
    size_t n, m;
    int raw, valid_chunks = 0;
    WmFrame f, rep;
    Expect e = mutate(d, buf, &n, &raw);
    long want_bad;
    if (raw) {
        want_bad = stream_bad(buf, n, &valid_chunks);
    } else {
        int ok = wm_parse(buf, n, &f);
        if (e == BAD && ok) return; /* a mutation that happens to be a valid frame: not sent */
        if (e != BAD && !ok) fail(d, "driver: a replay is not a valid frame");
        want_bad = e == BAD;
    }
    if (valid_chunks) return; /* cut COBS that still decodes to a frame: skip, it would act */
    long before = d->s->bad_frames;
    if (raw) write_raw(d, buf, n);
    else send_frame(d, buf, n);
    pump(d);
    d->injected++;
    d->expected_bad += want_bad;
    if (d->s->bad_frames - before != want_bad) {
        HilFrame hf;
        fprintf(stderr, "frame of %zu bytes, protocol.c decodes it as: %s\n", n,
                raw ? "(stream bytes)" : hil_decode_error(hil_decode(buf, n, &hf)));
        fail(d, "mutation kind %d: the target counted %ld bad frames, expected %ld", (int)e,
             d->s->bad_frames - before, want_bad);
    }
    int replies = 0, taken = 0;
    while (next_reply(d, in, &m)) {
        replies++;
        if (!wm_parse(in, m, &rep)) fail(d, "the target sent an invalid frame");
        if (e == BAD) fail(d, "the target answered a bad frame");
        if (e == BUSY && stalled_past_takeover(d, &rep)) taken = 1;
        else if (e == BUSY && (rep.type != HIL_WELCOME || !(rep.flags & HIL_FLAG_BUSY) ||
                          rep.status != FMU_ERROR || rep.session != 0))
            fail(d, "a HELLO while the session ran was not refused as busy");
        if (e == NO_SESSION && !(rep.flags & HIL_FLAG_NO_SESSION))
            fail(d, "a frame of an unknown session got a reply without NO_SESSION");
        if (e == REPLAY && f.type == HIL_HELLO &&
            (rep.type != HIL_WELCOME || rep.session != d->session))
            fail(d, "a repeated HELLO got other than the same WELCOME");
        if (e == REPLAY && f.type != HIL_HELLO &&
            (f.seq != d->seq || m != d->last_reply_n || memcmp(in, d->last_reply, m) != 0))
            fail(d, "a replayed request (seq %u, last %u) got a reply other than the cached one",
                 f.seq, d->seq);
    }
    if (e == REPLAY && (f.type == HIL_HELLO || f.seq == d->seq) && replies != 1)
        fail(d, "%d replies to a repeated request that must be answered once", replies);
    if (e == BUSY && replies != 1) fail(d, "%d replies to a HELLO while busy", replies);
    if (taken) {
        d->valid_injected++;
        reopen_after_stall(d);
        return;
    }
    if (e == BUSY) d->busy++;
    if (e == NO_SESSION && replies != 1)
        fail(d, "%d replies to a frame of another session", replies);
    if (e == REPLAY && replies > 1) fail(d, "%d replies to a replayed request", replies);
    if (e != BAD) d->valid_injected++;
}

int main(int argc, char **argv) {
    long frames = 100000, burst = 20;
    unsigned long long seed = 1;
    int serial = 0, keyed = 0, version = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--serial")) serial = 1;
        else if (!strcmp(argv[i], "--key")) keyed = 1;
        else if (!strcmp(argv[i], "--v2")) version = 2;
        else if (!strcmp(argv[i], "--v3")) version = 3;
        else if (!strcmp(argv[i], "--v4")) version = 4;
        else if (!strcmp(argv[i], "--frames") && i + 1 < argc) frames = atol(argv[++i]);
        else if (!strcmp(argv[i], "--burst") && i + 1 < argc) burst = atol(argv[++i]);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc) seed = strtoull(argv[++i], NULL, 10);
        else {
            fprintf(stderr,
                    "usage: hil_fuzz_target --frames N [--serial] [--key] [--v2 | --v3 | --v4] [--seed S] "
                    "[--burst B]\n");
            return 2;
        }
    }
    static Server s;
    static Driver d;
    const char *why;
    int sv[2];
    if (target_load(&s.target, HIL_DEFAULT_RESOURCES, 0, &why) != 0) {
        fprintf(stderr, "hil_fuzz_target: %s\n", why);
        return 2;
    }
    hil_link_init(&s.link);
    if (serial) { /* a byte stream, as a serial port is */
        if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) return 2;
        fcntl(sv[0], F_SETFL, O_NONBLOCK);
        s.link.fd = sv[0];
        s.link.serial = 1;
        snprintf(s.link.where, sizeof s.link.where, "socket pair");
    } else { /* the target's own UDP server on loopback, the driver a client */
        char err[512];
        struct sockaddr_in a;
        socklen_t len = sizeof a;
        if (hil_udp_server(&s.link, "127.0.0.1", 0, err, sizeof err) != 0) {
            fprintf(stderr, "hil_fuzz_target: %s\n", err);
            return 2;
        }
        getsockname(s.link.fd, (struct sockaddr *)&a, &len);
        sv[1] = socket(AF_INET, SOCK_DGRAM, 0);
        if (sv[1] < 0 || connect(sv[1], (struct sockaddr *)&a, len) != 0) return 2;
    }
    fcntl(sv[1], F_SETFL, O_NONBLOCK);
    s.faults.until = 0x7fffffffL;
    s.faults.crash_after = -1;
    s.faults.rng = 0x9E3779B97F4A7C15ull ^ seed;
    d.s = &s;
    d.version = version;
    int v2 = version >= 2; /* compact sessions */
    if (v2 && target_load(&d.ref, HIL_DEFAULT_RESOURCES, 0, &why) != 0) return 2;
    d.fd = sv[1];
    d.serial = serial;
    d.rng = seed * 0x2545F4914F6CDD1Dull + 1;
    d.seq = (uint32_t)rnd(&d);
    if (keyed) { /* a key of the link's longest size, from the seed */
        d.key.n = HIL_KEY_MAX;
        for (size_t i = 0; i < d.key.n; i++) d.key.bytes[i] = (uint8_t)rnd(&d);
        s.link.key = d.key;
        wm_set_key(d.key.bytes, d.key.n);
    }
    signal(SIGALRM, SIG_DFL);
    alarm(3600);
    double t0 = hil_now();
    open_session(&d);
    while (d.injected < frames) {
        if (d.steps > 0 && d.steps % 250 == 0) open_session(&d);
        for (long i = 0; i < burst && d.injected < frames; i++) v2 ? v2_inject(&d) : inject(&d);
        if (v2) v2_step(&d);
        else step(&d);
    }
    double secs = hil_now() - t0;
    if (v2)
        printf("hil_fuzz_target version %d: %ld steps ahead kept, %ld undone, %ld whole-value "
               "requests; every reply the reference target's\n", d.version, d.kept, d.undone,
               d.whole);
    printf("hil_fuzz_target %s%s: %ld frames injected (%ld bad, %ld valid but foreign or "
           "replayed, %ld HELLOs refused as busy, %ld taken over after a host stall), bad-frame count %ld (exact, %ld without a "
           "valid MAC), %ld steps and %ld sessions all answered, 0 findings, %.2f s\n",
           serial ? "serial" : "datagram", keyed ? " keyed" : "", d.injected, d.expected_bad,
           d.valid_injected, d.busy, d.stalled, s.bad_frames, s.auth_failed, d.steps, d.sessions, secs);
    return s.bad_frames == d.expected_bad ? 0 : 1;
}
