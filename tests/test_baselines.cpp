#include "camo_test.hpp"


#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_baselines {

namespace {

using camo::Image;
using camo::Mask;

Image<std::uint8_t> random_rgb(int w, int h, std::uint64_t seed, int lo = 0, int hi = 255) {
    camo::detail::Rng rng(seed);
    Image<std::uint8_t> img(w, h, 3);
    for (auto& v : img.storage()) v = static_cast<std::uint8_t>(rng.between(lo, hi));
    return img;
}

using camo_test::disc_mask;

Mask rect_mask(int w, int h, camo::Rect r) {
    Mask m(w, h, 1, 0);
    for (int y = r.y; y < r.bottom(); ++y)
        for (int x = r.x; x < r.right(); ++x) m.at(x, y) = 255;
    return m;
}

// A smooth, structured background (texture-transfer tests need more than noise).
Image<std::uint8_t> structured(int w, int h, std::uint64_t seed) {
    camo::detail::Rng rng(seed);
    Image<std::uint8_t> img(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double v = 120 + 60 * std::sin(x * 0.21) * std::cos(y * 0.17) + 30 * std::sin((x - 2 * y) * 0.05) +
                             rng.uniform(-10, 10);
            img.at(x, y, 0) = camo::detail::to_u8(static_cast<float>(v));
            img.at(x, y, 1) = camo::detail::to_u8(static_cast<float>(v * 0.9));
            img.at(x, y, 2) = camo::detail::to_u8(static_cast<float>(v * 0.7 + 20));
        }
    return img;
}

// Pixels outside the mask equal the background's RGB bytes; output has 3 channels.
void check_outside_untouched(const Image<std::uint8_t>& out, const camo::ConstImageView<std::uint8_t>& bg, const Mask& m) {
    REQUIRE(out.channels() == 3);
    REQUIRE(out.width() == bg.width());
    REQUIRE(out.height() == bg.height());
    bool same = true;
    for (int y = 0; y < bg.height(); ++y)
        for (int x = 0; x < bg.width(); ++x)
            if (!m.at(x, y))
                for (int c = 0; c < 3; ++c) same = same && out.at(x, y, c) == bg.at(x, y, c);
    CHECK(same);
}

// Dense Gaussian elimination with partial pivoting.
std::vector<double> dense_solve(std::vector<std::vector<double>> A, std::vector<double> b) {
    const std::size_t n = b.size();
    for (std::size_t k = 0; k < n; ++k) {
        std::size_t piv = k;
        for (std::size_t i = k + 1; i < n; ++i)
            if (std::fabs(A[i][k]) > std::fabs(A[piv][k])) piv = i;
        std::swap(A[k], A[piv]);
        std::swap(b[k], b[piv]);
        for (std::size_t i = k + 1; i < n; ++i) {
            const double f = A[i][k] / A[k][k];
            for (std::size_t j = k; j < n; ++j) A[i][j] -= f * A[k][j];
            b[i] -= f * b[k];
        }
    }
    std::vector<double> x(n);
    for (std::size_t k = n; k-- > 0;) {
        double s = b[k];
        for (std::size_t j = k + 1; j < n; ++j) s -= A[k][j] * x[j];
        x[k] = s / A[k][k];
    }
    return x;
}

}  // namespace

TEST_CASE("baselines: names round-trip through parse_baseline") {
    const camo::Baseline all[] = {camo::Baseline::alpha, camo::Baseline::poisson, camo::Baseline::texture_transfer,
                                  camo::Baseline::poisson_texture};
    const char* names[] = {"alpha", "poisson", "texture-transfer", "poisson-texture"};
    for (int i = 0; i < 4; ++i) {
        CHECK(std::string(camo::baseline_name(all[i])) == names[i]);
        camo::Baseline b = camo::Baseline::alpha;
        CHECK(camo::parse_baseline(names[i], b));
        CHECK(b == all[i]);
    }
    camo::Baseline b = camo::Baseline::poisson;
    for (const char* bad : {"", "Alpha", "texture_transfer", "poisson-", "ours"}) {
        CHECK_FALSE(camo::parse_baseline(bad, b));
        CHECK(b == camo::Baseline::poisson);  // unchanged
    }
}

TEST_CASE("baselines: alpha_blend is the rounded convex combination inside the mask") {
    const auto bg = random_rgb(31, 23, 1), fig = random_rgb(31, 23, 2);
    const Mask m = disc_mask(31, 23, 15, 11, 8);
    const Image<std::uint8_t> half = camo::alpha_blend(bg.cview(), fig.cview(), m.cview());
    const Image<std::uint8_t> quarter = camo::alpha_blend(bg.cview(), fig.cview(), m.cview(), 0.25);
    const Image<std::uint8_t> zero = camo::alpha_blend(bg.cview(), fig.cview(), m.cview(), 0.0);
    const Image<std::uint8_t> one = camo::alpha_blend(bg.cview(), fig.cview(), m.cview(), 1.0);
    check_outside_untouched(half, bg.cview(), m);
    check_outside_untouched(quarter, bg.cview(), m);
    CHECK(zero == bg);
    for (int y = 0; y < 23; ++y)
        for (int x = 0; x < 31; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) {
                    const int b = bg.at(x, y, c), f = fig.at(x, y, c);
                    CHECK(int(half.at(x, y, c)) == (b + f + 1) / 2);              // round half up
                    CHECK(int(quarter.at(x, y, c)) == (3 * b + f + 2) / 4);
                    CHECK(int(one.at(x, y, c)) == f);
                }
    // a 4-channel background is read as RGB
    Image<std::uint8_t> bg4(31, 23, 4, 9);
    for (int y = 0; y < 23; ++y)
        for (int x = 0; x < 31; ++x)
            for (int c = 0; c < 3; ++c) bg4.at(x, y, c) = bg.at(x, y, c);
    CHECK(camo::alpha_blend(bg4.cview(), fig.cview(), m.cview()).value() == half);
}

TEST_CASE("baselines: the Poisson conjugate gradient agrees with dense Gaussian elimination") {
    camo::detail::Rng rng(5);
    for (int trial = 0; trial < 12; ++trial) {
        const int W = 3 + static_cast<int>(rng.below(7)), H = 3 + static_cast<int>(rng.below(6));
        Mask m(W, H, 1, 0);
        for (auto& v : m.storage()) v = rng.uniform() < 0.6 ? 255 : 0;  // touches the image border too
        m.at(static_cast<int>(rng.below(std::uint64_t(W))), static_cast<int>(rng.below(std::uint64_t(H)))) = 0;
        if (camo::count_nonzero(m.cview()) == 0) m.at(0, 0) = 255, m.at(1, 0) = 0;
        if (camo::count_nonzero(m.cview()) == m.pixel_count()) m.at(0, 0) = 0;
        std::vector<double> g(m.pixel_count()), bnd(m.pixel_count());
        for (auto& v : g) v = rng.uniform(0, 255);
        for (auto& v : bnd) v = rng.uniform(0, 255);
        // the system from its definition: |N_p| f_p - sum_{q in mask} f_q = sum_{q in mask} (g_p - g_q) + sum_{q not} bg_q
        std::vector<int> id(m.pixel_count(), -1);
        int n = 0;
        for (int i = 0; i < W * H; ++i)
            if (m.storage()[std::size_t(i)]) id[std::size_t(i)] = n++;
        std::vector<std::vector<double>> A(std::size_t(n), std::vector<double>(std::size_t(n), 0.0));
        std::vector<double> b(std::size_t(n), 0.0);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const int p = y * W + x, k = id[std::size_t(p)];
                if (k < 0) continue;
                const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
                for (int j = 0; j < 4; ++j) {
                    if (nx[j] < 0 || ny[j] < 0 || nx[j] >= W || ny[j] >= H) continue;
                    const int q = ny[j] * W + nx[j];
                    A[std::size_t(k)][std::size_t(k)] += 1;
                    if (id[std::size_t(q)] >= 0) {
                        A[std::size_t(k)][std::size_t(id[std::size_t(q)])] -= 1;
                        b[std::size_t(k)] += g[std::size_t(p)] - g[std::size_t(q)];
                    } else {
                        b[std::size_t(k)] += bnd[std::size_t(q)];
                    }
                }
            }
        const std::vector<double> want = dense_solve(A, b);
        const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
        REQUIRE(sys.pixel.size() == std::size_t(n));
        std::vector<double> x;
        const camo::detail::PoissonStats st = camo::detail::poisson_solve(sys, g, bnd, x, 1000, 1e-13);
        CHECK(st.converged);
        CHECK(st.iterations <= n + 1);  // CG: at most n steps in exact arithmetic
        for (int k = 0; k < n; ++k) CHECK(x[std::size_t(k)] == doctest::Approx(want[std::size_t(k)]).epsilon(1e-8));
    }
}

TEST_CASE("baselines: multigrid-preconditioned CG agrees with dense elimination; its V-cycle is symmetric and positive") {
    camo::detail::Rng rng(17);
    for (int trial = 0; trial < 4; ++trial) {
        // 500-900 unknowns: a hierarchy of 2-4 levels above the exact coarsest one; masks that touch
        // the image border, with a hole, in pieces (trial 3: columns cut out)
        const int W = 30 + trial * 4, H = 22 + trial * 2;
        Mask m(W, H, 1, 0);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                m.at(x, y) = (rng.uniform() < 0.8 && !(x > W / 3 && x < W / 2 && y > H / 3 && y < H / 2) &&
                              !(trial == 3 && x % 9 == 4))
                                 ? 255
                                 : 0;
        const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
        const std::size_t n = sys.pixel.size();
        // the matrix from its definition (as the test above): |N_p| on the diagonal, -1 per unknown neighbour
        std::vector<std::vector<double>> A(n, std::vector<double>(n, 0.0));
        std::vector<int> id(m.pixel_count(), -1);
        for (std::size_t k = 0; k < n; ++k) id[std::size_t(sys.pixel[k])] = int(k);
        for (std::size_t k = 0; k < n; ++k) {
            const int x = sys.pixel[k] % W, y = sys.pixel[k] / W;
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int j = 0; j < 4; ++j) {
                if (nx[j] < 0 || ny[j] < 0 || nx[j] >= W || ny[j] >= H) continue;
                A[k][k] += 1;
                const int q = id[std::size_t(ny[j] * W + nx[j])];
                if (q >= 0) A[k][std::size_t(q)] -= 1;
            }
        }
        std::array<std::vector<double>, 3> b, x;
        for (std::size_t c = 0; c < 3; ++c) {
            b[c].resize(n);
            for (double& v : b[c]) v = rng.uniform(-100, 100);
            x[c].assign(n, 0.0);
        }
        CAPTURE(trial);
        CAPTURE(n);
        camo::detail::PoissonMultigrid<1> mg(sys);
        CHECK(mg.levels() >= 3);
        // the preconditioner: <M a, c> = <a, M c> and <M a, a> > 0 for random a, c
        for (int k = 0; k < 3; ++k) {
            std::vector<double> a(n + 1, 0.0), cc(n + 1, 0.0), ma(n + 1, 0.0), mc(n + 1, 0.0);
            for (std::size_t i = 0; i < n; ++i) a[i] = rng.uniform(-1, 1), cc[i] = rng.uniform(-1, 1);
            mg.precondition(a, ma);
            mg.precondition(cc, mc);
            double l = 0, r = 0, p = 0;
            for (std::size_t i = 0; i < n; ++i) l += ma[i] * cc[i], r += a[i] * mc[i], p += ma[i] * a[i];
            CHECK(l == doctest::Approx(r).epsilon(1e-10));
            CHECK(p > 0);
        }
        // the solve against dense elimination, and each lane the bits of its own solve
        const std::array<camo::detail::PoissonStats, 3> st =
            camo::detail::poisson_mgcg_lanes<3>(sys, {&b[0], &b[1], &b[2]}, {&x[0], &x[1], &x[2]}, 500, 1e-13);
        for (std::size_t c = 0; c < 3; ++c) {
            CAPTURE(c);
            CHECK(st[c].converged);
            CHECK(st[c].iterations <= 40);
            const std::vector<double> want = dense_solve(A, b[c]);
            double worst = 0, scale = 0;
            for (std::size_t k = 0; k < n; ++k) {
                worst = std::max(worst, std::fabs(x[c][k] - want[k]));
                scale = std::max(scale, std::fabs(want[k]));
            }
            CHECK(worst <= 1e-8 * scale);
            std::vector<double> alone(n, 0.0);
            const std::array<camo::detail::PoissonStats, 1> one =
                camo::detail::poisson_mgcg_lanes<1>(sys, {&b[c]}, {&alone}, 500, 1e-13);
            CHECK(one[0].iterations == st[c].iterations);
            CHECK(std::memcmp(alone.data(), x[c].data(), n * sizeof(double)) == 0);
        }
    }
}

TEST_CASE("baselines: a singular system (no pixel outside the mask) makes multigrid fall back to SSOR") {
    const Mask full(20, 24, 1, 255);
    const camo::detail::PoissonSystem sys = camo::detail::poisson_system(full.cview());
    camo::detail::PoissonMultigrid<1> mg(sys);
    CHECK(!mg.positive());
    // a consistent right-hand side: b = A x for some x
    camo::detail::Rng rng(2);
    std::vector<double> xs(sys.pixel.size() + 1, 0.0), b(sys.pixel.size());
    for (std::size_t k = 0; k < sys.pixel.size(); ++k) xs[k] = rng.uniform(-9, 9);
    camo::detail::poisson_apply(sys, xs, b);
    std::vector<double> x1(sys.pixel.size(), 0.0), x2 = x1;
    const auto a = camo::detail::poisson_mgcg_lanes<1>(sys, {&b}, {&x1}, 2000, 1e-9);
    const auto c = camo::detail::poisson_pcg_lanes<1>(sys, {&b}, {&x2}, 2000, 1e-9);
    CHECK(a[0].converged);
    CHECK(a[0].iterations == c[0].iterations);
    CHECK(std::memcmp(x1.data(), x2.data(), x1.size() * sizeof(double)) == 0);
    // a regular one is positive
    CHECK(camo::detail::PoissonMultigrid<1>(camo::detail::poisson_system(disc_mask(40, 30, 20, 15, 12).cview())).positive());
}

TEST_CASE("baselines: the Poisson lanes' bits are pinned (the portable pair must give the same)") {
    // with GCC's or Clang's vector extension here (MSVC: the pair); tests/limits/
    // test_portable_lanes.cpp checks the same constants on the pair
    const std::array<std::uint64_t, 2> h = camo_test::poisson_lanes_bits();
    CHECK(h[0] == camo_test::kPoissonLanesBits[0]);
    CHECK(h[1] == camo_test::kPoissonLanesBits[1]);
}

TEST_CASE("baselines: multigrid takes a fraction of SSOR's iterations; poisson_clone with it is within one 8-bit step") {
    // the iterations to 1e-6 on a disc of 11k unknowns (a property of the preconditioners, not a timing)
    const Mask disc = disc_mask(160, 150, 80, 75, 60);
    const camo::detail::PoissonSystem sys = camo::detail::poisson_system(disc.cview());
    camo::detail::Rng rng(3);
    std::vector<double> g(disc.pixel_count()), bnd(g.size()), b, x0;
    for (std::size_t i = 0; i < g.size(); ++i) {
        g[i] = 128 + 60 * std::sin(double(i % 160) * 0.07) + rng.uniform(-10, 10);
        bnd[i] = 90 + 30 * std::cos(double(i / 160) * 0.05) + rng.uniform(-10, 10);
    }
    camo::detail::poisson_rhs(sys, g, bnd, b, x0);
    std::vector<double> xs = x0, xm = x0;
    const auto ss = camo::detail::poisson_pcg_lanes<1>(sys, {&b}, {&xs}, 5000, 1e-6);
    const auto sm = camo::detail::poisson_mgcg_lanes<1>(sys, {&b}, {&xm}, 5000, 1e-6);
    INFO("ssor " << ss[0].iterations << ", multigrid " << sm[0].iterations);
    CHECK((ss[0].converged && sm[0].converged));
    CHECK(sm[0].iterations * 3 <= ss[0].iterations);
    CHECK(sm[0].iterations <= 15);
    // poisson_clone: the same image within one step per value, and the options say which
    const auto bg = random_rgb(160, 150, 1), fig = random_rgb(160, 150, 2);
    camo::PoissonOptions po;
    const Image<std::uint8_t> a = camo::poisson_clone(bg.cview(), fig.cview(), disc.cview(), po).value();
    po.solver = camo::PoissonSolver::multigrid;
    const Image<std::uint8_t> c = camo::poisson_clone(bg.cview(), fig.cview(), disc.cview(), po).value();
    const Image<std::uint8_t> c2 = camo::poisson_clone(bg.cview(), fig.cview(), disc.cview(), po).value();
    CHECK(c == c2);
    int worst = 0;
    for (std::size_t i = 0; i < a.storage().size(); ++i)
        worst = std::max(worst, std::abs(int(a.storage()[i]) - int(c.storage()[i])));
    CHECK(worst <= 1);
}

TEST_CASE("baselines: the lanes solver gives every lane the bits of its own poisson_pcg, whatever stops it") {
    // masks touching the image border, with a hole, with empty rows and far from x = 0 (the
    // wavefront order of the sweeps, poisson_wavefront, must put every neighbour it reads first);
    // per lane a random system, a zero
    // right-hand side (x set to 0 at once), a start that is already the solution (no iteration),
    // and caps that stop a lane before it converges
    camo::detail::Rng rng(11);
    int stopped = 0, converged = 0;
    for (int trial = 0; trial < 6; ++trial) {
        const int W = 23 + trial * 7, H = 17 + trial * 5;
        Mask m(W, H, 1, 0);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                m.at(x, y) = (rng.uniform() < 0.85 && !(x > W / 3 && x < W / 2 && y > H / 3 && y < H / 2)) ? 255 : 0;
        if (trial >= 3)  // rows without unknowns, and nothing near x = 0 (the wavefront's jumps)
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    if (y % 5 == 2 || (y % 7 == 3 && trial == 4) || x < W / 3) m.at(x, y) = 0;
        const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
        const std::size_t n = sys.pixel.size();
        REQUIRE(n > 10);
        std::array<std::vector<double>, 4> b, x0;
        for (std::size_t c = 0; c < 4; ++c) {
            b[c].assign(n, 0.0);
            x0[c].assign(n, 0.0);
            for (std::size_t k = 0; k < n; ++k) {
                b[c][k] = rng.uniform(-50, 50);
                x0[c][k] = rng.uniform(-5, 5);
            }
        }
        if (trial % 3 == 1) std::fill(b[1].begin(), b[1].end(), 0.0);
        if (trial % 3 == 2) {  // lane 2 starts at b's solution: b = A x0
            std::vector<double> xs(n + 1, 0.0), ax(n);
            std::copy(x0[2].begin(), x0[2].end(), xs.begin());
            camo::detail::poisson_apply(sys, xs, ax);
            b[2] = ax;
        }
        const int cap = trial < 2 ? 5 : 4000;
        std::array<std::vector<double>, 4> x = x0;
        const std::array<camo::detail::PoissonStats, 4> st = camo::detail::poisson_pcg_lanes<4>(
            sys, {&b[0], &b[1], &b[2], &b[3]}, {&x[0], &x[1], &x[2], &x[3]}, cap, 1e-9);
        for (std::size_t c = 0; c < 4; ++c) {
            CAPTURE(trial);
            CAPTURE(c);
            std::vector<double> alone = x0[c];
            const camo::detail::PoissonStats one = camo::detail::poisson_pcg(sys, b[c], alone, cap, 1e-9);
            CHECK(st[c].iterations == one.iterations);
            CHECK(st[c].converged == one.converged);
            CHECK(std::memcmp(&st[c].residual, &one.residual, sizeof(double)) == 0);
            REQUIRE(x[c].size() == alone.size());
            CHECK(std::memcmp(x[c].data(), alone.data(), n * sizeof(double)) == 0);
            (one.converged ? converged : stopped)++;
        }
    }
    CHECK(stopped > 0);  // (both ways of ending happen)
    CHECK(converged > 0);
    // no unknowns: every lane converged, nothing touched
    const camo::detail::PoissonSystem none = camo::detail::poisson_system(Mask(5, 4, 1, 0).cview());
    std::vector<double> e1, e2;
    const auto st0 = camo::detail::poisson_pcg_lanes<2>(none, {&e1, &e2}, {&e1, &e2}, 10, 1e-6);
    CHECK((st0[0].converged && st0[1].converged && st0[0].iterations == 0));
}

TEST_CASE("baselines: with zero guidance the Poisson solution is the harmonic interpolation (linear, x^2 - y^2)") {
    const int W = 40, H = 32;
    const Mask m = disc_mask(W, H, 20, 16, 12);  // away from the image border
    const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
    std::vector<double> g(m.pixel_count(), 77.0), lin(m.pixel_count()), quad(m.pixel_count()), x;
    for (int y = 0; y < H; ++y)
        for (int xx = 0; xx < W; ++xx) {
            lin[std::size_t(y * W + xx)] = 30 + 2.5 * xx - 1.5 * y;
            quad[std::size_t(y * W + xx)] = 100 + 0.1 * (double(xx) * xx - double(y) * y);  // discrete harmonic too
        }
    for (const auto* f : {&lin, &quad}) {
        const camo::detail::PoissonStats st = camo::detail::poisson_solve(sys, g, *f, x, 5000, 1e-12);
        CHECK(st.converged);
        double worst = 0;
        for (std::size_t k = 0; k < sys.pixel.size(); ++k)
            worst = std::max(worst, std::fabs(x[k] - (*f)[std::size_t(sys.pixel[k])]));
        CHECK(worst < 1e-7);
    }
}

TEST_CASE("baselines: poisson_clone of the background, or of the background plus a constant, returns the background") {
    // textured deep inside the mask, flat around its outline: then f = bg solves the equations exactly
    const int W = 48, H = 40;
    const Mask m = disc_mask(W, H, 24, 20, 14);
    const Mask core = disc_mask(W, H, 24, 20, 10);
    Image<std::uint8_t> bg(W, H, 3, 0);
    camo::detail::Rng rng(3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c)
                bg.at(x, y, c) = core.at(x, y) ? static_cast<std::uint8_t>(rng.between(60, 190)) : static_cast<std::uint8_t>(100 + 20 * c);
    Image<std::uint8_t> up = bg, down = bg;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) {
                    up.at(x, y, c) = static_cast<std::uint8_t>(bg.at(x, y, c) + 40);  // <= 230
                    down.at(x, y, c) = static_cast<std::uint8_t>(bg.at(x, y, c) - 55);  // >= 5
                }
    CHECK(camo::poisson_clone(bg.cview(), bg.cview(), m.cview()).value() == bg);
    CHECK(camo::poisson_clone(bg.cview(), up.cview(), m.cview()).value() == bg);
    CHECK(camo::poisson_clone(bg.cview(), down.cview(), m.cview()).value() == bg);
    // and pasting it as is would not have: the oracle is not vacuous
    CHECK(camo::alpha_blend(bg.cview(), up.cview(), m.cview(), 1.0).value() != bg);
}

TEST_CASE("baselines: poisson_clone depends only on the figure's gradients and leaves the outside alone") {
    const auto bg = structured(64, 50, 4), fig = random_rgb(64, 50, 8, 30, 200);
    const Mask m = disc_mask(64, 50, 30, 26, 15);
    Image<std::uint8_t> fig2 = fig;
    for (auto& v : fig2.storage()) v = static_cast<std::uint8_t>(v + 25);  // constant offset (no overflow)
    const Image<std::uint8_t> a = camo::poisson_clone(bg.cview(), fig.cview(), m.cview());
    const Image<std::uint8_t> b = camo::poisson_clone(bg.cview(), fig2.cview(), m.cview());
    check_outside_untouched(a, bg.cview(), m);
    int worst = 0;
    for (std::size_t i = 0; i < a.storage().size(); ++i) worst = std::max(worst, std::abs(int(a.storage()[i]) - int(b.storage()[i])));
    CHECK(worst <= 1);
    // the result keeps the figure's gradients: differences of neighbours inside the mask follow the figure
    double err = 0, base = 0;
    int pairs = 0;
    for (int y = 1; y < 49; ++y)
        for (int x = 1; x < 63; ++x)
            if (m.at(x, y) && m.at(x + 1, y)) {
                err += std::abs((int(a.at(x + 1, y, 1)) - a.at(x, y, 1)) - (int(fig.at(x + 1, y, 1)) - fig.at(x, y, 1)));
                base += std::abs((int(bg.at(x + 1, y, 1)) - bg.at(x, y, 1)) - (int(fig.at(x + 1, y, 1)) - fig.at(x, y, 1)));
                ++pairs;
            }
    CHECK(err / pairs < 0.2 * base / pairs);
}

TEST_CASE("baselines: the boundary cut is the cheapest 8-connected path (brute force)") {
    camo::detail::Rng rng(12);
    for (int trial = 0; trial < 30; ++trial) {
        const int len = 1 + static_cast<int>(rng.below(6)), band = 1 + static_cast<int>(rng.below(4));
        std::vector<float> cost(std::size_t(len * band));
        for (auto& v : cost) v = static_cast<float>(rng.below(20));
        std::vector<float> cum;
        std::vector<int> seam;
        const float got = camo::detail::boundary_cut(cost, len, band, cum, seam);
        // the returned seam is a valid path with the returned cost
        float sum = 0;
        bool valid = true;
        for (int i = 0; i < len; ++i) {
            valid = valid && seam[std::size_t(i)] >= 0 && seam[std::size_t(i)] < band;
            if (i) valid = valid && std::abs(seam[std::size_t(i)] - seam[std::size_t(i - 1)]) <= 1;
            sum += cost[std::size_t(i * band + seam[std::size_t(i)])];
        }
        CHECK(valid);
        CHECK(sum == got);
        // all band^len paths
        float best = std::numeric_limits<float>::infinity();
        std::vector<int> p(std::size_t(len), 0);
        for (;;) {
            bool ok = true;
            float s = 0;
            for (int i = 0; i < len; ++i) {
                if (i && std::abs(p[std::size_t(i)] - p[std::size_t(i - 1)]) > 1) ok = false;
                s += cost[std::size_t(i * band + p[std::size_t(i)])];
            }
            if (ok) best = std::min(best, s);
            int i = 0;
            while (i < len && ++p[std::size_t(i)] == band) p[std::size_t(i++)] = 0;
            if (i == len) break;
        }
        CHECK(got == best);
    }
}

TEST_CASE("baselines: texture_transfer copies background pixels from outside the mask, deterministically") {
    const auto bg = structured(96, 80, 6);
    const Mask m = disc_mask(96, 80, 50, 42, 17);
    const auto fig = random_rgb(96, 80, 9, 40, 220);
    camo::TextureTransferOptions o;
    o.patch = 9;
    o.overlap = 3;
    Image<std::int32_t> prov;
    const Image<std::uint8_t> out = camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o, &prov);
    check_outside_untouched(out, bg.cview(), m);
    REQUIRE(prov.width() == 96);
    bool prov_ok = true, bytes_ok = true, in_palette = true;
    std::set<std::uint32_t> palette;  // colours of the background outside the mask
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 96; ++x)
            if (!m.at(x, y)) palette.insert(std::uint32_t(bg.at(x, y, 0)) << 16 | std::uint32_t(bg.at(x, y, 1)) << 8 | bg.at(x, y, 2));
    std::set<std::int32_t> sources;
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 96; ++x) {
            const std::int32_t s = prov.at(x, y);
            if (!m.at(x, y)) {
                prov_ok = prov_ok && s == -1;
                continue;
            }
            prov_ok = prov_ok && s >= 0 && s < 96 * 80 && !m.storage()[std::size_t(s)];
            if (s < 0) continue;
            sources.insert(s);
            for (int c = 0; c < 3; ++c) bytes_ok = bytes_ok && out.at(x, y, c) == bg.at(s % 96, s / 96, c);
            in_palette = in_palette &&
                         palette.count(std::uint32_t(out.at(x, y, 0)) << 16 | std::uint32_t(out.at(x, y, 1)) << 8 | out.at(x, y, 2));
        }
    CHECK(prov_ok);
    CHECK(bytes_ok);
    CHECK(in_palette);
    CHECK(sources.size() > 100);  // many distinct source pixels, not one smeared colour
    // same seed, same bytes; another seed, another result
    CHECK(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o).value() == out);
    o.seed = 2;
    CHECK(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o).value() != out);
}

TEST_CASE("baselines: without overlap every block is one rigid copy, the first block is the best correspondence") {
    const auto bg = structured(70, 60, 13);
    const camo::Rect box{30, 24, 18, 14};
    const Mask m = rect_mask(70, 60, box);
    const auto fig = random_rgb(70, 60, 14, 50, 200);
    camo::TextureTransferOptions o;
    o.patch = 6;
    o.overlap = 0;
    o.tolerance = 0;
    o.correspondence_weight = 1;
    o.max_candidates = 100000;  // every window (stride 1)
    Image<std::int32_t> prov;
    (void)camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o, &prov).value();
    // rigid: inside each 6x6 block the offset source - target is constant
    bool rigid = true;
    for (int y = box.y; y < box.bottom(); ++y)
        for (int x = box.x; x < box.right(); ++x) {
            const int bx = box.x + (x - box.x) / 6 * 6, by = box.y + (y - box.y) / 6 * 6;
            const int s0 = prov.at(bx, by), s = prov.at(x, y);
            rigid = rigid && (s % 70 - x) == (s0 % 70 - bx) && (s / 70 - y) == (s0 / 70 - by);
        }
    CHECK(rigid);
    // the first block's source is the window with the least squared L* difference (brute force)
    const Image<float> lab = camo::to_lab(bg.cview());
    const Image<float> fl = camo::to_lab(fig.cview());
    double best = 1e300;
    int bs = -1;
    for (int sy = 0; sy + 6 <= 60; ++sy)
        for (int sx = 0; sx + 6 <= 70; ++sx) {
            bool touches = false;
            for (int v = 0; v < 6; ++v)
                for (int u = 0; u < 6; ++u) touches = touches || m.at(sx + u, sy + v);
            if (touches) continue;
            double e = 0;
            for (int v = 0; v < 6; ++v)
                for (int u = 0; u < 6; ++u) {
                    const double d = double(lab.at(sx + u, sy + v, 0)) - fl.at(box.x + u, box.y + v, 0);
                    e += d * d;
                }
            if (e < best) best = e, bs = sy * 70 + sx;
        }
    CHECK(prov.at(box.x, box.y) == bs);
}

TEST_CASE("baselines: texture_transfer only copies from windows wholly outside the mask") {
    // everything is figure except two 5x5 holes; hole A has its centre pixel masked, so only the
    // window on hole B may be copied (a window touching the mask at one pixel is not a source)
    const auto bg = structured(40, 30, 31), fig = random_rgb(40, 30, 32, 60, 180);
    Mask m(40, 30, 1, 255);
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) {
            m.at(2 + x, 2 + y) = 0;
            m.at(20 + x, 10 + y) = 0;
        }
    m.at(4, 4) = 255;
    camo::TextureTransferOptions o;
    o.patch = 5;
    o.overlap = 2;
    o.tolerance = 10;  // take nearly any candidate
    Image<std::int32_t> prov;
    (void)camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o, &prov).value();
    bool inside_b = true;
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x)
            if (m.at(x, y)) {
                const int s = prov.at(x, y), sx = s % 40, sy = s / 40;
                inside_b = inside_b && sx >= 20 && sx < 25 && sy >= 10 && sy < 15;
            }
    CHECK(inside_b);
}

TEST_CASE("baselines: poisson_texture and run_baseline") {
    const auto bg = structured(80, 64, 21);
    const Mask m = disc_mask(80, 64, 40, 30, 12);
    const auto fig = random_rgb(80, 64, 22, 60, 180);
    Image<std::int32_t> prov;
    const Image<std::uint8_t> pt = camo::poisson_texture(bg.cview(), fig.cview(), m.cview(), {}, {}, &prov);
    check_outside_untouched(pt, bg.cview(), m);
    bool ok = true;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 80; ++x)
            if (m.at(x, y)) {
                const std::int32_t s = prov.at(x, y);
                ok = ok && s >= 0 && !m.storage()[std::size_t(s)];
                for (int c = 0; c < 3 && ok; ++c) ok = pt.at(x, y, c) == bg.at(s % 80, s / 80, c);
            }
    CHECK(ok);
    // poisson_texture = texture transfer towards the Poisson clone
    const Image<std::uint8_t> clone = camo::poisson_clone(bg.cview(), fig.cview(), m.cview());
    CHECK(camo::texture_transfer(bg.cview(), clone.cview(), m.cview()).value() == pt);
    // the dispatcher runs the same functions with default options
    camo::TextureTransferOptions t;
    t.seed = 5;
    CHECK(camo::run_baseline(camo::Baseline::alpha, bg.cview(), fig.cview(), m.cview(), 5).value() ==
          camo::alpha_blend(bg.cview(), fig.cview(), m.cview()).value());
    CHECK(camo::run_baseline(camo::Baseline::poisson, bg.cview(), fig.cview(), m.cview(), 5).value() == clone);
    CHECK(camo::run_baseline(camo::Baseline::texture_transfer, bg.cview(), fig.cview(), m.cview(), 5).value() ==
          camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), t).value());
    CHECK(camo::run_baseline(camo::Baseline::poisson_texture, bg.cview(), fig.cview(), m.cview(), 5).value() ==
          camo::poisson_texture(bg.cview(), fig.cview(), m.cview(), {}, t).value());
}

TEST_CASE("baselines: bad arguments are reported") {
    using camo::Errc;
    const auto bg = random_rgb(40, 30, 1), fig = random_rgb(40, 30, 2);
    const Mask m = disc_mask(40, 30, 20, 15, 6);
    const Mask empty(40, 30, 1, 0), full(40, 30, 1, 255);
    for (const camo::Baseline b : {camo::Baseline::alpha, camo::Baseline::poisson, camo::Baseline::texture_transfer,
                                   camo::Baseline::poisson_texture}) {
        CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), fig.cview(), empty.cview()), Errc::empty_input);
        CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), random_rgb(41, 30, 3).cview(), m.cview()), Errc::size_mismatch);
        CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), fig.cview(), disc_mask(40, 31, 20, 15, 6).cview()), Errc::size_mismatch);
        CAMO_CHECK_ERROR(camo::run_baseline(b, Image<std::uint8_t>(40, 30, 1).cview(), fig.cview(), m.cview()), Errc::invalid_argument);
        CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), Image<std::uint8_t>(40, 30, 2).cview(), m.cview()), Errc::invalid_argument);
        CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), fig.cview(), Mask(40, 30, 3, 255).cview()), Errc::invalid_argument);
        CAMO_CHECK_ERROR(camo::run_baseline(b, camo::ConstImageView<std::uint8_t>(), fig.cview(), m.cview()), Errc::empty_input);
        if (b != camo::Baseline::alpha)
            CAMO_CHECK_ERROR(camo::run_baseline(b, bg.cview(), fig.cview(), full.cview()), Errc::invalid_argument);
    }
    CHECK(camo::alpha_blend(bg.cview(), fig.cview(), full.cview()).value().width() == 40);  // alpha blends anything
    CAMO_CHECK_ERROR(camo::alpha_blend(bg.cview(), fig.cview(), m.cview(), 1.5), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::alpha_blend(bg.cview(), fig.cview(), m.cview(), std::nan("")), Errc::invalid_argument);
    camo::PoissonOptions po;
    po.max_iterations = 0;
    CAMO_CHECK_ERROR(camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po), Errc::invalid_argument);
    po = camo::PoissonOptions();
    po.tolerance = 0;
    CAMO_CHECK_ERROR(camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po), Errc::invalid_argument);
    po.tolerance = std::numeric_limits<double>::infinity();
    CAMO_CHECK_ERROR(camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po), Errc::invalid_argument);
    camo::TextureTransferOptions o;
    o.patch = 2;
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    o.patch = 31;  // larger than the 30-pixel-high background
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    o = camo::TextureTransferOptions();
    o.overlap = 8;
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    o = camo::TextureTransferOptions();
    o.correspondence_weight = -0.1;
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    o = camo::TextureTransferOptions();
    o.tolerance = std::nan("");
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    o = camo::TextureTransferOptions();
    o.max_candidates = 0;
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o), Errc::invalid_argument);
    // a mask that leaves no 15x15 window free: nothing to copy from
    const Mask wide = rect_mask(40, 30, camo::Rect{0, 8, 40, 14});
    CAMO_CHECK_ERROR(camo::texture_transfer(bg.cview(), fig.cview(), wide.cview()), Errc::empty_input);
}

TEST_CASE("baselines: poisson_clone reports a solve that stops at max_iterations above the tolerance") {
    using camo::Errc;
    const auto bg = structured(64, 50, 4), fig = random_rgb(64, 50, 8, 30, 200);
    const Mask m = disc_mask(64, 50, 30, 26, 15);
    camo::PoissonOptions po;
    po.max_iterations = 1;  // far too few for 1e-6 on a noisy figure
    const std::string expected =
        "options.max_iterations = 1 conjugate-gradient iterations did not reach options.tolerance = 1e-06 "
        "(relative residual ";
    const camo::Status clone =
        camo_test::status_of(camo_test::expected_of([&] { return camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po); }));
    CHECK(clone.code() == Errc::limit_exceeded);
    CHECK_MESSAGE(clone.message().rfind(expected, 0) == 0, clone.message());
    CHECK_MESSAGE(clone.message().find(" on channel 0): raise options.max_iterations or options.tolerance") != std::string::npos,
                  clone.message());
    CAMO_CHECK_ERROR(camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po), Errc::limit_exceeded);
    const camo::Status pt =
        camo_test::status_of(camo_test::expected_of([&] { return camo::poisson_texture(bg.cview(), fig.cview(), m.cview(), po); }));
    CHECK(pt.code() == Errc::limit_exceeded);
    CHECK(pt.message() == clone.message());
    // enough iterations: the default result
    const Image<std::uint8_t> def = camo::poisson_clone(bg.cview(), fig.cview(), m.cview());
    po.max_iterations = 500;
    CHECK(camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po).value() == def);
    // a start that already solves the system needs no iteration
    po.max_iterations = 1;
    const Image<std::uint8_t> flat(64, 50, 3, 120), flat_fig(64, 50, 3, 40);
    CHECK(camo::poisson_clone(flat.cview(), flat_fig.cview(), m.cview(), po).value() == flat);
    // a loose tolerance is met in one iteration (or the error says so)
    po.tolerance = 0.9;
    CHECK(camo_test::status_of(camo_test::expected_of([&] { return camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), po); })).ok());
}

TEST_CASE("baselines: check(PoissonOptions) and check(TextureTransferOptions) report a bad value of every field, named with the prefix") {
    using camo::Errc;
    const auto bg = random_rgb(40, 30, 1), fig = random_rgb(40, 30, 2);
    const Mask m = disc_mask(40, 30, 20, 15, 6);
    CHECK(camo::check(camo::PoissonOptions()).ok());
    CHECK(camo::check(camo::PoissonOptions(), "poisson").ok());
    CHECK(camo::check(camo::TextureTransferOptions()).ok());
    CHECK(camo::check(camo::TextureTransferOptions(), "transfer").ok());
    // s names `field = value` after the prefix; the entry point's message is "options." + the bare one
    const auto named = [](const camo::Status& s, const camo::Status& bare, const camo::Status& entry, const char* field,
                          const char* value) {
        INFO(std::string(field) << " = " << std::string(value));
        CHECK(s.code() == Errc::invalid_argument);
        CHECK(s.message().rfind(std::string("p.") + field + " = " + value + " is not allowed: ", 0) == 0);
        CHECK(bare.code() == Errc::invalid_argument);
        CHECK(bare.message().rfind(std::string(field) + " = " + value + " is not allowed: ", 0) == 0);
        CHECK(entry.code() == Errc::invalid_argument);
        CHECK(entry.message() == "options." + bare.message());
    };
    const auto poisson = [&](void (*change)(camo::PoissonOptions&), const char* field, const char* value) {
        camo::PoissonOptions o;
        change(o);
        const camo::Status s = camo_test::expected_of([&] { return camo::check(o, "p"); });
        const camo::Status e = camo_test::status_of(
            camo_test::expected_of([&] { return camo::poisson_clone(bg.cview(), fig.cview(), m.cview(), o); }));
        named(s, camo::check(o), e, field, value);
        const camo::Status pt = camo_test::status_of(
            camo_test::expected_of([&] { return camo::poisson_texture(bg.cview(), fig.cview(), m.cview(), o); }));
        CHECK(pt.message() == e.message());
    };
    poisson([](camo::PoissonOptions& o) { o.max_iterations = 0; }, "max_iterations", "0");
    poisson([](camo::PoissonOptions& o) { o.tolerance = 0; }, "tolerance", "0");
    poisson([](camo::PoissonOptions& o) { o.tolerance = 1; }, "tolerance", "1");
    poisson([](camo::PoissonOptions& o) { o.tolerance = std::numeric_limits<double>::quiet_NaN(); }, "tolerance", "NaN");
    poisson([](camo::PoissonOptions& o) { o.solver = static_cast<camo::PoissonSolver>(7); }, "solver", "7");
    const auto transfer = [&](void (*change)(camo::TextureTransferOptions&), const char* field, const char* value) {
        camo::TextureTransferOptions o;
        change(o);
        const camo::Status s = camo_test::expected_of([&] { return camo::check(o, "p"); });
        const camo::Status e = camo_test::status_of(
            camo_test::expected_of([&] { return camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), o); }));
        named(s, camo::check(o), e, field, value);
        const camo::Status pt = camo_test::status_of(camo_test::expected_of(
            [&] { return camo::poisson_texture(bg.cview(), fig.cview(), m.cview(), camo::PoissonOptions(), o); }));
        CHECK(pt.message() == e.message());
    };
    transfer([](camo::TextureTransferOptions& o) { o.patch = 2; }, "patch", "2");
    transfer([](camo::TextureTransferOptions& o) { o.patch = 65; }, "patch", "65");
    transfer([](camo::TextureTransferOptions& o) { o.overlap = -1; }, "overlap", "-1");
    transfer([](camo::TextureTransferOptions& o) { o.overlap = 8; }, "overlap", "8");
    transfer([](camo::TextureTransferOptions& o) { o.correspondence_weight = -0.1; }, "correspondence_weight", "-0.1");
    transfer([](camo::TextureTransferOptions& o) { o.correspondence_weight = 1.5; }, "correspondence_weight", "1.5");
    transfer([](camo::TextureTransferOptions& o) { o.tolerance = 11; }, "tolerance", "11");
    transfer([](camo::TextureTransferOptions& o) { o.tolerance = std::nan(""); }, "tolerance", "NaN");
    transfer([](camo::TextureTransferOptions& o) { o.max_candidates = 0; }, "max_candidates", "0");
    // the image-dependent rule stays in the entry point (check() knows no image)
    camo::TextureTransferOptions big;
    big.patch = 31;  // larger than the 30-pixel-high background
    CHECK(camo::check(big).ok());
    const camo::Status e = camo_test::status_of(
        camo_test::expected_of([&] { return camo::texture_transfer(bg.cview(), fig.cview(), m.cview(), big); }));
    CHECK(e.code() == Errc::invalid_argument);
    CHECK(e.message() == "options.patch = 31 is not allowed: the 40x30 background has no window of that size");
}

// (the regression "fixed: the background warp and baseline checks return a Status (issue 13)",
// check_baseline_inputs and alpha_blend among them, is in test_bgwarp.cpp)

}  // namespace unit_baselines
