/*
 * Static optimisation frame after frame: sequential quadratic programming over an exact
 * primal active-set solver of the box-constrained QP, each frame warm-started from the one
 * before (hand_ocp.symbolic.frame_qp documents the problem and the method).
 *
 * This file is compiled after the CasADi-generated C of the muscle-force function
 * `hand_ocp_force(u, l_mt, ldot_mt) -> (F, dF/du, d2F/du2)`, which defines casadi_real,
 * casadi_int and that function.
 *
 * Per frame, with the reserves r = (tau - J^T F(u)) / s eliminated:
 *     minimise  phi(u) = sum_i w_i u_i^2 + sum_j ((tau_j - sum_i J_ij F_i(u_i)) / s_j)^2
 *     subject to 0 <= u <= 1.
 * Each SQP iteration solves  min 1/2 d^T (D + B^T B) d + g^T d,  0 <= u + d <= 1,  with
 * g = grad phi(u), B = sqrt(2) S^-1 J^T diag(F'), D = diag(2 w - 2 F'' (J S^-2 res)) (the exact
 * Hessian of phi, its diagonal floored at w where the curvature term would make it smaller).
 * The QP is solved by a primal active-set method: the subspace minimiser on the free
 * variables through the Woodbury identity (one nd x nd Cholesky), a ratio test that fixes the
 * first blocking bound, and the release of the fixed variable whose multiplier has the most
 * wrong sign; strictly convex, so it terminates.
 */

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define HO_FREE 0
#define HO_LOWER 1
#define HO_UPPER 2

typedef struct {
  int n, nd;
  const double *D, *B; /* (n), (nd x n) row-major */
  double *M, *t, *v, *z, *p, *gq, *hv, *bv;
} ho_qp;

/* In-place Cholesky M = L L^T (lower triangle), nd x nd; 0 on success. */
static int ho_cholesky(double *M, int nd) {
  int i, j, k;
  for (j = 0; j < nd; ++j) {
    double d = M[j * nd + j];
    for (k = 0; k < j; ++k) d -= M[j * nd + k] * M[j * nd + k];
    if (!(d > 0)) return 1;
    d = sqrt(d);
    M[j * nd + j] = d;
    for (i = j + 1; i < nd; ++i) {
      double a = M[i * nd + j];
      for (k = 0; k < j; ++k) a -= M[i * nd + k] * M[j * nd + k];
      M[i * nd + j] = a / d;
    }
  }
  return 0;
}

static void ho_cholesky_solve(const double *L, int nd, double *x) {
  int i, k;
  for (i = 0; i < nd; ++i) {
    double a = x[i];
    for (k = 0; k < i; ++k) a -= L[i * nd + k] * x[k];
    x[i] = a / L[i * nd + i];
  }
  for (i = nd - 1; i >= 0; --i) {
    double a = x[i];
    for (k = i + 1; k < nd; ++k) a -= L[k * nd + i] * x[k];
    x[i] = a / L[i * nd + i];
  }
}

/* p_F = -(D_F + B_F^T B_F)^-1 rhs_F by Woodbury, p = 0 on fixed variables; 0 on success. */
static int ho_subspace_step(ho_qp *q, const int *state, const double *rhs) {
  int n = q->n, nd = q->nd, i, j, k;
  memset(q->M, 0, sizeof(double) * nd * nd);
  for (j = 0; j < nd; ++j) q->M[j * nd + j] = 1.0;
  for (j = 0; j < nd; ++j) q->v[j] = 0.0;
  for (i = 0; i < n; ++i) {
    q->t[i] = state[i] == HO_FREE ? rhs[i] / q->D[i] : 0.0;
  }
  for (i = 0; i < n; ++i) {
    if (state[i] != HO_FREE) continue;
    for (j = 0; j < nd; ++j) {
      double bj = q->B[j * n + i];
      if (bj == 0.0) continue;
      q->v[j] += bj * q->t[i];
      double c = bj / q->D[i];
      for (k = 0; k <= j; ++k) q->M[j * nd + k] += c * q->B[k * n + i];
    }
  }
  if (ho_cholesky(q->M, nd)) return 1;
  memcpy(q->z, q->v, sizeof(double) * nd);
  ho_cholesky_solve(q->M, nd, q->z);
  for (i = 0; i < n; ++i) {
    if (state[i] != HO_FREE) {
      q->p[i] = 0.0;
      continue;
    }
    double a = 0.0;
    for (j = 0; j < nd; ++j) a += q->B[j * n + i] * q->z[j];
    q->p[i] = -(q->t[i] - a / q->D[i]);
  }
  return 0;
}

/* gq = (D + B^T B)(x - u) + g */
static void ho_gradient(ho_qp *q, const double *x, const double *u, const double *g) {
  int n = q->n, nd = q->nd, i, j;
  for (j = 0; j < nd; ++j) {
    double a = 0.0;
    for (i = 0; i < n; ++i) a += q->B[j * n + i] * (x[i] - u[i]);
    q->bv[j] = a;
  }
  for (i = 0; i < n; ++i) {
    double a = q->D[i] * (x[i] - u[i]) + g[i];
    for (j = 0; j < nd; ++j) a += q->B[j * n + i] * q->bv[j];
    q->gq[i] = a;
  }
}

/* min 1/2 (x-u)^T H (x-u) + g^T (x-u), 0 <= x <= 1, from x = u with the working set `state`.
   Returns the number of iterations, or -1 (iteration limit) / -2 (factorisation failed). */
static int ho_box_qp(ho_qp *q, const double *u, const double *g, double *x, int *state, int max_iter) {
  int n = q->n, i, iter = 0;
  for (i = 0; i < n; ++i) {
    x[i] = state[i] == HO_LOWER ? 0.0 : (state[i] == HO_UPPER ? 1.0 : u[i]);
  }
  for (;;) {
    if (++iter > max_iter) return -1;
    ho_gradient(q, x, u, g);
    if (ho_subspace_step(q, state, q->gq)) return -2;
    double pmax = 0.0;
    for (i = 0; i < n; ++i) pmax = fmax(pmax, fabs(q->p[i]));
    if (pmax > 1e-15) {
      double alpha = 1.0;
      int block = -1, side = HO_FREE;
      for (i = 0; i < n; ++i) {
        if (state[i] != HO_FREE) continue;
        if (q->p[i] < 0 && x[i] + q->p[i] < 0.0) {
          double a = -x[i] / q->p[i];
          if (a < alpha) alpha = a, block = i, side = HO_LOWER;
        } else if (q->p[i] > 0 && x[i] + q->p[i] > 1.0) {
          double a = (1.0 - x[i]) / q->p[i];
          if (a < alpha) alpha = a, block = i, side = HO_UPPER;
        }
      }
      for (i = 0; i < n; ++i) {
        if (state[i] == HO_FREE) x[i] += alpha * q->p[i];
      }
      if (block >= 0) {
        x[block] = side == HO_LOWER ? 0.0 : 1.0;
        state[block] = side;
        continue;
      }
      ho_gradient(q, x, u, g);
    }
    /* the subspace is minimised: release the fixed variable whose multiplier is most wrong */
    int worst = -1;
    double most = 1e-13;
    for (i = 0; i < n; ++i) {
      double wrong = state[i] == HO_LOWER ? -q->gq[i] : (state[i] == HO_UPPER ? q->gq[i] : 0.0);
      if (wrong / q->D[i] > most) most = wrong / q->D[i], worst = i;
    }
    if (worst < 0) return iter;
    state[worst] = HO_FREE;
  }
}

/* Residual r = tau - J^T F, gradient g and Hessian diagonal D of phi at u (see the top). */
static void ho_model(int n, int nd, const double *J, const double *tau, const double *w, const double *s,
                     const double *u, const double *F, const double *dF, const double *d2F,
                     double *res, double *g, double *D, double *B) {
  int i, j;
  for (j = 0; j < nd; ++j) res[j] = tau[j];
  for (i = 0; i < n; ++i) {
    for (j = 0; j < nd; ++j) res[j] -= J[i * nd + j] * F[i];
  }
  for (i = 0; i < n; ++i) {
    double gJ = 0.0;
    for (j = 0; j < nd; ++j) gJ += J[i * nd + j] * res[j] / (s[j] * s[j]);
    g[i] = 2.0 * w[i] * u[i] - 2.0 * dF[i] * gJ;
    D[i] = fmax(2.0 * w[i] - 2.0 * d2F[i] * gJ, w[i]);
    if (B) {
      for (j = 0; j < nd; ++j) B[j * n + i] = sqrt(2.0) * dF[i] * J[i * nd + j] / s[j];
    }
  }
}

/*
 * T frames of n paths and nd DoFs, row-major: L, LD (T x n), J (T x n x nd), tau (T x nd);
 * w (n) > 0, s (nd) > 0; u0 (n) the start of the first frame. Out: U (T x n), R (T x nd, the
 * reserves in units of s: cost r^2), Fout (T x n, the forces at U), status (0 converged, 1 not converged, 2 QP failure),
 * sqp_iter, qp_iter, kkt (the projected-gradient residual max |u - clip(u - g / D)|, in u),
 * seconds per frame. Returns 0, or -1 when memory cannot be had.
 */
int hand_ocp_frames(int T, int n, int nd, const double *L, const double *LD, const double *J, const double *tau,
                    const double *w, const double *s, const double *u0, int max_sqp, int max_qp,
                    double tol_step, double tol_kkt, double *U, double *R, double *Fout, int *status, int *sqp_iter,
                    int *qp_iter, double *kkt, double *last_step, double *seconds) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  hand_ocp_force_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  int k, i, j, it;
  const casadi_real **arg = malloc(sizeof(casadi_real *) * (sz_arg > 3 ? sz_arg : 3));
  casadi_real **resv = malloc(sizeof(casadi_real *) * (sz_res > 3 ? sz_res : 3));
  casadi_int *iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real *cw = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  double *buf = malloc(sizeof(double) * (11 * n + n * nd + nd * nd + 6 * nd));
  int *state = malloc(sizeof(int) * n);
  if (!arg || !resv || !iw || !cw || !buf || !state) {
    free(arg); free(resv); free(iw); free(cw); free(buf); free(state);
    return -1;
  }
  double *u = buf, *x = u + n, *F = x + n, *dF = F + n, *d2F = dF + n, *g = d2F + n, *D = g + n;
  ho_qp q;
  q.n = n, q.nd = nd, q.D = D;
  q.t = D + n, q.p = q.t + n, q.gq = q.p + n, q.hv = q.gq + n;
  double *B = q.hv + n;
  q.B = B;
  q.M = B + n * nd, q.v = q.M + nd * nd, q.z = q.v + nd, q.bv = q.z + nd;
  double *res = q.bv + nd;
  for (i = 0; i < n; ++i) {
    u[i] = fmin(fmax(u0[i], 0.0), 1.0);
    state[i] = HO_FREE;
  }
  for (k = 0; k < T; ++k) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    const double *l = L + (size_t)k * n, *ld = LD + (size_t)k * n, *Jk = J + (size_t)k * n * nd, *tk = tau + (size_t)k * nd;
    arg[0] = u, arg[1] = l, arg[2] = ld;
    resv[0] = F, resv[1] = dF, resv[2] = d2F;
    int failed = 0, qp_total = 0;
    double step = INFINITY;
    for (it = 0; it < max_sqp; ++it) {
      hand_ocp_force(arg, resv, iw, cw, 0);
      ho_model(n, nd, Jk, tk, w, s, u, F, dF, d2F, res, g, D, B);
      int m = ho_box_qp(&q, u, g, x, state, max_qp);
      if (m < 0) {
        failed = 1;
        break;
      }
      qp_total += m;
      step = 0.0;
      for (i = 0; i < n; ++i) step = fmax(step, fabs(x[i] - u[i]));
      memcpy(u, x, sizeof(double) * n);
      if (step <= tol_step) break;
    }
    hand_ocp_force(arg, resv, iw, cw, 0);
    ho_model(n, nd, Jk, tk, w, s, u, F, dF, d2F, res, g, D, NULL);
    double r = 0.0;
    for (i = 0; i < n; ++i) r = fmax(r, fabs(u[i] - fmin(fmax(u[i] - g[i] / D[i], 0.0), 1.0)));
    if (r != r) r = INFINITY;
    if (step != step) step = INFINITY;
    for (i = 0; i < n; ++i) U[(size_t)k * n + i] = u[i], Fout[(size_t)k * n + i] = F[i];
    for (j = 0; j < nd; ++j) R[(size_t)k * nd + j] = res[j] / s[j];
    kkt[k] = r;
    last_step[k] = step;
    sqp_iter[k] = it + (it < max_sqp ? 1 : 0);
    qp_iter[k] = qp_total;
    status[k] = failed ? 2 : (step <= tol_step && r <= tol_kkt ? 0 : 1);
    if (status[k] != 0) {
      /* no answer is never a plausible number: NaN, and the next frame restarts from u0 and an
         empty working set, not from a frame that failed */
      for (i = 0; i < n; ++i) U[(size_t)k * n + i] = Fout[(size_t)k * n + i] = NAN;
      for (j = 0; j < nd; ++j) R[(size_t)k * nd + j] = NAN;
      for (i = 0; i < n; ++i) {
        u[i] = fmin(fmax(u0[i], 0.0), 1.0);
        state[i] = HO_FREE;
      }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    seconds[k] = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
  }
  free(arg); free(resv); free(iw); free(cw); free(buf); free(state);
  return 0;
}
