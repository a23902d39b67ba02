/*
 * Batched banded Cholesky kernels for the smoothing spline (hand_ocp.smoothing_spline): one
 * call works on every smoothing value of the GCV grid at once. Factors are in LAPACK's lower
 * band storage, ab[d][i] = L[i + d][i], d = 0..band, as scipy.linalg.cholesky_banded returns
 * them; arrays are C-ordered with the smoothing value first.
 */

/* Solve L L^T x = b in place for n_lam factors (n_lam, band + 1, size) and right-hand sides
   (n_lam, size, k). */
void hand_ocp_cho_solve_banded(int n_lam, int band, int size, const double *chol, int k, double *rhs) {
  int l, i, d, c;
  for (l = 0; l < n_lam; ++l) {
    const double *ab = chol + (long)l * (band + 1) * size;
    double *x = rhs + (long)l * size * k;
    for (i = 0; i < size; ++i) {
      for (d = 1; d <= band && d <= i; ++d) {
        double a = ab[(long)d * size + (i - d)];
        for (c = 0; c < k; ++c) x[(long)i * k + c] -= a * x[(long)(i - d) * k + c];
      }
      for (c = 0; c < k; ++c) x[(long)i * k + c] /= ab[i];
    }
    for (i = size - 1; i >= 0; --i) {
      for (d = 1; d <= band && i + d < size; ++d) {
        double a = ab[(long)d * size + i];
        for (c = 0; c < k; ++c) x[(long)i * k + c] -= a * x[(long)(i + d) * k + c];
      }
      for (c = 0; c < k; ++c) x[(long)i * k + c] /= ab[i];
    }
  }
}

/* Band of (L L^T)^-1 for n_lam factors (Hutchinson & de Hoog 1985, from the last row up):
   sigma (n_lam, band + 1, size + band), zero on entry, gets sigma[l][d][i] = Sigma[i][i + d]. */
void hand_ocp_band_of_inverse(int n_lam, int band, int size, const double *chol, double *sigma) {
  int l, i, a, b;
  long width = size + band;
  double col[64], row[64];
  if (band > 64) return;
  for (l = 0; l < n_lam; ++l) {
    const double *ab = chol + (long)l * (band + 1) * size;
    double *s = sigma + (long)l * (band + 1) * width;
    for (i = size - 1; i >= 0; --i) {
      int q = band < size - 1 - i ? band : size - 1 - i;
      double diag = ab[i], dot = 0.0;
      for (a = 0; a < band; ++a) col[a] = a < q ? ab[(long)(a + 1) * size + i] : 0.0;
      for (a = 0; a < band; ++a) {
        double acc = 0.0;
        for (b = 0; b < band; ++b) {
          int dist = a > b ? a - b : b - a, low = a < b ? a : b;
          acc += s[dist * width + i + 1 + low] * col[b];
        }
        row[a] = a < q ? -acc / diag : 0.0;
      }
      for (a = 0; a < band; ++a) {
        s[(long)(a + 1) * width + i] = row[a];
        dot += col[a] * row[a];
      }
      s[i] = (1.0 / diag - dot) / diag;
    }
  }
}
