/* requests.c - the generic HIL proxy's requests that carry the inputs (INIT, OUTPUTS,
 * STEP), and what each leaves: the outputs, the base of the next request (version 2
 * on), the step the target made ahead (PROTOCOL.md, "Bases" and "Steps ahead"). */
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <string.h>

#include "proxy.h"

static void keep_outputs(FmuModel *m, const Slot *s, const HilFrame *rep, const double *inputs,
                         double time) {
    const HilIface *f = proxy_iface();
    for (size_t j = 0; j < s->n_sent; j++) m->s.out[s->sent[j]] = rep->values[j];
    memcpy(m->s.cache_in, inputs, f->n_inputs * sizeof(double));
    m->s.cache_time = time;
    m->s.cache_valid = 1;
    m->s.have_out = 1;
    m->s.step_missed = 0;
    m->s.link_ok = 1;
    m->s.missed_consecutive = 0;
}

/* The late exchange, answered, is the newest one both ends hold: the base (its history
 * the one its request was made on). */
void proxy_adopt_late(Slot *s) {
    const HilIface *f = proxy_iface();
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
    const HilIface *f = proxy_iface();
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
    if (s->late.valid && s->late.replied) proxy_adopt_late(s);
    else s->has_base = !s->base_missed && s->has_base;
    s->base_missed = 1; /* this request may have been made after the base */
    s->late = now;
}

/* The step the target made ahead in the exchange seq, from t by h on the inputs in: a doStep
 * that asks for exactly it takes it without an exchange (take_ahead). */
void proxy_hold_ahead(Slot *s, uint32_t seq, uint8_t status, double t, double h,
                      const double *in, const char *text) {
    s->ahead = 1;
    s->ahead_seq = seq;
    s->ahead_status = status;
    s->ahead_t = t;
    s->ahead_h = h;
    memcpy(s->ahead_in, in, proxy_iface()->n_inputs * sizeof(double));
    snprintf(s->ahead_text, sizeof s->ahead_text, "%s", text);
}

/* A reply's message; a target started with --max-text 0 sends a warning without one. */
const char *proxy_said(const char *text) {
    return text[0] ? text : "a warning without its message (a target started with --max-text 0 "
                            "prints it on its console)";
}

Ex proxy_exchange_inputs(FmuModel *m, Slot *s, const Request *q, double deadline,
                         double resend, char *why, size_t n, FmuStatus *status) {
    const HilIface *f = proxy_iface();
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
    else proxy_read_inputs(m, inputs);
    memcpy(req.values, inputs, f->n_inputs * sizeof(double));
    req.n_values = (uint16_t)f->n_inputs;
    const char *what = q->type == HIL_INIT ? "INIT" : q->type == HIL_STEP ? "STEP" : "OUTPUTS";
    Ex e = proxy_exchange(m, s, &req, &rep, deadline, resend, &err);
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
            proxy_hold_ahead(s, req.seq, rep.ahead_status, q->ahead_t, q->h, inputs, rep.text);
        if (rep.flags & HIL_FLAG_WATCHDOG) {
            snprintf(why, n,
                     "the hil-target's watchdog tripped before this %s (no frame for "
                     "longer than its timeout): its actuators were at their safe values",
                     what);
            if (*status < FMU_WARNING) *status = FMU_WARNING;
        } else if (rep.status == FMU_WARNING) snprintf(why, n, "hil-target: %.1024s", proxy_said(rep.text));
        else why[0] = '\0';
    } else if (e == EX_REFUSED) {
        snprintf(why, n, "hil-target (%s at t = %.17g): %.1024s", what, q->t, rep.text);
    } else {
        proxy_describe_failure(m, s, e, err, what, why, n);
    }
    if (e == EX_NO_SESSION || e == EX_DOWN) m->s.need_sync = 1;
    return e;
}

Ex proxy_with_inputs(FmuModel *m, Slot *s, uint8_t type, double t, double h, double deadline,
                     double resend, char *why, size_t n, FmuStatus *status) {
    Request q = {type, t, h, 0, 0.0, 1, NULL};
    return proxy_exchange_inputs(m, s, &q, deadline, resend, why, n, status);
}
