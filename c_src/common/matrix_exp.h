/* matrix_exp.h - the exponential of a small square matrix (n <= MEXP_MAX).
 *
 * Balancing by powers of two, then scaling and squaring with the diagonal [6/6] Pade approximant: the matrix is
 * scaled by 2^-s until its 1-norm is <= 0.5, where the [6/6] Pade error is
 * below 1e-17 relative, then squared s times. Plain C, no FMI.
 */
#ifndef MATRIX_EXP_H
#define MATRIX_EXP_H

#define MEXP_MAX 6

/* E = exp(A) for the n x n matrix A (row-major, leading dimension MEXP_MAX).
 * Returns 0, or -1 if A is not finite or n is out of range. */
int matrix_exp(int n, double A[MEXP_MAX][MEXP_MAX], double E[MEXP_MAX][MEXP_MAX]);

#endif
