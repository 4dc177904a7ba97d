#include "camo_test.hpp"
#include "hooks.hpp"

#include <algorithm>
#include <atomic>
#include <functional>
#include <limits>
#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_nnsearch {

namespace {

using Match = camo::detail::SearchIndex::Match;

double wdist(const float* x, const float* q, const float* w, int dim) {
    double s = 0;
    for (int d = 0; d < dim; ++d) {
        const double wd = w ? double(w[d]) : 1.0;
        if (!(wd > 0)) continue;
        const double t = double(x[d]) - double(q[d]);
        s += wd * t * t;
    }
    return s;
}

// Brute force: all (distance, index) pairs sorted, in double.
std::vector<std::pair<double, std::size_t>> brute(const std::vector<float>& data, int dim, const float* q, const float* w,
                                                  const float* bias) {
    const std::size_t rows = data.size() / std::size_t(dim);
    std::vector<std::pair<double, std::size_t>> all;
    for (std::size_t i = 0; i < rows; ++i) {
        if (bias && bias[i] == std::numeric_limits<float>::infinity()) continue;
        all.emplace_back(wdist(&data[i * std::size_t(dim)], q, w, dim) + (bias ? double(bias[i]) : 0.0), i);
    }
    std::sort(all.begin(), all.end());
    return all;
}

// A database like patch vectors: a mixture of components, each a centre plus a few strong
// directions (low intrinsic dimension) plus weak isotropic noise. Queries are fresh draws.
struct Mixture {
    int dim, comps, intrinsic;
    std::vector<float> centre, dirs;
    Mixture(int d, int c, int in, camo::detail::Rng& rng) : dim(d), comps(c), intrinsic(in) {
        centre.resize(std::size_t(c * d));
        dirs.resize(std::size_t(c * in * d));
        for (auto& v : centre) v = static_cast<float>(rng.normal() * 3.0);
        for (int k = 0; k < c; ++k)
            for (int a = 0; a < in; ++a)
                for (int j = 0; j < d; ++j)
                    dirs[std::size_t((k * in + a) * d + j)] = static_cast<float>(rng.normal() * 1.5 / (1 + a));
    }
    std::vector<float> draw(std::size_t n, camo::detail::Rng& rng, double noise) const {
        std::vector<float> out(n * std::size_t(dim));
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t k = std::size_t(rng.below(std::uint64_t(comps)));
            float* o = &out[i * std::size_t(dim)];
            for (int j = 0; j < dim; ++j) o[j] = centre[k * std::size_t(dim) + std::size_t(j)] + static_cast<float>(noise * rng.normal());
            for (int a = 0; a < intrinsic; ++a) {
                const float z = static_cast<float>(rng.normal());
                for (int j = 0; j < dim; ++j) o[j] += z * dirs[(k * std::size_t(intrinsic) + std::size_t(a)) * std::size_t(dim) + std::size_t(j)];
            }
        }
        return out;
    }
};

// Patch vectors like the synthesis stage's: 7x7 windows of a segment map (flat levels of a smooth
// field) and of a texture (the smooth field, oscillations whose strength varies, noise), 98 values.
// Queries come from the same image with fresh texture noise, at every `step` pixels.
struct PatchImage {
    int w;
    std::vector<float> seg, tex;
    PatchImage(int size, camo::detail::Rng& rng) : w(size) {
        struct Wave {
            double fx, fy, ph, amp;
        };
        std::vector<Wave> coarse, fine;
        for (int i = 0; i < 6; ++i)
            coarse.push_back({rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0, 6.28), rng.uniform(0.5, 1.0)});
        for (int i = 0; i < 8; ++i)
            fine.push_back({rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(0, 6.28), rng.uniform(0.1, 0.4)});
        seg.resize(std::size_t(size * size));
        tex.resize(seg.size());
        for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x) {
                double c = 0, f = 0;
                for (const Wave& v : coarse) c += v.amp * std::sin(v.fx * x + v.fy * y + v.ph);
                for (const Wave& v : fine) f += v.amp * std::sin(v.fx * x + v.fy * y + v.ph);
                seg[std::size_t(y * size + x)] = static_cast<float>(std::floor(c * 1.5) / 1.5);
                tex[std::size_t(y * size + x)] = static_cast<float>(0.6 * c + f * (1 + 0.5 * std::sin(c * 3)));
            }
    }
    std::vector<float> patches(int step, double noise, camo::detail::Rng& rng, std::size_t& n) const {
        std::vector<float> out;
        n = 0;
        for (int y = 0; y + 7 <= w; y += step)
            for (int x = 0; x + 7 <= w; x += step) {
                for (int k = 0; k < 49; ++k) out.push_back(seg[std::size_t((y + k / 7) * w + x + k % 7)]);
                for (int k = 0; k < 49; ++k)
                    out.push_back(tex[std::size_t((y + k / 7) * w + x + k % 7)] + static_cast<float>(noise * rng.normal()));
                ++n;
            }
        return out;
    }
};

// Accelerated vs exact on `nq` queries under full weights and under 2 zero-weight patterns:
// >= 90% of the queries get the nearest distance, the mean distance is within 5% of the exact one.
void compare_modes(const camo::detail::SearchIndex& acc, const std::vector<float>& data, std::size_t rows, int dim,
                   const std::vector<float>& queries, std::size_t nq) {
    camo::detail::SearchIndexOptions eo;
    eo.mode = camo::SearchMode::exact;
    const camo::detail::SearchIndex ex = camo::detail::SearchIndex::build(data, rows, dim, eo);
    camo::detail::Rng wr(5);
    std::vector<float> w(static_cast<std::size_t>(dim));
    for (int pattern = 0; pattern < 3; ++pattern) {
        std::size_t hits = 0;
        double sum_exact = 0, sum_acc = 0;
        for (std::size_t t = 0; t < nq; ++t) {
            std::fill(w.begin(), w.end(), 1.0f);
            if (pattern == 1)  // a random half of the dimensions unknown (weight 0)
                for (int z = 0; z < dim / 2;) {
                    const std::size_t d = std::size_t(wr.below(std::uint64_t(dim)));
                    if (w[d] != 0.0f) {
                        w[d] = 0.0f;
                        ++z;
                    }
                }
            if (pattern == 2)  // the second half (the texture of a patch) half known: 4 of 7 columns unknown
                for (int d = dim / 2; d < dim; ++d)
                    if ((d - dim / 2) % 7 < 4) w[std::size_t(d)] = 0.0f;
            const float* q = &queries[t * std::size_t(dim)];
            const Match e = ex.nearest(q, w.data());
            const Match a = acc.nearest(q, w.data());
            REQUIRE(a.index < rows);
            // the accelerated answer is a real row at the distance it reports, never better than exact
            CHECK(std::fabs(wdist(&data[a.index * std::size_t(dim)], q, w.data(), dim) - double(a.distance)) <
                  1e-4 * (1 + double(a.distance)));
            CHECK(a.distance >= e.distance);
            hits += a.distance == e.distance;  // the nearest distance found (an equally near row counts)
            sum_exact += double(e.distance);
            sum_acc += double(a.distance);
        }
        MESSAGE("pattern " << pattern << ": " << acc.clusters() << " clusters, " << acc.pca().components
                           << " components; hits " << hits << "/" << nq << ", distance ratio " << sum_acc / sum_exact);
        CHECK(double(hits) >= 0.9 * double(nq));
        CHECK(sum_acc <= 1.05 * sum_exact);
    }
}

void check_same_as_brute(const camo::detail::SearchIndex& ix, const std::vector<float>& data, int dim, const float* q,
                         const float* w, const float* bias) {
    const auto all = brute(data, dim, q, w, bias);
    const Match m = ix.nearest(q, w, bias);
    if (all.empty()) {
        CHECK(m.index == camo::detail::SearchIndex::npos);
        return;
    }
    REQUIRE(m.index != camo::detail::SearchIndex::npos);
    const double best = all[0].first;
    const double tol = 1e-5 * (1 + std::fabs(best));
    CHECK(std::fabs(double(m.distance) - best) < tol);
    // the same row unless the runner-up is within rounding of the best
    if (all.size() < 2 || all[1].first - best > tol) CHECK(m.index == all[0].second);
    const double own = wdist(&data[m.index * std::size_t(dim)], q, w, dim) + (bias ? double(bias[m.index]) : 0.0);
    CHECK(std::fabs(own - best) < tol);
    // k nearest: the same distances in order
    const auto ks = ix.nearest_k(q, w, 5, bias);
    REQUIRE(ks.size() == std::min<std::size_t>(5, all.size()));
    for (std::size_t r = 0; r < ks.size(); ++r) {
        CHECK(std::fabs(double(ks[r].distance) - all[r].first) < tol);
        if (r > 0) CHECK(ks[r - 1].distance <= ks[r].distance);
    }
}

}  // namespace

TEST_CASE("nnsearch exact: equals brute force for every weighting, bias and row filter") {
    camo::detail::Rng rng(41);
    for (int dim : {1, 7, 8, 37}) {
        const std::size_t rows = 1500;
        std::vector<float> data(rows * std::size_t(dim));
        for (auto& v : data) v = static_cast<float>(rng.uniform(-1, 1));
        camo::detail::SearchIndexOptions o;
        o.mode = camo::SearchMode::exact;
        const camo::detail::SearchIndex ix = camo::detail::SearchIndex::build(data, rows, dim, o);
        REQUIRE(ix.rows() == rows);
        REQUIRE(ix.dim() == dim);
        CHECK(ix.clusters() == 0);
        for (std::size_t i = 0; i < rows; i += 97)
            for (int d = 0; d < dim; ++d) CHECK(ix.row(i)[d] == data[i * std::size_t(dim) + std::size_t(d)]);
        std::vector<float> q(static_cast<std::size_t>(dim)), w(static_cast<std::size_t>(dim)), bias(rows);
        for (int t = 0; t < 40; ++t) {
            for (auto& v : q) v = static_cast<float>(rng.uniform(-1.2, 1.2));
            const int mode = t % 5;
            for (int d = 0; d < dim; ++d) {
                float wd = 1.0f;
                if (mode == 1) wd = static_cast<float>(rng.uniform(0.1, 3.0));
                if (mode >= 2) wd = rng.below(2) ? 1.0f : 0.0f;
                w[std::size_t(d)] = wd;
                if (wd == 0 && mode == 3) q[std::size_t(d)] = NAN;  // unknown values are ignored
            }
            const float* wp = mode == 4 ? nullptr : w.data();
            if (mode == 4) std::fill(w.begin(), w.end(), 1.0f);
            check_same_as_brute(ix, data, dim, q.data(), wp, nullptr);
            // a bias preferring some rows and excluding others
            for (std::size_t i = 0; i < rows; ++i) {
                const auto u = rng.below(10);
                bias[i] = u == 0 ? std::numeric_limits<float>::infinity() : (u == 1 ? -0.05f : 0.0f);
            }
            check_same_as_brute(ix, data, dim, q.data(), wp, bias.data());
            const float dd = ix.distance(17, q.data(), wp);
            CHECK(std::fabs(double(dd) - wdist(&data[17 * std::size_t(dim)], q.data(), wp, dim)) <
                  1e-5 * (1 + double(dd)));
        }
        // everything excluded: no match
        std::fill(bias.begin(), bias.end(), std::numeric_limits<float>::infinity());
        const Match none = ix.nearest(q.data(), nullptr, bias.data());
        CHECK(none.index == camo::detail::SearchIndex::npos);
        CHECK(ix.nearest_k(q.data(), nullptr, 3, bias.data()).empty());
    }
}

TEST_CASE("nnsearch exact: ties go to the lower row index, k-nearest ordering") {
    // rows 0..9 hold 5 distinct values twice each
    std::vector<float> data;
    for (int i = 0; i < 10; ++i) {
        data.push_back(float(i % 5));
        data.push_back(0.0f);
    }
    camo::detail::SearchIndexOptions o;
    o.mode = camo::SearchMode::exact;
    const camo::detail::SearchIndex ix = camo::detail::SearchIndex::build(data, 10, 2, o);
    const float q[] = {2.0f, 0.0f};
    const Match m = ix.nearest(q);
    CHECK(m.index == 2);
    CHECK(m.distance == 0.0f);
    const auto k = ix.nearest_k(q, nullptr, 4);
    REQUIRE(k.size() == 4);
    CHECK(k[0].index == 2);
    CHECK(k[1].index == 7);
    CHECK(k[2].index == 1);  // distance 1: rows 1, 3, 6, 8
    CHECK(k[3].index == 3);
    CHECK(ix.nearest_k(q, nullptr, 0).empty());
    CHECK(ix.nearest_k(q, nullptr, 50).size() == 10);
}

TEST_CASE("nnsearch accelerated: >= 90% exact hits and mean distance within 5% (mixture, 20000 x 98)") {
    camo::detail::Rng rng(42);
    const int dim = 98;
    const std::size_t rows = 20000, nq = 100;
    const Mixture mix(dim, 40, 6, rng);
    const auto data = mix.draw(rows, rng, 0.3);
    const auto queries = mix.draw(nq, rng, 0.3);
    camo::detail::SearchIndexOptions o;
    const camo::detail::SearchIndex acc = camo::detail::SearchIndex::build(data, rows, dim, o);
    REQUIRE(acc.clusters() > 100);
    CHECK(acc.clusters() <= int(rows / 32));
    std::size_t total = 0;
    for (int c = 0; c < acc.clusters(); ++c) {
        CHECK(acc.cluster_size(c) > 0);
        total += acc.cluster_size(c);
    }
    CHECK(total == rows);
    for (std::size_t i = 0; i < rows; i += 501) {
        for (int d = 0; d < dim; ++d) CHECK(acc.row(i)[d] == data[i * std::size_t(dim) + std::size_t(d)]);
        const int c = acc.cluster_of(i);
        REQUIRE(c >= 0);
        REQUIRE(c < acc.clusters());
    }
    compare_modes(acc, data, rows, dim, queries, nq);
}

TEST_CASE("nnsearch accelerated: >= 90% exact hits and mean distance within 5% (image patches, 19600 x 98)") {
    camo::detail::Rng rng(44);
    const PatchImage img(146, rng);
    std::size_t rows = 0, nq = 0;
    const auto data = img.patches(1, 0.15, rng, rows);
    const auto queries = img.patches(14, 0.15, rng, nq);
    REQUIRE(rows == 19600);
    const camo::detail::SearchIndex acc = camo::detail::SearchIndex::build(data, rows, 98);
    compare_modes(acc, data, rows, 98, queries, nq);
}

TEST_CASE("nnsearch accelerated: bias, exclusion, k-nearest, small databases, determinism") {
    camo::detail::Rng rng(43);
    const int dim = 20;
    const std::size_t rows = 3000;
    const Mixture mix(dim, 10, 3, rng);
    const auto data = mix.draw(rows, rng, 0.2);
    camo::detail::SearchIndexOptions o;
    o.clusters = 60;
    o.probe_clusters = 3;
    const camo::detail::SearchIndex acc = camo::detail::SearchIndex::build(data, rows, dim, o);
    REQUIRE(acc.clusters() > 3);
    const camo::detail::SearchIndex again = camo::detail::SearchIndex::build(data, rows, dim, o);
    REQUIRE(again.clusters() == acc.clusters());
    for (int c = 0; c < acc.clusters(); ++c) CHECK(again.cluster_size(c) == acc.cluster_size(c));
    const auto q = mix.draw(1, rng, 0.2);
    const Match m = acc.nearest(q.data());
    const Match m2 = again.nearest(q.data());
    CHECK(m.index == m2.index);
    CHECK(m.distance == m2.distance);

    // excluding every row of the probed clusters still finds a row, in a further cluster
    std::vector<float> bias(rows, std::numeric_limits<float>::infinity());
    bias[rows - 1] = 0.0f;
    Match only = acc.nearest(q.data(), nullptr, bias.data());
    CHECK(only.index == rows - 1);
    CHECK(std::fabs(double(only.distance) - wdist(&data[(rows - 1) * std::size_t(dim)], q.data(), nullptr, dim)) <
          1e-4 * (1 + double(only.distance)));
    bias[rows - 1] = std::numeric_limits<float>::infinity();
    CHECK(acc.nearest(q.data(), nullptr, bias.data()).index == camo::detail::SearchIndex::npos);
    // a strongly negative bias wins inside the probed clusters
    std::fill(bias.begin(), bias.end(), 0.0f);
    const auto k = acc.nearest_k(q.data(), nullptr, 4);
    REQUIRE(k.size() == 4);
    for (std::size_t r = 1; r < k.size(); ++r) CHECK(k[r - 1].distance <= k[r].distance);
    CHECK(k[0].index == m.index);
    bias[k[3].index] = -1e6f;
    CHECK(acc.nearest(q.data(), nullptr, bias.data()).index == k[3].index);
    // asking for more rows than the probed clusters hold continues to further clusters
    const auto many = acc.nearest_k(q.data(), nullptr, int(rows));
    CHECK(many.size() == rows);

    // a database smaller than min_cluster_rows is one cluster: accelerated == exact
    const std::size_t tiny = 20;
    std::vector<float> small(data.begin(), data.begin() + std::ptrdiff_t(tiny * std::size_t(dim)));
    const camo::detail::SearchIndex one = camo::detail::SearchIndex::build(small, tiny, dim, o);
    CHECK(one.clusters() == 1);
    check_same_as_brute(one, small, dim, q.data(), nullptr, nullptr);
}

TEST_CASE("nnsearch: bad input is reported") {
    std::vector<float> data(40, 1.0f);
    camo::detail::SearchIndexOptions o;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 0, 4, o), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 0, o), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 11, 4, o), camo::Errc::size_mismatch);
    o.clusters = 0;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    o = camo::detail::SearchIndexOptions();
    o.probe_clusters = 0;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    o = camo::detail::SearchIndexOptions();
    o.pca_energy = 0;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    o = camo::detail::SearchIndexOptions();
    o.kmeans_iterations = -2;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    o = camo::detail::SearchIndexOptions();
    o.min_cluster_rows = 0;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    o = camo::detail::SearchIndexOptions();
    data[3] = NAN;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), camo::Errc::invalid_argument);
    const camo::detail::SearchIndex empty;
    CHECK(empty.rows() == 0);
    const float q[4] = {0, 0, 0, 0};
    CHECK(empty.nearest(q).index == camo::detail::SearchIndex::npos);
}

TEST_CASE("nnsearch: the same results with a threaded parallel hook (exact scan, accelerated build)") {
    std::atomic<int> calls{0};
    const camo::ParallelFor hook = camo_test::thread_hook(3, &calls);
    camo::detail::Rng rng(77);
    const int dim = 21;
    const std::size_t rows = 9000;  // three chunks of the exact scan, nine of the projection
    const Mixture mix(dim, 12, 3, rng);
    std::vector<float> data = mix.draw(rows, rng, 0.3);
    for (std::size_t i = 0; i < data.size(); i += 7) data[i] = std::round(data[i]);  // ties
    for (const camo::SearchMode mode : {camo::SearchMode::exact, camo::SearchMode::accelerated}) {
        camo::detail::SearchIndexOptions o;
        o.mode = mode;
        o.clusters = 50;
        o.probe_clusters = 4;
        const camo::detail::SearchIndex serial = camo::detail::SearchIndex::build(data, rows, dim, o);
        const int before = calls.load();
        const camo::detail::SearchIndex par = camo::detail::SearchIndex::build(data, rows, dim, o, camo_test::with_parallel(hook));
        if (mode == camo::SearchMode::accelerated) {
            CHECK(calls.load() >= before + 2);  // projection and cluster boxes
            REQUIRE(par.clusters() == serial.clusters());
            for (std::size_t i = 0; i < rows; ++i) CHECK(par.cluster_of(i) == serial.cluster_of(i));
        }
        std::vector<float> bias(rows, 0.0f);
        for (std::size_t i = 0; i < rows; i += 5) bias[i] = float(rng.below(3)) - 1.0f;
        for (std::size_t i = 3; i < rows; i += 11) bias[i] = std::numeric_limits<float>::infinity();
        const int before_queries = calls.load();
        for (int t = 0; t < 30; ++t) {
            const auto q = mix.draw(1, rng, 0.3);
            std::vector<float> w(static_cast<std::size_t>(dim));
            for (auto& v : w) v = rng.below(4) ? float(rng.uniform()) : 0.0f;
            const Match a = serial.nearest(q.data(), w.data(), t % 2 ? bias.data() : nullptr);
            const Match b = par.nearest(q.data(), w.data(), t % 2 ? bias.data() : nullptr);
            CHECK(a.index == b.index);
            CHECK(a.distance == b.distance);
            const auto ka = serial.nearest_k(q.data(), w.data(), 1 + t % 7, bias.data());
            const auto kb = par.nearest_k(q.data(), w.data(), 1 + t % 7, bias.data());
            REQUIRE(ka.size() == kb.size());
            for (std::size_t k = 0; k < ka.size(); ++k) {
                CHECK(ka[k].index == kb[k].index);
                CHECK(ka[k].distance == kb[k].distance);
            }
            if (mode == camo::SearchMode::exact) check_same_as_brute(par, data, dim, q.data(), w.data(), bias.data());
        }
        if (mode == camo::SearchMode::exact) CHECK(calls.load() >= before_queries + 60);  // every query went through it
    }
}

TEST_CASE("nnsearch accelerated: the probed clusters are those of smallest rank key (recomputed in double)") {
    // Integer data and queries, weights 1 and 0 (exact sums in float and double, so no near-ties
    // are decided by rounding): with probe_clusters = 1 the answer is the nearest row of the
    // cluster of smallest key lb + mean distance / 8, ties to the lower cluster.
    camo::detail::Rng rng(5);
    const int dim = 19;
    const std::size_t rows = 4000;
    std::vector<float> data(rows * std::size_t(dim));
    for (std::size_t i = 0; i < rows; ++i) {
        const int centre = int(rng.below(9)) * 8;
        for (int d = 0; d < dim; ++d) data[i * std::size_t(dim) + std::size_t(d)] = float(centre + int(rng.below(5)));
    }
    camo::detail::SearchIndexOptions o;
    o.clusters = 40;
    o.probe_clusters = 1;
    const camo::detail::SearchIndex ix = camo::detail::SearchIndex::build(data, rows, dim, o);
    const int K = ix.clusters();
    REQUIRE(K > 4);
    // boxes from the rows of each cluster; means as stored (the index's own floats)
    std::vector<double> lo(std::size_t(K * dim), 1e30), hi(std::size_t(K * dim), -1e30);
    for (std::size_t i = 0; i < rows; ++i) {
        const int c = ix.cluster_of(i);
        for (int d = 0; d < dim; ++d) {
            const double v = data[i * std::size_t(dim) + std::size_t(d)];
            lo[std::size_t(c * dim + d)] = std::min(lo[std::size_t(c * dim + d)], v);
            hi[std::size_t(c * dim + d)] = std::max(hi[std::size_t(c * dim + d)], v);
        }
    }
    int checked = 0;
    for (int t = 0; t < 120; ++t) {
        std::vector<float> q(static_cast<std::size_t>(dim)), w(static_cast<std::size_t>(dim));
        for (int d = 0; d < dim; ++d) {
            q[std::size_t(d)] = float(int(rng.below(70)));
            w[std::size_t(d)] = rng.below(3) ? 1.0f : 0.0f;
        }
        // keys in double: lb exact (integers), the mean term close to the float one
        std::vector<std::pair<double, int>> key;
        for (int c = 0; c < K; ++c) {
            double lb = 0, mt = 0;
            for (int d = 0; d < dim; ++d) {
                if (w[std::size_t(d)] == 0) continue;
                const double qd = q[std::size_t(d)];
                const double out = std::max({0.0, lo[std::size_t(c * dim + d)] - qd, qd - hi[std::size_t(c * dim + d)]});
                const double m = double(ix.cluster_mean(c)[d]) - qd;
                lb += out * out;
                mt += m * m;
            }
            key.push_back({lb + mt / 8, c});
        }
        std::sort(key.begin(), key.end());
        if (key[1].first - key[0].first < 1e-3 * (1 + key[0].first)) continue;  // too close to call
        const int best = key[0].second;
        double want = 1e300;
        for (std::size_t i = 0; i < rows; ++i)
            if (ix.cluster_of(i) == best) want = std::min(want, wdist(&data[i * std::size_t(dim)], q.data(), w.data(), dim));
        const Match m = ix.nearest(q.data(), w.data());
        REQUIRE(m.index < rows);
        CHECK(ix.cluster_of(m.index) == best);
        CHECK(double(m.distance) == want);
        ++checked;
    }
    CHECK(checked >= 50);
}

TEST_CASE("nnsearch: the two-level shares sum to want whenever the non-empty groups are at most want (brute force)") {
    std::size_t combos = 0, over = 0;
    // one (sizes, want) case against the rules of nn_group_shares
    auto check_case = [&](const std::vector<std::size_t>& sizes, std::size_t want) {
        std::vector<std::size_t> first(1, 0);
        std::size_t nonempty = 0;
        for (std::size_t v : sizes) {
            first.push_back(first.back() + v);
            nonempty += v > 0;
        }
        const std::size_t rows = first.back();
        if (rows == 0) return;
        ++combos;
        const std::vector<std::size_t> share = camo::detail::nn_group_shares(first, want, rows);
        REQUIRE(share.size() == sizes.size());
        std::size_t sum = 0;
        bool ok = true;
        for (std::size_t t = 0; t < sizes.size(); ++t) {
            sum += share[t];
            const unsigned long long q = static_cast<unsigned long long>(want) * sizes[t];
            const std::size_t ceil_share = std::size_t((q + rows - 1) / rows);
            if (sizes[t] == 0 && share[t] != 0) ok = false;                   // an empty group gets nothing
            if (sizes[t] > 0 && share[t] < 1) ok = false;                     // a non-empty one at least 1
            if (share[t] > std::max<std::size_t>(1, ceil_share)) ok = false;  // never above its rounded-up share
            if (want <= rows && share[t] > sizes[t]) ok = false;              // never more clusters than rows
        }
        if (nonempty <= want) {
            if (sum != want) ok = false;
        } else {
            ++over;  // one each: more than want (the caller never asks for this)
            if (sum != nonempty) ok = false;
        }
        if (!ok) {
            std::string text;
            for (std::size_t v : sizes) text += std::to_string(v) + " ";
            FAIL_CHECK("sizes " << text << "want " << want << ": sum " << sum);
        }
    };
    // every size vector of up to 4 groups of 0..5 rows, want 0..30
    for (std::size_t g = 1; g <= 4; ++g) {
        std::vector<std::size_t> sizes(g, 0);
        for (;;) {
            for (std::size_t want = 0; want <= 30; ++want) check_case(sizes, want);
            std::size_t k = 0;
            while (k < g && ++sizes[k] == 6) sizes[k++] = 0;
            if (k == g) break;
        }
    }
    // random larger ones: up to 70 groups, skewed sizes, want up to 5000
    camo::detail::Rng rng(77);
    for (int it = 0; it < 3000; ++it) {
        std::vector<std::size_t> sizes(1 + std::size_t(rng.below(70)));
        for (auto& v : sizes) v = std::size_t(rng.below(4)) == 0 ? 0 : (std::size_t(rng.below(8)) == 0 ? std::size_t(rng.below(20000)) : std::size_t(rng.below(50)));
        check_case(sizes, std::size_t(rng.below(5001)));
    }
    // the caller's case: at most round(sqrt(want)) groups for want > 64
    for (std::size_t want = 65; want <= 2000; want += 7) {
        const std::size_t top = std::size_t(std::lround(std::sqrt(double(want))));
        CHECK(top < want);
        std::vector<std::size_t> sizes(top);
        for (auto& v : sizes) v = 1 + std::size_t(rng.below(400));
        check_case(sizes, want);
    }
    CHECK(combos > 40000);
    CHECK(over > 0);  // the cases above want were reached
}

TEST_CASE("nnsearch: check(SearchIndexOptions) reports every bad field, named with the prefix") {
    using camo::Errc;
    using camo::detail::SearchIndexOptions;
    CHECK(camo::detail::check(SearchIndexOptions()).ok());
    CHECK(camo::detail::check(SearchIndexOptions(), "synthesis").ok());
    const std::vector<float> data(40, 1.0f);
    auto bad = [&](const std::string& field, void (*set)(SearchIndexOptions&)) {
        SearchIndexOptions o;
        set(o);
        const camo::Status plain = camo_test::check_refuses(o, field);
        CHECK(camo::detail::check(o, "p").message() == "p." + plain.message());
        // build() reports exactly the check's error, in both modes
        CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 10, 4, o), Errc::invalid_argument);
        const camo::Status built = camo_test::expected_of([&] { return camo::detail::SearchIndex::build(data, 10, 4, o); }).status();
        CHECK(built.message() == plain.message());
    };
    bad("mode", [](SearchIndexOptions& o) { o.mode = static_cast<camo::SearchMode>(7); });
    bad("pca_energy", [](SearchIndexOptions& o) { o.pca_energy = 0; });
    bad("pca_energy", [](SearchIndexOptions& o) { o.pca_energy = std::nan(""); });
    bad("pca_energy", [](SearchIndexOptions& o) { o.pca_energy = 1.5; });
    bad("min_components", [](SearchIndexOptions& o) { o.min_components = -1; });
    bad("max_components", [](SearchIndexOptions& o) { o.max_components = -1; });
    bad("pca_sample_rows", [](SearchIndexOptions& o) { o.pca_sample_rows = -1; });
    bad("clusters", [](SearchIndexOptions& o) { o.clusters = 0; });
    bad("min_cluster_rows", [](SearchIndexOptions& o) { o.min_cluster_rows = 0; });
    bad("probe_clusters", [](SearchIndexOptions& o) { o.probe_clusters = 0; });
    bad("kmeans_iterations", [](SearchIndexOptions& o) { o.kmeans_iterations = -1; });
    // the input checks come before the options' (rows, dim and size), the data's after them
    SearchIndexOptions o;
    o.clusters = 0;
    CAMO_CHECK_ERROR(camo::detail::SearchIndex::build(data, 11, 4, o), Errc::size_mismatch);
    std::vector<float> nan_data(data);
    nan_data[3] = NAN;
    const camo::Status first = camo_test::expected_of([&] { return camo::detail::SearchIndex::build(nan_data, 10, 4, o); }).status();
    CHECK(first.message().rfind("clusters = ", 0) == 0);
}

}  // namespace unit_nnsearch
