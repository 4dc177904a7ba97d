// camo - quality scores of one hidden figure: immersion, outline, recognisability.
// SPDX-License-Identifier: MIT
//
// score_figure() measures a finished composite (the background with one figure hidden in it)
// against the figure's mask and the figure's own luminance. All three scores are computed in
// CIELab (color.hpp) and are deterministic (fixed summation order; std::sort only orders values).
//
// Notation. F = the figure's pixels (mask nonzero). Ring R = the pixels outside F whose centre is
// within distance r of the centre of a pixel of F (exact Euclidean distance transform), where
//     r = max(min_ring_width, ring_width * sqrt(|F|))   (pixels; default 0.25 sqrt(area), >= 3).
// The ring is clipped to the image.
//
// immersion, in (0, 1], higher is better. A window x window box around a pixel (clipped to the
// image) has five texture features: mean L*, standard deviation of L*, mean a*, mean b*, and mean
// gradient magnitude |grad L*| (central differences, coordinates clamped at the image border), all
// in Lab units. The samples are the boxes of the tiling of the image by window x window tiles that
// lie wholly in F (figure samples) or wholly in R (ring samples); a set without such a tile uses
// the boxes centred on each of its pixels instead. Two samples are neighbours when their centres
// are at most `window` apart in x and in y (adjacent tiles); neighbours are never matched, so the
// spatial correlation of adjacent boxes does not count as similarity. With nn(s, e) the Euclidean
// feature distance from sample s to the nearest non-neighbouring ring sample whose centre is at
// least e pixels from that of s,
//     D     = mean of nn(s, 0) over the figure samples (how foreign the figure's texture is),
//     D_ref = mean of nn(s, rho) over the ring samples (how well the surroundings match themselves),
//     immersion = (D_ref + jnd) / (max(D, D_ref) + jnd),
// rho = the mean depth of the figure samples (distance from their centre to the nearest pixel
// outside F): a figure sample's match lies at least its depth away, and on a background whose
// look drifts slowly (haze, a gradient sky) a match nearby is easier, so the ring's own matches
// are sought at the same distance. A sample with no eligible ring sample is left out of its
// mean (a mean over no sample is 0).
// 1 means each piece of the figure looks like some piece of its surroundings as closely as the
// surroundings' pieces look like each other; a flat patch in a busy texture, a foreign texture or
// foreign colours score low. Matching pieces one by one (not comparing pooled statistics) keeps
// a figure on the horizon honest: pooled over sky and rock, a dark furry patch looks average.
//
// outline, >= 0, lower is better, reported as the ratio (not inverted):
//     outline = (mean over outline pairs of |Lab(p) - Lab(q)| + jnd)
//             / (mean over ring pairs of |Lab(p) - Lab(q)| + jnd),
// outline pairs = 4-neighbour pairs (p, q) inside the image with exactly one of them in F, ring
// pairs = 4-neighbour pairs with both in R, |.| the Euclidean norm over L*, a*, b*. About 1: the
// outline is no stronger than any edge of the background around it; well above 1: a visible edge.
//
// recognisability, in [-1, 1], higher = easier to recognise: the Pearson correlation, over the
// pixels of F, of G*L_result and G*L_original, where G* is a normalised Gaussian smoothing of
// standard deviation sigma restricted to F (sum over F of g v / sum over F of g, so nothing from
// outside the figure leaks in; sigma = 0: no smoothing). 1 for a result whose L* inside F is an
// increasing affine function of the original, about 0 for unrelated content, negative for an
// inverted figure. If either smoothed luminance is constant over F it is 0.
#ifndef CAMO_DETAIL_QUALITY_HPP
#define CAMO_DETAIL_QUALITY_HPP

#include "../color.hpp"
#include "../image.hpp"
#include "parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct QualityOptions {
    double ring_width = 0.25;     ///< ring radius as a share of sqrt(figure area), in [0, 100]
    double min_ring_width = 3.0;  ///< ... but at least this many pixels, in [1, 10000]
    int window = 7;               ///< side of the local-statistics box (odd, 3..101)
    double sigma = 2.5;           ///< recognisability smoothing (pixels, in [0, 1000]; 0 = none)
    int max_samples = 1500;       ///< about this many figure boxes at most (larger figures: sparser tiles), >= 16
    double jnd = 2.3;  ///< Lab units added to both sides of the immersion and outline ratios (> 0): one just-noticeable
                       ///< difference of CIELab
    /// Scales of the texture measure (QualityScores::scales, detail/texture_scales.hpp): levels
    /// k = 0 .. scales look at L* through 2^k x 2^k box averages (1, 2, 4, 8 px), in [0, 4].
    int scales = 3;
    // The Context (the last argument of score_figure() and QualityContext::create()): the
    // images are checked against its limits; its parallel hook runs the colour conversion, the
    // distance transforms, the gradients, the nearest-sample searches and the smoothing (the
    // scores are the same bits with or without it).
};

/// Checks every rule of QualityOptions (returns the error, never raises). The field is named
/// "prefix.field" (just "field" for an empty prefix); score_figure() and QualityContext::create()
/// check with "options".
inline Status check(const QualityOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    CAMO_DETAIL_CHECK(detail::check_range((p + "ring_width").c_str(), o.ring_width, 0.0, 100.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_ring_width").c_str(), o.min_ring_width, 1.0, 10000.0));
    if (o.window < 3 || o.window > 101 || o.window % 2 == 0)
        return detail::error(Errc::invalid_argument, p, "window = ", o.window,
                             " is not allowed: must be an odd number in [3, 101]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "sigma").c_str(), o.sigma, 0.0, 1000.0));
    if (o.max_samples < 16)
        return detail::error(Errc::invalid_argument, p, "max_samples = ", o.max_samples,
                             " is not allowed: must be at least 16");
    if (o.scales < 0 || o.scales > 4)
        return detail::error(Errc::invalid_argument, p, "scales = ", o.scales, " is not allowed: must be in [0, 4]");
    if (!std::isfinite(o.jnd) || !(o.jnd > 0) || o.jnd > 1e6)
        return detail::error(Errc::invalid_argument, p, "jnd = ", detail::num(o.jnd),
                             " is not allowed: must be a finite number in (0, 1e6]");
    return Status();
}

/// The texture of the figure against its ring at one scale (detail/texture_scales.hpp).
struct TextureScale {
    int block = 0;                    ///< side of the box average in pixels (1, 2, 4, 8, 16)
    double distance = 0;              ///< chi^2 of the figure's and the ring's LBP code histograms
    double background_distance = -1;  ///< the same on the background alone (-1: none given)
    /// sqrt((distance + n) / (background_distance + n)), n the larger of the chi^2 of sampling
    /// noise and a just-visible difference: 1 = the figure differs from its ring as much as the
    /// background did there; 0 without a background.
    double ratio = 0;
    double contrast = 0;             ///< the figure's mean 3x3 contrast / the ring's
    double background_contrast = 0;  ///< the same on the background alone (0: none given)
    std::size_t figure_blocks = 0, ring_blocks = 0;
};

struct QualityScores {
    double immersion = 0;           ///< (0, 1]; 1 = as close to the ring as the ring is to itself
    double outline = 0;             ///< >= 0; ~1 = no visible outline, > 1 = visible edge (lower is better)
    double recognisability = 0;     ///< [-1, 1]; Pearson correlation of smoothed L* with the original
    double texture_distance = 0;    ///< D of the immersion score: mean nearest-ring distance of figure samples
    double texture_reference = 0;   ///< D_ref of the immersion score: the same for the ring samples
    double outline_contrast = 0;    ///< mean |delta Lab| across the outline
    double ring_contrast = 0;       ///< mean |delta Lab| between neighbours in the ring
    double ring_radius = 0;         ///< r used (pixels)
    double reference_distance = 0;  ///< rho of the immersion reference (pixels)
    std::size_t figure_pixels = 0, ring_pixels = 0;
    std::size_t figure_samples = 0, ring_samples = 0;  ///< immersion samples (boxes)
    /// The texture at the scales QualityOptions::scales asks for and the figure can fill (a
    /// small figure skips the coarsest), finest first.
    std::vector<TextureScale> scales;
    /// Against the background's own values (QualityContext::set_background; the pipeline sets
    /// it; 0 without): texture_ratio = the largest TextureScale::ratio, outline_ratio = outline
    /// over the background's own outline score for the same mask. About 1: the figure's region
    /// looks as it did; a smudge of fragments among pebbles or blocks in bokeh: well above 1.
    double texture_ratio = 0;
    double background_outline = 0;  ///< the outline score of the background alone (0: none given)
    double outline_ratio = 0;
    /// min(immersion, 1 / texture_ratio) with a background, else immersion: the immersion
    /// score at several scales. A fill that keeps the 7x7 statistics but not the background's
    /// large structures scores low here while `immersion` stays high.
    double multiscale_immersion = 0;
    /// Against the background's own too (0 without): the figure's box in square cells of about a
    /// 16th of its longer side (at least 8 px), each cell at least half figure; per cell the mean
    /// 3x3 standard deviation of L* over its figure pixels, in the result (r) and the background
    /// (b). smooth_share = the share of cells with (r + 1) / (b + 1) < 0.5: places that lost half
    /// their grain, a smudge or a smooth blob in one part of the figure that the whole figure's
    /// texture measures average away (the canyon's lion at easy). busy_share: the share above 2
    /// (seams or blocks on a smooth place).
    double smooth_share = 0;
    double busy_share = 0;
    std::size_t cells = 0;  ///< the cells counted
};

namespace detail {

/// Lines per parallel chunk of the distance transform and the masked smoothing (fixed).
inline constexpr std::size_t quality_grain = 16;

/// The side of the cells of QualityScores::smooth_share for a figure's box: a 16th of its
/// longer side, at least 8 px (also the band match's detail-transfer windows).
inline int smooth_cell_side(const Rect& bb) { return std::max(8, (std::max(bb.w, bb.h) + 15) / 16); }

/// The 1-D pass of the distance transform (lower envelope of parabolas) with its own buffers.
struct EnvelopePass {
    std::vector<double> f, d, z;
    std::vector<std::size_t> v;
    double inf;
    EnvelopePass(std::size_t n, double inf_) : f(n), d(n), z(n + 1), v(n), inf(inf_) {}
    void run(std::size_t len) {  // d[0..len) from f[0..len)
        std::size_t k = 0;
        v[0] = 0;
        z[0] = -inf;
        z[1] = inf;
        bool any = f[0] < inf;
        for (std::size_t q = 1; q < len; ++q) {
            if (!(f[q] < inf)) continue;
            if (!any) {
                v[0] = q;
                any = true;
                continue;
            }
            const double dq = static_cast<double>(q);
            double s = 0;
            for (;;) {  // z[0] = -inf stops the loop at k = 0 (s is finite)
                const double dv = static_cast<double>(v[k]);
                s = ((f[q] + dq * dq) - (f[v[k]] + dv * dv)) / (2.0 * dq - 2.0 * dv);
                if (s > z[k]) break;
                --k;
            }
            ++k;
            v[k] = q;
            z[k] = s;
            z[k + 1] = inf;
        }
        if (!any) {
            for (std::size_t q = 0; q < len; ++q) d[q] = inf;
            return;
        }
        k = 0;
        for (std::size_t q = 0; q < len; ++q) {
            while (z[k + 1] < static_cast<double>(q)) ++k;
            const double t = static_cast<double>(q) - static_cast<double>(v[k]);
            d[q] = t * t + f[v[k]];
        }
    }
};

/// Exact squared Euclidean distance transform of a w x h grid (Felzenszwalb-Huttenlocher):
/// d2[i] = squared distance from cell i to the nearest cell with site[i] != 0 (pixel centres),
/// or `inf` if there is no site. Columns, then rows, in chunks through the hook (each line is
/// independent, so the result is the same with or without it).
inline Status distance_transform_sq(std::vector<double>& d2, const std::vector<std::uint8_t>& site, int w, int h,
                                    const ParallelFor& hook, double inf = 1e30) {
    const std::size_t W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h);
    d2.assign(W * H, inf);
    const std::size_t n = std::max(W, H);
    Status st = parallel_chunks(hook, W, quality_grain, [&](std::size_t, std::size_t x0, std::size_t x1) {
        EnvelopePass p(n, inf);
        for (std::size_t x = x0; x < x1; ++x) {
            for (std::size_t y = 0; y < H; ++y) p.f[y] = site[y * W + x] ? 0.0 : inf;
            p.run(H);
            for (std::size_t y = 0; y < H; ++y) d2[y * W + x] = p.d[y];
        }
    });
    if (!st.ok()) return st;
    return parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        EnvelopePass p(n, inf);
        for (std::size_t y = y0; y < y1; ++y) {
            for (std::size_t x = 0; x < W; ++x) p.f[x] = d2[y * W + x];
            p.run(W);
            for (std::size_t x = 0; x < W; ++x) d2[y * W + x] = p.d[x];
        }
    });
}

inline std::vector<double> distance_transform_sq(const std::vector<std::uint8_t>& site, int w, int h,
                                                 double inf = 1e30) {
    std::vector<double> d2;
    (void)distance_transform_sq(d2, site, w, h, ParallelFor(), inf);  // serially nothing fails
    return d2;
}

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"
#include "texture_scales.hpp"
#include "macro_scope.hpp"
CAMO_NAMESPACE_BEGIN
namespace detail {

/// The separable Gaussian sum of masked_gaussian(): out[i] = sum over the window of g * f(j)
/// restricted to m, for the pixels of m (0 elsewhere); rows, then columns, in chunks through the
/// hook. f(j) gives the value of pixel j.
template <class F>
Status masked_gaussian_sum(std::vector<double>& out, const F& f, const std::vector<std::uint8_t>& m, int w, int h,
                           double sigma, const ParallelFor& hook) {
    const std::size_t W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h), N = W * H;
    out.assign(N, 0.0);
    const int R = static_cast<int>(std::ceil(3.0 * sigma));
    std::vector<double> g(static_cast<std::size_t>(2 * R + 1));
    for (int k = -R; k <= R; ++k) g[static_cast<std::size_t>(k + R)] = std::exp(-0.5 * k * k / (sigma * sigma));
    std::vector<double> t(N, 0.0);  // the horizontal pass
    Status st = parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
            for (int x = 0; x < w; ++x) {
                double sum = 0;
                for (int k = -R; k <= R; ++k) {
                    const int xx = x + k;
                    if (xx < 0 || xx >= w) continue;
                    const std::size_t j = static_cast<std::size_t>(y) * W + static_cast<std::size_t>(xx);
                    if (m[j]) sum += g[static_cast<std::size_t>(k + R)] * f(j);
                }
                t[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)] = sum;
            }
    });
    if (!st.ok()) return st;
    return parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x);
                if (!m[i]) continue;
                double sum = 0;
                for (int k = -R; k <= R; ++k) {
                    const int yy = y + k;
                    if (yy < 0 || yy >= h) continue;
                    sum += g[static_cast<std::size_t>(k + R)] *
                           t[static_cast<std::size_t>(yy) * W + static_cast<std::size_t>(x)];
                }
                out[i] = sum;
            }
    });
}

/// G*m of masked_gaussian() (its denominator; 0 outside m), which depends on the mask alone.
inline Status masked_gaussian_weights(std::vector<double>& den, const std::vector<std::uint8_t>& m, int w, int h,
                                      double sigma, const ParallelFor& hook) {
    if (!(sigma > 0)) {
        den.assign(m.size(), 0.0);
        return Status();
    }
    return masked_gaussian_sum(
        den, [](std::size_t) { return 1.0; }, m, w, h, sigma, hook);
}

/// Normalised Gaussian smoothing restricted to m (m in {0, 1}) over a w x h grid: out = G*(v m) / G*m
/// where m = 1 (0 elsewhere). sigma <= 0 copies v. Rows in chunks through the hook (the same
/// result with or without it). `den` (optional): masked_gaussian_weights() of the same m, w, h
/// and sigma, for smoothing several images under one mask (the same result, less work).
inline Status masked_gaussian(std::vector<double>& out, const std::vector<double>& v,
                              const std::vector<std::uint8_t>& m, int w, int h, double sigma, const ParallelFor& hook,
                              const std::vector<double>* den = nullptr) {
    if (!(sigma > 0)) {
        out.assign(v.size(), 0.0);
        for (std::size_t i = 0; i < v.size(); ++i) out[i] = m[i] ? v[i] : 0.0;
        return Status();
    }
    std::vector<double> own;
    if (!den) {
        CAMO_DETAIL_CHECK(masked_gaussian_weights(own, m, w, h, sigma, hook));
        den = &own;
    }
    CAMO_DETAIL_CHECK(masked_gaussian_sum(
        out, [&](std::size_t j) { return v[j]; }, m, w, h, sigma, hook));
    for (std::size_t i = 0; i < out.size(); ++i)
        if (m[i]) out[i] = (*den)[i] > 0 ? out[i] / (*den)[i] : v[i];
    return Status();
}

inline std::vector<double> masked_gaussian(const std::vector<double>& v, const std::vector<std::uint8_t>& m, int w,
                                           int h, double sigma) {
    std::vector<double> out;
    (void)masked_gaussian(out, v, m, w, h, sigma, ParallelFor());  // serially nothing fails
    return out;
}

/// Pearson correlation of a and b over the indices where m != 0 (0 if either is constant there).
inline double masked_pearson(const std::vector<double>& a, const std::vector<double>& b,
                             const std::vector<std::uint8_t>& m) {
    double n = 0, sa = 0, sb = 0;
    for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i]) {
            n += 1;
            sa += a[i];
            sb += b[i];
        }
    if (n < 2) return 0.0;
    const double ma = sa / n, mb = sb / n;
    double caa = 0, cbb = 0, cab = 0;
    for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i]) {
            const double da = a[i] - ma, db = b[i] - mb;
            caa += da * da;
            cbb += db * db;
            cab += da * db;
        }
    // constant within rounding: relative to the mean square of the values
    const double ta = 1e-20 * n * (ma * ma + 1.0), tb = 1e-20 * n * (mb * mb + 1.0);
    if (!(caa > ta) || !(cbb > tb)) return 0.0;
    const double r = cab / std::sqrt(caa * cbb);
    return std::max(-1.0, std::min(1.0, r));
}

/// Forwards to check(o, "options") (today's messages, "options.window = ..."), for callers
/// that prefix them.
inline Status check_quality_options(const QualityOptions& o) { return check(o, "options"); }

}  // namespace detail

namespace detail {
/// The ring radius of a figure of `area` pixels (QualityScores::ring_radius).
inline double quality_ring_radius(std::size_t area, const QualityOptions& o) {
    return std::max(o.min_ring_width, o.ring_width * std::sqrt(static_cast<double>(area)));
}
/// Tiles every `stride` pixels: the window side, or wider for large figures so that about
/// max_samples figure boxes are compared (the nearest-box search is quadratic).
inline int quality_stride(std::size_t area, const QualityOptions& o) {
    return std::max(o.window, static_cast<int>(std::ceil(std::sqrt(double(area) / double(o.max_samples)))));
}
/// The part of a W x H image score_figure() reads for a figure with bounding box `bb` and
/// `area` pixels: everything a ring pixel's window and its gradients can touch, its origin
/// aligned to the tiling. Scoring views cropped to this box gives the same scores as the whole
/// image (the crop of the crop is the crop itself), which lets a caller hold only this box.
inline Rect quality_crop(const Rect& bb, std::size_t area, int W, int H, const QualityOptions& o) {
    const int R = static_cast<int>(std::ceil(quality_ring_radius(area, o)));
    const int margin = R + o.window + 1;
    const int stride = quality_stride(area, o);
    const int cx0 = std::max(0, (bb.x - margin) / stride * stride);
    const int cy0 = std::max(0, (bb.y - margin) / stride * stride);
    const int cx1 = std::min(W, bb.right() + margin), cy1 = std::min(H, bb.bottom() + margin);
    return Rect{cx0, cy0, cx1 - cx0, cy1 - cy0};
}
}  // namespace detail

class QualityContext;

namespace detail {
/// The engine of score_figure() (arguments checked by score_figure; never raises).
inline Expected<QualityScores> score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<float>& original_L, const QualityOptions& options,
                                                 const Context& ctx);
}  // namespace detail

/// What score_figure() derives from the figure's mask and its own luminance alone (the crop,
/// the figure and ring sets, the sample boxes, rho and the smoothed original L*), kept for
/// scoring several results of the same figure: a Session's re-runs score each new result with
/// the context made at create time. score() gives exactly score_figure()'s scores.
class QualityContext {
public:
    QualityContext() = default;

    /// figure_mask and original_L as for score_figure() (both copied where needed; the views
    /// may go away). Errors as score_figure()'s for these arguments.
    /// ctx: see QualityOptions (the context keeps a copy for score()).
    static Expected<QualityContext> create(const ConstImageView<std::uint8_t>& figure_mask,
                                           const ConstImageView<float>& original_L, const QualityOptions& options = {},
                                           const Context& ctx = {}) {
        return detail::raise(try_create(figure_mask, original_L, options, ctx));
    }

    /// create() for the library's engines: the same checks and context, but a failure comes back
    /// inside the Expected and is never raised.
    static Expected<QualityContext> try_create(const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& original_L,
                                               const QualityOptions& options = {}, const Context& ctx = {}) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("original_L", original_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "original_L", original_L));
        CAMO_DETAIL_CHECK(detail::check_dims("figure_mask", figure_mask.width(), figure_mask.height(), 3,
                                             sizeof(double) * 4, ctx.limits));
        CAMO_DETAIL_CHECK(check(options, "options"));
        return create_impl(figure_mask, original_L, options, ctx);
    }

    int width() const noexcept { return W_; }
    int height() const noexcept { return H_; }
    /// The part of the image score() reads (detail::quality_crop).
    Rect crop() const noexcept { return crop_; }

    /// Scores a result of the mask's size (3 or 4 channels, alpha ignored). Optional
    /// reference_rgb (3 or 4 channels) with reference_lab (3 channels, exactly to_lab() of
    /// reference_rgb), both of the same size: a pixel whose colour equals the reference's takes
    /// the reference's Lab instead of being converted again (the same scores; less work when a
    /// result differs from its background only around the figure).
    Expected<QualityScores> score(const ConstImageView<std::uint8_t>& result_rgb,
                                  const ConstImageView<std::uint8_t>& reference_rgb = {},
                                  const ConstImageView<float>& reference_lab = {}) const {
        return detail::raise(try_score(result_rgb, reference_rgb, reference_lab));
    }

    /// The checks of a result to score: a context made by create(), 3 or 4 channels, its size.
    Status check_result(const ConstImageView<std::uint8_t>& result_rgb) const {
        if (W_ == 0)
            return detail::error(Errc::invalid_argument,
                                 "QualityContext is empty: make it with QualityContext::create()");
        CAMO_DETAIL_CHECK(detail::check_view("result_rgb", result_rgb, (1u << 3) | (1u << 4)));
        if (result_rgb.width() != W_ || result_rgb.height() != H_)
            return detail::error(Errc::size_mismatch, "result_rgb is ", result_rgb.width(), "x", result_rgb.height(),
                                 " but the figure mask of this context is ", W_, "x", H_,
                                 ": they must be the same size");
        return Status();
    }

    /// score() for the library's engines: the same checks and scores, never raising.
    Expected<QualityScores> try_score(const ConstImageView<std::uint8_t>& result_rgb,
                                      const ConstImageView<std::uint8_t>& reference_rgb = {},
                                      const ConstImageView<float>& reference_lab = {}) const {
        CAMO_DETAIL_CHECK(check_result(result_rgb));
        const bool use_ref = !reference_rgb.empty() || !reference_lab.empty();
        if (use_ref) {
            CAMO_DETAIL_CHECK(detail::check_view("reference_rgb", reference_rgb, (1u << 3) | (1u << 4)));
            CAMO_DETAIL_CHECK(detail::check_view("reference_lab", reference_lab, 1u << 3));
            CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "reference_rgb", reference_rgb));
            CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "reference_lab", reference_lab));
        }
        return score_impl(result_rgb, reference_rgb, reference_lab, use_ref);
    }

    /// The finest of QualityScores::scales alone, as score() gives it (the same bits), for a
    /// fraction of its work: only that scale's pixels are read. Empty (block 0) where score()
    /// gives no scale.
    Expected<TextureScale> finest_scale(const ConstImageView<std::uint8_t>& result_rgb) const {
        return detail::raise(try_finest_scale(result_rgb));
    }
    /// finest_scale() for the library's engines (never raises).
    Expected<TextureScale> try_finest_scale(const ConstImageView<std::uint8_t>& result_rgb) const {
        CAMO_DETAIL_CHECK(check_result(result_rgb));
        if (scales_.empty()) return TextureScale();
        return texture_scale(0, scales_.measure_finest(result_rgb));
    }

    /// Gives the background alone (3 or 4 channels, the mask's size: the figure's pixels as they
    /// were), whose own texture and outline numbers every later score is compared with
    /// (QualityScores::texture_ratio, outline_ratio, multiscale_immersion).
    Status set_background(const ConstImageView<std::uint8_t>& background_rgb) {
        return detail::raise(try_set_background(background_rgb));
    }
    /// set_background() for the library's engines (never raises).
    Status try_set_background(const ConstImageView<std::uint8_t>& background_rgb) {
        if (W_ == 0)
            return detail::error(Errc::invalid_argument,
                                 "QualityContext is empty: make it with QualityContext::create()");
        CAMO_DETAIL_CHECK(detail::check_view("background_rgb", background_rgb, (1u << 3) | (1u << 4)));
        if (background_rgb.width() != W_ || background_rgb.height() != H_)
            return detail::error(Errc::size_mismatch, "background_rgb is ", background_rgb.width(), "x",
                                 background_rgb.height(), " but the figure mask of this context is ", W_, "x", H_,
                                 ": they must be the same size");
        background_scales_ = scales_.measure(background_rgb);
        background_cells_ = cell_contrasts(background_rgb);
        Image<float> lab;
        CAMO_DETAIL_ASSIGN(lab, crop_lab(background_rgb, {}, {}, false));
        QualityScores s;
        score_outline(lab, s);
        background_outline_ = s.outline;
        has_background_ = true;
        return Status();
    }
    bool has_background() const noexcept { return has_background_; }

private:
    friend Expected<QualityScores> detail::score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                             const ConstImageView<std::uint8_t>& figure_mask,
                                                             const ConstImageView<float>& original_L,
                                                             const QualityOptions& options, const Context& ctx);
    static constexpr std::uint8_t kF = 1, kR = 2;  // bits of sets_
    static constexpr int kFeatures = 5;
    struct Sample {
        int x, y;
        double f[kFeatures];
    };
    int W_ = 0, H_ = 0;
    QualityOptions opt_;
    Context ctx_;  // a copy: the hook, the callback and the limits of create()
    std::size_t area_ = 0, ring_pixels_ = 0;
    double ring_radius_ = 0, rho_ = 0;
    Rect bb_, crop_;                                       // bb_ in image coordinates, inside crop_
    std::vector<std::uint8_t> sets_;                       // per crop pixel: kF, kR or 0
    std::vector<std::pair<int, int>> fig_pos_, ring_pos_;  // sample box centres (crop coordinates)
    std::vector<std::uint8_t> box_mask_;                   // bb_: 1 = in F
    std::vector<double> smooth_weights_;                   // bb_: G * (F), the smoothing's denominator
    std::vector<double> smooth_original_;                  // bb_: G * original L* restricted to F
    detail::TextureScales scales_;                         // the scales' geometry
    bool has_background_ = false;                          // set_background() was called
    std::vector<detail::TextureScales::Measure> background_scales_;
    std::vector<double> background_cells_;  // cell_contrasts() of the background
    double background_outline_ = 0;

    /// Index of crop pixel (x, y).
    std::size_t at(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(crop_.w) + static_cast<std::size_t>(x);
    }

    // --- create() steps

    /// The engine of create() (arguments checked by create): the checks that read the mask and
    /// the original L*, then the steps below in order.
    static Expected<QualityContext> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                                const ConstImageView<float>& original_L, const QualityOptions& options,
                                                const Context& ctx) {
        const int W = figure_mask.width(), H = figure_mask.height();
        const std::size_t area = count_nonzero(figure_mask);
        if (area == 0)
            return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no figure to score");
        if (area == figure_mask.pixel_count())
            return detail::error(Errc::invalid_argument,
                                 "figure_mask covers the whole image: there is no background around the "
                                 "figure to compare it with");
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if (figure_mask.at(x, y) && !std::isfinite(original_L.at(x, y)))
                    return detail::error(Errc::invalid_argument, "original_L at (", x, ", ", y,
                                         ") = ", detail::num(original_L.at(x, y)),
                                         " is not allowed: must be finite inside figure_mask");
        QualityContext q;
        q.W_ = W;
        q.H_ = H;
        q.opt_ = options;
        q.ctx_ = ctx;
        q.area_ = area;
        q.ring_radius_ = detail::quality_ring_radius(area, options);
        q.bb_ = mask_bbox(figure_mask);
        q.crop_ = detail::quality_crop(q.bb_, area, W, H, options);
        const ParallelFor& hook = ctx.parallel;
        std::vector<std::uint8_t> inF;
        CAMO_DETAIL_CHECK(q.mark_sets(figure_mask, hook, inF));
        if (q.ring_pixels_ == 0)
            return detail::error(Errc::internal,
                                 "score_figure: empty ring around a figure that is not the whole image");
        q.sample_positions(kF, q.fig_pos_);
        q.sample_positions(kR, q.ring_pos_);
        q.scales_.create(figure_mask, q.bb_, q.ring_radius_, options.scales);
        q.has_background_ = false;
        CAMO_DETAIL_CHECK(q.reference_depth(inF, hook));
        CAMO_DETAIL_CHECK(q.smooth_original(figure_mask, original_L, hook));
        return q;
    }

    /// 1. The figure (inF, kF) and the ring (kR: outside F, within ring_radius_ of it) over the crop.
    Status mark_sets(const ConstImageView<std::uint8_t>& figure_mask, const ParallelFor& hook,
                     std::vector<std::uint8_t>& inF) {
        const int cx0 = crop_.x, cy0 = crop_.y, cw = crop_.w, ch = crop_.h;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        inF.assign(N, 0);
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x) inF[at(x, y)] = figure_mask.at(cx0 + x, cy0 + y) != 0;
        sets_.assign(N, 0);
        std::vector<double> d2;
        CAMO_DETAIL_CHECK(detail::distance_transform_sq(d2, inF, cw, ch, hook));
        const double r2 = ring_radius_ * ring_radius_;
        for (std::size_t i = 0; i < N; ++i) {
            sets_[i] = inF[i] ? kF : 0;
            if (!inF[i] && d2[i] <= r2) {
                sets_[i] = kR;
                ++ring_pixels_;
            }
        }
        return Status();
    }

    /// 2. The sample boxes of a set: the tiles wholly in the set (the crop origin is a multiple
    /// of the stride in image coordinates), or every pixel of the set when no tile is.
    void sample_positions(std::uint8_t bit, std::vector<std::pair<int, int>>& out) const {
        const int cw = crop_.w, ch = crop_.h;
        const int half = opt_.window / 2, stride = detail::quality_stride(area_, opt_);
        for (int y = half; y < ch; y += stride)
            for (int x = half; x < cw; x += stride) {
                if (x - half < 0 || y - half < 0 || x + half + 1 > cw || y + half + 1 > ch) continue;
                bool full = true;
                for (int v = y - half; v <= y + half && full; ++v)
                    for (int u = x - half; u <= x + half; ++u)
                        if (!(sets_[at(u, v)] & bit)) {
                            full = false;
                            break;
                        }
                if (full) out.push_back({x, y});
            }
        if (out.empty())
            for (int y = 0; y < ch; ++y)
                for (int x = 0; x < cw; ++x)
                    if (sets_[at(x, y)] & bit) out.push_back({x, y});
    }

    /// 3. rho: mean depth of the figure samples (distance from their centre to the nearest
    /// pixel outside F), so the ring is compared with itself at the distances the figure is
    /// compared at.
    Status reference_depth(const std::vector<std::uint8_t>& inF, const ParallelFor& hook) {
        const int cw = crop_.w, ch = crop_.h;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        std::vector<std::uint8_t> outF(N);
        for (std::size_t i = 0; i < N; ++i) outF[i] = !inF[i];
        std::vector<double> d2;
        CAMO_DETAIL_CHECK(detail::distance_transform_sq(d2, outF, cw, ch, hook));
        for (const auto& p : fig_pos_) rho_ += std::sqrt(d2[at(p.first, p.second)]);
        rho_ /= static_cast<double>(fig_pos_.size());
        return Status();
    }

    /// 4. The original's smoothed L* over the figure's box (and the smoothing's weights).
    Status smooth_original(const ConstImageView<std::uint8_t>& figure_mask, const ConstImageView<float>& original_L,
                           const ParallelFor& hook) {
        const Rect bb = bb_;
        const std::size_t BW = static_cast<std::size_t>(bb.w), BN = BW * static_cast<std::size_t>(bb.h);
        std::vector<std::uint8_t> m(BN, 0);
        std::vector<double> lo(BN, 0.0);
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const int gx = bb.x + x, gy = bb.y + y;
                if (!figure_mask.at(gx, gy)) continue;
                const std::size_t i = static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x);
                m[i] = 1;
                lo[i] = original_L.at(gx, gy);
            }
        CAMO_DETAIL_CHECK(detail::masked_gaussian_weights(smooth_weights_, m, bb.w, bb.h, opt_.sigma, hook));
        CAMO_DETAIL_CHECK(
            detail::masked_gaussian(smooth_original_, lo, m, bb.w, bb.h, opt_.sigma, hook, &smooth_weights_));
        box_mask_ = std::move(m);
        return Status();
    }

    // --- score() steps

    /// The engine of score() (arguments checked by score): the crop's Lab, then the three scores.
    Expected<QualityScores> score_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                       const ConstImageView<std::uint8_t>& reference_rgb,
                                       const ConstImageView<float>& reference_lab, bool use_ref) const {
        QualityScores s;
        s.figure_pixels = area_;
        s.ring_radius = ring_radius_;
        s.ring_pixels = ring_pixels_;
        s.reference_distance = rho_;
        Image<float> lab;
        CAMO_DETAIL_ASSIGN(lab, crop_lab(result_rgb, reference_rgb, reference_lab, use_ref));
        CAMO_DETAIL_CHECK(score_immersion(lab, s));
        score_outline(lab, s);
        score_scales(result_rgb, s);
        CAMO_DETAIL_CHECK(score_recognisability(lab, s));
        return s;
    }

    /// 1. The result's Lab over the crop (with use_ref: the reference's Lab where the result's
    /// colour equals the reference's).
    Expected<Image<float>> crop_lab(const ConstImageView<std::uint8_t>& result_rgb,
                                    const ConstImageView<std::uint8_t>& reference_rgb,
                                    const ConstImageView<float>& reference_lab, bool use_ref) const {
        const ParallelFor& hook = ctx_.parallel;
        const int cx0 = crop_.x, cy0 = crop_.y, cw = crop_.w, ch = crop_.h;
        Image<float> lab;
        if (!use_ref) {
            CAMO_DETAIL_ASSIGN(lab, detail::to_lab_impl(result_rgb.sub(cx0, cy0, cw, ch), ctx_));
            return Expected<Image<float>>(std::move(lab));
        }
        const detail::LinearTable lut;
        CAMO_DETAIL_ASSIGN(lab, detail::create_image<float>(cw, ch, 3, 0.0f, ctx_.limits));
        const int rc = result_rgb.channels(), fc = reference_rgb.channels();
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            hook, static_cast<std::size_t>(ch), detail::color_grain_rows,
            [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                    const std::uint8_t* p = result_rgb.row(cy0 + y) + std::size_t(cx0) * std::size_t(rc);
                    const std::uint8_t* r = reference_rgb.row(cy0 + y) + std::size_t(cx0) * std::size_t(fc);
                    const float* rl = reference_lab.row(cy0 + y) + std::size_t(cx0) * 3;
                    float* d = lab.row(y);
                    for (int x = 0; x < cw; ++x, p += rc, r += fc, rl += 3, d += 3) {
                        if (p[0] == r[0] && p[1] == r[1] && p[2] == r[2]) {
                            d[0] = rl[0];
                            d[1] = rl[1];
                            d[2] = rl[2];
                        } else {
                            detail::linear_rgb_to_lab(lut.v[p[0]], lut.v[p[1]], lut.v[p[2]], d);
                        }
                    }
                }
            }));
        return Expected<Image<float>>(std::move(lab));
    }

    /// 2a. |grad L*| over the crop (central differences, clamped at the crop edge).
    Status gradient_magnitude(const Image<float>& lab, std::vector<double>& grad) const {
        const int cw = crop_.w, ch = crop_.h;
        grad.assign(static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), 0.0);
        return detail::parallel_chunks(
            ctx_.parallel, static_cast<std::size_t>(ch), detail::quality_grain,
            [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
                    for (int x = 0; x < cw; ++x) {
                        // clamp at the image border (the crop edge is an
                        // image edge or beyond every box)
                        const int xl = std::max(0, x - 1), xr = std::min(cw - 1, x + 1);
                        const int yu = std::max(0, y - 1), yd = std::min(ch - 1, y + 1);
                        const double gx = 0.5 * (double(lab.at(xr, y, 0)) - double(lab.at(xl, y, 0)));
                        const double gy = 0.5 * (double(lab.at(x, yd, 0)) - double(lab.at(x, yu, 0)));
                        grad[at(x, y)] = std::sqrt(gx * gx + gy * gy);
                    }
            });
    }

    /// 2b. The features of the box centred on (x, y), clipped to the image, summed directly.
    Sample box_sample(const Image<float>& lab, const std::vector<double>& grad, int x, int y) const {
        const int half = opt_.window / 2, cw = crop_.w, ch = crop_.h;
        const int x0 = std::max(0, x - half), x1 = std::min(cw, x + half + 1);
        const int y0 = std::max(0, y - half), y1 = std::min(ch, y + half + 1);
        double sum[5] = {0, 0, 0, 0, 0};
        for (int v = y0; v < y1; ++v)
            for (int u = x0; u < x1; ++u) {
                const float* p = lab.px(u, v);
                sum[0] += p[0];
                sum[1] += double(p[0]) * double(p[0]);
                sum[2] += p[1];
                sum[3] += p[2];
                sum[4] += grad[at(u, v)];
            }
        const double n = static_cast<double>((x1 - x0) * (y1 - y0));
        Sample smp{x, y, {0, 0, 0, 0, 0}};
        const double mL = sum[0] / n, var = std::max(0.0, sum[1] / n - mL * mL);
        smp.f[0] = mL;
        smp.f[1] = std::sqrt(var);
        smp.f[2] = sum[2] / n;
        smp.f[3] = sum[3] / n;
        smp.f[4] = sum[4] / n;
        return smp;
    }

    std::vector<Sample> box_samples(const Image<float>& lab, const std::vector<double>& grad,
                                    const std::vector<std::pair<int, int>>& pos) const {
        std::vector<Sample> out;
        out.reserve(pos.size());
        for (const auto& p : pos) out.push_back(box_sample(lab, grad, p.first, p.second));
        return out;
    }

    /// 2c. The feature distance d from a to the nearest non-neighbouring ring sample at least
    /// `exclude` pixels away; false if there is none.
    bool nearest_ring(const std::vector<Sample>& ring_s, const Sample& a, double exclude, double& d) const {
        double best = std::numeric_limits<double>::infinity();
        for (const Sample& b : ring_s) {
            if (std::abs(a.x - b.x) <= opt_.window && std::abs(a.y - b.y) <= opt_.window) continue;
            const double ex = a.x - b.x, ey = a.y - b.y;
            if (ex * ex + ey * ey < exclude * exclude) continue;
            double e = 0;
            for (int k = 0; k < kFeatures; ++k) e += (a.f[k] - b.f[k]) * (a.f[k] - b.f[k]);
            best = std::min(best, e);
        }
        if (!(best < std::numeric_limits<double>::infinity())) return false;
        d = std::sqrt(best);
        return true;
    }

    /// 2d. The nearest distances per sample of `set` (through the hook), then their mean in
    /// sample order (over the samples that have one).
    Status mean_nearest(const std::vector<Sample>& ring_s, const std::vector<Sample>& set, double exclude,
                        double& mean) const {
        std::vector<double> dist(set.size(), 0.0);
        std::vector<std::uint8_t> found(set.size(), 0);
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx_.parallel, set.size(), detail::quality_grain, [&](std::size_t, std::size_t i0, std::size_t i1) {
                for (std::size_t i = i0; i < i1; ++i) found[i] = nearest_ring(ring_s, set[i], exclude, dist[i]) ? 1 : 0;
            }));
        double sum = 0;
        std::size_t n = 0;
        for (std::size_t i = 0; i < set.size(); ++i)
            if (found[i]) {
                sum += dist[i];
                ++n;
            }
        mean = n ? sum / static_cast<double>(n) : 0.0;
        return Status();
    }

    /// 2. immersion: box features over the crop, nearest-sample distances.
    Status score_immersion(const Image<float>& lab, QualityScores& s) const {
        std::vector<double> grad;
        CAMO_DETAIL_CHECK(gradient_magnitude(lab, grad));
        const std::vector<Sample> fig_s = box_samples(lab, grad, fig_pos_), ring_s = box_samples(lab, grad, ring_pos_);
        s.figure_samples = fig_s.size();
        s.ring_samples = ring_s.size();
        CAMO_DETAIL_CHECK(mean_nearest(ring_s, fig_s, 0.0, s.texture_distance));
        CAMO_DETAIL_CHECK(mean_nearest(ring_s, ring_s, rho_, s.texture_reference));
        s.immersion = (s.texture_reference + opt_.jnd) / (std::max(s.texture_distance, s.texture_reference) + opt_.jnd);
        return Status();
    }

    /// 2e. The texture at every scale, against the background's own numbers when given.
    /// The TextureScale of level k from its measure m.
    TextureScale texture_scale(std::size_t k, const detail::TextureScales::Measure& m) const {
        TextureScale t;
        t.block = m.block;
        t.distance = detail::TextureScales::chi2(m.hist_f, m.hist_r);
        t.contrast = m.contrast_r > 0 ? m.contrast_f / m.contrast_r : 1.0;
        t.figure_blocks = m.blocks_f;
        t.ring_blocks = m.blocks_r;
        if (has_background_) {
            const detail::TextureScales::Measure& b = background_scales_[k];
            t.background_distance = detail::TextureScales::chi2(b.hist_f, b.hist_r);
            const double n = detail::TextureScales::noise(m);
            t.ratio = std::sqrt((t.distance + n) / (t.background_distance + n));
            t.background_contrast = b.contrast_r > 0 ? b.contrast_f / b.contrast_r : 1.0;
        }
        return t;
    }

    /// The side of the cells of QualityScores::smooth_share.
    int cell_side() const { return detail::smooth_cell_side(bb_); }

    /// Per cell of the figure's box (cell_side(), row-major from bb_'s corner): the mean 3x3
    /// standard deviation of L* (neighbours clamped to the image) over the cell's figure pixels,
    /// or -1 where fewer than half the cell's pixels are figure.
    std::vector<double> cell_contrasts(const ConstImageView<std::uint8_t>& rgb) const {
        const int S = cell_side(), nx = (bb_.w + S - 1) / S, ny = (bb_.h + S - 1) / S;
        const int gx0 = std::max(0, bb_.x - 1), gy0 = std::max(0, bb_.y - 1);
        const Rect grown{gx0, gy0, std::min(W_, bb_.x + bb_.w + 1) - gx0, std::min(H_, bb_.y + bb_.h + 1) - gy0};
        const std::vector<double> L = detail::TextureScales::fine_luminance(rgb, grown);
        const std::size_t GW = std::size_t(grown.w), BW = std::size_t(bb_.w);
        std::vector<double> sum(std::size_t(nx) * std::size_t(ny), 0.0);
        std::vector<std::size_t> count(sum.size(), 0);
        for (int y = 0; y < bb_.h; ++y)
            for (int x = 0; x < bb_.w; ++x) {
                if (!box_mask_[std::size_t(y) * BW + std::size_t(x)]) continue;
                const int gx = bb_.x + x - grown.x, gy = bb_.y + y - grown.y;
                double a = 0, a2 = 0;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const int u = std::min(grown.w - 1, std::max(0, gx + du));
                        const int v = std::min(grown.h - 1, std::max(0, gy + dv));
                        const double l = L[std::size_t(v) * GW + std::size_t(u)];
                        a += l;
                        a2 += l * l;
                    }
                const std::size_t c = std::size_t(y / S) * std::size_t(nx) + std::size_t(x / S);
                sum[c] += std::sqrt(std::max(0.0, a2 / 9.0 - (a / 9.0) * (a / 9.0)));
                ++count[c];
            }
        for (std::size_t c = 0; c < sum.size(); ++c)
            sum[c] = 2 * count[c] >= std::size_t(S) * std::size_t(S) ? sum[c] / double(count[c]) : -1.0;
        return sum;
    }

    /// QualityScores::smooth_share, busy_share and cells from the result's cell contrasts.
    void score_cells(const ConstImageView<std::uint8_t>& result_rgb, QualityScores& s) const {
        const std::vector<double> r = cell_contrasts(result_rgb);
        std::size_t n = 0, smooth = 0, busy = 0;
        for (std::size_t c = 0; c < r.size(); ++c) {
            if (r[c] < 0) continue;
            const double q = (r[c] + 1.0) / (background_cells_[c] + 1.0);
            ++n;
            smooth += q < 0.5;
            busy += q > 2.0;
        }
        s.cells = n;
        s.smooth_share = n > 0 ? double(smooth) / double(n) : 0.0;
        s.busy_share = n > 0 ? double(busy) / double(n) : 0.0;
    }

    void score_scales(const ConstImageView<std::uint8_t>& result_rgb, QualityScores& s) const {
        const std::vector<detail::TextureScales::Measure> ms = scales_.measure(result_rgb);
        s.scales.clear();
        s.texture_ratio = 0;
        for (std::size_t k = 0; k < ms.size(); ++k) {
            const TextureScale t = texture_scale(k, ms[k]);
            if (has_background_) s.texture_ratio = std::max(s.texture_ratio, t.ratio);
            s.scales.push_back(t);
        }
        s.multiscale_immersion = s.immersion;
        if (has_background_) {
            score_cells(result_rgb, s);
            s.background_outline = background_outline_;
            s.outline_ratio = s.outline / background_outline_;
            if (s.texture_ratio > 1) s.multiscale_immersion = std::min(s.immersion, 1.0 / s.texture_ratio);
        }
    }

    /// 3. outline: contrast across the outline vs between ring neighbours.
    void score_outline(const Image<float>& lab, QualityScores& s) const {
        const int cw = crop_.w, ch = crop_.h;
        const std::uint8_t* sets = sets_.data();
        double so = 0, sr = 0;
        std::size_t no = 0, nr = 0;
        auto pair = [&](std::size_t p, std::size_t q) {
            const bool fp = (sets[p] & kF) != 0, fq = (sets[q] & kF) != 0;
            if (fp == fq && !((sets[p] & kR) && (sets[q] & kR))) return;
            const float* a = lab.data() + p * 3;
            const float* b = lab.data() + q * 3;
            const double d0 = double(a[0]) - b[0], d1 = double(a[1]) - b[1], d2 = double(a[2]) - b[2];
            const double e = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
            if (fp != fq) {
                so += e;
                ++no;
            } else {
                sr += e;
                ++nr;
            }
        };
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x) {
                if (x + 1 < cw) pair(at(x, y), at(x + 1, y));
                if (y + 1 < ch) pair(at(x, y), at(x, y + 1));
            }
        s.outline_contrast = no ? so / static_cast<double>(no) : 0.0;
        s.ring_contrast = nr ? sr / static_cast<double>(nr) : 0.0;
        s.outline = (s.outline_contrast + opt_.jnd) / (s.ring_contrast + opt_.jnd);
    }

    /// 4. recognisability: correlation of smoothed L* inside the figure.
    Status score_recognisability(const Image<float>& lab, QualityScores& s) const {
        const Rect bb = bb_;
        const int cx0 = crop_.x, cy0 = crop_.y;
        const std::size_t BW = static_cast<std::size_t>(bb.w), BN = BW * static_cast<std::size_t>(bb.h);
        const std::vector<std::uint8_t>& m = box_mask_;
        std::vector<double> lr(BN, 0.0);
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x);
                if (m[i]) lr[i] = lab.at(bb.x + x - cx0, bb.y + y - cy0, 0);
            }
        std::vector<double> sr;
        CAMO_DETAIL_CHECK(detail::masked_gaussian(sr, lr, m, bb.w, bb.h, opt_.sigma, ctx_.parallel, &smooth_weights_));
        s.recognisability = detail::masked_pearson(sr, smooth_original_, m);
        return Status();
    }
};

namespace detail {
inline Expected<QualityScores> score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<float>& original_L, const QualityOptions& options,
                                                 const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("result_rgb", result_rgb, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("original_L", original_L, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "figure_mask", figure_mask));
    CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "original_L", original_L));
    CAMO_DETAIL_CHECK(
        detail::check_dims("result_rgb", result_rgb.width(), result_rgb.height(), 3, sizeof(double) * 4, ctx.limits));
    // QualityContext::create()'s checks of the same views pass when these do
    CAMO_DETAIL_CHECK(check(options, "options"));
    QualityContext q;
    CAMO_DETAIL_ASSIGN(q, QualityContext::create_impl(figure_mask, original_L, options, ctx));
    return q.score_impl(result_rgb, {}, {}, false);
}
}  // namespace detail

/// Scores one hidden figure (definitions in the header comment).
///  result_rgb:  the composite, 3 or 4 channels (alpha ignored).
///  figure_mask: 1 channel, same size, nonzero = the figure; not empty, not the whole image.
///  original_L:  1 channel, same size: the placed figure's own L* (e.g. to_luminance of
///               PlacedFigure::rgb); read inside the mask only, where it must be finite.
/// Scoring several results of one figure: QualityContext (the same scores).
inline Expected<QualityScores> score_figure(const ConstImageView<std::uint8_t>& result_rgb,
                                            const ConstImageView<std::uint8_t>& figure_mask,
                                            const ConstImageView<float>& original_L, const QualityOptions& options = {},
                                            const Context& ctx = {}) {
    return detail::raise(detail::score_figure_impl(result_rgb, figure_mask, original_L, options, ctx));
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_QUALITY_HPP
