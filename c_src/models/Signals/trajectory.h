/* trajectory.h - a smooth desired trajectory with analytic derivatives 0..4,
 * for controllers of relative degree 4 (the thesis loop). No FMI in here. */
#ifndef TRAJECTORY_H
#define TRAJECTORY_H

enum { TRAJ_CONSTANT = 1, TRAJ_SINE, TRAJ_RAMPED_SINE, TRAJ_SMOOTHSTEP, TRAJ_RAMPED_HARMONIC };

typedef struct {
    int kind;
    double amplitude; /* rad */
    double offset;    /* rad */
    double period;    /* s, of the sine */
    double ramp;      /* s, rise time of the smooth ramp (ramped_sine, smoothstep) */
    double delay;     /* s */
} TrajectorySpec;

/* d[k] = k-th time derivative of yd at time t, k = 0..4. */
void trajectory_eval(const TrajectorySpec *s, double t, double d[5]);

/* The 9th-order rest-to-rest polynomial (0 -> 1 on [0, 1], derivatives 1..4
 * zero at both ends) and its derivatives, d[k] = s^(k)(x), k = 0..4. */
void smoothstep9(double x, double d[5]);

#endif
