#include "camo_test.hpp"

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_transform {

namespace {
// A figure with a distinct colour per pixel and an alpha disc.
camo::Image<std::uint8_t> make_figure(int w, int h) {
    camo::Image<std::uint8_t> f(w, h, 4, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = f.px(x, y);
            p[0] = std::uint8_t(x * 7);
            p[1] = std::uint8_t(y * 7);
            p[2] = 100;
            const double dx = x + 0.5 - w / 2.0, dy = y + 0.5 - h / 2.0;
            p[3] = (dx * dx + dy * dy <= 0.2 * w * h) ? 255 : 0;
        }
    return f;
}
}  // namespace

TEST_CASE("transform: identity placement copies the figure pixels to the right place") {
    const auto fig = make_figure(10, 8);
    camo::Placement at;
    at.x = 20;
    at.y = 15;  // centre -> top-left at (15, 11)
    camo::PlacedFigure pf = camo::place_figure(fig.cview(), {}, at, 40, 30);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 10; ++x) {
            const bool in = fig.at(x, y, 3) != 0;
            CHECK((pf.mask.at(15 + x, 11 + y) != 0) == in);
            if (in) {
                CHECK(pf.rgb.at(15 + x, 11 + y, 0) == fig.at(x, y, 0));
                CHECK(pf.rgb.at(15 + x, 11 + y, 1) == fig.at(x, y, 1));
            }
        }
    CHECK(camo::count_nonzero(pf.mask.cview()) == camo::count_nonzero(camo::Mask(camo::binarize(fig.cview(), 3)).cview()));
}

TEST_CASE("transform: rotation by 90 degrees and scaling map pixels as the closed form says") {
    const auto fig = make_figure(12, 12);
    camo::Placement at;
    at.x = 30;
    at.y = 30;
    at.angle_deg = 90;
    camo::PlacedFigure pf = camo::place_figure(fig.cview(), {}, at, 60, 60);
    // counter-clockwise on screen: figure pixel (u, v) relative to the centre (du, dv) goes to
    // (dv, -du) relative to (30, 30)
    for (int v = 0; v < 12; ++v)
        for (int u = 0; u < 12; ++u) {
            if (!fig.at(u, v, 3)) continue;
            const double du = u + 0.5 - 6, dv = v + 0.5 - 6;
            const int x = int(std::floor(30 + dv)), y = int(std::floor(30 - du));
            CHECK(pf.mask.at(x, y) != 0);
            CHECK(std::abs(int(pf.rgb.at(x, y, 0)) - int(fig.at(u, v, 0))) <= 1);
        }
    at.angle_deg = 0;
    at.scale = 2;
    camo::PlacedFigure big = camo::place_figure(fig.cview(), {}, at, 60, 60);
    const double ratio = double(camo::count_nonzero(big.mask.cview())) / double(camo::count_nonzero(pf.mask.cview()));
    CHECK(ratio == doctest::Approx(4.0).epsilon(0.08));
}

TEST_CASE("transform: bad placements get specific errors") {
    const auto fig = make_figure(10, 10);
    camo::Placement at;
    at.x = 20;
    at.y = 20;
    at.scale = std::nan("");
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 40, 40), camo::Errc::invalid_argument);
    at.scale = 1;
    at.angle_deg = INFINITY;
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 40, 40), camo::Errc::invalid_argument);
    at.angle_deg = 0;
    at.x = 200;
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 40, 40), camo::Errc::out_of_bounds);
    at.x = 2;  // partly outside
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 40, 40), camo::Errc::out_of_bounds);
    at.x = 20;
    at.scale = 10;  // larger than the background
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 40, 40), camo::Errc::out_of_bounds);
    at.scale = 1;
    camo::Image<std::uint8_t> rgb(10, 10, 3, 5);
    CAMO_CHECK_ERROR(camo::place_figure(rgb.cview(), {}, at, 40, 40), camo::Errc::invalid_argument);  // no mask
    camo::Mask none(10, 10, 1, 0);
    CAMO_CHECK_ERROR(camo::place_figure(rgb.cview(), none.cview(), at, 40, 40), camo::Errc::empty_input);
    camo::Mask all(10, 10, 1, 255);
    // an all-opaque mask is a rectangular figure
    const camo::PlacedFigure rect = camo::place_figure(rgb.cview(), all.cview(), at, 40, 40);
    CHECK(camo::count_nonzero(rect.mask.cview()) == 100);
    camo::Mask wrong(9, 10, 1, 255);
    CAMO_CHECK_ERROR(camo::place_figure(rgb.cview(), wrong.cview(), at, 40, 40), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::place_figure(camo::ConstImageView<std::uint8_t>(), {}, at, 40, 40), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::place_figure(fig.cview(), {}, at, 0, 40), camo::Errc::empty_input);  // no background
}

TEST_CASE("transform: binarize refuses a bad image, channel or threshold, in both modes") {
    const auto fig = make_figure(10, 10);
    CAMO_CHECK_ERROR(camo::binarize(camo::ConstImageView<std::uint8_t>(), 0), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::binarize(fig.cview(), 4), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::binarize(fig.cview(), -1), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::binarize(fig.cview(), 3, 0), camo::Errc::invalid_argument);
    camo::Limits lim;
    lim.max_pixels = 99;
    CAMO_CHECK_ERROR(camo::binarize(fig.cview(), 3, 128, lim), camo::Errc::limit_exceeded);
    const camo::Mask m = camo::binarize(fig.cview(), 3);
    CHECK(camo::count_nonzero(m.cview()) > 0);
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::at_xy;
using camo_test::contains;
using camo_test::ellipse_figure;
using camo_test::fast_options;
using camo_test::kNaN;
using camo_test::small_scene;
using camo_test::status_of_call;

TEST_CASE("fixed: a placement extending past 2^31 pixels is refused without UB") {
    // place_figure: static_cast<int>(std::ceil(x1)) with x1 = 2.3e9 (placement.hpp, px1) was
    // undefined (UBSan: "outside the range of representable values of type 'int'"); the box is
    // clamped to [-2, bg + 2] before the casts now. The scale is at most 64, so the box spans
    // 2^31 pixels only for a figure of more than 2^25 pixels in a row: one 34 MB buffer serves as
    // the figure and as its mask, placed so that its left end is inside the background.
    const int w = (1 << 25) + (1 << 21);
    camo::Mask m(w, 1, 1, 255);
    m.at(0, 0) = 0;
    camo::Placement at;
    at.scale = 64;
    at.x = 32 + (0.5 * w - 1) * 64;  // the box from x0 = 32 to x1 = 32 + (w - 1) * 64 > 2^31
    at.y = 32;
    CHECK(32.0 + (w - 1) * 64.0 > 2147483648.0);
    CHECK_ERROR_NAMING(camo::place_figure(m.cview(), m.cview(), at, 64, 64, "long figure"), Errc::out_of_bounds,
                       "long figure", "extends past the edge");
}

TEST_CASE("fixed: a denormal scale is refused without UB (fuzz: regressions/pipeline/open-tiny-scale-ub)") {
    // check_placement accepts any scale > 0. Below ~1e-154 the determinant of the placement
    // underflows, Affine2::inverse() is infinite, and place_figure passes NaN coordinates to
    // sample_bilinear, whose static_cast<int>(std::floor(NaN)) is UB (bilinear.hpp:25; UBSan in
    // fuzz_pipeline). Today's answer without sanitizers: "covers no background pixel".
    // Fix: a lower bound for the scale in check_placement (say 1e-6, or 1 / the figure's
    // larger side), and sample_bilinear clamping non-finite or far coordinates as mls_sample does.
    const camo::Image<std::uint8_t> fig = ellipse_figure(6, 11);
    const camo::Status st = status_of_call([&] { return camo::place_figure(fig.cview(), {}, at_xy(8, 8, 4.9e-324), 16, 16); });
    CHECK((st.code() == Errc::invalid_argument || st.code() == Errc::empty_input));
    CHECK(contains(st.message(), "scale"));
    camo::Scene s = small_scene();  // the fuzz reproducer, by hand
    s.figures[0].at.scale = 4.9e-324;
    CHECK(!camo::try_camouflage(s, fast_options()).ok());
    const camo::Image<std::uint8_t> img(4, 4, 1, 7);
    float out[1] = {0};
    camo::detail::sample_bilinear(img.cview(), kNaN, 1.0, out);
    CHECK(std::isfinite(out[0]));
    camo::detail::sample_bilinear(img.cview(), 1e300, -1e300, out);
    CHECK(out[0] == 7.0f);  // clamp border: the corner pixel
}

}  // namespace unit_transform
