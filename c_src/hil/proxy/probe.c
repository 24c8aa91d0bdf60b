/* probe.c - the generic HIL proxy's link probes at initialization: what a step's exchange
 * takes on this link, measured before the first step. A line too slow for the deadline is
 * an error then, not a miss at every step; a serial line on which only the steps whose
 * values all move at once overrun (a loop's first steps from rest) is a warning. */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "proxy.h"

static const int BAUDS[] = {9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600};
#define N_BAUDS (sizeof BAUDS / sizeof *BAUDS)

/* The lowest standard rate at which bytes fit the deadline beside the target's compute
 * time, or 0. */
static int rate_for(double bytes, double compute, double deadline) {
    for (size_t i = 0; i < N_BAUDS; i++)
        if (compute + bytes * 10.0 / BAUDS[i] <= deadline) return BAUDS[i];
    return 0;
}

/* On the wire: COBS and the delimiter around a frame of n bytes (0: not encoded). */
static double serial_bytes(const uint8_t *frame, size_t n) {
    uint8_t cobs[HIL_MAX_COBS];
    return n ? (double)hil_cobs_encode(frame, n, cobs, sizeof cobs) + 1.0 : 0.0;
}

/* Bytes on the wire of an exchange in which every value moves and nothing predicts it: an
 * OUTPUTS request that asks for the step ahead, on a base of its time and step, and its
 * reply, each value with all of its 8 bytes, the outputs the model defines from the inputs
 * (version 4) excepted. So go a loop's first steps from rest, when the history of each value
 * is short and the values grow by orders of magnitude. Encoded here, not sent: the probes
 * send the values at t0, and there most of a loop's values are 0 (a byte each). */
static double moving_exchange_bytes(const Slot *s) {
    const HilIface *f = proxy_iface();
    HilFrame req, rep;
    uint8_t frame[HIL_MAX_FRAME];
    double in_b[HIL_IFACE_MAX], out_b[HIL_IFACE_MAX];
    const double t = 1.0, h = 0.012;
    memset(&req, 0, sizeof req);
    memset(&rep, 0, sizeof rep);
    /* a value of the base and its move: another sign and exponent, a mantissa of noise */
    for (size_t i = 0; i < f->n_inputs; i++) {
        in_b[i] = 0.1 + 0.7310585786300049 * (double)(i + 1);
        req.values[i] = -1.0e3 * in_b[i] - 0.3183098861837907;
    }
    for (size_t j = 0; j < s->n_sent; j++) {
        out_b[j] = 0.2 + 0.5772156649015329 * (double)(j + 1);
        rep.values[j] = -1.0e3 * out_b[j] - 0.3183098861837907;
    }
    for (size_t k = 0; k < s->rel.n; k++) {
        double a = req.values[s->rel.a[k]];
        rep.values[s->rel.at[k]] = s->rel.b[k] == HIL_NO_INPUT ? a : a - req.values[s->rel.b[k]];
    }
    HilBase in = {in_b, f->n_inputs, t, h, 1u, NULL, &s->q_in, {NULL}, 0, NULL, NULL};
    HilBase out = {out_b, s->n_sent, t, h, 1u, NULL, &s->q_out, {NULL}, 0, &s->rel, req.values};
    req.type = HIL_OUTPUTS, req.version = (uint8_t)s->version, req.base = 1;
    req.session = s->session, req.seq = 2u, req.time = t, req.h = h, req.ahead_t = t;
    req.flags = HIL_FLAG_AHEAD, req.n_values = (uint16_t)f->n_inputs;
    rep.type = HIL_REPLY, rep.version = (uint8_t)s->version, rep.base = 1;
    rep.session = s->session, rep.seq = 2u, rep.flags = HIL_FLAG_HAS_OUTPUTS | HIL_FLAG_AHEAD;
    rep.n_values = (uint16_t)s->n_sent;
    double bytes = serial_bytes(frame, hil_encode_any(&req, &in, &s->link.key, frame, sizeof frame));
    return bytes + serial_bytes(frame, hil_encode_any(&rep, &out, &s->link.key, frame, sizeof frame));
}

/* A serial line whose probes fit the deadline but whose steps of moving values do not: said
 * now, once a session (the glue initializes twice: at a read in Initialization Mode and at
 * its end), with the rate that fits them. Returns 1 when it warned. */
static int warn_moving_steps(FmuInstance *fi, const FmuModel *m, Slot *s, double compute) {
    if (!s->link.serial || s->version < 2 || s->warned_moving) return 0; /* version 1: whole */
    double bytes = moving_exchange_bytes(s), wire = bytes * 10.0 / (double)m->v.baud;
    if (compute + wire <= m->v.deadline) return 0;
    int fits = rate_for(bytes, compute, m->v.deadline);
    char rate[80] = "none of the standard rates";
    if (fits) snprintf(rate, sizeof rate, "%d baud", fits);
    fmu_warning(fi,
                "the serial line %.300s is slow for the steps whose values all move at once "
                "(the first steps of a loop from rest): such a step's exchange takes up to %.0f "
                "bytes, %.2f ms on the wire at %d baud 8N1, with the target's %.2f ms more than "
                "the deadline of %.2f ms, and its reply may miss; %s fits them",
                s->link.where, bytes, wire * 1e3, (int)m->v.baud, compute * 1e3,
                m->v.deadline * 1e3, rate);
    s->warned_moving = 1;
    return 1;
}

/* The best of PROBES OUTPUTS exchanges, which carry what a STEP carries. Returns 0, 1 when
 * it warned (warn_moving_steps), -1 on an error (logged). */
#define PROBES 5
int proxy_probe_link(FmuInstance *fi, FmuModel *m, Slot *s, double t0) {
    char why[1600];
    FmuStatus st;
    double best = INFINITY, bytes = INFINITY;
    /* whole frames (no base) of the values at t0: a step after two lost replies, when its
     * values encode as these do (values that all move at once can take more) */
    Request q = {HIL_OUTPUTS, t0, 0.0, 0, 0.0, 0, NULL};
    for (int i = 0; i < PROBES; i++) {
        uint64_t before = s->link.wire_bytes;
        if (proxy_exchange_inputs(m, s, &q, now_s() + m->v.setup_timeout, SETUP_RESEND, why,
                                  sizeof why, &st) != EX_OK) {
            fmu_error(fi, "%s", why);
            return -1;
        }
        best = fmin(best, m->s.rtt);
        bytes = fmin(bytes, (double)(s->link.wire_bytes - before));
    }
    m->s.probe_rtt = best;
    double wire = bytes * 10.0 / (double)m->v.baud, compute = fmax(0.0, best - wire);
    if (best <= m->v.deadline) return warn_moving_steps(fi, m, s, compute);
    if (!s->link.serial) {
        fmu_error(fi,
                  "the link to the hil-target at %.300s is too slow for the step: a round trip "
                  "takes %.2f ms (best of %d), more than the deadline of %.2f ms; every step would "
                  "miss its reply: use a faster link or a longer 'deadline'",
                  s->link.where, best * 1e3, PROBES, m->v.deadline * 1e3);
        return -1;
    }
    int needed = rate_for(bytes, compute, m->v.deadline);
    char advice[200];
    if (compute < m->v.deadline)
        snprintf(advice, sizeof advice, "at least %.0f baud (%s%d), or a longer 'deadline'",
                 ceil(bytes * 10.0 / (m->v.deadline - compute)),
                 needed ? "the standard rate " : "none of the standard rates suffices: ",
                 needed ? needed : BAUDS[N_BAUDS - 1]);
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

