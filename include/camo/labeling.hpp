// camo - multi-label optimisation of the luminance assignment: alpha-beta swap and exact solver.
// SPDX-License-Identifier: MIT
#ifndef CAMO_LABELING_HPP
#define CAMO_LABELING_HPP

#include "error.hpp"

#include <cstddef>
#include <vector>

CAMO_NAMESPACE_BEGIN

/// A labeling problem of the form of the paper's equation (3):
///   E(x) = sum_i unary[i * L + x_i] + sum_(a,b,w,d) w * ((labels[x_a] - labels[x_b]) - d)^2
/// over assignments x_i in [0, L) of `num_nodes` nodes, L = labels.size().
struct LabelingProblem {
    std::vector<double> labels;  ///< label values (background luminances), size L
    int num_nodes = 0;
    std::vector<double> unary;  ///< num_nodes * L costs, unary[i * L + l]
    struct Edge {
        int a = 0, b = 0;
        double w = 0;  ///< weight >= 0
        double d = 0;  ///< target difference labels[x_a] - labels[x_b]
    };
    std::vector<Edge> edges;
};

/// The energy of an assignment (one label index per node).
inline double labeling_energy(const LabelingProblem& p, const std::vector<int>& x) {
    const std::size_t L = p.labels.size();
    double e = 0;
    for (int i = 0; i < p.num_nodes; ++i) e += p.unary[std::size_t(i) * L + std::size_t(x[std::size_t(i)])];
    for (const auto& ed : p.edges) {
        const double t = (p.labels[std::size_t(x[std::size_t(ed.a)])] - p.labels[std::size_t(x[std::size_t(ed.b)])]) - ed.d;
        e += ed.w * t * t;
    }
    return e;
}

CAMO_NAMESPACE_END

#endif  // CAMO_LABELING_HPP
