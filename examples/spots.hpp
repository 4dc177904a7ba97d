// The hiding places of a hidden-object scene, shared by camo-puzzle and camo-game: each figure
// goes to the best placement of the global placement search that keeps clear of the figures
// placed before it. Not part of the library.
// SPDX-License-Identifier: MIT
#ifndef CAMO_EXAMPLES_SPOTS_HPP
#define CAMO_EXAMPLES_SPOTS_HPP

#include <camo/camo.hpp>

#include <cmath>
#include <utility>
#include <vector>

namespace camo_spots {

/// Radius of the circle around a figure's mask box (its alpha) at a scale.
inline double figure_radius(const camo::Image<std::uint8_t>& fig, double scale) {
    camo::Expected<camo::Mask> m = camo::binarize(fig.cview(), fig.channels() - 1);
    const camo::Rect b = m.ok() ? camo::mask_bbox(m->cview()) : camo::Rect{0, 0, fig.width(), fig.height()};
    return 0.5 * scale * std::sqrt(double(b.w) * b.w + double(b.h) * b.h);
}

/// The places taken so far: centre and radius of each figure placed.
using Taken = std::vector<std::pair<camo::Placement, double>>;

/// The first of `top` (best first) whose circle of radius r keeps 4 px clear of every taken one;
/// nullptr when none does.
inline const camo::PlacementScore* pick_clear(const std::vector<camo::PlacementScore>& top, double r, const Taken& taken) {
    for (const camo::PlacementScore& p : top) {
        bool clear = true;
        for (const auto& t : taken) clear = clear && std::hypot(p.at.x - t.first.x, p.at.y - t.first.y) > r + t.second + 4;
        if (clear) return &p;
    }
    return nullptr;
}

}  // namespace camo_spots

#endif  // CAMO_EXAMPLES_SPOTS_HPP
