// camo - background warping (paper section 5, "Background warping", Figure 9).
// SPDX-License-Identifier: MIT
//
// A figure placed near the silhouette of a background object (the contour of a mountain against
// the sky) may protrude across it: its ear sticks out into the sky and gives it away. The paper
// warps the background border "to fit the figure contour" with Moving Least Squares (Schaefer et
// al. 2006). Here:
//
// 1. Strong contour. Around the figure (its bounding box grown by R = radius_fraction x its
//    diagonal: the window, the only part of the image that may change) the level values of the
//    full background segmentation are split into a dark and a bright class at the threshold that
//    maximises the between-class variance (Otsu, exact over the few level values). The split is a
//    strong contour only if the two class means differ by at least min_contrast L*; otherwise
//    nothing is warped. The figure's home class is the class of most of the background under it,
//    the other one is the minor class.
// 2. Protrusion. A connected component (4-neighbours, inside the window) of the minor class is a
//    region the figure protrudes into when its pixels outside the figure are at least as many as
//    those under it, and at least min_region_fraction x the figure's pixels (so a dark rock hidden
//    under the figure, or a speck next to it, is not one). The figure's outline pixels (figure
//    pixels with a 4-neighbour outside it) that lie in such a region lie across the contour:
//    outline_crossing_share() is their share of all outline pixels. It is what the warp lowers.
// 3. Handles. The figure grown by `margin` (a square) meets the protruded-into regions in one or
//    more protrusions (8-connected). Contour points are home-class pixels next to such a region;
//    each has a normal into the region (from the classes in a 7x7 neighbourhood), and each
//    protrusion takes the mean normal of its contour points as its direction. From every contour
//    point of a protrusion a ray runs in that direction; if it reaches the grown figure through
//    the region, the point is moved to where the ray leaves the grown figure (moves are capped
//    at R/2). Parallel rays never cross, so the moved handles (handle_spacing apart) cannot fold
//    the warp; they pull the home region over the protrusion and `margin` pixels beyond. Fixed
//    handles (from == to) keep the warp local: contour points and figure-outline points at least
//    a taper distance (1.5 x the largest move, and 2 handle spacings) from every moved handle,
//    and a ring on the window's border.
// 4. Warp. The MLS map of the handles (backward: to -> from, as mls_warp) is evaluated at every
//    window pixel (or on a grid_step grid and interpolated); its displacement fades to zero over
//    the outer half of R towards the window's sides that lie inside the image (a smoothstep), so
//    every pixel outside the window is unchanged, bit for bit. The background is resampled bilinearly through that map
//    (BackgroundWarp::source_map; remap() with it gives exactly BackgroundWarp::warped).
//
// crossing_after is measured on the warped class map (each window pixel takes the class of the
// source pixel the map points into, same threshold and home class): a figure that protruded and
// now lies inside its home region has a share near 0. The pipeline should re-segment the warped
// background before anything else runs (luminance, distractors, synthesis).
//
// Determinism: + - * / sqrt and comparisons only (MLS with alpha 1), fixed raster orders.
#ifndef CAMO_BACKGROUND_WARP_HPP
#define CAMO_BACKGROUND_WARP_HPP

#include "error.hpp"
#include "detail/geometry.hpp"
#include "image.hpp"
#include "detail/bilinear.hpp"
#include "segment.hpp"
#include "detail/mls.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct BackgroundWarpOptions {
    /// Reach of the warp: the window is the figure's bounding box grown by this share of the box
    /// diagonal (at least 4 margins + 8 pixels), R. Moves are capped at R/2: a contour point whose
    /// ray does not reach the grown figure within R/2 stays, and a longer move is shortened to R/2.
    double radius_fraction = 0.5;
    double min_contrast = 25.0;         ///< L* between the two class means for a contour to be strong
    double min_region_fraction = 0.05;  ///< smallest protruded-into region outside the figure, share of figure pixels
    double margin = 3.0;                ///< pixels the contour is pushed beyond the figure's outline
    double handle_spacing = 4.0;        ///< pixels between moved handles on the contour
    int max_handles = 400;              ///< all handles (moved + fixed); spacings grow to fit
    MlsKind kind = MlsKind::rigid;
    double alpha = 1.0;  ///< MLS weight falloff exponent
    /// 0 = evaluate the MLS map at every window pixel; n > 0 = on every n-th pixel, displacement
    /// interpolated bilinearly in between (as MlsOptions::grid_step; 4 is invisible and faster).
    int grid_step = 4;
    // The background's size is checked against the limits of the Context, warp_background()'s
    // last argument.
};

struct BackgroundWarp {
    Image<std::uint8_t> warped;  ///< the warped background (size and channels of the input)
    /// 2 channels, full size: the source position each pixel was sampled from (pixel centres
    /// outside `window`). remap(img, source_map) warps any other image of this size the same way.
    Image<float> source_map;
    Rect window;                 ///< pixels that may differ from the input (empty: nothing warped)
    std::vector<Vec2> from, to;  ///< the handles: first `moved` are moved contour points, then fixed ones
    std::size_t moved = 0;
    double crossing_before = 0;         ///< outline_crossing_share before the warp
    double crossing_after = 0;          ///< the same share on the warped class map (see the top of this file)
    std::size_t protruding_pixels = 0;  ///< figure pixels inside protruded-into regions, before
    float threshold = 0;                ///< L* level split of the two classes
    double contrast = 0;                ///< difference of the two class means (L*)
    bool home_bright = false;           ///< the figure's home class is the bright one
};

/// Checks every rule of BackgroundWarpOptions (the ranges listed at warp_background) and returns
/// the first broken one (never raises). With a prefix p the fields are named "p.field".
inline Status check(const BackgroundWarpOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (!std::isfinite(o.radius_fraction) || !(o.radius_fraction > 0) || o.radius_fraction > 4)
        return detail::error(Errc::invalid_argument, p, "radius_fraction = ", detail::num(o.radius_fraction),
                             " is not allowed: must be a finite number in (0, 4]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_contrast").c_str(), o.min_contrast, 0.0, 100.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_region_fraction").c_str(), o.min_region_fraction, 0.0, 1000.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "margin").c_str(), o.margin, 0.0, 64.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "handle_spacing").c_str(), o.handle_spacing, 1.0, 256.0));
    if (o.max_handles < 16 || o.max_handles > 100000)
        return detail::error(Errc::invalid_argument, p, "max_handles = ", o.max_handles,
                             " is not allowed: must be an integer in [16, 100000]");
    if (o.kind != MlsKind::affine && o.kind != MlsKind::similarity && o.kind != MlsKind::rigid)
        return detail::error(Errc::invalid_argument, p, "kind = ", static_cast<int>(o.kind),
                             " is not allowed: must be MlsKind::affine, MlsKind::similarity or MlsKind::rigid");
    if (o.grid_step < 0 || o.grid_step > 64)
        return detail::error(Errc::invalid_argument, p, "grid_step = ", o.grid_step,
                             " is not allowed: must be 0 (every pixel) or a grid spacing in [1, 64] pixels");
    if (!std::isfinite(o.alpha) || !(o.alpha > 0) || o.alpha > 16)
        return detail::error(Errc::invalid_argument, p, "alpha = ", detail::num(o.alpha),
                             " is not allowed: must be a finite number in (0, 16]");
    return Status();
}

namespace detail {

/// check(o) (kept for the callers of this name).
inline Status check_bgwarp_options(const BackgroundWarpOptions& o) { return ::camo::check(o); }

/// The classes, masks and regions of one figure in its window (local coordinates).
struct ContourFrame {
    Rect win;
    int R = 0;
    std::size_t figure_pixels = 0;
    bool active = false;  ///< a strong contour exists in the window
    float threshold = 0;
    double contrast = 0;
    signed char home = 0;             ///< 0 dark, 1 bright
    std::vector<signed char> cls;     ///< -1 unknown, 0 dark, 1 bright
    std::vector<std::uint8_t> fig;    ///< 1 inside the figure
    std::vector<std::uint8_t> minor;  ///< 1 in a protruded-into minor region
    std::size_t idx(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(win.w) + static_cast<std::size_t>(x);
    }
};

/// Validates the shared arguments; fills the window, the figure and the labels' class values.
inline Status contour_frame_setup(const Segmentation& seg, const ConstImageView<std::uint8_t>& mask,
                                  const BackgroundWarpOptions& o, ContourFrame& f) {
    CAMO_DETAIL_CHECK(::camo::check(o));
    CAMO_DETAIL_CHECK(check_segmentation("background_full", seg));
    const ConstImageView<std::int32_t> labels = seg.labels.cview();
    CAMO_DETAIL_CHECK(check_view("figure_mask", mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "figure_mask", mask));
    const Rect box = mask_bbox(mask);
    if (box.empty()) return error(Errc::empty_input, "figure_mask has no nonzero pixel: no figure to fit");
    const int W = labels.width(), H = labels.height();
    const double diag = std::sqrt(double(box.w) * box.w + double(box.h) * box.h);
    f.R =
        std::max(static_cast<int>(std::ceil(o.radius_fraction * diag)), static_cast<int>(std::ceil(4 * o.margin)) + 8);
    const int x0 = std::max(0, box.x - f.R), y0 = std::max(0, box.y - f.R);
    const int x1 = std::min(W, box.right() + f.R), y1 = std::min(H, box.bottom() + f.R);
    f.win = Rect{x0, y0, x1 - x0, y1 - y0};
    CAMO_DETAIL_CHECK(check_labels("background_full", seg, f.win));
    const std::size_t n = static_cast<std::size_t>(f.win.w) * static_cast<std::size_t>(f.win.h);
    f.fig.assign(n, 0);
    f.cls.assign(n, -1);
    f.minor.assign(n, 0);
    f.figure_pixels = 0;
    for (int y = 0; y < f.win.h; ++y) {
        const std::uint8_t* m = mask.row(f.win.y + y) + f.win.x;
        const std::int32_t* l = labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x) {
            if (!m[x]) continue;
            if (l[x] < 0)
                return error(Errc::invalid_argument, "background_full has label -1 at figure pixel (", f.win.x + x,
                             ", ", f.win.y + y,
                             "): pass the segmentation of the whole background, not one cropped by the figures");
            f.fig[f.idx(x, y)] = 1;
            ++f.figure_pixels;
        }
    }
    return Status();
}

/// Otsu split of the window's level values (exact over the distinct values; ties: the lower one).
inline void contour_classes(const Segmentation& seg, ContourFrame& f, const BackgroundWarpOptions& o) {
    std::vector<std::size_t> count(seg.size(), 0);
    for (int y = 0; y < f.win.h; ++y) {
        const std::int32_t* l = seg.labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x)
            if (l[x] >= 0) ++count[static_cast<std::size_t>(l[x])];
    }
    std::vector<std::pair<float, double>> vc;
    for (std::size_t s = 0; s < count.size(); ++s)
        if (count[s]) vc.push_back({seg.segments[s].value, static_cast<double>(count[s])});
    std::sort(vc.begin(), vc.end());
    std::vector<std::pair<float, double>> merged;
    for (const auto& p : vc) {
        if (!merged.empty() && merged.back().first == p.first)
            merged.back().second += p.second;
        else
            merged.push_back(p);
    }
    f.active = false;
    if (merged.size() < 2) return;
    double tot_n = 0, tot_s = 0;
    for (const auto& p : merged) {
        tot_n += p.second;
        tot_s += p.second * p.first;
    }
    double best = -1, n0 = 0, s0 = 0;
    std::size_t best_k = 0;
    double best_m0 = 0, best_m1 = 0;
    for (std::size_t k = 0; k + 1 < merged.size(); ++k) {
        n0 += merged[k].second;
        s0 += merged[k].second * merged[k].first;
        const double n1 = tot_n - n0, m0 = s0 / n0, m1 = (tot_s - s0) / n1;
        const double v = n0 * n1 * (m1 - m0) * (m1 - m0);
        if (v > best) {
            best = v;
            best_k = k;
            best_m0 = m0;
            best_m1 = m1;
        }
    }
    f.threshold = 0.5f * (merged[best_k].first + merged[best_k + 1].first);
    f.contrast = best_m1 - best_m0;
    f.active = f.contrast >= o.min_contrast;
}

/// Class of a label under the frame's threshold.
inline signed char class_of_label(const Segmentation& seg, std::int32_t id, float threshold) {
    if (id < 0) return -1;
    return seg.segments[static_cast<std::size_t>(id)].value >= threshold ? 1 : 0;
}

/// Marks the protruded-into minor regions (see the top of this file) from f.cls and f.fig.
inline void contour_regions(ContourFrame& f, const BackgroundWarpOptions& o) {
    const int w = f.win.w, h = f.win.h;
    std::fill(f.minor.begin(), f.minor.end(), 0);
    if (!f.active) return;
    const signed char mc = static_cast<signed char>(1 - f.home);
    std::vector<std::int32_t> comp(f.cls.size(), -1);
    std::vector<std::size_t> stack, members;
    const double need = o.min_region_fraction * static_cast<double>(f.figure_pixels);
    std::int32_t next = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t s = f.idx(x, y);
            if (f.cls[s] != mc || comp[s] >= 0) continue;
            members.clear();
            stack.assign(1, s);
            comp[s] = next;
            std::size_t inside = 0, outside = 0;
            while (!stack.empty()) {
                const std::size_t p = stack.back();
                stack.pop_back();
                members.push_back(p);
                if (f.fig[p])
                    ++inside;
                else
                    ++outside;
                const int px = static_cast<int>(p % static_cast<std::size_t>(w)),
                          py = static_cast<int>(p / static_cast<std::size_t>(w));
                const int nx[4] = {px - 1, px + 1, px, px}, ny[4] = {py, py, py - 1, py + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
                    const std::size_t q = f.idx(nx[k], ny[k]);
                    if (f.cls[q] != mc || comp[q] >= 0) continue;
                    comp[q] = next;
                    stack.push_back(q);
                }
            }
            ++next;
            if (inside > 0 && outside >= inside && static_cast<double>(outside) >= need)
                for (std::size_t p : members) f.minor[p] = 1;
        }
}

/// Home class: the class of most figure pixels (ties: dark).
inline void contour_home(ContourFrame& f) {
    std::size_t n[2] = {0, 0};
    for (std::size_t i = 0; i < f.fig.size(); ++i)
        if (f.fig[i] && f.cls[i] >= 0) ++n[static_cast<std::size_t>(f.cls[i])];
    f.home = n[1] > n[0] ? 1 : 0;
}

/// Outline pixels and those of them in protruded-into regions.
inline double contour_share(const ContourFrame& f, std::size_t* protruding = nullptr) {
    const int w = f.win.w, h = f.win.h;
    std::size_t outline = 0, across = 0, prot = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t s = f.idx(x, y);
            if (!f.fig[s]) continue;
            prot += f.minor[s];
            // outside the window counts as outside the figure (the window is clipped by the image)
            const bool edge = (x == 0 || !f.fig[s - 1]) || (x + 1 == w || !f.fig[s + 1]) ||
                              (y == 0 || !f.fig[s - static_cast<std::size_t>(w)]) ||
                              (y + 1 == h || !f.fig[s + static_cast<std::size_t>(w)]);
            if (!edge) continue;
            ++outline;
            across += f.minor[s];
        }
    if (protruding) *protruding = prot;
    return outline ? static_cast<double>(across) / static_cast<double>(outline) : 0.0;
}

/// Dilation of a 0/1 mask (w x h) by a square of side 2r+1 (two passes of running counts).
inline std::vector<std::uint8_t> dilate_square(const std::vector<std::uint8_t>& m, int w, int h, int r) {
    if (r <= 0) return m;
    std::vector<std::uint8_t> tmp(m.size(), 0), out(m.size(), 0);
    const std::size_t W = static_cast<std::size_t>(w);
    for (int y = 0; y < h; ++y) {
        const std::size_t row = static_cast<std::size_t>(y) * W;
        int cnt = 0;
        for (int x = 0; x < std::min(r, w); ++x) cnt += m[row + static_cast<std::size_t>(x)];
        for (int x = 0; x < w; ++x) {
            if (x + r < w) cnt += m[row + static_cast<std::size_t>(x + r)];
            if (x - r - 1 >= 0) cnt -= m[row + static_cast<std::size_t>(x - r - 1)];
            tmp[row + static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(cnt > 0);
        }
    }
    for (int x = 0; x < w; ++x) {
        int cnt = 0;
        for (int y = 0; y < std::min(r, h); ++y)
            cnt += tmp[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)];
        for (int y = 0; y < h; ++y) {
            if (y + r < h) cnt += tmp[static_cast<std::size_t>(y + r) * W + static_cast<std::size_t>(x)];
            if (y - r - 1 >= 0) cnt -= tmp[static_cast<std::size_t>(y - r - 1) * W + static_cast<std::size_t>(x)];
            out[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(cnt > 0);
        }
    }
    return out;
}

inline double smoothstep01(double t) {
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return t * t * (3 - 2 * t);
}

/// Greedy spacing filter: true if p is at least `d` from every point of `pts`.
inline bool far_from_all(const std::vector<Vec2>& pts, Vec2 p, double d) {
    const double d2 = d * d;
    for (const Vec2& q : pts)
        if (norm2(q - p) < d2) return false;
    return true;
}

/// The window's classes under the frame's threshold, the home class and the protruded-into
/// regions (after contour_classes found a strong contour).
inline void contour_mark_regions(const Segmentation& seg, ContourFrame& f, const BackgroundWarpOptions& o) {
    for (int y = 0; y < f.win.h; ++y) {
        const std::int32_t* l = seg.labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x) f.cls[f.idx(x, y)] = class_of_label(seg, l[x], f.threshold);
    }
    contour_home(f);
    contour_regions(f, o);
}

/// The engine of outline_crossing_share (returns its error, never raises).
inline Expected<double> outline_crossing_share_impl(const Segmentation& background_full,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const BackgroundWarpOptions& options) {
    ContourFrame f;
    CAMO_DETAIL_CHECK(contour_frame_setup(background_full, figure_mask, options, f));
    contour_classes(background_full, f, options);
    if (!f.active) return 0.0;
    contour_mark_regions(background_full, f, options);
    return contour_share(f);
}

/// The steps of warp_background (the numbers at the top of this file), one member function each,
/// over the state they share: the frame, the protrusions, the handles and the output.
/// Coordinates are local to the window unless noted.
struct BackgroundWarper {
    /// A contour point: its centre, its normal into the region, its protrusion (-1: none).
    struct Contour {
        Vec2 c, n;
        std::int32_t k;
    };
    /// A handle candidate of a contour point: moved (from != to) or fixed.
    struct Cand {
        Vec2 from, to;
        bool moved;
    };

    const ConstImageView<std::uint8_t>& background;
    const Segmentation& background_full;
    const BackgroundWarpOptions& options;
    const Context& ctx;
    const ConstImageView<std::int32_t> labels;
    int W = 0, H = 0;  ///< the image
    ContourFrame f;
    BackgroundWarp out;
    // the window (set_geometry)
    int w = 0, h = 0;
    double R = 0, feather = 0, max_move = 0;
    bool side_l = false, side_t = false, side_r = false, side_b = false;  ///< window sides inside the image
    std::vector<std::uint8_t> grown;                                      ///< the figure grown by the margin
    // step 3 (handles)
    std::vector<std::int32_t> comp;  ///< protrusion of each pixel (-1: none)
    std::int32_t ncomp = 0;
    std::vector<Contour> contour;
    std::vector<Vec2> dir;  ///< per protrusion: the mean normal of its contour points
    std::vector<Cand> cands;
    double largest = 0;        ///< the largest move
    std::vector<Vec2> mf, mt;  ///< moved handles (from, to)
    double taper = 0;
    std::vector<Vec2> ring, anchors;  ///< border ring; all fixed handles (ring last)

    BackgroundWarper(const ConstImageView<std::uint8_t>& bg, const Segmentation& seg, const BackgroundWarpOptions& o,
                     const Context& context)
        : background(bg), background_full(seg), options(o), ctx(context), labels(seg.labels.cview()) {}

    /// The frame, and the output as an unchanged copy with the identity source map.
    Status start(const ConstImageView<std::uint8_t>& figure_mask) {
        CAMO_DETAIL_CHECK(contour_frame_setup(background_full, figure_mask, options, f));
        W = background.width();
        H = background.height();
        out.warped = Image<std::uint8_t>::copy_of(background);
        CAMO_DETAIL_ASSIGN(out.source_map, detail::create_image<float>(W, H, 2, 0.0f, ctx.limits));
        for (int y = 0; y < H; ++y) {
            float* m = out.source_map.row(y);
            for (int x = 0; x < W; ++x) {
                m[2 * std::ptrdiff_t(x)] = static_cast<float>(x) + 0.5f;
                m[2 * std::ptrdiff_t(x) + 1] = static_cast<float>(y) + 0.5f;
            }
        }
        return Status();
    }

    /// Steps 1 and 2: the strong contour and the protrusion. False: nothing to warp.
    bool find_protrusion() {
        contour_classes(background_full, f, options);
        out.threshold = f.threshold;
        out.contrast = f.contrast;
        if (!f.active) return false;
        contour_mark_regions(background_full, f, options);
        out.home_bright = f.home == 1;
        out.crossing_before = contour_share(f, &out.protruding_pixels);
        out.crossing_after = out.crossing_before;
        return out.protruding_pixels != 0;
    }

    /// The window's sizes, reach and sides, and the figure grown by the margin.
    void set_geometry() {
        w = f.win.w;
        h = f.win.h;
        R = f.R;
        feather = 0.5 * R;
        max_move = 0.5 * R;
        // falloff towards the window sides inside the image
        side_l = f.win.x > 0;
        side_t = f.win.y > 0;
        side_r = f.win.right() < W;
        side_b = f.win.bottom() < H;
        // the figure grown by the margin (a square of side 2m+1: at least m pixels in x and in y)
        const int mg = static_cast<int>(std::ceil(options.margin));
        grown = dilate_square(f.fig, w, h, mg);
    }

    /// The share of the warp's displacement at image point p (1 inside, 0 at the sides inside the image).
    double falloff(Vec2 p) const {
        double d = 1e300;
        if (side_l) d = std::min(d, p.x - f.win.x);
        if (side_t) d = std::min(d, p.y - f.win.y);
        if (side_r) d = std::min(d, f.win.right() - p.x);
        if (side_b) d = std::min(d, f.win.bottom() - p.y);
        return d >= feather ? 1.0 : smoothstep01(d / feather);
    }
    bool in_win(double x, double y) const { return x >= 0 && y >= 0 && x < w && y < h; }
    bool minor_at(Vec2 p) const {
        if (!in_win(p.x, p.y)) return false;
        return f.minor[f.idx(static_cast<int>(p.x), static_cast<int>(p.y))] != 0;
    }
    bool grown_at(Vec2 p) const {
        if (!in_win(p.x, p.y)) return false;
        return grown[f.idx(static_cast<int>(p.x), static_cast<int>(p.y))] != 0;
    }

    /// Protrusions: 8-connected components of (grown figure) x (protruded-into region).
    void label_protrusions() {
        comp.assign(f.fig.size(), -1);
        ncomp = 0;
        std::vector<std::size_t> stack;
        for (std::size_t s0 = 0; s0 < comp.size(); ++s0) {
            if (!grown[s0] || !f.minor[s0] || comp[s0] >= 0) continue;
            comp[s0] = ncomp;
            stack.assign(1, s0);
            while (!stack.empty()) {
                const std::size_t p = stack.back();
                stack.pop_back();
                const int px = static_cast<int>(p % static_cast<std::size_t>(w)),
                          py = static_cast<int>(p / static_cast<std::size_t>(w));
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int qx = px + dx, qy = py + dy;
                        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                        const std::size_t q = f.idx(qx, qy);
                        if (!grown[q] || !f.minor[q] || comp[q] >= 0) continue;
                        comp[q] = ncomp;
                        stack.push_back(q);
                    }
            }
            ++ncomp;
        }
    }

    /// Contour points: home pixels with a 4-neighbour in a protruded-into region; each belongs to
    /// the protrusion of such a neighbour (if any), and has a normal into the region. Then every
    /// protrusion's direction: the mean normal of its contour points.
    void find_contour_points() {
        dir.assign(static_cast<std::size_t>(ncomp), Vec2(0, 0));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t s = f.idx(x, y);
                if (f.cls[s] != f.home || f.minor[s]) continue;
                std::int32_t k = -1;
                bool touch = false;
                const int nx4[4] = {x - 1, x + 1, x, x}, ny4[4] = {y, y, y - 1, y + 1};
                for (int e = 0; e < 4; ++e) {
                    if (nx4[e] < 0 || ny4[e] < 0 || nx4[e] >= w || ny4[e] >= h) continue;
                    const std::size_t q = f.idx(nx4[e], ny4[e]);
                    if (!f.minor[q]) continue;
                    touch = true;
                    if (comp[q] >= 0 && (k < 0 || comp[q] < k)) k = comp[q];
                }
                if (!touch) continue;
                const Vec2 n = normal_into_region(x, y);
                contour.push_back(Contour{Vec2(x + 0.5, y + 0.5), n, k});
                if (k >= 0) dir[static_cast<std::size_t>(k)] = dir[static_cast<std::size_t>(k)] + n;
            }
        for (Vec2& d : dir) {
            const double len = norm(d);
            d = len > 0 ? (1.0 / len) * d : Vec2(0, 0);
        }
    }

    /// The unit normal into the region at pixel (x, y): sum of +-(q - c) over a 7x7 neighbourhood.
    Vec2 normal_into_region(int x, int y) const {
        double nx = 0, ny = 0;
        for (int dy = -3; dy <= 3; ++dy)
            for (int dx = -3; dx <= 3; ++dx) {
                const int qx = x + dx, qy = y + dy;
                if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                const std::size_t q = f.idx(qx, qy);
                const double sgn = f.minor[q] ? 1.0 : (f.cls[q] == f.home ? -1.0 : 0.0);
                nx += sgn * dx;
                ny += sgn * dy;
            }
        const double len = std::sqrt(nx * nx + ny * ny);
        return len > 0 ? Vec2(nx / len, ny / len) : Vec2(0, 0);
    }

    /// Moves: every contour point of a protrusion runs along the protrusion's mean normal
    /// (parallel rays never cross, so the warp does not fold) through the region into the grown
    /// figure and is moved to where the ray leaves it.
    void propose_moves() {
        for (const Contour& ct : contour) {
            if (ct.k < 0 || norm2(dir[static_cast<std::size_t>(ct.k)]) == 0) {
                cands.push_back(Cand{ct.c, ct.c, false});
                continue;
            }
            const Vec2 n = dir[static_cast<std::size_t>(ct.k)], c = ct.c;
            double t = 0;
            bool hit = false;
            for (; t <= max_move; t += 0.5) {
                const Vec2 p = c + t * n;
                if (grown_at(p)) {
                    hit = true;
                    break;
                }
                if (t > 1.5 && !minor_at(p)) break;  // the first samples may still be in c's pixel
            }
            if (!hit) {
                cands.push_back(Cand{c, c, false});
                continue;
            }
            bool left = false;
            for (; t <= 2.0 * R; t += 0.5) {
                const Vec2 p = c + t * n;
                if (!grown_at(p)) {
                    left = minor_at(p);
                    break;
                }
            }
            if (!left) continue;
            // moves longer than max_move are shortened to it: a protrusion too tall for a subtle
            // warp is still lowered evenly, not fixed in some places and left in others
            const double move = std::min(t, max_move);
            const Vec2 target = c + move * n;
            if (falloff(target + Vec2(f.win.x, f.win.y)) < 1.0) continue;
            cands.push_back(Cand{c, target, true});
            largest = std::max(largest, move);
        }
    }

    /// Moved handles: at least `spacing` apart (both ends), at most half of max_handles; and the
    /// taper distance. False: no moved handle.
    bool space_moved_handles() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        for (double sp = options.handle_spacing;; sp *= 1.25) {
            mf.clear();
            mt.clear();
            for (const Cand& c : cands)
                if (c.moved && far_from_all(mf, c.from, sp) && far_from_all(mt, c.to, 1.0)) {
                    mf.push_back(c.from);
                    mt.push_back(c.to);
                }
            if (mf.size() <= cap / 2) break;
        }
        if (mf.empty()) return false;
        taper = std::max(1.5 * largest, 2.0 * options.handle_spacing);
        return true;
    }
    bool far_from_moved(Vec2 p) const { return far_from_all(mf, p, taper) && far_from_all(mt, p, taper); }

    /// Ring anchors on the window border.
    void ring_anchors() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        const double ex = w, ey = h;
        const double sp = std::max(std::max(4.0, R / 3.0), 2.0 * (ex + ey) / (0.25 * static_cast<double>(cap)));
        const int nxs = std::max(1, static_cast<int>(std::ceil(ex / sp))),
                  nys = std::max(1, static_cast<int>(std::ceil(ey / sp)));
        for (int i = 0; i <= nxs; ++i) {
            const double px = ex * i / nxs;
            ring.push_back(Vec2(px, 0));
            ring.push_back(Vec2(px, ey));
        }
        for (int j = 1; j < nys; ++j) {
            const double py = ey * j / nys;
            ring.push_back(Vec2(0, py));
            ring.push_back(Vec2(ex, py));
        }
    }

    /// Fixed handles: contour and outline points beyond the taper distance (spaced to fit the
    /// handle budget), then the ring points not on a moved handle.
    void fixed_anchors() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        std::vector<Vec2> fixed_c;
        for (const Cand& c : cands)
            if (!c.moved && far_from_moved(c.from)) fixed_c.push_back(c.from);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t s = f.idx(x, y);
                if (!f.fig[s] || f.minor[s]) continue;
                const bool edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h || !f.fig[s - 1] || !f.fig[s + 1] ||
                                  !f.fig[s - static_cast<std::size_t>(w)] || !f.fig[s + static_cast<std::size_t>(w)];
                if (edge && far_from_moved(Vec2(x + 0.5, y + 0.5))) fixed_c.push_back(Vec2(x + 0.5, y + 0.5));
            }
        const std::size_t budget = cap > mf.size() + ring.size() ? cap - mf.size() - ring.size() : 0;
        for (double sp = 2.0 * options.handle_spacing;; sp *= 1.25) {
            anchors.clear();
            for (const Vec2& p : fixed_c)
                if (far_from_all(anchors, p, sp) && far_from_all(ring, p, sp)) anchors.push_back(p);
            if (anchors.size() <= budget) break;
        }
        for (const Vec2& p : ring)
            if (far_from_all(mt, p, 1.0) && far_from_all(mf, p, 1.0)) anchors.push_back(p);
    }

    /// The handles in image coordinates into the output: the moved ones first, then the fixed.
    void emit_handles() {
        const Vec2 off(f.win.x, f.win.y);
        for (std::size_t i = 0; i < mf.size(); ++i) {
            out.from.push_back(mf[i] + off);
            out.to.push_back(mt[i] + off);
        }
        out.moved = mf.size();
        for (const Vec2& p : anchors) {
            out.from.push_back(p + off);
            out.to.push_back(p + off);
        }
    }

    /// Step 4's MLS map: backward (to -> from) in window coordinates; the forward map must be
    /// valid as well (as mls_warp checks).
    Expected<MlsDeformation> backward_map() const {
        MlsDeformation forward;
        CAMO_DETAIL_ASSIGN(forward, detail::mls_create_impl(out.from, out.to, options.kind, options.alpha));
        std::vector<Vec2> lf(mf), lt(mt);
        lf.insert(lf.end(), anchors.begin(), anchors.end());
        lt.insert(lt.end(), anchors.begin(), anchors.end());
        return detail::mls_create_impl(lt, lf, options.kind, options.alpha);
    }

    /// Step 4: every window pixel resampled through the faded map g; then crossing_after on the
    /// warped class map.
    void resample(const MlsDeformation& g) {
        out.window = f.win;
        MlsRows rows(g, w, h, options.grid_step);
        std::vector<float> rx(static_cast<std::size_t>(w)), ry(static_cast<std::size_t>(w));
        std::vector<signed char> cls_after(f.cls.size(), -1);
        const int ch = background.channels();
        float pix[4];
        for (int y = 0; y < h; ++y) {
            const int gy = f.win.y + y;
            rows.row(y, rx.data(), ry.data());
            float* m = out.source_map.row(gy);
            std::uint8_t* o = out.warped.row(gy);
            for (int x = 0; x < w; ++x) {
                const int gx = f.win.x + x;
                const Vec2 v(gx + 0.5, gy + 0.5);
                const double k = falloff(v);
                const Vec2 src(static_cast<double>(rx[static_cast<std::size_t>(x)]) + f.win.x,
                               static_cast<double>(ry[static_cast<std::size_t>(x)]) + f.win.y);
                const Vec2 s = v + k * (src - v);
                const float sx = mls_map_value(s.x), sy = mls_map_value(s.y);
                m[2 * std::ptrdiff_t(x + f.win.x)] = sx;
                m[2 * std::ptrdiff_t(x + f.win.x) + 1] = sy;
                mls_sample(background, sx, sy, pix, Border::clamp);
                for (int c = 0; c < ch; ++c) o[std::ptrdiff_t(gx) * ch + c] = mls_from_float<std::uint8_t>(pix[c]);
                // nearest source pixel's class
                int ix = static_cast<int>(std::floor(static_cast<double>(sx))),
                    iy = static_cast<int>(std::floor(static_cast<double>(sy)));
                ix = std::min(std::max(ix, 0), W - 1);
                iy = std::min(std::max(iy, 0), H - 1);
                cls_after[f.idx(x, y)] = class_of_label(background_full, labels.at(ix, iy), f.threshold);
            }
        }
        f.cls = std::move(cls_after);
        contour_regions(f, options);
        out.crossing_after = contour_share(f);
    }
};

/// The engine of warp_background (returns its error, never raises): the steps of BackgroundWarper.
inline Expected<BackgroundWarp> warp_background_impl(const ConstImageView<std::uint8_t>& background,
                                                     const Segmentation& background_full,
                                                     const ConstImageView<std::uint8_t>& figure_mask,
                                                     const BackgroundWarpOptions& options, const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("background", background));
    CAMO_DETAIL_CHECK(
        detail::check_dims("background", background.width(), background.height(), 2, sizeof(float), ctx.limits));
    CAMO_DETAIL_CHECK(check(options));
    CAMO_DETAIL_CHECK(detail::check_segmentation("background_full", background_full));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background", background, "background_full labels", background_full.labels.cview()));
    BackgroundWarper wk(background, background_full, options, ctx);
    CAMO_DETAIL_CHECK(wk.start(figure_mask));
    if (!wk.find_protrusion()) return std::move(wk.out);
    wk.set_geometry();
    wk.label_protrusions();
    wk.find_contour_points();
    wk.propose_moves();
    if (!wk.space_moved_handles()) return std::move(wk.out);
    wk.ring_anchors();
    wk.fixed_anchors();
    wk.emit_handles();
    MlsDeformation g;
    CAMO_DETAIL_ASSIGN(g, wk.backward_map());
    wk.resample(g);
    return std::move(wk.out);
}

}  // namespace detail

/// The share of the figure's outline pixels that lie across a strong background contour, i.e.
/// inside a region of the other class that the figure protrudes into (see the top of this file).
/// 0 when there is no strong contour around the figure. `background_full` must be the
/// segmentation of the whole background (not cropped by the figures); images in its frame.
/// Errors: as warp_background.
inline Expected<double> outline_crossing_share(const Segmentation& background_full,
                                               const ConstImageView<std::uint8_t>& figure_mask,
                                               const BackgroundWarpOptions& options = {}) {
    CAMO_TRY(check(options));
    return detail::raise(detail::outline_crossing_share_impl(background_full, figure_mask, options));
}

/// Warps the background so that strong contours the figure protrudes across go around it (see the
/// top of this file). `background` (1..4 channels), `background_full` (its segmentation, whole
/// image, not cropped) and `figure_mask` share one frame. Without a strong contour crossing the
/// figure the result is an unchanged copy with an empty window and no handles.
/// Errors: empty or mismatched images, a background larger than ctx.limits, a multi-channel
/// mask, a mask without a pixel or with a pixel the segmentation does not label, a bad
/// segmentation, options out of range
/// (radius_fraction in (0, 4], min_contrast in [0, 100], min_region_fraction in [0, 1000],
/// margin in [0, 64], handle_spacing in [1, 256], max_handles in [16, 100000], a valid kind,
/// alpha in (0, 16], grid_step in [0, 64]).
inline Expected<BackgroundWarp> warp_background(const ConstImageView<std::uint8_t>& background,
                                                const Segmentation& background_full,
                                                const ConstImageView<std::uint8_t>& figure_mask,
                                                const BackgroundWarpOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::warp_background_impl(background, background_full, figure_mask, options, ctx));
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_BACKGROUND_WARP_HPP
