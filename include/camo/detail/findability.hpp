// camo - findability: does the figure's luminance layout stand out at its place?
// SPDX-License-Identifier: MIT
//
// A camouflage image fails two ways: the figure shows at first glance, or nothing is left to
// find. The immersion and outline scores (quality.hpp) catch the first; this score catches the
// second. The clue a viewer searches for is the figure's coarse luminance layout, and it only
// helps if it stands out of the background's own variation at that scale. So the score is a
// matched filter: the figure's own blurred L* layout is slid over the whole result, and the
// response at the figure's place is set against the responses everywhere else.
//
// Definitions. B = the bounding box of the figure's mask. The image is cut into square cells of
// side c pixels on a grid aligned with B's corner, with
//     c = max(1, ceil(max(B.w, B.h) / cells))
// (so the figure spans about `cells` cells along its longer side), raised until
// places x template cells <= max_work so a small figure on a huge image stays cheap. A cell's
// value is the mean L* of its pixels inside the image; the grid of values is then blurred by a
// Gaussian of `blur` cells (clamped at the border). The template: per cell of B, the mean of the
// figure's own L* over the mask pixels in it; cells at least half inside the mask are the
// template's support T (n cells), blurred by the same Gaussian restricted to T, then made zero
// mean and unit norm over T. The response at grid offset p is the normalised cross-correlation
//     r(p) = sum_{k in T} t_k I(p + k) / sqrt(sum_{k in T} I(p + k)^2 - (sum_{k in T} I(p + k))^2 / n)
// (0 where the window is flat), over every offset whose window lies inside the grid.
//   response    = max of r over the offsets within one cell of the figure's own place (a layout
//                 that came out one cell off is still there);
//   elsewhere   = the offsets whose window is shifted by at least `exclusion` of the template's
//                 width or height from the figure's place;
//   rank        = 1 + the number of offsets elsewhere with r > response (1: the best response in
//                 the image, the figure is what the eye finds first);
//   prominence  = (response - mean elsewhere) / standard deviation elsewhere.
// Calibration (per figure and scene): the prominence of two ends, `none` = the background
// alone (no clue at all: exactly the texture the figure's place had) and `pasted` = the figure
// pasted as is (the top), gives
//     normalised  = (prominence - none) / (pasted - none)
// about 0 for an erased figure, 1 for one as findable as the pasted figure (it may exceed 1).
#ifndef CAMO_DETAIL_FINDABILITY_HPP
#define CAMO_DETAIL_FINDABILITY_HPP

#include "../color.hpp"
#include "../image.hpp"
#include "quality.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct FindabilityOptions {
    int cells = 32;          ///< cells along the figure box's longer side, in [4, 256]
    double blur = 1.0;       ///< Gaussian sigma of the layout blur in cells, in [0, 16] (0 = none)
    double exclusion = 0.5;  ///< share of the template's size an offset must be away to count as elsewhere, in (0, 1]
    double max_work = 4e7;   ///< places x template cells at most (cells grow beyond it), >= 1e4
    // The figure's frame is checked against the limits of the Context, the last argument of
    // FindabilityContext::create() and score_findability().
};

struct Findability {
    double response = 0;        ///< NCC at the figure's place, [-1, 1]
    double best_elsewhere = 0;  ///< the largest NCC elsewhere
    double mean_elsewhere = 0, sd_elsewhere = 0;
    double prominence = 0;        ///< (response - mean elsewhere) / sd elsewhere
    std::size_t rank = 0;         ///< 1 + places elsewhere with a higher response
    std::size_t places = 0;       ///< places elsewhere
    bool calibrated = false;      ///< the two ends are known (FindabilityContext::calibrate)
    double none = 0, pasted = 0;  ///< the prominences of the ends (when calibrated)
    double normalised = 0;        ///< (prominence - none) / (pasted - none) when calibrated, else 0
    int cell = 0;                 ///< cell side c in pixels
};

namespace detail {

/// L* of the pixels of an 8-bit sRGB view, as value(x, y).
struct RgbLuminance {
    ConstImageView<std::uint8_t> rgb;
    double operator()(int x, int y) const {
        const std::uint8_t* p = rgb.px(x, y);
        float lab[3];
        srgb8_to_lab(p[0], p[1], p[2], lab);
        return double(lab[0]);
    }
};

/// Normalised 1-D Gaussian taps of standard deviation s (radius ceil(3 s)); {1} for s <= 0.
inline std::vector<double> gaussian_taps(double s) {
    if (!(s > 0)) return {1.0};
    const int r = static_cast<int>(std::ceil(3.0 * s));
    std::vector<double> g(std::size_t(2 * r + 1));
    double sum = 0;
    for (int i = -r; i <= r; ++i) sum += g[std::size_t(i + r)] = std::exp(-0.5 * double(i) * double(i) / (s * s));
    for (double& v : g) v /= sum;
    return g;
}

/// Separable blur of a w x h grid; `w8` (optional, same size) restricts it to the cells with a
/// nonzero weight and normalises by the weights that were summed (cells outside stay as they were).
inline void blur_grid(std::vector<double>& v, int w, int h, double sigma, const std::vector<double>* w8 = nullptr) {
    const std::vector<double> g = gaussian_taps(sigma);
    if (g.size() == 1) return;
    const int r = static_cast<int>(g.size() / 2);
    const std::size_t N = std::size_t(w) * std::size_t(h);
    std::vector<double> num(N), den(N), tn(N), td(N);
    for (std::size_t i = 0; i < N; ++i) {
        const double m = w8 ? ((*w8)[i] != 0 ? 1.0 : 0.0) : 1.0;
        num[i] = v[i] * m;
        den[i] = m;
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double a = 0, b = 0;
            for (int k = -r; k <= r; ++k) {
                const int xx = std::min(w - 1, std::max(0, x + k));
                const std::size_t j = std::size_t(y) * std::size_t(w) + std::size_t(xx);
                a += g[std::size_t(k + r)] * num[j];
                b += g[std::size_t(k + r)] * den[j];
            }
            tn[std::size_t(y) * std::size_t(w) + std::size_t(x)] = a;
            td[std::size_t(y) * std::size_t(w) + std::size_t(x)] = b;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double a = 0, b = 0;
            for (int k = -r; k <= r; ++k) {
                const int yy = std::min(h - 1, std::max(0, y + k));
                const std::size_t j = std::size_t(yy) * std::size_t(w) + std::size_t(x);
                a += g[std::size_t(k + r)] * tn[j];
                b += g[std::size_t(k + r)] * td[j];
            }
            const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
            if (den[i] > 0 && b > 0) v[i] = a / b;
        }
}

inline Status check_findability_rules(const FindabilityOptions& o) {
    if (o.cells < 4 || o.cells > 256)
        return error(Errc::invalid_argument, "cells = ", o.cells, " is not allowed: must be in [4, 256]");
    CAMO_DETAIL_CHECK(check_range("blur", o.blur, 0.0, 16.0));
    if (!(o.exclusion > 0) || !(o.exclusion <= 1))
        return error(Errc::invalid_argument, "exclusion = ", num(o.exclusion), " is not allowed: must be in (0, 1]");
    if (!(o.max_work >= 1e4) || !std::isfinite(o.max_work))
        return error(Errc::invalid_argument, "max_work = ", num(o.max_work),
                     " is not allowed: must be a finite number >= 10000");
    return Status();
}

}  // namespace detail

/// Checks every rule of FindabilityOptions (returns the error, never raises), naming the fields
/// "prefix.field"; the library's own calls use the prefix "findability" (Options::findability).
inline Status check(const FindabilityOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_findability_rules(o));
}

namespace detail {
/// (the messages of the pipeline and of FindabilityContext::create: "findability.cells = ...")
inline Status check_findability_options(const FindabilityOptions& o) { return check(o, "findability"); }

}  // namespace detail

namespace detail {
/// The engine of score_findability(): checks its arguments, returns its error (never raises).
inline Expected<Findability> score_findability_impl(const ConstImageView<float>& result_L,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const ConstImageView<float>& background_L,
                                                    const FindabilityOptions& options, const Context& ctx);
}  // namespace detail

/// What the findability score derives from the figure's mask and own L* alone (the template and
/// the grid), made once per figure; score() then measures any result of the same size.
class FindabilityContext {
public:
    FindabilityContext() = default;

    /// figure_mask: nonzero inside the figure, the result's size; figure_L: the figure's own L*
    /// in the same frame (read inside the mask only).
    static Expected<FindabilityContext> create(const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& figure_L,
                                               const FindabilityOptions& options = {}, const Context& ctx = {}) {
        return detail::raise(create_impl(figure_mask, figure_L, options, ctx));
    }

    bool empty() const noexcept { return tk_.empty(); }
    /// The figure's L* is flat over its mask at the score's scale (fewer than two template cells
    /// or no variation): there is no layout to find, and score() says so.
    bool flat() const noexcept { return flat_; }
    int cell() const noexcept { return c_; }

    /// Scores a result given as its L* (the result's size).
    Expected<Findability> score(const ConstImageView<float>& L) const { return detail::raise(score_impl(L)); }

    /// The L* the pixels of score_rgb() outside its `changed` box take (usually the background).
    Status set_base(const ConstImageView<float>& base_L) { return detail::raise(set_base_impl(base_L)); }

    /// Scores an 8-bit sRGB result (3 or 4 channels) of which only the pixels inside `changed`
    /// may differ from the base given to set_base(): only the cells touching it are converted.
    Expected<Findability> score_rgb(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        return detail::raise(score_rgb_impl(rgb, changed));
    }

    /// Per grid cell (sum of L*, pixel count) of an 8-bit sRGB result whose pixels outside
    /// `changed` equal the base (set_base()): the state score_sums() and replace_sums() work on.
    Expected<std::vector<double>> sums_rgb(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        return detail::raise(sums_rgb_impl(rgb, changed));
    }
    /// The pixel box of the whole cells that `r` touches (clipped to the image).
    Rect cells_box(const Rect& r) const {
        int u0, v0, u1, v1;
        cell_range(r, u0, v0, u1, v1);
        if (u1 < u0 || v1 < v0) return Rect();
        int x0, y0, x1, y1, a0, b0, a1, b1;
        cell_box(u0, v0, x0, y0, a1, b1);
        cell_box(u1, v1, a0, b0, x1, y1);
        return Rect{x0, y0, x1 - x0, y1 - y0};
    }
    /// Recomputes the sums of the cells touching `r` from value(x, y) (for their whole pixels).
    template <class Fn>
    void replace_sums(std::vector<double>& s, Fn value, const Rect& r) const {
        int u0, v0, u1, v1;
        cell_range(r, u0, v0, u1, v1);
        for (int v = v0; v <= v1; ++v)
            for (int u = u0; u <= u1; ++u) {
                int x0, y0, x1, y1;
                cell_box(u, v, x0, y0, x1, y1);
                double a = 0, n = 0;
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        a += value(x, y);
                        n += 1;
                    }
                const std::size_t i = 2 * (std::size_t(v) * std::size_t(GW_) + std::size_t(u));
                s[i] = a;
                s[i + 1] = n;
            }
    }
    /// Scores cell sums (from sums_rgb(), possibly changed by replace_sums()).
    Expected<Findability> score_sums(const std::vector<double>& s) const { return detail::raise(score_sums_impl(s)); }

    /// Sets the two ends of the normalised score from the L* of the background alone (no clue)
    /// and of the figure pasted as is.
    Status calibrate(const ConstImageView<float>& none_L, const ConstImageView<float>& pasted_L) {
        return detail::raise(calibrate_impl(none_L, pasted_L));
    }
    /// The ends directly (prominences), e.g. kept from an earlier context.
    void calibrate(double none, double pasted) {
        none_ = none;
        pasted_ = pasted;
        calibrated_ = true;
    }
    bool calibrated() const noexcept { return calibrated_; }
    double none() const noexcept { return none_; }
    double pasted() const noexcept { return pasted_; }

private:
    friend class Session;
    friend Expected<Findability> detail::score_findability_impl(const ConstImageView<float>& result_L,
                                                                const ConstImageView<std::uint8_t>& figure_mask,
                                                                const ConstImageView<float>& figure_L,
                                                                const ConstImageView<float>& background_L,
                                                                const FindabilityOptions& options, const Context& ctx);

    /// The engine of create(): checks its arguments, returns its error (never raises).
    static Expected<FindabilityContext> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const FindabilityOptions& options, const Context& ctx) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("figure_L", figure_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "figure_L", figure_L));
        CAMO_DETAIL_CHECK(
            detail::check_dims("figure_mask", figure_mask.width(), figure_mask.height(), 1, sizeof(float), ctx.limits));
        CAMO_DETAIL_CHECK(detail::check_findability_options(options));
        const Rect bb = mask_bbox(figure_mask);
        if (bb.empty())
            return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no figure to find");
        for (int y = bb.y; y < bb.bottom(); ++y)
            for (int x = bb.x; x < bb.right(); ++x)
                if (figure_mask.at(x, y) && !std::isfinite(figure_L.at(x, y)))
                    return detail::error(Errc::invalid_argument, "figure_L at (", x, ", ", y,
                                         ") = ", detail::num(figure_L.at(x, y)),
                                         " is not allowed: must be finite inside figure_mask");
        FindabilityContext f;
        f.W_ = figure_mask.width();
        f.H_ = figure_mask.height();
        f.opt_ = options;
        f.bb_ = bb;
        int c = std::max(1, (std::max(bb.w, bb.h) + options.cells - 1) / options.cells);
        for (;;) {
            f.set_grid(c);
            f.make_template(figure_mask, figure_L);
            const double places = double(f.GW_ - f.TW_ + 1) * double(f.GH_ - f.TH_ + 1);
            if (places * double(f.tk_.size()) <= options.max_work || f.tk_.size() <= 16) break;
            c = std::max(c + 1, int(std::ceil(double(c) * 1.25)));
        }
        f.flat_ = f.tk_.size() < 2 || !(f.tnorm_ > 1e-9);
        return f;
    }

    /// The engine of score() (never raises).
    Expected<Findability> score_impl(const ConstImageView<float>& L) const {
        CAMO_DETAIL_CHECK(check_input("L", L.width(), L.height(), L.channels()));
        std::vector<double> g = cells_of([&](int x, int y) { return double(L.at(x, y)); }, Rect{0, 0, W_, H_}, nullptr);
        return finish(std::move(g));
    }

    /// The engine of set_base() (never raises).
    Status set_base_impl(const ConstImageView<float>& base_L) {
        CAMO_DETAIL_CHECK(check_input("base_L", base_L.width(), base_L.height(), base_L.channels()));
        base_ = cells_sums([&](int x, int y) { return double(base_L.at(x, y)); }, Rect{0, 0, W_, H_});
        return Status();
    }

    /// The engine of score_rgb() (never raises).
    Expected<Findability> score_rgb_impl(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        CAMO_DETAIL_CHECK(check_input("rgb", rgb.width(), rgb.height(), 1));
        if (rgb.channels() < 3)
            return detail::error(Errc::invalid_argument, "rgb has ", rgb.channels(),
                                 " channels: must have 3 or 4 (sRGB)");
        if (base_.empty()) return detail::error(Errc::invalid_argument, "score_rgb needs set_base() first");
        std::vector<double> g = cells_of(detail::RgbLuminance{rgb}, changed, &base_);
        return finish(std::move(g));
    }

    /// The engine of sums_rgb() (never raises).
    Expected<std::vector<double>> sums_rgb_impl(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        CAMO_DETAIL_CHECK(check_input("rgb", rgb.width(), rgb.height(), 1));
        if (rgb.channels() < 3)
            return detail::error(Errc::invalid_argument, "rgb has ", rgb.channels(),
                                 " channels: must have 3 or 4 (sRGB)");
        if (base_.empty()) return detail::error(Errc::invalid_argument, "sums_rgb needs set_base() first");
        std::vector<double> s = base_;
        replace_sums(s, detail::RgbLuminance{rgb}, changed);
        return s;
    }

    /// The engine of score_sums() (never raises).
    Expected<Findability> score_sums_impl(const std::vector<double>& s) const {
        const std::size_t G = std::size_t(GW_) * std::size_t(GH_);
        if (empty() || s.size() != 2 * G)
            return detail::error(Errc::invalid_argument, "score_sums: ", s.size(), " values given, ", 2 * G,
                                 " expected (2 per grid cell)");
        std::vector<double> g(G, 0.0);
        for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
        return finish(std::move(g));
    }

    /// The engine of calibrate() (never raises).
    Status calibrate_impl(const ConstImageView<float>& none_L, const ConstImageView<float>& pasted_L) {
        Findability a, b;
        CAMO_DETAIL_ASSIGN(a, score_impl(none_L));
        CAMO_DETAIL_ASSIGN(b, score_impl(pasted_L));
        none_ = a.prominence;
        pasted_ = b.prominence;
        calibrated_ = true;
        return Status();
    }

    Status check_input(const char* name, int w, int h, int ch) const {
        if (empty()) return detail::error(Errc::invalid_argument, "FindabilityContext is empty: make it with create()");
        if (flat_)
            return detail::error(Errc::invalid_argument,
                                 "the figure's L* is flat over its mask at the findability scale (", tk_.size(),
                                 " cells of ", c_, " px): there is no layout to find");
        if (w != W_ || h != H_)
            return detail::error(Errc::invalid_argument, name, " is ", w, "x", h, ": must be ", W_, "x", H_,
                                 ", the size of the figure mask the context was made with");
        if (ch < 1) return detail::error(Errc::invalid_argument, name, " has no channel");
        return Status();
    }

    /// The cells [u0, u1] x [v0, v1] that the pixel rect r touches (u1 < u0 if none).
    void cell_range(const Rect& r, int& u0, int& v0, int& u1, int& v1) const {
        const int cx0 = std::max(0, r.x), cy0 = std::max(0, r.y);
        const int cx1 = std::min(W_, r.right()), cy1 = std::min(H_, r.bottom());
        if (cx0 >= cx1 || cy0 >= cy1) {
            u0 = v0 = 0;
            u1 = v1 = -1;
            return;
        }
        u0 = cx0 < ox_ ? 0 : std::min(GW_ - 1, (cx0 - ox_) / c_);
        v0 = cy0 < oy_ ? 0 : std::min(GH_ - 1, (cy0 - oy_) / c_);
        u1 = (cx1 - 1) < ox_ ? 0 : std::min(GW_ - 1, (cx1 - 1 - ox_) / c_);
        v1 = (cy1 - 1) < oy_ ? 0 : std::min(GH_ - 1, (cy1 - 1 - oy_) / c_);
    }
    void set_grid(int c) {
        c_ = c;
        ox_ = bb_.x % c;
        oy_ = bb_.y % c;
        GW_ = (W_ - ox_ + c - 1) / c;
        GH_ = (H_ - oy_ + c - 1) / c;
        tu_ = (bb_.x - ox_) / c;
        tv_ = (bb_.y - oy_) / c;
        TW_ = (bb_.w + c - 1) / c;
        TH_ = (bb_.h + c - 1) / c;
    }
    /// The pixel box of grid cell (u, v), clipped to the image.
    void cell_box(int u, int v, int& x0, int& y0, int& x1, int& y1) const {
        x0 = u == 0 ? 0 : ox_ + u * c_;
        y0 = v == 0 ? 0 : oy_ + v * c_;
        x1 = std::min(W_, ox_ + (u + 1) * c_);
        y1 = std::min(H_, oy_ + (v + 1) * c_);
    }

    void make_template(const ConstImageView<std::uint8_t>& mask, const ConstImageView<float>& L) {
        const std::size_t N = std::size_t(TW_) * std::size_t(TH_);
        std::vector<double> val(N, 0.0), inside(N, 0.0);
        for (int v = 0; v < TH_; ++v)
            for (int u = 0; u < TW_; ++u) {
                int x0, y0, x1, y1;
                cell_box(tu_ + u, tv_ + v, x0, y0, x1, y1);
                double s = 0, n = 0, all = 0;
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        all += 1;
                        if (!mask.at(x, y)) continue;
                        s += L.at(x, y);
                        n += 1;
                    }
                const std::size_t i = std::size_t(v) * std::size_t(TW_) + std::size_t(u);
                if (all > 0 && n >= 0.5 * all) {
                    inside[i] = 1;
                    val[i] = s / n;
                }
            }
        detail::blur_grid(val, TW_, TH_, opt_.blur, &inside);
        tk_.clear();
        tu_off_.clear();
        tv_off_.clear();
        double mean = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (inside[i] != 0) {
                tk_.push_back(val[i]);
                tu_off_.push_back(int(i % std::size_t(TW_)));
                tv_off_.push_back(int(i / std::size_t(TW_)));
                mean += val[i];
            }
        if (tk_.empty()) {
            tnorm_ = 0;
            return;
        }
        mean /= double(tk_.size());
        double ss = 0;
        for (double& t : tk_) {
            t -= mean;
            ss += t * t;
        }
        tnorm_ = std::sqrt(ss);
        if (tnorm_ > 1e-9)
            for (double& t : tk_) t /= tnorm_;
    }

    /// Per cell: (sum of values, pixel count) over the cell's pixels inside `box`.
    template <class Fn>
    std::vector<double> cells_sums(Fn value, const Rect& box) const {
        std::vector<double> s(2 * std::size_t(GW_) * std::size_t(GH_), 0.0);
        const int bx0 = std::max(0, box.x), by0 = std::max(0, box.y);
        const int bx1 = std::min(W_, box.right()), by1 = std::min(H_, box.bottom());
        for (int y = by0; y < by1; ++y) {
            const int v = y < oy_ ? 0 : std::min(GH_ - 1, (y - oy_) / c_);
            for (int x = bx0; x < bx1; ++x) {
                const int u = x < ox_ ? 0 : std::min(GW_ - 1, (x - ox_) / c_);
                const std::size_t i = 2 * (std::size_t(v) * std::size_t(GW_) + std::size_t(u));
                s[i] += value(x, y);
                s[i + 1] += 1;
            }
        }
        return s;
    }

    /// Cell means: from `base` sums, with the cells touching `changed` recomputed from `value`
    /// (base == nullptr: every cell from `value`, `changed` the whole image).
    template <class Fn>
    std::vector<double> cells_of(Fn value, const Rect& changed, const std::vector<double>* base) const {
        const std::size_t G = std::size_t(GW_) * std::size_t(GH_);
        std::vector<double> g(G, 0.0);
        if (!base) {
            const std::vector<double> s = cells_sums(value, Rect{0, 0, W_, H_});
            for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
            return g;
        }
        std::vector<double> s = *base;
        replace_sums(s, value, changed);
        for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
        return g;
    }

    /// r(p) at offset (u, v) of the grid g.
    double ncc(const std::vector<double>& g, int u, int v) const {
        const std::size_t n = tk_.size();
        double st = 0, s1 = 0, s2 = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const double I = g[std::size_t(v + tv_off_[k]) * std::size_t(GW_) + std::size_t(u + tu_off_[k])];
            st += tk_[k] * I;
            s1 += I;
            s2 += I * I;
        }
        const double var = s2 - s1 * s1 / double(n);
        return var > 1e-9 ? st / std::sqrt(var) : 0.0;
    }

    Expected<Findability> finish(std::vector<double> g) const {
        detail::blur_grid(g, GW_, GH_, opt_.blur);
        Findability f;
        f.cell = c_;
        const int PU = GW_ - TW_ + 1, PV = GH_ - TH_ + 1;
        f.response = -2;
        for (int dv = -1; dv <= 1; ++dv)
            for (int du = -1; du <= 1; ++du) {
                const int u = tu_ + du, v = tv_ + dv;
                if (u < 0 || v < 0 || u >= PU || v >= PV) continue;
                f.response = std::max(f.response, ncc(g, u, v));
            }
        const double ex = opt_.exclusion;
        double sum = 0, sum2 = 0;
        f.best_elsewhere = -1;
        std::size_t above = 0, n = 0;
        for (int v = 0; v < PV; ++v)
            for (int u = 0; u < PU; ++u) {
                if (std::abs(u - tu_) < ex * TW_ && std::abs(v - tv_) < ex * TH_) continue;
                const double r = ncc(g, u, v);
                ++n;
                sum += r;
                sum2 += r * r;
                f.best_elsewhere = std::max(f.best_elsewhere, r);
                above += r > f.response;
            }
        f.places = n;
        f.rank = above + 1;
        if (n > 0) {
            f.mean_elsewhere = sum / double(n);
            f.sd_elsewhere = std::sqrt(std::max(0.0, sum2 / double(n) - f.mean_elsewhere * f.mean_elsewhere));
        } else {
            f.best_elsewhere = 0;
        }
        f.prominence = (f.response - f.mean_elsewhere) / std::max(f.sd_elsewhere, 1e-3);
        if (calibrated_) {
            f.calibrated = true;
            f.none = none_;
            f.pasted = pasted_;
            const double span = pasted_ - none_;
            f.normalised = std::fabs(span) > 1e-9 ? (f.prominence - none_) / span : 0.0;
        }
        return f;
    }

    int W_ = 0, H_ = 0;
    FindabilityOptions opt_;
    Rect bb_;
    int c_ = 1, ox_ = 0, oy_ = 0, GW_ = 0, GH_ = 0, tu_ = 0, tv_ = 0, TW_ = 0, TH_ = 0;
    std::vector<double> tk_;            // template values over its support (zero mean, unit norm)
    std::vector<int> tu_off_, tv_off_;  // their cell offsets in the template box
    double tnorm_ = 0;
    bool flat_ = false;
    std::vector<double> base_;  // set_base(): per cell (sum, count)
    bool calibrated_ = false;
    double none_ = 0, pasted_ = 0;
};

/// The figure's coarse luminance layout as a field that can be measured in a result and made
/// stronger or weaker there: the control the difficulty loop turns (pipeline.hpp).
///
/// On the figure's box (plus one pixel), u = (G*L_fig - mean) / sd over the mask, G* the Gaussian
/// of `sigma` pixels restricted to the mask (masked_gaussian), so u has zero mean and unit
/// variance over the mask. The layout amplitude of a result is the projection of its own masked
/// smoothed L* on u:  amplitude = mean over the mask of (G*L_res - its mean) u, in L* units (the
/// figure pasted as is has amplitude sd). apply(img, delta) adds o = delta * u * w to L* of every
/// mask pixel (colour kept: a* and b* unchanged, back to sRGB), with w = min(1, d / taper), d the
/// distance to the nearest pixel outside the mask, so nothing changes at the outline itself; a
/// pixel is pushed no further than the range [lo, hi] (set_range(), e.g. the background's own
/// L* range around the figure) and never pulled back: L' = max(L, min(L + o, hi)) for o > 0,
/// min(L, max(L + o, lo)) for o < 0. The texture stays the synthesised one; only its coarse
/// shading follows the figure more or less. a* and b* follow the L* change along the slopes
/// given to set_chroma_slopes() (the background's own colour-with-lightness trend around the
/// figure: a sepia rock turns paler as it lightens), so the shading keeps the background's colours.
///
/// Key features. A face is found by its eyes, nose and mouth, which carry little of the layout's
/// variance: a dark crack of the background across the eyes survives any amplitude. Over the
/// feature mask (set_features(), e.g. the critical region) the clue also takes out the result's
/// own coarse structure that is not the figure's, r = (G*L_res - mean) - amplitude u, in
/// proportion k = min(1, delta / sd) of the clue raised: o += -k f r w, f the feature weight
/// (the mask smoothed by 2 pixels), so at a strong clue the features read as the figure's own.
class ClueLayout {
public:
    ClueLayout() = default;

    static Expected<ClueLayout> create(const ConstImageView<std::uint8_t>& figure_mask,
                                       const ConstImageView<float>& figure_L, double sigma, double taper) {
        return detail::raise(create_impl(figure_mask, figure_L, sigma, taper));
    }

    bool empty() const noexcept { return m_.empty(); }
    /// The L* range pixels are pushed within (default [0, 100]).
    void set_range(double lo, double hi) noexcept {
        lo_ = std::max(0.0, std::min(lo, hi));
        hi_ = std::min(100.0, std::max(lo, hi));
    }
    /// d a* / d L* and d b* / d L* of the shading (default 0: a* and b* kept).
    void set_chroma_slopes(double da, double db) noexcept {
        da_ = std::isfinite(da) ? da : 0.0;
        db_ = std::isfinite(db) ? db : 0.0;
    }
    double range_low() const noexcept { return lo_; }
    double range_high() const noexcept { return hi_; }
    /// What the clue needs of a result: its layout amplitude and the rest of its coarse structure.
    struct Measure {
        double amplitude = 0;
        std::vector<float> rest;  // per box pixel: (G*L_res - mean) - amplitude u (mask pixels)
    };
    /// The key-feature mask (the mask's frame, nonzero = feature); empty clears it.
    void set_features(const ConstImageView<std::uint8_t>& features) {
        f_.clear();
        if (features.empty()) return;
        std::vector<double> v(m_.size(), 0.0);
        bool any = false;
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                if (m_[i] && features.at(box_.x + x, box_.y + y)) {
                    v[i] = 1.0;
                    any = true;
                }
            }
        if (!any) return;
        std::vector<double> f;
        (void)detail::masked_gaussian(f, v, m_, box_.w, box_.h, 2.0, ParallelFor());  // serial: cannot fail
        f_.assign(f.begin(), f.end());
    }
    /// The new L* of pixel (x, y) (image frame) whose L* is L, for a change of delta (`m`: the
    /// measure of the result L comes from, for the key features; nullptr: none).
    double shifted(int x, int y, double L, double delta, const Measure* m = nullptr) const {
        const int bx = x - box_.x, by = y - box_.y;
        if (bx < 0 || by < 0 || bx >= box_.w || by >= box_.h) return L;
        const std::size_t i = std::size_t(by) * std::size_t(box_.w) + std::size_t(bx);
        if (!m_[i]) return L;
        double o = delta * u_[i];
        if (m && !f_.empty() && delta > 0 && !m->rest.empty())
            o -= std::min(1.0, delta / std::max(sd_, 1.0)) * f_[i] * m->rest[i];
        o *= w_[i];
        if (o > 0) return std::max(L, std::min(L + o, hi_));
        if (o < 0) return std::min(L, std::max(L + o, lo_));
        return L;
    }
    /// delta * u * w at pixel (x, y) (image frame; 0 outside the mask): the clue's unclamped
    /// offset, e.g. for a luminance map before synthesis.
    double offset(int x, int y, double delta) const {
        const int bx = x - box_.x, by = y - box_.y;
        if (bx < 0 || by < 0 || bx >= box_.w || by >= box_.h) return 0.0;
        const std::size_t i = std::size_t(by) * std::size_t(box_.w) + std::size_t(bx);
        return m_[i] ? delta * u_[i] * w_[i] : 0.0;
    }
    /// The figure's own layout amplitude (sd of its smoothed L* over the mask).
    double own_amplitude() const noexcept { return sd_; }
    /// The Gaussian of the layout, in pixels (create()'s sigma).
    double sigma() const noexcept { return sigma_; }
    const Rect& box() const noexcept { return box_; }

    /// The layout amplitude of an 8-bit sRGB result (3 or 4 channels, the mask's frame).
    double amplitude(const ConstImageView<std::uint8_t>& rgb) const { return measure(rgb).amplitude; }
    /// The weights v (per box pixel, 0 outside the mask) with amplitude(rgb) = the sum of v * L*
    /// over the box (amplitude_with()): the masked blur is linear and its kernel symmetric, so the
    /// projection of the smoothed L* on the layout is that of L* itself on the layout smoothed
    /// back through the blur's denominator (the same up to rounding, without a blur per image).
    std::vector<double> amplitude_weights() const {
        const std::size_t N = m_.size();
        double ub = 0;  // (u has zero mean over the mask but for its float rounding)
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) ub += double(u_[i]);
        ub /= double(std::max<std::size_t>(1, n_));
        std::vector<double> v(N, 0.0);
        if (sigma_ > 0)
            (void)detail::masked_gaussian_sum(
                v, [&](std::size_t i) { return (double(u_[i]) - ub) / double(den_[i]); }, m_, box_.w, box_.h, sigma_,
                ParallelFor());  // serial: cannot fail
        else
            for (std::size_t i = 0; i < N; ++i) v[i] = m_[i] ? double(u_[i]) - ub : 0.0;
        for (std::size_t i = 0; i < N; ++i) v[i] = m_[i] ? v[i] / double(n_) : 0.0;
        return v;
    }
    /// amplitude(rgb) through amplitude_weights() `v`: one pass over the box, no blur.
    double amplitude_with(const ConstImageView<std::uint8_t>& rgb, const std::vector<double>& v) const {
        double a = 0;
        for_mask_L(rgb, [&](std::size_t i, float L) { a += v[i] * double(L); });
        return a;
    }
    Measure measure(const ConstImageView<std::uint8_t>& rgb) const {
        const std::size_t N = m_.size();
        std::vector<double> v(N, 0.0), g;
        for_mask_L(rgb, [&](std::size_t i, float L) { v[i] = L; });
        {
            const std::vector<double> den(den_.begin(), den_.end());
            (void)detail::masked_gaussian(g, v, m_, box_.w, box_.h, sigma_, ParallelFor(),
                                          &den);  // serial: cannot fail
        }
        double mean = 0, dot = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) mean += g[i];
        mean /= double(n_);
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) dot += (g[i] - mean) * u_[i];
        Measure r;
        r.amplitude = dot / double(n_);
        if (!f_.empty()) {
            r.rest.assign(N, 0.0f);
            for (std::size_t i = 0; i < N; ++i)
                if (m_[i]) r.rest[i] = static_cast<float>(g[i] - mean - r.amplitude * u_[i]);
        }
        return r;
    }

    /// dst = src with delta * u * w added to L* inside the mask (only the box is written; src and
    /// dst may be the same image).
    void apply(const ConstImageView<std::uint8_t>& src, ImageView<std::uint8_t> dst, double delta,
               const Measure* m = nullptr) const {
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                const std::uint8_t* p = src.px(box_.x + x, box_.y + y);
                std::uint8_t* q = dst.px(box_.x + x, box_.y + y);
                if (!m_[i] || delta == 0.0) {
                    if (p != q) std::copy(p, p + 3, q);
                    continue;
                }
                float lab[3];
                srgb8_to_lab(p[0], p[1], p[2], lab);
                const double L = shifted(box_.x + x, box_.y + y, double(lab[0]), delta, m);
                if (L == double(lab[0])) {
                    if (p != q) std::copy(p, p + 3, q);
                    continue;
                }
                const double dL = L - double(lab[0]);
                lab_to_srgb8(static_cast<float>(L), static_cast<float>(lab[1] + da_ * dL),
                             static_cast<float>(lab[2] + db_ * dL), q);
            }
    }

private:
    friend class Session;

    /// f(i, L*) for every mask pixel of the box (i: its box index) of an 8-bit sRGB image, in
    /// raster order.
    template <class F>
    void for_mask_L(const ConstImageView<std::uint8_t>& rgb, const F& f) const {
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                if (!m_[i]) continue;
                const std::uint8_t* p = rgb.px(box_.x + x, box_.y + y);
                float lab[3];
                srgb8_to_lab(p[0], p[1], p[2], lab);
                f(i, lab[0]);
            }
    }

    /// The engine of create(): checks its arguments, returns its error (never raises).
    static Expected<ClueLayout> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                            const ConstImageView<float>& figure_L, double sigma, double taper) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("figure_L", figure_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "figure_L", figure_L));
        CAMO_DETAIL_CHECK(detail::check_range("clue sigma", sigma, 0.0, 1000.0));
        CAMO_DETAIL_CHECK(detail::check_range("clue taper", taper, 0.0, 1000.0));
        const Rect bb = mask_bbox(figure_mask);
        if (bb.empty()) return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no layout");
        ClueLayout c;
        c.sigma_ = sigma;
        const int W = figure_mask.width(), H = figure_mask.height();
        const int x0 = std::max(0, bb.x - 1), y0 = std::max(0, bb.y - 1);
        c.box_ = Rect{x0, y0, std::min(W, bb.right() + 1) - x0, std::min(H, bb.bottom() + 1) - y0};
        const std::size_t N = std::size_t(c.box_.w) * std::size_t(c.box_.h);
        c.m_.assign(N, 0);
        std::vector<double> v(N, 0.0);
        std::vector<std::uint8_t> outside(N, 0);
        for (int y = 0; y < c.box_.h; ++y)
            for (int x = 0; x < c.box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(c.box_.w) + std::size_t(x);
                const bool in = figure_mask.at(c.box_.x + x, c.box_.y + y) != 0;
                c.m_[i] = in ? 1 : 0;
                outside[i] = in ? 0 : 1;
                if (in) {
                    v[i] = figure_L.at(c.box_.x + x, c.box_.y + y);
                    ++c.n_;
                }
            }
        std::vector<double> den, g;
        CAMO_DETAIL_CHECK(detail::masked_gaussian_weights(den, c.m_, c.box_.w, c.box_.h, sigma, ParallelFor()));
        CAMO_DETAIL_CHECK(detail::masked_gaussian(g, v, c.m_, c.box_.w, c.box_.h, sigma, ParallelFor(), &den));
        c.den_.assign(den.begin(), den.end());  // (kept in float: per-pixel fields of a large figure add up)
        double mean = 0, ss = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (c.m_[i]) mean += g[i];
        mean /= double(c.n_);
        for (std::size_t i = 0; i < N; ++i)
            if (c.m_[i]) ss += (g[i] - mean) * (g[i] - mean);
        c.sd_ = std::sqrt(ss / double(c.n_));
        c.u_.assign(N, 0.0f);
        c.w_.assign(N, 0.0f);
        // the box has a frame of outside pixels except where the figure touches the image border
        bool any_outside = false;
        for (std::uint8_t o : outside) any_outside = any_outside || o;
        std::vector<double> d2 =
            any_outside ? detail::distance_transform_sq(outside, c.box_.w, c.box_.h) : std::vector<double>(N, 1e30);
        for (std::size_t i = 0; i < N; ++i) {
            if (!c.m_[i]) continue;
            c.u_[i] = static_cast<float>(c.sd_ > 1e-9 ? (g[i] - mean) / c.sd_ : 0.0);
            c.w_[i] = static_cast<float>(taper > 0 ? std::min(1.0, std::sqrt(d2[i]) / taper) : 1.0);
        }
        return c;
    }

    Rect box_;
    double sigma_ = 0, sd_ = 0, lo_ = 0, hi_ = 100, da_ = 0, db_ = 0;
    std::size_t n_ = 0;
    std::vector<std::uint8_t> m_;
    std::vector<float> den_, u_, w_, f_;
};

namespace detail {
inline Expected<Findability> score_findability_impl(const ConstImageView<float>& result_L,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const ConstImageView<float>& background_L,
                                                    const FindabilityOptions& options, const Context& context) {
    FindabilityContext ctx;
    CAMO_DETAIL_ASSIGN(ctx, FindabilityContext::create_impl(figure_mask, figure_L, options, context));
    CAMO_DETAIL_CHECK(check_same_size("figure_mask", figure_mask, "background_L", background_L));
    Image<float> pasted = Image<float>::copy_of(background_L);
    for (int y = 0; y < pasted.height(); ++y)
        for (int x = 0; x < pasted.width(); ++x)
            if (figure_mask.at(x, y)) pasted.at(x, y) = figure_L.at(x, y);
    CAMO_DETAIL_CHECK(ctx.calibrate_impl(background_L, pasted.cview()));
    return ctx.score_impl(result_L);
}
}  // namespace detail

/// One-shot findability of a figure in a result (all views the same size): the context made from
/// figure_mask and figure_L, calibrated with background_L (no clue) and the figure pasted into it.
inline Expected<Findability> score_findability(const ConstImageView<float>& result_L,
                                               const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& figure_L,
                                               const ConstImageView<float>& background_L,
                                               const FindabilityOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::score_findability_impl(result_L, figure_mask, figure_L, background_L, options, ctx));
}

namespace detail {

/// What layout_texture_ratio needs of a figure's clue layout and background, made once: the
/// clue's shading without its range (`shading`: a copy with the range [0, 100], so the reference
/// keeps the background's texture where the pipeline's clue would clamp it flat), its amplitude
/// weights (ClueLayout::amplitude_weights), the layout amplitude of the background alone, and the
/// amplitude one L* of the shading adds to it (the sum of weight * u * taper, before 8-bit
/// rounding).
struct LayoutReference {
    ClueLayout shading;
    std::vector<double> weights;
    double background_amplitude = 0, gain = 0;
};

inline LayoutReference layout_reference(const ClueLayout& cl, const ConstImageView<std::uint8_t>& background) {
    LayoutReference r;
    if (cl.empty()) return r;
    r.shading = cl;
    r.shading.set_range(0.0, 100.0);
    r.weights = cl.amplitude_weights();
    r.background_amplitude = cl.amplitude_with(background, r.weights);
    const Rect& b = cl.box();
    for (int y = 0; y < b.h; ++y)
        for (int x = 0; x < b.w; ++x)
            r.gain += r.weights[std::size_t(y) * std::size_t(b.w) + std::size_t(x)] * cl.offset(b.x + x, b.y + y, 1.0);
    return r;
}

/// The texture ratio of the layout reference of `img` for one figure: `scratch` (a copy of
/// `background`, which this leaves as it found it) with the figure's smoothed layout added by
/// ref.shading (ClueLayout::apply, the clue's chroma slopes, no range), as much of it as gives the
/// reference the layout amplitude `img` has (by ref.gain: to within 8-bit rounding and the ends
/// of L*), scored by `q` (which has the background: QualityContext::set_background).
/// background_lab: to_lab() of background (or empty).
inline Expected<double> layout_texture_ratio(const QualityContext& q, const LayoutReference& ref,
                                             const ConstImageView<std::uint8_t>& background,
                                             const ConstImageView<float>& background_lab,
                                             const ConstImageView<std::uint8_t>& img, Image<std::uint8_t>& scratch) {
    const ClueLayout& cl = ref.shading;
    if (cl.empty()) return 0.0;
    const double need = cl.amplitude_with(img, ref.weights) - ref.background_amplitude;
    cl.apply(background, scratch.view(), ref.gain > 0 ? need / ref.gain : need);
    Expected<QualityScores> s = background_lab.empty() ? q.try_score(scratch.cview())
                                                       : q.try_score(scratch.cview(), background, background_lab);
    const Rect& b = cl.box();
    const int c = background.channels();
    for (int y = b.y; y < b.bottom(); ++y)
        std::copy(background.row(y) + std::ptrdiff_t(b.x) * c, background.row(y) + std::ptrdiff_t(b.right()) * c,
                  scratch.row(y) + std::ptrdiff_t(b.x) * c);
    if (!s.ok()) return s.status();  // (scratch is restored either way)
    return s->texture_ratio;
}

}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_FINDABILITY_HPP
