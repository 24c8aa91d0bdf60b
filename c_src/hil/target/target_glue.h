/* target_glue.h - what the HIL target's glue gives its main loop: the
 * controller model behind the five hooks, driven frame by frame. */
#ifndef HIL_TARGET_GLUE_H
#define HIL_TARGET_GLUE_H

#include "fmu_model.h"
#include "iface.h"
#include "protocol.h"

/* The glue side of fmu_model.h for the target: no FMI importer, messages go
 * to stderr and the last error or warning is kept for the reply. */
struct FmuInstance {
    char resources[4096];
    char last_message[HIL_MAX_TEXT + 1];
    int verbose;
};

typedef struct {
    FmuInstance fi;
    FmuModel m;
    HilIface iface;
    double time;
    double safe[HIL_IFACE_MAX]; /* per output, from the last CONFIG */
    int initialized;
} Target;

int target_load(Target *t, const char *resources, int verbose, const char **why);
void target_restart(Target *t); /* start values + model_reset: a new session */

/* Each handles one request frame and fills the reply (status, values, text). */
void target_config(Target *t, const HilFrame *req, HilFrame *rep);
void target_init(Target *t, const HilFrame *req, HilFrame *rep);
void target_outputs(Target *t, const HilFrame *req, HilFrame *rep);
void target_step(Target *t, const HilFrame *req, HilFrame *rep);

#endif
