#include "camo_test.hpp"


#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_distractors {

// Tests of the distracting segments (distractors.hpp) against a brute-force recount of the
// footprints and the eligibility rules, and the invariants the issue asks for: nesting across
// ratios, critical and outside pixels untouched, painted pixels at their segment's level.

namespace distract_test {

using camo::ConstImageView;
using camo::DistractorOptions;
using camo::DistractorPlan;
using camo::Image;
using camo::Mask;
using camo::Segmentation;

// A hand-made segmentation: blocks of bw x bh pixels, one segment each, values cycling through
// five levels. Optionally a few blocks are split in two (irregular shapes).
Segmentation blocks(int w, int h, int bw, int bh) {
    Segmentation s;
    s.labels = Image<std::int32_t>(w, h, 1, -1);
    const int nx = (w + bw - 1) / bw, ny = (h + bh - 1) / bh;
    const float levels[5] = {12.5f, 31.0f, 48.25f, 66.0f, 88.5f};
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            camo::Segment sg;
            sg.level = (i * 3 + j * 2) % 5;
            sg.value = levels[sg.level];
            s.segments.push_back(sg);
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) s.labels.at(x, y) = (y / bh) * nx + (x / bw);
    for (auto& sg : s.segments) sg.pixels = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) ++s.segments[std::size_t(s.labels.at(x, y))].pixels;
    s.domain = camo::Rect{0, 0, w, h};
    return s;
}

Mask disc(int w, int h, double cx, double cy, double r) { return camo_test::disc_mask(w, h, cx, cy, r); }

// Brute-force eligibility: the rules of the file comment, recounted independently.
std::vector<std::int32_t> expected_candidates(const Segmentation& s, const Mask& fig, const Mask& crit,
                                              const DistractorOptions& o, std::vector<std::size_t>& foot_out) {
    const std::size_t n = s.segments.size();
    std::vector<std::size_t> foot(n, 0), paint(n, 0), touch(n, 0);
    std::size_t nf = 0;
    for (int y = 0; y < fig.height(); ++y)
        for (int x = 0; x < fig.width(); ++x) {
            if (!fig.at(x, y)) continue;
            ++nf;
            const std::size_t id = std::size_t(s.labels.at(x, y));
            ++foot[id];
            const bool c = !crit.empty() && crit.at(x, y);
            if (c) ++touch[id];
            else ++paint[id];
        }
    std::vector<std::int32_t> r;
    const double minp = std::max<double>(o.min_overlap_pixels, std::ceil(o.min_overlap_fraction * double(nf)));
    for (std::size_t i = 0; i < n; ++i) {
        if (foot[i] == 0 || paint[i] == 0) continue;
        if (double(paint[i]) < minp) continue;
        if (double(foot[i]) > o.max_segment_fraction_of_figure * double(nf)) continue;
        if (o.skip_segments_touching_critical && touch[i]) continue;
        r.push_back(std::int32_t(i));
    }
    foot_out = foot;
    return r;
}

bool is_prefix(const std::vector<std::int32_t>& a, const std::vector<std::int32_t>& b) {
    return a.size() <= b.size() && std::equal(a.begin(), a.end(), b.begin());
}

struct Fixture {
    Segmentation seg = blocks(96, 80, 9, 7);
    Mask fig = disc(96, 80, 45.3, 38.7, 27.0);
    Mask crit = disc(96, 80, 52.0, 33.0, 7.5);
};

}  // namespace distract_test

using namespace distract_test;

TEST_CASE("distractors: candidates are exactly the segments the rules admit, with their footprints") {
    Fixture f;
    for (int variant = 0; variant < 4; ++variant) {
        DistractorOptions o;
        o.min_overlap_fraction = variant == 1 ? 0.01 : 0.002;
        o.min_overlap_pixels = variant == 2 ? 30 : 16;
        o.max_segment_fraction_of_figure = variant == 3 ? 0.02 : 0.35;
        o.skip_segments_touching_critical = variant == 2;
        const Mask& crit = variant == 0 ? Mask() : f.crit;
        std::vector<std::size_t> foot;
        const std::vector<std::int32_t> want = expected_candidates(f.seg, f.fig, crit, o, foot);
        DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), crit.cview(), o);
        std::vector<std::int32_t> got = p.candidates;
        std::sort(got.begin(), got.end());
        CHECK(got == want);
        REQUIRE(p.footprint.size() == p.candidates.size());
        for (std::size_t i = 0; i < p.candidates.size(); ++i) CHECK(p.footprint[i] == foot[std::size_t(p.candidates[i])]);
        CHECK(p.figure_pixels == camo::count_nonzero(f.fig.cview()));
        // the fixture exercises every rule: partial and whole footprints, both excluded kinds
        CHECK(want.size() >= (variant == 3 ? 5u : 8u));
    }
    // the rules bite on this fixture: some overlapping segments are excluded as specks, and a
    // segment wider than the figure limit is excluded
    {
        DistractorOptions o;
        o.min_overlap_pixels = 40;
        std::vector<std::size_t> foot;
        const auto want = expected_candidates(f.seg, f.fig, Mask(), o, foot);
        std::size_t overlapping = 0;
        for (std::size_t x : foot) overlapping += x > 0;
        CHECK(want.size() < overlapping);
        DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), ConstImageView<std::uint8_t>(), o);
        CHECK(p.candidates.size() == want.size());
    }
    {
        // one big segment under most of the figure is skipped, small ones stay
        Segmentation s = f.seg;
        for (int y = 20; y < 60; ++y)
            for (int x = 20; x < 72; ++x) s.labels.at(x, y) = 0;
        DistractorOptions o;
        DistractorPlan p = camo::plan_distractors(s, f.fig.cview(), ConstImageView<std::uint8_t>(), o);
        CHECK(std::find(p.candidates.begin(), p.candidates.end(), 0) == p.candidates.end());
        o.max_segment_fraction_of_figure = 1.0;
        p = camo::plan_distractors(s, f.fig.cview(), ConstImageView<std::uint8_t>(), o);
        CHECK(std::find(p.candidates.begin(), p.candidates.end(), 0) != p.candidates.end());
    }
}

TEST_CASE("distractors: easy, medium, hard are nested prefixes of one seeded order, for many seeds") {
    Fixture f;
    std::set<std::vector<std::int32_t>> orders;
    for (std::uint64_t seed = 0; seed < 60; ++seed) {
        DistractorOptions o;
        o.seed = seed;
        std::vector<DistractorPlan> p;
        for (double r : {0.0, 0.5, 0.8, 1.0, 0.3, 0.65}) {
            o.ratio = r;
            p.push_back(camo::plan_distractors(f.seg, f.fig.cview(), f.crit.cview(), o));
        }
        const std::size_t n = p[0].candidates.size();
        REQUIRE(n >= 8);
        for (const DistractorPlan& q : p) CHECK(q.candidates == p[0].candidates);
        CHECK(p[0].chosen.empty());
        CHECK(p[1].chosen.size() == std::size_t(std::floor(0.5 * double(n) + 0.5)));
        CHECK(p[2].chosen.size() == std::size_t(std::floor(0.8 * double(n) + 0.5)));
        CHECK(p[3].chosen == p[3].candidates);
        CHECK(is_prefix(p[0].chosen, p[4].chosen));
        CHECK(is_prefix(p[4].chosen, p[1].chosen));
        CHECK(is_prefix(p[1].chosen, p[5].chosen));
        CHECK(is_prefix(p[5].chosen, p[2].chosen));
        CHECK(is_prefix(p[2].chosen, p[3].chosen));
        // painted sets nested as well
        for (std::size_t a = 1; a < 3; ++a)
            for (std::size_t i = 0; i < p[a].painted.storage().size(); ++i)
                if (p[a].painted.storage()[i]) CHECK(p[a + 1].painted.storage()[i]);
        // the order is a permutation of the ascending candidates
        std::vector<std::int32_t> sorted = p[0].candidates;
        std::sort(sorted.begin(), sorted.end());
        CHECK(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end());
        orders.insert(p[0].candidates);
    }
    CHECK(orders.size() >= 55);  // different seeds give different orders
}

TEST_CASE("distractors: the shuffle puts every candidate first about equally often") {
    Fixture f;
    DistractorOptions o;
    std::vector<int> first_count(f.seg.size(), 0);
    std::size_t n = 0;
    const int runs = 600;
    for (int s = 0; s < runs; ++s) {
        o.seed = std::uint64_t(1000 + s);
        DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), ConstImageView<std::uint8_t>(), o);
        n = p.candidates.size();
        ++first_count[std::size_t(p.candidates[0])];
    }
    REQUIRE(n > 0);
    const double expect = double(runs) / double(n);
    for (int c : first_count)
        if (c) CHECK(double(c) > 0.25 * expect);
    int used = 0;
    for (int c : first_count) used += c > 0;
    CHECK(std::size_t(used) == n);
}

TEST_CASE("distractors: painting changes only chosen, non-critical figure pixels, to their segment's level") {
    Fixture f;
    for (double ratio : {0.0, 0.5, 0.8, 1.0}) {
        for (int skip = 0; skip < 2; ++skip) {
            DistractorOptions o;
            o.ratio = ratio;
            o.seed = 7;
            o.skip_segments_touching_critical = skip != 0;
            DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), f.crit.cview(), o);
            // target: a figure map of arbitrary values, background map elsewhere
            Image<float> target(96, 80, 1, 0.0f);
            for (int y = 0; y < 80; ++y)
                for (int x = 0; x < 96; ++x)
                    target.at(x, y) = f.fig.at(x, y) ? 3.0f + float((x * 7 + y * 13) % 90)
                                                     : f.seg.segments[std::size_t(f.seg.labels.at(x, y))].value;
            const Image<float> before = target;
            std::size_t changed = camo::apply_distractors(p, f.seg, target.view());
            std::set<std::int32_t> chosen(p.chosen.begin(), p.chosen.end());
            std::size_t painted = 0, diff = 0;
            for (int y = 0; y < 80; ++y)
                for (int x = 0; x < 96; ++x) {
                    const std::int32_t id = f.seg.labels.at(x, y);
                    const bool want = f.fig.at(x, y) && !f.crit.at(x, y) && chosen.count(id);
                    CHECK((p.painted.at(x, y) != 0) == want);
                    if (want) {
                        ++painted;
                        CHECK(target.at(x, y) == f.seg.segments[std::size_t(id)].value);
                    } else {
                        CHECK(target.at(x, y) == before.at(x, y));  // critical, outside, not chosen
                    }
                    diff += target.at(x, y) != before.at(x, y);
                }
            CHECK(p.pixels_painted == painted);
            CHECK(changed == diff);
            if (ratio == 0.0) {
                CHECK(p.chosen.empty());
                CHECK(changed == 0);
                CHECK(target == before);
            } else {
                CHECK(changed > 0);
            }
            if (skip) {
                for (int y = 0; y < 80; ++y)
                    for (int x = 0; x < 96; ++x)
                        if (f.fig.at(x, y) && f.crit.at(x, y)) CHECK(chosen.count(f.seg.labels.at(x, y)) == 0);
            }
        }
    }
    // without a critical mask the segments that touch it are painted over it
    DistractorOptions o;
    o.ratio = 1.0;
    DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), ConstImageView<std::uint8_t>(), o);
    std::size_t over = 0;
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 96; ++x) over += p.painted.at(x, y) && f.crit.at(x, y);
    CHECK(over > 0);
}

TEST_CASE("distractors: deterministic, and on a real segmentation") {
    // a segmentation made by segment() on a smooth random field
    const int w = 120, h = 90;
    Image<float> L(w, h, 1);
    camo::detail::Rng rng(5);
    double ph[6];
    for (double& v : ph) v = rng.uniform(0, 6.28);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            L.at(x, y) = float(50 + 20 * std::sin(x * 0.11 + ph[0]) * std::cos(y * 0.13 + ph[1]) +
                               15 * std::sin((x + y) * 0.07 + ph[2]) + 8 * std::cos(x * 0.3 - y * 0.2 + ph[3]));
    Segmentation s = camo::segment(L.cview());
    REQUIRE(s.size() > 10);
    Mask fig = disc(w, h, 60, 45, 30);
    DistractorOptions o;
    o.seed = 42;
    DistractorPlan a = camo::plan_distractors(s, fig.cview(), ConstImageView<std::uint8_t>(), o);
    DistractorPlan b = camo::plan_distractors(s, fig.cview(), ConstImageView<std::uint8_t>(), o);
    CHECK(a.candidates == b.candidates);
    CHECK(a.chosen == b.chosen);
    CHECK(a.painted == b.painted);
    CHECK(!a.chosen.empty());
    std::vector<std::size_t> foot;
    auto want = expected_candidates(s, fig, Mask(), o, foot);
    std::vector<std::int32_t> got = a.candidates;
    std::sort(got.begin(), got.end());
    CHECK(got == want);
    {
        // the order for seed 42 on the block fixture is pinned: the same on every compiler and
        // platform (camo::detail::Rng, no std distributions, no libm in the fixture)
        Fixture f;
        DistractorPlan q = camo::plan_distractors(f.seg, f.fig.cview(), f.crit.cview(), o);
        const std::vector<std::int32_t> pinned = {73, 47, 16, 93, 94, 39, 46, 36, 48, 28, 26, 80, 57, 82,
                                                  58, 35, 40, 37, 104, 25, 69, 51, 60, 103, 62, 81, 83, 68,
                                                  38, 61, 59, 84, 79, 70, 72, 92, 91, 71, 50, 27};
        CHECK(q.candidates == pinned);
    }
    Image<float> t1(w, h, 1, -1.0f), t2(w, h, 1, -1.0f);
    std::size_t c1 = camo::apply_distractors(a, s, t1.view());
    std::size_t c2 = camo::apply_distractors(b, s, t2.view());
    CHECK(c1 == c2);
    CHECK(t1 == t2);
    CHECK(c1 == a.pixels_painted);  // -1 differs from every level
}

TEST_CASE("distractors: invalid arguments are reported") {
    Fixture f;
    const ConstImageView<std::uint8_t> none;
    DistractorOptions o;
    for (double r : {std::nan(""), -0.1, 1.5, HUGE_VAL}) {
        o.ratio = r;
        CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, f.fig.cview(), none, o), camo::Errc::invalid_argument);
    }
    o = DistractorOptions();
    o.min_overlap_fraction = -1;
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, f.fig.cview(), none, o), camo::Errc::invalid_argument);
    o = DistractorOptions();
    o.max_segment_fraction_of_figure = std::nan("");
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, f.fig.cview(), none, o), camo::Errc::invalid_argument);
    o = DistractorOptions();
    o.min_overlap_pixels = -3;
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, f.fig.cview(), none, o), camo::Errc::invalid_argument);
    o = DistractorOptions();
    Mask small(50, 80, 1, 255), crit_small(96, 79, 1, 0), empty_fig(96, 80, 1, 0);
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, small.cview(), none, o), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, f.fig.cview(), crit_small.cview(), o), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, empty_fig.cview(), none, o), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, none, none, o), camo::Errc::empty_input);
    Image<std::uint8_t> rgb(96, 80, 3, 255);
    CAMO_CHECK_ERROR(camo::plan_distractors(f.seg, rgb.cview(), none, o), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::plan_distractors(Segmentation(), f.fig.cview(), none, o), camo::Errc::empty_input);
    Segmentation cut = f.seg;  // a segmentation cropped by the figure
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 96; ++x)
            if (f.fig.at(x, y)) cut.labels.at(x, y) = -1;
    CAMO_CHECK_ERROR(camo::plan_distractors(cut, f.fig.cview(), none, o), camo::Errc::invalid_argument);
    Segmentation bad = f.seg;
    bad.labels.at(45, 38) = 100000;
    CAMO_CHECK_ERROR(camo::plan_distractors(bad, f.fig.cview(), none, o), camo::Errc::invalid_argument);

    DistractorPlan p = camo::plan_distractors(f.seg, f.fig.cview(), none, o);
    Image<float> t(96, 80, 1, 0.0f), t_small(95, 80, 1, 0.0f), t3(96, 80, 3, 0.0f);
    CAMO_CHECK_ERROR(camo::apply_distractors(p, f.seg, t_small.view()), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::apply_distractors(p, f.seg, t3.view()), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::apply_distractors(p, f.seg, camo::ImageView<float>()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::apply_distractors(DistractorPlan(), f.seg, t.view()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::apply_distractors(p, cut, t.view()), camo::Errc::invalid_argument);
    CHECK(t == Image<float>(96, 80, 1, 0.0f));  // nothing written on an error
}

}  // namespace unit_distractors
