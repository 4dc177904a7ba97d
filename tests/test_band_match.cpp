#include "camo_test.hpp"

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_band_match {

namespace {

using Grid = std::vector<double>;

/// The Gaussian of detail::gaussian_taps(s) with clamped borders, as a 2-D sum over the whole
/// window (the oracle of the separable passes).
Grid gauss_2d(const Grid& v, int w, int h, double s) {
    const std::vector<double> g = camo::detail::gaussian_taps(s);
    const int r = int(g.size() / 2);
    Grid out(v.size(), 0.0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double a = 0;
            for (int j = -r; j <= r; ++j)
                for (int i = -r; i <= r; ++i) {
                    const int xx = std::min(w - 1, std::max(0, x + i)), yy = std::min(h - 1, std::max(0, y + j));
                    a += g[std::size_t(i + r)] * g[std::size_t(j + r)] * v[std::size_t(yy * w + xx)];
                }
            out[std::size_t(y * w + x)] = a;
        }
    return out;
}

/// Band k of v by the 2-D oracle: G_{s_{k-1}} v - G_{s_k} v (G_0 v = v).
Grid band_2d(const Grid& v, int w, int h, int k) {
    const Grid a = k == 0 ? v : gauss_2d(v, w, h, camo::detail::BandMatch::kSigma[k - 1]);
    const Grid b = gauss_2d(v, w, h, camo::detail::BandMatch::kSigma[k]);
    Grid d(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) d[i] = a[i] - b[i];
    return d;
}

struct Case {
    camo::Image<std::uint8_t> img, bg;
    camo::Image<float> bg_lab;
    camo::Mask key;
    camo::Rect box;
};

/// A smooth background (a slow ramp) and a disk of radius R at (cx, cy) whose fill is the
/// background plus `noise` (uniform, +-noise) plus a sharp-edged square of `step` in its middle.
Case smooth_case(int W, int H, int cx, int cy, int R, int noise, int step, std::uint64_t seed = 3) {
    Case c;
    c.bg = camo::Image<std::uint8_t>(W, H, 3);
    c.key = camo::Mask(W, H, 1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int ch = 0; ch < 3; ++ch) c.bg.at(x, y, ch) = std::uint8_t(90 + x / 4 + y / 6 + 10 * ch);
    c.img = camo::Image<std::uint8_t>::copy_of(c.bg.cview());
    camo::detail::Rng rng(seed);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > R * R) continue;
            c.key.at(x, y) = 1;
            const int n = noise > 0 ? int(rng.below(std::uint64_t(2 * noise + 1))) - noise : 0;
            const int sq = std::abs(x - cx) < R / 3 && std::abs(y - cy) < R / 3 ? step : 0;
            for (int ch = 0; ch < 3; ++ch)
                c.img.at(x, y, ch) = std::uint8_t(std::min(255, std::max(0, c.bg.at(x, y, ch) + n + sq)));
        }
    c.bg_lab = camo::to_lab(c.bg.cview()).value();
    c.box = camo::mask_bbox(c.key.cview());
    return c;
}

/// The energy of band k of the L* of `img` over the key's pixels (by the oracle).
double band_energy(const camo::Image<std::uint8_t>& img, const camo::Mask& key, const camo::Rect& crop, int k) {
    const int w = crop.w, h = crop.h;
    Grid L(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float lab[3];
            const std::uint8_t* p = img.px(crop.x + x, crop.y + y);
            camo::srgb8_to_lab(p[0], p[1], p[2], lab);
            L[std::size_t(y * w + x)] = lab[0];
        }
    const Grid b = band_2d(L, w, h, k);
    double e = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (key.at(crop.x + x, crop.y + y)) e += b[std::size_t(y * w + x)] * b[std::size_t(y * w + x)];
    return e;
}

}  // namespace

TEST_CASE("band match: the gains are the 2-D oracle's band energies, capped at 1") {
    const Case c = smooth_case(90, 80, 44, 40, 18, 12, 40);
    camo::Rect crop;
    const camo::detail::BandMatch bm =
        camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop);
    // the crop: the figure's box grown by kMargin, clamped to the image
    CHECK(crop.x == std::max(0, c.box.x - camo::detail::BandMatch::kMargin));
    CHECK(crop.right() == std::min(90, c.box.right() + camo::detail::BandMatch::kMargin));
    for (int k = 0; k < camo::detail::BandMatch::kBands; ++k) {
        CAPTURE(k);
        // the background's L* as the pipeline gives it (its Lab plane), through the oracle
        Grid Lb(std::size_t(crop.w) * std::size_t(crop.h));
        for (int y = 0; y < crop.h; ++y)
            for (int x = 0; x < crop.w; ++x) Lb[std::size_t(y * crop.w + x)] = c.bg_lab.at(crop.x + x, crop.y + y, 0);
        const Grid bb = band_2d(Lb, crop.w, crop.h, k);
        double eb = 0;
        for (int y = 0; y < crop.h; ++y)
            for (int x = 0; x < crop.w; ++x)
                if (c.key.at(crop.x + x, crop.y + y))
                    eb += bb[std::size_t(y * crop.w + x)] * bb[std::size_t(y * crop.w + x)];
        const double er = band_energy(c.img, c.key, crop, k);
        REQUIRE(er > 0);
        const double want = std::min(1.0, std::sqrt(eb / er));
        CHECK(bm.gain[k] == doctest::Approx(want).epsilon(1e-9));
        CHECK(bm.gain[k] < 0.9);  // noise and a sharp square on a ramp: every band has too much
    }
    // another id than the key's: no pixels, no energy, gains 1
    const camo::detail::BandMatch none =
        camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 2, c.box, crop);
    for (double g : none.gain) CHECK(g == 1.0);
}

TEST_CASE("band match: a busy fill on a smooth place takes the background's energy, nothing else changes") {
    const Case c = smooth_case(90, 80, 44, 40, 18, 12, 40);
    camo::Image<std::uint8_t> out = camo::Image<std::uint8_t>::copy_of(c.img.cview());
    REQUIRE(camo::detail::match_bands(out.view(), c.bg_lab.cview(), c.key.cview(), 1, c.box));
    camo::Rect crop;
    camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop);
    for (int k = 0; k < camo::detail::BandMatch::kBands; ++k) {
        CAPTURE(k);
        const double before = band_energy(c.img, c.key, crop, k), after = band_energy(out, c.key, crop, k);
        const double own = band_energy(c.bg, c.key, crop, k);
        CHECK(after < 0.5 * before);                 // the excess detail is taken down, most of it
        CHECK(after < own + 0.15 * (before - own));  // close to the background's own level
    }
    double mean_in = 0, mean_out = 0, n = 0;
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 90; ++x)
            for (int ch = 0; ch < 3; ++ch) {
                if (!c.key.at(x, y)) {
                    CHECK(out.at(x, y, ch) == c.img.at(x, y, ch));  // outside the figure: untouched
                    continue;
                }
                mean_in += c.img.at(x, y, ch);
                mean_out += out.at(x, y, ch);
                n += 1;
            }
    CHECK(std::fabs(mean_out - mean_in) / n < 1.5);  // the coarse layout (here: the mean) stays
    // the outline's pixels change far less than the inside's (the weight falls towards 0 there:
    // the outline blend's seam stays)
    double edge_change = 0, deep_change = 0, edges = 0, deep = 0;
    for (int y = 1; y + 1 < 80; ++y)
        for (int x = 1; x + 1 < 90; ++x) {
            if (!c.key.at(x, y)) continue;
            const bool edge = !c.key.at(x - 1, y) || !c.key.at(x + 1, y) || !c.key.at(x, y - 1) || !c.key.at(x, y + 1);
            const double d = std::fabs(double(out.at(x, y, 1)) - double(c.img.at(x, y, 1)));
            const double r = std::hypot(x - 44, y - 40);
            if (edge) {
                edge_change += d;
                edges += 1;
            } else if (r < 18 - 6) {
                deep_change += d;
                deep += 1;
            }
        }
    REQUIRE(edges > 0);
    REQUIRE(deep > 0);
    CHECK(edge_change / edges < 0.3 * deep_change / deep);
}

TEST_CASE("band match: a fill like the background is left as it is, a smoother one gets detail back") {
    // the fill is the background itself: every gain is 1, nothing changes, and it says so
    Case same = smooth_case(90, 80, 44, 40, 18, 0, 0);
    camo::Image<std::uint8_t> out = camo::Image<std::uint8_t>::copy_of(same.img.cview());
    CHECK(!camo::detail::match_bands(out.view(), same.bg_lab.cview(), same.key.cview(), 1, same.box));
    CHECK(out.storage() == same.img.storage());
    // a noisy background, the fill its 5x5 mean: a smudge, whose bands are raised
    Case c = smooth_case(90, 80, 44, 40, 18, 0, 0);
    camo::detail::Rng rng(5);
    for (std::uint8_t& v : c.bg.storage()) v = std::uint8_t(60 + rng.below(120));
    c.bg_lab = camo::to_lab(c.bg.cview()).value();
    c.img = camo::Image<std::uint8_t>::copy_of(c.bg.cview());
    for (int y = 0; y < 80; ++y)
        for (int x = 0; x < 90; ++x) {
            if (!c.key.at(x, y)) continue;
            for (int ch = 0; ch < 3; ++ch) {
                int s = 0, m = 0;
                for (int dy = -2; dy <= 2; ++dy)
                    for (int dx = -2; dx <= 2; ++dx) {
                        const int xx = std::min(89, std::max(0, x + dx)), yy = std::min(79, std::max(0, y + dy));
                        s += c.bg.at(xx, yy, ch);
                        ++m;
                    }
                c.img.at(x, y, ch) = std::uint8_t(s / m);
            }
        }
    camo::Rect crop;
    const camo::detail::BandMatch bm =
        camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop);
    out = camo::Image<std::uint8_t>::copy_of(c.img.cview());
    REQUIRE(camo::detail::match_bands(out.view(), c.bg_lab.cview(), c.key.cview(), 1, c.box));
    for (int k = 0; k < camo::detail::BandMatch::kBands; ++k) {
        CAPTURE(k);
        const double before = band_energy(c.img, c.key, crop, k), own = band_energy(c.bg, c.key, crop, k);
        const double after = band_energy(out, c.key, crop, k);
        REQUIRE(before > 0);
        // the gain raises the band towards the background's, at most kMaxGain times
        CHECK(bm.gain[k] ==
              doctest::Approx(std::min(camo::detail::BandMatch::kMaxGain, std::sqrt(own / before))).epsilon(1e-9));
        CHECK(bm.gain[k] > 1.0);
        CHECK(after > before);
        CHECK(after < camo::detail::BandMatch::kMaxGain * camo::detail::BandMatch::kMaxGain * before * 1.05);
        // nearer the background's own (the coarsest band gets some of the raised finer ones
        // through the feathered weight and L*'s curve: 346 -> 526 for 399 here)
        if (k + 1 < camo::detail::BandMatch::kBands) CHECK(std::fabs(after - own) < std::fabs(before - own));
    }
}

}  // namespace unit_band_match

namespace unit_band_match {

TEST_CASE("pipeline: the band match is kept where the place is smooth or it scores better") {
    // left: soft blobs (out of focus, a smooth place: the band match always runs there), right:
    // pixel noise of two levels (no fill has more fine detail than that: nothing to match)
    const int W = 320, H = 200;
    camo::Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(8);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double blobs = 30 * std::sin(x / 17.0) * std::cos(y / 13.0) + 20 * std::sin((x + 2 * y) / 23.0);
            const int v = x < W / 2 ? 128 + int(blobs) : 60 + 130 * int(rng.below(2));
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(std::min(255, std::max(0, v + 6 * c)));
        }
    const camo::Image<std::uint8_t> fig = camo_test::ellipse_figure(70, 56);
    auto excess = [](const camo::QualityScores& q) { return std::max(q.texture_ratio / 1.3, q.outline_ratio / 1.15); };
    int matched = 0, kept = 0;
    for (const bool closed : {false, true})
        for (const double x : {80.0, 240.0}) {
            CAPTURE(x);
            CAPTURE(closed);
            camo::Scene scene(bg.cview());
            scene.add_figure(fig.cview(), camo_test::at_xy(x, 100));
            camo::Options o;
            o.synthesis.clusters = 64;
            o.closed_loop = closed;
            o.difficulty = camo::Difficulty::medium;
            o.band_match = true;
            const camo::Result on = camo::camouflage(scene, o);
            o.band_match = false;
            const camo::Result off = camo::camouflage(scene, o);
            const camo::FigureReport& f = on.report.figures[0];
            const camo::FigureReport& g = off.report.figures[0];
            REQUIRE(f.has_quality);
            INFO("matched " << f.band_matched << ", hideability " << f.hideability << ": " << excess(f.quality)
                            << " against " << excess(g.quality));
            CHECK(!g.band_matched);
            CHECK((on.image.storage() == off.image.storage()) == !f.band_matched);
            const bool smooth = f.hideability < o.seam_blend_below;
            CHECK(smooth == (x < W / 2));
            // kept only where the place is smooth or the scores are better
            if (f.band_matched && !smooth) CHECK(excess(f.quality) < excess(g.quality));
            if (smooth) CHECK(f.band_matched);  // (the blobs' fill has steps and speckle to take out)
            // a figure in its difficulty's band stays in it
            if (closed && g.band_reached) CHECK(f.band_reached);
            // pixels outside the figure are the same either way
            std::size_t differ = 0;
            for (int yy = 0; yy < H; ++yy)
                for (int xx = 0; xx < W; ++xx)
                    if (!on.answer_key.at(xx, yy))
                        for (int c = 0; c < 3; ++c) differ += on.image.at(xx, yy, c) != off.image.at(xx, yy, c);
            CHECK(differ == 0);
            bool timed = false;
            for (const auto& t : on.report.timings_ms) timed = timed || t.first == "band match";
            CHECK(timed);
            CHECK(on.report.to_json().find(f.band_matched ? "\"band_matched\": true" : "\"band_matched\": false") !=
                  std::string::npos);
            (f.band_matched ? matched : kept)++;
        }
    CHECK(matched > 0);  // (both outcomes happen)
    CHECK(kept > 0);
    // without quality scores there is nothing to decide by: no band match, not even tried
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), camo_test::at_xy(80, 100));
    camo::Options o;
    o.synthesis.clusters = 64;
    o.quality_scores = false;
    const camo::Result r = camo::camouflage(scene, o).value();
    CHECK(!r.report.figures[0].band_matched);
    for (const auto& t : r.report.timings_ms) CHECK(t.first != "band match");
}

}  // namespace unit_band_match
