#include "camo_test.hpp"

#include <algorithm>
#include <cstring>

// symmetric_eigen returns a Status (not an Expected): without exceptions, check its code directly.
#if CAMO_NOEXCEPTION
#define CAMO_TEST_CHECK_STATUS(expr, errc) CHECK((expr).code() == (errc))
#else
#define CAMO_TEST_CHECK_STATUS(expr, errc) CAMO_CHECK_ERROR(expr, errc)
#endif

namespace {

// Random orthogonal n x n matrix (rows orthonormal) by Gram-Schmidt on Gaussian rows, twice.
std::vector<double> random_orthogonal(int n, camo::Rng& rng) {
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
void check_eigen(const std::vector<double>& a, int n, const std::vector<double>& values, const std::vector<double>& vectors) {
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
    camo::Rng rng(11);
    for (int n : {1, 2, 3, 5, 8, 17, 33, 60}) {
        const std::size_t N = std::size_t(n);
        std::vector<double> a(N * N);
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = 0; j <= i; ++j) a[i * N + j] = a[j * N + i] = rng.uniform(-3.0, 3.0);
        std::vector<double> values, vectors;
        REQUIRE(camo::symmetric_eigen(a, n, values, vectors).ok());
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
    camo::Rng rng(12);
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
        REQUIRE(camo::symmetric_eigen(a, n, values, vectors).ok());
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
    REQUIRE(camo::symmetric_eigen(a, 60, values, vectors).ok());
    check_eigen(a, 60, values, vectors);
    for (int i = 0; i < 60; ++i) CHECK(std::fabs(values[std::size_t(i)] - (3.0 - double(i / 10))) < 1e-10);
}

TEST_CASE("symmetric_eigen: diagonal, zero and graded matrices") {
    {
        const std::vector<double> a = {1, 0, 0, 0, 3, 0, 0, 0, 2};
        std::vector<double> values, vectors;
        REQUIRE(camo::symmetric_eigen(a, 3, values, vectors).ok());
        CHECK(values == std::vector<double>{3, 2, 1});
        CHECK(vectors == std::vector<double>{0, 1, 0, 0, 0, 1, 1, 0, 0});
    }
    {
        const std::vector<double> a(16, 0.0);
        std::vector<double> values, vectors;
        REQUIRE(camo::symmetric_eigen(a, 4, values, vectors).ok());
        check_eigen(a, 4, values, vectors);
        for (double v : values) CHECK(v == 0.0);
    }
    {
        // entries spanning many orders of magnitude
        camo::Rng rng(13);
        std::vector<double> lam = {1e6, 1e3, 1, 1e-3, 1e-6, -1e2};
        const auto q = random_orthogonal(6, rng);
        const auto a = with_spectrum(lam, q);
        std::vector<double> values, vectors;
        REQUIRE(camo::symmetric_eigen(a, 6, values, vectors).ok());
        check_eigen(a, 6, values, vectors);
        CHECK(std::fabs(values[0] - 1e6) < 1e-8);
        CHECK(std::fabs(values[5] + 1e2) < 1e-8);
    }
}

TEST_CASE("symmetric_eigen: bad input is reported") {
    std::vector<double> values, vectors;
    CAMO_TEST_CHECK_STATUS(camo::symmetric_eigen(std::vector<double>{}, 0, values, vectors), camo::Errc::invalid_argument);
    CAMO_TEST_CHECK_STATUS(camo::symmetric_eigen(std::vector<double>(5, 1.0), 2, values, vectors), camo::Errc::size_mismatch);
    CAMO_TEST_CHECK_STATUS(camo::symmetric_eigen(std::vector<double>{1, 2, 3, 4}, 2, values, vectors), camo::Errc::invalid_argument);
    CAMO_TEST_CHECK_STATUS(camo::symmetric_eigen(std::vector<double>{1, NAN, NAN, 4}, 2, values, vectors),
                     camo::Errc::invalid_argument);
}

namespace {

// rows of mean + R^T diag(sqrt(var)) z, z standard normal; R rows are the axes.
std::vector<float> gaussian_rows(std::size_t rows, const std::vector<double>& var, const std::vector<double>& axes,
                                 const std::vector<double>& mean, camo::Rng& rng) {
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
    camo::Rng rng(21);
    struct Case {
        std::vector<double> var;
        double axis_tol;
        int axes_checked;
    };
    const Case cases[] = {{{9.0, 4.0, 0.25}, 0.999, 3},
                          {{10, 7, 5, 3, 2, 1.2, 0.8, 0.5, 0.3, 0.1}, 0.98, 10}};
    for (const Case& cs : cases) {
        const int D = int(cs.var.size());
        const auto axes = random_orthogonal(D, rng);
        std::vector<double> mean(static_cast<std::size_t>(D));
        for (auto& m : mean) m = rng.uniform(-5, 5);
        const std::size_t rows = 20000;
        const auto data = gaussian_rows(rows, cs.var, axes, mean, rng);
        const camo::Pca p = camo::fit_pca(data.data(), rows, D, 1.0);
        REQUIRE(p.dim == D);
        REQUIRE(p.eigenvalues.size() == std::size_t(D));
        for (int k = 0; k < D; ++k) {
            const double lam = p.eigenvalues[std::size_t(k)], want = cs.var[std::size_t(k)];
            CHECK(std::fabs(lam - want) < 0.05 * want);  // sampling error ~ sqrt(2/rows) = 1%
            CHECK(std::fabs(double(p.mean[std::size_t(k)]) - mean[std::size_t(k)]) < 0.05);
        }
        for (int k = 0; k < cs.axes_checked; ++k) {
            double dot = 0;
            for (int j = 0; j < D; ++j)
                dot += double(p.basis[std::size_t(k * D + j)]) * axes[std::size_t(k * D + j)];
            CHECK(std::fabs(dot) > cs.axis_tol);
        }
    }
}

TEST_CASE("fit_pca: equals the eigen-decomposition of a naive covariance, energy rule") {
    camo::Rng rng(22);
    for (std::size_t rows : {std::size_t(2), std::size_t(7), std::size_t(63), std::size_t(64), std::size_t(130)}) {
        const int D = 9;
        std::vector<float> data(rows * std::size_t(D));
        for (std::size_t r = 0; r < rows; ++r)
            for (int j = 0; j < D; ++j)
                data[r * std::size_t(D) + std::size_t(j)] = static_cast<float>(rng.normal() * (1.0 + j) + 3.0 * double(j));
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
        REQUIRE(camo::symmetric_eigen(cov, D, values, vectors).ok());
        double total = 0;
        for (double v : values) total += std::max(0.0, v);
        for (double energy : {0.3, 0.5, 0.8, 0.95, 0.999, 1.0}) {
            const camo::Pca p = camo::fit_pca(data.data(), rows, D, energy);
            for (int k = 0; k < D; ++k)
                CHECK(std::fabs(p.eigenvalues[std::size_t(k)] - values[std::size_t(k)]) < 1e-9 * (1 + std::fabs(values[0])));
            CHECK(p.retained_energy >= energy - 1e-12);
            // the fewest components: one less would not reach the energy
            double kept = 0;
            for (int k = 0; k + 1 < p.components; ++k) kept += std::max(0.0, values[std::size_t(k)]);
            CHECK(kept / total < energy + 1e-9);
            // a cap wins over the energy
            const camo::Pca capped = camo::fit_pca(data.data(), rows, D, energy, 1);
            CHECK(capped.components == 1);
            CHECK(capped.basis.size() == std::size_t(D));
        }
    }
}

TEST_CASE("fit_pca: basis is orthonormal, project and reconstruct are inverse on the span") {
    camo::Rng rng(23);
    const int D = 13;
    const std::size_t rows = 500;
    std::vector<float> data(rows * std::size_t(D));
    for (auto& v : data) v = static_cast<float>(rng.uniform(-1, 1));
    const camo::Pca all = camo::fit_pca(data.data(), rows, D, 1.0);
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
        for (int j = 0; j < D; ++j) CHECK(std::fabs(back[std::size_t(j)] - data[r * std::size_t(D) + std::size_t(j)]) < 1e-5);
    }
    all.project(all.mean.data(), coeff.data());
    for (float c : coeff) CHECK(std::fabs(c) < 1e-6);
    // a truncated PCA reconstructs the projection onto its span: the residual is orthogonal to it
    const camo::Pca few = camo::fit_pca(data.data(), rows, D, 0.5);
    REQUIRE(few.components < D);
    std::vector<float> c2(static_cast<std::size_t>(few.components));
    few.project(&data[0], c2.data());
    few.reconstruct(c2.data(), back.data());
    for (int c = 0; c < few.components; ++c) {
        double d = 0;
        for (int j = 0; j < D; ++j)
            d += double(few.basis[std::size_t(c * D + j)]) * (double(data[std::size_t(j)]) - double(back[std::size_t(j)]));
        CHECK(std::fabs(d) < 1e-5);
    }
}

TEST_CASE("fit_pca: deterministic, degenerate inputs, bad input") {
    camo::Rng rng(24);
    std::vector<float> data(300 * 6);
    for (auto& v : data) v = static_cast<float>(rng.normal());
    const camo::Pca a = camo::fit_pca(data.data(), 300, 6, 0.8);
    const camo::Pca b = camo::fit_pca(data.data(), 300, 6, 0.8);
    CHECK(a.components == b.components);
    CHECK(std::memcmp(a.basis.data(), b.basis.data(), a.basis.size() * sizeof(float)) == 0);
    CHECK(a.eigenvalues == b.eigenvalues);

    // one row, and constant rows: no variance, one component, retained energy 1
    for (std::size_t rows : {std::size_t(1), std::size_t(5)}) {
        std::vector<float> c(rows * 4, 2.5f);
        const camo::Pca p = camo::fit_pca(c.data(), rows, 4, 0.8);
        CHECK(p.components == 1);
        CHECK(p.retained_energy == 1.0);
        for (double v : p.eigenvalues) CHECK(v == 0.0);
        for (float m : p.mean) CHECK(m == 2.5f);
    }
    // rank-1 data: one component holds everything
    std::vector<float> line(100 * 3);
    for (std::size_t r = 0; r < 100; ++r)
        for (std::size_t j = 0; j < 3; ++j) line[r * 3 + j] = static_cast<float>(double(r) * double(j + 1));
    const camo::Pca l = camo::fit_pca(line.data(), 100, 3, 0.99);
    CHECK(l.components == 1);
    CHECK(l.retained_energy > 0.999999);

    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 0, 6), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::fit_pca(nullptr, 10, 6), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 300, 0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 300, 6, 0.0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 300, 6, 1.5), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 300, 6, 0.8, -1), camo::Errc::invalid_argument);
    data[17] = NAN;
    CAMO_CHECK_ERROR(camo::fit_pca(data.data(), 300, 6), camo::Errc::invalid_argument);
}
