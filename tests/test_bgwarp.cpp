#include "camo_test.hpp"


#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_bgwarp {

// Tests of the background warping (background_warp.hpp): the crossing share against a brute-force count on
// synthetic ridges, the warp's effect (the ridge moves up around a protruding ear, the share
// drops), locality (pixels outside the window are unchanged bit for bit), identity without a
// crossing, and argument checks.

namespace bgwarp_test {

using camo::BackgroundWarp;
using camo::BackgroundWarpOptions;
using camo::ConstImageView;
using camo::Image;
using camo::Mask;
using camo::Segmentation;

constexpr int W = 160, H = 120, RIDGE = 60;

// Two flat regions: bright above the ridge (y < RIDGE), dark below.
Image<std::uint8_t> ridge_rgb() {
    Image<std::uint8_t> im(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) im.at(x, y, c) = y < RIDGE ? 205 : 55;
    return im;
}

// Segmentation without pre-smoothing, so the regions keep their exact pixel shapes.
Segmentation segment_rgb(const Image<std::uint8_t>& im) {
    Image<float> L = camo::to_luminance(im.cview());
    camo::SegmentOptions so;
    so.smooth_sigma = 0;
    return camo::segment(L.cview(), ConstImageView<std::uint8_t>(), so);
}

// A body rectangle with an "ear" rectangle on top (or a "leg" below).
Mask figure(int bx0, int by0, int bx1, int by1, int ex0, int ey0, int ex1, int ey1) {
    Mask m(W, H, 1, 0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if ((x >= bx0 && x < bx1 && y >= by0 && y < by1) || (x >= ex0 && x < ex1 && y >= ey0 && y < ey1))
                m.at(x, y) = 255;
    return m;
}

// Brute force: outline pixels (figure pixels with a 4-neighbour outside) whose predicate holds.
template <class Pred>
double share_oracle(const Mask& m, Pred across) {
    std::size_t n = 0, a = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            if (!m.at(x, y)) continue;
            auto in = [&](int u, int v) { return u >= 0 && v >= 0 && u < W && v < H && m.at(u, v); };
            if (in(x - 1, y) && in(x + 1, y) && in(x, y - 1) && in(x, y + 1)) continue;
            ++n;
            a += across(x, y) ? 1 : 0;
        }
    return double(a) / double(n);
}

bool dark(const Image<std::uint8_t>& im, int x, int y) { return im.at(x, y, 0) < 128; }

}  // namespace bgwarp_test

using namespace bgwarp_test;

TEST_CASE("bgwarp: crossing share equals a brute-force count on a ridge") {
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    REQUIRE(seg.size() == 2);
    // ear protruding above the ridge: its outline pixels above the ridge lie across it
    const Mask ear = figure(50, 66, 110, 100, 72, 44, 88, 66);
    const double want = share_oracle(ear, [](int, int y) { return y < RIDGE; });
    CHECK(want > 0.05);
    CHECK(camo::outline_crossing_share(seg, ear.cview()).value() == doctest::Approx(want).epsilon(1e-12));
    // a figure whose outline straddles the ridge over its whole width
    const Mask straddle = figure(40, 40, 120, 90, 0, 0, 0, 0);
    const double want2 = share_oracle(straddle, [](int, int y) { return y < RIDGE; });
    CHECK(camo::outline_crossing_share(seg, straddle.cview()).value() == doctest::Approx(want2).epsilon(1e-12));
    // below the ridge: nothing crosses
    const Mask below = figure(50, 66, 110, 100, 0, 0, 0, 0);
    CHECK(camo::outline_crossing_share(seg, below.cview()).value() == 0.0);
    // no strong contour: the same figure over a low-contrast ridge (below min_contrast)
    BackgroundWarpOptions o;
    o.min_contrast = 90;
    CHECK(camo::outline_crossing_share(seg, ear.cview(), o).value() == 0.0);
}

TEST_CASE("bgwarp: small or covered regions of the other class are not crossings") {
    Image<std::uint8_t> bg = ridge_rgb();
    // a bright rock hidden under the figure's body and a bright speck just outside its outline
    for (int y = 75; y < 90; ++y)
        for (int x = 60; x < 80; ++x)
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = 205;
    for (int y = 80; y < 85; ++y)
        for (int x = 108; x < 117; ++x)
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = 205;
    const Segmentation seg = segment_rgb(bg);
    const Mask body = figure(50, 66, 110, 100, 0, 0, 0, 0);
    BackgroundWarpOptions o;
    o.min_region_fraction = 0.05;  // the speck has 35 pixels outside the figure < 0.05 * 2040
    CHECK(camo::outline_crossing_share(seg, body.cview(), o).value() == 0.0);
    BackgroundWarp bw = camo::warp_background(bg.cview(), seg, body.cview(), o);
    CHECK(bw.window.empty());
    CHECK(bw.warped == bg);
    // with no size requirement the speck counts: its outline pixels lie across
    o.min_region_fraction = 0;
    const Mask& m = body;
    const double want = share_oracle(m, [&](int x, int y) { return x >= 108 && y >= 80 && y < 85; });
    CHECK(want > 0);
    CHECK(camo::outline_crossing_share(seg, body.cview(), o).value() == doctest::Approx(want).epsilon(1e-12));
}

TEST_CASE("bgwarp: a protruding ear gets the ridge moved up around it, far pixels unchanged") {
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    const Mask ear = figure(50, 66, 110, 100, 72, 44, 88, 66);
    BackgroundWarpOptions o;
    BackgroundWarp bw = camo::warp_background(bg.cview(), seg, ear.cview(), o);
    const double before = share_oracle(ear, [](int, int y) { return y < RIDGE; });
    CHECK(bw.crossing_before == doctest::Approx(before).epsilon(1e-12));
    CHECK(bw.crossing_after < 0.25 * bw.crossing_before);
    CHECK_FALSE(bw.home_bright);
    CHECK(bw.contrast > 25);
    CHECK(bw.moved > 0);
    CHECK(bw.from.size() == bw.to.size());
    CHECK(bw.from.size() > bw.moved);
    for (std::size_t i = 0; i < bw.moved; ++i) {
        CHECK(std::fabs(bw.from[i].y - (RIDGE + 0.5)) <= 1.0);  // moved handles sit on the ridge
        CHECK(bw.to[i].y < bw.from[i].y - 5);                   // and go up
    }
    for (std::size_t i = bw.moved; i < bw.from.size(); ++i) CHECK(bw.from[i] == bw.to[i]);
    // the share measured on a fresh segmentation of the warped image drops as well
    const Segmentation seg2 = segment_rgb(bw.warped);
    const double after = camo::outline_crossing_share(seg2, ear.cview(), o);
    CHECK(after < 0.25 * bw.crossing_before);
    // the ridge moved up above the ear (margin 3): column 80 is dark from y = 42 down
    for (int y = 42; y < H; ++y) CHECK(dark(bw.warped, 80, y));
    for (int y = 0; y < 30; ++y) CHECK_FALSE(dark(bw.warped, 80, y));
    for (int x = 70; x < 90; ++x) CHECK(dark(bw.warped, x, 45));  // over the ear and its margin: mountain
    // locality: nothing changes outside the window, and the window leaves the far columns alone
    REQUIRE_FALSE(bw.window.empty());
    CHECK(bw.window.x > 5);
    CHECK(bw.window.right() < W - 5);
    std::size_t changed = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const bool inside = x >= bw.window.x && x < bw.window.right() && y >= bw.window.y && y < bw.window.bottom();
            for (int c = 0; c < 3; ++c) {
                if (!inside) CHECK(bw.warped.at(x, y, c) == bg.at(x, y, c));
                changed += bw.warped.at(x, y, c) != bg.at(x, y, c);
            }
        }
    CHECK(changed > 0);
    // the ridge far from the ear stays where it was (within the window too)
    for (int x : {bw.window.x + 1, bw.window.right() - 2}) {
        CHECK_FALSE(dark(bw.warped, x, RIDGE - 2));
        CHECK(dark(bw.warped, x, RIDGE + 1));
    }
    // the source map reproduces the warp, and is the identity outside the window
    Image<std::uint8_t> again = camo::remap(bg.cview(), bw.source_map.cview());
    CHECK(again == bw.warped);
    CHECK(bw.source_map.at(2, 3, 0) == 2.5f);
    CHECK(bw.source_map.at(2, 3, 1) == 3.5f);
    // deterministic
    BackgroundWarp bw2 = camo::warp_background(bg.cview(), seg, ear.cview(), o);
    CHECK(bw2.warped == bw.warped);
    CHECK(bw2.source_map == bw.source_map);
    CHECK(bw2.from == bw.from);
    CHECK(bw2.to == bw.to);
    // similarity MLS and the exact per-pixel evaluation work too; the exact map goes through
    // the moved handles: the content at each `from` appears at its `to`
    for (int variant = 0; variant < 2; ++variant) {
        BackgroundWarpOptions o3;
        if (variant == 0) o3.kind = camo::MlsKind::similarity;
        else o3.grid_step = 0;
        BackgroundWarp bw3 = camo::warp_background(bg.cview(), seg, ear.cview(), o3);
        CHECK(bw3.crossing_after < 0.25 * bw3.crossing_before);
        CHECK(bw3.from == bw.from);  // the handles do not depend on the kind or the grid
        if (variant == 1) {
            std::size_t checked = 0;
            for (std::size_t i = 0; i < bw3.moved; ++i) {
                const int tx = int(bw3.to[i].x), ty = int(bw3.to[i].y);
                if (tx < 0 || ty < 0 || tx >= W || ty >= H) continue;
                if (std::fabs(bw3.to[i].x - (tx + 0.5)) > 1e-9 || std::fabs(bw3.to[i].y - (ty + 0.5)) > 1e-9) continue;
                ++checked;
                CHECK(std::fabs(bw3.source_map.at(tx, ty, 0) - bw3.from[i].x) < 1e-3);
                CHECK(std::fabs(bw3.source_map.at(tx, ty, 1) - bw3.from[i].y) < 1e-3);
            }
            CHECK(checked > 0);
        }
    }
}

TEST_CASE("bgwarp: a figure mostly in the sky with a leg in the ground pushes the ground down") {
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    const Mask leg = figure(50, 18, 110, 54, 72, 54, 88, 74);
    BackgroundWarp bw = camo::warp_background(bg.cview(), seg, leg.cview());
    CHECK(bw.home_bright);
    const double before = share_oracle(leg, [](int, int y) { return y >= RIDGE; });
    CHECK(bw.crossing_before == doctest::Approx(before).epsilon(1e-12));
    CHECK(before > 0.05);
    CHECK(bw.crossing_after < 0.25 * before);
    for (int y = 0; y < 76; ++y) CHECK_FALSE(dark(bw.warped, 80, y));
    CHECK(dark(bw.warped, 80, 100));
}

TEST_CASE("bgwarp: without a crossing the background is returned unchanged") {
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    for (const Mask& m : {figure(50, 66, 110, 100, 0, 0, 0, 0), figure(50, 8, 110, 50, 0, 0, 0, 0)}) {
        BackgroundWarp bw = camo::warp_background(bg.cview(), seg, m.cview());
        CHECK(bw.warped == bg);
        CHECK(bw.window.empty());
        CHECK(bw.from.empty());
        CHECK(bw.moved == 0);
        CHECK(bw.crossing_before == 0.0);
        CHECK(bw.crossing_after == 0.0);
        Image<std::uint8_t> again = camo::remap(bg.cview(), bw.source_map.cview());
        CHECK(again == bg);
    }
    // a flat background: no contour at all
    Image<std::uint8_t> flat(W, H, 3, 120);
    const Segmentation fs = segment_rgb(flat);
    const Mask ear = figure(50, 66, 110, 100, 72, 44, 88, 66);
    BackgroundWarp bw = camo::warp_background(flat.cview(), fs, ear.cview());
    CHECK(bw.warped == flat);
    CHECK(bw.window.empty());
    // a weak ridge (below min_contrast)
    BackgroundWarpOptions o;
    o.min_contrast = 80;
    BackgroundWarp bw2 = camo::warp_background(bg.cview(), seg, ear.cview(), o);
    CHECK(bw2.warped == bg);
    CHECK(bw2.crossing_before == 0.0);
}

TEST_CASE("bgwarp: invalid arguments are reported") {
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    const Mask ear = figure(50, 66, 110, 100, 72, 44, 88, 66);
    using camo::Errc;
    auto bad = [&](void (*set)(BackgroundWarpOptions&)) {
        BackgroundWarpOptions o;
        set(o);
        CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, ear.cview(), o), Errc::invalid_argument);
        CAMO_CHECK_ERROR(camo::outline_crossing_share(seg, ear.cview(), o), Errc::invalid_argument);
    };
    bad([](BackgroundWarpOptions& o) { o.radius_fraction = 0; });
    bad([](BackgroundWarpOptions& o) { o.radius_fraction = std::nan(""); });
    bad([](BackgroundWarpOptions& o) { o.radius_fraction = 5; });
    bad([](BackgroundWarpOptions& o) { o.min_contrast = -1; });
    bad([](BackgroundWarpOptions& o) { o.min_contrast = HUGE_VAL; });
    bad([](BackgroundWarpOptions& o) { o.min_region_fraction = std::nan(""); });
    bad([](BackgroundWarpOptions& o) { o.margin = -0.5; });
    bad([](BackgroundWarpOptions& o) { o.handle_spacing = 0.5; });
    bad([](BackgroundWarpOptions& o) { o.max_handles = 3; });
    bad([](BackgroundWarpOptions& o) { o.kind = static_cast<camo::MlsKind>(9); });
    bad([](BackgroundWarpOptions& o) { o.alpha = 0; });
    bad([](BackgroundWarpOptions& o) { o.alpha = std::nan(""); });
    bad([](BackgroundWarpOptions& o) { o.grid_step = -1; });
    bad([](BackgroundWarpOptions& o) { o.grid_step = 65; });
    const ConstImageView<std::uint8_t> none;
    Mask small(W - 1, H, 1, 0), empty_mask(W, H, 1, 0);
    Image<std::uint8_t> rgb_mask(W, H, 3, 255), small_bg(W, H - 2, 3, 0);
    CAMO_CHECK_ERROR(camo::warp_background(none, seg, ear.cview()), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::warp_background(small_bg.cview(), seg, ear.cview()), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, small.cview()), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, empty_mask.cview()), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, none), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, rgb_mask.cview()), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), Segmentation(), ear.cview()), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::outline_crossing_share(seg, small.cview()), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::outline_crossing_share(seg, empty_mask.cview()), Errc::empty_input);
    // a segmentation cropped by the figure cannot tell what lies under it
    Segmentation cut = seg;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (ear.at(x, y)) cut.labels.at(x, y) = -1;
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), cut, ear.cview()), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::outline_crossing_share(cut, ear.cview()), Errc::invalid_argument);
    Segmentation broken = seg;
    broken.labels.at(30, 20) = 7;  // inside the window
    CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), broken, ear.cview()), Errc::invalid_argument);
}

TEST_CASE("bgwarp: check(BackgroundWarpOptions) reports every bad field, named with the prefix") {
    using camo::Errc;
    CHECK(camo::check(BackgroundWarpOptions()).ok());
    CHECK(camo::check(BackgroundWarpOptions(), "warp").ok());
    const Image<std::uint8_t> bg = ridge_rgb();
    const Segmentation seg = segment_rgb(bg);
    const Mask ear = figure(50, 66, 110, 100, 72, 44, 88, 66);
    auto bad = [&](const std::string& field, void (*set)(BackgroundWarpOptions&)) {
        BackgroundWarpOptions o;
        set(o);
        const camo::Status plain = camo_test::check_refuses(o, field);
        // the same message with "warp" as the pipeline's "warp." + the plain one
        CHECK(camo::check(o, "warp").message() == "warp." + plain.message());
        CHECK(camo::detail::check_bgwarp_options(o).message() == plain.message());
        // the entry points report exactly the check's error
        CAMO_CHECK_ERROR(camo::warp_background(bg.cview(), seg, ear.cview(), o), Errc::invalid_argument);
        const camo::Status entry =
            camo_test::expected_of([&] { return camo::warp_background(bg.cview(), seg, ear.cview(), o); }).status();
        CHECK(entry.message() == plain.message());
        const camo::Status share =
            camo_test::expected_of([&] { return camo::outline_crossing_share(seg, ear.cview(), o); }).status();
        CHECK(share.message() == plain.message());
    };
    bad("radius_fraction", [](BackgroundWarpOptions& o) { o.radius_fraction = 0; });
    bad("radius_fraction", [](BackgroundWarpOptions& o) { o.radius_fraction = 4.5; });
    bad("min_contrast", [](BackgroundWarpOptions& o) { o.min_contrast = -1; });
    bad("min_region_fraction", [](BackgroundWarpOptions& o) { o.min_region_fraction = std::nan(""); });
    bad("margin", [](BackgroundWarpOptions& o) { o.margin = 65; });
    bad("handle_spacing", [](BackgroundWarpOptions& o) { o.handle_spacing = 0.5; });
    bad("max_handles", [](BackgroundWarpOptions& o) { o.max_handles = 100001; });
    bad("kind", [](BackgroundWarpOptions& o) { o.kind = static_cast<camo::MlsKind>(9); });
    bad("grid_step", [](BackgroundWarpOptions& o) { o.grid_step = -1; });
    bad("alpha", [](BackgroundWarpOptions& o) { o.alpha = 17; });
    // the first broken rule is reported (the order of the fields above)
    BackgroundWarpOptions two;
    two.margin = -1;
    two.alpha = 0;
    CHECK(camo::check(two).message().rfind("margin = ", 0) == 0);
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::contains;
using camo_test::kNaN;
using camo_test::texture;

TEST_CASE("fixed: the background warp and baseline checks return a Status (issue 13)") {
    camo::Image<float> L(16, 16, 1);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) L.at(x, y) = static_cast<float>((x / 4) * 20);
    const camo::Segmentation seg = camo::segment(L.cview());
    camo::Mask fig(16, 16, 1, 0);
    for (int y = 4; y < 12; ++y)
        for (int x = 4; x < 12; ++x) fig.at(x, y) = 255;
    camo::Status st;
    camo::detail::ContourFrame f;
    CHECK_RETURNS_STATUS(st, camo::detail::contour_frame_setup(seg, fig.cview(), {}, f));
    CHECK(st.ok());
    camo::BackgroundWarpOptions bo;
    bo.margin = kNaN;  // a check_range inside contour_frame_setup (was CAMO_TRY: threw)
    CHECK_RETURNS_STATUS(st, camo::detail::contour_frame_setup(seg, fig.cview(), bo, f));
    CHECK(st.code() == Errc::invalid_argument);
    CHECK(contains(st.message(), "margin"));
    CHECK_ERROR_NAMING(camo::outline_crossing_share(seg, fig.cview(), bo), Errc::invalid_argument, "margin");
    CHECK_RETURNS_STATUS(st, camo::detail::contour_frame_setup(seg, camo::ConstImageView<std::uint8_t>(), {}, f));
    CHECK(st.code() == Errc::empty_input);
    CHECK(contains(st.message(), "figure_mask"));
    CHECK_ERROR_NAMING(camo::outline_crossing_share(seg, camo::ConstImageView<std::uint8_t>()), Errc::empty_input,
                       "figure_mask");

    const camo::Image<std::uint8_t> bg = texture(16, 16, 3), fg = texture(16, 16, 3, 9);
    CHECK_RETURNS_STATUS(st, camo::detail::check_baseline_inputs(bg.cview(), fg.cview(), fig.cview()));
    CHECK(st.ok());
    CHECK_RETURNS_STATUS(st, camo::detail::check_baseline_inputs(camo::ConstImageView<std::uint8_t>(), fg.cview(),
                                                                 fig.cview()));
    CHECK(st.code() == Errc::empty_input);
    CHECK(contains(st.message(), "background"));
    const camo::Mask small(8, 8, 1, 255);
    CHECK_RETURNS_STATUS(st, camo::detail::check_baseline_inputs(bg.cview(), fg.cview(), small.cview()));
    CHECK(st.code() == Errc::size_mismatch);
    CHECK_ERROR_NAMING(camo::alpha_blend(bg.cview(), fg.cview(), small.cview()), Errc::size_mismatch, "mask");
}

}  // namespace unit_bgwarp
