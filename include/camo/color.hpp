// camo - sRGB <-> CIELab (D65, 2 degree observer). L* is "luminance" everywhere in camo.
// SPDX-License-Identifier: MIT
//
// The transcendental parts (gamma, cube root) are computed with the library's own Newton
// iterations on IEEE basic operations, not libm, so that the same 8-bit input gives the same
// bits on every compiler and under WebAssembly (libm pow/cbrt may differ in the last bit).
#ifndef CAMO_COLOR_HPP
#define CAMO_COLOR_HPP

#include "hooks.hpp"
#include "image.hpp"
#include "detail/parallel.hpp"
#include "detail/bilinear.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

/// x^(1/n) for x >= 0 by Newton's method (deterministic: IEEE basic operations only).
/// Starts above the root, where Newton decreases monotonically, and stops when it stalls.
inline double nth_root(double x, int n) {
    if (!(x > 0)) return 0.0;
    int e = 0;
    (void)std::frexp(x, &e);                               // x < 2^e
    const int q = e >= 0 ? (e + n - 1) / n : -((-e) / n);  // ceil(e / n)
    double y = std::ldexp(1.0, q);                         // y >= x^(1/n)
    for (int it = 0; it < 400; ++it) {
        double yp = 1.0;
        for (int k = 0; k < n - 1; ++k) yp *= y;  // y^(n-1)
        const double next = ((n - 1) * y + x / yp) / n;
        if (!(next < y)) break;
        y = next;
    }
    return y;
}

inline double srgb_to_linear(double c) {  // c in [0, 1]
    if (c <= 0.04045) return c / 12.92;
    const double t = (c + 0.055) / 1.055;
    // t^2.4 = t^2 * t^(2/5)
    return t * t * nth_root(t * t, 5);
}
inline double linear_to_srgb(double c) {  // c in [0, 1]
    if (c <= 0.0031308) return 12.92 * c;
    // c^(1/2.4) = c^(5/12)
    const double c5 = c * c * c * c * c;
    return 1.055 * nth_root(c5, 12) - 0.055;
}

constexpr double kXn = 0.95047, kYn = 1.0, kZn = 1.08883;
constexpr double kEps = 216.0 / 24389.0, kKappa = 24389.0 / 27.0;

/// Cube root for x > 0 with a fixed number of IEEE operations (deterministic everywhere): a
/// linear start on the mantissa (1.2% error) and two Halley steps (cubic convergence: 1e-6,
/// then below the double's rounding).
inline double cube_root(double x) {
    if (!(x > 0)) return 0.0;
    int e = 0;
    double m;
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int biased = static_cast<int>((bits >> 52) & 0x7ff);
    if (biased == 0 || biased == 0x7ff) {
        m = std::frexp(x, &e);  // subnormal or infinite: the library call
    } else {                    // x = m 2^e, m in [0.5, 1), read off the bits
        e = biased - 1022;
        const std::uint64_t mb = (bits & ((std::uint64_t(1) << 52) - 1)) | (std::uint64_t(1022) << 52);
        std::memcpy(&m, &mb, sizeof m);
    }
    int q = e / 3, r = e - 3 * q;
    if (r < 0) r += 3, q -= 1;
    double y = 0.5874 + 0.4126 * m;
    if (r == 1) y *= 1.2599210498948732;
    if (r == 2) y *= 1.5874010519681994;
    if (q > -1022 && q < 1023) {  // times 2^q, built from its bits
        const std::uint64_t pb = std::uint64_t(q + 1023) << 52;
        double p2;
        std::memcpy(&p2, &pb, sizeof p2);
        y *= p2;
    } else {
        y = std::ldexp(y, q);
    }
    for (int it = 0; it < 2; ++it) {
        const double y3 = y * y * y;
        y = y * (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    return y;
}

inline double lab_f(double t) { return t > kEps ? cube_root(t) : (kKappa * t + 16.0) / 116.0; }
inline double lab_finv(double f) {
    const double f3 = f * f * f;
    return f3 > kEps ? f3 : (116.0 * f - 16.0) / kKappa;
}

/// The 256 linearised sRGB values (computed per conversion call; 256 Newton roots).
struct LinearTable {
    double v[256];
    LinearTable() {
        for (int i = 0; i < 256; ++i) v[i] = srgb_to_linear(i / 255.0);
    }
};

inline void linear_rgb_to_lab(double r, double g, double b, float* lab) {
    const double X = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
    const double Y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
    const double Z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
    const double fx = lab_f(X / kXn), fy = lab_f(Y / kYn), fz = lab_f(Z / kZn);
    lab[0] = static_cast<float>(116.0 * fy - 16.0);
    lab[1] = static_cast<float>(500.0 * (fx - fy));
    lab[2] = static_cast<float>(200.0 * (fy - fz));
}

}  // namespace detail

/// One 8-bit sRGB colour to CIELab (L* in [0, 100]).
inline void srgb8_to_lab(std::uint8_t r, std::uint8_t g, std::uint8_t b, float* lab) {
    static const detail::LinearTable t;  // immutable once built
    detail::linear_rgb_to_lab(t.v[r], t.v[g], t.v[b], lab);
}

/// One CIELab colour to 8-bit sRGB (out of gamut values are clamped).
inline void lab_to_srgb8(float L, float a, float b, std::uint8_t* rgb) {
    const double fy = (L + 16.0) / 116.0, fx = fy + a / 500.0, fz = fy - b / 200.0;
    const double X = detail::kXn * detail::lab_finv(fx);
    const double Y = L > detail::kKappa * detail::kEps ? fy * fy * fy : L / detail::kKappa;
    const double Z = detail::kZn * detail::lab_finv(fz);
    const double lin[3] = {3.2404542 * X - 1.5371385 * Y - 0.4985314 * Z,
                           -0.9692660 * X + 1.8760108 * Y + 0.0415560 * Z,
                           0.0556434 * X - 0.2040259 * Y + 1.0572252 * Z};
    for (int k = 0; k < 3; ++k) {
        double c = lin[k] < 0 ? 0 : (lin[k] > 1 ? 1 : lin[k]);
        rgb[k] = detail::to_u8(static_cast<float>(detail::linear_to_srgb(c) * 255.0));
    }
}

namespace detail {
inline constexpr std::size_t color_grain_rows = 16;  // rows per parallel chunk (fixed)

/// The shared body of to_lab and to_luminance: checks `img`, then fills an `OutC`-channel float
/// image row by row (chunks of color_grain_rows through parallel_chunks). `px(lut, s, c, d)`
/// converts one pixel: `s` points to its `c` 8-bit channels, `d` to its `OutC` output floats,
/// `lut` maps an 8-bit channel value to linear light.
template <int OutC, class PixelFn>
Expected<Image<float>> convert_rows_u8(const ConstImageView<std::uint8_t>& img, const Limits& lim,
                                       const ParallelFor& parallel, const PixelFn& px) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), OutC, sizeof(float), lim));
    const LinearTable lut;
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(img.width(), img.height(), OutC, 0.0f, lim));
    const int c = img.channels(), w = img.width();
    CAMO_DETAIL_CHECK(parallel_chunks(parallel, static_cast<std::size_t>(img.height()), color_grain_rows,
                                      [&](std::size_t, std::size_t y0, std::size_t y1) {
                                          for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                                              const std::uint8_t* s = img.row(y);
                                              float* d = out.row(y);
                                              for (int x = 0; x < w; ++x, s += c, d += OutC) px(lut, s, c, d);
                                          }
                                      }));
    return out;
}

/// The engine of to_lab(): returns its error (never raises).
inline Expected<Image<float>> to_lab_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    return detail::convert_rows_u8<3>(img, ctx.limits, ctx.parallel,
                                      [](const detail::LinearTable& lut, const std::uint8_t* s, int c, float* d) {
                                          if (c >= 3)
                                              detail::linear_rgb_to_lab(lut.v[s[0]], lut.v[s[1]], lut.v[s[2]], d);
                                          else
                                              detail::linear_rgb_to_lab(lut.v[s[0]], lut.v[s[0]], lut.v[s[0]], d);
                                      });
}

/// The engine of to_luminance(): returns its error (never raises).
inline Expected<Image<float>> to_luminance_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    // L* depends on Y only: tabulate per 8-bit channel value.
    return detail::convert_rows_u8<1>(
        img, ctx.limits, ctx.parallel, [](const detail::LinearTable& lut, const std::uint8_t* s, int c, float* d) {
            const double Y = c >= 3 ? 0.2126729 * lut.v[s[0]] + 0.7151522 * lut.v[s[1]] + 0.0721750 * lut.v[s[2]]
                                    : (0.2126729 + 0.7151522 + 0.0721750) * lut.v[s[0]];
            d[0] = static_cast<float>(116.0 * detail::lab_f(Y) - 16.0);
        });
}

/// The engine of lab_to_srgb(): returns its error (never raises).
inline Expected<Image<std::uint8_t>> lab_to_srgb_impl(const ConstImageView<float>& lab, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("lab", lab, 1u << 3));
    CAMO_DETAIL_CHECK(check_dims("lab", lab.width(), lab.height(), 3, 1, ctx.limits));
    CAMO_DETAIL_ASSIGN(Image<std::uint8_t> out,
                       create_image<std::uint8_t>(lab.width(), lab.height(), 3, 0, ctx.limits));
    const int w = lab.width();
    CAMO_DETAIL_CHECK(parallel_chunks(ctx.parallel, static_cast<std::size_t>(lab.height()), color_grain_rows,
                                      [&](std::size_t, std::size_t y0, std::size_t y1) {
                                          for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                                              const float* s = lab.row(y);
                                              std::uint8_t* d = out.row(y);
                                              for (int x = 0; x < w; ++x, s += 3, d += 3)
                                                  lab_to_srgb8(s[0], s[1], s[2], d);
                                          }
                                      }));
    return out;
}

/// The float path of to_lab_fast(): four pixels at a time in single precision. A lane type V
/// (a GCC/Clang vector of 4 floats, or a plain float where vector extensions are missing) runs
/// the same IEEE single-precision operations in the same order either way, so both give the same
/// bits. The cube root starts from the exponent divided by 3 on the float's bits (Kahan's
/// integer trick, 3.5% off) and takes two Halley steps (cubic convergence: 4e-5, then below
/// float's rounding).
struct FastLab {
    static constexpr float kEpsF = float(kEps), kKappaF = float(kKappa);
    static constexpr float kIXn = float(1.0 / kXn), kIZn = float(1.0 / kZn);
    float lin[256];
    FastLab() {
        const LinearTable t;
        for (int i = 0; i < 256; ++i) lin[i] = static_cast<float>(t.v[i]);
    }
    // The lane operations f() needs, for one float and (below) for four: t > eps as a mask, and
    // the choice by a mask.
    static bool above(float t, float e) { return t > e; }
    static float select(bool m, float a, float b) { return m ? a : b; }
    template <class V>
    static void cube_root_start(const V& t, V& y) {  // y ~ t^(1/3), 3.5% off: exponent / 3 on the bits
        static_assert(sizeof(V) % 4 == 0, "lanes of 32 bits");
        std::uint32_t u[sizeof(V) / 4];
        std::memcpy(u, &t, sizeof u);
        for (std::uint32_t& v : u) v = v / 3u + 709921077u;
        std::memcpy(&y, u, sizeof u);
    }
    /// f(t) of CIELab, on one float or on four lanes: the same operations either way.
    template <class V>
    static V f(V t) {
        const auto big = above(t, splat<V>(kEpsF));
        const V tv = select(big, t, splat<V>(1.0f));
        V y;
        cube_root_start(tv, y);
        for (int it = 0; it < 2; ++it) {
            const V y3 = y * y * y;
            y = y * (y3 + 2.0f * tv) / (2.0f * y3 + tv);
        }
        const V lin = (kKappaF * t + 16.0f) * (1.0f / 116.0f);
        return select(big, y, lin);
    }
    template <class V>
    static V splat(float v) {
        V r;
        set_all(r, v);
        return r;
    }
    static void set_all(float& r, float v) { r = v; }
    /// One pixel from its linear r, g, b.
    static void pixel(float r, float g, float b, float* d) {
        const float X = (0.4124564f * r + 0.3575761f * g + 0.1804375f * b) * kIXn;
        const float Y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
        const float Z = (0.0193339f * r + 0.1191920f * g + 0.9503041f * b) * kIZn;
        const float fx = f(X), fy = f(Y), fz = f(Z);
        d[0] = 116.0f * fy - 16.0f;
        d[1] = 500.0f * (fx - fy);
        d[2] = 200.0f * (fy - fz);
    }
#if defined(__GNUC__) || defined(__clang__)
    typedef float F4 __attribute__((vector_size(16)));
    typedef std::uint32_t U4 __attribute__((vector_size(16)));
    static void set_all(F4& r, float v) { r = F4{v, v, v, v}; }
    static U4 above(F4 t, F4 e) {
        const auto gt = t > e;  // (a vector of int: all ones where true)
        U4 m;
        std::memcpy(&m, &gt, sizeof m);
        return m;
    }
    static F4 select(U4 m, F4 a, F4 b) {
        U4 ua, ub, r;
        std::memcpy(&ua, &a, sizeof ua);
        std::memcpy(&ub, &b, sizeof ub);
        r = (ua & m) | (ub & ~m);
        F4 o;
        std::memcpy(&o, &r, sizeof o);
        return o;
    }
    /// Four pixels of 3 or 4 channels (c) at s to d.
    void four(const std::uint8_t* s, int c, float* d) const {
        const F4 r = {lin[s[0]], lin[s[c]], lin[s[2 * c]], lin[s[3 * c]]};
        const F4 g = {lin[s[1]], lin[s[c + 1]], lin[s[2 * c + 1]], lin[s[3 * c + 1]]};
        const F4 b = {lin[s[2]], lin[s[c + 2]], lin[s[2 * c + 2]], lin[s[3 * c + 2]]};
        const F4 X = (0.4124564f * r + 0.3575761f * g + 0.1804375f * b) * kIXn;
        const F4 Y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
        const F4 Z = (0.0193339f * r + 0.1191920f * g + 0.9503041f * b) * kIZn;
        const F4 fx = f(X), fy = f(Y), fz = f(Z);
        const F4 L = 116.0f * fy - 16.0f, A = 500.0f * (fx - fy), B = 200.0f * (fy - fz);
        for (int k = 0; k < 4; ++k) {
            d[3 * k] = L[k];
            d[3 * k + 1] = A[k];
            d[3 * k + 2] = B[k];
        }
    }
    static constexpr bool kVector = true;
#else
    void four(const std::uint8_t* s, int c, float* d) const {
        for (int k = 0; k < 4; ++k) pixel(lin[s[k * c]], lin[s[k * c + 1]], lin[s[k * c + 2]], d + 3 * k);
    }
    static constexpr bool kVector = false;
#endif
    /// A row of w pixels of c channels (1 or 2: grey, the value in r, g and b alike).
    void row(const std::uint8_t* s, int c, int w, float* d) const {
        int x = 0;
        if (c >= 3)
            for (; x + 4 <= w; x += 4, s += 4 * c, d += 12) four(s, c, d);
        for (; x < w; ++x, s += c, d += 3) {
            const float v = lin[s[0]];
            pixel(v, c >= 3 ? lin[s[1]] : v, c >= 3 ? lin[s[2]] : v, d);
        }
    }
};

/// The engine of to_lab_fast() into a caller's image: returns its error (never raises).
inline Status to_lab_fast_into_impl(const ConstImageView<std::uint8_t>& img, ImageView<float> out, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), 3, sizeof(float), ctx.limits));
    CAMO_DETAIL_CHECK(check_view("out", out, 1u << 3));
    if (out.width() != img.width() || out.height() != img.height())
        return error(Errc::invalid_argument, "out is ", out.width(), "x", out.height(), ": must be the image's size, ",
                     img.width(), "x", img.height());
    static const FastLab fl;  // immutable once built
    const int c = img.channels(), w = img.width();
    return parallel_chunks(ctx.parallel, static_cast<std::size_t>(img.height()), color_grain_rows,
                           [&](std::size_t, std::size_t y0, std::size_t y1) {
                               for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
                                   fl.row(img.row(y), c, w, out.row(y));
                           });
}

/// The engine of to_lab_fast(): returns its error (never raises).
inline Expected<Image<float>> to_lab_fast_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), 3, sizeof(float), ctx.limits));
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(img.width(), img.height(), 3, 0.0f, ctx.limits));
    CAMO_DETAIL_CHECK(to_lab_fast_into_impl(img, out.view(), ctx));
    return out;
}

}  // namespace detail

/// An 8-bit image (1 channel grey, 2 grey+alpha, 3 RGB, 4 RGBA; alpha ignored) to a 3-channel
/// float CIELab image. The image is checked against ctx.limits; ctx.parallel (optional) spreads
/// the rows over a job system (hooks.hpp): the result is the same bytes with or without it.
inline Expected<Image<float>> to_lab(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_impl(img, ctx));
}

/// to_lab() in single precision, four pixels at a time: about 6x faster than to_lab() and as
/// fast as OpenCV's float cvtColor on one thread (tools/peers_bench.sh), with L* within 1e-4 of
/// to_lab()'s and a*, b* within 5e-4 over all 2^24 colours (OpenCV's float path: L* 0.19 off).
/// The same bits on every compiler, with or without vector extensions or ctx.parallel (IEEE
/// single-precision basic operations in a fixed order; like the rest of the library it expects
/// a*b + c not to be contracted to a fused multiply-add: the default on x86-64 and WebAssembly,
/// -ffp-contract=off elsewhere). The pipeline keeps to_lab(), so its outputs do not change.
inline Expected<Image<float>> to_lab_fast(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_fast_impl(img, ctx));
}
/// to_lab_fast() into the caller's 3-channel float image `out` of the image's size (any
/// stride): no allocation, so a caller converting frame after frame reuses one buffer. The
/// same bits as to_lab_fast(); a bad argument is refused before anything is written.
inline Status to_lab_fast(const ConstImageView<std::uint8_t>& img, ImageView<float> out, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_fast_into_impl(img, out, ctx));
}

/// L* only (1-channel float image in [0, 100]). `ctx` as for to_lab.
inline Expected<Image<float>> to_luminance(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_luminance_impl(img, ctx));
}

/// A 3-channel float CIELab image to 8-bit sRGB (3 channels). `ctx` as for to_lab.
inline Expected<Image<std::uint8_t>> lab_to_srgb(const ConstImageView<float>& lab, const Context& ctx = {}) {
    return detail::raise(detail::lab_to_srgb_impl(lab, ctx));
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_COLOR_HPP
