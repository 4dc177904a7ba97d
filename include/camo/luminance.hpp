// camo - the luminance assignment stage of one figure (paper section 4, first half):
// segment the placed figure, build its luminance graph against the background segments, and
// pick new luminances from the background's by alpha-beta swap on equation (3).
// SPDX-License-Identifier: MIT
#ifndef CAMO_LUMINANCE_HPP
#define CAMO_LUMINANCE_HPP

#include "draw.hpp"
#include "geometry.hpp"
#include "graph.hpp"
#include "labeling.hpp"
#include "sample.hpp"
#include "segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

CAMO_NAMESPACE_BEGIN

struct LuminanceOptions {
    double lambda = 0.6;         ///< immersion weight of equation (3), in [0, 1]
    GraphOptions graph;          ///< k nearest background segments, sigma
    SegmentOptions segmentation; ///< how the figure is quantized and segmented
    int max_sweeps = 100;        ///< alpha-beta swap sweeps at most
    double low_contrast = 12.0;  ///< L* spread (5th..95th percentile) below which a warning is due
    ProgressFn progress;
};

struct FigureLuminance {
    Segmentation segmentation;   ///< the figure's segments (background frame)
    LuminanceGraph graph;
    LabelingResult labeling;
    std::vector<float> assigned; ///< l'_i per figure segment (values from graph.labels)
    EnergyTerms energy_original; ///< at l' = l^F (the figure's own luminances)
    EnergyTerms energy_initial;  ///< at the swap's starting point
    EnergyTerms energy_final;
    std::size_t background_segments_used = 0;  ///< distinct background segments on immersion edges
    double contrast = 0;         ///< L* spread of the figure (5th..95th percentile)
    bool low_contrast = false;
};

/// Runs the stage for one figure whose L* (background frame) and mask are given, against the
/// background segmentation (cropped by all figures).
inline Expected<FigureLuminance> assign_luminance(const ConstImageView<float>& figure_L,
                                                  const ConstImageView<std::uint8_t>& figure_mask,
                                                  const Segmentation& background, const LuminanceOptions& o) {
    CAMO_TRY(detail::check_range("lambda", o.lambda, 0.0, 1.0));
    if (o.max_sweeps < 1)
        return detail::raise(detail::error(Errc::invalid_argument, "max_sweeps = ", o.max_sweeps, " is not allowed: must be at least 1"));
    FigureLuminance r;
    CAMO_TRY_ASSIGN(r.segmentation, segment(figure_L, figure_mask, o.segmentation));
    CAMO_TRY_ASSIGN(r.graph, build_luminance_graph(r.segmentation, background, o.graph));
    LabelingProblem p;
    CAMO_TRY_ASSIGN(p, to_labeling_problem(r.graph, o.lambda));
    SwapOptions so;
    so.max_sweeps = o.max_sweeps;
    so.progress = o.progress;
    CAMO_TRY_ASSIGN(r.labeling, alpha_beta_swap(p, so));
    r.assigned.resize(r.labeling.label.size());
    for (std::size_t i = 0; i < r.assigned.size(); ++i) r.assigned[i] = r.graph.labels[std::size_t(r.labeling.label[i])];
    std::vector<float> init(r.assigned.size());
    const std::vector<int> x0 = detail::unary_argmin(p);
    for (std::size_t i = 0; i < init.size(); ++i) init[i] = r.graph.labels[std::size_t(x0[i])];
    CAMO_TRY_ASSIGN(r.energy_original, luminance_energy(r.graph, r.graph.figure_values, o.lambda));
    CAMO_TRY_ASSIGN(r.energy_initial, luminance_energy(r.graph, init, o.lambda));
    CAMO_TRY_ASSIGN(r.energy_final, luminance_energy(r.graph, r.assigned, o.lambda));
    std::vector<int> used;
    for (const ImmersionEdge& e : r.graph.immersion) used.push_back(e.b);
    std::sort(used.begin(), used.end());
    r.background_segments_used = std::size_t(std::unique(used.begin(), used.end()) - used.begin());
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

/// The luminance graph drawn over the background like the paper's Figure 5: figure segments
/// (blue nodes) over their quantized grey map, background segments (green nodes), immersion
/// edges in orange and standout edges in light blue, thickness by relative weight.
inline Image<std::uint8_t> draw_luminance_graph(const ConstImageView<std::uint8_t>& background, const FigureLuminance& fl,
                                                const Segmentation& bg_seg) {
    const int W = background.width(), H = background.height();
    Image<std::uint8_t> out(W, H, 3);
    const int bc = background.channels();
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t id = fl.segmentation.labels.at(x, y);
            std::uint8_t* d = out.px(x, y);
            if (id >= 0) {
                const std::uint8_t v = to_u8(fl.segmentation.segments[std::size_t(id)].value * 2.55f);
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
        draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (wi > 0 ? e.weight / wi : 0), Rgb{255, 150, 30}, 0.85f);
    }
    for (const StandoutEdge& e : fl.graph.standout) {
        const Vec2 a = cf[std::size_t(e.i)], b = cf[std::size_t(e.j)];
        draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (ws > 0 ? e.weight / ws : 0), Rgb{120, 200, 255}, 0.9f);
    }
    std::vector<std::uint8_t> used(bg_seg.size(), 0);
    for (const ImmersionEdge& e : fl.graph.immersion) used[std::size_t(e.b)] = 1;
    for (std::size_t i = 0; i < cb.size(); ++i)
        if (used[i]) fill_disc(v, cb[i].x, cb[i].y, 2.5, Rgb{40, 200, 60});
    for (const Vec2& c : cf) fill_disc(v, c.x, c.y, 2.5, Rgb{40, 80, 255});
    return out;
}

CAMO_NAMESPACE_END

#endif  // CAMO_LUMINANCE_HPP
