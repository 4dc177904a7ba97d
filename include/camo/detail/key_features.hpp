// camo - the automatic key features (Options::auto_critical).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_KEY_FEATURES_HPP
#define CAMO_DETAIL_KEY_FEATURES_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/key_features.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

/// The figure's distinguishing features (Options::auto_critical): its interior segments (not
/// touching the outline) of at most 6% of its pixels whose mean L* differs from a neighbour's by
/// at least max(6, 0.4 x the largest such difference) L*, the most contrasted first, until they
/// cover a quarter of the figure, plus the segments they enclose (all of whose neighbours are
/// chosen: the core of a mouth inside its rim); grown by max(2, 3% of sqrt(area)) pixels and kept
/// inside the figure. Empty if none qualifies.
inline Mask auto_critical(const FigureLuminance& fl, const Mask& figure_mask) {
    const Segmentation& sg = fl.segmentation;
    const std::size_t n = sg.size();
    const int W = figure_mask.width(), H = figure_mask.height();
    std::size_t total = 0;
    for (const Segment& s : sg.segments) total += s.pixels;
    std::vector<double> step(n, 0.0);  // the strongest mean L* step to a neighbour
    for (const StandoutEdge& e : fl.graph.standout) {
        const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
        const double d = std::fabs(double(sg.segments[a].mean_L) - double(sg.segments[b].mean_L));
        step[a] = std::max(step[a], d);
        step[b] = std::max(step[b], d);
    }
    // segments touching the outline (or the image border) are not features
    std::vector<std::uint8_t> edge(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const Rect b = sg.segments[i].bbox;
        for (int y = b.y; y < b.bottom() && !edge[i]; ++y)
            for (int x = b.x; x < b.right(); ++x) {
                if (sg.labels.at(x, y) != std::int32_t(i)) continue;
                const bool out = x == 0 || y == 0 || x == W - 1 || y == H - 1 || !figure_mask.at(x - 1, y) ||
                                 !figure_mask.at(x + 1, y) || !figure_mask.at(x, y - 1) || !figure_mask.at(x, y + 1);
                if (out) {
                    edge[i] = 1;
                    break;
                }
            }
    }
    std::vector<double> contrast(n, 0.0);
    const double small = 0.06 * double(total);
    double top = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (edge[i] || double(sg.segments[i].pixels) > small) continue;
        contrast[i] = step[i];
        top = std::max(top, contrast[i]);
    }
    const double need = std::max(6.0, 0.4 * top);
    std::vector<std::size_t> pick;
    for (std::size_t i = 0; i < n; ++i)
        if (contrast[i] >= need && sg.segments[i].pixels > 0) pick.push_back(i);
    std::stable_sort(pick.begin(), pick.end(), [&](std::size_t a, std::size_t b) { return contrast[a] > contrast[b]; });
    std::vector<std::uint8_t> chosen(n, 0);
    std::size_t covered = 0;
    Rect box;
    for (std::size_t i : pick) {
        if (double(covered) >= 0.25 * double(total)) break;
        chosen[i] = 1;
        const Rect b = sg.segments[i].bbox;
        if (covered == 0) {
            box = b;
        } else {
            const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
            box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
        }
        covered += sg.segments[i].pixels;
    }
    if (covered == 0) return Mask();
    // the interior segments all of whose neighbours are chosen
    for (bool grew = true; grew;) {
        grew = false;
        std::vector<int> open(n, 0), any(n, 0);
        for (const StandoutEdge& e : fl.graph.standout) {
            const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
            any[a] = any[b] = 1;
            if (!chosen[b]) open[a] = 1;
            if (!chosen[a]) open[b] = 1;
        }
        for (std::size_t i = 0; i < n; ++i)
            if (!chosen[i] && !edge[i] && any[i] && !open[i] && double(sg.segments[i].pixels) <= small) {
                chosen[i] = 1;
                grew = true;
                const Rect b = sg.segments[i].bbox;
                const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
                box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
            }
    }
    Mask crit = image_like<std::uint8_t>(figure_mask, 1, 0);
    const int g = std::max(2, static_cast<int>(std::lround(0.03 * std::sqrt(double(total)))));
    for (int y = box.y; y < box.bottom(); ++y)
        for (int x = box.x; x < box.right(); ++x) {
            const std::int32_t id = sg.labels.at(x, y);
            if (id < 0 || !chosen[std::size_t(id)]) continue;
            for (int v = std::max(0, y - g); v <= std::min(H - 1, y + g); ++v)
                for (int u = std::max(0, x - g); u <= std::min(W - 1, x + g); ++u)
                    if (figure_mask.at(u, v)) crit.at(u, v) = 255;
        }
    return crit;
}

}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_KEY_FEATURES_HPP
