// A raised Limits::max_pixels holds end to end, and a lowered one is refused up front (issue 13),
// in both modes (this file is also built with -fno-exceptions).
//
// Its own executable (camo_limits_tests): the default pixel limit is made small here, 64x64, so a
// background of a few thousand pixels is "above the default" and the whole pipeline runs in well
// under a second. Every other test file keeps the real default; one program with both would break
// the one-definition rule (Limits' default member initialiser would differ between its files).
#define CAMO_DEFAULT_MAX_PIXELS (std::size_t(64) * 64)
#include "../camo_test.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace unit_raised_limits {
namespace {

using camo::Errc;

constexpr int kW = 120, kH = 100;  // 12000 pixels, about three times the default limit here

using camo_test::expected_of;

camo::Limits limits_of(std::size_t max_pixels) {
    camo::Limits l;
    l.max_pixels = max_pixels;
    return l;
}

/// Blocks of five grey levels with mild noise (allocated with create(): the constructor would
/// refuse this size here).
camo::Image<std::uint8_t> texture(int w, int h, int c) {
    camo::Expected<camo::Image<std::uint8_t>> e =
        expected_of([&] { return camo::Image<std::uint8_t>::create(w, h, c, 0, limits_of(std::size_t(w) * std::size_t(h))); });
    REQUIRE(e.ok());
    camo::Image<std::uint8_t> img = std::move(e).value();
    camo::detail::Rng rng(3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int block = ((x / 11) * 7 + (y / 9) * 3) % 5;
            for (int ch = 0; ch < c; ++ch)
                img.at(x, y, ch) = static_cast<std::uint8_t>(30 + 45 * block + ch * 6 + static_cast<int>(rng.below(12)));
        }
    return img;
}

/// A w x h RGBA figure: dark left half, light right half, elliptical alpha.
camo::Image<std::uint8_t> ellipse_figure(int w, int h) {
    camo::Image<std::uint8_t> f(w, h, 4, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = f.px(x, y);
            const std::uint8_t v = x < w / 2 ? std::uint8_t(40) : std::uint8_t(210);
            p[0] = p[1] = p[2] = v;
            const double dx = (x + 0.5 - w * 0.5) / (w * 0.5), dy = (y + 0.5 - h * 0.5) / (h * 0.5);
            p[3] = dx * dx + dy * dy <= 1.0 ? 255 : 0;
        }
    return f;
}

camo::Scene big_scene() {
    camo::Scene s(texture(kW, kH, 3).cview());
    camo::Placement at;
    at.x = 60;
    at.y = 50;
    s.add_figure(ellipse_figure(40, 32).cview(), at);
    return s;
}

/// Every stage of the pipeline on: stage images, the background warp, quality and findability.
camo::Options all_stages(std::size_t max_pixels) {
    camo::Options o;
    o.synthesis.clusters = 16;
    o.synthesis.max_database_rows = 1000;
    o.synthesis.patch_size = 5;
    o.stage_images = true;
    o.warp_background = true;
    o.quality_scores = true;
    o.findability_scores = true;
    o.context.limits.max_pixels = max_pixels;
    return o;
}

bool contains(const std::string& s, const char* w) { return s.find(w) != std::string::npos; }

/// A full result: ok, and no image in it empty or of another size than the background.
void check_full_result(const camo::Expected<camo::Result>& r) {
    INFO("status: " << r.status().message());
    REQUIRE(r.ok());
    const camo::Result& res = r.value();
    CHECK(res.image.width() == kW);
    CHECK(res.image.height() == kH);
    CHECK(res.image.storage().size() == std::size_t(kW) * kH * 3);
    CHECK(res.answer_key.storage().size() == std::size_t(kW) * kH);
    CHECK(camo::count_nonzero(res.answer_key.cview()) > 0);
    CHECK(res.provenance.storage().size() == std::size_t(kW) * kH);
    CHECK(res.target_map.storage().size() == std::size_t(kW) * kH);
    CHECK(res.stages.size() >= 8);
    for (const camo::StageImage& st : res.stages) {
        INFO("stage " << st.name);
        CHECK(!st.image.empty());
        CHECK(st.image.width() == kW);
        CHECK(st.image.height() == kH);
    }
    REQUIRE(res.report.figures.size() == 1);
    CHECK(res.report.figures[0].has_quality);
}

/// `e` failed with limit_exceeded, naming every word given.
template <class E>
void check_refused(const E& e, std::initializer_list<const char*> words) {
    const camo::Status st = camo_test::status_of(e);
    INFO("message: " << st.message());
    CHECK(st.code() == Errc::limit_exceeded);
    for (const char* w : words) {
        INFO("expected in the message: " << w);
        CHECK(contains(st.message(), w));
    }
}

}  // namespace

TEST_CASE("limits: this executable's default pixel limit is below the test background") {
    CHECK(camo::Limits().max_pixels == 64 * 64);
    CHECK(std::size_t(kW) * kH > camo::Limits().max_pixels);
    // (the constructor checks the default Limits: what the library must not allocate with)
#if !CAMO_NOEXCEPTION
    CHECK_THROWS_AS(camo::Image<std::uint8_t>(kW, kH, 3), camo::Error);
#else
    CHECK(camo::Image<std::uint8_t>(kW, kH, 3).empty());
#endif
}

TEST_CASE("limits: camouflage() with a raised max_pixels runs every stage above the default") {
    // before: validate() passed, then a stage allocated with Image(w, h, c) and failed on the
    // default limit ("image has 12000 pixels ...; the limit is 4096 pixels")
    const camo::Scene s = big_scene();
    const camo::Options o = all_stages(std::size_t(kW) * kH);  // exactly the background's pixels
    CHECK(camo::validate(s, o).ok());
    const camo::Expected<camo::Result> r = expected_of([&] { return camo::camouflage(s, o); });
    check_full_result(r);
    if (!r.ok()) return;
    // a Session gives the same bytes, and re-runs with the raised limit
    camo::Expected<camo::Session> ses = expected_of([&] { return camo::Session::create(s, o); });
    INFO("session: " << ses.status().message());
    REQUIRE(ses.ok());
    const camo::Expected<camo::Result> r1 = expected_of([&] { return ses->run(); });
    check_full_result(r1);
    if (r1.ok()) CHECK(r1->image == r->image);
    CHECK(ses->set_difficulty(camo::Difficulty::hard).ok());
    check_full_result(expected_of([&] { return ses->run(); }));
}

TEST_CASE("limits: camouflage() with a lowered max_pixels is refused up front, naming the limit") {
    const camo::Scene s = big_scene();
    const camo::Options o = all_stages(std::size_t(kW) * kH - 1);
    const camo::Status v = camo::validate(s, o);
    check_refused(v, {"background", "12000 pixels", "11999", "Limits::max_pixels"});
    check_refused(expected_of([&] { return camo::camouflage(s, o); }), {"background", "11999", "Limits::max_pixels"});
    check_refused(expected_of([&] { return camo::Session::create(s, o); }), {"background", "Limits::max_pixels"});
    check_refused(expected_of([&] { return camo::try_camouflage(s, o); }), {"background", "Limits::max_pixels"});
    // the figure is checked against the caller's limits as well (40 x 32 = 1280 pixels)
    camo::Options small = all_stages(1279);
    camo::Scene s2(texture(30, 30, 3).cview());
    camo::Placement at;
    at.x = 15;
    at.y = 15;
    s2.add_figure(ellipse_figure(40, 32).cview(), at);
    check_refused(expected_of([&] { return camo::camouflage(s2, small); }), {"figure 1", "1280 pixels", "Limits::max_pixels"});
}

TEST_CASE("limits: camouflage_baseline() and PlacementSearch with a raised max_pixels") {
    const camo::Scene s = big_scene();
    camo::Options o = all_stages(std::size_t(kW) * kH);
    for (const camo::Baseline b : {camo::Baseline::alpha, camo::Baseline::poisson, camo::Baseline::texture_transfer,
                                   camo::Baseline::poisson_texture}) {
        INFO("baseline " << camo::baseline_name(b));
        const camo::Expected<camo::Result> r = expected_of([&] { return camo::camouflage_baseline(s, b, o); });
        INFO("status: " << r.status().message());
        REQUIRE(r.ok());
        CHECK(r->image.storage().size() == std::size_t(kW) * kH * 3);
        CHECK(camo::count_nonzero(r->answer_key.cview()) > 0);
        CHECK(r->report.figures[0].has_quality);
    }
    o.context.limits.max_pixels = std::size_t(kW) * kH - 1;
    check_refused(expected_of([&] { return camo::camouflage_baseline(s, camo::Baseline::alpha, o); }),
                  {"background", "Limits::max_pixels"});

    o.context.limits.max_pixels = std::size_t(kW) * kH;
    const camo::Expected<camo::PlacementSearch> ps = expected_of([&] {
        return camo::PlacementSearch::create(s.background.cview(), s.figures[0].image.cview(), camo::ConstImageView<std::uint8_t>(), o);
    });
    INFO("search: " << ps.status().message());
    REQUIRE(ps.ok());
    const camo::Expected<double> e = expected_of([&] { return ps->energy(s.figures[0].at); });
    INFO("energy: " << e.status().message());
    REQUIRE(e.ok());
    CHECK(std::isfinite(e.value()));
    o.context.limits.max_pixels = std::size_t(kW) * kH - 1;
    check_refused(expected_of([&] {
                      return camo::PlacementSearch::create(s.background.cview(), s.figures[0].image.cview(),
                                                           camo::ConstImageView<std::uint8_t>(), o);
                  }),
                  {"background", "Limits::max_pixels"});
}

TEST_CASE("limits: stages on their own take the caller's limits, and refuse above them") {
    const camo::Image<std::uint8_t> bg = texture(kW, kH, 3);
    const camo::Limits raised = limits_of(std::size_t(kW) * kH), lowered = limits_of(std::size_t(kW) * kH - 1);
    const camo::Context up = camo_test::with_limits(raised), down = camo_test::with_limits(lowered);
    // colour: to_lab and to_luminance with the caller's limits, the default refuses
    const camo::Expected<camo::Image<float>> lab = expected_of([&] { return camo::to_lab(bg.cview(), up); });
    REQUIRE(lab.ok());
    CHECK(lab->storage().size() == std::size_t(kW) * kH * 3);
    check_refused(expected_of([&] { return camo::to_lab(bg.cview()); }), {"image", "Limits::max_pixels"});
    const camo::Expected<camo::Image<float>> L = expected_of([&] { return camo::to_luminance(bg.cview(), up); });
    REQUIRE(L.ok());
    // lab_to_srgb: the same (it used to have no limits and checked the default ones)
    const camo::Expected<camo::Image<std::uint8_t>> back = expected_of([&] { return camo::lab_to_srgb(lab->cview(), up); });
    REQUIRE(back.ok());
    CHECK(back->storage() == bg.storage());  // 8 bits -> Lab -> 8 bits is exact
    check_refused(expected_of([&] { return camo::lab_to_srgb(lab->cview()); }), {"lab", "Limits::max_pixels"});

    // segmentation: its context's limits
    const camo::SegmentOptions so;
    const camo::Expected<camo::Segmentation> seg =
        expected_of([&] { return camo::segment(L->cview(), camo::ConstImageView<std::uint8_t>(), so, nullptr, up); });
    INFO("segment: " << seg.status().message());
    REQUIRE(seg.ok());
    CHECK(seg->labels.storage().size() == std::size_t(kW) * kH);
    CHECK(seg->size() > 1);
    check_refused(expected_of([&] { return camo::segment(L->cview(), camo::ConstImageView<std::uint8_t>(), so, nullptr, down); }),
                  {"L has", "11999", "Limits::max_pixels"});
    // images drawn from one that exists are never refused
    const camo::Image<std::uint8_t> fc = camo::false_colour(seg.value());
    CHECK(fc.storage().size() == std::size_t(kW) * kH * 3);

    // placement and binarize: their `lim`
    const camo::Image<std::uint8_t> fig = ellipse_figure(40, 32);
    camo::Placement at;
    at.x = 60;
    at.y = 50;
    const camo::Expected<camo::PlacedFigure> pf =
        expected_of([&] { return camo::place_figure(fig.cview(), {}, at, kW, kH, "figure", raised); });
    INFO("place_figure: " << pf.status().message());
    REQUIRE(pf.ok());
    CHECK(pf->rgb.storage().size() == std::size_t(kW) * kH * 3);
    CHECK(camo::count_nonzero(pf->mask.cview()) > 0);
    check_refused(expected_of([&] { return camo::place_figure(fig.cview(), {}, at, kW, kH, "figure", lowered); }),
                  {"background", "Limits::max_pixels"});
    check_refused(expected_of([&] { return camo::place_figure(fig.cview(), {}, at, kW, kH); }), {"background", "4096"});
    const camo::Expected<camo::Mask> m = expected_of([&] { return camo::binarize(bg.cview(), 0, 128, raised); });
    REQUIRE(m.ok());
    CHECK(m->storage().size() == std::size_t(kW) * kH);
    check_refused(expected_of([&] { return camo::binarize(bg.cview(), 0, 128, lowered); }), {"image", "11999"});

    // background warp: its context's limits
    const camo::BackgroundWarpOptions wo;
    const camo::Expected<camo::BackgroundWarp> bw =
        expected_of([&] { return camo::warp_background(bg.cview(), seg.value(), pf->mask.cview(), wo, up); });
    INFO("warp_background: " << bw.status().message());
    REQUIRE(bw.ok());
    CHECK(bw->source_map.storage().size() == std::size_t(kW) * kH * 2);
    CHECK(bw->warped.storage().size() == std::size_t(kW) * kH * 3);
    check_refused(expected_of([&] { return camo::warp_background(bg.cview(), seg.value(), pf->mask.cview(), wo, down); }),
                  {"background", "Limits::max_pixels"});

    // baselines: their context's limits
    const camo::Expected<camo::Image<std::uint8_t>> tt = expected_of([&] {
        return camo::run_baseline(camo::Baseline::texture_transfer, bg.cview(), pf->rgb.cview(), pf->mask.cview(), 1, up);
    });
    INFO("run_baseline: " << tt.status().message());
    REQUIRE(tt.ok());
    CHECK(tt->storage().size() == std::size_t(kW) * kH * 3);
    check_refused(expected_of([&] {
                      return camo::run_baseline(camo::Baseline::alpha, bg.cview(), pf->rgb.cview(), pf->mask.cview(), 1, down);
                  }),
                  {"background", "Limits::max_pixels"});
}

}  // namespace unit_raised_limits
