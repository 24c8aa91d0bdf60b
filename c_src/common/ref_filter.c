#include <math.h>

#include "ref_filter.h"
#include "vsa_math.h"

void ref_filter_init(RefFilter *f, int order, double tau, double y0) {
    f->order = order;
    f->tau = tau;
    f->y = y0;
    f->dy = 0.0;
    f->e_tau = -1.0; /* no tau > 0 matches: the first step computes e */
    f->e_h = -1.0;
    f->e = 0.0;
}

double ref_filter_output(const RefFilter *f, double u) { return f->tau > 0.0 ? f->y : u; }

double ref_filter_step(RefFilter *f, double u, double h) {
    if (f->tau <= 0.0) {
        f->y = u;
        f->dy = 0.0;
        return u;
    }
    double a = 1.0 / f->tau, e;
    if (!(f->e_tau == f->tau && f->e_h == h)) {
        f->e_tau = f->tau;
        f->e_h = h;
        f->e = vsa_exp(-a * h);
    }
    e = f->e;
    double x = f->y - u; /* deviation from the held input */
    if (f->order == 1) {
        f->y = u + e * x;
        return f->y;
    }
    /* x'' + 2a x' + a^2 x = 0 solved over h: exp of [[0,1],[-a^2,-2a]] h */
    double v = f->dy, ah = a * h;
    f->y = u + e * ((1.0 + ah) * x + h * v);
    f->dy = e * (-a * ah * x + (1.0 - ah) * v);
    return f->y;
}
