// Argument validation through the public entry points (issue #8): every bad input is refused
// with the right code and a message that names the argument; odd but valid inputs give a result.
// The problems issue #8 found are at the end ("fixed: ..."), each with what went wrong before:
// here those of the pipeline (validate(), camouflage(), Options across stages); those of one
// stage at the end of its own test file (test_segment.cpp, test_transform.cpp, test_graph.cpp,
// test_pca.cpp, test_synthesis.cpp, test_bgwarp.cpp, test_search.cpp, test_image.cpp).
// A case the library does not pass yet goes there as "known problem: ...", marked may_fail (a
// wrong answer) or skip (a crash or UB under the sanitizers), until it is fixed.
// The small scenes, CHECK_ERROR_NAMING and CHECK_RETURNS_STATUS are in camo_test.hpp.
#include "camo_test.hpp"
#include "fuzz/fuzz_scene.hpp"

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_validation {

namespace {

using camo::Errc;
using camo_test::alpha_mask;
using camo_test::at_xy;
using camo_test::contains;
using camo_test::ellipse_figure;
using camo_test::expected_of;
using camo_test::fast_options;
using camo_test::kInf;
using camo_test::kNaN;
using camo_test::small_scene;
using camo_test::SmallSynthesis;
using camo_test::status_of_call;
using camo_test::texture;

}  // namespace

/// validate(scene, opt) reports `errc` (returned or thrown) naming every given word.
#define CHECK_VALIDATE_NAMING(scene, opt, errc, ...)                                   \
    do {                                                                               \
        const camo::Status check_st_ = camo_fuzz::validate_status(scene, opt);         \
        INFO("validate message: " << check_st_.message());                             \
        CHECK(check_st_.code() == (errc));                                             \
        for (const char* check_w_ : {__VA_ARGS__}) {                                   \
            INFO("expected in the message: " << std::string(check_w_));                             \
            CHECK(check_st_.message().find(check_w_) != std::string::npos);            \
        }                                                                              \
    } while (0)

TEST_CASE("validation: the small scene used by these tests runs") {
    const camo::Scene s = small_scene();
    CHECK(camo_fuzz::validate_status(s, fast_options()).ok());
    const camo::Expected<camo::Result> r = camo::try_camouflage(s, fast_options());
    REQUIRE(r.ok());
    CHECK(r.value().image.width() == 64);
    CHECK(r.value().image.channels() == 3);
    CHECK(camo::count_nonzero(r.value().answer_key.cview()) > 150);
    for (const std::string& w : r.value().report.warnings) CHECK(!contains(w, "low luminance contrast"));
}

TEST_CASE("validation: empty and 0-channel images are refused, naming the image") {
    const camo::Options o = fast_options();
    {
        camo::Scene s = small_scene();
        s.background = camo::Image<std::uint8_t>();
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "background");
        CHECK_VALIDATE_NAMING(s, o, Errc::empty_input, "background");
    }
    {
        camo::Scene s = small_scene();
        s.background = texture(64, 64, 2);  // grey + alpha is not a background
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::invalid_argument, "background", "2 channels");
    }
    {
        camo::Scene s = small_scene();
        s.figures[0].image = camo::Image<std::uint8_t>();
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "figure 1");
        s.figures[0].name = "the cat";
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "the cat");
    }
    {
        camo::Scene s(texture(64, 64, 3).cview());
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "figure");
    }
    {
        camo::Scene s = small_scene();  // 3 channels and no mask: nothing says what the figure is
        s.figures[0].image = texture(20, 16, 3);
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::invalid_argument, "figure 1", "mask");
    }
    // the stage functions, on views
    static std::uint8_t buf[64] = {};
    static float fbuf[64] = {};
    using V8 = camo::ConstImageView<std::uint8_t>;
    using VF = camo::ConstImageView<float>;
    CHECK_ERROR_NAMING(camo::to_lab(V8()), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 2, 2, 0)), Errc::invalid_argument, "image", "0 channels");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 2, 2, 5)), Errc::invalid_argument, "5 channels");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 0, 2, 3)), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 2, -1, 3)), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::to_lab(V8(nullptr, 2, 2, 3)), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 4, 2, 3, 6)), Errc::invalid_argument, "stride");
    CHECK_ERROR_NAMING(camo::to_luminance(V8(buf, 2, 2, 0)), Errc::invalid_argument, "channels");
    CHECK_ERROR_NAMING(camo::binarize(V8(), 0), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::binarize(V8(buf, 2, 2, 1), 1), Errc::invalid_argument, "channel");
    CHECK_ERROR_NAMING(camo::segment(VF()), Errc::empty_input, "L is empty");
    CHECK_ERROR_NAMING(camo::segment(VF(fbuf, 2, 2, 0)), Errc::invalid_argument, "L has 0 channels");
    CHECK_ERROR_NAMING(camo::segment(VF(fbuf, 2, 2, 3)), Errc::invalid_argument, "L has 3 channels");
    CHECK_ERROR_NAMING(camo::fit_quantization(VF()), Errc::empty_input, "L is empty");
    const std::vector<camo::Vec2> handles{camo::Vec2(1, 1), camo::Vec2(3, 2)};
    CHECK_ERROR_NAMING(camo::mls_warp(V8(), handles, handles), Errc::empty_input, "src");
    CHECK_ERROR_NAMING(camo::mls_warp(V8(buf, 2, 2, 0), handles, handles), Errc::invalid_argument, "src");
    CHECK_ERROR_NAMING(camo::mls_source_map(0, 4, handles, handles), Errc::empty_input, "width");
    const camo::Image<std::uint8_t> fig = ellipse_figure(8, 8);
    CHECK_ERROR_NAMING(camo::place_figure(V8(), V8(), at_xy(8, 8), 16, 16, "the cat"), Errc::empty_input, "the cat");
    CHECK_ERROR_NAMING(camo::place_figure(fig.cview(), V8(), at_xy(8, 8), 0, 16), Errc::empty_input, "background");
    CHECK_ERROR_NAMING(camo::Image<float>::create(0, 4), Errc::empty_input, "image");
    CHECK_ERROR_NAMING(camo::Image<float>::create(4, 4, 0), Errc::invalid_argument, "channels");
    CHECK_ERROR_NAMING(camo::build_patch_database(camo::SynthesisInput(), camo::SynthesisOptions()), Errc::empty_input,
                       "background_rgb");
    SmallSynthesis ss;
    camo::SynthesisInput in = ss.input();
    in.region = V8();
    CHECK_ERROR_NAMING(camo::synthesize(in, SmallSynthesis::options()), Errc::empty_input, "region");
    in = ss.input();
    const camo::Mask no_region(16, 16, 1, 0);
    in.region = no_region.cview();
    CHECK_ERROR_NAMING(camo::synthesize(in, SmallSynthesis::options()), Errc::empty_input, "region");
    CHECK(camo::synthesize(ss.input(), SmallSynthesis::options()).ok());  // the input itself is fine
}

TEST_CASE("validation: sizes whose byte count overflows are refused before anything is read") {
    // Views over a tiny buffer with huge declared sizes: only the sizes may be looked at.
    static std::uint8_t buf[16] = {};
    using V8 = camo::ConstImageView<std::uint8_t>;
    const int big = std::numeric_limits<int>::max();
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, big, big, 4)), Errc::limit_exceeded, "image", "overflows");
    CHECK_ERROR_NAMING(camo::to_lab(V8(buf, 1 << 30, 1 << 30, 3)), Errc::limit_exceeded, "max_pixels");
    CHECK_ERROR_NAMING(camo::to_luminance(V8(buf, big, 1, 4)), Errc::limit_exceeded, "image");
    CHECK_ERROR_NAMING(camo::binarize(V8(buf, big, big, 4), 3), Errc::limit_exceeded, "image");
    CHECK_ERROR_NAMING(camo::Image<float>::create(big, big, 4), Errc::limit_exceeded, "overflows");
    CHECK_ERROR_NAMING(camo::Image<double>::create(1 << 16, 1 << 16, 4), Errc::limit_exceeded, "max_pixels");
    const std::vector<camo::Vec2> handles{camo::Vec2(1, 1), camo::Vec2(3, 2)};
    CHECK_ERROR_NAMING(camo::mls_warp(V8(buf, 1 << 30, 1 << 30, 3), handles, handles), Errc::limit_exceeded, "pixels");
    CHECK_ERROR_NAMING(camo::mls_source_map(big, big, handles, handles), Errc::limit_exceeded, "source map");
    const camo::Image<std::uint8_t> fig = ellipse_figure(8, 8);
    CHECK_ERROR_NAMING(camo::place_figure(fig.cview(), V8(), at_xy(8, 8), big, big), Errc::limit_exceeded, "background");
    // Limits: the boundary is exact
    const camo::Image<std::uint8_t> img = texture(8, 8, 3);
    camo::Limits lim;
    lim.max_pixels = 63;
    CHECK_ERROR_NAMING(camo::to_lab(img.cview(), camo_test::with_limits(lim)), Errc::limit_exceeded,
                       "Limits::max_pixels", "63");
    CHECK_ERROR_NAMING(camo::lab_to_srgb(camo::to_lab(img.cview()).value().cview(), camo_test::with_limits(lim)),
                       Errc::limit_exceeded, "Limits::max_pixels", "63");
    lim.max_pixels = 64;
    CHECK(camo::to_lab(img.cview(), camo_test::with_limits(lim)).ok());
    // through the pipeline: the background, then a figure, over Options::context.limits
    camo::Options o = fast_options();
    o.context.limits.max_pixels = 64 * 64 - 1;
    CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::limit_exceeded, "background", "Limits::max_pixels");
    CHECK_VALIDATE_NAMING(small_scene(), o, Errc::limit_exceeded, "background");
    o.context.limits.max_pixels = 64 * 64;
    camo::Scene s(texture(64, 64, 3).cview());
    s.add_figure(ellipse_figure(80, 70).cview(), at_xy(32, 32, 0.5));  // 5600 pixels, 40x35 when placed
    s.figures[0].name = "big figure";
    CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::limit_exceeded, "big figure", "Limits::max_pixels");
    o.context.limits = camo::Limits();
    CHECK(camo::try_camouflage(s, o).ok());  // within the default limits it is a valid figure
}

TEST_CASE("validation: mismatched image and mask sizes name both") {
    const camo::Options o = fast_options();
    {
        camo::Scene s = small_scene();
        s.figures[0].mask = camo::Mask(10, 10, 1, 255);
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::size_mismatch, "mask", "figure 1", "10x10", "20x16");
        s.figures[0].mask = camo::Mask(21, 16, 1, 255);  // off by one
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::size_mismatch, "mask", "21x16");
        s.figures[0].mask = camo::Image<std::uint8_t>(20, 16, 3, 255);
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::invalid_argument, "mask", "3 channels");
    }
    {
        camo::Scene s = small_scene();
        s.figures[0].critical = camo::Mask(3, 3, 1, 255);
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::size_mismatch, "critical", "3x3");
        CHECK_VALIDATE_NAMING(s, o, Errc::size_mismatch, "critical");
    }
    const camo::Image<std::uint8_t> fig = ellipse_figure(8, 8);
    const camo::Mask m(8, 7, 1, 255);
    CHECK_ERROR_NAMING(camo::place_figure(fig.cview(), m.cview(), at_xy(8, 8), 16, 16, "cat"), Errc::size_mismatch,
                       "mask", "cat", "8x7");
    camo::Image<float> L(8, 8, 1, 50.0f);
    const camo::Mask dom(8, 7, 1, 255);
    CHECK_ERROR_NAMING(camo::segment(L.cview(), dom.cview()), Errc::size_mismatch, "domain", "8x7");
    SmallSynthesis ss;
    const camo::Image<float> small_map(16, 15, 1, 50.0f);
    camo::SynthesisInput in = ss.input();
    in.target_map = small_map.cview();
    CHECK_ERROR_NAMING(camo::synthesize(in, SmallSynthesis::options()), Errc::size_mismatch, "target_map", "16x15");
    in = ss.input();
    const camo::Mask small_region(15, 16, 1, 255);
    in.region = small_region.cview();
    CHECK_ERROR_NAMING(camo::build_patch_database(in, SmallSynthesis::options()), Errc::size_mismatch, "region");
    const std::vector<camo::Vec2> two{camo::Vec2(1, 1), camo::Vec2(3, 2)}, one{camo::Vec2(1, 1)};
    const camo::Image<std::uint8_t> img = texture(8, 8, 1);
    CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), two, one), Errc::size_mismatch, "from", "to");
}

TEST_CASE("validation: an all-transparent mask is an error that names the mask") {
    const camo::Options o = fast_options();
    camo::Scene s = small_scene();
    s.figures[0].mask = camo::Mask(20, 16, 1, 0);
    CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "figure 1", "mask");
    s = small_scene();  // the alpha channel: 0, and 127 (below the 128 threshold)
    for (const std::uint8_t a : {std::uint8_t(0), std::uint8_t(127)}) {
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 20; ++x) s.figures[0].image.at(x, y, 3) = a;
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "figure 1", "mask");
    }
    const camo::Image<std::uint8_t> fig = ellipse_figure(8, 8);
    const camo::Mask none(8, 8, 1, 0);
    CHECK_ERROR_NAMING(camo::place_figure(fig.cview(), none.cview(), at_xy(8, 8), 16, 16, "cat"), Errc::empty_input,
                       "cat", "mask");
    camo::Image<float> L(8, 8, 1, 50.0f);
    CHECK_ERROR_NAMING(camo::segment(L.cview(), none.cview()), Errc::empty_input, "domain");
}

TEST_CASE("validation: figures entirely or partly outside, or larger than the background") {
    const camo::Options o = fast_options();
    struct Bad {
        camo::Placement at;
        const char* word;
    };
    for (const Bad& b : {Bad{at_xy(500, 32), "outside"}, Bad{at_xy(-500, 32), "outside"},
                         Bad{at_xy(32, 1e300), "outside"}, Bad{at_xy(60, 32), "edge"}, Bad{at_xy(32, 2), "edge"},
                         Bad{at_xy(-3, -3), "figure 1"}, Bad{at_xy(32, 32, 8.0), "edge"}}) {
        camo::Scene s = small_scene();
        s.figures[0].at = b.at;
        INFO("at " << b.at.x << ", " << b.at.y << " scale " << b.at.scale);
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::out_of_bounds, "figure 1", b.word);
    }
    {
        // a bar that fits unrotated but not turned by 90 degrees
        camo::Scene s(texture(64, 64, 3).cview());
        camo::Image<std::uint8_t> bar(30, 6, 3, 120);
        camo::Mask m(30, 6, 1, 0);
        for (int y = 1; y < 5; ++y)
            for (int x = 1; x < 29; ++x) m.at(x, y) = 255;
        s.add_figure(bar.cview(), at_xy(32, 10), m.cview());
        const camo::Expected<camo::PlacedFigure> flat =
            camo::place_figure(bar.cview(), m.cview(), at_xy(32, 10), 64, 64);
        CHECK(flat.ok());
        s.figures[0].at.angle_deg = 90;
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::out_of_bounds, "figure 1", "edge");
    }
    {
        // larger than the background: refused at scale 1, fine scaled down to fit
        camo::Scene s(texture(64, 64, 3).cview());
        s.add_figure(ellipse_figure(100, 100).cview(), at_xy(32, 32));
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::out_of_bounds, "figure 1");
        s.figures[0].at.scale = 0.5;
        const camo::Expected<camo::Result> r = camo::try_camouflage(s, o);
        CHECK(r.ok());
    }
    {
        camo::Scene s = small_scene();  // so small it covers no pixel
        s.figures[0].at.scale = 1e-3;
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::empty_input, "figure 1", "scale");
    }
    // Oracle for integer positions (scale 1, angle 0): the placed mask is the mask shifted by
    // (x - 10, y - 8). Wholly inside [1, 62] it must be placed exactly; any pixel beyond the
    // background is out_of_bounds. (Touching the outermost pixel row is refused too; not checked.)
    const camo::Image<std::uint8_t> fig = ellipse_figure(20, 16);
    const camo::Mask m = alpha_mask(fig);
    const camo::Rect mb = camo::mask_bbox(m.cview());
    for (int x = -12; x <= 76; x += 2)
        for (int y : {8, 32, 50, 57}) {
            const int left = mb.x + x - 10, right = mb.right() - 1 + x - 10;
            const int top = mb.y + y - 8, bottom = mb.bottom() - 1 + y - 8;
            const camo::Expected<camo::PlacedFigure> p =
                expected_of([&] { return camo::place_figure(fig.cview(), {}, at_xy(x, y), 64, 64); });
            INFO("x = " << x << ", y = " << y);
            if (left >= 1 && right <= 62 && top >= 1 && bottom <= 62) {
                REQUIRE(p.ok());
                bool same = true;
                for (int v = 0; v < 64; ++v)
                    for (int u = 0; u < 64; ++u) {
                        const int fu = u - x + 10, fv = v - y + 8;
                        const bool want = fu >= 0 && fv >= 0 && fu < 20 && fv < 16 && m.at(fu, fv);
                        same = same && (p.value().mask.at(u, v) != 0) == want;
                    }
                CHECK(same);
            } else if (left < 0 || right > 63 || top < 0 || bottom > 63) {
                CHECK(p.status().code() == Errc::out_of_bounds);
            }
        }
}

TEST_CASE("validation: overlapping figures are refused, naming both, and figures apart are fine") {
    const camo::Options o = fast_options();
    camo::Scene s(texture(64, 64, 3).cview());
    s.add_figure(ellipse_figure(20, 16).cview(), at_xy(18, 20)).name = "left cat";
    s.add_figure(ellipse_figure(20, 16).cview(), at_xy(30, 24)).name = "right cat";
    CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::overlap, "left cat", "right cat");
    s.figures[1].name.clear();  // default names
    s.figures[0].name.clear();
    CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::overlap, "figure 2 overlaps figure 1");
    // a third figure overlapping only the first: the message names those two, not the second
    s.figures[1].at = at_xy(46, 46);
    s.add_figure(ellipse_figure(20, 16).cview(), at_xy(18, 26)).name = "third";
    s.figures[0].name = "first";
    s.figures[1].name = "second";
    const camo::Status st = status_of_call([&] { return camo::camouflage(s, o); });
    CHECK(st.code() == Errc::overlap);
    CHECK(contains(st.message(), "third"));
    CHECK(contains(st.message(), "first"));
    CHECK(!contains(st.message(), "second"));
    // apart (2 pixels between their boxes): fine, the answer key holds both with their own ids
    s.figures.pop_back();
    s.figures[1].at = at_xy(40, 20);
    const camo::Expected<camo::Result> r = camo::try_camouflage(s, o);
    REQUIRE(r.ok());
    std::size_t n1 = 0, n2 = 0;
    for (std::uint8_t v : r.value().answer_key.storage()) {
        CHECK(v <= 2);
        n1 += v == 1;
        n2 += v == 2;
    }
    CHECK(n1 == n2);  // the same figure at integer offsets: the same pixel count
    CHECK(n1 == camo::count_nonzero(alpha_mask(ellipse_figure(20, 16)).cview()));
}

TEST_CASE("validation: NaN, infinite and out-of-range numbers are refused, naming the argument") {
    const camo::Options base = fast_options();
    for (const double v : {kNaN, kInf, -kInf, -0.5, 1.5}) {
        INFO("value " << v);
        const bool nan = std::isnan(v);
        camo::Options o = base;
        if (!nan) {  // NaN means "the preset" for these
            o.lambda = v;
            CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "lambda");
            CHECK_VALIDATE_NAMING(small_scene(), o, Errc::invalid_argument, "lambda");
            o = base;
            o.distractor_ratio = v;
            CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "distractor_ratio");
            camo::Scene s = small_scene();
            s.figures[0].lambda = v;
            CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::invalid_argument, "figure 1 lambda");
            camo::LuminanceOptions lo;
            lo.lambda = v;
            CHECK_ERROR_NAMING(camo::assign_luminance(camo::ConstImageView<float>(), {}, camo::Segmentation(), lo),
                               Errc::invalid_argument, "lambda");
        }
        camo::Scene s = small_scene();
        s.figures[0].at.scale = std::isfinite(v) ? -std::fabs(v) : v;
        CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::invalid_argument, "figure 1 scale");
        CHECK_VALIDATE_NAMING(s, base, Errc::invalid_argument, "scale");
        s = small_scene();
        s.figures[0].at.angle_deg = std::isfinite(v) ? v * 10000 : v;
        CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::invalid_argument, "figure 1 angle_deg");
        if (!std::isfinite(v)) {
            s = small_scene();
            s.figures[0].at.x = v;
            CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::invalid_argument, "figure 1 position");
            s = small_scene();
            s.figures[0].at.y = v;
            CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::invalid_argument, "figure 1 position");
            CHECK_ERROR_NAMING(camo::place_figure(ellipse_figure(8, 8).cview(), {}, at_xy(8, v), 16, 16, "cat"),
                               Errc::invalid_argument, "cat", "position");
        }
        // options of the later stages
        o = base;
        o.segmentation.smooth_sigma = std::isfinite(v) ? -1 - v * v : v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "smooth_sigma");
        o = base;
        o.figure_segmentation.min_segment_fraction = std::isfinite(v) ? 1 + v * v : v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "min_segment_fraction");
        o = base;
        o.synthesis.alpha_known = v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "alpha_known");
        o = base;
        o.synthesis.coherence = std::isfinite(v) ? -v * v - 1 : v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "coherence");
        o = base;
        o.synthesis.covered_bonus = std::isfinite(v) ? -v * v - 1 : v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "covered_bonus");
        o = base;
        o.synthesis.pca_energy = std::isfinite(v) ? v + 2 : v;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "pca_energy");
        // warps
        const camo::Image<std::uint8_t> img = texture(8, 8, 1);
        const std::vector<camo::Vec2> p{camo::Vec2(1, 1), camo::Vec2(5, 6)};
        std::vector<camo::Vec2> q = p;
        q[1].x = std::isfinite(v) ? 1e20 : v;
        CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), p, q), Errc::invalid_argument, "to[1]");
        CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), q, p), Errc::invalid_argument, "from[1]");
        camo::MlsOptions mo;
        mo.alpha = std::isfinite(v) ? -v * v - 1 : v;
        CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), p, p, mo), Errc::invalid_argument, "alpha");
    }
    // the ends of the ranges are allowed
    for (const double v : {0.0, 1.0}) {
        camo::Options o = base;
        o.lambda = v;
        o.distractor_ratio = v;
        camo::Scene s = small_scene();
        s.figures[0].lambda = v;
        s.figures[0].at.angle_deg = v * 3600;
        CHECK(camo_fuzz::validate_status(s, o).ok());
    }
    camo::Scene s = small_scene();
    s.figures[0].at.scale = 64;  // allowed as a number (it is then too big for this background)
    CHECK(camo_fuzz::validate_status(s, base).ok());
    CHECK_ERROR_NAMING(camo::camouflage(s, base), Errc::out_of_bounds, "figure 1");
}

TEST_CASE("validation: zero or too many levels, k < 1, patch sizes even, tiny or larger than the figure") {
    const camo::Options base = fast_options();
    for (const int levels : {0, 1, -1, 65, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()}) {
        INFO("levels = " << levels);
        camo::Options o = base;
        o.levels = levels;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "levels");
        CHECK_VALIDATE_NAMING(small_scene(), o, Errc::invalid_argument, "levels");
        camo::SegmentOptions so;
        so.levels = levels;
        const camo::Image<float> L(8, 8, 1, 50.0f);
        CHECK_ERROR_NAMING(camo::segment(L.cview(), {}, so), Errc::invalid_argument, "levels");
        CHECK_ERROR_NAMING(camo::fit_quantization(L.cview(), {}, levels), Errc::invalid_argument, "levels");
    }
    for (const int levels : {2, 64}) {
        camo::Options o = base;
        o.levels = levels;
        CHECK(camo_fuzz::validate_status(small_scene(), o).ok());
    }
    for (const int k : {0, -1, std::numeric_limits<int>::min()}) {
        INFO("k = " << k);
        camo::Options o = base;
        o.k = k;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "k = ");
        CHECK_VALIDATE_NAMING(small_scene(), o, Errc::invalid_argument, "k = ");
        std::vector<float> rows(8, 1.0f);
        camo::detail::KMeansOptions ko;
        ko.k = k;
        CHECK_ERROR_NAMING(camo::detail::kmeans(rows.data(), 4, 2, ko), Errc::invalid_argument, "k");
    }
    {
        camo::Options o = base;  // more immersion edges than background segments: fine
        o.k = 1000;
        CHECK(camo::try_camouflage(small_scene(), o).ok());
    }
    for (const int p : {0, 1, 2, 4, 8, -3, 33, 35}) {
        INFO("patch_size = " << p);
        camo::Options o = base;
        o.synthesis.patch_size = p;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "patch_size");
        SmallSynthesis ss;
        camo::SynthesisOptions so = SmallSynthesis::options();
        so.patch_size = p;
        CHECK_ERROR_NAMING(camo::build_patch_database(ss.input(), so), Errc::invalid_argument, "patch_size");
        CHECK_ERROR_NAMING(camo::synthesize(ss.input(), so), Errc::invalid_argument, "patch_size");
    }
    {
        // larger than the background
        camo::Scene s(texture(12, 12, 3).cview());
        s.add_figure(ellipse_figure(6, 6).cview(), at_xy(6, 6));
        camo::Options o = base;
        o.synthesis.patch_size = 13;
        CHECK_ERROR_NAMING(camo::camouflage(s, o), Errc::invalid_argument, "patch_size = 13", "12x12");
        // larger than the figure (9 > 6x6): fine; outside the figure the background is kept
        camo::Scene t(texture(48, 48, 3).cview());
        t.add_figure(ellipse_figure(6, 6).cview(), at_xy(24, 24));
        o.synthesis.patch_size = 9;
        const camo::Expected<camo::Result> r = camo::try_camouflage(t, o);
        REQUIRE(r.ok());
        const camo::Result& res = r.value();
        CHECK(camo::count_nonzero(res.answer_key.cview()) > 10);
        bool kept = true;
        for (int y = 0; y < 48; ++y)
            for (int x = 0; x < 48; ++x)
                if (!res.answer_key.at(x, y))
                    for (int c = 0; c < 3; ++c) kept = kept && res.image.at(x, y, c) == t.background.at(x, y, c);
        CHECK(kept);
    }
    {
        camo::Options o = base;
        o.synthesis.clusters = 0;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "clusters");
        o = base;
        o.synthesis.max_database_rows = 3;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "max_database_rows");
        o = base;
        o.synthesis.interior_stride = 0;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "interior_stride");
        o = base;
        o.segmentation.min_segment_pixels = -1;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "min_segment_pixels");
        camo::LuminanceOptions lo;
        lo.max_sweeps = 0;
        CHECK_ERROR_NAMING(camo::assign_luminance(camo::ConstImageView<float>(), {}, camo::Segmentation(), lo),
                           Errc::invalid_argument, "max_sweeps");
        camo::MlsOptions mo;
        mo.grid_step = -1;
        const camo::Image<std::uint8_t> img = texture(8, 8, 1);
        const std::vector<camo::Vec2> p{camo::Vec2(1, 1), camo::Vec2(5, 6)};
        CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), p, p, mo), Errc::invalid_argument, "grid_step");
    }
}

TEST_CASE("validation: a low-contrast single-colour figure gives an image and a warning") {
    camo::Scene s(texture(64, 64, 3).cview());
    s.add_figure(ellipse_figure(20, 16, true).cview(), at_xy(32, 32)).name = "grey blob";
    const camo::Expected<camo::Result> r = camo::try_camouflage(s, fast_options());
    REQUIRE(r.ok());
    const camo::Result& res = r.value();
    CHECK(res.image.width() == 64);
    CHECK(res.image.height() == 64);
    CHECK(camo::count_nonzero(res.answer_key.cview()) > 150);
    REQUIRE(res.report.warnings.size() == 2);  // (the first: no layout for the findability score)
    CHECK(contains(res.report.warnings[1], "low luminance contrast"));
    CHECK(contains(res.report.warnings[1], "grey blob"));
    CHECK(contains(res.report.to_json(), "low luminance contrast"));
    // a single-colour background: the figure can only wear that colour
    camo::Scene flat(camo::Image<std::uint8_t>(48, 40, 3, 128).cview());
    flat.add_figure(ellipse_figure(16, 12).cview(), at_xy(24, 20));
    const camo::Expected<camo::Result> f = camo::try_camouflage(flat, fast_options());
    REQUIRE(f.ok());
    bool all_bg = true;
    for (std::uint8_t v : f.value().image.storage()) all_bg = all_bg && v == 128;
    CHECK(all_bg);
}

TEST_CASE("validation: cancelling through Options::progress gives Errc::cancelled and no result") {
    const camo::Scene s = small_scene();
    camo::Options o = fast_options();
    int total = 0;
    bool fractions_ok = true;
    o.context.progress = [&](const char* stage, double f) {
        fractions_ok = fractions_ok && stage != nullptr && f >= 0.0 && f <= 1.0;
        ++total;
        return true;
    };
    const camo::Expected<camo::Result> full = camo::try_camouflage(s, o);
    REQUIRE(full.ok());
    CHECK(fractions_ok);
    REQUIRE(total >= 5);
    // stop at every call in turn, the last one included
    for (int stop = 0; stop < total; ++stop) {
        int calls = 0;
        o.context.progress = [&](const char*, double) { return calls++ < stop; };
        const camo::Expected<camo::Result> r = camo::try_camouflage(s, o);
        INFO("stopped at call " << stop + 1 << " of " << total);
        REQUIRE(!r.ok());
        CHECK(r.status().code() == Errc::cancelled);
        CHECK(contains(r.status().message(), "cancelled"));
        CHECK(calls == stop + 1);  // no call after the one that said stop
#if CAMO_NOEXCEPTION
        CHECK(r.value().image.empty());  // no partial result
        CHECK(r.value().answer_key.empty());
#endif
    }
    {
        int calls = 0;
        o.context.progress = [&](const char*, double) { return calls++ < total / 2; };
        CAMO_CHECK_ERROR(camo::camouflage(s, o), Errc::cancelled);
    }
    // nothing is left behind: the same bytes with and without a callback
    o.context.progress = nullptr;
    const camo::Expected<camo::Result> again = camo::try_camouflage(s, o);
    REQUIRE(again.ok());
    CHECK(again.value().image == full.value().image);
    // the stage functions
    const camo::Image<std::uint8_t> img = texture(40, 40, 1);
    const std::vector<camo::Vec2> p{camo::Vec2(1, 1), camo::Vec2(30, 20)}, q{camo::Vec2(2, 1), camo::Vec2(28, 22)};
    const camo::MlsOptions mo;
    const camo::Context early = camo_test::with_progress([](const char*, double f) { return f < 0.3; });
    const camo::Context never = camo_test::with_progress([](const char*, double) { return false; });
    CHECK_ERROR_NAMING(camo::mls_warp(img.cview(), p, q, mo, early), Errc::cancelled, "mls_warp");
    SmallSynthesis ss;
    const camo::SynthesisOptions so = SmallSynthesis::options();
    CHECK_ERROR_NAMING(camo::build_patch_database(ss.input(), so, never), Errc::cancelled, "cancelled");
    CHECK_ERROR_NAMING(camo::synthesize(ss.input(), so, nullptr, never), Errc::cancelled, "cancelled");
    std::vector<float> rows(64);
    for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = static_cast<float>(i % 7);
    camo::detail::KMeansOptions ko;
    ko.k = 3;
    CHECK_ERROR_NAMING(camo::detail::kmeans(rows.data(), 32, 2, ko, never), Errc::cancelled, "cancelled");
}

TEST_CASE("validation: fuzz scene decoder smoke run (no crash, no internal error, invariants hold)") {
    // The libFuzzer harness's checks (tests/fuzz/fuzz_scene.hpp) on deterministic inputs, in
    // every build of the test suite.
    camo::detail::Rng rng(2024);
    int ok = 0;
    for (int i = 0; i < 48; ++i) {
        std::vector<std::uint8_t> bytes(16 + static_cast<std::size_t>(rng.below(300)));
        for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(rng.below(256));
        camo::Status st;
        const std::string problem = camo_fuzz::run(bytes.data(), bytes.size(), &st);
        INFO("input " << i << ": " << st.message());
        CHECK(problem.empty());
        ok += st.ok();
    }
    const std::vector<std::uint8_t> empty;
    camo::Status st;
    CHECK(camo_fuzz::run(empty.data(), 0, &st).empty());
    CHECK(st.ok());  // an empty input is a valid 32x32 scene
    CHECK(ok >= 1);
}

// ------------------------------------------------------------------------------------------------
// Problems of issue #8, fixed: how it should be, and in the comments what went wrong before.
// (A new known problem goes here marked may_fail = a wrong answer today, or skip = a crash or
// undefined behaviour today that would stop the sanitizer build; the fix removes the decorator.)

TEST_CASE("fixed: an all-opaque mask is a rectangle figure") {
    // place_figure refuses a mask that covers the whole figure image; the figure's outline is
    // then its rectangle, which is a valid (if easy to find) figure.
    camo::Scene s = small_scene();
    s.figures[0].mask = camo::Mask(20, 16, 1, 255);
    const camo::Expected<camo::Result> r = camo::try_camouflage(s, fast_options());
    INFO(r.status().message());
    REQUIRE(r.ok());
    CHECK(camo::count_nonzero(r.value().answer_key.cview()) == 20 * 16);
    CHECK(r.value().figures[0].bbox == (camo::Rect{22, 24, 20, 16}));
    camo::Scene t = small_scene();  // the same through an opaque alpha channel, and a 3x3 figure
    t.figures[0].image = camo::Image<std::uint8_t>(3, 3, 4, 255);
    CHECK(camo::try_camouflage(t, fast_options()).ok());
}

TEST_CASE("fixed: validate() returns its verdict, never throws, and checks everything that needs no work") {
    const camo::Options base = fast_options();
    camo::Options o = base;
    o.lambda = 2.0;
#if !CAMO_NOEXCEPTION
    CHECK_NOTHROW((void)camo::validate(small_scene(), o));  // today: throws for lambda, returns for levels
#endif
    // masks, critical masks and the options of the later stages are checked up front
    camo::Scene s = small_scene();
    s.figures[0].mask = camo::Mask(10, 10, 1, 255);
    CHECK(camo_fuzz::validate_status(s, base).code() == Errc::size_mismatch);
    s.figures[0].mask = camo::Mask(20, 16, 1, 0);
    CHECK(camo_fuzz::validate_status(s, base).code() == Errc::empty_input);
    o = base;
    o.synthesis.patch_size = 8;
    CHECK(camo_fuzz::validate_status(small_scene(), o).code() == Errc::invalid_argument);
    o = base;
    o.segmentation.smooth_sigma = kNaN;
    CHECK(camo_fuzz::validate_status(small_scene(), o).code() == Errc::invalid_argument);
    // and so a bad patch size fails before any stage has run
    o = base;
    o.synthesis.patch_size = 8;
    int calls = 0;
    o.context.progress = [&](const char*, double) {
        ++calls;
        return true;
    };
    CHECK(!camo::try_camouflage(small_scene(), o).ok());
    CHECK(calls == 0);

    // each of these passes validate() alone (the base case) and fails it changed; the message
    // names the Options member (or the figure), and camouflage() fails the same way
    CHECK(camo_fuzz::validate_status(small_scene(), base).ok());
    const auto refused = [&](void (*change)(camo::Options&), Errc code, const char* word, const char* word2) {
        camo::Options bad = base;
        change(bad);
        INFO("expected: " << std::string(word) << " / " << std::string(word2));
#if !CAMO_NOEXCEPTION
        CHECK_NOTHROW((void)camo::validate(small_scene(), bad));
#endif
        CHECK_VALIDATE_NAMING(small_scene(), bad, code, word, word2);
        int runs = 0;
        bad.context.progress = [&](const char*, double) {
            ++runs;
            return true;
        };
        CHECK(camo::try_camouflage(small_scene(), bad).status().code() == code);
        CHECK(runs == 0);
    };
    refused([](camo::Options& x) { x.synthesis.map_weight = kNaN; },
            Errc::invalid_argument, "synthesis.map_weight", "NaN");
    refused([](camo::Options& x) { x.synthesis.seam_sweeps = -1; },
            Errc::invalid_argument, "synthesis.seam_sweeps", "-1");
    refused([](camo::Options& x) { x.synthesis.pca_energy = 0; },
            Errc::invalid_argument, "synthesis.pca_energy", "(0, 1]");
    refused([](camo::Options& x) { x.synthesis.search = static_cast<camo::SearchMode>(5); },
            Errc::invalid_argument, "synthesis.search", "5");
    refused([](camo::Options& x) { x.synthesis.coherence = kInf; },
            Errc::invalid_argument, "synthesis.coherence", "inf");
    refused([](camo::Options& x) { x.synthesis.clusters = 0; }, Errc::invalid_argument, "synthesis.clusters", "0");
    refused([](camo::Options& x) { x.synthesis.interior_stride = 0; },
            Errc::invalid_argument, "synthesis.interior_stride", "0");
    refused([](camo::Options& x) { x.synthesis.max_database_rows = 3; },
            Errc::invalid_argument, "synthesis.max_database_rows", "3");
    o = base;
    o.synthesis.patch_size = 13;
    {
        camo::Scene t(texture(12, 40, 3).cview());  // narrower than the patch
        t.add_figure(ellipse_figure(6, 6).cview(), at_xy(6, 20));
        CHECK_VALIDATE_NAMING(t, o, Errc::invalid_argument, "synthesis.patch_size = 13", "12x40");
    }
    refused([](camo::Options& x) { x.segmentation.min_segment_pixels = -2; },
            Errc::invalid_argument, "segmentation.min_segment_pixels", "-2");
    refused([](camo::Options& x) { x.segmentation.connectivity = static_cast<camo::Connectivity>(3); },
            Errc::invalid_argument, "segmentation.connectivity", "3");
    refused([](camo::Options& x) { x.figure_segmentation.smooth_sigma = -1; },
            Errc::invalid_argument, "figure_segmentation.smooth_sigma", "-1");
    refused([](camo::Options& x) { x.figure_segmentation.min_segment_fraction = 2; },
            Errc::invalid_argument, "figure_segmentation.min_segment_fraction", "2");
    refused([](camo::Options& x) { x.distractors.min_overlap_fraction = kNaN; },
            Errc::invalid_argument, "distractors.min_overlap_fraction", "NaN");
    refused([](camo::Options& x) { x.distractors.min_overlap_pixels = -1; },
            Errc::invalid_argument, "distractors.min_overlap_pixels", "-1");
    refused([](camo::Options& x) { x.quality_scores = true; x.quality.window = 4; },
            Errc::invalid_argument, "quality", "window = 4");
    refused([](camo::Options& x) { x.warp_background = true; x.warp.alpha = 0; },
            Errc::invalid_argument, "warp.alpha", "0");
    // options of a stage that does not run are not looked at
    o = base;
    o.quality_scores = false;
    o.quality.window = 4;
    CHECK(camo_fuzz::validate_status(small_scene(), o).ok());
    o = base;
    o.warp_background = false;
    o.warp.alpha = 0;
    CHECK(camo_fuzz::validate_status(small_scene(), o).ok());
    // the stage fields the pipeline sets from its own members: refused unless at their default
    // or at the member's value (nothing is silently replaced)
    refused([](camo::Options& x) { x.distractors.ratio = kNaN; }, Errc::invalid_argument, "distractors.ratio",
            "distractor_ratio instead");
    refused([](camo::Options& x) { x.distractors.ratio = 0.3; }, Errc::invalid_argument, "distractors.ratio = 0.3",
            "its default 0.8");
    refused([](camo::Options& x) { x.distractors.seed = 9; }, Errc::invalid_argument, "distractors.seed = 9",
            "set seed instead");
    refused([](camo::Options& x) { x.segmentation.levels = 7; }, Errc::invalid_argument, "segmentation.levels = 7",
            "levels = 5");
    refused([](camo::Options& x) { x.figure_segmentation.levels = 3; }, Errc::invalid_argument,
            "figure_segmentation.levels = 3", "set levels instead");
    refused([](camo::Options& x) { x.synthesis.seed = 4; }, Errc::invalid_argument, "synthesis.seed = 4",
            "seed = 1");
    for (const int same : {0, 1}) {  // the default, or the member's own value: accepted
        o = base;
        o.levels = 6;
        o.seed = 4;
        o.segmentation.levels = same ? 6 : camo::SegmentOptions().levels;
        o.figure_segmentation.levels = same ? 6 : camo::SegmentOptions().levels;
        o.synthesis.seed = same ? 4 : 1;
        CHECK(camo_fuzz::validate_status(small_scene(), o).ok());
    }

    // the figures' masks: of the image's size, one channel, a pixel inside; without a mask an
    // alpha channel with a pixel of at least 128 (what place_figure binarizes)
    s = small_scene();
    s.figures[0].name = "owl";
    s.figures[0].mask = camo::Mask(20, 16, 2, 255);
    CHECK_VALIDATE_NAMING(s, base, Errc::invalid_argument, "owl's mask", "2 channels");
    s.figures[0].mask = camo::Mask(20, 17, 1, 255);
    CHECK_VALIDATE_NAMING(s, base, Errc::size_mismatch, "its mask is 20x17", "owl is 20x16");
    s.figures[0].mask = camo::Mask(20, 16, 1, 0);
    CHECK_VALIDATE_NAMING(s, base, Errc::empty_input, "owl's mask has no pixel");
    s.figures[0].mask = camo::Mask(20, 16, 1, 0);
    s.figures[0].mask.at(19, 15) = 1;  // one pixel is enough
    CHECK(camo_fuzz::validate_status(s, base).ok());
    s = small_scene();
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 20; ++x) s.figures[0].image.at(x, y, 3) = 127;  // just below the threshold
    CHECK_VALIDATE_NAMING(s, base, Errc::empty_input, "figure 1's mask has no pixel");
    CHECK(camo::try_camouflage(s, base).status().code() == Errc::empty_input);
    s.figures[0].image.at(7, 9, 3) = 128;
    CHECK(camo_fuzz::validate_status(s, base).ok());
    s = small_scene();
    s.figures[0].image = camo::Image<std::uint8_t>(20, 16, 3, 90);  // no alpha, no mask
    CHECK_VALIDATE_NAMING(s, base, Errc::invalid_argument, "figure 1 has 3 channels and no mask");
    s.figures[0].mask = camo::Mask(20, 16, 1, 255);
    s.figures[0].mask.at(0, 0) = 0;
    CHECK(camo_fuzz::validate_status(s, base).ok());
    s.figures[0].critical = camo::Mask(20, 15, 1, 255);
    CHECK_VALIDATE_NAMING(s, base, Errc::size_mismatch, "its critical mask");
}

TEST_CASE("fixed: messages name the argument (map_weight, the figure, L)") {
    camo::Options o = fast_options();
    o.synthesis.map_weight = kNaN;  // today: "MaxFlow::add_tweights: cap_source = NaN ..." after the work
    CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "map_weight");
    o = fast_options();
    o.synthesis.seam_sweeps = -1;  // today: accepted
    CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "seam_sweeps");
    o = fast_options();
    o.difficulty = static_cast<camo::Difficulty>(7);  // today: silently "medium"
    CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "difficulty");
    camo::Scene s = small_scene();
    s.figures[0].has_difficulty = true;
    s.figures[0].difficulty = static_cast<camo::Difficulty>(-1);
    CHECK_ERROR_NAMING(camo::camouflage(s, fast_options()), Errc::invalid_argument, "figure 1", "difficulty");
    // an oversized view: the message names the argument, not "image"
    static float fbuf[16] = {};
    CHECK_ERROR_NAMING(camo::segment(camo::ConstImageView<float>(fbuf, 100000, 100000, 1)), Errc::limit_exceeded,
                       "L has");
}

TEST_CASE("fixed: an absurd patch size is invalid_argument, not limit_exceeded") {
    // validate(): estimate_peak_bytes() squares the unchecked patch_size (INT_MAX, INT_MIN), so
    // the memory check says "needs about 5e18 MB" before patch_size itself is checked. Check the
    // synthesis options first (or clamp P to [3, 31] in the estimate).
    for (const int p : {std::numeric_limits<int>::max(), std::numeric_limits<int>::min(), 1 << 20}) {
        INFO("patch_size = " << p);
        camo::Options o = fast_options();
        o.synthesis.patch_size = p;
        CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::invalid_argument, "patch_size");
    }
}

TEST_CASE("fixed: Limits::max_memory_bytes is enforced") {
    camo::Options o = fast_options();
    o.context.limits.max_memory_bytes = 4096;  // today: not read anywhere
    CHECK_ERROR_NAMING(camo::camouflage(small_scene(), o), Errc::limit_exceeded, "max_memory_bytes");
}

TEST_CASE("fixed: oversized views are refused, also without exceptions") {
    // binarize, lab_to_srgb and place_figure (its figure) check the view but not its size, then
    // allocate with the Image(w, h, c) constructor: with exceptions it throws limit_exceeded
    // naming "image"; under CAMO_NOEXCEPTION it leaves the image empty and the loop writes
    // through a null pointer (segfault). Fix: detail::check_dims(name, ...) first, or
    // Image::create + CAMO_TRY_ASSIGN.
    static std::uint8_t buf[16] = {};
    static float fbuf[16] = {};
    const int big = 1 << 30;
    CHECK_ERROR_NAMING(camo::binarize(camo::ConstImageView<std::uint8_t>(buf, big, big, 4), 3), Errc::limit_exceeded,
                       "image");
    CHECK_ERROR_NAMING(camo::lab_to_srgb(camo::ConstImageView<float>(fbuf, big, big, 3)), Errc::limit_exceeded, "lab");
    CHECK_ERROR_NAMING(camo::place_figure(camo::ConstImageView<std::uint8_t>(buf, big, big, 4), {}, at_xy(8, 8), 64,
                                          64, "huge figure"),
                       Errc::limit_exceeded, "huge figure");
}

}  // namespace unit_validation
#undef CHECK_VALIDATE_NAMING
