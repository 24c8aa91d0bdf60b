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
    HilQuanta q_in, q_out;      /* version 2: from the last CONFIG's parameters */
    HilRelations rel;           /* version 4: the outputs sent that are defined from inputs */
    size_t n_sent;              /* the outputs replies carry (the CONFIG's choice), indices */
    uint16_t sent[HIL_IFACE_MAX];
    int initialized;
    int version; /* of the session: 1 to 4 (compact frames; 3, 4: values predicted) */
    /* version 2: the bases, the last two exchanges of inputs and outputs (PROTOCOL.md);
     * [0] the newer. A proxy whose last reply was lost still names the older.
     * Versions 3, 4: each with its history (depth of them), the base its request named,
     * that one's, and (version 4) the one before. */
    struct {
        int valid, depth;
        uint32_t seq;
        double in[HIL_IFACE_MAX], out[HIL_IFACE_MAX], time, h;
        HilHistory hist_in, hist_out;
    } base[2];
    /* version 2: a step made ahead (OUTPUTS with AHEAD), undone unless the next
     * request keeps it */
    int ahead;
    uint32_t ahead_seq;
    FmuModel before_ahead;
    double time_before_ahead;
} Target;

int target_load(Target *t, const char *resources, int verbose, const char **why);
void target_restart(Target *t); /* start values + model_reset: a new session */

/* Each handles one request frame and fills the reply (status, values, text). */
void target_config(Target *t, const HilFrame *req, HilFrame *rep);
void target_init(Target *t, const HilFrame *req, HilFrame *rep);
void target_outputs(Target *t, const HilFrame *req, HilFrame *rep);
void target_step(Target *t, const HilFrame *req, HilFrame *rep);

/* A request of the session (CONFIG, INIT, OUTPUTS or STEP) into its reply, in
 * the session's version; then, once the reply is encoded (against the old base),
 * target_commit makes this exchange the base. */
void target_handle(Target *t, const HilFrame *req, HilFrame *rep);
void target_commit(Target *t, const HilFrame *req, const HilFrame *rep);
/* What the link's version 2 frames refer to: requests name one of the bases
 * (requests[0], [1], chained); the reply to req refers to the base req named. */
void target_bases(const Target *t, HilBase requests[2]);
void target_reply_base(const Target *t, const HilFrame *req, HilBase *reply);

#endif
