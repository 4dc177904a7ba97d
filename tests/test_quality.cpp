#include "camo_test.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_quality {

namespace {

using camo::Image;
using camo::Mask;

// A busy, stationary texture: i.i.d. grey noise with a little colour.
Image<std::uint8_t> noise_texture(int w, int h, std::uint64_t seed, int lo = 40, int hi = 215) {
    camo::detail::Rng rng(seed);
    Image<std::uint8_t> img(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int v = static_cast<int>(rng.between(lo, hi));
            img.at(x, y, 0) = static_cast<std::uint8_t>(v);
            img.at(x, y, 1) = static_cast<std::uint8_t>(std::max(0, v - 10));
            img.at(x, y, 2) = static_cast<std::uint8_t>(std::max(0, v - 25));
        }
    return img;
}

using camo_test::disc_mask;

Image<float> luminance(const Image<std::uint8_t>& img) { return camo::to_luminance(img.cview()); }

// Brute-force Pearson correlation over the mask (no smoothing).
double pearson_brute(const Image<float>& a, const Image<float>& b, const Mask& m) {
    std::vector<double> xa, xb;
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x)
            if (m.at(x, y)) {
                xa.push_back(a.at(x, y));
                xb.push_back(b.at(x, y));
            }
    const double n = static_cast<double>(xa.size());
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < xa.size(); ++i) {
        ma += xa[i] / n;
        mb += xb[i] / n;
    }
    double saa = 0, sbb = 0, sab = 0;
    for (std::size_t i = 0; i < xa.size(); ++i) {
        saa += (xa[i] - ma) * (xa[i] - ma);
        sbb += (xb[i] - mb) * (xb[i] - mb);
        sab += (xa[i] - ma) * (xb[i] - mb);
    }
    return sab / std::sqrt(saa * sbb);
}

}  // namespace

TEST_CASE("quality: the distance transform is the exact squared distance to the nearest site") {
    camo::detail::Rng rng(7);
    for (int trial = 0; trial < 40; ++trial) {
        const int w = 1 + static_cast<int>(rng.below(17)), h = 1 + static_cast<int>(rng.below(13));
        const double density = trial % 4 == 0 ? 0.02 : 0.2;
        std::vector<std::uint8_t> site(static_cast<std::size_t>(w * h), 0);
        for (auto& s : site) s = rng.uniform() < density ? 1 : 0;
        const std::vector<double> d2 = camo::detail::distance_transform_sq(site, w, h);
        bool any = false;
        for (auto s : site) any = any || s;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                long long best = std::numeric_limits<long long>::max();
                for (int v = 0; v < h; ++v)
                    for (int u = 0; u < w; ++u)
                        if (site[static_cast<std::size_t>(v * w + u)])
                            best = std::min(best, static_cast<long long>((u - x) * (u - x) + (v - y) * (v - y)));
                const double got = d2[static_cast<std::size_t>(y * w + x)];
                if (any)
                    CHECK(got == static_cast<double>(best));
                else
                    CHECK(got >= 1e29);
            }
    }
}

TEST_CASE("quality: a figure made of the background itself is fully immersed, with no outline") {
    const auto bg = noise_texture(160, 140, 3);
    const Mask m = disc_mask(160, 140, 80, 70, 30);
    const Image<float> L = luminance(bg);  // "original" = what is there
    const camo::QualityScores q = camo::score_figure(bg.cview(), m.cview(), L.cview());
    CHECK(q.immersion > 0.95);
    CHECK(q.immersion <= 1.0);
    CHECK(q.outline == doctest::Approx(1.0).epsilon(0.05));
    CHECK(q.recognisability == doctest::Approx(1.0).epsilon(1e-9));
    CHECK(q.figure_pixels == camo::count_nonzero(m.cview()));
    CHECK(q.ring_radius == doctest::Approx(0.25 * std::sqrt(double(q.figure_pixels))));
    CHECK(q.figure_samples > 10);
    CHECK(q.ring_samples > 10);
    // ring pixels: brute force over the definition
    std::size_t ring = 0;
    for (int y = 0; y < 140; ++y)
        for (int x = 0; x < 160; ++x) {
            if (m.at(x, y)) continue;
            bool nearf = false;
            for (int v = 0; v < 140 && !nearf; ++v)
                for (int u = 0; u < 160; ++u)
                    if (m.at(u, v) && double((u - x) * (u - x) + (v - y) * (v - y)) <= q.ring_radius * q.ring_radius) {
                        nearf = true;
                        break;
                    }
            ring += nearf;
        }
    CHECK(q.ring_pixels == ring);
}

TEST_CASE("quality: a flat grey blob in a noisy texture is not immersed, a bright hard disc has a strong outline") {
    const auto bg = noise_texture(160, 140, 5);
    const auto calm = noise_texture(160, 140, 6, 90, 150);  // for the outline: moderate contrast
    const Mask m = disc_mask(160, 140, 80, 70, 30);
    const Image<float> L = luminance(bg);
    Image<std::uint8_t> flat = bg, bright = calm;
    for (int y = 0; y < 140; ++y)
        for (int x = 0; x < 160; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) {
                    flat.at(x, y, c) = 120;
                    bright.at(x, y, c) = 255;
                }
    const camo::QualityScores same = camo::score_figure(bg.cview(), m.cview(), L.cview());
    const camo::QualityScores calm_same = camo::score_figure(calm.cview(), m.cview(), L.cview());
    const camo::QualityScores qf = camo::score_figure(flat.cview(), m.cview(), L.cview());
    const camo::QualityScores qb = camo::score_figure(bright.cview(), m.cview(), L.cview());
    CHECK(qf.immersion < 0.4);
    CHECK(qb.immersion < 0.4);
    CHECK(qf.texture_distance > 3 * qf.texture_reference);
    CHECK(calm_same.outline == doctest::Approx(1.0).epsilon(0.05));
    CHECK(qb.outline > 4.0);
    // the outline ratio is the definition: (mean contrast across the outline + jnd) / (mean ring contrast + jnd)
    CHECK(qb.outline == doctest::Approx((qb.outline_contrast + 2.3) / (qb.ring_contrast + 2.3)));
    CHECK(qb.ring_contrast == doctest::Approx(calm_same.ring_contrast));
    // the ring's own contrast does not depend on what is inside the figure
    CHECK(qf.ring_contrast == same.ring_contrast);
    // a flat, constant figure has nothing to correlate: recognisability 0 by definition
    CHECK(qf.recognisability == 0.0);
}

TEST_CASE("quality: a foreign texture (stripes) or a colour shift lowers immersion") {
    const auto bg = noise_texture(160, 140, 11);
    const Mask m = disc_mask(160, 140, 80, 70, 30);
    const Image<float> L = luminance(bg);
    Image<std::uint8_t> stripes = bg, tinted = bg;
    for (int y = 0; y < 140; ++y)
        for (int x = 0; x < 160; ++x)
            if (m.at(x, y)) {
                const std::uint8_t v = (x / 3) % 2 ? 200 : 60;
                for (int c = 0; c < 3; ++c) stripes.at(x, y, c) = v;
                tinted.at(x, y, 2) = static_cast<std::uint8_t>(std::min(255, bg.at(x, y, 2) + 70));
            }
    const double base = camo::score_figure(bg.cview(), m.cview(), L.cview())->immersion;
    CHECK(camo::score_figure(stripes.cview(), m.cview(), L.cview())->immersion < 0.6 * base);
    CHECK(camo::score_figure(tinted.cview(), m.cview(), L.cview())->immersion < 0.6 * base);
}

TEST_CASE("quality: recognisability is the smoothed-L* correlation: 1, about 0, -1, affine invariant") {
    const int W = 150, H = 150;
    const Mask m = disc_mask(W, H, 75, 75, 60);
    // a smooth grey "figure" (so the result's L* spans a wide range)
    Image<std::uint8_t> res(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double v = 128 + 80 * std::sin(x * 0.07) * std::cos(y * 0.05) + 20 * std::sin((x + y) * 0.3);
            for (int c = 0; c < 3; ++c) res.at(x, y, c) = camo::detail::to_u8(static_cast<float>(v));
        }
    const Image<float> L = luminance(res);
    Image<float> affine = L, inverted = L, unrelated(W, H, 1);
    camo::detail::Rng rng(99);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            affine.at(x, y) = 0.3f * L.at(x, y) + 17.0f;
            inverted.at(x, y) = 100.0f - L.at(x, y);
            unrelated.at(x, y) = static_cast<float>(rng.uniform(0, 100));
        }
    CHECK(camo::score_figure(res.cview(), m.cview(), L.cview())->recognisability == doctest::Approx(1.0).epsilon(1e-9));
    CHECK(camo::score_figure(res.cview(), m.cview(), affine.cview())->recognisability ==
          doctest::Approx(1.0).epsilon(1e-6));
    CHECK(camo::score_figure(res.cview(), m.cview(), inverted.cview())->recognisability ==
          doctest::Approx(-1.0).epsilon(1e-6));
    const double r0 = camo::score_figure(res.cview(), m.cview(), unrelated.cview())->recognisability;
    CHECK(std::fabs(r0) < 0.15);
    // unsmoothed: equals a brute-force Pearson correlation
    camo::QualityOptions o;
    o.sigma = 0;
    Image<float> noisy = L;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) noisy.at(x, y) += static_cast<float>(rng.uniform(-30, 30));
    CHECK(camo::score_figure(res.cview(), m.cview(), noisy.cview(), o)->recognisability ==
          doctest::Approx(pearson_brute(L, noisy, m)).epsilon(1e-6));
    // smoothing removes the independent noise: correlation rises
    CHECK(camo::score_figure(res.cview(), m.cview(), noisy.cview())->recognisability >
          camo::score_figure(res.cview(), m.cview(), noisy.cview(), o)->recognisability);
    // what lies outside the figure does not enter recognisability (the smoothing is masked)
    Image<std::uint8_t> res2 = res;
    Image<float> noisy2 = noisy;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (!m.at(x, y)) {
                res2.at(x, y, 0) = 255;
                noisy2.at(x, y) = std::numeric_limits<float>::quiet_NaN();  // not read outside the mask
            }
    CHECK(camo::score_figure(res2.cview(), m.cview(), noisy2.cview())->recognisability ==
          camo::score_figure(res.cview(), m.cview(), noisy.cview())->recognisability);
}

TEST_CASE("quality: deterministic, and works for a figure at the image border and for 4-channel results") {
    const auto bg = noise_texture(90, 70, 21);
    Mask m = disc_mask(90, 70, 5, 35, 20);  // cut by the left border
    const Image<float> L = luminance(bg);
    const camo::QualityScores a = camo::score_figure(bg.cview(), m.cview(), L.cview());
    const camo::QualityScores b = camo::score_figure(bg.cview(), m.cview(), L.cview());
    CHECK(a.immersion == b.immersion);
    CHECK(a.outline == b.outline);
    CHECK(a.recognisability == b.recognisability);
    CHECK(a.immersion > 0.8);
    Image<std::uint8_t> rgba(90, 70, 4, 7);
    for (int y = 0; y < 70; ++y)
        for (int x = 0; x < 90; ++x)
            for (int c = 0; c < 3; ++c) rgba.at(x, y, c) = bg.at(x, y, c);
    const camo::QualityScores c4 = camo::score_figure(rgba.cview(), m.cview(), L.cview());
    CHECK(c4.immersion == a.immersion);
    CHECK(c4.outline == a.outline);
    // a tiny figure (smaller than one box) still scores
    Mask tiny(90, 70, 1, 0);
    tiny.at(40, 30) = tiny.at(41, 30) = 255;
    const camo::QualityScores t = camo::score_figure(bg.cview(), tiny.cview(), L.cview());
    CHECK(t.immersion > 0);
    CHECK(t.immersion <= 1);
    CHECK(t.figure_samples == 2);
}

TEST_CASE("quality: bad arguments are reported") {
    using camo::Errc;
    const auto bg = noise_texture(40, 30, 1);
    const Mask m = disc_mask(40, 30, 20, 15, 6);
    const Image<float> L = luminance(bg);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), Mask(40, 30, 1, 0).cview(), L.cview()), Errc::empty_input);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), Mask(40, 30, 1, 255).cview(), L.cview()), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), disc_mask(41, 30, 20, 15, 6).cview(), L.cview()),
                     Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), Image<float>(40, 31, 1).cview()), Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::score_figure(Image<std::uint8_t>(40, 30, 1).cview(), m.cview(), L.cview()),
                     Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), Mask(40, 30, 3, 255).cview(), L.cview()), Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), Image<float>(40, 30, 3).cview()),
                     Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::score_figure(camo::ConstImageView<std::uint8_t>(), m.cview(), L.cview()), Errc::empty_input);
    Image<float> bad = L;
    bad.at(20, 15) = std::numeric_limits<float>::infinity();
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), bad.cview()), Errc::invalid_argument);
    camo::QualityOptions o;
    o.window = 8;
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), L.cview(), o), Errc::invalid_argument);
    o = camo::QualityOptions();
    o.sigma = -1;
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), L.cview(), o), Errc::invalid_argument);
    o = camo::QualityOptions();
    o.jnd = 0;
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), L.cview(), o), Errc::invalid_argument);
    o = camo::QualityOptions();
    o.ring_width = std::numeric_limits<double>::quiet_NaN();
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), L.cview(), o), Errc::invalid_argument);
    o = camo::QualityOptions();
    o.min_ring_width = 0.5;
    CAMO_CHECK_ERROR(camo::score_figure(bg.cview(), m.cview(), L.cview(), o), Errc::invalid_argument);
}

TEST_CASE("quality: check(QualityOptions) reports a bad value of every field, named with the prefix") {
    using camo::Errc;
    const auto bg = noise_texture(40, 30, 1);
    const Mask m = disc_mask(40, 30, 20, 15, 6);
    const Image<float> L = luminance(bg);
    CHECK(camo::check(camo::QualityOptions()).ok());
    CHECK(camo::check(camo::QualityOptions(), "quality").ok());
    const auto refused = [&](void (*change)(camo::QualityOptions&), const char* field, const char* value) {
        camo::QualityOptions o;
        change(o);
        INFO(std::string(field) << " = " << std::string(value));
        const camo::Status s = camo_test::expected_of([&] { return camo::check(o, "p"); });
        CHECK(s.code() == Errc::invalid_argument);
        CHECK(s.message().rfind(std::string("p.") + field + " = " + value + " is not allowed: ", 0) == 0);
        const camo::Status bare = camo::check(o);
        CHECK(bare.code() == Errc::invalid_argument);
        CHECK(bare.message().rfind(std::string(field) + " = " + value + " is not allowed: ", 0) == 0);
        // the entry points (and check_quality_options) keep the "options." wording
        CHECK(camo::detail::check_quality_options(o).message() == "options." + bare.message());
        const camo::Status e = camo_test::status_of(
            camo_test::expected_of([&] { return camo::score_figure(bg.cview(), m.cview(), L.cview(), o); }));
        CHECK(e.code() == Errc::invalid_argument);
        CHECK(e.message() == "options." + bare.message());
        const camo::Status c = camo_test::status_of(
            camo_test::expected_of([&] { return camo::QualityContext::create(m.cview(), L.cview(), o); }));
        CHECK(c.code() == Errc::invalid_argument);
        CHECK(c.message() == "options." + bare.message());
    };
    refused([](camo::QualityOptions& o) { o.ring_width = -1; }, "ring_width", "-1");
    refused([](camo::QualityOptions& o) { o.ring_width = 101; }, "ring_width", "101");
    refused([](camo::QualityOptions& o) { o.ring_width = std::numeric_limits<double>::quiet_NaN(); }, "ring_width",
            "NaN");
    refused([](camo::QualityOptions& o) { o.min_ring_width = 0.5; }, "min_ring_width", "0.5");
    refused([](camo::QualityOptions& o) { o.min_ring_width = 10001; }, "min_ring_width", "10001");
    refused([](camo::QualityOptions& o) { o.window = 4; }, "window", "4");
    refused([](camo::QualityOptions& o) { o.window = 1; }, "window", "1");
    refused([](camo::QualityOptions& o) { o.window = 103; }, "window", "103");
    refused([](camo::QualityOptions& o) { o.sigma = -1; }, "sigma", "-1");
    refused([](camo::QualityOptions& o) { o.sigma = std::numeric_limits<double>::infinity(); }, "sigma", "inf");
    refused([](camo::QualityOptions& o) { o.max_samples = 15; }, "max_samples", "15");
    refused([](camo::QualityOptions& o) { o.jnd = 0; }, "jnd", "0");
    refused([](camo::QualityOptions& o) { o.jnd = 2e6; }, "jnd", "2000000");
    refused([](camo::QualityOptions& o) { o.jnd = std::numeric_limits<double>::quiet_NaN(); }, "jnd", "NaN");
}

TEST_CASE("quality: large figures are sampled sparsely, with scores close to the dense ones") {
    const int n = 240;
    camo::Image<std::uint8_t> img(n, n, 3);
    camo::detail::Rng rng(5);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const int v = 80 + 40 * (((x / 9) + (y / 13)) % 3) + static_cast<int>(rng.below(30));
            for (int c = 0; c < 3; ++c) img.at(x, y, c) = static_cast<std::uint8_t>(v);
        }
    camo::Mask m(n, n, 1, 0);
    camo::Image<float> L(n, n, 1, 50.0f);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            if ((x - 120) * (x - 120) + (y - 120) * (y - 120) < 70 * 70) {
                m.at(x, y) = 255;
                L.at(x, y) = static_cast<float>(x % 17);
            }
    camo::QualityOptions dense, sparse;
    dense.max_samples = 100000;
    sparse.max_samples = 60;
    const camo::QualityScores a = camo::score_figure(img.cview(), m.cview(), L.cview(), dense);
    const camo::QualityScores b = camo::score_figure(img.cview(), m.cview(), L.cview(), sparse);
    CHECK(a.figure_samples > 250);
    CHECK(b.figure_samples <= 90);
    CHECK(b.figure_samples >= 30);
    CHECK(b.immersion == doctest::Approx(a.immersion).epsilon(0.15));
    CHECK(b.outline == doctest::Approx(a.outline));  // the outline score does not sample
    CHECK(b.recognisability == doctest::Approx(a.recognisability));
    sparse.max_samples = 8;
    CAMO_CHECK_ERROR(camo::score_figure(img.cview(), m.cview(), L.cview(), sparse), camo::Errc::invalid_argument);
}

TEST_CASE("quality: scoring views cropped to quality_crop gives exactly the whole image's scores") {
    // the pipeline scores each figure on that crop only (memory); a figure in the middle, one at
    // a corner (crop clipped) and a large sparse-sampled one (stride > window: origin alignment)
    const auto bg = noise_texture(260, 210, 31);
    const Image<float> L = luminance(bg);
    struct Disc {
        double cx, cy, r;
    };
    for (const Disc d : {Disc{130, 100, 30}, Disc{12, 15, 25}, Disc{131, 107, 95}, Disc{243, 190, 40}}) {
        INFO("disc at " << d.cx << ", " << d.cy << " r " << d.r);
        const Mask m = disc_mask(260, 210, d.cx, d.cy, d.r);
        camo::QualityOptions o;
        o.max_samples = 64;  // large figures: stride above the window
        const camo::QualityScores full = camo::score_figure(bg.cview(), m.cview(), L.cview(), o);
        const camo::Rect c =
            camo::detail::quality_crop(camo::mask_bbox(m.cview()), camo::count_nonzero(m.cview()), 260, 210, o);
        if (d.r < 50) CHECK((c.w < 260 && c.h < 210));  // (the large disc crop is the whole image)
        const camo::QualityScores crop =
            camo::score_figure(bg.cview().sub(c.x, c.y, c.w, c.h), m.cview().sub(c.x, c.y, c.w, c.h),
                               L.cview().sub(c.x, c.y, c.w, c.h), o);
        CHECK(crop.immersion == full.immersion);
        CHECK(crop.outline == full.outline);
        CHECK(crop.recognisability == full.recognisability);
        CHECK(crop.figure_samples == full.figure_samples);
        CHECK(crop.ring_samples == full.ring_samples);
    }
}

namespace {
void check_same_scores(const camo::QualityScores& a, const camo::QualityScores& b) {
    CHECK(a.immersion == b.immersion);
    CHECK(a.outline == b.outline);
    CHECK(a.recognisability == b.recognisability);
    CHECK(a.texture_distance == b.texture_distance);
    CHECK(a.texture_reference == b.texture_reference);
    CHECK(a.outline_contrast == b.outline_contrast);
    CHECK(a.ring_contrast == b.ring_contrast);
    CHECK(a.reference_distance == b.reference_distance);
    CHECK(a.figure_samples == b.figure_samples);
    CHECK(a.ring_samples == b.ring_samples);
    CHECK(a.ring_pixels == b.ring_pixels);
}
}  // namespace

TEST_CASE("quality: a QualityContext scores several results exactly as score_figure, with or without a reference") {
    // the Session makes one context per figure and scores every re-run with it, taking the
    // background's Lab for the pixels the synthesis did not change
    const auto bg = noise_texture(200, 160, 41);
    const Image<float> bg_lab = camo::to_lab(bg.cview());
    const Mask m = disc_mask(200, 160, 90, 75, 34);
    const Image<float> L = luminance(noise_texture(200, 160, 42));
    camo::QualityOptions o;
    o.max_samples = 200;
    const camo::QualityContext ctx = camo::QualityContext::create(m.cview(), L.cview(), o);
    CHECK(ctx.width() == 200);
    CHECK(ctx.height() == 160);
    // results: the background itself, a flat disc, a changed disc plus a changed band outside it
    Image<std::uint8_t> flat = Image<std::uint8_t>::copy_of(bg.cview());
    Image<std::uint8_t> mixed = Image<std::uint8_t>::copy_of(bg.cview());
    const auto other = noise_texture(200, 160, 43, 20, 120);
    for (int y = 0; y < 160; ++y)
        for (int x = 0; x < 200; ++x) {
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) flat.at(x, y, c) = 128;
            const double dx = x + 0.5 - 90, dy = y + 0.5 - 75;
            if (dx * dx + dy * dy <= 40 * 40 && (x + y) % 3 != 0)
                for (int c = 0; c < 3; ++c) mixed.at(x, y, c) = other.at(x, y, c);
        }
    int n = 0;
    for (const Image<std::uint8_t>* r : std::vector<const Image<std::uint8_t>*>{&bg, &flat, &mixed, &bg}) {
        INFO("result " << n++);
        const camo::QualityScores direct = camo::score_figure(r->cview(), m.cview(), L.cview(), o);
        check_same_scores(ctx.score(r->cview()), direct);
        check_same_scores(ctx.score(r->cview(), bg.cview(), bg_lab.cview()), direct);
        // a reference that differs everywhere only costs time
        check_same_scores(ctx.score(r->cview(), other.cview(), camo::to_lab(other.cview()).value().cview()), direct);
    }
    // the flat disc is plainly less immersed than the background: the context is not stale
    CHECK(ctx.score(flat.cview())->immersion < 0.8 * ctx.score(bg.cview())->immersion);
    // a 4-channel result and reference
    Image<std::uint8_t> rgba(200, 160, 4, 255);
    for (int y = 0; y < 160; ++y)
        for (int x = 0; x < 200; ++x)
            for (int c = 0; c < 3; ++c) rgba.at(x, y, c) = mixed.at(x, y, c);
    check_same_scores(ctx.score(rgba.cview(), rgba.cview(), camo::to_lab(rgba.cview()).value().cview()),
                      camo::score_figure(mixed.cview(), m.cview(), L.cview(), o));
}

TEST_CASE("quality: QualityContext errors name the argument") {
    const auto bg = noise_texture(80, 60, 44);
    const Mask m = disc_mask(80, 60, 40, 30, 12);
    const Image<float> L = luminance(bg);
    CAMO_CHECK_ERROR(camo::QualityContext().score(bg.cview()), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::QualityContext::create(Mask(80, 60, 1, 0).cview(), L.cview()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::QualityContext::create(m.cview(), luminance(noise_texture(81, 60, 1)).cview()),
                     camo::Errc::size_mismatch);
    const camo::QualityContext ctx = camo::QualityContext::create(m.cview(), L.cview());
    CAMO_CHECK_ERROR(ctx.score(noise_texture(80, 61, 45).cview()), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(ctx.score(m.cview()), camo::Errc::invalid_argument);  // 1 channel
    const Image<float> lab = camo::to_lab(bg.cview());
    CAMO_CHECK_ERROR(ctx.score(bg.cview(), bg.cview(), L.cview()), camo::Errc::invalid_argument);  // L*, not Lab
    CAMO_CHECK_ERROR(ctx.score(bg.cview(), bg.cview()), camo::Errc::empty_input);                  // no Lab
    CAMO_CHECK_ERROR(ctx.score(bg.cview(), noise_texture(80, 59, 46).cview(), lab.cview()), camo::Errc::size_mismatch);
    std::string msg;
#if CAMO_NOEXCEPTION
    msg = camo_test::status_of(ctx.score(noise_texture(80, 61, 45).cview())).message();
#else
    try {
        (void)ctx.score(noise_texture(80, 61, 45).cview());
    } catch (const camo::Error& e) {
        msg = e.what();
    }
#endif
    CHECK(msg.find("result_rgb is 80x61 but the figure mask of this context is 80x60") != std::string::npos);
}

TEST_CASE("quality: the masked smoothing equals the brute-force 2-D normalised sum, with or without cached weights") {
    camo::detail::Rng rng(77);
    for (const double sigma : {0.0, 0.8, 2.5}) {
        const int w = 23, h = 17;
        std::vector<double> v(std::size_t(w * h));
        std::vector<std::uint8_t> m(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            v[i] = rng.uniform(-50, 50);
            m[i] = rng.below(3) != 0;
        }
        const std::vector<double> plain = camo::detail::masked_gaussian(v, m, w, h, sigma);
        std::vector<double> den, cached;
        REQUIRE(camo::detail::masked_gaussian_weights(den, m, w, h, sigma, {}).ok());
        REQUIRE(camo::detail::masked_gaussian(cached, v, m, w, h, sigma, {}, &den).ok());
        CHECK(cached == plain);  // bit for bit
        const int R = int(std::ceil(3 * sigma));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = std::size_t(y * w + x);
                if (!m[i]) {
                    CHECK(plain[i] == 0.0);
                    continue;
                }
                if (sigma == 0) {
                    CHECK(plain[i] == v[i]);
                    continue;
                }
                double sn = 0, sd = 0;
                for (int dy = -R; dy <= R; ++dy)
                    for (int dx = -R; dx <= R; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if (xx < 0 || yy < 0 || xx >= w || yy >= h || !m[std::size_t(yy * w + xx)]) continue;
                        const double g = std::exp(-0.5 * (dx * dx + dy * dy) / (sigma * sigma));
                        sn += g * v[std::size_t(yy * w + xx)];
                        sd += g;
                    }
                CHECK(plain[i] == doctest::Approx(sn / sd).epsilon(1e-12));
                CHECK(den[i] == doctest::Approx(sd).epsilon(1e-12));
            }
    }
}

}  // namespace unit_quality

namespace unit_quality_scales {
namespace {
using camo::Image;
using camo::Mask;

// Pebbles: Voronoi cells about `cell` px across, each of its own grey, darker towards its rim,
// with dark gaps between them and a little pixel noise (the large structures of gravel).
Image<std::uint8_t> pebbles(int w, int h, int cell, std::uint64_t seed, std::uint64_t noise_seed = 0) {
    camo::detail::Rng rng(seed), noise(noise_seed ? noise_seed : seed + 1000);
    const int gx = w / cell + 2, gy = h / cell + 2;
    std::vector<double> px, py;
    std::vector<int> grey;
    for (int j = 0; j < gy; ++j)
        for (int i = 0; i < gx; ++i) {
            px.push_back((i - 0.5 + rng.uniform()) * cell);
            py.push_back((j - 0.5 + rng.uniform()) * cell);
            grey.push_back(70 + int(rng.below(130)));
        }
    Image<std::uint8_t> img(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double b1 = 1e30, b2 = 1e30;
            int k1 = 0;
            for (int dj = -2; dj <= 2; ++dj)
                for (int di = -2; di <= 2; ++di) {
                    const int i = x / cell + 1 + di, j = y / cell + 1 + dj;
                    if (i < 0 || j < 0 || i >= gx || j >= gy) continue;
                    const int k = j * gx + i;
                    const double d = std::hypot(x - px[std::size_t(k)], y - py[std::size_t(k)]);
                    if (d < b1) {
                        b2 = b1;
                        b1 = d;
                        k1 = k;
                    } else if (d < b2) {
                        b2 = d;
                    }
                }
            double v = grey[std::size_t(k1)] * (0.75 + 0.25 * std::min(1.0, (b2 - b1) / 8.0)) - 12.0 * b1 / cell;
            if (b2 - b1 < 2.0) v = 35;
            v += noise.uniform() * 10 - 5;
            for (int c = 0; c < 3; ++c) img.at(x, y, c) = camo::detail::to_u8(float(v + (c - 1) * 4));
        }
    return img;
}

camo::QualityScores scores_against(const Image<std::uint8_t>& result, const Image<std::uint8_t>& background,
                                   const Mask& m) {
    const Image<float> L = camo::to_luminance(background.cview());
    camo::QualityContext q = camo::QualityContext::create(m.cview(), L.cview());
    q.set_background(background.cview());
    return q.score(result.cview()).value();
}
}  // namespace

TEST_CASE("quality scales: the LBP code is the rotation-invariant uniform pattern (brute force over all 256)") {
    std::vector<int> count(10, 0);
    for (int pattern = 0; pattern < 256; ++pattern) {
        // the 3x3 grid, neighbours in the code's circular order from the top left
        std::vector<double> L(9, 0.5);
        const std::size_t ring[8] = {0, 1, 2, 5, 8, 7, 6, 3};
        int ones = 0, changes = 0;
        for (int k = 0; k < 8; ++k) {
            L[ring[k]] = (pattern >> k) & 1 ? 1.0 : 0.0;
            ones += (pattern >> k) & 1;
            changes += ((pattern >> k) & 1) != ((pattern >> ((k + 1) % 8)) & 1);
        }
        const int code = camo::detail::TextureScales::lbp_code(L, 4, 3);
        CHECK(code == (changes <= 2 ? ones : 9));
        ++count[std::size_t(code)];
        // a rotation of the pattern keeps its code
        const int rot = ((pattern << 3) | (pattern >> 5)) & 255;
        std::vector<double> R(9, 0.5);
        for (int k = 0; k < 8; ++k) R[ring[k]] = (rot >> k) & 1 ? 1.0 : 0.0;
        CHECK(camo::detail::TextureScales::lbp_code(R, 4, 3) == code);
    }
    // 58 uniform patterns: one each with 0 and 8 ones, eight each with 1..7; 198 others
    CHECK(count[0] == 1);
    CHECK(count[8] == 1);
    for (int k = 1; k <= 7; ++k) CHECK(count[std::size_t(k)] == 8);
    CHECK(count[9] == 198);
    // equal to the centre counts as >=
    CHECK(camo::detail::TextureScales::lbp_code(std::vector<double>(9, 2.0), 4, 3) == 8);
}

TEST_CASE("quality scales: chi^2 of the code histograms (closed forms)") {
    double a[10] = {1, 0, 0, 0, 0, 0, 0, 0, 0, 0}, b[10] = {0, 1, 0, 0, 0, 0, 0, 0, 0, 0};
    CHECK(camo::detail::TextureScales::chi2(a, a) == 0.0);
    CHECK(camo::detail::TextureScales::chi2(a, b) == doctest::Approx(1.0));
    double c[10] = {0.5, 0.5, 0, 0, 0, 0, 0, 0, 0, 0};
    // 1/2 ((0.5)^2 / 1.5 + (0.5)^2 / 0.5)
    CHECK(camo::detail::TextureScales::chi2(a, c) == doctest::Approx(0.5 * (0.25 / 1.5 + 0.25 / 0.5)));
}

TEST_CASE("quality scales: the background itself scores 1 at every scale; no background, no ratios") {
    const Image<std::uint8_t> bg = pebbles(360, 360, 44, 7);
    const Mask m = camo_test::disc_mask(360, 360, 180, 180, 75);
    const camo::QualityScores s = scores_against(bg, bg, m);
    REQUIRE(s.scales.size() == 4);  // blocks 1, 2, 4, 8 (the default QualityOptions::scales = 3)
    for (std::size_t k = 0; k < s.scales.size(); ++k) {
        CHECK(s.scales[k].block == 1 << k);
        CHECK(s.scales[k].ratio == 1.0);
        CHECK(s.scales[k].distance == s.scales[k].background_distance);
        CHECK(s.scales[k].contrast == s.scales[k].background_contrast);
        CHECK(s.scales[k].figure_blocks >= camo::detail::TextureScales::kMinBlocks);
        CHECK(s.scales[k].ring_blocks >= camo::detail::TextureScales::kMinBlocks);
    }
    CHECK(s.texture_ratio == 1.0);
    CHECK(s.outline_ratio == 1.0);
    CHECK(s.multiscale_immersion == s.immersion);
    // without a background: the distances, no ratios
    const Image<float> L = camo::to_luminance(bg.cview());
    const camo::QualityScores n = camo::score_figure(bg.cview(), m.cview(), L.cview()).value();
    REQUIRE(n.scales.size() == 4);
    for (const camo::TextureScale& t : n.scales) {
        CHECK(t.ratio == 0.0);
        CHECK(t.background_distance == -1.0);
    }
    CHECK(n.texture_ratio == 0.0);
    CHECK(n.outline_ratio == 0.0);
    CHECK(n.multiscale_immersion == n.immersion);
    CHECK(n.scales[2].distance == s.scales[2].distance);
    // scales = 0: the fine level alone; a small figure skips the coarse levels it cannot fill
    camo::QualityOptions o;
    o.scales = 0;
    CHECK(camo::score_figure(bg.cview(), m.cview(), L.cview(), o).value().scales.size() == 1);
    const Mask small = camo_test::disc_mask(360, 360, 180, 180, 14);
    const camo::QualityScores ss = camo::score_figure(bg.cview(), small.cview(), L.cview()).value();
    CHECK(ss.scales.size() >= 1);
    CHECK(ss.scales.size() < 4);
    for (const camo::TextureScale& t : ss.scales) CHECK(t.figure_blocks >= camo::detail::TextureScales::kMinBlocks);
}

TEST_CASE("quality scales: a smudge of fragments and a blurred patch among pebbles fail the texture measure") {
    const int W = 360, H = 360;
    const Image<std::uint8_t> bg = pebbles(W, H, 44, 7);
    const Mask m = camo_test::disc_mask(W, H, 180, 180, 75);
    // fragments: 8x8 blocks copied from random places outside the figure (each block a piece of
    // real pebble, their arrangement no longer pebbles)
    Image<std::uint8_t> smudge = bg;
    camo::detail::Rng rng(3);
    for (int y = 100; y < 260; y += 8)
        for (int x = 100; x < 260; x += 8) {
            int sx = 0, sy = 0;
            do {
                sx = int(rng.below(std::uint64_t(W - 9)));
                sy = int(rng.below(std::uint64_t(H - 9)));
            } while (std::hypot(sx - 180.0, sy - 180.0) < 90);
            for (int v = 0; v < 8; ++v)
                for (int u = 0; u < 8; ++u)
                    if (m.at(x + u, y + v))
                        for (int c = 0; c < 3; ++c) smudge.at(x + u, y + v, c) = bg.at(sx + u, sy + v, c);
        }
    const camo::QualityScores s = scores_against(smudge, bg, m);
    INFO("texture ratio " << s.texture_ratio);
    CHECK(s.texture_ratio > 1.3);
    CHECK(s.multiscale_immersion < s.immersion);
    CHECK(s.multiscale_immersion < 0.77);
    // the blurry patch: a 5x5 box blur of the pebbles inside the figure
    Image<std::uint8_t> blur = bg;
    for (int y = 2; y < H - 2; ++y)
        for (int x = 2; x < W - 2; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) {
                    int sum = 0;
                    for (int v = -2; v <= 2; ++v)
                        for (int u = -2; u <= 2; ++u) sum += bg.at(x + u, y + v, c);
                    blur.at(x, y, c) = std::uint8_t((sum + 12) / 25);
                }
    const camo::QualityScores b = scores_against(blur, bg, m);
    INFO("blurred texture ratio " << b.texture_ratio << ", contrast at block 1 " << b.scales[0].contrast);
    CHECK(b.texture_ratio > 1.3);
    CHECK(b.scales[0].contrast < 0.8 * b.scales[0].background_contrast);
    // the same pebbles with new pixel noise (every pixel changed, the structures kept) stay at 1
    const Image<std::uint8_t> renoised = pebbles(W, H, 44, 7, 4242);
    Image<std::uint8_t> same = bg;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) same.at(x, y, c) = renoised.at(x, y, c);
    const camo::QualityScores o = scores_against(same, bg, m);
    INFO("new noise: texture ratio " << o.texture_ratio);
    CHECK(o.texture_ratio < 1.1);
    // (another arrangement of pebbles cut off at the outline lies between: its half pebbles are
    // a seam)
    const Image<std::uint8_t> other = pebbles(W, H, 44, 99);
    Image<std::uint8_t> cut = bg;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c) cut.at(x, y, c) = other.at(x, y, c);
    const double cut_ratio = scores_against(cut, bg, m).texture_ratio;
    CHECK(cut_ratio > o.texture_ratio);
    CHECK(cut_ratio < s.texture_ratio);
}

TEST_CASE("quality scales: finest_scale is score()'s first scale, bit for bit, with or without a background") {
    const int W = 200, H = 170;
    const Image<std::uint8_t> bg = pebbles(W, H, 30, 5);
    const Image<float> L = camo::to_luminance(bg.cview());
    camo::detail::Rng rng(17);
    for (int t = 0; t < 6; ++t) {
        CAPTURE(t);
        // a disc anywhere (at the border too), and a result changed inside it: blurred or noisy
        const int cx = int(rng.below(W)), cy = int(rng.below(H)), r = int(12 + rng.below(50));
        const Mask m = camo_test::disc_mask(W, H, cx, cy, r);
        Image<std::uint8_t> res = bg;
        for (int y = 1; y + 1 < H; ++y)
            for (int x = 1; x + 1 < W; ++x)
                if (m.at(x, y))
                    for (int c = 0; c < 3; ++c)
                        res.at(x, y, c) = t % 2 ? std::uint8_t((bg.at(x - 1, y, c) + bg.at(x + 1, y, c) + 1) / 2)
                                                : std::uint8_t(std::min(255, bg.at(x, y, c) + int(rng.below(40))));
        camo::QualityOptions o;
        o.scales = t % 3 == 2 ? 0 : 3;
        camo::QualityContext q = camo::QualityContext::create(m.cview(), L.cview(), o);
        for (int with_bg = 0; with_bg < 2; ++with_bg) {
            if (with_bg) q.set_background(bg.cview());
            const camo::QualityScores full = q.score(res.cview()).value();
            const camo::TextureScale f = q.finest_scale(res.cview()).value();
            REQUIRE(!full.scales.empty());
            const camo::TextureScale& e = full.scales.front();
            CHECK(f.block == e.block);
            CHECK(f.distance == e.distance);
            CHECK(f.background_distance == e.background_distance);
            CHECK(f.ratio == e.ratio);
            CHECK(f.contrast == e.contrast);
            CHECK(f.background_contrast == e.background_contrast);
            CHECK(f.figure_blocks == e.figure_blocks);
            CHECK(f.ring_blocks == e.ring_blocks);
        }
    }
    const Mask m = camo_test::disc_mask(W, H, 100, 80, 30);
    const camo::QualityContext q = camo::QualityContext::create(m.cview(), L.cview());
    const Image<std::uint8_t> small(W - 1, H, 3);
    CAMO_CHECK_ERROR(q.finest_scale(small.cview()), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::QualityContext().finest_scale(bg.cview()), camo::Errc::invalid_argument);
}

namespace {
// The oracle of QualityScores::smooth_share and busy_share, from their definition: cells of
// max(8, ceil(longer side / 16)) px from the figure's box corner, at least half figure; per cell
// the mean over its figure pixels of the 3x3 L* standard deviation (neighbours clamped to the
// image); (r + 1) / (b + 1) below 0.5 or above 2.
struct CellShares {
    double smooth = 0, busy = 0;
    std::size_t cells = 0;
};
CellShares cell_shares(const Image<std::uint8_t>& res, const Image<std::uint8_t>& bg, const Mask& m) {
    const int W = m.width(), H = m.height();
    const camo::Rect b = camo::mask_bbox(m.cview());
    const int S = std::max(8, (std::max(b.w, b.h) + 15) / 16);
    auto sd_at = [&](const std::vector<double>& L, int x, int y) {
        double a = 0, a2 = 0;
        for (int v = y - 1; v <= y + 1; ++v)
            for (int u = x - 1; u <= x + 1; ++u) {
                const double l = L[std::size_t(std::min(H - 1, std::max(0, v))) * std::size_t(W) +
                                   std::size_t(std::min(W - 1, std::max(0, u)))];
                a += l;
                a2 += l * l;
            }
        return std::sqrt(std::max(0.0, a2 / 9.0 - (a / 9.0) * (a / 9.0)));
    };
    const camo::Rect all{0, 0, W, H};
    const std::vector<double> Lr = camo::detail::TextureScales::fine_luminance(res.cview(), all);
    const std::vector<double> Lb = camo::detail::TextureScales::fine_luminance(bg.cview(), all);
    CellShares out;
    std::size_t smooth = 0, busy = 0;
    for (int cy = b.y; cy < b.y + b.h; cy += S)
        for (int cx = b.x; cx < b.x + b.w; cx += S) {
            double r = 0, g = 0;
            int n = 0;
            for (int y = cy; y < std::min(cy + S, b.y + b.h); ++y)
                for (int x = cx; x < std::min(cx + S, b.x + b.w); ++x)
                    if (m.at(x, y)) {
                        r += sd_at(Lr, x, y);
                        g += sd_at(Lb, x, y);
                        ++n;
                    }
            if (2 * n < S * S) continue;
            const double q = (r / n + 1.0) / (g / n + 1.0);
            ++out.cells;
            smooth += q < 0.5;
            busy += q > 2.0;
        }
    out.smooth = out.cells ? double(smooth) / double(out.cells) : 0.0;
    out.busy = out.cells ? double(busy) / double(out.cells) : 0.0;
    return out;
}
}  // namespace

TEST_CASE("quality scales: smooth_share and busy_share are the cells that lost or gained grain (oracle)") {
    const int W = 300, H = 240;
    const Image<std::uint8_t> bg = pebbles(W, H, 30, 9);
    const Mask m = camo_test::disc_mask(W, H, 150, 120, 80);
    // the background itself: no cell changed
    const camo::QualityScores same = scores_against(bg, bg, m);
    CHECK(same.cells > 50);
    CHECK(same.smooth_share == 0.0);
    CHECK(same.busy_share == 0.0);
    // a flat blob (the background's colour at the disc's centre, +-1 of noise) over the left half
    // of the disc: about half its cells are smooth
    Image<std::uint8_t> half = bg;
    camo::detail::Rng noise(4);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < 150; ++x)
            if (m.at(x, y))
                for (int c = 0; c < 3; ++c)
                    half.at(x, y, c) = std::uint8_t(bg.at(150, 120, c) + int(noise.below(3)) - 1);
    const camo::QualityScores hs = scores_against(half, bg, m);
    const CellShares ho = cell_shares(half, bg, m);
    INFO("blurred half: smooth " << hs.smooth_share << " of " << hs.cells);
    CHECK(hs.cells == ho.cells);
    CHECK(hs.smooth_share == ho.smooth);
    CHECK(hs.busy_share == ho.busy);
    CHECK(hs.smooth_share > 0.3);
    CHECK(hs.smooth_share < 0.65);
    CHECK(hs.busy_share < 0.05);  // (a few cells on the blob's edge, where a smooth pebble now has a seam)
    // the whole texture measure barely sees a half: its finest contrast stays above half
    CHECK(hs.scales[0].contrast > 0.5 * hs.scales[0].background_contrast);
    // noise on a smooth ramp: every cell busy
    Image<std::uint8_t> ramp(W, H, 3), noisy(W, H, 3);
    camo::detail::Rng rng(5);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) {
                ramp.at(x, y, c) = std::uint8_t(60 + x / 3);
                noisy.at(x, y, c) = m.at(x, y) ? std::uint8_t(40 + x / 3 + int(rng.below(40))) : ramp.at(x, y, c);
            }
    const camo::QualityScores ns = scores_against(noisy, ramp, m);
    const CellShares no = cell_shares(noisy, ramp, m);
    CHECK(ns.busy_share == no.busy);
    CHECK(ns.busy_share > 0.95);
    CHECK(ns.smooth_share == 0.0);
    // without a background: none
    const Image<float> L = camo::to_luminance(bg.cview());
    const camo::QualityScores nb = camo::score_figure(half.cview(), m.cview(), L.cview()).value();
    CHECK(nb.cells == 0);
    CHECK(nb.smooth_share == 0.0);
}

TEST_CASE("quality scales: set_background refuses what does not fit, in both modes") {
    const Image<std::uint8_t> bg = pebbles(120, 100, 20, 1);
    const Mask m = camo_test::disc_mask(120, 100, 60, 50, 20);
    const Image<float> L = camo::to_luminance(bg.cview());
    camo::QualityContext q = camo::QualityContext::create(m.cview(), L.cview());
    const Image<std::uint8_t> small(60, 50, 3, 0), grey(120, 100, 1, 0);
    CAMO_CHECK_ERROR(q.set_background(small.cview()), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(q.set_background(grey.cview()), camo::Errc::invalid_argument);
    CHECK(q.try_set_background(small.cview()).message().find("background_rgb is 60x50") != std::string::npos);
    CHECK(!q.has_background());
    camo::QualityContext empty;
    CAMO_CHECK_ERROR(empty.set_background(bg.cview()), camo::Errc::invalid_argument);
    CHECK(q.try_set_background(bg.cview()).ok());
    CHECK(q.has_background());
    camo::QualityOptions o;
    o.scales = 5;
    camo_test::check_refuses(o, "scales");
    o.scales = -1;
    camo_test::check_refuses(o, "scales");
}

}  // namespace unit_quality_scales

namespace unit_hideability {

TEST_CASE("hideability: the box filter is the clamped moving mean (brute force)") {
    camo::detail::Rng rng(11);
    const int w = 13, h = 7;
    std::vector<double> v(std::size_t(w * h));
    for (double& x : v) x = rng.uniform() * 100;
    for (int r : {0, 1, 3, 9})
        for (const bool horizontal : {true, false}) {
            std::vector<double> got = v;
            camo::detail::box_pass(got, w, h, r, horizontal);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    double s = 0;
                    for (int k = -r; k <= r; ++k) {
                        const int xx = horizontal ? std::min(w - 1, std::max(0, x + k)) : x;
                        const int yy = horizontal ? y : std::min(h - 1, std::max(0, y + k));
                        s += v[std::size_t(yy * w + xx)];
                    }
                    CHECK(got[std::size_t(y * w + x)] == doctest::Approx(s / (2 * r + 1)).epsilon(1e-12));
                }
        }
}

TEST_CASE("hideability: flat is 0, texture energy is linear in contrast, the map agrees with hideability_at") {
    const int W = 200, H = 160;
    camo::Image<float> flat(W, H, 1, 42.0f);
    const camo::Image<float> m0 = camo::hideability_map(flat.cview(), 64, 48);
    for (float v : m0.storage()) CHECK(v == doctest::Approx(0.0).epsilon(1e-9));
    CHECK(camo::hideability_at(flat.cview(), camo::Rect{60, 50, 64, 48}).value() == doctest::Approx(0.0));
    // ripples at the figure's feature scale: E doubles with the amplitude (linear filters)
    auto ripples = [&](double a) {
        camo::Image<float> L(W, H, 1);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) L.at(x, y) = static_cast<float>(50 + a * std::sin(x * 0.5) * std::cos(y * 0.4));
        return L;
    };
    const camo::Rect box{60, 50, 64, 48};
    const camo::HideabilityOptions o;
    auto energy = [&](double hv) { return o.jnd * hv / (1 - hv); };
    const double h1 = camo::hideability_at(ripples(2).cview(), box).value();
    const double h2 = camo::hideability_at(ripples(4).cview(), box).value();
    CHECK(h1 > 0.1);
    CHECK(h2 > h1);
    CHECK(energy(h2) == doctest::Approx(2 * energy(h1)).epsilon(1e-4));
    // the map at the box's centre: the mean over a box of odd sides (65 x 49) centred there
    const camo::Image<float> L = ripples(3);
    const camo::Image<float> m = camo::hideability_map(L.cview(), 64, 48);
    const double at = camo::hideability_at(L.cview(), camo::Rect{60, 52, 65, 49}).value();
    CHECK(m.at(92, 76) == doctest::Approx(at).epsilon(1e-4));
    // errors name the argument
    CAMO_CHECK_ERROR(camo::hideability_map(camo::ConstImageView<float>(), 10, 10), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::hideability_map(L.cview(), 0, 10), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::hideability_at(L.cview(), camo::Rect{500, 500, 10, 10}), camo::Errc::invalid_argument);
    camo::HideabilityOptions bad;
    bad.feature_fraction = 0;
    camo_test::check_refuses(bad, "feature_fraction");
    bad = camo::HideabilityOptions();
    bad.jnd = -1;
    camo_test::check_refuses(bad, "jnd");
    bad = camo::HideabilityOptions();
    bad.min_hideability = 1.5;
    camo_test::check_refuses(bad, "min_hideability");
    CAMO_CHECK_ERROR(camo::hideability_map(L.cview(), 10, 10, bad), camo::Errc::invalid_argument);
}

TEST_CASE("hideability: the global placement search keeps off places that cannot hide the figure") {
    // grey noise on the left, flat grey on the right
    const int W = 320, H = 160;
    camo::Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(9);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int v = x < 130 ? 60 + int(rng.below(120)) : 120;
            for (int c = 0; c < 3; ++c) bg.at(x, y, c) = std::uint8_t(v);
        }
    // a flat figure: the luminance energy alone likes the flat half best
    const camo::Image<std::uint8_t> fig = camo_test::ellipse_figure(40, 32, true);
    camo::SearchOptions so;
    so.top = 4;
    int flat_checked = 0, noise_checked = 0;
    for (const double minimum : {0.4, 0.0}) {
        camo::Options o;
        o.hideability.min_hideability = minimum;
        const camo::PlacementSearch ps = camo::PlacementSearch::create(bg.cview(), fig.cview(), {}, o);
        const std::vector<camo::PlacementScore> top = ps.global(camo::Placement(), so);
        REQUIRE(!top.empty());
        std::size_t on_flat = 0;
        for (const camo::PlacementScore& p : top) on_flat += p.at.x > 150;
        if (minimum > 0)
            CHECK(on_flat == 0);
        else
            CHECK(on_flat > 0);  // (a flat place is the lowest-energy one when hideability is off)
        // every placement carries its hideability: the value camouflage() reports there
        for (const camo::PlacementScore& p : top) {
            CAPTURE(p.at.x);
            CAPTURE(p.at.y);
            if (p.at.x - 25 > 132) {  // wholly on the flat half
                CHECK(p.hideability < 0.05);
                ++flat_checked;
            }
            if (p.at.x + 25 < 128) {  // wholly on the noise
                CHECK(p.hideability > 0.4);
                ++noise_checked;
            }
            camo::Scene scene(bg.cview());
            scene.add_figure(fig.cview(), p.at);
            camo::Options fast = camo_test::fast_options();
            fast.hideability.min_hideability = minimum;
            const camo::Result r = camo::camouflage(scene, fast);
            CHECK(r.report.figures[0].hideability == doctest::Approx(p.hideability).epsilon(1e-12));
        }
        // and the local refinement's result too
        const camo::PlacementScore local = ps.refine(top[0].at, so);
        camo::Scene scene(bg.cview());
        scene.add_figure(fig.cview(), local.at);
        const camo::Result r = camo::camouflage(scene, camo_test::fast_options());
        CHECK(r.report.figures[0].hideability == doctest::Approx(local.hideability).epsilon(1e-12));
    }
    CHECK(flat_checked > 0);
    CHECK(noise_checked > 0);
}

}  // namespace unit_hideability
