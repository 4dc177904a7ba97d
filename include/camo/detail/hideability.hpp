// camo - hideability: how well the background can hide a figure of a given size at each place.
// SPDX-License-Identifier: MIT
//
// A figure is hidden by the background's texture at the scale of the figure's own details: on a
// smooth background (sky, water, bokeh) whatever the synthesis does, the figure's layout or the
// patches' joins show. For a figure whose box is bw x bh pixels the feature scale is
//     s = max(1, min(bw, bh) * feature_fraction)  pixels (default 1/16 of the shorter side),
// the band-pass of L* around it is D = G_{s/2} * L - G_s * L (G_sigma: a Gaussian of standard
// deviation sigma, approximated by three box filters, borders clamped), and the texture energy
// at a place p is the RMS of D over the bw x bh box centred on p:
//     E(p) = sqrt(mean over the box of D^2)  (L* units),
//     hideability(p) = E(p) / (E(p) + jnd)   in [0, 1)   (jnd: one just-noticeable difference).
// 0.5 = one JND of texture at the figure's scale. Below HideabilityOptions::min_hideability
// (0.5) a place cannot hide the figure: the global placement search skips such places when it
// can, and the pipeline's report warns.
#ifndef CAMO_DETAIL_HIDEABILITY_HPP
#define CAMO_DETAIL_HIDEABILITY_HPP

#include "../error.hpp"
#include "../hooks.hpp"
#include "../image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct HideabilityOptions {
    double feature_fraction = 1.0 / 16.0;  ///< feature scale as a share of the box's shorter side, in (0, 1]
    double jnd = 2.3;                      ///< L* of texture that counts as one JND, > 0
    double min_hideability = 0.4;          ///< below this a place cannot hide the figure, in [0, 1]
};

/// Checks every rule of HideabilityOptions (returns the error, never raises), naming the fields
/// "prefix.field" for a non-empty prefix.
inline Status check(const HideabilityOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (!std::isfinite(o.feature_fraction) || !(o.feature_fraction > 0) || o.feature_fraction > 1)
        return detail::error(Errc::invalid_argument, p, "feature_fraction = ", detail::num(o.feature_fraction),
                             " is not allowed: must be in (0, 1]");
    if (!std::isfinite(o.jnd) || !(o.jnd > 0) || o.jnd > 100)
        return detail::error(Errc::invalid_argument, p, "jnd = ", detail::num(o.jnd),
                             " is not allowed: must be in (0, 100]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_hideability").c_str(), o.min_hideability, 0.0, 1.0));
    return Status();
}

namespace detail {

/// The part of `a` inside `b` (empty if none).
inline Rect clip_rect(const Rect& a, const Rect& b) {
    const int x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    const int x1 = std::min(a.right(), b.right()), y1 = std::min(a.bottom(), b.bottom());
    return x1 > x0 && y1 > y0 ? Rect{x0, y0, x1 - x0, y1 - y0} : Rect{};
}

/// One box filter of odd width 2r+1 along rows (horizontal) or columns, borders clamped, in place.
inline void box_pass(std::vector<double>& v, int w, int h, int r, bool horizontal) {
    if (r <= 0) return;
    const int n = horizontal ? w : h, lines = horizontal ? h : w;
    const std::size_t step = horizontal ? 1 : std::size_t(w);
    std::vector<double> line(static_cast<std::size_t>(n)), pre(static_cast<std::size_t>(n) + 1);
    for (int l = 0; l < lines; ++l) {
        const std::size_t base = horizontal ? std::size_t(l) * std::size_t(w) : std::size_t(l);
        for (int i = 0; i < n; ++i) line[std::size_t(i)] = v[base + std::size_t(i) * step];
        pre[0] = 0;
        for (int i = 0; i < n; ++i) pre[std::size_t(i) + 1] = pre[std::size_t(i)] + line[std::size_t(i)];
        for (int i = 0; i < n; ++i) {
            // clamped border: the samples past an edge repeat the edge value
            const int a = i - r, b = i + r;
            double s = pre[std::size_t(std::min(b, n - 1)) + 1] - pre[std::size_t(std::max(a, 0))];
            if (a < 0) s += double(-a) * line[0];
            if (b > n - 1) s += double(b - (n - 1)) * line[std::size_t(n - 1)];
            v[base + std::size_t(i) * step] = s / double(2 * r + 1);
        }
    }
}

/// A Gaussian of standard deviation sigma approximated by three box filters per axis (their
/// variances sum to about sigma^2).
inline void gaussian3(std::vector<double>& v, int w, int h, double sigma) {
    // three boxes of width 2r+1: variance 3 ((2r+1)^2 - 1) / 12 = r (r + 1)
    const int r = std::max(0, static_cast<int>(std::lround((std::sqrt(1.0 + 4.0 * sigma * sigma) - 1.0) / 2.0)));
    for (int k = 0; k < 3; ++k) {
        box_pass(v, w, h, r, true);
        box_pass(v, w, h, r, false);
    }
}

/// The feature scale s of a bw x bh figure box.
inline double hideability_scale(int bw, int bh, const HideabilityOptions& o) {
    return std::max(1.0, double(std::min(bw, bh)) * o.feature_fraction);
}

/// The squared band-pass D^2 of L over the w x h grid of `L` (row-major).
inline std::vector<double> band_energy(std::vector<double> L, int w, int h, double s) {
    std::vector<double> fine = L;
    gaussian3(fine, w, h, 0.5 * s);
    gaussian3(L, w, h, s);
    for (std::size_t i = 0; i < L.size(); ++i) {
        const double d = fine[i] - L[i];
        L[i] = d * d;
    }
    return L;
}

/// The hideability map (see the file comment) of an L* image for a bw x bh figure box; through
/// ctx.limits for its size. Never raises.
inline Expected<Image<float>> hideability_map_impl(const ConstImageView<float>& L, int bw, int bh,
                                                   const HideabilityOptions& o, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("L", L, 1u << 1));
    CAMO_DETAIL_CHECK(check_dims("L", L.width(), L.height(), 1, sizeof(double) * 4, ctx.limits));
    CAMO_DETAIL_CHECK(check(o, "options"));
    if (bw < 1 || bh < 1)
        return error(Errc::invalid_argument, "figure box ", bw, "x", bh, " is not allowed: must be at least 1x1");
    const int w = L.width(), h = L.height();
    std::vector<double> v(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float p = L.at(x, y);
            if (!std::isfinite(p))
                return error(Errc::invalid_argument, "L at (", x, ", ", y, ") = ", num(p),
                             " is not allowed: must be finite");
            v[std::size_t(y) * std::size_t(w) + std::size_t(x)] = p;
        }
    std::vector<double> e = band_energy(std::move(v), w, h, hideability_scale(bw, bh, o));
    // the mean over the figure's box centred on each place (clamped borders: near an edge the
    // box repeats the edge's texture)
    box_pass(e, w, h, bw / 2, true);
    box_pass(e, w, h, bh / 2, false);
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(w, h, 1, 0.0f, ctx.limits));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double E = std::sqrt(std::max(0.0, e[std::size_t(y) * std::size_t(w) + std::size_t(x)]));
            out.at(x, y) = static_cast<float>(E / (E + o.jnd));
        }
    return out;
}

/// The hideability of the place whose figure box is `box` (the mean of D^2 over exactly that
/// box, the band-pass computed on the box and a margin of 3 s around it). Never raises.
inline Expected<double> hideability_at_impl(const ConstImageView<float>& L, const Rect& box,
                                            const HideabilityOptions& o) {
    CAMO_DETAIL_CHECK(check_view("L", L, 1u << 1));
    CAMO_DETAIL_CHECK(check(o, "options"));
    const Rect b = clip_rect(box, Rect{0, 0, L.width(), L.height()});
    if (b.empty())
        return error(Errc::invalid_argument, "box (", box.x, ", ", box.y, ", ", box.w, "x", box.h,
                     ") is not allowed: it must overlap the ", L.width(), "x", L.height(), " image");
    const double s = hideability_scale(box.w, box.h, o);
    const int m = static_cast<int>(std::ceil(3.0 * s)) + 2;
    const Rect c = clip_rect(Rect{b.x - m, b.y - m, b.w + 2 * m, b.h + 2 * m}, Rect{0, 0, L.width(), L.height()});
    std::vector<double> v(std::size_t(c.w) * std::size_t(c.h));
    for (int y = 0; y < c.h; ++y)
        for (int x = 0; x < c.w; ++x) {
            const float p = L.at(c.x + x, c.y + y);
            v[std::size_t(y) * std::size_t(c.w) + std::size_t(x)] = std::isfinite(p) ? double(p) : 0.0;
        }
    const std::vector<double> e = band_energy(std::move(v), c.w, c.h, s);
    double sum = 0;
    for (int y = b.y - c.y; y < b.bottom() - c.y; ++y)
        for (int x = b.x - c.x; x < b.right() - c.x; ++x) sum += e[std::size_t(y) * std::size_t(c.w) + std::size_t(x)];
    const double E = std::sqrt(sum / double(b.w) / double(b.h));
    return E / (E + o.jnd);
}

}  // namespace detail

/// The hideability map of a background's L* for a figure whose box is bw x bh pixels: in [0, 1),
/// 0.5 = one JND of texture at the figure's feature scale (see detail/hideability.hpp).
inline Expected<Image<float>> hideability_map(const ConstImageView<float>& L, int bw, int bh,
                                              const HideabilityOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::hideability_map_impl(L, bw, bh, options, ctx));
}

/// The hideability of one place: the figure's box `box` (image coordinates) on the L* image.
inline Expected<double> hideability_at(const ConstImageView<float>& L, const Rect& box,
                                       const HideabilityOptions& options = {}) {
    return detail::raise(detail::hideability_at_impl(L, box, options));
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_HIDEABILITY_HPP
