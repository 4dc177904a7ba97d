// Session (fast re-runs) and embedding location search.
#include "camo_test.hpp"
#include "pnm.hpp"

#include <cmath>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_search {

namespace {

camo::Image<std::uint8_t> load(const char* name) { return camo_test::load_pnm(camo_test::data_path(name)); }

camo::Scene sample_scene() {
    static const camo::Image<std::uint8_t> bg = load("sample_bg.ppm"), face = load("sample_face.pam");
    camo::Scene scene(bg.cview());
    camo::Placement at;
    at.x = 75;
    at.y = 92;
    at.scale = 0.6;
    scene.add_figure(face.cview(), at);
    return scene;
}

camo::Options fast() {
    camo::Options o;
    o.synthesis.clusters = 64;
    return o;
}

bool same_pixels(const camo::Image<std::uint8_t>& a, const camo::Image<std::uint8_t>& b) {
    return a.width() == b.width() && a.height() == b.height() && a.storage() == b.storage();
}

// A background whose left half is dark and right half bright (a little deterministic noise),
// and a disc figure dark on the left, bright on the right: it hides best across the edge.
camo::Image<std::uint8_t> halves_background(int w, int h, int edge_x) {
    camo::Image<std::uint8_t> bg(w, h, 3);
    camo::detail::Rng rng(7);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int base = x < edge_x ? 60 : 200;
            const int v = base + static_cast<int>(rng.below(7)) - 3;
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = static_cast<std::uint8_t>(v);
        }
    return bg;
}
camo::Image<std::uint8_t> halves_disc(int size) {
    camo::Image<std::uint8_t> f(size, size, 4, 0);
    const double r = size * 0.45, c = size * 0.5;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const double dx = x + 0.5 - c, dy = y + 0.5 - c;
            if (dx * dx + dy * dy > r * r) continue;
            const std::uint8_t v = x < size / 2 ? 50 : 210;
            for (int ch = 0; ch < 3; ++ch) f.at(x, y, ch) = v;
            f.at(x, y, 3) = 255;
        }
    return f;
}

}  // namespace

TEST_CASE("session: re-runs with another difficulty, lambda or seed equal fresh runs") {
    const camo::Scene scene = sample_scene();
    camo::Options o = fast();
    o.difficulty = camo::Difficulty::easy;
    camo::Session s = camo::Session::create(scene, o);
    const camo::Result easy1 = s.run();
    CHECK(s.set_difficulty(camo::Difficulty::hard).ok());
    const camo::Result hard = s.run();
    camo::Options oh = o;
    oh.difficulty = camo::Difficulty::hard;
    const camo::Result hard_fresh = camo::camouflage(scene, oh);
    CHECK(same_pixels(hard.image, hard_fresh.image));
    CHECK(hard.report.figures[0].lambda == hard_fresh.report.figures[0].lambda);
    CHECK_FALSE(same_pixels(hard.image, easy1.image));
    // the re-runs' scores are those of their own images (the cached quality context is not stale)
    {
        const camo::FigureSpec& f = scene.figures[0];
        const int W = scene.background.width(), H = scene.background.height();
        const camo::PlacedFigure pf = camo::place_figure(f.image.cview(), f.mask.cview(), f.at, W, H, "face");
        const camo::Image<float> L = camo::to_luminance(pf.rgb.cview());
        camo::Mask key(W, H, 1, 0);
        for (std::size_t i = 0; i < key.storage().size(); ++i) key.storage()[i] = hard.answer_key.storage()[i] == 1 ? 255 : 0;
        for (const camo::Result* r : std::vector<const camo::Result*>{&easy1, &hard}) {
            REQUIRE(r->report.figures[0].has_quality);
            const camo::QualityScores a = r->report.figures[0].quality;
            const camo::QualityScores b = camo::score_figure(r->image.cview(), key.cview(), L.cview(), o.quality);
            CHECK(a.immersion == b.immersion);
            CHECK(a.outline == b.outline);
            CHECK(a.recognisability == b.recognisability);
            CHECK(a.texture_reference == b.texture_reference);
        }
        CHECK(easy1.report.figures[0].quality.recognisability != hard.report.figures[0].quality.recognisability);
    }
    // a re-run reports only the stages it ran
    bool has_database = false, has_segmentation = false;
    for (const auto& t : hard.report.timings_ms) {
        has_database = has_database || t.first == "database";
        has_segmentation = has_segmentation || t.first == "segmentation";
    }
    CHECK_FALSE(has_database);
    CHECK_FALSE(has_segmentation);
    CHECK(s.set_difficulty(camo::Difficulty::easy).ok());
    CHECK(same_pixels(s.run().value().image, easy1.image));

    CHECK(s.set_lambda(0.3).ok());
    camo::Options ol = o;
    ol.lambda = 0.3;
    CHECK(same_pixels(s.run().value().image, camo::camouflage(scene, ol).value().image));
    CAMO_CHECK_ERROR(s.set_lambda(1.5), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(s.set_distractor_ratio(-0.1), camo::Errc::invalid_argument);
    CHECK(s.set_lambda(std::nan("")).ok());

    s.set_seed(9);
    camo::Options os = o;
    os.seed = 9;
    CHECK(same_pixels(s.run().value().image, camo::camouflage(scene, os).value().image));
}

TEST_CASE("session: a cancelled run returns cancelled and leaves the session usable") {
    const camo::Scene scene = sample_scene();
    camo::Session s = camo::Session::create(scene, fast());
    const camo::Result first = s.run();
    bool cancel = true;
    s.set_progress([&](const char* stage, double) { return !(cancel && std::string(stage) == "synthesis"); });
    camo::Options oc = fast();
    oc.context.progress = [](const char* stage, double) { return std::string(stage) != "segmentation"; };
    CHECK(camo::try_camouflage(scene, oc).status().code() == camo::Errc::cancelled);
    CAMO_CHECK_ERROR(s.run(), camo::Errc::cancelled);
    cancel = false;
    CHECK(same_pixels(s.run().value().image, first.image));
}

TEST_CASE("search: the energy is lowest where the figure's halves meet the background's") {
    const camo::Image<std::uint8_t> bg = halves_background(180, 120, 90), fig = halves_disc(40);
    camo::PlacementSearch ps = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, camo::Options());
    camo::Placement at;
    at.y = 60;
    at.x = 90;
    const double e_edge = ps.energy(at);
    at.x = 45;
    const double e_dark = ps.energy(at);
    at.x = 135;
    const double e_bright = ps.energy(at);
    at.x = 90;
    at.angle_deg = 180;  // bright half on the dark side
    const double e_flipped = ps.energy(at);
    MESSAGE("energies: edge ", e_edge, " dark ", e_dark, " bright ", e_bright, " flipped ", e_flipped);
    CHECK(e_edge >= 0);
    CHECK(e_edge < 0.5 * e_dark);
    CHECK(e_edge < 0.5 * e_bright);
    CHECK(e_edge < 0.5 * e_flipped);
    // outside: infinite, not an error
    at.angle_deg = 0;
    at.x = 5;
    CHECK(std::isinf(ps.energy(at).value()));
    at.x = std::nan("");
    CAMO_CHECK_ERROR(ps.energy(at), camo::Errc::invalid_argument);
}

TEST_CASE("search: local refinement descends and stays in its range") {
    const camo::Image<std::uint8_t> bg = halves_background(180, 120, 90), fig = halves_disc(40);
    camo::PlacementSearch ps = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, camo::Options());
    camo::SearchOptions so;
    so.position_range = 0.06;  // +- 13 px
    so.max_evaluations = 60;
    camo::Placement start;
    start.x = 80;
    start.y = 60;
    const double e0 = ps.energy(start);
    const camo::PlacementScore r = ps.refine(start, so);
    const double diag = std::sqrt(180.0 * 180 + 120.0 * 120);
    CHECK(r.energy <= e0);
    CHECK(r.energy == doctest::Approx(ps.energy(r.at).value()));
    CHECK(std::fabs(r.at.x - start.x) <= so.position_range * diag + 1e-9);
    CHECK(std::fabs(r.at.y - start.y) <= so.position_range * diag + 1e-9);
    CHECK(std::fabs(r.at.angle_deg) <= so.angle_range + 1e-9);
    CHECK(r.evaluations <= so.max_evaluations);
    CHECK(std::fabs(r.at.x - 90) < std::fabs(start.x - 90));  // moved towards the edge
    // a start past the edge of the background is an error naming it
    start.x = 3;
    CAMO_CHECK_ERROR(ps.refine(start, so), camo::Errc::out_of_bounds);
    so.max_evaluations = 0;
    start.x = 80;
    CAMO_CHECK_ERROR(ps.refine(start, so), camo::Errc::invalid_argument);
}

TEST_CASE("search: global mode finds the edge and returns sorted, separated placements") {
    const camo::Image<std::uint8_t> bg = halves_background(200, 120, 130), fig = halves_disc(40);
    camo::PlacementSearch ps = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, camo::Options());
    camo::SearchOptions so;
    so.top = 4;
    camo::Placement like;
    const std::vector<camo::PlacementScore> top = ps.global(like, so);
    REQUIRE(top.size() >= 2);
    CHECK(top.size() <= 4);
    CHECK(std::fabs(top[0].at.x - 130) <= 8);
    for (std::size_t i = 0; i < top.size(); ++i) {
        CHECK(ps.fits(top[i].at));
        CHECK(top[i].energy == doctest::Approx(ps.energy(top[i].at).value()));
        if (i) CHECK(top[i - 1].energy <= top[i].energy);
    }
    // the best found is no worse than a brute-force scan of every 4th pixel at angle 0
    double brute = 1e300;
    for (int y = 24; y <= 96; y += 4)
        for (int x = 24; x <= 176; x += 4) {
            camo::Placement p;
            p.x = x;
            p.y = y;
            if (ps.fits(p)) brute = std::min(brute, ps.energy(p).value());
        }
    CHECK(top[0].energy <= brute + 1e-3);
    // cancellation through the callback of the Options' context
    camo::Options cancelling;
    cancelling.context.progress = [](const char*, double f) { return f < 0.3; };
    const camo::PlacementSearch pc = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, cancelling);
    CAMO_CHECK_ERROR(pc.global(like, so), camo::Errc::cancelled);
    // the evaluations inside a search do not report (only the search's own "placement search")
    std::vector<std::string> stages;
    camo::Options watched;
    watched.context.progress = [&](const char* stage, double) {
        stages.push_back(stage);
        return true;
    };
    const camo::PlacementSearch pw = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, watched);
    CHECK(pw.global(like, so).value().size() == top.size());
    REQUIRE(!stages.empty());
    for (const std::string& st : stages) CHECK(st == "placement search");
}

TEST_CASE("search: bad input") {
    const camo::Image<std::uint8_t> bg = halves_background(30, 30, 15), fig = halves_disc(40);
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, camo::Options()), camo::Errc::invalid_argument);
    const camo::Image<std::uint8_t> big = halves_background(100, 100, 50);
    const camo::Image<std::uint8_t> rgb(20, 20, 3, 9);
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(big.cview(), rgb.cview(), {}, camo::Options()), camo::Errc::invalid_argument);
    camo::PlacementSearch ps = camo::PlacementSearch::create(big.cview(), fig.cview(), {}, camo::Options());
    camo::Placement like;
    like.scale = 3;  // 108 px: larger than the background
    CAMO_CHECK_ERROR(ps.global(like), camo::Errc::invalid_argument);
    camo::SearchOptions so;
    so.top = 0;
    like.scale = 1;
    CAMO_CHECK_ERROR(ps.global(like, so), camo::Errc::invalid_argument);
    so.top = 3;
    so.grid_spacing = std::nan("");
    CAMO_CHECK_ERROR(ps.global(like, so), camo::Errc::invalid_argument);
}

TEST_CASE("search: create checks its options and energy its window margin, in both modes") {
    const camo::Image<std::uint8_t> bg = halves_background(100, 100, 50), fig = halves_disc(40);
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(camo::ConstImageView<std::uint8_t>(), fig.cview(), {}, camo::Options()),
                     camo::Errc::empty_input);
    camo::Options o;
    o.levels = 1;
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, o), camo::Errc::invalid_argument);
    o = camo::Options();
    o.k = 0;
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, o), camo::Errc::invalid_argument);
    o = camo::Options();
    o.lambda = 1.5;
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, o), camo::Errc::invalid_argument);
    // the background's segmentation options, checked by the segmentation engine create() calls
    o = camo::Options();
    o.segmentation.smooth_sigma = -1;
    {
        const camo::Status st =
            camo_test::status_of(camo_test::expected_of([&] { return camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, o); }));
        CHECK(st.code() == camo::Errc::invalid_argument);
        CHECK(st.message().find("smooth_sigma = -1") != std::string::npos);
    }
    const camo::Mask none(40, 40, 1, 0);
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), none.cview(), camo::Options()),
                     camo::Errc::empty_input);
    const camo::Mask wrong(39, 40, 1, 255);
    CAMO_CHECK_ERROR(camo::PlacementSearch::create(bg.cview(), fig.cview(), wrong.cview(), camo::Options()),
                     camo::Errc::size_mismatch);
    camo::PlacementSearch ps = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, camo::Options());
    camo::Placement at;
    at.x = 50;
    at.y = 50;
    CAMO_CHECK_ERROR(ps.energy(at, -1.0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(ps.energy(at, std::nan("")), camo::Errc::invalid_argument);
    at.scale = 0;
    CAMO_CHECK_ERROR(ps.refine(at), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(ps.global(at), camo::Errc::invalid_argument);
}

TEST_CASE("camouflage_baseline: bad arguments give their Errc, in both modes") {
    const camo::Image<std::uint8_t> bg = halves_background(40, 40, 20);
    const camo::Scene empty_scene(bg.cview());  // no figure
    CAMO_CHECK_ERROR(camo::camouflage_baseline(empty_scene, camo::Baseline::alpha, fast()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::camouflage_baseline(sample_scene(), static_cast<camo::Baseline>(99), fast()),
                     camo::Errc::invalid_argument);
    camo::Scene outside = sample_scene();
    outside.figures[0].at.x = 1e6;
    CAMO_CHECK_ERROR(camo::camouflage_baseline(outside, camo::Baseline::alpha, fast()), camo::Errc::out_of_bounds);
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::alpha_mask;
using camo_test::at_xy;
using camo_test::expected_of;
using camo_test::fast_options;
using camo_test::kNaN;
using camo_test::small_scene;

TEST_CASE("fixed: placement search options are refused by the entry point, once (issue 13)") {
    const camo::Scene s = small_scene();
    const camo::Mask m = alpha_mask(s.figures[0].image);
    const camo::Expected<camo::PlacementSearch> ps = expected_of(
        [&] { return camo::PlacementSearch::create(s.background.cview(), s.figures[0].image.cview(), m.cview(), fast_options(), s.figures[0]); });
    REQUIRE(ps.ok());
    camo::SearchOptions so;
    so.position_range = kNaN;
    CHECK_ERROR_NAMING(ps->refine(at_xy(32, 32), so), Errc::invalid_argument, "position_range");
    so = camo::SearchOptions();
    so.grid_spacing = 0;
    CHECK_ERROR_NAMING(ps->global(at_xy(32, 32), so), Errc::invalid_argument, "grid_spacing");
}

}  // namespace unit_search
