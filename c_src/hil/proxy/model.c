/* model.c - the generic HIL proxy FMU. Built once per controller from a
 * model.toml that c_src/hil/build_hil.py generates from the controller's
 * (same parameters, inputs and outputs, plus the link parameters and the
 * diagnostics). Each hook forwards to hil-target what the FMI glue would have
 * called in-process (PROTOCOL.md, "Call mapping"):
 *   model_check      -> HELLO (once per session) + CONFIG (the parameters)
 *   model_initialize -> INIT (t0, inputs)
 *   model_step       -> STEP (t, h, inputs): outputs at t + h come back with the reply
 *   model_outputs    -> OUTPUTS, only when the inputs or the time changed since
 * Every exchange waits for its reply until an absolute deadline and never
 * longer; a reply that is late, repeated, reordered or corrupt is counted and
 * dropped. Missing replies are handled by the policy 'on_miss'. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_model.h"
#include "iface.h"
#include "keyfile.h"
#include "link.h"

#define SETUP_RESEND 0.05 /* s between repeats of a handshake, CONFIG or INIT frame */
#define N_SLOTS      128

/* A missed exchange (version 2): its request, and the base that request was made on;
 * when its reply comes late, during the next exchange, it is the newest exchange both
 * ends hold, and it becomes the base (PROTOCOL.md, "Late replies"). */
typedef struct {
    int valid, replied;
    uint32_t seq;
    uint8_t type, rep_flags, ahead_status; /* the late reply's flags and step-ahead status */
    int ahead;
    double t, h, ahead_t;
    double in[HIL_IFACE_MAX], out[HIL_IFACE_MAX]; /* its inputs; the late reply's outputs */
    int named, depth_b;                           /* the base it was made on, if any */
    uint32_t seq_b;
    double time_b, h_b, in_b[HIL_IFACE_MAX], out_b[HIL_IFACE_MAX];
    HilHistory hist_in_b, hist_out_b;
    char ahead_text[HIL_MAX_TEXT + 1]; /* the step ahead's message */
} LateExchange;

/* The link of one instance, outside ModelState: snapshots copy ModelState. */
typedef struct {
    const FmuModel *owner;
    HilLink link;
    int open;
    uint32_t session, seq;
    char opened_with[3 * FMU_STRING_MAX + 64];
    int version; /* of the session: 1 to 4 (compact frames; 3, 4: values predicted) */
    /* version 2: the base, the last exchange of inputs and outputs both ends hold */
    int has_base, base_missed; /* base_missed: one reply lost since it (the target keeps two) */
    uint32_t base_seq;
    double base_in[HIL_IFACE_MAX], base_out[HIL_IFACE_MAX], base_time, base_h;
    /* versions 3, 4: the base's history, the exchanges its request and theirs were made on */
    int base_depth;
    HilHistory hist_in, hist_out;
    LateExchange late; /* version 2: the last missed exchange, whose reply may come late */
    HilQuanta q_in, q_out; /* version 2: the quantized values', from the CONFIG sent */
    HilRelations rel;       /* version 4: the outputs defined from the inputs */
    size_t n_sent;          /* the outputs that cross the link (read_outputs), their indices */
    uint16_t sent[HIL_IFACE_MAX];
    /* version 2: the step the target made ahead after the last OUTPUTS exchange
     * (PROTOCOL.md, "Steps ahead"), taken by a doStep from ahead_t by ahead_h on
     * the same inputs; keep: taken, to be confirmed with the next request */
    int ahead, keep, never_ahead; /* never_ahead: the target answered a step ahead without one */
    uint32_t ahead_seq;
    uint8_t keep_seq, ahead_status;
    double ahead_t, ahead_h, ahead_in[HIL_IFACE_MAX];
    char ahead_text[HIL_MAX_TEXT + 1];
    double last_t, last_h, t0; /* the last doStep and the start: the next one predicted */
    long n_steps;
    int product_grid; /* the master's t_k = t0 + k h (fmpy's), not t_k-1 + h */
} Slot;

static Slot slots[N_SLOTS];

typedef enum { EX_OK, EX_MISSED, EX_DOWN, EX_NO_SESSION, EX_REFUSED, EX_BUSY } Ex;

static const HilIface *iface(void) {
    static HilIface f;
    static int loaded = 0;
    const char *why;
    if (!loaded && hil_iface_load(&f, &why) == 0) loaded = 1; /* build_hil.py checked it */
    return &f;
}

static Slot *slot_of(const FmuModel *m, int create) {
    Slot *free_slot = NULL;
    for (int i = 0; i < N_SLOTS; i++) {
        if (slots[i].owner == m) return &slots[i];
        if (!slots[i].owner && !free_slot) free_slot = &slots[i];
    }
    if (!create || !free_slot) return NULL;
    memset(free_slot, 0, sizeof *free_slot);
    free_slot->owner = m;
    hil_link_init(&free_slot->link);
    return free_slot;
}

static void slot_release(const FmuModel *m) {
    Slot *s = slot_of(m, 0);
    if (!s) return;
    hil_link_close(&s->link);
    memset(s, 0, sizeof *s);
}

static double now_s(void) { return hil_now(); }

static const char *policy_name(int32_t p) {
    return p == HilPolicy_hold ? "hold" : p == HilPolicy_safe ? "safe" : "error";
}

static void read_inputs(const FmuModel *m, double *x) {
    const HilIface *f = iface();
    for (size_t i = 0; i < f->n_inputs; i++) x[i] = hil_get_number(&m->v, f->inputs[i]);
}

static int same_bits(const double *a, const double *b, size_t n) {
    return n == 0 || memcmp(a, b, n * sizeof *a) == 0;
}

/* Whether the outputs at a time still hold for these inputs: the inputs some output
 * depends on (hil_feedthrough_inputs) are those it was computed for, bit for bit; a
 * change of another input (the plant's drive voltages) shows only after a step. */
static int same_feedthrough(const FmuModel *m, const double *a, const double *b) {
    static uint8_t through[HIL_IFACE_MAX];
    static int known = 0;
    const HilIface *f = iface();
    if (!known) {
        const char *list = m->v.hil_feedthrough_inputs;
        for (size_t i = 0; i < f->n_inputs; i++) {
            size_t len = strlen(f->inputs[i]->name);
            for (const char *p = list; *p; p += strcspn(p, ",") + (p[strcspn(p, ",")] == ',')) {
                if (strcspn(p, ",") == len && strncmp(p, f->inputs[i]->name, len) == 0) through[i] = 1;
            }
        }
        known = 1;
    }
    for (size_t i = 0; i < f->n_inputs; i++)
        if (through[i] && memcmp(&a[i], &b[i], sizeof *a) != 0) return 0;
    return 1;
}

/* A reply that passed its CRC can still carry values its outputs cannot take. */
static int reply_values_ok(const Slot *s, const HilFrame *req, const HilFrame *rep) {
    const HilIface *f = iface();
    if (req->type == HIL_HELLO || req->type == HIL_CONFIG || rep->status > FMU_WARNING) return 1;
    if (!(rep->flags & HIL_FLAG_HAS_OUTPUTS) || rep->n_values != s->n_sent) return 0;
    for (size_t i = 0; i < s->n_sent; i++) {
        const FmuVarInfo *v = f->outputs[s->sent[i]];
        double x = rep->values[i];
        if (!isfinite(x)) return 0;
        if (v->type != FMU_REAL && (x != floor(x) || fabs(x) > 2147483647.0)) return 0;
        if (v->type == FMU_BOOLEAN && x != 0.0 && x != 1.0) return 0;
        if (v->type == FMU_ENUMERATION &&
            ((v->has_min && x < v->min) || (v->has_max && x > v->max)))
            return 0;
    }
    return 1;
}

/* A reply to the last missed exchange, come late: kept, to make that exchange the base
 * once the exchange in progress is over (exchange_inputs). */
static void late_reply(Slot *s, const HilFrame *rep) {
    LateExchange *l = &s->late;
    HilFrame as_asked = {0};
    as_asked.type = l->type;
    if (!l->valid || l->replied || rep->type != HIL_REPLY || rep->seq != l->seq ||
        !hil_session_is(rep, s->session) || (rep->flags & HIL_FLAG_NO_SESSION) ||
        rep->status > FMU_WARNING || !(rep->flags & HIL_FLAG_HAS_OUTPUTS) ||
        !reply_values_ok(s, &as_asked, rep))
        return;
    memcpy(l->out, rep->values, s->n_sent * sizeof(double));
    l->rep_flags = rep->flags;
    l->ahead_status = rep->ahead_status;
    snprintf(l->ahead_text, sizeof l->ahead_text, "%s", rep->text);
    l->replied = 1;
}

/* No base: every value of the frame whole (its quanta still apply). */
static HilBase no_base(const HilQuanta *q) {
    return (HilBase){NULL, 0, 0.0, 0.0, 0, NULL, q, {NULL, NULL, NULL}, 0, NULL, NULL};
}

/* A frame that did not decode, counted by what it was. Returns 1 when it was damaged. */
static int count_bad(FmuModel *m, HilDecode bad) {
    if (bad == HIL_DECODE_BASE) m->s.stale_total++; /* a valid reply to an older request, on
                                                       its own base */
    else if (hil_decode_is_auth(bad)) m->s.auth_failed_total++;
    else {
        m->s.corrupt_total++;
        return 1;
    }
    return 0;
}

/* What a reply to the late exchange is decoded on: the base its request named, if any. */
static HilBase late_rx_base(Slot *s) {
    const LateExchange *l = &s->late;
    HilBase b = {l->named ? l->out_b : NULL, s->n_sent, l->time_b, l->h_b, l->seq_b, NULL,
                 &s->q_out, {NULL, NULL, NULL}, l->seq, &s->rel, l->in};
    for (int k = 0; l->named && k < l->depth_b; k++) b.prev[k] = l->hist_out_b[k];
    return b;
}

/* Bytes on the wire of one frame of n values: COBS adds a code byte per 254
 * and the delimiter. */
static double wire_bytes(const Slot *s, size_t n_values) {
    double frame = HIL_HEADER_SIZE + 8.0 * (double)n_values + 6.0 + (s->link.key.n ? HIL_MAC_SIZE : 0);
    return s->link.serial ? frame + floor(frame / 254.0) + 2.0 : frame;
}

static Ex exchange_once(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                        double resend, int *err);
static void show_diagnostics(FmuModel *m);

/* One exchange, its bytes on the wire counted (wire_bytes_total). */
static Ex exchange(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                   double resend, int *err) {
    uint64_t before = s->link.wire_bytes;
    Ex e = exchange_once(m, s, req, rep, deadline, resend, err);
    m->s.wire_bytes += (double)(s->link.wire_bytes - before);
    show_diagnostics(m);
    return e;
}

/* One request and its reply. resend > 0 repeats the request (same sequence
 * number: the target answers a repeat from its cache) until the deadline. */
static Ex exchange_once(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                        double resend, int *err) {
    uint8_t bytes[HIL_MAX_FRAME];
    const HilIface *f = iface();
    req->seq = ++s->seq;
    req->session = req->type == HIL_HELLO ? 0 : s->session;
    req->version = req->type == HIL_HELLO ? 1 : (uint8_t)s->version;
    HilBase in = {s->base_in, f->n_inputs, s->base_time, s->base_h, s->base_seq, NULL, &s->q_in,
                  {NULL, NULL, NULL}, 0, NULL, NULL};
    HilBase out = {s->base_out, s->n_sent, s->base_time, s->base_h, s->base_seq, NULL, &s->q_out,
                   {NULL, NULL, NULL}, 0, &s->rel, req->values};
    for (int k = 0; k < s->base_depth; k++) in.prev[k] = s->hist_in[k], out.prev[k] = s->hist_out[k];
    req->base = req->base && s->has_base && s->version >= 2;
    if (req->type != HIL_HELLO) s->ahead = 0; /* a step ahead not taken: the target undoes it */
    if (s->version >= 2 && s->keep && req->type != HIL_HELLO) {
        req->flags |= HIL_FLAG_KEEP;
        req->keep_seq = s->keep_seq;
    }
    s->link.tx_base = req->base ? in : no_base(&s->q_in);
    s->link.rx_base[0] = req->base ? out : no_base(&s->q_out);
    s->link.rx_base[0].answers = req->seq;
    const LateExchange *l = &s->late;
    if (l->valid && l->named && req->type != HIL_HELLO) { /* a late reply decodes on its base */
        s->link.rx_base[1] = late_rx_base(s);
        s->link.rx_base[0].older = &s->link.rx_base[1];
    }
    size_t n = hil_link_encode(&s->link, req, bytes, sizeof bytes);
    double t0 = now_s();
    if (s->link.serial && resend > 0.0) /* never faster than a slow line carries the exchange */
        resend = fmax(resend, 2.0 * (wire_bytes(s, req->n_values) + wire_bytes(s, s->n_sent)) *
                                  10.0 / (double)m->v.baud);
    double next = resend > 0.0 ? t0 + resend : deadline;
    if (hil_link_send_bytes(&s->link, bytes, n, deadline) != 0) {
        *err = errno;
        return EX_DOWN;
    }
    uint8_t want = req->type == HIL_HELLO ? HIL_WELCOME : HIL_REPLY;
    int busy = 0;
    for (;;) {
        HilDecode bad;
        HilRecv r = hil_link_recv(&s->link, rep, next < deadline ? next : deadline, &bad);
        if (r == HIL_RECV_FRAME) {
            int ours = rep->type == want && rep->seq == req->seq &&
                       (req->type == HIL_HELLO || hil_session_is(rep, s->session));
            if (!ours) {
                m->s.stale_total++;
                late_reply(s, rep);
                continue;
            }
            if (req->flags & HIL_FLAG_KEEP) s->keep = 0; /* the target has settled it */
            if (req->type != HIL_HELLO && (rep->flags & HIL_FLAG_NO_SESSION)) return EX_NO_SESSION;
            if (req->type == HIL_HELLO && (rep->flags & HIL_FLAG_BUSY)) {
                /* another proxy's session: it may end (silent past the target's
                 * watchdog) before our deadline, so keep asking */
                busy = 1;
                if (resend <= 0.0) return EX_BUSY;
                continue;
            }
            if (!reply_values_ok(s, req, rep)) {
                m->s.corrupt_total++;
                continue;
            }
            m->s.rtt = now_s() - t0;
            return rep->status > FMU_WARNING ? EX_REFUSED : EX_OK;
        }
        if (r == HIL_RECV_BAD) {
            count_bad(m, bad);
            continue;
        }
        if (r == HIL_RECV_ERROR) {
            *err = errno;
            return EX_DOWN;
        }
        if (resend <= 0.0 || now_s() >= deadline) {
            if (now_s() >= deadline) return busy ? EX_BUSY : EX_MISSED;
            continue; /* woke a little early */
        }
        hil_link_send_bytes(&s->link, bytes, n, deadline); /* time to repeat the request */
        next += resend;
    }
}

static void link_signature(const FmuModel *m, char *out, size_t n) {
    snprintf(out, n, "%d|%s|%d|%s|%d|%s", (int)m->v.transport, m->v.host, (int)m->v.port,
             m->v.device, (int)m->v.baud, m->v.key_file);
}

static int open_link(FmuModel *m, Slot *s, char *why, size_t n) {
    char sig[sizeof s->opened_with];
    link_signature(m, sig, sizeof sig);
    if (s->open && strcmp(sig, s->opened_with) == 0) return 0;
    hil_link_close(&s->link);
    s->open = 0;
    s->session = 0;
    int rc = m->v.transport == HilTransport_udp
                 ? hil_udp_client(&s->link, m->v.host, (int)m->v.port, why, n)
                 : hil_serial_open(&s->link, m->v.device, (int)m->v.baud, why, n);
    if (rc != 0) return -1;
    if (m->v.key_file[0] && hil_key_file(&s->link.key, m->v.key_file, why, n) != 0) {
        hil_link_close(&s->link);
        return -1;
    }
    s->open = 1;
    /* A fresh start per link: the target takes a HELLO with the sequence number of
     * the one it answered last for a repeat, so two links must not both start at 1. */
    s->seq = (uint32_t)(uint64_t)(hil_now() * 1e9) ^ (uint32_t)(uintptr_t)s;
    snprintf(s->opened_with, sizeof s->opened_with, "%s", sig);
    return 0;
}

static void describe_failure(const FmuModel *m, const Slot *s, Ex e, int err, const char *what,
                             char *why, size_t n) {
    const char *where = s->link.where;
    if (e == EX_MISSED && s->link.other_version)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s: it answers in protocol "
                 "version %d, this proxy speaks versions %u to %d: use a target and a proxy "
                 "built from the same sources",
                 what, where, s->link.other_version, HIL_VERSION, (int)m->v.protocol);
    else if (e == EX_MISSED && m->s.auth_failed_total > 0)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s within the deadline; %d "
                 "frames came without a valid MAC: %s",
                 what, where, (int)m->s.auth_failed_total,
                 m->v.key_file[0] ? "the target has another key (or none): give both the same "
                                    "key file"
                                  : "the target has a key: set 'key_file' to the same key file");
    else if (e == EX_MISSED)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s within the deadline%s", what,
                 where,
                 m->v.key_file[0] || m->s.have_out ? ""
                                                   : " (a target started with --key-file drops "
                                                     "frames without its MAC: then set "
                                                     "'key_file')");
    else if (e == EX_BUSY)
        snprintf(why, n,
                 "the hil-target at %.300s refused the handshake: another proxy's session is "
                 "running there, and a session is taken over only after it has been silent "
                 "longer than the target's watchdog",
                 where);
    else if (e == EX_NO_SESSION)
        snprintf(why, n,
                 "the hil-target at %.300s restarted (it does not know this session): the "
                 "proxy handshakes again and the controller restarts from its initial state",
                 where);
    else if (err == ECONNREFUSED)
        snprintf(why, n,
                 "nobody listens at %.300s: start `hil-target-%.100s --udp %d` (or check 'host' "
                 "and 'port')",
                 where, m->v.hil_controller, (int)m->v.port);
    else if (s->link.serial && (err == EIO || err == ENXIO || err == ENODEV || err == EBADF))
        snprintf(why, n,
                 "serial device '%.300s' is gone (%s): check the cable; the proxy reopens it",
                 m->v.device, strerror(err));
    else snprintf(why, n, "%s failed on %.300s: %s", what, where, strerror(err));
}

/* HELLO: a new session on a target that runs the same interface. */
static Ex hello(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n) {
    HilFrame req, rep;
    int err = 0;
    memset(&req, 0, sizeof req);
    req.type = HIL_HELLO;
    req.hash = iface()->hash;
    if (m->v.protocol >= 2) req.flags = HIL_FLAG_V2; /* a version 1 target ignores both */
    req.values[0] = 1.0;
    req.values[1] = (double)m->v.protocol;
    req.n_values = 2;
    req.text_len = (uint16_t)snprintf(req.text, sizeof req.text, "%s", m->v.hil_controller);
    Ex e = exchange(m, s, &req, &rep, deadline, resend, &err);
    if (e == EX_REFUSED && rep.hash == iface()->hash) {
        snprintf(why, n, "the hil-target at %.300s refused the handshake: %.600s", s->link.where,
                 rep.text);
        return e;
    }
    if (e == EX_REFUSED) {
        snprintf(why, n,
                 "interface mismatch: this proxy forwards %.100s (interface %016llx) but the "
                 "hil-target at %.300s runs %.100s (interface %016llx): start hil-target-%.100s "
                 "there",
                 m->v.hil_controller, (unsigned long long)iface()->hash, s->link.where, rep.text,
                 (unsigned long long)rep.hash, m->v.hil_controller);
        return e;
    }
    if (e != EX_OK) {
        describe_failure(m, s, e, err, "the handshake", why, n);
        return e;
    }
    s->session = rep.session;
    s->never_ahead = 0; /* perhaps another target */
    s->version = hil_welcome_version(&rep, m->v.protocol);
    if (s->version == 0) {
        snprintf(why, n, "the hil-target at %.300s opened a session in protocol version %.0f, "
                 "above the %d this proxy offered (its parameter protocol)", s->link.where,
                 rep.n_values ? rep.values[0] : 0.0, m->v.protocol);
        return EX_REFUSED;
    }
    s->link.rx_version = s->version == 1 ? 1 : 0;
    s->has_base = 0;
    s->late.valid = 0;
    s->q_in.n = s->q_out.n = 0;
    s->rel.n = 0;
    s->ahead = s->keep = 0;
    m->v.protocol_version = s->version;
    return EX_OK;
}

/* read_outputs: the outputs that cross the link, in interface order (empty: all). */
static int select_outputs(const FmuModel *m, Slot *s, char *why, size_t n) {
    const HilIface *f = iface();
    uint8_t want[HIL_IFACE_MAX] = {0};
    int any = 0;
    for (const char *p = m->v.read_outputs; *p;) {
        size_t len = strcspn(p, ", \t");
        if (len == 0) {
            p++;
            continue;
        }
        size_t i = 0;
        while (i < f->n_outputs &&
               !(strlen(f->outputs[i]->name) == len && strncmp(f->outputs[i]->name, p, len) == 0))
            i++;
        if (i == f->n_outputs) {
            int at = snprintf(why, n, "read_outputs: '%.*s' is not an output of %s; its outputs:",
                              (int)(len > 100 ? 100 : len), p, m->v.hil_controller);
            for (size_t j = 0; j < f->n_outputs && at > 0 && (size_t)at < n; j++)
                at += snprintf(why + at, n - (size_t)at, " %s", f->outputs[j]->name);
            return -1;
        }
        want[i] = 1;
        any = 1;
        p += len;
    }
    if (any && f->n_params + 2u * f->n_outputs > HIL_MAX_VALUES) {
        snprintf(why, n, "read_outputs: %zu parameters and twice %zu outputs do not fit one CONFIG "
                 "frame (%u values): leave read_outputs empty", f->n_params, f->n_outputs,
                 HIL_MAX_VALUES);
        return -1;
    }
    s->n_sent = 0;
    for (size_t i = 0; i < f->n_outputs; i++)
        if (!any || want[i]) s->sent[s->n_sent++] = (uint16_t)i;
    return 0;
}

/* all_outputs: send no choice of outputs (a target older than read_outputs refused it). */
static Ex config_as(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n,
                    int all_outputs) {
    const HilIface *f = iface();
    HilFrame req, rep;
    int err = 0;
    uint8_t sent[HIL_IFACE_MAX] = {0};
    memset(&req, 0, sizeof req);
    req.type = HIL_CONFIG;
    if (select_outputs(m, s, why, n) != 0) return EX_REFUSED;
    if (all_outputs)
        for (s->n_sent = 0; s->n_sent < f->n_outputs; s->n_sent++) s->sent[s->n_sent] = (uint16_t)s->n_sent;
    for (size_t j = 0; j < s->n_sent; j++) sent[s->sent[j]] = 1;
    for (size_t i = 0; i < f->n_params; i++) req.values[i] = hil_get_number(&m->v, f->params[i]);
    for (size_t i = 0; i < f->n_outputs; i++) {
        const FmuVarInfo *safe = fmu_var_find(HIL_VR_SAFE + f->outputs[i]->vr);
        req.values[f->n_params + i] = safe ? hil_get_number(&m->v, safe) : 0.0;
        if (!sent[i]) m->s.out[i] = req.values[f->n_params + i]; /* what it shows instead */
    }
    req.n_values = (uint16_t)(f->n_params + f->n_outputs);
    if (s->n_sent < f->n_outputs) { /* and which outputs the replies carry: 1 or 0 each */
        for (size_t i = 0; i < f->n_outputs; i++) req.values[req.n_values + i] = sent[i];
        req.n_values = (uint16_t)(req.n_values + f->n_outputs);
    }
    size_t at = 0;
    for (size_t i = 0; i < f->n_strings; i++) {
        const char *str = (const char *)&m->v + f->strings[i]->offset;
        size_t len = strlen(str) + 1;
        if (at + len > HIL_MAX_TEXT) {
            snprintf(why, n, "the String parameters are longer than %u bytes together",
                     HIL_MAX_TEXT);
            return EX_REFUSED;
        }
        memcpy(req.text + at, str, len);
        at += len;
    }
    req.text_len = (uint16_t)at;
    /* the target computes its quanta from these values as it reads them, so do we
     * (the parameters they use are fixed: a CONFIG again sends the same) */
    hil_iface_quanta(f, req.values, s->sent, s->n_sent, &s->q_in, &s->q_out);
    hil_iface_relations(f, s->sent, s->n_sent, &s->rel);
    Ex e = exchange(m, s, &req, &rep, deadline, resend, &err);
    if (e == EX_REFUSED && s->n_sent < f->n_outputs) { /* perhaps a target without the choice */
        e = config_as(m, s, deadline, resend, why, n, 1);
        if (e == EX_OK)
            snprintf(why, n, "the hil-target takes no choice of outputs (a target built before "
                     "read_outputs): every output crosses the link");
        return e;
    }
    if (e == EX_REFUSED)
        snprintf(why, n, "the hil-target refused the parameters: %.1024s", rep.text);
    else if (e != EX_OK) describe_failure(m, s, e, err, "the parameters (CONFIG)", why, n);
    else why[0] = '\0';
    return e;
}

static Ex config(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n) {
    return config_as(m, s, deadline, resend, why, n, 0);
}

static void keep_outputs(FmuModel *m, const Slot *s, const HilFrame *rep, const double *inputs,
                         double time) {
    const HilIface *f = iface();
    for (size_t j = 0; j < s->n_sent; j++) m->s.out[s->sent[j]] = rep->values[j];
    memcpy(m->s.cache_in, inputs, f->n_inputs * sizeof(double));
    m->s.cache_time = time;
    m->s.cache_valid = 1;
    m->s.have_out = 1;
    m->s.step_missed = 0;
    m->s.link_ok = 1;
    m->s.missed_consecutive = 0;
}

/* A request carrying the inputs: INIT, OUTPUTS or STEP; an OUTPUTS with
 * ahead asks the target to step from t by h after the outputs. */
typedef struct {
    uint8_t type;
    double t, h;
    int ahead;
    double ahead_t; /* the step ahead's start */
    int use_base; /* version 2: values relative to the base (the probes send them whole) */
    const double *inputs; /* NULL: the inputs now */
} Request;

/* The late exchange, answered, is the newest one both ends hold: the base (its history
 * the one its request was made on). */
static void adopt_late(Slot *s) {
    const HilIface *f = iface();
    LateExchange *l = &s->late;
    int depth = l->depth_b;
    hil_history_push(l->named ? l->in_b : NULL, l->hist_in_b, depth, f->n_inputs, s->hist_in,
                     &s->base_depth);
    hil_history_push(l->named ? l->out_b : NULL, l->hist_out_b, depth, s->n_sent, s->hist_out,
                     &depth);
    int stepped = l->type == HIL_STEP || (l->rep_flags & HIL_FLAG_AHEAD);
    s->base_seq = l->seq;
    memcpy(s->base_in, l->in, f->n_inputs * sizeof(double));
    memcpy(s->base_out, l->out, s->n_sent * sizeof(double));
    s->base_time = stepped ? (l->ahead ? l->ahead_t : l->t) + l->h : l->t;
    s->base_h = stepped ? l->h : 0.0;
    s->has_base = 1;
}

/* A missed exchange in version 2: if the one missed before it was answered late (during
 * this one), that one is the newest exchange both ends hold and becomes the base; this
 * one waits for its own late reply. Otherwise the base is kept once (the target keeps
 * two), then let go. */
static void missed_exchange(Slot *s, const Request *q, const HilFrame *req, const double *inputs) {
    const HilIface *f = iface();
    LateExchange now; /* this exchange, made on the base as it is before the adoption; on
                       * the stack (10 KB, the host's): instances may miss in threads at once */
    memset(&now, 0, sizeof now);
    now.valid = 1, now.replied = 0, now.seq = req->seq, now.type = q->type;
    now.ahead = q->ahead, now.t = q->t, now.h = q->h, now.ahead_t = q->ahead_t;
    memcpy(now.in, inputs, f->n_inputs * sizeof(double));
    now.named = req->base, now.depth_b = s->base_depth, now.seq_b = s->base_seq;
    now.time_b = s->base_time, now.h_b = s->base_h;
    memcpy(now.in_b, s->base_in, sizeof now.in_b);
    memcpy(now.out_b, s->base_out, sizeof now.out_b);
    memcpy(now.hist_in_b, s->hist_in, sizeof now.hist_in_b);
    memcpy(now.hist_out_b, s->hist_out, sizeof now.hist_out_b);
    if (s->late.valid && s->late.replied) adopt_late(s);
    else s->has_base = !s->base_missed && s->has_base;
    s->base_missed = 1; /* this request may have been made after the base */
    s->late = now;
}

/* The step the target made ahead in the exchange seq, from t by h on the inputs in: a doStep
 * that asks for exactly it takes it without an exchange (take_ahead). */
static void hold_ahead(Slot *s, uint32_t seq, uint8_t status, double t, double h,
                       const double *in, const char *text) {
    s->ahead = 1;
    s->ahead_seq = seq;
    s->ahead_status = status;
    s->ahead_t = t;
    s->ahead_h = h;
    memcpy(s->ahead_in, in, iface()->n_inputs * sizeof(double));
    snprintf(s->ahead_text, sizeof s->ahead_text, "%s", text);
}

/* A reply's message; a target started with --max-text 0 sends a warning without one. */
static const char *said(const char *text) {
    return text[0] ? text : "a warning without its message (a target started with --max-text 0 "
                            "prints it on its console)";
}

static Ex exchange_inputs(FmuModel *m, Slot *s, const Request *q, double deadline,
                          double resend, char *why, size_t n, FmuStatus *status) {
    const HilIface *f = iface();
    HilFrame req, rep;
    double inputs[HIL_IFACE_MAX];
    int err = 0;
    memset(&req, 0, sizeof req);
    req.type = q->type;
    req.time = q->t;
    req.h = q->h;
    req.base = q->use_base;
    if (q->type == HIL_STEP && m->v.pipelined) req.flags |= HIL_FLAG_PIPELINED;
    if (q->ahead) req.flags |= HIL_FLAG_AHEAD;
    req.ahead_t = q->ahead_t;
    if (q->inputs) memcpy(inputs, q->inputs, f->n_inputs * sizeof(double));
    else read_inputs(m, inputs);
    memcpy(req.values, inputs, f->n_inputs * sizeof(double));
    req.n_values = (uint16_t)f->n_inputs;
    const char *what = q->type == HIL_INIT ? "INIT" : q->type == HIL_STEP ? "STEP" : "OUTPUTS";
    Ex e = exchange(m, s, &req, &rep, deadline, resend, &err);
    *status = e == EX_OK || e == EX_REFUSED ? (FmuStatus)rep.status : FMU_ERROR;
    if (e == EX_MISSED && s->version >= 2) {
        missed_exchange(s, q, &req, inputs);
    } else {
        /* one lost reply: the target still holds this base (it keeps two); two: start again */
        s->has_base = e == EX_MISSED && !s->base_missed && s->has_base;
        s->base_missed = e == EX_MISSED;
        s->late.valid = 0;
    }
    if (e == EX_OK) {
        keep_outputs(m, s, &rep, inputs, q->type == HIL_STEP ? q->t + q->h : q->t);
        int stepped = q->type == HIL_STEP || (rep.flags & HIL_FLAG_AHEAD);
        if (s->version >= 2) { /* this exchange is the base of the next one */
            int named = req.base, depth = s->base_depth; /* its history: the base it was
                                                             made on, and that one's */
            hil_history_push(named ? s->base_in : NULL, s->hist_in, depth, f->n_inputs, s->hist_in,
                             &s->base_depth);
            hil_history_push(named ? s->base_out : NULL, s->hist_out, depth, s->n_sent, s->hist_out,
                             &depth);
            s->has_base = 1;
            s->base_seq = req.seq;
            memcpy(s->base_in, inputs, f->n_inputs * sizeof(double));
            memcpy(s->base_out, rep.values, s->n_sent * sizeof(double));
            s->base_time = stepped ? (q->ahead ? q->ahead_t : q->t) + q->h : q->t;
            s->base_h = stepped ? q->h : 0.0;
        }
        if (q->ahead) s->never_ahead = !(rep.flags & HIL_FLAG_AHEAD);
        if (q->ahead && (rep.flags & HIL_FLAG_AHEAD))
            hold_ahead(s, req.seq, rep.ahead_status, q->ahead_t, q->h, inputs, rep.text);
        if (rep.flags & HIL_FLAG_WATCHDOG) {
            snprintf(why, n,
                     "the hil-target's watchdog tripped before this %s (no frame for "
                     "longer than its timeout): its actuators were at their safe values",
                     what);
            if (*status < FMU_WARNING) *status = FMU_WARNING;
        } else if (rep.status == FMU_WARNING) snprintf(why, n, "hil-target: %.1024s", said(rep.text));
        else why[0] = '\0';
    } else if (e == EX_REFUSED) {
        snprintf(why, n, "hil-target (%s at t = %.17g): %.1024s", what, q->t, rep.text);
    } else {
        describe_failure(m, s, e, err, what, why, n);
    }
    if (e == EX_NO_SESSION || e == EX_DOWN) m->s.need_sync = 1;
    return e;
}

static Ex with_inputs(FmuModel *m, Slot *s, uint8_t type, double t, double h, double deadline,
                      double resend, char *why, size_t n, FmuStatus *status) {
    Request q = {type, t, h, 0, 0.0, 1, NULL};
    return exchange_inputs(m, s, &q, deadline, resend, why, n, status);
}

/* A missing reply: count it and apply the policy. */
static FmuStatus missed(FmuInstance *fi, FmuModel *m, const char *why) {
    m->s.missed_total++;
    m->s.missed_consecutive++;
    m->s.link_ok = 0;
    m->s.step_missed = 1;
    show_diagnostics(m);
    if (m->v.on_miss == HilPolicy_error && m->s.missed_consecutive >= m->v.max_missed) {
        fmu_error(fi,
                  "%s; that is %d consecutive misses (max_missed = %d, on_miss = error, "
                  "deadline %g s; missed %d, corrupt %d, stale %d in all)",
                  why, (int)m->s.missed_consecutive, (int)m->v.max_missed, m->v.deadline,
                  (int)m->s.missed_total, (int)m->s.corrupt_total, (int)m->s.stale_total);
        return FMU_ERROR;
    }
    fmu_warning(fi, "%s; on_miss = %s: %s (missed %d in a row, %d in all)", why,
                policy_name(m->v.on_miss),
                m->v.on_miss == HilPolicy_safe ? "outputs at their safe values"
                                               : "outputs hold the last valid reply",
                (int)m->s.missed_consecutive, (int)m->s.missed_total);
    return FMU_WARNING;
}

static Slot *ready_slot(FmuInstance *fi, FmuModel *m) {
    Slot *s = slot_of(m, 1);
    if (!s)
        fmu_error(fi, "more than %d HIL proxy instances in this process: free some first", N_SLOTS);
    return s;
}

/* ---- hooks -------------------------------------------------------------- */

void model_free(FmuModel *m) { slot_release(m); }

void model_reset(FmuModel *m) {
    slot_release(m); /* also the link of an earlier instance at this address */
    memset(&m->s, 0, sizeof m->s);
}

static FmuStatus check_link_parameters(FmuInstance *fi, const FmuModel *m) {
    const char *why = NULL;
    if (iface()->hash == 0) why = "the controller's interface cannot cross the link";
    else if (!(m->v.deadline > 0.0 && m->v.deadline <= 10.0))
        why = "'deadline' must be in (0, 10] s";
    else if (!(m->v.setup_timeout > 0.0 && m->v.setup_timeout <= 600.0))
        why = "'setup_timeout' must be in (0, 600] s";
    else if (m->v.transport == HilTransport_udp && m->v.host[0] == '\0')
        why = "'host' is empty: give the target's address, e.g. 127.0.0.1";
    else if (m->v.transport == HilTransport_serial && m->v.device[0] == '\0')
        why = "'device' is empty: give the serial port, e.g. /dev/ttyACM0";
    else if (m->v.transport == HilTransport_serial && !hil_baud_supported((int)m->v.baud))
        why = "'baud' must be one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600";
    if (!why) return FMU_OK;
    fmu_error(fi,
              "bad parameter: %s (deadline = %g, setup_timeout = %g, host = '%s', port = %d, "
              "device = '%s', baud = %d)",
              why, m->v.deadline, m->v.setup_timeout, m->v.host, (int)m->v.port, m->v.device,
              (int)m->v.baud);
    return FMU_ERROR;
}

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    char why[1600];
    if (check_link_parameters(fi, m) != FMU_OK) return FMU_ERROR;
    Slot *s = ready_slot(fi, m);
    if (!s) return FMU_ERROR;
    double budget = m->s.stepping ? m->v.deadline : m->v.setup_timeout;
    double resend = m->s.stepping ? 0.0 : SETUP_RESEND;
    double deadline = now_s() + budget;
    if (open_link(m, s, why, sizeof why) != 0) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (!s->session && hello(m, s, deadline, resend, why, sizeof why) != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (config(m, s, deadline, resend, why, sizeof why) != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (why[0]) fmu_warning(fi, "%s", why);
    m->s.cache_valid = 0;
    return FMU_OK;
}

static const int BAUDS[] = {9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600};

/* The round trip of a step's exchange, measured before the first step (the
 * best of PROBES OUTPUTS exchanges, which carry what a STEP carries): a line
 * too slow for the deadline is an error now, not a miss at every step. */
#define PROBES 5
static int probe_link(FmuInstance *fi, FmuModel *m, Slot *s, double t0) {
    const HilIface *f = iface();
    char why[1600];
    FmuStatus st;
    double best = INFINITY, bytes = INFINITY;
    /* whole frames (no base) of the values at t0: a step after two lost replies, when its
     * values encode as these do (values that all move at once can take more) */
    Request q = {HIL_OUTPUTS, t0, 0.0, 0, 0.0, 0, NULL};
    (void)f;
    for (int i = 0; i < PROBES; i++) {
        uint64_t before = s->link.wire_bytes;
        if (exchange_inputs(m, s, &q, now_s() + m->v.setup_timeout, SETUP_RESEND, why, sizeof why,
                            &st) != EX_OK) {
            fmu_error(fi, "%s", why);
            return -1;
        }
        best = fmin(best, m->s.rtt);
        bytes = fmin(bytes, (double)(s->link.wire_bytes - before));
    }
    m->s.probe_rtt = best;
    if (best <= m->v.deadline) return 0;
    if (!s->link.serial) {
        fmu_error(fi,
                  "the link to the hil-target at %.300s is too slow for the step: a round trip "
                  "takes %.2f ms (best of %d), more than the deadline of %.2f ms; every step would "
                  "miss its reply: use a faster link or a longer 'deadline'",
                  s->link.where, best * 1e3, PROBES, m->v.deadline * 1e3);
        return -1;
    }
    double wire = bytes * 10.0 / (double)m->v.baud, compute = fmax(0.0, best - wire);
    int needed = 0;
    for (size_t i = 0; i < sizeof BAUDS / sizeof *BAUDS && !needed; i++)
        if (compute + bytes * 10.0 / BAUDS[i] <= m->v.deadline) needed = BAUDS[i];
    char advice[200];
    if (compute < m->v.deadline)
        snprintf(advice, sizeof advice, "at least %.0f baud (%s%d), or a longer 'deadline'",
                 ceil(bytes * 10.0 / (m->v.deadline - compute)),
                 needed ? "the standard rate " : "none of the standard rates suffices: ",
                 needed ? needed : BAUDS[sizeof BAUDS / sizeof *BAUDS - 1]);
    else
        snprintf(advice, sizeof advice,
                 "no baud rate: the target alone takes %.2f ms; a longer 'deadline'", compute * 1e3);
    fmu_error(fi,
              "the serial line %.300s is too slow for the step: a round trip takes %.2f ms (best "
              "of %d), more than the deadline of %.2f ms; its frames are %.0f bytes, %.2f ms on "
              "the wire at %d baud 8N1; it needs %s",
              s->link.where, best * 1e3, PROBES, m->v.deadline * 1e3, bytes, wire * 1e3,
              (int)m->v.baud, advice);
    return -1;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    char why[1600];
    FmuStatus status;
    Slot *s = slot_of(m, 0);
    if (!s || !s->session) {
        fmu_error(fi, "initialize: no session with the hil-target (model_check failed)");
        return FMU_ERROR;
    }
    Ex e = with_inputs(m, s, HIL_INIT, t0, 0.0, now_s() + m->v.setup_timeout, SETUP_RESEND, why,
                       sizeof why, &status);
    if (e != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (why[0]) fmu_log(fi, status == FMU_WARNING ? FMU_WARNING : FMU_OK, "logEvents", "%s", why);
    if (probe_link(fi, m, s, t0) != 0) return FMU_ERROR;
    s->t0 = t0;
    s->n_steps = 0;
    m->s.need_sync = 0;
    return status;
}

/* Also called where a step fails: after an Error the glue computes no outputs,
 * and the counters must still say what happened. */
static void show_diagnostics(FmuModel *m) {
    m->v.link_ok = m->s.link_ok != 0;
    m->v.rtt = m->s.rtt;
    m->v.missed_total = m->s.missed_total;
    m->v.missed_consecutive = m->s.missed_consecutive;
    m->v.corrupt_total = m->s.corrupt_total;
    m->v.stale_total = m->s.stale_total;
    m->v.resync_total = m->s.resync_total;
    m->v.auth_failed_total = m->s.auth_failed_total;
    m->v.wire_bytes_total = m->s.wire_bytes;
}

static void present(FmuModel *m) {
    const HilIface *f = iface();
    int safe = m->s.step_missed && m->v.on_miss == HilPolicy_safe;
    for (size_t i = 0; i < f->n_outputs; i++) {
        const FmuVarInfo *out = f->outputs[i];
        const FmuVarInfo *sv = fmu_var_find(HIL_VR_SAFE + out->vr);
        double x = safe && sv ? hil_get_number(&m->v, sv) : m->s.out[i];
        hil_set_number(&m->v, out, x); /* checked when the reply came */
    }
    show_diagnostics(m);
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuStatus status = FMU_OK;
    double inputs[HIL_IFACE_MAX];
    read_inputs(m, inputs);
    int fresh = m->s.cache_valid && memcmp(&t, &m->s.cache_time, sizeof t) == 0 &&
                (!m->v.hil_feedthrough || (m->v.pipelined && m->s.stepping) ||
                 same_feedthrough(m, inputs, m->s.cache_in));
    if (!m->s.step_missed && !fresh) {
        char why[1600];
        Slot *s = slot_of(m, 0);
        double budget = m->s.stepping ? m->v.deadline : m->v.setup_timeout;
        Ex e = EX_DOWN;
        if (s && s->open && s->session && !m->s.need_sync) {
            /* stepping in version 2: the next step ahead, on the step size of the last */
            int ahead = s->version >= 2 && m->s.stepping && !m->v.pipelined && s->last_h > 0.0;
            double next = s->product_grid ? s->t0 + (double)s->n_steps * s->last_h
                                          : s->last_t + s->last_h;
            Request q = {HIL_OUTPUTS, t, ahead ? s->last_h : 0.0, ahead, next, 1, NULL};
            e = exchange_inputs(m, s, &q, now_s() + budget, m->s.stepping ? 0.0 : SETUP_RESEND,
                                why, sizeof why, &status);
        } else snprintf(why, sizeof why, "no session with the hil-target to compute the outputs");
        if (e == EX_REFUSED || (e != EX_OK && !m->s.stepping)) {
            fmu_error(fi, "%s", why);
            return FMU_ERROR;
        }
        if (e != EX_OK) status = missed(fi, m, why);
        else if (why[0]) fmu_log(fi, status, status ? "logStatusWarning" : "logEvents", "%s", why);
    }
    present(m);
    return status;
}

static int resync(FmuModel *m, Slot *s, double t, double deadline, char *why, size_t n) {
    FmuStatus status;
    if (open_link(m, s, why, n) != 0) return -1;
    s->session = 0;
    if (hello(m, s, deadline, 0.0, why, n) != EX_OK) return -1;
    if (config(m, s, deadline, 0.0, why, n) != EX_OK) return -1;
    if (with_inputs(m, s, HIL_INIT, t, 0.0, deadline, 0.0, why, n, &status) != EX_OK) return -1;
    m->s.need_sync = 0;
    m->s.resync_total++;
    return 0;
}

/* The step the target made ahead, if it is this one: same time, step size and
 * inputs. The next request tells the target to keep it. */
static int take_ahead(FmuInstance *fi, FmuModel *m, Slot *s, double t, double h,
                      FmuStatus *status) {
    double inputs[HIL_IFACE_MAX];
    read_inputs(m, inputs);
    if (!s->ahead || !s->open || !s->session || m->s.need_sync ||
        memcmp(&t, &s->ahead_t, sizeof t) != 0 || memcmp(&h, &s->ahead_h, sizeof h) != 0 ||
        !same_bits(inputs, s->ahead_in, iface()->n_inputs))
        return 0;
    s->ahead = 0;
    s->keep = 1;
    s->keep_seq = (uint8_t)s->ahead_seq;
    m->s.cache_valid = 0; /* the outputs after it are not known yet */
    m->s.step_missed = 0;
    *status = (FmuStatus)s->ahead_status;
    if (*status != FMU_OK)
        fmu_log(fi, *status, *status == FMU_WARNING || *status == FMU_DISCARD ? "logStatusWarning"
                                                                              : "logStatusError",
                "hil-target (STEP at t = %.17g): %.1024s", t, said(s->ahead_text));
    return 1;
}

/* A doStep after an OUTPUTS exchange with a step ahead that missed its deadline, from that
 * step's time, by its h, on its inputs (Gauss-Seidel order): the reply is most often still
 * on the line, and brings the step. Waiting for it keeps the step one exchange; a STEP
 * instead adds a second exchange's bytes to the step, and on a slow line makes the next
 * reply late as well. The wait ends at half the step's deadline, or at a corrupt frame (the
 * reply, damaged, most likely): the STEP is then made in the time left, as for a reply
 * that was lost. Not with a target that never steps ahead (the rig firmware), nor after a
 * missed STEP (Jacobi order): there the next STEP goes at once, since holding it back makes
 * its own reply later (measured: more misses, not fewer). */
static void await_late(FmuModel *m, Slot *s, double t, double h, double until) {
    LateExchange *l = &s->late;
    if (s->version < 2 || !l->valid || l->replied || l->seq != s->seq || l->type != HIL_OUTPUTS ||
        !l->ahead || s->never_ahead || !s->open || !s->session || m->s.need_sync ||
        memcmp(&t, &l->ahead_t, sizeof t) != 0 || memcmp(&h, &l->h, sizeof h) != 0)
        return;
    double inputs[HIL_IFACE_MAX];
    read_inputs(m, inputs);
    if (!same_bits(inputs, l->in, iface()->n_inputs)) return;
    s->link.tx_base = no_base(&s->q_in); /* nothing is sent */
    s->link.rx_base[0] = late_rx_base(s);
    uint64_t before = s->link.wire_bytes;
    while (!l->replied) {
        HilFrame rep;
        HilDecode bad;
        HilRecv r = hil_link_recv(&s->link, &rep, until, &bad);
        if (r == HIL_RECV_FRAME) {
            late_reply(s, &rep);
            m->s.stale_total++; /* late for its own exchange, or older still */
            continue;
        }
        int corrupt = r == HIL_RECV_BAD && count_bad(m, bad);
        if (r == HIL_RECV_ERROR || corrupt || now_s() >= until) break;
    }
    m->s.wire_bytes += (double)(s->link.wire_bytes - before);
    if (!l->replied) return;
    adopt_late(s);
    s->base_missed = 0;
    l->valid = 0;
    if (l->rep_flags & HIL_FLAG_AHEAD) /* else a target that never steps ahead */
        hold_ahead(s, l->seq, l->ahead_status, l->ahead_t, l->h, l->in, l->ahead_text);
}

static FmuStatus step_once(FmuInstance *fi, FmuModel *m, double t, double h);

/* The diagnostics are held outputs (model.toml `held`): read without an exchange, so
 * they are brought up to date whenever the link's counters or its state change. */
FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    FmuStatus status = step_once(fi, m, t, h);
    show_diagnostics(m);
    return status;
}

static FmuStatus step_once(FmuInstance *fi, FmuModel *m, double t, double h) {
    char why[1600];
    FmuStatus status;
    double deadline = now_s() + m->v.deadline;
    m->s.stepping = 1;
    Slot *s = ready_slot(fi, m);
    if (!s) return FMU_ERROR;
    if (s->n_steps > 0) /* which grid the master's times follow */
        s->product_grid = memcmp(&t, &(double){s->t0 + (double)s->n_steps * h}, sizeof t) == 0;
    s->last_t = t;
    s->last_h = h;
    s->n_steps++;
    await_late(m, s, t, h, deadline - 0.5 * m->v.deadline); /* after a missed step ahead */
    if (take_ahead(fi, m, s, t, h, &status)) return status;
    if ((m->s.need_sync || !s->open || !s->session) &&
        resync(m, s, t, deadline, why, sizeof why) != 0)
        return missed(fi, m, why);
    Ex e = with_inputs(m, s, HIL_STEP, t, h, deadline, 0.0, why, sizeof why, &status);
    if (e == EX_REFUSED) {
        fmu_log(fi, status, status == FMU_DISCARD ? "logStatusWarning" : "logStatusError", "%s",
                why);
        return status;
    }
    if (e != EX_OK) {
        if (e == EX_DOWN && s->link.serial) hil_link_close(&s->link), s->open = 0;
        return missed(fi, m, why);
    }
    if (why[0]) fmu_log(fi, status, status ? "logStatusWarning" : "logEvents", "%s", why);
    return status;
}
