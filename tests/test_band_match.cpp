#include "camo_test.hpp"
#include "pnm.hpp"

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

/// What the band match chooses by (camo::grain_excess), written out: the worse of the texture
/// over 1.3 and the outline over 1.15, the texture being the largest of texture_ratio and, at
/// the 1 and 2 px scales, the figure's 3x3 contrast over the background's own or its inverse;
/// plus the share of the figure's cells that lost half their grain.
double grain_excess_oracle(const camo::QualityScores& q) {
    double t = q.texture_ratio;
    for (const camo::TextureScale& s : q.scales) {
        if (s.block > 2 || !(s.background_contrast > 0)) continue;
        const double r = s.contrast / s.background_contrast;  // (none at all: 1000 times too smooth)
        t = std::max({t, r, r > 1e-3 ? 1.0 / r : 1e3});
    }
    return std::max(t / 1.3, q.outline_ratio / 1.15) + q.smooth_share;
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
    auto excess = grain_excess_oracle;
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
            o.detail_transfer = false;
            const camo::Result plain = camo::camouflage(scene, o);
            o.detail_transfer = true;
            o.band_match = false;
            const camo::Result off = camo::camouflage(scene, o);
            const camo::FigureReport& f = on.report.figures[0];
            const camo::FigureReport& g = off.report.figures[0];
            REQUIRE(f.has_quality);
            INFO("matched " << f.band_matched << ", hideability " << f.hideability << ": " << excess(f.quality)
                            << " against " << excess(g.quality));
            CHECK(!g.band_matched);
            CHECK(!g.detail_transferred);
            // the detail transfer: a third candidate, kept only where it scores better than the
            // band gains alone (and the result as it was), never without the band match
            const camo::FigureReport& p = plain.report.figures[0];
            CHECK(!p.detail_transferred);
            if (f.detail_transferred) {
                CHECK(f.band_matched);
                // (on a smooth place a candidate is kept without a score to beat when the gains
                // alone leave the band)
                if (f.hideability >= o.seam_blend_below) CHECK(excess(f.quality) < excess(p.quality));
            } else {
                CHECK(on.image.storage() == plain.image.storage());
            }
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

namespace unit_band_match {

namespace {

/// A background of pixel noise (each channel 60 .. 179) and a disk of radius R at (cx, cy) whose
/// fill is the background itself left of cx and the background's mean colour (flat) right of it:
/// a smooth blob in one half of a figure.
Case half_flat_case(int W, int H, int cx, int cy, int R) {
    Case c;
    c.bg = camo::Image<std::uint8_t>(W, H, 3);
    c.key = camo::Mask(W, H, 1);
    camo::detail::Rng rng(11);
    for (std::uint8_t& v : c.bg.storage()) v = std::uint8_t(60 + rng.below(120));
    c.img = camo::Image<std::uint8_t>::copy_of(c.bg.cview());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > R * R) continue;
            c.key.at(x, y) = 1;
            if (x > cx)
                for (int ch = 0; ch < 3; ++ch) c.img.at(x, y, ch) = 120;
        }
    c.bg_lab = camo::to_lab(c.bg.cview()).value();
    c.box = camo::mask_bbox(c.key.cview());
    return c;
}

/// The energy of band k of the L* of `img` over the key's pixels of `part` (by the oracle, the
/// bands taken on `crop`).
double part_energy(const camo::Image<std::uint8_t>& img, const camo::Mask& key, const camo::Rect& crop,
                   const camo::Rect& part, int k) {
    camo::Mask sub(key.width(), key.height(), 1);
    for (int y = part.y; y < part.bottom(); ++y)
        for (int x = part.x; x < part.right(); ++x) sub.at(x, y) = key.at(x, y);
    return band_energy(img, sub, crop, k);
}

}  // namespace

TEST_CASE("band match: window sums are the brute-force sums over clipped windows") {
    camo::detail::Rng rng(4);
    for (const int w : {1, 7, 23})
        for (const int h : {1, 5, 18})
            for (const int r : {0, 1, 4, 30}) {
                CAPTURE(w);
                CAPTURE(h);
                CAPTURE(r);
                Grid v(std::size_t(w) * std::size_t(h));
                for (double& x : v) x = double(rng.below(1000)) / 7.0 - 40.0;
                const Grid s = camo::detail::window_sums(v, w, h, r);
                REQUIRE(s.size() == v.size());
                for (int y = 0; y < h; ++y)
                    for (int x = 0; x < w; ++x) {
                        double want = 0;
                        for (int j = std::max(0, y - r); j <= std::min(h - 1, y + r); ++j)
                            for (int i = std::max(0, x - r); i <= std::min(w - 1, x + r); ++i)
                                want += v[std::size_t(j * w + i)];
                        CHECK(s[std::size_t(y * w + x)] == doctest::Approx(want).epsilon(1e-12).scale(100));
                    }
            }
}

TEST_CASE("band match: the detail transfer's shares are the oracle's window energies") {
    const Case c = half_flat_case(96, 84, 46, 42, 30);
    camo::Rect crop;
    const camo::detail::BandMatch bm =
        camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop);
    bool any = false;
    const camo::detail::TransferShares ts = camo::detail::transfer_shares(
        c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop, bm, any);
    CHECK(any);
    REQUIRE(ts.share.size() == std::size_t(camo::detail::BandMatch::kBands));
    REQUIRE(ts.gain.size() == std::size_t(camo::detail::BandMatch::kBands));
    const int w = crop.w, h = crop.h;
    const int r = std::max(8, (std::max(c.box.w, c.box.h) + 15) / 16) / 2;  // the cells of smooth_share
    Grid Lr(std::size_t(w) * std::size_t(h)), Lb(Lr.size());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float lab[3];
            const std::uint8_t* p = c.img.px(crop.x + x, crop.y + y);
            camo::srgb8_to_lab(p[0], p[1], p[2], lab);
            Lr[std::size_t(y * w + x)] = lab[0];
            Lb[std::size_t(y * w + x)] = c.bg_lab.at(crop.x + x, crop.y + y, 0);
        }
    for (int k = 0; k < camo::detail::BandMatch::kBands; ++k) {
        CAPTURE(k);
        const Grid br = band_2d(Lr, w, h, k), bb = band_2d(Lb, w, h, k);
        double flat_share = 0, kept_share = 0;
        int flat_n = 0, kept_n = 0;
        for (int y = 0; y < h; y += 3)
            for (int x = 0; x < w; x += 3) {
                const std::size_t i = std::size_t(y * w + x);
                const float got = ts.share[std::size_t(k)][i], got_gain = ts.gain[std::size_t(k)][i];
                if (!c.key.at(crop.x + x, crop.y + y)) {
                    CHECK(got == 0.0f);
                    CHECK(got_gain == 1.0f);
                    continue;
                }
                double er = 0, eb = 0, ec = 0;
                for (int j = std::max(0, y - r); j <= std::min(h - 1, y + r); ++j)
                    for (int u = std::max(0, x - r); u <= std::min(w - 1, x + r); ++u) {
                        if (!c.key.at(crop.x + u, crop.y + j)) continue;
                        const std::size_t q = std::size_t(j * w + u);
                        er += br[q] * br[q];
                        eb += bb[q] * bb[q];
                        ec += br[q] * bb[q];
                    }
                REQUIRE(eb > 0);
                // the local gain: the figure's, a raising one only up to the background's energy
                double g = bm.gain[k];
                if (g > 1) g = er > 0 ? std::min(g, std::max(1.0, std::sqrt(eb / er))) : 1.0;
                if (er > 1e-6 * eb) CHECK(double(got_gain) == doctest::Approx(g).epsilon(1e-4));
                // (no detail at all: the gain does not matter, and the window sums' rounding
                // decides whether it is read as 0)
                // the share: ||g B(L) + a B(L_b)||^2 = ||B(L_b)||^2 over the window, solved by
                // bisection (the left side grows with a for a >= 0 here), at most 1
                const double ef = g * g * er, cr = std::max(0.0, g * ec);  // (anti-correlated: as none)
                double want = 0;
                if (ef < eb) {
                    double lo = 0, hi = 1;
                    if (ef + 2 * hi * cr + hi * hi * eb <= eb) lo = hi;
                    for (int it = 0; it < 60 && lo < hi; ++it) {
                        const double mid = 0.5 * (lo + hi);
                        (ef + 2 * mid * cr + mid * mid * eb < eb ? lo : hi) = mid;
                    }
                    want = lo;
                }
                CHECK(double(got) == doctest::Approx(want).epsilon(1e-3).scale(1e-3));
                // far into the flat half (beyond a window and the bands' reach) nearly all of the
                // background's band is missing; far into the kept half none is
                const int fx = crop.x + x - 46;
                if (fx > r + 18) flat_share += got, ++flat_n;
                if (fx < -r - 18) kept_share += got, ++kept_n;
            }
        REQUIRE(flat_n > 0);
        REQUIRE(kept_n > 0);
        // (bands 2 and 3 of pixel noise are weak, and the kept half and the noise past the outline
        // spill into them: detail the background's own, so it is counted as had)
        CHECK(flat_share / flat_n > (k < 2 ? 0.9 : 0.6));
        CHECK(kept_share / kept_n < 0.1);
    }
}

TEST_CASE("band match: a smooth half of a fill gets the background's grain, the other half keeps its own") {
    const Case c = half_flat_case(96, 84, 46, 42, 30);
    camo::Rect crop;
    camo::detail::band_gains(c.img.cview(), c.bg_lab.cview(), c.key.cview(), 1, c.box, crop);
    const camo::ConstImageView<std::uint8_t> bg = c.bg.cview();
    camo::Image<std::uint8_t> gained = camo::Image<std::uint8_t>::copy_of(c.img.cview());
    camo::Image<std::uint8_t> moved = camo::Image<std::uint8_t>::copy_of(c.img.cview());
    REQUIRE(camo::detail::match_bands(gained.view(), c.bg_lab.cview(), c.key.cview(), 1, c.box));
    REQUIRE(camo::detail::match_bands(moved.view(), c.bg_lab.cview(), c.key.cview(), 1, c.box, &bg));
    const camo::Rect flat{46 + 17, 0, 96 - 63, 84}, kept{0, 0, 46 - 17, 84};  // (3 sigma of band 3 off)
    for (int k = 0; k < camo::detail::BandMatch::kBands; ++k) {
        CAPTURE(k);
        const double own = part_energy(c.bg, c.key, crop, flat, k);
        const double before = part_energy(c.img, c.key, crop, flat, k);
        const double by_gain = part_energy(gained, c.key, crop, flat, k);
        const double by_transfer = part_energy(moved, c.key, crop, flat, k);
        REQUIRE(own > 0);
        CHECK(before < (k < 3 ? 0.1 : 0.3) * own);  // (only the bands' spill from around)
        CHECK(by_gain < 0.3 * own);  // a gain of at most 2 cannot raise what is not there
        CHECK(by_transfer > (k < 3 ? 0.6 : 0.5) * own);
        CHECK(by_transfer < 1.4 * own);
        // the half that kept the background's detail keeps near its energy either way
        const double kept_own = part_energy(c.bg, c.key, crop, kept, k);
        const double kept_moved = part_energy(moved, c.key, crop, kept, k);
        CHECK(kept_moved > 0.6 * kept_own);
        CHECK(kept_moved < 2.5 * kept_own);
    }
    // pixels outside the figure are never changed, and the flat half's mean stays (its layout)
    double before = 0, after = 0, n = 0;
    for (int y = 0; y < 84; ++y)
        for (int x = 0; x < 96; ++x)
            for (int ch = 0; ch < 3; ++ch) {
                if (!c.key.at(x, y)) {
                    CHECK(moved.at(x, y, ch) == c.img.at(x, y, ch));
                    continue;
                }
                if (x < 46 + 17) continue;
                before += c.img.at(x, y, ch);
                after += moved.at(x, y, ch);
                n += 1;
            }
    REQUIRE(n > 0);
    CHECK(std::fabs(after - before) / n < 3.0);
    // a fill that is the background: nothing lacks, nothing changes, with the transfer too
    Case same = half_flat_case(96, 84, 46, 42, 30);
    same.img = camo::Image<std::uint8_t>::copy_of(same.bg.cview());
    camo::Image<std::uint8_t> out = camo::Image<std::uint8_t>::copy_of(same.img.cview());
    const camo::ConstImageView<std::uint8_t> sbg = same.bg.cview();
    CHECK(!camo::detail::match_bands(out.view(), same.bg_lab.cview(), same.key.cview(), 1, same.box, &sbg));
    CHECK(out.storage() == same.img.storage());
}

}  // namespace unit_band_match

namespace unit_band_match {

TEST_CASE("pipeline: the detail transfer is kept where it scores better, and takes grain to smooth parts") {
    // the sample in the open loop without the outline blend (as golden: the open loop): the band
    // gains help, the transfer more
    camo::Options o = camo_test::open_loop_options();
    const camo::Scene scene = camo_test::sample_scene();
    const camo::Result on = camo::camouflage(scene, o);
    o.detail_transfer = false;
    const camo::Result plain = camo::camouflage(scene, o);
    const camo::FigureReport& f = on.report.figures[0];
    const camo::FigureReport& p = plain.report.figures[0];
    auto excess = grain_excess_oracle;
    INFO("texture " << f.quality.texture_ratio << " against " << p.quality.texture_ratio << ", smooth share "
                    << f.quality.smooth_share << " against " << p.quality.smooth_share);
    REQUIRE(f.detail_transferred);
    CHECK(f.band_matched);
    CHECK(p.band_matched);
    CHECK(!p.detail_transferred);
    CHECK(excess(f.quality) < excess(p.quality));
    CHECK(f.quality.smooth_share <= p.quality.smooth_share);
    CHECK(on.report.to_json().find("\"detail_transferred\": true") != std::string::npos);
    CHECK(plain.report.to_json().find("\"detail_transferred\": false") != std::string::npos);
    std::size_t inside = 0, outside = 0;
    for (int y = 0; y < on.image.height(); ++y)
        for (int x = 0; x < on.image.width(); ++x)
            for (int c = 0; c < 3; ++c) {
                const bool d = on.image.at(x, y, c) != plain.image.at(x, y, c);
                (on.answer_key.at(x, y) ? inside : outside) += d;
            }
    CHECK(inside > 0);
    CHECK(outside == 0);
}

}  // namespace unit_band_match

namespace unit_band_match {

namespace {
camo::TextureScale grain_scale(int block, double contrast, double background_contrast) {
    camo::TextureScale s;
    s.block = block;
    s.contrast = contrast;
    s.background_contrast = background_contrast;
    return s;
}
}  // namespace

TEST_CASE("band match: it chooses by texture, outline, the grain at 1 and 2 px and the smooth share") {
    camo::QualityScores q;
    q.texture_ratio = 1.04;
    q.outline_ratio = 0.9;
    CHECK(camo::grain_excess(q) == doctest::Approx(1.04 / 1.3));
    CHECK(camo::grain_excess(q) == doctest::Approx(camo::texture_outline_excess(q)));
    // a smooth fill at 1 px: 3x3 contrast 0.8 against the ring where the background had 1.04
    q.scales.push_back(grain_scale(1, 0.8, 1.04));
    CHECK(camo::grain_excess(q) == doctest::Approx(1.3 / 1.3));
    // busier than the background at 2 px counts the same way
    q.scales.push_back(grain_scale(2, 1.5, 1.0));
    CHECK(camo::grain_excess(q) == doctest::Approx(1.5 / 1.3));
    // the coarser scales' contrast is the figure's layout: not counted; nor a scale without the
    // background's own (0)
    q.scales.push_back(grain_scale(8, 3.0, 1.0));
    q.scales.push_back(grain_scale(1, 5.0, 0.0));
    q.scales.push_back(grain_scale(4, 0.0, 1.0));
    CHECK(camo::grain_excess(q) == doctest::Approx(1.5 / 1.3));
    // a fill with no grain at all at 2 px: as smooth as can be
    camo::QualityScores flat = q;
    flat.scales.push_back(grain_scale(2, 0.0, 1.0));
    CHECK(camo::grain_excess(flat) == doctest::Approx(1e3 / 1.3));
    CHECK(camo::grain_excess(flat) == doctest::Approx(grain_excess_oracle(flat)));
    // and the outline still bounds it from the other side
    q.outline_ratio = 2.3;
    CHECK(camo::grain_excess(q) == doctest::Approx(2.0));
    CHECK(camo::grain_excess(q) == doctest::Approx(grain_excess_oracle(q)));
    // a smooth part the averages miss: a tenth of the cells smooth costs 0.1 on top
    q.smooth_share = 0.1;
    CHECK(camo::grain_excess(q) == doctest::Approx(2.1));
    CHECK(camo::grain_excess(q) == doctest::Approx(grain_excess_oracle(q)));
    q.outline_ratio = 0.9;
    CHECK(camo::grain_excess(q) == doctest::Approx(1.5 / 1.3 + 0.1));
}

}  // namespace unit_band_match
