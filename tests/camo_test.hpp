// Shared includes for the test files: the library (multi-header or single header) and doctest.
#ifndef CAMO_TEST_HPP
#define CAMO_TEST_HPP
#include <camo/camo.hpp>
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

namespace camo_test {
inline camo::Status status_of(const camo::Status& s) { return s; }
template <class T>
camo::Status status_of(const camo::Expected<T>& e) {
    return e.status();
}
/// The Expected of a call, whether the call throws its error (exceptions mode) or returns it.
template <class F>
auto expected_of(F&& f) -> decltype(f()) {
#if !CAMO_NOEXCEPTION
    try {
        return f();
    } catch (const camo::Error& e) {
        return e.status();
    }
#else
    return f();
#endif
}
/// check(o) refuses o with invalid_argument and a message starting "field = ", and check(o, "p")
/// with one starting "p.field = "; returns check(o) for further checks.
template <class Options>
camo::Status check_refuses(const Options& o, const std::string& field) {
    using camo::check;  // (and the engine's own, camo::detail::check, by argument-dependent lookup)
    const camo::Status plain = check(o);
    CHECK(plain.code() == camo::Errc::invalid_argument);
    CHECK_MESSAGE(plain.message().rfind(field + " = ", 0) == 0, plain.message());
    const camo::Status pre = check(o, "p");
    CHECK(pre.code() == camo::Errc::invalid_argument);
    CHECK_MESSAGE(pre.message().rfind("p." + field + " = ", 0) == 0, pre.message());
    return plain;
}

/// Contexts with one member set (the others default).
inline camo::Context with_limits(const camo::Limits& l) {
    camo::Context c;
    c.limits = l;
    return c;
}
inline camo::Context with_parallel(camo::ParallelFor p) {
    camo::Context c;
    c.parallel = std::move(p);
    return c;
}
inline camo::Context with_progress(camo::ProgressFn f) {
    camo::Context c;
    c.progress = std::move(f);
    return c;
}

/// A disc of 255 in a w x h mask (pixel centres within r of (cx, cy)), 0 elsewhere.
inline camo::Mask disc_mask(int w, int h, double cx, double cy, double r) {
    camo::Mask m(w, h, 1, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
            if (dx * dx + dy * dy <= r * r) m.at(x, y) = 255;
        }
    return m;
}

// ---------------------------------------------------------------------------------------------
// The small scenes and inputs of the argument checks: test_validation.cpp, and the regressions
// ("fixed: ...") of the stage files.

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// The Status of a call, whether it throws it (exceptions mode) or returns it.
template <class F>
camo::Status status_of_call(F&& f) {
#if !CAMO_NOEXCEPTION
    try {
        return camo_test::status_of(f());
    } catch (const camo::Error& e) {
        return e.status();
    }
#else
    return camo_test::status_of(f());
#endif
}

inline bool contains(const std::string& s, const char* w) { return s.find(w) != std::string::npos; }

/// A deterministic background: blocks of grey levels (some segments) with mild noise.
inline camo::Image<std::uint8_t> texture(int w, int h, int c, std::uint64_t seed = 3) {
    camo::Image<std::uint8_t> img(w, h, c);
    camo::detail::Rng rng(seed);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int block = ((x / 11) * 7 + (y / 9) * 3) % 5;
            for (int ch = 0; ch < c; ++ch)
                img.at(x, y, ch) = static_cast<std::uint8_t>(30 + 45 * block + ch * 6 + static_cast<int>(rng.below(12)));
        }
    return img;
}

/// A w x h RGBA figure: dark left half, light right half, elliptical alpha.
inline camo::Image<std::uint8_t> ellipse_figure(int w, int h, bool flat = false) {
    camo::Image<std::uint8_t> f(w, h, 4, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = f.px(x, y);
            const std::uint8_t v = flat ? std::uint8_t(90) : (x < w / 2 ? std::uint8_t(40) : std::uint8_t(210));
            p[0] = p[1] = p[2] = v;
            const double dx = (x + 0.5 - w * 0.5) / (w * 0.5), dy = (y + 0.5 - h * 0.5) / (h * 0.5);
            p[3] = dx * dx + dy * dy <= 1.0 ? 255 : 0;
        }
    return f;
}

inline camo::Placement at_xy(double x, double y, double scale = 1.0, double angle = 0.0) {
    camo::Placement p;
    p.x = x;
    p.y = y;
    p.scale = scale;
    p.angle_deg = angle;
    return p;
}

/// 64x64 background, one 20x16 figure in the middle (default name "figure 1").
inline camo::Scene small_scene() {
    camo::Scene s(texture(64, 64, 3).cview());
    s.add_figure(ellipse_figure(20, 16).cview(), at_xy(32, 32));
    return s;
}

inline camo::Options fast_options() {
    camo::Options o;
    o.synthesis.clusters = 16;
    o.synthesis.max_database_rows = 1000;
    o.synthesis.patch_size = 5;
    return o;
}

/// The mask of an RGBA figure's alpha channel (255 where alpha >= 128).
inline camo::Mask alpha_mask(const camo::Image<std::uint8_t>& f) {
    camo::Mask m(f.width(), f.height(), 1, 0);
    for (int y = 0; y < f.height(); ++y)
        for (int x = 0; x < f.width(); ++x) m.at(x, y) = f.at(x, y, 3) >= 128 ? 255 : 0;
    return m;
}

/// A valid synthesis input over a 16x16 background with a 4x4 region in the middle.
struct SmallSynthesis {
    camo::Image<std::uint8_t> rgb = texture(16, 16, 3);
    camo::Image<float> lab, map;
    camo::Mask region = camo::Mask(16, 16, 1, 0);
    SmallSynthesis() {
        lab = camo::to_lab(rgb.cview());
        map = camo::Image<float>(16, 16, 1);
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) map.at(x, y) = std::floor(lab.at(x, y, 0) / 20.0f) * 20.0f;
        for (int y = 6; y < 10; ++y)
            for (int x = 6; x < 10; ++x) region.at(x, y) = 255;
    }
    camo::SynthesisInput input() const {
        camo::SynthesisInput in;
        in.background_rgb = rgb.cview();
        in.background_lab = lab.cview();
        in.background_map = map.cview();
        in.target_map = map.cview();
        in.region = region.cview();
        return in;
    }
    static camo::SynthesisOptions options() {
        camo::SynthesisOptions o;
        o.patch_size = 3;
        o.clusters = 4;
        return o;
    }
};

/// The bits of the Poisson lanes on a fixed system (a disc with a hole, in 60 x 56), FNV-1a
/// over the solutions' doubles and the iteration counts of three lanes of different scales
/// (they stop at different iterations) plus a lane with b = 0, every b an integer (exact on
/// every platform, no library function's last bit in it): by SSOR (poisson_pcg_lanes) and by
/// multigrid (poisson_mgcg_lanes), to 1e-9. test_baselines.cpp checks
/// them with GCC's vector extension, tests/limits/test_portable_lanes.cpp on the portable pair
/// (CAMO_DETAIL_POISSON_PAIR): both must come to kPoissonLanesBits. (The SSOR value is also the
/// bits of the scalar lanes before they were vectorised.)
constexpr std::array<std::uint64_t, 2> kPoissonLanesBits = {0x0eaf28226fcc22ecull, 0x580485a95743d6c1ull};
inline std::array<std::uint64_t, 2> poisson_lanes_bits() {
    camo::Mask m = disc_mask(60, 56, 29.5, 27.0, 26.0);  // (3,360 pixels: within camo_limits_tests' 64 x 64)
    for (int y = 23; y < 31; ++y)
        for (int x = 25; x < 35; ++x) m.at(x, y) = 0;
    const camo::detail::PoissonSystem sys = camo::detail::poisson_system(m.cview());
    const std::size_t n = sys.pixel.size();
    std::array<std::uint64_t, 2> out{};
    for (int solver = 0; solver < 2; ++solver) {
        std::array<std::vector<double>, 4> b, x;
        for (std::size_t c = 0; c < 4; ++c) {
            b[c].resize(n);
            x[c].assign(n, 0.0);
            for (std::size_t k = 0; k < n; ++k)
                b[c][k] = c == 3 ? 0.0 : double((std::int64_t((k * 7919 + c * 104729) % 2001) - 1000) * (c == 0 ? 1 : c == 1 ? 10 : 100));
        }
        const auto st = solver == 0 ? camo::detail::poisson_pcg_lanes<4>(sys, {&b[0], &b[1], &b[2], &b[3]},
                                                                        {&x[0], &x[1], &x[2], &x[3]}, 3000, 1e-9)
                                    : camo::detail::poisson_mgcg_lanes<4>(sys, {&b[0], &b[1], &b[2], &b[3]},
                                                                         {&x[0], &x[1], &x[2], &x[3]}, 3000, 1e-9);
        std::uint64_t h = 1469598103934665603ull;
        const auto mix = [&](const void* p, std::size_t bytes) {
            for (std::size_t i = 0; i < bytes; ++i) {
                h ^= static_cast<const unsigned char*>(p)[i];
                h *= 1099511628211ull;
            }
        };
        for (std::size_t c = 0; c < 4; ++c) {
            mix(x[c].data(), n * sizeof(double));
            mix(&st[c].iterations, sizeof st[c].iterations);
        }
        out[std::size_t(solver)] = h;
    }
    return out;
}
}  // namespace camo_test

#if CAMO_NOEXCEPTION
// Without exceptions a failure comes back as a Status: CAMO_CHECK_ERROR checks the code.
#define CAMO_CHECK_ERROR(expr, errc) CHECK(camo_test::status_of(expr).code() == (errc))
#else
#define CAMO_CHECK_ERROR(expr, errc)                          \
    do {                                                      \
        bool camo_threw_ = false;                             \
        try {                                                 \
            (void)(expr);                                     \
        } catch (const camo::Error& e) {                      \
            camo_threw_ = true;                               \
            CHECK(e.code() == (errc));                        \
        }                                                     \
        CHECK(camo_threw_);                                   \
    } while (0)
#endif

/// `expr` fails with `errc` (CAMO_CHECK_ERROR: thrown, or returned without exceptions) and its
/// message contains every given word. Evaluates `expr` twice.
#define CHECK_ERROR_NAMING(expr, errc, ...)                                              \
    do {                                                                                 \
        CAMO_CHECK_ERROR(expr, errc);                                                    \
        const camo::Status check_st_ = camo_test::status_of_call([&] { return (expr); }); \
        INFO("message: " << check_st_.message());                                        \
        CHECK(check_st_.code() == (errc));                                               \
        for (const char* check_w_ : {__VA_ARGS__}) {                                     \
            INFO("expected in the message: " << std::string(check_w_));                  \
            CHECK(check_st_.message().find(check_w_) != std::string::npos);              \
        }                                                                                \
    } while (0)

/// `expr` (a Status-returning check) returns its verdict without throwing, in both modes.
#if !CAMO_NOEXCEPTION
#define CHECK_RETURNS_STATUS(st, expr) CHECK_NOTHROW(st = (expr))
#else
#define CHECK_RETURNS_STATUS(st, expr) st = (expr)
#endif
#endif
