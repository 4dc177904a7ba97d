#include "camo_test.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_distance {

namespace dist_test {

using camo::Image;
using camo::Mask;
using camo::Segmentation;

// Squared closest distance for every segment pair, by brute force over all pixel pairs.
// Entry [i * nb + j]; max() when a segment has no pixel.
inline std::vector<std::int64_t> brute_all_pairs(const Segmentation& a, const Segmentation& b) {
    const int w = a.labels.width(), h = a.labels.height();
    const std::size_t na = a.segments.size(), nb = b.segments.size();
    std::vector<std::int64_t> d(na * nb, std::numeric_limits<std::int64_t>::max());
    std::vector<std::pair<int, int>> pa, pb;
    std::vector<int> la, lb;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (a.labels.at(x, y) >= 0) {
                pa.emplace_back(x, y);
                la.push_back(a.labels.at(x, y));
            }
            if (b.labels.at(x, y) >= 0) {
                pb.emplace_back(x, y);
                lb.push_back(b.labels.at(x, y));
            }
        }
    for (std::size_t p = 0; p < pa.size(); ++p)
        for (std::size_t q = 0; q < pb.size(); ++q) {
            const std::int64_t dx = pa[p].first - pb[q].first, dy = pa[p].second - pb[q].second;
            std::int64_t& e = d[static_cast<std::size_t>(la[p]) * nb + static_cast<std::size_t>(lb[q])];
            e = std::min(e, dx * dx + dy * dy);
        }
    return d;
}

inline Image<float> pattern(camo::detail::Rng& rng, int w, int h, bool many_small) {
    Image<float> L(w, h, 1, 0.0f);
    const double fx = 0.05 + 0.3 * rng.uniform(), fy = 0.05 + 0.3 * rng.uniform(), ph = 6.3 * rng.uniform();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            L.at(x, y) = many_small ? static_cast<float>(rng.uniform() * 100.0)
                                    : static_cast<float>(50.0 + 45.0 * std::sin(fx * x + ph) * std::cos(fy * y));
    return L;
}

inline camo::Quantization levels() {
    camo::Quantization q;
    q.thresholds = std::vector<float>{20.0f, 40.0f, 60.0f, 80.0f};
    q.values = std::vector<float>{10.0f, 30.0f, 50.0f, 70.0f, 90.0f};
    return q;
}

// A figure map (inside a random disc) and a background map (outside it, with a few holes).
inline void random_pair(camo::detail::Rng& rng, int w, int h, Segmentation& F, Segmentation& B) {
    const bool many_small = rng.below(2) == 0;
    const Image<float> L1 = pattern(rng, w, h, many_small), L2 = pattern(rng, w, h, rng.below(2) == 0);
    Mask fig(w, h, 1, 0), bg(w, h, 1, 0);
    const double cx = rng.uniform() * w, cy = rng.uniform() * h, rr = 1.5 + rng.uniform() * 0.45 * w;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool in = (x - cx) * (x - cx) + (y - cy) * (y - cy) < rr * rr;
            fig.at(x, y) = in ? 1 : 0;
            bg.at(x, y) = (!in && rng.uniform() < 0.95) ? 1 : 0;
        }
    fig.at(0, 0) = 1;
    bg.at(0, 0) = 0;
    bg.at(w - 1, h - 1) = 1;
    fig.at(w - 1, h - 1) = 0;
    camo::SegmentOptions o;
    o.smooth_sigma = 0;
    o.min_segment_fraction = 0;
    o.min_segment_pixels = many_small ? static_cast<int>(rng.below(3)) : 0;
    const camo::Quantization q = levels();
    auto f = camo::segment(L1, fig, o, &q);
    auto b = camo::segment(L2, bg, o, &q);
    REQUIRE(f.ok());
    REQUIRE(b.ok());
    F = std::move(f).value();
    B = std::move(b).value();
}

// Checks nearest_segments and closest_distance against the brute-force table (one assertion
// per table, so that failures stay readable and the test stays fast under sanitizers).
inline void check_against_brute(const Segmentation& F, const Segmentation& B, std::size_t pair_stride = 1) {
    const std::vector<std::int64_t> d = brute_all_pairs(F, B);
    const std::size_t nf = F.segments.size(), nb = B.segments.size();
    std::size_t bad_pairs = 0;
    for (std::size_t i = 0; i < nf; ++i)
        for (std::size_t j = i % pair_stride; j < nb; j += pair_stride) {
            auto c = camo::detail::closest_distance(F, static_cast<int>(i), B, static_cast<int>(j));
            REQUIRE(c.ok());
            const std::int64_t e = d[i * nb + j];
            const double want = e == std::numeric_limits<std::int64_t>::max()  // a segment without pixels
                                    ? std::numeric_limits<double>::infinity()
                                    : std::sqrt(static_cast<double>(e));
            if (*c != want) ++bad_pairs;
        }
    CHECK(bad_pairs == 0);
    const int ks[] = {1, 2, 6, 1000};
    for (int k : ks) {
        auto nn = camo::detail::nearest_segments(F, B, k);
        REQUIRE(nn.ok());
        REQUIRE(nn->size() == nf);
        std::size_t bad_lists = 0;
        for (std::size_t i = 0; i < nf; ++i) {
            std::vector<std::pair<std::int64_t, int>> all, got;
            for (std::size_t j = 0; j < nb; ++j)
                if (d[i * nb + j] != std::numeric_limits<std::int64_t>::max())
                    all.emplace_back(d[i * nb + j], static_cast<int>(j));
            std::sort(all.begin(), all.end());
            all.resize(std::min(all.size(), static_cast<std::size_t>(k)));
            for (const auto& n : (*nn)[i]) {
                got.emplace_back(n.distance_sq, n.id);
                if (n.distance != std::sqrt(static_cast<double>(n.distance_sq))) ++bad_lists;
            }
            if (got != all) ++bad_lists;
        }
        CHECK(bad_lists == 0);
    }
}

}  // namespace dist_test

using namespace dist_test;

TEST_CASE("distance: closest distances and k nearest segments equal brute force (small maps)") {
    camo::detail::Rng rng(101);
    for (int iter = 0; iter < 80; ++iter) {
        const int w = 2 + static_cast<int>(rng.below(22)), h = 2 + static_cast<int>(rng.below(16));
        Segmentation F, B;
        random_pair(rng, w, h, F, B);
        check_against_brute(F, B);
        // A segmentation against itself: every segment is its own nearest, at distance 0.
        if (iter % 4 == 0) check_against_brute(B, B);
    }
}

TEST_CASE("distance: brute force on larger maps with many segments (pruning paths)") {
    camo::detail::Rng rng(102);
    for (int iter = 0; iter < 6; ++iter) {
        const int w = 50 + static_cast<int>(rng.below(20)), h = 36 + static_cast<int>(rng.below(14));
        Segmentation F, B;
        random_pair(rng, w, h, F, B);
        check_against_brute(F, B, 37);  // closest_distance on a sample of the pairs
    }
}

TEST_CASE("distance: a small figure in a large frame (windowed search rounds) equals brute force") {
    camo::detail::Rng rng(103);
    const camo::Quantization q = levels();
    for (int iter = 0; iter < 8; ++iter) {
        const int w = 160 + static_cast<int>(rng.below(60)), h = 120 + static_cast<int>(rng.below(40));
        const int r = 2 + static_cast<int>(rng.below(6));
        const int cx = r + static_cast<int>(rng.below(static_cast<std::uint64_t>(w - 2 * r)));
        const int cy = r + static_cast<int>(rng.below(static_cast<std::uint64_t>(h - 2 * r)));
        Mask fig(w, h, 1, 0), bg(w, h, 1, 1);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) {
                    fig.at(x, y) = 1;
                    bg.at(x, y) = 0;
                }
        // Few large background segments (slow stripes), so the k-th nearest is often far away.
        Image<float> Lb(w, h, 1, 0.0f), Lf(w, h, 1, 0.0f);
        const double f = 0.01 + 0.03 * rng.uniform(), g = 0.01 + 0.03 * rng.uniform();
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                Lb.at(x, y) = static_cast<float>(50.0 + 49.0 * std::sin(f * x + g * y * (iter % 2 ? 3.0 : 0.3)));
                Lf.at(x, y) = static_cast<float>(rng.uniform() * 100.0);
            }
        camo::SegmentOptions o;
        o.smooth_sigma = 0;
        o.min_segment_fraction = 0;
        o.min_segment_pixels = 0;
        auto F = camo::segment(Lf, fig, o, &q);
        auto B = camo::segment(Lb, bg, o, &q);
        REQUIRE(F.ok());
        REQUIRE(B.ok());
        check_against_brute(*F, *B, 7);
    }
}

TEST_CASE("distance: overlapping maps, touching and diagonal segments") {
    // Map A: left half 0, right half 1 (6x4). Map B: one segment in the middle columns, one at
    // the far right column, one diagonal pixel.
    Segmentation A, B;
    A.labels = Image<std::int32_t>(6, 4, 1, -1);
    B.labels = Image<std::int32_t>(6, 4, 1, -1);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 6; ++x) A.labels.at(x, y) = x < 3 ? 0 : 1;
    A.segments.resize(2);
    B.labels.at(2, 1) = 0;
    B.labels.at(3, 1) = 0;  // overlaps both segments of A
    B.labels.at(5, 3) = 1;  // inside A's segment 1; 3 columns from segment 0
    B.segments.resize(2);
    auto d00 = camo::detail::closest_distance(A, 0, B, 0);
    auto d01 = camo::detail::closest_distance(A, 0, B, 1);
    auto d11 = camo::detail::closest_distance(A, 1, B, 1);
    REQUIRE(d00.ok());
    CHECK(*d00 == 0.0);
    CHECK(*d01 == 3.0);
    CHECK(*d11 == 0.0);
    check_against_brute(A, B);
    check_against_brute(B, A);
    check_against_brute(A, A);

    // Touching (4-neighbours) gives 1, touching only at a corner gives sqrt(2).
    Segmentation C;
    C.labels = Image<std::int32_t>(4, 4, 1, -1);
    C.labels.at(0, 0) = 0;
    C.labels.at(1, 0) = 1;
    C.labels.at(2, 1) = 2;
    C.segments.resize(3);
    CHECK(*camo::detail::closest_distance(C, 0, C, 1) == 1.0);
    CHECK(*camo::detail::closest_distance(C, 1, C, 2) == std::sqrt(2.0));
    CHECK(*camo::detail::closest_distance(C, 0, C, 2) == std::sqrt(5.0));
    // A segment id without pixels is infinitely far and never a neighbour.
    C.segments.resize(4);
    CHECK(*camo::detail::closest_distance(C, 0, C, 3) == std::numeric_limits<double>::infinity());
    auto nn = camo::detail::nearest_segments(C, C, 10);
    REQUIRE(nn.ok());
    CHECK((*nn)[0].size() == 3);
    CHECK((*nn)[3].empty());
    CHECK((*nn)[0][0].id == 0);
    CHECK((*nn)[0][1].id == 1);
    CHECK((*nn)[0][2].id == 2);
    // A single segment covering the whole image (no boundary pixel) against itself.
    Segmentation D;
    D.labels = Image<std::int32_t>(4, 4, 1, 0);
    D.segments.resize(1);
    CHECK(*camo::detail::closest_distance(D, 0, D, 0) == 0.0);
    check_against_brute(D, D);
    check_against_brute(D, C);
    check_against_brute(C, D);
}

TEST_CASE("distance: ties go to the lower id") {
    // Figure pixel in the middle; four background pixels at distance 2 in all directions.
    Segmentation F, B;
    F.labels = Image<std::int32_t>(5, 5, 1, -1);
    B.labels = Image<std::int32_t>(5, 5, 1, -1);
    F.labels.at(2, 2) = 0;
    F.segments.resize(1);
    B.labels.at(2, 0) = 3;
    B.labels.at(0, 2) = 1;
    B.labels.at(4, 2) = 0;
    B.labels.at(2, 4) = 2;
    B.labels.at(4, 4) = 4;
    B.segments.resize(5);
    auto nn = camo::detail::nearest_segments(F, B, 3);
    REQUIRE(nn.ok());
    REQUIRE((*nn)[0].size() == 3);
    CHECK((*nn)[0][0].id == 0);
    CHECK((*nn)[0][1].id == 1);
    CHECK((*nn)[0][2].id == 2);
    CHECK((*nn)[0][2].distance == 2.0);
}

TEST_CASE("distance: invalid arguments") {
    using camo::Errc;
    Segmentation A, empty;
    A.labels = Image<std::int32_t>(4, 3, 1, 0);
    A.segments.resize(1);
    Segmentation other;
    other.labels = Image<std::int32_t>(5, 3, 1, 0);
    other.segments.resize(1);
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(A, A, 0), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(A, other, 3), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(empty, A, 3), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(A, empty, 3), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::detail::closest_distance(A, 1, A, 0), Errc::out_of_bounds);
    CAMO_CHECK_ERROR(camo::detail::closest_distance(A, 0, A, -1), Errc::out_of_bounds);
    CAMO_CHECK_ERROR(camo::detail::closest_distance(A, 0, other, 0), Errc::size_mismatch);
    Segmentation corrupt = A;
    corrupt.labels.at(2, 1) = 5;
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(corrupt, A, 1), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::detail::nearest_segments(A, corrupt, 1), Errc::invalid_argument);
    corrupt.labels.at(2, 1) = -2;
    CAMO_CHECK_ERROR(camo::detail::closest_distance(corrupt, 0, A, 0), Errc::invalid_argument);
}

TEST_CASE("distance: the engines return the entry points' errors without raising") {
    using camo::Errc;
    Segmentation A, empty;
    A.labels = Image<std::int32_t>(4, 3, 1, 0);
    A.segments.resize(1);
    const auto nn = camo::detail::nearest_segments_impl(A, A, 0);
    CHECK(nn.status().code() == Errc::invalid_argument);
    CHECK(nn.status().message() == "k = 0 is not allowed: must be at least 1");
    CHECK(camo::detail::nearest_segments_impl(empty, A, 1).status().code() == Errc::empty_input);
    const auto cd = camo::detail::closest_distance_impl(A, 0, A, 3);
    CHECK(cd.status().code() == Errc::out_of_bounds);
    CHECK(cd.status().message() == "j = 3 is not allowed: must be a segment id in [0, 1)");
    CHECK(camo::detail::closest_distance_impl(A, 0, A, 0).value() == 0.0);
    CHECK(camo::detail::nearest_segments_impl(A, A, 2).value().size() == 1);
    CAMO_CHECK_ERROR(camo::detail::closest_distance(empty, 0, A, 0), Errc::empty_input);
}

}  // namespace unit_distance
