/* proxy.h - the generic HIL proxy's internals, shared by its files:
 *   model.c    the FMU's hooks: the instances' slots, stepping, steps ahead
 *   session.c  the link's opening, HELLO, CONFIG, the handshake again, failures named
 *   probe.c    the link probes at initialization: a line too slow refused, one slow for
 *              the steps of moving values said
 *   exchange.c one request and its reply on the link, replies that come late
 *   requests.c INIT, OUTPUTS and STEP requests, and the bases they leave
 * Not a public header: the FMU exports none of these (-fvisibility=hidden). */
#ifndef HIL_PROXY_PROXY_H
#define HIL_PROXY_PROXY_H

#include "fmu_model.h"
#include "iface.h"
#include "link.h"

#define SETUP_RESEND 0.05 /* s between repeats of a handshake, CONFIG or INIT frame */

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
    int warned_moving; /* the probes said this session's line is slow for moving values */
} Slot;

typedef enum { EX_OK, EX_MISSED, EX_DOWN, EX_NO_SESSION, EX_REFUSED, EX_BUSY } Ex;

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

static inline double now_s(void) { return hil_now(); }

/* exchange.c */
const HilIface *proxy_iface(void);
void proxy_read_inputs(const FmuModel *m, double *x);
void proxy_late_reply(Slot *s, const HilFrame *rep);
HilBase proxy_no_base(const HilQuanta *q);
int proxy_count_bad(FmuModel *m, HilDecode bad);
HilBase proxy_late_rx_base(Slot *s);
Ex proxy_exchange(FmuModel *m, Slot *s, HilFrame *req, HilFrame *rep, double deadline,
                  double resend, int *err);

/* requests.c */
void proxy_adopt_late(Slot *s);
void proxy_hold_ahead(Slot *s, uint32_t seq, uint8_t status, double t, double h,
                      const double *in, const char *text);
const char *proxy_said(const char *text);
Ex proxy_exchange_inputs(FmuModel *m, Slot *s, const Request *q, double deadline,
                         double resend, char *why, size_t n, FmuStatus *status);
Ex proxy_with_inputs(FmuModel *m, Slot *s, uint8_t type, double t, double h, double deadline,
                     double resend, char *why, size_t n, FmuStatus *status);

/* session.c */
int proxy_open_link(FmuModel *m, Slot *s, char *why, size_t n);
void proxy_describe_failure(const FmuModel *m, const Slot *s, Ex e, int err, const char *what,
                            char *why, size_t n);
Ex proxy_hello(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n);
Ex proxy_config(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n);
FmuStatus proxy_check_link_parameters(FmuInstance *fi, const FmuModel *m);
int proxy_resync(FmuModel *m, Slot *s, double t, double deadline, char *why, size_t n);

/* probe.c */
int proxy_probe_link(FmuInstance *fi, FmuModel *m, Slot *s, double t0);

/* model.c */
void proxy_show_diagnostics(FmuModel *m);

#endif
