/* A multibody system's generalized-alpha step in C: see system_step.h.  Each function names the
 * Python it mirrors; the states agree with it to rounding (tests/test_native_kernel.py). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dense.h"
#include "system_step.h"

static const int JOINT_SIZE[] = {3, 5, 6, 5, 6};   /* joints.KINDS */

/* Per body, where body_evaluate writes: M (n_i x n_i), h (n_i), p (3 ni), A_f (9 ni), G (ni x 6 x n_i). */
typedef struct { double *M, *h, *p, *Af, *G; } Evaluation;

static int body_n(const SystemModel *s, int i) { return s->offsets[i + 1] - s->offsets[i]; }

static int modes_before(const SystemModel *s, int i) {   /* the offset of body i's q in the state */
    int k = 0;
    for (int j = 0; j < i; j++) k += s->data[j]->m;
    return k;
}

int system_state_size(const SystemModel *s) {
    return 12 * s->nb + modes_before(s, s->nb) + 3 * s->n + s->m;
}

static int evaluation_size(const SystemModel *s, int i) {
    int n = body_n(s, i), ni = s->data[i]->ni;
    return n * n + n + 12 * ni + 6 * n * ni;
}

int system_work_size(const SystemModel *s) {
    int N = s->n + s->m, size = 0;
    for (int i = 0; i < s->nb; i++) size += evaluation_size(s, i);
    /* trial R, A, q, v; a1, dx, M, C, g, r, f, rhs, LU, delta, vdot, lam, M vdot */
    return size + 12 * s->nb + modes_before(s, s->nb) + s->n + 2 * s->n + s->n * s->n + s->m * s->n + s->m
           + 2 * s->n + N + N * N + N + s->n + s->m + s->n;
}

/* One state's parts, bound to an array in system_step's layout. */
typedef struct { double *R, *A, *q, *v, *vdot, *a, *lam; } Parts;

static Parts bind(const SystemModel *s, double *x) {
    Parts p;
    p.R = x;
    p.A = p.R + 3 * s->nb;
    p.q = p.A + 9 * s->nb;
    p.v = p.q + modes_before(s, s->nb);
    p.vdot = p.v + s->n;
    p.a = p.vdot + s->n;
    p.lam = p.a + s->n;
    return p;
}

static void column(const double *A, int j, double *u) { u[0] = A[j]; u[1] = A[3 + j]; u[2] = A[6 + j]; }

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* The trial state at vdot (GeneralizedAlpha._newton's iterate): a1, and the bodies moved by dx with
 * velocities v1; 0 where the motion is not finite. */
static int trial(SystemModel *s, const Parts *x, double h, const double *vdot, Parts *t, double *a1, double *dx) {
    double am = s->alpha_m, af = s->alpha_f, sum = 0.0;
    for (int i = 0; i < s->n; i++) {
        a1[i] = (af * x->vdot[i] - am * x->a[i] + (1 - af) * vdot[i]) / (1 - am);
        dx[i] = h * x->v[i] + h * h * ((0.5 - s->beta) * x->a[i] + s->beta * a1[i]);
        t->v[i] = x->v[i] + h * ((1 - s->gamma) * x->a[i] + s->gamma * a1[i]);
        sum += dx[i] + t->v[i];
    }
    if (!isfinite(sum)) return 0;
    for (int b = 0, k = 0; b < s->nb; b++) {   /* BodyState.moved */
        const double *d = dx + s->offsets[b];
        double Rm[9];
        int m = s->data[b]->m;
        for (int c = 0; c < 3; c++) t->R[3 * b + c] = x->R[3 * b + c] + d[c];
        rotation_matrix(d + 3, Rm);
        matmul3(x->A + 9 * b, Rm, t->A + 9 * b);
        for (int j = 0; j < m; j++) t->q[k + j] = x->q[k + j] + d[6 + j];
        k += m;
    }
    return 1;
}

/* A joint's frame: position, orientation (turned onto the joint's axes) and velocity Jacobian (NULL: ground). */
typedef struct { const double *p; double A[9]; const double *G; int body; } Frame;

static Frame frame_of(const SystemModel *s, const Evaluation *e, int j, int side) {
    Frame f;
    int body = side ? s->joint_b[j] : s->joint_a[j], k = side ? s->joint_fb[j] : s->joint_fa[j];
    const double *A;
    f.body = body;
    if (body < 0) { f.p = s->ground_p + 3 * k; A = s->ground_A + 9 * k; f.G = NULL; }
    else { f.p = e[body].p + 3 * k; A = e[body].Af + 9 * k; f.G = e[body].G + 6 * body_n(s, body) * k; }
    if (s->joint_turned[j]) matmul3(A, s->joint_axes + 9 * j, f.A);   /* Joint.oriented */
    else memcpy(f.A, A, sizeof f.A);
    return f;
}

/* g (k) and the rows ra, rb (k x 6) over each frame's own (velocity, angular velocity): Joint.frame_rows. */
static void frame_rows(const SystemModel *s, int j, const Frame *a, const Frame *b, double *g, double *ra, double *rb) {
    /* the axis pairs (i of a, j of b) whose dot products vanish: joints.DOT_PAIRS */
    static const int PAIRS[5][3][2] = {{{0}}, {{0, 2}, {1, 2}}, {{0, 1}, {1, 2}, {2, 0}}, {{0, 2}, {1, 2}, {0, 1}},
                                       {{0, 2}, {1, 2}}};
    static const int NPAIRS[5] = {0, 2, 3, 3, 2};
    int kind = s->joint_kind[j], k = JOINT_SIZE[kind], row = 0;
    memset(ra, 0, sizeof(double) * 6 * k);
    memset(rb, 0, sizeof(double) * 6 * k);
    if (kind != JOINT_PRISMATIC) {
        for (int c = 0; c < 3; c++) { g[c] = a->p[c] - b->p[c]; ra[6 * c + c] = 1.0; rb[6 * c + c] = -1.0; }
        row = 3;
    } else {
        double d[3], u[3], ud[3];
        for (int c = 0; c < 3; c++) d[c] = b->p[c] - a->p[c];
        for (int i = 0; i < 2; i++) {
            column(a->A, i, u);
            g[i] = dot3(u, d);
            cross(u, d, ud);
            for (int c = 0; c < 3; c++) { ra[6 * i + c] = -u[c]; ra[6 * i + 3 + c] = ud[c]; rb[6 * i + c] = u[c]; }
        }
        row = 2;
    }
    for (int q = 0; q < NPAIRS[kind]; q++, row++) {
        double u[3], w[3], uw[3];
        column(a->A, PAIRS[kind][q][0], u);
        column(b->A, PAIRS[kind][q][1], w);
        g[row] = dot3(u, w);
        cross(u, w, uw);
        for (int c = 0; c < 3; c++) { ra[6 * row + 3 + c] = uw[c]; rb[6 * row + 3 + c] = -uw[c]; }
    }
    if (kind == JOINT_DRIVEN) {   /* cos(f) x_a . y_b - sin(f) x_a . x_b */
        double f = s->drive[2 * j], cf = cos(f), sf = sin(f), xa[3], xb[3], yb[3], cy[3], cx[3];
        column(a->A, 0, xa);
        column(b->A, 0, xb);
        column(b->A, 1, yb);
        cross(xa, yb, cy);
        cross(xa, xb, cx);
        g[k - 1] = cf * dot3(xa, yb) - sf * dot3(xa, xb);
        for (int c = 0; c < 3; c++) {
            ra[6 * (k - 1) + 3 + c] = cf * cy[c] - sf * cx[c];
            rb[6 * (k - 1) + 3 + c] = -ra[6 * (k - 1) + 3 + c];
        }
    }
}

/* C[rows, block of the frame's body] += r (k x 6) G (6 x n_body). */
static void add_rows(const SystemModel *s, double *C, int row, int k, const double *r, const Frame *f) {
    int nb = body_n(s, f->body), off = s->offsets[f->body];
    for (int i = 0; i < k; i++)
        for (int c = 0; c < nb; c++) {
            double sum = 0.0;
            for (int l = 0; l < 6; l++) sum += r[6 * i + l] * f->G[l * nb + c];
            C[(row + i) * s->n + off + c] += sum;
        }
}

/* Each body's evaluation in the scratch; returns the scratch after them. */
static double *bind_evaluations(const SystemModel *s, Evaluation *e) {
    double *w = s->scratch;
    for (int b = 0; b < s->nb; b++) {
        int nb = body_n(s, b), ni = s->data[b]->ni;
        e[b].M = w; e[b].h = w + nb * nb; e[b].p = e[b].h + nb; e[b].Af = e[b].p + 3 * ni; e[b].G = e[b].Af + 9 * ni;
        w += evaluation_size(s, b);
    }
    return w;
}

/* The bodies at state t (MultibodySystem.configure). */
static void evaluate_bodies(SystemModel *s, const Parts *t, Evaluation *e) {
    for (int b = 0, k = 0; b < s->nb; b++) {
        body_evaluate(s->data[b], s->damping[b], s->work[b], t->R + 3 * b, t->A + 9 * b, t->q + k,
                      t->v + s->offsets[b], e[b].M, e[b].h, e[b].p, e[b].Af, e[b].G);
        k += s->data[b]->m;
    }
}

static int has_gravity(const SystemModel *s) {
    return s->gravity[0] != 0.0 || s->gravity[1] != 0.0 || s->gravity[2] != 0.0;
}

/* Evaluate the bodies at the trial state, then M, g, C and the forces Q - h (MultibodySystem.configure,
 * mass, constraints, forces). */
static void evaluate(SystemModel *s, const Parts *t, Evaluation *e, double *M, double *C, double *g, double *f) {
    int n = s->n;
    memset(M, 0, sizeof(double) * n * n);
    memset(C, 0, sizeof(double) * s->m * n);
    evaluate_bodies(s, t, e);
    for (int b = 0, k = 0; b < s->nb; b++) {
        int nb = body_n(s, b), off = s->offsets[b];
        for (int i = 0; i < nb; i++) {
            memcpy(M + (off + i) * n + off, e[b].M + i * nb, sizeof(double) * nb);
            f[off + i] = -e[b].h[i];
        }
        if (has_gravity(s))
            body_add_gravity(s->data[b], t->A + 9 * b, t->q + k, s->gravity, f + off);
        k += s->data[b]->m;
    }
    for (int l = 0; l < s->nl; l++) {   /* G^T [force; torque] */
        int b = s->load_body[l], nb = body_n(s, b);
        const double *G = e[b].G + 6 * nb * s->load_frame[l], *w = s->load_values + 6 * l;
        for (int c = 0; c < nb; c++) {
            double sum = 0.0;
            for (int r = 0; r < 6; r++) sum += G[r * nb + c] * w[r];
            f[s->offsets[b] + c] += sum;
        }
    }
    for (int j = 0, row = 0; j < s->nj; j++) {
        double ra[36], rb[36];
        int k = JOINT_SIZE[s->joint_kind[j]];
        Frame a = frame_of(s, e, j, 0), b = frame_of(s, e, j, 1);
        frame_rows(s, j, &a, &b, g + row, ra, rb);
        add_rows(s, C, row, k, ra, &a);
        if (b.body >= 0) add_rows(s, C, row, k, rb, &b);
        row += k;
    }
}

/* The LU factors (partial pivoting) of [[M + diag((gamma' c + k) / beta'), C^T], [C, 0]]
 * (GeneralizedAlpha._refactor, which inverts it: NumPy has no LU solve; here one factorisation and
 * two triangular solves an iteration cost a third of an inversion and its products at 100 modes). */
static int refactor(SystemModel *s, const double *M, const double *C, double beta_p, double gamma_p, double *lu) {
    int n = s->n, N = n + s->m, *piv = s->pivots;
    memset(lu, 0, sizeof(double) * N * N);
    for (int i = 0; i < n; i++) {
        memcpy(lu + i * N, M + i * n, sizeof(double) * n);
        lu[i * N + i] += (gamma_p * s->c[i] + s->k[i]) / beta_p;
    }
    for (int r = 0; r < s->m; r++)
        for (int c = 0; c < n; c++) lu[(n + r) * N + c] = lu[c * N + n + r] = C[r * n + c];
    s->factorizations++;
    return lu_factor(N, lu, piv);
}

static void apply(const SystemModel *s, const double *lu, const double *rhs, double *x) {   /* x = A^-1 rhs */
    int N = s->n + s->m;
    memcpy(x, rhs, sizeof(double) * N);
    for (int c = 0; c < N; c++) {
        int p = s->pivots[c];
        if (p != c) { double t = x[c]; x[c] = x[p]; x[p] = t; }
    }
    for (int r = 1; r < N; r++) {
        double sum = x[r];
        for (int c = 0; c < r; c++) sum -= lu[r * N + c] * x[c];
        x[r] = sum;
    }
    for (int r = N - 1; r >= 0; r--) {
        double sum = x[r];
        for (int c = r + 1; c < N; c++) sum -= lu[r * N + c] * x[c];
        x[r] = sum / lu[r * N + r];
    }
}

static int fail(SystemModel *s, double t1, const char *why) {
    snprintf(s->error, sizeof s->error, "t = %.6g: %s", t1, why);
    return -1;
}

int system_step(SystemModel *s, const double *x_in, double t1, double h, double *x_out) {
    int n = s->n, m = s->m, N = n + m, size = system_state_size(s);
    Evaluation e[s->nb > 0 ? s->nb : 1];
    double *w = bind_evaluations(s, e);
    double *trial_x = w, *a1 = trial_x + 12 * s->nb + modes_before(s, s->nb) + n, *dx = a1 + n, *M = dx + n,
           *C = M + n * n, *g = C + m * n, *r = g + m, *f = r + n, *rhs = f + n, *lu = rhs + N,
           *delta = lu + N * N, *vdot = delta + N, *lam = vdot + n, *Mv = lam + m;
    Parts x = bind(s, (double *)x_in), t = bind(s, trial_x);
    double p_beta = (1 - s->alpha_m) / (h * h * s->beta * (1 - s->alpha_f)), p_gamma = s->gamma / (h * s->beta);
    double scale = 1.0, delta_prev = INFINITY;
    memcpy(vdot, x.vdot, sizeof(double) * n);
    memcpy(lam, x.lam, sizeof(double) * m);
    for (int it = 1; it <= s->max_iter; it++) {
        if (!trial(s, &x, h, vdot, &t, a1, dx)) return fail(s, t1, "the step diverged (non-finite motion)");
        evaluate(s, &t, e, M, C, g, f);
        for (int i = 0; i < n; i++) {
            double mv = 0.0, ctl = 0.0;
            for (int j = 0; j < n; j++) mv += M[i * n + j] * vdot[j];
            for (int c = 0; c < m; c++) ctl += C[c * n + i] * lam[c];
            Mv[i] = mv;
            r[i] = mv + ctl - f[i];
        }
        s->evaluations++;
        double gap = maxabs(g, m);
        if (it == 1) {
            double a = maxabs(Mv, n), b = maxabs(r, n);
            scale = fmax(fmax(a, b), 1.0);
        }
        int converged = it > 1 && maxabs(r, n) <= s->tol * scale && gap <= s->tol;
        if (!converged) {
            for (int i = 0; i < n; i++) rhs[i] = -r[i];
            for (int c = 0; c < m; c++) rhs[n + c] = -p_beta * g[c];
            if (it == 1 && !refactor(s, M, C, p_beta, p_gamma, lu))
                return fail(s, t1, "the iteration matrix is singular");
            apply(s, lu, rhs, delta);
            double step = maxabs(delta, n);
            if (it > 1 && step > s->reuse_rate * delta_prev) {   /* converging too slowly: rebuild here */
                if (!refactor(s, M, C, p_beta, p_gamma, lu))
                    return fail(s, t1, "the iteration matrix is singular");
                apply(s, lu, rhs, delta);
                step = maxabs(delta, n);
            }
            for (int i = 0; i < n; i++) vdot[i] += delta[i];
            for (int c = 0; c < m; c++) lam[c] += delta[n + c];
            if (!isfinite(maxabs(vdot, n))) break;
            double rate = step / delta_prev, left = rate < s->reuse_rate ? rate / (1 - rate) * step : INFINITY;
            if (it > 1 && left <= s->tol * fmax(maxabs(vdot, n), 1.0) && gap <= s->tol) {
                if (!trial(s, &x, h, vdot, &t, a1, dx)) return fail(s, t1, "the step diverged (non-finite motion)");
                converged = 2;
            }
            delta_prev = step;
        }
        if (converged) {
            Parts o = bind(s, x_out);
            memcpy(x_out, trial_x, sizeof(double) * (size - 2 * n - m));   /* R, A, q, v */
            memcpy(o.vdot, vdot, sizeof(double) * n);
            memcpy(o.a, a1, sizeof(double) * n);
            memcpy(o.lam, lam, sizeof(double) * m);
            return converged == 2 ? it : it - 1;
        }
    }
    return fail(s, t1, "Newton did not converge");
}

int system_measures_size(const SystemModel *s) {
    int size = MEASURE_JOINTS + 2 * s->nj;
    for (int b = 0; b < s->nb; b++) size += 18 * s->data[b]->ni;
    return size;
}

/* omega . u, omega the angular velocity of a frame (rows 3-5 of its G) of a body moving at v; 0 on the ground. */
static double spin_along(const SystemModel *s, const Frame *f, const double *v, const double *u) {
    if (f->body < 0) return 0.0;
    int nb = body_n(s, f->body);
    double sum = 0.0;
    for (int r = 0; r < 3; r++) {
        double w = 0.0;
        for (int c = 0; c < nb; c++) w += f->G[(3 + r) * nb + c] * v[s->offsets[f->body] + c];
        sum += w * u[r];
    }
    return sum;
}

/* load (6) -= r^T lambda over a joint's k rows. */
static void subtract_reaction(double *load, const double *r, const double *lam, int k) {
    for (int c = 0; c < 6; c++)
        for (int i = 0; i < k; i++) load[c] -= r[6 * i + c] * lam[i];
}

void system_measures(SystemModel *s, const double *x_in, double *out) {
    Evaluation e[s->nb > 0 ? s->nb : 1];
    bind_evaluations(s, e);
    Parts x = bind(s, (double *)x_in);
    evaluate_bodies(s, &x, e);
    double kinetic = 0.0, strain = 0.0, potential = 0.0, damping = 0.0, applied = 0.0, driven = 0.0, gap = 0.0;
    double *joints = out + MEASURE_JOINTS, *frames = joints + 2 * s->nj, *slot[s->nb > 0 ? s->nb : 1];
    for (int b = 0, k = 0, f = 0; b < s->nb; b++) {   /* MultibodySystem.energies; the frames' poses */
        const BodyData *d = s->data[b];
        int nb = body_n(s, b);
        const double *v = x.v + s->offsets[b];
        for (int i = 0; i < nb; i++) {
            double Mv = 0.0;
            for (int j = 0; j < nb; j++) Mv += e[b].M[i * nb + j] * v[j];
            kinetic += 0.5 * v[i] * Mv;
        }
        for (int j = 0; j < d->m; j++) strain += 0.5 * d->omega2[j] * x.q[k + j] * x.q[k + j];
        if (has_gravity(s)) potential += body_potential_energy(d, s->gravity, x.R + 3 * b, x.A + 9 * b, x.q + k);
        slot[b] = frames + 18 * f;
        for (int i = 0; i < d->ni; i++) {
            memcpy(slot[b] + 18 * i, e[b].p + 3 * i, sizeof(double) * 3);
            memcpy(slot[b] + 18 * i + 3, e[b].Af + 9 * i, sizeof(double) * 9);
            memset(slot[b] + 18 * i + 12, 0, sizeof(double) * 6);
        }
        k += d->m;
        f += d->ni;
    }
    for (int i = 0; i < s->n; i++) damping += s->c[i] * x.v[i] * x.v[i];
    for (int l = 0; l < s->nl; l++) {   /* Transient._power: w . (G v); the load on its frame */
        int b = s->load_body[l], nb = body_n(s, b);
        const double *G = e[b].G + 6 * nb * s->load_frame[l], *w = s->load_values + 6 * l;
        for (int r = 0; r < 6; r++) {
            double Gv = 0.0;
            for (int c = 0; c < nb; c++) Gv += G[r * nb + c] * x.v[s->offsets[b] + c];
            applied += w[r] * Gv;
            slot[b][18 * s->load_frame[l] + 12 + r] += w[r];
        }
    }
    for (int j = 0, row = 0; j < s->nj; j++) {
        double g[6], ra[36], rb[36], xa[3], xb[3], yb[3], zb[3];
        int k = JOINT_SIZE[s->joint_kind[j]];
        Frame a = frame_of(s, e, j, 0), b = frame_of(s, e, j, 1);
        frame_rows(s, j, &a, &b, g, ra, rb);
        double m = maxabs(g, k);
        gap = isnan(m) || m > gap ? m : gap;
        column(a.A, 0, xa);
        column(b.A, 0, xb);
        column(b.A, 1, yb);
        column(b.A, 2, zb);
        if (s->joint_kind[j] == JOINT_DRIVEN) {   /* lambda . g_t, g_t = -f' (sin(f) x_a . y_b + cos(f) x_a . x_b) */
            double f = s->drive[2 * j], fd = s->drive[2 * j + 1];
            driven += x.lam[row + k - 1] * -fd * (sin(f) * dot3(xa, yb) + cos(f) * dot3(xa, xb));
        }
        /* Joint.angle_and_rate: atan2(x_a . y_b, x_a . x_b), (omega_a - omega_b) . z_b */
        joints[2 * j] = atan2(dot3(xa, yb), dot3(xa, xb));
        joints[2 * j + 1] = spin_along(s, &a, x.v, zb) - spin_along(s, &b, x.v, zb);
        subtract_reaction(slot[a.body] + 18 * s->joint_fa[j] + 12, ra, x.lam + row, k);
        if (b.body >= 0) subtract_reaction(slot[b.body] + 18 * s->joint_fb[j] + 12, rb, x.lam + row, k);
        row += k;
    }
    for (int b = 0; b < s->nb; b++)   /* the interface loads in the body's axes */
        for (int i = 0; i < s->data[b]->ni; i++) {
            double *load = slot[b] + 18 * i + 12;
            matTvec3(x.A + 9 * b, load, load);
            matTvec3(x.A + 9 * b, load + 3, load + 3);
        }
    out[MEASURE_KINETIC] = kinetic;
    out[MEASURE_STRAIN] = strain;
    out[MEASURE_POTENTIAL] = potential;
    out[MEASURE_RESIDUAL] = gap;
    out[MEASURE_APPLIED] = applied;
    out[MEASURE_DAMPING] = damping;
    out[MEASURE_DRIVEN] = driven;
}
