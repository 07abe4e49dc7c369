/* The reduced flexible body in C: see body_model.h.  Each function names the Python it mirrors;
 * the results agree with it to rounding (tests/test_native_fmu.py). */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Internal to an FMU's binary, whatever flags build it (fmpy's CMake passes none): another shell
 * FMU's body model, loaded into a host's global scope first, cannot stand in for this one.  The
 * solver's kernel, which Python calls by name, is built with SHELLBODY_KERNEL (native_kernel.py). */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(SHELLBODY_KERNEL)
#pragma GCC visibility push(hidden)
#endif
#include "body_model.h"
#include "dense.h"

#define MAX_NEWTON 25
#define ROUNDING 1e-6   /* generalized_alpha.ROUNDING: a step within it of what is left takes all of it */

/* Solve A X = B (A n x n, B n x k, both row-major; A is destroyed) by Gaussian elimination with
 * partial pivoting, as LAPACK's gesv.  Returns 0 when A is singular. */
static int solve(int n, double *A, double *B, int k) {
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > fabs(A[p * n + c])) p = r;
        if (A[p * n + c] == 0.0) return 0;
        if (p != c) {
            for (int j = 0; j < n; j++) { double t = A[c * n + j]; A[c * n + j] = A[p * n + j]; A[p * n + j] = t; }
            for (int j = 0; j < k; j++) { double t = B[c * k + j]; B[c * k + j] = B[p * k + j]; B[p * k + j] = t; }
        }
        for (int r = c + 1; r < n; r++) {
            double f = A[r * n + c] / A[c * n + c];
            if (f == 0.0) continue;
            for (int j = c + 1; j < n; j++) A[r * n + j] -= f * A[c * n + j];
            for (int j = 0; j < k; j++) B[r * k + j] -= f * B[c * k + j];
        }
    }
    for (int r = n - 1; r >= 0; r--)
        for (int j = 0; j < k; j++) {
            double s = B[r * k + j];
            for (int c = r + 1; c < n; c++) s -= A[r * n + c] * B[c * k + j];
            B[r * k + j] = s / A[r * n + r];
        }
    return 1;
}

/* |det A| as mantissa * 2^*exponent (A n x n, destroyed: its LU factors, dense.h), by frexp rather
 * than a sum of logs: the native FMU then asks for no libm newer than glibc 2.2.5 (log, exp and pow
 * are 2.29), so older Linux hosts load it.  *sign gets det's sign (0: singular). */
static double scaled_det(int n, double *A, int *sign, int *exponent) {
    int piv[n > 0 ? n : 1];
    double mantissa = 1.0;
    *sign = 1;
    *exponent = 0;
    if (!lu_factor(n, A, piv)) { *sign = 0; return 0.0; }
    for (int c = 0; c < n; c++) {
        int e, k;
        if (piv[c] != c) *sign = -*sign;
        if (A[c * n + c] < 0) *sign = -*sign;
        mantissa = frexp(mantissa * frexp(fabs(A[c * n + c]), &e), &k);
        *exponent += e + k;
    }
    return mantissa;
}

/* --- state --------------------------------------------------------------------------------- */
int body_state_size(const BodyData *d) { return 13 + d->m + 3 * (6 + d->m); }

void body_state_bind(BodyState *s, double *x, int m) {
    int n = 6 + m;
    s->x = x; s->R = x + 1; s->A = x + 4; s->q = x + 13; s->v = s->q + m; s->vdot = s->v + n; s->a = s->vdot + n;
    s->t = x[0];
}

static void state_set_time(BodyState *s, double t) { s->t = t; s->x[0] = t; }

/* Scratch: M, S (n^2 each), 8 vectors of n, a trial state, the interface Jacobians with the
 * mobility's right-hand sides (6 ni x n each), the geometric stiffness (m^2) and dJ/dq (9 m) last. */
int body_model_work_size(const BodyData *d) {
    int n = 6 + d->m;
    return 3 * n * n + 8 * n + body_state_size(d) + 12 * d->ni * n + d->m * d->m + 9 * d->m;
}

void body_model_init(BodyModel *b, const BodyData *d, double *u, double *damping, double *work) {
    b->d = d; b->n = 6 + d->m; b->u = u; b->damping = damping; b->work = work; b->t_input = 0.0;
    b->error[0] = '\0';
}

void body_update_damping(BodyModel *b) {   /* slave._system: 2 zeta omega */
    for (int k = 0; k < b->d->m; k++) b->damping[k] = 2 * b->params[P_DAMPING_RATIO] * sqrt(b->d->omega2[k]);
}

/* --- inertia (InertiaInvariants.S, J, Ib) ---------------------------------------------------- */
static void inv_S(const BodyData *d, const double *q, double *S) {
    for (int c = 0; c < 9; c++) {
        double s = 0.0;
        for (int k = 0; k < d->m; k++) s += q[k] * d->S1[9 * k + c];
        S[c] = d->S0[c] + s;
    }
}

static void inv_J(const BodyData *d, const double *q, double *J) {
    int m = d->m;
    for (int c = 0; c < 9; c++) {
        double lin = 0.0, quad = 0.0;
        for (int k = 0; k < m; k++) {
            double w = 0.0;
            lin += q[k] * d->J1[9 * k + c];
            for (int l = 0; l < m; l++) w += q[l] * d->J2[(l * m + k) * 9 + c];
            quad += q[k] * w;
        }
        J[c] = d->J0[c] + (lin + quad);
    }
}

/* FloatingBody.mass_matrix: the upper triangle, mirrored. */
static void mass_matrix(const BodyData *d, const double *A, const double *q, double *M) {
    int m = d->m, n = 6 + m;
    double S[9], J[9], AS[9];
    memset(M, 0, sizeof(double) * n * n);
    inv_S(d, q, S);
    inv_J(d, q, J);
    matmul3(A, S, AS);
    for (int i = 0; i < 3; i++) {
        M[i * n + i] = d->mass;
        for (int j = 0; j < 3; j++) {
            M[i * n + 3 + j] = AS[3 * i + j];
            M[(3 + i) * n + 3 + j] = J[3 * i + j];
        }
        for (int k = 0; k < m; k++) {
            M[i * n + 6 + k] = A[3 * i] * d->Et[k] + A[3 * i + 1] * d->Et[m + k] + A[3 * i + 2] * d->Et[2 * m + k];
            double s = 0.0;
            for (int l = 0; l < m; l++) s += q[l] * d->Ib1[3 * m * l + i * m + k];
            M[(3 + i) * n + 6 + k] = d->Ib0[i * m + k] + s;
        }
    }
    for (int k = 0; k < m; k++)
        for (int l = 0; l < m; l++) M[(6 + k) * n + 6 + l] = d->Mqq[k * m + l];
    for (int i = 1; i < n; i++)
        for (int j = 0; j < i; j++) M[i * n + j] = M[j * n + i];
}

/* FloatingBody.quadratic_forces; with m = 0 its terms reduce to the rigid Newton-Euler ones. */
static void quadratic_forces(const BodyModel *b, const double *A, const double *q, const double *v, double *h) {
    const BodyData *d = b->d;
    int m = d->m;
    const double *Rd = v, *Om = v + 3, *qd = v + 6;
    double Vb[3], S[9], J[9], Wo[9], Wv[9], t1[3];
    double Ibq[3], SOm[3], Etqd[3], Sd[9], Jd[9], Ibdqd[3];
    matTvec3(A, Rd, Vb);
    inv_S(d, q, S);
    inv_J(d, q, J);
    skew(Om, Wo);
    skew(Vb, Wv);
    for (int i = 0; i < 3; i++) {
        Ibq[i] = 0.0; Etqd[i] = 0.0; Ibdqd[i] = 0.0;
        for (int k = 0; k < m; k++) {
            double ib = d->Ib0[i * m + k], ibd = 0.0;
            for (int l = 0; l < m; l++) {
                ib += q[l] * d->Ib1[3 * m * l + i * m + k];
                ibd += qd[l] * d->Ib1[3 * m * l + i * m + k];
            }
            Ibq[i] += ib * qd[k];
            Ibdqd[i] += ibd * qd[k];
            Etqd[i] += d->Et[i * m + k] * qd[k];
        }
    }
    matvec3(S, Om, SOm);
    double *Jk = b->work + body_model_work_size(d) - 9 * m;   /* dJ/dq_k = J1_k + sum_l q_l (J2_kl + J2_lk) */
    for (int k = 0; k < m; k++)
        for (int c = 0; c < 9; c++) {
            double jk = d->J1[9 * k + c];
            for (int l = 0; l < m; l++) jk += q[l] * (d->J2[(k * m + l) * 9 + c] + d->J2[(l * m + k) * 9 + c]);
            Jk[9 * k + c] = jk;
        }
    for (int c = 0; c < 9; c++) {
        double s = 0.0, jd = 0.0;
        for (int k = 0; k < m; k++) {
            s += qd[k] * d->S1[9 * k + c];
            jd += qd[k] * Jk[9 * k + c];
        }
        Sd[c] = s; Jd[c] = jd;
    }
    /* h[:3] = A (Sd Om + Wo S Om + Wo Et qd) */
    double SdOm[3], WoSOm[3], WoEtqd[3];
    matvec3(Sd, Om, SdOm);
    matvec3(Wo, SOm, WoSOm);
    matvec3(Wo, Etqd, WoEtqd);
    for (int i = 0; i < 3; i++) t1[i] = SdOm[i] + WoSOm[i] + WoEtqd[i];
    matvec3(A, t1, h);
    /* h[3:6] = Sd^T Vb - S^T (Wo Vb) + Jd Om + Ibd qd + Wo (S^T Vb + J Om + Ib qd) + Wv (S Om + Et qd) */
    double SdTVb[3], WoVb[3], STWoVb[3], JdOm[3], STVb[3], JOm[3], inner[3], WoInner[3], outer[3], WvOuter[3];
    matTvec3(Sd, Vb, SdTVb);
    matvec3(Wo, Vb, WoVb);
    matTvec3(S, WoVb, STWoVb);
    matvec3(Jd, Om, JdOm);
    matTvec3(S, Vb, STVb);
    matvec3(J, Om, JOm);
    for (int i = 0; i < 3; i++) { inner[i] = STVb[i] + JOm[i] + Ibq[i]; outer[i] = SOm[i] + Etqd[i]; }
    matvec3(Wo, inner, WoInner);
    matvec3(Wv, outer, WvOuter);
    for (int i = 0; i < 3; i++)
        h[3 + i] = SdTVb[i] - STWoVb[i] + JdOm[i] + Ibdqd[i] + WoInner[i] + WvOuter[i];
    /* h[6:] = -Et^T (Wo Vb) + Ibd^T Om - dT/dq + omega2 q + damping qd */
    for (int k = 0; k < m; k++) {
        double etw = 0.0, ibdOm = 0.0, dS = 0.0, dJ = 0.0, dIb = 0.0;
        for (int i = 0; i < 3; i++) {
            etw += d->Et[i * m + k] * WoVb[i];
            double ibd = 0.0;
            for (int l = 0; l < m; l++) ibd += qd[l] * d->Ib1[3 * m * l + i * m + k];
            ibdOm += ibd * Om[i];
            for (int j = 0; j < 3; j++) {
                int c = 3 * i + j;
                dS += d->S1[9 * k + c] * Vb[i] * Om[j];
                dJ += Jk[9 * k + c] * Om[i] * Om[j];
            }
            for (int l = 0; l < m; l++) dIb += d->Ib1[3 * m * k + i * m + l] * Om[i] * qd[l];
        }
        h[6 + k] = -etw + ibdOm - (dS + 0.5 * dJ + dIb) + d->omega2[k] * q[k] + b->damping[k] * qd[k];
    }
}

/* Interface i's point x in the floating frame and its rotation Phi_r q. */
static void interface_point(const BodyData *d, int i, const double *q, double *x, double *theta) {
    const double *pos = d->if_pos + 3 * i, *phi = d->if_modal + 6 * d->m * i;
    for (int r = 0; r < 3; r++) {
        double s = 0.0, t = 0.0;
        for (int k = 0; k < d->m; k++) { s += phi[r * d->m + k] * q[k]; t += phi[(3 + r) * d->m + k] * q[k]; }
        x[r] = pos[r] + s;
        theta[r] = t;
    }
}

void interface_load(const double *u, double s, double *F, double *Mo) {
    for (int c = 0; c < 3; c++) {
        F[c] = u[c] + s * u[6 + c] + 0.5 * s * s * u[12 + c];
        Mo[c] = u[3 + c] + s * u[9 + c] + 0.5 * s * s * u[15 + c];
    }
}

/* The interface loads at time t in the body axes of A: 6 per interface. */
static void body_axes_loads(const BodyModel *b, const double *A, double t, double *f) {
    for (int i = 0; i < b->d->ni; i++) {
        double F[3], Mo[3];
        interface_load(b->u + LOAD_INPUTS * i, t - b->t_input, F, Mo);
        matTvec3(A, F, f + 6 * i);
        matTvec3(A, Mo, f + 6 * i + 3);
    }
}

static int d_accel(const BodyModel *b) { return b->d->accel_terms; }

/* FloatingBody.geometric_matrix: K_geo (m x m) = sum_k w_k K_spin,k + sum_j f_j K_load,j
 * (+ sum_k a_k K_accel,k), w the spin components of the body-axes angular velocity, f the interface
 * loads (body axes), a = (Omega_dot, A^T (a - g)) from the accelerations vdot (NULL: left out);
 * in the scratch. */
static double *geometric_matrix(const BodyModel *b, const double *A, const double *v, const double *vdot, double t) {
    const BodyData *d = b->d;
    int m = d->m, mm = m * m, nf = 6 * d->ni, accel = d->accel_terms && vdot;
    double *Kg = b->work + body_model_work_size(d) - 9 * m - mm, w[6], a[6];
    double *f = b->work + 2 * b->n * b->n + 8 * b->n + body_state_size(d);   /* the Jacobians' scratch */
    const double *Om = v + 3;
    w[0] = Om[0] * Om[0]; w[1] = Om[1] * Om[1]; w[2] = Om[2] * Om[2];
    w[3] = Om[0] * Om[1]; w[4] = Om[0] * Om[2]; w[5] = Om[1] * Om[2];
    if (accel) {
        double lin[3] = {vdot[0] - b->params[P_GX], vdot[1] - b->params[P_GY], vdot[2] - b->params[P_GZ]};
        for (int i = 0; i < 3; i++) a[i] = vdot[3 + i];
        matTvec3(A, lin, a + 3);
    }
    body_axes_loads(b, A, t, f);
    for (int c = 0; c < mm; c++) {
        double spin = 0.0, load = 0.0, acc = 0.0;
        for (int k = 0; k < 6; k++) spin += w[k] * d->kg_spin[k * mm + c];
        for (int j = 0; j < nf; j++) load += f[j] * d->kg_loads[j * mm + c];
        if (accel) for (int k = 0; k < 6; k++) acc += a[k] * d->kg_accel[k * mm + c];
        Kg[c] = spin + load + acc;
    }
    return Kg;
}

/* f += the generalised gravity [m g; S(q)^T A^T g; Et^T A^T g] (FloatingBody.gravity_forces). */
void body_add_gravity(const BodyData *d, const double *A, const double *q, const double *g, double *f) {
    int m = d->m;
    double ga[3], S[9], STga[3];
    matTvec3(A, g, ga);
    inv_S(d, q, S);
    matTvec3(S, ga, STga);
    for (int i = 0; i < 3; i++) { f[i] += d->mass * g[i]; f[3 + i] += STga[i]; }
    for (int k = 0; k < m; k++) {
        double s = 0.0;
        for (int i = 0; i < 3; i++) s += d->Et[i * m + k] * ga[i];
        f[6 + k] += s;
    }
}

/* Q - h (MultibodySystem.forces): gravity, interface loads at time t, minus the inertia, elastic and damping
 * forces; vdot (or NULL) for the geometric stiffness of an attached frame. */
static void forces(const BodyModel *b, const double *A, const double *q, const double *v, const double *vdot,
                   double t, double *f) {
    const BodyData *d = b->d;
    int m = d->m;
    double g[3] = {b->params[P_GX], b->params[P_GY], b->params[P_GZ]};
    quadratic_forces(b, A, q, v, f);
    for (int i = 0; i < 6 + m; i++) f[i] = -f[i];
    body_add_gravity(d, A, q, g, f);
    if (d->stiffened) {   /* minus the geometric stiffness forces K_geo q */
        const double *Kg = geometric_matrix(b, A, v, vdot, t);
        for (int k = 0; k < m; k++) {
            double s = 0.0;
            for (int l = 0; l < m; l++) s += Kg[k * m + l] * q[l];
            f[6 + k] -= s;
        }
    }
    for (int i = 0; i < d->ni; i++) {   /* G^T [F; M] */
        const double *phi = d->if_modal + 6 * m * i;
        double F[3], Mo[3], Fb[3], Mb[3], x[3], theta[3], xF[3];
        interface_load(b->u + LOAD_INPUTS * i, t - b->t_input, F, Mo);
        interface_point(d, i, q, x, theta);
        matTvec3(A, F, Fb);
        matTvec3(A, Mo, Mb);
        cross(x, Fb, xF);
        for (int c = 0; c < 3; c++) { f[c] += F[c]; f[3 + c] += xF[c] + Mb[c]; }
        for (int k = 0; k < m; k++) {
            double s = 0.0;
            for (int c = 0; c < 3; c++) s += phi[c * m + k] * Fb[c] + phi[(3 + c) * m + k] * Mb[c];
            f[6 + k] += s;
        }
    }
}

/* consistent_accelerations of a free body: M vdot = Q - h. */
static int accelerations(BodyModel *b, const double *A, const double *q, const double *v, double t, double *vdot) {
    double *M = b->work;
    mass_matrix(b->d, A, q, M);
    forces(b, A, q, v, NULL, t, vdot);
    if (!solve(b->n, M, vdot, 1)) {
        snprintf(b->error, sizeof b->error, "t = %.6g: the mass matrix is singular", t);
        return 0;
    }
    return 1;
}

int body_restart(BodyModel *b, BodyState *s) {   /* GeneralizedAlpha.start */
    if (!accelerations(b, s->A, s->q, s->v, s->t, s->vdot)) return 0;
    memcpy(s->a, s->vdot, sizeof(double) * b->n);
    return 1;
}

int body_reset(BodyModel *b, BodyState *s, double t0) {   /* slave._reset */
    double rv[3] = {b->params[P_RX0], b->params[P_RY0], b->params[P_RZ0]};
    double w[3] = {b->params[P_WX0], b->params[P_WY0], b->params[P_WZ0]};
    memset(s->x, 0, sizeof(double) * body_state_size(b->d));
    state_set_time(s, t0);
    rotation_matrix(rv, s->A);
    for (int i = 0; i < 3; i++) { s->R[i] = b->params[P_X0 + i]; s->v[i] = b->params[P_VX0 + i]; }
    matTvec3(s->A, w, s->v + 3);
    b->t_input = t0;
    body_update_damping(b);
    return body_restart(b, s);
}

/* --- generalized-alpha (GeneralizedAlpha.step, adaptive_step) ---------------------------------- */
typedef struct { double am, af, gamma, beta; } Alpha;

static Alpha alpha_parameters(double rho) {   /* AlphaParameters.from_rho */
    Alpha p;
    rho = rho < 0.0 ? 0.0 : rho > 1.0 ? 1.0 : rho;
    p.am = (2 * rho - 1) / (rho + 1);
    p.af = rho / (rho + 1);
    p.gamma = 0.5 + p.af - p.am;
    p.beta = 0.25 * (p.gamma + 0.5) * (p.gamma + 0.5);
    return p;
}

/* The trial state for accelerations vdot: a1, and the configuration moved by dx with velocities v1. */
static void trial(const BodyModel *b, const Alpha *p, const BodyState *s, double h, const double *vdot, BodyState *o) {
    int n = b->n;
    double dx[6], Rm[9];
    for (int k = 0; k < n; k++) {
        double a1 = (p->af * s->vdot[k] - p->am * s->a[k] + (1 - p->af) * vdot[k]) / (1 - p->am);
        double d = h * s->v[k] + h * h * ((0.5 - p->beta) * s->a[k] + p->beta * a1);
        o->a[k] = a1;
        o->v[k] = s->v[k] + h * ((1 - p->gamma) * s->a[k] + p->gamma * a1);
        o->vdot[k] = vdot[k];
        if (k < 6) dx[k] = d;
        else o->q[k - 6] = s->q[k - 6] + d;
    }
    for (int i = 0; i < 3; i++) o->R[i] = s->R[i] + dx[i];
    rotation_matrix(dx + 3, Rm);
    matmul3(s->A, Rm, o->A);
    state_set_time(o, s->t + h);
}

/* S (n x n) += FloatingBody.acceleration_inertia: d(K_accel(a) q)/d(Rddot, Omega_dot) in the modal rows. */
static void add_accel_jacobian(const BodyModel *b, const double *A, const double *q, double *S) {
    int n = b->n, m = b->d->m;
    for (int c = 0; d_accel(b) && c < 6; c++) {
        const double *K = b->d->kg_accel + c * m * m;
        for (int k = 0; k < m; k++) {
            double Pq = 0.0;
            for (int l = 0; l < m; l++) Pq += K[k * m + l] * q[l];
            if (c < 3) S[(6 + k) * n + 3 + c] += Pq;                        /* a_c = Omega_dot_c */
            else for (int j = 0; j < 3; j++) S[(6 + k) * n + j] += Pq * A[3 * j + c - 3];   /* A^T Rddot */
        }
    }
}

/* The iteration matrix S = M + (gamma' C + K + K_geo) / beta' (GeneralizedAlpha._refactor), into S. */
static void iteration_matrix(BodyModel *b, const BodyState *out, const double *M, const double *vdot, double t1,
                             double beta_p, double gamma_p, double *S) {
    int n = b->n, m = b->d->m;
    memcpy(S, M, sizeof(double) * n * n);
    for (int k = 0; k < m; k++) S[(6 + k) * n + 6 + k] += (gamma_p * b->damping[k] + b->d->omega2[k]) / beta_p;
    if (b->d->stiffened) {   /* stiffened modes: their geometric stiffness joins the modal one */
        const double *Kg = geometric_matrix(b, out->A, out->v, vdot, t1);
        for (int k = 0; k < m; k++)
            for (int l = 0; l < m; l++) S[(6 + k) * n + 6 + l] += Kg[k * m + l] / beta_p;
        add_accel_jacobian(b, out->A, out->q, S);
    }
}

/* GeneralizedAlpha.step: the matrix made at the first iteration serves the step's later ones unless a
 * correction shrinks by less than REUSE_RATE; the iteration ends on the residual, or when the linear
 * rate theta of the corrections leaves at most theta / (1 - theta) |delta| to go. */
#define REUSE_RATE 0.1
static int alpha_step(BodyModel *b, const Alpha *p, const BodyState *s, double h, BodyState *out) {
    int n = b->n;
    double *M = b->work, *S = M + n * n, *r = S + n * n, *vdot = r + n, *f = vdot + n, *rhs = f + n;
    double *kept = b->work + 2 * n * n + 8 * n + body_state_size(b->d) + 12 * b->d->ni * n;
    double beta_p = (1 - p->am) / (h * h * p->beta * (1 - p->af)), gamma_p = p->gamma / (h * p->beta);
    double tol = b->params[P_NEWTON_TOLERANCE], scale = 1.0, t1 = s->t + h, delta_prev = INFINITY;
    memcpy(vdot, s->vdot, sizeof(double) * n);
    for (int it = 1; it <= MAX_NEWTON; it++) {
        trial(b, p, s, h, vdot, out);
        mass_matrix(b->d, out->A, out->q, M);
        forces(b, out->A, out->q, out->v, vdot, t1, f);
        double Mv_max = 0.0;
        for (int i = 0; i < n; i++) {
            double Mv = 0.0;
            for (int j = 0; j < n; j++) Mv += M[i * n + j] * vdot[j];
            r[i] = Mv - f[i];
            if (fabs(Mv) > Mv_max) Mv_max = fabs(Mv);
        }
        double rmax = maxabs(r, n);
        if (it == 1) scale = fmax(fmax(Mv_max, rmax), 1.0);
        if (it > 1 && rmax <= tol * scale) return it - 1;
        if (it == 1) iteration_matrix(b, out, M, vdot, t1, beta_p, gamma_p, kept);
        double size = 0.0;
        for (int attempt = 0; attempt < 2; attempt++) {
            memcpy(S, kept, sizeof(double) * n * n);
            for (int i = 0; i < n; i++) rhs[i] = -r[i];
            if (!solve(n, S, rhs, 1)) {
                snprintf(b->error, sizeof b->error, "t = %.6g: the iteration matrix is singular", t1);
                return -1;
            }
            size = maxabs(rhs, n);
            if (it == 1 || attempt == 1 || size <= REUSE_RATE * delta_prev) break;
            iteration_matrix(b, out, M, vdot, t1, beta_p, gamma_p, kept);   /* too slow: refactor here */
        }
        int finite = 1;
        for (int i = 0; i < n; i++) { vdot[i] += rhs[i]; finite = finite && isfinite(vdot[i]); }
        if (!finite) break;
        double rate = size / delta_prev, left = rate < REUSE_RATE ? rate / (1 - rate) * size : INFINITY;
        if (it > 1 && left <= tol * fmax(maxabs(vdot, n), 1.0)) {
            trial(b, p, s, h, vdot, out);
            return it;
        }
        delta_prev = size;
    }
    snprintf(b->error, sizeof b->error, "t = %.6g: Newton did not converge in %d iterations with h = %g; "
             "take a smaller step", t1, MAX_NEWTON, h);
    return -1;
}

/* adaptive_step: one accepted step of at most h_max to the local error tol; h is updated to the next step. */
static int adaptive_step(BodyModel *b, const Alpha *p, BodyState *s, BodyState *trial_state, double *h, double tol,
                         double h_min, double h_max, double *h_taken) {
    int size = body_state_size(b->d);
    double step = *h;
    for (;;) {
        if (step > h_max * (1 + ROUNDING)) step = h_max;   /* the last step of a doStep keeps all that is left */
        if (alpha_step(b, p, s, step, trial_state) < 0) {
            if (step / 2 < h_min) return 0;
            step /= 2;
            continue;
        }
        double err = 0.0;
        for (int k = 0; k < b->n; k++) err = fmax(err, fabs(trial_state->vdot[k] - s->vdot[k]));
        err *= step * step * fabs(p->beta - 1.0 / 6.0);
        double factor = err > 0 ? 0.9 * cbrt(tol / err) : 2.0;
        if (err <= tol) {
            memcpy(s->x, trial_state->x, sizeof(double) * size);
            s->t = trial_state->t;
            *h_taken = step;
            *h = fmin(h_max, step * fmin(2.0, fmax(0.2, factor)));
            return 1;
        }
        if (step * fmax(0.2, factor) < h_min) {
            snprintf(b->error, sizeof b->error, "t = %.6g: the step needed for tolerance %g is below min_step %g",
                     s->t, tol, h_min);
            return 0;
        }
        step *= fmax(0.2, factor);
    }
}

int body_advance(BodyModel *b, BodyState *s, double H, int substeps) {   /* slave.do_step */
    Alpha p = alpha_parameters(b->params[P_RHO_INF]);
    int n = b->n, size = body_state_size(b->d);
    double *x = b->work + 2 * n * n + 8 * n, h = H / substeps, end = s->t + H, t0 = s->t;
    BodyState next;
    body_state_bind(&next, x, b->d->m);
    if (!(h >= sqrt(DBL_MIN) && isfinite(h)) || s->t + h == s->t) {   /* generalized_alpha.step_size_problem */
        if (!(h >= sqrt(DBL_MIN) && isfinite(h)))
            snprintf(b->error, sizeof b->error, "the integration step must be a finite number of at least %.2g s "
                     "(the integrator divides by its square), got %g", sqrt(DBL_MIN), h);
        else
            snprintf(b->error, sizeof b->error, "the integration step %g s does not move the time %g s: it is below "
                     "the time's resolution", h, s->t);
        return 0;
    }
    if (!body_restart(b, s)) return 0;
    if (b->params[P_TOLERANCE] > 0) {
        double h_next = h, taken;
        while (end - s->t > 1e-12 * fmax(1.0, fabs(end))) {
            /* step_toward: a step does not pass the communication point (it overshot by up to a
             * substep, and the state was then labelled t0 + H), nor leaves a sliver of it */
            if (end - s->t <= h_next * (1 + ROUNDING)) h_next = end - s->t;
            if (!adaptive_step(b, &p, s, &next, &h_next, b->params[P_TOLERANCE], 1e-12 * fmax(1.0, H), h, &taken))
                return 0;
        }
    } else {
        for (int k = 0; k < substeps; k++) {
            if (alpha_step(b, &p, s, h, &next) < 0) return 0;
            memcpy(s->x, next.x, sizeof(double) * size);
            s->t = next.t;
        }
    }
    for (int k = 0; k < n; k++)
        if (!isfinite(s->v[k])) {
            snprintf(b->error, sizeof b->error, "non-finite velocities");
            return 0;
        }
    state_set_time(s, t0 + H);
    return 1;
}

/* --- outputs --------------------------------------------------------------------------------- */
void body_quaternion(const double *A, double *qt) {   /* slave.quaternion: w >= 0 */
    double w = sqrt(fmax(0.0, 1.0 + A[0] + A[4] + A[8])) / 2, norm;
    if (w > 1e-6) {
        qt[0] = w;
        qt[1] = (A[7] - A[5]) / (4 * w); qt[2] = (A[2] - A[6]) / (4 * w); qt[3] = (A[3] - A[1]) / (4 * w);
    } else {
        int i = 0;
        if (A[4] > A[0]) i = 1;
        if (A[8] > A[3 * i + i]) i = 2;
        int j = (i + 1) % 3, k = (i + 2) % 3;
        double s = sqrt(fmax(0.0, 1.0 + A[4 * i] - A[4 * j] - A[4 * k])) * 2;
        qt[0] = (A[3 * k + j] - A[3 * j + k]) / s;
        qt[1 + i] = s / 4; qt[1 + j] = (A[3 * j + i] + A[3 * i + j]) / s; qt[1 + k] = (A[3 * k + i] + A[3 * i + k]) / s;
    }
    norm = sqrt(qt[0] * qt[0] + qt[1] * qt[1] + qt[2] * qt[2] + qt[3] * qt[3]) * (qt[0] >= 0 ? 1 : -1);
    for (int c = 0; c < 4; c++) qt[c] /= norm;
}

void body_interface_kinematics(const BodyModel *b, const BodyState *s, int i, double *p, double *quat, double *vel) {
    const BodyData *d = b->d;
    int m = d->m;
    const double *phi = d->if_modal + 6 * m * i, *Om = s->v + 3, *qd = s->v + 6;
    double x[3], theta[3], Rm[9], Af[9], t[3], w[3];
    interface_point(d, i, s->q, x, theta);
    matvec3(s->A, x, p);
    for (int c = 0; c < 3; c++) p[c] += s->R[c];
    rotation_matrix(theta, Rm);
    matmul3(s->A, Rm, Af);
    body_quaternion(Af, quat);
    cross(Om, x, t);   /* G v = [Rd + A (Om x x + Phi_t qd); A (Om + Phi_r qd)] */
    for (int c = 0; c < 3; c++) {
        double a = 0.0, r = 0.0;
        for (int k = 0; k < m; k++) { a += phi[c * m + k] * qd[k]; r += phi[(3 + c) * m + k] * qd[k]; }
        t[c] += a;
        w[c] = Om[c] + r;
    }
    matvec3(s->A, t, t);
    matvec3(s->A, w, w);
    for (int c = 0; c < 3; c++) { vel[c] = s->v[c] + t[c]; vel[3 + c] = w[c]; }
}

/* G (6 x n) of interface i (FloatingBody.frame_kinematics). */
static void interface_jacobian(const BodyData *d, const BodyState *s, int i, double *G) {
    int m = d->m, n = 6 + m;
    const double *phi = d->if_modal + 6 * m * i;
    double x[3], theta[3], X[9], AX[9];
    interface_point(d, i, s->q, x, theta);
    skew(x, X);
    matmul3(s->A, X, AX);
    memset(G, 0, sizeof(double) * 6 * n);
    for (int r = 0; r < 3; r++) {
        G[r * n + r] = 1.0;
        for (int c = 0; c < 3; c++) { G[r * n + 3 + c] = -AX[3 * r + c]; G[(3 + r) * n + 3 + c] = s->A[3 * r + c]; }
        for (int k = 0; k < m; k++) {
            double t = 0.0, w = 0.0;
            for (int c = 0; c < 3; c++) { t += s->A[3 * r + c] * phi[c * m + k]; w += s->A[3 * r + c] * phi[(3 + c) * m + k]; }
            G[r * n + 6 + k] = t;
            G[(3 + r) * n + 6 + k] = w;
        }
    }
}

int body_accelerations(BodyModel *b, const BodyState *s, double *acc, double *mobility) {   /* slave._extras */
    const BodyData *d = b->d;
    int m = d->m, n = b->n, k6 = 6 * d->ni;
    double *vdot = b->work + 2 * n * n + 5 * n, *G = b->work + 2 * n * n + 8 * n + body_state_size(d);
    double *X = G, *Gs = X + n * k6;   /* M^-1 G^T (n, 6 ni); the stacked G (6 ni, n) */
    if (!accelerations(b, s->A, s->q, s->v, s->t, vdot)) return 0;
    for (int i = 0; i < d->ni; i++) interface_jacobian(d, s, i, Gs + 6 * n * i);
    for (int r = 0; r < n; r++)
        for (int c = 0; c < k6; c++) X[r * k6 + c] = Gs[c * n + r];
    mass_matrix(d, s->A, s->q, b->work);
    if (!solve(n, b->work, X, k6)) {
        snprintf(b->error, sizeof b->error, "the mass matrix is singular");
        return 0;
    }
    for (int r = 0; r < k6; r++)
        for (int c = 0; c < k6; c++) {
            double v = 0.0;
            for (int j = 0; j < n; j++) v += Gs[r * n + j] * X[j * k6 + c];
            mobility[r * k6 + c] = v;
        }
    const double *Om = s->v + 3, *qd = s->v + 6;
    for (int i = 0; i < d->ni; i++) {
        const double *phi = d->if_modal + 6 * m * i;
        double x[3], theta[3], t1[3], t2[3], t3[3], tq[3], rq[3], ta[3], ra[3], lin[3], ang[3];
        interface_point(d, i, s->q, x, theta);
        for (int c = 0; c < 3; c++) {
            tq[c] = rq[c] = ta[c] = ra[c] = 0.0;
            for (int k = 0; k < m; k++) {
                tq[c] += phi[c * m + k] * qd[k]; rq[c] += phi[(3 + c) * m + k] * qd[k];
                ta[c] += phi[c * m + k] * vdot[6 + k]; ra[c] += phi[(3 + c) * m + k] * vdot[6 + k];
            }
        }
        /* a = vdot_R + A (dOm x x + Om x (Om x x) + 2 Om x Phi_t qd + Phi_t qdd); alpha = A (dOm + Om x Phi_r qd + Phi_r qdd) */
        cross(vdot + 3, x, t1);
        cross(Om, x, t2);
        cross(Om, t2, t2);
        cross(Om, tq, t3);
        for (int c = 0; c < 3; c++) lin[c] = t1[c] + t2[c] + 2 * t3[c] + ta[c];
        cross(Om, rq, t1);
        for (int c = 0; c < 3; c++) ang[c] = vdot[3 + c] + t1[c] + ra[c];
        matvec3(s->A, lin, lin);
        matvec3(s->A, ang, ang);
        for (int c = 0; c < 3; c++) { acc[6 * i + c] = vdot[c] + lin[c]; acc[6 * i + 3 + c] = ang[c]; }
    }
    return 1;
}

void body_energies(BodyModel *b, const BodyState *s, double *kinetic, double *strain, double *potential) {
    const BodyData *d = b->d;
    int n = b->n;
    double *M = b->work, g[3] = {b->params[P_GX], b->params[P_GY], b->params[P_GZ]};
    mass_matrix(d, s->A, s->q, M);
    double T = 0.0, U = 0.0;
    for (int i = 0; i < n; i++) {
        double Mv = 0.0;
        for (int j = 0; j < n; j++) Mv += M[i * n + j] * s->v[j];
        T += s->v[i] * Mv;
    }
    for (int k = 0; k < d->m; k++) U += d->omega2[k] * s->q[k] * s->q[k];
    *kinetic = 0.5 * T;
    *strain = 0.5 * U;
    *potential = body_potential_energy(d, g, s->R, s->A, s->q);
}

double body_potential_energy(const BodyData *d, const double *g, const double *R, const double *A, const double *q) {
    double S[9], com[3];
    inv_S(d, q, S);   /* centre of mass -[S21, S02, S10] / m in the floating frame */
    com[0] = -S[7] / d->mass; com[1] = -S[2] / d->mass; com[2] = -S[3] / d->mass;
    matvec3(A, com, com);
    return -d->mass * (g[0] * (R[0] + com[0]) + g[1] * (R[1] + com[1]) + g[2] * (R[2] + com[2]));
}

/* validity.inertia_left of the free body: det(M + P) / det(M), P the frame-acceleration stiffening's
 * part of the inertia (add_accel_jacobian); 1 without it.  Uses the scratch of M and S. */
double body_inertia_left(BodyModel *b, const BodyState *s) {
    if (!b->d->stiffened || !d_accel(b)) return 1.0;
    int n = b->n, sign_m, sign_p;
    double *M = b->work, *S = M + n * n;
    mass_matrix(b->d, s->A, s->q, M);
    memcpy(S, M, sizeof(double) * n * n);
    add_accel_jacobian(b, s->A, s->q, S);
    int e_p, e_m;
    double with = scaled_det(n, S, &sign_p, &e_p), without = scaled_det(n, M, &sign_m, &e_m);
    return sign_p == 0 ? 0.0 : sign_p * sign_m * ldexp(with / without, e_p - e_m);
}

double body_elastic_rotation(const BodyModel *b, const BodyState *s) {
    const BodyData *d = b->d;
    double peak = 0.0;
    for (int k = 0; k < d->nrot; k++) {
        double sq = 0.0;
        for (int c = 0; c < 3; c++) {
            double r = 0.0;
            for (int j = 0; j < d->m; j++) r += d->rot_rows[(3 * k + c) * d->m + j] * s->q[j];
            sq += r * r;
        }
        if (sq > peak * peak) peak = sqrt(sq);
    }
    return peak;
}

double body_probe(const BodyModel *b, const BodyState *s, int k) {   /* ModalProbe.value */
    const BodyData *d = b->d;
    int m = d->m, cols = m + 6 * d->ni, width = d->probe_width[k], offset = 0;
    for (int j = 0; j < k; j++) offset += d->probe_rows[j] * d->probe_width[j] * cols;
    const double *P = d->probe_matrix + offset;
    /* [q; f], f the interface loads in body axes, in the Jacobians' scratch (12 ni n >= m + 6 ni) */
    double result = 0.0, best = -1.0, *x = b->work + 2 * b->n * b->n + 8 * b->n + body_state_size(d);
    memcpy(x, s->q, sizeof(double) * m);
    body_axes_loads(b, s->A, s->t, x + m);
    for (int r = 0; r < d->probe_rows[k]; r++) {
        double c[5] = {0, 0, 0, 0, 0}, value;
        for (int w = 0; w < width; w++)
            for (int j = 0; j < cols; j++) c[w] += P[(r * width + w) * cols + j] * x[j];
        if (d->probe_kind[k] == PROBE_VON_MISES) {
            value = 0.0;
            for (int w = 0; w < width; w++) value += c[w] * c[w];
            value = sqrt(value);
        } else {
            value = c[0];
        }
        switch (d->probe_reduce[k]) {
        case REDUCE_MEAN: result += value; break;
        case REDUCE_MAX: if (r == 0 || value > result) result = value; break;
        case REDUCE_MIN: if (r == 0 || value < result) result = value; break;
        default: if (fabs(value) > best) { best = fabs(value); result = value; }
        }
    }
    return d->probe_reduce[k] == REDUCE_MEAN ? result / d->probe_rows[k] : result;
}

/* The monolithic solver's kernel (shellbody/dynamics/native_kernel.py): at (R, A, q, v) the mass matrix
 * M (n x n), h (FloatingBody.quadratic_forces: inertia, elastic and damping forces) and, per interface,
 * its position p (3), orientation A_f (9) and velocity Jacobian G (6 x n) (FloatingBody.frame_kinematics).
 * ``work`` holds body_model_work_size(d) doubles. */
void body_evaluate(const BodyData *d, double *damping, double *work, const double *R, const double *A,
                   const double *q, const double *v, double *M, double *h, double *p, double *Af, double *G) {
    BodyModel b;
    BodyState s;
    int n = 6 + d->m;
    body_model_init(&b, d, NULL, damping, work);
    mass_matrix(d, A, q, M);
    quadratic_forces(&b, A, q, v, h);
    s.A = (double *)A;
    s.q = (double *)q;
    for (int i = 0; i < d->ni; i++) {
        double x[3], theta[3], Rt[9], Ax[3];
        interface_point(d, i, q, x, theta);
        matvec3(A, x, Ax);
        for (int c = 0; c < 3; c++) p[3 * i + c] = R[c] + Ax[c];
        rotation_matrix(theta, Rt);
        matmul3(A, Rt, Af + 9 * i);
        interface_jacobian(d, &s, i, G + 6 * n * i);
    }
}
