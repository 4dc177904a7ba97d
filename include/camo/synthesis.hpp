// camo - camouflaged foreground synthesis (paper section 4, second half).
// SPDX-License-Identifier: MIT
//
// The figure region is dressed in background texture so that its luminance layout follows the
// optimised segment map (the only clue left). It is the analogy of Hertzmann et al. 2001: a
// database of patch pairs (t, s) -- t the CIELab texture patch, s the segment-map luminance patch
// -- is taken from the background; for each query position in the figure we form (t_q, s_q) from
// what is known (the target map everywhere, texture where it already exists) and paste the texture
// of the best pair under
//     alpha * D(s, s_q) + (1 - alpha) * D(t, t_q),   alpha = 1 if t_q is empty, 0.7 otherwise,
// D the mean squared difference over the pixels that count (all of s, the known pixels of t).
//
// Order (what makes it work): a bucket queue always takes the query window with the most known
// pixels. Phase 1, the scaffold, only takes windows centred on the boundaries of the target map
// (including the figure's outer outline, whose windows see the real background around it: that is
// how the outline is matched to its surroundings). Phase 2 fills the interiors in the same order.
// Overlaps are joined along min-cut seams (Kwatra et al. 2003) computed with camo::MaxFlow, and a
// coherence candidate (continue a neighbour's source, Ashikhmin 2001) is taken when it is nearly as
// good as the database match, so whole structures are copied at their own scale.
//
// Every output pixel of the region records its provenance: the index y*width+x of the background
// pixel it was copied from. The composite copies the original background bytes, so the figure
// wears nothing but background pixels.
#ifndef CAMO_SYNTHESIS_HPP
#define CAMO_SYNTHESIS_HPP

#include "image.hpp"
#include "maxflow.hpp"
#include "nnsearch.hpp"
#include "progress.hpp"
#include "random.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

CAMO_NAMESPACE_BEGIN

struct SynthesisOptions {
    int patch_size = 7;                    ///< odd, >= 3: the side of the patch pairs
    SearchMode search = SearchMode::accelerated;  ///< exact brute force or PCA + k-means
    int clusters = 1000;                   ///< k-means clusters of the accelerated search (capped by database size)
    double pca_energy = 0.8;               ///< share of the variance the PCA keeps
    double alpha_known = 0.7;              ///< segment-map weight when the query has texture
    double covered_bonus = 4.0;            ///< prefer sources under the figures: subtracted from their distance
    /// Prefer sources near the figures: added to a source's distance, per image diagonal of its
    /// distance to the nearest figure pixel (0: anywhere is as good; the sky across the image
    /// then dresses a figure on a cliff in the sky's texture).
    double distance_penalty = 24.0;
    double coherence = 0.25;               ///< take a neighbour-continuing source if within (1 + c) of the best match
    std::size_t max_database_rows = 24000; ///< database size cap (rows are subsampled evenly beyond it)
    int boundary_stride = 1;               ///< sampling step along background segment boundaries
    int interior_stride = 4;               ///< sampling step inside background segments
    bool seams = true;                     ///< min-cut seams (false: new pixels only, no seam optimisation)
    bool stage_images = true;              ///< fill SynthesisResult::scaffold and ::seams (false: leave them empty)
    int seam_sweeps = 2;                   ///< global seam refinement: expansion sweeps over the pasted offsets (0: off)
    double map_weight = 2.0;               ///< refinement: cost per pixel and L* unit of segment-map mismatch
    std::uint64_t seed = 1;
    ProgressFn progress;
};

struct SynthesisInput {
    ConstImageView<std::uint8_t> background_rgb;  ///< 3 or 4 channels (sources are copied from here)
    ConstImageView<float> background_lab;         ///< 3 channels, same size
    ConstImageView<float> background_map;         ///< segment-map luminance of the whole background (uncovered)
    ConstImageView<float> target_map;             ///< wanted map: optimised figure map inside region, background map outside
    ConstImageView<std::uint8_t> region;          ///< nonzero: pixels to synthesise (all figures)
};

struct SynthesisResult {
    Image<std::uint8_t> image;      ///< composite: background with the region synthesised (3 channels)
    Image<std::int32_t> provenance; ///< source pixel index y*width+x for region pixels, -1 elsewhere
    Image<std::uint8_t> scaffold;   ///< stage image: the scaffold alone over a dimmed background
    Image<std::uint8_t> seams;      ///< stage image: seams between copied pieces, drawn in red
    std::size_t database_rows = 0;
    int clusters = 0;
    std::size_t scaffold_patches = 0, interior_patches = 0, coherent_patches = 0;
    double mean_match_distance = 0;
};

namespace detail {

struct SynthState {
    int w = 0, h = 0, P = 7, r = 3;
    const float* lab = nullptr;   // packed 3 channels
    const float* bmap = nullptr;  // packed
    const float* tmap = nullptr;  // packed
    std::vector<std::uint8_t> region;  // 1 = to synthesise
    std::vector<std::int32_t> prov;    // source index, -1 unknown / outside
    std::vector<std::uint8_t> covered; // 1 = background pixel under a figure
};

/// Known texture at pixel i (outside the region: the background itself).
inline const float* known_lab(const SynthState& s, std::size_t i) {
    if (!s.region[i]) return s.lab + 3 * i;
    if (s.prov[i] < 0) return nullptr;
    return s.lab + 3 * std::size_t(s.prov[i]);
}

/// Builds the query vector and weights of the window centred at (cx, cy).
/// Layout: P*P segment-map values, then P*P*3 Lab values. Returns the number of known pixels.
inline int build_query(const SynthState& s, int cx, int cy, double alpha_known, float* q, float* wts) {
    const int P = s.P, r = s.r, n = P * P;
    int known = 0, inside = 0;
    for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
            const int x = cx + dx, y = cy + dy;
            const int k = (dy + r) * P + (dx + r);
            if (x < 0 || y < 0 || x >= s.w || y >= s.h) {
                q[k] = 0;
                wts[k] = 0;
                for (int c = 0; c < 3; ++c) q[n + 3 * k + c] = 0, wts[n + 3 * k + c] = 0;
                continue;
            }
            ++inside;
            const std::size_t i = std::size_t(y) * std::size_t(s.w) + std::size_t(x);
            q[k] = s.tmap[i];
            wts[k] = 1;
            const float* t = known_lab(s, i);
            for (int c = 0; c < 3; ++c) {
                q[n + 3 * k + c] = t ? t[c] : 0.0f;
                wts[n + 3 * k + c] = t ? 1.0f : 0.0f;
            }
            known += t != nullptr;
        }
    const double alpha = known ? alpha_known : 1.0;
    const float ws = static_cast<float>(alpha / std::max(1, inside));
    const float wt = known ? static_cast<float>((1.0 - alpha) / (3.0 * known)) : 0.0f;
    for (int k = 0; k < n; ++k) wts[k] *= ws;
    for (int k = n; k < 4 * n; ++k) wts[k] *= wt;
    return known;
}

/// The patch-pair vector of the background window centred at (cx, cy) (fully inside).
inline void build_row(const SynthState& s, int cx, int cy, float* v) {
    const int P = s.P, r = s.r, n = P * P;
    for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
            const std::size_t i = std::size_t(cy + dy) * std::size_t(s.w) + std::size_t(cx + dx);
            const int k = (dy + r) * P + (dx + r);
            v[k] = s.bmap[i];
            for (int c = 0; c < 3; ++c) v[n + 3 * k + c] = s.lab[3 * i + std::size_t(c)];
        }
}

inline double weighted_distance(const float* a, const float* q, const float* w, int dim) {
    double d = 0;
    for (int k = 0; k < dim; ++k) {
        const double t = double(a[k]) - double(q[k]);
        d += double(w[k]) * t * t;
    }
    return d;
}

struct PasteRecord {
    int tx, ty;  ///< window centre in the target
    int ox, oy;  ///< source offset
};

/// Seam cost of neighbours p, q (pixel indices) carrying offsets a and b (Kwatra et al. 2003):
/// |I(p+a) - I(p+b)| + |I(q+a) - I(q+b)| in CIELab; 0 when a == b.
inline double seam_cost(const SynthState& s, int px, int py, int qx, int qy, int ax, int ay, int bx, int by) {
    if (ax == bx && ay == by) return 0.0;
    auto lab_at = [&](int x, int y) -> const float* {
        if (x < 0 || y < 0 || x >= s.w || y >= s.h) return nullptr;
        return s.lab + 3 * (std::size_t(y) * std::size_t(s.w) + std::size_t(x));
    };
    double c = 1e-3;
    const int P[2][2] = {{px, py}, {qx, qy}};
    for (const auto& pt : P) {
        const float* A = lab_at(pt[0] + ax, pt[1] + ay);
        const float* B = lab_at(pt[0] + bx, pt[1] + by);
        if (!A || !B) {
            c += 1e3;
            continue;
        }
        double d2 = 0;
        for (int ch = 0; ch < 3; ++ch) d2 += double(A[ch] - B[ch]) * double(A[ch] - B[ch]);
        c += std::sqrt(d2);
    }
    return c;
}

/// Global seam optimisation after the greedy fill: alpha-expansion over the offsets that were
/// pasted, each move restricted to the windows that used that offset (dilated by the patch
/// radius). Energy: sum over region pixels of map_weight * |S_B(p + o_p) - T(p)| plus the seam
/// cost of every 4-neighbour pair (pixels outside the region keep offset 0: the real background).
/// The seam cost obeys the triangle inequality, so every expansion move is an exact min-cut and
/// the energy never rises.
inline void refine_seams(SynthState& s, const std::vector<PasteRecord>& pastes, const SynthesisOptions& o) {
    const int w = s.w, h = s.h, r = s.r;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    // distinct offsets in first-use order, with their windows
    std::vector<std::pair<int, int>> labels;
    std::vector<std::vector<int>> windows;  // indices into pastes
    {
        std::vector<std::pair<std::pair<int, int>, int>> keyed;
        keyed.reserve(pastes.size());
        for (std::size_t i = 0; i < pastes.size(); ++i) keyed.push_back({{pastes[i].ox, pastes[i].oy}, int(i)});
        std::stable_sort(keyed.begin(), keyed.end(),
                         [](const std::pair<std::pair<int, int>, int>& a, const std::pair<std::pair<int, int>, int>& b) {
                             return a.first < b.first;
                         });
        std::vector<std::pair<int, int>> first_use;  // (first paste index, group index)
        for (std::size_t i = 0; i < keyed.size();) {
            std::size_t j = i;
            std::vector<int> group;
            while (j < keyed.size() && keyed[j].first == keyed[i].first) group.push_back(keyed[j++].second);
            first_use.push_back({group.front(), int(labels.size())});
            labels.push_back(keyed[i].first);
            windows.push_back(group);
            i = j;
        }
        std::sort(first_use.begin(), first_use.end());
        std::vector<std::pair<int, int>> l2;
        std::vector<std::vector<int>> w2;
        for (const auto& f : first_use) {
            l2.push_back(labels[std::size_t(f.second)]);
            w2.push_back(windows[std::size_t(f.second)]);
        }
        labels.swap(l2);
        windows.swap(w2);
    }
    std::vector<int> node(N, -1);
    std::vector<std::int32_t> members;
    MaxFlow<double> g;
    auto off_of = [&](std::size_t i, int& ox, int& oy) {
        if (!s.region[i] || s.prov[i] < 0) {
            ox = oy = 0;
            return;
        }
        ox = s.prov[i] % w - int(i % std::size_t(w));
        oy = s.prov[i] / w - int(i / std::size_t(w));
    };
    auto data_cost = [&](int x, int y, int ox, int oy) {
        const int sx = x + ox, sy = y + oy;
        if (sx < 0 || sy < 0 || sx >= w || sy >= h) return 1e9;
        const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
        const std::size_t j = std::size_t(sy) * std::size_t(w) + std::size_t(sx);
        return o.map_weight * std::fabs(double(s.bmap[j]) - double(s.tmap[i]));
    };
    const int reach = r + 2;
    for (int sweep = 0; sweep < o.seam_sweeps; ++sweep) {
        for (std::size_t L = 0; L < labels.size(); ++L) {
            const int ax = labels[L].first, ay = labels[L].second;
            members.clear();
            for (int pi : windows[L]) {
                const PasteRecord& pr = pastes[std::size_t(pi)];
                for (int y = std::max(0, pr.ty - reach); y <= std::min(h - 1, pr.ty + reach); ++y)
                    for (int x = std::max(0, pr.tx - reach); x <= std::min(w - 1, pr.tx + reach); ++x) {
                        const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                        if (!s.region[i] || node[i] >= 0) continue;
                        int cx, cy;
                        off_of(i, cx, cy);
                        if (cx == ax && cy == ay) continue;
                        const int sx = x + ax, sy = y + ay;
                        if (sx < 0 || sy < 0 || sx >= w || sy >= h) continue;
                        node[i] = int(members.size());
                        members.push_back(static_cast<std::int32_t>(i));
                    }
            }
            if (members.empty()) continue;
            g.clear();
            g.add_node(int(members.size()));
            // x = 0 keeps the current offset (source side), x = 1 switches to alpha (sink side)
            for (std::size_t m = 0; m < members.size(); ++m) {
                const std::size_t i = std::size_t(members[m]);
                const int x = int(i % std::size_t(w)), y = int(i / std::size_t(w));
                int cx, cy;
                off_of(i, cx, cy);
                double keep = data_cost(x, y, cx, cy), sw = data_cost(x, y, ax, ay);
                const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
                for (const auto& d : nb) {
                    const int qx = x + d[0], qy = y + d[1];
                    if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                    const std::size_t q = std::size_t(qy) * std::size_t(w) + std::size_t(qx);
                    int dx, dy;
                    off_of(q, dx, dy);
                    if (node[q] >= 0) {
                        if (node[q] < int(m)) continue;  // each pair once
                        // E00 = V(c_p, c_q), E01 = V(c_p, a), E10 = V(a, c_q), E11 = 0
                        const double A = seam_cost(s, x, y, qx, qy, cx, cy, dx, dy);
                        const double B = seam_cost(s, x, y, qx, qy, cx, cy, ax, ay);
                        const double C = seam_cost(s, x, y, qx, qy, ax, ay, dx, dy);
                        const int u = int(m), v = node[q];
                        // E = A + (C - A) x_u + (0 - C) x_v + (B + C - A) (1 - x_u) x_v
                        if (C - A > 0) g.add_tweights(u, C - A, 0.0); else g.add_tweights(u, 0.0, A - C);
                        g.add_tweights(v, 0.0, C);  // -C x_v == C (1 - x_v) - C
                        const double e = B + C - A;
                        g.add_edge(u, v, e > 0 ? e : 0.0, 0.0);
                        continue;
                    }
                    // fixed neighbour
                    keep += seam_cost(s, x, y, qx, qy, cx, cy, dx, dy);
                    sw += seam_cost(s, x, y, qx, qy, ax, ay, dx, dy);
                }
                g.add_tweights(int(m), sw, keep);  // (paid if switched, paid if kept)
            }
            Expected<double> f = g.solve();
            const bool solved = f.ok();
            for (std::size_t m = 0; m < members.size(); ++m) {
                const std::size_t i = std::size_t(members[m]);
                if (solved && !g.on_source_side(int(m))) {
                    const int x = int(i % std::size_t(w)), y = int(i / std::size_t(w));
                    s.prov[i] = static_cast<std::int32_t>((y + ay) * w + (x + ax));
                }
                node[i] = -1;
            }
        }
    }
}

}  // namespace detail

/// What a pixel of a seam grid may do.
enum class SeamConstraint : std::uint8_t {
    free,     ///< the cut decides: old (A) or new (B)
    force_a,  ///< keeps A (already there and fixed)
    force_b,  ///< takes B (nothing there yet)
    absent    ///< not part of the grid (no pixel, no cost)
};

/// The min-cut seam of Kwatra et al. 2003 between an old patch A and a new patch B over a
/// w x h grid of `channels`-channel pixels (row-major, a and b hold w*h*channels floats): a
/// labelling (0 = A, 1 = B) of the free pixels that minimises the sum, over 4-neighbour pairs
/// (p, q) that end up with different labels, of |A(p) - B(p)| + |A(q) - B(q)| (Euclidean norm
/// over the channels). Forced pixels keep their label; absent ones take no part. Returns one
/// label per grid pixel (forced and absent pixels: their label, absent = 0). `scratch` may
/// pass a MaxFlow to reuse its memory.
inline Expected<std::vector<std::uint8_t>> min_cut_seam(const float* a, const float* b, const SeamConstraint* con, int w,
                                                       int h, int channels, MaxFlow<double>* scratch = nullptr) {
    if (w < 1 || h < 1 || channels < 1)
        return detail::raise(detail::error(Errc::invalid_argument, "seam grid of ", w, "x", h, "x", channels,
                                           " is not allowed: all sizes must be at least 1"));
    if (!a || !b || !con)
        return detail::raise(detail::error(Errc::invalid_argument, "seam grid data is null"));
    const std::size_t n = std::size_t(w) * std::size_t(h);
    std::vector<std::uint8_t> out(n, 0);
    std::vector<double> diff(n, 0.0);
    std::vector<int> node(n, -1);
    int nodes = 0;
    for (std::size_t i = 0; i < n; ++i) {
        double d2 = 0;
        for (int c = 0; c < channels; ++c) {
            const double t = double(a[i * std::size_t(channels) + std::size_t(c)]) - double(b[i * std::size_t(channels) + std::size_t(c)]);
            d2 += t * t;
        }
        diff[i] = std::sqrt(d2);
        if (con[i] == SeamConstraint::force_b) out[i] = 1;
        if (con[i] == SeamConstraint::free) node[i] = nodes++;
    }
    if (nodes == 0) return out;
    MaxFlow<double> own;
    MaxFlow<double>& g = scratch ? *scratch : own;
    g.clear();
    g.add_node(nodes);
    // source side = A, sink side = B; the 1e-9 keeps ties deterministic (prefer A)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t p = std::size_t(y) * std::size_t(w) + std::size_t(x);
            if (con[p] == SeamConstraint::absent) continue;
            const std::size_t nb[2] = {x + 1 < w ? p + 1 : p, y + 1 < h ? p + std::size_t(w) : p};
            for (const std::size_t q : nb) {
                if (q == p || con[q] == SeamConstraint::absent) continue;
                const double cost = diff[p] + diff[q];
                const int u = node[p], v = node[q];
                if (u >= 0 && v >= 0) {
                    g.add_edge(u, v, cost, cost);
                } else if (u >= 0 || v >= 0) {
                    const int f = u >= 0 ? u : v;
                    const SeamConstraint other = u >= 0 ? con[q] : con[p];
                    // a free pixel next to a forced one pays the cost if it takes the other label
                    if (other == SeamConstraint::force_a) g.add_tweights(f, cost, 0.0);
                    else g.add_tweights(f, 0.0, cost);
                }
            }
        }
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) g.add_tweights(node[i], 1e-9, 0.0);
    Expected<double> f = g.solve();
    if (!f.ok()) return f.status();
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) out[i] = g.on_source_side(node[i]) ? 0 : 1;
    return out;
}

/// Checks the inputs of synthesize().
inline Status validate(const SynthesisInput& in, const SynthesisOptions& o) {
    CAMO_TRY(detail::check_view("background_rgb", in.background_rgb, (1u << 3) | (1u << 4)));
    CAMO_TRY(detail::check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_TRY(detail::check_view("background_map", in.background_map, 1u << 1));
    CAMO_TRY(detail::check_view("target_map", in.target_map, 1u << 1));
    CAMO_TRY(detail::check_view("region", in.region, 1u << 1));
    CAMO_TRY(detail::check_same_size("background_rgb", in.background_rgb, "background_lab", in.background_lab));
    CAMO_TRY(detail::check_same_size("background_rgb", in.background_rgb, "background_map", in.background_map));
    CAMO_TRY(detail::check_same_size("background_rgb", in.background_rgb, "target_map", in.target_map));
    CAMO_TRY(detail::check_same_size("background_rgb", in.background_rgb, "region", in.region));
    if (o.patch_size < 3 || o.patch_size % 2 == 0 || o.patch_size > 15)
        return detail::error(Errc::invalid_argument, "patch_size = ", o.patch_size,
                             " is not allowed: must be odd and in [3, 15]");
    if (o.patch_size > in.background_rgb.width() || o.patch_size > in.background_rgb.height())
        return detail::error(Errc::invalid_argument, "patch_size = ", o.patch_size, " is larger than the ",
                             in.background_rgb.width(), "x", in.background_rgb.height(), " background");
    CAMO_TRY(detail::check_range("alpha_known", o.alpha_known, 0.0, 1.0));
    CAMO_TRY(detail::check_range("covered_bonus", o.covered_bonus, 0.0, 1e6));
    CAMO_TRY(detail::check_range("distance_penalty", o.distance_penalty, 0.0, 1e6));
    CAMO_TRY(detail::check_range("map_weight", o.map_weight, 0.0, 1e6));
    if (o.seam_sweeps < 0)
        return detail::error(Errc::invalid_argument, "seam_sweeps = ", o.seam_sweeps, " is not allowed: must be >= 0");
    CAMO_TRY(detail::check_range("coherence", o.coherence, 0.0, 10.0));
    if (o.clusters < 1)
        return detail::error(Errc::invalid_argument, "clusters = ", o.clusters, " is not allowed: must be at least 1");
    if (o.boundary_stride < 1 || o.interior_stride < 1)
        return detail::error(Errc::invalid_argument, "boundary_stride = ", o.boundary_stride, ", interior_stride = ",
                             o.interior_stride, " are not allowed: sampling strides must be at least 1");
    if (o.max_database_rows < 16)
        return detail::error(Errc::invalid_argument, "max_database_rows = ", o.max_database_rows,
                             " is not allowed: must be at least 16");
    if (count_nonzero(in.region) == 0)
        return detail::error(Errc::empty_input, "region has no pixel: nothing to synthesise");
    return Status();
}

/// A patch-pair database over the background with its search index (reusable across runs
/// that share the background and its segment map).
struct PatchDatabase {
    int patch_size = 0;
    int width = 0, height = 0;
    std::vector<std::int32_t> centres;  ///< background pixel index of each row's window centre
    std::vector<std::uint8_t> covered;  ///< per row: centre lies under a figure
    SearchIndex index;
};

/// Builds the database: windows centred densely on background segment boundaries
/// (boundary_stride) and sparsely inside segments (interior_stride), all fully inside the image.
inline Expected<PatchDatabase> build_patch_database(const SynthesisInput& in, const SynthesisOptions& o) {
    CAMO_TRY(validate(in, o));
    detail::Progress progress(&o.progress);
    CAMO_TRY(progress.report("patch database", 0.0));
    const int w = in.background_rgb.width(), h = in.background_rgb.height(), P = o.patch_size, r = P / 2;
    Image<float> lab = Image<float>::copy_of(in.background_lab);
    Image<float> bmap = Image<float>::copy_of(in.background_map);
    detail::SynthState st;
    st.w = w;
    st.h = h;
    st.P = P;
    st.r = r;
    st.lab = lab.data();
    st.bmap = bmap.data();
    PatchDatabase db;
    db.patch_size = P;
    db.width = w;
    db.height = h;
    for (int y = r; y < h - r; ++y)
        for (int x = r; x < w - r; ++x) {
            const float v = bmap.at(x, y);
            const bool boundary = bmap.at(x - 1, y) != v || bmap.at(x + 1, y) != v || bmap.at(x, y - 1) != v ||
                                  bmap.at(x, y + 1) != v;
            const bool take = boundary ? (x % o.boundary_stride == 0 && y % o.boundary_stride == 0)
                                       : (x % o.interior_stride == 0 && y % o.interior_stride == 0);
            if (take) db.centres.push_back(y * w + x);
        }
    if (db.centres.empty())
        return detail::raise(detail::error(Errc::invalid_argument, "background of ", w, "x", h,
                                           " is too small for patch_size = ", P));
    if (db.centres.size() > o.max_database_rows) {  // even subsampling, deterministic
        std::vector<std::int32_t> kept;
        kept.reserve(o.max_database_rows);
        const double step = double(db.centres.size()) / double(o.max_database_rows);
        for (std::size_t k = 0; k < o.max_database_rows; ++k) kept.push_back(db.centres[std::size_t(double(k) * step)]);
        db.centres.swap(kept);
    }
    const int dim = 4 * P * P;
    std::vector<float> data(db.centres.size() * std::size_t(dim));
    db.covered.resize(db.centres.size());
    for (std::size_t k = 0; k < db.centres.size(); ++k) {
        const int c = db.centres[k];
        detail::build_row(st, c % w, c / w, data.data() + k * std::size_t(dim));
        db.covered[k] = in.region.at(c % w, c / w) != 0;
    }
    CAMO_TRY(progress.report("patch database", 0.3));
    SearchIndexOptions so;
    so.mode = o.search;
    so.clusters = o.clusters;
    so.pca_energy = o.pca_energy;
    so.seed = o.seed;
    const std::size_t rows = db.centres.size();
    CAMO_TRY_ASSIGN(db.index, SearchIndex::build(std::move(data), rows, dim, so));
    CAMO_TRY(progress.report("patch database", 1.0));
    return db;
}

/// Synthesises the region (see the file comment). `db` must come from build_patch_database()
/// on the same background; pass nullptr to build it here.
inline Expected<SynthesisResult> synthesize(const SynthesisInput& in, const SynthesisOptions& o,
                                            const PatchDatabase* db = nullptr) {
    CAMO_TRY(validate(in, o));
    PatchDatabase own;
    if (!db) {
        CAMO_TRY_ASSIGN(own, build_patch_database(in, o));
        db = &own;
    }
    if (db->patch_size != o.patch_size || db->width != in.background_rgb.width() ||
        db->height != in.background_rgb.height())
        return detail::raise(detail::error(Errc::invalid_argument, "patch database of ", db->width, "x", db->height,
                                           " with patch_size ", db->patch_size, " does not fit this input"));
    detail::Progress progress(&o.progress);
    const int w = in.background_rgb.width(), h = in.background_rgb.height(), P = o.patch_size, r = P / 2;
    const int n = P * P, dim = 4 * n;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    // packed views are read in place; others are copied once
    Image<float> lab, bmap, tmap;
    auto packed = [](const ConstImageView<float>& v, Image<float>& copy) -> const float* {
        if (v.stride() == std::ptrdiff_t(v.width()) * v.channels()) return v.data();
        copy = Image<float>::copy_of(v);
        return copy.data();
    };
    detail::SynthState st;
    st.w = w;
    st.h = h;
    st.P = P;
    st.r = r;
    st.lab = packed(in.background_lab, lab);
    st.bmap = packed(in.background_map, bmap);
    st.tmap = packed(in.target_map, tmap);
    st.region.assign(N, 0);
    st.prov.assign(N, -1);
    std::size_t todo = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (in.region.at(x, y)) {
                st.region[std::size_t(y) * std::size_t(w) + std::size_t(x)] = 1;
                ++todo;
            }
    const std::size_t total = todo;

    // known[c]: known pixels in the window centred at c (only maintained for region pixels).
    std::vector<std::int16_t> known(N, 0);
    std::vector<std::int16_t> window_size(N, 0);
    auto idx = [w](int x, int y) { return std::size_t(y) * std::size_t(w) + std::size_t(x); };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t c = idx(x, y);
            if (!st.region[c]) continue;
            int k = 0, ws = 0;
            for (int dy = -r; dy <= r; ++dy)
                for (int dx = -r; dx <= r; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    ++ws;
                    k += !st.region[idx(xx, yy)];
                }
            known[c] = static_cast<std::int16_t>(k);
            window_size[c] = static_cast<std::int16_t>(ws);
        }
    // scaffold centres: region pixels on a boundary of the target map or on the region outline
    std::vector<std::uint8_t> on_boundary(N, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t c = idx(x, y);
            if (!st.region[c]) continue;
            const float v = st.tmap[c];
            const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
            for (const auto& d : nb) {
                const int xx = x + d[0], yy = y + d[1];
                if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                const std::size_t q = idx(xx, yy);
                if (!st.region[q] || st.tmap[q] != v) on_boundary[c] = 1;
            }
        }

    SynthesisResult res;
    res.database_rows = db->centres.size();
    res.clusters = db->index.clusters();
    std::vector<float> query(static_cast<std::size_t>(dim)), wts(static_cast<std::size_t>(dim)), cand(static_cast<std::size_t>(dim));
    res.database_rows = db->centres.size();
    // distance of every pixel to the nearest region pixel (chamfer 3-4, within 8% of Euclid)
    std::vector<float> near_pen(N, 0.0f);
    if (o.distance_penalty > 0) {
        std::vector<std::int32_t> dist(N, std::numeric_limits<std::int32_t>::max() / 2);
        for (std::size_t c = 0; c < N; ++c)
            if (st.region[c]) dist[c] = 0;
        auto relax = [&](std::size_t c, int x, int y, int dx, int dy, std::int32_t cost) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= w || yy >= h) return;
            dist[c] = std::min(dist[c], dist[idx(xx, yy)] + cost);
        };
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t c = idx(x, y);
                relax(c, x, y, -1, 0, 3), relax(c, x, y, 0, -1, 3), relax(c, x, y, -1, -1, 4), relax(c, x, y, 1, -1, 4);
            }
        for (int y = h - 1; y >= 0; --y)
            for (int x = w - 1; x >= 0; --x) {
                const std::size_t c = idx(x, y);
                relax(c, x, y, 1, 0, 3), relax(c, x, y, 0, 1, 3), relax(c, x, y, 1, 1, 4), relax(c, x, y, -1, 1, 4);
            }
        const double diag = std::sqrt(double(w) * w + double(h) * h);
        for (std::size_t c = 0; c < N; ++c) near_pen[c] = static_cast<float>(o.distance_penalty * (dist[c] / 3.0) / diag);
    }
    std::vector<float> bias(db->centres.size());
    for (std::size_t k = 0; k < bias.size(); ++k)
        bias[k] = (db->covered[k] ? -float(o.covered_bonus) : 0.0f) + near_pen[std::size_t(db->centres[k])];
    // Seam scratch: the (P+2)^2 grid of the window and its ring.
    const std::size_t G2 = std::size_t(P + 2) * std::size_t(P + 2);
    std::vector<float> seam_a(3 * G2), seam_b(3 * G2);
    std::vector<SeamConstraint> seam_con(G2);
    std::vector<std::uint8_t> seam_out;
    MaxFlow<double> graph;
    double match_sum = 0;
    std::size_t matches = 0;
    std::vector<std::uint8_t> scaffold_mark(N, 0);

    std::vector<detail::PasteRecord> pastes;
    // Bucket queue keyed by the known count.
    const int maxk = n;
    std::vector<std::vector<std::int32_t>> bucket(std::size_t(maxk + 1));
    auto push = [&](std::size_t c) { bucket[std::size_t(known[c])].push_back(static_cast<std::int32_t>(c)); };

    auto mark_known = [&](int x, int y) {
        for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) {
                const int xx = x + dx, yy = y + dy;
                if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                const std::size_t c = idx(xx, yy);
                if (!st.region[c]) continue;
                ++known[c];
            }
    };

    // Pastes the source window centred at (sx, sy) onto the target window centred at (tx, ty).
    auto paste = [&](int tx, int ty, int sx, int sy, bool scaffold_phase) -> Status {
        const std::int64_t off = std::int64_t(sy - ty) * w + (sx - tx);
        // The seam grid: the window plus a one-pixel ring. A = what is there (old), B = the new
        // patch. In the window: unknown region pixels must take B, pixels outside the region
        // keep A, known region pixels are free; on the ring everything known keeps A.
        const int G = P + 2;
        bool any_free = false;
        for (int gy = 0; gy < G; ++gy)
            for (int gx = 0; gx < G; ++gx) {
                const int x = tx - r - 1 + gx, y = ty - r - 1 + gy;
                const std::size_t k = std::size_t(gy) * std::size_t(G) + std::size_t(gx);
                const bool ring = gx == 0 || gy == 0 || gx == G - 1 || gy == G - 1;
                seam_con[k] = SeamConstraint::absent;
                if (x < 0 || y < 0 || x >= w || y >= h) continue;
                const std::size_t c = idx(x, y);
                const float* a = known_lab(st, c);
                const int bx = x + (sx - tx), by = y + (sy - ty);
                const bool b_in = bx >= 0 && by >= 0 && bx < w && by < h;
                const float* b = b_in ? st.lab + 3 * idx(bx, by) : a;
                for (int ch = 0; ch < 3; ++ch) {
                    seam_a[3 * k + std::size_t(ch)] = a ? a[ch] : 0.0f;
                    seam_b[3 * k + std::size_t(ch)] = b ? b[ch] : (a ? a[ch] : 0.0f);
                }
                if (!a) {  // unknown region pixel
                    if (!ring) seam_con[k] = SeamConstraint::force_b;
                    continue;
                }
                if (ring || !st.region[c]) {
                    seam_con[k] = SeamConstraint::force_a;
                } else if (std::int64_t(st.prov[c]) == std::int64_t(c) + off) {
                    seam_con[k] = SeamConstraint::force_b;
                } else {
                    seam_con[k] = o.seams ? SeamConstraint::free : SeamConstraint::force_a;
                    any_free = any_free || o.seams;
                }
            }
        if (any_free) {
            CAMO_TRY_ASSIGN(seam_out, min_cut_seam(seam_a.data(), seam_b.data(), seam_con.data(), G, G, 3, &graph));
        }
        for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) {
                const int x = tx + dx, y = ty + dy;
                if (x < 0 || y < 0 || x >= w || y >= h) continue;
                const std::size_t c = idx(x, y);
                if (!st.region[c]) continue;
                const std::size_t k = std::size_t(dy + r + 1) * std::size_t(G) + std::size_t(dx + r + 1);
                const std::int32_t src = static_cast<std::int32_t>(std::int64_t(c) + off);
                if (st.prov[c] < 0) {
                    st.prov[c] = src;
                    --todo;
                    mark_known(x, y);
                    if (scaffold_phase) scaffold_mark[c] = 1;
                } else if (any_free && seam_con[k] == SeamConstraint::free && seam_out[k]) {
                    st.prov[c] = src;
                }
            }
        return Status();
    };

    // One query: coherence candidates first (continue the sources of known neighbours, Ashikhmin
    // 2001); if the best of them is at least as good as the matches found so far, take it
    // without searching, else search the database and keep the candidate only if it is within
    // (1 + coherence) of the database match.
    double db_sum = 0;
    std::size_t db_count = 0;
    auto process = [&](int tx, int ty, bool scaffold_phase) -> Status {
        const int nk = detail::build_query(st, tx, ty, o.alpha_known, query.data(), wts.data());
        int best = -1;
        double best_d = 0;
        bool coherent = false;
        int coh = -1;
        double coh_d = 0;
        if (nk > 0 && o.coherence > 0) {
            int tried[8];
            int ntried = 0;
            for (int dy = -r; dy <= r && ntried < 8; ++dy)
                for (int dx = -r; dx <= r && ntried < 8; ++dx) {
                    const int x = tx + dx, y = ty + dy;
                    if (x < 0 || y < 0 || x >= w || y >= h) continue;
                    const std::size_t c = idx(x, y);
                    if (!st.region[c] || st.prov[c] < 0) continue;
                    const int sx = st.prov[c] % w - dx, sy = st.prov[c] / w - dy;
                    if (sx < r || sy < r || sx >= w - r || sy >= h - r) continue;
                    const int cs = sy * w + sx;
                    bool seen = false;
                    for (int t = 0; t < ntried; ++t) seen = seen || tried[t] == cs;
                    if (seen) continue;
                    tried[ntried++] = cs;
                    detail::build_row(st, sx, sy, cand.data());
                    double d = detail::weighted_distance(cand.data(), query.data(), wts.data(), dim);
                    if (in.region.at(sx, sy)) d -= o.covered_bonus;
                    d += double(near_pen[std::size_t(cs)]);
                    if (coh < 0 || d < coh_d) coh = cs, coh_d = d;
                }
        }
        const double mean_db = db_count ? db_sum / double(db_count) : -1e300;
        if (coh >= 0 && coh_d <= mean_db) {
            best = coh;
            best_d = coh_d;
            coherent = true;
        } else {
            const SearchIndex::Match m = db->index.nearest(query.data(), wts.data(), bias.data());
            best = db->centres[m.index];
            best_d = double(m.distance);
            db_sum += best_d;
            ++db_count;
            const double unbiased = double(m.distance) - double(bias[m.index]);
            if (coh >= 0 && coh_d <= double(m.distance) + o.coherence * unbiased) {
                best = coh;
                best_d = coh_d;
                coherent = true;
            }
        }
        match_sum += best_d;
        ++matches;
        if (coherent) ++res.coherent_patches;
        (scaffold_phase ? res.scaffold_patches : res.interior_patches)++;
        pastes.push_back(detail::PasteRecord{tx, ty, best % w - tx, best / w - ty});
        return paste(tx, ty, best % w, best / w, scaffold_phase);
    };

    for (int phase = 0; phase < 2; ++phase) {
        for (auto& b : bucket) b.clear();
        for (std::size_t c = 0; c < N; ++c)
            if (st.region[c] && st.prov[c] < 0 && (phase == 1 || on_boundary[c])) push(c);
        // process windows with the most known pixels first; a stale entry is re-queued
        int top = maxk;
        std::size_t steps = 0;
        while (top >= 0) {
            if (bucket[std::size_t(top)].empty()) {
                --top;
                continue;
            }
            const std::size_t c = static_cast<std::size_t>(bucket[std::size_t(top)].back());
            bucket[std::size_t(top)].pop_back();
            if (known[c] >= window_size[c]) continue;  // window complete
            if (known[c] != top) {                       // stale: re-queue at its current count
                push(c);
                top = std::max(top, int(known[c]));
                continue;
            }
            // a centre whose own pixel is known but whose window is not: still useful in phase 1
            // (the boundary must be drawn), in phase 2 only unknown centres are queued
            if (phase == 1 && st.prov[c] >= 0) continue;
            const int x = int(c % std::size_t(w)), y = int(c / std::size_t(w));
            CAMO_TRY(process(x, y, phase == 0));
            // the window's centres gained known pixels: re-queue them at their new counts
            for (int dy = -r; dy <= r; ++dy)
                for (int dx = -r; dx <= r; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    const std::size_t q = idx(xx, yy);
                    if (!st.region[q] || known[q] >= window_size[q]) continue;
                    if (phase == 0 && !on_boundary[q]) continue;
                    if (phase == 1 && st.prov[q] >= 0) continue;
                    push(q);
                    top = std::max(top, int(known[q]));
                }
            if ((++steps & 63) == 0) {
                const double f = total ? double(total - todo) / double(total) : 1.0;
                CAMO_TRY(progress.report("synthesis", f));
            }
        }
    }
    if (todo != 0) return detail::raise(detail::error(Errc::internal, "synthesis left ", todo, " pixels unfilled"));
    if (o.seams && o.seam_sweeps > 0) {
        CAMO_TRY(progress.report("seams", 0.0));
        detail::refine_seams(st, pastes, o);
        CAMO_TRY(progress.report("seams", 1.0));
    }
    CAMO_TRY(progress.report("synthesis", 1.0));
    res.mean_match_distance = matches ? match_sum / double(matches) : 0.0;

    // Outputs.
    const int bc = in.background_rgb.channels();
    res.image = Image<std::uint8_t>(w, h, 3);
    res.provenance = Image<std::int32_t>(w, h, 1, -1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t c = idx(x, y);
            const std::size_t src = st.region[c] ? std::size_t(st.prov[c]) : c;
            const std::uint8_t* s = in.background_rgb.px(int(src % std::size_t(w)), int(src / std::size_t(w)));
            std::uint8_t* d = res.image.px(x, y);
            for (int ch = 0; ch < 3; ++ch) d[ch] = s[bc >= 3 ? ch : 0];
            if (st.region[c]) res.provenance.at(x, y) = st.prov[c];
        }
    if (!o.stage_images) return res;
    res.scaffold = Image<std::uint8_t>(w, h, 3);
    res.seams = Image<std::uint8_t>(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t c = idx(x, y);
            const std::uint8_t* d = res.image.px(x, y);
            std::uint8_t* sc = res.scaffold.px(x, y);
            const std::uint8_t* orig = in.background_rgb.px(x, y);
            for (int ch = 0; ch < 3; ++ch) {
                if (!st.region[c]) sc[ch] = static_cast<std::uint8_t>(orig[bc >= 3 ? ch : 0] / 3);
                else sc[ch] = scaffold_mark[c] ? d[ch] : 128;
            }
            std::uint8_t* se = res.seams.px(x, y);
            for (int ch = 0; ch < 3; ++ch) se[ch] = d[ch];
        }
    // seams: region pixels whose right or lower neighbour comes from a different source offset
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t c = idx(x, y);
            if (!st.region[c]) continue;
            const std::int64_t oc = std::int64_t(st.prov[c]) - std::int64_t(c);
            bool seam = false;
            if (x + 1 < w && st.region[c + 1]) seam = seam || std::int64_t(st.prov[c + 1]) - std::int64_t(c + 1) != oc;
            if (y + 1 < h && st.region[c + std::size_t(w)])
                seam = seam || std::int64_t(st.prov[c + std::size_t(w)]) - std::int64_t(c + std::size_t(w)) != oc;
            if (seam) {
                std::uint8_t* se = res.seams.px(x, y);
                se[0] = 255;
                se[1] = 0;
                se[2] = 0;
            }
        }
    return res;
}

/// The energy the seam refinement lowers, for a given provenance map: map_weight times the
/// segment-map mismatch |S_B(source) - T(p)| summed over the region, plus the seam cost of every
/// 4-neighbour pair with different offsets (pixels outside the region have offset 0).
inline Expected<double> synthesis_energy(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                         double map_weight) {
    CAMO_TRY(detail::check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_TRY(detail::check_same_size("background_lab", in.background_lab, "provenance", provenance));
    Image<float> lab = Image<float>::copy_of(in.background_lab);
    detail::SynthState st;
    st.w = lab.width();
    st.h = lab.height();
    st.lab = lab.data();
    const int w = st.w, h = st.h;
    auto off = [&](int x, int y, int& ox, int& oy) {
        const std::int32_t p = in.region.at(x, y) ? provenance.at(x, y) : -1;
        if (p < 0) {
            ox = oy = 0;
            return;
        }
        ox = p % w - x;
        oy = p / w - y;
    };
    double e = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            int ox, oy;
            off(x, y, ox, oy);
            if (in.region.at(x, y))
                e += map_weight * std::fabs(double(in.background_map.at(x + ox, y + oy)) - double(in.target_map.at(x, y)));
            if (x + 1 < w) {
                int qx, qy;
                off(x + 1, y, qx, qy);
                e += detail::seam_cost(st, x, y, x + 1, y, ox, oy, qx, qy);
            }
            if (y + 1 < h) {
                int qx, qy;
                off(x, y + 1, qx, qy);
                e += detail::seam_cost(st, x, y, x, y + 1, ox, oy, qx, qy);
            }
        }
    return e;
}

CAMO_NAMESPACE_END

#endif  // CAMO_SYNTHESIS_HPP
