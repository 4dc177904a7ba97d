// camo - k-means clustering: k-means++ seeding and Lloyd iterations with Hamerly's bounds.
// SPDX-License-Identifier: MIT
//
// Used by the search index of the synthesis stage (paper section 4: the PCA coefficients of the
// patch database are clustered into about 1000 clusters). Everything is deterministic for a
// fixed seed: draws come from detail::Rng, sums run in a fixed order, ties go to the lower index.
//
// Speed. Seeding: a new seed c can take a row only if |c - c_a| < 2 |row - c_a| (c_a its
// current seed), an O(1) test per row before any distance; D^2 sampling walks sums of 64-row
// blocks. Lloyd iterations (Hamerly 2010, plus sorted neighbour lists in the spirit of Elkan's
// and Newling & Fleuret's "exponion" bounds): every row keeps a lower bound on the distance to
// its second-nearest centroid; a row whose distance to its own centroid is below that bound, or
// below half the distance from its centroid to the nearest other one, stays without any other
// comparison. Otherwise only the centroids near its own are tried, nearest first, stopping as
// soon as the triangle inequality rules out the rest (when that list is long, all centroids are
// compared 8 at a time from a transposed table). Every skip is a proof (with a relative margin
// of 1e-5 against float rounding), so the result is that of plain Lloyd iterations (up to the
// float rounding of near ties).
#ifndef CAMO_DETAIL_KMEANS_HPP
#define CAMO_DETAIL_KMEANS_HPP

#include "../error.hpp"
#include "parallel.hpp"
#include "progress.hpp"
#include "random.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

struct KMeansOptions {
    int k = 1000;             ///< clusters requested (>= 1); see KMeans::k for the number made
    int max_iterations = 20;  ///< Lloyd iterations after the seeding (>= 0)
    std::uint64_t seed = 1;   ///< seed of the k-means++ draws
    double tolerance = 1e-4;  ///< stop when an iteration lowers the objective by less than this fraction
    /// Greedy k-means++ (Arthur and Vassilvitskii 2007, section 6; OpenCV draws 3, scikit-learn
    /// 2 + ln k): each new seed is the best of this many D^2 draws, the one that lowers the
    /// seeding's objective most (ties to the earliest draw). 1 = plain k-means++, the pipeline's
    /// choice (its bytes). On 24000 clustered rows of 16, k = 1000: 3 draws give a 7% lower
    /// seeding objective and 0.6% lower after 10 iterations, for 2.1x the time.
    int seed_candidates = 1;
    // The Context (kmeans()'s last argument): its progress is called once per iteration with
    // stage "kmeans"; its parallel hook runs the row loops (seeding, assignment, own distances),
    // the mean update and the centroid neighbour lists, with the same bytes with or without it.
};

/// Checks the rules of KMeansOptions: k >= 1, max_iterations >= 0, a finite tolerance >= 0,
/// seed_candidates in [1, 64].
/// Returns the first violation (never raises); a nonempty prefix p names the fields "p.field".
inline Status check(const KMeansOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.k < 1) return detail::error(Errc::invalid_argument, p, "k = ", o.k, " is not allowed: must be at least 1");
    if (o.max_iterations < 0)
        return detail::error(Errc::invalid_argument, p, "max_iterations = ", o.max_iterations,
                             " is not allowed: must be 0 or more");
    if (!std::isfinite(o.tolerance) || o.tolerance < 0)
        return detail::error(Errc::invalid_argument, p, "tolerance = ", o.tolerance,
                             " is not allowed: must be a finite number >= 0");
    if (o.seed_candidates < 1 || o.seed_candidates > 64)
        return detail::error(Errc::invalid_argument, p, "seed_candidates = ", o.seed_candidates,
                             " is not allowed: must be in [1, 64]");
    return Status();
}

/// The result. The number of clusters `k` is min(options.k, number of distinct rows): the
/// k-means++ seeding stops when every row coincides with a seed. assignment[i] is the cluster
/// of row i, computed against `centroids` (each row goes to its nearest centroid, the lower index on
/// a tie). A cluster can be empty only when it was left so by the last assignment step; an empty
/// cluster found before an iteration is moved onto the row farthest from its centroid.
struct KMeans {
    int k = 0, dim = 0;
    std::vector<float> centroids;           ///< k x dim, row-major
    std::vector<int> assignment;            ///< one cluster per row
    std::vector<double> objective_history;  ///< sum of squared distances: [0] after seeding, [t] after iteration t
    int iterations = 0;                     ///< Lloyd iterations run
};

/// Rows per parallel chunk (a multiple of the seeding's 64-row blocks) and centroids per chunk;
/// fixed, so chunk boundaries depend on the problem size only.
inline constexpr std::size_t km_row_grain = 1024;
inline constexpr std::size_t km_cluster_grain = 32;
/// A seeding step goes through the hook only when it is worth a hook call: rows + (distances
/// computed by the previous step) * dim / 4 at least this much (about 0.2 ms of work).
inline constexpr std::size_t km_min_parallel_work = std::size_t(1) << 16;

/// Squared Euclidean distance, summed in float over 4 interleaved lanes (lane l takes the
/// dimensions l, l+4, ...; then (l0 + l1) + (l2 + l3)): a fixed order on every platform.
inline float km_sqdist(const float* a, const float* b, std::size_t n) {
    float acc[4] = {0, 0, 0, 0};
    std::size_t j = 0;
    for (; j + 4 <= n; j += 4)
        for (std::size_t l = 0; l < 4; ++l) {
            const float t = a[j + l] - b[j + l];
            acc[l] += t * t;
        }
    for (std::size_t l = 0; j + l < n; ++l) {
        const float t = a[j + l] - b[j + l];
        acc[l] += t * t;
    }
    return (acc[0] + acc[1]) + (acc[2] + acc[3]);
}

/// Centroids stored for 8-at-a-time distance evaluation: block g holds centroids 8g..8g+7 as
/// dim x 8 floats (lane l = centroid 8g+l); lanes past k are zero and ignored.
struct CentroidBlocks {
    std::size_t k = 0, dim = 0, blocks = 0;
    std::vector<float> v;
    void build(const float* c, std::size_t k_, std::size_t dim_) {
        k = k_;
        dim = dim_;
        blocks = (k + 7) / 8;
        v.assign(blocks * dim * 8, 0.0f);
        for (std::size_t i = 0; i < k; ++i)
            for (std::size_t d = 0; d < dim; ++d) v[(i / 8) * dim * 8 + d * 8 + (i % 8)] = c[i * dim + d];
    }
    /// out[i] = squared distance from x to centroid i, for all i < k (out has room for
    /// blocks*8); each value is summed in dimension order (not the order of km_sqdist).
    void all_distances(const float* x, float* out) const {
        for (std::size_t g = 0; g < blocks; ++g) {
            const float* b = v.data() + g * dim * 8;
            float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
            for (std::size_t d = 0; d < dim; ++d) {
                const float xd = x[d];
                for (int l = 0; l < 8; ++l) {
                    const float t = xd - b[d * 8 + std::size_t(l)];
                    acc[l] += t * t;
                }
            }
            for (int l = 0; l < 8; ++l) out[g * 8 + std::size_t(l)] = acc[l];
        }
    }
};

/// For every centroid a: the other centroids c with |c - a| < radius[a], sorted by that
/// distance (then index), as (distance, index) pairs in list[start[a] .. start[a+1]); and
/// half[a] = half the distance to the nearest other centroid (Hamerly's s). Built in chunks of
/// centroids (through the hook when one is set), concatenated in chunk order.
struct NeighbourLists {
    std::vector<std::size_t> start;
    std::vector<std::pair<double, int>> list;
    std::vector<double> half;
    Status build(const std::vector<float>& c, std::size_t k, std::size_t dim, const CentroidBlocks& cb,
                 const std::vector<double>& radius, const ParallelFor& hook) {
        half.assign(k, std::numeric_limits<double>::infinity());
        std::vector<std::size_t> len(k, 0);
        std::vector<std::vector<std::pair<double, int>>> part(Chunks(k, km_cluster_grain).count());
        Status s = parallel_chunks(hook, k, km_cluster_grain, [&](std::size_t ci, std::size_t a0, std::size_t a1) {
            std::vector<float> scratch(cb.blocks * 8);
            std::vector<std::pair<double, int>>& out = part[ci];
            for (std::size_t a = a0; a < a1; ++a) {
                cb.all_distances(&c[a * dim], scratch.data());
                float best = std::numeric_limits<float>::infinity();
                const double r2 = radius[a] * radius[a];
                const std::size_t first = out.size();
                for (std::size_t j = 0; j < k; ++j) {
                    if (j == a) continue;
                    const float d = scratch[j];
                    if (d < best) best = d;
                    if (double(d) < r2) out.emplace_back(std::sqrt(double(d)), int(j));
                }
                std::sort(out.begin() + std::ptrdiff_t(first), out.end());
                len[a] = out.size() - first;
                half[a] = 0.5 * std::sqrt(double(best));
            }
        });
        if (!s.ok()) return s;
        start.assign(k + 1, 0);
        for (std::size_t a = 0; a < k; ++a) start[a + 1] = start[a] + len[a];
        list.clear();
        list.reserve(start[k]);
        for (const auto& p : part) list.insert(list.end(), p.begin(), p.end());
        return Status();
    }
};

/// The engine of kmeans() over checked arguments (it returns its errors, never raises): the
/// k-means++ seeding (seed_first, draw_seed_row, add_seed), then the Lloyd iterations with
/// Hamerly's bounds (update_means, fill_empty_clusters, move_bounds, build_neighbour_lists,
/// reassign), each a member over the shared state.
class KMeansSolver {
public:
    KMeansSolver(const float* data_in, std::size_t rows, int dim_in, const KMeansOptions& opt_in, const Context& ctx)
        : data(data_in), n(rows), dim(dim_in), D(std::size_t(dim_in)), opt(opt_in), hook(ctx.parallel),
          progress(&ctx.progress), kmax(std::min(std::size_t(opt_in.k), rows)), rng(opt_in.seed),
          nblocks((rows + B - 1) / B) {}

    Expected<KMeans> run() {
        CAMO_DETAIL_CHECK(progress.report("kmeans", 0.0));
        CAMO_DETAIL_CHECK(seed());
        CAMO_DETAIL_CHECK(progress.report("kmeans", 0.0));
        res.k = int(K);
        res.dim = dim;
        res.objective_history.push_back(objective());
        CAMO_DETAIL_CHECK(iterate());
        res.centroids = std::move(cent);
        res.assignment = std::move(assign);
        return std::move(res);
    }

private:
    static constexpr std::size_t B = 64;  // rows per block of the D^2 sampling
    const float* data;
    const std::size_t n;
    const int dim;
    const std::size_t D;
    const KMeansOptions& opt;
    const ParallelFor& hook;
    const ParallelFor no_hook;
    Progress progress;
    const std::size_t kmax;
    KMeans res;

    // ---- k-means++ seeding ----
    // mind[i]: squared distance of row i to its nearest seed assign[i]. A new seed c can only
    // take row i if |c - c_a| < 2 |row - c_a| (triangle inequality), which is checked first.
    // D^2 sampling walks the sums of blocks of 64 rows, then the rows of the chosen block; a
    // block sum is recomputed (in row order) only when a row of the block changed.
    Rng rng;
    std::vector<float> cent;
    std::vector<float> mind;
    std::vector<int> assign;
    const std::size_t nblocks;
    std::vector<double> bsum;
    std::vector<char> dirty;
    std::size_t tested = 0;  // rows whose distance to the newest seed was computed
    std::vector<double> cc4;
    std::size_t K = 1;

    // ---- Lloyd iterations ----
    std::vector<double> lower;  // lower bound on the distance to the second-nearest centroid
    std::vector<double> drift, radius;
    NeighbourLists nb;
    std::vector<std::size_t> count, mstart, members, fill;
    std::vector<float> oldc;
    CentroidBlocks blocks;

    const float* X(std::size_t i) const { return data + i * D; }
    void block_sum(std::size_t b) {
        double s = 0;
        for (std::size_t i = b * B, e = std::min(n, b * B + B); i < e; ++i) s += double(mind[i]);
        bsum[b] = s;
    }
    double objective() const {
        double obj = 0;
        for (std::size_t i = 0; i < n; ++i) obj += double(mind[i]);
        return obj;
    }

    /// The first seed, a uniform draw, and every row's distance to it.
    Status seed_first() {
        cent.reserve(kmax * D);
        mind.resize(n);
        assign.assign(n, 0);
        bsum.assign(nblocks, 0.0);
        dirty.assign(nblocks, 0);
        tested = n;
        const std::size_t first = std::size_t(rng.below(n));
        cent.insert(cent.end(), X(first), X(first) + D);
        return parallel_chunks(hook, n, km_row_grain, [&](std::size_t, std::size_t b0, std::size_t b1) {
            for (std::size_t i = b0; i < b1; ++i) mind[i] = km_sqdist(X(i), X(first), D);
            for (std::size_t b = b0 / B; b * B < b1; ++b) block_sum(b);
        });
    }
    /// D^2 sampling of the next seed row; false when every row coincides with a seed.
    bool draw_seed_row(std::size_t& pick) {
        double total = 0;
        for (double v : bsum) total += v;
        if (!(total > 0)) return false;  // every row coincides with a seed
        const double target = rng.uniform() * total;
        std::size_t blk = nblocks - 1;
        double cum = 0;
        for (std::size_t b = 0; b < nblocks; ++b) {
            if (cum + bsum[b] > target) {
                blk = b;
                break;
            }
            cum += bsum[b];
        }
        pick = n;
        for (std::size_t i = blk * B, e = std::min(n, blk * B + B); i < e; ++i) {
            if (!(mind[i] > 0)) continue;
            pick = i;  // the crossing row, or the last positive one after rounding
            cum += double(mind[i]);
            if (cum > target) break;
        }
        if (pick == n)  // rounding left no weight in the block: the last row with weight
            for (std::size_t i = n; i-- > 0;)
                if (mind[i] > 0) {
                    pick = i;
                    break;
                }
        return true;
    }
    /// Adds row `pick` as seed K: the rows it is nearer to move to it (tested rows only).
    Status add_seed(std::size_t pick) {
        const float* c = X(pick);
        cc4.resize(K);
        // (the margin keeps the proof safe from rounding)
        for (std::size_t j = 0; j < K; ++j) cc4[j] = 0.25 * double(km_sqdist(c, &cent[j * D], D)) * (1.0 - 1e-5);
        cent.insert(cent.end(), c, c + D);
        // Through the hook only when the step is large enough to pay for a hook call (every row
        // and block is updated alike either way).
        const ParallelFor& seed_hook = n + tested * D / 4 >= km_min_parallel_work ? hook : no_hook;
        tested = 0;
        return parallel_reduce(
            seed_hook, n, km_row_grain, tested,
            [&](std::size_t, std::size_t b0, std::size_t b1) {
                std::size_t t = 0;
                for (std::size_t i = b0; i < b1; ++i) {
                    if (!(cc4[std::size_t(assign[i])] < double(mind[i]))) continue;
                    ++t;
                    const float d = km_sqdist(X(i), c, D);
                    if (d < mind[i]) {
                        mind[i] = d;
                        assign[i] = int(K);
                        dirty[i / B] = 1;
                    }
                }
                for (std::size_t b = b0 / B; b * B < b1; ++b)
                    if (dirty[b]) {
                        block_sum(b);
                        dirty[b] = 0;
                    }
                return t;
            },
            [](std::size_t a, std::size_t v) { return a + v; });
    }
    /// How much row `pick` as the next seed would lower the seeding's objective: the sum over
    /// rows of how much nearer it is than their seed (the same test as add_seed's first).
    Status seed_gain(std::size_t pick, double& gain) {
        const float* c = X(pick);
        cc4.resize(K);
        for (std::size_t j = 0; j < K; ++j) cc4[j] = 0.25 * double(km_sqdist(c, &cent[j * D], D)) * (1.0 - 1e-5);
        const ParallelFor& gain_hook = n + tested * D / 4 >= km_min_parallel_work ? hook : no_hook;
        gain = 0;
        return parallel_reduce(
            gain_hook, n, km_row_grain, gain,
            [&](std::size_t, std::size_t b0, std::size_t b1) {
                double g = 0;
                for (std::size_t i = b0; i < b1; ++i) {
                    if (!(cc4[std::size_t(assign[i])] < double(mind[i]))) continue;
                    const float d = km_sqdist(X(i), c, D);
                    if (d < mind[i]) g += double(mind[i]) - double(d);
                }
                return g;
            },
            [](double a, double v) { return a + v; });
    }
    /// The next seed: one D^2 draw, or the best of opt.seed_candidates (greedy k-means++; ties to
    /// the earliest draw). False when every row coincides with a seed.
    Status next_seed(std::size_t& pick, bool& found) {
        found = draw_seed_row(pick);
        if (!found || opt.seed_candidates <= 1) return Status();
        double best = -1;
        std::size_t chosen = pick;
        for (int t = 0; t < opt.seed_candidates; ++t) {
            std::size_t cand = pick;
            if (t > 0 && !draw_seed_row(cand)) break;
            double g = 0;
            CAMO_DETAIL_CHECK(seed_gain(cand, g));
            if (g > best) {
                best = g;
                chosen = cand;
            }
        }
        pick = chosen;
        return Status();
    }
    Status seed() {
        // Row chunks are whole blocks (km_row_grain is a multiple of B), so a chunk owns its blocks.
        static_assert(km_row_grain % 64 == 0, "row chunks must be whole blocks");
        CAMO_DETAIL_CHECK(seed_first());
        while (K < kmax) {
            std::size_t pick = n;
            bool found = false;
            CAMO_DETAIL_CHECK(next_seed(pick, found));
            if (!found) break;
            CAMO_DETAIL_CHECK(add_seed(pick));
            ++K;
        }
        return Status();
    }

    // ---- Lloyd iterations with Hamerly's bounds ----
    Status own_distances() {
        return parallel_chunks(hook, n, km_row_grain, [&](std::size_t, std::size_t b0, std::size_t b1) {
            for (std::size_t i = b0; i < b1; ++i) mind[i] = km_sqdist(X(i), &cent[std::size_t(assign[i]) * D], D);
        });
    }
    // mean update: the members of each cluster in row order (a counting sort), then each
    // cluster's sums in that order, so every sum is formed as by one pass over the rows
    Status update_means() {
        std::fill(count.begin(), count.end(), std::size_t(0));
        for (std::size_t i = 0; i < n; ++i) ++count[std::size_t(assign[i])];
        for (std::size_t j = 0; j < K; ++j) mstart[j + 1] = mstart[j] + count[j];
        std::copy(mstart.begin(), mstart.end() - 1, fill.begin());
        for (std::size_t i = 0; i < n; ++i) members[fill[std::size_t(assign[i])]++] = i;
        oldc = cent;
        return parallel_chunks(hook, K, km_cluster_grain, [&](std::size_t, std::size_t j0, std::size_t j1) {
            std::vector<double> sum(D);
            for (std::size_t j = j0; j < j1; ++j) {
                if (count[j] == 0) continue;
                std::fill(sum.begin(), sum.end(), 0.0);
                for (std::size_t m = mstart[j]; m < mstart[j + 1]; ++m) {
                    const float* x = X(members[m]);
                    for (std::size_t d = 0; d < D; ++d) sum[d] += double(x[d]);
                }
                const double cnt = double(count[j]);
                for (std::size_t d = 0; d < D; ++d) cent[j * D + d] = static_cast<float>(sum[d] / cnt);
            }
        });
    }
    // own distances after the update; empty clusters take the farthest rows
    Status fill_empty_clusters(bool& relocated) {
        relocated = false;
        CAMO_DETAIL_CHECK(own_distances());
        for (std::size_t j = 0; j < K; ++j) {
            if (count[j] != 0) continue;
            std::size_t far = 0;
            for (std::size_t i = 1; i < n; ++i)
                if (mind[i] > mind[far]) far = i;
            if (!(mind[far] > 0)) break;  // cannot happen while K <= distinct rows
            std::copy(X(far), X(far) + D, &cent[j * D]);
            // the moved centroid has no members yet: the objective of the assignment is unchanged;
            // mark the rows it now covers so the next empty cluster picks a different row
            for (std::size_t i = 0; i < n; ++i) {
                const float d = km_sqdist(X(i), &cent[j * D], D);
                if (d < mind[i]) mind[i] = d;
            }
            relocated = true;
        }
        if (relocated) CAMO_DETAIL_CHECK(own_distances());
        return Status();
    }
    // bounds follow the centroid motion
    void move_bounds(bool relocated) {
        double max1 = 0, max2 = 0;
        std::size_t arg1 = 0;
        for (std::size_t j = 0; j < K; ++j) {
            drift[j] = std::sqrt(double(km_sqdist(&cent[j * D], &oldc[j * D], D)));
            if (drift[j] > max1) {
                max2 = max1;
                max1 = drift[j];
                arg1 = j;
            } else if (drift[j] > max2) {
                max2 = drift[j];
            }
        }
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t a = std::size_t(assign[i]);
            lower[i] -= (a == arg1 ? max2 : max1);
            if (relocated) lower[i] = 0;
        }
    }
    // neighbour lists: a row of cluster a can only be nearer to a centroid c with
    // |c - a| < 2 |row - a|, so radius 2 * (largest member distance) covers every member
    Status build_neighbour_lists() {
        std::fill(radius.begin(), radius.end(), 0.0);
        for (std::size_t i = 0; i < n; ++i) {
            double& r = radius[std::size_t(assign[i])];
            r = std::max(r, 2.0 * std::sqrt(double(mind[i])) * (1.0 + 1e-5) + 1e-30);
        }
        blocks.build(cent.data(), K, D);
        return nb.build(cent, K, D, blocks, radius, hook);
    }
    /// Row i's nearest centroid (assign, mind) and its new lower bound; true if it changed.
    bool reassign_row(std::size_t i, std::vector<float>& scratch) {
        const std::size_t a = std::size_t(assign[i]);
        const double u = std::sqrt(double(mind[i]));
        const double m = std::max(nb.half[a], lower[i]);
        // the relative margins keep the proofs safe from the float rounding of the distances
        if (u < m * (1.0 - 1e-5)) return false;
        float b1 = mind[i];
        std::size_t arg = a;
        float b2 = std::numeric_limits<float>::infinity();  // squared distance to the second nearest
        bool complete = false;
        const float* x = X(i);
        if (4 * (nb.start[a + 1] - nb.start[a]) >= K) {
            // a long list: comparing with all centroids, 8 at a time, is faster
            blocks.all_distances(x, scratch.data());
            b1 = std::numeric_limits<float>::infinity();
            for (std::size_t c = 0; c < K; ++c) {
                const float d = scratch[c];
                if (d < b1) {
                    b2 = b1;
                    b1 = d;
                    arg = c;
                } else if (d < b2) {
                    b2 = d;
                }
            }
            assign[i] = int(arg);
            mind[i] = b1;
            lower[i] = K > 1 ? std::sqrt(double(b2)) : std::numeric_limits<double>::infinity();
            return arg != a;
        }
        for (std::size_t e = nb.start[a];; ++e) {
            if (e == nb.start[a + 1]) {
                complete = true;
                break;
            }
            // no later centroid can be nearer than the second nearest so far once
            // |c - a| - u >= sqrt(b2) (a margin keeps it safe from rounding)
            const double gap = (nb.list[e].first - u) * (1.0 - 1e-5);
            if (gap > 0 && gap * gap >= double(b2)) break;
            const std::size_t c = std::size_t(nb.list[e].second);
            const float d = km_sqdist(x, &cent[c * D], D);
            if (d < b1 || (d == b1 && c < arg)) {
                b2 = b1;
                b1 = d;
                arg = c;
            } else if (d < b2) {
                b2 = d;
            }
        }
        double second = std::sqrt(double(b2));
        // centroids outside the list are at least radius - u away
        if (complete) second = std::min(second, (radius[a] - u) * (1.0 - 1e-5));
        assign[i] = int(arg);
        mind[i] = b1;
        lower[i] = K > 1 ? second : std::numeric_limits<double>::infinity();
        return arg != a;
    }
    // assignment: rows are independent; the changes are counted per chunk and the objective
    // is summed afterwards in row order
    Status reassign(std::size_t& changed) {
        changed = 0;
        return parallel_reduce(
            hook, n, km_row_grain, changed,
            [&](std::size_t, std::size_t i0, std::size_t i1) {
                std::size_t ch = 0;
                std::vector<float> scratch(blocks.blocks * 8);
                for (std::size_t i = i0; i < i1; ++i)
                    if (reassign_row(i, scratch)) ++ch;
                return ch;
            },
            [](std::size_t acc, std::size_t v) { return acc + v; });
    }
    Status iterate() {
        lower.assign(n, 0.0);
        drift.resize(K);
        radius.resize(K);
        count.resize(K);
        mstart.assign(K + 1, 0);
        members.resize(n);
        fill.resize(K);
        for (int it = 1; it <= opt.max_iterations; ++it) {
            CAMO_DETAIL_CHECK(update_means());
            bool relocated = false;
            CAMO_DETAIL_CHECK(fill_empty_clusters(relocated));
            move_bounds(relocated);
            CAMO_DETAIL_CHECK(build_neighbour_lists());
            std::size_t changed = 0;
            CAMO_DETAIL_CHECK(reassign(changed));
            const double obj = objective();
            const double prev = res.objective_history.back();
            res.objective_history.push_back(obj);
            res.iterations = it;
            CAMO_DETAIL_CHECK(progress.report("kmeans", double(it) / double(opt.max_iterations)));
            if (changed == 0 || prev - obj <= opt.tolerance * prev) break;
        }
        return Status();
    }
};

/// The engine of kmeans(): checks its arguments and returns its error (never raises).
inline Expected<KMeans> kmeans_impl(const float* data, std::size_t rows, int dim, const KMeansOptions& opt,
                                    const Context& ctx) {
    if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
    if (data == nullptr)
        return detail::error(Errc::invalid_argument, "data = null is not allowed: ", rows, " rows were announced");
    if (dim < 1) return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be at least 1");
    if (rows > std::size_t(std::numeric_limits<int>::max()))
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " is too large: at most 2^31-1 rows");
    CAMO_DETAIL_CHECK(check(opt));
    const std::size_t D = std::size_t(dim);
    if (rows > std::numeric_limits<std::size_t>::max() / D / 8)
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
    for (std::size_t i = 0; i < rows * D; ++i)
        if (!std::isfinite(data[i]))
            return detail::error(Errc::invalid_argument, "data[", i, "] = ", data[i],
                                 " is not allowed: every value must be finite");
    return KMeansSolver(data, rows, dim, opt, ctx).run();
}

/// Clusters `rows` row vectors of `dim` floats (row-major) into at most options.k clusters.
/// Seeding is k-means++ (D^2 sampling with detail::Rng); then up to max_iterations Lloyd
/// iterations (mean update, reassignment), stopping early when no row changes cluster or the
/// objective falls by less than `tolerance` of its value. The objective never rises from one
/// entry of objective_history to the next (up to float rounding of the centroids).
/// ctx.progress (optional) is called once per iteration and can cancel; ctx.parallel runs the
/// row loops (the same bytes with or without it).
inline Expected<KMeans> kmeans(const float* data, std::size_t rows, int dim, const KMeansOptions& opt,
                               const Context& ctx = {}) {
    return detail::raise(detail::kmeans_impl(data, rows, dim, opt, ctx));
}

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_KMEANS_HPP
