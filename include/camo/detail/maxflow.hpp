// camo - max-flow / min-cut (Boykov-Kolmogorov search trees) for swap moves and seams.
// SPDX-License-Identifier: MIT
//
// MaxFlow<Cap> computes a maximum s-t flow and a minimum cut of a directed graph with the
// augmenting-path algorithm of Boykov and Kolmogorov ("An Experimental Comparison of
// Min-Cut/Max-Flow Algorithms for Energy Minimization in Vision", PAMI 2004): two search trees
// (one rooted at the source, one at the sink) grow until they touch, the path found is
// augmented, and the tree nodes cut off by saturated arcs (orphans) are re-adopted or freed.
// The trees are kept between augmentations, which makes it fast on the short-path graphs of
// vision (grids, swap moves).
//
// Storage is contiguous: one vector of nodes and one vector of arcs, each edge stored as two
// arcs (2k, 2k+1) that are each other's reverse; per-node arc lists are linked through arc
// indices, so adding nodes and edges never allocates per node, and clear() keeps the memory.
//
// Errors. add_node / add_tweights / add_edge return nothing (they sit in hot loops); a bad
// call (node id out of range, a negative / NaN / infinite capacity, a total capacity that
// would overflow Cap) is ignored and recorded: status() returns the first such failure, later
// calls are still validated but do not replace it, and solve() then reports that Status through
// the error scheme (throws camo::Error, or returns it inside Expected under CAMO_NOEXCEPTION);
// try_solve() returns it without raising (for the engines). clear() resets the status.
//
// Floating-point capacities: an arc is saturated when its residual is <= 0 and usable when it
// is > 0. Every augmentation pushes the exact bottleneck, so the bottleneck arc becomes exactly
// 0 and no residual ever becomes negative: there is no epsilon and no drift into endless tiny
// augmentations. The returned flow is the sum of the pushed amounts (it can differ from the
// cut capacity recomputed from the inputs by rounding).
#ifndef CAMO_DETAIL_MAXFLOW_HPP
#define CAMO_DETAIL_MAXFLOW_HPP

#include "../error.hpp"

#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

/// Max-flow / min-cut on a graph with terminal links. Cap is the capacity type: int,
/// long long, float or double. The caller keeps the total of all capacities it adds within
/// std::numeric_limits<Cap>::max() (checked: a call that would exceed it is recorded as an
/// Errc::limit_exceeded error), which guarantees that no flow or residual value overflows.
///
/// Typical use:
///   detail::MaxFlow<double> g(n, m);
///   g.add_tweights(i, cost_if_sink_side, cost_if_source_side);
///   g.add_edge(i, j, cost_if_i_source_j_sink, cost_if_j_source_i_sink);
///   double cut = g.solve();      // Expected<double>
///   bool s = g.on_source_side(i);
///
/// add_tweights / add_edge may also be called after solve(): the next solve() continues from
/// the residual graph and returns the total maximum flow of the enlarged graph.
template <class Cap>
class MaxFlow {
    static_assert(std::is_arithmetic<Cap>::value && std::is_signed<Cap>::value,
                  "MaxFlow<Cap>: Cap must be a signed arithmetic type (int, long long, float, double)");

public:
    /// Creates `nodes` nodes (ids 0..nodes-1) and reserves room for `edges_hint` edges.
    explicit MaxFlow(int nodes = 0, int edges_hint = 0) {
        reserve(nodes, edges_hint);
        if (nodes != 0) add_node(nodes);
    }

    /// Reserves memory for `nodes` nodes and `edges` edges in total (negative values ignored).
    void reserve(int nodes, int edges) {
        if (nodes > 0) nodes_.reserve(std::size_t(nodes));
        if (edges > 0) arcs_.reserve(2 * std::size_t(edges));
    }

    /// Adds `n` >= 0 nodes with no links; returns the id of the first one (the node count
    /// before the call). A negative `n` or a count beyond int is recorded as an error.
    int add_node(int n = 1) {
        const int first = node_count();
        if (n < 0) {
            record(
                detail::error(Errc::invalid_argument, "MaxFlow::add_node: n = ", n, " is not allowed: must be >= 0"));
            return first;
        }
        if (n > std::numeric_limits<int>::max() - first) {
            record(detail::error(Errc::limit_exceeded, "MaxFlow::add_node: n = ", n, " is not allowed: ", first,
                                 " nodes exist and the total must fit in int"));
            return first;
        }
        nodes_.resize(nodes_.size() + std::size_t(n));
        return first;
    }

    /// Adds capacity `cap_source` to the link source -> i and `cap_sink` to the link i -> sink
    /// (both >= 0). Repeated calls accumulate. Only the difference is kept as one residual
    /// terminal link; the common part min(source, sink) is flow that every cut pays and goes
    /// straight into the flow value.
    void add_tweights(int i, Cap cap_source, Cap cap_sink) {
        if (!check_node("MaxFlow::add_tweights", "i", i) ||
            !check_cap("MaxFlow::add_tweights", "cap_source", cap_source) ||
            !check_cap("MaxFlow::add_tweights", "cap_sink", cap_sink) ||
            !check_total("MaxFlow::add_tweights", cap_source, cap_sink))
            return;
        Node& nd = nodes_[std::size_t(i)];
        if (nd.tr > 0) {
            cap_source += nd.tr;
        } else {
            cap_sink -= nd.tr;
        }
        flow_ += cap_source < cap_sink ? cap_source : cap_sink;
        nd.tr = cap_source - cap_sink;
    }

    /// Adds the edge pair i -> j (capacity cap_ij) and j -> i (capacity cap_ji), both >= 0.
    /// Parallel edges are allowed; a self-loop (i == j) is validated and then ignored, since it
    /// can carry no s-t flow and no cut separates it.
    void add_edge(int i, int j, Cap cap_ij, Cap cap_ji) {
        if (!check_node("MaxFlow::add_edge", "i", i) || !check_node("MaxFlow::add_edge", "j", j) ||
            !check_cap("MaxFlow::add_edge", "cap_ij", cap_ij) || !check_cap("MaxFlow::add_edge", "cap_ji", cap_ji) ||
            !check_total("MaxFlow::add_edge", cap_ij, cap_ji))
            return;
        if (i == j) return;
        if (arcs_.size() > std::size_t(std::numeric_limits<int>::max() - 2)) {
            record(detail::error(Errc::limit_exceeded, "MaxFlow::add_edge: the number of edges must stay below ",
                                 std::numeric_limits<int>::max() / 2));
            return;
        }
        const int a = int(arcs_.size());
        Node& ni = nodes_[std::size_t(i)];
        Node& nj = nodes_[std::size_t(j)];
        arcs_.push_back(Arc{j, ni.first, cap_ij});
        arcs_.push_back(Arc{i, nj.first, cap_ji});
        ni.first = a;
        nj.first = a + 1;
    }

    /// Computes the maximum flow (total, including the flow of previous solve() calls and the
    /// common parts of the terminal links). Fails with the first recorded bad call, if any.
    Expected<Cap> solve() { return detail::raise(try_solve()); }

    /// solve() for the library's engines: the same computation, but a recorded bad call comes
    /// back inside the Expected and is never raised (solve() raises it once at the boundary).
    Expected<Cap> try_solve() {
        if (!status_.ok()) return status_;
        init_trees();
        int cur = -1;
        for (;;) {
            if (cur < 0 || nodes_[std::size_t(cur)].parent == kNone) {
                cur = pop_active();
                if (cur < 0) break;
            }
            const int mid = grow(cur);
            if (mid < 0) {  // cur has no more usable arcs: it stays in its tree as a passive node
                cur = -1;
                continue;
            }
            ++time_;
            augment(mid);
            adopt_orphans();
        }
        return flow_;
    }

    /// After solve(): true if node i is on the source side of the minimum cut. The source side
    /// is exactly the set of nodes reachable from the source in the residual graph (the
    /// smallest minimum-cut source set). False for ids out of range.
    bool on_source_side(int i) const {
        if (i < 0 || i >= node_count()) return false;
        const Node& nd = nodes_[std::size_t(i)];
        return nd.parent != kNone && nd.tree == 0;
    }

    int node_count() const noexcept { return int(nodes_.size()); }
    int edge_count() const noexcept { return int(arcs_.size() / 2); }
    /// The flow computed so far (the value returned by the last solve()).
    Cap flow() const noexcept { return flow_; }
    /// Success, or the first bad call made since construction or the last clear().
    const Status& status() const noexcept { return status_; }

    /// Removes all nodes and edges and resets the flow and the status; keeps the memory.
    void clear() {
        nodes_.clear();
        arcs_.clear();
        orphans_.clear();
        flow_ = 0;
        total_ = 0;
        time_ = 0;
        first_active_ = last_active_ = -1;
        status_ = Status();
    }

private:
    static constexpr int kNone = -1;      // parent of a free node
    static constexpr int kTerminal = -2;  // parent of a tree root (linked to its terminal)
    static constexpr int kOrphan = -3;    // parent of a node cut off from its tree

    struct Node {
        int first = -1;      // first outgoing arc (linked through Arc::next), -1 if none
        int parent = kNone;  // arc from this node to its parent in its tree, or kNone/kTerminal/kOrphan
        int next = -1;       // next node in the active queue; itself if last; -1 if not queued
        int ts = 0;          // time stamp of the last check that this node leads to its terminal
        int dist = 0;        // distance to the terminal along the tree (valid when ts is recent)
        int tree = 0;        // 0: source tree, 1: sink tree (meaningful when parent != kNone)
        Cap tr = 0;          // residual terminal link: > 0 from the source, < 0 to the sink
    };
    struct Arc {
        int head;  // node the arc points to
        int next;  // next arc out of the same tail node, -1 if none
        Cap r;     // residual capacity
    };

    void record(Status s) {
        if (status_.ok()) status_ = std::move(s);
    }
    bool check_node(const char* fn, const char* name, int i) {
        if (i >= 0 && i < node_count()) return true;
        return bad_node(fn, name, i);
    }
    bool bad_node(const char* fn, const char* name, int i) {
        record(detail::error(Errc::out_of_bounds, fn, ": ", name, " = ", i,
                             " is not allowed: must be a node id in [0, ", node_count(), ")"));
        return false;
    }
    // (the checks are small enough to inline into the hot loops; the messages are built apart)
    bool check_cap(const char* fn, const char* name, Cap v) {
        // Written so that NaN fails too.
        if (v >= Cap(0) && v <= std::numeric_limits<Cap>::max()) return true;
        return bad_cap(fn, name, v);
    }
    bool check_total(const char* fn, Cap a, Cap b) {
        const Cap room = std::numeric_limits<Cap>::max() - total_;
        if (a <= room && b <= room - a) {
            total_ += a;
            total_ += b;
            return true;
        }
        return bad_total(fn);
    }
    bool bad_cap(const char* fn, const char* name, Cap v) {
        record(detail::error(Errc::invalid_argument, fn, ": ", name, " = ", v,
                             " is not allowed: must be a finite capacity >= 0"));
        return false;
    }
    bool bad_total(const char* fn) {
        record(detail::error(Errc::limit_exceeded, fn,
                             ": the total of all capacities added would exceed the largest value of the capacity "
                             "type (",
                             std::numeric_limits<Cap>::max(), "); use a wider Cap or smaller capacities"));
        return false;
    }

    void activate(int i) {
        Node& nd = nodes_[std::size_t(i)];
        if (nd.next >= 0) return;
        nd.next = i;
        if (last_active_ >= 0) {
            nodes_[std::size_t(last_active_)].next = i;
        } else {
            first_active_ = i;
        }
        last_active_ = i;
    }
    // Next queued node that still belongs to a tree, or -1.
    int pop_active() {
        while (first_active_ >= 0) {
            const int i = first_active_;
            Node& nd = nodes_[std::size_t(i)];
            if (nd.next == i) {
                first_active_ = last_active_ = -1;
            } else {
                first_active_ = nd.next;
            }
            nd.next = -1;
            if (nd.parent != kNone) return i;
        }
        return -1;
    }

    void init_trees() {
        first_active_ = last_active_ = -1;
        orphans_.clear();
        time_ = 0;
        for (std::size_t k = 0; k < nodes_.size(); ++k) {
            Node& nd = nodes_[k];
            nd.next = -1;
            nd.ts = 0;
            nd.dist = 1;
            if (nd.tr > 0) {
                nd.tree = 0;
                nd.parent = kTerminal;
                activate(int(k));
            } else if (nd.tr < 0) {
                nd.tree = 1;
                nd.parent = kTerminal;
                activate(int(k));
            } else {
                nd.parent = kNone;
            }
        }
    }

    // Grows the tree of active node i over its arcs with residual capacity. Returns the arc
    // from a source-tree node to a sink-tree node where the trees touch, or -1.
    int grow(int i) {
        Node& ni = nodes_[std::size_t(i)];
        const bool src = ni.tree == 0;
        for (int a = ni.first; a >= 0; a = arcs_[std::size_t(a)].next) {
            // Residual in the direction the tree grows: i -> j (source tree), j -> i (sink tree).
            if (arcs_[std::size_t(src ? a : (a ^ 1))].r <= 0) continue;
            const int j = arcs_[std::size_t(a)].head;
            Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone) {
                nj.tree = ni.tree;
                nj.parent = a ^ 1;
                nj.ts = ni.ts;
                nj.dist = ni.dist + 1;
                activate(j);
            } else if (nj.tree != ni.tree) {
                return src ? a : (a ^ 1);
            } else if (nj.ts <= ni.ts && nj.dist > ni.dist) {
                // Heuristic of the paper: re-hang j under i when that shortens its path.
                nj.parent = a ^ 1;
                nj.ts = ni.ts;
                nj.dist = ni.dist + 1;
            }
        }
        return -1;
    }

    void make_orphan(int i) {
        nodes_[std::size_t(i)].parent = kOrphan;
        orphans_.push_back(i);
    }

    // Pushes the bottleneck flow along source -> ... -> tail(mid) -> head(mid) -> ... -> sink and
    // turns the nodes below saturated tree arcs into orphans.
    void augment(int mid) {
        const int s_end = arcs_[std::size_t(mid ^ 1)].head;
        const int t_end = arcs_[std::size_t(mid)].head;
        Cap b = arcs_[std::size_t(mid)].r;
        int i = s_end;
        for (int p = nodes_[std::size_t(i)].parent; p != kTerminal; p = nodes_[std::size_t(i)].parent) {
            const Cap r = arcs_[std::size_t(p ^ 1)].r;  // parent -> i
            if (r < b) b = r;
            i = arcs_[std::size_t(p)].head;
        }
        if (nodes_[std::size_t(i)].tr < b) b = nodes_[std::size_t(i)].tr;
        i = t_end;
        for (int p = nodes_[std::size_t(i)].parent; p != kTerminal; p = nodes_[std::size_t(i)].parent) {
            const Cap r = arcs_[std::size_t(p)].r;  // i -> parent
            if (r < b) b = r;
            i = arcs_[std::size_t(p)].head;
        }
        if (-nodes_[std::size_t(i)].tr < b) b = -nodes_[std::size_t(i)].tr;

        arcs_[std::size_t(mid)].r -= b;
        arcs_[std::size_t(mid ^ 1)].r += b;
        i = s_end;
        for (;;) {
            Node& nd = nodes_[std::size_t(i)];
            const int p = nd.parent;
            if (p == kTerminal) {
                nd.tr -= b;
                if (nd.tr <= 0) {
                    nd.tr = 0;
                    make_orphan(i);
                }
                break;
            }
            arcs_[std::size_t(p)].r += b;
            Cap& r = arcs_[std::size_t(p ^ 1)].r;
            r -= b;
            const int up = arcs_[std::size_t(p)].head;
            if (r <= 0) make_orphan(i);
            i = up;
        }
        i = t_end;
        for (;;) {
            Node& nd = nodes_[std::size_t(i)];
            const int p = nd.parent;
            if (p == kTerminal) {
                nd.tr += b;
                if (nd.tr >= 0) {
                    nd.tr = 0;
                    make_orphan(i);
                }
                break;
            }
            arcs_[std::size_t(p ^ 1)].r += b;
            Cap& r = arcs_[std::size_t(p)].r;
            r -= b;
            const int up = arcs_[std::size_t(p)].head;
            if (r <= 0) make_orphan(i);
            i = up;
        }
        flow_ += b;
    }

    void adopt_orphans() {
        for (std::size_t k = 0; k < orphans_.size(); ++k) adopt(orphans_[k]);
        orphans_.clear();
    }

    // Finds orphan i a new parent in its own tree (a neighbour with residual towards i, itself
    // connected to the terminal), preferring the shortest path; if none, frees i and makes its
    // children orphans.
    void adopt(int i) {
        const int tree = nodes_[std::size_t(i)].tree;
        const bool src = tree == 0;
        const int first = nodes_[std::size_t(i)].first;
        int best_arc = -1;
        int best_d = std::numeric_limits<int>::max();
        for (int a = first; a >= 0; a = arcs_[std::size_t(a)].next) {
            if (arcs_[std::size_t(src ? (a ^ 1) : a)].r <= 0) continue;
            const int j = arcs_[std::size_t(a)].head;
            const Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone || nj.tree != tree) continue;
            // Walk up from j to a terminal, a node checked in this round, or an orphan.
            int d = 0;
            int k = j;
            bool rooted = false;
            for (;;) {
                Node& nk = nodes_[std::size_t(k)];
                if (nk.ts == time_) {
                    d += nk.dist;
                    rooted = true;
                    break;
                }
                const int p = nk.parent;
                ++d;
                if (p == kTerminal) {
                    nk.ts = time_;
                    nk.dist = 1;
                    rooted = true;
                    break;
                }
                if (p < 0) break;  // orphan (free nodes never occur on a tree path)
                k = arcs_[std::size_t(p)].head;
            }
            if (!rooted) continue;
            if (d < best_d) {
                best_d = d;
                best_arc = a;
            }
            // Stamp the path so that later walks in this round stop early.
            for (k = j; nodes_[std::size_t(k)].ts != time_;
                 k = arcs_[std::size_t(nodes_[std::size_t(k)].parent)].head) {
                nodes_[std::size_t(k)].ts = time_;
                nodes_[std::size_t(k)].dist = d--;
            }
        }
        Node& ni = nodes_[std::size_t(i)];
        if (best_arc >= 0) {
            ni.parent = best_arc;
            ni.ts = time_;
            ni.dist = best_d + 1;
            return;
        }
        for (int a = first; a >= 0; a = arcs_[std::size_t(a)].next) {
            const int j = arcs_[std::size_t(a)].head;
            Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone || nj.tree != tree) continue;
            if (arcs_[std::size_t(src ? (a ^ 1) : a)].r > 0) activate(j);  // j may grow into i later
            if (nj.parent >= 0 && arcs_[std::size_t(nj.parent)].head == i) make_orphan(j);
        }
        ni.parent = kNone;
    }

    std::vector<Node> nodes_;
    std::vector<Arc> arcs_;
    std::vector<int> orphans_;
    Cap flow_ = 0;
    Cap total_ = 0;
    int time_ = 0;
    int first_active_ = -1;
    int last_active_ = -1;
    Status status_;
};

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_MAXFLOW_HPP
