/* Exponential collocation for a linear system with a few nonlinear scalar inputs (a Lur'e system),
 * x' = A x + b0 + b1 t + B psi(C x + d0 + d1 t), in the modal coordinates z (x = Re(V z), A V = V diag(lam)).
 *
 * Compiled and loaded by model/solve/lure_exp.py (which documents the method); this file has no
 * Python in it and no global state. Every array is C-contiguous; complex arrays are numpy complex128
 * (the layout of C99 double complex). The nonlinearity is the eq. 5.2 pad friction of the rig:
 *   inputs psi = [max(-raw, 0), -mu(u_1) max(N_1, 0), ..., -mu(u_nc) max(N_nc, 0)] (np = 1 + nc)
 *   outputs y  = [raw, u_1 .. u_nc, N_1 .. N_nc] (ny = 1 + 2 nc)
 * with mu the ADAMS STEP law of model/friction/laws.py (AdamsStepLaw), parameters [mu_s, mu_d, v_s, v_d].
 */
#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef double complex cplx;

#define MAX_NODES 4
#define MAX_IN 8
#define MAX_OUT 16
#define MAX_UNKNOWNS (MAX_NODES * MAX_IN)
#define MAX_STATE 512

typedef struct {
    int n, nx, ny, np, nc, S, n_levels, K;
    long n_out;            /* rows of the output arrays */
    const double *nodes;   /* (S,) collocation nodes in (0, 1], the last = 1 */
    const double *h;       /* (n_levels,) step of each level, s: h[l] = 2^(K+1) dt / 2^l */
    /* outputs at the nodes of a step of level l from (z0, t0): y_j = Re(CE_j z0) + yc0_j + t0 yc1_j + G_j Psi */
    const cplx *CE;        /* (L,S,ny,n) */
    const double *yc0, *yc1;  /* (L,S,ny) */
    const double *G;       /* (L,S,S,ny,np) output response at node j to the input basis k */
    /* state at the end of a step: z = Ee z0 + c0 + t0 c1 + WB Psi; the same at interior output times */
    const cplx *Ee, *c0, *c1, *WB;   /* (L,n) x3, (L,S,np,n) */
    const cplx *Eo, *co0, *co1, *WBo;  /* interior output points of levels 0..K: (count,n) x3, (count,S,np,n) */
    const long *o_off;     /* (K+1,) first row of level l in the interior-output arrays */
    const cplx *Cz;        /* (ny, n) */
    const double *Vre, *Vim;  /* (nx, n): x = Vre Re z - Vim Im z */
    const double *d0, *d1; /* (ny,) */
    const double *law;     /* (4,) mu_s, mu_d, v_s, v_d */
    double newton_tol;     /* |Newton step of an input| at which it stops, relative to 1 + max |input| */
    int max_newton;
} Problem;

static void step3(double x, double x0, double h0, double x1, double h1, double *val, double *der) {
    if (x <= x0) { *val = h0; *der = 0.0; return; }
    if (x >= x1) { *val = h1; *der = 0.0; return; }
    double span = x1 - x0, d = (x - x0) / span;
    *val = h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d);
    *der = (h1 - h0) * 6.0 * d * (1.0 - d) / span;
}

/* eq. 5.2 with the project's sign (mu has the sign of v), and dmu/dv */
void adams_mu(const double *p, double v, double *mu, double *dmu) {
    double mu_s = p[0], mu_d = p[1], v_s = p[2], v_d = p[3];
    double s = fabs(v), sg = (double)((v > 0) - (v < 0));
    if (s < v_s) { step3(v, -v_s, -mu_s, v_s, mu_s, mu, dmu); return; }
    if (s <= v_d) { double a, b; step3(s, v_s, mu_s, v_d, mu_d, &a, &b); *mu = a * sg; *dmu = b; return; }
    *mu = mu_d * sg; *dmu = 0.0;
}

/* psi(y) (np,) and d psi / d y (np, ny) (J may be NULL) */
static void inputs(const Problem *P, const double *y, double *psi, double *J) {
    int nc = P->nc, ny = P->ny;
    if (J) memset(J, 0, sizeof(double) * P->np * ny);
    psi[0] = y[0] < 0 ? -y[0] : 0.0;
    if (J) J[0] = y[0] < 0 ? -1.0 : 0.0;
    for (int i = 0; i < nc; i++) {
        double mu, dmu, Nraw = y[1 + nc + i], N = Nraw > 0 ? Nraw : 0.0;
        adams_mu(P->law, y[1 + i], &mu, &dmu);
        psi[1 + i] = -mu * N;
        if (J) {
            J[(1 + i) * ny + 1 + i] = -dmu * N;
            J[(1 + i) * ny + 1 + nc + i] = Nraw > 0 ? -mu : 0.0;
        }
    }
}

/* Gaussian elimination with partial pivoting, a (m, m) overwritten, b (m,) -> solution; 1 if singular */
static int solve_small(int m, double *a, double *b) {
    for (int k = 0; k < m; k++) {
        int piv = k;
        for (int i = k + 1; i < m; i++) if (fabs(a[i * m + k]) > fabs(a[piv * m + k])) piv = i;
        if (a[piv * m + k] == 0.0) return 1;
        if (piv != k) {
            for (int j = 0; j < m; j++) { double t = a[k * m + j]; a[k * m + j] = a[piv * m + j]; a[piv * m + j] = t; }
            double t = b[k]; b[k] = b[piv]; b[piv] = t;
        }
        for (int i = k + 1; i < m; i++) {
            double f = a[i * m + k] / a[k * m + k];
            for (int j = k; j < m; j++) a[i * m + j] -= f * a[k * m + j];
            b[i] -= f * b[k];
        }
    }
    for (int k = m - 1; k >= 0; k--) {
        double s = b[k];
        for (int j = k + 1; j < m; j++) s -= a[k * m + j] * b[j];
        b[k] = s / a[k * m + k];
    }
    return 0;
}

static void outputs_of(const Problem *P, const cplx *z, double t, double *y) {
    for (int r = 0; r < P->ny; r++) {
        double s = 0.0;
        const cplx *c = P->Cz + (size_t)r * P->n;
        for (int k = 0; k < P->n; k++) s += creal(c[k]) * creal(z[k]) - cimag(c[k]) * cimag(z[k]);
        y[r] = s + P->d0[r] + P->d1[r] * t;
    }
}

static void to_state(const Problem *P, const cplx *z, double *x) {
    int n = P->n;
    for (int r = 0; r < P->nx; r++) {
        double s = 0.0;
        const double *a = P->Vre + (size_t)r * n, *b = P->Vim + (size_t)r * n;
        for (int k = 0; k < n; k++) s += a[k] * creal(z[k]) - b[k] * cimag(z[k]);
        x[r] = s;
    }
}

/* the degree S-1 polynomial through the node values Psi (S, np) at s (in units of its step) */
static void poly_at(const Problem *P, const double *Psi, double s, double *out) {
    int S = P->S, np = P->np;
    for (int i = 0; i < np; i++) out[i] = 0.0;
    for (int k = 0; k < S; k++) {
        double l = 1.0;
        for (int q = 0; q < S; q++) if (q != k) l *= (s - P->nodes[q]) / (P->nodes[k] - P->nodes[q]);
        for (int i = 0; i < np; i++) out[i] += l * Psi[k * np + i];
    }
}

static double residual_max(const Problem *P, const double *G, const double *yf, const double *Psi, double *val,
                           double *Jp, double *res) {
    int S = P->S, ny = P->ny, np = P->np;
    double y[MAX_OUT], worst = 0.0;
    for (int j = 0; j < S; j++) {
        for (int r = 0; r < ny; r++) {
            double s = yf[j * ny + r];
            for (int k = 0; k < S; k++)
                for (int i = 0; i < np; i++) s += G[(((size_t)j * S + k) * ny + r) * np + i] * Psi[k * np + i];
            y[r] = s;
        }
        inputs(P, y, val + j * np, Jp + (size_t)j * np * ny);
        for (int i = 0; i < np; i++) {
            res[j * np + i] = Psi[j * np + i] - val[j * np + i];
            double a = fabs(res[j * np + i]) / (1.0 + fabs(val[j * np + i]));
            if (a > worst) worst = a;
        }
    }
    return worst;
}

/* z(tau) of a step from (z0, t0) whose inputs are the polynomial through Psi (S, np), with the
 * precomputed e, c0, c1 (n,) and wb (S, np, n) of tau */
static void propagate(const Problem *P, const cplx *e, const cplx *c0, const cplx *c1, const cplx *wb,
                      const cplx *z0, double t0, const double *Psi, cplx *z) {
    int n = P->n, m = P->S * P->np;
    for (int k = 0; k < n; k++) z[k] = e[k] * z0[k] + c0[k] + t0 * c1[k];
    for (int u = 0; u < m; u++) {
        double a = Psi[u];
        const cplx *w = wb + (size_t)u * n;
        for (int k = 0; k < n; k++) z[k] += a * w[k];
    }
}

/* One collocation step of level lv from (z0, t0), Newton started at the node values guess (S, np).
 * Returns 0 with z1 (n,) and the node values Psi (S, np), or 1 (Newton did not converge). */
static int colloc(const Problem *P, int lv, const cplx *z0, double t0, const double *guess, cplx *z1,
                  double *Psi, long *iters) {
    int n = P->n, ny = P->ny, np = P->np, S = P->S, m = S * np;
    const double *G = P->G + (size_t)lv * S * S * ny * np;
    const cplx *CE = P->CE + (size_t)lv * S * ny * n;
    const double *yc0 = P->yc0 + (size_t)lv * S * ny, *yc1 = P->yc1 + (size_t)lv * S * ny;
    double yf[MAX_NODES * MAX_OUT];
    for (int u = 0; u < S * ny; u++) {
        const cplx *c = CE + (size_t)u * n;
        double acc = yc0[u] + t0 * yc1[u];
        for (int k = 0; k < n; k++) acc += creal(c[k]) * creal(z0[k]) - cimag(c[k]) * cimag(z0[k]);
        yf[u] = acc;
    }
    double val[MAX_UNKNOWNS], res[MAX_UNKNOWNS], Jp[MAX_NODES * MAX_IN * MAX_OUT];
    double jac[MAX_UNKNOWNS * MAX_UNKNOWNS], d[MAX_UNKNOWNS], trial[MAX_UNKNOWNS];
    memcpy(Psi, guess, sizeof(double) * m);
    double rmax = residual_max(P, G, yf, Psi, val, Jp, res);
    int ok = 0;
    for (int it = 0; it < P->max_newton; it++) {
        (*iters)++;
        for (int j = 0; j < S; j++)
            for (int i = 0; i < np; i++) {
                int row = j * np + i;
                const double *jp = Jp + ((size_t)j * np + i) * ny;
                for (int u = 0; u < m; u++) jac[row * m + u] = (row == u ? 1.0 : 0.0);
                for (int r = 0; r < ny; r++) {        /* an input depends on 1 or 2 outputs: skip the zeros */
                    if (jp[r] == 0.0) continue;
                    for (int k = 0; k < S; k++) {
                        const double *g = G + (((size_t)j * S + k) * ny + r) * np;
                        for (int l = 0; l < np; l++) jac[row * m + k * np + l] -= jp[r] * g[l];
                    }
                }
                d[row] = -res[row];
            }
        if (solve_small(m, jac, d)) return 1;
        /* damped Newton: halve the step while the residual grows (at most 6 times) */
        double lam = 1.0, rnew = 0.0, step_max = 0.0, scale = 0.0;
        for (int tries = 0; tries < 7; tries++) {
            for (int u = 0; u < m; u++) trial[u] = Psi[u] + lam * d[u];
            rnew = residual_max(P, G, yf, trial, val, Jp, res);
            if (rnew <= rmax || tries == 6) break;
            lam *= 0.5;
        }
        for (int u = 0; u < m; u++) {
            double a = fabs(lam * d[u]);
            if (a > step_max) step_max = a;
            if (fabs(trial[u]) > scale) scale = fabs(trial[u]);
            Psi[u] = trial[u];
        }
        rmax = rnew;
        if (step_max <= P->newton_tol * (1.0 + scale)) { ok = 1; break; }
    }
    if (!ok) return 1;
    size_t o = (size_t)lv * n;
    propagate(P, P->Ee + o, P->c0 + o, P->c1 + o, P->WB + o * m, z0, t0, Psi, z1);
    return 0;
}

/* colloc from a guess, then (if that fails) from the constant input psi0 (np,) */
static int colloc2(const Problem *P, int lv, const cplx *z0, double t0, const double *guess, const double *psi0,
                   cplx *z1, double *Psi, long *iters) {
    if (guess && colloc(P, lv, z0, t0, guess, z1, Psi, iters) == 0) return 0;
    double flat[MAX_UNKNOWNS];
    for (int j = 0; j < P->S; j++) memcpy(flat + j * P->np, psi0, sizeof(double) * P->np);
    return colloc(P, lv, z0, t0, flat, z1, Psi, iters);
}

/* an output row: the modal state (the caller forms x = Re(V z) for all rows at once), outputs, inputs */
static void write_row(const Problem *P, const cplx *z, double t, cplx *Zo, double *Y, double *U, long row) {
    double y[MAX_OUT];
    if (row >= P->n_out) return;          /* never past the arrays (the run then reports -2) */
    memcpy(Zo + (size_t)row * P->n, z, sizeof(cplx) * P->n);
    outputs_of(P, z, t, y);
    memcpy(Y + (size_t)row * P->ny, y, sizeof(double) * P->ny);
    inputs(P, y, U + (size_t)row * P->np, NULL);
}

/* the interior output points of a step of level lv from (z0, t0) with node values Psi */
static long interior(const Problem *P, int lv, const cplx *z0, double t0, const double *Psi, double dt, cplx *X,
                     double *Y, double *U, long row) {
    if (lv > P->K) return row;
    int n = P->n, S = P->S;
    long count = ((long)1 << (P->K + 1 - lv)) - 1, first = P->o_off[lv];
    cplx z[MAX_STATE];
    for (long i = 0; i < count; i++) {
        size_t o = (size_t)(first + i);
        propagate(P, P->Eo + o * n, P->co0 + o * n, P->co1 + o * n, P->WBo + o * S * P->np * n, z0, t0, Psi, z);
        write_row(P, z, t0 + (double)(i + 1) * dt, X, Y, U, row++);
    }
    return row;
}

/* Integrate from z (n,) at t = 0 over n_out - 1 output intervals dt = h[K+1]. An accepted step of
 * level lv >= 1 (advance h[lv] <= 2^K dt) is two collocation steps of level lv + 1 checked against one
 * of level lv (step doubling; error: weighted RMS of the state difference with CVODES's weights
 * rtol |x| + atol); Newton starts from the previous step's polynomial. X (n_out, n) modal states,
 * Y (n_out, ny), U (n_out, np): outputs and inputs at the output times. stats: accepted, rejected
 * (error), failed (Newton), Newton iterations, deepest level tried; by_level (n_levels,): accepted
 * steps per level. Returns 0, -1 (sizes), -2 (output rows missed: a bug), or the 1-based index of the
 * output interval where the step fell below the smallest level. */
int lure_exp_run(const Problem *P, cplx *z, int start_level, double rtol, double atol,
                 double grow_below, cplx *X, double *Y, double *U, long *stats, long *by_level) {
    int n = P->n, nx = P->nx, np = P->np, S = P->S, L = P->n_levels, K = P->K, m = S * np;
    long n_out = P->n_out;
    if (n > MAX_STATE || nx > MAX_STATE || S > MAX_NODES || np > MAX_IN || P->ny > MAX_OUT || L > 62 || K + 2 > L)
        return -1;
    int top = L - 2;                      /* deepest level whose halves exist */
    int lv = start_level < 1 ? 1 : (start_level > top ? top : start_level);
    /* position in units of the deepest level's step: level l spans 2^(L-1-l) units */
    int64_t out_units = (int64_t)1 << (L - 2 - K), pos = 0, end = (int64_t)(n_out - 1) * out_units;
    double unit = P->h[L - 1], dt = P->h[K + 1];
    cplx zF[MAX_STATE], zH[MAX_STATE], zH2[MAX_STATE], dz[MAX_STATE];
    double psi[MAX_IN], PsiF[MAX_UNKNOWNS], PsiH[MAX_UNKNOWNS], PsiH2[MAX_UNKNOWNS], prev[MAX_UNKNOWNS];
    double guess[MAX_UNKNOWNS], mid[MAX_IN], x[MAX_STATE], xnew[MAX_STATE], dx[MAX_STATE], y[MAX_OUT];
    double h_prev = 0.0;
    outputs_of(P, z, 0.0, y);
    inputs(P, y, psi, NULL);
    to_state(P, z, x);
    write_row(P, z, 0.0, X, Y, U, 0);
    long row = 1;
    memset(stats, 0, sizeof(long) * 5);
    stats[4] = lv;
    int reuse = 0;   /* zF, PsiF already hold this step: the first half of a rejected step twice as long */
    while (pos < end) {
        while (pos + ((int64_t)1 << (L - 1 - lv)) > end) { lv++; reuse = 0; }   /* end on the last output */
        if (lv > stats[4]) stats[4] = lv;
        double t = (double)pos * unit, h = P->h[lv];
        int fail = 0;
        if (!reuse) {
            if (h_prev > 0)
                for (int j = 0; j < S; j++) poly_at(P, prev, 1.0 + P->nodes[j] * h / h_prev, guess + j * np);
            fail = colloc2(P, lv, z, t, h_prev > 0 ? guess : NULL, psi, zF, PsiF, &stats[3]);
        }
        reuse = 0;
        double err = 0.0;
        if (!fail) {
            for (int j = 0; j < S; j++) poly_at(P, PsiF, 0.5 * P->nodes[j], guess + j * np);
            fail = colloc2(P, lv + 1, z, t, guess, psi, zH, PsiH, &stats[3]);
            if (!fail) {
                for (int j = 0; j < S; j++) poly_at(P, PsiF, 0.5 + 0.5 * P->nodes[j], guess + j * np);
                memcpy(mid, PsiH + (S - 1) * np, sizeof(double) * np);
                fail = colloc2(P, lv + 1, zH, t + 0.5 * h, guess, mid, zH2, PsiH2, &stats[3]);
            }
            if (!fail) for (int k = 0; k < n; k++) dz[k] = zH2[k] - zF[k];
        }
        if (!fail) {
            to_state(P, zH2, xnew);
            to_state(P, dz, dx);
            for (int k = 0; k < nx; k++) {
                double a = fabs(x[k]) > fabs(xnew[k]) ? fabs(x[k]) : fabs(xnew[k]);
                double e = dx[k] / (rtol * a + atol);
                err += e * e;
            }
            err = sqrt(err / nx);
        }
        if (fail || !(err <= 1.0)) {
            stats[fail ? 2 : 1]++;
            if (lv + 1 > top) return (int)(pos / out_units) + 1;
            if (!fail) {
                memcpy(zF, zH, sizeof(cplx) * n);
                memcpy(PsiF, PsiH, sizeof(double) * m);
                reuse = 1;
            }
            lv++;
            if (lv > stats[4]) stats[4] = lv;
            continue;
        }
        stats[0]++;
        by_level[lv]++;
        row = interior(P, lv + 1, z, t, PsiH, dt, X, Y, U, row);
        if (((pos + ((int64_t)1 << (L - 2 - lv))) % out_units) == 0) write_row(P, zH, t + 0.5 * h, X, Y, U, row++);
        row = interior(P, lv + 1, zH, t + 0.5 * h, PsiH2, dt, X, Y, U, row);
        h_prev = 0.5 * h;
        memcpy(z, zH2, sizeof(cplx) * n);
        memcpy(x, xnew, sizeof(double) * nx);
        memcpy(psi, PsiH2 + (S - 1) * np, sizeof(double) * np);
        memcpy(prev, PsiH2, sizeof(double) * m);
        pos += (int64_t)1 << (L - 1 - lv);
        if (pos % out_units == 0) write_row(P, z, (double)pos * unit, X, Y, U, row++);
        /* grow only where the larger step starts on its own grid (outputs stay on step ends or interior points) */
        if (err < grow_below && lv > 1 && pos % ((int64_t)1 << (L - lv)) == 0) lv--;
    }
    return row == n_out ? 0 : -2;
}
