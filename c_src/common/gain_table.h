/* gain_table.h - the GAHAM table: PID gains at 45 points, dV = 1..5 V x
 * A_r = 10..90 deg (paper section 4.2, Fig. 12), read from a text file and
 * interpolated bilinearly. Plain C, no FMI.
 *
 * File format (written by `python -m orchestration.studies.tuning`): one row per point,
 *   dV  A_r  P  I  D  N
 * in V, deg, V/deg, V/(deg s), V s/deg, 1/s, separated by spaces or tabs;
 * '#' starts a comment; blank lines are skipped. Every grid point must appear
 * exactly once, in any order.
 */
#ifndef GAIN_TABLE_H
#define GAIN_TABLE_H

#include "pid23.h"

#define GT_NDV 5 /* dV = 1, 2, 3, 4, 5 V */
#define GT_NAR 9 /* A_r = 10, 20, ..., 90 deg */
#define GT_DV0 1.0
#define GT_DDV 1.0
#define GT_AR0 10.0
#define GT_DAR 10.0

typedef struct {
    PidGains g[GT_NDV][GT_NAR];
} GainTable;

/* Every point set to the same gains. */
void gain_table_fill(GainTable *t, const PidGains *g);

/* Read a table file. Returns 0, or the line number of the first bad line (or
 * -1 if the file cannot be opened, -2 if a grid point is missing); *why says
 * what is wrong in a few words. */
int gain_table_read(GainTable *t, const char *path, const char **why, int *missing_dv,
                    int *missing_ar);

/* Bilinear interpolation in (dV, A_r), each clamped to the grid's edges.
 * On a grid point it returns that row's gains exactly. */
PidGains gain_table_lookup(const GainTable *t, double dV, double A_r);

#endif
