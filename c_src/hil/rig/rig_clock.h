/* rig_clock.h - when a rig reads its sensors: on a grid of its own clock, one
 * reading every h, as the paper's Due sampled the rig every 12 ms, not a fixed
 * time after each command (a master that fell behind would then stay behind:
 * each reply would take as long again).
 * The first drive after INIT places the grid: its reading comes `wait` after
 * it began (rig_sense_after: as late as the exchange allows). Each later drive
 * over [t, t + h] is read at the grid point of t + h, where its own `wait`
 * says the point should be at the latest, seen from this request's arrival:
 * - a point later than that would make the reply miss the master's deadline:
 *   the grid moves earlier at once (a grid placed late, a host clock that
 *   runs faster than the board's);
 * - a point earlier only shortens the drive: the grid moves later by a 64th
 *   of the difference a step, at most h / 1000, so that it follows a board
 *   clock that runs faster than the host's (crystals: 1e-5 to 1e-4 apart) and
 *   not a single late request, which is read at once if its point has gone.
 * Plain C, no board: tests/test_hil_rig_clock.py runs it on the host against
 * an independent model. */
#ifndef HIL_RIG_CLOCK_H
#define HIL_RIG_CLOCK_H

#include <stdint.h>

typedef struct {
    int placed;
    double origin_t;  /* the model time of the grid's origin */
    double origin;    /* the board's ticks there (a double: slewed by fractions) */
} RigClock;

void rig_clock_reset(RigClock *c);
/* The tick at which to read the sensors of a drive over [t, t + h] that began
 * at tick `now`; never before now (a drive that comes after its grid point is
 * read at once: a late reading). hz: ticks per second. */
uint64_t rig_clock_sense_at(RigClock *c, uint64_t now, double t, double h, double hz,
                            uint64_t wait);

#endif
