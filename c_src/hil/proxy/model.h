/* model.h - state of the generic HIL proxy (c_src/hil/proxy/). Plain
 * data: the link itself (socket or serial fd, sequence numbers, session) lives
 * in a table in model.c keyed by the instance, so an FMU-state snapshot never
 * rewinds a sequence number. */
#ifndef HIL_PROXY_MODEL_H
#define HIL_PROXY_MODEL_H

#include <stdint.h>

#define HIL_PROXY_MAX  256
#define MODEL_HAS_FREE /* model_free closes the link when the instance is freed */

typedef struct {
    double out[HIL_PROXY_MAX];      /* the last outputs a valid reply brought */
    double cache_in[HIL_PROXY_MAX]; /* inputs those outputs were computed with */
    double cache_time;              /* and the time */
    int32_t cache_valid;
    int32_t have_out;
    int32_t step_missed; /* the last step got no valid reply */
    int32_t stepping;    /* a step was made: exchanges use the step deadline */
    int32_t need_sync;   /* handshake, CONFIG and INIT again before the next step */
    int32_t missed_total, missed_consecutive, corrupt_total, stale_total, resync_total;
    int32_t auth_failed_total; /* frames dropped for a missing or wrong MAC */
    int32_t link_ok;
    double rtt;
    double probe_rtt;  /* best round trip measured at initialization */
    double wire_bytes; /* bytes of all exchanges on the wire, both directions */
} ModelState;

#endif
