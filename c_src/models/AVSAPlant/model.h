/* model.h - AVSAPlant internal state: plain data, copied whole by FMU state snapshots. */
#ifndef MODEL_H
#define MODEL_H

#include <stdbool.h>

#include "avsa_rig.h"
#include "avsa_schedule.h"
#include "hammerstein.h"
#include "linear_models.h"

typedef struct {
    HamTable ham;              /* Table 1 coefficients in use (from the parameters) */
    LinObs lin[AVSA_NMODELS];  /* eq. 5 models in use, third-order observer form */
    HamState hs;               /* hammerstein: past positions (deg) */
    LinState ls;               /* linear: observer-form state, x[0] = position (deg) */
    bool lin_at_stop;          /* linear: the last step ended on a stop */
    double stiffness_held;     /* N.m/rad the springs had over the last step (deflection) */
    bool warned_V1, warned_V2; /* saturation reported once per input */
    bool warned_drive1, warned_drive2;
    AvsaRigState rig;          /* physical: the rig's state, modes and solver step */
    /* Model Exchange only (model_me_* in model.c): the sample clock and held input */
    double me_t0;              /* s: start time; samples at me_t0 + k HAM_TS */
    long me_k;                 /* hammerstein: the next sample's number k */
    double me_u, me_dV;        /* hammerstein: (u, dV) sampled at the last sample time */
    bool map_valid;            /* the last stiffness map lookup: a step and its outputs */
    int map_branch;            /* ask for the same dV, and the map is a root search */
    double map_dV, map_S;
} ModelState;

#endif
