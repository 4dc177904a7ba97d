// camo - graph: the luminance graph of the paper (Figure 5, equations 1-3).
// SPDX-License-Identifier: MIT
//
// Nodes are the figure segments Q_F (values l_i^F, to be replaced) and the background segments
// Q_B (values l_j^B, fixed). Standout edges join figure segments that share a boundary; immersion
// edges join each figure segment to its k nearest background segments by closest Euclidean
// distance. With b(q_i, q_j) the shared boundary length over the boundary length of q_i
// (boundary_stats) and a(q) the segment area over the image area:
//   w_I(f, b) = b(f, b) a(b)              if f and b share a boundary,
//             = a(b) exp(-d(f, b) / sigma) otherwise,  sigma = sigma_fraction * bbox diagonal of F;
//   w_S(i, j) = (b(i, j) a(i) + b(j, i) a(j)) / 2;
//   E_I = sum w_I (l'_f - l_b)^2,  E_S = sum w_S ((l'_i - l'_j) - (l_i - l_j))^2,
//   E = lambda E_I + (1 - lambda) E_S.
#ifndef CAMO_DETAIL_GRAPH_HPP
#define CAMO_DETAIL_GRAPH_HPP

#include "distance.hpp"
#include "../error.hpp"
#include "labeling.hpp"
#include "../segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct GraphOptions {
    int k = 6;                    ///< immersion edges per figure segment (nearest background segments)
    double sigma_fraction = 0.1;  ///< sigma = fraction * diagonal of the figure's bounding box
};

struct ImmersionEdge {
    int f = 0;              ///< figure segment
    int b = 0;              ///< background segment
    double distance = 0;    ///< closest Euclidean distance d(f, b) (1 when touching)
    bool touching = false;  ///< f and b share a boundary
    double weight = 0;      ///< w_I
};

struct StandoutEdge {
    int i = 0, j = 0;   ///< figure segments, i < j
    double weight = 0;  ///< w_S
};

struct LuminanceGraph {
    std::vector<float> figure_values;      ///< l_i^F (Segment::value of the figure segments)
    std::vector<float> background_values;  ///< l_j^B (Segment::value of the background segments)
    /// Grouped by figure segment (ascending); within a group nearest first.
    std::vector<ImmersionEdge> immersion;
    std::vector<StandoutEdge> standout;  ///< ascending (i, j)
    double sigma = 0;
    std::vector<float> labels;  ///< distinct background luminances L_B, ascending
};

namespace detail {

inline Status check_graph_rules(const GraphOptions& o) {
    if (o.k < 1) return error(Errc::invalid_argument, "k = ", o.k, " is not allowed: must be at least 1");
    if (!std::isfinite(o.sigma_fraction) || !(o.sigma_fraction > 0))
        return error(Errc::invalid_argument, "sigma_fraction = ", num(o.sigma_fraction),
                     " is not allowed: must be a finite number > 0");
    return Status();
}

}  // namespace detail

/// Checks every rule of GraphOptions (k >= 1, sigma_fraction a finite number > 0; returns the
/// error, never raises), naming the fields "prefix.field" for a non-empty prefix.
inline Status check(const GraphOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_graph_rules(o));
}

namespace detail {

/// The engine of build_luminance_graph(): checks its arguments, returns its error (never raises).
inline Expected<LuminanceGraph> build_luminance_graph_impl(const Segmentation& figure, const Segmentation& background,
                                                           const GraphOptions& options) {
    CAMO_DETAIL_CHECK(check_segmentation("figure", figure));
    CAMO_DETAIL_CHECK(check_segmentation("background", background));
    CAMO_DETAIL_CHECK(
        check_same_size("figure labels", figure.labels.cview(), "background labels", background.labels.cview()));
    CAMO_DETAIL_CHECK(check(options));
    CAMO_DETAIL_ASSIGN(const BoundaryStats stats, boundary_stats(figure, background));
    CAMO_DETAIL_ASSIGN(const auto nearest, detail::nearest_segments_impl(figure, background, options.k));

    LuminanceGraph g;
    const std::size_t nf = figure.segments.size(), nb = background.segments.size();
    g.figure_values.resize(nf);
    g.background_values.resize(nb);
    for (std::size_t i = 0; i < nf; ++i) g.figure_values[i] = figure.segments[i].value;
    for (std::size_t j = 0; j < nb; ++j) g.background_values[j] = background.segments[j].value;
    g.labels = g.background_values;
    std::sort(g.labels.begin(), g.labels.end());
    g.labels.erase(std::unique(g.labels.begin(), g.labels.end()), g.labels.end());

    // sigma from the bounding box of all figure pixels.
    {
        const Rect r = detail::label_rect(figure);
        int x0 = r.right(), x1 = r.x - 1, y0 = r.bottom(), y1 = r.y - 1;
        for (int y = r.y; y < r.bottom(); ++y) {
            const std::int32_t* row = figure.labels.row(y);
            for (int x = r.x; x < r.right(); ++x)
                if (row[x] >= 0) {
                    x0 = std::min(x0, x);
                    x1 = std::max(x1, x);
                    y0 = std::min(y0, y);
                    y1 = std::max(y1, y);
                }
        }
        const double bw = x1 >= x0 ? x1 - x0 + 1 : 0, bh = y1 >= y0 ? y1 - y0 + 1 : 0;
        g.sigma = options.sigma_fraction * std::sqrt(bw * bw + bh * bh);
        if (!(g.sigma > 0)) return error(Errc::empty_input, "figure has no labelled pixel");
    }

    // Immersion edges: touching background segments plus the k nearest, ranked by
    // (distance, longer shared boundary, id), first k kept.
    struct Cand {
        std::int64_t d2;
        double shared;
        int id;
        double fraction;
    };
    std::vector<Cand> cand;
    const std::size_t k = static_cast<std::size_t>(options.k);
    for (std::size_t i = 0; i < nf; ++i) {
        cand.clear();
        const SegmentContacts& sc = stats.segments[i];
        for (const Contact& c : sc.background) cand.push_back(Cand{1, c.length, c.id, c.fraction});
        for (const SegmentDistance& n : nearest[i]) {
            auto it = std::find_if(cand.begin(), cand.end(), [&](const Cand& c) { return c.id == n.id; });
            if (it != cand.end())
                it->d2 = n.distance_sq;
            else
                cand.push_back(Cand{n.distance_sq, 0.0, n.id, 0.0});
        }
        std::sort(cand.begin(), cand.end(), [](const Cand& a, const Cand& b) {
            if (a.d2 != b.d2) return a.d2 < b.d2;
            if (a.shared != b.shared) return a.shared > b.shared;
            return a.id < b.id;
        });
        if (cand.size() > k) cand.resize(k);
        for (const Cand& c : cand) {
            ImmersionEdge e;
            e.f = static_cast<int>(i);
            e.b = c.id;
            e.distance = std::sqrt(static_cast<double>(c.d2));
            e.touching = c.shared > 0;
            const double a = background.segments[static_cast<std::size_t>(c.id)].area;
            e.weight = e.touching ? c.fraction * a : a * std::exp(-e.distance / g.sigma);
            g.immersion.push_back(e);
        }
    }

    // Standout edges between touching figure segments.
    for (std::size_t i = 0; i < nf; ++i) {
        for (const Contact& c : stats.segments[i].figure) {
            if (static_cast<std::size_t>(c.id) <= i) continue;
            const SegmentContacts& other = stats.segments[static_cast<std::size_t>(c.id)];
            double back = 0;  // b(j, i): the same shared edges over j's boundary length
            for (const Contact& o : other.figure)
                if (o.id == static_cast<int>(i)) back = o.fraction;
            StandoutEdge e;
            e.i = static_cast<int>(i);
            e.j = c.id;
            e.weight = 0.5 * (c.fraction * figure.segments[i].area +
                              back * figure.segments[static_cast<std::size_t>(c.id)].area);
            g.standout.push_back(e);
        }
    }
    return g;
}

}  // namespace detail

/// Builds the luminance graph of a figure map and a background map in the same frame (they
/// should not overlap: the background is segmented with the figures cut out). Immersion edges go
/// to the k nearest background segments by closest distance; among segments at the same
/// distance (notably the touching ones, all at distance 1) a longer shared boundary goes first,
/// then the lower id. Fewer than k when the background has fewer segments.
/// Errors: empty segmentations, label images of different sizes, labels out of range, k < 1,
/// sigma_fraction not a finite number > 0.
inline Expected<LuminanceGraph> build_luminance_graph(const Segmentation& figure, const Segmentation& background,
                                                      const GraphOptions& options = {}) {
    return detail::raise(detail::build_luminance_graph_impl(figure, background, options));
}

struct EnergyTerms {
    double immersion = 0;  ///< E_I
    double standout = 0;   ///< E_S
    double total = 0;      ///< lambda E_I + (1 - lambda) E_S
};

namespace detail {
inline Status check_graph_nodes(const LuminanceGraph& g) {
    const std::size_t nf = g.figure_values.size(), nb = g.background_values.size();
    for (const ImmersionEdge& e : g.immersion)
        if (e.f < 0 || static_cast<std::size_t>(e.f) >= nf || e.b < 0 || static_cast<std::size_t>(e.b) >= nb)
            return error(Errc::invalid_argument, "graph has an immersion edge (", e.f, ", ", e.b, ") outside its ", nf,
                         " figure and ", nb, " background nodes");
    for (const StandoutEdge& e : g.standout)
        if (e.i < 0 || static_cast<std::size_t>(e.i) >= nf || e.j < 0 || static_cast<std::size_t>(e.j) >= nf)
            return error(Errc::invalid_argument, "graph has a standout edge (", e.i, ", ", e.j, ") outside its ", nf,
                         " figure nodes");
    return Status();
}

/// The engine of luminance_energy(): checks its arguments, returns its error (never raises).
inline Expected<EnergyTerms> luminance_energy_impl(const LuminanceGraph& g, const std::vector<float>& assigned,
                                                   double lambda) {
    if (assigned.size() != g.figure_values.size())
        return error(Errc::size_mismatch, "assigned has ", assigned.size(), " values but the graph has ",
                     g.figure_values.size(), " figure segments: one value per figure segment is required");
    for (std::size_t i = 0; i < assigned.size(); ++i)
        if (!std::isfinite(assigned[i]))
            return error(Errc::invalid_argument, "assigned[", i, "] = ", num(assigned[i]),
                         " is not allowed: must be finite");
    CAMO_DETAIL_CHECK(check_range("lambda", lambda, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_graph_nodes(g));
    EnergyTerms t;
    for (const ImmersionEdge& e : g.immersion) {
        const double d = static_cast<double>(assigned[static_cast<std::size_t>(e.f)]) -
                         static_cast<double>(g.background_values[static_cast<std::size_t>(e.b)]);
        t.immersion += e.weight * d * d;
    }
    for (const StandoutEdge& e : g.standout) {
        const std::size_t i = static_cast<std::size_t>(e.i), j = static_cast<std::size_t>(e.j);
        const double d = (static_cast<double>(assigned[i]) - static_cast<double>(assigned[j])) -
                         (static_cast<double>(g.figure_values[i]) - static_cast<double>(g.figure_values[j]));
        t.standout += e.weight * d * d;
    }
    t.total = lambda * t.immersion + (1.0 - lambda) * t.standout;
    return t;
}

/// The engine of to_labeling_problem(): checks its arguments, returns its error (never raises).
inline Expected<LabelingProblem> to_labeling_problem_impl(const LuminanceGraph& g, double lambda) {
    CAMO_DETAIL_CHECK(check_range("lambda", lambda, 0.0, 1.0));
    if (g.labels.empty()) return error(Errc::empty_input, "graph has no labels: the background has no segment");
    CAMO_DETAIL_CHECK(check_graph_nodes(g));
    LabelingProblem p;
    const std::size_t L = g.labels.size();
    p.labels.assign(g.labels.begin(), g.labels.end());
    p.num_nodes = static_cast<int>(g.figure_values.size());
    p.unary.assign(static_cast<std::size_t>(p.num_nodes) * L, 0.0);
    for (const ImmersionEdge& e : g.immersion) {
        const double lb = static_cast<double>(g.background_values[static_cast<std::size_t>(e.b)]);
        double* u = p.unary.data() + static_cast<std::size_t>(e.f) * L;
        for (std::size_t l = 0; l < L; ++l) {
            const double d = p.labels[l] - lb;
            u[l] += lambda * e.weight * d * d;
        }
    }
    p.edges.reserve(g.standout.size());
    for (const StandoutEdge& e : g.standout) {
        LabelingProblem::Edge ed;
        ed.a = e.i;
        ed.b = e.j;
        ed.w = (1.0 - lambda) * e.weight;
        ed.d = static_cast<double>(g.figure_values[static_cast<std::size_t>(e.i)]) -
               static_cast<double>(g.figure_values[static_cast<std::size_t>(e.j)]);
        p.edges.push_back(ed);
    }
    return p;
}

}  // namespace detail

/// The energies of an assignment of new luminances l'_i (one per figure segment).
/// Errors: assigned.size() != number of figure segments, a non-finite value, lambda outside
/// [0, 1] or NaN, edges referring to missing nodes.
inline Expected<EnergyTerms> luminance_energy(const LuminanceGraph& g, const std::vector<float>& assigned,
                                              double lambda) {
    return detail::raise(detail::luminance_energy_impl(g, assigned, lambda));
}

/// The graph as a LabelingProblem (labeling.hpp) over the labels L_B: unary[i][l] =
/// lambda * sum over i's immersion edges of w_I (labels[l] - l_b)^2, and one pairwise edge per
/// standout edge with w = (1 - lambda) w_S and d = l_i^F - l_j^F. labeling_energy of an
/// assignment x equals luminance_energy(...).total of the values labels[x_i].
/// Errors: lambda outside [0, 1] or NaN, a graph without labels, edges referring to missing nodes.
inline Expected<LabelingProblem> to_labeling_problem(const LuminanceGraph& g, double lambda) {
    return detail::raise(detail::to_labeling_problem_impl(g, lambda));
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_GRAPH_HPP
