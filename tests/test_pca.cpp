#include "camo_test.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_pca {

// symmetric_eigen returns a Status (not an Expected): without exceptions, check its code directly.
#if CAMO_NOEXCEPTION
#define CAMO_TEST_CHECK_STATUS(expr, errc) CHECK((expr).code() == (errc))
#else
#define CAMO_TEST_CHECK_STATUS(expr, errc) CAMO_CHECK_ERROR(expr, errc)
#endif

namespace {

// Random orthogonal n x n matrix (rows orthonormal) by Gram-Schmidt on Gaussian rows, twice.
std::vector<double> random_orthogonal(int n, camo::detail::Rng& rng) {
    const std::size_t N = std::size_t(n);
    std::vector<double> q(N * N);
    for (auto& v : q) v = rng.normal();
    for (int pass = 0; pass < 2; ++pass)
        for (std::size_t i = 0; i < N; ++i) {
            for (std::size_t j = 0; j < i; ++j) {
                double d = 0;
                for (std::size_t k = 0; k < N; ++k) d += q[i * N + k] * q[j * N + k];
                for (std::size_t k = 0; k < N; ++k) q[i * N + k] -= d * q[j * N + k];
            }
            double nn = 0;
            for (std::size_t k = 0; k < N; ++k) nn += q[i * N + k] * q[i * N + k];
            nn = std::sqrt(nn);
            for (std::size_t k = 0; k < N; ++k) q[i * N + k] /= nn;
        }
    return q;
}

// A = Q^T diag(lambda) Q for orthogonal Q (rows = eigenvectors).
std::vector<double> with_spectrum(const std::vector<double>& lambda, const std::vector<double>& q) {
    const std::size_t N = lambda.size();
    std::vector<double> a(N * N, 0.0);
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j < N; ++j) {
            double s = 0;
            for (std::size_t k = 0; k < N; ++k) s += q[k * N + i] * lambda[k] * q[k * N + j];
            a[i * N + j] = s;
        }
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j < i; ++j) a[i * N + j] = a[j * N + i];  // exactly symmetric
    return a;
}

double max_abs(const std::vector<double>& a) {
    double m = 0;
    for (double v : a) m = std::max(m, std::fabs(v));
    return m;
}

// Checks every invariant of an eigen-decomposition: descending values, orthonormal rows,
// A v = lambda v, V^T diag V = A, sign convention.
void check_eigen(const std::vector<double>& a, int n, const std::vector<double>& values,
                 const std::vector<double>& vectors) {
    const std::size_t N = std::size_t(n);
    REQUIRE(values.size() == N);
    REQUIRE(vectors.size() == N * N);
    const double scale = std::max(1.0, max_abs(a));
    const double tol = 1e-12 * scale * double(n);
    for (std::size_t i = 1; i < N; ++i) CHECK(values[i - 1] >= values[i]);
    double worst_orth = 0, worst_res = 0, worst_rec = 0;
    for (std::size_t i = 0; i < N; ++i) {
        for (std::size_t j = 0; j < N; ++j) {
            double d = 0;
            for (std::size_t k = 0; k < N; ++k) d += vectors[i * N + k] * vectors[j * N + k];
            worst_orth = std::max(worst_orth, std::fabs(d - (i == j ? 1.0 : 0.0)));
        }
        for (std::size_t r = 0; r < N; ++r) {
            double av = 0;
            for (std::size_t k = 0; k < N; ++k) av += a[r * N + k] * vectors[i * N + k];
            worst_res = std::max(worst_res, std::fabs(av - values[i] * vectors[i * N + r]));
        }
        // sign: the largest-magnitude component (first on a tie) is positive
        std::size_t big = 0;
        for (std::size_t k = 1; k < N; ++k)
            if (std::fabs(vectors[i * N + k]) > std::fabs(vectors[i * N + big])) big = k;
        CHECK(vectors[i * N + big] > 0);
    }
    for (std::size_t r = 0; r < N; ++r)
        for (std::size_t c = 0; c < N; ++c) {
            double s = 0;
            for (std::size_t k = 0; k < N; ++k) s += vectors[k * N + r] * values[k] * vectors[k * N + c];
            worst_rec = std::max(worst_rec, std::fabs(s - a[r * N + c]));
        }
    CHECK(worst_orth < 1e-12 * double(n));
    CHECK(worst_res < tol);
    CHECK(worst_rec < tol);
}

}  // namespace

TEST_CASE("symmetric_eigen: random symmetric matrices up to 60x60 satisfy every eigen invariant") {
    camo::detail::Rng rng(11);
    for (int n : {1, 2, 3, 5, 8, 17, 33, 60}) {
        const std::size_t N = std::size_t(n);
        std::vector<double> a(N * N);
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = 0; j <= i; ++j) a[i * N + j] = a[j * N + i] = rng.uniform(-3.0, 3.0);
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, n, values, vectors).ok());
        check_eigen(a, n, values, vectors);
        // trace and Frobenius norm are spectral invariants
        double tr = 0, fro = 0, sv = 0, sv2 = 0;
        for (std::size_t i = 0; i < N; ++i) tr += a[i * N + i];
        for (double v : a) fro += v * v;
        for (double v : values) {
            sv += v;
            sv2 += v * v;
        }
        CHECK(std::fabs(tr - sv) < 1e-10 * (1 + std::fabs(tr)));
        CHECK(std::fabs(fro - sv2) < 1e-10 * (1 + fro));
    }
}

TEST_CASE("symmetric_eigen: known spectra with repeated eigenvalues are recovered") {
    camo::detail::Rng rng(12);
    const std::vector<std::vector<double>> spectra = {
        {4, 4},
        {2, 2, 2},
        {5, 5, 5, 2, 2, -1, 0, 0},
        {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 3},
        {-2, -2, 7, 7, 7, 1e-9, 0, 3, 3, 3, 3, -5, -5, 10, 10, 10, 10, 10, 0.5, 0.5},
    };
    for (const auto& lam : spectra) {
        const int n = int(lam.size());
        const auto q = random_orthogonal(n, rng);
        const auto a = with_spectrum(lam, q);
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, n, values, vectors).ok());
        check_eigen(a, n, values, vectors);
        std::vector<double> sorted = lam;
        std::sort(sorted.begin(), sorted.end(), [](double x, double y) { return x > y; });
        for (std::size_t i = 0; i < lam.size(); ++i) CHECK(std::fabs(values[i] - sorted[i]) < 1e-11 * 10);
    }
    // a 60x60 matrix with a spectrum of 6 values, each 10 times
    std::vector<double> lam;
    for (int i = 0; i < 60; ++i) lam.push_back(double(i % 6) - 2.0);
    const auto q = random_orthogonal(60, rng);
    const auto a = with_spectrum(lam, q);
    std::vector<double> values, vectors;
    REQUIRE(camo::detail::symmetric_eigen(a, 60, values, vectors).ok());
    check_eigen(a, 60, values, vectors);
    for (int i = 0; i < 60; ++i) CHECK(std::fabs(values[std::size_t(i)] - (3.0 - double(i / 10))) < 1e-10);
}

TEST_CASE("symmetric_eigen with k: the leading k eigenvectors of the full run, to rounding") {
    // Oracle: the full decomposition (every vector rotated by the QR steps) and the invariants
    // (unit rows, orthogonal rows, A v = lambda v). The k path replays the same rotations on k
    // vectors, so the values are the same bits and the vectors the same up to rounding, even
    // where eigenvalues repeat and a vector is not unique.
    camo::detail::Rng rng(21);
    std::vector<std::vector<double>> mats;
    std::vector<int> sizes;
    for (int n : {1, 2, 3, 5, 17, 40, 60}) {
        const std::size_t N = std::size_t(n);
        std::vector<double> a(N * N);
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = 0; j <= i; ++j) a[i * N + j] = a[j * N + i] = rng.uniform(-3.0, 3.0);
        mats.push_back(a);
        sizes.push_back(n);
    }
    std::vector<double> lam;  // a 48 x 48 matrix with 6 values, each 8 times
    for (int i = 0; i < 48; ++i) lam.push_back(double(i % 6) - 2.0);
    mats.push_back(with_spectrum(lam, random_orthogonal(48, rng)));
    sizes.push_back(48);
    for (std::size_t m = 0; m < mats.size(); ++m) {
        const int n = sizes[m];
        const std::size_t N = std::size_t(n);
        const std::vector<double>& a = mats[m];
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, n, values, vectors).ok());
        for (int k : {1, 2, n / 3, n - 1, n, n + 5}) {
            if (k < 1) continue;
            CAPTURE(n);
            CAPTURE(k);
            std::vector<double> kv, kvec;
            REQUIRE(camo::detail::symmetric_eigen(a, n, kv, kvec, k).ok());
            const std::size_t K = std::min(std::size_t(k), N);
            REQUIRE(kvec.size() == K * N);
            CHECK(kv == values);  // the same QR steps: the same bits
            double worst = 0, worst_orth = 0, worst_res = 0;
            for (std::size_t i = 0; i < K; ++i) {
                for (std::size_t j = 0; j < N; ++j)
                    worst = std::max(worst, std::fabs(kvec[i * N + j] - vectors[i * N + j]));
                for (std::size_t i2 = 0; i2 < K; ++i2) {
                    double d = 0;
                    for (std::size_t j = 0; j < N; ++j) d += kvec[i * N + j] * kvec[i2 * N + j];
                    worst_orth = std::max(worst_orth, std::fabs(d - (i == i2 ? 1.0 : 0.0)));
                }
                for (std::size_t r = 0; r < N; ++r) {
                    double av = 0;
                    for (std::size_t j = 0; j < N; ++j) av += a[r * N + j] * kvec[i * N + j];
                    worst_res = std::max(worst_res, std::fabs(av - kv[i] * kvec[i * N + r]));
                }
            }
            CHECK(worst < 1e-12 * double(n));
            CHECK(worst_orth < 1e-12 * double(n));
            CHECK(worst_res < 1e-11 * double(n));
            if (std::size_t(k) >= N) CHECK(kvec == vectors);  // k >= n is the full run
        }
    }
    std::vector<double> values, vectors;
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(mats[2], 3, values, vectors, -1),
                           camo::Errc::invalid_argument);
}

TEST_CASE("symmetric_eigen: diagonal, zero and graded matrices") {
    {
        const std::vector<double> a = {1, 0, 0, 0, 3, 0, 0, 0, 2};
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, 3, values, vectors).ok());
        CHECK(values == std::vector<double>{3, 2, 1});
        CHECK(vectors == std::vector<double>{0, 1, 0, 0, 0, 1, 1, 0, 0});
    }
    {
        const std::vector<double> a(16, 0.0);
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, 4, values, vectors).ok());
        check_eigen(a, 4, values, vectors);
        for (double v : values) CHECK(v == 0.0);
    }
    {
        // entries spanning many orders of magnitude
        camo::detail::Rng rng(13);
        std::vector<double> lam = {1e6, 1e3, 1, 1e-3, 1e-6, -1e2};
        const auto q = random_orthogonal(6, rng);
        const auto a = with_spectrum(lam, q);
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, 6, values, vectors).ok());
        check_eigen(a, 6, values, vectors);
        CHECK(std::fabs(values[0] - 1e6) < 1e-8);
        CHECK(std::fabs(values[5] + 1e2) < 1e-8);
    }
}

TEST_CASE("symmetric_eigen: bad input is reported") {
    std::vector<double> values, vectors;
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(std::vector<double>{}, 0, values, vectors),
                           camo::Errc::invalid_argument);
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(std::vector<double>(5, 1.0), 2, values, vectors),
                           camo::Errc::size_mismatch);
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(std::vector<double>{1, 2, 3, 4}, 2, values, vectors),
                           camo::Errc::invalid_argument);
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(std::vector<double>{1, NAN, NAN, 4}, 2, values, vectors),
                           camo::Errc::invalid_argument);
}

namespace {

// rows of mean + R^T diag(sqrt(var)) z, z standard normal; R rows are the axes.
std::vector<float> gaussian_rows(std::size_t rows, const std::vector<double>& var, const std::vector<double>& axes,
                                 const std::vector<double>& mean, camo::detail::Rng& rng) {
    const std::size_t D = var.size();
    std::vector<float> data(rows * D);
    std::vector<double> z(D);
    for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t k = 0; k < D; ++k) z[k] = rng.normal() * std::sqrt(var[k]);
        for (std::size_t j = 0; j < D; ++j) {
            double s = mean[j];
            for (std::size_t k = 0; k < D; ++k) s += axes[k * D + j] * z[k];
            data[r * D + j] = static_cast<float>(s);
        }
    }
    return data;
}

}  // namespace

TEST_CASE("fit_pca: recovers the axes and variances of rotated anisotropic Gaussians (3-D and 10-D)") {
    camo::detail::Rng rng(21);
    struct Case {
        std::vector<double> var;
        double axis_tol;
        int axes_checked;
    };
    const Case cases[] = {{{9.0, 4.0, 0.25}, 0.999, 3}, {{10, 7, 5, 3, 2, 1.2, 0.8, 0.5, 0.3, 0.1}, 0.98, 10}};
    for (const Case& cs : cases) {
        const int D = int(cs.var.size());
        const auto axes = random_orthogonal(D, rng);
        std::vector<double> mean(static_cast<std::size_t>(D));
        for (auto& m : mean) m = rng.uniform(-5, 5);
        const std::size_t rows = 20000;
        const auto data = gaussian_rows(rows, cs.var, axes, mean, rng);
        const camo::detail::Pca p = camo::detail::fit_pca(data.data(), rows, D, 1.0);
        REQUIRE(p.dim == D);
        REQUIRE(p.eigenvalues.size() == std::size_t(D));
        for (int k = 0; k < D; ++k) {
            const double lam = p.eigenvalues[std::size_t(k)], want = cs.var[std::size_t(k)];
            CHECK(std::fabs(lam - want) < 0.05 * want);  // sampling error ~ sqrt(2/rows) = 1%
            CHECK(std::fabs(double(p.mean[std::size_t(k)]) - mean[std::size_t(k)]) < 0.05);
        }
        for (int k = 0; k < cs.axes_checked; ++k) {
            double dot = 0;
            for (int j = 0; j < D; ++j) dot += double(p.basis[std::size_t(k * D + j)]) * axes[std::size_t(k * D + j)];
            CHECK(std::fabs(dot) > cs.axis_tol);
        }
    }
}

TEST_CASE("fit_pca: equals the eigen-decomposition of a naive covariance, energy rule") {
    camo::detail::Rng rng(22);
    for (std::size_t rows : {std::size_t(2), std::size_t(7), std::size_t(63), std::size_t(64), std::size_t(130)}) {
        const int D = 9;
        std::vector<float> data(rows * std::size_t(D));
        for (std::size_t r = 0; r < rows; ++r)
            for (int j = 0; j < D; ++j)
                data[r * std::size_t(D) + std::size_t(j)] =
                    static_cast<float>(rng.normal() * (1.0 + j) + 3.0 * double(j));
        // oracle: two-pass covariance in long double
        std::vector<long double> mean(std::size_t(D), 0.0L);
        for (std::size_t r = 0; r < rows; ++r)
            for (int j = 0; j < D; ++j) mean[std::size_t(j)] += data[r * std::size_t(D) + std::size_t(j)];
        for (auto& m : mean) m /= static_cast<long double>(rows);
        std::vector<double> cov(std::size_t(D * D));
        for (int i = 0; i < D; ++i)
            for (int j = 0; j < D; ++j) {
                long double s = 0;
                for (std::size_t r = 0; r < rows; ++r)
                    s += (data[r * std::size_t(D) + std::size_t(i)] - mean[std::size_t(i)]) *
                         (data[r * std::size_t(D) + std::size_t(j)] - mean[std::size_t(j)]);
                cov[std::size_t(i * D + j)] = static_cast<double>(s / static_cast<long double>(rows - 1));
            }
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(cov, D, values, vectors).ok());
        double total = 0;
        for (double v : values) total += std::max(0.0, v);
        for (double energy : {0.3, 0.5, 0.8, 0.95, 0.999, 1.0}) {
            const camo::detail::Pca p = camo::detail::fit_pca(data.data(), rows, D, energy);
            for (int k = 0; k < D; ++k)
                CHECK(std::fabs(p.eigenvalues[std::size_t(k)] - values[std::size_t(k)]) <
                      1e-9 * (1 + std::fabs(values[0])));
            CHECK(p.retained_energy >= energy - 1e-12);
            // the fewest components: one less would not reach the energy
            double kept = 0;
            for (int k = 0; k + 1 < p.components; ++k) kept += std::max(0.0, values[std::size_t(k)]);
            CHECK(kept / total < energy + 1e-9);
            // a cap wins over the energy
            const camo::detail::Pca capped = camo::detail::fit_pca(data.data(), rows, D, energy, 1);
            CHECK(capped.components == 1);
            CHECK(capped.basis.size() == std::size_t(D));
            // computed for the cap only (symmetric_eigen with k), the kept vectors are the full fit's
            const camo::detail::Pca full = camo::detail::fit_pca(data.data(), rows, D, 1.0);
            const camo::detail::Pca four = camo::detail::fit_pca(data.data(), rows, D, 1.0, 4);
            REQUIRE(four.components == std::min(4, full.components));
            for (std::size_t j = 0; j < four.basis.size(); ++j) CHECK(std::fabs(four.basis[j] - full.basis[j]) < 1e-6f);
            for (int j = 0; j < D; ++j)
                CHECK(std::fabs(capped.basis[std::size_t(j)] - full.basis[std::size_t(j)]) < 1e-6f);
        }
    }
}

TEST_CASE("fit_pca: basis is orthonormal, project and reconstruct are inverse on the span") {
    camo::detail::Rng rng(23);
    const int D = 13;
    const std::size_t rows = 500;
    std::vector<float> data(rows * std::size_t(D));
    for (auto& v : data) v = static_cast<float>(rng.uniform(-1, 1));
    const camo::detail::Pca all = camo::detail::fit_pca(data.data(), rows, D, 1.0);
    REQUIRE(all.components == D);
    for (int i = 0; i < D; ++i)
        for (int j = 0; j < D; ++j) {
            double d = 0;
            for (int k = 0; k < D; ++k)
                d += double(all.basis[std::size_t(i * D + k)]) * double(all.basis[std::size_t(j * D + k)]);
            CHECK(std::fabs(d - (i == j ? 1.0 : 0.0)) < 1e-5);
        }
    std::vector<float> coeff(static_cast<std::size_t>(D)), back(static_cast<std::size_t>(D));
    for (std::size_t r = 0; r < 20; ++r) {
        all.project(&data[r * std::size_t(D)], coeff.data());
        all.reconstruct(coeff.data(), back.data());
        for (int j = 0; j < D; ++j)
            CHECK(std::fabs(back[std::size_t(j)] - data[r * std::size_t(D) + std::size_t(j)]) < 1e-5);
    }
    all.project(all.mean.data(), coeff.data());
    for (float c : coeff) CHECK(std::fabs(c) < 1e-6);
    // a truncated PCA reconstructs the projection onto its span: the residual is orthogonal to it
    const camo::detail::Pca few = camo::detail::fit_pca(data.data(), rows, D, 0.5);
    REQUIRE(few.components < D);
    std::vector<float> c2(static_cast<std::size_t>(few.components));
    few.project(&data[0], c2.data());
    few.reconstruct(c2.data(), back.data());
    for (int c = 0; c < few.components; ++c) {
        double d = 0;
        for (int j = 0; j < D; ++j)
            d += double(few.basis[std::size_t(c * D + j)]) *
                 (double(data[std::size_t(j)]) - double(back[std::size_t(j)]));
        CHECK(std::fabs(d) < 1e-5);
    }
}

TEST_CASE("Pca::project: each coefficient is the double sum over j = 0, 1, ... bit for bit (any dim, any count)") {
    // four components are summed side by side; the sums must stay those of one at a time
    camo::detail::Rng rng(31);
    for (const int D : {3, 13, 49, 64, 65, 90}) {
        const std::size_t rows = 400;
        std::vector<float> data(rows * std::size_t(D));
        for (auto& v : data) v = static_cast<float>(rng.uniform(-3, 3));
        for (const double energy : {0.3, 0.8, 1.0}) {
            const camo::detail::Pca p = camo::detail::fit_pca(data.data(), rows, D, energy);
            CAPTURE(D);
            CAPTURE(p.components);
            std::vector<float> got(std::size_t(p.components));
            for (std::size_t r = 0; r < rows; r += 37) {
                const float* x = &data[r * std::size_t(D)];
                p.project(x, got.data());
                for (int c = 0; c < p.components; ++c) {
                    double s = 0;
                    for (int j = 0; j < D; ++j)
                        s += double(p.basis[std::size_t(c * D + j)]) * (double(x[j]) - double(p.mean[std::size_t(j)]));
                    const float want = static_cast<float>(s);
                    CHECK(std::memcmp(&got[std::size_t(c)], &want, sizeof want) == 0);
                }
            }
        }
    }
}

TEST_CASE("fit_pca: deterministic, degenerate inputs, bad input") {
    camo::detail::Rng rng(24);
    std::vector<float> data(300 * 6);
    for (auto& v : data) v = static_cast<float>(rng.normal());
    const camo::detail::Pca a = camo::detail::fit_pca(data.data(), 300, 6, 0.8);
    const camo::detail::Pca b = camo::detail::fit_pca(data.data(), 300, 6, 0.8);
    CHECK(a.components == b.components);
    CHECK(std::memcmp(a.basis.data(), b.basis.data(), a.basis.size() * sizeof(float)) == 0);
    CHECK(a.eigenvalues == b.eigenvalues);

    // one row, and constant rows: no variance, one component, retained energy 1
    for (std::size_t rows : {std::size_t(1), std::size_t(5)}) {
        std::vector<float> c(rows * 4, 2.5f);
        const camo::detail::Pca p = camo::detail::fit_pca(c.data(), rows, 4, 0.8);
        CHECK(p.components == 1);
        CHECK(p.retained_energy == 1.0);
        for (double v : p.eigenvalues) CHECK(v == 0.0);
        for (float m : p.mean) CHECK(m == 2.5f);
    }
    // rank-1 data: one component holds everything
    std::vector<float> line(100 * 3);
    for (std::size_t r = 0; r < 100; ++r)
        for (std::size_t j = 0; j < 3; ++j) line[r * 3 + j] = static_cast<float>(double(r) * double(j + 1));
    const camo::detail::Pca l = camo::detail::fit_pca(line.data(), 100, 3, 0.99);
    CHECK(l.components == 1);
    CHECK(l.retained_energy > 0.999999);

    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 0, 6), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(nullptr, 10, 6), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 300, 0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 300, 6, 0.0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 300, 6, 1.5), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 300, 6, 0.8, -1), camo::Errc::invalid_argument);
    data[17] = NAN;
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 300, 6), camo::Errc::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Rank-deficient and badly scaled matrices (issue #8: symmetric_eigen reported Errc::internal
// for w w^T with n >= 31: the Householder reduction shrinks the trailing columns by about eps
// per step, their v^T v underflowed to 0 and beta = 2 / v^T v made the tridiagonal NaN). The
// oracles are closed forms; every tolerance is relative to the matrix's norm.

namespace {

// Checks an eigen-decomposition against a known spectrum `want` (any order), relative to the
// matrix's norm: eigenvalues, A v = lambda v, orthonormal rows, sum of eigenvalues = trace.
void check_spectrum(const std::vector<double>& a, int n, std::vector<double> want, const char* what) {
    INFO(what << ", n = " << n);
    const std::size_t N = std::size_t(n);
    std::vector<double> values, vectors;
    const camo::Status st = camo::detail::symmetric_eigen(a, n, values, vectors);
    INFO(st.message());
    REQUIRE(st.ok());
    REQUIRE(values.size() == N);
    REQUIRE(vectors.size() == N * N);
    std::sort(want.begin(), want.end(), [](double x, double y) { return x > y; });
    double norm = 0;  // max row sum: an upper bound of the spectral norm
    for (std::size_t i = 0; i < N; ++i) {
        double s = 0;
        for (std::size_t j = 0; j < N; ++j) s += std::fabs(a[i * N + j]);
        norm = std::max(norm, s);
    }
    for (double v : want) norm = std::max(norm, std::fabs(v));
    const double tol = 1e-13 * double(n + 4) * norm;
    double worst_val = 0, worst_res = 0, worst_orth = 0, trace = 0, sum = 0;
    for (std::size_t i = 0; i < N; ++i) {
        REQUIRE(std::isfinite(values[i]));
        if (i > 0) CHECK(values[i - 1] >= values[i]);
        worst_val = std::max(worst_val, std::fabs(values[i] - want[i]));
        trace += a[i * N + i];
        sum += values[i];
        for (std::size_t r = 0; r < N; ++r) {
            double av = 0;
            for (std::size_t k = 0; k < N; ++k) av += a[r * N + k] * vectors[i * N + k];
            worst_res = std::max(worst_res, std::fabs(av - values[i] * vectors[i * N + r]));
        }
        for (std::size_t j = 0; j <= i; ++j) {
            double d = 0;
            for (std::size_t k = 0; k < N; ++k) d += vectors[i * N + k] * vectors[j * N + k];
            worst_orth = std::max(worst_orth, std::fabs(d - (i == j ? 1.0 : 0.0)));
        }
    }
    INFO("norm " << norm << ": eigenvalue error " << worst_val << ", residual " << worst_res << ", orthogonality "
                 << worst_orth);
    CHECK(worst_val <= tol);
    CHECK(worst_res <= tol);
    CHECK(worst_orth <= 1e-13 * double(n + 4));
    CHECK(std::fabs(sum - trace) <= tol);
}

std::vector<double> outer(const std::vector<double>& w) {
    const std::size_t N = w.size();
    std::vector<double> a(N * N);
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j < N; ++j) a[i * N + j] = w[i] * w[j];
    return a;
}

double norm2(const std::vector<double>& w) {
    double s = 0;
    for (double v : w) s += v * v;
    return s;
}

}  // namespace

TEST_CASE("symmetric_eigen: rank 0, the zero matrix of any size") {
    for (int n : {1, 2, 7, 31, 40, 100}) {
        const std::vector<double> a(std::size_t(n * n), 0.0);
        check_spectrum(a, n, std::vector<double>(std::size_t(n), 0.0), "zero matrix");
        std::vector<double> values, vectors;
        REQUIRE(camo::detail::symmetric_eigen(a, n, values, vectors).ok());
        for (double v : values) CHECK(v == 0.0);
    }
}

TEST_CASE("symmetric_eigen: rank 1, w w^T has eigenvalues |w|^2, 0, ..., 0 and eigenvector w / |w|") {
    // the fuzz reproducer's pattern (a checkerboard's patch difference), every n to 64
    const double base[4] = {7.43695831, 32.0836983, -37.8062286, 0.0};
    camo::detail::Rng rng(31);
    for (int kind = 0; kind < 3; ++kind)
        for (int n = 1; n <= 64; ++n) {
            std::vector<double> w(static_cast<std::size_t>(n));
            for (int j = 0; j < n; ++j) {
                double v = 0;
                if (kind == 0) v = base[j % 4] * ((j / 4) % 2 ? 1.0 : -1.0);
                if (kind == 1) v = rng.normal();
                if (kind == 2) v = double(rng.below(5)) - 2.0;  // small integers, many zeros
                w[std::size_t(j)] = v;
            }
            if (norm2(w) == 0) w[0] = 1;
            std::vector<double> want(static_cast<std::size_t>(n), 0.0);
            want[0] = norm2(w);
            const std::vector<double> a = outer(w);
            check_spectrum(a, n, want,
                           kind == 0   ? "rank 1, fuzz pattern"
                           : kind == 1 ? "rank 1, normal"
                                       : "rank 1, integers");
            std::vector<double> values, vectors;
            REQUIRE(camo::detail::symmetric_eigen(a, n, values, vectors).ok());
            double dot = 0;
            for (int j = 0; j < n; ++j) dot += vectors[std::size_t(j)] * w[std::size_t(j)];
            CHECK(std::fabs(dot) == doctest::Approx(std::sqrt(norm2(w))).epsilon(1e-12));
        }
}

TEST_CASE("symmetric_eigen: rank k < n, sums of k orthogonal outer products") {
    // A = sum_c lambda_c q_c q_c^T over k rows of a random orthogonal matrix: eigenvalues
    // lambda_1..lambda_k and n - k zeros; also with repeated nonzero eigenvalues
    camo::detail::Rng rng(32);
    for (int n : {3, 8, 31, 36, 50, 90})
        for (int k : {1, 2, 3, n / 4, n / 2, n - 1}) {
            if (k < 1 || k >= n) continue;
            const auto q = random_orthogonal(n, rng);
            for (int rep = 0; rep < 2; ++rep) {
                std::vector<double> lam(static_cast<std::size_t>(n), 0.0);
                for (int c = 0; c < k; ++c) lam[std::size_t(c)] = rep ? 4.0 : rng.uniform(0.5, 100.0);
                const std::size_t N = std::size_t(n);
                std::vector<double> a(N * N, 0.0);
                for (int c = 0; c < k; ++c)
                    for (std::size_t i = 0; i < N; ++i)
                        for (std::size_t j = 0; j < N; ++j)
                            a[i * N + j] += lam[std::size_t(c)] * q[std::size_t(c) * N + i] * q[std::size_t(c) * N + j];
                for (std::size_t i = 0; i < N; ++i)
                    for (std::size_t j = 0; j < i; ++j) a[i * N + j] = a[j * N + i];
                check_spectrum(a, n, lam, rep ? "rank k, repeated eigenvalue 4" : "rank k");
            }
        }
    // a zero block: [[B, 0], [0, 0]] with B = w w^T + 2 I (eigenvalues |w|^2 + 2, 2, ..., 2)
    for (int n : {6, 33, 64}) {
        const std::size_t N = std::size_t(n), M = N / 2;
        std::vector<double> w(M);
        for (auto& v : w) v = rng.uniform(-3, 3);
        std::vector<double> a(N * N, 0.0), want(N, 0.0);
        for (std::size_t i = 0; i < M; ++i)
            for (std::size_t j = 0; j < M; ++j) a[i * N + j] = w[i] * w[j] + (i == j ? 2.0 : 0.0);
        for (std::size_t i = 0; i < M; ++i) want[i] = 2.0;
        want[0] = norm2(w) + 2.0;
        check_spectrum(a, n, want, "zero block");
    }
}

TEST_CASE("symmetric_eigen: the scale of the matrix does not matter (1e-300 to 1e300)") {
    camo::detail::Rng rng(33);
    const std::vector<double> lam = {5, 5, 3, 1, 0, 0, 0, -2, -2, 7, 0.25, 0, 1, 1, 9, 0, 0, 0,
                                     0, 4, 4, 4, 0, 0, 0, 0,  0,  0, 0,    0, 0, 0, 0, 6, 0, 0};
    const int n = int(lam.size());
    const auto q = random_orthogonal(n, rng);
    for (double c : {1e-300, 1e-200, 1e-150, 1e-20, 1.0, 1e20, 1e150, 1e200, 1e300}) {
        std::vector<double> l = lam;
        for (double& v : l) v *= c;
        check_spectrum(with_spectrum(l, q), n, l, "scaled spectrum");
        std::vector<double> w(static_cast<std::size_t>(n));
        for (auto& v : w) v = rng.normal() * std::sqrt(c);
        std::vector<double> want(static_cast<std::size_t>(n), 0.0);
        want[0] = norm2(w);
        check_spectrum(outer(w), n, want, "scaled rank 1");
    }
    // tridiagonal Toeplitz with a zero diagonal: eigenvalues 2 b cos(k pi / (n + 1)); at
    // b = 1e-300 the Wilkinson shift's b^2 underflows, at 1e300 it overflows
    for (double b : {1e-300, 1e-160, 1.0, 1e160, 1e300})
        for (int nn : {2, 5, 12, 40}) {
            const std::size_t N = std::size_t(nn);
            std::vector<double> a(N * N, 0.0), want(N);
            for (std::size_t i = 0; i + 1 < N; ++i) a[i * N + i + 1] = a[(i + 1) * N + i] = b;
            for (std::size_t k = 0; k < N; ++k)
                want[k] = 2.0 * b * std::cos(double(k + 1) * 3.14159265358979323846 / double(nn + 1));
            check_spectrum(a, nn, want, "Toeplitz");
        }
}

TEST_CASE("fit_pca: rows taking two or three distinct values (rank-deficient covariances)") {
    // Two points a, b taken n1 and n2 times (N = n1 + n2 rows): the covariance is
    // n1 n2 / (N (N - 1)) (a - b)(a - b)^T, one eigenvalue, the rest 0. A checkerboard
    // background's patches are exactly this (the fuzz reproducer open-pca-qr-no-convergence).
    camo::detail::Rng rng(34);
    const double base[4] = {7.43695831, 32.0836983, -37.8062286, 0.0};  // the fuzz reproducer's difference
    for (int dim : {4, 27, 36, 75, 100})
        for (std::size_t n1 : {std::size_t(1), std::size_t(17), std::size_t(500)})
            for (int fuzz = 0; fuzz < 2; ++fuzz) {
                const std::size_t n2 = 300, N = n1 + n2, D = std::size_t(dim);
                std::vector<float> pa(D), pb(D), data(N * D);
                for (std::size_t j = 0; j < D; ++j) {
                    pa[j] = static_cast<float>(rng.below(256));
                    pb[j] = fuzz ? static_cast<float>(double(pa[j]) + base[j % 4] * ((j / 4) % 2 ? 1.0 : -1.0))
                                 : static_cast<float>(rng.below(256));
                }
                std::vector<int> is_a(N, 0);  // n1 rows of a among n2 of b, in a seeded order
                for (std::size_t r = 0; r < n1; ++r) is_a[r] = 1;
                for (std::size_t r = N - 1; r > 0; --r) std::swap(is_a[r], is_a[std::size_t(rng.below(r + 1))]);
                for (std::size_t r = 0; r < N; ++r)
                    for (std::size_t j = 0; j < D; ++j) data[r * D + j] = is_a[r] ? pa[j] : pb[j];
                double d2 = 0;
                for (std::size_t j = 0; j < D; ++j)
                    d2 += (double(pa[j]) - double(pb[j])) * (double(pa[j]) - double(pb[j]));
                const double want = double(n1) * double(n2) / (double(N) * double(N - 1)) * d2;
                const camo::Expected<camo::detail::Pca> r = camo::detail::fit_pca(data.data(), N, dim, 1.0);
                INFO("dim " << dim << ", n1 " << n1 << (fuzz ? ", fuzz pattern: " : ": ") << r.status().message());
                REQUIRE(r.ok());
                const camo::detail::Pca& p = r.value();
                CHECK(p.eigenvalues[0] == doctest::Approx(want).epsilon(1e-9));
                double rest = 0;
                for (std::size_t k = 1; k < D; ++k) rest = std::max(rest, std::fabs(p.eigenvalues[k]));
                CHECK(rest <= 1e-9 * want);
                // the first axis is (a - b) / |a - b|
                double dot = 0;
                for (std::size_t j = 0; j < D; ++j) dot += double(p.basis[j]) * (double(pa[j]) - double(pb[j]));
                CHECK(std::fabs(dot) == doctest::Approx(std::sqrt(d2)).epsilon(1e-6));
                const camo::detail::Pca q = camo::detail::fit_pca(data.data(), N, dim, 0.999).value();
                CHECK(q.components == 1);
            }
    // three points in general position: rank 2; eigenvalues sum to the trace of the covariance
    for (int dim : {36, 100}) {
        const std::size_t D = std::size_t(dim), N = 90;
        std::vector<float> pts(3 * D), data(N * D);
        for (auto& v : pts) v = static_cast<float>(rng.below(256));
        for (std::size_t r = 0; r < N; ++r)
            for (std::size_t j = 0; j < D; ++j) data[r * D + j] = pts[(r % 3) * D + j];
        std::vector<double> mean(D, 0.0);
        for (std::size_t j = 0; j < D; ++j)
            mean[j] = (double(pts[j]) + double(pts[D + j]) + double(pts[2 * D + j])) / 3.0;
        double trace = 0;
        for (std::size_t j = 0; j < D; ++j)
            for (std::size_t c = 0; c < 3; ++c)
                trace += 30.0 * (double(pts[c * D + j]) - mean[j]) * (double(pts[c * D + j]) - mean[j]);
        trace /= double(N - 1);
        const camo::Expected<camo::detail::Pca> r = camo::detail::fit_pca(data.data(), N, dim, 0.999999);
        INFO(r.status().message());
        REQUIRE(r.ok());
        double sum = 0, rest = 0;
        for (std::size_t k = 0; k < D; ++k) sum += r.value().eigenvalues[k];
        for (std::size_t k = 2; k < D; ++k) rest = std::max(rest, std::fabs(r.value().eigenvalues[k]));
        CHECK(sum == doctest::Approx(trace).epsilon(1e-9));
        CHECK(rest <= 1e-9 * trace);
        CHECK(r.value().eigenvalues[1] > 1e-3 * trace);
        CHECK(r.value().components == 2);
    }
}

TEST_CASE("pca: the engines return the entry points' errors without raising") {
    std::vector<double> values, vectors;
    const camo::Status eig = camo::detail::symmetric_eigen_impl(std::vector<double>(5, 1.0), 2, values, vectors);
    CHECK(eig.code() == camo::Errc::size_mismatch);
    CHECK(eig.message() == "A has 5 values but n = 2 requires n*n = 4");
    CHECK(camo::detail::symmetric_eigen_impl(std::vector<double>{2, 1, 1, 2}, 2, values, vectors).ok());
    REQUIRE(values.size() == 2);
    CHECK(std::fabs(values[0] - 3.0) < 1e-12);
    CHECK(std::fabs(values[1] - 1.0) < 1e-12);
    CAMO_TEST_CHECK_STATUS(camo::detail::symmetric_eigen(std::vector<double>{1, 2}, 50000, values, vectors),
                           camo::Errc::limit_exceeded);
    std::vector<float> data(12, 1.0f);
    const camo::Status pca = camo::detail::fit_pca_impl(data.data(), 4, 3, 2.0, 0).status();
    CHECK(pca.code() == camo::Errc::invalid_argument);
    CHECK(pca.message() == "energy = 2 is not allowed: must be a finite number in (0, 1]");
    data[5] = INFINITY;
    CHECK(camo::detail::fit_pca_impl(data.data(), 4, 3, 0.8, 0).status().code() == camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), 4, 3), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::fit_pca(data.data(), std::numeric_limits<std::size_t>::max(), 3),
                     camo::Errc::limit_exceeded);
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo_test::at_xy;
using camo_test::ellipse_figure;
using camo_test::fast_options;
using camo_test::status_of_call;

TEST_CASE("fixed: the PCA of a rank-deficient covariance converges (fuzz: open-pca-qr-no-convergence)") {
    // pca.hpp: the Householder reduction shrinks the trailing columns of w w^T by about eps per
    // step; from n = 31 on a column of ~1e-155 had v^T v underflow to 0, beta = 2 / v^T v = inf,
    // and the NaN tridiagonal never converged (Errc::internal after 40n+40 QR steps). Fixed:
    // v is kept scaled by a power of two, the matrix is scaled to entries <= 1 (both exact), and
    // the QR deflates also against the matrix norm. Oracle: w w^T has eigenvalues |w|^2, 0, ..., 0.
    const double base[4] = {7.43695831, 32.0836983, -37.8062286, 0.0};
    const int n = 36;  // fails for every n >= 31 with this w
    std::vector<double> w(static_cast<std::size_t>(n)), A(static_cast<std::size_t>(n * n));
    double w2 = 0;
    for (int j = 0; j < n; ++j) {
        w[std::size_t(j)] = base[j % 4] * ((j / 4) % 2 ? 1.0 : -1.0);
        w2 += w[std::size_t(j)] * w[std::size_t(j)];
    }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) A[std::size_t(i * n + j)] = w[std::size_t(i)] * w[std::size_t(j)];
    std::vector<double> values, vectors;
    const camo::Status st = status_of_call([&] { return camo::detail::symmetric_eigen(A, n, values, vectors); });
    INFO(st.message());
    CHECK(st.ok());
    if (st.ok()) {
        CHECK(values[0] == doctest::Approx(w2).epsilon(1e-12));
        for (std::size_t k = 1; k < values.size(); ++k) CHECK(std::fabs(values[k]) <= 1e-9 * w2);
        double dot = 0;
        for (int j = 0; j < n; ++j) dot += vectors[std::size_t(j)] * w[std::size_t(j)];
        CHECK(std::fabs(dot) == doctest::Approx(std::sqrt(w2)).epsilon(1e-9));
    }
    // the pipeline on a checkerboard background of two colours: today Errc::internal
    camo::Image<std::uint8_t> bg(32, 32, 3);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            const bool a = (x + y) % 2 != 0;
            bg.at(x, y, 0) = a ? 18 : 7;
            bg.at(x, y, 1) = a ? 96 : 92;
            bg.at(x, y, 2) = a ? 240 : 154;
        }
    camo::Scene s(bg.cview());
    s.add_figure(ellipse_figure(12, 10).cview(), at_xy(16, 16));
    camo::Options o = fast_options();  // no smoothing, so that the checkerboard stays one
    o.levels = 2;
    o.segmentation.smooth_sigma = 0;
    o.segmentation.min_segment_pixels = 2;
    o.synthesis.interior_stride = 1;
    const camo::Expected<camo::Result> r = camo::try_camouflage(s, o);
    INFO(r.status().message());
    CHECK(r.ok());
}

}  // namespace unit_pca
#undef CAMO_TEST_CHECK_STATUS
