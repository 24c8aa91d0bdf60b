/* matrix_exp.c - see matrix_exp.h */
#include "matrix_exp.h"

#include <math.h>
#include <string.h>

typedef double Mat[MEXP_MAX][MEXP_MAX];

static void mat_mul(int n, Mat A, Mat B, Mat C) {
    Mat T;
    int i, j, k;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double sum = 0.0;
            for (k = 0; k < n; k++) sum += A[i][k] * B[k][j];
            T[i][j] = sum;
        }
    memcpy(C, T, sizeof T);
}

static double norm1(int n, Mat A) {
    double best = 0.0;
    int i, j;
    for (j = 0; j < n; j++) {
        double col = 0.0;
        for (i = 0; i < n; i++) col += fabs(A[i][j]);
        if (col > best) best = col;
    }
    return best;
}

/* Parlett-Reinsch balancing by powers of two (exact): B = D^-1 A D with the
 * row and column norms of B of similar size. exp(A) = D exp(B) D^-1; the
 * observer-form matrices of eq. 5 span five orders of magnitude without it. */
static void balance(int n, Mat A, double d[MEXP_MAX]) {
    int i, j, done = 0, rounds = 0;
    for (i = 0; i < n; i++) d[i] = 1.0;
    while (!done && rounds++ < 100) {
        done = 1;
        for (i = 0; i < n; i++) {
            double c = 0.0, r = 0.0, f = 1.0, s;
            for (j = 0; j < n; j++)
                if (j != i) {
                    c += fabs(A[j][i]);
                    r += fabs(A[i][j]);
                }
            if (c == 0.0 || r == 0.0) continue;
            s = c + r;
            while (c < r / 2.0) {
                c *= 2.0;
                r /= 2.0;
                f *= 2.0;
            }
            while (c >= r * 2.0) {
                c /= 2.0;
                r *= 2.0;
                f /= 2.0;
            }
            if (c + r < 0.95 * s) {
                done = 0;
                d[i] *= f;
                for (j = 0; j < n; j++) {
                    A[i][j] /= f;
                    A[j][i] *= f;
                }
            }
        }
    }
}

/* X = D^-1 N by Gaussian elimination with partial pivoting. D is destroyed.
 * D = q(A) of the Pade approximant is well conditioned for ||A|| <= 0.5. */
static int solve(int n, Mat D, Mat N, Mat X) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        for (i = k + 1; i < n; i++)
            if (fabs(D[i][k]) > fabs(D[p][k])) p = i;
        if (D[p][k] == 0.0) return -1;
        if (p != k) {
            double tmp[MEXP_MAX];
            memcpy(tmp, D[k], sizeof tmp);
            memcpy(D[k], D[p], sizeof tmp);
            memcpy(D[p], tmp, sizeof tmp);
            memcpy(tmp, N[k], sizeof tmp);
            memcpy(N[k], N[p], sizeof tmp);
            memcpy(N[p], tmp, sizeof tmp);
        }
        for (i = k + 1; i < n; i++) {
            double f = D[i][k] / D[k][k];
            for (j = k; j < n; j++) D[i][j] -= f * D[k][j];
            for (j = 0; j < n; j++) N[i][j] -= f * N[k][j];
        }
    }
    for (k = n - 1; k >= 0; k--)
        for (j = 0; j < n; j++) {
            double sum = N[k][j];
            for (i = k + 1; i < n; i++) sum -= D[k][i] * X[i][j];
            X[k][j] = sum / D[k][k];
        }
    return 0;
}

int matrix_exp(int n, double A[MEXP_MAX][MEXP_MAX], double E[MEXP_MAX][MEXP_MAX]) {
    /* [6/6] Pade coefficients c_k = (12-k)! 6! / (12! k! (6-k)!) */
    static const double c[7] = {1.0,         0.5,           5.0 / 44.0,    1.0 / 66.0,
                                1.0 / 792.0, 1.0 / 15840.0, 1.0 / 665280.0};
    Mat X, P, Nm, Dm, R;
    double d[MEXP_MAX], norm, scale = 1.0;
    int i, j, k, s = 0;
    if (n < 1 || n > MEXP_MAX) return -1;
    memset(X, 0, sizeof X);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            if (!isfinite(A[i][j])) return -1;
            X[i][j] = A[i][j];
        }
    balance(n, X, d);
    norm = norm1(n, X);
    while (norm * scale > 0.5) {
        scale *= 0.5;
        s++;
        if (s > 1100) return -1;
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) X[i][j] *= scale;
    /* N = sum c_k X^k, D = sum (-1)^k c_k X^k */
    memset(Nm, 0, sizeof Nm);
    memset(Dm, 0, sizeof Dm);
    memset(P, 0, sizeof P);
    for (i = 0; i < n; i++) P[i][i] = 1.0;
    for (k = 0; k <= 6; k++) {
        double sign = (k % 2) ? -1.0 : 1.0;
        if (k > 0) mat_mul(n, P, X, P);
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) {
                Nm[i][j] += c[k] * P[i][j];
                Dm[i][j] += sign * c[k] * P[i][j];
            }
    }
    memset(R, 0, sizeof R);
    if (solve(n, Dm, Nm, R) != 0) return -1;
    for (k = 0; k < s; k++) mat_mul(n, R, R, R);
    memset(E, 0, sizeof(Mat));
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) E[i][j] = R[i][j] * d[i] / d[j];
    return 0;
}
