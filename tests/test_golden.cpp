// Golden digests of every stage's output: the proof that a refactor changes no output byte.
// Each case hashes everything a run returns (the image, the answer key, the provenance, the
// target map, every stage image and the report's numbers at 6 significant digits, so a last-bit
// difference of a platform's libm cannot flip it) for one configuration that reaches stages the
// plain golden hash (test_pipeline.cpp) does not: every difficulty, the open loop, several
// figures with background warping, the session's re-runs, placement search, the baselines and
// the stages called on their own. Update a digest only with a note of why (as in pnm.hpp).
#include "camo_test.hpp"
#include "pnm.hpp"

#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

namespace unit_golden {

using camo_test::fnv1a;
using camo_test::sample;
using camo_test::sample_scene;

struct Digest {
    std::uint64_t h = 1469598103934665603ull;
    void bytes(const void* p, std::size_t n) {
        const auto* b = static_cast<const std::uint8_t*>(p);
        for (std::size_t i = 0; i < n; ++i) {
            h ^= b[i];
            h *= 1099511628211ull;
        }
    }
    void text(const std::string& s) { bytes(s.data(), s.size()); }
    void num(double v) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.6g;", v);
        text(buf);
    }
    template <class T>
    void image(const camo::Image<T>& im) {
        num(im.width());
        num(im.height());
        num(im.channels());
        if (std::is_floating_point<T>::value) {
            for (T v : im.storage()) num(static_cast<double>(v));
        } else {
            bytes(im.storage().data(), im.storage().size() * sizeof(T));
        }
    }
    void result(const camo::Result& r) {
        image(r.image);
        image(r.answer_key);
        image(r.provenance);
        image(r.target_map);
        for (const camo::StageImage& s : r.stages) {
            text(s.name);
            image(s.image);
        }
        const camo::Report& rep = r.report;
        num(double(rep.background_segments));
        for (float l : rep.background_levels) num(l);
        num(double(rep.database_rows));
        num(double(rep.clusters));
        num(rep.mean_match_distance);
        num(double(rep.scaffold_patches));
        num(double(rep.interior_patches));
        num(double(rep.coherent_patches));
        for (const camo::FigureReport& f : rep.figures) {
            text(f.name);
            text(f.difficulty);
            for (double v : {f.lambda, f.balance, f.distractor_ratio, double(f.figure_segments),
                             double(f.background_segments), double(f.immersion_edges), double(f.standout_edges),
                             f.energy_original.immersion, f.energy_original.standout, f.energy_final.immersion,
                             f.energy_final.standout, double(f.swap_sweeps), double(f.swap_moves), f.placement.x,
                             f.placement.y, f.placement.angle_deg, f.placement.scale, double(f.distractor_candidates),
                             double(f.distractors_chosen), double(f.distractor_pixels), double(f.warped),
                             f.crossing_before, f.crossing_after, f.quality.immersion, f.quality.outline,
                             f.quality.recognisability, f.quality.texture_distance, f.quality.outline_contrast,
                             double(f.critical_pixels), f.findability.normalised, f.findability.prominence,
                             double(f.findability.rank), double(f.band_reached), f.clue_before, f.clue_after,
                             double(f.findability_tries)})
                num(v);
        }
    }
};

inline std::string hex(std::uint64_t h) {
    char buf[20];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

#define CAMO_GOLDEN(d, expected)                     \
    do {                                             \
        MESSAGE("digest " << hex((d).h));            \
        CHECK(hex((d).h) == std::string(expected));  \
    } while (0)

inline camo::Options opts(camo::Difficulty d) {
    camo::Options o = camo_test::golden_options();
    o.difficulty = d;
    o.stage_images = true;
    return o;
}

TEST_CASE("golden: each difficulty with its stage images") {
    const camo::Scene scene = sample_scene();
    Digest easy, hard;
    easy.result(camo::camouflage(scene, opts(camo::Difficulty::easy)));
    hard.result(camo::camouflage(scene, opts(camo::Difficulty::hard)));
    CAMO_GOLDEN(easy, "894c6f7bc9636b0e");
    CAMO_GOLDEN(hard, "802c170fef3dda3e");
    // the face at easy runs without the smooth-source penalty (issue #18,
    // SynthesisOptions::smooth_penalty; Session::synthesis_options), so its digest is the one from
    // before the penalty; at hard without it, the one from before it
    camo::Options o = opts(camo::Difficulty::hard);
    o.synthesis.smooth_penalty = 0;
    Digest plain;
    plain.result(camo::camouflage(scene, o));
    CAMO_GOLDEN(plain, "d264127e23cfb32e");
}

TEST_CASE("golden: the open loop (explicit lambda and clue, no outline blend, no automatic key features)") {
    camo::Options o = camo_test::open_loop_options();
    o.stage_images = true;
    Digest d;
    const camo::Result r = camo::camouflage(sample_scene(), o);
    d.result(r);
    // without the outline blend the pieces' joins show, and the seam blend scores better here
    // (issue #18: Options::seam_blend_by_score), and so does the band match (Options::band_match)
    // with the detail transfer (Options::detail_transfer); without the transfer, the digest from
    // before it existed; without the band match, the one from before that, and without both the
    // one from before the seam blend by score
    CAMO_GOLDEN(d, "81fa3dff9da3edfd");
    CHECK(r.report.figures[0].detail_transferred);
    o.detail_transfer = false;
    Digest untransferred;
    const camo::Result u = camo::camouflage(sample_scene(), o);
    untransferred.result(u);
    CAMO_GOLDEN(untransferred, "37bf5c52feadaa3f");
    CHECK(!u.report.figures[0].detail_transferred);
    CHECK(u.report.figures[0].band_matched);
    o.band_match = false;
    Digest unmatched;
    unmatched.result(camo::camouflage(sample_scene(), o));
    CAMO_GOLDEN(unmatched, "e8c21d07e0edee68");
    o.seam_blend_by_score = false;
    Digest before;
    before.result(camo::camouflage(sample_scene(), o));
    CAMO_GOLDEN(before, "b4d6ada7f293d27e");
}

TEST_CASE("golden: a large figure synthesised at its own scale (Options::scale_synthesis)") {
    // the face at scale 2.2: structure scale 3, the map blurred by the findability cell (7 px)
    // at medium and by half of it at easy, the key features filled again at full resolution
    const camo::Scene scene = camo_test::large_face_scene();
    Digest medium, easy;
    const camo::Result r = camo::camouflage(scene, opts(camo::Difficulty::medium));
    REQUIRE(r.report.structure_scale == 3);
    medium.result(r);
    medium.num(r.report.structure_scale);
    medium.num(r.report.map_sigma);
    easy.result(camo::camouflage(scene, opts(camo::Difficulty::easy)));
    CAMO_GOLDEN(medium, "fd897fec960386e4");
    CAMO_GOLDEN(easy, "ef3733c3ff6de6b7");
    camo::Options coarse = opts(camo::Difficulty::easy);
    coarse.sharp_easy_clue = false;  // (the digest from before Options::sharp_easy_clue)
    Digest coarse_clue;
    coarse_clue.result(camo::camouflage(scene, coarse));
    CAMO_GOLDEN(coarse_clue, "c611d70ab3cb0743");
    // the digests before SynthesisOptions::seam_band (the refinement free over every pixel)
    camo::Options free_seams = opts(camo::Difficulty::medium);
    free_seams.synthesis.seam_band = 0;
    Digest before;
    const camo::Result rb = camo::camouflage(scene, free_seams);
    before.result(rb);
    before.num(rb.report.structure_scale);
    before.num(rb.report.map_sigma);
    CAMO_GOLDEN(before, "3d9dfacb7362614c");
}

TEST_CASE("golden: two figures with background warping") {
    camo::Scene scene = sample_scene();
    scene.figures[0].at.y = 70;  // up against the skyline: the warp has contours to move
    camo::Placement at;
    at.x = 0.72 * scene.background.width();
    at.y = 0.62 * scene.background.height();
    at.scale = 0.45;
    at.angle_deg = 15.0;
    camo::FigureSpec& second = scene.add_figure(sample().face.cview(), at);
    second.has_difficulty = true;
    second.difficulty = camo::Difficulty::hard;
    camo::Options o = opts(camo::Difficulty::easy);
    o.warp_background = true;
    const camo::Result r = camo::camouflage(scene, o);
    CHECK(r.report.figures.size() == 2);
    CHECK(r.report.figures[0].warped);  // the warp ran, so the digest covers it
    // the second figure sits on the smooth water, where the background cannot hide it: the seam
    // blend and the band match (issue #18) run for it, the detail transfer for one of them;
    // without the transfer the digest is the one from before it; without textured labels (issue
    // #18) too the one from before them, without the band match too the one from before it
    // existed, and without the seam blend as well the one from before the seam blend
    CHECK(r.report.figures[0].hideability >= o.seam_blend_below);
    CHECK(r.report.figures[1].hideability < o.seam_blend_below);
    CHECK(r.report.figures[1].band_matched);
    Digest d;
    d.result(r);
    CAMO_GOLDEN(d, "dd2cd36857aa7eec");
    o.detail_transfer = false;
    Digest untransferred;
    const camo::Result u = camo::camouflage(scene, o);
    untransferred.result(u);
    CAMO_GOLDEN(untransferred, "e6105dc584844384");
    CHECK((r.report.figures[0].detail_transferred || r.report.figures[1].detail_transferred));
    CHECK(!u.report.figures[0].detail_transferred);
    CHECK(!u.report.figures[1].detail_transferred);
    o.textured_labels = false;
    Digest untextured;
    untextured.result(camo::camouflage(scene, o));
    CAMO_GOLDEN(untextured, "b90520a0ce30815c");
    o.band_match = false;  // (here the band match is not kept: the same digest as without textured labels)
    Digest unmatched;
    unmatched.result(camo::camouflage(scene, o));
    CAMO_GOLDEN(unmatched, "b90520a0ce30815c");
    o.seam_blend_below = 0;
    o.seam_blend_by_score = false;
    Digest before;
    before.result(camo::camouflage(scene, o));
    CAMO_GOLDEN(before, "1e4199fc697306d5");
}

TEST_CASE("golden: session re-runs") {
    // a run at medium, one at easy, one at easy with seed 7, in one session
    auto reruns = [](const camo::Scene& scene, const camo::Options& o) {
        camo::Session s = camo::Session::create(scene, o);
        Digest d;
        d.result(s.run());
        CHECK(s.set_difficulty(camo::Difficulty::easy).ok());
        d.result(s.run());
        s.set_seed(7);
        d.result(s.run());
        return d;
    };
    const Digest d = reruns(sample_scene(), camo_test::golden_options());
    CAMO_GOLDEN(d, "1e502c3bf406d313");
    // the face at scale 1.2 (findability cell 4): at easy the clue at half the cell
    // (Options::sharp_easy_clue), so the digest differs from the coarse clue's; the sample's face
    // (cell 2) keeps the coarse clue, the same bytes either way
    const camo::Scene larger = camo_test::face_scene(110, 94, 1.2);
    camo::Options coarse = camo_test::golden_options();
    coarse.sharp_easy_clue = false;
    const Digest sharp = reruns(larger, camo_test::golden_options()), soft = reruns(larger, coarse);
    CAMO_GOLDEN(sharp, "0ecd019009df3aef");
    CAMO_GOLDEN(soft, "943504ff15e154ab");
    CHECK(reruns(sample_scene(), coarse).h == d.h);
}

namespace {
Digest placement_search_digest(const camo::Options& o) {
    const camo::Scene scene = sample_scene();
    const camo::FigureSpec& f = scene.figures[0];
    const camo::PlacementSearch ps =
        camo::PlacementSearch::create(scene.background.cview(), f.image.cview(), f.mask.cview(), o, f);
    Digest d;
    const std::vector<camo::PlacementScore> top = ps.global(f.at);  // (not a range-for over a temporary's value())
    CHECK(top.size() == 10);
    for (const camo::PlacementScore& p : top) {
        for (double v : {p.at.x, p.at.y, p.at.angle_deg, p.at.scale, p.energy, double(p.evaluations)}) d.num(v);
    }
    const camo::PlacementScore local = ps.refine(f.at);
    for (double v : {local.at.x, local.at.y, local.at.angle_deg, local.energy, double(local.evaluations)}) d.num(v);
    return d;
}
}  // namespace

TEST_CASE("golden: placement search") {
    // The global search leaves out places that cannot hide the figure (issue #18: the sample's
    // sky); with that off it gives the digest it gave before hideability existed.
    CAMO_GOLDEN(placement_search_digest(camo_test::golden_options()), "fe6b0a52255dfb29");
    camo::Options all = camo_test::golden_options();
    all.hideability.min_hideability = 0;
    CAMO_GOLDEN(placement_search_digest(all), "db0a6ade29e1ab75");
}

TEST_CASE("golden: the baselines") {
    const camo::Scene scene = sample_scene();
    const camo::FigureSpec& f = scene.figures[0];
    const camo::PlacedFigure pf = camo::place_figure(f.image.cview(), f.mask.cview(), f.at, scene.background.width(),
                                                     scene.background.height());
    Digest d;
    for (camo::Baseline b : {camo::Baseline::alpha, camo::Baseline::poisson, camo::Baseline::texture_transfer,
                             camo::Baseline::poisson_texture})
        d.image(camo::run_baseline(b, scene.background.cview(), pf.rgb.cview(), pf.mask.cview(), 3).value());
    CAMO_GOLDEN(d, "0b86edcda63264dc");
}

TEST_CASE("golden: stages on their own (segmentation, k-means)") {
    const camo::Image<float> L = camo::to_luminance(sample().bg.cview());
    Digest seg;
    const camo::Segmentation s = camo::segment(L.cview());
    seg.image(s.labels);
    for (const camo::Segment& g : s.segments) {
        for (double v : {double(g.area), double(g.level), double(g.value), double(g.mean_L)}) seg.num(v);
    }
    CAMO_GOLDEN(seg, "2938840eb87a6b0d");

    Digest km;
    std::vector<float> rows;
    camo::detail::Rng rng(11);
    for (int i = 0; i < 3000 * 6; ++i) rows.push_back(float(rng.uniform()) + float(i % 7) * 0.3f);
    camo::detail::KMeansOptions ko;
    ko.k = 40;
    const camo::detail::KMeans k = camo::detail::kmeans(rows.data(), 3000, 6, ko);
    for (int a : k.assignment) km.num(a);
    for (float c : k.centroids) km.num(c);
    km.num(k.iterations);
    CAMO_GOLDEN(km, "4050e5ff43de0f3f");
}

#undef CAMO_GOLDEN

}  // namespace unit_golden
