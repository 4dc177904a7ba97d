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
// Overlaps are joined along min-cut seams (Kwatra et al. 2003) computed with detail::MaxFlow, and a
// coherence candidate (continue a neighbour's source, Ashikhmin 2001) is taken when it is nearly as
// good as the database match, so whole structures are copied at their own scale.
//
// Every output pixel of the region records its provenance: the index y*width+x of the background
// pixel it was copied from. The composite copies the original background bytes, so the figure
// wears nothing but background pixels.
#ifndef CAMO_SYNTHESIS_HPP
#define CAMO_SYNTHESIS_HPP

#include "image.hpp"
#include "detail/hideability.hpp"
#include "detail/maxflow.hpp"
#include "detail/patch_index.hpp"
#include "detail/parallel.hpp"
#include "detail/progress.hpp"
#include "detail/random.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct SynthesisOptions {
    int patch_size = 7;                           ///< odd, >= 3: the side of the patch pairs
    SearchMode search = SearchMode::accelerated;  ///< exact brute force or PCA + k-means
    int clusters = 1000;         ///< k-means clusters of the accelerated search (capped by database size)
    double pca_energy = 0.8;     ///< share of the variance the PCA keeps
    double alpha_known = 0.7;    ///< segment-map weight when the query has texture
    double covered_bonus = 4.0;  ///< prefer sources under the figures: subtracted from their distance
    /// Prefer sources near the figures: added to a source's distance, per image diagonal of its
    /// distance to the nearest figure pixel (0: anywhere is as good; the sky across the image
    /// then dresses a figure on a cliff in the sky's texture).
    double distance_penalty = 24.0;
    double coherence = 0.25;                ///< take a neighbour-continuing source if within (1 + c) of the best match
    std::size_t max_database_rows = 24000;  ///< database size cap (rows are subsampled evenly beyond it)
    int boundary_stride = 1;                ///< sampling step along background segment boundaries
    int interior_stride = 4;                ///< sampling step inside background segments
    bool seams = true;                      ///< min-cut seams (false: new pixels only, no seam optimisation)
    bool stage_images = true;               ///< fill SynthesisResult::scaffold and ::seams (false: leave them empty)
    int seam_sweeps = 1;  ///< global seam refinement: expansion sweeps over the pasted offsets (0: off; a second sweep
                          ///< lowers the energy by only 2-4% more)
    double map_weight = 2.0;  ///< refinement: cost per pixel and L* unit of segment-map mismatch
    /// Texture energy kept (issue #18): each source window's L* standard deviation is compared
    /// with the one the background has around the region (interpolated inwards), at this cost
    /// per squared L* unit (the segment map's mismatch costs alpha_known per squared L* unit).
    /// Without it the fill drifts to smooth sources, whose uniform map level matches a figure
    /// segment's uniform target best: a blurry patch among sharp stones. 0 = off (the paper).
    double texture_weight = 0.0;
    /// Keep foreign colours out: added to a source's distance, per share of its window's pixels
    /// whose colour (a*, b*) the background around the region does not have (ForeignColours).
    /// Without it a bright target on a grey cliff takes the brightest source whatever its colour:
    /// a piece of blue sky or green leaves in the rock (issue #18: on the cliff at easy the share of
    /// foreign pixels in the fill went from 0.5-2.3% to 0.1-0.3% over four seeds, the texture
    /// unchanged on the other scenes). 0 = off (the paper).
    double foreign_penalty = 60.0;
    /// Keep smooth pieces out of a textured place (issue #18): added to a source's distance, in
    /// the share by which its window's L* spread (standard deviation over the patch) falls short
    /// of smooth_below times the median, over the region, of the spread the background has
    /// around it (carried inwards as for texture_weight): smooth_penalty x max(0, 1 - spread /
    /// (smooth_below x median)). A figure segment's uniform map level draws the fill to the
    /// smoothest sources of that level: on the bundled sample, flat grey pieces of the water
    /// in the rock. With several figures, one median over all of them. Not for the queries of
    /// SynthesisInput::keep_smooth (camouflage(): a face at easy). 0 = off (the paper).
    double smooth_penalty = 60.0;
    double smooth_below = 0.5;  ///< in [0, 1]: the share of that median below which a source is smooth (0: off)
    /// Structure scale (issue #18), in [1, 8]: 1 = the paper (pieces of patch_size pixels). f > 1
    /// runs the fill on the background and maps box-averaged f x f (pieces of f * patch_size
    /// pixels, so a stone or a tuft of grass is copied whole, not as a smudge of 7x7 fragments),
    /// copies every pixel at full resolution from the source its block took, fills the pixels of
    /// SynthesisInput::detail again at full resolution, and refines the seams at full resolution
    /// among the pieces' offsets. The database is built on the coarse images then (and a second
    /// one at full resolution for the detail pixels).
    int structure_scale = 1;
    /// The luminance map matched at this scale (issue #18): both maps blurred by a Gaussian of this
    /// standard deviation in pixels before the matching and the seam refinement's map term (three
    /// box passes per axis). 0 = the paper: pixel by pixel, which on stones or grass draws the fill
    /// to pieces of one map level and so to a smudge without the gaps between them. In [0, 256].
    double map_sigma = 0;
    /// With structure_scale > 1 (issue #18): the full-resolution seam refinement switches only
    /// pixels within this many pixels (Chebyshev) of a seam of the scaled fill; the rest keep the
    /// piece they were copied from. 0: every pixel a move reaches. On the gallery's five scenes at
    /// scale (seeds 1-4, 60 results) 3 made the fill's texture score better by over 0.05 on 20 and
    /// worse on 7 (the mean of the gravel at easy 1.27 -> 1.18), the refinement's work 15% less at
    /// 512^2; 2 loosened the cliff's outline at easy (1.17), 6 and f won less. In [0, 1024].
    int seam_band = 3;
    std::uint64_t seed = 1;
    // The Context (the last argument of build_patch_database() and synthesize()): its progress
    // gets the stages "patch database", "pca", "kmeans", "synthesis" and "seams"; its parallel
    // hook runs the database's rows and search index, and synthesize()'s output rows. The same
    // bytes with or without it.
};

/// Checks every rule of the options (returns the error, never raises): those synthesize() and
/// build_patch_database() check first, and search and pca_energy (the search index's). With a
/// prefix p the fields are named "p.field" (camouflage() passes "synthesis").
inline Status check(const SynthesisOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? prefix : prefix + ".";
    if (o.patch_size < 3 || o.patch_size % 2 == 0 || o.patch_size > 15)
        return detail::error(Errc::invalid_argument, p, "patch_size = ", o.patch_size,
                             " is not allowed: must be odd and in [3, 15]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "alpha_known").c_str(), o.alpha_known, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "covered_bonus").c_str(), o.covered_bonus, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "distance_penalty").c_str(), o.distance_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "map_weight").c_str(), o.map_weight, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "texture_weight").c_str(), o.texture_weight, 0.0, 1e3));
    CAMO_DETAIL_CHECK(detail::check_range((p + "foreign_penalty").c_str(), o.foreign_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "smooth_penalty").c_str(), o.smooth_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "smooth_below").c_str(), o.smooth_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "map_sigma").c_str(), o.map_sigma, 0.0, 256.0));
    if (o.seam_band < 0 || o.seam_band > 1024)
        return detail::error(Errc::invalid_argument, p, "seam_band = ", o.seam_band,
                             " is not allowed: must be in [0, 1024]");
    if (o.structure_scale < 1 || o.structure_scale > 8)
        return detail::error(Errc::invalid_argument, p, "structure_scale = ", o.structure_scale,
                             " is not allowed: must be in [1, 8]");
    if (o.seam_sweeps < 0)
        return detail::error(Errc::invalid_argument, p, "seam_sweeps = ", o.seam_sweeps,
                             " is not allowed: must be >= 0");
    CAMO_DETAIL_CHECK(detail::check_range((p + "coherence").c_str(), o.coherence, 0.0, 10.0));
    if (o.clusters < 1)
        return detail::error(Errc::invalid_argument, p, "clusters = ", o.clusters,
                             " is not allowed: must be at least 1");
    if (o.boundary_stride < 1 || o.interior_stride < 1)
        return detail::error(Errc::invalid_argument, p, "boundary_stride = ", o.boundary_stride, ", ", p,
                             "interior_stride = ", o.interior_stride,
                             " are not allowed: sampling strides must be at least 1");
    if (o.max_database_rows < 16)
        return detail::error(Errc::invalid_argument, p, "max_database_rows = ", o.max_database_rows,
                             " is not allowed: must be at least 16");
    if (o.search != SearchMode::exact && o.search != SearchMode::accelerated)
        return detail::error(Errc::invalid_argument, p, "search = ", static_cast<int>(o.search),
                             " is not allowed: must be SearchMode::exact or SearchMode::accelerated");
    if (!std::isfinite(o.pca_energy) || !(o.pca_energy > 0) || o.pca_energy > 1)
        return detail::error(Errc::invalid_argument, p, "pca_energy = ", detail::num(o.pca_energy),
                             " is not allowed: must be a finite number in (0, 1]");
    return Status();
}

struct SynthesisInput {
    ConstImageView<std::uint8_t> background_rgb;  ///< 3 or 4 channels (sources are copied from here)
    ConstImageView<float> background_lab;         ///< 3 channels, same size
    ConstImageView<float> background_map;         ///< segment-map luminance of the whole background (uncovered)
    ConstImageView<float> target_map;     ///< wanted map: optimised figure map inside region, background map outside
    ConstImageView<std::uint8_t> region;  ///< nonzero: pixels to synthesise (all figures)
    /// Optional, same size: region pixels that keep the full resolution and the map as it is
    /// when structure_scale > 1 (a figure's key features: eyes, nose and mouth on a face). After
    /// the coarse fill they are synthesised again with patch_size pieces against the unblurred
    /// map. Empty: none.
    ConstImageView<std::uint8_t> detail;
    /// Optional, same size: region pixels whose windows may take smooth sources (no
    /// SynthesisOptions::smooth_penalty for their queries). camouflage() marks the figures at
    /// easy whose key features are a large share of them: a face is found by its smooth skin and
    /// flat eyes. Empty: none.
    ConstImageView<std::uint8_t> keep_smooth;
};

struct SynthesisResult {
    Image<std::uint8_t> image;       ///< composite: background with the region synthesised (3 channels)
    Image<std::int32_t> provenance;  ///< source pixel index y*width+x for region pixels, -1 elsewhere
    Image<std::uint8_t> scaffold;    ///< stage image: the scaffold alone over a dimmed background
    Image<std::uint8_t> seams;       ///< stage image: seams between copied pieces, drawn in red
    std::size_t database_rows = 0;
    int clusters = 0;
    std::size_t scaffold_patches = 0, interior_patches = 0, coherent_patches = 0;
    double mean_match_distance = 0;
};

namespace detail {

/// The state of one synthesis run. The per-pixel state of the target lives in a box: the
/// region's bounding box grown by r + 2 pixels and clamped to the image. It holds every pixel
/// that a query window, a seam grid (window + ring) or a seam-refinement move (windows grown by
/// 2) around a region pixel can touch, so a lookup at such a pixel never leaves it; pixels
/// outside the box are never region pixels. Image-wide data (lab, maps) is indexed y*w+x.
struct SynthState {
    int w = 0, h = 0, P = 7, r = 3;
    const float* lab = nullptr;            // packed 3 channels, whole image
    const float* bmap = nullptr;           // packed, whole image
    const float* tmap = nullptr;           // packed, whole image
    const float* energy = nullptr;         // whole image: L* sd of the window centred there (texture_weight > 0)
    const float* tenergy = nullptr;        // whole image: the energy wanted there (inside the region)
    int bx = 0, by = 0, bw = 0, bh = 0;    // the box [bx, bx + bw) x [by, by + bh)
    std::vector<std::uint8_t> region;      // box: 1 = to synthesise
    std::vector<std::int32_t> prov;        // box: source index y*w+x, -1 unknown / outside the region
    std::vector<std::int32_t> offx, offy;  // box: source offset (prov - pixel) of known region pixels, else 0
    // Structure scale with detail pixels (SynthesisInput::detail): box, 1 = a detail pixel, whose
    // seam refinement reads the maps as they are (sharp_bmap, sharp_tmap) instead of bmap, tmap.
    std::vector<std::uint8_t> detail;
    const float* sharp_bmap = nullptr;
    const float* sharp_tmap = nullptr;

    std::size_t gi(int x, int y) const { return std::size_t(y) * std::size_t(w) + std::size_t(x); }
    std::size_t li(int x, int y) const { return std::size_t(y - by) * std::size_t(bw) + std::size_t(x - bx); }
    /// Sets the box to the bounding box [x0, x1] x [y0, y1] grown by `margin` (clamped) and clears
    /// region and prov.
    void set_box(int x0, int y0, int x1, int y1, int margin) {
        bx = std::max(0, x0 - margin);
        by = std::max(0, y0 - margin);
        bw = std::min(w - 1, x1 + margin) - bx + 1;
        bh = std::min(h - 1, y1 + margin) - by + 1;
        const std::size_t n = std::size_t(bw) * std::size_t(bh);
        region.assign(n, 0);
        prov.assign(n, -1);
        offx.assign(n, 0);
        offy.assign(n, 0);
    }
    /// Gives region pixel (x, y) the source at offset (ox, oy).
    void set_source(std::size_t l, int x, int y, int ox, int oy) {
        prov[l] = static_cast<std::int32_t>(gi(x + ox, y + oy));
        offx[l] = ox;
        offy[l] = oy;
    }
};

/// Builds the query vector and weights of the window centred at region pixel (cx, cy): the
/// target map everywhere, the known texture (outside the region: the background itself) where it
/// exists. Layout: P*P segment-map values, then P*P*3 Lab values. Returns the number of known
/// pixels.
inline int build_query(const SynthState& s, int cx, int cy, double alpha_known, float* q, float* wts,
                       double texture_weight = 0) {
    const int P = s.P, r = s.r, n = P * P;
    // where each window pixel's texture comes from: nullptr = unknown or outside the image
    const float* tex[15 * 15];
    int known = 0, inside = 0;
    const int xa = std::max(0, cx - r) - (cx - r), xb = std::min(s.w - 1, cx + r) - (cx - r);  // in-image columns
    for (int gy = 0; gy < P; ++gy) {
        const int y = cy - r + gy;
        const bool row_in = y >= 0 && y < s.h;
        for (int gx = 0; gx < P; ++gx) tex[gy * P + gx] = nullptr;
        if (!row_in) continue;
        inside += xb - xa + 1;
        const std::size_t l0 = s.li(cx - r + xa, y);
        for (int gx = xa; gx <= xb; ++gx) {
            const std::size_t l = l0 + std::size_t(gx - xa);
            const float* t = !s.region[l] ? s.lab + 3 * s.gi(cx - r + gx, y)
                                          : (s.prov[l] < 0 ? nullptr : s.lab + 3 * std::size_t(s.prov[l]));
            tex[gy * P + gx] = t;
            known += t != nullptr;
        }
    }
    // the weights as the unit weights (1 where there is a value, else 0) times these
    const double alpha = known ? alpha_known : 1.0;
    const float ws = static_cast<float>(alpha / std::max(1, inside));
    const float wt = known ? static_cast<float>((1.0 - alpha) / (3.0 * known)) : 0.0f;
    for (int gy = 0; gy < P; ++gy) {
        const int y = cy - r + gy;
        const bool row_in = y >= 0 && y < s.h;
        for (int gx = 0; gx < P; ++gx) {
            const int k = gy * P + gx;
            float* qt = q + n + 3 * k;
            float* wk = wts + n + 3 * k;
            const bool in = row_in && gx >= xa && gx <= xb;
            q[k] = in ? s.tmap[s.gi(cx - r + gx, y)] : 0.0f;
            wts[k] = in ? 1.0f * ws : 0.0f * ws;
            const float* t = tex[k];
            if (t) {
                qt[0] = t[0], qt[1] = t[1], qt[2] = t[2];
                wk[0] = wk[1] = wk[2] = 1.0f * wt;
            } else {
                qt[0] = qt[1] = qt[2] = 0;
                wk[0] = wk[1] = wk[2] = 0.0f * wt;
            }
        }
    }
    if (s.energy) {  // the texture energy wanted at the window's centre
        q[4 * n] = s.tenergy[s.gi(cx, cy)];
        wts[4 * n] = static_cast<float>(texture_weight);
    }
    return known;
}

/// The patch-pair vector of the background window centred at (cx, cy) (fully inside).
inline void build_row(const SynthState& s, int cx, int cy, float* v) {
    const int P = s.P, r = s.r, n = P * P;
    for (int dy = -r; dy <= r; ++dy) {
        const std::size_t i0 = s.gi(cx - r, cy + dy);
        const float* bm = s.bmap + i0;
        const float* lb = s.lab + 3 * i0;
        float* vm = v + (dy + r) * P;
        float* vl = v + n + 3 * (dy + r) * P;
        for (int k = 0; k < P; ++k) vm[k] = bm[k];
        for (int k = 0; k < 3 * P; ++k) vl[k] = lb[k];
        if (s.energy) v[4 * n] = s.energy[s.gi(cx, cy)];
    }
}

/// The weighted distance sum_k w_k (v_k - q_k)^2 (in double, k in order) of the patch-pair vector
/// v of the background window centred at (cx, cy) (fully inside; build_row's layout, read from
/// the images). The partial sums only grow (every term is >= 0 or NaN); once stop(partial) holds
/// the sum so far is returned with `complete` false.
template <class Stop>
double window_distance(const SynthState& s, int cx, int cy, const float* q, const float* w, Stop&& stop,
                       bool& complete) {
    const int P = s.P, r = s.r, n = P * P;
    double d = 0;
    complete = false;
    for (int dy = -r; dy <= r; ++dy) {
        const float* bm = s.bmap + s.gi(cx - r, cy + dy);
        const int k0 = (dy + r) * P;
        for (int k = 0; k < P; ++k) {
            const double t = double(bm[k]) - double(q[k0 + k]);
            d += double(w[k0 + k]) * t * t;
        }
    }
    if (stop(d)) return d;
    for (int dy = -r; dy <= r; ++dy) {
        const float* lb = s.lab + 3 * s.gi(cx - r, cy + dy);
        const int k0 = n + 3 * (dy + r) * P;
        for (int k = 0; k < 3 * P; ++k) {
            const double t = double(lb[k]) - double(q[k0 + k]);
            d += double(w[k0 + k]) * t * t;
        }
        if (dy < r && stop(d)) return d;
    }
    if (s.energy) {
        const double t = double(s.energy[s.gi(cx, cy)]) - double(q[4 * n]);
        d += double(w[4 * n]) * t * t;
    }
    complete = true;
    return d;
}

struct PasteRecord {
    int tx, ty;  ///< window centre in the target
    int ox, oy;  ///< source offset
};

/// |I(p + a) - I(p + b)| in CIELab (Euclidean), or 1e3 when p + a or p + b is outside the image.
inline double seam_term(const SynthState& s, int px, int py, int ax, int ay, int bx, int by) {
    const int xa = px + ax, ya = py + ay, xb = px + bx, yb = py + by;
    if (xa < 0 || ya < 0 || xa >= s.w || ya >= s.h || xb < 0 || yb < 0 || xb >= s.w || yb >= s.h) return 1e3;
    const float* A = s.lab + 3 * s.gi(xa, ya);
    const float* B = s.lab + 3 * s.gi(xb, yb);
    double d2 = 0;
    for (int ch = 0; ch < 3; ++ch) d2 += double(A[ch] - B[ch]) * double(A[ch] - B[ch]);
    return std::sqrt(d2);
}

/// Seam cost of neighbours p, q (pixel indices) carrying offsets a and b (Kwatra et al. 2003):
/// |I(p+a) - I(p+b)| + |I(q+a) - I(q+b)| in CIELab; 0 when a == b.
inline double seam_cost(const SynthState& s, int px, int py, int qx, int qy, int ax, int ay, int bx, int by) {
    if (ax == bx && ay == by) return 0.0;
    double c = 1e-3;
    c += seam_term(s, px, py, ax, ay, bx, by);
    c += seam_term(s, qx, qy, ax, ay, bx, by);
    return c;
}

/// Global seam optimisation after the greedy fill (refine_seams() below): alpha-expansion over
/// the offsets that were pasted, each move restricted to the windows that used that offset. Its
/// steps: group_offsets() (the labels and their windows), collect_candidates() (the pixels each
/// move may switch), then per sweep and label expand() (gather_members(), add_member_terms() per
/// member, the cut and the switch).
struct SeamRefiner {
    SynthState& s;
    const SynthesisOptions& o;
    const int w, h, r;
    // distinct offsets in first-use order, with their windows
    std::vector<std::pair<int, int>> labels;
    std::vector<std::vector<int>> windows;  // indices into pastes
    // Per label: the region pixels its windows (grown by 2) reach whose source at that label's
    // offset is inside the image, in first-visit order (windows in order, each in raster order).
    // A move takes those whose offset is not already the label, in that order. The lists depend
    // on nothing that changes, so they are collected once.
    std::vector<std::int32_t> cand_start, cand, cand_x, cand_y;  // box index, coordinates
    std::vector<int> node;                      // box: the node of a member of the current move, else -1
    std::vector<std::int32_t> members, mx, my;  // box index and coordinates of each node
    std::vector<double> sterm;                  // per node: |I(p + c_p) - I(p + a)|
    MaxFlow<double> g;

    const std::vector<std::uint8_t>* band;  // box: the pixels a move may switch (null: all)

    SeamRefiner(SynthState& state, const SynthesisOptions& options, const std::vector<std::uint8_t>* b)
        : s(state), o(options), w(state.w), h(state.h), r(state.r), band(b) {}

    /// labels: the distinct pasted offsets in first-use order; windows: the pastes of each.
    void group_offsets(const std::vector<PasteRecord>& pastes) {
        std::vector<std::pair<std::pair<int, int>, int>> keyed;
        keyed.reserve(pastes.size());
        for (std::size_t i = 0; i < pastes.size(); ++i) keyed.push_back({{pastes[i].ox, pastes[i].oy}, int(i)});
        std::stable_sort(keyed.begin(), keyed.end(),
                         [](const std::pair<std::pair<int, int>, int>& a,
                            const std::pair<std::pair<int, int>, int>& b) { return a.first < b.first; });
        std::vector<std::pair<int, int>> first_use;  // (first paste index, group index)
        std::vector<std::vector<int>> groups;
        for (std::size_t i = 0; i < keyed.size();) {
            std::size_t j = i;
            std::vector<int> group;
            while (j < keyed.size() && keyed[j].first == keyed[i].first) group.push_back(keyed[j++].second);
            first_use.push_back({group.front(), int(labels.size())});
            labels.push_back(keyed[i].first);
            groups.push_back(std::move(group));
            i = j;
        }
        std::sort(first_use.begin(), first_use.end());
        std::vector<std::pair<int, int>> l2;
        l2.reserve(labels.size());
        windows.reserve(labels.size());
        for (const auto& f : first_use) {
            l2.push_back(labels[std::size_t(f.second)]);
            windows.push_back(std::move(groups[std::size_t(f.second)]));
        }
        labels.swap(l2);
    }

    /// cand_start, cand, cand_x, cand_y: the candidate pixels of every label's moves.
    void collect_candidates(const std::vector<PasteRecord>& pastes) {
        cand_start.assign(labels.size() + 1, 0);
        std::vector<std::uint32_t> seen(s.region.size(), 0);
        const int reach = r + 2;
        for (std::size_t L = 0; L < labels.size(); ++L) {
            const int ax = labels[L].first, ay = labels[L].second;
            const std::uint32_t tag = static_cast<std::uint32_t>(L + 1);
            for (int pi : windows[L]) {
                const PasteRecord& pr = pastes[std::size_t(pi)];
                const int xa = std::max({0, pr.tx - reach, -ax}), xb = std::min({w - 1, pr.tx + reach, w - 1 - ax});
                const int ya = std::max({0, pr.ty - reach, -ay}), yb = std::min({h - 1, pr.ty + reach, h - 1 - ay});
                for (int y = ya; y <= yb; ++y) {
                    std::size_t l = s.li(xa, y);
                    for (int x = xa; x <= xb; ++x, ++l) {
                        if (!s.region[l] || seen[l] == tag || (band && !(*band)[l])) continue;
                        seen[l] = tag;
                        cand.push_back(static_cast<std::int32_t>(l));
                        cand_x.push_back(x);
                        cand_y.push_back(y);
                    }
                }
            }
            cand_start[L + 1] = static_cast<std::int32_t>(cand.size());
        }
    }

    double data_cost(int x, int y, int ox, int oy) const {
        const int sx = x + ox, sy = y + oy;
        if (sx < 0 || sy < 0 || sx >= w || sy >= h) return 1e9;
        const bool sharp = !s.detail.empty() && s.detail[s.li(x, y)];
        const float* bm = sharp ? s.sharp_bmap : s.bmap;
        const float* tm = sharp ? s.sharp_tmap : s.tmap;
        return o.map_weight * std::fabs(double(bm[s.gi(sx, sy)]) - double(tm[s.gi(x, y)]));
    }

    /// The members of label L's move: its candidates whose offset is not (ax, ay) yet, numbered in
    /// `node`, with their seam terms. Returns whether there is any.
    bool gather_members(std::size_t L, int ax, int ay) {
        members.clear();
        mx.clear();
        my.clear();
        sterm.clear();
        for (std::int32_t k = cand_start[L]; k < cand_start[L + 1]; ++k) {
            const std::size_t l = std::size_t(cand[std::size_t(k)]);
            if (s.offx[l] == ax && s.offy[l] == ay) continue;
            node[l] = int(members.size());
            members.push_back(static_cast<std::int32_t>(l));
            const int x = cand_x[std::size_t(k)], y = cand_y[std::size_t(k)];
            mx.push_back(x);
            my.push_back(y);
            sterm.push_back(seam_term(s, x, y, s.offx[l], s.offy[l], ax, ay));
        }
        return !members.empty();
    }

    /// The terms of member m in the move to offset (ax, ay): its data costs, the seam costs to its
    /// fixed neighbours and the pair terms with the members after it.
    void add_member_terms(std::size_t m, int ax, int ay) {
        // the current offset of every box pixel (0 outside the region and where nothing is known)
        const std::vector<std::int32_t>& offx = s.offx;
        const std::vector<std::int32_t>& offy = s.offy;
        const std::ptrdiff_t bws = s.bw;
        const std::size_t i = std::size_t(members[m]);
        const int x = mx[m], y = my[m];
        const int cx = offx[i], cy = offy[i];
        const double sp = sterm[m];
        double keep = data_cost(x, y, cx, cy), sw = data_cost(x, y, ax, ay);
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& d : nb) {
            const int qx = x + d[0], qy = y + d[1];
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const std::size_t q = std::size_t(std::ptrdiff_t(i) + d[0] + d[1] * bws);
            const int dx = offx[q], dy = offy[q];
            const bool same = dx == cx && dy == cy;
            if (node[q] >= 0) {
                if (node[q] < int(m)) continue;  // each pair once
                const double sq = sterm[std::size_t(node[q])];
                // E00 = V(c_p, c_q), E01 = V(c_p, a), E10 = V(a, c_q), E11 = 0
                double A = 0.0, Bc = 1e-3, C = 1e-3;
                if (!same) {
                    A += 1e-3;
                    A += seam_term(s, x, y, cx, cy, dx, dy);
                    A += seam_term(s, qx, qy, cx, cy, dx, dy);
                }
                Bc += sp;
                Bc += same ? sq : seam_term(s, qx, qy, cx, cy, ax, ay);
                C += same ? sp : seam_term(s, x, y, ax, ay, dx, dy);
                C += sq;
                const int u = int(m), v = node[q];
                // E = A + (C - A) x_u + (0 - C) x_v + (B + C - A) (1 - x_u) x_v
                if (C - A > 0)
                    g.add_tweights(u, C - A, 0.0);
                else
                    g.add_tweights(u, 0.0, A - C);
                g.add_tweights(v, 0.0, C);  // -C x_v == C (1 - x_v) - C
                const double e = Bc + C - A;
                g.add_edge(u, v, e > 0 ? e : 0.0, 0.0);
                continue;
            }
            // fixed neighbour
            if (!same) {
                double c = 1e-3;
                c += seam_term(s, x, y, cx, cy, dx, dy);
                c += seam_term(s, qx, qy, cx, cy, dx, dy);
                keep += c;
            }
            if (dx != ax || dy != ay) {
                double c = 1e-3;
                c += same ? sp : seam_term(s, x, y, ax, ay, dx, dy);
                c += seam_term(s, qx, qy, ax, ay, dx, dy);
                sw += c;
            }
        }
        g.add_tweights(int(m), sw, keep);  // (paid if switched, paid if kept)
    }

    /// The expansion move of label L: the members switch to its offset where the cut says so.
    void expand(std::size_t L) {
        const int ax = labels[L].first, ay = labels[L].second;
        if (!gather_members(L, ax, ay)) return;
        g.clear();
        g.add_node(int(members.size()));
        // x = 0 keeps the current offset (source side), x = 1 switches to alpha (sink side).
        // Seam costs as seam_cost() computes them (1e-3 + the term at p + the term at q), with
        // the terms that are known already taken from sterm (the terms are symmetric in the
        // two offsets, bit for bit).
        for (std::size_t m = 0; m < members.size(); ++m) add_member_terms(m, ax, ay);
        Expected<double> f = g.try_solve();
        const bool solved = f.ok();
        for (std::size_t m = 0; m < members.size(); ++m) {
            const std::size_t i = std::size_t(members[m]);
            if (solved && !g.on_source_side(int(m))) s.set_source(i, mx[m], my[m], ax, ay);
            node[i] = -1;
        }
    }

    void run(const std::vector<PasteRecord>& pastes) {
        group_offsets(pastes);
        node.assign(s.region.size(), -1);
        collect_candidates(pastes);
        for (int sweep = 0; sweep < o.seam_sweeps; ++sweep)
            for (std::size_t L = 0; L < labels.size(); ++L) expand(L);
    }
};

/// Global seam optimisation after the greedy fill: alpha-expansion over the offsets that were
/// pasted, each move restricted to the windows that used that offset (dilated by the patch
/// radius). Energy: sum over region pixels of map_weight * |S_B(p + o_p) - T(p)| plus the seam
/// cost of every 4-neighbour pair (pixels outside the region keep offset 0: the real background).
/// The seam cost obeys the triangle inequality, so every expansion move is an exact min-cut and
/// the energy never rises.
inline void refine_seams(SynthState& s, const std::vector<PasteRecord>& pastes, const SynthesisOptions& o,
                         const std::vector<std::uint8_t>* band = nullptr) {
    SeamRefiner(s, o, band).run(pastes);
}

/// The box pixels within Chebyshev distance d of a seam of s's labelling: a 4-neighbour pair of
/// box pixels with different offsets (pixels outside the region have offset 0, the background).
inline std::vector<std::uint8_t> seam_band(const SynthState& s, int d) {
    const int bw = s.bw, bh = s.bh;
    const std::size_t n = std::size_t(bw) * std::size_t(bh);
    std::vector<std::uint8_t> seam(n, 0), row(n, 0), band(n, 0);
    for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (x + 1 < bw && (s.offx[l] != s.offx[l + 1] || s.offy[l] != s.offy[l + 1])) seam[l] = seam[l + 1] = 1;
            const std::size_t u = l + std::size_t(bw);
            if (y + 1 < bh && (s.offx[l] != s.offx[u] || s.offy[l] != s.offy[u])) seam[l] = seam[u] = 1;
        }
    for (int y = 0; y < bh; ++y) {  // dilation: rows, then columns, by running distances
        const std::size_t l0 = std::size_t(y) * std::size_t(bw);
        int last = -(1 << 20);
        for (int x = 0; x < bw; ++x) {
            if (seam[l0 + std::size_t(x)]) last = x;
            if (x - last <= d) row[l0 + std::size_t(x)] = 1;
        }
        last = 1 << 20;
        for (int x = bw - 1; x >= 0; --x) {
            if (seam[l0 + std::size_t(x)]) last = x;
            if (last - x <= d) row[l0 + std::size_t(x)] = 1;
        }
    }
    for (int x = 0; x < bw; ++x) {
        int last = -(1 << 20);
        for (int y = 0; y < bh; ++y) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (row[l]) last = y;
            if (y - last <= d) band[l] = 1;
        }
        last = 1 << 20;
        for (int y = bh - 1; y >= 0; --y) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (row[l]) last = y;
            if (last - y <= d) band[l] = 1;
        }
    }
    return band;
}

}  // namespace detail

/// What a pixel of a seam grid may do.
enum class SeamConstraint : std::uint8_t {
    free,     ///< the cut decides: old (A) or new (B)
    force_a,  ///< keeps A (already there and fixed)
    force_b,  ///< takes B (nothing there yet)
    absent    ///< not part of the grid (no pixel, no cost)
};

namespace detail {

/// Reusable buffers of min_cut_seam_into.
struct SeamScratch {
    std::vector<double> diff;
    std::vector<int> node;
    std::vector<std::uint8_t> out;  ///< the labels of the last call
};

/// The cut of min_cut_seam_into from the differences |A(p) - B(p)| (`diff`, read only where a
/// free pixel or a neighbour of one is).
inline Status min_cut_seam_graph(const double* diff, const SeamConstraint* con, int w, int h, MaxFlow<double>& g,
                                 SeamScratch& sc) {
    const std::size_t n = std::size_t(w) * std::size_t(h);
    sc.out.assign(n, 0);
    sc.node.assign(n, -1);
    int* node = sc.node.data();
    std::uint8_t* out = sc.out.data();
    int nodes = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (con[i] == SeamConstraint::force_b) out[i] = 1;
        if (con[i] == SeamConstraint::free) node[i] = nodes++;
    }
    if (nodes == 0) return Status();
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
                const int u = node[p], v = node[q];
                if (u < 0 && v < 0) continue;  // two forced pixels: no cost to cut
                const double cost = diff[p] + diff[q];
                if (u >= 0 && v >= 0) {
                    g.add_edge(u, v, cost, cost);
                } else {
                    const int f = u >= 0 ? u : v;
                    const SeamConstraint other = u >= 0 ? con[q] : con[p];
                    // a free pixel next to a forced one pays the cost if it takes the other label
                    if (other == SeamConstraint::force_a)
                        g.add_tweights(f, cost, 0.0);
                    else
                        g.add_tweights(f, 0.0, cost);
                }
            }
        }
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) g.add_tweights(node[i], 1e-9, 0.0);
    Expected<double> f = g.try_solve();
    if (!f.ok()) return f.status();
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) out[i] = g.on_source_side(node[i]) ? 0 : 1;
    return Status();
}

/// min_cut_seam (below) on checked arguments, into sc.out, with the graph g (cleared first).
inline Status min_cut_seam_into(const float* a, const float* b, const SeamConstraint* con, int w, int h, int channels,
                                MaxFlow<double>& g, SeamScratch& sc) {
    const std::size_t n = std::size_t(w) * std::size_t(h);
    sc.diff.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (con[i] == SeamConstraint::absent) continue;  // its difference is never used
        double d2 = 0;
        for (int c = 0; c < channels; ++c) {
            const double t = double(a[i * std::size_t(channels) + std::size_t(c)]) -
                             double(b[i * std::size_t(channels) + std::size_t(c)]);
            d2 += t * t;
        }
        sc.diff[i] = std::sqrt(d2);
    }
    return min_cut_seam_graph(sc.diff.data(), con, w, h, g, sc);
}

/// min_cut_seam (below) on checked arguments (returns its error, never raises).
inline Expected<std::vector<std::uint8_t>> min_cut_seam_impl(const float* a, const float* b, const SeamConstraint* con,
                                                             int w, int h, int channels, MaxFlow<double>* scratch) {
    MaxFlow<double> own;
    SeamScratch sc;
    CAMO_DETAIL_CHECK(min_cut_seam_into(a, b, con, w, h, channels, scratch ? *scratch : own, sc));
    return std::move(sc.out);
}

}  // namespace detail

/// The min-cut seam of Kwatra et al. 2003 between an old patch A and a new patch B over a
/// w x h grid of `channels`-channel pixels (row-major, a and b hold w*h*channels floats): a
/// labelling (0 = A, 1 = B) of the free pixels that minimises the sum, over 4-neighbour pairs
/// (p, q) that end up with different labels, of |A(p) - B(p)| + |A(q) - B(q)| (Euclidean norm
/// over the channels). Forced pixels keep their label; absent ones take no part. Returns one
/// label per grid pixel (forced and absent pixels: their label, absent = 0). `scratch` may
/// pass a MaxFlow to reuse its memory.
inline Expected<std::vector<std::uint8_t>> min_cut_seam(const float* a, const float* b, const SeamConstraint* con,
                                                        int w, int h, int channels,
                                                        detail::MaxFlow<double>* scratch = nullptr) {
    if (w < 1 || h < 1 || channels < 1)
        return detail::raise(detail::error(Errc::invalid_argument, "seam grid of ", w, "x", h, "x", channels,
                                           " is not allowed: all sizes must be at least 1"));
    if (!a || !b || !con) return detail::raise(detail::error(Errc::invalid_argument, "seam grid data is null"));
    return detail::raise(detail::min_cut_seam_impl(a, b, con, w, h, channels, scratch));
}

/// Checks the inputs of synthesize().
inline Status validate(const SynthesisInput& in, const SynthesisOptions& o) {
    CAMO_DETAIL_CHECK(detail::check_view("background_rgb", in.background_rgb, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_DETAIL_CHECK(detail::check_view("background_map", in.background_map, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("target_map", in.target_map, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("region", in.region, 1u << 1));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background_rgb", in.background_rgb, "background_lab", in.background_lab));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background_rgb", in.background_rgb, "background_map", in.background_map));
    CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "target_map", in.target_map));
    CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "region", in.region));
    if (!in.detail.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view("detail", in.detail, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "detail", in.detail));
    }
    if (!in.keep_smooth.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view("keep_smooth", in.keep_smooth, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "keep_smooth", in.keep_smooth));
    }
    CAMO_DETAIL_CHECK(check(o));
    if (o.patch_size > in.background_rgb.width() || o.patch_size > in.background_rgb.height())
        return detail::error(Errc::invalid_argument, "patch_size = ", o.patch_size, " is larger than the ",
                             in.background_rgb.width(), "x", in.background_rgb.height(), " background");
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
    /// per row: centre lies under a figure of the region it was built with (informational:
    /// synthesize() takes the covered bonus from its own input's region, so a database is reused
    /// with another region safely)
    std::vector<std::uint8_t> covered;
    detail::SearchIndex index;
    int structure_scale = 1;  ///< the options it was built with (its rows are the coarse images' then)
    double map_sigma = 0;     ///< ... and the blur of the map its rows carry
};

namespace detail {

/// Image rows per parallel chunk, and database rows per parallel chunk (fixed: the chunk
/// boundaries never depend on the hook).
inline constexpr std::size_t synth_grain_rows = 32;
inline constexpr std::size_t synth_grain_db = 512;

/// A packed pointer to the view's floats: the view itself when packed, else a copy kept in `copy`.
inline const float* packed_floats(const ConstImageView<float>& v, Image<float>& copy) {
    if (v.stride() == std::ptrdiff_t(v.width()) * v.channels()) return v.data();
    copy = Image<float>::copy_of(v);
    return copy.data();
}

/// The state's frame (size, patch, radius) and its packed background L*a*b* and segment map
/// (`lab`, `bmap` keep copies of views that are not packed).
/// The L* standard deviation of the P x P window centred on every pixel (clipped to the image).
inline std::vector<float> window_energy(const float* lab, int w, int h, int P) {
    const std::size_t W1 = std::size_t(w) + 1;
    std::vector<double> s1(W1 * (std::size_t(h) + 1), 0.0), s2(s1.size(), 0.0);
    for (int y = 0; y < h; ++y) {
        double a = 0, b = 0;
        for (int x = 0; x < w; ++x) {
            const double L = lab[3 * (std::size_t(y) * std::size_t(w) + std::size_t(x))];
            a += L;
            b += L * L;
            s1[(std::size_t(y) + 1) * W1 + std::size_t(x) + 1] = s1[std::size_t(y) * W1 + std::size_t(x) + 1] + a;
            s2[(std::size_t(y) + 1) * W1 + std::size_t(x) + 1] = s2[std::size_t(y) * W1 + std::size_t(x) + 1] + b;
        }
    }
    const int r = P / 2;
    std::vector<float> e(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t x0 = std::size_t(std::max(0, x - r)), x1 = std::size_t(std::min(w, x + r + 1));
            const std::size_t y0 = std::size_t(std::max(0, y - r)), y1 = std::size_t(std::min(h, y + r + 1));
            auto box = [&](const std::vector<double>& s) {
                return s[y1 * W1 + x1] - s[y0 * W1 + x1] - s[y1 * W1 + x0] + s[y0 * W1 + x0];
            };
            const double n = double((x1 - x0) * (y1 - y0)), m = box(s1) / n;
            e[std::size_t(y) * std::size_t(w) + std::size_t(x)] =
                static_cast<float>(std::sqrt(std::max(0.0, box(s2) / n - m * m)));
        }
    return e;
}

/// The energy wanted inside the region: the background's own energy outside it, carried inwards
/// by normalised convolution (a Gaussian of `sigma` over the outside pixels, divided by its
/// weight); where even a wider one (sigma_far) has little weight, the mean outside. Smooth by
/// construction, so it is computed on a grid of 4 x 4 blocks and interpolated bilinearly.
inline std::vector<float> wanted_energy(const std::vector<float>& e, const ConstImageView<std::uint8_t>& region, int w,
                                        int h, double sigma, double sigma_far) {
    constexpr int F = 4;
    const int cw = (w + F - 1) / F, ch = (h + F - 1) / F;
    const std::size_t CN = std::size_t(cw) * std::size_t(ch);
    std::vector<double> num(CN, 0.0), den(CN, 0.0);
    double all = 0, cnt = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (!region.at(x, y)) {
                const std::size_t c = std::size_t(y / F) * std::size_t(cw) + std::size_t(x / F);
                const double v = e[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                num[c] += v;
                den[c] += 1.0;
                all += v;
                cnt += 1.0;
            }
    const double mean = cnt > 0 ? all / cnt : 0.0;
    std::vector<double> n1 = num, d1 = den, n2 = std::move(num), d2 = std::move(den);
    gaussian3(n1, cw, ch, sigma / F);
    gaussian3(d1, cw, ch, sigma / F);
    gaussian3(n2, cw, ch, sigma_far / F);
    gaussian3(d2, cw, ch, sigma_far / F);
    const double full = double(F * F);  // a block's weight when all of it is outside
    std::vector<float> t(e);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!region.at(x, y)) continue;
            // bilinear in the grid of block centres
            const double gx = std::min(double(cw - 1), std::max(0.0, (x + 0.5) / F - 0.5));
            const double gy = std::min(double(ch - 1), std::max(0.0, (y + 0.5) / F - 0.5));
            const int x0 = int(gx), y0 = int(gy), x1 = std::min(cw - 1, x0 + 1), y1 = std::min(ch - 1, y0 + 1);
            const double ax = gx - x0, ay = gy - y0;
            auto lerp = [&](const std::vector<double>& g) {
                auto at = [&](int u, int v) { return g[std::size_t(v) * std::size_t(cw) + std::size_t(u)]; };
                return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x1, y0)) +
                       ay * ((1 - ax) * at(x0, y1) + ax * at(x1, y1));
            };
            const double a1 = lerp(d1), a2 = lerp(d2);
            const double v = a1 > 0.05 * full ? lerp(n1) / a1 : (a2 > 1e-3 * full ? lerp(n2) / a2 : mean);
            t[std::size_t(y) * std::size_t(w) + std::size_t(x)] = static_cast<float>(v);
        }
    return t;
}

/// The colours the background around a region has: a histogram of a* and b* in bins of 4 units
/// over [-64, 64) (clamped) of the pixels outside the region within `radius` of it (chamfer 3-4
/// units: 3 per pixel). A colour is foreign when its bin and the 8 around it hold less than
/// kRare of those pixels: the tolerance of a bin either side keeps the ring's own variation in.
class ForeignColours {
public:
    static constexpr int kBins = 32;
    static constexpr double kRare = 0.002;

    /// lab: packed 3 channels, whole image (w x h); dist(i): the chamfer distance of image pixel
    /// i to the region (0 inside it); the pixels of box [x0, x1) x [y0, y1) are looked at.
    template <class Dist>
    void build(const float* lab, int w, int x0, int y0, int x1, int y1, double radius, Dist&& dist) {
        std::vector<double> hist(std::size_t(kBins) * kBins, 0.0);
        double n = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                const double d = double(dist(i));
                if (d <= 0 || d > 3.0 * radius) continue;
                hist[bin(lab + 3 * i)] += 1;
                n += 1;
            }
        rare_.assign(hist.size(), 1);
        if (n <= 0) {  // no ring: nothing is foreign
            rare_.assign(hist.size(), 0);
            return;
        }
        for (int a = 0; a < kBins; ++a)
            for (int b = 0; b < kBins; ++b) {
                double s = 0;
                for (int da = std::max(0, a - 1); da <= std::min(kBins - 1, a + 1); ++da)
                    for (int db = std::max(0, b - 1); db <= std::min(kBins - 1, b + 1); ++db)
                        s += hist[std::size_t(da) * kBins + std::size_t(db)];
                rare_[std::size_t(a) * kBins + std::size_t(b)] = s < kRare * n ? 1 : 0;
            }
    }
    bool empty() const noexcept { return rare_.empty(); }
    /// Whether the colour of the Lab pixel p is foreign.
    bool foreign(const float* p) const { return rare_[bin(p)] != 0; }
    /// The share of foreign pixels in the P x P window centred at (cx, cy) (fully inside).
    double share(const float* lab, int w, int cx, int cy, int P) const {
        const int r = P / 2;
        int k = 0;
        for (int y = cy - r; y <= cy + r; ++y) {
            const float* p = lab + 3 * (std::size_t(y) * std::size_t(w) + std::size_t(cx - r));
            for (int x = 0; x < P; ++x, p += 3) k += rare_[bin(p)];
        }
        return double(k) / double(P * P);
    }

private:
    std::vector<std::uint8_t> rare_;
    static std::size_t bin(const float* p) {
        // floor((v + 64) / 4) clamped to the bins (truncation is the floor of a positive value;
        // NaN goes to bin 0)
        auto q = [](float v) {
            const float t = (v + 64.0f) * 0.25f;
            return !(t > 0.0f) ? std::size_t(0) : (t >= float(kBins - 1) ? std::size_t(kBins - 1) : std::size_t(t));
        };
        return q(p[1]) * kBins + q(p[2]);
    }
};

inline void set_up_state(SynthState& st, const SynthesisInput& in, int patch_size, Image<float>& lab,
                         Image<float>& bmap) {
    st.w = in.background_rgb.width();
    st.h = in.background_rgb.height();
    st.P = patch_size;
    st.r = patch_size / 2;
    st.lab = packed_floats(in.background_lab, lab);
    st.bmap = packed_floats(in.background_map, bmap);
}

/// The window energies (and, with a region, the energies wanted in it) when texture_weight > 0.
inline void set_up_energy(SynthState& st, const SynthesisInput& in, std::vector<float>& energy,
                          std::vector<float>* wanted) {
    energy = window_energy(st.lab, st.w, st.h, st.P);
    st.energy = energy.data();
    if (!wanted) return;
    const Rect b = mask_bbox(in.region);
    const double far = std::max(2.0 * st.P, 0.5 * double(std::max(b.w, b.h)));
    *wanted = wanted_energy(energy, in.region, st.w, st.h, 2.0 * st.P, far);
    st.tenergy = wanted->data();
}

/// row[x] = min(row[x], nb[x] + 3, nb[x - 1] + 4, nb[x + 1] + 4) for the pixels x of a row whose
/// neighbours in the adjacent row nb lie in the image (min is exact and order-free).
template <class T>
void chamfer_from_row(T* row, const T* nb, int w) {
    auto relax = [](T& d, std::int32_t v) {
        if (v < std::int32_t(d)) d = static_cast<T>(v);
    };
    relax(row[0], std::int32_t(nb[0]) + 3);
    if (w == 1) return;
    relax(row[0], std::int32_t(nb[1]) + 4);
    int x = 1;
#if defined(__GNUC__)
    if constexpr (std::is_same<T, std::uint16_t>::value) {  // 8 at a time (inf <= 65531: no sum wraps)
        typedef std::uint16_t u16x8 __attribute__((vector_size(16)));
        const u16x8 three = {3, 3, 3, 3, 3, 3, 3, 3}, four = {4, 4, 4, 4, 4, 4, 4, 4};
        auto load = [](const T* p) {
            u16x8 v;
            std::memcpy(&v, p, sizeof v);
            return v;
        };
        for (; x + 8 < w; x += 8) {
            const u16x8 a = load(nb + x) + three, b = load(nb + x - 1) + four, c = load(nb + x + 1) + four;
            u16x8 m = b < c ? b : c;
            m = a < m ? a : m;
            u16x8 d = load(row + x);
            d = m < d ? m : d;
            std::memcpy(row + x, &d, sizeof d);
        }
    }
#endif
    for (; x + 1 < w; ++x) {
        relax(row[x], std::int32_t(nb[x]) + 3);
        relax(row[x], std::int32_t(nb[x - 1]) + 4);
        relax(row[x], std::int32_t(nb[x + 1]) + 4);
    }
    relax(row[w - 1], std::int32_t(nb[w - 1]) + 3);
    relax(row[w - 1], std::int32_t(nb[w - 2]) + 4);
}

/// Chamfer 3-4 distance (within 8% of Euclid) of every image pixel to the nearest region pixel
/// of the box, in `dist` (w*h values; `inf` must exceed every distance by more than 4, and for
/// 16-bit values be at most 65531 so that inf + 4 fits).
template <class T>
void chamfer_to_region(const SynthState& st, T inf, std::vector<T>& dist) {
    const int w = st.w, h = st.h;
    dist.assign(std::size_t(w) * std::size_t(h), inf);
    for (int y = st.by; y < st.by + st.bh; ++y)
        for (int x = st.bx; x < st.bx + st.bw; ++x)
            if (st.region[st.li(x, y)]) dist[st.gi(x, y)] = 0;
    // the two passes of the 3-4 mask; per row first the three neighbours of the previous row
    // (free of dependencies), then the running one along the row
    auto relax = [](T& d, std::int32_t v) {
        if (v < std::int32_t(d)) d = static_cast<T>(v);
    };
    for (int y = 0; y < h; ++y) {
        T* row = dist.data() + std::size_t(y) * std::size_t(w);
        if (y > 0) chamfer_from_row(row, row - w, w);
        for (int x = 1; x < w; ++x) relax(row[x], std::int32_t(row[x - 1]) + 3);
    }
    for (int y = h - 1; y >= 0; --y) {
        T* row = dist.data() + std::size_t(y) * std::size_t(w);
        if (y + 1 < h) chamfer_from_row(row, row + w, w);
        for (int x = w - 2; x >= 0; --x) relax(row[x], std::int32_t(row[x + 1]) + 3);
    }
}

}  // namespace detail

namespace detail {

/// A copy of the packed w x h plane `src` blurred by a Gaussian of standard deviation sigma
/// (three box passes per axis, borders clamped).
inline std::vector<float> blurred_plane(const float* src, int w, int h, double sigma) {
    std::vector<double> v(src, src + std::size_t(w) * std::size_t(h));
    gaussian3(v, w, h, sigma);
    return std::vector<float>(v.begin(), v.end());
}

/// The images of a structure-scale run: background, maps and region box-averaged f x f (the
/// last blocks of a side not divisible by f average the pixels they have); a coarse pixel is in
/// the region when any of its block is.
struct CoarseInput {
    Image<std::uint8_t> rgb;
    Image<float> lab, bmap, tmap;
    Image<std::uint8_t> region, keep_smooth;
    SynthesisInput in;

    CoarseInput(const SynthesisInput& fine, int f) {
        const int w = fine.background_rgb.width(), h = fine.background_rgb.height();
        const int W = (w + f - 1) / f, H = (h + f - 1) / f, bc = fine.background_rgb.channels();
        rgb = Image<std::uint8_t>(W, H, 3);
        lab = Image<float>(W, H, 3);
        bmap = Image<float>(W, H, 1);
        tmap = Image<float>(W, H, 1);
        region = Image<std::uint8_t>(W, H, 1);
        // a row of blocks at a time, row by row: each block's sums in the order of its pixels
        // (rows, then columns), as a loop over the block alone would add them
        const std::size_t Wn = std::size_t(W);
        std::vector<double> sum(Wn * 8);
        std::vector<std::uint8_t> any(Wn);
        const int bmc = fine.background_map.channels(), tmc = fine.target_map.channels(), rc = fine.region.channels(),
                  lc = fine.background_lab.channels();
        const int g1 = bc >= 3 ? 1 : 0, g2 = bc >= 3 ? 2 : 0;  // grey: its one channel three times
        for (int Y = 0; Y < H; ++Y) {
            std::fill(sum.begin(), sum.end(), 0.0);
            std::fill(any.begin(), any.end(), std::uint8_t(0));
            const int y1 = std::min(h, Y * f + f);
            for (int y = Y * f; y < y1; ++y) {
                const std::uint8_t* p = fine.background_rgb.row(y);
                const float* q = fine.background_lab.row(y);
                const float* bm = fine.background_map.row(y);
                const float* tm = fine.target_map.row(y);
                const std::uint8_t* rg = fine.region.row(y);
                for (int X = 0; X < W; ++X) {
                    // the running sums in registers, each added to in pixel order (the colour
                    // sums are of integers: exact in any order)
                    double* a = &sum[std::size_t(X) * 8];
                    double l0 = a[3], l1 = a[4], l2 = a[5], m0 = a[6], m1 = a[7];
                    unsigned c0 = 0, c1 = 0, c2 = 0, hit = 0;
                    const int x1 = std::min(w, X * f + f);
                    for (int x = X * f; x < x1; ++x) {
                        const std::uint8_t* px = p + std::ptrdiff_t(x) * bc;
                        const float* lx = q + std::ptrdiff_t(x) * lc;
                        c0 += px[0];
                        c1 += px[g1];
                        c2 += px[g2];
                        l0 += lx[0];
                        l1 += lx[1];
                        l2 += lx[2];
                        m0 += bm[std::ptrdiff_t(x) * bmc];
                        m1 += tm[std::ptrdiff_t(x) * tmc];
                        hit |= rg[std::ptrdiff_t(x) * rc];
                    }
                    a[0] += double(c0);
                    a[1] += double(c1);
                    a[2] += double(c2);
                    a[3] = l0;
                    a[4] = l1;
                    a[5] = l2;
                    a[6] = m0;
                    a[7] = m1;
                    any[std::size_t(X)] = any[std::size_t(X)] || hit != 0;
                }
            }
            for (int X = 0; X < W; ++X) {
                const double* a = &sum[std::size_t(X) * 8];
                const double n = double((y1 - Y * f) * (std::min(w, X * f + f) - X * f));
                for (int ch = 0; ch < 3; ++ch) {
                    rgb.at(X, Y, ch) = static_cast<std::uint8_t>(std::lround(a[ch] / n));
                    lab.at(X, Y, ch) = static_cast<float>(a[3 + ch] / n);
                }
                bmap.at(X, Y) = static_cast<float>(a[6] / n);
                tmap.at(X, Y) = static_cast<float>(a[7] / n);
                region.at(X, Y) = any[std::size_t(X)] ? 255 : 0;
            }
        }
        in.background_rgb = rgb.cview();
        in.background_lab = lab.cview();
        in.background_map = bmap.cview();
        in.target_map = tmap.cview();
        in.region = region.cview();
        if (!fine.keep_smooth.empty()) {  // a block keeps smooth sources if any of its pixels does
            keep_smooth = Image<std::uint8_t>(W, H, 1, 0);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    if (fine.keep_smooth.at(x, y)) keep_smooth.at(x / f, y / f) = 255;
            in.keep_smooth = keep_smooth.cview();
        }
    }
};

/// The options of a structure-scale run's coarse fill: the paper's scale on the coarse images,
/// the map blurred by the same amount in their pixels.
inline SynthesisOptions coarse_options(const SynthesisOptions& o) {
    SynthesisOptions oc = o;
    oc.structure_scale = 1;
    oc.map_sigma = o.map_sigma / o.structure_scale;
    return oc;
}

/// build_patch_database() on validated arguments (returns its error, never raises).
inline Expected<PatchDatabase> build_patch_database_run(const SynthesisInput& in, const SynthesisOptions& o,
                                                        const Context& ctx) {
    detail::Progress progress(&ctx.progress);
    CAMO_DETAIL_CHECK(progress.report("patch database", 0.0));
    const int w = in.background_rgb.width(), h = in.background_rgb.height(), P = o.patch_size, r = P / 2;
    Image<float> lab, bmap;  // copies only of views that are not packed
    detail::SynthState st;
    detail::set_up_state(st, in, P, lab, bmap);
    PatchDatabase db;
    db.patch_size = P;
    db.width = w;
    db.height = h;
    {
        // centres row by row (rows in parallel, joined in row order)
        const std::size_t rows = std::size_t(std::max(0, h - 2 * r));
        const detail::Chunks ch(rows, detail::synth_grain_rows);
        std::vector<std::vector<std::int32_t>> part(ch.count());
        const float* bm = st.bmap;  // (the boundaries of the map as it is)
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx.parallel, rows, detail::synth_grain_rows, [&](std::size_t c, std::size_t b0, std::size_t b1) {
                std::vector<std::int32_t>& out = part[c];
                for (int y = r + int(b0); y < r + int(b1); ++y)
                    for (int x = r; x < w - r; ++x) {
                        const std::size_t i = st.gi(x, y);
                        const float v = bm[i];
                        const bool boundary = bm[i - 1] != v || bm[i + 1] != v || bm[i - std::size_t(w)] != v ||
                                              bm[i + std::size_t(w)] != v;
                        const bool take = boundary ? (x % o.boundary_stride == 0 && y % o.boundary_stride == 0)
                                                   : (x % o.interior_stride == 0 && y % o.interior_stride == 0);
                        if (take) out.push_back(y * w + x);
                    }
            }));
        std::size_t total = 0;
        for (const auto& p : part) total += p.size();
        db.centres.reserve(total);
        for (const auto& p : part) db.centres.insert(db.centres.end(), p.begin(), p.end());
    }
    if (db.centres.empty())
        return detail::error(Errc::invalid_argument, "background of ", w, "x", h, " is too small for patch_size = ", P);
    if (db.centres.size() > o.max_database_rows) {  // even subsampling, deterministic
        std::vector<std::int32_t> kept;
        kept.reserve(o.max_database_rows);
        const double step = double(db.centres.size()) / double(o.max_database_rows);
        for (std::size_t k = 0; k < o.max_database_rows; ++k) kept.push_back(db.centres[std::size_t(double(k) * step)]);
        db.centres.swap(kept);
    }
    std::vector<float> energy, blurred;
    if (o.texture_weight > 0) detail::set_up_energy(st, in, energy, nullptr);
    if (o.map_sigma > 0) {
        blurred = detail::blurred_plane(st.bmap, w, h, o.map_sigma);
        st.bmap = blurred.data();
    }
    const int dim = 4 * P * P + (o.texture_weight > 0 ? 1 : 0);
    const std::size_t rows = db.centres.size();
    std::vector<float> data(rows * std::size_t(dim));
    db.covered.resize(rows);
    CAMO_DETAIL_CHECK(detail::parallel_chunks(
        ctx.parallel, rows, detail::synth_grain_db, [&](std::size_t, std::size_t k0, std::size_t k1) {
            for (std::size_t k = k0; k < k1; ++k) {
                const int c = db.centres[k];
                detail::build_row(st, c % w, c / w, data.data() + k * std::size_t(dim));
                db.covered[k] = in.region.at(c % w, c / w) != 0;
            }
        }));
    CAMO_DETAIL_CHECK(progress.report("patch database", 0.3));
    SearchIndexOptions so;
    so.mode = o.search;
    so.clusters = o.clusters;
    so.pca_energy = o.pca_energy;
    so.seed = o.seed;
    CAMO_DETAIL_ASSIGN(db.index, SearchIndex::try_build(std::move(data), rows, dim, so, ctx));
    CAMO_DETAIL_CHECK(progress.report("patch database", 1.0));
    return db;
}

}  // namespace detail

/// Builds the database: windows centred densely on background segment boundaries
/// (boundary_stride) and sparsely inside segments (interior_stride), all fully inside the image.
namespace detail {
/// The engine of build_patch_database(): checks its arguments, returns its error (never raises).
inline Expected<PatchDatabase> build_patch_database_impl(const SynthesisInput& in, const SynthesisOptions& o,
                                                         const Context& ctx) {
    CAMO_DETAIL_CHECK(validate(in, o));
    PatchDatabase db;
    if (o.structure_scale > 1) {
        const CoarseInput ci(in, o.structure_scale);
        const SynthesisOptions oc = coarse_options(o);
        CAMO_DETAIL_CHECK(validate(ci.in, oc));
        CAMO_DETAIL_ASSIGN(db, build_patch_database_run(ci.in, oc, ctx));
    } else {
        CAMO_DETAIL_ASSIGN(db, build_patch_database_run(in, o, ctx));
    }
    db.structure_scale = o.structure_scale;
    db.map_sigma = o.map_sigma;
    return db;
}
}  // namespace detail

inline Expected<PatchDatabase> build_patch_database(const SynthesisInput& in, const SynthesisOptions& o,
                                                    const Context& ctx = {}) {
    return detail::raise(detail::build_patch_database_impl(in, o, ctx));
}

namespace detail {

/// One run of synthesize() on validated arguments and a fitting database (see the file comment).
/// The steps of run(), in order: set_up() (packed views, the box and the region in it),
/// count_window_pixels(), mark_scaffold_centres(), distance_to_region() and source_bias(), fill()
/// (the scaffold and the interior phases of the bucket queue, every window by process(): choose
/// a source, paste() it with its seam), refine_seams(), composite() and stage_images(). The
/// engine returns its errors and never raises.
struct Synthesizer {
    const SynthesisInput& in;
    const SynthesisOptions& o;
    const Context& ctx;
    const PatchDatabase* db;
    detail::Progress progress;
    const int w, h, P, r;
    const int n, dim;
    // packed views are read in place; others are copied once
    Image<float> lab, bmap, tmap;
    std::vector<float> energy, wanted;  // texture_weight > 0: window energies, and those wanted in the region
    detail::SynthState st;
    std::size_t todo = 0, total = 0;  // region pixels still unknown, and in all
    int bx0 = 0, by0 = 0, bw = 0, bh = 0;
    std::size_t B = 0;
    // known[c]: known pixels in the window centred at c (only maintained for region pixels);
    // window_size[c]: its pixels inside the image. Box indices.
    std::vector<std::int16_t> known, window_size;
    // mark: bit 0 = scaffold centre (a region pixel on a boundary of the target map or on the
    // region outline), bit 1 = filled by the scaffold. Box indices.
    std::vector<std::uint8_t> mark;
    SynthesisResult res;
    std::vector<float> query, wts;
    // distance of every pixel to the nearest region pixel (chamfer 3-4, within 8% of Euclid), as
    // a penalty per image diagonal; 16-bit distances when they fit (they are at most 4 (w + h))
    std::vector<std::uint16_t> dist16;
    std::vector<std::int32_t> dist32;
    bool use_penalty = false, small = false;
    double diag = 0, foreign_w = 0;
    detail::ForeignColours foreign;  // foreign_penalty > 0: the colours around the region
    // smooth_penalty > 0: the window spreads (energy's when texture_weight > 0, else own_spread)
    // and the spread below which a source is smooth (0: no penalty)
    std::vector<float> own_spread;
    const float* spread = nullptr;
    double smooth_bar = 0;
    Rect region_box;               // the region's bounding box (set_up())
    std::vector<float> bias;       // per database row: the covered bonus and the penalties (source_bias())
    std::vector<float> bias_kept;  // the same without the smooth-source penalty (SynthesisInput::keep_smooth)
    // Seam scratch: the (P+2)^2 grid of the window and its ring.
    std::vector<double> seam_diff;
    std::vector<SeamConstraint> seam_con;
    detail::SeamScratch seam_scratch;
    MaxFlow<double> graph;
    double match_sum = 0;
    std::size_t matches = 0;
    std::vector<detail::PasteRecord> pastes;
    // Bucket queue keyed by the known count (box indices).
    int maxk = 0;
    std::vector<std::vector<std::int32_t>> bucket;
    // the database matches so far (their mean is the bar of a coherence candidate)
    double db_sum = 0;
    std::size_t db_count = 0;
    int box_margin = 0;  // the state box's margin around the region (0: r + 2)
    // map_sigma > 0: both maps blurred (what the matching reads); the target map as it is (its
    // boundaries are the scaffold's centres)
    std::vector<float> bmap_blur, tmap_blur;
    const float* tmap_cut = nullptr;

    Synthesizer(const SynthesisInput& input, const SynthesisOptions& options, const Context& context,
                const PatchDatabase& database)
        : in(input), o(options), ctx(context), db(&database), progress(&context.progress),
          w(input.background_rgb.width()), h(input.background_rgb.height()), P(options.patch_size),
          r(options.patch_size / 2), n(options.patch_size * options.patch_size),
          dim(4 * options.patch_size * options.patch_size + (options.texture_weight > 0 ? 1 : 0)) {}

    /// The packed views, the region's bounding box and the box of the per-pixel state around it.
    void set_up(bool blur_maps = true) {
        detail::set_up_state(st, in, P, lab, bmap);
        st.tmap = detail::packed_floats(in.target_map, tmap);
        tmap_cut = st.tmap;
        if (o.map_sigma > 0 && blur_maps) {
            bmap_blur = detail::blurred_plane(st.bmap, w, h, o.map_sigma);
            tmap_blur = detail::blurred_plane(st.tmap, w, h, o.map_sigma);
            st.bmap = bmap_blur.data();
            st.tmap = tmap_blur.data();
        }
        if (o.texture_weight > 0) detail::set_up_energy(st, in, energy, &wanted);
        {
            int x0 = w, y0 = h, x1 = -1, y1 = -1;
            for (int y = 0; y < h; ++y) {
                const std::uint8_t* m = in.region.row(y);
                for (int x = 0; x < w; ++x)
                    if (m[x]) {
                        x0 = std::min(x0, x);
                        x1 = std::max(x1, x);
                        y0 = std::min(y0, y);
                        y1 = y;
                        ++todo;
                    }
            }
            st.set_box(x0, y0, x1, y1, box_margin > 0 ? box_margin : r + 2);
            region_box = x1 >= x0 ? Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1} : Rect{};
            for (int y = y0; y <= y1; ++y) {
                const std::uint8_t* m = in.region.row(y);
                for (int x = x0; x <= x1; ++x)
                    if (m[x]) st.region[st.li(x, y)] = 1;
            }
        }
        total = todo;
        bx0 = st.bx, by0 = st.by, bw = st.bw, bh = st.bh;
        B = std::size_t(bw) * std::size_t(bh);
    }

    /// known and window_size of every region pixel (known: the window's pixels outside the region
    /// or with a source already).
    void count_window_pixels() {
        known.assign(B, 0);
        window_size.assign(B, 0);
        // region pixels per window from a summed-area table of the box (every window of a region
        // pixel, clamped to the image, lies inside the box)
        const std::size_t W1 = std::size_t(bw) + 1;
        std::vector<std::int32_t> sat(W1 * (std::size_t(bh) + 1), 0);
        for (int y = 0; y < bh; ++y) {
            std::int32_t run = 0;
            for (int x = 0; x < bw; ++x) {
                const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
                run += st.region[l] && st.prov[l] < 0;  // (the unknown pixels)
                sat[std::size_t(y + 1) * W1 + std::size_t(x + 1)] = sat[std::size_t(y) * W1 + std::size_t(x + 1)] + run;
            }
        }
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const int xa = std::max(x - r, 0) - bx0, xb = std::min(x + r, w - 1) - bx0 + 1;
                const int ya = std::max(y - r, 0) - by0, yb = std::min(y + r, h - 1) - by0 + 1;
                const int ws = (xb - xa) * (yb - ya);
                const std::int32_t inside =
                    sat[std::size_t(yb) * W1 + std::size_t(xb)] - sat[std::size_t(ya) * W1 + std::size_t(xb)] -
                    sat[std::size_t(yb) * W1 + std::size_t(xa)] + sat[std::size_t(ya) * W1 + std::size_t(xa)];
                known[c] = static_cast<std::int16_t>(ws - inside);
                window_size[c] = static_cast<std::int16_t>(ws);
            }
    }

    /// Bit 0 of mark: the scaffold centres.
    void mark_scaffold_centres() {
        mark.assign(B, 0);
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const float v = tmap_cut[st.gi(x, y)];
                const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
                for (const auto& d : nb) {
                    const int xx = x + d[0], yy = y + d[1];
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    if (!st.region[st.li(xx, yy)] || tmap_cut[st.gi(xx, yy)] != v) mark[c] = 1;
                }
            }
    }

    /// dist16 or dist32 (when there is a distance penalty or a foreign-colour penalty), and the
    /// colours around the region (ForeignColours: within max(2 P, 15% of the region's larger
    /// side) of it).
    void distance_to_region() {
        use_penalty = o.distance_penalty > 0;
        const double foreign_penalty = o.foreign_penalty;
        small = 4 * (std::int64_t(w) + std::int64_t(h)) < 65000;
        if (use_penalty || foreign_penalty > 0) {
            if (small)
                detail::chamfer_to_region<std::uint16_t>(st, std::uint16_t(65531), dist16);
            else
                detail::chamfer_to_region<std::int32_t>(st, std::numeric_limits<std::int32_t>::max() / 2, dist32);
        }
        diag = std::sqrt(double(w) * w + double(h) * h);
        foreign_w = foreign_penalty;
        if (foreign_penalty > 0) {
            const Rect b = region_box;
            const double radius = std::max(2.0 * P, 0.15 * double(std::max(b.w, b.h)));
            const int m = static_cast<int>(std::ceil(radius)) + 1;
            foreign.build(st.lab, w, std::max(0, b.x - m), std::max(0, b.y - m), std::min(w, b.right() + m),
                          std::min(h, b.bottom() + m), radius,
                          [&](std::size_t i) { return small ? std::int32_t(dist16[i]) : dist32[i]; });
        }
        if (o.smooth_penalty > 0 && o.smooth_below > 0) smooth_sources();
    }

    /// smooth_penalty: the window spreads, and the bar below which a source is smooth:
    /// smooth_below times the median over the region of the spread wanted there (the
    /// background's around it carried inwards, wanted_energy; texture_weight's). No region
    /// pixel, or a wanted median of 0: no bar.
    void smooth_sources() {
        smooth_bar = 0;
        std::vector<float> own_wanted;
        const float* want = st.tenergy;
        spread = st.energy;
        if (!spread || !want) {
            own_spread = detail::window_energy(st.lab, w, h, P);
            const Rect b = region_box;
            const double far = std::max(2.0 * P, 0.5 * double(std::max(b.w, b.h)));
            own_wanted = detail::wanted_energy(own_spread, in.region, w, h, 2.0 * P, far);
            spread = own_spread.data();
            want = own_wanted.data();
        }
        std::vector<float> wr;
        for (int y = region_box.y; y < region_box.bottom(); ++y)
            for (int x = region_box.x; x < region_box.right(); ++x)
                if (in.region.at(x, y)) {
                    const float v = want[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                    if (std::isfinite(v)) wr.push_back(v);  // (nth_element needs an order)
                }
        if (wr.empty()) return;
        const auto mid = wr.begin() + std::ptrdiff_t((wr.size() - 1) / 2);
        std::nth_element(wr.begin(), mid, wr.end());
        smooth_bar = o.smooth_below * double(*mid);
    }

    /// The smooth-source penalty of a source centred at image pixel c.
    float smooth_pen(std::size_t c) const {
        if (!(smooth_bar > 0)) return 0.0f;
        const double t = 1.0 - double(spread[c]) / smooth_bar;
        return t > 0 ? static_cast<float>(o.smooth_penalty * t) : 0.0f;
    }

    /// The foreign-colour penalty of a source centred at image pixel c (its window fully inside).
    float foreign_pen(std::size_t c) const {
        if (foreign.empty()) return 0.0f;
        return static_cast<float>(foreign_w *
                                  foreign.share(st.lab, w, int(c % std::size_t(w)), int(c / std::size_t(w)), P));
    }

    /// The distance penalty of a source centred at image pixel c, plus its foreign-colour and
    /// (unless `kept`: SynthesisInput::keep_smooth) smooth-source penalties.
    float near_pen(std::size_t c, bool kept = false) const {
        const float smooth = kept ? 0.0f : smooth_pen(c);
        if (!use_penalty) return foreign_pen(c) + smooth;
        const std::int32_t d = small ? std::int32_t(dist16[c]) : dist32[c];
        return static_cast<float>(o.distance_penalty * (d / 3.0) / diag) + foreign_pen(c) + smooth;
    }

    /// Whether the query centred at (x, y) may take smooth sources (SynthesisInput::keep_smooth).
    bool kept_smooth(int x, int y) const { return !in.keep_smooth.empty() && in.keep_smooth.at(x, y) != 0; }

    /// The bias of every database row: minus the covered bonus under the figures of this input's
    /// region (not the database's `covered`, which holds the region it was built with), plus the
    /// distance, foreign-colour and smooth-source penalties; bias_kept without the smooth-source
    /// penalty, for the queries of SynthesisInput::keep_smooth (empty when there are none, or no
    /// penalty).
    void source_bias() {
        bias.resize(db->centres.size());
        const bool two = smooth_bar > 0 && !in.keep_smooth.empty();
        bias_kept.assign(two ? bias.size() : 0, 0.0f);
        for (std::size_t k = 0; k < bias.size(); ++k) {
            const int c = db->centres[k];
            const float cover = in.region.at(c % w, c / w) != 0 ? -float(o.covered_bonus) : 0.0f;
            bias[k] = cover + near_pen(std::size_t(c));
            if (two) bias_kept[k] = cover + near_pen(std::size_t(c), true);
        }
    }

    void push(std::size_t c) { bucket[std::size_t(known[c])].push_back(static_cast<std::int32_t>(c)); }

    /// (known is read for region pixels only, so the whole window is counted: it lies in the box)
    void mark_known(int x, int y) {
        const int xa = std::max(0, x - r), xb = std::min(w - 1, x + r);
        for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
            std::int16_t* k = known.data() + st.li(xa, yy);
            for (int xx = xa; xx <= xb; ++xx) ++*k++;
        }
    }

    /// The seam grid of a paste at target (tx, ty) with offset `off`: the window plus a one-pixel
    /// ring. A = what is there (old), B = the new patch. In the window: unknown region pixels must
    /// take B, pixels outside the region keep A, known region pixels are free; on the ring
    /// everything known keeps A. Returns whether any pixel is free.
    bool seam_constraints(int tx, int ty, std::int64_t off) {
        const int G = P + 2;
        bool any_free = false;
        for (int gy = 0; gy < G; ++gy) {
            const int y = ty - r - 1 + gy;
            SeamConstraint* con = seam_con.data() + std::size_t(gy) * std::size_t(G);
            if (y < 0 || y >= h) {
                for (int gx = 0; gx < G; ++gx) con[gx] = SeamConstraint::absent;
                continue;
            }
            const bool ring_row = gy == 0 || gy == G - 1;
            for (int gx = 0; gx < G; ++gx) {
                const int x = tx - r - 1 + gx;
                con[gx] = SeamConstraint::absent;
                if (x < 0 || x >= w) continue;
                const bool ring = ring_row || gx == 0 || gx == G - 1;
                const std::size_t lc = st.li(x, y);
                if (!st.region[lc]) {
                    con[gx] = SeamConstraint::force_a;
                } else if (st.prov[lc] < 0) {  // unknown region pixel
                    if (!ring) con[gx] = SeamConstraint::force_b;
                } else if (ring) {
                    con[gx] = SeamConstraint::force_a;
                } else if (std::int64_t(st.prov[lc]) == std::int64_t(st.gi(x, y)) + off) {
                    con[gx] = SeamConstraint::force_b;
                } else {
                    con[gx] = o.seams ? SeamConstraint::free : SeamConstraint::force_a;
                    any_free = any_free || o.seams;
                }
            }
        }
        return any_free;
    }

    /// The differences |A - B| of the seam grid, only where a pair with a free pixel reads them.
    void seam_differences(int tx, int ty, int sx, int sy) {
        const int G = P + 2;
        auto is_free = [&](int gx, int gy) {
            return gx >= 0 && gy >= 0 && gx < G && gy < G &&
                   seam_con[std::size_t(gy) * std::size_t(G) + std::size_t(gx)] == SeamConstraint::free;
        };
        for (int gy = 0; gy < G; ++gy)
            for (int gx = 0; gx < G; ++gx) {
                const std::size_t k = std::size_t(gy) * std::size_t(G) + std::size_t(gx);
                if (seam_con[k] == SeamConstraint::absent) continue;
                if (!is_free(gx, gy) && !is_free(gx - 1, gy) && !is_free(gx + 1, gy) && !is_free(gx, gy - 1) &&
                    !is_free(gx, gy + 1))
                    continue;
                const int x = tx - r - 1 + gx, y = ty - r - 1 + gy;
                const std::size_t lc = st.li(x, y);
                const float* a = !st.region[lc] ? st.lab + 3 * st.gi(x, y)
                                                : (st.prov[lc] < 0 ? nullptr : st.lab + 3 * std::size_t(st.prov[lc]));
                const int bx = x + (sx - tx), by = y + (sy - ty);
                const bool b_in = bx >= 0 && by >= 0 && bx < w && by < h;
                const float* b = b_in ? st.lab + 3 * st.gi(bx, by) : a;
                // as min_cut_seam_into on the grids A = a (0 if unknown), B = b (0 if none)
                double d2 = 0;
                for (int ch = 0; ch < 3; ++ch) {
                    const double t = double(a ? a[ch] : 0.0f) - double(b ? b[ch] : 0.0f);
                    d2 += t * t;
                }
                seam_diff[k] = std::sqrt(d2);
            }
    }

    /// Pastes the source window centred at (sx, sy) onto the target window centred at (tx, ty):
    /// the unknown pixels take it, the known ones where the min-cut seam says so.
    Status paste(int tx, int ty, int sx, int sy, bool scaffold_phase) {
        const std::int64_t off = std::int64_t(sy - ty) * w + (sx - tx);
        const int G = P + 2;
        // the constraints first (they need no pixel values) ...
        const bool any_free = seam_constraints(tx, ty, off);
        // ... the differences |A - B| only when there is a seam to cut
        if (any_free) {
            seam_differences(tx, ty, sx, sy);
            CAMO_DETAIL_CHECK(detail::min_cut_seam_graph(seam_diff.data(), seam_con.data(), G, G, graph, seam_scratch));
        }
        for (int y = std::max(0, ty - r); y <= std::min(h - 1, ty + r); ++y)
            for (int x = std::max(0, tx - r); x <= std::min(w - 1, tx + r); ++x) {
                const std::size_t lc = st.li(x, y);
                if (!st.region[lc]) continue;
                const std::size_t k = std::size_t(y - ty + r + 1) * std::size_t(G) + std::size_t(x - tx + r + 1);
                if (st.prov[lc] < 0) {
                    st.set_source(lc, x, y, sx - tx, sy - ty);
                    --todo;
                    mark_known(x, y);
                    if (scaffold_phase) mark[lc] |= 2;
                } else if (any_free && seam_con[k] == SeamConstraint::free && seam_scratch.out[k]) {
                    st.set_source(lc, x, y, sx - tx, sy - ty);
                }
            }
        return Status();
    }

    /// The best coherence candidate of the query at (tx, ty) (Ashikhmin 2001): the windows
    /// continuing the sources of up to 8 known neighbours, with their bias. Returns its centre
    /// (-1: none) and its distance in coh_d.
    int coherence_candidate(int tx, int ty, double& coh_d) {
        const bool kept = kept_smooth(tx, ty);
        int coh = -1;
        int tried[8];
        int ntried = 0;
        const int cxa = std::max(0, tx - r), cxb = std::min(w - 1, tx + r);
        for (int y = std::max(0, ty - r); y <= std::min(h - 1, ty + r) && ntried < 8; ++y)
            for (int x = cxa; x <= cxb && ntried < 8; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c] || st.prov[c] < 0) continue;
                // the window continuing this pixel's source: the centre moved by its offset
                const int sx = tx + st.offx[c], sy = ty + st.offy[c];
                if (sx < r || sy < r || sx >= w - r || sy >= h - r) continue;
                const int cs = sy * w + sx;
                bool seen = false;
                for (int t = 0; t < ntried; ++t) seen = seen || tried[t] == cs;
                if (seen) continue;
                tried[ntried++] = cs;
                // d = (distance - covered bonus) + penalty grows with the distance: a candidate
                // is dropped as soon as it cannot come below the best one
                const bool covered = in.region.at(sx, sy) != 0;
                const double pen = double(near_pen(std::size_t(cs), kept));
                auto with_bias = [&](double sum) {
                    double d = sum;
                    if (covered) d -= o.covered_bonus;
                    d += pen;
                    return d;
                };
                bool complete = false;
                const double sum = detail::window_distance(
                    st, sx, sy, query.data(), wts.data(),
                    [&](double part) { return coh >= 0 && with_bias(part) >= coh_d; }, complete);
                if (!complete) continue;
                const double d = with_bias(sum);
                if (coh < 0 || d < coh_d) coh = cs, coh_d = d;
            }
        return coh;
    }

    /// One query: coherence candidates first (continue the sources of known neighbours, Ashikhmin
    /// 2001); if the best of them is at least as good as the matches found so far, take it
    /// without searching, else search the database and keep the candidate only if it is within
    /// (1 + coherence) of the database match. Then the paste.
    Status process(int tx, int ty, bool scaffold_phase) {
        const int nk = detail::build_query(st, tx, ty, o.alpha_known, query.data(), wts.data(), o.texture_weight);
        int best = -1;
        double best_d = 0;
        bool coherent = false;
        int coh = -1;
        double coh_d = 0;
        if (nk > 0 && o.coherence > 0) coh = coherence_candidate(tx, ty, coh_d);
        const double mean_db = db_count ? db_sum / double(db_count) : -1e300;
        if (coh >= 0 && coh_d <= mean_db) {
            best = coh;
            best_d = coh_d;
            coherent = true;
        } else {
            const std::vector<float>& b = !bias_kept.empty() && kept_smooth(tx, ty) ? bias_kept : bias;
            const SearchIndex::Match m = db->index.nearest(query.data(), wts.data(), b.data());
            best = db->centres[m.index];
            best_d = double(m.distance);
            db_sum += best_d;
            ++db_count;
            const double unbiased = double(m.distance) - double(b[m.index]);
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
    }

    /// Phase 0 (the scaffold: the marked centres) or 1 (the interiors): processes the windows
    /// with the most known pixels first; a stale entry is re-queued.
    Status fill_phase(int phase) {
        for (auto& b : bucket) b.clear();
        for (std::size_t c = 0; c < B; ++c)
            if (st.region[c] && st.prov[c] < 0 && (phase == 1 || (mark[c] & 1))) push(c);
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
            if (known[c] != top) {                     // stale: re-queue at its current count
                push(c);
                top = std::max(top, int(known[c]));
                continue;
            }
            // a centre whose own pixel is known but whose window is not: still useful in phase 1
            // (the boundary must be drawn), in phase 2 only unknown centres are queued
            if (phase == 1 && st.prov[c] >= 0) continue;
            const int x = bx0 + int(c % std::size_t(bw)), y = by0 + int(c / std::size_t(bw));
            CAMO_DETAIL_CHECK(process(x, y, phase == 0));
            // the window's centres gained known pixels: re-queue them at their new counts
            const int qxa = std::max(0, x - r), qxb = std::min(w - 1, x + r);
            for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
                const std::size_t q0 = st.li(qxa, yy);
                for (std::size_t q = q0; q <= q0 + std::size_t(qxb - qxa); ++q) {
                    if (!st.region[q] || known[q] >= window_size[q]) continue;
                    if (phase == 0 && !(mark[q] & 1)) continue;
                    if (phase == 1 && st.prov[q] >= 0) continue;
                    push(q);
                    top = std::max(top, int(known[q]));
                }
            }
            if ((++steps & 63) == 0) {
                const double f = total ? double(total - todo) / double(total) : 1.0;
                CAMO_DETAIL_CHECK(progress.report("synthesis", f));
            }
        }
        return Status();
    }

    /// The outputs: the background everywhere, the region from its sources.
    Status composite() {
        const int bc = in.background_rgb.channels();
        const ConstImageView<std::uint8_t>& bg = in.background_rgb;
        // (of the size of background_lab, which has 12 bytes a pixel)
        res.image = detail::image_like<std::uint8_t>(in.background_lab, 3);
        res.provenance = detail::image_like<std::int32_t>(in.background_lab, 1, -1);
        return detail::parallel_chunks(ctx.parallel, std::size_t(h), detail::synth_grain_rows,
                                       [&](std::size_t, std::size_t y0, std::size_t y1) {
                                           for (int y = int(y0); y < int(y1); ++y) {
                                               const std::uint8_t* s = bg.row(y);
                                               std::uint8_t* d = res.image.row(y);
                                               if (bc == 3) {
                                                   std::memcpy(d, s, std::size_t(w) * 3);
                                               } else if (bc > 3) {
                                                   for (int x = 0; x < w; ++x, s += bc, d += 3)
                                                       d[0] = s[0], d[1] = s[1], d[2] = s[2];
                                               } else {
                                                   for (int x = 0; x < w; ++x, s += bc, d += 3)
                                                       d[0] = d[1] = d[2] = s[0];
                                               }
                                               if (y < by0 || y >= by0 + bh) continue;
                                               for (int x = bx0; x < bx0 + bw; ++x) {
                                                   const std::size_t c = st.li(x, y);
                                                   if (!st.region[c]) continue;
                                                   const int src = st.prov[c];
                                                   const std::uint8_t* p = bg.px(x + st.offx[c], y + st.offy[c]);
                                                   std::uint8_t* q = res.image.px(x, y);
                                                   for (int ch = 0; ch < 3; ++ch) q[ch] = p[bc >= 3 ? ch : 0];
                                                   res.provenance.at(x, y) = src;
                                               }
                                           }
                                       });
    }

    /// The stage images: the scaffold alone over a dimmed background, and the seams in red.
    Status stage_images() {
        const int bc = in.background_rgb.channels();
        const ConstImageView<std::uint8_t>& bg = in.background_rgb;
        auto in_box = [&](int x, int y) { return x >= bx0 && y >= by0 && x < bx0 + bw && y < by0 + bh; };
        res.scaffold = detail::image_like<std::uint8_t>(in.background_lab, 3);
        res.seams = Image<std::uint8_t>::copy_of(res.image.cview());
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx.parallel, std::size_t(h), detail::synth_grain_rows, [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = int(y0); y < int(y1); ++y)
                    for (int x = 0; x < w; ++x) {
                        const std::uint8_t* orig = bg.px(x, y);
                        std::uint8_t* sc = res.scaffold.px(x, y);
                        const bool reg = in_box(x, y) && st.region[st.li(x, y)];
                        if (!reg) {
                            for (int ch = 0; ch < 3; ++ch)
                                sc[ch] = static_cast<std::uint8_t>(orig[bc >= 3 ? ch : 0] / 3);
                            continue;
                        }
                        const std::uint8_t* d = res.image.px(x, y);
                        const bool scaffold = (mark[st.li(x, y)] & 2) != 0;
                        for (int ch = 0; ch < 3; ++ch) sc[ch] = scaffold ? d[ch] : 128;
                    }
            }));
        // seams: region pixels whose right or lower neighbour comes from a different source offset
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const std::int64_t oc = std::int64_t(st.prov[c]) - std::int64_t(st.gi(x, y));
                bool seam = false;
                if (x + 1 < w && st.region[c + 1])
                    seam = seam || std::int64_t(st.prov[c + 1]) - std::int64_t(st.gi(x + 1, y)) != oc;
                if (y + 1 < h && st.region[c + std::size_t(bw)])
                    seam = seam || std::int64_t(st.prov[c + std::size_t(bw)]) - std::int64_t(st.gi(x, y + 1)) != oc;
                if (seam) {
                    std::uint8_t* se = res.seams.px(x, y);
                    se[0] = 255;
                    se[1] = 0;
                    se[2] = 0;
                }
            }
        return Status();
    }

    Expected<SynthesisResult> run() {
        set_up();
        count_window_pixels();
        mark_scaffold_centres();
        res.database_rows = db->centres.size();
        res.clusters = db->index.clusters();
        CAMO_DETAIL_CHECK(fill_unknown());
        if (o.seams && o.seam_sweeps > 0) {
            CAMO_DETAIL_CHECK(progress.report("seams", 0.0));
            detail::refine_seams(st, pastes, o);
            CAMO_DETAIL_CHECK(progress.report("seams", 1.0));
        }
        CAMO_DETAIL_CHECK(progress.report("synthesis", 1.0));
        res.mean_match_distance = matches ? match_sum / double(matches) : 0.0;
        CAMO_DETAIL_CHECK(composite());
        if (o.stage_images) CAMO_DETAIL_CHECK(stage_images());
        return std::move(res);
    }

    /// The fill of the unknown region pixels (known, window_size and mark set): the scratch, the
    /// penalties and the bias of this database, then the scaffold and the interior phases.
    Status fill_unknown() {
        query.assign(static_cast<std::size_t>(dim), 0.0f);
        wts.assign(static_cast<std::size_t>(dim), 0.0f);
        distance_to_region();
        source_bias();
        const std::size_t G2 = std::size_t(P + 2) * std::size_t(P + 2);
        seam_diff.assign(G2, 0.0);
        seam_con.assign(G2, SeamConstraint{});
        maxk = n;
        bucket.assign(std::size_t(maxk + 1), std::vector<std::int32_t>());
        for (int phase = 0; phase < 2; ++phase) CAMO_DETAIL_CHECK(fill_phase(phase));
        if (todo != 0) return detail::error(Errc::internal, "synthesis left ", todo, " pixels unfilled");
        return Status();
    }

    /// The detail pixels of the input, filled again at full resolution (the fill of run() on
    /// them, the other region pixels known) from database `fine` against the maps `b`, `t` as
    /// they are; st.r is the refinement's reach on entry and on return.
    Status fill_detail(const PatchDatabase& fine, const float* b, const float* t) {
        const int reach = st.r;
        const float* rb = st.bmap;
        const float* rt = st.tmap;
        st.r = r;
        st.bmap = b;
        st.tmap = t;
        tmap_cut = t;
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t l = st.li(x, y);
                if (!st.region[l] || !in.detail.at(x, y)) continue;
                if (st.detail.empty()) st.detail.assign(B, 0);
                st.detail[l] = 1;
                st.prov[l] = -1;
                st.offx[l] = st.offy[l] = 0;
                ++todo;
            }
        total = todo;
        if (todo > 0) {
            db = &fine;
            count_window_pixels();
            for (std::size_t l = 0; l < B; ++l) mark[l] &= 2;  // (the scaffold bits of the coarse fill)
            std::vector<std::uint8_t> coarse_marks = mark;
            mark_scaffold_centres();
            for (std::size_t l = 0; l < B; ++l) mark[l] |= coarse_marks[l];
            // (quiet: the coarse run has reported "synthesis" up to 1 already; a cancel is seen
            // at the report after it)
            detail::Progress loud = progress;
            progress = detail::Progress();
            const Status filled = fill_unknown();
            progress = loud;
            CAMO_DETAIL_CHECK(filled);
            CAMO_DETAIL_CHECK(progress.report("synthesis", 1.0));
        }
        st.r = reach;
        st.bmap = rb;
        st.tmap = rt;
        st.sharp_bmap = b;
        st.sharp_tmap = t;
        return Status();
    }

    /// The structure-scale run at full resolution from the coarse run `c` (factor f): every
    /// region pixel takes the source of its block, the offset scaled by f (clamped to the image),
    /// then the seams are refined among the scaled offsets with windows f times larger.
    Expected<SynthesisResult> run_from(const Synthesizer& c, int f, const PatchDatabase* detail_db) {
        box_margin = f * (r + 2) + 2;  // reach beyond a block f - 1 before the region
        set_up(false);
        const float* sharp_b = st.bmap;
        const float* sharp_t = st.tmap;
        if (o.map_sigma > 0) {  // the coarse run's blurred maps, each block's value on its pixels
            bmap_blur.resize(std::size_t(w) * std::size_t(h));
            tmap_blur.resize(bmap_blur.size());
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t k = std::size_t(y) * std::size_t(w) + std::size_t(x);
                    bmap_blur[k] = c.st.bmap[c.st.gi(x / f, y / f)];
                    tmap_blur[k] = c.st.tmap[c.st.gi(x / f, y / f)];
                }
            st.bmap = bmap_blur.data();
            st.tmap = tmap_blur.data();
        }
        st.r = f * (r + 1);  // the refinement's reach: a coarse window grown by 2 fine pixels
        mark.assign(B, 0);
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t l = st.li(x, y);
                if (!st.region[l]) continue;
                const std::size_t lc = c.st.li(x / f, y / f);
                const int sx = std::min(w - 1, std::max(0, x + f * int(c.st.offx[lc])));
                const int sy = std::min(h - 1, std::max(0, y + f * int(c.st.offy[lc])));
                st.set_source(l, x, y, sx - x, sy - y);
                mark[l] = c.mark[lc];
            }
        todo = 0;
        pastes.clear();
        pastes.reserve(c.pastes.size());
        for (const detail::PasteRecord& p : c.pastes)
            pastes.push_back(detail::PasteRecord{f * p.tx + (f - 1) / 2, f * p.ty + (f - 1) / 2, f * p.ox, f * p.oy});
        res.database_rows = c.res.database_rows;
        res.clusters = c.res.clusters;
        res.scaffold_patches = c.res.scaffold_patches;
        res.interior_patches = c.res.interior_patches;
        res.coherent_patches = c.res.coherent_patches;
        res.mean_match_distance = c.res.mean_match_distance;
        if (detail_db) CAMO_DETAIL_CHECK(fill_detail(*detail_db, sharp_b, sharp_t));
        if (o.seams && o.seam_sweeps > 0) {
            if (o.seam_band > 0) {
                const std::vector<std::uint8_t> band = detail::seam_band(st, o.seam_band);
                detail::refine_seams(st, pastes, o, &band);
            } else {
                detail::refine_seams(st, pastes, o);
            }
        }
        CAMO_DETAIL_CHECK(composite());
        if (o.stage_images) CAMO_DETAIL_CHECK(stage_images());
        return std::move(res);
    }
};

/// The options of the full-resolution database of SynthesisInput::detail: the paper's matching
/// (with half its rows and clusters the face judge found 16 of 21 faces at easy instead of 19).
inline SynthesisOptions detail_options(const SynthesisOptions& o) {
    SynthesisOptions d = o;
    d.structure_scale = 1;
    d.map_sigma = 0;
    return d;
}

/// Whether database `db` (called `what` in the message) was built for this input with options
/// `o`: its patch size, its size (of the coarse images with a structure scale), the blur of its
/// map and whether its rows carry texture energies.
inline Status check_database_fits(const char* what, const PatchDatabase& db, const SynthesisInput& in,
                                  const SynthesisOptions& o) {
    const int f = o.structure_scale;
    if (db.patch_size != o.patch_size || db.width != (in.background_rgb.width() + f - 1) / f ||
        db.height != (in.background_rgb.height() + f - 1) / f || db.structure_scale != f)
        return detail::error(Errc::invalid_argument, what, " of ", db.width, "x", db.height, " with patch_size ",
                             db.patch_size, " and structure_scale ", db.structure_scale,
                             " does not fit this input with structure_scale ", f);
    if (db.map_sigma != o.map_sigma)
        return detail::error(Errc::invalid_argument, what, " built with map_sigma = ", detail::num(db.map_sigma),
                             " does not fit map_sigma = ", detail::num(o.map_sigma),
                             ": build it with the same options");
    if (db.index.rows() > 0 && (db.index.dim() > 4 * o.patch_size * o.patch_size) != (o.texture_weight > 0))
        return detail::error(Errc::invalid_argument, what, " built with", o.texture_weight > 0 ? "out" : "",
                             " texture energies does not fit texture_weight = ", detail::num(o.texture_weight),
                             ": build it with the same options");
    return Status();
}

/// synthesize() on validated arguments (`db` fits the input, or nullptr to build it here).
inline Expected<SynthesisResult> synthesize_impl(const SynthesisInput& in, const SynthesisOptions& o,
                                                 const PatchDatabase* db, const Context& ctx,
                                                 const PatchDatabase* detail_db = nullptr) {
    CAMO_DETAIL_CHECK(validate(in, o));
    // (a database built here always fits)
    if (db) CAMO_DETAIL_CHECK(check_database_fits("patch database", *db, in, o));
    if (detail_db) CAMO_DETAIL_CHECK(check_database_fits("detail patch database", *detail_db, in, detail_options(o)));
    PatchDatabase own;
    if (o.structure_scale > 1) {
        const CoarseInput ci(in, o.structure_scale);
        SynthesisOptions oc = coarse_options(o);
        oc.stage_images = false;
        CAMO_DETAIL_CHECK(validate(ci.in, oc));
        if (!db) {
            CAMO_DETAIL_ASSIGN(own, detail::build_patch_database_run(ci.in, oc, ctx));
            db = &own;
        }
        Synthesizer coarse(ci.in, oc, ctx, *db);
        SynthesisResult cr;
        CAMO_DETAIL_ASSIGN(cr, coarse.run());
        PatchDatabase own_detail;
        if (!in.detail.empty() && !detail_db) {
            CAMO_DETAIL_ASSIGN(own_detail, detail::build_patch_database_run(in, detail_options(o), ctx));
            detail_db = &own_detail;
        }
        Synthesizer fine(in, o, ctx, *db);
        return fine.run_from(coarse, o.structure_scale, in.detail.empty() ? nullptr : detail_db);
    }
    if (!db) {
        CAMO_DETAIL_ASSIGN(own, detail::build_patch_database_run(in, o, ctx));
        db = &own;
    }
    Synthesizer s(in, o, ctx, *db);
    return s.run();
}

}  // namespace detail

/// Synthesises the region (see the file comment). `db` must come from build_patch_database()
/// on the same background (with any region: the covered bonus follows `in.region`); pass
/// nullptr to build it here. ctx: see SynthesisOptions.
inline Expected<SynthesisResult> synthesize(const SynthesisInput& in, const SynthesisOptions& o,
                                            const PatchDatabase* db = nullptr, const Context& ctx = {}) {
    return detail::raise(detail::synthesize_impl(in, o, db, ctx));
}

namespace detail {

/// synthesis_energy()'s checks: the four images it reads (background_lab, background_map,
/// target_map, region) and the provenance of one size, every provenance value it reads (at a
/// region pixel) -1 or a pixel index inside the background, map_weight finite.
inline Status check_energy_input(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                 double map_weight) {
    CAMO_DETAIL_CHECK(check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "provenance", provenance));
    CAMO_DETAIL_CHECK(check_view("provenance", provenance, 1u << 1));
    CAMO_DETAIL_CHECK(check_view("background_map", in.background_map, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "background_map", in.background_map));
    CAMO_DETAIL_CHECK(check_view("target_map", in.target_map, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "target_map", in.target_map));
    CAMO_DETAIL_CHECK(check_view("region", in.region, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "region", in.region));
    CAMO_DETAIL_CHECK(check_finite("map_weight", map_weight));
    const int w = provenance.width(), h = provenance.height();
    const std::int64_t n = std::int64_t(w) * std::int64_t(h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::int32_t p = provenance.at(x, y);
            if (in.region.at(x, y) && (p < -1 || p >= n))
                return error(Errc::out_of_bounds, "provenance at (", x, ", ", y, ") = ", p,
                             " is not allowed: a region pixel's provenance must be -1 or a background pixel index "
                             "y*width+x in [0, ",
                             static_cast<double>(n), ")");
        }
    return Status();
}

/// synthesis_energy() (returns its error, never raises).
inline Expected<double> synthesis_energy_impl(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                              double map_weight) {
    CAMO_DETAIL_CHECK(check_energy_input(in, provenance, map_weight));
    Image<float> lab = Image<float>::copy_of(in.background_lab);
    SynthState st;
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
                e += map_weight *
                     std::fabs(double(in.background_map.at(x + ox, y + oy)) - double(in.target_map.at(x, y)));
            if (x + 1 < w) {
                int qx, qy;
                off(x + 1, y, qx, qy);
                e += seam_cost(st, x, y, x + 1, y, ox, oy, qx, qy);
            }
            if (y + 1 < h) {
                int qx, qy;
                off(x, y + 1, qx, qy);
                e += seam_cost(st, x, y, x, y + 1, ox, oy, qx, qy);
            }
        }
    return e;
}

}  // namespace detail

/// The energy the seam refinement lowers, for a given provenance map: map_weight times the
/// segment-map mismatch |S_B(source) - T(p)| summed over the region, plus the seam cost of every
/// 4-neighbour pair with different offsets (pixels outside the region have offset 0).
/// background_lab (3 channels), background_map, target_map, region and provenance (1 channel)
/// must have one size; the provenance of a region pixel must be -1 (no source) or a pixel index
/// y*width+x of the background (values outside the region are not read); map_weight finite.
inline Expected<double> synthesis_energy(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                         double map_weight) {
    return detail::raise(detail::synthesis_energy_impl(in, provenance, map_weight));
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_SYNTHESIS_HPP
