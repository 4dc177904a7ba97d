// camo - embedding location search (paper section 5): where in the background a figure hides
// best, by equation (3)'s energy after the luminance optimisation.
// SPDX-License-Identifier: MIT
//
// The energy of a placement comes from the luminance stage run there: the figure is placed, the
// background around it (a window of the figure's box grown by `window_margin` box diagonals,
// cut by the figure) is segmented with the levels of the whole background, the luminance graph
// is built and solved by alpha-beta swap exactly as the pipeline does (balanced lambda, local
// labels, contrast stretch), giving luminances a_i for the figure's segments of own luminance
// l_i. Equation (3)'s two terms are then made comparable across places by normalising each:
//   E(p) = t e_I + (1 - t) e_S,
//   e_I = E_I(a) / (Z_I V)                    (Z_I the sum of the immersion weights, V the
//                                              variance of the background's L*: 0 immersed),
//   e_S = 1 - sum w_S da dl / sqrt(sum w_S da^2 sum w_S dl^2)
//         over standout edges, da = a_i - a_j, dl = l_i - l_j (0 layout kept at any contrast,
//         1 flattened, 2 inverted),
// t the difficulty's balance (or the user's lambda). Lower hides better. The raw energy would
// send every low-contrast figure to the flattest place (the sky), where it is erased rather
// than hidden; e_S makes "hidden" keep the figure findable.
//
// Local mode: a pattern search over (x, y, angle) inside +-position_range of the image diagonal
// and +-angle_range degrees around the start, steps halving when no neighbour improves.
// Global mode: the figure's centre sampled on a grid (spacing `grid_spacing` of the figure's box
// size), the best samples, at least half a figure apart, refined locally; the `top` best
// placements returned with their energies, ascending.
#ifndef CAMO_PLACEMENT_SEARCH_HPP
#define CAMO_PLACEMENT_SEARCH_HPP

#include "pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct SearchOptions {
    double position_range = 0.01;  ///< local: +- this share of the image diagonal
    double angle_range = 10.0;     ///< local: +- degrees
    int max_evaluations = 36;      ///< local: energy evaluations per refinement at most (global: a third)
    int top = 10;                  ///< global: placements returned
    double grid_spacing = 0.5;     ///< global: sample spacing, share of the figure's box size
    int refine = 0;                ///< global: samples refined (0: top + top / 2)
    double window_margin = 0.3;    ///< background window around the figure, in box diagonals (3 sigma)
};

namespace detail {
inline Status check_search_rules(const SearchOptions& so) {
    CAMO_DETAIL_CHECK(detail::check_range("position_range", so.position_range, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("angle_range", so.angle_range, 0.0, 180.0));
    CAMO_DETAIL_CHECK(detail::check_range("grid_spacing", so.grid_spacing, 0.01, 10.0));
    CAMO_DETAIL_CHECK(detail::check_range("window_margin", so.window_margin, 0.0, 10.0));
    if (so.max_evaluations < 1)
        return detail::error(Errc::invalid_argument, "max_evaluations = ", so.max_evaluations,
                             " is not allowed: must be at least 1");
    if (so.top < 1)
        return detail::error(Errc::invalid_argument, "top = ", so.top, " is not allowed: must be at least 1");
    if (so.refine < 0)
        return detail::error(Errc::invalid_argument, "refine = ", so.refine, " is not allowed: must be >= 0");
    return Status();
}
}  // namespace detail

/// Checks every rule of SearchOptions (returns the error, never raises), naming the fields
/// "prefix.field" for a non-empty prefix.
inline Status check(const SearchOptions& so, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_search_rules(so));
}

struct PlacementScore {
    Placement at;
    double energy = std::numeric_limits<double>::infinity();
    int evaluations = 0;  ///< energy evaluations spent on it
    /// How well the background there can hide the figure: hideability_at() of the placed
    /// figure's box on the background's L*, the value camouflage() reports for a figure at this
    /// placement without warp_background (FigureReport::hideability, measured on the warped
    /// background with it; below Options::hideability.min_hideability it warns).
    double hideability = 0;
};

namespace detail {}  // namespace detail

/// Evaluates and searches placements of one figure in one background. Keeps the background's
/// L* and quantization, so each evaluation costs only the window around the figure.
class PlacementSearch {
public:
    /// `figure` 1..4 channels, `mask` as in place_figure (empty: alpha). The options give the
    /// levels, k, segmentations and the figure's difficulty or lambda (`difficulty`, `lambda`).
    static Expected<PlacementSearch> create(const ConstImageView<std::uint8_t>& background,
                                            const ConstImageView<std::uint8_t>& figure,
                                            const ConstImageView<std::uint8_t>& mask, const Options& opt,
                                            const FigureSpec& settings = FigureSpec()) {
        return detail::raise(create_impl(background, figure, mask, opt, settings));
    }

    int background_width() const noexcept { return W_; }
    int background_height() const noexcept { return H_; }

    /// True when the figure at `p` lies inside the background (a pixel margin all round).
    bool fits(const Placement& p) const {
        if (!check_placement(p).ok()) return false;
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(p, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        return x0 >= 1 && y0 >= 1 && x1 <= W_ - 1 && y1 <= H_ - 1;
    }

    /// The normalised energy at `p` (+infinity where the figure does not fit). Errors only for
    /// a malformed placement (NaN, scale <= 0).
    Expected<double> energy(const Placement& p, double window_margin = 0.3) const {
        return detail::raise(energy_impl(p, window_margin));
    }

    /// Local mode: the best placement found from `start` (see the file comment).
    Expected<PlacementScore> refine(const Placement& start, const SearchOptions& so = SearchOptions()) const {
        return detail::raise(refine_impl(start, so));
    }

    /// Global mode: the `top` best placements over the whole background at the scale and angle
    /// of `like` (its position is ignored), ascending by energy. Progress goes to the callback
    /// of the Options' context given to create() (stage "placement search"), which can cancel.
    Expected<std::vector<PlacementScore>> global(const Placement& like,
                                                 const SearchOptions& so = SearchOptions()) const {
        return detail::raise(global_impl(like, so));
    }

private:
    /// The engine of create(): returns its error (never raises).
    static Expected<PlacementSearch> create_impl(const ConstImageView<std::uint8_t>& background,
                                                 const ConstImageView<std::uint8_t>& figure,
                                                 const ConstImageView<std::uint8_t>& mask, const Options& opt,
                                                 const FigureSpec& settings) {
        CAMO_DETAIL_CHECK(detail::check_view("background", background, (1u << 1) | (1u << 3) | (1u << 4)));
        CAMO_DETAIL_CHECK(detail::check_dims("background", background.width(), background.height(), 4, sizeof(float),
                                             opt.context.limits));
        CAMO_DETAIL_CHECK(detail::check_view("figure", figure));
        if (opt.levels < 2 || opt.levels > 64)
            return detail::error(Errc::invalid_argument, "levels = ", opt.levels,
                                 " is not allowed: must be in [2, 64]");
        if (opt.k < 1)
            return detail::error(Errc::invalid_argument, "k = ", opt.k, " is not allowed: must be at least 1");
        if (!std::isnan(opt.lambda)) CAMO_DETAIL_CHECK(detail::check_range("lambda", opt.lambda, 0.0, 1.0));
        CAMO_DETAIL_CHECK(check(opt.hideability, "hideability"));  // (every result measures it)
        PlacementSearch s;
        s.W_ = background.width();
        s.H_ = background.height();
        if (mask.empty()) {
            if (figure.channels() != 2 && figure.channels() != 4)
                return detail::error(Errc::invalid_argument, "figure has ", figure.channels(),
                                     " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
            CAMO_DETAIL_ASSIGN(s.mask_, detail::binarize_impl(figure, figure.channels() - 1, 128, opt.context.limits));
        } else {
            CAMO_DETAIL_CHECK(detail::check_view("mask", mask, 1u << 1));
            CAMO_DETAIL_CHECK(detail::check_same_size("figure", figure, "mask", mask));
            s.mask_ = Image<std::uint8_t>::copy_of(mask);
        }
        s.mask_box_ = mask_bbox(s.mask_.cview());
        if (s.mask_box_.empty())
            return detail::error(Errc::empty_input, "figure's mask has no pixel inside: nothing to hide");
        if (s.mask_box_.w > s.W_ || s.mask_box_.h > s.H_)
            return detail::error(Errc::invalid_argument, "figure (", s.mask_box_.w, "x", s.mask_box_.h,
                                 " pixels inside its mask) is larger than the ", s.W_, "x", s.H_,
                                 " background: nothing to search");
        s.opt_ = opt;
        s.quiet_ = opt.context;
        s.quiet_.progress = nullptr;
        s.lum_ = detail::luminance_options(choose_preset(settings, opt), opt);
        s.balance_ = s.lum_.lambda;
        s.lum_.local_labels = false;
        CAMO_DETAIL_ASSIGN(s.L_, detail::to_luminance_impl(background, opt.context));
        s.raw_L_ = Image<float>::copy_of(s.L_.cview());
        SegmentOptions so = opt.segmentation;
        so.levels = opt.levels;
        // the levels of the whole background, as the pipeline fits them (on the smoothed L*)
        Segmentation full;
        CAMO_DETAIL_ASSIGN(
            full, detail::segment_impl(s.L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt.context));
        s.quant_ = std::move(full.quant);
        // The background smoothed once: each window is then segmented without smoothing (the
        // pipeline smooths outside the figures only, which differs within 3 sigma of the outline).
        if (so.smooth_sigma > 1e-6) {
            Image<float> sm = detail::image_like<float>(s.L_, 1);
            const std::vector<char> all(std::size_t(s.H_), 1);
            const ConstImageView<float> Lv = s.L_.cview();
            detail::smooth_rows(
                s.W_, s.H_, so.smooth_sigma, all,
                [&](int y, float* v, float* m) {
                    std::copy(Lv.row(y), Lv.row(y) + s.W_, v);
                    std::fill(m, m + s.W_, 1.0f);
                },
                [&](int y, const float* row) { std::copy(row, row + s.W_, sm.row(y)); });
            s.L_ = std::move(sm);
        }
        so.smooth_sigma = 0;
        s.seg_ = so;
        {
            double sum = 0, sum2 = 0;
            for (float v : s.L_.storage()) {
                sum += v;
                sum2 += double(v) * v;
            }
            const double n = double(s.L_.storage().size()), mean = sum / n;
            s.variance_ = std::max(1.0, sum2 / n - mean * mean);
        }
        s.figure_ = Image<std::uint8_t>::copy_of(figure);
        return s;
    }

    /// The engine of energy(): returns its error (never raises).
    Expected<double> energy_impl(const Placement& p, double window_margin) const {
        CAMO_DETAIL_CHECK(check_placement(p));
        CAMO_DETAIL_CHECK(detail::check_range("window_margin", window_margin, 0.0, 10.0));
        if (!fits(p)) return std::numeric_limits<double>::infinity();
        Rect win;
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, place_in_window(p, window_margin, win));
        const int wx0 = win.x, wy0 = win.y, ww = win.w, wh = win.h;
        const ConstImageView<float> Lw = L_.cview().sub(wx0, wy0, ww, wh);
        Mask outside = detail::image_like<std::uint8_t>(pf.mask, 1, 0);
        for (int y = 0; y < wh; ++y)
            for (int x = 0; x < ww; ++x) outside.at(x, y) = pf.mask.at(x, y) ? 0 : 255;
        Segmentation bg;
        CAMO_DETAIL_ASSIGN(bg, detail::segment_impl(Lw, outside.cview(), seg_, &quant_, quiet_));
        Image<float> fig_L;
        CAMO_DETAIL_ASSIGN(fig_L, detail::create_image<float>(ww, wh, 1, 0.0f, opt_.context.limits));
        for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
            for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
                if (!pf.mask.at(x, y)) continue;
                const std::uint8_t* c = pf.rgb.px(x, y);  // as to_luminance()
                const double Y = 0.2126729 * lin_.v[c[0]] + 0.7151522 * lin_.v[c[1]] + 0.0721750 * lin_.v[c[2]];
                fig_L.at(x, y) = static_cast<float>(116.0 * detail::lab_f(Y) - 16.0);
            }
        FigureLuminance fl;
        CAMO_DETAIL_ASSIGN(fl, detail::assign_luminance_impl(fig_L.cview(), pf.mask.cview(), bg, lum_, quiet_));
        // Scored against the figure's own luminances l: what the pipeline makes of the figure
        // there (local labels, stretch: luminances a) against what the figure looked like.
        std::vector<float> own(fl.segmentation.size());
        for (std::size_t i = 0; i < own.size(); ++i) own[i] = fl.segmentation.segments[i].value;
        EnergyTerms e_now;
        CAMO_DETAIL_ASSIGN(e_now, detail::luminance_energy_impl(fl.graph, fl.assigned, fl.lambda));
        // immersion: the mean squared luminance error to the neighbouring background segments
        // over the background's own L* variance (0 immersed; 1 as far off as the background varies)
        double zi = 0;
        for (const ImmersionEdge& e : fl.graph.immersion) zi += e.weight;
        const double ei = zi > 0 ? e_now.immersion / zi / variance_ : 0.0;
        // standout: 1 - weighted cosine of the luminance steps across the figure's own
        // boundaries, a_i - a_j against l_i - l_j (scale-free: a stretched layout is kept
        // layout; a flattened one scores 1, an inverted one 2)
        double sab = 0, saa = 0, sbb = 0;
        for (const StandoutEdge& e : fl.graph.standout) {
            const double da = double(fl.assigned[std::size_t(e.i)]) - fl.assigned[std::size_t(e.j)];
            const double dl = double(own[std::size_t(e.i)]) - own[std::size_t(e.j)];
            sab += e.weight * da * dl;
            saa += e.weight * da * da;
            sbb += e.weight * dl * dl;
        }
        const double es = (saa > 0 && sbb > 0) ? 1.0 - sab / std::sqrt(saa * sbb) : (sbb > 0 ? 1.0 : 0.0);
        return balance_ * ei + (1.0 - balance_) * es;
    }

    /// The engine of refine(): returns its error (never raises).
    Expected<PlacementScore> refine_impl(const Placement& start, const SearchOptions& so) const {
        CAMO_DETAIL_CHECK(check_search_options(so));
        CAMO_DETAIL_CHECK(check_placement(start, "start placement"));
        if (!fits(start))
            return detail::error(Errc::out_of_bounds, "start placement (", detail::num(start.x), ", ",
                                 detail::num(start.y), ") with scale ", detail::num(start.scale),
                                 " puts the figure past the edge of the ", W_, "x", H_, " background");
        PlacementScore r;
        CAMO_DETAIL_ASSIGN(r, refine_unchecked(start, so, so.max_evaluations));
        CAMO_DETAIL_ASSIGN(r.hideability, hideability_impl(r.at));
        return r;
    }

    /// The figure placed at p (which fits) in the window around its box grown by window_margin
    /// times its diagonal plus 2 pixels (clamped to the background), in the window's coordinates.
    Expected<PlacedFigure> place_in_window(const Placement& p, double window_margin, Rect& win) const {
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(p, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        const double diag = std::sqrt((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0));
        const int m = static_cast<int>(std::ceil(window_margin * diag)) + 2;
        const int wx0 = std::max(0, static_cast<int>(std::floor(x0)) - m),
                  wy0 = std::max(0, static_cast<int>(std::floor(y0)) - m);
        const int wx1 = std::min(W_, static_cast<int>(std::ceil(x1)) + m),
                  wy1 = std::min(H_, static_cast<int>(std::ceil(y1)) + m);
        win = Rect{wx0, wy0, wx1 - wx0, wy1 - wy0};
        Placement local = p;
        local.x -= wx0;
        local.y -= wy0;
        return detail::place_figure_impl(figure_.cview(), mask_.cview(), local, win.w, win.h, "figure",
                                         opt_.context.limits);
    }

    /// PlacementScore::hideability of a placement that fits: the placed figure's box (rasterised
    /// as the pipeline does, in a window around it) on the unsmoothed L*.
    Expected<double> hideability_impl(const Placement& p) const {
        Rect win;
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, place_in_window(p, 0.0, win));
        Rect box = pf.bbox;
        box.x += win.x;
        box.y += win.y;
        return detail::hideability_at_impl(raw_L_.cview(), box, opt_.hideability);
    }

    /// The engine of global(): returns its error (never raises).
    Expected<std::vector<PlacementScore>> global_impl(const Placement& like, const SearchOptions& so) const {
        CAMO_DETAIL_CHECK(check_search_options(so));
        Placement probe = like;
        probe.x = W_ * 0.5;
        probe.y = H_ * 0.5;
        CAMO_DETAIL_CHECK(check_placement(probe, "placement"));
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(probe, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        const double bw = x1 - x0, bh = y1 - y0;
        if (bw > W_ - 2 || bh > H_ - 2)
            return detail::error(Errc::invalid_argument, "figure at scale ", detail::num(like.scale), " is ",
                                 detail::num(bw), "x", detail::num(bh), " pixels: it does not fit the ", W_, "x", H_,
                                 " background with a pixel to spare");
        detail::Progress prog(&opt_.context.progress);
        const double step = std::max(2.0, so.grid_spacing * std::max(bw, bh));
        // grid of centres where the whole box fits, centred in the free range
        const double cx0 = probe.x - x0 + 1, cx1 = W_ - 1 - (x1 - probe.x);
        const double cy0 = probe.y - y0 + 1, cy1 = H_ - 1 - (y1 - probe.y);
        const int nx = 1 + static_cast<int>(std::floor((cx1 - cx0) / step));
        const int ny = 1 + static_cast<int>(std::floor((cy1 - cy0) / step));
        const double ox = cx0 + 0.5 * ((cx1 - cx0) - (nx - 1) * step), oy = cy0 + 0.5 * ((cy1 - cy0) - (ny - 1) * step);
        // places that cannot hide the figure (hideability below Options::hideability's minimum)
        // are left out when any other place fits
        Image<float> hide;
        if (opt_.hideability.min_hideability > 0) {
            CAMO_DETAIL_ASSIGN(hide,
                               detail::hideability_map_impl(raw_L_.cview(), static_cast<int>(std::ceil(bw)),
                                                            static_cast<int>(std::ceil(bh)), opt_.hideability, quiet_));
        }
        const double box_dx = 0.5 * (x0 + x1) - probe.x, box_dy = 0.5 * (y0 + y1) - probe.y;
        std::vector<PlacementScore> samples, unhideable;
        const int n_refine = so.refine > 0 ? so.refine : so.top + so.top / 2;
        const double total_work = double(nx) * ny + double(n_refine) * so.max_evaluations / 3.0;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                CAMO_DETAIL_CHECK(prog.report("placement search", double(j * nx + i) / total_work));
                PlacementScore s;
                s.at = like;
                s.at.x = ox + i * step;
                s.at.y = oy + j * step;
                if (!fits(s.at)) continue;
                CAMO_DETAIL_ASSIGN(s.energy, energy_impl(s.at, so.window_margin));
                s.evaluations = 1;
                const int hx = std::min(W_ - 1, std::max(0, static_cast<int>(std::floor(s.at.x + box_dx))));
                const int hy = std::min(H_ - 1, std::max(0, static_cast<int>(std::floor(s.at.y + box_dy))));
                if (!hide.empty() && hide.at(hx, hy) < opt_.hideability.min_hideability)
                    unhideable.push_back(s);
                else
                    samples.push_back(s);
            }
        if (samples.empty()) samples = std::move(unhideable);  // nowhere can hide it: the best of all
        std::stable_sort(samples.begin(), samples.end(),
                         [](const PlacementScore& a, const PlacementScore& b) { return a.energy < b.energy; });
        // the best samples, at least half a figure apart
        const double sep2 = 0.25 * std::max(bw, bh) * std::max(bw, bh);
        std::vector<PlacementScore> picked;
        for (const PlacementScore& s : samples) {
            if (int(picked.size()) >= n_refine) break;
            bool near = false;
            for (const PlacementScore& q : picked)
                near = near || (s.at.x - q.at.x) * (s.at.x - q.at.x) + (s.at.y - q.at.y) * (s.at.y - q.at.y) < sep2;
            if (!near) picked.push_back(s);
        }
        const double done = double(nx) * ny;
        for (std::size_t i = 0; i < picked.size(); ++i) {
            CAMO_DETAIL_CHECK(
                prog.report("placement search", (done + double(i) * so.max_evaluations / 3.0) / total_work));
            PlacementScore r;
            CAMO_DETAIL_ASSIGN(
                r, refine_unchecked(picked[i].at, so, std::max(8, so.max_evaluations / 3), picked[i].energy));
            r.evaluations += picked[i].evaluations;
            CAMO_DETAIL_ASSIGN(r.hideability, hideability_impl(r.at));
            picked[i] = r;
        }
        std::stable_sort(picked.begin(), picked.end(),
                         [](const PlacementScore& a, const PlacementScore& b) { return a.energy < b.energy; });
        if (int(picked.size()) > so.top) picked.resize(std::size_t(so.top));
        CAMO_DETAIL_CHECK(prog.report("placement search", 1.0));
        return picked;
    }

    static Status check_search_options(const SearchOptions& so) { return check(so); }

    Expected<PlacementScore> refine_unchecked(const Placement& start, const SearchOptions& so, int budget,
                                              double start_energy = std::numeric_limits<double>::quiet_NaN()) const {
        const double diag = std::sqrt(double(W_) * W_ + double(H_) * H_);
        const double rpos = so.position_range * diag, rang = so.angle_range;
        PlacementScore best;
        best.at = start;
        if (std::isnan(start_energy)) {
            CAMO_DETAIL_ASSIGN(best.energy, energy_impl(start, so.window_margin));
            best.evaluations = 1;
        } else {
            best.energy = start_energy;
        }
        double sp = 0.5 * rpos, sa = 0.5 * rang;
        const double min_sp = 0.75, min_sa = 0.5;
        while (best.evaluations < budget && (sp >= min_sp || sa >= min_sa)) {
            bool moved = false;
            for (int d = 0; d < 6 && best.evaluations < budget; ++d) {
                const int axis = d / 2;
                const double sign = (d % 2) ? -1.0 : 1.0;
                if ((axis < 2 && sp < min_sp) || (axis == 2 && sa < min_sa)) continue;
                Placement q = best.at;
                if (axis == 0) q.x += sign * sp;
                if (axis == 1) q.y += sign * sp;
                if (axis == 2) q.angle_deg += sign * sa;
                if (std::fabs(q.x - start.x) > rpos + 1e-9 || std::fabs(q.y - start.y) > rpos + 1e-9 ||
                    std::fabs(q.angle_deg - start.angle_deg) > rang + 1e-9 || !fits(q))
                    continue;
                double e;
                CAMO_DETAIL_ASSIGN(e, energy_impl(q, so.window_margin));
                ++best.evaluations;
                if (e < best.energy) {
                    best.at = q;
                    best.energy = e;
                    moved = true;
                }
            }
            if (!moved) {
                sp *= 0.5;
                sa *= 0.5;
            }
        }
        return best;
    }

    int W_ = 0, H_ = 0;
    Image<std::uint8_t> figure_;
    Mask mask_;
    Rect mask_box_;
    Options opt_;
    Context quiet_;       // opt_.context without its progress callback (for the evaluations inside a search)
    Image<float> raw_L_;  // the background's L* before smoothing (for hideability)
    LuminanceOptions lum_;
    SegmentOptions seg_;
    Quantization quant_;
    Image<float> L_;
    double balance_ = 0.5;
    double variance_ = 1.0;  // of the background's L* (at least 1)
    detail::LinearTable lin_;
};

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_PLACEMENT_SEARCH_HPP
