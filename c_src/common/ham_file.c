/* ham_file.c - see ham_file.h */
#include "ham_file.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int ham_file_read(const char *path, HamTable *t, char *err, size_t errlen) {
    FILE *f = fopen(path, "r");
    char line[512];
    int seen[AVSA_NMODELS] = {0}, lineno = 0, i;
    if (!f) {
        snprintf(err, errlen, "cannot open the file");
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        double v[7];
        char *p = line, *end;
        int k, dv;
        lineno++;
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '#' || *p == '\n' || *p == '\r' || *p == '\0') continue;
        for (k = 0; k < 7; k++) {
            v[k] = strtod(p, &end);
            if (end == p || !isfinite(v[k])) {
                snprintf(err, errlen,
                         "line %d: value %d is missing or not a finite number"
                         " (rows are 'dV a1 a2 a3 r1 r2 r3')",
                         lineno, k + 1);
                fclose(f);
                return -1;
            }
            p = end;
        }
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (*p != '\0' && *p != '#') {
            snprintf(err, errlen, "line %d: more than 7 values", lineno);
            fclose(f);
            return -1;
        }
        dv = (int)v[0];
        if ((double)dv != v[0] || dv < 1 || dv > AVSA_NMODELS) {
            snprintf(err, errlen, "line %d: dV = %g; the models are for dV = 1, 2, 3, 4, 5 V",
                     lineno, v[0]);
            fclose(f);
            return -1;
        }
        if (seen[dv - 1]) {
            snprintf(err, errlen, "line %d: a second row for dV = %d V", lineno, dv);
            fclose(f);
            return -1;
        }
        seen[dv - 1] = 1;
        for (k = 0; k < 3; k++) {
            t->m[dv - 1].a[k] = v[1 + k];
            t->m[dv - 1].r[k] = v[4 + k];
        }
    }
    fclose(f);
    for (i = 0; i < AVSA_NMODELS; i++) {
        if (!seen[i]) {
            snprintf(err, errlen, "no row for dV = %d V", i + 1);
            return -1;
        }
    }
    return 0;
}
