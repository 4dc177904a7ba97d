// camo - nearest-neighbour search over row vectors with per-dimension weights.
// SPDX-License-Identifier: MIT
//
// The synthesis stage looks up, for a query patch vector q and weights w (0 for the unknown
// texture pixels of the query), the database row x minimising
//     dist(x) = sum_d w_d (x_d - q_d)^2  (+ an optional per-row bias).
// Two modes:
//  * exact: brute force over all rows. Each distance is accumulated 8 dimensions at a time and
//    abandoned as soon as the partial sum exceeds the best so far (all terms are >= 0 and float
//    addition is monotone, so this never changes the result).
//  * accelerated (paper section 4): the rows are reduced by PCA (the components holding
//    `pca_energy` of the variance), clustered by k-means on the reduced vectors, and stored
//    cluster by cluster. A query ranks the clusters by the weighted distance from q to each
//    cluster's full-space mean (this respects the weights exactly; PCA coordinates would not),
//    and searches the rows of the `probe_clusters` nearest clusters exactly, with early exit.
//    The result is the exact nearest neighbour when it lies in a probed cluster, and otherwise a
//    near one.
// Results are deterministic: ties go to the lower original row index in both modes.
#ifndef CAMO_NNSEARCH_HPP
#define CAMO_NNSEARCH_HPP

#include "error.hpp"
#include "kmeans.hpp"
#include "pca.hpp"
#include "progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

CAMO_NAMESPACE_BEGIN

enum class SearchMode { exact, accelerated };

struct SearchIndexOptions {
    SearchMode mode = SearchMode::accelerated;
    double pca_energy = 0.8;    ///< fraction of the variance kept by the PCA, in (0, 1]
    int min_components = 8;     ///< keep at least this many PCA components (whatever the energy)
    int max_components = 32;    ///< and at most this many (0: no cap): bounds the k-means cost
    int pca_sample_rows = 8192; ///< the PCA is fitted to at most this many rows (evenly spaced); 0: all
    int clusters = 1000;        ///< k-means clusters requested ...
    int min_cluster_rows = 32;  ///< ... but at most rows / min_cluster_rows of them (and at least 1)
    int probe_clusters = 8;     ///< clusters searched per query, nearest first
    int kmeans_iterations = 10; ///< Lloyd iterations of the clustering
    std::uint64_t seed = 1;     ///< k-means++ seed
    ProgressFn progress;        ///< optional; stages "pca" and "kmeans"
};

namespace detail {

inline float nn_lane_sum(const float* a) { return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])); }

/// bias + sum_d w_d (x_d - q_d)^2 over the 8-wide chunks at offsets `chunks` (the others have
/// zero weight). Returns early, with a value > limit, once the partial sum exceeds `limit`, so a
/// returned value <= limit is always the complete distance.
inline float nn_weighted_distance(const float* x, const float* q, const float* w, const std::uint32_t* chunks,
                               std::size_t nchunks, float bias, float limit) {
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::size_t c = 0;
    while (c < nchunks) {
        const std::size_t end = std::min(nchunks, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* xo = x + o;
            const float* qo = q + o;
            const float* wo = w + o;
            for (int l = 0; l < 8; ++l) {
                const float t = xo[l] - qo[l];
                acc[l] += wo[l] * (t * t);
            }
        }
        const float s = nn_lane_sum(acc) + bias;
        if (s > limit) return s;
    }
    return nn_lane_sum(acc) + bias;
}

/// Rank key of a cluster: lb + (sum_d w_d (mean_d - q_d)^2) / 8, where lb = sum_d w_d *
/// (distance from q_d to [lo_d, hi_d])^2 is a lower bound on the distance of every row of the
/// cluster (stored in `lb`). Returns early, with a value > limit, once the key exceeds `limit`.
inline float nn_cluster_key(const float* lo, const float* hi, const float* mean, const float* q, const float* w,
                            const std::uint32_t* chunks, std::size_t nchunks, float limit, float& lb) {
    float a[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    float b[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::size_t c = 0;
    float bound = 0, key = 0;
    while (c < nchunks) {
        const std::size_t end = std::min(nchunks, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* lo8 = lo + o;
            const float* hi8 = hi + o;
            const float* m8 = mean + o;
            const float* q8 = q + o;
            const float* w8 = w + o;
            for (int l = 0; l < 8; ++l) {
                const float below = lo8[l] - q8[l], above = q8[l] - hi8[l];
                float out = below > above ? below : above;
                out = out > 0.0f ? out : 0.0f;
                const float t = m8[l] - q8[l];
                a[l] += w8[l] * (out * out);
                b[l] += w8[l] * (t * t);
            }
        }
        bound = nn_lane_sum(a);
        key = bound + 0.125f * nn_lane_sum(b);
        if (key > limit) break;
    }
    lb = bound;
    return key;
}

}  // namespace detail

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
    /// taken over). In accelerated mode the number of clusters is
    ///   clamp(min(clusters, rows / min_cluster_rows), 1, distinct rows);
    /// empty clusters left by k-means are dropped.
    static Expected<SearchIndex> build(std::vector<float> data, std::size_t rows, int dim,
                                       const SearchIndexOptions& opt = SearchIndexOptions()) {
        if (rows == 0)
            return detail::raise(detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required"));
        if (dim < 1 || dim > (1 << 24))
            return detail::raise(detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be in [1, 2^24]"));
        if (rows > std::size_t(std::numeric_limits<int>::max()))
            return detail::raise(detail::error(Errc::limit_exceeded, "rows = ", rows, " is too large: at most 2^31-1 rows"));
        const std::size_t D = std::size_t(dim);
        const std::size_t stride = (D + 7) / 8 * 8;
        if (rows > std::numeric_limits<std::size_t>::max() / stride / sizeof(float))
            return detail::raise(detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows"));
        if (data.size() != rows * D)
            return detail::raise(detail::error(Errc::size_mismatch, "data has ", data.size(), " values but rows = ", rows,
                                               " and dim = ", dim, " require rows*dim = ", rows * D));
        if (opt.mode != SearchMode::exact && opt.mode != SearchMode::accelerated)
            return detail::raise(detail::error(Errc::invalid_argument, "mode = ", int(opt.mode),
                                               " is not allowed: must be SearchMode::exact or SearchMode::accelerated"));
        if (!std::isfinite(opt.pca_energy) || opt.pca_energy <= 0 || opt.pca_energy > 1)
            return detail::raise(detail::error(Errc::invalid_argument, "pca_energy = ", opt.pca_energy,
                                               " is not allowed: must be a finite number in (0, 1]"));
        if (opt.max_components < 0)
            return detail::raise(detail::error(Errc::invalid_argument, "max_components = ", opt.max_components,
                                               " is not allowed: must be 0 (no cap) or positive"));
        if (opt.min_components < 0)
            return detail::raise(detail::error(Errc::invalid_argument, "min_components = ", opt.min_components,
                                               " is not allowed: must be 0 or more"));
        if (opt.pca_sample_rows < 0)
            return detail::raise(detail::error(Errc::invalid_argument, "pca_sample_rows = ", opt.pca_sample_rows,
                                               " is not allowed: must be 0 (all rows) or positive"));
        if (opt.clusters < 1)
            return detail::raise(detail::error(Errc::invalid_argument, "clusters = ", opt.clusters,
                                               " is not allowed: must be at least 1"));
        if (opt.min_cluster_rows < 1)
            return detail::raise(detail::error(Errc::invalid_argument, "min_cluster_rows = ", opt.min_cluster_rows,
                                               " is not allowed: must be at least 1"));
        if (opt.probe_clusters < 1)
            return detail::raise(detail::error(Errc::invalid_argument, "probe_clusters = ", opt.probe_clusters,
                                               " is not allowed: must be at least 1"));
        if (opt.kmeans_iterations < 0)
            return detail::raise(detail::error(Errc::invalid_argument, "kmeans_iterations = ", opt.kmeans_iterations,
                                               " is not allowed: must be 0 or more"));
        for (std::size_t i = 0; i < data.size(); ++i)
            if (!std::isfinite(data[i]))
                return detail::raise(detail::error(Errc::invalid_argument, "data[", i, "] = ", data[i],
                                                   " is not allowed: every value must be finite"));

        SearchIndex ix;
        ix.mode_ = opt.mode;
        ix.rows_ = rows;
        ix.dim_ = dim;
        ix.stride_ = stride;
        ix.probe_ = opt.probe_clusters;
        ix.ones_.assign(stride, 0.0f);
        std::fill(ix.ones_.begin(), ix.ones_.begin() + std::ptrdiff_t(D), 1.0f);
        if (opt.mode == SearchMode::exact) {
            if (stride == D) {
                ix.data_ = std::move(data);
            } else {
                ix.data_.assign(rows * stride, 0.0f);
                for (std::size_t i = 0; i < rows; ++i)
                    std::copy(data.begin() + std::ptrdiff_t(i * D), data.begin() + std::ptrdiff_t(i * D + D),
                              ix.data_.begin() + std::ptrdiff_t(i * stride));
            }
            return ix;
        }

        detail::Progress progress(&opt.progress);
        CAMO_TRY(progress.report("pca", 0.0));
        // PCA on evenly spaced rows
        const std::size_t sample = opt.pca_sample_rows == 0 ? rows : std::min(rows, std::size_t(opt.pca_sample_rows));
        Pca pca;
        const int cap = opt.max_components > 0 ? std::min(opt.max_components, dim) : dim;
        if (sample == rows) {
            CAMO_TRY_ASSIGN(pca, fit_pca(data.data(), rows, dim, 1.0, cap));
        } else {
            std::vector<float> sub(sample * D);
            for (std::size_t s = 0; s < sample; ++s) {
                const std::size_t r = std::size_t((static_cast<unsigned long long>(s) * rows) / sample);
                std::copy(data.begin() + std::ptrdiff_t(r * D), data.begin() + std::ptrdiff_t(r * D + D),
                          sub.begin() + std::ptrdiff_t(s * D));
            }
            CAMO_TRY_ASSIGN(pca, fit_pca(sub.data(), sample, dim, 1.0, cap));
        }
        {
            // the fewest components holding pca_energy of the variance, but at least min_components
            // (one strong component, e.g. flat segment levels, must not decide the clustering alone)
            double total = 0, kept = 0;
            for (double v : pca.eigenvalues) total += std::max(0.0, v);
            int keep = 0;
            while (keep < pca.components && (keep < opt.min_components || kept < opt.pca_energy * total))
                kept += std::max(0.0, pca.eigenvalues[std::size_t(keep++)]);
            keep = std::max(keep, 1);
            pca.components = keep;
            pca.basis.resize(std::size_t(keep) * D);
            pca.retained_energy = total > 0 ? std::min(1.0, kept / total) : 1.0;
        }
        CAMO_TRY(progress.report("pca", 1.0));
        // project every row: 8 components at a time from a transposed basis
        const std::size_t P = std::size_t(pca.components);
        std::vector<float> proj(rows * P);
        {
            detail::CentroidBlocks bt;  // reused for its layout: "centroid" c = basis row c
            bt.build(pca.basis.data(), P, D);
            std::vector<float> xc(D);
            for (std::size_t i = 0; i < rows; ++i) {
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
        }
        // k-means on the reduced vectors
        const std::size_t want = std::max<std::size_t>(
            1, std::min(std::size_t(opt.clusters), rows / std::size_t(opt.min_cluster_rows)));
        KMeansOptions ko;
        ko.k = int(want);
        ko.max_iterations = opt.kmeans_iterations;
        ko.seed = opt.seed;
        ko.progress = opt.progress;
        KMeans km;
        CAMO_TRY_ASSIGN(km, kmeans(proj.data(), rows, int(P), ko));
        proj.clear();
        proj.shrink_to_fit();
        // store the rows cluster by cluster (original order inside a cluster), dropping empty clusters
        std::vector<std::size_t> count(std::size_t(km.k), 0);
        for (int a : km.assignment) ++count[std::size_t(a)];
        std::vector<std::size_t> remap(std::size_t(km.k), npos);
        std::size_t K = 0;
        ix.start_.push_back(0);
        for (std::size_t c = 0; c < count.size(); ++c)
            if (count[c] > 0) {
                remap[c] = K++;
                ix.start_.push_back(ix.start_.back() + count[c]);
            }
        std::vector<std::size_t> fill(ix.start_.begin(), ix.start_.end() - 1);
        ix.order_.resize(rows);
        ix.position_.resize(rows);
        for (std::size_t i = 0; i < rows; ++i) {
            const std::size_t c = remap[std::size_t(km.assignment[i])];
            const std::size_t p = fill[c]++;
            ix.order_[p] = std::uint32_t(i);
            ix.position_[i] = std::uint32_t(p);
        }
        ix.data_.assign(rows * stride, 0.0f);
        for (std::size_t p = 0; p < rows; ++p)
            std::copy(data.begin() + std::ptrdiff_t(std::size_t(ix.order_[p]) * D),
                      data.begin() + std::ptrdiff_t(std::size_t(ix.order_[p]) * D + D),
                      ix.data_.begin() + std::ptrdiff_t(p * stride));
        // full-space means of the clusters
        ix.centroids_.assign(K * stride, 0.0f);
        std::vector<double> sum(D);
        for (std::size_t c = 0; c < K; ++c) {
            std::fill(sum.begin(), sum.end(), 0.0);
            for (std::size_t p = ix.start_[c]; p < ix.start_[c + 1]; ++p) {
                const float* x = ix.data_.data() + p * stride;
                for (std::size_t d = 0; d < D; ++d) sum[d] += double(x[d]);
            }
            const double inv = 1.0 / double(ix.start_[c + 1] - ix.start_[c]);
            for (std::size_t d = 0; d < D; ++d) ix.centroids_[c * stride + d] = static_cast<float>(sum[d] * inv);
        }
        ix.lo_.assign(K * stride, 0.0f);
        ix.hi_.assign(K * stride, 0.0f);
        for (std::size_t c = 0; c < K; ++c) {
            float* lo = ix.lo_.data() + c * stride;
            float* hi = ix.hi_.data() + c * stride;
            const float* first = ix.data_.data() + ix.start_[c] * stride;
            std::copy(first, first + D, lo);
            std::copy(first, first + D, hi);
            for (std::size_t p = ix.start_[c] + 1; p < ix.start_[c + 1]; ++p) {
                const float* x = ix.data_.data() + p * stride;
                for (std::size_t d = 0; d < D; ++d) {
                    lo[d] = std::min(lo[d], x[d]);
                    hi[d] = std::max(hi[d], x[d]);
                }
            }
        }
        ix.clusters_ = int(K);
        ix.pca_ = std::move(pca);
        return ix;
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
    const float* cluster_mean(int c) const { return centroids_.data() + std::size_t(c) * stride_; }
    /// The PCA used for the clustering (accelerated mode; empty in exact mode).
    const Pca& pca() const noexcept { return pca_; }
    /// Row i of the database as given to build() (dim() floats).
    const float* row(std::size_t i) const {
        return data_.data() + (position_.empty() ? i : std::size_t(position_[i])) * stride_;
    }

    /// The weighted distance of row i to the query (no bias); weights as for nearest().
    float distance(std::size_t i, const float* query, const float* weights) const {
        Query qr(*this, query, weights);
        return detail::nn_weighted_distance(row(i), qr.q.data(), qr.w, qr.chunks.data(), qr.chunks.size(), 0.0f,
                                         std::numeric_limits<float>::infinity());
    }

    /// The row nearest to `query` (dim() floats) under `weights` (dim() floats, or null for all
    /// ones). Weights that are not finite and > 0 count as 0, and the query's values at those
    /// dimensions are ignored (they may be NaN). `row_bias`, if given, has rows() values indexed
    /// by original row and is added to each row's distance: use negative values to prefer rows
    /// and +inf to exclude them (an excluded row is never returned; npos if all are). In
    /// accelerated mode the clusters are ranked without the bias; if every row of the probed
    /// clusters is excluded, further clusters are searched in rank order.
    Match nearest(const float* query, const float* weights = nullptr, const float* row_bias = nullptr) const {
        std::vector<Match> m = search(query, weights, row_bias, 1);
        return m.empty() ? Match{npos, std::numeric_limits<float>::infinity()} : m[0];
    }

    /// The `count` nearest rows, sorted by distance (then by index); fewer if fewer qualify.
    /// In accelerated mode only the probed clusters are searched, and more clusters (in rank
    /// order) while fewer than `count` rows have been found.
    std::vector<Match> nearest_k(const float* query, const float* weights, int count,
                                 const float* row_bias = nullptr) const {
        if (count <= 0) return {};
        return search(query, weights, row_bias, std::size_t(count));
    }

private:
    /// A query copied to the padded layout: zero-weight dimensions zeroed, active chunks listed.
    struct Query {
        std::vector<float> q, wv;
        const float* w = nullptr;
        std::vector<std::uint32_t> chunks;
        Query(const SearchIndex& ix, const float* query, const float* weights) {
            const std::size_t D = std::size_t(ix.dim_);
            q.assign(ix.stride_, 0.0f);
            if (weights == nullptr) {
                w = ix.ones_.data();
                for (std::size_t d = 0; d < D; ++d) q[d] = query[d];
            } else {
                wv.assign(ix.stride_, 0.0f);
                for (std::size_t d = 0; d < D; ++d) {
                    const float wd = weights[d];
                    if (wd > 0 && wd <= std::numeric_limits<float>::max()) {
                        wv[d] = wd;
                        q[d] = query[d];
                    }
                }
                w = wv.data();
            }
            chunks.reserve(ix.stride_ / 8);
            for (std::size_t o = 0; o < ix.stride_; o += 8) {
                bool any = false;
                for (std::size_t l = 0; l < 8; ++l) any = any || w[o + l] != 0.0f;
                if (any) chunks.push_back(std::uint32_t(o));
            }
        }
    };

    /// Keeps the `cap` best (distance, index) pairs, sorted.
    struct Best {
        std::vector<Match> m;
        std::size_t cap;
        explicit Best(std::size_t c) : cap(c) { m.reserve(c + 1); }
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

    void scan(const Query& qr, std::size_t p0, std::size_t p1, const float* bias, Best& best) const {
        for (std::size_t p = p0; p < p1; ++p) {
            const std::size_t idx = order_.empty() ? p : std::size_t(order_[p]);
            const float b = bias ? bias[idx] : 0.0f;
            if (b == std::numeric_limits<float>::infinity()) continue;
            const float d = detail::nn_weighted_distance(data_.data() + p * stride_, qr.q.data(), qr.w, qr.chunks.data(),
                                                      qr.chunks.size(), b, best.limit());
            best.offer(d, idx);
        }
    }

    std::vector<Match> search(const float* query, const float* weights, const float* bias, std::size_t count) const {
        if (rows_ == 0) return {};
        Query qr(*this, query, weights);
        Best best(count);
        if (mode_ == SearchMode::exact) {
            scan(qr, 0, rows_, bias, best);
            return best.m;
        }
        // rank the clusters by key = lb + mean distance / 8 (lb: the weighted distance from the query
        // to the cluster's bounding box, a lower bound for all its rows); keep the 2 * probe best
        const std::size_t K = std::size_t(clusters_);
        const std::size_t probe = std::min(K, std::size_t(probe_));
        const std::size_t ncand = std::min(K, 2 * probe);
        std::vector<Candidate> cand;
        cand.reserve(ncand + 1);
        for (std::size_t c = 0; c < K; ++c) {
            const float limit = cand.size() < ncand ? std::numeric_limits<float>::infinity() : cand.back().key;
            float lb = 0;
            const float key = cluster_key(c, qr, limit, lb);
            if (!(key <= limit) || (cand.size() == ncand && key == limit)) continue;
            std::size_t pos = cand.size();
            while (pos > 0 && cand[pos - 1].key > key) --pos;
            cand.insert(cand.begin() + std::ptrdiff_t(pos), Candidate{key, lb, c});
            if (cand.size() > ncand) cand.pop_back();
        }
        // search them in key order, skipping a cluster whose bound cannot beat the current result
        std::size_t visited = 0;
        for (Candidate& cd : cand) {
            if (visited == probe) break;
            if (cd.lb > best.limit()) continue;
            scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
            cd.lb = -1;  // marks it searched
            ++visited;
        }
        if (best.m.size() < count && visited < K) {
            // fewer rows found than asked (the bias excludes them): continue through all clusters in key order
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
            std::sort(all.begin(), all.end(), [](const Candidate& x, const Candidate& y) {
                return x.key < y.key || (x.key == y.key && x.cluster < y.cluster);
            });
            for (const Candidate& cd : all) {
                if (best.m.size() >= count) break;
                scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
            }
        }
        return best.m;
    }

    struct Candidate {
        float key, lb;
        std::size_t cluster;
    };

    float cluster_key(std::size_t c, const Query& qr, float limit, float& lb) const {
        const std::size_t o = c * stride_;
        return detail::nn_cluster_key(lo_.data() + o, hi_.data() + o, centroids_.data() + o, qr.q.data(), qr.w,
                                      qr.chunks.data(), qr.chunks.size(), limit, lb);
    }

    SearchMode mode_ = SearchMode::exact;
    std::size_t rows_ = 0;
    int dim_ = 0;
    std::size_t stride_ = 0;  // floats per stored row: dim rounded up to a multiple of 8, zero padded
    int clusters_ = 0;
    int probe_ = 1;
    std::vector<float> data_;              // rows x stride_, in cluster order (accelerated) or as given
    std::vector<float> ones_;              // default weights
    std::vector<std::uint32_t> order_;     // stored position -> original row (accelerated)
    std::vector<std::uint32_t> position_;  // original row -> stored position (accelerated)
    std::vector<std::size_t> start_;       // cluster c holds positions [start_[c], start_[c+1])
    std::vector<float> centroids_;         // clusters x stride_: member means
    std::vector<float> lo_, hi_;           // clusters x stride_: bounding boxes of the members
    Pca pca_;
};

CAMO_NAMESPACE_END

#endif  // CAMO_NNSEARCH_HPP
