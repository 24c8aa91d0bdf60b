#include <math.h>
#include <stdlib.h>

#include "vsa_math.h"
#include "waveform.h"

static const double TWO_PI = 6.283185307179586;

int table_parse(Table *tab, const char *text, const char **why) {
    const char *p = text;
    tab->n = 0;
    while (*p) {
        char *end;
        while (*p == ' ' || *p == ';' || *p == ',' || *p == '\t' || *p == '\n') p++;
        if (!*p) break;
        if (tab->n == TABLE_MAX) {
            *why = "more than 256 points";
            return tab->n + 1;
        }
        double t = strtod(p, &end);
        if (end == p) {
            *why = "expected a time";
            return tab->n + 1;
        }
        p = end;
        double v = strtod(p, &end);
        if (end == p) {
            *why = "expected a value after the time";
            return tab->n + 1;
        }
        p = end;
        if (!isfinite(t) || !isfinite(v)) {
            *why = "not a finite number";
            return tab->n + 1;
        }
        if (tab->n > 0 && t < tab->t[tab->n - 1]) {
            *why = "times must not decrease";
            return tab->n + 1;
        }
        tab->t[tab->n] = t;
        tab->v[tab->n] = v;
        tab->n++;
    }
    if (tab->n == 0) {
        *why = "the table is empty; write pairs 'time value; time value'";
        return 1;
    }
    return 0;
}

double table_eval(const Table *tab, double t) {
    if (t < tab->t[0]) return tab->v[0];
    int i = tab->n - 1;
    while (i > 0 && tab->t[i] > t) i--; /* last point with t_i <= t */
    if (i == tab->n - 1) return tab->v[i];
    double dt = tab->t[i + 1] - tab->t[i];
    return tab->v[i] + (tab->v[i + 1] - tab->v[i]) * (t - tab->t[i]) / dt;
}

double wave_shape(int waveform, double tau, double period, const Table *tab) {
    double frac = tau / period - floor(tau / period);
    switch (waveform) {
    case WAVE_CONSTANT: return 1.0;
    case WAVE_STEP: return tau >= 0.0 ? 1.0 : 0.0;
    case WAVE_SQUARE: return frac < 0.5 ? 1.0 : -1.0;
    case WAVE_SINE: return vsa_sin(TWO_PI * frac);
    case WAVE_SAWTOOTH: return 2.0 * frac - 1.0;
    case WAVE_TRIANGLE: return frac < 0.5 ? 4.0 * frac - 1.0 : 3.0 - 4.0 * frac;
    case WAVE_TABLE: return table_eval(tab, tau);
    default: return 0.0;
    }
}
