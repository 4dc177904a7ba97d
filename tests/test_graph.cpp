#include "camo_test.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <tuple>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_graph {

namespace graph_test {

using camo::Image;
using camo::Mask;
using camo::Segmentation;

// A Segmentation built by hand from a label map: pixels, area and the given values.
inline Segmentation make_map(int w, int h, const std::vector<int>& lab, const std::vector<float>& values) {
    Segmentation s;
    s.labels = Image<std::int32_t>(w, h, 1, -1);
    s.segments.resize(values.size());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = lab[static_cast<std::size_t>(y * w + x)];
            s.labels.at(x, y) = a;
            if (a >= 0) ++s.segments[static_cast<std::size_t>(a)].pixels;
        }
    for (std::size_t i = 0; i < values.size(); ++i) {
        s.segments[i].value = values[i];
        s.segments[i].area = static_cast<double>(s.segments[i].pixels) / (w * h);
    }
    return s;
}

// The weights and energies recomputed from the definitions (paper, equations 1-2), by brute
// force: boundary edges by pixel recount, distances over all pixel pairs, k nearest ranked by
// (distance, longer shared boundary, id).
struct Reference {
    std::vector<std::tuple<int, int, double, bool, double>> immersion;  // f, b, d, touching, w
    std::map<std::pair<int, int>, double> standout;
    double sigma = 0;
};

inline Reference reference(const Segmentation& F, const Segmentation& B, int k, double sigma_fraction) {
    const int w = F.labels.width(), h = F.labels.height();
    const std::size_t nf = F.segments.size(), nb = B.segments.size();
    std::vector<std::map<int, double>> ff(nf), fb(nf);
    std::vector<double> total(nf, 0.0);
    int x0 = w, x1 = -1, y0 = h, y1 = -1;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = F.labels.at(x, y);
            if (a < 0) continue;
            x0 = std::min(x0, x);
            x1 = std::max(x1, x);
            y0 = std::min(y0, y);
            y1 = std::max(y1, y);
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int d = 0; d < 4; ++d) {
                if (nx[d] < 0 || nx[d] >= w || ny[d] < 0 || ny[d] >= h) continue;
                const int f = F.labels.at(nx[d], ny[d]), b = B.labels.at(nx[d], ny[d]);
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
    Reference r;
    const double bw = x1 - x0 + 1, bh = y1 - y0 + 1;
    r.sigma = sigma_fraction * std::sqrt(bw * bw + bh * bh);
    std::vector<std::int64_t> d2(nf * nb, std::numeric_limits<std::int64_t>::max());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = F.labels.at(x, y);
            if (a < 0) continue;
            for (int v = 0; v < h; ++v)
                for (int u = 0; u < w; ++u) {
                    const int b = B.labels.at(u, v);
                    if (b < 0) continue;
                    std::int64_t& e = d2[static_cast<std::size_t>(a) * nb + static_cast<std::size_t>(b)];
                    e = std::min<std::int64_t>(e, (x - u) * (x - u) + (y - v) * (y - v));
                }
        }
    for (std::size_t i = 0; i < nf; ++i) {
        std::vector<std::tuple<std::int64_t, double, int>> cand;  // (d^2, -shared, id)
        for (std::size_t j = 0; j < nb; ++j) {
            if (d2[i * nb + j] == std::numeric_limits<std::int64_t>::max()) continue;
            const auto it = fb[i].find(static_cast<int>(j));
            cand.emplace_back(d2[i * nb + j], it == fb[i].end() ? 0.0 : -it->second, static_cast<int>(j));
        }
        std::sort(cand.begin(), cand.end());
        for (std::size_t t = 0; t < cand.size() && t < static_cast<std::size_t>(k); ++t) {
            const int j = std::get<2>(cand[t]);
            const double d = std::sqrt(static_cast<double>(std::get<0>(cand[t])));
            const double shared = -std::get<1>(cand[t]);
            const double a = static_cast<double>(B.segments[static_cast<std::size_t>(j)].pixels) / (w * h);
            const bool touching = shared > 0;
            const double wt = touching ? shared / total[i] * a : a * std::exp(-d / r.sigma);
            r.immersion.emplace_back(static_cast<int>(i), j, d, touching, wt);
        }
        for (const auto& kv : ff[i]) {
            const std::size_t j = static_cast<std::size_t>(kv.first);
            if (j <= i) continue;
            const double ai = static_cast<double>(F.segments[i].pixels) / (w * h);
            const double aj = static_cast<double>(F.segments[j].pixels) / (w * h);
            const double bij = kv.second / total[i], bji = ff[j].at(static_cast<int>(i)) / total[j];
            r.standout[{static_cast<int>(i), static_cast<int>(j)}] = 0.5 * (bij * ai + bji * aj);
        }
    }
    return r;
}

inline void check_graph(const camo::LuminanceGraph& g, const Reference& r) {
    CHECK(g.sigma == doctest::Approx(r.sigma));
    REQUIRE(g.immersion.size() == r.immersion.size());
    for (std::size_t t = 0; t < r.immersion.size(); ++t) {
        const camo::ImmersionEdge& e = g.immersion[t];
        CHECK(e.f == std::get<0>(r.immersion[t]));
        CHECK(e.b == std::get<1>(r.immersion[t]));
        CHECK(e.distance == doctest::Approx(std::get<2>(r.immersion[t])));
        CHECK(e.touching == std::get<3>(r.immersion[t]));
        CHECK(e.weight == doctest::Approx(std::get<4>(r.immersion[t])).epsilon(1e-9));
    }
    REQUIRE(g.standout.size() == r.standout.size());
    std::size_t t = 0;
    for (const auto& kv : r.standout) {
        CHECK(g.standout[t].i == kv.first.first);
        CHECK(g.standout[t].j == kv.first.second);
        CHECK(g.standout[t].weight == doctest::Approx(kv.second).epsilon(1e-9));
        ++t;
    }
}

// E_I, E_S from the reference edges.
inline std::pair<double, double> reference_energy(const Reference& r, const Segmentation& F, const Segmentation& B,
                                                  const std::vector<float>& l) {
    double ei = 0, es = 0;
    for (const auto& e : r.immersion) {
        const double d = static_cast<double>(l[static_cast<std::size_t>(std::get<0>(e))]) -
                         B.segments[static_cast<std::size_t>(std::get<1>(e))].value;
        ei += std::get<4>(e) * d * d;
    }
    for (const auto& kv : r.standout) {
        const std::size_t i = static_cast<std::size_t>(kv.first.first), j = static_cast<std::size_t>(kv.first.second);
        const double d = (static_cast<double>(l[i]) - l[j]) -
                         (static_cast<double>(F.segments[i].value) - F.segments[j].value);
        es += kv.second * d * d;
    }
    return {ei, es};
}

}  // namespace graph_test

using namespace graph_test;

TEST_CASE("graph: hand-made maps, weights computed by hand") {
    // 6x4 frame.   B0 B0 B0 B1 B1 B1
    //              B0 F0 F0 F1 B1 B1
    //              B0 F0 F0 F1 B1 B1
    //              B2 B2 B2 B2 B2 B2
    const int w = 6, h = 4;
    const std::vector<int> f = {-1, -1, -1, -1, -1, -1,  //
                                -1, 0,  0,  1,  -1, -1,  //
                                -1, 0,  0,  1,  -1, -1,  //
                                -1, -1, -1, -1, -1, -1};
    const std::vector<int> b = {0,  0,  0,  1,  1,  1,  //
                                0,  -1, -1, -1, 1,  1,  //
                                0,  -1, -1, -1, 1,  1,  //
                                2,  2,  2,  2,  2,  2};
    const Segmentation F = make_map(w, h, f, {30.0f, 70.0f});
    const Segmentation B = make_map(w, h, b, {20.0f, 60.0f, 40.0f});
    // Boundaries: F0 has 8 edges (B0: 4, F1: 2, B2: 2); F1 has 6 (B1: 3, F0: 2, B2: 1).
    auto st = camo::boundary_stats(F, B);
    REQUIRE(st.ok());
    CHECK(st->segments[0].boundary_length == 8.0);
    CHECK(st->segments[1].boundary_length == 6.0);
    REQUIRE(st->segments[0].background.size() == 2);
    CHECK(st->segments[0].background[0].id == 0);
    CHECK(st->segments[0].background[0].fraction == 0.5);
    CHECK(st->segments[0].background[1].id == 2);
    CHECK(st->segments[0].background[1].fraction == 0.25);
    CHECK(st->segments[1].figure[0].fraction == doctest::Approx(1.0 / 3.0));

    const double A = 24.0, sigma = 0.1 * std::sqrt(13.0);  // figure bbox 3x2
    camo::GraphOptions o;
    o.k = 3;
    auto g = camo::build_luminance_graph(F, B, o);
    REQUIRE(g.ok());
    CHECK(g->sigma == doctest::Approx(sigma));
    CHECK(g->labels == std::vector<float>{20.0f, 40.0f, 60.0f});
    CHECK(g->figure_values == std::vector<float>{30.0f, 70.0f});
    CHECK(g->background_values == std::vector<float>{20.0f, 60.0f, 40.0f});
    REQUIRE(g->immersion.size() == 6);
    // F0: B0 (touching, b = 4/8), B2 (touching, b = 2/8), B1 (corner at sqrt 2).
    const double e = std::exp(-std::sqrt(2.0) / sigma);
    const struct {
        int f, b;
        double d;
        bool touching;
        double w;
    } want[6] = {{0, 0, 1.0, true, 0.5 * 5 / A},       {0, 2, 1.0, true, 0.25 * 6 / A},
                 {0, 1, std::sqrt(2.0), false, 7 / A * e}, {1, 1, 1.0, true, 0.5 * 7 / A},
                 {1, 2, 1.0, true, 1.0 / 6.0 * 6 / A},     {1, 0, std::sqrt(2.0), false, 5 / A * e}};
    for (int t = 0; t < 6; ++t) {
        const camo::ImmersionEdge& ie = g->immersion[static_cast<std::size_t>(t)];
        CHECK(ie.f == want[t].f);
        CHECK(ie.b == want[t].b);
        CHECK(ie.distance == doctest::Approx(want[t].d));
        CHECK(ie.touching == want[t].touching);
        CHECK(ie.weight == doctest::Approx(want[t].w));
    }
    REQUIRE(g->standout.size() == 1);
    const double ws = 0.5 * (0.25 * 4 / A + 1.0 / 3.0 * 2 / A);
    CHECK(g->standout[0].i == 0);
    CHECK(g->standout[0].j == 1);
    CHECK(g->standout[0].weight == doctest::Approx(ws));

    // Energies of l' = (40, 60), lambda = 0.6.
    const double EI = 0.5 * 5 / A * 400 + 0.25 * 6 / A * 0 + 7 / A * e * 400 + 0.5 * 7 / A * 0 +
                      1.0 / 6.0 * 6 / A * 400 + 5 / A * e * 1600;
    const double ES = ws * ((40.0 - 60.0) - (30.0 - 70.0)) * ((40.0 - 60.0) - (30.0 - 70.0));
    auto en = camo::luminance_energy(*g, {40.0f, 60.0f}, 0.6);
    REQUIRE(en.ok());
    CHECK(en->immersion == doctest::Approx(EI));
    CHECK(en->standout == doctest::Approx(ES));
    CHECK(en->total == doctest::Approx(0.6 * EI + 0.4 * ES));

    // k = 2 keeps the touching ones (longer shared boundary first); k = 1 the longest.
    o.k = 2;
    auto g2 = camo::build_luminance_graph(F, B, o);
    REQUIRE(g2.ok());
    REQUIRE(g2->immersion.size() == 4);
    CHECK(g2->immersion[0].b == 0);
    CHECK(g2->immersion[1].b == 2);
    CHECK(g2->immersion[2].b == 1);
    CHECK(g2->immersion[3].b == 2);
    o.k = 1;
    auto g1 = camo::build_luminance_graph(F, B, o);
    REQUIRE(g1.ok());
    REQUIRE(g1->immersion.size() == 2);
    CHECK(g1->immersion[0].b == 0);
    CHECK(g1->immersion[1].b == 1);
    // k larger than the background: all three.
    o.k = 50;
    auto g50 = camo::build_luminance_graph(F, B, o);
    REQUIRE(g50.ok());
    CHECK(g50->immersion.size() == 6);
    // sigma_fraction scales sigma.
    o.k = 6;
    o.sigma_fraction = 0.5;
    auto gs = camo::build_luminance_graph(F, B, o);
    REQUIRE(gs.ok());
    CHECK(gs->sigma == doctest::Approx(0.5 * std::sqrt(13.0)));
    CHECK(gs->immersion[2].weight == doctest::Approx(7 / A * std::exp(-std::sqrt(2.0) / gs->sigma)));
}

TEST_CASE("graph: weights and energies equal the definitions on random maps") {
    camo::detail::Rng rng(201);
    camo::Quantization q;
    q.thresholds = std::vector<float>{25.0f, 50.0f, 75.0f};
    q.values = std::vector<float>{12.0f, 37.0f, 62.0f, 87.0f};
    for (int iter = 0; iter < 40; ++iter) {
        const int w = 6 + static_cast<int>(rng.below(18)), h = 5 + static_cast<int>(rng.below(12));
        Image<float> L1(w, h, 1, 0.0f), L2(w, h, 1, 0.0f);
        const double fx = 0.1 + 0.5 * rng.uniform(), fy = 0.1 + 0.5 * rng.uniform();
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                L1.at(x, y) = static_cast<float>(50 + 45 * std::sin(fx * x) * std::cos(fy * y) + 5 * rng.uniform());
                L2.at(x, y) = static_cast<float>(rng.uniform() * 100.0);
            }
        Mask fig(w, h, 1, 0), bg(w, h, 1, 0);
        const double cx = w * (0.2 + 0.6 * rng.uniform()), cy = h * (0.2 + 0.6 * rng.uniform());
        const double rr = 2.0 + rng.uniform() * 0.3 * w;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const bool in = (x - cx) * (x - cx) + (y - cy) * (y - cy) < rr * rr;
                fig.at(x, y) = in ? 1 : 0;
                bg.at(x, y) = in ? 0 : 1;
            }
        fig.at(static_cast<int>(cx), static_cast<int>(cy)) = 1;
        bg.at(static_cast<int>(cx), static_cast<int>(cy)) = 0;
        bg.at(0, 0) = fig.at(0, 0) ? 0 : 1;
        if (camo::count_nonzero(bg.cview()) == 0) continue;
        camo::SegmentOptions so;
        so.smooth_sigma = 0;
        so.min_segment_fraction = 0;
        so.min_segment_pixels = static_cast<int>(rng.below(3));
        auto F = camo::segment(L1, fig, so, &q);
        auto B = camo::segment(L2, bg, so, &q);
        REQUIRE(F.ok());
        REQUIRE(B.ok());
        camo::GraphOptions o;
        o.k = 1 + static_cast<int>(rng.below(7));
        o.sigma_fraction = 0.05 + 0.3 * rng.uniform();
        auto g = camo::build_luminance_graph(*F, *B, o);
        REQUIRE(g.ok());
        const Reference r = reference(*F, *B, o.k, o.sigma_fraction);
        check_graph(*g, r);
        // Labels: the distinct background values, ascending.
        std::vector<float> lb;
        for (const auto& s : B->segments) lb.push_back(s.value);
        std::sort(lb.begin(), lb.end());
        lb.erase(std::unique(lb.begin(), lb.end()), lb.end());
        CHECK(g->labels == lb);
        // Energies of random assignments; the labeling problem has the same energy.
        const double lambda = rng.uniform();
        auto p = camo::to_labeling_problem(*g, lambda);
        REQUIRE(p.ok());
        CHECK(p->num_nodes == static_cast<int>(F->segments.size()));
        CHECK(p->labels.size() == lb.size());
        for (int rep = 0; rep < 5; ++rep) {
            std::vector<int> x(F->segments.size());
            std::vector<float> l(x.size());
            for (std::size_t i = 0; i < x.size(); ++i) {
                x[i] = static_cast<int>(rng.below(lb.size()));
                l[i] = lb[static_cast<std::size_t>(x[i])];
            }
            auto en = camo::luminance_energy(*g, l, lambda);
            REQUIRE(en.ok());
            const auto ref = reference_energy(r, *F, *B, l);
            CHECK(en->immersion == doctest::Approx(ref.first).epsilon(1e-9));
            CHECK(en->standout == doctest::Approx(ref.second).epsilon(1e-9));
            CHECK(en->total == doctest::Approx(lambda * ref.first + (1 - lambda) * ref.second).epsilon(1e-9));
            CHECK(camo::labeling_energy(*p, x) == doctest::Approx(en->total).epsilon(1e-9));
        }
    }
}

TEST_CASE("graph: labeling problem energy equals luminance energy for every assignment") {
    camo::detail::Rng rng(202);
    camo::Quantization q;
    q.thresholds = std::vector<float>{33.0f, 66.0f};
    q.values = std::vector<float>{15.0f, 50.0f, 85.0f};
    Image<float> L1(10, 8, 1, 0.0f), L2(10, 8, 1, 0.0f);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 10; ++x) {
            L1.at(x, y) = static_cast<float>((x / 2 + y / 3) % 3 * 33 + 10);
            L2.at(x, y) = static_cast<float>(rng.uniform() * 100.0);
        }
    Mask fig(10, 8, 1, 0), bg(10, 8, 1, 1);
    for (int y = 2; y < 6; ++y)
        for (int x = 2; x < 8; ++x) {
            fig.at(x, y) = 1;
            bg.at(x, y) = 0;
        }
    camo::SegmentOptions so;
    so.smooth_sigma = 0;
    so.min_segment_pixels = 0;
    so.min_segment_fraction = 0;
    auto F = camo::segment(L1, fig, so, &q);
    auto B = camo::segment(L2, bg, so, &q);
    REQUIRE(F.ok());
    REQUIRE(B.ok());
    auto g = camo::build_luminance_graph(*F, *B);
    REQUIRE(g.ok());
    const std::size_t n = F->segments.size(), L = g->labels.size();
    REQUIRE(n <= 8);
    const double lambdas[] = {0.0, 0.3, 1.0};
    for (double lambda : lambdas) {
        auto p = camo::to_labeling_problem(*g, lambda);
        REQUIRE(p.ok());
        std::vector<int> x(n, 0);
        std::size_t count = 0;
        while (true) {
            std::vector<float> l(n);
            for (std::size_t i = 0; i < n; ++i) l[i] = g->labels[static_cast<std::size_t>(x[i])];
            auto en = camo::luminance_energy(*g, l, lambda);
            REQUIRE(en.ok());
            CHECK(camo::labeling_energy(*p, x) == doctest::Approx(en->total).epsilon(1e-9));
            ++count;
            std::size_t i = 0;
            while (i < n && ++x[i] == static_cast<int>(L)) x[i++] = 0;
            if (i == n) break;
        }
        CHECK(count > 1);
    }
}

TEST_CASE("graph: invalid arguments") {
    using camo::Errc;
    const std::vector<int> f = {0, 0, -1, -1}, b = {-1, -1, 0, 1};
    const Segmentation F = make_map(2, 2, f, {30.0f});
    const Segmentation B = make_map(2, 2, b, {20.0f, 60.0f});
    Segmentation empty;
    const Segmentation other = make_map(4, 1, {0, 0, 0, 0}, {10.0f});
    camo::GraphOptions o;
    CHECK(camo::build_luminance_graph(F, B, o).ok());
    CAMO_CHECK_ERROR(camo::build_luminance_graph(empty, B, o), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, empty, o), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, other, o), Errc::size_mismatch);
    o.k = 0;
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, B, o), Errc::invalid_argument);
    o = camo::GraphOptions();
    o.sigma_fraction = 0;
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, B, o), Errc::invalid_argument);
    o.sigma_fraction = -0.1;
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, B, o), Errc::invalid_argument);
    o.sigma_fraction = std::numeric_limits<double>::quiet_NaN();
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, B, o), Errc::invalid_argument);
    o.sigma_fraction = std::numeric_limits<double>::infinity();
    CAMO_CHECK_ERROR(camo::build_luminance_graph(F, B, o), Errc::invalid_argument);
    auto g = camo::build_luminance_graph(F, B);
    REQUIRE(g.ok());
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {}, 0.5), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {20.0f, 30.0f}, 0.5), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {20.0f}, -0.1), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {20.0f}, 1.5), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {20.0f}, std::numeric_limits<double>::quiet_NaN()),
                     Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::luminance_energy(*g, {std::numeric_limits<float>::quiet_NaN()}, 0.5),
                     Errc::invalid_argument);
    CHECK(camo::luminance_energy(*g, {20.0f}, 0.0).ok());
    CHECK(camo::luminance_energy(*g, {20.0f}, 1.0).ok());
    CAMO_CHECK_ERROR(camo::to_labeling_problem(*g, 1.0001), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::to_labeling_problem(*g, std::numeric_limits<double>::quiet_NaN()), Errc::invalid_argument);
    camo::LuminanceGraph broken = *g;
    broken.immersion[0].b = 9;
    CAMO_CHECK_ERROR(camo::to_labeling_problem(broken, 0.5), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::luminance_energy(broken, {20.0f}, 0.5), Errc::invalid_argument);
    camo::LuminanceGraph nolabels = *g;
    nolabels.labels.clear();
    CAMO_CHECK_ERROR(camo::to_labeling_problem(nolabels, 0.5), Errc::empty_input);
}

TEST_CASE("graph: check(GraphOptions) names the field, with the prefix") {
    using camo::Errc;
    camo::GraphOptions o;
    CHECK(camo::check(o).ok());
    o.k = 0;
    CHECK(camo::check(o).code() == Errc::invalid_argument);
    CHECK(camo::check(o).message().find("k = 0 is not allowed") == 0);
    CHECK(camo::check(o, "graph").message().find("graph.k = 0 is not allowed") == 0);
    o = camo::GraphOptions();
    o.sigma_fraction = std::numeric_limits<double>::quiet_NaN();
    CHECK(camo::check(o).code() == Errc::invalid_argument);
    CHECK(camo::check(o).message().find("sigma_fraction = NaN") == 0);
    CHECK(camo::check(o, "luminance.graph").message().find("luminance.graph.sigma_fraction = NaN") == 0);
}

// (the luminance stage, luminance.hpp, is built on the graph: its entry points' errors are here)
TEST_CASE("luminance: check(LuminanceOptions) and every entry point report a bad argument") {
    using camo::Errc;
    camo::LuminanceOptions lo;
    CHECK(camo::check(lo).ok());
    lo.lambda = 2;
    CHECK(camo::check(lo).code() == Errc::invalid_argument);
    CHECK(camo::check(lo).message().find("lambda = 2") == 0);
    CHECK(camo::check(lo, "luminance").message().find("luminance.lambda = 2") == 0);
    lo = camo::LuminanceOptions();
    lo.max_sweeps = 0;
    CHECK(camo::check(lo).message().find("max_sweeps = 0") == 0);
    lo = camo::LuminanceOptions();
    lo.local_area_radius = -1;
    CHECK(camo::check(lo).message().find("local_area_radius = -1") == 0);
    lo = camo::LuminanceOptions();
    lo.graph.sigma_fraction = 1e300;
    CHECK(camo::check(lo, "p").message().find("p.graph.sigma_fraction = ") == 0);

    // a 16 x 16 scene: four vertical bands, the figure a square in the middle
    Image<float> L(16, 16, 1);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) L.at(x, y) = static_cast<float>((x / 4) * 20 + (y / 8) * 7);
    Mask fig(16, 16, 1, 0), out(16, 16, 1, 255);
    for (int y = 4; y < 12; ++y)
        for (int x = 4; x < 12; ++x) fig.at(x, y) = 255, out.at(x, y) = 0;
    const Segmentation bg = camo::segment(L.cview(), out.cview());
    camo::LuminanceOptions ok;
    REQUIRE(camo::assign_luminance(L.cview(), fig.cview(), bg, ok).ok());
    const Image<float> small(8, 8, 1, 10.0f);
    lo = camo::LuminanceOptions();
    lo.lambda = -0.5;
    CAMO_CHECK_ERROR(camo::prepare_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::assign_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::prepare_luminance(small.cview(), fig.cview(), bg, ok), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::prepare_luminance(L.cview(), camo::ConstImageView<std::uint8_t>(), bg, ok),
                     Errc::empty_input);
    CAMO_CHECK_ERROR(camo::assign_luminance(L.cview(), fig.cview(), Segmentation(), ok), Errc::empty_input);
    // the figure's segmentation options are checked as segment() checks them
    lo = camo::LuminanceOptions();
    lo.segmentation.levels = 1;
    CAMO_CHECK_ERROR(camo::prepare_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument);
    lo = camo::LuminanceOptions();
    lo.segmentation.smooth_sigma = -1;
    CAMO_CHECK_ERROR(camo::assign_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument);
    lo = camo::LuminanceOptions();
    lo.graph.k = 0;
    CAMO_CHECK_ERROR(camo::prepare_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument);
    // solve_luminance: its options, then the prepared graph
    camo::FigureLuminance fl = camo::prepare_luminance(L.cview(), fig.cview(), bg, ok);
    lo = camo::LuminanceOptions();
    lo.max_sweeps = 0;
    CAMO_CHECK_ERROR(camo::solve_luminance(fl, lo), Errc::invalid_argument);
    lo = camo::LuminanceOptions();
    lo.lambda = std::numeric_limits<double>::quiet_NaN();
    CAMO_CHECK_ERROR(camo::solve_luminance(fl, lo), Errc::invalid_argument);
    camo::FigureLuminance nolabels = fl;
    nolabels.graph.labels.clear();
    CAMO_CHECK_ERROR(camo::solve_luminance(nolabels, ok), Errc::empty_input);
    camo::FigureLuminance nan_weight = fl;
    REQUIRE(!nan_weight.graph.immersion.empty());
    nan_weight.graph.immersion[0].weight = std::numeric_limits<double>::quiet_NaN();
    CAMO_CHECK_ERROR(camo::solve_luminance(nan_weight, ok), Errc::invalid_argument);  // validate(problem)
    CHECK(camo::solve_luminance(fl, ok).ok());
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::kNaN;
using camo_test::status_of_call;

TEST_CASE("fixed: local_area_radius and sigma_fraction are range-checked") {
    // prepare_luminance (luminance.hpp, local_counts): static_cast<int>(std::ceil(radius * g.sigma))
    // with radius NaN, infinite or huge (or sigma_fraction = 1e300) is undefined behaviour.
    camo::Image<float> L(16, 16, 1);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) L.at(x, y) = static_cast<float>((x / 4) * 20);
    camo::Mask fig(16, 16, 1, 0), out(16, 16, 1, 255);
    for (int y = 4; y < 12; ++y)
        for (int x = 4; x < 12; ++x) fig.at(x, y) = 255, out.at(x, y) = 0;
    const camo::Segmentation bg = camo::segment(L.cview(), out.cview());
    camo::LuminanceOptions lo;
    lo.local_area = true;
    lo.local_area_radius = kNaN;
    CHECK_ERROR_NAMING(camo::assign_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument,
                       "local_area_radius");
    lo.local_area_radius = 3;
    lo.graph.sigma_fraction = 1e300;
    CHECK_ERROR_NAMING(camo::assign_luminance(L.cview(), fig.cview(), bg, lo), Errc::invalid_argument,
                       "sigma_fraction");
}

TEST_CASE("fixed: assign_luminance with an empty figure mask") {
    // prepare_luminance: segment() takes an empty mask as "all pixels", then the contrast loop
    // reads figure_mask.at(x, y) on the empty view: a null pointer dereference. Either refuse an
    // empty mask (empty_input naming figure_mask) or treat it as all pixels there too.
    camo::Image<float> L(16, 16, 1);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) L.at(x, y) = static_cast<float>((x / 4) * 20);
    const camo::Segmentation bg = camo::segment(L.cview());
    const camo::Status st =
        status_of_call([&] { return camo::assign_luminance(L.cview(), {}, bg, camo::LuminanceOptions()); });
    CHECK((st.ok() || st.code() == Errc::empty_input));
}

TEST_CASE("luminance: textured labels leave out a smooth level that is not under the figure") {
    // a smooth bright sky above textured rock; the figure (bright left half, dark right half)
    // sits on the rock, near enough to the sky that the local labels offer the sky's level
    const int W = 160, H = 120;
    camo::detail::Rng rng(31);
    camo::Image<std::uint8_t> bg(W, H, 3);
    auto sky = [](int, int y) { return y < 30; };
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = sky(x, y) ? 232 + int(rng.below(2)) : 50 + int(rng.below(130));
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(v);
        }
    camo::Image<std::uint8_t> fig(50, 50, 4, 0);
    for (int y = 0; y < 50; ++y)
        for (int x = 0; x < 50; ++x)
            if ((x - 24.5) * (x - 24.5) + (y - 24.5) * (y - 24.5) <= 22.0 * 22.0) {
                for (int c = 0; c < 3; ++c) fig.at(x, y, c) = std::uint8_t(x < 25 ? 240 : 30);
                fig.at(x, y, 3) = 255;
            }
    camo::Placement at;
    at.x = 80;
    at.y = 62;
    // the stage: the labels with and without the background's L*, and the brute force
    const camo::Image<float> bgL = camo::to_luminance(bg.cview());
    const camo::PlacedFigure pf = camo::place_figure(fig.cview(), {}, at, W, H).value();
    const camo::Image<float> figL = camo::to_luminance(pf.rgb.cview());
    camo::Mask outside(W, H, 1, 0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) outside.at(x, y) = pf.mask.at(x, y) ? 0 : 255;
    const camo::Segmentation seg = camo::segment(bgL.cview(), outside.cview());
    camo::LuminanceOptions lo;
    lo.local_labels = true;
    const camo::ConstImageView<float> bgv = bgL.cview();
    const camo::FigureLuminance plain =
        camo::detail::prepare_luminance_impl(figL.cview(), pf.mask.cview(), seg, lo, {}).value();
    const camo::FigureLuminance textured =
        camo::detail::prepare_luminance_impl(figL.cview(), pf.mask.cview(), seg, lo, {}, &bgv).value();
    float sky_level = 0;
    for (const camo::Segment& s : seg.segments)
        if (s.pixels > 0 && s.bbox.y < 5) sky_level = s.value;
    auto offers = [](const camo::FigureLuminance& f, float v) {
        return std::find(f.graph.labels.begin(), f.graph.labels.end(), v) != f.graph.labels.end();
    };
    REQUIRE(offers(plain, sky_level));  // the local labels keep it: the sky is near
    CHECK_FALSE(offers(textured, sky_level));
    CHECK(textured.graph.labels.size() == plain.graph.labels.size() - 1);
    {
        // label_textures against a brute force: per label, its pixels of the local box one by one
        const camo::detail::LabelTextures t = camo::detail::label_textures(
            plain.graph, plain.segmentation, seg, bgv, pf.mask.cview(), lo.local_area_radius);
        const camo::Rect fb = camo::mask_bbox(pf.mask.cview());
        const int R = int(std::ceil(lo.local_area_radius * plain.graph.sigma));
        auto fine = [&](int x, int y) {
            double m = 0;
            for (int v = y - 1; v <= y + 1; ++v)
                for (int u = x - 1; u <= x + 1; ++u) m += bgL.at(u, v);
            return std::fabs(bgL.at(x, y) - m / 9);
        };
        double su = 0, nu = 0, pixels = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) pixels += pf.mask.at(x, y) != 0;
        for (std::size_t l = 0; l < plain.graph.labels.size(); ++l) {
            double s = 0, n = 0, foot = 0;
            for (int y = std::max(1, fb.y - R); y < std::min(H - 1, fb.bottom() + R); ++y)
                for (int x = std::max(1, fb.x - R); x < std::min(W - 1, fb.right() + R); ++x) {
                    if (l == 0 && pf.mask.at(x, y)) {
                        su += fine(x, y);
                        nu += 1;
                    }
                    if (pf.mask.at(x, y) &&
                        seg.quant.values[std::size_t(seg.quant.level_of(bgL.at(x, y)))] == plain.graph.labels[l])
                        foot += 1;
                    const int id = seg.labels.at(x, y);
                    if (id >= 0 && seg.segments[std::size_t(id)].value == plain.graph.labels[l]) {
                        s += fine(x, y);
                        n += 1;
                    }
                }
            CHECK(t.texture[l] == doctest::Approx(n > 0 ? s / n : 0.0).epsilon(1e-9));
            CHECK(t.footprint[l] * pixels == doctest::Approx(foot).epsilon(1e-9));
        }
        CHECK(t.under == doctest::Approx(su / nu).epsilon(1e-9));
        CHECK(t.texture[std::size_t(std::find(plain.graph.labels.begin(), plain.graph.labels.end(), sky_level) -
                                    plain.graph.labels.begin())] < camo::detail::kSmoothLabel * t.under);
    }
    // the pipeline: with textured labels no figure pixel is synthesised from the sky
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), at);
    camo::Options o;
    o.difficulty = camo::Difficulty::easy;
    CHECK(o.textured_labels);  // on by default
    auto from_sky = [&](const camo::Result& r) {
        double k = 0, n = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if (r.answer_key.at(x, y)) {
                    const std::int32_t p = r.provenance.at(x, y);
                    k += p >= 0 && sky(p % W, p / W);
                    n += 1;
                }
        return k / n;
    };
    const double with = from_sky(camo::camouflage(scene, o).value());
    o.textured_labels = false;
    const double without = from_sky(camo::camouflage(scene, o).value());
    INFO("share of the figure from the sky: with textured labels " << with << ", without " << without);
    CHECK(without > 0.1);
    CHECK(with < 0.02);
}

}  // namespace unit_graph
