// camo - nearest-neighbour search over row vectors with per-dimension weights.
// SPDX-License-Identifier: MIT
//
// The synthesis stage looks up, for a query patch vector q and weights w (0 for the unknown
// texture pixels of the query), the database row x minimising
//     dist(x) = sum_d w_d (x_d - q_d)^2  (+ an optional per-row bias).
// Two modes:
//  * exact: brute force over all rows. Each distance is accumulated 8 dimensions at a time (the
//    8-wide chunks with a nonzero weight only, those with the largest weight * variance first)
//    and abandoned as soon as the partial sum exceeds the best so far (all terms are >= 0 and
//    float addition is monotone, so this never changes the result).
//  * accelerated (paper section 4): the rows are reduced by PCA (the components holding
//    `pca_energy` of the variance, at least `min_components`), clustered by k-means on the
//    reduced vectors, and stored cluster by cluster with each cluster's mean and bounding box.
//    A query ranks the clusters by  lb + mean_distance / 8, where lb, the weighted distance from
//    q to the cluster's bounding box, is a lower bound for every row of the cluster and respects
//    the weights exactly (PCA coordinates would not); the mean distance breaks the ties of lb
//    (q inside many boxes when few dimensions are weighted). It then searches, in that order,
//    up to `probe_clusters` clusters exactly (with early exit), skipping a cluster whose lb cannot
//    beat the best row found so far. The answer is exact whenever the nearest row lies in a
//    searched cluster, and otherwise a near one.
//    The clustering is two-level for speed (see SearchIndexOptions::two_level).
// Results are deterministic (the same bits with GCC and Clang at any -O level; note that
// -march flags allowing FMA contraction change float results everywhere unless
// -ffp-contract=off): ties go to the lower original row index in both modes.
#ifndef CAMO_DETAIL_PATCH_INDEX_HPP
#define CAMO_DETAIL_PATCH_INDEX_HPP

#include "../error.hpp"
#include "kmeans.hpp"
#include "parallel.hpp"
#include "pca.hpp"
#include "progress.hpp"
#include "random.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

enum class SearchMode { exact, accelerated };

namespace detail {

struct SearchIndexOptions {
    SearchMode mode = SearchMode::accelerated;
    double pca_energy = 0.8;     ///< fraction of the variance kept by the PCA, in (0, 1] ...
    int min_components = 8;      ///< ... but at least this many components (see below) ...
    int max_components = 32;     ///< ... and at most this many (0: no cap): bounds the k-means cost
    int pca_sample_rows = 2048;  ///< the PCA is fitted to at most this many evenly spaced rows; 0: all
    int clusters = 1000;         ///< k-means clusters requested ...
    int min_cluster_rows = 32;   ///< ... but at most rows / min_cluster_rows of them (and at least 1)
    int probe_clusters = 8;      ///< clusters searched per query at most, best ranked first
    int kmeans_iterations = 5;   ///< Lloyd iterations of the clustering (more: same search quality, slower)
    bool two_level = true;       ///< over 64 clusters: k-means into sqrt(clusters) groups first, then
                                 ///< each group into a share proportional to its rows (much faster)
    std::uint64_t seed = 1;      ///< k-means++ seed
    // The Context (build()'s last argument): its progress gets the stages "pca" and "kmeans";
    // its parallel hook runs the PCA projection of the rows, the k-means and the cluster boxes
    // (and, in exact mode, is kept for nearest() / nearest_k(), which then scan the rows in
    // parallel chunks). The same results with or without it.
};
// Why min_components: when one direction dominates the variance (flat segment-map levels that
// are large next to the texture values), 80% of the energy is a single component, and k-means
// on it cuts the database into slabs that are useless for nearest-neighbour search.

/// Checks every rule of SearchIndexOptions (as SearchIndex::build does) and returns the first
/// broken one (never raises). With a prefix p the fields are named "p.field".
inline Status check(const SearchIndexOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.mode != SearchMode::exact && o.mode != SearchMode::accelerated)
        return detail::error(Errc::invalid_argument, p, "mode = ", int(o.mode),
                             " is not allowed: must be SearchMode::exact or SearchMode::accelerated");
    if (!std::isfinite(o.pca_energy) || o.pca_energy <= 0 || o.pca_energy > 1)
        return detail::error(Errc::invalid_argument, p, "pca_energy = ", o.pca_energy,
                             " is not allowed: must be a finite number in (0, 1]");
    if (o.min_components < 0)
        return detail::error(Errc::invalid_argument, p, "min_components = ", o.min_components,
                             " is not allowed: must be 0 or more");
    if (o.max_components < 0)
        return detail::error(Errc::invalid_argument, p, "max_components = ", o.max_components,
                             " is not allowed: must be 0 (no cap) or positive");
    if (o.pca_sample_rows < 0)
        return detail::error(Errc::invalid_argument, p, "pca_sample_rows = ", o.pca_sample_rows,
                             " is not allowed: must be 0 (all rows) or positive");
    if (o.clusters < 1)
        return detail::error(Errc::invalid_argument, p, "clusters = ", o.clusters,
                             " is not allowed: must be at least 1");
    if (o.min_cluster_rows < 1)
        return detail::error(Errc::invalid_argument, p, "min_cluster_rows = ", o.min_cluster_rows,
                             " is not allowed: must be at least 1");
    if (o.probe_clusters < 1)
        return detail::error(Errc::invalid_argument, p, "probe_clusters = ", o.probe_clusters,
                             " is not allowed: must be at least 1");
    if (o.kmeans_iterations < 0)
        return detail::error(Errc::invalid_argument, p, "kmeans_iterations = ", o.kmeans_iterations,
                             " is not allowed: must be 0 or more");
    return Status();
}

/// Rows and clusters per parallel chunk (fixed: the chunk boundaries never depend on the hook).
inline constexpr std::size_t nn_grain_rows = 1024;
inline constexpr std::size_t nn_grain_clusters = 16;
inline constexpr std::size_t nn_grain_scan = 4096;  // rows per chunk of an exact search

inline float nn_lane_sum(const float* a) { return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])); }

/// The dimensions a query uses: the 8-wide chunks holding a positive weight (their offsets),
/// and the partial chunk at the end [tail, dim) if it holds one (tail == dim otherwise).
struct NnChunks {
    std::vector<std::uint32_t> full;
    std::size_t tail = 0, dim = 0;
};

// The two kernels below keep 8 float lanes (lane l takes dimension o + l of every chunk o) and
// sum them as nn_lane_sum does. With GCC or Clang the lanes are held in two 4-float vectors
// (their vector extension; the compilers do not vectorise the portable loop well, GCC -O3 least);
// the arithmetic is the same lane by lane, so both versions give the same bits.
#if defined(__GNUC__)
#define CAMO_DETAIL_NN_VECTOR 1
typedef float nn_f4 __attribute__((vector_size(16)));
inline nn_f4 nn_load4(const float* p) {
    nn_f4 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void nn_store8(const nn_f4& lo, const nn_f4& hi, float* out) {
    std::memcpy(out, &lo, sizeof lo);
    std::memcpy(out + 4, &hi, sizeof hi);
}
inline float nn_sum8(const nn_f4& a, const nn_f4& b) {
    return ((a[0] + a[1]) + (a[2] + a[3])) + ((b[0] + b[1]) + (b[2] + b[3]));
}
#else
#define CAMO_DETAIL_NN_VECTOR 0
#endif

/// bias + sum_d w_d (x_d - q_d)^2 over the query's chunks (the other dimensions have weight 0).
/// Returns early, with a value > limit, once the partial sum exceeds `limit`, so a returned value
/// <= limit is always the complete distance.
inline float nn_weighted_distance(const float* x, const float* q, const float* w, const NnChunks& ch, float bias,
                                  float limit) {
    const std::uint32_t* chunks = ch.full.data();
    const std::size_t n = ch.full.size();
    std::size_t c = 0;
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
#if CAMO_DETAIL_NN_VECTOR
    nn_f4 a = {0, 0, 0, 0}, b = {0, 0, 0, 0};
    while (c < n) {
        const std::size_t end = std::min(n, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const nn_f4 t0 = nn_load4(x + o) - nn_load4(q + o), t1 = nn_load4(x + o + 4) - nn_load4(q + o + 4);
            a += nn_load4(w + o) * (t0 * t0);
            b += nn_load4(w + o + 4) * (t1 * t1);
        }
        const float s = nn_sum8(a, b) + bias;
        if (s > limit) return s;
    }
    nn_store8(a, b, acc);
#else
    while (c < n) {
        const std::size_t end = std::min(n, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            for (std::size_t l = 0; l < 8; ++l) {
                const float t = x[o + l] - q[o + l];
                acc[l] += w[o + l] * (t * t);
            }
        }
        const float s = nn_lane_sum(acc) + bias;
        if (s > limit) return s;
    }
#endif
    for (std::size_t d = ch.tail; d < ch.dim; ++d) {
        const float t = x[d] - q[d];
        acc[d - ch.tail] += w[d] * (t * t);
    }
    return nn_lane_sum(acc) + bias;
}

/// The cluster boxes (bounding boxes and means) of K clusters, stored chunk-major so that a pass
/// over all clusters reads each used chunk as one sequential stream: for every full 8-wide chunk
/// j of dimensions and every cluster c, 24 floats at (j * K + c) * 24: the 8 lows, the 8 highs,
/// the 8 means; the partial chunk at the end [dim / 8 * 8, dim) separately, per cluster its nt
/// lows, nt highs, nt means (nt = dim % 8).
struct NnBoxes {
    std::size_t K = 0, dim = 0;
    std::vector<float> full, tail;
    void reset(std::size_t k, std::size_t d) {
        K = k;
        dim = d;
        full.assign(k * (d / 8) * 24, 0.0f);
        tail.assign(k * 3 * (d % 8), 0.0f);
    }
    void set(std::size_t c, const float* lo, const float* hi, const float* mean) {
        const std::size_t t0 = dim / 8 * 8, nt = dim - t0;
        for (std::size_t o = 0; o < t0; o += 8) {
            float* b = full.data() + ((o / 8) * K + c) * 24;
            for (std::size_t l = 0; l < 8; ++l) b[l] = lo[o + l], b[8 + l] = hi[o + l], b[16 + l] = mean[o + l];
        }
        float* t = tail.data() + c * 3 * nt;
        for (std::size_t j = 0; j < nt; ++j) t[j] = lo[t0 + j], t[nt + j] = hi[t0 + j], t[2 * nt + j] = mean[t0 + j];
    }
    const float* chunk(std::size_t o, std::size_t c) const { return full.data() + ((o / 8) * K + c) * 24; }
    const float* tail_of(std::size_t c) const { return tail.data() + c * 3 * (dim % 8); }
};

/// The 16 float lanes of a cluster key (8 for the bound, 8 for the mean term): dimension o + l of
/// every 8-wide chunk o goes to lane l, the partial chunk at the end to the lanes from 0.
struct NnLanes {
    float a[8];
    float b[8];
    static NnLanes zero() {
        NnLanes l;
        for (std::size_t k = 0; k < 8; ++k) l.a[k] = l.b[k] = 0.0f;
        return l;
    }
    float bound() const { return nn_lane_sum(a); }
    float key() const { return nn_lane_sum(a) + 0.125f * nn_lane_sum(b); }
};

/// Adds the query's chunks [c0, c1) (indices into ch.full) to the lanes of cluster cl, and after
/// every `step` of them (counted from c0) checks the key so far: false, with partial lanes, as
/// soon as it exceeds `limit` (every term is >= 0 and float addition is monotone, so the
/// complete key would too).
/// `fresh`: the lanes start at 0 (their contents are not read).
inline bool nn_key_chunks(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                          std::size_t c0, std::size_t c1, std::size_t step, float limit, NnLanes& lanes,
                          bool fresh = false) {
    const std::uint32_t* chunks = ch.full.data();
    std::size_t c = c0;
#if CAMO_DETAIL_NN_VECTOR
    const nn_f4 zero = {0, 0, 0, 0};
    nn_f4 a0 = zero, a1 = zero, b0 = zero, b1 = zero;
    if (!fresh) a0 = nn_load4(lanes.a), a1 = nn_load4(lanes.a + 4), b0 = nn_load4(lanes.b), b1 = nn_load4(lanes.b + 4);
    bool ok = true;
    while (c < c1) {
        const std::size_t end = std::min(c1, c + step);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* bo = bx.chunk(o, cl);
            for (std::size_t h = 0; h < 8; h += 4) {
                const nn_f4 qv = nn_load4(q + o + h), wv = nn_load4(w + o + h);
                const nn_f4 below = nn_load4(bo + h) - qv, above = qv - nn_load4(bo + 8 + h);
                nn_f4 out = below > above ? below : above;
                out = out > zero ? out : zero;
                const nn_f4 t = nn_load4(bo + 16 + h) - qv;
                if (h == 0) {
                    a0 += wv * (out * out);
                    b0 += wv * (t * t);
                } else {
                    a1 += wv * (out * out);
                    b1 += wv * (t * t);
                }
            }
        }
        if (nn_sum8(a0, a1) + 0.125f * nn_sum8(b0, b1) > limit) {
            ok = false;
            break;
        }
    }
    nn_store8(a0, a1, lanes.a);
    nn_store8(b0, b1, lanes.b);
    return ok;
#else
    float* a = lanes.a;
    float* b = lanes.b;
    if (fresh)
        for (std::size_t l = 0; l < 8; ++l) a[l] = b[l] = 0.0f;
    while (c < c1) {
        const std::size_t end = std::min(c1, c + step);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* bo = bx.chunk(o, cl);
            for (std::size_t l = 0; l < 8; ++l) {
                const float below = bo[l] - q[o + l], above = q[o + l] - bo[8 + l];
                float out = below > above ? below : above;
                out = out > 0.0f ? out : 0.0f;
                const float t = bo[16 + l] - q[o + l];
                a[l] += w[o + l] * (out * out);
                b[l] += w[o + l] * (t * t);
            }
        }
        if (lanes.key() > limit) return false;
    }
    return true;
#endif
}

/// Adds the query's partial chunk at the end (if used) to the lanes and returns the key (the
/// bound in `lb`).
inline float nn_key_finish(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                           NnLanes& lanes, float& lb) {
    const std::size_t t0 = ch.dim / 8 * 8, nt = ch.dim - t0;
    const float* bt = ch.tail < ch.dim ? bx.tail_of(cl) : nullptr;
    for (std::size_t d = ch.tail; d < ch.dim; ++d) {
        const std::size_t j = d - t0;
        const float below = bt[j] - q[d], above = q[d] - bt[nt + j];
        float out = below > above ? below : above;
        out = out > 0.0f ? out : 0.0f;
        const float t = bt[2 * nt + j] - q[d];
        lanes.a[d - ch.tail] += w[d] * (out * out);
        lanes.b[d - ch.tail] += w[d] * (t * t);
    }
    lb = lanes.bound();
    return lanes.key();
}

/// Rank key of cluster c: lb + (sum_d w_d (mean_d - q_d)^2) / 8, where lb = sum_d w_d *
/// (distance from q_d to [lo_d, hi_d])^2 is a lower bound on the distance of every row of the
/// cluster (stored in `lb`). Returns early, with a value > limit, once the key exceeds `limit`.
inline float nn_cluster_key(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                            float limit, float& lb) {
    NnLanes lanes = NnLanes::zero();
    if (!nn_key_chunks(bx, cl, q, w, ch, 0, ch.full.size(), 4, limit, lanes)) {
        lb = lanes.bound();
        return lanes.key();
    }
    return nn_key_finish(bx, cl, q, w, ch, lanes, lb);
}

// The steps of SearchIndex::build in accelerated mode (SearchIndex::build_impl runs them).

/// Per dimension: the mean squared difference of two rows (2 x variance, on at most 4096 evenly
/// spaced rows), to order a query's chunks.
inline std::vector<double> nn_row_spread(const std::vector<float>& data, std::size_t rows, std::size_t D) {
    const std::size_t m = std::min<std::size_t>(rows, 4096);
    std::vector<double> s1(D, 0.0), s2(D, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
        const float* x = data.data() + std::size_t((static_cast<unsigned long long>(k) * rows) / m) * D;
        for (std::size_t d = 0; d < D; ++d) {
            s1[d] += double(x[d]);
            s2[d] += double(x[d]) * double(x[d]);
        }
    }
    std::vector<double> spread(D);
    for (std::size_t d = 0; d < D; ++d) {
        const double mu = s1[d] / double(m);
        spread[d] = std::max(0.0, 2.0 * (s2[d] / double(m) - mu * mu));
    }
    return spread;
}

/// PCA on evenly spaced rows (opt.pca_sample_rows), keeping at most max_components, then cut to
/// the fewest components holding pca_energy of the variance, but at least min_components.
inline Expected<Pca> nn_fit_pca(const std::vector<float>& data, std::size_t rows, int dim,
                                const SearchIndexOptions& opt) {
    const std::size_t D = std::size_t(dim);
    const std::size_t sample = opt.pca_sample_rows == 0 ? rows : std::min(rows, std::size_t(opt.pca_sample_rows));
    const int cap = opt.max_components > 0 ? std::min(opt.max_components, dim) : dim;
    Pca pca;
    if (sample == rows) {
        CAMO_DETAIL_ASSIGN(pca, detail::fit_pca_impl(data.data(), rows, dim, 1.0, cap));
    } else {
        std::vector<float> sub(sample * D);
        for (std::size_t s = 0; s < sample; ++s) {
            const std::size_t r = std::size_t((static_cast<unsigned long long>(s) * rows) / sample);
            std::copy(data.begin() + std::ptrdiff_t(r * D), data.begin() + std::ptrdiff_t(r * D + D),
                      sub.begin() + std::ptrdiff_t(s * D));
        }
        CAMO_DETAIL_ASSIGN(pca, detail::fit_pca_impl(sub.data(), sample, dim, 1.0, cap));
    }
    // the fewest components holding pca_energy of the variance, but at least min_components
    double total = 0, kept = 0;
    for (double v : pca.eigenvalues) total += std::max(0.0, v);
    int keep = 0;
    while (keep < pca.components && (keep < opt.min_components || kept < opt.pca_energy * total))
        kept += std::max(0.0, pca.eigenvalues[std::size_t(keep++)]);
    keep = std::max(keep, 1);
    pca.components = keep;
    pca.basis.resize(std::size_t(keep) * D);
    pca.retained_energy = total > 0 ? std::min(1.0, kept / total) : 1.0;
    return pca;
}

/// Every row projected on the PCA basis (rows x pca.components into `proj`): 8 components at a
/// time from a transposed basis.
inline Status nn_project_rows(const std::vector<float>& data, std::size_t rows, std::size_t D, const Pca& pca,
                              const ParallelFor& parallel, std::vector<float>& proj) {
    const std::size_t P = std::size_t(pca.components);
    proj.assign(rows * P, 0.0f);
    CentroidBlocks bt;  // its layout, with "centroid" c = basis row c
    bt.build(pca.basis.data(), P, D);
    return parallel_chunks(parallel, rows, nn_grain_rows, [&](std::size_t, std::size_t i0, std::size_t i1) {
        std::vector<float> xc(D);
        for (std::size_t i = i0; i < i1; ++i) {
            const float* x = data.data() + i * D;
            for (std::size_t d = 0; d < D; ++d) xc[d] = x[d] - pca.mean[d];
            float* out = proj.data() + i * P;
            for (std::size_t g = 0; g < bt.blocks; ++g) {
                const float* b = bt.v.data() + g * D * 8;
                float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
                for (std::size_t d = 0; d < D; ++d) {
                    const float v = xc[d];
                    for (int l = 0; l < 8; ++l) acc[l] += v * b[d * 8 + std::size_t(l)];
                }
                const std::size_t m = std::min<std::size_t>(8, P - g * 8);
                for (std::size_t l = 0; l < m; ++l) out[g * 8 + l] = acc[l];
            }
        }
    });
}

/// The two-level clustering's shares: for the groups [first[t], first[t+1]) of `rows` rows,
/// want * rows_t / rows rounded by largest remainder (sum exactly `want`), and at least 1 for a
/// non-empty group (taken from the largest share). The sum is exactly `want` whenever there are
/// at most `want` non-empty groups (nn_split_groups: at most round(sqrt(want)) < want); with more,
/// every non-empty group gets 1 and the sum is their number, more than `want`.
inline std::vector<std::size_t> nn_group_shares(const std::vector<std::size_t>& first, std::size_t want,
                                                std::size_t rows) {
    const std::size_t ktop = first.size() - 1;
    std::vector<std::size_t> share(ktop, 0);
    std::vector<std::pair<unsigned long long, std::size_t>> rem;
    std::size_t given = 0;
    for (std::size_t t = 0; t < ktop; ++t) {
        const unsigned long long q = static_cast<unsigned long long>(want) * (first[t + 1] - first[t]);
        share[t] = std::size_t(q / rows);
        given += share[t];
        rem.emplace_back(q % rows, t);
    }
    std::sort(
        rem.begin(), rem.end(),
        [](const std::pair<unsigned long long, std::size_t>& x, const std::pair<unsigned long long, std::size_t>& y) {
            return x.first > y.first || (x.first == y.first && x.second < y.second);
        });
    for (std::size_t r = 0; given < want && r < rem.size(); ++r, ++given) ++share[rem[r].second];
    for (std::size_t t = 0; t < ktop; ++t) {
        if (share[t] > 0 || first[t + 1] == first[t]) continue;
        const std::size_t big = std::size_t(std::max_element(share.begin(), share.end()) - share.begin());
        if (share[big] > 1) --share[big];
        share[t] = 1;
    }
    return share;
}

/// The second level: every top cluster (the `nlabels` labels of `label`) split by k-means into
/// its share of the `want` clusters; the labels are renumbered group by group.
inline Status nn_split_groups(const std::vector<float>& proj, std::size_t rows, std::size_t P, std::size_t want,
                              const SearchIndexOptions& opt, const Context& ctx, Progress& progress,
                              std::vector<int>& label, std::size_t& nlabels) {
    // split every top cluster into a share of the clusters proportional to its rows
    const std::size_t ktop = nlabels;
    std::vector<std::size_t> first(ktop + 1, 0), members(rows);
    for (int a : label) ++first[std::size_t(a) + 1];
    for (std::size_t t = 0; t < ktop; ++t) first[t + 1] += first[t];
    {
        std::vector<std::size_t> fill(first.begin(), first.end() - 1);
        for (std::size_t i = 0; i < rows; ++i) members[fill[std::size_t(label[i])]++] = i;
    }
    const std::vector<std::size_t> share = nn_group_shares(first, want, rows);
    std::vector<float> sub;
    nlabels = 0;
    const Rng seeds(opt.seed);
    Context quiet = ctx;  // the groups' k-means report through `progress`, once per group
    quiet.progress = nullptr;
    for (std::size_t t = 0; t < ktop; ++t) {
        const std::size_t m0 = first[t], cnt = first[t + 1] - m0;
        if (cnt == 0) continue;
        sub.resize(cnt * P);
        for (std::size_t m = 0; m < cnt; ++m)
            std::copy(proj.begin() + std::ptrdiff_t(members[m0 + m] * P),
                      proj.begin() + std::ptrdiff_t(members[m0 + m] * P + P), sub.begin() + std::ptrdiff_t(m * P));
        KMeansOptions so;
        so.k = int(share[t]);
        so.max_iterations = opt.kmeans_iterations;
        so.seed = seeds.fork(t).next();
        KMeans part;
        CAMO_DETAIL_ASSIGN(part, detail::kmeans_impl(sub.data(), cnt, int(P), so, quiet));
        for (std::size_t m = 0; m < cnt; ++m) label[members[m0 + m]] = int(nlabels) + part.assignment[m];
        nlabels += std::size_t(part.k);
        CAMO_DETAIL_CHECK(progress.report("kmeans", double(t + 1) / double(ktop)));
    }
    return Status();
}

/// k-means on the reduced vectors (rows x P in `proj`) into `want` clusters, two-level over 64
/// when opt.two_level: each row's label in [0, nlabels).
inline Status nn_cluster_rows(const std::vector<float>& proj, std::size_t rows, std::size_t P, std::size_t want,
                              const SearchIndexOptions& opt, const Context& ctx, Progress& progress,
                              std::vector<int>& label, std::size_t& nlabels) {
    KMeansOptions ko;
    ko.max_iterations = opt.kmeans_iterations;
    ko.seed = opt.seed;
    const std::size_t top = opt.two_level && want > 64 ? std::size_t(std::lround(std::sqrt(double(want)))) : want;
    ko.k = int(top);
    Context top_ctx = ctx;  // one level: its iterations report; two levels: the groups do
    if (top != want) top_ctx.progress = nullptr;
    KMeans km;
    CAMO_DETAIL_ASSIGN(km, detail::kmeans_impl(proj.data(), rows, int(P), ko, top_ctx));
    label = std::move(km.assignment);
    nlabels = std::size_t(km.k);
    if (top != want) CAMO_DETAIL_CHECK(nn_split_groups(proj, rows, P, want, opt, ctx, progress, label, nlabels));
    return Status();
}

/// Reorders the rows (D floats each) in place so that position p holds original row order[p],
/// by following the cycles of the permutation.
inline void nn_permute_rows(std::vector<float>& data, const std::vector<std::uint32_t>& order, std::size_t D) {
    const std::size_t rows = order.size();
    std::vector<float> tmp(D);
    std::vector<char> done(rows, 0);
    for (std::size_t p0 = 0; p0 < rows; ++p0) {
        if (done[p0] || order[p0] == p0) continue;
        std::copy(data.begin() + std::ptrdiff_t(p0 * D), data.begin() + std::ptrdiff_t(p0 * D + D), tmp.begin());
        std::size_t p = p0;
        for (;;) {
            done[p] = 1;
            const std::size_t src = order[p];  // slot src still holds original row src
            if (src == p0) {
                std::copy(tmp.begin(), tmp.end(), data.begin() + std::ptrdiff_t(p * D));
                break;
            }
            std::copy(data.begin() + std::ptrdiff_t(src * D), data.begin() + std::ptrdiff_t(src * D + D),
                      data.begin() + std::ptrdiff_t(p * D));
            p = src;
        }
    }
}

class SearchIndex {
public:
    struct Match {
        std::size_t index;  ///< original row index, or SearchIndex::npos when no row qualifies
        float distance;     ///< sum_d w_d (x_d - q_d)^2 + bias[index] (+inf with npos)
    };
    static constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();

    /// An empty index (rows() == 0); use build().
    SearchIndex() = default;

    /// Builds an index over `rows` row vectors of `dim` floats (row-major in `data`, which is
    /// taken over: pass it with std::move to avoid a copy; it is reordered in place). In
    /// accelerated mode the number of clusters is at most max(1, min(clusters, rows /
    /// min_cluster_rows)), fewer only when there are fewer distinct rows or k-means leaves a
    /// cluster empty (empty clusters are dropped). ctx.progress gets the stages "pca" and
    /// "kmeans"; ctx.parallel runs the build's loops (and, in exact mode, the queries' scans).
    static Expected<SearchIndex> build(std::vector<float> data, std::size_t rows, int dim,
                                       const SearchIndexOptions& opt = SearchIndexOptions(), const Context& ctx = {}) {
        return detail::raise(try_build(std::move(data), rows, dim, opt, ctx));
    }

    /// build() for the library's engines: the same checks (same order, same messages) and the
    /// same index, but a failure comes back inside the Expected and is never raised (build()
    /// raises it once at the boundary).
    static Expected<SearchIndex> try_build(std::vector<float> data, std::size_t rows, int dim,
                                           const SearchIndexOptions& opt = SearchIndexOptions(),
                                           const Context& ctx = {}) {
        if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
        if (dim < 1 || dim > (1 << 24))
            return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be in [1, 2^24]");
        if (rows > std::size_t(std::numeric_limits<std::uint32_t>::max() / 2))
            return detail::error(Errc::limit_exceeded, "rows = ", rows, " is too large: at most 2^31-1 rows");
        const std::size_t D = std::size_t(dim);
        if (rows > std::numeric_limits<std::size_t>::max() / D / sizeof(float))
            return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
        if (data.size() != rows * D)
            return detail::error(Errc::size_mismatch, "data has ", data.size(), " values but rows = ", rows,
                                 " and dim = ", dim, " require rows*dim = ", rows * D);
        CAMO_DETAIL_CHECK(detail::check(opt));
        double max_abs = 0;
        for (std::size_t i = 0; i < data.size(); ++i) {
            if (!std::isfinite(data[i]))
                return detail::error(Errc::invalid_argument, "data[", i, "] = ", data[i],
                                     " is not allowed: every value must be finite");
            max_abs = std::max(max_abs, double(std::fabs(data[i])));
        }
        return build_impl(std::move(data), rows, dim, opt, ctx, max_abs);
    }

    std::size_t rows() const noexcept { return rows_; }
    int dim() const noexcept { return dim_; }
    SearchMode mode() const noexcept { return mode_; }
    /// Number of (non-empty) clusters; 0 in exact mode.
    int clusters() const noexcept { return clusters_; }
    /// Rows in cluster c (accelerated mode), c < clusters().
    std::size_t cluster_size(int c) const { return start_[std::size_t(c) + 1] - start_[std::size_t(c)]; }
    /// The cluster holding original row i (accelerated mode), i < rows().
    int cluster_of(std::size_t i) const {
        const std::size_t p = position_[i];
        return int(std::upper_bound(start_.begin(), start_.end(), p) - start_.begin()) - 1;
    }
    /// Mean of cluster c (dim() floats).
    const float* cluster_mean(int c) const { return centroids_.data() + std::size_t(c) * std::size_t(dim_); }
    /// The PCA used for the clustering (accelerated mode; empty in exact mode).
    const Pca& pca() const noexcept { return pca_; }
    /// Row i of the database as given to build() (dim() floats).
    const float* row(std::size_t i) const {
        return data_.data() + (position_.empty() ? i : std::size_t(position_[i])) * std::size_t(dim_);
    }

    /// The weighted distance of row i to the query (no bias); weights as for nearest().
    float distance(std::size_t i, const float* query, const float* weights = nullptr) const {
        const Query qr(*this, query, weights);
        return detail::nn_weighted_distance(row(i), qr.q.data(), qr.w, qr.ch, 0.0f,
                                            std::numeric_limits<float>::infinity());
    }

    /// The row nearest to `query` (dim() floats) under `weights` (dim() floats, or null for all
    /// ones). Weights that are not finite and > 0 count as 0, and the query's values at those
    /// dimensions are ignored (they may be NaN). `row_bias`, if given, has rows() values indexed
    /// by original row and is added to each row's distance: use negative values to prefer rows
    /// and +inf to exclude them (an excluded row is never returned; npos if all are). In
    /// accelerated mode the clusters are ranked without the bias; if every row of the searched
    /// clusters is excluded, further clusters are searched in rank order until a row is found.
    Match nearest(const float* query, const float* weights = nullptr, const float* row_bias = nullptr) const {
        std::vector<Match> m = search(query, weights, row_bias, 1);
        return m.empty() ? Match{npos, std::numeric_limits<float>::infinity()} : m[0];
    }

    /// The `count` nearest rows, sorted by distance (then index); fewer if fewer qualify. In
    /// accelerated mode the clusters are searched as for nearest() (the skip test uses the
    /// count-th best distance), and more clusters in rank order while fewer than `count` rows
    /// have been found.
    std::vector<Match> nearest_k(const float* query, const float* weights, int count,
                                 const float* row_bias = nullptr) const {
        if (count <= 0) return {};
        return search(query, weights, row_bias, std::size_t(count));
    }

private:
    /// A query: zero-weight dimensions zeroed (so NaN there is harmless), active chunks listed.
    struct Query {
        std::vector<float> q, wv;
        const float* w = nullptr;
        detail::NnChunks ch;
        Query(const SearchIndex& ix, const float* query, const float* weights) {
            const std::size_t D = std::size_t(ix.dim_);
            q.assign(D, 0.0f);
            if (weights == nullptr) {
                w = ix.ones_.data();
                for (std::size_t d = 0; d < D; ++d) q[d] = query[d];
            } else {
                wv.assign(D, 0.0f);
                for (std::size_t d = 0; d < D; ++d) {
                    const float wd = weights[d];
                    if (wd > 0 && wd <= std::numeric_limits<float>::max()) {
                        wv[d] = wd;
                        q[d] = query[d];
                    }
                }
                w = wv.data();
            }
            ch.dim = D;
            ch.tail = D / 8 * 8;
            ch.full.reserve(D / 8);
            std::vector<std::pair<double, std::uint32_t>> order;
            for (std::size_t o = 0; o < ch.tail; o += 8) {
                double e = 0;
                bool any = false;
                for (std::size_t l = 0; l < 8; ++l) {
                    any = any || w[o + l] != 0.0f;
                    e += double(w[o + l]) * ix.spread_[o + l];
                }
                if (any) order.emplace_back(-e, std::uint32_t(o));
            }
            // the chunks that add the most on average first: the partial sums pass the limit sooner
            std::sort(order.begin(), order.end());
            for (const auto& e : order) ch.full.push_back(e.second);
            bool tail_used = false;
            for (std::size_t d = ch.tail; d < D; ++d) tail_used = tail_used || w[d] != 0.0f;
            if (!tail_used) ch.tail = D;
        }
    };

    /// Keeps the `cap` best (distance, index) pairs, sorted.
    struct Best {
        std::vector<Match> m;
        std::size_t cap;
        explicit Best(std::size_t c) : cap(c) { m.reserve(std::min<std::size_t>(c, 1024) + 1); }
        float limit() const { return m.size() < cap ? std::numeric_limits<float>::infinity() : m.back().distance; }
        void offer(float d, std::size_t idx) {
            if (!(d <= limit())) return;
            if (m.size() == cap && d == m.back().distance && idx > m.back().index) return;
            std::size_t pos = m.size();
            while (pos > 0 && (m[pos - 1].distance > d || (m[pos - 1].distance == d && m[pos - 1].index > idx))) --pos;
            m.insert(m.begin() + std::ptrdiff_t(pos), Match{idx, d});
            if (m.size() > cap) m.pop_back();
        }
    };

    struct Candidate {
        float key, lb;
        std::size_t cluster;
    };

    void scan(const Query& qr, std::size_t p0, std::size_t p1, const float* bias, Best& best) const {
        const std::size_t D = std::size_t(dim_);
        for (std::size_t p = p0; p < p1; ++p) {
            const std::size_t idx = order_.empty() ? p : std::size_t(order_[p]);
            const float b = bias ? bias[idx] : 0.0f;
            if (b == std::numeric_limits<float>::infinity()) continue;
            const float d =
                detail::nn_weighted_distance(data_.data() + p * D, qr.q.data(), qr.w, qr.ch, b, best.limit());
            best.offer(d, idx);
        }
    }

    float cluster_key(std::size_t c, const Query& qr, float limit, float& lb) const {
        return detail::nn_cluster_key(boxes_, c, qr.q.data(), qr.w, qr.ch, limit, lb);
    }

    /// The `ncand` clusters of smallest rank key, sorted by (key, cluster), with their bounds: as
    /// if every key were computed in cluster order and kept in a sorted list (ties: the lower
    /// cluster first; early exits only once the list is full). Two passes when no key can be NaN:
    /// the key of the first 4 chunks of every cluster (a lower bound of its key: all terms are
    /// >= 0 and float addition is monotone), then the complete keys of the ncand smallest
    /// bounds, which set the limit, and of every other cluster whose bound does not exceed the
    /// limit (few: the limit is tight from the start). Same list, fewer chunks read.
    static constexpr std::size_t kRankStep = 2;  // chunks between the limit checks of the second pass
    void rank_clusters(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        // No key is NaN when no difference can overflow (then no square is infinite and no weight
        // multiplies an infinity by 0): |lo|, |hi|, |mean| <= max_abs_, and |q| on the used dimensions.
        double qmax = 0;
        for (std::size_t o : qr.ch.full)
            for (std::size_t l = 0; l < 8; ++l) qmax = std::max(qmax, double(std::fabs(qr.q[o + l])));
        for (std::size_t d = qr.ch.tail; d < qr.ch.dim; ++d) qmax = std::max(qmax, double(std::fabs(qr.q[d])));
        if (!(max_abs_ + qmax <= 1e18) || K <= ncand)
            rank_clusters_in_order(qr, ncand, cand);
        else
            rank_clusters_by_bounds(qr, ncand, cand);
    }

    /// The rank order: by key, then by cluster.
    static bool ranks_before(const Candidate& x, const Candidate& y) {
        return x.key < y.key || (x.key == y.key && x.cluster < y.cluster);
    }

    /// rank_clusters in one pass in cluster order (the definition).
    void rank_clusters_in_order(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        const float inf = std::numeric_limits<float>::infinity();
        for (std::size_t c = 0; c < K; ++c) {
            const float limit = cand.size() < ncand ? inf : cand.back().key;
            float lb = 0;
            const float key = cluster_key(c, qr, limit, lb);
            if (!(key < limit) && cand.size() == ncand) continue;
            std::size_t pos = cand.size();
            while (pos > 0 && cand[pos - 1].key > key) --pos;
            cand.insert(cand.begin() + std::ptrdiff_t(pos), Candidate{key, lb, c});
            if (cand.size() > ncand) cand.pop_back();
        }
    }

    /// rank_clusters in two passes (no key can be NaN, more clusters than ncand): the bounds of
    /// the first chunks, then the complete keys of the clusters whose bound can enter the list.
    void rank_clusters_by_bounds(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        const float inf = std::numeric_limits<float>::infinity();
        const std::size_t pf = std::min<std::size_t>(qr.ch.full.size(), 4);  // the chunks every key reads first
        const std::size_t n = qr.ch.full.size();
        std::unique_ptr<detail::NnLanes[]> lanes(new detail::NnLanes[K]);  // after the first pf chunks
        std::vector<Candidate> bound(K);
        for (std::size_t c = 0; c < K; ++c) {
            detail::nn_key_chunks(boxes_, c, qr.q.data(), qr.w, qr.ch, 0, pf, std::max<std::size_t>(pf, 1), inf,
                                  lanes[c], true);
            bound[c] = Candidate{lanes[c].key(), 0.0f, c};
        }
        // the ncand smallest bounds (by bound, then cluster): their complete keys fill the list
        std::vector<Candidate> first;  // sorted, at most ncand
        first.reserve(ncand + 1);
        for (const Candidate& b : bound) {
            if (first.size() == ncand && !ranks_before(b, first.back())) continue;
            std::size_t pos = first.size();
            while (pos > 0 && ranks_before(b, first[pos - 1])) --pos;
            first.insert(first.begin() + std::ptrdiff_t(pos), b);
            if (first.size() > ncand) first.pop_back();
        }
        std::vector<char> done(K, 0);
        for (const Candidate& f : first) {
            detail::NnLanes l = lanes[f.cluster];
            detail::nn_key_chunks(boxes_, f.cluster, qr.q.data(), qr.w, qr.ch, pf, n, n, inf, l);
            float lb = 0;
            const float key = detail::nn_key_finish(boxes_, f.cluster, qr.q.data(), qr.w, qr.ch, l, lb);
            cand.push_back(Candidate{key, lb, f.cluster});
            done[f.cluster] = 1;
        }
        std::sort(cand.begin(), cand.end(), ranks_before);
        for (std::size_t c = 0; c < K; ++c) {
            const float limit = cand.back().key;
            if (done[c] || bound[c].key > limit) continue;  // its key > limit: it cannot enter
            detail::NnLanes l = lanes[c];
            if (!detail::nn_key_chunks(boxes_, c, qr.q.data(), qr.w, qr.ch, pf, n, kRankStep, limit, l)) continue;
            float lb = 0;
            const float key = detail::nn_key_finish(boxes_, c, qr.q.data(), qr.w, qr.ch, l, lb);
            const Candidate nc{key, lb, c};
            if (!ranks_before(nc, cand.back())) continue;
            std::size_t pos = cand.size() - 1;  // the last one leaves
            while (pos > 0 && ranks_before(nc, cand[pos - 1])) --pos;
            cand.pop_back();
            cand.insert(cand.begin() + std::ptrdiff_t(pos), nc);
        }
    }

    std::vector<Match> search(const float* query, const float* weights, const float* bias, std::size_t count) const {
        if (rows_ == 0) return {};
        const Query qr(*this, query, weights);
        if (mode_ == SearchMode::exact) return search_exact(qr, bias, count);
        Best best(count);
        // the 2 * probe best ranked clusters
        const std::size_t K = std::size_t(clusters_);
        const std::size_t probe = std::min(K, std::size_t(probe_));
        const std::size_t ncand = std::min(K, 2 * probe);
        std::vector<Candidate> cand;
        cand.reserve(ncand + 1);
        rank_clusters(qr, ncand, cand);
        // search them in rank order, skipping a cluster whose bound cannot beat the result so far
        std::size_t searched = 0;
        for (Candidate& cd : cand) {
            if (searched == probe) break;
            if (cd.lb > best.limit()) continue;
            scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
            cd.lb = -1;  // marks it searched
            ++searched;
        }
        if (best.m.size() < count && searched < K) search_remaining(qr, cand, bias, count, best);
        return best.m;
    }

    /// Exact mode: every row, in parallel chunks with the hook.
    std::vector<Match> search_exact(const Query& qr, const float* bias, std::size_t count) const {
        Best best(count);
        if (!parallel_ || rows_ <= detail::nn_grain_scan) {
            scan(qr, 0, rows_, bias, best);
            return best.m;
        }
        // rows in chunks, each with its own best list, merged in chunk order: the `count`
        // smallest (distance, index) pairs whatever the order (the early exit only drops rows
        // that cannot enter a chunk's list, hence not the merged one)
        const detail::Chunks chunks(rows_, detail::nn_grain_scan);
        std::vector<Best> part(chunks.count(), Best(count));
        const Status st = detail::parallel_chunks(
            parallel_, rows_, detail::nn_grain_scan,
            [&](std::size_t c, std::size_t r0, std::size_t r1) { scan(qr, r0, r1, bias, part[c]); });
        if (!st.ok()) {  // a broken hook: the serial scan
            scan(qr, 0, rows_, bias, best);
            return best.m;
        }
        for (const Best& b : part)
            for (const Match& m : b.m) best.offer(m.distance, m.index);
        return best.m;
    }

    /// Fewer rows found than asked (the bias excludes them): go on through all the clusters not
    /// searched yet (those of `cand` with lb < 0 were), in rank order.
    void search_remaining(const Query& qr, const std::vector<Candidate>& cand, const float* bias, std::size_t count,
                          Best& best) const {
        const std::size_t K = std::size_t(clusters_);
        std::vector<char> done(K, 0);
        for (const Candidate& cd : cand)
            if (cd.lb < 0) done[cd.cluster] = 1;
        std::vector<Candidate> all;
        all.reserve(K);
        for (std::size_t c = 0; c < K; ++c) {
            if (done[c]) continue;
            float lb = 0;
            const float key = cluster_key(c, qr, std::numeric_limits<float>::infinity(), lb);
            all.push_back(Candidate{key, lb, c});
        }
        std::sort(all.begin(), all.end(), ranks_before);
        for (const Candidate& cd : all) {
            if (best.m.size() >= count) break;
            scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
        }
    }

    /// The engine of build() (returns its error, never raises), after its argument checks:
    /// `max_abs` is the largest |value| of the (finite) data.
    static Expected<SearchIndex> build_impl(std::vector<float> data, std::size_t rows, int dim,
                                            const SearchIndexOptions& opt, const Context& ctx, double max_abs) {
        const std::size_t D = std::size_t(dim);
        SearchIndex ix;
        ix.mode_ = opt.mode;
        ix.rows_ = rows;
        ix.dim_ = dim;
        ix.probe_ = opt.probe_clusters;
        ix.max_abs_ = max_abs;
        ix.ones_.assign(D, 1.0f);
        ix.spread_ = detail::nn_row_spread(data, rows, D);
        if (opt.mode == SearchMode::exact) {
            ix.data_ = std::move(data);
            ix.parallel_ = ctx.parallel;
            return ix;
        }

        detail::Progress progress(&ctx.progress);
        CAMO_DETAIL_CHECK(progress.report("pca", 0.0));
        Pca pca;
        CAMO_DETAIL_ASSIGN(pca, detail::nn_fit_pca(data, rows, dim, opt));
        CAMO_DETAIL_CHECK(progress.report("pca", 1.0));
        const std::size_t P = std::size_t(pca.components);
        std::vector<float> proj;
        CAMO_DETAIL_CHECK(detail::nn_project_rows(data, rows, D, pca, ctx.parallel, proj));
        const std::size_t want =
            std::max<std::size_t>(1, std::min(std::size_t(opt.clusters), rows / std::size_t(opt.min_cluster_rows)));
        std::vector<int> label;
        std::size_t nlabels = 0;
        CAMO_DETAIL_CHECK(detail::nn_cluster_rows(proj, rows, P, want, opt, ctx, progress, label, nlabels));
        proj.clear();
        proj.shrink_to_fit();
        const std::size_t K = ix.order_clusters(label, nlabels);
        detail::nn_permute_rows(data, ix.order_, D);
        ix.data_ = std::move(data);
        CAMO_DETAIL_CHECK(ix.set_cluster_boxes(K, ctx.parallel));
        ix.clusters_ = int(K);
        ix.pca_ = std::move(pca);
        return ix;
    }

    /// Cluster c (the non-empty labels, in label order) holds positions [start_[c], start_[c+1]),
    /// its rows in original order: sets start_, order_ and position_; returns the cluster count.
    std::size_t order_clusters(const std::vector<int>& label, std::size_t nlabels) {
        const std::size_t rows = rows_;
        std::vector<std::size_t> count(nlabels, 0);
        for (int a : label) ++count[std::size_t(a)];
        std::vector<std::size_t> remap(nlabels, npos);
        std::size_t K = 0;
        start_.push_back(0);
        for (std::size_t c = 0; c < nlabels; ++c)
            if (count[c] > 0) {
                remap[c] = K++;
                start_.push_back(start_.back() + count[c]);
            }
        order_.resize(rows);
        position_.resize(rows);
        std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
        for (std::size_t i = 0; i < rows; ++i) {
            const std::size_t p = fill[remap[std::size_t(label[i])]]++;
            order_[p] = std::uint32_t(i);
            position_[i] = std::uint32_t(p);
        }
        return K;
    }

    /// The means (centroids_) and bounding boxes (boxes_) of the K clusters of the stored rows.
    Status set_cluster_boxes(std::size_t K, const ParallelFor& parallel) {
        const std::size_t D = std::size_t(dim_);
        centroids_.assign(K * D, 0.0f);
        boxes_.reset(K, D);
        return detail::parallel_chunks(
            parallel, K, detail::nn_grain_clusters, [&](std::size_t, std::size_t c0, std::size_t c1) {
                std::vector<double> sum(D);
                std::vector<float> lov(D), hiv(D);
                for (std::size_t c = c0; c < c1; ++c) {
                    float* lo = lov.data();
                    float* hi = hiv.data();
                    const float* first = data_.data() + start_[c] * D;
                    std::copy(first, first + D, lo);
                    std::copy(first, first + D, hi);
                    std::fill(sum.begin(), sum.end(), 0.0);
                    for (std::size_t p = start_[c]; p < start_[c + 1]; ++p) {
                        const float* x = data_.data() + p * D;
                        for (std::size_t d = 0; d < D; ++d) {
                            sum[d] += double(x[d]);
                            lo[d] = std::min(lo[d], x[d]);
                            hi[d] = std::max(hi[d], x[d]);
                        }
                    }
                    const double cnt = double(start_[c + 1] - start_[c]);
                    for (std::size_t d = 0; d < D; ++d) centroids_[c * D + d] = static_cast<float>(sum[d] / cnt);
                    boxes_.set(c, lo, hi, centroids_.data() + c * D);  // each chunk writes its own clusters
                }
            });
    }

    SearchMode mode_ = SearchMode::exact;
    std::size_t rows_ = 0;
    int dim_ = 0;
    int clusters_ = 0;
    int probe_ = 1;
    std::vector<float> data_;              // rows x dim, in cluster order (accelerated) or as given
    std::vector<float> ones_;              // default weights
    std::vector<double> spread_;           // per dimension: mean squared difference of two rows (2 * variance)
    std::vector<std::uint32_t> order_;     // stored position -> original row (accelerated)
    std::vector<std::uint32_t> position_;  // original row -> stored position (accelerated)
    std::vector<std::size_t> start_;       // cluster c holds positions [start_[c], start_[c+1])
    std::vector<float> centroids_;         // clusters x dim: member means
    detail::NnBoxes boxes_;                // bounding boxes and means of the clusters (chunk-major)
    double max_abs_ = 0;                   // the largest |value| of the rows
    Pca pca_;
    ParallelFor parallel_;  // exact mode: the hook of the row scan (the build's Context::parallel)
};

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_PATCH_INDEX_HPP
