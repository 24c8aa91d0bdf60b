/* model.h - DualLoopController internal state: plain data, copied whole by FMU state snapshots. */
#ifndef MODEL_H
#define MODEL_H

#include <stdbool.h>

#include "dual_loop.h"

typedef struct {
    DualLoopConfig cfg; /* parameters in the core's form */
    DualLoopState st;   /* state after the last sample */
    bool warned_ref;    /* the saturated reference was logged (once per run) */
    bool warned_estimate;
} ModelState;

#endif
