#include "camo_test.hpp"
#include "pnm.hpp"

#include <cstdio>
#include <map>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_pipeline {

namespace {

using camo_test::sample;
using camo_test::sample_scene;

camo::Options fast_options() {
    camo::Options o;
    o.synthesis.clusters = 64;
    o.outline_blend = 0;            // every figure pixel is then a background pixel's bytes (provenance)
    o.closed_loop = false;          // (so is the clue's shading: the paper's open loop)
    o.seam_blend_by_score = false;  // (and the seam blend's: it runs where a test asks for it)
    o.band_match = false;           // (and the band match's: the fill keeps its bytes)
    return o;
}

}  // namespace

TEST_CASE("pipeline: the bundled sample gives an image, an answer key and a report") {
    REQUIRE(sample().bg.width() == 256);
    REQUIRE(sample().face.channels() == 4);
    const camo::Scene scene = sample_scene();
    camo::Result r = camo::camouflage(scene, fast_options());
    CHECK(r.image.width() == 256);
    CHECK(r.image.height() == sample().bg.height());
    CHECK(r.image.channels() == 3);
    REQUIRE(r.figures.size() == 1);
    // the answer key: 0 outside, 1 on the figure; its box is the reported one
    std::size_t inside = 0;
    for (std::uint8_t v : r.answer_key.storage()) {
        CHECK(v <= 1);
        inside += v;
    }
    CHECK(inside > 1000);
    CHECK(camo::mask_bbox(r.answer_key.cview()) == r.figures[0].bbox);
    CHECK(r.report.figures[0].bbox == r.figures[0].bbox);
    // the outline polygon encloses about the figure's area
    const double area = camo::polygon_area(r.figures[0].outline);
    CHECK(area == doctest::Approx(double(inside)).epsilon(0.08));
    // outside the figure the picture is the background, byte for byte
    std::size_t changed_inside = 0;
    for (int y = 0; y < r.image.height(); ++y)
        for (int x = 0; x < r.image.width(); ++x) {
            bool same = true;
            for (int c = 0; c < 3; ++c) same = same && r.image.at(x, y, c) == sample().bg.at(x, y, c);
            if (!r.answer_key.at(x, y))
                CHECK(same);
            else
                changed_inside += !same;
        }
    CHECK(changed_inside > 0);
    // the report
    const std::string js = r.report.to_json();
    for (const char* key : {"\"timings_ms\"", "\"total\"", "\"segmentation\"", "\"luminance\"", "\"synthesis\"",
                            "\"figures\"", "\"bbox\"", "\"figure_segments\"", "\"energy_final\"", "\"swap_sweeps\""})
        CHECK(js.find(key) != std::string::npos);
    CHECK(r.report.figures[0].figure_segments >= 2);
    // every figure pixel comes from the background; per target level, the output's mean L* is
    // within a few units of that level
    camo::Image<float> bgL = camo::to_luminance(sample().bg.cview());
    std::vector<double> sum, cnt;
    std::vector<float> levels;
    for (int y = 0; y < r.image.height(); ++y)
        for (int x = 0; x < r.image.width(); ++x) {
            const std::int32_t p = r.provenance.at(x, y);
            if (!r.answer_key.at(x, y)) {
                CHECK(p == -1);
                continue;
            }
            REQUIRE(p >= 0);
            REQUIRE(p < r.image.width() * r.image.height());
            for (int c = 0; c < 3; ++c) CHECK(r.image.at(x, y, c) == sample().bg.at(p % 256, p / 256, c));
            const float t = r.target_map.at(x, y);
            std::size_t k = 0;
            while (k < levels.size() && levels[k] != t) ++k;
            if (k == levels.size()) levels.push_back(t), sum.push_back(0), cnt.push_back(0);
            sum[k] += bgL.at(p % 256, p / 256);
            cnt[k] += 1;
        }
    double werr = 0, wsum = 0;
    for (std::size_t k = 0; k < levels.size(); ++k) {
        werr += std::fabs(sum[k] - cnt[k] * levels[k]);
        wsum += cnt[k];
        // a few pixels of a level at a seam, or a distracting segment of a 10x10 patch, say little
        if (cnt[k] < 150) continue;
        INFO("level " << levels[k] << " over " << cnt[k] << " pixels");
        CHECK(std::fabs(sum[k] / cnt[k] - levels[k]) < 6.0);
    }
    CHECK(werr / wsum < 4.0);  // pixel-weighted mean |output level - target level|
    CHECK(r.report.figures[0].energy_final.total <= r.report.figures[0].energy_initial.total + 1e-9);
}

TEST_CASE("pipeline: same inputs and seed give the same image, stage images on request") {
    const camo::Scene scene = sample_scene();
    camo::Options o = fast_options();
    o.seed = 7;
    camo::Result a = camo::camouflage(scene, o);
    o.stage_images = true;
    camo::Result b = camo::camouflage(scene, o);
    CHECK(a.image == b.image);
    CHECK(a.answer_key == b.answer_key);
    CHECK(a.stages.empty());
    CHECK(b.stages.size() >= 8);
    for (const camo::StageImage& s : b.stages) {
        CHECK(s.image.width() == 256);
        CHECK(!s.name.empty());
    }
}

TEST_CASE("pipeline: difficulty presets and a user lambda") {
    const camo::Scene scene = sample_scene();
    camo::Options o = fast_options();
    o.difficulty = camo::Difficulty::easy;
    const camo::Result easy = camo::camouflage(scene, o);
    o.difficulty = camo::Difficulty::hard;
    const camo::Result hard = camo::camouflage(scene, o);
    // harder = more weight on immersion = lower immersion energy at the optimum
    CHECK(hard.report.figures[0].lambda > easy.report.figures[0].lambda);
    CHECK(hard.report.figures[0].energy_final.immersion <= easy.report.figures[0].energy_final.immersion + 1e-9);
    o.lambda = 0.25;
    const camo::Result custom = camo::camouflage(scene, o);
    CHECK(custom.report.figures[0].lambda == 0.25);
    CHECK(custom.report.figures[0].difficulty == "custom");
}

TEST_CASE("pipeline: bad scenes and options get specific errors, cancellation leaves nothing") {
    camo::Scene empty(sample().bg.cview());
    CAMO_CHECK_ERROR(camo::camouflage(empty, camo::Options()), camo::Errc::empty_input);
    camo::Scene scene = sample_scene();
    camo::Options o = fast_options();
    o.lambda = std::nan("");  // NaN means "use the preset": allowed
    CHECK(camo::try_camouflage(scene, o).ok());
    o.lambda = 1.5;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.lambda = std::nan("");
    o.levels = 1;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.levels = 5;
    o.k = 0;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.k = 6;
    // overlapping figures: the message names both
    camo::Scene two = sample_scene();
    camo::Placement at;
    at.x = 85;
    at.y = 95;
    at.scale = 0.6;
    two.add_figure(sample().face.cview(), at).name = "second face";
    two.figures[0].name = "first face";
    camo::Expected<camo::Result> r = camo::try_camouflage(two, o);
    REQUIRE(!r.ok());
    CHECK(r.status().code() == camo::Errc::overlap);
    CHECK(r.status().message().find("first face") != std::string::npos);
    CHECK(r.status().message().find("second face") != std::string::npos);
    // a figure outside the background
    camo::Scene out = sample_scene();
    out.figures[0].at.x = 1000;
    CAMO_CHECK_ERROR(camo::camouflage(out, o), camo::Errc::out_of_bounds);
    // cancellation midway
    int calls = 0;
    o.context.progress = [&](const char*, double) { return ++calls < 5; };
    camo::Expected<camo::Result> c = camo::try_camouflage(scene, o);
    CHECK(!c.ok());
    CHECK(c.status().code() == camo::Errc::cancelled);
}

TEST_CASE("pipeline: a single-colour figure still gives an image, with a warning") {
    camo::Scene scene(sample().bg.cview());
    camo::Image<std::uint8_t> flat(40, 30, 4, 0);
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x) {
            std::uint8_t* p = flat.px(x, y);
            p[0] = p[1] = p[2] = 90;
            const double dx = x + 0.5 - 20, dy = y + 0.5 - 15;
            p[3] = dx * dx / 400 + dy * dy / 225 <= 1 ? 255 : 0;
        }
    camo::Placement at;
    at.x = 60;
    at.y = 120;
    scene.add_figure(flat.cview(), at);
    camo::Options o = fast_options();
    o.hideability.min_hideability = 0;  // (whatever the place: this is about the figure)
    camo::Result r = camo::camouflage(scene, o);
    CHECK(r.image.width() == 256);
    // a flat figure: low contrast, and no layout for the findability score to find
    REQUIRE(r.report.warnings.size() == 2);
    CHECK(r.report.warnings[0].find("no findability score") != std::string::npos);
    CHECK(r.report.warnings[1].find("low luminance contrast") != std::string::npos);
    CHECK(!r.report.figures[0].has_findability);
}

TEST_CASE("pipeline: the outline blend changes only a band inside the outline and removes the step") {
    const camo::Scene scene = sample_scene();
    camo::Options o = fast_options();
    const camo::Result plain = camo::camouflage(scene, o);
    o.outline_blend = 5;
    const camo::Result blended = camo::camouflage(scene, o);
    const camo::Mask& key = plain.answer_key;
    const int W = key.width(), H = key.height();
    // 4-neighbour depth inside the figure (brute force: distance to the nearest outside pixel)
    auto depth = [&](int x, int y) {
        int best = 1 << 20;
        for (int v = 0; v < H; ++v)
            for (int u = 0; u < W; ++u)
                if (!key.at(u, v)) best = std::min(best, std::abs(u - x) + std::abs(v - y));
        return best;
    };
    std::size_t changed = 0;
    double step_plain = 0, step_blend = 0;
    int n = 0;
    for (int y = 1; y + 1 < H; ++y)
        for (int x = 1; x + 1 < W; ++x) {
            const bool differs = plain.image.at(x, y, 0) != blended.image.at(x, y, 0) ||
                                 plain.image.at(x, y, 1) != blended.image.at(x, y, 1) ||
                                 plain.image.at(x, y, 2) != blended.image.at(x, y, 2);
            if (differs) {
                ++changed;
                REQUIRE(key.at(x, y));                           // never outside the figure
                if (changed % 97 == 0) CHECK(depth(x, y) <= 5);  // (a sample: depth is brute force)
            }
            if (key.at(x, y) && !key.at(x + 1, y)) {  // a horizontal step across the outline
                for (int c = 0; c < 3; ++c) {
                    step_plain += std::abs(int(plain.image.at(x, y, c)) - int(plain.image.at(x + 1, y, c)));
                    step_blend += std::abs(int(blended.image.at(x, y, c)) - int(blended.image.at(x + 1, y, c)));
                }
                ++n;
            }
        }
    CHECK(changed > 100);
    REQUIRE(n > 20);
    MESSAGE("mean |step| across the outline: ", step_plain / n, " plain, ", step_blend / n, " blended");
    CHECK(step_blend < 0.6 * step_plain);
    CHECK(blended.report.figures[0].quality.outline < plain.report.figures[0].quality.outline);
}

TEST_CASE("pipeline: distractors are nested across difficulties and keep off the critical mask") {
    camo::Scene scene = sample_scene();
    camo::Options o = fast_options();
    o.quality_scores = false;
    std::vector<std::size_t> chosen;
    std::vector<camo::Image<float>> maps;
    for (double r : {0.5, 0.8, 1.0}) {
        o.distractor_ratio = r;
        const camo::Result res = camo::camouflage(scene, o);
        chosen.push_back(res.report.figures[0].distractors_chosen);
        maps.push_back(camo::Image<float>::copy_of(res.target_map.cview()));
        CHECK(res.report.figures[0].distractor_candidates >= res.report.figures[0].distractors_chosen);
    }
    CHECK(chosen[0] <= chosen[1]);
    CHECK(chosen[1] <= chosen[2]);
    CHECK(chosen[2] > 0);
    // a critical mask over the whole figure: the map equals the one without distractors
    o.distractor_ratio = 0.0;
    const camo::Result none = camo::camouflage(scene, o);
    CHECK(none.report.figures[0].distractors_chosen == 0);
    o.distractor_ratio = 1.0;
    scene.figures[0].critical = camo::Mask(scene.figures[0].image.width(), scene.figures[0].image.height(), 1, 255);
    const camo::Result crit = camo::camouflage(scene, o);
    CHECK(crit.target_map.storage() == none.target_map.storage());
    CHECK(crit.target_map.storage() != maps[2].storage());
    // a critical mask of the wrong size is an error naming it
    scene.figures[0].critical = camo::Mask(10, 10, 1, 255);
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::size_mismatch);
}

TEST_CASE("pipeline: background warping lowers the outline's crossing of background contours") {
    camo::Scene scene = sample_scene();
    scene.figures[0].at.y = 70;  // the face up against the skyline
    camo::Options o = fast_options();
    o.warp_background = true;
    o.stage_images = true;
    const camo::Result r = camo::camouflage(scene, o);
    const camo::FigureReport& f = r.report.figures[0];
    MESSAGE("crossing share ", f.crossing_before, " -> ", f.crossing_after);
    if (f.warped) {
        CHECK(f.crossing_after < f.crossing_before);
        bool has_stage = false;
        for (const camo::StageImage& s : r.stages) has_stage = has_stage || s.name == "00_background_warped";
        CHECK(has_stage);
    } else {
        CHECK(f.crossing_before == 0.0);
    }
}

// The same image everywhere (camo_test::golden_sample_hash, pnm.hpp).
TEST_CASE("pipeline: golden hash of the bundled sample") {
    const camo::Result r = camo::camouflage(sample_scene(), camo_test::golden_options());
    const std::uint64_t h = camo_test::fnv1a(r.image.storage());
    char hex[20];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    MESSAGE("image hash ", hex);
    CHECK(h == camo_test::golden_sample_hash);
}

TEST_CASE("pipeline: each figure's place is measured for hideability; a smooth place warns") {
    // a textured half (grey noise) and a flat half: the same figure on each
    const int W = 240, H = 160;
    camo::Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(5);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = x < W / 2 ? 60 + int(rng.below(120)) : 128;
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(v);
        }
    const camo::Image<std::uint8_t> fig = camo_test::ellipse_figure(50, 40);
    for (const bool busy : {true, false}) {
        camo::Scene scene(bg.cview());
        scene.add_figure(fig.cview(), camo_test::at_xy(busy ? 60 : 180, 80));
        scene.figures[0].name = "owl";
        const camo::Result r = camo::camouflage(scene, fast_options());
        const camo::FigureReport& fr = r.report.figures[0];
        // the report's value is hideability_at() of the figure's box on the background's L*
        const camo::Image<float> L = camo::to_luminance(bg.cview());
        CHECK(fr.hideability == doctest::Approx(camo::hideability_at(L.cview(), fr.bbox).value()).epsilon(1e-12));
        bool warned = false;
        for (const std::string& w : r.report.warnings)
            warned = warned || w.find("owl sits where the background cannot hide it") != std::string::npos;
        INFO("hideability " << fr.hideability);
        if (busy) {
            CHECK(fr.hideability > 0.4);
            CHECK(!warned);
        } else {
            CHECK(fr.hideability < 0.05);
            CHECK(warned);
        }
        CHECK(r.report.to_json().find("\"hideability\"") != std::string::npos);
        // the quality scores come against the background's own numbers
        REQUIRE(fr.has_quality);
        CHECK(!fr.quality.scales.empty());
        CHECK(fr.quality.texture_ratio > 0);
        CHECK(fr.quality.outline_ratio > 0);
        CHECK(fr.quality.multiscale_immersion <= fr.quality.immersion);
        CHECK(r.report.to_json().find("\"texture_ratio\"") != std::string::npos);
    }
    {  // and so do the baselines'
        camo::Scene scene(bg.cview());
        scene.add_figure(fig.cview(), camo_test::at_xy(180, 80));
        const camo::Result b = camo::camouflage_baseline(scene, camo::Baseline::alpha, fast_options());
        CHECK(b.report.figures[0].quality.texture_ratio > 0);
        CHECK(b.report.figures[0].quality.outline_ratio > 1.5);  // on the flat half alpha blending leaves an edge
    }
    // and validate() checks the options, naming them
    camo::Options bad = fast_options();
    bad.hideability.min_hideability = 2;
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), camo_test::at_xy(60, 80));
    const camo::Status st = camo::validate(scene, bad);
    CHECK(st.code() == camo::Errc::invalid_argument);
    CHECK(st.message().find("hideability.min_hideability") != std::string::npos);
}

TEST_CASE("pipeline: the seam blend takes the jump out of a join and keeps a single piece as it is") {
    // a horizontal ramp, 2 levels per pixel, as the source
    const int W = 80, H = 40;
    camo::Image<std::uint8_t> src(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) src.at(x, y, c) = std::uint8_t(40 + 2 * x);
    const camo::Mask region = camo_test::disc_mask(W, H, 40, 20, 12);
    camo::Image<std::int32_t> prov(W, H, 1, -1);
    // one piece: the region copied from itself (offset 0): nothing changes
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (region.at(x, y)) prov.at(x, y) = y * W + x;
    camo::Image<std::uint8_t> img = camo::Image<std::uint8_t>::copy_of(src.cview());
    camo::detail::blend_seams(img.view(), region.cview(), prov.cview(), src.cview());
    CHECK(img.storage() == src.storage());
    // two pieces: the left half of the disc copied from 10 px further right (20 levels brighter:
    // a jump at the outline and at the join), the right half from itself
    img = camo::Image<std::uint8_t>::copy_of(src.cview());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (region.at(x, y) && x < 40) {
                prov.at(x, y) = y * W + x + 10;
                for (int c = 0; c < 3; ++c) img.at(x, y, c) = src.at(x + 10, y, c);
            }
    auto worst_step = [&](const camo::Image<std::uint8_t>& im) {
        int worst = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x + 1 < W; ++x)
                worst = std::max(worst, std::abs(int(im.at(x + 1, y, 0)) - int(im.at(x, y, 0))));
        return worst;
    };
    CHECK(worst_step(img) >= 18);  // the jumps
    camo::detail::blend_seams(img.view(), region.cview(), prov.cview(), src.cview());
    CHECK(worst_step(img) <= 3);  // the ramp's own steps (2) carried across, up to rounding
    // and the result stays the ramp outside the region
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (!region.at(x, y)) CHECK(img.at(x, y, 1) == src.at(x, y, 1));
}

TEST_CASE("pipeline: the seam blend runs for the figures on smooth places only") {
    const int W = 240, H = 160;
    camo::Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(5);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = x < W / 2 ? 60 + int(rng.below(120)) : 100 + x / 4;  // busy | a smooth ramp
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(v);
        }
    const camo::Image<std::uint8_t> fig = camo_test::ellipse_figure(50, 40);
    for (const double x : {60.0, 180.0}) {
        camo::Scene scene(bg.cview());
        scene.add_figure(fig.cview(), camo_test::at_xy(x, 80));
        camo::Options o = fast_options();
        o.seam_blend_by_score = false;  // (hideability alone decides here; by score: the next test)
        const camo::Result with = camo::camouflage(scene, o);
        CHECK(with.report.figures[0].seam_blended == (with.report.figures[0].hideability < 0.4));
        o.seam_blend_below = 0;
        const camo::Result without = camo::camouflage(scene, o);
        CHECK(!without.report.figures[0].seam_blended);
        bool timed = false;
        for (const auto& t : with.report.timings_ms) timed = timed || t.first == "seam blend";
        const bool smooth = with.report.figures[0].hideability < 0.4;
        CHECK(smooth == (x > 120));
        CHECK(timed == smooth);
        CHECK((with.image.storage() == without.image.storage()) == !smooth);
        if (smooth) CHECK(with.report.figures[0].quality.outline <= without.report.figures[0].quality.outline + 1e-9);
        // the blends' Poisson solves by multigrid: the same choices, the image within one 8-bit
        // step per value (both solve to the same tolerance), every run the same bytes
        o.seam_blend_below = 0.4;
        o.poisson_solver = camo::PoissonSolver::multigrid;
        const camo::Result mg = camo::camouflage(scene, o), mg2 = camo::camouflage(scene, o);
        CHECK(mg.image == mg2.image);
        CHECK(mg.report.figures[0].seam_blended == with.report.figures[0].seam_blended);
        int worst = 0;
        std::size_t differ = 0;
        for (std::size_t i = 0; i < mg.image.storage().size(); ++i) {
            const int d = std::abs(int(mg.image.storage()[i]) - int(with.image.storage()[i]));
            worst = std::max(worst, d);
            differ += d > 0;
        }
        INFO("x " << x << ": " << differ << " values differ");
        CHECK(worst <= 1);
    }
    camo::Options bad = fast_options();
    bad.seam_blend_below = 1.5;
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), camo_test::at_xy(60, 80));
    CHECK(camo::validate(scene, bad).message().find("seam_blend_below") != std::string::npos);
    bad = fast_options();
    bad.poisson_solver = static_cast<camo::PoissonSolver>(9);
    CHECK(camo::validate(scene, bad).message().rfind("poisson_solver = 9 is not allowed", 0) == 0);
}

TEST_CASE("pipeline: the seam blend is kept for a figure where it scores better (seam_blend_by_score)") {
    // blurred blobs with fine noise (pieces' joins show) and plain noise (the blend would smooth
    // it); no clue, so the report's scores are those of the image the choice was made on
    const int W = 320, H = 200;
    camo::Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(8);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double blobs = 40 * std::sin(x / 9.0) * std::cos(y / 7.0) + 25 * std::sin((x + 2 * y) / 13.0);
            const int v = x < W / 2 ? 128 + int(blobs) + int(rng.below(7)) : 60 + int(rng.below(130));
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(std::min(255, std::max(0, v + 6 * c)));
        }
    const camo::Image<std::uint8_t> fig = camo_test::ellipse_figure(70, 56);
    auto worse = [](const camo::QualityScores& q) { return std::max(q.texture_ratio / 1.3, q.outline_ratio / 1.15); };
    int blended = 0, kept = 0;
    for (const double x : {70.0, 100.0, 230.0, 260.0}) {
        CAPTURE(x);
        camo::Scene scene(bg.cview());
        scene.add_figure(fig.cview(), camo_test::at_xy(x, 100));
        camo::Options o = fast_options();
        o.clue = 0;
        o.seam_blend_below = 0;  // (no figure blended for its place: the score alone decides)
        o.seam_blend_by_score = true;
        const camo::Result on = camo::camouflage(scene, o);
        o.seam_blend_by_score = false;
        const camo::Result off = camo::camouflage(scene, o);
        const camo::FigureReport& f = on.report.figures[0];
        REQUIRE(f.has_quality);
        INFO("blended " << f.seam_blended << ": " << worse(f.quality) << " against "
                        << worse(off.report.figures[0].quality));
        CHECK(worse(f.quality) <= worse(off.report.figures[0].quality) + 1e-12);
        CHECK((on.image.storage() == off.image.storage()) == !f.seam_blended);
        CHECK(!off.report.figures[0].seam_blended);
        bool timed = false;
        for (const auto& t : on.report.timings_ms) timed = timed || t.first == "seam blend test";
        CHECK(timed);
        CHECK(on.report.to_json().find(f.seam_blended ? "\"seam_blended\": true" : "\"seam_blended\": false") !=
              std::string::npos);
        (f.seam_blended ? blended : kept)++;
    }
    CHECK(blended > 0);  // (both outcomes happen, so neither check above is vacuous)
    CHECK(kept > 0);
    // without quality scores there is nothing to decide by: only seam_blend_below blends
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), camo_test::at_xy(70, 100));
    camo::Options o = fast_options();
    o.quality_scores = false;
    o.seam_blend_below = 0;
    CHECK(!camo::camouflage(scene, o).value().report.figures[0].seam_blended);
}

TEST_CASE("pipeline: no smooth-source penalty with a face at easy, and the penalty elsewhere") {
    // a face at easy is found by its smooth skin and dark, flat eyes (the face judge found 15 of 21
    // faces at easy with SynthesisOptions::smooth_penalty, 18 without): with a figure at easy
    // whose key features are 8% of it or more, the synthesis runs without the penalty
    const camo::Scene face = sample_scene();
    camo::Options o = fast_options();
    auto bytes = [&](const camo::Scene& sc, camo::Difficulty d, double penalty) {
        camo::Options p = o;
        p.difficulty = d;
        p.synthesis.smooth_penalty = penalty;
        const camo::Result r = camo::camouflage(sc, p).value();
        return std::make_pair(r.image.storage(), double(r.report.figures[0].critical_pixels) /
                                                     double(camo::count_nonzero(r.answer_key.cview())));
    };
    const auto easy = bytes(face, camo::Difficulty::easy, 60);
    CAPTURE(easy.second);
    REQUIRE(easy.second >= 0.08);
    CHECK(easy.first == bytes(face, camo::Difficulty::easy, 0).first);
    // at medium the penalty runs (the bytes differ from the fill without it)
    CHECK(bytes(face, camo::Difficulty::medium, 60).first != bytes(face, camo::Difficulty::medium, 0).first);
    // a figure whose key features are a small share of it (an animal's eye: a 4 x 4 critical
    // mask of its own) gets the penalty at easy too
    camo::Scene few = face;
    camo::Mask eye(few.figures[0].image.width(), few.figures[0].image.height(), 1);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) eye.at(eye.width() / 2 - 2 + x, eye.height() / 2 - 2 + y) = 255;
    few.figures[0].critical = eye;
    const auto animal = bytes(few, camo::Difficulty::easy, 60);
    REQUIRE(animal.second > 0);
    REQUIRE(animal.second < 0.08);
    CHECK(animal.first != bytes(few, camo::Difficulty::easy, 0).first);
    // per figure: beside the face at easy a second one at hard, whose fill gets the penalty
    camo::Scene two = face;
    camo::Placement at = two.figures[0].at;
    at.x = 0.75 * two.background.width();
    camo::FigureSpec& second = two.add_figure(sample().face.cview(), at);
    second.has_difficulty = true;
    second.difficulty = camo::Difficulty::hard;
    camo::Options p = o;
    p.difficulty = camo::Difficulty::easy;
    const camo::Result with = camo::camouflage(two, p).value();
    p.synthesis.smooth_penalty = 0;
    const camo::Result without = camo::camouflage(two, p).value();
    // the sources the synthesis took at the figure at hard differ (the face's own may differ too:
    // the seam refinement moves pixels among every paste's offsets, and the texture retry runs
    // for the whole region)
    std::size_t differ = 0;
    for (std::size_t k = 0; k < with.provenance.storage().size(); ++k)
        differ += with.answer_key.storage()[k] == 2 && with.provenance.storage()[k] != without.provenance.storage()[k];
    CHECK(differ > 0);
}

TEST_CASE("pipeline: a fill smoother than its surroundings is synthesised again with the texture kept") {
    // the bundled sample: at hard its fill comes out a little smoother than the canyon's own
    // (finest contrast 0.96 of the background's 1.06), at easy and medium busier. A threshold of
    // 1 retries any fill smoother than the background's own.
    auto excess = [](const camo::QualityScores& q) { return std::max(q.texture_ratio / 1.3, q.outline_ratio / 1.15); };
    int retried = 0, kept = 0;
    for (const int blend : {0, 6})
        for (const camo::Difficulty d : {camo::Difficulty::easy, camo::Difficulty::medium, camo::Difficulty::hard}) {
            CAPTURE(camo::difficulty_name(d));
            CAPTURE(blend);
            camo::Options o = fast_options();  // (open loop)
            o.difficulty = d;
            o.outline_blend = blend;  // (the retry is judged after it, as the output has it)
            // (the open loop with no clue of its own: the output is the fill itself, so the report
            // scores what was compared)
            o.seam_blend_below = 0;
            o.seam_blend_by_score = false;
            // (the smooth-source penalty keeps this fill from coming out smoother: the retry is
            // for the fill without it)
            o.synthesis.smooth_penalty = 0;
            o.texture_retry_below = 1.0;
            const camo::Result on = camo::camouflage(sample_scene(), o);
            o.texture_retry_below = 0;
            const camo::Result off = camo::camouflage(sample_scene(), o);
            const camo::FigureReport& f = on.report.figures[0];
            REQUIRE(f.has_quality);
            REQUIRE(!f.quality.scales.empty());
            INFO("retried " << f.texture_retried << ": " << excess(f.quality) << " against "
                            << excess(off.report.figures[0].quality));
            CHECK(!off.report.figures[0].texture_retried);
            const camo::TextureScale& t = off.report.figures[0].quality.scales.front();
            if (t.contrast >= t.background_contrast) CHECK(!f.texture_retried);  // not smoother: not tried
            CHECK(excess(f.quality) <= excess(off.report.figures[0].quality) + 1e-12);
            CHECK((on.image.storage() == off.image.storage()) == !f.texture_retried);
            // either way every figure pixel is a background pixel's bytes, as its provenance says
            const int W = on.image.width();
            for (int y = 0; y < (blend == 0 ? on.image.height() : 0); ++y)
                for (int x = 0; x < W; ++x) {
                    const std::int32_t p = on.provenance.at(x, y);
                    if (!on.answer_key.at(x, y)) continue;
                    REQUIRE(p >= 0);
                    for (int c = 0; c < 3; ++c) CHECK(on.image.at(x, y, c) == sample().bg.at(p % W, p / W, c));
                }
            bool timed = false;
            for (const auto& tm : on.report.timings_ms) timed = timed || tm.first == "texture retry";
            CHECK(timed);
            CHECK(on.report.to_json().find(f.texture_retried ? "\"texture_retried\": true"
                                                             : "\"texture_retried\": false") != std::string::npos);
            (f.texture_retried ? retried : kept)++;
        }
    CHECK(retried > 0);  // (both outcomes happen)
    CHECK(kept > 0);
    // a texture_weight of the caller's own: no retry; nor without quality scores
    camo::Options o = fast_options();
    o.difficulty = camo::Difficulty::hard;
    o.texture_retry_below = 1.0;
    o.synthesis.texture_weight = 0.5;  // (not the retry's own 0.3)
    {
        const camo::Result r = camo::camouflage(sample_scene(), o).value();
        CHECK(!r.report.figures[0].texture_retried);
        bool timed = false;
        for (const auto& tm : r.report.timings_ms) timed = timed || tm.first == "texture retry";
        CHECK(!timed);  // not even tried
    }
    o.synthesis.texture_weight = 0;
    o.quality_scores = false;
    CHECK(!camo::camouflage(sample_scene(), o).value().report.figures[0].texture_retried);
    // bad values are refused by name
    camo::Options bad = fast_options();
    bad.texture_retry_below = 1.5;
    CHECK(camo::validate(sample_scene(), bad).message().find("texture_retry_below") != std::string::npos);
    bad = fast_options();
    bad.retry_texture_weight = 0;
    CHECK(camo::validate(sample_scene(), bad).message().find("retry_texture_weight = 0") != std::string::npos);
    bad.texture_retry_below = 0;  // (no retry: any weight will do)
    CHECK(camo::validate(sample_scene(), bad).ok());
}

TEST_CASE("pipeline: a large figure is synthesised at its own scale (Options::scale_synthesis)") {
    // the face at scale 2.2: a box of about 211 x 163, findability cell c = ceil(211 / 32) = 7,
    // pieces of f = floor(3 c / 7) = 3 patches; the sample's own face (scale 0.6, 58 px: c = 2,
    // f = 0) keeps the paper's matching
    const camo::Scene big = camo_test::large_face_scene();
    camo::Options o = fast_options();
    REQUIRE(o.scale_synthesis);  // (the default)
    for (const camo::Difficulty d : {camo::Difficulty::easy, camo::Difficulty::medium}) {
        CAPTURE(camo::difficulty_name(d));
        o.difficulty = d;
        const camo::Result r = camo::camouflage(big, o).value();
        const camo::Rect b = r.report.figures[0].bbox;
        const int cell = (std::max(b.w, b.h) + 31) / 32;
        REQUIRE(std::min(4, 3 * cell / 7) == 3);
        CHECK(r.report.structure_scale == 3);
        // at easy the map of a figure rich in key features (the face's eyes, nose and mouth are
        // more than 8% of it) is followed at half the cell, so the layout around them stays
        const double share =
            double(r.report.figures[0].critical_pixels) / double(camo::count_nonzero(r.answer_key.cview()));
        CAPTURE(share);
        REQUIRE(share >= 0.08);
        CHECK(r.report.map_sigma == (d == camo::Difficulty::easy ? 0.5 * cell : double(cell)));
        CHECK(r.report.to_json().find("\"structure_scale\": 3") != std::string::npos);
        // the key features (automatic here) get their own full-resolution database, once
        bool timed = false;
        for (const auto& tm : r.report.timings_ms) timed = timed || tm.first == "detail database";
        CHECK(timed == (r.report.figures[0].critical_pixels > 0));
        // every figure pixel is a background pixel's bytes, as its provenance says
        const int W = r.image.width();
        for (int y = 0; y < r.image.height(); ++y)
            for (int x = 0; x < W; ++x) {
                if (!r.answer_key.at(x, y)) continue;
                const std::int32_t p = r.provenance.at(x, y);
                REQUIRE(p >= 0);
                for (int c = 0; c < 3; ++c) REQUIRE(r.image.at(x, y, c) == sample().bg.at(p % W, p / W, c));
            }
        // a session's second run reuses its databases and gives the same bytes
        camo::Session session = camo::Session::create(big, o).value();
        const camo::Result first = session.run().value();
        CHECK(first.image.storage() == r.image.storage());
        CHECK(session.run().value().image.storage() == r.image.storage());
        // easy blurs the map by half as much: a session moved to the other difficulty rebuilds
        // its database and gives what a fresh run gives
        const camo::Difficulty other = d == camo::Difficulty::easy ? camo::Difficulty::medium : camo::Difficulty::easy;
        REQUIRE(session.set_difficulty(other).ok());
        camo::Options fresh = o;
        fresh.difficulty = other;
        CHECK(session.run().value().image.storage() == camo::camouflage(big, fresh).value().image.storage());
    }
    {
        // a figure whose key features are a small share of it (an animal's eye: here a 6 x 6
        // critical mask of its own) keeps the whole cell's blur at easy too
        camo::Scene few = big;
        const camo::FigureSpec& spec = few.figures[0];
        camo::Mask eye(spec.image.width(), spec.image.height(), 1);
        for (int y = 0; y < 6; ++y)
            for (int x = 0; x < 6; ++x) eye.at(eye.width() / 2 - 3 + x, eye.height() / 2 - 3 + y) = 255;
        few.figures[0].critical = eye;
        o.difficulty = camo::Difficulty::easy;
        const camo::Result r = camo::camouflage(few, o).value();
        const int cell = (std::max(r.report.figures[0].bbox.w, r.report.figures[0].bbox.h) + 31) / 32;
        REQUIRE(r.report.figures[0].critical_pixels > 0);
        REQUIRE(double(r.report.figures[0].critical_pixels) < 0.08 * double(camo::count_nonzero(r.answer_key.cview())));
        CHECK(r.report.structure_scale == 3);
        CHECK(r.report.map_sigma == double(cell));
    }
    o.difficulty = camo::Difficulty::medium;
    {
        // each stage's progress goes up to 1 and never back (the second database and the detail
        // fill are quiet), and a cancel in the synthesis stops the run
        std::vector<std::pair<std::string, double>> seen;
        camo::Options p = o;
        p.context.progress = [&](const char* stage, double f) {
            seen.push_back({stage, f});
            return true;
        };
        REQUIRE(camo::camouflage(big, p).ok());
        std::map<std::string, double> last;
        for (const auto& e : seen) {
            CAPTURE(e.first);
            if (last.count(e.first)) CHECK(e.second >= last[e.first]);
            last[e.first] = e.second;
        }
        CHECK(last["synthesis"] == 1.0);
        p.context.progress = [](const char* stage, double) { return std::string(stage) != "synthesis"; };
        CAMO_CHECK_ERROR(camo::camouflage(big, p), camo::Errc::cancelled);
    }
    const camo::Result small = camo::camouflage(sample_scene(), o).value();
    CHECK(small.report.structure_scale == 1);
    CHECK(small.report.map_sigma == 0.0);
    o.scale_synthesis = false;
    const camo::Result off = camo::camouflage(big, o).value();
    CHECK(off.report.structure_scale == 1);
    CHECK(off.report.map_sigma == 0.0);
    // the caller's own synthesis settings are kept as they are
    o.scale_synthesis = true;
    o.synthesis.structure_scale = 2;
    const camo::Result own = camo::camouflage(big, o).value();
    CHECK(own.report.structure_scale == 2);
    CHECK(own.report.map_sigma == 0.0);
    o.synthesis.structure_scale = 9;
    CHECK(camo::validate(big, o).message().find("synthesis.structure_scale = 9") != std::string::npos);
}

}  // namespace unit_pipeline
