/* waveform.h - the periodic, step and tabulated shapes of the reference signals.
 * No FMI in here: value = offset + amplitude * shape(t - delay). */
#ifndef WAVEFORM_H
#define WAVEFORM_H

#include <stddef.h>

enum {
    WAVE_CONSTANT = 1,
    WAVE_STEP,
    WAVE_SQUARE,
    WAVE_SINE,
    WAVE_SAWTOOTH,
    WAVE_TRIANGLE,
    WAVE_TABLE
};

#define TABLE_MAX 256

typedef struct {
    int n;
    double t[TABLE_MAX];
    double v[TABLE_MAX];
} Table;

/* Parse "t0 v0; t1 v1; ..." (times non-decreasing; a repeated time is a jump).
 * Returns 0, or the 1-based index of the bad entry with a reason in why. */
int table_parse(Table *tab, const char *text, const char **why);
/* Linear between points, held before the first and after the last; at a jump
 * the later value applies. */
double table_eval(const Table *tab, double t);

/* shape in [-1, 1] for the periodic waveforms, 0 -> 1 for step, 1 for constant. */
double wave_shape(int waveform, double tau, double period, const Table *tab);

#endif
