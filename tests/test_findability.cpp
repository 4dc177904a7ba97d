#include "camo_test.hpp"
#include "pnm.hpp"

#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_findability {

namespace {

using camo::Image;

/// A W x H L* image of deterministic noise around `base` (amplitude `amp`).
Image<float> noise_L(int W, int H, std::uint64_t seed, double base, double amp) {
    Image<float> L(W, H, 1, 0.0f);
    camo::detail::Rng rng(seed);
    for (float& v : L.storage()) v = static_cast<float>(base + amp * (rng.uniform() - 0.5));
    return L;
}

/// An elliptical figure mask of a x b half-axes centred at (cx, cy).
camo::Mask ellipse(int W, int H, double cx, double cy, double a, double b) {
    camo::Mask m(W, H, 1, 0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double u = (x + 0.5 - cx) / a, v = (y + 0.5 - cy) / b;
            if (u * u + v * v <= 1.0) m.at(x, y) = 255;
        }
    return m;
}

/// A face-like layout inside the mask: skin 70, two dark eyes and a dark mouth (L* 20).
Image<float> face_L(const camo::Mask& m, double cx, double cy, double a, double b) {
    Image<float> L(m.width(), m.height(), 1, 0.0f);
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!m.at(x, y)) continue;
            const double u = (x + 0.5 - cx) / a, v = (y + 0.5 - cy) / b;
            float val = 70.0f;
            auto disc = [&](double pu, double pv, double r) { return (u - pu) * (u - pu) + (v - pv) * (v - pv) <= r * r; };
            if (disc(-0.4, -0.25, 0.16) || disc(0.4, -0.25, 0.16)) val = 20.0f;
            if (std::fabs(u) < 0.4 && std::fabs(v - 0.45) < 0.08) val = 20.0f;
            L.at(x, y) = val;
        }
    return L;
}

/// bg with fig pasted inside mask at weight t: bg + t (fig - bg).
Image<float> blend(const Image<float>& bg, const Image<float>& fig, const camo::Mask& m, double t) {
    Image<float> out = Image<float>::copy_of(bg.cview());
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x)
            if (m.at(x, y)) out.at(x, y) = static_cast<float>(bg.at(x, y) + t * (fig.at(x, y) - bg.at(x, y)));
    return out;
}

struct FaceScene {
    int W = 192, H = 144;
    double cx = 60, cy = 70, a = 26, b = 32;
    camo::Mask mask;
    Image<float> fig, bg;
    FaceScene() : mask(ellipse(W, H, cx, cy, a, b)), fig(face_L(mask, cx, cy, a, b)), bg(noise_L(W, H, 5, 50, 30)) {}
};

}  // namespace

TEST_CASE("findability: the two ends score 0 and 1, a partial clue in between, monotone in its amplitude") {
    FaceScene s;
    const camo::Findability none = camo::score_findability(s.bg.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview());
    const Image<float> pasted = blend(s.bg, s.fig, s.mask, 1.0);
    const camo::Findability top = camo::score_findability(pasted.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview());
    CHECK(none.calibrated);
    CHECK(none.normalised == doctest::Approx(0.0).epsilon(1e-12));
    CHECK(top.normalised == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(top.rank == 1);                    // the pasted figure is what a matched filter finds first
    CHECK(top.response > 0.95);              // its own layout, blurred the same way
    CHECK(top.prominence > none.prominence + 3.0);
    CHECK(none.places > 100);
    double last = -1e9;
    for (double t : {0.1, 0.3, 0.6}) {
        const Image<float> r = blend(s.bg, s.fig, s.mask, t);
        const camo::Findability f = camo::score_findability(r.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview());
        INFO("t = " << t << ": normalised " << f.normalised << ", rank " << f.rank);
        CHECK(f.normalised > last);
        CHECK(f.normalised < 1.0);
        last = f.normalised;
    }
    CHECK(last > 0.3);
}

TEST_CASE("findability: the response and rank match a brute-force matched filter (no blur)") {
    FaceScene s;
    const Image<float> r = blend(s.bg, s.fig, s.mask, 0.4);
    camo::FindabilityOptions o;
    o.blur = 0;
    o.cells = 8;
    camo::FindabilityContext ctx = camo::FindabilityContext::create(s.mask.cview(), s.fig.cview(), o);
    const camo::Findability f = ctx.score(r.cview());
    const int c = ctx.cell();
    // by hand: the grid aligned with the mask's box, cell means, the template's support
    const camo::Rect bb = camo::mask_bbox(s.mask.cview());
    CHECK(c == (std::max(bb.w, bb.h) + 7) / 8);
    const int ox = bb.x % c, oy = bb.y % c;
    const int GW = (s.W - ox + c - 1) / c, GH = (s.H - oy + c - 1) / c, TW = (bb.w + c - 1) / c, TH = (bb.h + c - 1) / c;
    auto cellbox = [&](int u, int v, int& x0, int& y0, int& x1, int& y1) {
        x0 = u == 0 ? 0 : ox + u * c;
        y0 = v == 0 ? 0 : oy + v * c;
        x1 = std::min(s.W, ox + (u + 1) * c);
        y1 = std::min(s.H, oy + (v + 1) * c);
    };
    std::vector<double> grid(std::size_t(GW * GH));
    for (int v = 0; v < GH; ++v)
        for (int u = 0; u < GW; ++u) {
            int x0, y0, x1, y1;
            cellbox(u, v, x0, y0, x1, y1);
            double sum = 0, n = 0;
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) sum += r.at(x, y), n += 1;
            grid[std::size_t(v * GW + u)] = sum / n;
        }
    std::vector<int> tu, tv;
    std::vector<double> t;
    const int bu = (bb.x - ox) / c, bv = (bb.y - oy) / c;
    for (int v = 0; v < TH; ++v)
        for (int u = 0; u < TW; ++u) {
            int x0, y0, x1, y1;
            cellbox(bu + u, bv + v, x0, y0, x1, y1);
            double sum = 0, n = 0, all = 0;
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    all += 1;
                    if (s.mask.at(x, y)) sum += s.fig.at(x, y), n += 1;
                }
            if (n >= 0.5 * all) tu.push_back(u), tv.push_back(v), t.push_back(sum / n);
        }
    auto ncc = [&](int pu, int pv) {  // Pearson correlation of the template with the window
        double ma = 0, mb = 0;
        for (std::size_t k = 0; k < t.size(); ++k) ma += t[k], mb += grid[std::size_t((pv + tv[k]) * GW + pu + tu[k])];
        ma /= double(t.size());
        mb /= double(t.size());
        double sab = 0, saa = 0, sbb = 0;
        for (std::size_t k = 0; k < t.size(); ++k) {
            const double da = t[k] - ma, db = grid[std::size_t((pv + tv[k]) * GW + pu + tu[k])] - mb;
            sab += da * db, saa += da * da, sbb += db * db;
        }
        return sab / std::sqrt(saa * sbb);
    };
    double best = -2;
    for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du)
            if (bu + du >= 0 && bv + dv >= 0 && bu + du <= GW - TW && bv + dv <= GH - TH) best = std::max(best, ncc(bu + du, bv + dv));
    CHECK(f.response == doctest::Approx(best).epsilon(1e-9));
    std::size_t above = 0, n = 0;
    double sum = 0;
    for (int v = 0; v <= GH - TH; ++v)
        for (int u = 0; u <= GW - TW; ++u) {
            if (std::abs(u - bu) < 0.5 * TW && std::abs(v - bv) < 0.5 * TH) continue;
            const double x = ncc(u, v);
            ++n;
            sum += x;
            above += x > best;
        }
    CHECK(f.places == n);
    CHECK(f.rank == above + 1);
    CHECK(f.mean_elsewhere == doctest::Approx(sum / double(n)).epsilon(1e-9));
}

TEST_CASE("findability: a figure pasted elsewhere is found there, not at its own place") {
    FaceScene s;
    // the face's layout moved 90 px to the right: the best response is no longer at its place
    Image<float> r = Image<float>::copy_of(s.bg.cview());
    for (int y = 0; y < s.H; ++y)
        for (int x = 0; x + 90 < s.W; ++x)
            if (s.mask.at(x, y)) r.at(x + 90, y) = s.fig.at(x, y);
    const camo::Findability f = camo::score_findability(r.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview());
    CHECK(f.rank > 1);
    CHECK(f.best_elsewhere > 0.9);
    CHECK(f.normalised < 0.5);
}

TEST_CASE("findability: scoring from sRGB with a base equals scoring the converted image") {
    FaceScene s;
    Image<std::uint8_t> bg(s.W, s.H, 3), res(s.W, s.H, 3);
    camo::detail::Rng rng(9);
    for (std::uint8_t& v : bg.storage()) v = static_cast<std::uint8_t>(60 + rng.uniform() * 120);
    res = Image<std::uint8_t>::copy_of(bg.cview());
    const camo::Rect bb = camo::mask_bbox(s.mask.cview());
    for (int y = bb.y; y < bb.bottom(); ++y)
        for (int x = bb.x; x < bb.right(); ++x)
            if (s.mask.at(x, y))
                for (int c = 0; c < 3; ++c) res.at(x, y, c) = static_cast<std::uint8_t>(s.fig.at(x, y) * 2.0f + 20.0f);
    camo::FindabilityContext ctx = camo::FindabilityContext::create(s.mask.cview(), s.fig.cview());
    const Image<float> bgL = camo::to_luminance(bg.cview()), resL = camo::to_luminance(res.cview());
    REQUIRE(ctx.set_base(bgL.cview()).ok());
    const camo::Findability a = ctx.score(resL.cview());
    const camo::Findability b = ctx.score_rgb(res.cview(), bb);
    const camo::Findability c = ctx.score_sums(ctx.sums_rgb(res.cview(), bb).value());
    CHECK(a.response == doctest::Approx(b.response).epsilon(1e-9));
    CHECK(a.rank == b.rank);
    CHECK(a.prominence == doctest::Approx(b.prominence).epsilon(1e-9));
    CHECK(b.response == c.response);
    CHECK(b.rank == c.rank);
    // calibrated: the normalised value follows the ends given
    ctx.calibrate(0.0, 2.0 * a.prominence);
    CHECK(ctx.score(resL.cview()).value().normalised == doctest::Approx(0.5).epsilon(1e-9));
}

TEST_CASE("findability: errors name the argument") {
    FaceScene s;
    camo::Mask none(s.W, s.H, 1, 0);
    CAMO_CHECK_ERROR(camo::FindabilityContext::create(none.cview(), s.fig.cview()), camo::Errc::empty_input);
    Image<float> small(10, 10, 1, 0.0f);
    CAMO_CHECK_ERROR(camo::FindabilityContext::create(s.mask.cview(), small.cview()), camo::Errc::size_mismatch);
    camo::FindabilityOptions o;
    o.cells = 2;
    CAMO_CHECK_ERROR(camo::FindabilityContext::create(s.mask.cview(), s.fig.cview(), o), camo::Errc::invalid_argument);
    o = camo::FindabilityOptions();
    o.exclusion = 0;
    CAMO_CHECK_ERROR(camo::FindabilityContext::create(s.mask.cview(), s.fig.cview(), o), camo::Errc::invalid_argument);
    // a flat figure has no layout: the context says so, scoring is an error
    Image<float> flat(s.W, s.H, 1, 40.0f);
    camo::FindabilityContext f = camo::FindabilityContext::create(s.mask.cview(), flat.cview());
    CHECK(f.flat());
    CAMO_CHECK_ERROR(f.score(s.bg.cview()), camo::Errc::invalid_argument);
    camo::FindabilityContext g = camo::FindabilityContext::create(s.mask.cview(), s.fig.cview());
    CAMO_CHECK_ERROR(g.score(small.cview()), camo::Errc::invalid_argument);
    Image<std::uint8_t> rgb(s.W, s.H, 3, 0);
    CAMO_CHECK_ERROR(g.score_rgb(rgb.cview(), camo::Rect{0, 0, 4, 4}), camo::Errc::invalid_argument);  // no base yet
}

TEST_CASE("findability: every entry point reports a bad argument with its code") {
    FaceScene s;
    Image<float> small(10, 10, 1, 0.0f);
    camo::FindabilityContext g = camo::FindabilityContext::create(s.mask.cview(), s.fig.cview());
    Image<std::uint8_t> rgb(s.W, s.H, 3, 0), grey(s.W, s.H, 1, 0);
    CAMO_CHECK_ERROR(g.sums_rgb(rgb.cview(), camo::Rect{0, 0, 4, 4}), camo::Errc::invalid_argument);  // no base yet
    CAMO_CHECK_ERROR(g.set_base(small.cview()), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::FindabilityContext().set_base(s.bg.cview()), camo::Errc::invalid_argument);  // empty
    REQUIRE(g.set_base(s.bg.cview()).ok());
    CAMO_CHECK_ERROR(g.score_rgb(grey.cview(), camo::Rect{0, 0, 4, 4}), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(g.sums_rgb(grey.cview(), camo::Rect{0, 0, 4, 4}), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(g.score_sums(std::vector<double>(3, 0.0)), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(g.calibrate(small.cview(), s.bg.cview()), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(g.calibrate(s.bg.cview(), small.cview()), camo::Errc::invalid_argument);
    CHECK(!g.calibrated());  // a failed calibration leaves the context as it was
    // the one-shot score: the context's errors, then background_L's size
    camo::Mask none(s.W, s.H, 1, 0);
    CAMO_CHECK_ERROR(camo::score_findability(s.bg.cview(), none.cview(), s.fig.cview(), s.bg.cview()),
                     camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::score_findability(s.bg.cview(), s.mask.cview(), s.fig.cview(), small.cview()),
                     camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::score_findability(small.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview()),
                     camo::Errc::invalid_argument);
    camo::FindabilityOptions o;
    o.blur = -1;
    const camo::Status st = camo_test::status_of(camo_test::expected_of(
        [&] { return camo::score_findability(s.bg.cview(), s.mask.cview(), s.fig.cview(), s.bg.cview(), o); }));
    CHECK(st.code() == camo::Errc::invalid_argument);
    CHECK(st.message().find("findability.blur") == 0);
    // the clue layout
    CAMO_CHECK_ERROR(camo::ClueLayout::create(none.cview(), s.fig.cview(), 4.0, 8.0), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::ClueLayout::create(s.mask.cview(), small.cview(), 4.0, 8.0), camo::Errc::size_mismatch);
    CAMO_CHECK_ERROR(camo::ClueLayout::create(s.mask.cview(), s.fig.cview(), -1.0, 8.0), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::ClueLayout::create(s.mask.cview(), s.fig.cview(), 4.0, std::nan("")),
                     camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(camo::ClueLayout::create(camo::ConstImageView<std::uint8_t>(), s.fig.cview(), 4.0, 8.0),
                     camo::Errc::empty_input);
    CHECK(camo::ClueLayout::create(s.mask.cview(), s.fig.cview(), 4.0, 8.0).ok());
}

TEST_CASE("clue layout: the pasted figure has its own amplitude, apply() moves it monotonically within the range") {
    FaceScene s;
    // the figure as grey sRGB, its L* from the same conversion
    Image<std::uint8_t> fig_rgb(s.W, s.H, 3, 0), bg_rgb(s.W, s.H, 3, 0);
    camo::detail::Rng rng(3);
    for (int y = 0; y < s.H; ++y)
        for (int x = 0; x < s.W; ++x) {
            const std::uint8_t g = static_cast<std::uint8_t>(s.mask.at(x, y) ? s.fig.at(x, y) * 2.5f : 0.0f);
            const std::uint8_t b = static_cast<std::uint8_t>(90 + rng.uniform() * 60);
            for (int c = 0; c < 3; ++c) fig_rgb.at(x, y, c) = g, bg_rgb.at(x, y, c) = b;
        }
    const Image<float> figL = camo::to_luminance(fig_rgb.cview());
    camo::ClueLayout cl = camo::ClueLayout::create(s.mask.cview(), figL.cview(), 3.0, 4.0);
    Image<std::uint8_t> pasted = Image<std::uint8_t>::copy_of(bg_rgb.cview());
    for (int y = 0; y < s.H; ++y)
        for (int x = 0; x < s.W; ++x)
            if (s.mask.at(x, y))
                for (int c = 0; c < 3; ++c) pasted.at(x, y, c) = fig_rgb.at(x, y, c);
    // closed form: the projection of the figure's own smoothed layout on its unit layout is its sd
    // (to the float precision the layout is kept in)
    CHECK(cl.amplitude(pasted.cview()) == doctest::Approx(cl.own_amplitude()).epsilon(1e-5));
    CHECK(cl.own_amplitude() > 5.0);
    // the amplitude as one weighted sum of L* (the blur moved onto the layout) is the same number
    const std::vector<double> wts = cl.amplitude_weights();
    for (const Image<std::uint8_t>* im : {&pasted, &bg_rgb, &fig_rgb})
        CHECK(cl.amplitude_with(im->cview(), wts) == doctest::Approx(cl.amplitude(im->cview())).epsilon(1e-6));
    // apply(0) changes nothing; growing delta grows the amplitude
    Image<std::uint8_t> out = Image<std::uint8_t>::copy_of(bg_rgb.cview());
    cl.apply(bg_rgb.cview(), out.view(), 0.0);
    CHECK(out == bg_rgb);
    double last = cl.amplitude(bg_rgb.cview());
    for (double d : {4.0, 8.0, 16.0}) {
        cl.apply(bg_rgb.cview(), out.view(), d);
        const double a = cl.amplitude(out.cview());
        CHECK(a > last);
        last = a;
    }
    // outside the mask and on the outline nothing moves
    for (int y = 0; y < s.H; ++y)
        for (int x = 0; x < s.W; ++x)
            if (!s.mask.at(x, y))
                for (int c = 0; c < 3; ++c) CHECK(out.at(x, y, c) == bg_rgb.at(x, y, c));
    // the range: pushed no further than [lo, hi], never pulled back
    cl.set_range(40.0, 60.0);
    const int cx = int(s.cx), cy = int(s.cy);
    for (double L : {30.0, 45.0, 55.0, 70.0})
        for (double d : {-30.0, 30.0}) {
            const double v = cl.shifted(cx, cy, L, d);
            if (v > L) CHECK(v <= std::max(L, 60.0));
            if (v < L) CHECK(v >= std::min(L, 40.0));
        }
    CHECK(cl.shifted(0, 0, 33.0, 50.0) == 33.0);  // outside the mask
}

TEST_CASE("layout texture: a findable layout costs texture on a smooth background, not on a busy one") {
    FaceScene s;
    Image<std::uint8_t> fig_rgb(s.W, s.H, 3, 0), smooth(s.W, s.H, 3, 0), busy(s.W, s.H, 3, 0);
    // busy: noise at every scale from 1 to 16 px (a random grid per octave, bilinear), so its
    // block averages are busy too
    std::vector<double> noise(std::size_t(s.W) * std::size_t(s.H), 0.0);
    camo::detail::Rng rng(7);
    for (int o = 1; o <= 16; o *= 2) {
        const int gw = s.W / o + 2, gh = s.H / o + 2;
        std::vector<double> grid(std::size_t(gw) * std::size_t(gh));
        for (double& g : grid) g = rng.uniform() - 0.5;
        for (int y = 0; y < s.H; ++y)
            for (int x = 0; x < s.W; ++x) {
                const double u = double(x) / o, v = double(y) / o, fu = u - std::floor(u), fv = v - std::floor(v);
                const std::size_t i = std::size_t(v) * std::size_t(gw) + std::size_t(u);
                noise[std::size_t(y) * std::size_t(s.W) + std::size_t(x)] +=
                    40.0 * ((1 - fv) * ((1 - fu) * grid[i] + fu * grid[i + 1]) +
                            fv * ((1 - fu) * grid[i + std::size_t(gw)] + fu * grid[i + std::size_t(gw) + 1]));
            }
    }
    for (int y = 0; y < s.H; ++y)
        for (int x = 0; x < s.W; ++x) {
            const std::uint8_t g = static_cast<std::uint8_t>(s.mask.at(x, y) ? s.fig.at(x, y) * 2.5f : 0.0f);
            const double n = 120.0 + noise[std::size_t(y) * std::size_t(s.W) + std::size_t(x)];
            const std::uint8_t b = static_cast<std::uint8_t>(std::min(250.0, std::max(5.0, n)));
            const std::uint8_t r = static_cast<std::uint8_t>(110 + (x * 20) / s.W);  // a gentle ramp
            for (int c = 0; c < 3; ++c) fig_rgb.at(x, y, c) = g, busy.at(x, y, c) = b, smooth.at(x, y, c) = r;
        }
    const Image<float> figL = camo::to_luminance(fig_rgb.cview());
    const camo::ClueLayout cl = camo::ClueLayout::create(s.mask.cview(), figL.cview(), 3.0, 4.0);
    const double amplitudes[3] = {2.0, 6.0, 20.0};
    double ratios[2][3] = {};
    for (int b = 0; b < 2; ++b) {
        const Image<std::uint8_t>& bg = b == 0 ? smooth : busy;
        camo::QualityContext q = camo::QualityContext::create(s.mask.cview(), figL.cview());
        q.set_background(bg.cview());
        Image<std::uint8_t> scratch = Image<std::uint8_t>::copy_of(bg.cview());
        const camo::detail::LayoutReference ref = camo::detail::layout_reference(cl, bg.cview());
        CHECK(ref.gain > 0.1);  // the shading adds to the layout amplitude
        // the background itself: its reference is the background, so the ratio is exactly 1
        const double none = camo::detail::layout_texture_ratio(q, ref, bg.cview(), {}, bg.cview(), scratch).value();
        CHECK(none == 1.0);
        CHECK(scratch == bg);
        for (int k = 0; k < 3; ++k) {
            // a result that carries the figure's layout (and nothing else) at amplitude d
            Image<std::uint8_t> img = Image<std::uint8_t>::copy_of(bg.cview());
            cl.apply(bg.cview(), img.view(), amplitudes[k]);
            ratios[b][k] = camo::detail::layout_texture_ratio(q, ref, bg.cview(), {}, img.cview(), scratch).value();
            CHECK(scratch == bg);  // put back as it was
            // its reference is that image again, up to the 8-bit rounding of the amplitude it
            // matches: the same texture ratio within a few per cent
            const double own = q.score(img.cview()).value().texture_ratio;
            INFO(std::string(b == 0 ? "smooth" : "busy") << " d " << amplitudes[k] << ": reference " << ratios[b][k]
                                                          << ", image " << own);
            CHECK(ratios[b][k] == doctest::Approx(own).epsilon(0.05));
        }
    }
    for (int k = 0; k < 3; ++k) {
        INFO("d " << amplitudes[k] << ": smooth " << ratios[0][k] << ", busy " << ratios[1][k]);
        CHECK(ratios[0][k] > 1.3);           // on a smooth background a faint layout is a texture change already
        CHECK(ratios[0][k] > ratios[1][k]);  // a busy one hides more of it
        if (k > 0) CHECK(ratios[1][k] > ratios[1][k - 1]);
    }
    CHECK(ratios[1][0] < 1.3);
}

TEST_CASE("auto critical regions: a face's eyes and mouth, not its outline") {
    // a synthetic face as a 3-channel image: the pipeline segments it and picks the features
    const int W = 200, H = 160;
    const double cx = 100, cy = 80, a = 40, b = 50;
    const camo::Mask m = ellipse(W, H, cx, cy, a, b);
    const Image<float> L = face_L(m, cx, cy, a, b);
    Image<std::uint8_t> face(int(2 * a + 8), int(2 * b + 8), 4, 0);
    for (int y = 0; y < face.height(); ++y)
        for (int x = 0; x < face.width(); ++x) {
            const int X = x + int(cx - a - 4), Y = y + int(cy - b - 4);
            if (!m.at(X, Y)) continue;
            const std::uint8_t g = static_cast<std::uint8_t>(L.at(X, Y) * 2.5f);
            face.at(x, y, 0) = face.at(x, y, 1) = face.at(x, y, 2) = g;
            face.at(x, y, 3) = 255;
        }
    Image<std::uint8_t> bg(W, H, 3);
    camo::detail::Rng rng(11);
    for (std::uint8_t& v : bg.storage()) v = static_cast<std::uint8_t>(70 + rng.uniform() * 100);
    camo::Scene scene(bg.cview());
    camo::Placement at;
    at.x = cx;
    at.y = cy;
    scene.add_figure(face.cview(), at);
    camo::Options o;
    o.synthesis.clusters = 32;
    o.stage_images = true;
    const camo::Result r = camo::camouflage(scene, o);
    REQUIRE(r.report.figures.size() == 1);
    CHECK(r.report.figures[0].critical_auto);
    const camo::StageImage* crit = nullptr;
    for (const camo::StageImage& st : r.stages)
        if (st.name == "03_figure1_critical") crit = &st;
    REQUIRE(crit != nullptr);
    auto red = [&](double u, double v) {
        const std::uint8_t* p = crit->image.px(int(cx + u * a), int(cy + v * b));
        return p[0] == 255 && p[1] < 200;
    };
    CHECK(red(-0.4, -0.25));  // the eyes
    CHECK(red(0.4, -0.25));
    CHECK(red(0.0, 0.45));    // the mouth
    CHECK(!red(0.0, -0.95));  // the outline's rim
    CHECK(!red(0.95, 0.0));
    CHECK(r.report.figures[0].critical_pixels < count_nonzero(r.answer_key.cview()) / 2);
}

TEST_CASE("difficulty loop: on the sample each difficulty lands in its findability band, in order") {
    const camo::Scene scene = camo_test::sample_scene();
    camo::Options o;
    o.synthesis.clusters = 64;
    o.layout_texture_scores = true;
    // three seeds: with seeds 2 and 5 a search that stops at its first try inside the band lands
    // 0.05 to 0.09 away from the target (easy at 0.76, medium at 0.41 and 0.45)
    for (const std::uint64_t seed : {std::uint64_t(1), std::uint64_t(2), std::uint64_t(5)}) {
        o.seed = seed;
        camo::Session s = camo::Session::create(scene, o);
        double last = 2;
        for (camo::Difficulty d : {camo::Difficulty::easy, camo::Difficulty::medium, camo::Difficulty::hard}) {
            REQUIRE(s.set_difficulty(d).ok());
            const camo::Result r = s.run();
            const camo::FigureReport& f = r.report.figures[0];
            INFO("seed " << seed << ", " << std::string(camo::difficulty_name(d)) << ": normalised " << f.findability.normalised
                         << " rank " << f.findability.rank << " clue " << f.clue_after << " tries " << f.findability_tries);
            REQUIRE(f.has_findability);
            CHECK(f.closed_loop);
            CHECK(f.band_reached);
            CHECK(f.findability.normalised >= f.band_low);
            CHECK(f.findability.normalised <= f.band_high);
            CHECK(f.findability.normalised < last);
            CHECK(f.findability_tries <= o.max_tries);
            // not just anywhere in the band: near its target (a clue beyond what the band needs shows
            // at first glance)
            CHECK(std::fabs(f.findability.normalised - f.band_target) <= camo::detail::clue_tolerance + 1e-9);
            if (d == camo::Difficulty::easy) CHECK(f.findability.rank == 1);
            if (d == camo::Difficulty::hard) {
                CHECK(f.findability.rank > 1);
                CHECK(f.findability.normalised >= 0.08);
            }
            last = f.findability.normalised;
            // the texture the layout alone costs, and the part the fill adds beyond it
            CHECK(f.layout_texture_ratio > 0.5);
            CHECK(f.fill_texture_ratio ==
                  doctest::Approx(f.quality.texture_ratio / std::max(1.0, f.layout_texture_ratio)).epsilon(1e-12));
            const std::string js = r.report.to_json();
            for (const char* key : {"\"findability\"", "\"normalised\"", "\"difficulty_loop\"", "\"reached\"", "\"critical\"",
                                    "\"layout_texture_ratio\"", "\"fill_texture_ratio\"", "\"clue_sigma\""})
                CHECK(js.find(key) != std::string::npos);
        }
    }
    // a target of its own (and without layout_texture_scores: not scored, the same image)
    o.seed = 1;
    camo::Session s = camo::Session::create(scene, o);
    REQUIRE(s.set_findability_target(0.5).ok());
    const camo::Result t = s.run();
    CHECK(t.report.figures[0].findability.normalised == doctest::Approx(0.5).epsilon(0.11));
    o.layout_texture_scores = false;
    camo::Session s2 = camo::Session::create(scene, o);
    REQUIRE(s2.set_findability_target(0.5).ok());
    const camo::Result t2 = s2.run();
    CHECK(t2.report.figures[0].layout_texture_ratio == 0.0);
    CHECK(t2.report.figures[0].fill_texture_ratio == 0.0);
    CHECK(t2.image == t.image);
}

TEST_CASE("difficulty loop: the clue at half the cell at easy, except where the place is smooth or the figure small") {
    // the face at scale 1.2: findability cell 4, so the clue at easy at 2 px
    const camo::Scene scene = camo_test::face_scene(110, 94, 1.2);
    camo::Options o;
    o.synthesis.clusters = 64;
    o.difficulty = camo::Difficulty::easy;
    auto sigma_over_cell = [&](const camo::Scene& sc, const camo::Options& opt, camo::Result* out = nullptr) {
        camo::Result r = camo::camouflage(sc, opt);
        const camo::FigureReport& f = r.report.figures[0];
        REQUIRE(f.has_findability);
        REQUIRE(f.findability.cell > 0);
        const double q = f.clue_sigma / f.findability.cell;
        if (out) *out = std::move(r);
        return q;
    };
    camo::Result easy;
    const double q = sigma_over_cell(scene, o, &easy);
    REQUIRE(easy.report.figures[0].hideability >= o.seam_blend_below);  // (the place is not smooth)
    CHECK(easy.report.figures[0].findability.cell == 4);
    CHECK(q == doctest::Approx(0.5));
    CHECK(easy.report.figures[0].band_reached);
    CHECK(easy.report.figures[0].findability.rank == 1);
    CHECK(easy.report.to_json().find("\"clue_sigma\": 2") != std::string::npos);
    camo::Options off = o;
    off.sharp_easy_clue = false;
    camo::Result coarse;
    CHECK(sigma_over_cell(scene, off, &coarse) == doctest::Approx(1.0));
    CHECK(coarse.image != easy.image);
    camo::Options smooth = o;  // every place counts as smooth
    smooth.seam_blend_below = 1.0;
    CHECK(sigma_over_cell(scene, smooth) == doctest::Approx(1.0));
    camo::Options medium = o;
    medium.difficulty = camo::Difficulty::medium;
    camo::Result med;
    CHECK(sigma_over_cell(scene, medium, &med) == doctest::Approx(1.0));
    // a small figure (the sample's face: cell 2) keeps the coarse clue: at 1 px it would be the
    // figure's grain (detail::sharp_clue_min_sigma); the same bytes as without the option
    camo::Result small, small_off;
    CHECK(sigma_over_cell(camo_test::sample_scene(), o, &small) == doctest::Approx(1.0));
    CHECK(0.5 * small.report.figures[0].findability.cell < camo::detail::sharp_clue_min_sigma);
    (void)sigma_over_cell(camo_test::sample_scene(), off, &small_off);
    CHECK(small.image == small_off.image);
    // chosen per run: a session moved from medium to easy gives camouflage()'s bytes at easy
    camo::Session s = camo::Session::create(scene, medium);
    CHECK(s.run().value().image == med.image);
    REQUIRE(s.set_difficulty(camo::Difficulty::easy).ok());
    const camo::Result again = s.run();
    CHECK(again.image == easy.image);
    CHECK(again.report.figures[0].clue_sigma == easy.report.figures[0].clue_sigma);
}

TEST_CASE("difficulty loop: an explicit lambda, balance, distractor share or clue is the open loop") {
    const camo::Scene scene = camo_test::sample_scene();
    camo::Options o;
    o.synthesis.clusters = 64;
    o.lambda = 0.3;
    const camo::Result a = camo::camouflage(scene, o);
    CHECK(!a.report.figures[0].closed_loop);
    CHECK(a.report.figures[0].has_findability);  // still scored
    o.closed_loop = false;
    const camo::Result b = camo::camouflage(scene, o);
    CHECK(a.image == b.image);  // nothing of the loop was applied
    o = camo::Options();
    o.synthesis.clusters = 64;
    o.distractor_ratio = 0.5;
    CHECK(!camo::camouflage(scene, o).value().report.figures[0].closed_loop);
    // an explicit clue amplitude is applied as given
    o.clue = 12.0;
    const camo::Result c = camo::camouflage(scene, o);
    CHECK(c.report.figures[0].clue_after == 12.0);
    o.distractor_ratio = std::nan("");
    o.clue = std::nan("");
    o.balance = 0.5;
    CHECK(!camo::camouflage(scene, o).value().report.figures[0].closed_loop);
}

TEST_CASE("difficulty loop: bad settings get specific errors") {
    const camo::Scene scene = camo_test::sample_scene();
    camo::Options o;
    o.max_tries = 0;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.max_tries = 8;
    o.clue = 101;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.clue = std::nan("");
    o.findability_target = 3;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.findability_target = std::nan("");
    o.balance = -0.1;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    o.balance = std::nan("");
    o.findability.cells = 1000;
    CAMO_CHECK_ERROR(camo::camouflage(scene, o), camo::Errc::invalid_argument);
    camo::Session s = camo::Session::create(scene, camo::Options());
    CAMO_CHECK_ERROR(s.set_clue(-1), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(s.set_balance(2), camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(s.set_findability_target(-5), camo::Errc::invalid_argument);
    // an out-of-range difficulty is refused, not silently taken as medium
    CAMO_CHECK_ERROR(s.set_difficulty(static_cast<camo::Difficulty>(7)), camo::Errc::invalid_argument);
    CHECK(s.options().difficulty == camo::Options().difficulty);
}

}  // namespace unit_findability
