#include "camo_test.hpp"

#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_warp {

// Tests of the MLS deformation (mls.hpp) against the closed forms of Schaefer et al. 2006 and an
// independent, literal transcription of the paper's formulas (unnormalised weights, explicit
// matrices, the A_i matrices of the similarity/rigid sections).

namespace warp_test {

using camo::MlsKind;
using camo::Vec2;

const MlsKind kinds[3] = {MlsKind::affine, MlsKind::similarity, MlsKind::rigid};

// The paper's formulas, written out as printed (row vectors).
Vec2 oracle(const std::vector<Vec2>& p, const std::vector<Vec2>& q, MlsKind kind, double alpha, Vec2 v) {
    const std::size_t n = p.size();
    for (std::size_t i = 0; i < n; ++i)
        if (p[i] == v) return q[i];
    std::vector<double> w(n);
    double sw = 0;
    Vec2 ps, qs;
    for (std::size_t i = 0; i < n; ++i) {
        w[i] = 1.0 / std::pow(camo::norm2(p[i] - v), alpha);
        sw += w[i];
        ps = ps + w[i] * p[i];
        qs = qs + w[i] * q[i];
    }
    ps = (1.0 / sw) * ps;
    qs = (1.0 / sw) * qs;
    const Vec2 x = v - ps;
    if (kind == MlsKind::affine) {
        double P[2][2] = {{0, 0}, {0, 0}}, Q[2][2] = {{0, 0}, {0, 0}};
        for (std::size_t i = 0; i < n; ++i) {
            const double ph[2] = {p[i].x - ps.x, p[i].y - ps.y}, qh[2] = {q[i].x - qs.x, q[i].y - qs.y};
            for (int a = 0; a < 2; ++a)
                for (int b = 0; b < 2; ++b) {
                    P[a][b] += w[i] * ph[a] * ph[b];
                    Q[a][b] += w[i] * ph[a] * qh[b];
                }
        }
        const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
        const double Pi[2][2] = {{P[1][1] / det, -P[0][1] / det}, {-P[1][0] / det, P[0][0] / det}};
        double M[2][2];
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) M[a][b] = Pi[a][0] * Q[0][b] + Pi[a][1] * Q[1][b];
        return {x.x * M[0][0] + x.y * M[1][0] + qs.x, x.x * M[0][1] + x.y * M[1][1] + qs.y};
    }
    // A_i = w_i [p^_i; -p^_i^perp] [v - p*; -(v - p*)^perp]^T, perp(x, y) = (-y, x)
    const Vec2 mx = -1.0 * camo::perp(x);
    double mu = 0;
    Vec2 f;
    for (std::size_t i = 0; i < n; ++i) {
        const Vec2 ph = p[i] - ps, qh = q[i] - qs, mph = -1.0 * camo::perp(ph);
        const double L[2][2] = {{ph.x, ph.y}, {mph.x, mph.y}}, R[2][2] = {{x.x, x.y}, {mx.x, mx.y}};
        double A[2][2];
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) A[a][b] = w[i] * (L[a][0] * R[b][0] + L[a][1] * R[b][1]);
        f = f + Vec2(qh.x * A[0][0] + qh.y * A[1][0], qh.x * A[0][1] + qh.y * A[1][1]);
        mu += w[i] * camo::norm2(ph);
    }
    if (kind == MlsKind::similarity) return (1.0 / mu) * f + qs;
    return (camo::norm(x) / camo::norm(f)) * f + qs;
}

std::vector<Vec2> random_points(camo::detail::Rng& rng, int n, double lo, double hi) {
    std::vector<Vec2> r;
    for (int i = 0; i < n; ++i) r.emplace_back(rng.uniform(lo, hi), rng.uniform(lo, hi));
    return r;
}

camo::MlsDeformation make(const std::vector<Vec2>& from, const std::vector<Vec2>& to, MlsKind kind,
                          double alpha = 1.0) {
    auto e = camo::MlsDeformation::create(from, to, kind, alpha);
    REQUIRE(e.ok());
    return e.value();
}

double dist(Vec2 a, Vec2 b) { return camo::norm(a - b); }
bool finite(Vec2 a) { return std::isfinite(a.x) && std::isfinite(a.y); }

// The Status of an Expected-returning call in both exception modes.
template <class F>
camo::Status status_of(F&& f) {
#if CAMO_NOEXCEPTION
    return f().status();
#else
    try {
        return f().status();
    } catch (const camo::Error& e) {
        return e.status();
    }
#endif
}

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

camo::Image<std::uint8_t> random_image(camo::detail::Rng& rng, int w, int h, int c) {
    camo::Image<std::uint8_t> img(w, h, c);
    for (auto& v : img.storage()) v = static_cast<std::uint8_t>(rng.below(256));
    return img;
}

}  // namespace warp_test

using namespace warp_test;

TEST_CASE("mls: identical handles give exactly the identity map and reproduce the image") {
    camo::detail::Rng rng(1);
    const auto from = random_points(rng, 7, 0, 64);
    for (MlsKind kind : kinds)
        for (double alpha : {1.0, 0.7, 2.0}) {
            const auto f = make(from, from, kind, alpha);
            auto pts = random_points(rng, 200, -30, 100);
            pts.insert(pts.end(), from.begin(), from.end());
            for (Vec2 v : pts) {
                const Vec2 r = f(v);
                CHECK(r.x == v.x);
                CHECK(r.y == v.y);
            }
        }
    const auto img = random_image(rng, 37, 29, 3);
    camo::Image<float> fimg(37, 29, 1);
    for (auto& v : fimg.storage()) v = static_cast<float>(rng.uniform(-5, 5));
    for (MlsKind kind : kinds)
        for (int step : {0, 1, 5, 16}) {
            camo::MlsOptions opt;
            opt.kind = kind;
            opt.grid_step = step;
            auto out = camo::mls_warp(img, from, from, opt);
            REQUIRE(out.ok());
            CHECK(out.value() == img);
            auto fout = camo::mls_warp(fimg, from, from, opt);
            REQUIRE(fout.ok());
            CHECK(fout.value() == fimg);
        }
}

TEST_CASE("mls: every handle maps exactly onto its target") {
    camo::detail::Rng rng(2);
    for (int trial = 0; trial < 5; ++trial) {
        const auto from = random_points(rng, 3 + trial * 4, 0, 300);
        auto to = from;
        for (auto& t : to) t = t + Vec2(rng.uniform(-40, 40), rng.uniform(-40, 40));
        for (MlsKind kind : kinds)
            for (double alpha : {0.5, 1.0, 1.5, 2.0, 1.7}) {
                const auto f = make(from, to, kind, alpha);
                for (std::size_t i = 0; i < from.size(); ++i) {
                    const Vec2 r = f(from[i]);
                    CHECK(r.x == to[i].x);
                    CHECK(r.y == to[i].y);
                }
            }
    }
    // more handles than the stack scratch of operator() holds
    const auto from = random_points(rng, 80, 0, 500);
    auto to = from;
    for (auto& t : to) t = t + Vec2(rng.uniform(-9, 9), rng.uniform(-9, 9));
    const auto f = make(from, to, MlsKind::similarity);
    for (std::size_t i = 0; i < from.size(); ++i) CHECK(f(from[i]) == to[i]);
}

TEST_CASE("mls: agrees with a literal transcription of the paper's formulas") {
    camo::detail::Rng rng(3);
    for (int trial = 0; trial < 4; ++trial) {
        const auto from = random_points(rng, 4 + 3 * trial, 0, 200);
        auto to = from;
        for (auto& t : to) t = t + Vec2(rng.uniform(-25, 25), rng.uniform(-25, 25));
        auto pts = random_points(rng, 150, -50, 250);
        for (std::size_t i = 0; i + 1 < from.size(); ++i) pts.push_back(0.5 * (from[i] + from[i + 1]));
        for (MlsKind kind : kinds)
            for (double alpha : {1.0, 0.5, 2.0, 1.3}) {
                const auto f = make(from, to, kind, alpha);
                std::vector<Vec2> batch(pts.size());
                f.map_points(pts.data(), batch.data(), pts.size());
                double worst = 0;
                for (std::size_t k = 0; k < pts.size(); ++k) {
                    const Vec2 r = f(pts[k]), o = oracle(from, to, kind, alpha, pts[k]);
                    worst = std::max(worst, dist(r, o) / (1 + camo::norm(o)));
                    CHECK(batch[k] == r);
                }
                CHECK(worst < 1e-9);
            }
    }
}

TEST_CASE("mls: each variant reproduces its own transform class everywhere") {
    camo::detail::Rng rng(4);
    for (int trial = 0; trial < 6; ++trial) {
        const auto from = random_points(rng, 3 + trial, 0, 200);
        const auto pts = random_points(rng, 300, -100, 300);
        // affine: a general non-degenerate linear part plus translation
        camo::Affine2 A;
        A.a = rng.uniform(0.5, 1.5);
        A.b = rng.uniform(-0.6, 0.6);
        A.d = rng.uniform(-0.6, 0.6);
        A.e = rng.uniform(0.5, 1.5);
        A.c = rng.uniform(-30, 30);
        A.f = rng.uniform(-30, 30);
        // similarity: rotation by t, scale s; rigid: rotation only
        const double t = rng.uniform(-3, 3), s = rng.uniform(0.5, 2.0);
        camo::Affine2 S, R;
        S.a = s * std::cos(t);
        S.b = -s * std::sin(t);
        S.d = s * std::sin(t);
        S.e = s * std::cos(t);
        S.c = rng.uniform(-30, 30);
        S.f = rng.uniform(-30, 30);
        R = S;
        R.a = std::cos(t);
        R.b = -std::sin(t);
        R.d = std::sin(t);
        R.e = std::cos(t);
        struct Case {
            MlsKind kind;
            camo::Affine2 map;
        };
        const Case cases[] = {{MlsKind::affine, A}, {MlsKind::affine, S},     {MlsKind::affine, R},
                              {MlsKind::similarity, S}, {MlsKind::similarity, R}, {MlsKind::rigid, R}};
        for (const Case& c : cases) {
            if (c.kind == MlsKind::affine && from.size() < 3) continue;
            std::vector<Vec2> to;
            for (Vec2 p : from) to.push_back(c.map(p));
            for (double alpha : {1.0, 2.0, 0.8}) {
                const auto f = make(from, to, c.kind, alpha);
                double worst = 0;
                for (Vec2 v : pts) worst = std::max(worst, dist(f(v), c.map(v)));
                CHECK(worst < 1e-9);
            }
        }
        // rigid has no scale: a scaled similarity is not reproduced (the check above can fail)
        if (std::fabs(s - 1) > 0.3) {
            std::vector<Vec2> to;
            for (Vec2 p : from) to.push_back(S(p));
            const auto f = make(from, to, MlsKind::rigid);
            double worst = 0;
            for (Vec2 v : pts) worst = std::max(worst, dist(f(v), S(v)));
            CHECK(worst > 1.0);
        }
    }
}

TEST_CASE("mls: no NaN at or between handles, also for clustered handles") {
    camo::detail::Rng rng(5);
    std::vector<std::vector<Vec2>> sets;
    {  // a tight cluster plus spread handles
        std::vector<Vec2> s = {{50, 50}, {50 + 1e-7, 50}, {50, 50 + 1e-7}, {50 + 1e-7, 50 + 1e-7}, {0, 0}, {100, 10}, {30, 90}};
        sets.push_back(s);
    }
    {  // everything within 1e-9
        std::vector<Vec2> s = {{10, 10}, {10 + 1e-9, 10}, {10, 10 + 1e-9}, {10 + 2e-9, 10 + 1e-9}};
        sets.push_back(s);
    }
    {  // handles closer than the square root of the smallest double, near the origin
        std::vector<Vec2> s = {{0, 0}, {1e-200, 0}, {0, 3e-170}, {1, 1}, {-2, 1}};
        sets.push_back(s);
    }
    sets.push_back(random_points(rng, 9, 0, 100));
    for (const auto& from : sets) {
        auto to = from;
        for (auto& t : to) t = t + Vec2(rng.uniform(-10, 10), rng.uniform(-10, 10));
        std::vector<Vec2> pts = from;
        for (std::size_t i = 0; i < from.size(); ++i)
            for (std::size_t j = i + 1; j < from.size(); ++j) pts.push_back(0.5 * (from[i] + from[j]));
        for (Vec2 p : from) {
            pts.push_back(p + Vec2(1e-12, 0));
            pts.push_back(p + Vec2(-1e-300, 1e-310));
            pts.push_back(p + Vec2(3e-16, -2e-16));
        }
        pts.push_back(Vec2(5e-201, 0));
        pts.push_back(Vec2(1e6, -1e6));
        pts.push_back(Vec2(1e12, 3e12));
        const auto more = random_points(rng, 50, -20, 120);
        pts.insert(pts.end(), more.begin(), more.end());
        for (MlsKind kind : kinds)
            for (double alpha : {0.5, 1.0, 2.0, 3.3, 40.0}) {
                const auto f = make(from, to, kind, alpha);
                for (Vec2 v : pts) {
                    const Vec2 r = f(v);
                    CHECK(finite(r));
                }
                for (std::size_t i = 0; i < from.size(); ++i) CHECK(f(from[i]) == to[i]);
            }
    }
}

TEST_CASE("mls: repeated handles with equal targets are merged, default deformation is the identity") {
    camo::detail::Rng rng(6);
    const std::vector<Vec2> from = {{1, 2}, {40, 5}, {20, 30}, {1, 2}, {40, 5}};
    const std::vector<Vec2> to = {{3, 2}, {41, 9}, {18, 33}, {3, 2}, {41, 9}};
    const std::vector<Vec2> from3(from.begin(), from.begin() + 3), to3(to.begin(), to.begin() + 3);
    for (MlsKind kind : kinds) {
        const auto f = make(from, to, kind), g = make(from3, to3, kind);
        CHECK(f.handle_count() == 3);
        for (Vec2 v : random_points(rng, 50, -10, 50)) CHECK(f(v) == g(v));
    }
    const camo::MlsDeformation id;
    CHECK(id(Vec2(3.5, -2)) == Vec2(3.5, -2));
}

TEST_CASE("mls_warp: shifting every handle by (+5, +3) moves a drawn square by exactly that") {
    const int w = 64, h = 48;
    camo::Image<std::uint8_t> img(w, h, 3, 0);
    camo::Image<float> fimg(w, h, 1, 0.0f);
    for (int y = 12; y < 22; ++y)
        for (int x = 10; x < 20; ++x) {
            img.at(x, y, 0) = 200;
            img.at(x, y, 1) = 100;
            img.at(x, y, 2) = 50;
            fimg.at(x, y) = 0.75f;
        }
    const std::vector<Vec2> from = {{5, 5}, {50, 8}, {30, 40}, {10, 35}, {55, 40}, {33.3, 17.1}};
    std::vector<Vec2> to;
    for (Vec2 p : from) to.push_back(p + Vec2(5, 3));
    for (MlsKind kind : kinds)
        for (int step : {0, 8}) {
            camo::MlsOptions opt;
            opt.kind = kind;
            opt.grid_step = step;
            const camo::Image<std::uint8_t> out = camo::mls_warp(img, from, to, opt);
            const camo::Image<float> fout = camo::mls_warp(fimg, from, to, opt);
            REQUIRE(out.width() == w);
            REQUIRE(fout.width() == w);
            int bad = 0;
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const bool in = x >= 15 && x < 25 && y >= 15 && y < 25;
                    bad += out.at(x, y, 0) != (in ? 200 : 0);
                    bad += out.at(x, y, 1) != (in ? 100 : 0);
                    bad += out.at(x, y, 2) != (in ? 50 : 0);
                    bad += std::fabs(fout.at(x, y) - (in ? 0.75f : 0.0f)) > 1e-6f;
                }
            CHECK(bad == 0);
        }
    // Border::zero: what comes from outside the source is 0
    camo::Image<std::uint8_t> white(w, h, 1, 255);
    camo::MlsOptions opt;
    opt.border = camo::Border::zero;
    const camo::Image<std::uint8_t> out = camo::mls_warp(white, from, to, opt);
    int bad = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) bad += out.at(x, y) != (x >= 5 && y >= 3 ? 255 : 0);
    CHECK(bad == 0);
}

TEST_CASE("mls_source_map: grid mode is close to exact mode, remap reproduces mls_warp") {
    camo::detail::Rng rng(7);
    // a smooth deformation; the grid nodes (every 4, 8, 16 pixels) end on the last pixel
    const int w = 161, h = 129;
    const double tau = 6.283185307179586;
    const std::vector<Vec2> from = {{20, 20}, {140, 25}, {80, 60},  {30, 100}, {130, 95},
                                    {75, 10}, {10, 60},  {150, 70}, {80, 115}};
    std::vector<Vec2> to;
    for (Vec2 p : from) to.push_back(p + Vec2(6 * std::sin(tau * p.y / h), 4 * std::cos(tau * p.x / w)));
    for (MlsKind kind : kinds) {
        camo::MlsOptions opt;
        opt.kind = kind;
        const camo::Image<float> exact = camo::mls_source_map(w, h, from, to, opt);
        REQUIRE(exact.channels() == 2);
        // exact mode evaluates the backward map (to -> from) at the pixel centres
        const auto g = make(to, from, kind);
        for (int k = 0; k < 20; ++k) {
            const int x = static_cast<int>(rng.below(w)), y = static_cast<int>(rng.below(h));
            const Vec2 s = g(Vec2(x + 0.5, y + 0.5));
            CHECK(exact.at(x, y, 0) == static_cast<float>(s.x));
            CHECK(exact.at(x, y, 1) == static_cast<float>(s.y));
        }
        // bilinear interpolation error bound per component: step^2 / 8 * (max|f_xx| + max|f_yy|),
        // the second derivatives estimated by central differences of the exact map
        double curv[2] = {0, 0};
        for (int c = 0; c < 2; ++c) {
            double mxx = 0, myy = 0;
            for (int y = 1; y + 1 < h; ++y)
                for (int x = 1; x + 1 < w; ++x) {
                    const double f0 = exact.at(x, y, c);
                    mxx = std::max(mxx, std::fabs(double(exact.at(x - 1, y, c)) - 2 * f0 + exact.at(x + 1, y, c)));
                    myy = std::max(myy, std::fabs(double(exact.at(x, y - 1, c)) - 2 * f0 + exact.at(x, y + 1, c)));
                }
            curv[c] = mxx + myy;
        }
        double prev = 0;
        for (int step : {1, 4, 8, 16}) {
            opt.grid_step = step;
            const camo::Image<float> grid = camo::mls_source_map(w, h, from, to, opt);
            double worst = 0;
            for (int c = 0; c < 2; ++c) {
                double wc = 0;
                for (int y = 0; y < h; ++y)
                    for (int x = 0; x < w; ++x)
                        wc = std::max(wc, std::fabs(double(grid.at(x, y, c)) - exact.at(x, y, c)));
                CHECK(wc <= 1.1 * step * step / 8.0 * curv[c] + 1e-4);
                worst = std::max(worst, wc);
            }
            if (step == 1) CHECK(worst < 1e-4);
            if (step == 8) CHECK(worst < 0.5);
            CHECK(worst >= prev);
            prev = worst;
            // grid nodes are exact evaluations
            CHECK(std::fabs(grid.at(step, step, 0) - exact.at(step, step, 0)) < 1e-4);
            CHECK(std::fabs(grid.at(w - 1, h - 1, 1) - exact.at(w - 1, h - 1, 1)) < 1e-4);
        }
        // mls_warp == remap(src, mls_source_map), bit for bit, for an image and its mask
        const auto img = random_image(rng, w, h, 3);
        const auto mask = random_image(rng, w, h, 1);
        for (int step : {0, 8}) {
            opt.grid_step = step;
            for (camo::Border b : {camo::Border::clamp, camo::Border::zero}) {
                opt.border = b;
                const camo::Image<float> map = camo::mls_source_map(w, h, from, to, opt);
                CHECK(camo::remap(img, map, b).value() == camo::mls_warp(img, from, to, opt).value());
                CHECK(camo::remap(mask, map, b).value() == camo::mls_warp(mask, from, to, opt).value());
            }
        }
    }
    // exact mode maps a `to` handle on a pixel centre to its `from` handle exactly
    const std::vector<Vec2> f2 = {{10.5, 10.5}, {50.25, 12}, {30, 40}}, t2 = {{12.5, 13.5}, {49, 12}, {31, 38}};
    const camo::Image<float> m2 = camo::mls_source_map(64, 64, f2, t2);
    CHECK(m2.at(12, 13, 0) == 10.5f);
    CHECK(m2.at(12, 13, 1) == 10.5f);
}

TEST_CASE("remap: identity and integer-shift maps, bad maps are rejected") {
    camo::detail::Rng rng(8);
    const auto img = random_image(rng, 20, 15, 3);
    camo::Image<float> map(20, 15, 2);
    for (int y = 0; y < 15; ++y)
        for (int x = 0; x < 20; ++x) {
            map.at(x, y, 0) = static_cast<float>(x) + 0.5f;
            map.at(x, y, 1) = static_cast<float>(y) + 0.5f;
        }
    CHECK(camo::remap(img, map).value() == img);
    // shift by (-2, -1) and sample far outside: clamp repeats the edge
    camo::Image<float> shift(10, 4, 2);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 10; ++x) {
            shift.at(x, y, 0) = static_cast<float>(x + 2) + 0.5f;
            shift.at(x, y, 1) = static_cast<float>(y + 1) + 0.5f;
        }
    shift.at(9, 3, 0) = 1e30f;
    shift.at(9, 3, 1) = -1e30f;
    const camo::Image<std::uint8_t> out = camo::remap(img, shift);
    CHECK(out.width() == 10);
    CHECK(out.height() == 4);
    int bad = 0;
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 9; ++x)
            for (int c = 0; c < 3; ++c) bad += out.at(x, y, c) != img.at(x + 2, y + 1, c);
    CHECK(bad == 0);
    for (int c = 0; c < 3; ++c) CHECK(out.at(9, 3, c) == img.at(19, 0, c));
    camo::Image<float> nan_map = map;
    nan_map.at(3, 4, 1) = std::nanf("");
    CAMO_CHECK_ERROR(camo::remap(img, nan_map), camo::Errc::invalid_argument);
    const camo::Image<float> one_channel(20, 15, 1);
    CAMO_CHECK_ERROR(camo::remap(img, one_channel), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::remap(camo::ConstImageView<std::uint8_t>(), map), camo::Errc::empty_input);
}

TEST_CASE("mls: invalid arguments are reported with the argument and its value") {
    const std::vector<Vec2> tri = {{0, 0}, {10, 0}, {0, 10}}, tri2 = {{1, 1}, {11, 0}, {0, 12}};
    using camo::Errc;
    using camo::MlsDeformation;
    auto create = [](std::vector<Vec2> f, std::vector<Vec2> t, MlsKind k, double a = 1.0) {
        return [f, t, k, a]() { return MlsDeformation::create(f, t, k, a); };
    };
    // sizes differ
    camo::Status s = status_of(create(tri, {{1, 1}, {2, 2}}, MlsKind::rigid));
    CHECK(s.code() == Errc::size_mismatch);
    CHECK(contains(s.message(), "to has 2 handles but from has 3"));
    // too few handles for the variant
    s = status_of(create({{0, 0}, {1, 0}}, {{0, 0}, {1, 1}}, MlsKind::affine));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "from has 2 distinct handles"));
    CHECK(contains(s.message(), "affine"));
    s = status_of(create({{0, 0}, {4, 0}, {0, 0}}, {{0, 0}, {1, 1}, {0, 0}}, MlsKind::affine));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "2 distinct handles (3 given)"));
    s = status_of(create({{3, 3}}, {{4, 4}}, MlsKind::similarity));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "similarity MLS needs at least 2"));
    CAMO_CHECK_ERROR(MlsDeformation::create({}, {}, MlsKind::rigid), Errc::invalid_argument);
    CAMO_CHECK_ERROR(MlsDeformation::create({{2, 2}, {2, 2}}, {{1, 1}, {1, 1}}, MlsKind::rigid), Errc::invalid_argument);
    // a repeated source handle with a different target
    s = status_of(create({{0, 0}, {5, 5}, {9, 1}, {5, 5}}, {{0, 0}, {6, 5}, {9, 1}, {7, 7}}, MlsKind::rigid));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "from[3] = (5, 5)"));
    CHECK(contains(s.message(), "from[1]"));
    // collinear handles: an error for affine only
    const std::vector<Vec2> line = {{0, 0}, {1, 2}, {2, 4}, {-3, -6}};
    s = status_of(create(line, {{0, 0}, {1, 1}, {2, 3}, {5, 5}}, MlsKind::affine));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "on one line"));
    CHECK(MlsDeformation::create(line, line, MlsKind::similarity).ok());
    // NaN / inf coordinates
    const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
    s = status_of(create({{0, 0}, {1, nan}, {0, 3}}, tri2, MlsKind::affine));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "from[1] = (1, NaN)"));
    s = status_of(create(tri, {{0, 0}, {1, 1}, {inf, 3}}, MlsKind::rigid));
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "to[2] = (inf, 3)"));
    CAMO_CHECK_ERROR(MlsDeformation::create({{0, 0}, {1, 1e16}}, {{0, 0}, {1, 1}}, MlsKind::rigid),
                     Errc::invalid_argument);
    // alpha
    for (double a : {0.0, -1.0, nan, inf}) {
        s = status_of(create(tri, tri2, MlsKind::rigid, a));
        CHECK(s.code() == Errc::invalid_argument);
        CHECK(contains(s.message(), "alpha = "));
    }
    s = status_of(create(tri, tri2, MlsKind::rigid, -1.0));
    CHECK(contains(s.message(), "alpha = -1 is not allowed"));
    CAMO_CHECK_ERROR(MlsDeformation::create(tri, tri2, static_cast<MlsKind>(7)), Errc::invalid_argument);

    // the image warps
    const camo::Image<std::uint8_t> img(16, 16, 3, 9);
    camo::MlsOptions opt;
    opt.grid_step = -1;
    s = status_of([&]() { return camo::mls_warp(img, tri, tri2, opt); });
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "grid_step = -1"));
    CAMO_CHECK_ERROR(camo::mls_source_map(16, 16, tri, tri2, opt), Errc::invalid_argument);
    opt.grid_step = 4;
    s = status_of([&]() { return camo::mls_warp(camo::ConstImageView<std::uint8_t>(), tri, tri2, opt); });
    CHECK(s.code() == Errc::empty_input);
    CHECK(contains(s.message(), "src"));
    CAMO_CHECK_ERROR(camo::mls_source_map(0, 16, tri, tri2, opt), Errc::empty_input);
    opt.alpha = 0;
    CAMO_CHECK_ERROR(camo::mls_warp(img, tri, tri2, opt), Errc::invalid_argument);
    opt.alpha = 1;
    CAMO_CHECK_ERROR(camo::mls_warp(img, tri, {{1, 1}}, opt), Errc::size_mismatch);
    // the backward map needs distinct targets too: two sources moved onto one point
    s = status_of([&]() {
        return camo::mls_warp(img, tri, std::vector<Vec2>{{1, 1}, {8, 8}, {1, 1}}, opt);
    });
    CHECK(s.code() == Errc::invalid_argument);
    CHECK(contains(s.message(), "to[2] = (1, 1)"));
    opt.kind = MlsKind::affine;
    CAMO_CHECK_ERROR(camo::mls_warp(img, tri, std::vector<Vec2>{{0, 0}, {1, 1}, {2, 2}}, opt), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::mls_warp(img, line, tri2, opt), Errc::size_mismatch);
}

TEST_CASE("mls_warp: progress is reported and cancelling stops the call") {
    const camo::Image<std::uint8_t> img(40, 70, 1, 3);
    const std::vector<Vec2> from = {{0, 0}, {30, 5}, {10, 60}}, to = {{2, 1}, {29, 8}, {12, 58}};
    const camo::MlsOptions opt;
    int calls = 0;
    double last = -1;
    bool increasing = true;
    const camo::Context watch = camo_test::with_progress([&](const char* stage, double fr) {
        ++calls;
        increasing = increasing && fr >= last && std::string(stage) == "mls_warp";
        last = fr;
        return true;
    });
    CHECK(camo::mls_warp(img, from, to, opt, watch).ok());
    CHECK(calls >= 5);
    CHECK(increasing);
    CHECK(last == 1.0);
    const camo::Context stop = camo_test::with_progress([&](const char*, double fr) { return fr < 0.3; });
    CAMO_CHECK_ERROR(camo::mls_warp(img, from, to, opt, stop), camo::Errc::cancelled);
    CAMO_CHECK_ERROR(camo::mls_source_map(40, 70, from, to, opt, stop), camo::Errc::cancelled);
    // the output is checked against the context's limits
    camo::Limits small;
    small.max_pixels = 40 * 70 - 1;
    CAMO_CHECK_ERROR(camo::mls_warp(img, from, to, opt, camo_test::with_limits(small)), camo::Errc::limit_exceeded);
    CAMO_CHECK_ERROR(camo::mls_source_map(40, 70, from, to, opt, camo_test::with_limits(small)),
                     camo::Errc::limit_exceeded);
    const camo::Image<float> map(40, 70, 2, 1.0f);
    CAMO_CHECK_ERROR(camo::remap(img, map.cview(), camo::Border::clamp, camo_test::with_limits(small)),
                     camo::Errc::limit_exceeded);
}

TEST_CASE("mls: a bad border of remap is refused; the engines return the entry points' errors without raising") {
    using camo::Errc;
    using camo::MlsDeformation;
    const std::vector<Vec2> tri = {{0, 0}, {10, 0}, {0, 10}}, tri2 = {{1, 1}, {11, 0}, {0, 12}};
    const camo::Image<std::uint8_t> img(16, 16, 3, 9);
    const camo::Image<float> map(16, 16, 2, 0.5f);
    const camo::Border bad_border = static_cast<camo::Border>(9);
    CAMO_CHECK_ERROR(camo::remap(img, map, bad_border), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::remap(img.cview(), map.cview(), bad_border), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::mls_warp(img.cview(), tri, {{1, 1}}), Errc::size_mismatch);
    // The detail:: engines return (never raise) the very Status the entry points report.
    const camo::Status create_s = status_of([&]() { return MlsDeformation::create(tri, {{1, 1}}, MlsKind::rigid); });
    const camo::Status create_e = camo::detail::mls_create_impl(tri, {{1, 1}}, MlsKind::rigid, 1.0).status();
    CHECK(create_e.code() == Errc::size_mismatch);
    CHECK(create_e.message() == create_s.message());
    CHECK(camo::detail::mls_create_impl(tri, tri2, MlsKind::affine, 1.0).ok());
    camo::MlsOptions opt;
    opt.alpha = 0;
    const camo::Status warp_s = status_of([&]() { return camo::mls_warp(img, tri, tri2, opt); });
    const camo::Status warp_e = camo::detail::mls_warp_impl(img.cview(), tri, tri2, opt, camo::Context()).status();
    CHECK(warp_e.code() == Errc::invalid_argument);
    CHECK(warp_e.message() == warp_s.message());
    const camo::Status map_s = status_of([&]() { return camo::mls_source_map(0, 4, tri, tri2); });
    const camo::Status map_e = camo::detail::mls_source_map_impl(0, 4, tri, tri2, camo::MlsOptions(), camo::Context()).status();
    CHECK(map_e.code() == Errc::empty_input);
    CHECK(map_e.message() == map_s.message());
    const camo::Status remap_s = status_of([&]() { return camo::remap(img, map, bad_border); });
    const camo::Status remap_e = camo::detail::remap_impl(img.cview(), map.cview(), bad_border, camo::Context()).status();
    CHECK(remap_e.code() == Errc::invalid_argument);
    CHECK(remap_e.message() == remap_s.message());
    CHECK(contains(remap_e.message(), "border = 9"));
    // and on good arguments the same bytes as the entry points
    opt.alpha = 1;
    CHECK(camo::detail::mls_warp_impl(img.cview(), tri, tri2, opt, camo::Context()).value() ==
          camo::mls_warp(img, tri, tri2, opt).value());
    CHECK(camo::detail::remap_impl(img.cview(), map.cview(), camo::Border::zero, camo::Context()).value() ==
          camo::remap(img, map, camo::Border::zero).value());
}

}  // namespace unit_warp
