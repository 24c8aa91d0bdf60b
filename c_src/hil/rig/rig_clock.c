/* rig_clock.c - the rig's sensor grid (rig_clock.h). */
#include "rig_clock.h"

#define RIG_CLOCK_GAIN 64.0   /* a later grid point: 1/64 of the difference a step */
#define RIG_CLOCK_SLEW 1000.0 /* and at most h / 1000 */

void rig_clock_reset(RigClock *c) { c->placed = 0; }

uint64_t rig_clock_sense_at(RigClock *c, uint64_t now, double t, double h, double hz,
                            uint64_t wait) {
    double wanted = (double)now + (double)wait, point, move, slew = h * hz / RIG_CLOCK_SLEW;
    if (!c->placed) {
        c->placed = 1;
        c->origin_t = t + h;
        c->origin = wanted;
        return now + wait;
    }
    point = c->origin + (t + h - c->origin_t) * hz;
    if (wanted < point) { /* the reply would come too late: the grid moves at once */
        c->origin -= point - wanted;
    } else {
        move = (wanted - point) / RIG_CLOCK_GAIN;
        c->origin += move > slew ? slew : move;
    }
    point = c->origin + (t + h - c->origin_t) * hz;
    return point <= (double)now ? now : (uint64_t)point;
}
