// camo - the closed loop of difficulty as a target: the findability context, the map clue and the pixel clue.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_DIFFICULTY_LOOP_HPP
#define CAMO_DETAIL_DIFFICULTY_LOOP_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/difficulty_loop.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

inline Status Session::prepare_findability(std::size_t i, const Image<float>& fig_L) {
    const PlacedFigure& pf = placed_[i];
    FindabilityContext ctx;
    CAMO_DETAIL_ASSIGN(ctx,
                       FindabilityContext::create_impl(pf.mask.cview(), fig_L.cview(), opt_.findability, opt_.context));
    if (ctx.flat()) {
        prepare_warnings_.push_back(specs_[i].name +
                                    " has no findability score: its L* is flat at the figure's scale (" +
                                    detail::num(ctx.cell()) + " px cells), there is no layout to find or to keep");
        return Status();
    }
    CAMO_DETAIL_CHECK(ctx.set_base_impl(bg_L_.cview()));
    // the two ends: the background alone, and the figure pasted into it (in place, then undone)
    Findability none, pasted;
    CAMO_DETAIL_ASSIGN(none, ctx.score_impl(bg_L_.cview()));
    std::vector<float> keep;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) {
                keep.push_back(bg_L_.at(x, y));
                bg_L_.at(x, y) = fig_L.at(x, y);
            }
    Expected<Findability> top = ctx.score_impl(bg_L_.cview());  // (returns its error: bg_L_ is restored below)
    std::size_t k = 0;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) bg_L_.at(x, y) = keep[k++];
    if (!top.ok()) return top.status();
    pasted = top.value();
    ctx.calibrate(none.prominence, pasted.prominence);
    if (!(pasted.prominence - none.prominence > 0.5))
        prepare_warnings_.push_back(specs_[i].name +
                                    ": its luminance layout hardly stands out even pasted as is (prominence " +
                                    detail::num(pasted.prominence) + " against " + detail::num(none.prominence) +
                                    " for the background alone): the findability scale is unreliable for it");
    // the clue at the findability cell, and at half of it tapering over one cell
    // (Options::sharp_easy_clue; not below detail::sharp_clue_min_sigma)
    std::array<ClueLayout, 2> cl;
    const double c = double(ctx.cell());
    CAMO_DETAIL_ASSIGN(cl[0], ClueLayout::create(pf.mask.cview(), fig_L.cview(), c, 2.0 * c));
    if (opt_.sharp_easy_clue && 0.5 * c >= detail::sharp_clue_min_sigma) {
        CAMO_DETAIL_ASSIGN(cl[1], ClueLayout::create(pf.mask.cview(), fig_L.cview(), 0.5 * c, c));
    }
    {
        // the clue stays within the background's own L* around the figure (2nd..98th percentile
        // of the pixels outside it within a quarter of its size): no foreign black or white
        const int m = std::max(4, std::max(pf.bbox.w, pf.bbox.h) / 4);
        const int x0 = std::max(0, pf.bbox.x - m), y0 = std::max(0, pf.bbox.y - m);
        const int x1 = std::min(W_, pf.bbox.right() + m), y1 = std::min(H_, pf.bbox.bottom() + m);
        std::vector<std::size_t> hist(1001, 0);
        std::size_t n = 0;
        double sl = 0, sll = 0, sa = 0, sla = 0, sb = 0, slb = 0;  // least squares of a*, b* on L*
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                if (region_.at(x, y)) continue;
                const double v = std::min(100.0, std::max(0.0, double(bg_L_.at(x, y))));
                ++hist[std::size_t(v * 10.0 + 0.5)];
                ++n;
                const float* lab = bg_lab_.px(x, y);
                sl += lab[0];
                sll += double(lab[0]) * lab[0];
                sa += lab[1];
                sla += double(lab[0]) * lab[1];
                sb += lab[2];
                slb += double(lab[0]) * lab[2];
            }
        const double N = double(n), var = N > 1 ? sll - sl * sl / N : 0.0;
        if (var > 1e-6 * N)
            for (ClueLayout& one : cl) one.set_chroma_slopes((sla - sl * sa / N) / var, (slb - sl * sb / N) / var);
        if (n > 0) {
            std::size_t acc = 0;
            int p2 = -1, p98 = -1;
            for (int b = 0; b <= 1000; ++b) {
                acc += hist[std::size_t(b)];
                if (p2 < 0 && double(acc) >= 0.02 * double(n)) p2 = b;
                if (p98 < 0 && double(acc) >= 0.98 * double(n)) p98 = b;
            }
            for (ClueLayout& one : cl) one.set_range(p2 / 10.0, p98 / 10.0);
        }
    }
    if (!critical_[i].empty())
        for (ClueLayout& one : cl) one.set_features(critical_[i].cview());
    cells_box_[i] = ctx.cells_box(cl[0].box());  // (both clues have the figure's box)
    {
        const Rect& P = cells_box_[i];
        cells_L_[i].resize(std::size_t(P.w) * std::size_t(P.h));
        for (int y = 0; y < P.h; ++y)
            for (int x = 0; x < P.w; ++x)
                cells_L_[i][std::size_t(y) * std::size_t(P.w) + std::size_t(x)] = bg_L_.at(P.x + x, P.y + y);
    }
    find_[i] = std::move(ctx);
    clue_[i] = std::move(cl);
    if (opt_.layout_texture_scores)
        for (std::size_t s = 0; s < 2; ++s)
            if (!clue_[i][s].empty()) layout_ref_[i][s] = detail::layout_reference(clue_[i][s], bg_rgb_.cview());
    return Status();
}

inline std::size_t Session::clue_kind(std::size_t i) const {
    const bool easy = figure_difficulty(specs_[i], opt_) == Difficulty::easy;
    return !clue_[i][1].empty() && easy && !(hide_[i] < opt_.seam_blend_below) ? 1 : 0;
}

inline Status Session::map_clue(std::size_t i, const PresetChoice& choice, Image<float>& target) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue(i);
    const DifficultyPreset& p = choice.preset;
    const Rect& P = cells_box_[i];
    const std::vector<float>& levels = bg_full_.quant.values;
    if (levels.empty() || P.empty()) return Status();
    // predicted L* of a pixel: the background's, moved by the change of its map level
    auto level_of = [&](double v) {
        float best = levels[0];
        for (float l : levels)
            if (std::fabs(double(l) - v) < std::fabs(double(best) - v)) best = l;
        return best;
    };
    std::vector<double> sums0;
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb_impl(bg_rgb_.cview(), Rect{}));  // the background's own cells
    std::vector<double> sums;
    auto predict = [&](double delta) -> Expected<double> {
        sums = sums0;
        fc.replace_sums(
            sums,
            [&](int x, int y) {
                const double L = cells_L_[i][std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)];
                if (!placed_[i].mask.at(x, y)) return L;
                const double t = target.at(x, y), moved = level_of(t + cl.offset(x, y, delta));
                return L + (moved - double(bg_map_.at(x, y)));
            },
            P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums_impl(sums));
        return f.normalised;
    };
    // regula falsi on the predicted findability over delta in [-own, 3 own + 10]
    const double own = cl.own_amplitude();
    double lo = -own, hi = 3.0 * own + 10.0, flo = 0, fhi = 0, f0 = 0;
    CAMO_DETAIL_ASSIGN(f0, predict(0.0));
    // a figure meant to be found at once keeps the layout its map already has: taken out of the
    // map it also loses its rank (the mudstone's dog: 0.61 at rank 433 after synthesis), and the
    // pixel clue then puts back more than was taken out
    if (p.rank > 0 && f0 >= p.target) return Status();
    double best = 0.0;
    if (std::fabs(f0 - p.target) > 0.05) {
        if (f0 < p.target) {
            lo = 0.0;
            flo = f0;
            CAMO_DETAIL_ASSIGN(fhi, predict(hi));
        } else {
            hi = 0.0;
            fhi = f0;
            CAMO_DETAIL_ASSIGN(flo, predict(lo));
        }
        best = f0 < p.target ? hi : lo;
        if ((flo - p.target) * (fhi - p.target) <= 0) {
            for (int k = 0; k < 6; ++k) {
                double d = 0.5 * (lo + hi);
                if (fhi - flo > 1e-6) d = lo + (p.target - flo) / (fhi - flo) * (hi - lo);
                d = std::min(hi - 0.1 * (hi - lo), std::max(lo + 0.1 * (hi - lo), d));
                double fd = 0;
                CAMO_DETAIL_ASSIGN(fd, predict(d));
                best = d;
                if (std::fabs(fd - p.target) <= 0.05) break;
                if (fd < p.target)
                    lo = d, flo = fd;
                else
                    hi = d, fhi = fd;
            }
        }
    }
    if (best == 0.0) return Status();
    const PlacedFigure& pf = placed_[i];
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) target.at(x, y) = level_of(double(target.at(x, y)) + cl.offset(x, y, best));
    return Status();
}

inline std::string Session::clue_warning(std::size_t i, const PresetChoice& choice, double a, const Findability& f,
                                         int need) const {
    const DifficultyPreset& p = choice.preset;
    const char* why =
        need > 0 ? "even at the largest clue amplitude the background around it varies as much at the figure's "
                   "scale as the figure's own layout: try another place (camo search) or a larger figure"
                 : "even with its layout taken out, the background at that place already carries it: try another "
                   "place or a harder figure";
    return detail::cat(specs_[i].name, ": ", choice.name, " wants a normalised findability in [",
                       detail::num(p.band_low), ", ", detail::num(p.band_high), "]",
                       p.rank > 0 ? " at rank 1" : (p.rank < 0 ? " below rank 1" : ""), "; reached ",
                       detail::num(f.normalised), " at rank ", f.rank, " (clue ", detail::num(a), " L*): ", why);
}

inline Status Session::choose_clue(std::size_t i, const PresetChoice& choice, Image<std::uint8_t>& img,
                                   FigureReport& fr, std::vector<std::string>& warnings) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue(i);
    const DifficultyPreset& p = choice.preset;
    const ClueLayout::Measure ms = cl.measure(img.cview());
    const double beta = ms.amplitude;
    fr.clue_before = fr.clue_after = beta;
    fr.clue_sigma = cl.sigma();
    fr.closed_loop = choice.closed_loop;
    if (!choice.closed_loop) {
        if (std::isfinite(opt_.clue)) {
            cl.apply(img.cview(), img.view(), opt_.clue - beta, &ms);
            fr.clue_after = opt_.clue;
        }
        return Status();
    }
    fr.band_low = p.band_low;
    fr.band_target = p.target;
    fr.band_high = p.band_high;
    fr.band_rank = p.rank;
    struct Try {
        double a;
        Findability f;
        int need;  // +1: findable too little, -1: too much, 0: in the band
    };
    auto need = [&](const Findability& f) {
        if (f.normalised < p.band_low || (p.rank > 0 && f.rank > 1)) return 1;
        if (f.normalised > p.band_high || (p.rank < 0 && f.rank == 1)) return -1;
        return 0;
    };
    // each try changes only the L* of the cells around the figure: their pixels' L* are
    // converted once, the try shifts them (ClueLayout::shifted) and scores the grid
    std::vector<double> sums0;
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb_impl(img.cview(), region_box_));
    const Rect P = fc.cells_box(cl.box());
    std::vector<double> Lp(std::size_t(P.w) * std::size_t(P.h));
    for (int y = 0; y < P.h; ++y)
        for (int x = 0; x < P.w; ++x) {
            const std::uint8_t* q = img.px(P.x + x, P.y + y);
            float lab[3];
            srgb8_to_lab(q[0], q[1], q[2], lab);
            Lp[std::size_t(y) * std::size_t(P.w) + std::size_t(x)] = lab[0];
        }
    int tries = 0;
    std::vector<double> sums;
    auto eval = [&](double a) -> Expected<Try> {
        sums = sums0;
        const double delta = a - beta;
        fc.replace_sums(
            sums,
            [&](int x, int y) {
                return cl.shifted(x, y, Lp[std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)], delta, &ms);
            },
            P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums_impl(sums));
        ++tries;
        return Try{a, f, need(f)};
    };
    // the direction of the next try: +1 more clue, -1 less, 0 done. The search does not stop at
    // the first try inside the band but goes on to within clue_tolerance of the target: any clue
    // beyond what the band needs shows at first glance (an easy figure accepted at 0.78 instead of
    // 0.64 cost the gallery 3% immersion)
    auto dir = [&](const Try& x) {
        if (x.need != 0) return x.need;
        if (std::fabs(x.f.normalised - p.target) <= detail::clue_tolerance) return 0;
        return x.f.normalised < p.target ? 1 : -1;
    };
    std::vector<Try> seen;
    Try t;
    CAMO_DETAIL_ASSIGN(t, eval(beta));
    seen.push_back(t);
    const double a_max = std::max(beta, 2.5 * cl.own_amplitude() + 10.0);
    if (dir(t) != 0 && tries < opt_.max_tries) {
        Try lo = t, hi = t;
        bool bracketed = true;
        if (dir(t) > 0) {
            CAMO_DETAIL_ASSIGN(hi, eval(a_max));
            seen.push_back(hi);
            bracketed = dir(hi) <= 0;
        } else {
            // below the synthesis' own amplitude, down to an inverted layout of half the figure's
            // (a small negative amplitude is noise, not a visible negative)
            CAMO_DETAIL_ASSIGN(lo, eval(std::min(0.0, beta) - 0.5 * cl.own_amplitude()));
            seen.push_back(lo);
            bracketed = dir(lo) >= 0;
        }
        t = seen.back();
        while (bracketed && dir(t) != 0 && tries < opt_.max_tries) {
            // regula falsi on the normalised findability, kept off the bracket's ends
            const double span = hi.a - lo.a, df = hi.f.normalised - lo.f.normalised;
            double a = lo.a + 0.5 * span;
            if (df > 1e-6) a = lo.a + (p.target - lo.f.normalised) / df * span;
            a = std::min(hi.a - 0.1 * span, std::max(lo.a + 0.1 * span, a));
            CAMO_DETAIL_ASSIGN(t, eval(a));
            seen.push_back(t);
            if (dir(t) > 0) lo = t;
            if (dir(t) < 0) hi = t;
        }
        if (dir(t) != 0) {
            // the closest try: in the right rank first, then in the band, then nearest the target
            auto cost = [&](const Try& x) {
                const bool rank_ok = !((p.rank > 0 && x.f.rank > 1) || (p.rank < 0 && x.f.rank == 1));
                return (rank_ok ? 0.0 : 10.0) + (x.need != 0 ? 1.0 : 0.0) + std::fabs(x.f.normalised - p.target);
            };
            t = seen.front();
            for (const Try& x : seen)
                if (cost(x) < cost(t)) t = x;
        }
    }
    fr.findability_tries = tries;
    cl.apply(img.cview(), img.view(), t.a - beta, &ms);
    fr.clue_after = t.a;
    if (t.need != 0) warnings.push_back(clue_warning(i, choice, t.a, t.f, t.need));
    return Status();
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_DIFFICULTY_LOOP_HPP
