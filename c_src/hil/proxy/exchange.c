/* exchange.c - the generic HIL proxy's exchanges: one request and its reply on the
 * link, within a deadline; a reply to the last missed exchange, come late, is kept
 * (PROTOCOL.md, "Late replies"). */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "proxy.h"

const HilIface *proxy_iface(void) {
    static HilIface f;
    static int loaded = 0;
    const char *why;
    if (!loaded && hil_iface_load(&f, &why) == 0) loaded = 1; /* build_hil.py checked it */
    return &f;
}

void proxy_read_inputs(const FmuModel *m, double *x) {
    const HilIface *f = proxy_iface();
    for (size_t i = 0; i < f->n_inputs; i++) x[i] = hil_get_number(&m->v, f->inputs[i]);
}

/* A reply that passed its CRC can still carry values its outputs cannot take. */
static int reply_values_ok(const Slot *s, const HilFrame *req, const HilFrame *rep) {
    const HilIface *f = proxy_iface();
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
 * once the exchange in progress is over (proxy_exchange_inputs). */
void proxy_late_reply(Slot *s, const HilFrame *rep) {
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
HilBase proxy_no_base(const HilQuanta *q) {
    return (HilBase){NULL, 0, 0.0, 0.0, 0, NULL, q, {NULL, NULL, NULL}, 0, NULL, NULL};
}

/* A frame that did not decode, counted by what it was. Returns 1 when it was damaged. */
int proxy_count_bad(FmuModel *m, HilDecode bad) {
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
HilBase proxy_late_rx_base(Slot *s) {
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

/* One exchange, its bytes on the wire counted (wire_bytes_total). */
Ex proxy_exchange(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                  double resend, int *err) {
    uint64_t before = s->link.wire_bytes;
    Ex e = exchange_once(m, s, req, rep, deadline, resend, err);
    m->s.wire_bytes += (double)(s->link.wire_bytes - before);
    proxy_show_diagnostics(m);
    return e;
}

/* One request and its reply. resend > 0 repeats the request (same sequence
 * number: the target answers a repeat from its cache) until the deadline. */
static Ex exchange_once(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                        double resend, int *err) {
    uint8_t bytes[HIL_MAX_FRAME];
    const HilIface *f = proxy_iface();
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
    s->link.tx_base = req->base ? in : proxy_no_base(&s->q_in);
    s->link.rx_base[0] = req->base ? out : proxy_no_base(&s->q_out);
    s->link.rx_base[0].answers = req->seq;
    const LateExchange *l = &s->late;
    if (l->valid && l->named && req->type != HIL_HELLO) { /* a late reply decodes on its base */
        s->link.rx_base[1] = proxy_late_rx_base(s);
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
                proxy_late_reply(s, rep);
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
            proxy_count_bad(m, bad);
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
