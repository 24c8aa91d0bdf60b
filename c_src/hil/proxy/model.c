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
 * dropped. Missing replies are handled by the policy 'on_miss'.
 * The hooks are here; the link's setup, its exchanges and the requests that
 * carry inputs are in session.c, exchange.c and requests.c (proxy.h). */
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <string.h>

#include "proxy.h"

#define N_SLOTS 128

static Slot slots[N_SLOTS];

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

static const char *policy_name(int32_t p) {
    return p == HilPolicy_hold ? "hold" : p == HilPolicy_safe ? "safe" : "error";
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
    const HilIface *f = proxy_iface();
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

/* A missing reply: count it and apply the policy. */
static FmuStatus missed(FmuInstance *fi, FmuModel *m, const char *why) {
    m->s.missed_total++;
    m->s.missed_consecutive++;
    m->s.link_ok = 0;
    m->s.step_missed = 1;
    proxy_show_diagnostics(m);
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

FmuStatus model_check(FmuInstance *fi, FmuModel *m) {
    char why[1600];
    if (proxy_check_link_parameters(fi, m) != FMU_OK) return FMU_ERROR;
    Slot *s = ready_slot(fi, m);
    if (!s) return FMU_ERROR;
    double budget = m->s.stepping ? m->v.deadline : m->v.setup_timeout;
    double resend = m->s.stepping ? 0.0 : SETUP_RESEND;
    double deadline = now_s() + budget;
    if (proxy_open_link(m, s, why, sizeof why) != 0) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (!s->session && proxy_hello(m, s, deadline, resend, why, sizeof why) != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (proxy_config(m, s, deadline, resend, why, sizeof why) != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (why[0]) fmu_warning(fi, "%s", why);
    m->s.cache_valid = 0;
    return FMU_OK;
}

FmuStatus model_initialize(FmuInstance *fi, FmuModel *m, double t0) {
    char why[1600];
    FmuStatus status;
    Slot *s = slot_of(m, 0);
    if (!s || !s->session) {
        fmu_error(fi, "initialize: no session with the hil-target (model_check failed)");
        return FMU_ERROR;
    }
    Ex e = proxy_with_inputs(m, s, HIL_INIT, t0, 0.0, now_s() + m->v.setup_timeout,
                             SETUP_RESEND, why, sizeof why, &status);
    if (e != EX_OK) {
        fmu_error(fi, "%s", why);
        return FMU_ERROR;
    }
    if (why[0]) fmu_log(fi, status == FMU_WARNING ? FMU_WARNING : FMU_OK, "logEvents", "%s", why);
    int probed = proxy_probe_link(fi, m, s, t0);
    if (probed < 0) return FMU_ERROR;
    if (probed && status < FMU_WARNING) status = FMU_WARNING;
    s->t0 = t0;
    s->n_steps = 0;
    m->s.need_sync = 0;
    return status;
}

/* Also called where a step fails: after an Error the glue computes no outputs,
 * and the counters must still say what happened. */
void proxy_show_diagnostics(FmuModel *m) {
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
    const HilIface *f = proxy_iface();
    int safe = m->s.step_missed && m->v.on_miss == HilPolicy_safe;
    for (size_t i = 0; i < f->n_outputs; i++) {
        const FmuVarInfo *out = f->outputs[i];
        const FmuVarInfo *sv = fmu_var_find(HIL_VR_SAFE + out->vr);
        double x = safe && sv ? hil_get_number(&m->v, sv) : m->s.out[i];
        hil_set_number(&m->v, out, x); /* checked when the reply came */
    }
    proxy_show_diagnostics(m);
}

FmuStatus model_outputs(FmuInstance *fi, FmuModel *m, double t) {
    FmuStatus status = FMU_OK;
    double inputs[HIL_IFACE_MAX];
    proxy_read_inputs(m, inputs);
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
            e = proxy_exchange_inputs(m, s, &q, now_s() + budget,
                                      m->s.stepping ? 0.0 : SETUP_RESEND, why, sizeof why,
                                      &status);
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

/* The step the target made ahead, if it is this one: same time, step size and
 * inputs. The next request tells the target to keep it. */
static int take_ahead(FmuInstance *fi, FmuModel *m, Slot *s, double t, double h,
                      FmuStatus *status) {
    double inputs[HIL_IFACE_MAX];
    proxy_read_inputs(m, inputs);
    if (!s->ahead || !s->open || !s->session || m->s.need_sync ||
        memcmp(&t, &s->ahead_t, sizeof t) != 0 || memcmp(&h, &s->ahead_h, sizeof h) != 0 ||
        !same_bits(inputs, s->ahead_in, proxy_iface()->n_inputs))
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
                "hil-target (STEP at t = %.17g): %.1024s", t, proxy_said(s->ahead_text));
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
    proxy_read_inputs(m, inputs);
    if (!same_bits(inputs, l->in, proxy_iface()->n_inputs)) return;
    s->link.tx_base = proxy_no_base(&s->q_in); /* nothing is sent */
    s->link.rx_base[0] = proxy_late_rx_base(s);
    uint64_t before = s->link.wire_bytes;
    while (!l->replied) {
        HilFrame rep;
        HilDecode bad;
        HilRecv r = hil_link_recv(&s->link, &rep, until, &bad);
        if (r == HIL_RECV_FRAME) {
            proxy_late_reply(s, &rep);
            m->s.stale_total++; /* late for its own exchange, or older still */
            continue;
        }
        int corrupt = r == HIL_RECV_BAD && proxy_count_bad(m, bad);
        if (r == HIL_RECV_ERROR || corrupt || now_s() >= until) break;
    }
    m->s.wire_bytes += (double)(s->link.wire_bytes - before);
    if (!l->replied) return;
    proxy_adopt_late(s);
    s->base_missed = 0;
    l->valid = 0;
    if (l->rep_flags & HIL_FLAG_AHEAD) /* else a target that never steps ahead */
        proxy_hold_ahead(s, l->seq, l->ahead_status, l->ahead_t, l->h, l->in, l->ahead_text);
}

static FmuStatus step_once(FmuInstance *fi, FmuModel *m, double t, double h);

/* The diagnostics are held outputs (model.toml `held`): read without an exchange, so
 * they are brought up to date whenever the link's counters or its state change. */
FmuStatus model_step(FmuInstance *fi, FmuModel *m, double t, double h) {
    FmuStatus status = step_once(fi, m, t, h);
    proxy_show_diagnostics(m);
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
        proxy_resync(m, s, t, deadline, why, sizeof why) != 0)
        return missed(fi, m, why);
    Ex e = proxy_with_inputs(m, s, HIL_STEP, t, h, deadline, 0.0, why, sizeof why, &status);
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
