#include "camo_test.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_segment {

namespace seg_test {

using camo::ConstImageView;
using camo::Image;
using camo::Mask;
using camo::Quantization;
using camo::Segmentation;

// Sum of squared deviations of (value, count) points from the means of their groups.
inline double sse_of_groups(const std::vector<double>& v, const std::vector<double>& n, const std::vector<int>& g,
                            int k) {
    std::vector<double> s(static_cast<std::size_t>(k), 0.0), c(s);
    for (std::size_t i = 0; i < v.size(); ++i) {
        s[static_cast<std::size_t>(g[i])] += v[i] * n[i];
        c[static_cast<std::size_t>(g[i])] += n[i];
    }
    double e = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const double m = s[static_cast<std::size_t>(g[i])] / c[static_cast<std::size_t>(g[i])];
        e += n[i] * (v[i] - m) * (v[i] - m);
    }
    return e;
}

// Optimal k-means cost over ALL assignments of the points to k nonempty groups (k^n).
inline double brute_kmeans_any(const std::vector<double>& v, const std::vector<double>& n, int k) {
    const std::size_t m = v.size();
    std::vector<int> g(m, 0);
    double best = std::numeric_limits<double>::infinity();
    while (true) {
        std::vector<char> used(static_cast<std::size_t>(k), 0);
        for (int x : g) used[static_cast<std::size_t>(x)] = 1;
        if (std::count(used.begin(), used.end(), 1) == k) best = std::min(best, sse_of_groups(v, n, g, k));
        std::size_t i = 0;
        while (i < m && ++g[i] == k) g[i++] = 0;
        if (i == m) break;
    }
    return best;
}

// Optimal cost over contiguous partitions of the sorted points into k groups (C(m-1, k-1)).
inline double brute_kmeans_contiguous(const std::vector<double>& sorted_v, const std::vector<double>& n, int k) {
    const int m = static_cast<int>(sorted_v.size());
    double best = std::numeric_limits<double>::infinity();
    std::vector<int> cut(static_cast<std::size_t>(k - 1));
    for (int i = 0; i < k - 1; ++i) cut[static_cast<std::size_t>(i)] = i + 1;
    while (true) {
        std::vector<int> g(static_cast<std::size_t>(m));
        int c = 0;
        for (int i = 0; i < m; ++i) {
            while (c < k - 1 && i >= cut[static_cast<std::size_t>(c)]) ++c;
            g[static_cast<std::size_t>(i)] = c;
        }
        best = std::min(best, sse_of_groups(sorted_v, n, g, k));
        int t = k - 2;
        while (t >= 0 && cut[static_cast<std::size_t>(t)] == m - (k - 1 - t)) --t;
        if (t < 0) break;
        ++cut[static_cast<std::size_t>(t)];
        for (int u = t + 1; u < k - 1; ++u) cut[static_cast<std::size_t>(u)] = cut[static_cast<std::size_t>(u) - 1] + 1;
    }
    return best;
}

// The SSE of a quantization on the pixels, checking that values are the means of their levels.
inline double check_quantization_sse(const Quantization& q, const std::vector<float>& px) {
    const int L = q.levels();
    std::vector<double> s(static_cast<std::size_t>(L), 0.0), c(s);
    for (float v : px) {
        const int l = q.level_of(v);
        REQUIRE(l >= 0);
        REQUIRE(l < L);
        s[static_cast<std::size_t>(l)] += v;
        c[static_cast<std::size_t>(l)] += 1;
    }
    for (int l = 0; l < L; ++l) {
        CHECK(c[static_cast<std::size_t>(l)] > 0);  // no empty level
        CHECK(q.values[static_cast<std::size_t>(l)] ==
              doctest::Approx(s[static_cast<std::size_t>(l)] / c[static_cast<std::size_t>(l)]).epsilon(1e-5));
    }
    for (std::size_t t = 1; t < q.thresholds.size(); ++t) CHECK(q.thresholds[t] > q.thresholds[t - 1]);
    double e = 0;
    for (float v : px) {
        const double m = s[static_cast<std::size_t>(q.level_of(v))] / c[static_cast<std::size_t>(q.level_of(v))];
        e += (v - m) * (v - m);
    }
    return e;
}

inline Image<float> row_image(const std::vector<float>& px) {
    Image<float> img(static_cast<int>(px.size()), 1, 1, 0.0f);
    for (std::size_t i = 0; i < px.size(); ++i) img.at(static_cast<int>(i), 0) = px[i];
    return img;
}

// Union-find labelling of equal-level pixels inside the domain (the oracle for the flood fill).
struct UF {
    std::vector<int> p;
    explicit UF(std::size_t n) : p(n) {
        for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<int>(i);
    }
    int find(int a) {
        while (p[static_cast<std::size_t>(a)] != a) a = p[static_cast<std::size_t>(a)] = p[static_cast<std::size_t>(p[static_cast<std::size_t>(a)])];
        return a;
    }
    void unite(int a, int b) {
        a = find(a);
        b = find(b);
        if (a != b) p[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    }
};

// Component id per pixel (-1 outside), numbered in raster order of the first pixel.
inline std::vector<int> uf_components(const std::vector<int>& key, int w, int h, bool eight) {
    const std::size_t N = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    UF uf(N);
    auto idx = [w](int x, int y) { return y * w + x; };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int k = key[static_cast<std::size_t>(idx(x, y))];
            if (k < 0) continue;
            const int nx[4] = {x + 1, x, x + 1, x - 1}, ny[4] = {y, y + 1, y + 1, y + 1};
            for (int d = 0; d < (eight ? 4 : 2); ++d) {
                if (nx[d] < 0 || nx[d] >= w || ny[d] >= h) continue;
                if (key[static_cast<std::size_t>(idx(nx[d], ny[d]))] == k) uf.unite(idx(x, y), idx(nx[d], ny[d]));
            }
        }
    std::vector<int> comp(N, -1), id_of_root(N, -1);
    int n = 0;
    for (std::size_t i = 0; i < N; ++i) {
        if (key[i] < 0) continue;
        const int r = uf.find(static_cast<int>(i));
        if (id_of_root[static_cast<std::size_t>(r)] < 0) id_of_root[static_cast<std::size_t>(r)] = n++;
        comp[i] = id_of_root[static_cast<std::size_t>(r)];
    }
    return comp;
}

inline std::vector<int> labels_vec(const Segmentation& s) {
    std::vector<int> v;
    for (int y = 0; y < s.labels.height(); ++y)
        for (int x = 0; x < s.labels.width(); ++x) v.push_back(s.labels.at(x, y));
    return v;
}

// Per-segment statistics recounted from the label map and checked against the Segmentation.
inline void check_stats(const Segmentation& s, const Image<float>& L) {
    const int w = s.labels.width(), h = s.labels.height();
    const std::size_t n = s.segments.size();
    std::vector<std::size_t> px(n, 0), edges(n, 0);
    std::vector<double> sum(n, 0.0);
    std::vector<int> x0(n, w), x1(n, -1), y0(n, h), y1(n, -1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = s.labels.at(x, y);
            REQUIRE(a >= -1);
            REQUIRE(a < static_cast<int>(n));
            if (a < 0) continue;
            const std::size_t u = static_cast<std::size_t>(a);
            ++px[u];
            sum[u] += L.at(x, y);
            x0[u] = std::min(x0[u], x);
            x1[u] = std::max(x1[u], x);
            y0[u] = std::min(y0[u], y);
            y1[u] = std::max(y1[u], y);
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int d = 0; d < 4; ++d)
                if (nx[d] >= 0 && nx[d] < w && ny[d] >= 0 && ny[d] < h && s.labels.at(nx[d], ny[d]) != a) ++edges[u];
        }
    for (std::size_t i = 0; i < n; ++i) {
        const camo::Segment& g = s.segments[i];
        REQUIRE(px[i] > 0);
        CHECK(g.pixels == px[i]);
        CHECK(g.area == doctest::Approx(static_cast<double>(px[i]) / (w * h)));
        CHECK(g.boundary_length == static_cast<double>(edges[i]));
        CHECK(g.mean_L == doctest::Approx(sum[i] / static_cast<double>(px[i])).epsilon(1e-5));
        CHECK(g.bbox == camo::Rect{x0[i], y0[i], x1[i] - x0[i] + 1, y1[i] - y0[i] + 1});
        REQUIRE(g.level >= 0);
        REQUIRE(g.level < s.quant.levels());
        CHECK(g.value == s.quant.values[static_cast<std::size_t>(g.level)]);
    }
    // Ids appear in raster order of their first pixel.
    int next = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = s.labels.at(x, y);
            if (a < 0) continue;
            CHECK(a <= next);
            if (a == next) ++next;
        }
    CHECK(next == static_cast<int>(n));
}

// Random L* image: either noise (many small segments) or a smooth blob pattern (few large).
inline Image<float> random_L(camo::detail::Rng& rng, int w, int h, bool smooth) {
    Image<float> L(w, h, 1, 0.0f);
    if (!smooth) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) L.at(x, y) = static_cast<float>(rng.uniform() * 100.0);
        return L;
    }
    const double fx = 0.1 + 0.4 * rng.uniform(), fy = 0.1 + 0.4 * rng.uniform(), ph = 6.3 * rng.uniform();
    const double gx = 0.05 + 0.3 * rng.uniform(), gy = 0.05 + 0.3 * rng.uniform();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            L.at(x, y) = static_cast<float>(50.0 + 25.0 * std::sin(fx * x + fy * y + ph) + 20.0 * std::cos(gx * x - gy * y) +
                                            3.0 * rng.uniform());
    return L;
}

inline Mask random_domain(camo::detail::Rng& rng, int w, int h, int mode) {
    Mask m(w, h, 1, 1);
    if (mode == 0) return m;
    if (mode == 1) {  // random pixels
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) m.at(x, y) = rng.uniform() < 0.75 ? 1 : 0;
    } else {  // a disc cut out
        const double cx = rng.uniform() * w, cy = rng.uniform() * h, rr = 0.2 * w + rng.uniform() * 0.3 * w;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) m.at(x, y) = ((x - cx) * (x - cx) + (y - cy) * (y - cy) < rr * rr) ? 0 : 1;
    }
    m.at(0, 0) = 1;  // never empty
    return m;
}

inline Quantization fixed_levels() {
    Quantization q;
    q.thresholds = std::vector<float>{20.0f, 40.0f, 60.0f, 80.0f};
    q.values = std::vector<float>{10.0f, 30.0f, 50.0f, 70.0f, 90.0f};
    return q;
}

// Reference speck merge, recomputing the adjacency from the pixels at every step.
inline std::vector<int> reference_merge(std::vector<int> lab, int w, int h, std::vector<int>& level, std::size_t min_px) {
    const int n = *std::max_element(lab.begin(), lab.end()) + 1;
    while (true) {
        std::vector<std::size_t> size(static_cast<std::size_t>(n), 0);
        for (int a : lab)
            if (a >= 0) ++size[static_cast<std::size_t>(a)];
        std::vector<std::map<int, std::size_t>> nb(static_cast<std::size_t>(n));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const int a = lab[static_cast<std::size_t>(y * w + x)];
                if (a < 0) continue;
                if (x + 1 < w) {
                    const int b = lab[static_cast<std::size_t>(y * w + x + 1)];
                    if (b >= 0 && b != a) {
                        ++nb[static_cast<std::size_t>(a)][b];
                        ++nb[static_cast<std::size_t>(b)][a];
                    }
                }
                if (y + 1 < h) {
                    const int b = lab[static_cast<std::size_t>((y + 1) * w + x)];
                    if (b >= 0 && b != a) {
                        ++nb[static_cast<std::size_t>(a)][b];
                        ++nb[static_cast<std::size_t>(b)][a];
                    }
                }
            }
        int pick = -1;
        for (int i = 0; i < n; ++i) {
            const std::size_t u = static_cast<std::size_t>(i);
            if (size[u] == 0 || size[u] >= min_px || nb[u].empty()) continue;
            if (pick < 0 || size[u] < size[static_cast<std::size_t>(pick)]) pick = i;
        }
        if (pick < 0) break;
        int target = -1;
        std::size_t best = 0;
        for (const auto& kv : nb[static_cast<std::size_t>(pick)])
            if (kv.second > best) {
                best = kv.second;
                target = kv.first;
            }
        for (int& a : lab)
            if (a == pick) a = target;
    }
    // Renumber in raster order; levels follow.
    std::vector<int> id(static_cast<std::size_t>(n), -1), new_level;
    int m = 0;
    for (int& a : lab) {
        if (a < 0) continue;
        if (id[static_cast<std::size_t>(a)] < 0) {
            id[static_cast<std::size_t>(a)] = m++;
            new_level.push_back(level[static_cast<std::size_t>(a)]);
        }
        a = id[static_cast<std::size_t>(a)];
    }
    level = new_level;
    return lab;
}

}  // namespace seg_test

using namespace seg_test;

TEST_CASE("segment: quantization is the optimal 1-D k-means (brute force over all assignments)") {
    camo::detail::Rng rng(11);
    for (int iter = 0; iter < 120; ++iter) {
        const int m = 1 + static_cast<int>(rng.below(6));  // distinct values
        const int k = 2 + static_cast<int>(rng.below(4));  // levels 2..5
        std::vector<int> bins;
        while (static_cast<int>(bins.size()) < m) {
            const int b = static_cast<int>(rng.below(1000));
            if (std::find(bins.begin(), bins.end(), b) == bins.end()) bins.push_back(b);
        }
        std::vector<double> v, n;
        std::vector<float> px;
        for (int b : bins) {
            const float val = static_cast<float>((b + 0.2 + 0.6 * rng.uniform()) * 0.1);  // inside bin b
            const int cnt = 1 + static_cast<int>(rng.below(15));
            v.push_back(val);
            n.push_back(cnt);
            for (int c = 0; c < cnt; ++c) px.push_back(val);
        }
        for (std::size_t i = px.size(); i > 1; --i) std::swap(px[i - 1], px[static_cast<std::size_t>(rng.below(i))]);
        const Image<float> img = row_image(px);
        auto q = camo::fit_quantization(img, {}, k);
        REQUIRE(q.ok());
        const int expect_levels = std::min(k, m);
        CHECK(q->levels() == expect_levels);
        CHECK(q->thresholds.size() == static_cast<std::size_t>(expect_levels - 1));
        const double ours = check_quantization_sse(*q, px);
        const double brute = brute_kmeans_any(v, n, expect_levels);
        CHECK(ours == doctest::Approx(brute).epsilon(1e-6).scale(1.0));
    }
}

TEST_CASE("segment: quantization matches the best contiguous partition on larger histograms") {
    camo::detail::Rng rng(12);
    for (int iter = 0; iter < 60; ++iter) {
        const int m = 6 + static_cast<int>(rng.below(7));  // 6..12 distinct values
        const int k = 2 + static_cast<int>(rng.below(4));
        std::vector<int> bins;
        while (static_cast<int>(bins.size()) < m) {
            const int b = static_cast<int>(rng.below(1000));
            if (std::find(bins.begin(), bins.end(), b) == bins.end()) bins.push_back(b);
        }
        std::sort(bins.begin(), bins.end());
        std::vector<double> v, n;
        std::vector<float> px;
        for (int b : bins) {
            const float val = static_cast<float>((b + 0.1 + 0.8 * rng.uniform()) * 0.1);
            const int cnt = 1 + static_cast<int>(rng.below(40));
            v.push_back(val);
            n.push_back(cnt);
            for (int c = 0; c < cnt; ++c) px.push_back(val);
        }
        const Image<float> img = row_image(px);
        auto q = camo::fit_quantization(img, {}, k);
        REQUIRE(q.ok());
        CHECK(q->levels() == k);
        const double ours = check_quantization_sse(*q, px);
        CHECK(ours == doctest::Approx(brute_kmeans_contiguous(v, n, k)).epsilon(1e-6).scale(1.0));
        // And on a full random image: no better partition by moving one boundary by one value.
    }
}

TEST_CASE("segment: quantization with fewer distinct values than levels, masks, out-of-range values") {
    std::vector<float> px = {10.0f, 10.0f, 55.5f, 55.5f, 55.5f, 90.0f};
    auto q = camo::fit_quantization(row_image(px), {}, 5);
    REQUIRE(q.ok());
    REQUIRE(q->levels() == 3);
    CHECK(q->values[0] == 10.0f);
    CHECK(q->values[1] == 55.5f);
    CHECK(q->values[2] == 90.0f);
    CHECK(q->level_of(10.0f) == 0);
    CHECK(q->level_of(55.5f) == 1);
    CHECK(q->level_of(90.0f) == 2);
    // One distinct value: one level, no threshold.
    auto q1 = camo::fit_quantization(row_image({42.0f, 42.0f}), {}, 5);
    REQUIRE(q1.ok());
    CHECK(q1->levels() == 1);
    CHECK(q1->thresholds.empty());
    CHECK(q1->level_of(0.0f) == 0);

    // A mask: pixels outside it (here huge values) do not count.
    camo::detail::Rng rng(3);
    Image<float> L(40, 30, 1, 0.0f);
    Mask m(40, 30, 1, 0);
    std::vector<float> inside;
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x) {
            if (rng.uniform() < 0.5) {
                m.at(x, y) = 1;
                L.at(x, y) = static_cast<float>(rng.uniform() * 50.0);
                inside.push_back(L.at(x, y));
            } else {
                L.at(x, y) = 99.0f;
            }
        }
    auto qm = camo::fit_quantization(L, m, 4);
    auto qi = camo::fit_quantization(row_image(inside), {}, 4);
    REQUIRE(qm.ok());
    REQUIRE(qi.ok());
    CHECK(qm->thresholds == qi->thresholds);
    CHECK(qm->values == qi->values);
    for (float v : qm->values) CHECK(v <= 50.0f);

    // Values outside [0, 100] fall into the end bins but keep their value in the means.
    auto qo = camo::fit_quantization(row_image({-5.0f, -5.0f, 120.0f, 120.0f}), {}, 2);
    REQUIRE(qo.ok());
    REQUIRE(qo->levels() == 2);
    CHECK(qo->values[0] == -5.0f);
    CHECK(qo->values[1] == 120.0f);
}

TEST_CASE("segment: flood fill gives the same partition as a union-find labelling") {
    camo::detail::Rng rng(21);
    const Quantization q = fixed_levels();
    for (int iter = 0; iter < 160; ++iter) {
        const int w = 1 + static_cast<int>(rng.below(28)), h = 1 + static_cast<int>(rng.below(20));
        const bool smooth = rng.below(2) == 0;
        const bool eight = rng.below(2) == 0;
        const Image<float> L = random_L(rng, w, h, smooth);
        const Mask dom = random_domain(rng, w, h, static_cast<int>(rng.below(3)));
        camo::SegmentOptions o;
        o.smooth_sigma = 0;
        o.min_segment_fraction = 0;
        o.min_segment_pixels = 0;
        o.connectivity = eight ? camo::Connectivity::eight : camo::Connectivity::four;
        auto s = camo::segment(L, dom, o, &q);
        REQUIRE(s.ok());
        std::vector<int> key(static_cast<std::size_t>(w * h));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                key[static_cast<std::size_t>(y * w + x)] = dom.at(x, y) ? q.level_of(L.at(x, y)) : -1;
        const std::vector<int> comp = uf_components(key, w, h, eight);
        CHECK(labels_vec(*s) == comp);  // same numbering too: both in raster order of the first pixel
        check_stats(*s, L);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const int a = s->labels.at(x, y);
                if (a >= 0) CHECK(s->segments[static_cast<std::size_t>(a)].level == q.level_of(L.at(x, y)));
            }
    }
}

TEST_CASE("segment: speck merging matches a reference merge recomputed from the pixels") {
    camo::detail::Rng rng(31);
    const Quantization q = fixed_levels();
    for (int iter = 0; iter < 120; ++iter) {
        const int w = 2 + static_cast<int>(rng.below(26)), h = 2 + static_cast<int>(rng.below(18));
        const Image<float> L = random_L(rng, w, h, rng.below(2) == 0);
        const Mask dom = random_domain(rng, w, h, static_cast<int>(rng.below(3)));
        camo::SegmentOptions o;
        o.smooth_sigma = 0;
        o.min_segment_fraction = 0;
        o.min_segment_pixels = 0;
        auto raw = camo::segment(L, dom, o, &q);
        REQUIRE(raw.ok());
        o.min_segment_pixels = 1 + static_cast<int>(rng.below(12));
        auto merged = camo::segment(L, dom, o, &q);
        REQUIRE(merged.ok());
        std::vector<int> level;
        for (const auto& sg : raw->segments) level.push_back(sg.level);
        const std::vector<int> ref =
            reference_merge(labels_vec(*raw), w, h, level, static_cast<std::size_t>(o.min_segment_pixels));
        CHECK(labels_vec(*merged) == ref);
        REQUIRE(merged->segments.size() == level.size());
        for (std::size_t i = 0; i < level.size(); ++i) CHECK(merged->segments[i].level == level[i]);
        check_stats(*merged, L);
        // Every merged segment is 4-connected.
        const std::vector<int> comp = uf_components(labels_vec(*merged), w, h, false);
        CHECK(comp == labels_vec(*merged));
        // Deterministic.
        auto again = camo::segment(L, dom, o, &q);
        CHECK(again->labels == merged->labels);
    }
}

TEST_CASE("segment: hand-made specks go to the neighbour with the longest shared boundary") {
    // 7x3: left block level 0, right block level 4, a 2-pixel speck of level 2 at x=2..3, y=1:
    // it shares 1+2 edges with the left block ((1,1) and above/below (2,*)) ... counted below.
    Image<float> L(7, 3, 1, 10.0f);
    for (int y = 0; y < 3; ++y)
        for (int x = 4; x < 7; ++x) L.at(x, y) = 90.0f;
    L.at(2, 1) = 50.0f;
    L.at(3, 1) = 50.0f;
    // Speck edges: left block: (1,1)-(2,1), (2,0)-(2,1), (2,2)-(2,1), (3,0)-(3,1), (3,2)-(3,1) = 5;
    // right block: (4,1)-(3,1) = 1. So it joins the left block, which keeps level 0.
    camo::SegmentOptions o;
    o.smooth_sigma = 0;
    o.min_segment_fraction = 0;
    o.min_segment_pixels = 4;
    const Quantization q = fixed_levels();
    auto s = camo::segment(L, {}, o, &q);
    REQUIRE(s.ok());
    REQUIRE(s->segments.size() == 2);
    CHECK(s->labels.at(2, 1) == 0);
    CHECK(s->labels.at(3, 1) == 0);
    CHECK(s->segments[0].level == 0);
    CHECK(s->segments[0].pixels == 12);
    CHECK(s->segments[0].value == 10.0f);
    CHECK(s->segments[0].mean_L == doctest::Approx((10.0 * 10 + 50.0 * 2) / 12.0));
    CHECK(s->segments[1].pixels == 9);
    CHECK(s->segments[0].boundary_length == 3.0);  // column x=3 | x=4
    CHECK(s->segments[1].boundary_length == 3.0);
    // An isolated speck (nothing else in its domain component) stays.
    Mask dom(7, 3, 1, 1);
    for (int y = 0; y < 3; ++y) dom.at(5, y) = 0;
    auto t = camo::segment(L, dom, o, &q);
    REQUIRE(t.ok());
    // The speck joins the left block, then so does the 3-pixel column x=4; the column x=6 has
    // no neighbour in the domain and stays.
    CHECK(t->segments.size() == 2);
    CHECK(t->segments[1].pixels == 3);
    CHECK(t->labels.at(5, 1) == -1);
}

TEST_CASE("segment: smoothing is the normalised Gaussian over the domain pixels") {
    camo::detail::Rng rng(41);
    const double sigmas[] = {0.6, 1.0, 1.5, 2.7};
    for (int iter = 0; iter < 24; ++iter) {
        const int w = 3 + static_cast<int>(rng.below(30)), h = 3 + static_cast<int>(rng.below(22));
        const double sigma = sigmas[iter % 4];
        Image<float> L = random_L(rng, w, h, rng.below(2) == 0);
        const Mask dom = random_domain(rng, w, h, static_cast<int>(rng.below(3)));
        // Outside the domain put garbage, even NaN: it must never be read.
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if (!dom.at(x, y)) L.at(x, y) = std::numeric_limits<float>::quiet_NaN();
        const int R = static_cast<int>(std::ceil(3.0 * sigma));
        std::vector<double> S(static_cast<std::size_t>(w * h), 0.0);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double num = 0, den = 0;
                for (int dy = -R; dy <= R; ++dy)
                    for (int dx = -R; dx <= R; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if (xx < 0 || yy < 0 || xx >= w || yy >= h || !dom.at(xx, yy)) continue;
                        const double g = std::exp(-0.5 * dx * dx / (sigma * sigma)) * std::exp(-0.5 * dy * dy / (sigma * sigma));
                        num += g * L.at(xx, yy);
                        den += g;
                    }
                S[static_cast<std::size_t>(y * w + x)] = den > 0 ? num / den : 0;
            }
        Quantization q;
        q.thresholds = std::vector<float>{static_cast<float>(35.0 + 30.0 * rng.uniform())};
        q.values = std::vector<float>{0.0f, 100.0f};
        camo::SegmentOptions o;
        o.smooth_sigma = sigma;
        o.min_segment_fraction = 0;
        o.min_segment_pixels = 0;
        auto s = camo::segment(L, dom, o, &q);
        REQUIRE(s.ok());
        int checked = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const int a = s->labels.at(x, y);
                CHECK((a >= 0) == (dom.at(x, y) != 0));
                if (a < 0) continue;
                const double v = S[static_cast<std::size_t>(y * w + x)];
                if (std::fabs(v - q.thresholds[0]) < 1e-3) continue;  // float rounding near the threshold
                CHECK(s->segments[static_cast<std::size_t>(a)].level == (v >= q.thresholds[0] ? 1 : 0));
                ++checked;
            }
        CHECK(checked > 0);
    }
}

TEST_CASE("segment: a small domain in a large frame equals the same domain in a crop") {
    camo::detail::Rng rng(51);
    for (int iter = 0; iter < 10; ++iter) {
        const int W = 90, H = 70;
        const int cx = 5 + static_cast<int>(rng.below(40)), cy = 5 + static_cast<int>(rng.below(30));
        const int cw = 20 + static_cast<int>(rng.below(20)), ch = 15 + static_cast<int>(rng.below(20));
        const Image<float> big = random_L(rng, W, H, rng.below(2) == 0);
        Mask dom(W, H, 1, 0);
        // An ellipse strictly inside the crop (one pixel of margin).
        for (int y = cy + 1; y < cy + ch - 1; ++y)
            for (int x = cx + 1; x < cx + cw - 1; ++x) {
                const double u = (x - (cx + cw / 2.0)) / (cw / 2.0 - 1), v = (y - (cy + ch / 2.0)) / (ch / 2.0 - 1);
                if (u * u + v * v < 1.0) dom.at(x, y) = 1;
            }
        Image<float> crop(cw, ch, 1, 0.0f);
        Mask cdom(cw, ch, 1, 0);
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x) {
                crop.at(x, y) = big.at(cx + x, cy + y);
                cdom.at(x, y) = dom.at(cx + x, cy + y);
            }
        camo::SegmentOptions o;  // defaults: smoothing, fitted levels, merging
        o.min_segment_pixels = 4;
        auto a = camo::segment(big, dom, o);
        auto b = camo::segment(crop, cdom, o);
        REQUIRE(a.ok());
        REQUIRE(b.ok());
        CHECK(a->quant.thresholds == b->quant.thresholds);
        CHECK(a->quant.values == b->quant.values);
        REQUIRE(a->segments.size() == b->segments.size());
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const bool in = x >= cx && y >= cy && x < cx + cw && y < cy + ch;
                CHECK(a->labels.at(x, y) == (in ? b->labels.at(x - cx, y - cy) : -1));
            }
        for (std::size_t i = 0; i < a->segments.size(); ++i) {
            CHECK(a->segments[i].pixels == b->segments[i].pixels);
            CHECK(a->segments[i].level == b->segments[i].level);
            CHECK(a->segments[i].boundary_length == b->segments[i].boundary_length);
            CHECK(a->segments[i].mean_L == b->segments[i].mean_L);
            CHECK(a->segments[i].bbox.x == b->segments[i].bbox.x + cx);
        }
        check_stats(*a, big);
    }
}

TEST_CASE("segment: background cropped by a figure splits into separate segments") {
    Image<float> L(12, 5, 1, 30.0f);
    Mask dom(12, 5, 1, 1);
    for (int y = 0; y < 5; ++y)
        for (int x = 5; x < 7; ++x) dom.at(x, y) = 0;  // the figure: a full-height band
    camo::SegmentOptions o;
    auto s = camo::segment(L, dom, o);
    REQUIRE(s.ok());
    REQUIRE(s->segments.size() == 2);
    CHECK(s->labels.at(0, 0) == 0);
    CHECK(s->labels.at(11, 4) == 1);
    CHECK(s->labels.at(5, 2) == -1);
    CHECK(s->segments[0].pixels == 25);
    CHECK(s->segments[0].boundary_length == 5.0);  // the edges against the band
    CHECK(s->segments[0].value == doctest::Approx(30.0f));  // smoothed, so up to float rounding
    CHECK(s->domain == camo::Rect{0, 0, 12, 5});
}

TEST_CASE("segment: real-photo-like statistics on a larger random image") {
    camo::detail::Rng rng(61);
    const Image<float> L = random_L(rng, 160, 120, true);
    auto s = camo::segment(L);
    REQUIRE(s.ok());
    CHECK(s->quant.levels() == 5);
    check_stats(*s, L);
    const std::size_t min_px = std::max<std::size_t>(16, static_cast<std::size_t>(std::ceil(0.00025 * 160 * 120)));
    for (const auto& g : s->segments) CHECK(g.pixels >= min_px);
}

TEST_CASE("segment: false colour") {
    Image<float> L(6, 2, 1, 10.0f);
    for (int x = 3; x < 6; ++x) L.at(x, 0) = L.at(x, 1) = 90.0f;
    Mask dom(6, 2, 1, 1);
    dom.at(0, 0) = 0;
    camo::SegmentOptions o;
    o.smooth_sigma = 0;
    o.min_segment_pixels = 0;
    o.min_segment_fraction = 0;
    auto s = camo::segment(L, dom, o);
    REQUIRE(s.ok());
    const Image<std::uint8_t> c = camo::false_colour(*s);
    REQUIRE(c.width() == 6);
    REQUIRE(c.height() == 2);
    REQUIRE(c.channels() == 3);
    CHECK((c.at(0, 0, 0) == 0 && c.at(0, 0, 1) == 0 && c.at(0, 0, 2) == 0));
    for (int k = 0; k < 3; ++k) {
        CHECK(c.at(1, 0, k) == c.at(2, 1, k));
        CHECK(c.at(3, 0, k) == c.at(5, 1, k));
        CHECK(c.at(1, 0, k) >= 48);
    }
    CHECK((c.at(1, 0, 0) != c.at(3, 0, 0) || c.at(1, 0, 1) != c.at(3, 0, 1) || c.at(1, 0, 2) != c.at(3, 0, 2)));
    CHECK(camo::false_colour(*s) == c);
}

TEST_CASE("segment: boundary statistics of a figure map against a background map") {
    camo::detail::Rng rng(71);
    const Quantization q = fixed_levels();
    for (int iter = 0; iter < 60; ++iter) {
        const int w = 4 + static_cast<int>(rng.below(24)), h = 4 + static_cast<int>(rng.below(18));
        const Image<float> L = random_L(rng, w, h, rng.below(2) == 0);
        Mask fig(w, h, 1, 0), bg(w, h, 1, 0);
        const double cx = rng.uniform() * w, cy = rng.uniform() * h, rr = 2.0 + rng.uniform() * 0.4 * w;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const bool in = (x - cx) * (x - cx) + (y - cy) * (y - cy) < rr * rr;
                fig.at(x, y) = in ? 1 : 0;
                bg.at(x, y) = (!in && rng.uniform() < 0.9) ? 1 : 0;  // some pixels in neither map
            }
        fig.at(w / 2, h / 2) = 1;
        bg.at(w / 2, h / 2) = 0;
        bg.at(0, 0) = fig.at(0, 0) ? 0 : 1;
        if (!bg.at(0, 0)) bg.at(w - 1, h - 1) = fig.at(w - 1, h - 1) ? 0 : 1;
        if (camo::count_nonzero(bg.cview()) == 0) continue;
        camo::SegmentOptions o;
        o.smooth_sigma = 0;
        o.min_segment_pixels = static_cast<int>(rng.below(4));
        auto F = camo::segment(L, fig, o, &q);
        auto B = camo::segment(L, bg, o, &q);
        REQUIRE(F.ok());
        REQUIRE(B.ok());
        auto st = camo::boundary_stats(*F, *B);
        REQUIRE(st.ok());
        const std::size_t nf = F->segments.size();
        REQUIRE(st->segments.size() == nf);
        std::vector<std::map<int, double>> ff(nf), fb(nf);
        std::vector<double> total(nf, 0.0);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const int a = F->labels.at(x, y);
                if (a < 0) continue;
                const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
                for (int d = 0; d < 4; ++d) {
                    if (nx[d] < 0 || nx[d] >= w || ny[d] < 0 || ny[d] >= h) continue;
                    const int f = F->labels.at(nx[d], ny[d]), b = B->labels.at(nx[d], ny[d]);
                    if (f == a) continue;
                    if (f >= 0) {
                        ff[static_cast<std::size_t>(a)][f] += 1;
                        total[static_cast<std::size_t>(a)] += 1;
                    } else if (b >= 0) {
                        fb[static_cast<std::size_t>(a)][b] += 1;
                        total[static_cast<std::size_t>(a)] += 1;
                    }
                }
            }
        for (std::size_t i = 0; i < nf; ++i) {
            const camo::SegmentContacts& sc = st->segments[i];
            CHECK(sc.boundary_length == total[i]);
            REQUIRE(sc.figure.size() == ff[i].size());
            REQUIRE(sc.background.size() == fb[i].size());
            double fsum = 0;
            std::size_t t = 0;
            for (const auto& kv : ff[i]) {
                CHECK(sc.figure[t].id == kv.first);
                CHECK(sc.figure[t].length == kv.second);
                CHECK(sc.figure[t].fraction == doctest::Approx(kv.second / total[i]));
                fsum += sc.figure[t].fraction;
                ++t;
            }
            t = 0;
            for (const auto& kv : fb[i]) {
                CHECK(sc.background[t].id == kv.first);
                CHECK(sc.background[t].length == kv.second);
                fsum += sc.background[t].fraction;
                ++t;
            }
            if (total[i] > 0) CHECK(fsum == doctest::Approx(1.0));
        }
    }
}

TEST_CASE("segment: invalid arguments are reported with specific errors") {
    using camo::Errc;
    const Image<float> L(8, 6, 1, 50.0f);
    const Image<float> empty;
    const Mask wrong(7, 6, 1, 1), none(8, 6, 1, 0);
    const Image<float> rgb(8, 6, 3, 1.0f);
    CAMO_CHECK_ERROR(camo::segment(empty), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::segment(rgb), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::segment(L, wrong), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::segment(L, none), Errc::empty_input);
    camo::SegmentOptions o;
    o.levels = 1;
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o.levels = 65;
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o = camo::SegmentOptions();
    o.smooth_sigma = -1;
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o.smooth_sigma = std::numeric_limits<double>::quiet_NaN();
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o = camo::SegmentOptions();
    o.min_segment_fraction = 1.5;
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o = camo::SegmentOptions();
    o.min_segment_pixels = -1;
    CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
    o = camo::SegmentOptions();
    Quantization bad;
    bad.thresholds = std::vector<float>{50.0f, 40.0f};
    bad.values = std::vector<float>{1.0f, 2.0f, 3.0f};
    CAMO_CHECK_ERROR(camo::segment(L, {}, o, &bad), Errc::invalid_argument);
    bad.thresholds = std::vector<float>{50.0f};
    CAMO_CHECK_ERROR(camo::segment(L, {}, o, &bad), Errc::invalid_argument);
    Image<float> nan = L;
    nan.at(3, 2) = std::numeric_limits<float>::infinity();
    CAMO_CHECK_ERROR(camo::segment(nan), Errc::invalid_argument);
    Mask avoid(8, 6, 1, 1);
    avoid.at(3, 2) = 0;
    CHECK(camo::segment(nan, avoid).ok());  // outside the domain it is never read

    CAMO_CHECK_ERROR(camo::fit_quantization(empty), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::fit_quantization(L, wrong), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::fit_quantization(L, none), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::fit_quantization(L, {}, 1), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::fit_quantization(nan), Errc::invalid_argument);

    auto s = camo::segment(L);
    REQUIRE(s.ok());
    Segmentation other;
    CAMO_CHECK_ERROR(camo::boundary_stats(other, *s), Errc::empty_input);
    auto small = camo::segment(Image<float>(4, 4, 1, 1.0f));
    REQUIRE(small.ok());
    CAMO_CHECK_ERROR(camo::boundary_stats(*s, *small), Errc::size_mismatch);
    Segmentation corrupt = *s;
    corrupt.labels.at(1, 1) = 7;
    CAMO_CHECK_ERROR(camo::boundary_stats(corrupt, *s), Errc::invalid_argument);
#if !CAMO_NOEXCEPTION
    try {
        (void)camo::segment(L, {}, [] {
            camo::SegmentOptions t;
            t.levels = 0;
            return t;
        }());
    } catch (const camo::Error& e) {
        CHECK(std::string(e.what()).find("levels = 0") != std::string::npos);
    }
#endif
}

TEST_CASE("segment: check(SegmentOptions) reports every bad field, named with the caller's prefix") {
    using camo::Errc;
    CHECK(camo::check(camo::SegmentOptions()).ok());
    CHECK(camo::check(camo::SegmentOptions(), "segmentation").ok());
    struct Case {
        const char* message;  // the message without a prefix
        void (*set)(camo::SegmentOptions&);
    };
    const Case cases[] = {
        {"smooth_sigma = -1 is not allowed: must be a finite number in [0, 64]",
         [](camo::SegmentOptions& o) { o.smooth_sigma = -1; }},
        {"smooth_sigma = NaN is not allowed: must be a finite number in [0, 64]",
         [](camo::SegmentOptions& o) { o.smooth_sigma = std::numeric_limits<double>::quiet_NaN(); }},
        {"smooth_sigma = 65 is not allowed: must be a finite number in [0, 64]",
         [](camo::SegmentOptions& o) { o.smooth_sigma = 65; }},
        {"min_segment_fraction = 1.5 is not allowed: must be a finite number in [0, 1]",
         [](camo::SegmentOptions& o) { o.min_segment_fraction = 1.5; }},
        {"min_segment_pixels = -1 is not allowed: must be >= 0", [](camo::SegmentOptions& o) { o.min_segment_pixels = -1; }},
        {"connectivity = 7 is not allowed: must be Connectivity::four or Connectivity::eight",
         [](camo::SegmentOptions& o) { o.connectivity = static_cast<camo::Connectivity>(7); }},
    };
    const Image<float> L(8, 6, 1, 50.0f);
    for (const Case& c : cases) {
        CAPTURE(c.message);
        camo::SegmentOptions o;
        c.set(o);
        const camo::Status s = camo::check(o);
        CHECK(s.code() == Errc::invalid_argument);
        CHECK(s.message() == c.message);
        // the pipeline's prefixes
        for (const char* p : {"segmentation", "figure_segmentation"}) {
            const camo::Status sp = camo::check(o, p);
            CHECK(sp.code() == Errc::invalid_argument);
            CHECK(sp.message() == std::string(p) + "." + c.message);
        }
        // segment() reports the same error, with or without a given quantization
        CAMO_CHECK_ERROR(camo::segment(L, {}, o), Errc::invalid_argument);
        CHECK(camo_test::expected_of([&] { return camo::segment(L, {}, o); }).status().message() == c.message);
        Quantization q;
        q.thresholds = {50.0f};
        q.values = {25.0f, 75.0f};
        CHECK(camo_test::expected_of([&] { return camo::segment(L, {}, o, &q); }).status().message() == c.message);
    }
    // levels is not an option rule of check(): segment() checks it only when it fits the levels
    camo::SegmentOptions o;
    o.levels = 1;
    CHECK(camo::check(o).ok());
    CHECK(camo_test::expected_of([&] { return camo::segment(L, {}, o); }).status().message() ==
          "levels = 1 is not allowed: must be an integer in [2, 64]");
    Quantization q;
    q.thresholds = {50.0f};
    q.values = {25.0f, 75.0f};
    CHECK(camo::segment(L, {}, o, &q).ok());
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::fast_options;
using camo_test::small_scene;

TEST_CASE("fixed: a tiny smooth_sigma means no smoothing, not NaN levels") {
    // segment(): smooth_rows computes exp(-0.5 k^2 / sigma^2) with sigma^2 = 0 for sigma < ~1e-162:
    // g[0] = exp(0/0) = NaN, every smoothed value is NaN and segment() succeeds with one NaN level.
    camo::Image<float> L(16, 16, 1);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) L.at(x, y) = static_cast<float>(x * 6);
    camo::SegmentOptions so;
    so.smooth_sigma = 1e-300;
    const camo::Expected<camo::Segmentation> r = camo::segment(L.cview(), {}, so);
    REQUIRE(r.ok());
    CHECK(r.value().quant.levels() == 5);
    for (float v : r.value().quant.values) CHECK(std::isfinite(v));
    camo::Options o = fast_options();  // through the pipeline: today "given quantization value[0] = NaN"
    o.segmentation.smooth_sigma = 1e-300;
    const camo::Expected<camo::Result> p = camo::try_camouflage(small_scene(), o);
    INFO(p.status().message());
    CHECK(p.ok());
}

TEST_CASE("fixed: a huge L view is refused before allocating") {
    // segment() checks no size before allocating a vector of `height` flags: a (2^30+1)^2 view
    // allocates 1 GB and takes seconds before Image::create refuses the labels ("image of ...").
    static float fbuf[16] = {};
    const int n = (1 << 30) + 1;
    CHECK_ERROR_NAMING(camo::segment(camo::ConstImageView<float>(fbuf, n, n, 1)), Errc::limit_exceeded, "L of");
}

}  // namespace unit_segment
