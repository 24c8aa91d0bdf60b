/* hammerstein.c - see hammerstein.h */
#include "hammerstein.h"

/* Table 1 of the paper, columns dV = 1..5 V. */
static const HamCoeffs TABLE1[AVSA_NMODELS] = {
    {{-2.51, 2.17, -0.655}, {0.0122, 4.58e-5, -0.00147}},
    {{-2.22, 1.65, -0.432}, {0.0101, 5.29e-4, -8.67e-4}},
    {{-2.25, 1.67, -0.423}, {0.00934, 5.06e-4, -4.89e-4}},
    {{-2.03, 1.3, -0.268}, {0.00471, 4.99e-4, -2.65e-4}},
    {{-1.94, 1.17, -0.234}, {0.00497, 6.37e-4, -1.95e-4}},
};

void ham_table_published(HamTable *t) {
    int i;
    for (i = 0; i < AVSA_NMODELS; i++) t->m[i] = TABLE1[i];
}

void ham_table_integrator_corrected(HamTable *t) {
    int i;
    for (i = 0; i < AVSA_NMODELS; i++) t->m[i].a[2] = -(1.0 + t->m[i].a[0] + t->m[i].a[1]);
}

void ham_rest(HamState *s, double y0_deg, double limit_deg) {
    if (y0_deg >= limit_deg) y0_deg = limit_deg;
    if (y0_deg <= -limit_deg) y0_deg = -limit_deg;
    s->y[0] = s->y[1] = s->y[2] = y0_deg;
    s->at_stop = (y0_deg == limit_deg || y0_deg == -limit_deg);
}

double ham_eq10(const HamCoeffs *c, const HamState *s, double u) {
    double u2 = u * u;
    double u3 = u2 * u;
    return -c->a[0] * s->y[0] - c->a[1] * s->y[1] - c->a[2] * s->y[2] + c->r[0] * u + c->r[1] * u2 +
           c->r[2] * u3;
}

double ham_step(HamState *s, const HamTable *t, AvsaPick pick, double u, double limit_deg) {
    double y = ham_eq10(&t->m[pick.lo], s, u);
    if (pick.w != 0.0) {
        double y_hi = ham_eq10(&t->m[pick.lo + 1], s, u);
        y = (1.0 - pick.w) * y + pick.w * y_hi;
    }
    if (y >= limit_deg || y <= -limit_deg) {
        /* an inelastic stop: the link rests against it, so the history is at rest too */
        ham_rest(s, y >= limit_deg ? limit_deg : -limit_deg, limit_deg);
        return s->y[0];
    }
    s->y[2] = s->y[1];
    s->y[1] = s->y[0];
    s->y[0] = y;
    s->at_stop = false;
    return y;
}
