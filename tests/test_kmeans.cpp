#include "camo_test.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_kmeans {

namespace {

// Sum of squared distances of rows to the means of their clusters (double).
double partition_cost(const std::vector<float>& x, int dim, const std::vector<int>& label, int k) {
    const std::size_t D = std::size_t(dim), n = label.size();
    std::vector<double> sum(std::size_t(k) * D, 0.0);
    std::vector<int> cnt(std::size_t(k), 0);
    for (std::size_t i = 0; i < n; ++i) {
        ++cnt[std::size_t(label[i])];
        for (std::size_t d = 0; d < D; ++d) sum[std::size_t(label[i]) * D + d] += x[i * D + d];
    }
    double cost = 0;
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t d = 0; d < D; ++d) {
            const double m = sum[std::size_t(label[i]) * D + d] / cnt[std::size_t(label[i])];
            cost += (x[i * D + d] - m) * (x[i * D + d] - m);
        }
    return cost;
}

// Brute-force optimum over all partitions of n rows into exactly k non-empty clusters.
double optimal_cost(const std::vector<float>& x, int dim, int k) {
    const std::size_t n = x.size() / std::size_t(dim);
    std::vector<int> label(n, 0);
    double best = std::numeric_limits<double>::infinity();
    for (;;) {
        std::vector<int> used(std::size_t(k), 0);
        for (int l : label) used[std::size_t(l)] = 1;
        if (std::count(used.begin(), used.end(), 1) == k) best = std::min(best, partition_cost(x, dim, label, k));
        std::size_t i = 0;
        while (i < n && ++label[i] == k) label[i++] = 0;
        if (i == n) break;
    }
    return best;
}

// Objective of (centroids, assignment) recomputed in double.
double objective(const std::vector<float>& x, int dim, const camo::detail::KMeans& r) {
    const std::size_t D = std::size_t(dim);
    double s = 0;
    for (std::size_t i = 0; i < r.assignment.size(); ++i)
        for (std::size_t d = 0; d < D; ++d) {
            const double t = double(x[i * D + d]) - double(r.centroids[std::size_t(r.assignment[i]) * D + d]);
            s += t * t;
        }
    return s;
}

double sq(const float* a, const float* b, std::size_t n) {
    double s = 0;
    for (std::size_t j = 0; j < n; ++j) s += (double(a[j]) - double(b[j])) * (double(a[j]) - double(b[j]));
    return s;
}

std::vector<float> blobs(std::size_t n, int dim, int centres, double spread, camo::detail::Rng& rng) {
    std::vector<float> c(std::size_t(centres * dim)), x(n * std::size_t(dim));
    for (auto& v : c) v = static_cast<float>(rng.normal() * 4.0);
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t k = std::size_t(rng.below(std::uint64_t(centres)));
        for (int d = 0; d < dim; ++d)
            x[i * std::size_t(dim) + std::size_t(d)] =
                c[k * std::size_t(dim) + std::size_t(d)] + static_cast<float>(rng.normal() * spread);
    }
    return x;
}

}  // namespace

TEST_CASE("kmeans: on 7 points the best of 40 seeds equals the brute-force optimum (1-D, 2-D, k = 2, 3)") {
    camo::detail::Rng rng(31);
    for (int dim : {1, 2}) {
        for (int trial = 0; trial < 12; ++trial) {
            std::vector<float> x(std::size_t(7 * dim));
            for (auto& v : x) v = static_cast<float>(rng.uniform(0, 10));
            for (int k : {2, 3}) {
                const double opt = optimal_cost(x, dim, k);
                double best = std::numeric_limits<double>::infinity();
                for (std::uint64_t seed = 1; seed <= 40; ++seed) {
                    camo::detail::KMeansOptions o;
                    o.k = k;
                    o.seed = seed;
                    o.tolerance = 0;
                    const camo::detail::KMeans r = camo::detail::kmeans(x.data(), 7, dim, o);
                    REQUIRE(r.k == k);
                    const double obj = objective(x, dim, r);
                    // the history sums float distances in double: agreement to float precision
                    CHECK(std::fabs(obj - r.objective_history.back()) < 1e-6 * (1 + obj));
                    CHECK(obj >= opt - 1e-9 * (1 + opt));  // nothing beats the optimum
                    best = std::min(best, obj);
                }
                // Lloyd's algorithm stops in local optima (one of these datasets needs more than 10
                // restarts); the best of 40 k-means++ restarts reaches the global optimum on all 48
                CHECK(std::fabs(best - opt) < 1e-5 * (1 + opt));
            }
        }
    }
}

TEST_CASE("kmeans: matches a naive Lloyd run from the same seeds, objective never rises") {
    camo::detail::Rng rng(32);
    struct Case {
        std::size_t n;
        int dim, k, iters;
    };
    for (const Case cs : {Case{600, 1, 7, 30}, Case{2000, 5, 37, 25}, Case{3000, 8, 64, 20}, Case{1500, 13, 150, 15}}) {
        const auto x = blobs(cs.n, cs.dim, 12, 1.0, rng);
        const std::size_t D = std::size_t(cs.dim);
        camo::detail::KMeansOptions o;
        o.k = cs.k;
        o.seed = 7;
        o.tolerance = 0;
        o.max_iterations = 0;
        const camo::detail::KMeans seeds = camo::detail::kmeans(x.data(), cs.n, cs.dim, o);
        REQUIRE(seeds.k == cs.k);
        REQUIRE(seeds.objective_history.size() == 1);
        o.max_iterations = cs.iters;
        const camo::detail::KMeans r = camo::detail::kmeans(x.data(), cs.n, cs.dim, o);
        REQUIRE(r.k == cs.k);
        // the objective never rises from entry to entry (float centroids: 1e-6 slack)
        for (std::size_t t = 1; t < r.objective_history.size(); ++t)
            CHECK(r.objective_history[t] <= r.objective_history[t - 1] * (1 + 1e-6));
        CHECK(r.objective_history.size() == std::size_t(r.iterations) + 1);
        CHECK(std::fabs(objective(x, cs.dim, r) - r.objective_history.back()) < 1e-6 * r.objective_history.back());
        // every row is assigned to its nearest centroid (up to float ties): the pruning is exact
        for (std::size_t i = 0; i < cs.n; ++i) {
            const double own = sq(&x[i * D], &r.centroids[std::size_t(r.assignment[i]) * D], D);
            for (int c = 0; c < r.k; ++c) {
                const double d = sq(&x[i * D], &r.centroids[std::size_t(c) * D], D);
                if (d < own * (1 - 1e-5) - 1e-9) {
                    FAIL_CHECK("row " << i << " is nearer to " << c << " than to " << r.assignment[i]);
                    break;
                }
            }
        }
        // naive Lloyd in double from the same seeds (assignment to the nearest, lowest index on ties)
        std::vector<double> cen(seeds.centroids.begin(), seeds.centroids.end());
        std::vector<int> lab(cs.n, -1);
        int it_done = 0;
        for (int it = 0; it <= r.iterations; ++it) {
            if (it > 0) {  // mean update; empty clusters keep their centroid (none occur here)
                std::vector<double> s(cen.size(), 0.0);
                std::vector<int> cnt(std::size_t(cs.k), 0);
                for (std::size_t i = 0; i < cs.n; ++i) {
                    ++cnt[std::size_t(lab[i])];
                    for (std::size_t d = 0; d < D; ++d) s[std::size_t(lab[i]) * D + d] += x[i * D + d];
                }
                for (int c = 0; c < cs.k; ++c) {
                    REQUIRE(cnt[std::size_t(c)] > 0);
                    for (std::size_t d = 0; d < D; ++d)
                        cen[std::size_t(c) * D + d] = double(static_cast<float>(s[std::size_t(c) * D + d] / cnt[std::size_t(c)]));
                }
                it_done = it;
            }
            for (std::size_t i = 0; i < cs.n; ++i) {
                double best = std::numeric_limits<double>::infinity();
                for (int c = 0; c < cs.k; ++c) {
                    double dd = 0;
                    for (std::size_t d = 0; d < D; ++d) {
                        const double t = x[i * D + d] - cen[std::size_t(c) * D + d];
                        dd += t * t;
                    }
                    if (dd < best) {
                        best = dd;
                        lab[i] = c;
                    }
                }
            }
        }
        CHECK(it_done == r.iterations);
        std::size_t same = 0;
        for (std::size_t i = 0; i < cs.n; ++i) same += lab[i] == r.assignment[i];
        CHECK(same == cs.n);
    }
}

TEST_CASE("kmeans: deterministic for a fixed seed, k = 1, few distinct rows") {
    camo::detail::Rng rng(33);
    const auto x = blobs(2500, 6, 20, 1.5, rng);
    camo::detail::KMeansOptions o;
    o.k = 40;
    o.seed = 99;
    const camo::detail::KMeans a = camo::detail::kmeans(x.data(), 2500, 6, o);
    const camo::detail::KMeans b = camo::detail::kmeans(x.data(), 2500, 6, o);
    CHECK(a.assignment == b.assignment);
    CHECK(std::memcmp(a.centroids.data(), b.centroids.data(), a.centroids.size() * sizeof(float)) == 0);
    CHECK(a.objective_history == b.objective_history);

    // k = 1: the centroid is the mean
    o.k = 1;
    const camo::detail::KMeans one = camo::detail::kmeans(x.data(), 2500, 6, o);
    REQUIRE(one.k == 1);
    for (std::size_t d = 0; d < 6; ++d) {
        double m = 0;
        for (std::size_t i = 0; i < 2500; ++i) m += x[i * 6 + d];
        CHECK(std::fabs(double(one.centroids[d]) - m / 2500) < 1e-4);
    }

    // 12 rows with 3 distinct values: k is clipped to 3 and every value gets its own cluster
    std::vector<float> few;
    for (int i = 0; i < 12; ++i) {
        few.push_back(float(i % 3) * 2.0f);
        few.push_back(float(i % 3) == 1.0f ? 5.0f : -1.0f);
    }
    for (int k : {3, 5, 100}) {
        o.k = k;
        const camo::detail::KMeans r = camo::detail::kmeans(few.data(), 12, 2, o);
        CHECK(r.k == 3);
        CHECK(r.objective_history.back() == 0.0);
        for (int i = 3; i < 12; ++i) CHECK(r.assignment[std::size_t(i)] == r.assignment[std::size_t(i % 3)]);
        CHECK(r.assignment[0] != r.assignment[1]);
        CHECK(r.assignment[1] != r.assignment[2]);
        CHECK(r.assignment[0] != r.assignment[2]);
    }
    // k > rows: one cluster per row
    o.k = 10;
    const float four[] = {0, 1, 5, 9};
    const camo::detail::KMeans r4 = camo::detail::kmeans(four, 4, 1, o);
    CHECK(r4.k == 4);
    CHECK(r4.objective_history.back() == 0.0);
    // all rows identical
    const float same[] = {3, 3, 3, 3, 3};
    const camo::detail::KMeans r1 = camo::detail::kmeans(same, 5, 1, o);
    CHECK(r1.k == 1);
    CHECK(r1.centroids[0] == 3.0f);
}

TEST_CASE("kmeans: duplicated rows and heavy clusters keep the invariants") {
    // many duplicates around few sites stress the empty-cluster rule
    camo::detail::Rng rng(34);
    for (int trial = 0; trial < 4; ++trial) {
        std::vector<float> x;
        const int sites = 9;
        for (int i = 0; i < 400; ++i) {
            const int s = int(rng.below(sites));
            x.push_back(float(s));
            x.push_back(float(s * s % 7) + (i % 50 == 0 ? float(rng.uniform()) : 0.0f));
        }
        camo::detail::KMeansOptions o;
        o.k = 12 + trial;
        o.seed = std::uint64_t(trial + 1);
        o.tolerance = 0;
        const camo::detail::KMeans r = camo::detail::kmeans(x.data(), 400, 2, o);
        CHECK(r.k <= o.k);
        for (std::size_t t = 1; t < r.objective_history.size(); ++t)
            CHECK(r.objective_history[t] <= r.objective_history[t - 1] * (1 + 1e-6) + 1e-9);
        CHECK(std::fabs(objective(x, 2, r) - r.objective_history.back()) < 1e-6 * (1 + r.objective_history.back()));
        for (int a : r.assignment) {
            CHECK(a >= 0);
            CHECK(a < r.k);
        }
    }
}

TEST_CASE("kmeans: bad input and cancellation") {
    const float x[] = {0, 1, 2, 3};
    camo::detail::KMeansOptions o;
    o.k = 2;
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 0, 1, o), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::detail::kmeans(nullptr, 4, 1, o), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 0, o), camo::Errc::invalid_argument);
    o.k = 0;
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 1, o), camo::Errc::invalid_argument);
    o.k = 2;
    o.max_iterations = -1;
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 1, o), camo::Errc::invalid_argument);
    o.max_iterations = 5;
    o.tolerance = -1;
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 1, o), camo::Errc::invalid_argument);
    o.tolerance = 0;
    const float bad[] = {0, 1, INFINITY, 3};
    CAMO_CHECK_ERROR(camo::detail::kmeans(bad, 4, 1, o), camo::Errc::invalid_argument);
    int calls = 0;
    const camo::Context stop = camo_test::with_progress([&](const char*, double) { return ++calls < 2; });
    CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 1, o, stop), camo::Errc::cancelled);
    CHECK(calls == 2);
}

TEST_CASE("kmeans: check(KMeansOptions) reports every bad field, named with the caller's prefix") {
    CHECK(camo::detail::check(camo::detail::KMeansOptions()).ok());
    CHECK(camo::detail::check(camo::detail::KMeansOptions(), "synthesis").ok());
    struct Case {
        const char* message;  // the message without a prefix
        void (*set)(camo::detail::KMeansOptions&);
    };
    const Case cases[] = {
        {"k = 0 is not allowed: must be at least 1", [](camo::detail::KMeansOptions& o) { o.k = 0; }},
        {"max_iterations = -1 is not allowed: must be 0 or more", [](camo::detail::KMeansOptions& o) { o.max_iterations = -1; }},
        {"tolerance = -1 is not allowed: must be a finite number >= 0", [](camo::detail::KMeansOptions& o) { o.tolerance = -1; }},
        {"tolerance = inf is not allowed: must be a finite number >= 0",
         [](camo::detail::KMeansOptions& o) { o.tolerance = std::numeric_limits<double>::infinity(); }},
        {"tolerance = NaN is not allowed: must be a finite number >= 0",
         [](camo::detail::KMeansOptions& o) { o.tolerance = std::numeric_limits<double>::quiet_NaN(); }},
        {"seed_candidates = 0 is not allowed: must be in [1, 64]", [](camo::detail::KMeansOptions& o) { o.seed_candidates = 0; }},
        {"seed_candidates = 65 is not allowed: must be in [1, 64]", [](camo::detail::KMeansOptions& o) { o.seed_candidates = 65; }},
    };
    const float x[] = {0, 1, 2, 3};
    for (const Case& c : cases) {
        CAPTURE(c.message);
        camo::detail::KMeansOptions o;
        c.set(o);
        const camo::Status s = camo::detail::check(o);
        CHECK(s.code() == camo::Errc::invalid_argument);
        CHECK(s.message() == c.message);
        const camo::Status sp = camo::detail::check(o, "p");
        CHECK(sp.code() == camo::Errc::invalid_argument);
        CHECK(sp.message() == std::string("p.") + c.message);
        CAMO_CHECK_ERROR(camo::detail::kmeans(x, 4, 1, o), camo::Errc::invalid_argument);
        CHECK(camo_test::expected_of([&] { return camo::detail::kmeans(x, 4, 1, o); }).status().message() == c.message);
    }
}

TEST_CASE("kmeans: greedy seeding takes the best of its draws (brute force on 12 points), and lowers the objective") {
    // 12 points on a line in three groups; k = 2, no iterations: the centroids are the seeds. The
    // second seed of the greedy seeding with 64 draws is, by brute force over every row, the one
    // that lowers the sum of squared distances most given the first (D^2 sampling draws every
    // far point among 64 draws; the near ones cannot win)
    const std::vector<float> x = {0, 0.5f, 1, 1.5f, 10, 10.5f, 11, 30, 30.5f, 31, 31.5f, 32};
    const std::size_t n = x.size();
    int checked = 0;
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
        CAPTURE(seed);
        camo::detail::KMeansOptions o;
        o.k = 2;
        o.max_iterations = 0;
        o.seed = seed;
        o.seed_candidates = 64;
        const camo::detail::KMeans km = camo::detail::kmeans(x.data(), n, 1, o).value();
        REQUIRE(km.k == 2);
        const float c0 = km.centroids[0], c1 = km.centroids[1];
        double best = -1;
        float want = 0;
        for (std::size_t j = 0; j < n; ++j) {
            double cost = 0;
            for (float v : x) cost += std::min((v - c0) * (v - c0), (v - x[j]) * (v - x[j]));
            if (best < 0 || cost < best) {
                best = cost;
                want = x[j];
            }
        }
        CHECK(c1 == want);
        ++checked;
    }
    CHECK(checked == 12);
    // on clustered rows the greedy seeding's objective is lower than plain k-means++'s, for
    // every one of 6 seeds; with seed_candidates = 1 the bytes are plain k-means++'s
    const int dim = 4;
    const std::size_t rows = 3000;
    std::vector<float> data(rows * std::size_t(dim)), ctr(40 * std::size_t(dim));
    camo::detail::Rng rng(9);
    for (float& v : ctr) v = float(rng.uniform(-50, 50));
    for (std::size_t i = 0; i < rows; ++i) {
        const std::size_t c = std::size_t(rng.below(40));
        for (int d = 0; d < dim; ++d)
            data[i * std::size_t(dim) + std::size_t(d)] = ctr[c * std::size_t(dim) + std::size_t(d)] + float(rng.uniform(-6, 6));
    }
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
        CAPTURE(seed);
        camo::detail::KMeansOptions o;
        o.k = 60;
        o.max_iterations = 0;
        o.seed = seed;
        const camo::detail::KMeans plain = camo::detail::kmeans(data.data(), rows, dim, o).value();
        o.seed_candidates = 1;
        CHECK(camo::detail::kmeans(data.data(), rows, dim, o).value().centroids == plain.centroids);
        o.seed_candidates = 4;
        const camo::detail::KMeans greedy = camo::detail::kmeans(data.data(), rows, dim, o).value();
        CHECK(greedy.objective_history.front() < plain.objective_history.front());
    }
}

}  // namespace unit_kmeans
