// camo - distance: closest Euclidean distance between segments, and k nearest segments.
// SPDX-License-Identifier: MIT
//
// The closest distance between segments S and T is the minimum, over pixel pairs (p in S, q in
// T), of the Euclidean distance between pixel centres: 0 if they share a pixel, 1 if they touch
// (4-neighbours), sqrt(2) if they touch only diagonally, and so on. The paper uses it for the
// immersion edges (k nearest background segments of each figure segment, weight exp(-d/sigma)).
//
// Why boundary pixels suffice. Call p in S a boundary pixel of S if one of its 4-neighbours
// inside the image is not in S. Let S and T be disjoint and (p, q) a closest pair, d = q - p != 0
// (an integer vector). Pick an axis k with d_k != 0 and let p' = p + sign(d_k) e_k; p' lies in
// the bounding box of p and q, so inside the image, and |q - p'|^2 = |d|^2 - 2|d_k| + 1 <
// |d|^2. If p were not a boundary pixel, p' would be in S and (p', q) would be closer: a
// contradiction. So p is a boundary pixel of S, and by the same argument q is one of T. Shared
// pixels (distance 0) are found separately, by a scan of the overlap of the two maps.
//
// The search works on squared integer distances (exact, and deterministic whatever the order of
// the work). For a pair (S, T) with a cutoff c ("only distances below c matter"): T's boundary
// pixels sit in a k-d tree (built on first use; nodes carry bounding boxes); S's boundary pixels
// (sorted by row) outside the band of rows within sqrt(c) of T's bounding box are skipped, and so
// is every p whose distance to T's bounding box is no smaller than the best found so far; the
// others query the tree, which prunes every node whose box is no closer than the best. For the
// k nearest segments of S, the candidates T are taken in order of the lower bound "distance
// between bounding boxes" and the loop stops as soon as that bound exceeds the k-th best so far;
// each candidate is searched with the k-th best as the cutoff, so far candidates cost little.
// Only the `to` pixels in a window around S's map are indexed at first; a segment whose k-th
// distance D is not below the distance to the outside of the window (so that something outside
// might be nearer) is searched again in a window grown by D + 1, which is then exact.
#ifndef CAMO_DETAIL_DISTANCE_HPP
#define CAMO_DETAIL_DISTANCE_HPP

#include "../error.hpp"
#include "../image.hpp"
#include "../segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

/// One neighbour in the result of nearest_segments.
struct SegmentDistance {
    int id = 0;                    ///< segment id in the `to` segmentation
    double distance = 0;           ///< closest Euclidean distance (pixel centres)
    std::int64_t distance_sq = 0;  ///< its exact square (an integer)
};

inline constexpr std::int64_t no_distance = std::numeric_limits<std::int64_t>::max();

/// Boundary pixels of every segment and their bounding boxes, with k-d trees built on demand.
struct BoundaryPixels {
    std::vector<std::size_t> start;  ///< n+1 offsets into x, y
    /// Per segment sorted by row, then column -- until the segment's tree is built, which
    /// reorders its slice into tree order.
    std::vector<std::int32_t> x, y;
    std::vector<std::int32_t> bx0, bx1, by0, by1;  ///< bbox of the boundary pixels (bx0 > bx1: none)
    struct Node {
        std::int32_t x0, x1, y0, y1;  ///< bounding box of the node's points
        std::size_t lo, hi;           ///< its points [lo, hi)
        std::int32_t left, right;     ///< children; left < 0: a leaf
    };
    std::vector<Node> nodes;
    std::vector<std::int32_t> root;  ///< per segment: root node, -1 while not built
    /// Bounding boxes of runs of chunk_size consecutive pixels of each segment (make_chunks),
    /// 4 values (x0, x1, y0, y1) per chunk; segment i's first chunk is chunk_base[i].
    std::vector<std::int32_t> chunk_box;
    std::vector<std::size_t> chunk_base;
    bool has(std::size_t i) const noexcept { return bx0[i] <= bx1[i]; }
};

inline constexpr std::size_t chunk_size = 32;

/// Fills the chunk boxes (for the side whose pixels stay sorted by row).
inline void make_chunks(BoundaryPixels& A) {
    const std::size_t n = A.bx0.size();
    A.chunk_base.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i)
        A.chunk_base[i + 1] = A.chunk_base[i] + (A.start[i + 1] - A.start[i] + chunk_size - 1) / chunk_size;
    A.chunk_box.assign(4 * A.chunk_base[n], 0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t c = A.chunk_base[i]; c < A.chunk_base[i + 1]; ++c) {
            const std::size_t lo = A.start[i] + (c - A.chunk_base[i]) * chunk_size;
            const std::size_t hi = std::min(A.start[i + 1], lo + chunk_size);
            std::int32_t* bx = A.chunk_box.data() + 4 * c;
            bx[0] = bx[1] = A.x[lo];
            bx[2] = bx[3] = A.y[lo];
            for (std::size_t t = lo + 1; t < hi; ++t) {
                bx[0] = std::min(bx[0], A.x[t]);
                bx[1] = std::max(bx[1], A.x[t]);
                bx[2] = std::min(bx[2], A.y[t]);
                bx[3] = std::max(bx[3], A.y[t]);
            }
        }
}

/// Collects the boundary pixels of the segments of `s` inside `r` (labels outside r are -1,
/// Segmentation::domain, so neighbours are read from the image directly). Two passes: count,
/// then fill in raster order.
/// f[x - x0] = 1 where the label at x differs from one of its 4-neighbours inside the image (rows
/// up and dn are the row itself at the image border), for x in [x0, x1) of a row of width w.
/// Blocks of 8 with a fixed trip count, so compilers vectorize it at -O2.
inline void boundary_flags(const std::int32_t* CAMO_RESTRICT row, const std::int32_t* CAMO_RESTRICT up,
                           const std::int32_t* CAMO_RESTRICT dn, int x0, int x1, int w, std::uint8_t* CAMO_RESTRICT f) {
    auto one = [&](int x) {
        const std::int32_t a = row[x];
        const std::int32_t l = x > 0 ? row[x - 1] : a, r = x + 1 < w ? row[x + 1] : a;
        f[x - x0] = static_cast<std::uint8_t>((l != a) | (r != a) | (up[x] != a) | (dn[x] != a));
    };
    int x = x0;
    if (x < x1 && x == 0) one(x++);
    const int xe = std::min(x1, w - 1);  // interior columns: both horizontal neighbours exist
    for (; x + 8 <= xe; x += 8)
        for (int i = 0; i < 8; ++i) {
            const std::int32_t a = row[x + i];
            f[x + i - x0] = static_cast<std::uint8_t>((row[x + i - 1] != a) | (row[x + i + 1] != a) | (up[x + i] != a) |
                                                      (dn[x + i] != a));
        }
    for (; x < x1; ++x) one(x);
}

/// With only >= 0, just the segment `only`, stored as segment 0 of the result.
inline BoundaryPixels extract_boundary(const Segmentation& s, const Rect& r, std::int32_t only = -1) {
    const std::size_t n = only >= 0 ? 1 : s.segments.size();
    const int w = s.labels.width(), h = s.labels.height();
    BoundaryPixels B;
    B.start.assign(n + 1, 0);
    B.bx0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.by0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.bx1.assign(n, -1);
    B.by1.assign(n, -1);
    B.root.assign(n, -1);
    std::vector<std::uint8_t> flag_row(static_cast<std::size_t>(r.w > 0 ? r.w : 0));
    auto scan = [&](auto&& fn) {
        for (int y = r.y; y < r.bottom(); ++y) {
            const std::int32_t* row = s.labels.row(y);
            const std::int32_t* up = y > 0 ? s.labels.row(y - 1) : row;
            const std::int32_t* dn = y + 1 < h ? s.labels.row(y + 1) : row;
            boundary_flags(row, up, dn, r.x, r.right(), w, flag_row.data());
            const std::uint8_t* f = flag_row.data() - r.x;
            for (int x = r.x; x < r.right(); ++x) {
                if (!f[x]) continue;
                const std::int32_t a = row[x];
                if (a < 0 || (only >= 0 && a != only)) continue;
                fn(only >= 0 ? std::size_t(0) : static_cast<std::size_t>(a), x, y);
            }
        }
    };
    scan([&](std::size_t a, int, int) { ++B.start[a + 1]; });
    for (std::size_t i = 0; i < n; ++i) B.start[i + 1] += B.start[i];
    B.x.resize(B.start.back());
    B.y.resize(B.start.back());
    std::vector<std::size_t> fill(B.start.begin(), B.start.end() - 1);
    scan([&](std::size_t a, int x, int y) {
        const std::size_t k = fill[a]++;
        B.x[k] = x;
        B.y[k] = y;
        B.bx0[a] = std::min<std::int32_t>(B.bx0[a], x);  // (newlib's int32_t is long, not int)
        B.bx1[a] = std::max<std::int32_t>(B.bx1[a], x);
        B.by0[a] = std::min<std::int32_t>(B.by0[a], y);
        B.by1[a] = std::max<std::int32_t>(B.by1[a], y);
    });
    return B;
}

inline std::int64_t sq(std::int64_t v) noexcept { return v * v; }

/// Squared distance from pixel (x, y) to the box [x0, x1] x [y0, y1].
inline std::int64_t box_dist_sq(std::int64_t x, std::int64_t y, std::int64_t x0, std::int64_t x1, std::int64_t y0,
                                std::int64_t y1) noexcept {
    const std::int64_t dx = x < x0 ? x0 - x : (x > x1 ? x - x1 : 0);
    const std::int64_t dy = y < y0 ? y0 - y : (y > y1 ? y - y1 : 0);
    return dx * dx + dy * dy;
}

/// Squared distance between the boundary boxes of segment i of A and segment j of B.
inline std::int64_t boxes_dist_sq(const BoundaryPixels& A, std::size_t i, const BoundaryPixels& B, std::size_t j) {
    const std::int64_t dx = std::max<std::int64_t>(
        0, std::max<std::int64_t>(std::int64_t(B.bx0[j]) - A.bx1[i], std::int64_t(A.bx0[i]) - B.bx1[j]));
    const std::int64_t dy = std::max<std::int64_t>(
        0, std::max<std::int64_t>(std::int64_t(B.by0[j]) - A.by1[i], std::int64_t(A.by0[i]) - B.by1[j]));
    return dx * dx + dy * dy;
}

/// Largest r >= 0 with r*r < c (c >= 1), clamped to 2^31.
inline std::int64_t radius_below(std::int64_t c) {
    if (c > (std::int64_t(1) << 62)) return std::int64_t(1) << 31;
    std::int64_t r = static_cast<std::int64_t>(std::sqrt(static_cast<double>(c)));
    while (r > 0 && r * r >= c) --r;
    while ((r + 1) * (r + 1) < c) ++r;
    return r;
}

inline constexpr std::size_t kd_leaf = 32;

/// Builds the k-d tree of segment j's boundary pixels (median splits along the wider side,
/// explicit stack). The tree's shape may differ between standard libraries (nth_element), its
/// answers do not: they are exact minima.
inline void build_tree(BoundaryPixels& B, std::size_t j) {
    const std::size_t lo = B.start[j], hi = B.start[j + 1];
    std::vector<std::pair<std::int32_t, std::int32_t>> pts(hi - lo);
    for (std::size_t t = lo; t < hi; ++t) pts[t - lo] = {B.x[t], B.y[t]};
    B.root[j] = static_cast<std::int32_t>(B.nodes.size());
    B.nodes.push_back(BoundaryPixels::Node{B.bx0[j], B.bx1[j], B.by0[j], B.by1[j], lo, hi, -1, -1});
    std::vector<std::size_t> todo(1, B.nodes.size() - 1);
    while (!todo.empty()) {
        const std::size_t id = todo.back();
        todo.pop_back();
        const BoundaryPixels::Node nd = B.nodes[id];
        if (nd.hi - nd.lo <= kd_leaf) continue;
        const bool by_x = nd.x1 - nd.x0 >= nd.y1 - nd.y0;
        const std::size_t mid = nd.lo + (nd.hi - nd.lo) / 2;
        auto* first = pts.data() + (nd.lo - lo);
        auto* nth = pts.data() + (mid - lo);
        auto* last = pts.data() + (nd.hi - lo);
        if (by_x)
            std::nth_element(first, nth, last, [](const auto& a, const auto& b) { return a.first < b.first; });
        else
            std::nth_element(first, nth, last, [](const auto& a, const auto& b) { return a.second < b.second; });
        std::int32_t child[2];
        const std::size_t range[3] = {nd.lo, mid, nd.hi};
        for (int c = 0; c < 2; ++c) {
            BoundaryPixels::Node k{std::numeric_limits<std::int32_t>::max(),
                                   -1,
                                   std::numeric_limits<std::int32_t>::max(),
                                   -1,
                                   range[c],
                                   range[c + 1],
                                   -1,
                                   -1};
            for (std::size_t t = k.lo; t < k.hi; ++t) {
                const auto& p = pts[t - lo];
                k.x0 = std::min(k.x0, p.first);
                k.x1 = std::max(k.x1, p.first);
                k.y0 = std::min(k.y0, p.second);
                k.y1 = std::max(k.y1, p.second);
            }
            child[c] = static_cast<std::int32_t>(B.nodes.size());
            B.nodes.push_back(k);
            todo.push_back(B.nodes.size() - 1);
        }
        B.nodes[id].left = child[0];
        B.nodes[id].right = child[1];
    }
    for (std::size_t t = lo; t < hi; ++t) {
        B.x[t] = pts[t - lo].first;
        B.y[t] = pts[t - lo].second;
    }
}

/// Lowers `best` to the squared distance from (px, py) to the nearest boundary pixel of segment
/// j if that is smaller.
inline void tree_nearest(const BoundaryPixels& B, std::size_t j, std::int64_t px, std::int64_t py, std::int64_t& best) {
    struct Item {
        std::int32_t node;
        std::int64_t lb;
    };
    Item stack[2 * 64];  // depth <= log2(2^31 / kd_leaf) < 32; at most one extra item per level
    int top = 0;
    const BoundaryPixels::Node* nodes = B.nodes.data();
    const std::int32_t r = B.root[j];
    stack[top++] = Item{r, box_dist_sq(px, py, nodes[r].x0, nodes[r].x1, nodes[r].y0, nodes[r].y1)};
    while (top > 0) {
        const Item it = stack[--top];
        if (it.lb >= best) continue;
        const BoundaryPixels::Node& nd = nodes[it.node];
        if (nd.left < 0) {
            for (std::size_t t = nd.lo; t < nd.hi; ++t) best = std::min(best, sq(B.x[t] - px) + sq(B.y[t] - py));
            continue;
        }
        const BoundaryPixels::Node& a = nodes[nd.left];
        const BoundaryPixels::Node& b = nodes[nd.right];
        const std::int64_t la = box_dist_sq(px, py, a.x0, a.x1, a.y0, a.y1);
        const std::int64_t lb = box_dist_sq(px, py, b.x0, b.x1, b.y0, b.y1);
        // Nearer child on top of the stack.
        if (la <= lb) {
            if (lb < best) stack[top++] = Item{nd.right, lb};
            if (la < best) stack[top++] = Item{nd.left, la};
        } else {
            if (la < best) stack[top++] = Item{nd.left, la};
            if (lb < best) stack[top++] = Item{nd.right, lb};
        }
    }
}

/// Smallest squared distance below `cutoff` between the boundary pixels of segment i of A
/// (sorted by row, with chunks) and segment j of B (its tree is built if needed); `cutoff` if
/// there is none.
/// The segments must not share a pixel.
inline std::int64_t closest_sq(const BoundaryPixels& A, std::size_t i, BoundaryPixels& B, std::size_t j,
                               std::int64_t cutoff) {
    if (!A.has(i) || !B.has(j) || cutoff <= 0) return cutoff;
    const std::int64_t rad = radius_below(cutoff);
    const std::int64_t ylo = std::int64_t(B.by0[j]) - rad, yhi = std::int64_t(B.by1[j]) + rad;
    const std::int32_t* ay = A.y.data();
    const std::int32_t* ax = A.x.data();
    const std::size_t b =
        static_cast<std::size_t>(std::lower_bound(ay + A.start[i], ay + A.start[i + 1],
                                                  static_cast<std::int32_t>(std::max<std::int64_t>(ylo, -1))) -
                                 ay);
    const std::size_t e = static_cast<std::size_t>(
        std::upper_bound(
            ay + A.start[i], ay + A.start[i + 1],
            static_cast<std::int32_t>(std::min<std::int64_t>(yhi, std::numeric_limits<std::int32_t>::max()))) -
        ay);
    if (b >= e) return cutoff;
    const std::int64_t x0 = B.bx0[j], x1 = B.bx1[j], y0 = B.by0[j], y1 = B.by1[j];
    // Chunks of i's pixels overlapping [b, e), each with a box: whole chunks are skipped when
    // their box is no closer to j's box than the best so far.
    const std::size_t c0 = A.chunk_base[i] + (b - A.start[i]) / chunk_size;
    const std::size_t c1 = A.chunk_base[i] + (e - 1 - A.start[i]) / chunk_size + 1;
    auto chunk_lb = [&](std::size_t c) {
        const std::int32_t* bx = A.chunk_box.data() + 4 * c;
        const std::int64_t dx = std::max<std::int64_t>(0, std::max<std::int64_t>(x0 - bx[1], bx[0] - x1));
        const std::int64_t dy = std::max<std::int64_t>(0, std::max<std::int64_t>(y0 - bx[3], bx[2] - y1));
        return dx * dx + dy * dy;
    };
    auto chunk_range = [&](std::size_t c, std::size_t& lo, std::size_t& hi) {
        lo = std::max(b, A.start[i] + (c - A.chunk_base[i]) * chunk_size);
        hi = std::min(e, A.start[i] + (c - A.chunk_base[i] + 1) * chunk_size);
    };
    // Seed with the pixel nearest to j's box (in the nearest chunk), so that `best` is small
    // from the start.
    std::size_t seed_chunk = c0;
    std::int64_t seed_lb = no_distance;
    for (std::size_t c = c0; c < c1; ++c) {
        const std::int64_t lb = chunk_lb(c);
        if (lb < seed_lb) {
            seed_lb = lb;
            seed_chunk = c;
        }
    }
    std::int64_t best = cutoff;
    if (seed_lb >= best) return cutoff;
    std::size_t lo, hi, seed = 0;
    chunk_range(seed_chunk, lo, hi);
    seed_lb = no_distance;
    for (std::size_t t = lo; t < hi; ++t) {
        const std::int64_t lb = box_dist_sq(ax[t], ay[t], x0, x1, y0, y1);
        if (lb < seed_lb) {
            seed_lb = lb;
            seed = t;
        }
    }
    if (B.root[j] < 0) build_tree(B, j);
    tree_nearest(B, j, ax[seed], ay[seed], best);
    for (std::size_t c = c0; c < c1 && best > 1; ++c) {  // disjoint segments are never closer than 1
        if (chunk_lb(c) >= best) continue;
        chunk_range(c, lo, hi);
        for (std::size_t t = lo; t < hi && best > 1; ++t) {
            if (t == seed || box_dist_sq(ax[t], ay[t], x0, x1, y0, y1) >= best) continue;
            tree_nearest(B, j, ax[t], ay[t], best);
        }
    }
    return best;
}

/// For each segment of `from`, the sorted ids of the `to` segments it shares a pixel with.
inline void overlaps(const Segmentation& from, const Rect& fr, const Segmentation& to, const Rect& tr,
                     std::vector<std::size_t>& off, std::vector<std::int32_t>& ids) {
    const std::size_t nf = from.segments.size();
    std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
    const int x0 = std::max(fr.x, tr.x), x1 = std::min(fr.right(), tr.right());
    const int y0 = std::max(fr.y, tr.y), y1 = std::min(fr.bottom(), tr.bottom());
    for (int y = y0; y < y1; ++y) {
        const std::int32_t* a = from.labels.row(y);
        const std::int32_t* b = to.labels.row(y);
        for (int x = x0; x < x1; ++x) {
            if (a[x] < 0 || b[x] < 0) continue;
            const std::pair<std::int32_t, std::int32_t> p(a[x], b[x]);
            if (pairs.empty() || pairs.back() != p) pairs.push_back(p);
        }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    off.assign(nf + 1, 0);
    ids.resize(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        ++off[static_cast<std::size_t>(pairs[k].first) + 1];
        ids[k] = pairs[k].second;
    }
    for (std::size_t i = 0; i < nf; ++i) off[i + 1] += off[i];
}

inline Status check_pair(const Segmentation& from, const Segmentation& to) {
    CAMO_DETAIL_CHECK(check_segmentation("from", from));
    CAMO_DETAIL_CHECK(check_segmentation("to", to));
    return check_same_size("from labels", from.labels.cview(), "to labels", to.labels.cview());
}

using NearCand = std::pair<std::int64_t, std::int32_t>;  // (distance^2 or bound^2, id)

/// The k nearest `to` segments of `from` segment i among the boundary pixels in B (and the
/// overlaps ob..oe, at distance 0), into `top` (sorted by (d^2, id)).
inline void nearest_of(const BoundaryPixels& A, std::size_t i, BoundaryPixels& B, const std::int32_t* ob,
                       const std::int32_t* oe, std::size_t k, std::vector<NearCand>& cand, std::vector<NearCand>& top) {
    top.clear();
    for (const std::int32_t* o = ob; o != oe && top.size() < k; ++o) top.push_back(NearCand{0, *o});
    if (top.size() >= k || !A.has(i)) return;
    cand.clear();
    const std::size_t nt = B.bx0.size();
    for (std::size_t j = 0; j < nt; ++j) {
        if (!B.has(j) || std::binary_search(ob, oe, static_cast<std::int32_t>(j))) continue;
        cand.push_back(NearCand{boxes_dist_sq(A, i, B, j), static_cast<std::int32_t>(j)});
    }
    std::sort(cand.begin(), cand.end());
    for (const NearCand& c : cand) {
        std::int64_t cutoff = no_distance;
        if (top.size() == k) {
            if (top.back() < c) break;  // every later candidate is bounded below by c
            // Entering the top needs (d^2, id) < top.back().
            cutoff = c.second < top.back().second ? top.back().first + 1 : top.back().first;
        }
        const std::int64_t d = closest_sq(A, i, B, static_cast<std::size_t>(c.second), cutoff);
        if (d >= cutoff) continue;
        const NearCand e{d, c.second};
        top.insert(std::lower_bound(top.begin(), top.end(), e), e);
        if (top.size() > k) top.pop_back();
    }
}

/// The engine of nearest_segments(), its argument checks included: returns its error, never raises.
inline Expected<std::vector<std::vector<SegmentDistance>>> nearest_segments_impl(const Segmentation& from,
                                                                                 const Segmentation& to, int k) {
    CAMO_DETAIL_CHECK(detail::check_pair(from, to));
    if (k < 1) return detail::error(Errc::invalid_argument, "k = ", k, " is not allowed: must be at least 1");
    const Rect fr = detail::label_rect(from), tr = detail::label_rect(to);
    CAMO_DETAIL_CHECK(detail::check_labels("from", from, fr));
    CAMO_DETAIL_CHECK(detail::check_labels("to", to, tr));
    detail::BoundaryPixels A = detail::extract_boundary(from, fr);
    detail::make_chunks(A);
    std::vector<std::size_t> ooff;
    std::vector<std::int32_t> oids;
    detail::overlaps(from, fr, to, tr, ooff, oids);
    const std::size_t nf = from.segments.size();
    const std::size_t kk = static_cast<std::size_t>(k);
    std::vector<std::vector<SegmentDistance>> result(nf);
    std::vector<detail::NearCand> cand, top;
    std::vector<std::size_t> pending(nf), next;
    for (std::size_t i = 0; i < nf; ++i) pending[i] = i;
    // First a window: from's rectangle grown by a margin, inside to's rectangle. A segment whose
    // k-th distance D found there does not prove exact (something outside might be nearer) is
    // searched again in a window covering its boundary box grown by D + 1: the k-th distance
    // over a larger window is at most D, so that second search is exact.
    auto clip = [&](long long x0, long long y0, long long x1, long long y1) {
        x0 = std::max<long long>(x0, tr.x);
        y0 = std::max<long long>(y0, tr.y);
        x1 = std::min<long long>(x1, tr.right());
        y1 = std::min<long long>(y1, tr.bottom());
        return x1 > x0 && y1 > y0 ? Rect{static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0),
                                         static_cast<int>(y1 - y0)}
                                  : Rect{tr.x, tr.y, 0, 0};
    };
    const long long m0 = std::max(24, std::max(fr.w, fr.h) / 4);
    Rect win = clip(fr.x - m0, fr.y - m0, fr.right() + m0, fr.bottom() + m0);
    while (!pending.empty()) {
        const bool has_left = win.x > tr.x, has_right = win.right() < tr.right();
        const bool has_top = win.y > tr.y, has_bottom = win.bottom() < tr.bottom();
        const bool whole = !has_left && !has_right && !has_top && !has_bottom;
        detail::BoundaryPixels B = detail::extract_boundary(to, whole ? tr : win);
        next.clear();
        bool need_whole = false;
        long long nx0 = win.x, ny0 = win.y, nx1 = win.right(), ny1 = win.bottom();
        for (std::size_t i : pending) {
            const std::int32_t* ob = oids.data() + ooff[i];
            const std::int32_t* oe = oids.data() + ooff[i + 1];
            detail::nearest_of(A, i, B, ob, oe, kk, cand, top);
            bool exact = whole || !A.has(i) || (top.size() == kk && top.back().first == 0);
            if (!exact) {
                // Every `to` pixel outside the window is at least `gap` away from segment i.
                std::int64_t gap = detail::no_distance;
                if (has_left) gap = std::min<std::int64_t>(gap, std::int64_t(A.bx0[i]) - (win.x - 1));
                if (has_right) gap = std::min<std::int64_t>(gap, std::int64_t(win.right()) - A.bx1[i]);
                if (has_top) gap = std::min<std::int64_t>(gap, std::int64_t(A.by0[i]) - (win.y - 1));
                if (has_bottom) gap = std::min<std::int64_t>(gap, std::int64_t(win.bottom()) - A.by1[i]);
                exact = gap > 0 && top.size() == kk && top.back().first < gap * gap;
            }
            if (!exact) {
                next.push_back(i);
                if (top.size() < kk) {
                    need_whole = true;
                } else {
                    const long long m = detail::radius_below(top.back().first + 1) + 2;  // > sqrt(D^2) + 1
                    nx0 = std::min<long long>(nx0, A.bx0[i] - m);
                    ny0 = std::min<long long>(ny0, A.by0[i] - m);
                    nx1 = std::max<long long>(nx1, A.bx1[i] + 1 + m);
                    ny1 = std::max<long long>(ny1, A.by1[i] + 1 + m);
                }
                continue;
            }
            auto& out = result[i];
            out.reserve(top.size());
            for (const detail::NearCand& c : top) {
                SegmentDistance sd;
                sd.id = c.second;
                sd.distance_sq = c.first;
                sd.distance = std::sqrt(static_cast<double>(c.first));
                out.push_back(sd);
            }
        }
        pending.swap(next);
        const Rect grown = need_whole ? tr : clip(nx0, ny0, nx1, ny1);
        win = grown == win ? tr : grown;  // (cannot happen: a failed check means the window grows)
    }
    return result;
}

/// For every segment of `from` (index = its id), the k segments of `to` with the smallest closest
/// distance, ascending, ties to the lower id, each with its distance. Exact. Fewer than k when
/// `to` has fewer segments (segments without pixels are never returned). `from` and `to` may be
/// the same segmentation (each segment is then its own nearest, at distance 0).
/// The search first looks only at the `to` pixels in a window around `from`'s domain (grown by
/// a quarter of its larger side, at least 24 pixels); a segment whose k-th distance D there is
/// not below the distance to the outside of the window is searched again in the window of its
/// boundary box grown by D + 1 (exact, since D bounds the true k-th distance from above).
/// Errors: empty segmentations, label images of different sizes, labels out of range, k < 1.
inline Expected<std::vector<std::vector<SegmentDistance>>> nearest_segments(const Segmentation& from,
                                                                            const Segmentation& to, int k) {
    return detail::raise(detail::nearest_segments_impl(from, to, k));
}

/// The engine of closest_distance(), its argument checks included: returns its error, never raises.
inline Expected<double> closest_distance_impl(const Segmentation& a, int i, const Segmentation& b, int j) {
    CAMO_DETAIL_CHECK(detail::check_pair(a, b));
    if (i < 0 || static_cast<std::size_t>(i) >= a.segments.size())
        return detail::error(Errc::out_of_bounds, "i = ", i, " is not allowed: must be a segment id in [0, ",
                             a.segments.size(), ")");
    if (j < 0 || static_cast<std::size_t>(j) >= b.segments.size())
        return detail::error(Errc::out_of_bounds, "j = ", j, " is not allowed: must be a segment id in [0, ",
                             b.segments.size(), ")");
    const Rect ar = detail::label_rect(a), br = detail::label_rect(b);
    CAMO_DETAIL_CHECK(detail::check_labels("a", a, ar));
    CAMO_DETAIL_CHECK(detail::check_labels("b", b, br));
    const int x0 = std::max(ar.x, br.x), x1 = std::min(ar.right(), br.right());
    const int y0 = std::max(ar.y, br.y), y1 = std::min(ar.bottom(), br.bottom());
    for (int y = y0; y < y1; ++y) {
        const std::int32_t* ra = a.labels.row(y);
        const std::int32_t* rb = b.labels.row(y);
        for (int x = x0; x < x1; ++x)
            if (ra[x] == i && rb[x] == j) return 0.0;
    }
    detail::BoundaryPixels A = detail::extract_boundary(a, ar, i);
    detail::make_chunks(A);
    detail::BoundaryPixels B = detail::extract_boundary(b, br, j);
    const std::int64_t d = detail::closest_sq(A, 0, B, 0, detail::no_distance);
    if (d == detail::no_distance) return std::numeric_limits<double>::infinity();
    return std::sqrt(static_cast<double>(d));
}

/// The closest Euclidean distance between segment i of `a` and segment j of `b` (which may be
/// the same segmentation): 0 if they share a pixel, 1 if they touch; +infinity if either has no
/// pixel. Errors: empty segmentations, different sizes, labels or ids out of range.
inline Expected<double> closest_distance(const Segmentation& a, int i, const Segmentation& b, int j) {
    return detail::raise(detail::closest_distance_impl(a, i, b, j));
}

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_DISTANCE_HPP
