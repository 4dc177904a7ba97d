// camo - the luminance assignment stage of one figure (paper section 4, first half):
// segment the placed figure, build its luminance graph against the background segments, and
// pick new luminances from the background's by alpha-beta swap on equation (3).
// SPDX-License-Identifier: MIT
#ifndef CAMO_LUMINANCE_HPP
#define CAMO_LUMINANCE_HPP

#include "detail/draw.hpp"
#include "detail/geometry.hpp"
#include "detail/graph.hpp"
#include "detail/labeling.hpp"
#include "detail/bilinear.hpp"
#include "segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct LuminanceOptions {
    /// Immersion weight of equation (3), in [0, 1]. With `balanced` it is a balance t instead
    /// and the paper's lambda is derived per figure (see balanced_lambda()).
    double lambda = 0.6;
    /// Equation (3)'s two sums have very different scales: w_I carries background segment areas,
    /// w_S figure segment areas, so E_S is typically 100 times smaller and any lambda above
    /// ~0.05 means pure immersion. Balanced mode maps a balance t to
    ///   lambda = t Z_S / (t Z_S + (1 - t) Z_I),   Z_I = sum of w_I, Z_S = sum of w_S,
    /// which makes t = 0.5 weigh both terms' mean squared luminance errors equally.
    bool balanced = false;
    /// Local areas: a(q_B) in w_I counts only the part of q_B within local_area_radius sigmas
    /// of the figure's bounding box, instead of the whole segment (the paper). Without it a
    /// huge segment such as the sky, 1 sigma away, outweighs the cliff the figure sits on.
    bool local_area = false;
    double local_area_radius = 3.0;
    /// Contrast stretch: the figure's levels (fitted to its own histogram) take the background's
    /// level values of the same rank as l^F, so the standout term keeps the figure's luminance
    /// layout at the background's contrast. Without it a dark, low-contrast figure (a tabby cat
    /// on a dark photo) has level differences of 2-4 L*, which no standout weight can keep
    /// against immersion: the figure vanishes completely (the paper's Figure 12 limitation).
    bool stretch = false;
    /// Local labels: only background luminances that cover at least 3% of the figure's
    /// surroundings (local_area_radius sigmas around its box) are offered, so a figure on a
    /// mountain is not dressed in the sky's texture. The paper offers every background level.
    bool local_labels = false;
    GraphOptions graph;           ///< k nearest background segments, sigma
    SegmentOptions segmentation;  ///< how the figure is quantized and segmented
    int max_sweeps = 100;         ///< alpha-beta swap sweeps at most
    double low_contrast = 12.0;   ///< L* spread (5th..95th percentile) below which a warning is due
};

namespace detail {

/// The rules solve_luminance() reads: lambda in [0, 1], max_sweeps >= 1.
inline Status check_luminance_solve_rules(const LuminanceOptions& o) {
    CAMO_DETAIL_CHECK(check_range("lambda", o.lambda, 0.0, 1.0));
    if (o.max_sweeps < 1)
        return error(Errc::invalid_argument, "max_sweeps = ", o.max_sweeps, " is not allowed: must be at least 1");
    return Status();
}

inline Status check_luminance_rules(const LuminanceOptions& o) {
    CAMO_DETAIL_CHECK(check_luminance_solve_rules(o));
    CAMO_DETAIL_CHECK(check_range("local_area_radius", o.local_area_radius, 0.0, 1000.0));
    CAMO_DETAIL_CHECK(check_range("graph.sigma_fraction", o.graph.sigma_fraction, 1e-6, 100.0));
    return Status();
}

}  // namespace detail

/// Checks the rules of LuminanceOptions that prepare_luminance() checks before its inputs
/// (lambda in [0, 1], max_sweeps >= 1, local_area_radius in [0, 1000], graph.sigma_fraction in
/// [1e-6, 100]; the other graph and segmentation rules are checked by their stages), returning
/// the error (never raising), with the fields named "prefix.field" for a non-empty prefix.
inline Status check(const LuminanceOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_luminance_rules(o));
}

struct FigureLuminance {
    Segmentation segmentation;  ///< the figure's segments (background frame)
    LuminanceGraph graph;
    LabelingResult labeling;
    std::vector<float> assigned;  ///< l'_i per figure segment (values from graph.labels)
    EnergyTerms energy_original;  ///< at l' = l^F (the figure's own luminances)
    EnergyTerms energy_initial;   ///< at the swap's starting point
    EnergyTerms energy_final;
    std::size_t background_segments_used = 0;  ///< distinct background segments on immersion edges
    double lambda = 0;                         ///< the lambda of equation (3) that was used
    double contrast = 0;                       ///< L* spread of the figure (5th..95th percentile)
    bool low_contrast = false;
};

/// The lambda of equation (3) that weighs the two terms' mean errors as t : (1 - t).
inline double balanced_lambda(const LuminanceGraph& g, double t) {
    double zi = 0, zs = 0;
    for (const ImmersionEdge& e : g.immersion) zi += e.weight;
    for (const StandoutEdge& e : g.standout) zs += e.weight;
    if (!(zi > 0) || !(zs > 0)) return t;
    const double num = t * zs, den = t * zs + (1.0 - t) * zi;
    return den > 0 ? num / den : t;
}

namespace detail {
/// The bounding box of the figure's non-empty segments (empty when there is none).
inline Rect figure_box(const Segmentation& figure) {
    Rect fb;
    bool first = true;
    for (const Segment& sg : figure.segments) {
        if (sg.pixels == 0) continue;
        if (first) {
            fb = sg.bbox;
            first = false;
            continue;
        }
        const int x0 = std::min(fb.x, sg.bbox.x), y0 = std::min(fb.y, sg.bbox.y);
        const int x1 = std::max(fb.right(), sg.bbox.right()), y1 = std::max(fb.bottom(), sg.bbox.bottom());
        fb = Rect{x0, y0, x1 - x0, y1 - y0};
    }
    return fb;
}
}  // namespace detail

/// Pixel counts of each background segment within `radius` sigmas of the figure's bounding box.
inline std::vector<std::size_t> local_counts(const LuminanceGraph& g, const Segmentation& figure,
                                             const Segmentation& background, double radius) {
    std::vector<std::size_t> count(background.size(), 0);
    const Rect fb = detail::figure_box(figure);
    if (fb.empty() || background.labels.empty()) return count;
    const int W = background.labels.width(), H = background.labels.height();
    const int R = static_cast<int>(std::ceil(radius * g.sigma));
    const int x0 = std::max(0, fb.x - R), y0 = std::max(0, fb.y - R);
    const int x1 = std::min(W, fb.right() + R), y1 = std::min(H, fb.bottom() + R);
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const std::int32_t id = background.labels.at(x, y);
            if (id >= 0) ++count[std::size_t(id)];
        }
    return count;
}

namespace detail {

/// What textured labels (Options::textured_labels) read of each label l near the figure:
/// texture[l] = the mean over the background pixels of its segments within `radius` sigmas of the
/// figure's box of |L* - the mean of its 3 x 3|; footprint[l] = the share of the pixels under the
/// figure whose background L* falls in l's level; `under` = the mean |L* - the mean of its 3 x 3|
/// over the pixels under the figure.
struct LabelTextures {
    std::vector<double> texture, footprint;
    double under = 0;
};

inline LabelTextures label_textures(const LuminanceGraph& g, const Segmentation& figure, const Segmentation& background,
                                    const ConstImageView<float>& bg_L, const ConstImageView<std::uint8_t>& mask,
                                    double radius) {
    LabelTextures t;
    const std::size_t L = g.labels.size();
    t.texture.assign(L, 0.0);
    t.footprint.assign(L, 0.0);
    const Rect fb = figure_box(figure);
    if (fb.empty() || background.labels.empty() || L == 0) return t;
    auto label_of_value = [&](float v) {  // L when no label has this value
        return std::size_t(std::find(g.labels.begin(), g.labels.end(), v) - g.labels.begin());
    };
    // the label of every background segment and of every quantization level, looked up once
    std::vector<std::size_t> of_segment(background.size()), of_level(background.quant.values.size());
    for (std::size_t b = 0; b < background.size(); ++b) of_segment[b] = label_of_value(background.segments[b].value);
    for (std::size_t q = 0; q < of_level.size(); ++q) of_level[q] = label_of_value(background.quant.values[q]);
    const int W = bg_L.width(), H = bg_L.height();
    const int R = static_cast<int>(std::ceil(radius * g.sigma));
    const int x0 = std::max(1, fb.x - R), y0 = std::max(1, fb.y - R);
    const int x1 = std::min(W - 1, fb.right() + R), y1 = std::min(H - 1, fb.bottom() + R);
    std::vector<double> sum(L, 0.0), cnt(L, 0.0), foot(L, 0.0);
    double su = 0, nu = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            double m = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) m += double(bg_L.at(x + dx, y + dy));
            const double d = std::fabs(double(bg_L.at(x, y)) - m / 9.0);
            if (mask.at(x, y)) {
                su += d;
                nu += 1;
                const std::size_t l = of_level[std::size_t(background.quant.level_of(bg_L.at(x, y)))];
                if (l < L) foot[l] += 1;
            }
            const std::int32_t id = background.labels.at(x, y);
            if (id < 0) continue;
            const std::size_t l = of_segment[std::size_t(id)];
            if (l < L) {
                sum[l] += d;
                cnt[l] += 1;
            }
        }
    for (std::size_t l = 0; l < L; ++l) {
        t.texture[l] = cnt[l] > 0 ? sum[l] / cnt[l] : 0.0;
        t.footprint[l] = nu > 0 ? foot[l] / nu : 0.0;
    }
    t.under = nu > 0 ? su / nu : 0.0;
    return t;
}

/// Textured labels: drops the labels that are smooth near the figure (texture below
/// kSmoothLabel of the texture under it) and absent from its footprint (less than
/// kForeignLabel of it), keeping at least two labels.
inline constexpr double kSmoothLabel = 0.4, kForeignLabel = 0.02;
inline void keep_textured_labels(LuminanceGraph& g, const LabelTextures& t) {
    std::vector<float> kept;
    for (std::size_t l = 0; l < g.labels.size(); ++l)
        if (t.texture[l] >= kSmoothLabel * t.under || t.footprint[l] >= kForeignLabel) kept.push_back(g.labels[l]);
    if (kept.size() >= 2) g.labels = kept;
}

}  // namespace detail

/// Recomputes the immersion weights with local areas: a(q_B) becomes the share of the image
/// covered by q_B near the figure (local_counts). b(f, q_B) and the distances are unchanged, so
/// w_I = b * a_local if touching, a_local * exp(-d / sigma) otherwise.
inline void localise_areas(LuminanceGraph& g, const Segmentation& background, const std::vector<std::size_t>& count) {
    if (background.labels.empty()) return;
    const double total = double(background.labels.width()) * double(background.labels.height());
    for (ImmersionEdge& e : g.immersion) {
        const Segment& sb = background.segments[std::size_t(e.b)];
        const double a_paper = sb.area, a_local = double(count[std::size_t(e.b)]) / total;
        e.weight = a_paper > 0 ? e.weight * (a_local / a_paper) : 0.0;
    }
}

namespace detail {

/// The engine of prepare_luminance(): checks its arguments, returns its error (never raises).
/// With background_L (the background's L*, its size), textured labels (keep_textured_labels)
/// after the local labels.
inline Expected<FigureLuminance> prepare_luminance_impl(const ConstImageView<float>& figure_L,
                                                        const ConstImageView<std::uint8_t>& figure_mask,
                                                        const Segmentation& background, const LuminanceOptions& o,
                                                        const Context& ctx,
                                                        const ConstImageView<float>* background_L = nullptr) {
    CAMO_DETAIL_CHECK(check(o));
    CAMO_DETAIL_CHECK(check_view("figure_L", figure_L, 1u << 1));
    CAMO_DETAIL_CHECK(check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("figure_L", figure_L, "figure_mask", figure_mask));
    // segment()'s own checks that the ones above do not cover (segment_impl() assumes them)
    CAMO_DETAIL_CHECK(check_dims("L", figure_L.width(), figure_L.height(), 1, sizeof(std::int32_t) * 4, ctx.limits));
    CAMO_DETAIL_CHECK(check_levels(o.segmentation.levels));
    CAMO_DETAIL_CHECK(check(o.segmentation));
    FigureLuminance r;
    CAMO_DETAIL_ASSIGN(r.segmentation, segment_impl(figure_L, figure_mask, o.segmentation, nullptr, ctx));
    CAMO_DETAIL_ASSIGN(r.graph, build_luminance_graph_impl(r.segmentation, background, o.graph));
    if (o.local_area || o.local_labels) {
        const std::vector<std::size_t> count = local_counts(r.graph, r.segmentation, background, o.local_area_radius);
        if (o.local_area) localise_areas(r.graph, background, count);
        if (o.local_labels) {
            // keep the luminances that cover at least 3% of the figure's surroundings
            std::size_t total = 0;
            for (std::size_t c : count) total += c;
            std::vector<double> share(r.graph.labels.size(), 0.0);
            for (std::size_t b = 0; b < count.size(); ++b) {
                const float v = background.segments[b].value;
                for (std::size_t l = 0; l < r.graph.labels.size(); ++l)
                    if (r.graph.labels[l] == v) share[l] += total ? double(count[b]) / double(total) : 0.0;
            }
            std::vector<float> kept;
            for (std::size_t l = 0; l < share.size(); ++l)
                if (share[l] >= 0.03) kept.push_back(r.graph.labels[l]);
            if (!kept.empty()) r.graph.labels = kept;
        }
    }
    if (background_L && background_L->width() == figure_mask.width() && background_L->height() == figure_mask.height())
        keep_textured_labels(r.graph, label_textures(r.graph, r.segmentation, background, *background_L, figure_mask,
                                                     o.local_area_radius));
    if (o.stretch && !r.graph.labels.empty()) {
        const int m = r.segmentation.quant.levels(), L = static_cast<int>(r.graph.labels.size());
        for (std::size_t i = 0; i < r.graph.figure_values.size(); ++i) {
            const int lev = r.segmentation.segments[i].level;
            const int k = m > 1 ? static_cast<int>(std::lround(double(lev) * double(L - 1) / double(m - 1))) : L / 2;
            r.graph.figure_values[i] = r.graph.labels[std::size_t(std::min(std::max(k, 0), L - 1))];
        }
    }
    // contrast: 5th..95th percentile of L* inside the mask (histogram of 0.1 L* bins)
    std::vector<std::size_t> hist(1001, 0);
    std::size_t n = 0;
    for (int y = 0; y < figure_L.height(); ++y)
        for (int x = 0; x < figure_L.width(); ++x)
            if (figure_mask.at(x, y)) {
                const float v = std::min(100.0f, std::max(0.0f, figure_L.at(x, y)));
                ++hist[std::size_t(v * 10.0f + 0.5f)];
                ++n;
            }
    std::size_t acc = 0;
    int p5 = -1, p95 = -1;
    for (int b = 0; b <= 1000; ++b) {
        acc += hist[std::size_t(b)];
        if (p5 < 0 && double(acc) >= 0.05 * double(n)) p5 = b;
        if (p95 < 0 && double(acc) >= 0.95 * double(n)) p95 = b;
    }
    r.contrast = (p95 - p5) / 10.0;
    r.low_contrast = r.contrast < o.low_contrast || r.segmentation.size() < 2;
    return r;
}

/// The engine of solve_luminance(): checks its options, returns its error (never raises).
inline Status solve_luminance_impl(FigureLuminance& r, const LuminanceOptions& o, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_luminance_solve_rules(o));
    r.lambda = o.balanced ? balanced_lambda(r.graph, o.lambda) : o.lambda;
    LabelingProblem p;
    CAMO_DETAIL_ASSIGN(p, to_labeling_problem_impl(r.graph, r.lambda));
    SwapOptions so;
    so.max_sweeps = o.max_sweeps;
    // alpha_beta_swap()'s own checks (alpha_beta_swap_impl() assumes them; `r` may come from a caller)
    CAMO_DETAIL_CHECK(validate(p));
    CAMO_DETAIL_CHECK(check(so));
    CAMO_DETAIL_ASSIGN(r.labeling, alpha_beta_swap_impl(p, so, ctx));
    r.assigned.resize(r.labeling.label.size());
    for (std::size_t i = 0; i < r.assigned.size(); ++i)
        r.assigned[i] = r.graph.labels[std::size_t(r.labeling.label[i])];
    std::vector<float> init(r.assigned.size());
    const std::vector<int> x0 = unary_argmin(p);
    for (std::size_t i = 0; i < init.size(); ++i) init[i] = r.graph.labels[std::size_t(x0[i])];
    CAMO_DETAIL_ASSIGN(r.energy_original, luminance_energy_impl(r.graph, r.graph.figure_values, r.lambda));
    CAMO_DETAIL_ASSIGN(r.energy_initial, luminance_energy_impl(r.graph, init, r.lambda));
    CAMO_DETAIL_ASSIGN(r.energy_final, luminance_energy_impl(r.graph, r.assigned, r.lambda));
    std::vector<int> used;
    for (const ImmersionEdge& e : r.graph.immersion) used.push_back(e.b);
    std::sort(used.begin(), used.end());
    r.background_segments_used = std::size_t(std::unique(used.begin(), used.end()) - used.begin());
    return Status();
}

/// The engine of assign_luminance(): prepare_luminance_impl() then solve_luminance_impl().
inline Expected<FigureLuminance> assign_luminance_impl(const ConstImageView<float>& figure_L,
                                                       const ConstImageView<std::uint8_t>& figure_mask,
                                                       const Segmentation& background, const LuminanceOptions& o,
                                                       const Context& ctx) {
    FigureLuminance r;
    CAMO_DETAIL_ASSIGN(r, prepare_luminance_impl(figure_L, figure_mask, background, o, ctx));
    CAMO_DETAIL_CHECK(solve_luminance_impl(r, o, ctx));
    return r;
}

}  // namespace detail

/// The part of the stage that does not depend on lambda: segments the figure whose L*
/// (background frame) and mask are given, builds its luminance graph against the background
/// segmentation (cropped by all figures), applies local areas, local labels and the contrast
/// stretch, and measures the figure's contrast. solve_luminance() finishes the stage.
/// ctx.limits bound the figure's size; ctx.parallel runs its segmentation's row loops.
inline Expected<FigureLuminance> prepare_luminance(const ConstImageView<float>& figure_L,
                                                   const ConstImageView<std::uint8_t>& figure_mask,
                                                   const Segmentation& background, const LuminanceOptions& o,
                                                   const Context& ctx = {}) {
    return detail::raise(detail::prepare_luminance_impl(figure_L, figure_mask, background, o, ctx));
}

/// The lambda-dependent part: equation (3)'s lambda (balanced or given), the alpha-beta swap,
/// the assigned luminances and the energies. `r` comes from prepare_luminance() with the same
/// graph options; only lambda, balanced and max_sweeps of `o` are read. ctx.progress (optional)
/// is called before every sweep of the swap and can cancel.
inline Status solve_luminance(FigureLuminance& r, const LuminanceOptions& o, const Context& ctx = {}) {
    return detail::raise(detail::solve_luminance_impl(r, o, ctx));
}

/// Runs the stage for one figure: prepare_luminance() then solve_luminance().
inline Expected<FigureLuminance> assign_luminance(const ConstImageView<float>& figure_L,
                                                  const ConstImageView<std::uint8_t>& figure_mask,
                                                  const Segmentation& background, const LuminanceOptions& o,
                                                  const Context& ctx = {}) {
    return detail::raise(detail::assign_luminance_impl(figure_L, figure_mask, background, o, ctx));
}

/// The luminance graph drawn over the background like the paper's Figure 5: figure segments
/// (blue nodes) over their quantized grey map, background segments (green nodes), immersion
/// edges in orange and standout edges in light blue, thickness by relative weight.
inline Image<std::uint8_t> draw_luminance_graph(const ConstImageView<std::uint8_t>& background,
                                                const FigureLuminance& fl, const Segmentation& bg_seg) {
    const int W = background.width(), H = background.height();
    // (the figure's label map has the background's size and 4 bytes a pixel)
    Image<std::uint8_t> out = detail::image_like<std::uint8_t>(fl.segmentation.labels, 3);
    const int bc = background.channels();
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t id = fl.segmentation.labels.at(x, y);
            std::uint8_t* d = out.px(x, y);
            if (id >= 0) {
                const std::uint8_t v = detail::to_u8(fl.segmentation.segments[std::size_t(id)].value * 2.55f);
                d[0] = d[1] = d[2] = v;
            } else {
                const std::uint8_t* s = background.px(x, y);
                for (int c = 0; c < 3; ++c) d[c] = static_cast<std::uint8_t>(s[bc >= 3 ? c : 0] / 2);
            }
        }
    auto centroids = [](const Segmentation& s) {
        std::vector<Vec2> c(s.size(), Vec2(0, 0));
        std::vector<double> n(s.size(), 0);
        for (int y = 0; y < s.labels.height(); ++y)
            for (int x = 0; x < s.labels.width(); ++x) {
                const std::int32_t id = s.labels.at(x, y);
                if (id < 0) continue;
                c[std::size_t(id)] = c[std::size_t(id)] + Vec2(x + 0.5, y + 0.5);
                n[std::size_t(id)] += 1;
            }
        for (std::size_t i = 0; i < c.size(); ++i)
            if (n[i] > 0) c[i] = c[i] * (1.0 / n[i]);
        return c;
    };
    const std::vector<Vec2> cf = centroids(fl.segmentation), cb = centroids(bg_seg);
    double wi = 0, ws = 0;
    for (const ImmersionEdge& e : fl.graph.immersion) wi = std::max(wi, e.weight);
    for (const StandoutEdge& e : fl.graph.standout) ws = std::max(ws, e.weight);
    ImageView<std::uint8_t> v = out.view();
    for (const ImmersionEdge& e : fl.graph.immersion) {
        const Vec2 a = cf[std::size_t(e.f)], b = cb[std::size_t(e.b)];
        detail::draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (wi > 0 ? e.weight / wi : 0), Rgb{255, 150, 30}, 0.85f);
    }
    for (const StandoutEdge& e : fl.graph.standout) {
        const Vec2 a = cf[std::size_t(e.i)], b = cf[std::size_t(e.j)];
        detail::draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (ws > 0 ? e.weight / ws : 0), Rgb{120, 200, 255}, 0.9f);
    }
    std::vector<std::uint8_t> used(bg_seg.size(), 0);
    for (const ImmersionEdge& e : fl.graph.immersion) used[std::size_t(e.b)] = 1;
    for (std::size_t i = 0; i < cb.size(); ++i)
        if (used[i]) detail::fill_disc(v, cb[i].x, cb[i].y, 2.5, Rgb{40, 200, 60});
    for (const Vec2& c : cf) detail::fill_disc(v, c.x, c.y, 2.5, Rgb{40, 80, 255});
    return out;
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_LUMINANCE_HPP
