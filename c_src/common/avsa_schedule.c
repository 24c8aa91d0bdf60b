/* avsa_schedule.c - see avsa_schedule.h */
#include "avsa_schedule.h"

#include <math.h>

AvsaPick avsa_schedule(AvsaSchedule schedule, double dV) {
    AvsaPick p = {0, 0.0};
    if (schedule == AVSA_SCHEDULE_NEAREST) {
        /* eq. 21, written as thresholds so that x.5 goes up as the paper says */
        if (dV >= 4.5) p.lo = 4;
        else if (dV >= 3.5) p.lo = 3;
        else if (dV >= 2.5) p.lo = 2;
        else if (dV >= 1.5) p.lo = 1;
        else p.lo = 0;
        return p;
    }
    if (dV <= 1.0) return p;
    if (dV >= 5.0) {
        p.lo = 4;
        return p;
    }
    {
        double f = floor(dV);
        p.lo = (int)f - 1;
        p.w = dV - f;
    }
    return p;
}
