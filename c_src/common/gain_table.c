/* gain_table.c - see gain_table.h */
#include "gain_table.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void gain_table_fill(GainTable *t, const PidGains *g) {
    int i, j;
    for (i = 0; i < GT_NDV; i++)
        for (j = 0; j < GT_NAR; j++) t->g[i][j] = *g;
}

/* the grid index of x (x0 + k dx), or -1 if x is not within 1e-9 of a grid point */
static int grid_index(double x, double x0, double dx, int n) {
    double k = floor((x - x0) / dx + 0.5);
    if (k < 0.0 || k >= n || fabs(x - (x0 + k * dx)) > 1e-9 * dx) return -1;
    return (int)k;
}

static int parse_line(char *line, double v[6], const char **why) {
    char *hash = strchr(line, '#'), *p = line, *end;
    int n = 0;
    if (hash) *hash = '\0';
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (*p == '\0') break;
        if (n == 6) {
            *why = "more than 6 numbers (expected: dV A_r P I D N)";
            return -1;
        }
        v[n] = strtod(p, &end);
        if (end == p ||
            !(*end == '\0' || *end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')) {
            *why = "not a number (expected: dV A_r P I D N)";
            return -1;
        }
        if (!isfinite(v[n])) {
            *why = "a value is not finite";
            return -1;
        }
        n++;
        p = end;
    }
    if (n != 0 && n != 6) {
        *why = "fewer than 6 numbers (expected: dV A_r P I D N)";
        return -1;
    }
    return n;
}

int gain_table_read(GainTable *t, const char *path, const char **why, int *missing_dv,
                    int *missing_ar) {
    char line[512];
    int seen[GT_NDV][GT_NAR] = {{0}};
    int lineno = 0, i, j;
    FILE *f = fopen(path, "r");
    if (!f) {
        *why = "cannot open the file";
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        double v[6];
        int n;
        lineno++;
        if (!strchr(line, '\n') && !feof(f)) {
            *why = "line longer than 511 characters";
            fclose(f);
            return lineno;
        }
        n = parse_line(line, v, why);
        if (n < 0) {
            fclose(f);
            return lineno;
        }
        if (n == 0) continue;
        i = grid_index(v[0], GT_DV0, GT_DDV, GT_NDV);
        j = grid_index(v[1], GT_AR0, GT_DAR, GT_NAR);
        if (i < 0 || j < 0) {
            *why = i < 0 ? "dV is not one of 1, 2, 3, 4, 5 V"
                         : "A_r is not one of 10, 20, ..., 90 deg";
            fclose(f);
            return lineno;
        }
        if (seen[i][j]) {
            *why = "this (dV, A_r) point appears twice";
            fclose(f);
            return lineno;
        }
        if (v[5] < 0.0) {
            *why = "N < 0 (the derivative filter needs N >= 0)";
            fclose(f);
            return lineno;
        }
        seen[i][j] = 1;
        t->g[i][j].P = v[2];
        t->g[i][j].I = v[3];
        t->g[i][j].D = v[4];
        t->g[i][j].N = v[5];
    }
    fclose(f);
    for (i = 0; i < GT_NDV; i++)
        for (j = 0; j < GT_NAR; j++)
            if (!seen[i][j]) {
                *why = "a grid point is missing";
                *missing_dv = i;
                *missing_ar = j;
                return -2;
            }
    return 0;
}

/* lower index and weight of x on the grid x0 + k dx, k = 0..n-1, clamped */
static void bracket(double x, double x0, double dx, int n, int *lo, double *w) {
    double k = (x - x0) / dx;
    if (!(k > 0.0)) { /* also NaN: the lowest point */
        *lo = 0;
        *w = 0.0;
        return;
    }
    if (k >= n - 1) {
        *lo = n - 2;
        *w = 1.0;
        return;
    }
    *lo = (int)k; /* floor(k) for 0 < k < n - 1 */
    *w = k - *lo;
}

/* (1 - w) a + w b for each gain, a at w = 0 and b at w = 1 (the weight tested and 1 - w
 * formed once for the four: the firmware's soft-float pays for each) */
static PidGains mix_gains(const PidGains *a, const PidGains *b, double w) {
    PidGains g;
    double v;
    if (w == 0.0) return *a;
    if (w == 1.0) return *b;
    v = 1.0 - w;
    g.P = v * a->P + w * b->P;
    g.I = v * a->I + w * b->I;
    g.D = v * a->D + w * b->D;
    g.N = v * a->N + w * b->N;
    return g;
}

PidGains gain_table_lookup(const GainTable *t, double dV, double A_r) {
    int i, j;
    double wv, wa;
    PidGains lo, hi;
    bracket(dV, GT_DV0, GT_DDV, GT_NDV, &i, &wv);
    bracket(A_r, GT_AR0, GT_DAR, GT_NAR, &j, &wa);
    lo = mix_gains(&t->g[i][j], &t->g[i][j + 1], wa);
    hi = mix_gains(&t->g[i + 1][j], &t->g[i + 1][j + 1], wa);
    return mix_gains(&lo, &hi, wv);
}
