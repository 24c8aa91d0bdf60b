/* hil_target.c - the hil-target program: one controller's model code behind
 * the HIL protocol, over UDP or a serial port, with a watchdog and the fault
 * injection the tests use. Usage: see usage() or c_src/hil/README.md. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "keyfile.h"
#include "link.h"
#include "target_glue.h"

#ifndef HIL_DEFAULT_RESOURCES
#define HIL_DEFAULT_RESOURCES ""
#endif

typedef struct {
    double drop, late, corrupt, duplicate, reorder; /* probabilities per STEP reply */
    double late_s;
    long from, until; /* STEP frames (1-based) the faults apply to */
    long crash_after; /* exit without a reply on STEP frame crash_after + 1 */
    uint64_t rng;
    FILE *log;
} Faults;

typedef struct {
    uint8_t bytes[HIL_MAX_FRAME];
    size_t n;
    double release;
} Pending;

#define MAX_PENDING 64
#ifndef HIL_TARGET_VERSION_MAX /* less to play an older target (the fuzzers do) */
#define HIL_TARGET_VERSION_MAX ((int)HIL_VERSION_MAX)
#endif

static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

static void usage(const char *prog) {
    fprintf(stderr,
            "usage: %s (--udp PORT [--bind HOST] | --serial DEVICE | --serial-fd FD) [options]\n"
            "  runs the %s controller behind the HIL protocol (c_src/hil/PROTOCOL.md)\n"
            "  --udp PORT        listen on UDP PORT (0: any free port; the port is printed)\n"
            "  --bind HOST       address to listen on (default 127.0.0.1; 0.0.0.0 for all:\n"
            "                    anything but loopback requires --key-file)\n"
            "  --key-file FILE   pre-shared key (32 to 64 hex digits, mode 600): every frame\n"
            "                    carries its MAC, frames without a valid one are dropped\n"
            "  --serial DEVICE   serial port, raw 8N1 with COBS framing\n"
            "  --serial-fd FD    an open serial/pty file descriptor\n"
            "  --baud N          serial speed (default 115200)\n"
            "  --resources DIR   the controller's resources folder\n"
            "  --watchdog S      safe outputs after S s without a frame (default 0.1, 0: off)\n"
            "  --rt-priority N   serve at SCHED_FIFO priority N (1-99; root or CAP_SYS_NICE), so\n"
            "                    that the host's other work does not delay a reply\n"
            "  --max-text N      a STEP or OUTPUTS reply with a warning carries at most N bytes of\n"
            "                    the model's message (a longer one is cut, ends ' [+K]' for the K\n"
            "                    bytes left out, and is printed whole here): a slow line's replies\n"
            "                    stay short; a Discard's or an Error's message goes whole\n"
            "  fault injection on STEP replies (tests): --drop P --late P --late-ms MS\n"
            "  --corrupt P --duplicate P --reorder P --seed N --faults-from K --faults-until K\n"
            "  --crash-after N --fault-log FILE;  --verbose\n",
            prog, FMU_MODEL_IDENTIFIER);
}

/* xorshift64*: a fixed sequence per seed, so a fault pattern can be replayed. */
static double uniform(Faults *f) {
    f->rng ^= f->rng >> 12;
    f->rng ^= f->rng << 25;
    f->rng ^= f->rng >> 27;
    return (double)((f->rng * 0x2545F4914F6CDD1Dull) >> 11) / 9007199254740992.0;
}

static int arg_double(const char *s, double lo, double hi, double *out) {
    char *end;
    double x = strtod(s, &end);
    if (end == s || *end || !(x >= lo && x <= hi)) return -1;
    *out = x;
    return 0;
}

static int arg_long(const char *s, long lo, long hi, long *out) {
    char *end;
    long x = strtol(s, &end, 10);
    if (end == s || *end || x < lo || x > hi) return -1;
    *out = x;
    return 0;
}

/* One line per injected fault: kind, STEP frame number, sequence number, time. */
static void log_fault(Faults *f, const char *kind, long step, const HilFrame *req) {
    if (!f->log) return;
    fprintf(f->log, "%s %ld %u %.17g\n", kind, step, (unsigned)req->seq, req->time);
    fflush(f->log);
}

static void send_pending(HilLink *l, Pending *q, int *nq, double now) {
    int k = 0;
    for (int i = 0; i < *nq; i++) {
        if (q[i].release <= now) hil_link_send_bytes(l, q[i].bytes, q[i].n, now + 0.1);
        else q[k++] = q[i];
    }
    *nq = k;
}

typedef struct {
    HilLink link;
    Target target;
    Faults faults;
    uint32_t session;
    uint32_t last_seq;
    uint32_t hello_seq; /* a repeated HELLO gets the same WELCOME, no new session */
    HilFrame welcome;
    uint8_t last_reply[HIL_MAX_FRAME]; /* for a repeated request */
    size_t last_reply_n;
    long steps;
    Pending late[MAX_PENDING];
    int n_late;
    Pending held; /* a reordered reply, sent after the next one */
    int has_held;
    double watchdog_s, last_frame;
    long rt_priority; /* SCHED_FIFO priority of the target (--rt-priority), 0: the default */
    long max_text;    /* bytes of a message a STEP or OUTPUTS reply carries (--max-text), -1: all */
    int watchdog_tripped;
    long bad_frames;     /* bytes that were no valid frame, dropped */
    long auth_failed;    /* of them: no MAC or a wrong one */
    double session_last; /* the last valid frame of the running session */
    long busy_refused;   /* HELLOs refused while that session was alive */
} Server;

/* A running session is taken over only after it has been silent this long. */
static double takeover_after(const Server *s) { return s->watchdog_s > 0.0 ? s->watchdog_s : 0.1; }

/* 32 random bits from the system, or (without /dev/urandom) from the clock. */
static uint32_t random_u32(Faults *f) {
    uint32_t r = 0;
    FILE *u = fopen("/dev/urandom", "rb");
    if (!u || fread(&r, sizeof r, 1, u) != 1)
        r = (uint32_t)(uniform(f) * 4294967296.0) ^ (uint32_t)getpid() ^ (uint32_t)time(NULL);
    if (u) fclose(u);
    return r;
}

static uint32_t new_session(Server *s) {
    uint32_t id;
    do { /* version 2 frames carry the low 16 bits: never 0, never the last id's */
        id = random_u32(&s->faults);
    } while ((id & 0xFFFFu) == 0 || (id & 0xFFFFu) == (s->session & 0xFFFFu));
    return id;
}

static void hello(Server *s, const HilFrame *req, HilFrame *rep) {
    int version;
    rep->type = HIL_WELCOME;
    rep->hash = s->target.iface.hash;
    snprintf(rep->text, sizeof rep->text, "%s", FMU_MODEL_IDENTIFIER);
    double silent = hil_now() - s->session_last;
    if (s->session && silent <= takeover_after(s)) {
        rep->status = FMU_ERROR;
        rep->flags = HIL_FLAG_BUSY;
        if (++s->busy_refused <= 10 || s->busy_refused % 1000 == 0)
            fprintf(stderr,
                    "hil-target: refused a HELLO: session %u is running (its last frame %.3f s "
                    "ago; taken over only after %.3f s of silence) (%ld refused so far)\n",
                    (unsigned)s->session, silent, takeover_after(s), s->busy_refused);
    } else if (req->hash != s->target.iface.hash) {
        rep->status = FMU_ERROR;
        fprintf(stderr,
                "hil-target: refused a proxy for '%s' (interface %016llx): this target "
                "runs %s (interface %016llx)\n",
                req->text, (unsigned long long)req->hash, FMU_MODEL_IDENTIFIER,
                (unsigned long long)s->target.iface.hash);
    } else if ((version = hil_hello_version(req, rep, HIL_TARGET_VERSION_MAX)) == 0) {
        fprintf(stderr, "hil-target: refused a HELLO: %s\n", rep->text);
    } else {
        s->session = new_session(s);
        s->session_last = hil_now();
        s->last_seq = req->seq;
        s->last_reply_n = 0;
        target_restart(&s->target);
        s->target.version = version;
        rep->session = s->session;
    }
    rep->text_len = (uint16_t)strlen(rep->text);
}

/* A message cut to max bytes for a slow line (--max-text): a warning of 300 characters is
 * 26 ms at 115200 baud, two steps of 12 ms. Its end says how many bytes were left out;
 * the whole message goes to stderr. */
static void cut_text(HilFrame *rep, long max) {
    fprintf(stderr, "hil-target: message cut to %ld bytes in its reply: %s\n", max, rep->text);
    char tail[16];
    size_t k = (size_t)max;
    int n = 0;
    for (;;) { /* the longest head whose tail still fits, cut between UTF-8 characters */
        while (k > 0 && ((unsigned char)rep->text[k] & 0xC0) == 0x80) k--;
        n = snprintf(tail, sizeof tail, " [+%u]", (unsigned)(rep->text_len - k));
        if (k == 0 || k + (size_t)n <= (size_t)max) break;
        k--;
    }
    if (k + (size_t)n > (size_t)max) k = 0, n = 0, tail[0] = '\0'; /* too short for a tail */
    memcpy(rep->text + k, tail, (size_t)n + 1);
    rep->text_len = (uint16_t)(k + (size_t)n);
}

/* Send a STEP reply through the injected faults. */
static void send_step_reply(Server *s, const HilFrame *req, const uint8_t *bytes, size_t n) {
    Faults *f = &s->faults;
    double now = hil_now();
    int faulty = s->steps >= f->from && s->steps <= f->until;
    double r = faulty ? uniform(f) : 2.0;
    uint8_t copy[HIL_MAX_FRAME];
    if (r < f->drop) {
        log_fault(f, "drop", s->steps, req);
    } else if (r < f->drop + f->late && s->n_late < MAX_PENDING) {
        Pending *p = &s->late[s->n_late++];
        memcpy(p->bytes, bytes, n);
        p->n = n;
        p->release = now + f->late_s;
        log_fault(f, "late", s->steps, req);
    } else if (r < f->drop + f->late + f->corrupt) {
        memcpy(copy, bytes, n);
        size_t bit = (size_t)(uniform(f) * (double)(n * 8));
        copy[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        hil_link_send_bytes(&s->link, copy, n, now + 0.1);
        log_fault(f, "corrupt", s->steps, req);
    } else if (r < f->drop + f->late + f->corrupt + f->duplicate) {
        hil_link_send_bytes(&s->link, bytes, n, now + 0.1);
        hil_link_send_bytes(&s->link, bytes, n, now + 0.1);
        log_fault(f, "duplicate", s->steps, req);
    } else if (r < f->drop + f->late + f->corrupt + f->duplicate + f->reorder && !s->has_held) {
        memcpy(s->held.bytes, bytes, n);
        s->held.n = n;
        s->has_held = 2; /* sent after the next STEP reply */
        log_fault(f, "reorder", s->steps, req);
    } else {
        hil_link_send_bytes(&s->link, bytes, n, now + 0.1);
    }
}

static void handle(Server *s, const HilFrame *req) {
    HilFrame rep;
    memset(&rep, 0, sizeof rep);
    rep.type = HIL_REPLY;
    rep.seq = req->seq;
    rep.session = req->session;
    rep.time = req->time;
    if (req->type == HIL_HELLO) {
        if (s->session && req->seq == s->hello_seq && req->hash == s->welcome.hash) {
            hil_link_send(&s->link, &s->welcome, hil_now() + 0.1);
            return;
        }
        hello(s, req, &rep);
        if (rep.status == FMU_OK) {
            s->hello_seq = req->seq;
            s->welcome = rep;
            target_bases(&s->target, s->link.rx_base);
        }
        hil_link_send(&s->link, &rep, hil_now() + 0.1);
        return;
    }
    if (req->session == 0 || s->session == 0 || !hil_session_is(req, s->session)) {
        rep.status = FMU_ERROR;
        rep.flags = HIL_FLAG_NO_SESSION;
        rep.version = req->version;
        rep.text_len = (uint16_t)snprintf(rep.text, sizeof rep.text,
                                          "this target does not know session %u: handshake again",
                                          (unsigned)req->session);
        hil_link_send(&s->link, &rep, hil_now() + 0.1);
        return;
    }
    s->session_last = hil_now();
    if (req->seq == s->last_seq && s->last_reply_n > 0) { /* the same request again */
        hil_link_send_bytes(&s->link, s->last_reply, s->last_reply_n, hil_now() + 0.1);
        return;
    }
    if (req->seq - s->last_seq > 0x7fffffffu || req->seq == s->last_seq) return; /* older: drop */
    s->last_seq = req->seq;
    if (s->watchdog_tripped) rep.flags |= HIL_FLAG_WATCHDOG;
    s->watchdog_tripped = 0;
    int is_step = req->type == HIL_STEP || (req->type == HIL_OUTPUTS && (req->flags & HIL_FLAG_AHEAD));
    if (is_step) {
        s->steps++;
        if (s->faults.crash_after >= 0 && s->steps > s->faults.crash_after) {
            log_fault(&s->faults, "crash", s->steps, req);
            _exit(3);
        }
    }
    target_handle(&s->target, req, &rep);
    int worst = rep.status > rep.ahead_status ? rep.status : rep.ahead_status;
    if ((req->type == HIL_STEP || req->type == HIL_OUTPUTS) && s->max_text >= 0 &&
        rep.text_len > s->max_text && worst <= FMU_WARNING) /* a Discard or Error ends the run */
        cut_text(&rep, s->max_text);
    target_reply_base(&s->target, req, &s->link.tx_base);
    s->last_reply_n = hil_link_encode(&s->link, &rep, s->last_reply, sizeof s->last_reply);
    target_commit(&s->target, req, &rep);
    target_bases(&s->target, s->link.rx_base);
    if (is_step) send_step_reply(s, req, s->last_reply, s->last_reply_n);
    else hil_link_send_bytes(&s->link, s->last_reply, s->last_reply_n, hil_now() + 0.1);
    if (is_step && s->has_held && --s->has_held == 0)
        hil_link_send_bytes(&s->link, s->held.bytes, s->held.n, hil_now() + 0.1);
}

static int parse_args(int argc, char **argv, Server *s, const char **udp_port, const char **bind,
                      const char **serial, long *serial_fd, long *baud, const char **resources,
                      const char **key_file, int *verbose) {
    Faults *f = &s->faults;
    long seed = 1;
    double late_ms = 10.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        int bad = 0;
        if (!strcmp(a, "--verbose")) {
            *verbose = 1;
            continue;
        }
        if (!strcmp(a, "--help")) return -1;
        if (!v) {
            fprintf(stderr, "hil-target: option %s needs a value\n", a);
            return -1;
        }
        i++;
        if (!strcmp(a, "--udp")) *udp_port = v;
        else if (!strcmp(a, "--bind")) *bind = v;
        else if (!strcmp(a, "--serial")) *serial = v;
        else if (!strcmp(a, "--serial-fd")) bad = arg_long(v, 0, 1 << 20, serial_fd);
        else if (!strcmp(a, "--baud")) bad = arg_long(v, 1, 10000000, baud);
        else if (!strcmp(a, "--resources")) *resources = v;
        else if (!strcmp(a, "--key-file")) *key_file = v;
        else if (!strcmp(a, "--watchdog")) bad = arg_double(v, 0.0, 3600.0, &s->watchdog_s);
        else if (!strcmp(a, "--rt-priority")) bad = arg_long(v, 1, 99, &s->rt_priority);
        else if (!strcmp(a, "--max-text")) bad = arg_long(v, 0, HIL_MAX_TEXT, &s->max_text);
        else if (!strcmp(a, "--drop")) bad = arg_double(v, 0.0, 1.0, &f->drop);
        else if (!strcmp(a, "--late")) bad = arg_double(v, 0.0, 1.0, &f->late);
        else if (!strcmp(a, "--late-ms")) bad = arg_double(v, 0.0, 60000.0, &late_ms);
        else if (!strcmp(a, "--corrupt")) bad = arg_double(v, 0.0, 1.0, &f->corrupt);
        else if (!strcmp(a, "--duplicate")) bad = arg_double(v, 0.0, 1.0, &f->duplicate);
        else if (!strcmp(a, "--reorder")) bad = arg_double(v, 0.0, 1.0, &f->reorder);
        else if (!strcmp(a, "--seed")) bad = arg_long(v, 0, 0x7fffffffL, &seed);
        else if (!strcmp(a, "--faults-from")) bad = arg_long(v, 0, 0x7fffffffL, &f->from);
        else if (!strcmp(a, "--faults-until")) bad = arg_long(v, 0, 0x7fffffffL, &f->until);
        else if (!strcmp(a, "--crash-after")) bad = arg_long(v, 0, 0x7fffffffL, &f->crash_after);
        else if (!strcmp(a, "--fault-log")) {
            f->log = fopen(v, "w");
            bad = f->log == NULL;
        } else {
            fprintf(stderr, "hil-target: unknown option %s\n", a);
            return -1;
        }
        if (bad) {
            fprintf(stderr, "hil-target: bad value '%s' for %s\n", v, a);
            return -1;
        }
    }
    if (f->drop + f->late + f->corrupt + f->duplicate + f->reorder > 1.0 + 1e-12) {
        fprintf(stderr, "hil-target: the fault probabilities add up to more than 1\n");
        return -1;
    }
    if ((*udp_port != NULL) + (*serial != NULL) + (*serial_fd >= 0) != 1) {
        fprintf(stderr, "hil-target: give exactly one of --udp, --serial, --serial-fd\n");
        return -1;
    }
    f->late_s = late_ms / 1000.0;
    f->rng = 0x9E3779B97F4A7C15ull ^ (uint64_t)seed;
    return 0;
}

static int open_link(Server *s, const char *udp_port, const char *bind, const char *serial,
                     long serial_fd, long baud) {
    char err[512];
    if (udp_port) {
        long port;
        if (arg_long(udp_port, 0, 65535, &port) != 0) {
            fprintf(stderr, "hil-target: --udp %s: a port is 0..65535\n", udp_port);
            return -1;
        }
        if (hil_udp_server(&s->link, bind, (int)port, err, sizeof err) != 0) {
            fprintf(stderr, "hil-target: %s\n", err);
            return -1;
        }
        struct sockaddr_storage a;
        socklen_t n = sizeof a;
        getsockname(s->link.fd, (struct sockaddr *)&a, &n);
        port = ntohs(a.ss_family == AF_INET6 ? ((struct sockaddr_in6 *)&a)->sin6_port
                                             : ((struct sockaddr_in *)&a)->sin_port);
        snprintf(s->link.where, sizeof s->link.where, "udp %s:%ld", bind, port);
        return 0;
    }
    int rc = serial ? hil_serial_open(&s->link, serial, (int)baud, err, sizeof err)
                    : (hil_link_init(&s->link),
                       snprintf(s->link.where, sizeof s->link.where, "serial fd %ld", serial_fd),
                       hil_serial_fd(&s->link, (int)serial_fd, (int)baud, err, sizeof err));
    if (rc != 0) fprintf(stderr, "hil-target: %s\n", err);
    return rc;
}

static void watchdog(Server *s, double now) {
    if (s->watchdog_s <= 0.0 || !s->target.initialized || s->watchdog_tripped) return;
    if (now - s->last_frame < s->watchdog_s) return;
    s->watchdog_tripped = 1; /* the actuators would now get s->target.safe */
    fprintf(stderr, "hil-target: watchdog: no frame for %.3f s: outputs at their safe values\n",
            now - s->last_frame);
}

/* Wait up to wait_s (less when a late reply is due) for one frame and handle
 * it. Returns -1 when the link failed for good. */
static int serve_once(Server *s, double wait_s) {
    double now = hil_now(), wake = now + wait_s;
    for (int i = 0; i < s->n_late; i++)
        if (s->late[i].release < wake) wake = s->late[i].release;
    HilFrame req;
    HilDecode bad;
    HilRecv r = hil_link_recv(&s->link, &req, wake, &bad);
    now = hil_now();
    send_pending(&s->link, s->late, &s->n_late, now);
    if (r == HIL_RECV_FRAME) {
        s->last_frame = now;
        handle(s, &req);
    } else if (r == HIL_RECV_BAD) {
        s->bad_frames++;
        s->auth_failed += hil_decode_is_auth(bad);
        if (s->bad_frames <= 100 || s->bad_frames % 10000 == 0)
            fprintf(stderr,
                    "hil-target: dropped a bad frame: %s (%ld so far, %ld without a valid MAC)\n",
                    hil_decode_error(bad), s->bad_frames, s->auth_failed);
    } else if (r == HIL_RECV_ERROR) {
        if (s->link.serial && (errno == EIO || errno == ENXIO)) { /* the other side closed */
            struct timespec pause = {0, 10000000};
            nanosleep(&pause, NULL);
        } else if (errno != ECONNREFUSED) {
            fprintf(stderr, "hil-target: %s: %s\n", s->link.where, strerror(errno));
            return -1;
        }
    }
    watchdog(s, now);
    return 0;
}

int main(int argc, char **argv) {
    static Server s;
    const char *udp_port = NULL, *bind = "127.0.0.1", *serial = NULL, *why;
    const char *resources = HIL_DEFAULT_RESOURCES, *key_file = NULL;
    char err[512];
    long serial_fd = -1, baud = 115200;
    int verbose = 0;
    s.watchdog_s = 0.1;
    s.max_text = -1;
    s.faults.until = 0x7fffffffL;
    s.faults.crash_after = -1;
    if (parse_args(argc, argv, &s, &udp_port, &bind, &serial, &serial_fd, &baud, &resources,
                   &key_file, &verbose) != 0) {
        usage(argv[0]);
        return 2;
    }
    if (key_file && hil_key_file(&s.link.key, key_file, err, sizeof err) != 0) {
        fprintf(stderr, "hil-target: %s\n", err);
        return 2;
    }
    if (udp_port && !key_file && !hil_is_loopback(bind)) {
        fprintf(stderr,
                "hil-target: --bind %s listens beyond loopback: a target that drives motors "
                "takes commands from the network only with a pre-shared key; give --key-file "
                "FILE (and the proxy's key_file the same file), or --bind 127.0.0.1\n",
                bind);
        return 2;
    }
    if (target_load(&s.target, resources, verbose, &why) != 0) {
        fprintf(stderr, "hil-target: %s cannot run behind the HIL link: %s\n", FMU_MODEL_IDENTIFIER,
                why);
        return 2;
    }
    if (s.rt_priority > 0) {
        struct sched_param sp = {0};
        sp.sched_priority = (int)s.rt_priority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
            fprintf(stderr,
                    "hil-target: --rt-priority %ld: %s: run it as root, give it CAP_SYS_NICE "
                    "(setcap cap_sys_nice+ep %s), or raise the user's rtprio limit "
                    "(/etc/security/limits.conf); without the option it runs at the default "
                    "scheduling\n",
                    s.rt_priority, strerror(errno), argv[0]);
            return 2;
        }
    }
    HilKey key = s.link.key; /* opening the link clears it */
    if (open_link(&s, udp_port, bind, serial, serial_fd, baud) != 0) return 1;
    s.link.key = key;
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    printf("hil-target %s interface %016llx%s on %s\n", FMU_MODEL_IDENTIFIER,
           (unsigned long long)s.target.iface.hash, s.link.key.n ? " MAC keyed-BLAKE2s" : "",
           s.link.where);
    fflush(stdout);
    s.last_frame = hil_now();
    while (!stop_requested)
        if (serve_once(&s, 0.02) != 0) return 1;
    hil_link_close(&s.link);
    return 0;
}
