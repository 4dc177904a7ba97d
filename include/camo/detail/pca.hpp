// camo - principal component analysis and the library's symmetric eigen-solver.
// SPDX-License-Identifier: MIT
//
// The synthesis stage reduces its patch vectors by PCA before clustering them (paper section 4:
// keep the components with the top 80% of the energy). fit_pca computes the covariance in double
// precision and diagonalises it with symmetric_eigen: Householder reduction to tridiagonal form,
// then implicit QR steps with Wilkinson shifts (Golub & Van Loan, section 8.3), all in double.
// Deterministic: no random choices, fixed summation orders, and a fixed sign for every
// eigenvector (its component of largest magnitude, the first one on a tie, is positive).
#ifndef CAMO_DETAIL_PCA_HPP
#define CAMO_DETAIL_PCA_HPP

#include "../error.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

/// A fitted PCA: x ~ mean + sum_c coeff_c * basis_row_c.
struct Pca {
    int dim = 0;                      ///< input dimension
    int components = 0;               ///< rows of `basis` (kept components), 1 <= components <= dim
    std::vector<float> mean;          ///< dim values
    std::vector<float> basis;         ///< components x dim, row-major, rows orthonormal
    std::vector<double> eigenvalues;  ///< all dim covariance eigenvalues, descending
    double retained_energy = 0;       ///< sum of the kept eigenvalues / sum of all (1 if all are 0)

    /// Coefficients of x (dim values) in the basis: out[c] = basis_c . (x - mean), `components` values.
    /// Each sum runs over j = 0, 1, ... in double; four components are summed side by side (four
    /// independent chains, the same bits as one at a time).
    void project(const float* x, float* out) const {
        const std::size_t d = std::size_t(dim), nc = std::size_t(components);
        double xc_small[64];
        std::vector<double> xc_big;
        double* xc = xc_small;
        if (d > 64) {
            xc_big.resize(d);
            xc = xc_big.data();
        }
        for (std::size_t j = 0; j < d; ++j) xc[j] = double(x[j]) - double(mean[j]);
        std::size_t c = 0;
        for (; c + 4 <= nc; c += 4) {
            const float* b0 = basis.data() + c * d;
            const float *b1 = b0 + d, *b2 = b1 + d, *b3 = b2 + d;
            double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
            for (std::size_t j = 0; j < d; ++j) {
                s0 += double(b0[j]) * xc[j];
                s1 += double(b1[j]) * xc[j];
                s2 += double(b2[j]) * xc[j];
                s3 += double(b3[j]) * xc[j];
            }
            out[c] = static_cast<float>(s0);
            out[c + 1] = static_cast<float>(s1);
            out[c + 2] = static_cast<float>(s2);
            out[c + 3] = static_cast<float>(s3);
        }
        for (; c < nc; ++c) {
            const float* b = basis.data() + c * d;
            double s = 0;
            for (std::size_t j = 0; j < d; ++j) s += double(b[j]) * xc[j];
            out[c] = static_cast<float>(s);
        }
    }
    /// The point of the input space with the given `components` coefficients (dim values out).
    void reconstruct(const float* coeffs, float* out) const {
        const std::size_t d = std::size_t(dim);
        std::vector<double> acc(mean.begin(), mean.end());
        for (int c = 0; c < components; ++c) {
            const float* b = basis.data() + std::size_t(c) * d;
            const double k = coeffs[c];
            for (std::size_t j = 0; j < d; ++j) acc[j] += k * double(b[j]);
        }
        for (std::size_t j = 0; j < d; ++j) out[j] = static_cast<float>(acc[j]);
    }
};

/// Householder reduction of the symmetric n x n matrix `m` (row-major) to tridiagonal form
/// T = Q^T A Q: diagonal `a` (n), off-diagonal `b` (n-1, b[i] couples i and i+1). Q = H_0 H_1 ...
/// H_{n-3} is kept as its reflectors H_k = I - betas[k] v v^T, v in row k of `m` (columns k+1..);
/// the rest of `m` is destroyed. form_q() and apply_q() below use them.
inline void tridiagonal_reduce(std::vector<double>& m, std::size_t n, std::vector<double>& a, std::vector<double>& b,
                               std::vector<double>& betas) {
    a.assign(n, 0.0);
    b.assign(n > 1 ? n - 1 : 0, 0.0);
    betas.assign(n, 0.0);
    std::vector<double> p(n), w(n);
    // Step k reflects x = A[k+1.., k] onto alpha * e_1; v is kept in row k of m (columns k+1..).
    for (std::size_t k = 0; k + 2 < n; ++k) {
        double* x = &m[k * n + k + 1];
        const std::size_t len = n - k - 1;
        double scale = 0;
        for (std::size_t i = 0; i < len; ++i) scale = std::max(scale, std::fabs(x[i]));
        a[k] = m[k * n + k];
        if (scale == 0) {
            b[k] = 0;
            betas[k] = 0;
            continue;
        }
        double ss = 0;
        for (std::size_t i = 0; i < len; ++i) ss += (x[i] / scale) * (x[i] / scale);
        // v is kept divided by s2, the power of two of `scale`: H = I - beta v v^T does not
        // depend on v's length, and unscaled a column of 1e-155 gives a v^T v that underflows
        // to 0, beta = inf and NaN (rank-deficient matrices shrink their columns that fast).
        // Dividing by a power of two is exact: where the unscaled arithmetic did not underflow,
        // the results are the same bit for bit.
        int e = 0;
        (void)std::frexp(scale, &e);
        const double s2 = std::ldexp(1.0, e);
        const double sigma = (scale / s2) * std::sqrt(ss);  // |x| / s2
        for (std::size_t i = 0; i < len; ++i) x[i] /= s2;
        const double alpha = x[0] > 0 ? -sigma : sigma;
        const double vtv = 2.0 * sigma * sigma - 2.0 * x[0] * alpha;
        x[0] -= alpha;  // x is now v / s2
        const double beta = 2.0 / vtv;
        betas[k] = beta;
        b[k] = alpha * s2;
        // p = beta * S v over the trailing block S = m[k+1.., k+1..]
        double vp = 0;
        for (std::size_t i = 0; i < len; ++i) {
            const double* row = &m[(k + 1 + i) * n + k + 1];
            double s = 0;
            for (std::size_t j = 0; j < len; ++j) s += row[j] * x[j];
            p[i] = beta * s;
            vp += x[i] * p[i];
        }
        const double kk = 0.5 * beta * vp;
        for (std::size_t i = 0; i < len; ++i) w[i] = p[i] - kk * x[i];
        // S -= v w^T + w v^T
        for (std::size_t i = 0; i < len; ++i) {
            double* row = &m[(k + 1 + i) * n + k + 1];
            const double vi = x[i], wi = w[i];
            for (std::size_t j = 0; j < len; ++j) row[j] -= vi * w[j] + wi * x[j];
        }
    }
    if (n >= 2) {
        a[n - 2] = m[(n - 2) * n + n - 2];
        a[n - 1] = m[(n - 1) * n + n - 1];
        b[n - 2] = m[(n - 2) * n + n - 1];
    } else {
        a[0] = m[0];
    }
}

/// Q = H_0 H_1 ... H_{n-3} of tridiagonal_reduce() (row-major n x n into `q`), accumulated
/// backwards so every step touches its trailing block only.
inline void form_q(const std::vector<double>& m, std::size_t n, const std::vector<double>& betas,
                   std::vector<double>& q) {
    q.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) q[i * n + i] = 1.0;
    std::vector<double> u(n);
    for (std::size_t kk = n >= 3 ? n - 2 : 0; kk-- > 0;) {
        const double beta = betas[kk];
        if (beta == 0) continue;
        const double* v = &m[kk * n + kk + 1];
        const std::size_t off = kk + 1, len = n - off;
        std::fill(u.begin(), u.begin() + std::ptrdiff_t(len), 0.0);
        for (std::size_t i = 0; i < len; ++i) {
            const double vi = v[i];
            const double* row = &q[(off + i) * n + off];
            for (std::size_t j = 0; j < len; ++j) u[j] += vi * row[j];
        }
        for (std::size_t i = 0; i < len; ++i) {
            const double f = beta * v[i];
            double* row = &q[(off + i) * n + off];
            for (std::size_t j = 0; j < len; ++j) row[j] -= f * u[j];
        }
    }
}

/// y = Q y for the Q of tridiagonal_reduce() (n values): H_{n-3} first, the order form_q()
/// accumulates in, so y = e_j gives column j of form_q()'s Q bit for bit.
inline void apply_q(const std::vector<double>& m, std::size_t n, const std::vector<double>& betas, double* y) {
    for (std::size_t kk = n >= 3 ? n - 2 : 0; kk-- > 0;) {
        const double beta = betas[kk];
        if (beta == 0) continue;
        const double* v = &m[kk * n + kk + 1];
        double* yo = y + kk + 1;
        const std::size_t len = n - kk - 1;
        double s = 0;
        for (std::size_t i = 0; i < len; ++i) s += v[i] * yo[i];
        for (std::size_t i = 0; i < len; ++i) yo[i] -= (beta * v[i]) * s;
    }
}

/// One Givens rotation of tridiagonal_qr(): rows p and p + 1 of its `vt` became c f + s g and
/// c g - s f.
struct Rotation {
    std::size_t p;
    double c, s;
};

/// Diagonalises the tridiagonal (a, b) by implicit symmetric QR steps with Wilkinson shifts,
/// rotating the rows of `vt` (row r = column r of the accumulated orthogonal matrix), or, with
/// `rotations`, appending every rotation there in order instead (vt is not read).
inline bool tridiagonal_qr(std::vector<double>& a, std::vector<double>& b, std::vector<double>& vt, std::size_t n,
                           std::vector<Rotation>* rotations = nullptr) {
    const double eps = std::numeric_limits<double>::epsilon();
    std::size_t hi = n - 1;
    std::size_t steps = 0;
    const std::size_t max_steps = 40 * n + 40;
    // a coupling is negligible relative to its two diagonal entries, or absolutely, against the
    // matrix's norm (LAPACK's rule too: a block of zero eigenvalues never deflates relatively)
    double tnorm = 0;
    for (std::size_t i = 0; i < n; ++i) tnorm = std::max(tnorm, std::fabs(a[i]) + (i + 1 < n ? std::fabs(b[i]) : 0.0));
    const double tiny = eps * tnorm;
    auto negligible = [&](std::size_t k) {  // coupling b[k] between k and k+1
        const double v = std::fabs(b[k]);
        return v <= eps * (std::fabs(a[k]) + std::fabs(a[k + 1])) || v <= tiny;
    };
    while (hi > 0) {
        // deflate negligible couplings at the bottom of the active range
        if (negligible(hi - 1)) {
            b[hi - 1] = 0;
            --hi;
            continue;
        }
        std::size_t lo = hi - 1;
        while (lo > 0 && !negligible(lo - 1)) --lo;
        if (lo > 0) b[lo - 1] = 0;
        if (++steps > max_steps) return false;
        // Wilkinson shift: the eigenvalue of the trailing 2x2 block nearer to a[hi].
        const double d = 0.5 * (a[hi - 1] - a[hi]);
        const double e2 = b[hi - 1] * b[hi - 1];
        const double den = d + (d >= 0 ? 1.0 : -1.0) * std::hypot(d, b[hi - 1]);
        const double mu = den != 0 ? a[hi] - e2 / den : a[hi];
        double x = a[lo] - mu, z = b[lo];
        for (std::size_t k = lo; k < hi; ++k) {
            const double r = std::hypot(x, z);
            double c = 1, s = 0;
            if (r != 0) {
                c = x / r;
                s = z / r;
            }
            const std::size_t p = k, qn = k + 1;
            if (k > lo) b[k - 1] = r;  // the bulge folds into the coupling of k-1 and k
            const double ap = a[p], aq = a[qn], bp = b[p];
            a[p] = c * c * ap + 2 * c * s * bp + s * s * aq;
            a[qn] = s * s * ap - 2 * c * s * bp + c * c * aq;
            b[p] = c * s * (aq - ap) + (c * c - s * s) * bp;
            if (k + 1 < hi) {
                z = s * b[qn];  // new bulge at (k, k+2)
                b[qn] = c * b[qn];
                x = b[p];
            }
            if (rotations) {
                rotations->push_back(Rotation{p, c, s});
                continue;
            }
            double* vp = &vt[p * n];
            double* vq = &vt[qn * n];
            for (std::size_t j = 0; j < n; ++j) {
                const double f = vp[j], g = vq[j];
                vp[j] = c * f + s * g;
                vq[j] = c * g - s * f;
            }
        }
    }
    return true;
}

/// The engine of symmetric_eigen(), its argument checks included: returns its error, never raises.
inline Status symmetric_eigen_impl(const std::vector<double>& A, int n, std::vector<double>& values,
                                   std::vector<double>& vectors, int k = 0) {
    if (n < 1) return detail::error(Errc::invalid_argument, "n = ", n, " is not allowed: must be at least 1");
    if (n > 46340) return detail::error(Errc::limit_exceeded, "n = ", n, " is too large: at most 46340 is allowed");
    if (k < 0) return detail::error(Errc::invalid_argument, "k = ", k, " is not allowed: must be 0 (all) or positive");
    const std::size_t N = std::size_t(n);
    if (A.size() != N * N)
        return detail::error(Errc::size_mismatch, "A has ", A.size(), " values but n = ", n, " requires n*n = ", N * N);
    double amax = 0;
    for (std::size_t i = 0; i < N * N; ++i) {
        if (!std::isfinite(A[i]))
            return detail::error(Errc::invalid_argument, "A[", i, "] = ", A[i],
                                 " is not allowed: every entry must be finite");
        amax = std::max(amax, std::fabs(A[i]));
    }
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = i + 1; j < N; ++j)
            if (std::fabs(A[i * N + j] - A[j * N + i]) > 1e-9 * amax)
                return detail::error(Errc::invalid_argument, "A is not symmetric: A[", i, ",", j, "] = ", A[i * N + j],
                                     " but A[", j, ",", i, "] = ", A[j * N + i], "; a symmetric matrix is required");
    // The work is done on A / 2^e with its largest entry in [0.5, 1): squares of the
    // couplings neither overflow (A ~ 1e300) nor underflow (A ~ 1e-300), and scaling by a power
    // of two is exact, so for a matrix of ordinary size the results are the unscaled ones, bit
    // for bit. The eigenvalues are scaled back at the end.
    int e = 0;
    if (amax > 0) (void)std::frexp(amax, &e);
    std::vector<double> m(N * N);
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j < N; ++j)
            m[i * N + j] = 0.5 * (std::ldexp(A[i * N + j], -e) + std::ldexp(A[j * N + i], -e));
    std::vector<double> a, b, betas;
    detail::tridiagonal_reduce(m, N, a, b, betas);
    const std::size_t K = k > 0 && std::size_t(k) < N ? std::size_t(k) : N;
    std::vector<double> vt;           // K < N: empty
    std::vector<Rotation> rotations;  // K = N: empty
    if (K == N) {                     // vt = Q^T (row r is column r of Q), rotated by the QR steps
        std::vector<double> q;
        detail::form_q(m, N, betas, q);
        vt.resize(N * N);
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = 0; j < N; ++j) vt[j * N + i] = q[i * N + j];
    }
    if (N > 1 && !detail::tridiagonal_qr(a, b, vt, N, K < N ? &rotations : nullptr))
        return detail::error(Errc::internal, "symmetric_eigen: the QR iteration did not converge for n = ", n);
    std::vector<std::size_t> order(N);
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y) { return a[x] > a[y] || (a[x] == a[y] && x < y); });
    values.assign(N, 0.0);
    for (std::size_t r = 0; r < N; ++r) values[r] = std::ldexp(a[order[r]], e);
    vectors.assign(K * N, 0.0);
    std::vector<double> y(K < N ? N : 0);
    for (std::size_t r = 0; r < K; ++r) {
        const double* src = K == N ? &vt[order[r] * N] : y.data();
        if (K < N) {  // column order[r] of the rotations' product, then Q times it
            std::fill(y.begin(), y.end(), 0.0);
            y[order[r]] = 1.0;
            for (std::size_t t = rotations.size(); t-- > 0;) {
                const Rotation& g = rotations[t];
                const double f = y[g.p], h = y[g.p + 1];
                y[g.p] = g.c * f - g.s * h;
                y[g.p + 1] = g.s * f + g.c * h;
            }
            detail::apply_q(m, N, betas, y.data());
        }
        std::size_t big = 0;
        for (std::size_t j = 1; j < N; ++j)
            if (std::fabs(src[j]) > std::fabs(src[big])) big = j;
        const double sign = src[big] < 0 ? -1.0 : 1.0;
        for (std::size_t j = 0; j < N; ++j) vectors[r * N + j] = sign * src[j] + 0.0;
    }
    return Status();
}

/// Eigen-decomposition of a real symmetric n x n matrix A (row-major, n*n values):
/// A = V diag(values) V^T. On success `values` holds the n eigenvalues in descending order and
/// `vectors` the n x n row-major matrix whose row i is the unit eigenvector of values[i]
/// (vectors[i*n + j] = its component j); each row's component of largest magnitude (the first
/// one on a tie) is positive. A must be symmetric up to 1e-9 of its largest entry (its mean with
/// the transpose is used). Runs in O(n^3): about 10 ms for n = 200. With 0 < k < n only the
/// eigenvectors of the k largest eigenvalues are computed (`vectors` is k x n, `values` still
/// holds all n): the QR steps' rotations are recorded and replayed on k vectors instead of n,
/// and Q is applied to those k vectors instead of formed (for n = 196 and k = 32, the synthesis's
/// PCA, two thirds of the time). These vectors equal the full run's to rounding, not bit for bit.
inline Status symmetric_eigen(const std::vector<double>& A, int n, std::vector<double>& values,
                              std::vector<double>& vectors, int k = 0) {
    return detail::raise(detail::symmetric_eigen_impl(A, n, values, vectors, k));
}

/// Adds the outer products of `rows` centred rows to the upper triangle of cov (dim x dim):
/// blocks of rows are transposed into double so that every entry is a contiguous dot product.
inline void accumulate_covariance(const float* data, std::size_t rows, std::size_t dim, const double* mean,
                                  std::vector<double>& cov) {
    const std::size_t B = 64;
    std::vector<double> xt(dim * B);
    for (std::size_t r0 = 0; r0 < rows; r0 += B) {
        const std::size_t nb = std::min(B, rows - r0);
        for (std::size_t r = 0; r < B; ++r) {
            for (std::size_t j = 0; j < dim; ++j)
                xt[j * B + r] = r < nb ? double(data[(r0 + r) * dim + j]) - mean[j] : 0.0;
        }
        for (std::size_t i = 0; i < dim; ++i) {
            const double* xi = &xt[i * B];
            double* crow = &cov[i * dim];
            for (std::size_t j = i; j < dim; ++j) {
                const double* xj = &xt[j * B];
                double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
                for (std::size_t r = 0; r < B; r += 4) {
                    s0 += xi[r] * xj[r];
                    s1 += xi[r + 1] * xj[r + 1];
                    s2 += xi[r + 2] * xj[r + 2];
                    s3 += xi[r + 3] * xj[r + 3];
                }
                crow[j] += (s0 + s1) + (s2 + s3);
            }
        }
    }
}

/// The engine of fit_pca(), its argument checks included: returns its error, never raises.
inline Expected<Pca> fit_pca_impl(const float* data, std::size_t rows, int dim, double energy, int max_components) {
    if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
    if (data == nullptr)
        return detail::error(Errc::invalid_argument, "data = null is not allowed: ", rows, " rows were announced");
    if (dim < 1 || dim > 46340)
        return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be in [1, 46340]");
    if (!std::isfinite(energy) || energy <= 0 || energy > 1)
        return detail::error(Errc::invalid_argument, "energy = ", energy,
                             " is not allowed: must be a finite number in (0, 1]");
    if (max_components < 0)
        return detail::error(Errc::invalid_argument, "max_components = ", max_components,
                             " is not allowed: must be 0 (no cap) or positive");
    const std::size_t D = std::size_t(dim);
    if (rows > std::numeric_limits<std::size_t>::max() / D)
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
    std::vector<double> mean(D, 0.0);
    for (std::size_t r = 0; r < rows; ++r) {
        const float* x = data + r * D;
        for (std::size_t j = 0; j < D; ++j) {
            if (!std::isfinite(x[j]))
                return detail::error(Errc::invalid_argument, "data[", r * D + j, "] = ", x[j],
                                     " is not allowed: every value must be finite");
            mean[j] += double(x[j]);
        }
    }
    for (double& v : mean) v /= double(rows);
    std::vector<double> cov(D * D, 0.0);
    detail::accumulate_covariance(data, rows, D, mean.data(), cov);
    const double norm = rows > 1 ? 1.0 / double(rows - 1) : 1.0;
    for (std::size_t i = 0; i < D; ++i)
        for (std::size_t j = i; j < D; ++j) {
            const double v = cov[i * D + j] * norm;
            cov[i * D + j] = v;
            cov[j * D + i] = v;
        }
    std::vector<double> values, vectors;
    CAMO_DETAIL_CHECK(detail::symmetric_eigen_impl(cov, dim, values, vectors, max_components));
    Pca p;
    p.dim = dim;
    p.eigenvalues = values;
    double total = 0;
    for (double v : values) total += std::max(0.0, v);
    int keep = 1;
    double kept = std::max(0.0, values[0]);
    if (total > 0) {
        while (keep < dim && kept < energy * total) kept += std::max(0.0, values[std::size_t(keep++)]);
    }
    if (max_components > 0 && keep > max_components) {
        keep = max_components;
        kept = 0;
        for (int c = 0; c < keep; ++c) kept += std::max(0.0, values[std::size_t(c)]);
    }
    p.components = keep;
    p.retained_energy = total > 0 ? std::min(1.0, kept / total) : 1.0;
    p.mean.resize(D);
    for (std::size_t j = 0; j < D; ++j) p.mean[j] = static_cast<float>(mean[j]);
    p.basis.resize(std::size_t(keep) * D);
    for (std::size_t i = 0; i < std::size_t(keep) * D; ++i) p.basis[i] = static_cast<float>(vectors[i]);
    return p;
}

/// Fits a PCA to `rows` row vectors of `dim` floats (row-major). The covariance (divided by
/// rows - 1, or by 1 for a single row) is computed in double; the kept components are the fewest
/// leading ones whose eigenvalues sum to at least `energy` (in (0, 1]) of the total, capped at
/// `max_components` when that is positive (then retained_energy may be below `energy`).
/// At least one component is kept; if the data has no variance, retained_energy is 1.
inline Expected<Pca> fit_pca(const float* data, std::size_t rows, int dim, double energy = 0.8,
                             int max_components = 0) {
    return detail::raise(detail::fit_pca_impl(data, rows, dim, energy, max_components));
}

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_PCA_HPP
