// camo - placing a figure (image + mask) into background coordinates, and alpha -> binary mask.
// SPDX-License-Identifier: MIT
#ifndef CAMO_PLACEMENT_HPP
#define CAMO_PLACEMENT_HPP

#include "detail/geometry.hpp"
#include "image.hpp"
#include "detail/bilinear.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

/// Where a figure goes: its centre (x, y) in background pixels, a rotation in degrees
/// (positive = counter-clockwise on screen) and a uniform scale.
struct Placement {
    double x = 0, y = 0;
    double angle_deg = 0;
    double scale = 1;
};

/// The map from figure pixel coordinates to background coordinates of a placement.
inline Affine2 placement_transform(const Placement& p, int figure_width, int figure_height) {
    const double t = p.angle_deg * (3.14159265358979323846 / 180.0);
    const double c = std::cos(t) * p.scale, s = std::sin(t) * p.scale;
    const double cx = figure_width * 0.5, cy = figure_height * 0.5;
    // y points down: a counter-clockwise turn on screen is (x, y) -> (x c + y s, -x s + y c)
    Affine2 m;
    m.a = c;
    m.b = s;
    m.d = -s;
    m.e = c;
    m.c = p.x - (m.a * cx + m.b * cy);
    m.f = p.y - (m.d * cx + m.e * cy);
    return m;
}

/// Checks the numbers of a placement (finite, scale in (0, 64], |angle| <= 3600).
inline Status check_placement(const Placement& p, const char* what = "placement") {
    if (!std::isfinite(p.x) || !std::isfinite(p.y))
        return detail::error(Errc::invalid_argument, what, " position (", detail::num(p.x), ", ", detail::num(p.y),
                             ") is not allowed: coordinates must be finite numbers");
    if (!std::isfinite(p.scale) || !(p.scale >= 1e-6) || p.scale > 64)
        return detail::error(Errc::invalid_argument, what, " scale = ", detail::num(p.scale),
                             " is not allowed: must be a finite number in [1e-6, 64]");
    if (!std::isfinite(p.angle_deg) || std::fabs(p.angle_deg) > 3600)
        return detail::error(Errc::invalid_argument, what, " angle_deg = ", detail::num(p.angle_deg),
                             " is not allowed: must be a finite number in [-3600, 3600]");
    return Status();
}

namespace detail {
/// The engine of binarize(): returns its error (never raises).
inline Expected<Mask> binarize_impl(const ConstImageView<std::uint8_t>& img, int channel, std::uint8_t threshold,
                                    const Limits& lim) {
    CAMO_DETAIL_CHECK(detail::check_view("image", img));
    CAMO_DETAIL_CHECK(detail::check_dims("image", img.width(), img.height(), 1, 1, lim));
    CAMO_DETAIL_CHECK(detail::check_view("image", img));
    if (channel < 0 || channel >= img.channels())
        return detail::error(Errc::invalid_argument, "channel = ", channel,
                             " is not allowed: the image has channels 0..", img.channels() - 1);
    if (threshold == 0)
        return detail::error(Errc::invalid_argument,
                             "threshold = 0 is not allowed: must be in [1, 255] (0 would select every pixel)");
    Mask m = image_like<std::uint8_t>(img, 1);
    for (int y = 0; y < img.height(); ++y) {
        const std::uint8_t* s = img.row(y);
        std::uint8_t* d = m.row(y);
        for (int x = 0; x < img.width(); ++x)
            d[x] = s[std::ptrdiff_t(x) * img.channels() + channel] >= threshold ? 255 : 0;
    }
    return m;
}
}  // namespace detail

/// Soft alpha (or any single channel) to a binary mask: 255 where value >= threshold, else 0.
/// The image's size is checked against `lim`.
inline Expected<Mask> binarize(const ConstImageView<std::uint8_t>& img, int channel, std::uint8_t threshold = 128,
                               const Limits& lim = Limits()) {
    return detail::raise(detail::binarize_impl(img, channel, threshold, lim));
}

/// A figure resampled into background coordinates (full background size).
struct PlacedFigure {
    Image<std::uint8_t> rgb;  ///< 3 channels, figure colours where mask is set, 0 elsewhere
    Mask mask;                ///< 255 inside the placed figure
    Rect bbox;                ///< bounding box of mask
    Affine2 figure_to_background;
};

namespace detail {

/// Bounding box in background coordinates of the mask's box under a placement.
inline void placed_box(const Affine2& fwd, const Rect& mb, double& x0, double& y0, double& x1, double& y1) {
    x0 = y0 = 1e300;
    x1 = y1 = -1e300;
    const double cx[2] = {double(mb.x), double(mb.right())}, cy[2] = {double(mb.y), double(mb.bottom())};
    for (double u : cx)
        for (double v : cy) {
            const Vec2 q = fwd(Vec2(u, v));
            x0 = std::min(x0, q.x);
            y0 = std::min(y0, q.y);
            x1 = std::max(x1, q.x);
            y1 = std::max(y1, q.y);
        }
}

/// The engine of place_figure(): returns its error (never raises).
inline Expected<PlacedFigure> place_figure_impl(const ConstImageView<std::uint8_t>& figure,
                                                const ConstImageView<std::uint8_t>& mask, const Placement& at,
                                                int bg_width, int bg_height, const char* name, const Limits& lim) {
    CAMO_DETAIL_CHECK(detail::check_view(name, figure));
    CAMO_DETAIL_CHECK(detail::check_dims(name, figure.width(), figure.height(), figure.channels(), 1, lim));
    CAMO_DETAIL_CHECK(check_placement(at, name));
    CAMO_DETAIL_CHECK(detail::check_dims("background", bg_width, bg_height, 3, 1, lim));
    Mask own;
    ConstImageView<std::uint8_t> m = mask;
    if (m.empty()) {
        if (figure.channels() != 2 && figure.channels() != 4)
            return detail::error(Errc::invalid_argument, name, " has ", figure.channels(),
                                 " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
        CAMO_DETAIL_ASSIGN(own, binarize_impl(figure, figure.channels() - 1, 128, lim));
        m = own.cview();
    } else {
        CAMO_DETAIL_CHECK(detail::check_view("mask", m, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size(name, figure, "mask", m));
    }
    const std::size_t inside = count_nonzero(m);
    if (inside == 0) return detail::error(Errc::empty_input, name, "'s mask has no pixel inside: nothing to hide");

    const Affine2 fwd = placement_transform(at, figure.width(), figure.height());
    const Affine2 inv = fwd.inverse();
    // Bounding box of the mask's box corners in the background.
    const Rect mb = mask_bbox(m);
    double x0, y0, x1, y1;
    placed_box(fwd, mb, x0, y0, x1, y1);
    if (x1 <= 0 || y1 <= 0 || x0 >= bg_width || y0 >= bg_height)
        return detail::error(Errc::out_of_bounds, name, " placed at (", detail::num(at.x), ", ", detail::num(at.y),
                             ") with scale ", detail::num(at.scale), " lies entirely outside the ", bg_width, "x",
                             bg_height, " background");
    PlacedFigure out;
    out.figure_to_background = fwd;
    CAMO_DETAIL_ASSIGN(out.rgb, create_image<std::uint8_t>(bg_width, bg_height, 3, 0, lim));
    CAMO_DETAIL_ASSIGN(out.mask, create_image<std::uint8_t>(bg_width, bg_height, 1, 0, lim));
    // (clamped to the background before the casts: a huge figure's box may exceed int)
    auto clampd = [](double v, int lo, int hi) { return std::max(double(lo), std::min(double(hi), v)); };
    const int px0 = std::max(0, static_cast<int>(std::floor(clampd(x0, -2, bg_width + 2))) - 1);
    const int py0 = std::max(0, static_cast<int>(std::floor(clampd(y0, -2, bg_height + 2))) - 1);
    const int px1 = std::min(bg_width - 1, static_cast<int>(std::ceil(clampd(x1, -2, bg_width + 2))) + 1);
    const int py1 = std::min(bg_height - 1, static_cast<int>(std::ceil(clampd(y1, -2, bg_height + 2))) + 1);
    const int fc = figure.channels();
    bool clipped = false;
    for (int y = py0; y <= py1; ++y)
        for (int x = px0; x <= px1; ++x) {
            const Vec2 f = inv(Vec2(x + 0.5, y + 0.5));
            float a = 0;
            sample_bilinear(m, f.x, f.y, &a, Border::zero);
            if (a < 127.5f) continue;
            // colour: bilinear over inside pixels only
            const double fx = f.x - 0.5, fy = f.y - 0.5;
            const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
            const double ax = fx - ix, ay = fy - iy;
            double acc[3] = {0, 0, 0}, wsum = 0;
            for (int k = 0; k < 4; ++k) {
                const int sx = ix + (k & 1), sy = iy + (k >> 1);
                if (!m.contains(sx, sy) || m.at(sx, sy) == 0) continue;
                const double w = ((k & 1) ? ax : 1 - ax) * ((k >> 1) ? ay : 1 - ay);
                const std::uint8_t* p = figure.px(sx, sy);
                for (int ch = 0; ch < 3; ++ch) acc[ch] += w * p[fc >= 3 ? ch : 0];
                wsum += w;
            }
            if (wsum <= 0) continue;
            std::uint8_t* d = out.rgb.px(x, y);
            for (int ch = 0; ch < 3; ++ch) d[ch] = to_u8(static_cast<float>(acc[ch] / wsum));
            out.mask.at(x, y) = 255;
            if (x == 0 || y == 0 || x == bg_width - 1 || y == bg_height - 1) clipped = true;
        }
    // A figure touching the border was cut by it (or would be): refuse rather than hide half of it.
    if (clipped || x0 < 0 || y0 < 0 || x1 > bg_width || y1 > bg_height) {
        bool any_out = clipped;
        if (!any_out) {
            // the box extends out; check whether mask pixels actually map outside
            for (int v = mb.y; v < mb.bottom() && !any_out; ++v)
                for (int u = mb.x; u < mb.right(); ++u) {
                    if (!m.at(u, v)) continue;
                    const Vec2 q = fwd(Vec2(u + 0.5, v + 0.5));
                    if (q.x < 0.5 || q.y < 0.5 || q.x > bg_width - 0.5 || q.y > bg_height - 0.5) {
                        any_out = true;
                        break;
                    }
                }
        }
        if (any_out)
            return detail::error(Errc::out_of_bounds, name, " placed at (", detail::num(at.x), ", ", detail::num(at.y),
                                 ") with scale ", detail::num(at.scale), " and angle ", detail::num(at.angle_deg),
                                 " extends past the edge of the ", bg_width, "x", bg_height,
                                 " background: move it inside or scale it down");
    }
    out.bbox = mask_bbox(out.mask.cview());
    if (out.bbox.empty())
        return detail::error(Errc::empty_input, name, " at scale ", detail::num(at.scale),
                             " covers no background pixel: scale it up");
    return out;
}
}  // namespace detail

/// Resamples a figure (1..4 channels; its mask is `mask`, or its alpha channel if `mask` is
/// empty and the figure has 2 or 4 channels) into a background of bg_width x bg_height by inverse
/// mapping with bilinear interpolation. Colours are averaged over inside pixels only (no dark
/// fringe). A figure partly or entirely outside the background is an error. The figure's and
/// the background's sizes are checked against `lim`.
inline Expected<PlacedFigure> place_figure(const ConstImageView<std::uint8_t>& figure,
                                           const ConstImageView<std::uint8_t>& mask, const Placement& at, int bg_width,
                                           int bg_height, const char* name = "figure", const Limits& lim = Limits()) {
    return detail::raise(detail::place_figure_impl(figure, mask, at, bg_width, bg_height, name, lim));
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_PLACEMENT_HPP
