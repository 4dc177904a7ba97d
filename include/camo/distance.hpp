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
// The search works on squared integer distances (exact, and deterministic). For a pair (S, T)
// with a cutoff c ("only distances below c matter"): T's boundary pixels are indexed by row; S's
// boundary pixels (sorted by row) outside the band of rows within sqrt(c) of T's bounding box are
// skipped, and so is every p whose distance to T's bounding box is no smaller than the best found
// so far; for the others the rows of T are scanned outwards from p's row, each by binary search
// for p's column, and the scan stops once the row distance alone reaches the best. For the k
// nearest segments of S, the candidates T are taken in order of the lower bound "distance between
// bounding boxes" and the loop stops as soon as that bound exceeds the k-th best so far; each
// candidate is searched with the k-th best as the cutoff, so far candidates cost almost nothing.
#ifndef CAMO_DISTANCE_HPP
#define CAMO_DISTANCE_HPP

#include "error.hpp"
#include "image.hpp"
#include "segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

CAMO_NAMESPACE_BEGIN

/// One neighbour in the result of nearest_segments.
struct SegmentDistance {
    int id = 0;               ///< segment id in the `to` segmentation
    double distance = 0;      ///< closest Euclidean distance (pixel centres)
    std::int64_t distance_sq = 0;  ///< its exact square (an integer)
};

namespace detail {

inline constexpr std::int64_t no_distance = std::numeric_limits<std::int64_t>::max();

/// Boundary pixels of every segment (sorted by row, then column), their bounding boxes and,
/// optionally, an index of where each row starts.
struct BoundaryPixels {
    std::vector<std::size_t> start;  ///< n+1 offsets into x, y
    std::vector<std::int32_t> x, y;
    std::vector<std::int32_t> bx0, bx1, by0, by1;  ///< bbox of the boundary pixels (bx0 > bx1: none)
    std::vector<std::size_t> row_base;  ///< per segment: first entry in rows
    std::vector<std::size_t> rows;      ///< per segment, by1-by0+2 offsets: row r starts at rows[base+r-by0]
    bool has(int i) const noexcept { return bx0[static_cast<std::size_t>(i)] <= bx1[static_cast<std::size_t>(i)]; }
};

/// Collects the boundary pixels of the segments of `s` inside `r` (labels outside r are -1).
inline BoundaryPixels extract_boundary(const Segmentation& s, const Rect& r, bool row_index) {
    const std::size_t n = s.segments.size();
    const int w = s.labels.width(), h = s.labels.height();
    BoundaryPixels B;
    B.start.assign(n + 1, 0);
    B.bx0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.by0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.bx1.assign(n, -1);
    B.by1.assign(n, -1);
    // One pass collects (label, x, y) of the boundary pixels in raster order; a stable counting
    // sort by label then gives each segment's list sorted by row, then column. Labels outside
    // r are -1 (Segmentation::domain), so neighbours are read from the image directly.
    struct Px {
        std::int32_t a, x, y;
    };
    std::vector<Px> found;
    for (int y = r.y; y < r.bottom(); ++y) {
        const std::int32_t* row = s.labels.row(y);
        const std::int32_t* up = y > 0 ? s.labels.row(y - 1) : row;
        const std::int32_t* dn = y + 1 < h ? s.labels.row(y + 1) : row;
        for (int x = r.x; x < r.right(); ++x) {
            const std::int32_t a = row[x];
            if (a < 0) continue;
            const std::int32_t lft = x > 0 ? row[x - 1] : a, rgt = x + 1 < w ? row[x + 1] : a;
            if ((lft != a) | (rgt != a) | (up[x] != a) | (dn[x] != a)) found.push_back(Px{a, x, y});
        }
    }
    for (const Px& p : found) ++B.start[static_cast<std::size_t>(p.a) + 1];
    for (std::size_t i = 0; i < n; ++i) B.start[i + 1] += B.start[i];
    B.x.resize(found.size());
    B.y.resize(found.size());
    {
        std::vector<std::size_t> fill(B.start.begin(), B.start.end() - 1);
        for (const Px& p : found) {
            const std::size_t ua = static_cast<std::size_t>(p.a);
            const std::size_t k = fill[ua]++;
            B.x[k] = p.x;
            B.y[k] = p.y;
            B.bx0[ua] = std::min(B.bx0[ua], p.x);
            B.bx1[ua] = std::max(B.bx1[ua], p.x);
            B.by0[ua] = std::min(B.by0[ua], p.y);
            B.by1[ua] = std::max(B.by1[ua], p.y);
        }
    }
    if (row_index) {
        B.row_base.assign(n, 0);
        std::size_t total = 0;
        for (std::size_t i = 0; i < n; ++i) {
            B.row_base[i] = total;
            if (B.bx0[i] <= B.bx1[i]) total += static_cast<std::size_t>(B.by1[i] - B.by0[i]) + 2;
        }
        B.rows.assign(total, 0);
        for (std::size_t i = 0; i < n; ++i) {
            if (B.bx0[i] > B.bx1[i]) continue;
            const std::size_t base = B.row_base[i];
            const int nrows = B.by1[i] - B.by0[i] + 1;
            std::size_t k = B.start[i];
            for (int rr = 0; rr <= nrows; ++rr) {
                while (k < B.start[i + 1] && B.y[k] < B.by0[i] + rr) ++k;
                B.rows[base + static_cast<std::size_t>(rr)] = k;
            }
        }
    }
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

/// Squared distance between boxes a and b (pixel centres).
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

/// Nearest boundary pixel of segment j (row-indexed in B) to (px, py): lowers `best`.
inline void nearest_in(const BoundaryPixels& B, std::size_t j, std::int64_t px, std::int64_t py, std::int64_t& best) {
    const std::int64_t y0 = B.by0[j], y1 = B.by1[j];
    const std::size_t base = B.row_base[j];
    const std::int32_t* xs = B.x.data();
    auto scan_row = [&](std::int64_t yy, std::int64_t dy2) {
        const std::size_t b = B.rows[base + static_cast<std::size_t>(yy - y0)];
        const std::size_t e = B.rows[base + static_cast<std::size_t>(yy - y0) + 1];
        if (b == e) return;
        const std::int32_t* it = std::lower_bound(xs + b, xs + e, static_cast<std::int32_t>(px));
        if (it != xs + e) best = std::min(best, dy2 + sq(*it - px));
        if (it != xs + b) best = std::min(best, dy2 + sq(*(it - 1) - px));
    };
    const std::int64_t yc = std::min(std::max(py, y0), y1);
    for (std::int64_t yy = yc; yy <= y1; ++yy) {
        const std::int64_t dy2 = sq(yy - py);
        if (dy2 >= best) break;
        scan_row(yy, dy2);
    }
    for (std::int64_t yy = yc - 1; yy >= y0; --yy) {
        const std::int64_t dy2 = sq(py - yy);
        if (dy2 >= best) break;
        scan_row(yy, dy2);
    }
}

/// Smallest squared distance below `cutoff` between the boundary pixels of segment i (of A) and
/// segment j (of B, row-indexed); `cutoff` if there is none.
inline std::int64_t closest_sq(const BoundaryPixels& A, std::size_t i, const BoundaryPixels& B, std::size_t j,
                               std::int64_t cutoff) {
    if (A.bx0[i] > A.bx1[i] || B.bx0[j] > B.bx1[j] || cutoff <= 0) return cutoff;
    const std::int64_t rad = radius_below(cutoff);
    const std::int64_t ylo = std::int64_t(B.by0[j]) - rad, yhi = std::int64_t(B.by1[j]) + rad;
    const std::int32_t* ay = A.y.data();
    const std::int32_t* ax = A.x.data();
    const std::size_t b = static_cast<std::size_t>(
        std::lower_bound(ay + A.start[i], ay + A.start[i + 1], static_cast<std::int32_t>(std::max<std::int64_t>(ylo, -1))) -
        ay);
    const std::size_t e = static_cast<std::size_t>(
        std::upper_bound(ay + A.start[i], ay + A.start[i + 1],
                         static_cast<std::int32_t>(std::min<std::int64_t>(yhi, std::numeric_limits<std::int32_t>::max()))) -
        ay);
    if (b >= e) return cutoff;
    const std::int64_t x0 = B.bx0[j], x1 = B.bx1[j], y0 = B.by0[j], y1 = B.by1[j];
    // Seed with the pixel nearest to j's box, so that `best` is small from the start.
    std::size_t seed = b;
    std::int64_t seed_lb = no_distance;
    for (std::size_t t = b; t < e; ++t) {
        const std::int64_t lb = box_dist_sq(ax[t], ay[t], x0, x1, y0, y1);
        if (lb < seed_lb) {
            seed_lb = lb;
            seed = t;
        }
    }
    std::int64_t best = cutoff;
    if (seed_lb >= best) return cutoff;
    nearest_in(B, j, ax[seed], ay[seed], best);
    for (std::size_t t = b; t < e; ++t) {
        if (t == seed) continue;
        if (box_dist_sq(ax[t], ay[t], x0, x1, y0, y1) >= best) continue;
        nearest_in(B, j, ax[t], ay[t], best);
        if (best <= 1) break;  // disjoint segments are never closer than adjacent pixels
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
    CAMO_TRY(check_segmentation("from", from));
    CAMO_TRY(check_segmentation("to", to));
    return check_same_size("from labels", from.labels.cview(), "to labels", to.labels.cview());
}

}  // namespace detail

/// For every segment of `from` (index = its id), the k segments of `to` with the smallest closest
/// distance, ascending, ties to the lower id, each with its distance. Exact. Fewer than k when
/// `to` has fewer segments (segments without pixels are never returned). `from` and `to` may be
/// the same segmentation (each segment is then its own nearest, at distance 0).
/// Errors: empty segmentations, label images of different sizes, labels out of range, k < 1.
inline Expected<std::vector<std::vector<SegmentDistance>>> nearest_segments(const Segmentation& from,
                                                                             const Segmentation& to, int k) {
    CAMO_TRY(detail::check_pair(from, to));
    if (k < 1)
        return detail::raise(
            detail::error(Errc::invalid_argument, "k = ", k, " is not allowed: must be at least 1"));
    const Rect fr = detail::label_rect(from), tr = detail::label_rect(to);
    CAMO_TRY(detail::check_labels("from", from, fr));
    CAMO_TRY(detail::check_labels("to", to, tr));
    const detail::BoundaryPixels A = detail::extract_boundary(from, fr, false);
    const detail::BoundaryPixels B = detail::extract_boundary(to, tr, true);
    std::vector<std::size_t> ooff;
    std::vector<std::int32_t> oids;
    detail::overlaps(from, fr, to, tr, ooff, oids);
    const std::size_t nf = from.segments.size(), nt = to.segments.size();
    const std::size_t kk = static_cast<std::size_t>(k);
    std::vector<std::vector<SegmentDistance>> result(nf);
    using Cand = std::pair<std::int64_t, std::int32_t>;  // (distance^2 or bound^2, id)
    std::vector<Cand> cand, top;
    cand.reserve(nt);
    for (std::size_t i = 0; i < nf; ++i) {
        top.clear();
        const std::int32_t* ob = oids.data() + ooff[i];
        const std::int32_t* oe = oids.data() + ooff[i + 1];
        for (const std::int32_t* o = ob; o != oe && top.size() < kk; ++o) top.push_back(Cand{0, *o});
        if (top.size() < kk && A.has(static_cast<int>(i))) {
            cand.clear();
            for (std::size_t j = 0; j < nt; ++j) {
                if (!B.has(static_cast<int>(j))) continue;
                if (std::binary_search(ob, oe, static_cast<std::int32_t>(j))) continue;
                cand.push_back(Cand{detail::boxes_dist_sq(A, i, B, j), static_cast<std::int32_t>(j)});
            }
            std::sort(cand.begin(), cand.end());
            for (const Cand& c : cand) {
                std::int64_t cutoff = detail::no_distance;
                if (top.size() == kk) {
                    if (top.back() < c) break;  // every later candidate is bounded below by c
                    // Entering the top needs (d^2, id) < top.back().
                    cutoff = c.second < top.back().second ? top.back().first + 1 : top.back().first;
                }
                const std::int64_t d = detail::closest_sq(A, i, B, static_cast<std::size_t>(c.second), cutoff);
                if (d >= cutoff) continue;
                const Cand e{d, c.second};
                auto pos = std::lower_bound(top.begin(), top.end(), e);
                top.insert(pos, e);
                if (top.size() > kk) top.pop_back();
            }
        }
        auto& out = result[i];
        out.reserve(top.size());
        for (const Cand& c : top) {
            SegmentDistance sd;
            sd.id = c.second;
            sd.distance_sq = c.first;
            sd.distance = std::sqrt(static_cast<double>(c.first));
            out.push_back(sd);
        }
    }
    return result;
}

/// The closest Euclidean distance between segment i of `a` and segment j of `b` (which may be
/// the same segmentation): 0 if they share a pixel, 1 if they touch; +infinity if either has no
/// pixel. Errors: empty segmentations, different sizes, labels or ids out of range.
inline Expected<double> closest_distance(const Segmentation& a, int i, const Segmentation& b, int j) {
    CAMO_TRY(detail::check_pair(a, b));
    if (i < 0 || static_cast<std::size_t>(i) >= a.segments.size())
        return detail::raise(detail::error(Errc::out_of_bounds, "i = ", i, " is not allowed: must be a segment id in [0, ",
                                           a.segments.size(), ")"));
    if (j < 0 || static_cast<std::size_t>(j) >= b.segments.size())
        return detail::raise(detail::error(Errc::out_of_bounds, "j = ", j, " is not allowed: must be a segment id in [0, ",
                                           b.segments.size(), ")"));
    const Rect ar = detail::label_rect(a), br = detail::label_rect(b);
    CAMO_TRY(detail::check_labels("a", a, ar));
    CAMO_TRY(detail::check_labels("b", b, br));
    const int x0 = std::max(ar.x, br.x), x1 = std::min(ar.right(), br.right());
    const int y0 = std::max(ar.y, br.y), y1 = std::min(ar.bottom(), br.bottom());
    for (int y = y0; y < y1; ++y) {
        const std::int32_t* ra = a.labels.row(y);
        const std::int32_t* rb = b.labels.row(y);
        for (int x = x0; x < x1; ++x)
            if (ra[x] == i && rb[x] == j) return 0.0;
    }
    const detail::BoundaryPixels A = detail::extract_boundary(a, ar, false);
    const detail::BoundaryPixels B = detail::extract_boundary(b, br, true);
    const std::int64_t d =
        detail::closest_sq(A, static_cast<std::size_t>(i), B, static_cast<std::size_t>(j), detail::no_distance);
    if (d == detail::no_distance) return std::numeric_limits<double>::infinity();
    return std::sqrt(static_cast<double>(d));
}

CAMO_NAMESPACE_END

#endif  // CAMO_DISTANCE_HPP
