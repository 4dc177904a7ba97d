// camo - multi-label optimisation of the luminance assignment: alpha-beta swap and exact solver.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_LABELING_HPP
#define CAMO_DETAIL_LABELING_HPP

#include "../error.hpp"
#include "../hooks.hpp"
#include "maxflow.hpp"
#include "progress.hpp"

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "macro_scope.hpp"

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
        const double t =
            (p.labels[std::size_t(x[std::size_t(ed.a)])] - p.labels[std::size_t(x[std::size_t(ed.b)])]) - ed.d;
        e += ed.w * t * t;
    }
    return e;
}

/// Options of alpha_beta_swap().
struct SwapOptions {
    /// Upper limit on the number of sweeps (one sweep tries every label pair once); >= 0.
    int max_sweeps = 100;
    /// Starting assignment (num_nodes labels in [0, L)); empty: each node's unary argmin
    /// (lowest label index on ties).
    std::vector<int> initial;
    // Context::progress is called as ("labeling", fraction) before every sweep and once at the
    // end; returning false cancels (Errc::cancelled).
};

/// Checks the rules of SwapOptions that do not depend on the problem (max_sweeps >= 0; the
/// size and labels of `initial` are checked by alpha_beta_swap()). Returns the first violation
/// (never raises). The fields are named "options.field" as in alpha_beta_swap()'s messages, or
/// "p.field" with a nonempty prefix p.
inline Status check(const SwapOptions& o, const std::string& prefix = "") {
    const std::string p = (prefix.empty() ? std::string("options") : prefix) + ".";
    if (o.max_sweeps < 0)
        return detail::error(Errc::invalid_argument, p, "max_sweeps = ", o.max_sweeps, " is not allowed: must be >= 0");
    return Status();
}

/// An assignment and its energy.
struct LabelingResult {
    std::vector<int> label;     ///< one label index per node
    double energy = 0;          ///< labeling_energy(problem, label)
    int sweeps = 0;             ///< sweeps run (the last one made no improvement unless max_sweeps stopped it)
    int moves_accepted = 0;     ///< swap moves that lowered the energy
    double initial_energy = 0;  ///< energy of the starting assignment
};

/// Checks that a problem is well formed: at least one label, finite label values,
/// num_nodes >= 0, unary of size num_nodes * L with finite values, edge endpoints in
/// [0, num_nodes), finite weights >= 0 and finite targets d, and an energy that cannot overflow.
/// Returns the first violation (it does not throw: it is a query). alpha_beta_swap() and
/// solve_exact() call it and report its failure through the error scheme.
inline Status validate(const LabelingProblem& p) {
    using detail::error;
    const std::size_t L = p.labels.size();
    if (L < 1) return error(Errc::invalid_argument, "problem.labels.size() = 0 is not allowed: must be >= 1");
    if (L > std::size_t(std::numeric_limits<int>::max()))
        return error(Errc::limit_exceeded, "problem.labels.size() = ", double(L), " is not allowed: must fit in int");
    double lmin = p.labels[0], lmax = p.labels[0];
    for (std::size_t l = 0; l < L; ++l) {
        const double v = p.labels[l];
        if (!std::isfinite(v))
            return error(Errc::invalid_argument, "problem.labels[", l, "] = ", v, " is not allowed: must be finite");
        if (v < lmin) lmin = v;
        if (v > lmax) lmax = v;
    }
    if (p.num_nodes < 0)
        return error(Errc::invalid_argument, "problem.num_nodes = ", p.num_nodes, " is not allowed: must be >= 0");
    const std::size_t n = std::size_t(p.num_nodes);
    if (n != 0 && L > std::numeric_limits<std::size_t>::max() / n)
        return error(Errc::limit_exceeded, "problem.num_nodes * labels.size() overflows size_t");
    if (p.unary.size() != n * L)
        return error(Errc::size_mismatch, "problem.unary.size() = ", double(p.unary.size()),
                     " is not allowed: must be num_nodes * labels.size() = ", double(n * L));
    const double huge = std::numeric_limits<double>::max();
    double bound = 0;  // sum over terms of the largest magnitude each can take
    for (std::size_t i = 0; i < n; ++i) {
        double m = 0;
        for (std::size_t l = 0; l < L; ++l) {
            const double v = p.unary[i * L + l];
            if (!std::isfinite(v))
                return error(Errc::invalid_argument, "problem.unary[", double(i * L + l), "] = ", v,
                             " is not allowed: must be finite");
            if (std::fabs(v) > m) m = std::fabs(v);
        }
        bound += m;
    }
    const double range = lmax - lmin;
    for (std::size_t k = 0; k < p.edges.size(); ++k) {
        const auto& e = p.edges[k];
        if (e.a < 0 || e.a >= p.num_nodes)
            return error(Errc::out_of_bounds, "problem.edges[", double(k), "].a = ", e.a,
                         " is not allowed: must be a node id in [0, ", p.num_nodes, ")");
        if (e.b < 0 || e.b >= p.num_nodes)
            return error(Errc::out_of_bounds, "problem.edges[", double(k), "].b = ", e.b,
                         " is not allowed: must be a node id in [0, ", p.num_nodes, ")");
        if (!(e.w >= 0) || !std::isfinite(e.w))
            return error(Errc::invalid_argument, "problem.edges[", double(k), "].w = ", e.w,
                         " is not allowed: must be a finite weight >= 0");
        if (!std::isfinite(e.d))
            return error(Errc::invalid_argument, "problem.edges[", double(k), "].d = ", e.d,
                         " is not allowed: must be finite");
        const double t = range + std::fabs(e.d);
        bound += e.w * t * t;
    }
    if (!std::isfinite(range) || !(bound <= huge))
        return error(Errc::limit_exceeded,
                     "problem: the energy can overflow (the sum of the largest possible unary and pairwise terms is "
                     "not a finite double); scale the costs down");
    return Status();
}

namespace detail {

// Unary argmin per node, lowest index on ties.
inline std::vector<int> unary_argmin(const LabelingProblem& p) {
    const std::size_t L = p.labels.size();
    std::vector<int> x(std::size_t(p.num_nodes), 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double* u = &p.unary[i * L];
        int best = 0;
        for (std::size_t l = 1; l < L; ++l)
            if (u[l] < u[std::size_t(best)]) best = int(l);
        x[i] = best;
    }
    return x;
}

}  // namespace detail

namespace detail {

/// The engine of alpha_beta_swap() over checked arguments (it returns its errors, never raises):
/// sweeps over the label pairs, each pair's move built as a binary min-cut (the move's nodes,
/// its graph), solved and kept only if it lowers the energy.
class SwapSolver {
public:
    SwapSolver(const LabelingProblem& problem_in, const SwapOptions& options_in, const Context& ctx)
        : problem(problem_in), options(options_in), L(int(problem_in.labels.size())), n(problem_in.num_nodes),
          Ls(std::size_t(L)), lv(problem_in.labels), progress(&ctx.progress) {}

    Expected<LabelingResult> run() {
        res.label = options.initial.empty() ? unary_argmin(problem) : options.initial;
        energy = labeling_energy(problem, res.label);
        res.initial_energy = energy;

        g.reserve(n,
                  int(problem.edges.size() < (std::size_t(1) << 24) ? problem.edges.size() : (std::size_t(1) << 24)));
        loc.assign(std::size_t(n), -1);
        act.reserve(std::size_t(n));
        du.reserve(std::size_t(n));
        saved.reserve(std::size_t(n));

        for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
            CAMO_DETAIL_CHECK(progress.report("labeling", double(sweep) / double(options.max_sweeps)));
            ++res.sweeps;
            bool improved = false;
            for (int alpha = 0; alpha + 1 < L; ++alpha) {
                for (int beta = alpha + 1; beta < L; ++beta) {
                    CAMO_DETAIL_CHECK(try_swap(alpha, beta, improved));
                }
            }
            if (!improved) break;
        }
        CAMO_DETAIL_CHECK(progress.report("labeling", 1.0));
        res.energy = energy;
        return std::move(res);
    }

private:
    const LabelingProblem& problem;
    const SwapOptions& options;
    const int L;
    const int n;
    const std::size_t Ls;
    const std::vector<double>& lv;
    Progress progress;
    LabelingResult res;
    double energy = 0;
    MaxFlow<double> g;
    std::vector<int> loc;    // local id in the current move, -1 if not in it
    std::vector<int> act;    // nodes of the current move
    std::vector<double> du;  // cost(beta) - cost(alpha) per move node
    std::vector<int> saved;  // labels before the move, to undo it

    /// The nodes labelled alpha or beta (act, their local ids in loc); false if there is none.
    bool collect_move_nodes(int alpha, int beta) {
        const std::vector<int>& x = res.label;
        act.clear();
        for (int i = 0; i < n; ++i) {
            const int xi = x[std::size_t(i)];
            if (xi == alpha || xi == beta) {
                loc[std::size_t(i)] = int(act.size());
                act.push_back(i);
            } else {
                loc[std::size_t(i)] = -1;
            }
        }
        return !act.empty();
    }
    /// The move's min-cut graph: the unary differences du, the pairwise terms inside the move as
    /// edges, those to fixed nodes folded into du, and du as terminal links.
    void build_move_graph(int alpha, int beta) {
        const std::vector<int>& x = res.label;
        const int m = int(act.size());
        du.resize(act.size());
        for (std::size_t k = 0; k < act.size(); ++k) {
            const double* u = &problem.unary[std::size_t(act[k]) * Ls];
            du[k] = u[beta] - u[alpha];
        }
        // Binary variable y: 0 = alpha (source side), 1 = beta (sink side).
        const double la = lv[std::size_t(alpha)], lb = lv[std::size_t(beta)];
        const double delta = la - lb;
        g.clear();
        g.add_node(m);
        for (const auto& e : problem.edges) {
            if (e.w == 0 || e.a == e.b) continue;  // zero term / constant term
            const int ka = loc[std::size_t(e.a)], kb = loc[std::size_t(e.b)];
            if (ka < 0 && kb < 0) continue;
            if (ka >= 0 && kb >= 0) {
                // V(y_a, y_b) = A + (C-A) y_a + (D-C) y_b + (B+C-A-D)(1-y_a) y_b with
                // A = V(al,al) = D = V(be,be) = w d^2, B = V(al,be), C = V(be,al).
                const double A = e.w * e.d * e.d;
                const double tc = -delta - e.d;
                const double C = e.w * tc * tc;
                du[std::size_t(ka)] += C - A;
                du[std::size_t(kb)] += A - C;
                const double cap = 2.0 * e.w * delta * delta;  // B + C - A - D, exactly >= 0
                if (cap > 0) g.add_edge(ka, kb, cap, 0.0);
            } else if (ka >= 0) {
                const double lo = lv[std::size_t(x[std::size_t(e.b)])];
                const double t1 = lb - lo - e.d, t0 = la - lo - e.d;
                du[std::size_t(ka)] += e.w * t1 * t1 - e.w * t0 * t0;
            } else {
                const double lo = lv[std::size_t(x[std::size_t(e.a)])];
                const double t1 = lo - lb - e.d, t0 = lo - la - e.d;
                du[std::size_t(kb)] += e.w * t1 * t1 - e.w * t0 * t0;
            }
        }
        // Cost of y = 1 on the source link (cut when the node is on the sink side),
        // cost of y = 0 on the sink link.
        for (int k = 0; k < m; ++k) {
            const double v = du[std::size_t(k)];
            if (v > 0) {
                g.add_tweights(k, v, 0.0);
            } else if (v < 0) {
                g.add_tweights(k, 0.0, -v);
            }
        }
    }
    /// The best alpha-beta swap move, kept if it lowers the energy (then `improved` is set).
    Status try_swap(int alpha, int beta, bool& improved) {
        if (!collect_move_nodes(alpha, beta)) return Status();
        build_move_graph(alpha, beta);
        auto flow = g.try_solve();
        if (!flow.ok()) return flow.status();
        std::vector<int>& x = res.label;
        const int m = int(act.size());
        saved.clear();
        bool changed = false;
        for (int k = 0; k < m; ++k) {
            const std::size_t i = std::size_t(act[std::size_t(k)]);
            saved.push_back(x[i]);
            const int nl = g.on_source_side(k) ? alpha : beta;
            if (nl != x[i]) changed = true;
            x[i] = nl;
        }
        if (!changed) return Status();
        const double e_new = labeling_energy(problem, x);
        if (e_new < energy - 1e-12 * std::fabs(energy)) {
            energy = e_new;
            ++res.moves_accepted;
            improved = true;
        } else {
            for (int k = 0; k < m; ++k) x[std::size_t(act[std::size_t(k)])] = saved[std::size_t(k)];
        }
        return Status();
    }
};

/// The engine of alpha_beta_swap(): its arguments checked, returns its error (never raises).
inline Expected<LabelingResult> alpha_beta_swap_impl(const LabelingProblem& problem, const SwapOptions& options,
                                                     const Context& ctx) {
    CAMO_DETAIL_CHECK(validate(problem));
    CAMO_DETAIL_CHECK(check(options));
    const int L = int(problem.labels.size());
    const int n = problem.num_nodes;
    if (!options.initial.empty()) {
        if (options.initial.size() != std::size_t(n))
            return detail::error(Errc::size_mismatch, "options.initial.size() = ", double(options.initial.size()),
                                 " is not allowed: must be 0 or problem.num_nodes = ", n);
        for (std::size_t i = 0; i < options.initial.size(); ++i)
            if (options.initial[i] < 0 || options.initial[i] >= L)
                return detail::error(Errc::invalid_argument, "options.initial[", double(i), "] = ", options.initial[i],
                                     " is not allowed: must be a label in [0, ", L, ")");
    }
    return SwapSolver(problem, options, ctx).run();
}

}  // namespace detail

/// Minimises the energy of `problem` (paper eq. 3) by alpha-beta swap moves (Boykov, Veksler,
/// Zabih 2001). A move for labels alpha < beta lets every node labelled alpha or beta take
/// either of the two; the best such move is an exact binary min-cut (MaxFlow<double>, the
/// Kolmogorov-Zabih construction), since the pairwise term w*((la-lb)-d)^2 is submodular for
/// two labels: V(a,a)+V(b,b) = 2wd^2 <= V(a,b)+V(b,a) = 2wd^2 + 2w(la-lb)^2. A move is kept only
/// if it lowers the energy by more than 1e-12 relative. Sweeps go over the pairs (0,1), (0,2),
/// ..., (L-2,L-1) in this order until a sweep improves nothing or max_sweeps is reached.
/// Deterministic. The result is a local minimum: no single swap move lowers its energy.
/// ctx.progress (optional) is called before every sweep and can cancel.
inline Expected<LabelingResult> alpha_beta_swap(const LabelingProblem& problem, const SwapOptions& options = {},
                                                const Context& ctx = {}) {
    return detail::raise(detail::alpha_beta_swap_impl(problem, options, ctx));
}

/// The exact minimum of `problem` by depth-first branch and bound over all L^num_nodes
/// assignments (bound: partial energy plus the smallest unary of each unassigned node, valid
/// since the pairwise terms are >= 0). Fails with Errc::limit_exceeded when L^num_nodes >
/// max_states. Among assignments of equal energy the lexicographically first is returned;
/// optimal up to floating-point rounding of the sums. sweeps and moves_accepted are 0,
/// initial_energy equals energy.
inline Expected<LabelingResult> solve_exact(const LabelingProblem& problem, std::size_t max_states = std::size_t(1)
                                                                                                     << 22) {
    CAMO_TRY(validate(problem));
    const std::size_t L = problem.labels.size();
    const std::size_t n = std::size_t(problem.num_nodes);
    {
        std::size_t states = 1;
        for (std::size_t i = 0; i < n && L > 1; ++i) {
            if (states > max_states / L) {
                return detail::raise(detail::error(Errc::limit_exceeded, "solve_exact: labels^num_nodes = ", double(L),
                                                   "^", double(n), " states exceeds max_states = ", double(max_states),
                                                   "; use alpha_beta_swap() or raise max_states"));
            }
            states *= L;
        }
        if (states > max_states)
            return detail::raise(detail::error(Errc::limit_exceeded, "solve_exact: labels^num_nodes = ", double(L), "^",
                                               double(n), " states exceeds max_states = ", double(max_states),
                                               "; use alpha_beta_swap() or raise max_states"));
    }
    LabelingResult res;
    if (n == 0 || L == 1) {
        res.label.assign(n, 0);
        res.energy = res.initial_energy = labeling_energy(problem, res.label);
        return res;
    }
    // Edges grouped by their later endpoint (in node order); self-edges are a constant.
    struct Back {
        int other;
        int later_is_a;
        double w, d;
    };
    double constant = 0;
    std::vector<std::size_t> start(n + 1, 0);
    for (const auto& e : problem.edges) {
        if (e.a == e.b) {
            constant += e.w * e.d * e.d;
        } else {
            ++start[std::size_t(e.a > e.b ? e.a : e.b) + 1];
        }
    }
    for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<Back> back(start[n]);
    {
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (const auto& e : problem.edges) {
            if (e.a == e.b) continue;
            const bool a_later = e.a > e.b;
            const std::size_t k = std::size_t(a_later ? e.a : e.b);
            back[fill[k]++] = Back{a_later ? e.b : e.a, a_later ? 1 : 0, e.w, e.d};
        }
    }
    // suffix[k] = sum over nodes j >= k of min_l unary(j, l).
    std::vector<double> suffix(n + 1, 0.0);
    for (std::size_t k = n; k-- > 0;) {
        const double* u = &problem.unary[k * L];
        double m = u[0];
        for (std::size_t l = 1; l < L; ++l)
            if (u[l] < m) m = u[l];
        suffix[k] = suffix[k + 1] + m;
    }
    const std::vector<double>& lv = problem.labels;
    std::vector<int> x(n, -1);
    std::vector<double> partial(n + 1, 0.0);
    std::vector<int> best_x(n, 0);
    double best = std::numeric_limits<double>::infinity();
    partial[0] = constant;
    std::size_t k = 0;
    for (;;) {
        if (++x[k] == int(L)) {
            x[k] = -1;
            if (k == 0) break;
            --k;
            continue;
        }
        double e = partial[k] + problem.unary[k * L + std::size_t(x[k])];
        const double lk = lv[std::size_t(x[k])];
        for (std::size_t q = start[k]; q < start[k + 1]; ++q) {
            const Back& b = back[q];
            const double lo = lv[std::size_t(x[std::size_t(b.other)])];
            const double t = (b.later_is_a ? lk - lo : lo - lk) - b.d;
            e += b.w * t * t;
        }
        if (e + suffix[k + 1] >= best) continue;
        if (k + 1 == n) {
            best = e;
            best_x = x;
            continue;
        }
        partial[k + 1] = e;
        ++k;
    }
    res.label = std::move(best_x);
    res.energy = res.initial_energy = labeling_energy(problem, res.label);
    return res;
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_LABELING_HPP
