/* model.h - PIDScheduler internal state: plain data, copied whole by FMU state snapshots. */
#ifndef MODEL_H
#define MODEL_H

#include "pid_sched.h"

/* The last sample computed from st: its inputs (theta_ref deg, stiffness_ref, theta deg, as
 * bits), outputs and next state. An OUTPUTS request and the STEP after it, with the same
 * inputs, compute the same sample: the STEP takes it from here. A pure function of st and the
 * inputs (cfg is fixed after initialization), so the results stay the same bits. */
typedef struct {
    int valid;
    double in[3];
    SchedOut out;
    SchedState next;
} SampleMemo;

typedef struct {
    SchedConfig cfg; /* parameters in the core's units (deg, V), GAHAM table included */
    SchedState st;   /* controller state after the last sample */
    SampleMemo memo; /* the last sample from st (invalid once st moves on) */
} ModelState;

#endif
