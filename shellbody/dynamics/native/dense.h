/* Small dense algebra on 3-vectors and row-major 3 x 3 matrices, and an LU factorisation, shared by
 * the body model (body_model.c) and the system step (system_step.c). */
#ifndef SHELLBODY_DENSE_H
#define SHELLBODY_DENSE_H

#include <math.h>
#include <string.h>

static inline void skew(const double *w, double *W) {
    W[0] = 0.0;   W[1] = -w[2]; W[2] = w[1];
    W[3] = w[2];  W[4] = 0.0;   W[5] = -w[0];
    W[6] = -w[1]; W[7] = w[0];  W[8] = 0.0;
}

static inline void cross(const double *a, const double *b, double *c) {
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    c[0] = x; c[1] = y; c[2] = z;
}

static inline void matvec3(const double *A, const double *x, double *y) {   /* y = A x */
    double r[3];
    for (int i = 0; i < 3; i++) r[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
    memcpy(y, r, sizeof r);
}

static inline void matTvec3(const double *A, const double *x, double *y) {  /* y = A^T x */
    double r[3];
    for (int i = 0; i < 3; i++) r[i] = A[i] * x[0] + A[3 + i] * x[1] + A[6 + i] * x[2];
    memcpy(y, r, sizeof r);
}

static inline void matmul3(const double *A, const double *B, double *C) {
    double r[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) r[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(C, r, sizeof r);
}

/* exp(skew(theta)) by Rodrigues' formula (flexible_body.rotation_matrix). */
static inline void rotation_matrix(const double *theta, double *Rm) {
    double angle = sqrt(theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2]), W[9], W2[9], c1, c2;
    skew(theta, W);
    matmul3(W, W, W2);
    if (angle < 1e-8) { c1 = 1.0; c2 = 0.5; }
    else { c1 = sin(angle) / angle; c2 = (1 - cos(angle)) / (angle * angle); }
    for (int k = 0; k < 9; k++) Rm[k] = (k % 4 == 0 ? 1.0 : 0.0) + c1 * W[k] + c2 * W2[k];
}

static inline double maxabs(const double *x, int n) {
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        if (isnan(x[i])) return NAN;
        if (fabs(x[i]) > m) m = fabs(x[i]);
    }
    return m;
}

/* The LU factors of A (N x N, row-major) in place, with partial pivoting as LAPACK's getrf: L's
 * multipliers below the diagonal, U on and above it, piv[c] the row swapped with row c.  Returns 0
 * at a pivot that is zero or not finite. */
static inline int lu_factor(int N, double *lu, int *piv) {
    for (int c = 0; c < N; c++) {
        int p = c;
        for (int r = c + 1; r < N; r++)
            if (fabs(lu[r * N + c]) > fabs(lu[p * N + c])) p = r;
        piv[c] = p;
        if (!(fabs(lu[p * N + c]) > 0.0) || !isfinite(lu[p * N + c])) return 0;
        if (p != c)
            for (int j = 0; j < N; j++) { double t = lu[c * N + j]; lu[c * N + j] = lu[p * N + j]; lu[p * N + j] = t; }
        double inv = 1.0 / lu[c * N + c];
        for (int r = c + 1; r < N; r++) {
            double f = lu[r * N + c] *= inv;
            if (f != 0.0)
                for (int j = c + 1; j < N; j++) lu[r * N + j] -= f * lu[c * N + j];
        }
    }
    return 1;
}

#endif
