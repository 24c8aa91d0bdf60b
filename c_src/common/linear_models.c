/* linear_models.c - see linear_models.h */
#include "linear_models.h"

#include <math.h>
#include <string.h>

#include "matrix_exp.h"

void lin_tf_published(LinTf g[AVSA_NMODELS]) {
    static const LinTf EQ5[AVSA_NMODELS] = {
        {{-6.791e4, 286.2, -1.123}, {69.71, 5278.0, 30.46, 1.0}},
        {{-2.896e4, -789.1, 3.614}, {-197.7, 3298.0, 131.7, 1.0}},
        {{-0.9888, -1.501, -6.343}, {9.344e-3, 0.024, 0.3916, 1.0}},
        {{-3.805, -6.5, 0.0}, {7.663e-4, 0.1177, 1.0, 0.0}},
        {{-2.66, -5.696, 0.0}, {3.707e-8, 0.1241, 1.0, 0.0}},
    };
    memcpy(g, EQ5, sizeof EQ5);
}

int lin_to_obs(const LinTf *g, double pad_pole, LinObs *o) {
    int k;
    if (g->den[3] != 0.0) {
        for (k = 0; k < 3; k++) {
            o->a[k] = g->den[k] / g->den[3];
            o->b[k] = g->num[k] / g->den[3];
        }
        return 0;
    }
    if (g->den[2] == 0.0 || g->num[2] != 0.0) return -1;
    {
        /* (m1 s + m0) / (s^2 + c1 s + c0), times (s + p) / (s + p) */
        double c0 = g->den[0] / g->den[2], c1 = g->den[1] / g->den[2];
        double m0 = g->num[0] / g->den[2], m1 = g->num[1] / g->den[2];
        double p = pad_pole;
        o->a[2] = c1 + p;
        o->a[1] = c0 + c1 * p;
        o->a[0] = c0 * p;
        o->b[2] = m1;
        o->b[1] = m0 + m1 * p;
        o->b[0] = m0 * p;
    }
    return 0;
}

LinObs lin_blend(const LinObs o[AVSA_NMODELS], AvsaPick pick) {
    LinObs r = o[pick.lo];
    int k;
    if (pick.w == 0.0) return r;
    for (k = 0; k < 3; k++) {
        r.a[k] = (1.0 - pick.w) * o[pick.lo].a[k] + pick.w * o[pick.lo + 1].a[k];
        r.b[k] = (1.0 - pick.w) * o[pick.lo].b[k] + pick.w * o[pick.lo + 1].b[k];
    }
    return r;
}

void lin_rest(LinState *s, const LinObs *o, double y, double u) {
    s->x[0] = y;
    s->x[1] = o->a[2] * y - o->b[2] * u; /* makes x1' = 0 */
    s->x[2] = o->a[1] * y - o->b[1] * u; /* makes x2' = 0, hence y'' = 0 */
}

void lin_derivatives(const LinState *s, const LinObs *o, double u, double dx[3]) {
    const double *x = s->x;
    dx[0] = -o->a[2] * x[0] + x[1] + o->b[2] * u;
    dx[1] = -o->a[1] * x[0] + x[2] + o->b[1] * u;
    dx[2] = -o->a[0] * x[0] + o->b[0] * u;
}

int lin_step(LinState *s, const LinObs *o, double h, double u) {
    double M[MEXP_MAX][MEXP_MAX], E[MEXP_MAX][MEXP_MAX], x[3];
    int i;
    memset(M, 0, sizeof M);
    /* [A B; 0 0] * h with A in observer canonical form */
    M[0][0] = -o->a[2] * h;
    M[1][0] = -o->a[1] * h;
    M[2][0] = -o->a[0] * h;
    M[0][1] = h;
    M[1][2] = h;
    for (i = 0; i < 3; i++) M[i][3] = o->b[2 - i] * h;
    if (matrix_exp(4, M, E) != 0) return -1;
    for (i = 0; i < 3; i++)
        x[i] = E[i][0] * s->x[0] + E[i][1] * s->x[1] + E[i][2] * s->x[2] + E[i][3] * u;
    memcpy(s->x, x, sizeof x);
    return 0;
}
