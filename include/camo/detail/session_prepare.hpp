// camo - Session::create()'s steps: colour, placement, segmentation, background warp, the figures' graphs.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_SESSION_PREPARE_HPP
#define CAMO_DETAIL_SESSION_PREPARE_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/session_prepare.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

inline LuminanceOptions luminance_options(const PresetChoice& c, const Options& o) {
    LuminanceOptions lo;
    lo.lambda = c.balanced ? c.balance : c.lambda;
    lo.balanced = c.balanced;
    lo.local_area = o.local_area;
    lo.stretch = o.stretch;
    lo.local_labels = o.local_labels;
    lo.graph.k = o.k;
    lo.segmentation = o.figure_segmentation;
    lo.segmentation.levels = o.levels;
    return lo;
}

inline std::string figure_name(const FigureSpec& f, std::size_t i) {
    return f.name.empty() ? detail::cat("figure ", i + 1) : f.name;
}
/// Writes figure i (1-based value i + 1) into the answer key; an already marked pixel is an
/// overlap error naming both figures.
inline Status mark_figure(Mask& key, const PlacedFigure& pf, std::size_t i, const Scene& scene) {
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
            if (!pf.mask.at(x, y)) continue;
            if (const int other = key.at(x, y))
                return error(Errc::overlap, figure_name(scene.figures[i], i), " overlaps ",
                             figure_name(scene.figures[std::size_t(other - 1)], std::size_t(other - 1)),
                             " (first shared pixel at ", x, ", ", y, "): figures must not cover the same pixels");
            key.at(x, y) = static_cast<std::uint8_t>(i + 1);
        }
    return Status();
}

}  // namespace detail

inline Status Session::prepare() {
    detail::Progress progress(&opt_.context.progress);
    detail::StageClock clock;
    W_ = scene_->background.width();
    H_ = scene_->background.height();
    CAMO_DETAIL_CHECK(prepare_colour(progress, clock));
    CAMO_DETAIL_CHECK(prepare_placement(progress, clock));
    SegmentOptions so = opt_.segmentation;
    so.levels = opt_.levels;
    CAMO_DETAIL_CHECK(prepare_segmentation(progress, clock, so));
    CAMO_DETAIL_CHECK(prepare_figures(progress, clock));
    bg_L_ = Image<float>();  // not needed by the runs
    for (PlacedFigure& pf : placed_) pf.rgb = Image<std::uint8_t>();
    scene_ = nullptr;
    return Status();
}

inline Status Session::prepare_colour(detail::Progress& progress, detail::StageClock& clock) {
    const int W = W_, H = H_;
    const ConstImageView<std::uint8_t> bg = scene_->background.cview();
    // (validate() checked W x H against opt_.context.limits; every image of that size below is allocated
    // with them, not with the default Limits)
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_ASSIGN(bg_rgb_, detail::create_image<std::uint8_t>(W, H, 3, 0, lim));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) bg_rgb_.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);

    // colour
    CAMO_DETAIL_CHECK(progress.report("colour", 0.0));
    CAMO_DETAIL_ASSIGN(bg_lab_, detail::to_lab_impl(bg_rgb_.cview(), opt_.context));
    CAMO_DETAIL_ASSIGN(bg_L_, detail::create_image<float>(W, H, 1, 0.0f, lim));
    for (std::size_t i = 0; i < bg_L_.storage().size(); ++i) bg_L_.storage()[i] = bg_lab_.storage()[3 * i];
    prepare_ms_.push_back({"colour", clock.lap()});
    return Status();
}

inline Status Session::prepare_placement(detail::Progress& progress, detail::StageClock& clock) {
    const Scene& scene = *scene_;
    const int W = W_, H = H_;
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_CHECK(progress.report("placement", 0.0));
    CAMO_DETAIL_ASSIGN(region_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    CAMO_DETAIL_ASSIGN(answer_key_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf,
                           detail::place_figure_impl(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(), lim));
        CAMO_DETAIL_CHECK(detail::mark_figure(answer_key_, pf, i, scene));
        Mask crit;
        if (!f.critical.empty()) {
            // the critical mask resampled like the figure's colours, thresholded at half
            Mask fm;
            if (f.mask.empty()) {
                CAMO_DETAIL_ASSIGN(fm, detail::binarize_impl(f.image.cview(), f.image.channels() - 1, 128, lim));
            } else {
                fm = Image<std::uint8_t>::copy_of(f.mask.cview());
            }
            PlacedFigure pc;
            CAMO_DETAIL_ASSIGN(
                pc, detail::place_figure_impl(f.critical.cview(), fm.cview(), f.at, W, H, name.c_str(), lim));
            CAMO_DETAIL_ASSIGN(crit, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) crit.at(x, y) = (pf.mask.at(x, y) && pc.rgb.at(x, y, 0) >= 128) ? 255 : 0;
        }
        critical_.push_back(std::move(crit));
        placed_.push_back(std::move(pf));
        FigureSpec settings;
        settings.at = f.at;
        settings.has_difficulty = f.has_difficulty;
        settings.difficulty = f.difficulty;
        settings.lambda = f.lambda;
        settings.name = name;
        specs_.push_back(std::move(settings));
    }
    for (std::size_t k = 0; k < region_.storage().size(); ++k)
        region_.storage()[k] = answer_key_.storage()[k] ? 255 : 0;
    region_box_ = mask_bbox(region_.cview());
    for (const PlacedFigure& pf : placed_) outlines_.push_back(trace_outline(pf.mask.cview(), 1.0));
    prepare_ms_.push_back({"placement", clock.lap()});
    return Status();
}

inline Status Session::prepare_segmentation(detail::Progress& progress, detail::StageClock& clock,
                                            const SegmentOptions& so) {
    // segmentation: the whole background (for the patch database), then cropped by the figures
    const int W = W_, H = H_;
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_CHECK(progress.report("segmentation", 0.0));
    CAMO_DETAIL_ASSIGN(bg_full_,
                       detail::segment_impl(bg_L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt_.context));
    warp_.assign(placed_.size(), {false, {0.0, 0.0}});
    if (opt_.warp_background) CAMO_DETAIL_CHECK(prepare_warp(progress, clock, so));
    Mask outside;
    CAMO_DETAIL_ASSIGN(outside, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < outside.storage().size(); ++i) outside.storage()[i] = region_.storage()[i] ? 0 : 255;
    CAMO_DETAIL_ASSIGN(bg_seg_,
                       detail::segment_impl(bg_L_.cview(), outside.cview(), so, &bg_full_.quant, opt_.context));
    CAMO_DETAIL_ASSIGN(bg_map_, detail::create_image<float>(W, H, 1, 0.0f, lim));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t id = bg_full_.labels.at(x, y);
            bg_map_.at(x, y) = id >= 0 ? bg_full_.segments[std::size_t(id)].value : bg_L_.at(x, y);
        }
    prepare_ms_.push_back({"segmentation", clock.lap()});
    return Status();
}

inline Status Session::prepare_warp(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so) {
    // background contours the figures protrude across bend around them (paper Figure 9)
    bool any = false;
    std::vector<std::pair<Vec2, Vec2>> handles;
    const BackgroundWarpOptions& wo = opt_.warp;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("background warp", double(i) / double(placed_.size())));
        BackgroundWarp bw;
        CAMO_DETAIL_ASSIGN(
            bw, detail::warp_background_impl(bg_rgb_.cview(), bg_full_, placed_[i].mask.cview(), wo, opt_.context));
        warp_[i] = {!bw.window.empty(), {bw.crossing_before, bw.crossing_after}};
        if (bw.window.empty()) continue;
        any = true;
        for (std::size_t h = 0; h < bw.moved; ++h) handles.push_back({bw.from[h], bw.to[h]});
        bg_rgb_ = std::move(bw.warped);
        CAMO_DETAIL_ASSIGN(bg_lab_, detail::to_lab_impl(bg_rgb_.cview(), opt_.context));
        for (std::size_t k = 0; k < bg_L_.storage().size(); ++k) bg_L_.storage()[k] = bg_lab_.storage()[3 * k];
        CAMO_DETAIL_ASSIGN(
            bg_full_, detail::segment_impl(bg_L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt_.context));
    }
    if (any && opt_.stage_images) {
        warp_stage_ = Image<std::uint8_t>::copy_of(bg_rgb_.cview());
        for (const auto& h : handles) {
            detail::draw_line(warp_stage_.view(), h.first.x, h.first.y, h.second.x, h.second.y, 1.0, Rgb{255, 60, 60});
            detail::fill_disc(warp_stage_.view(), h.second.x, h.second.y, 1.5, Rgb{255, 220, 0});
        }
    }
    prepare_ms_.push_back({"background warp", clock.lap()});
    return Status();
}

inline Status Session::prepare_figures(detail::Progress& progress, detail::StageClock& clock) {
    // the figures' segmentations and luminance graphs (independent of lambda)
    critical_auto_.assign(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("graph", double(i) / double(placed_.size())));
        LuminanceOptions lo = detail::luminance_options(choose_preset(specs_[i], opt_), opt_);
        Image<float> fig_L;
        CAMO_DETAIL_ASSIGN(fig_L, detail::to_luminance_impl(placed_[i].rgb.cview(), opt_.context));
        FigureLuminance fl;
        const ConstImageView<float> bg_L = bg_L_.cview();
        CAMO_DETAIL_ASSIGN(fl, detail::prepare_luminance_impl(fig_L.cview(), placed_[i].mask.cview(), bg_seg_, lo,
                                                              opt_.context, opt_.textured_labels ? &bg_L : nullptr));
        if (opt_.quality_scores) {
            // what the scores need of the figure's mask and own L* (the context keeps only its crop)
            QualityContext ctx;
            CAMO_DETAIL_ASSIGN(
                ctx, QualityContext::try_create(placed_[i].mask.cview(), fig_L.cview(), opt_.quality, opt_.context));
            CAMO_DETAIL_CHECK(ctx.try_set_background(bg_rgb_.cview()));  // its own numbers, for the ratios
            quality_.push_back(std::move(ctx));
        }
        if (critical_[i].empty() && opt_.auto_critical) {
            critical_[i] = detail::auto_critical(fl, placed_[i].mask);
            critical_auto_[i] = 1;
        }
        find_.emplace_back();
        clue_.emplace_back();
        layout_ref_.emplace_back();
        cells_box_.emplace_back();
        cells_L_.emplace_back();
        if (opt_.findability_scores) CAMO_DETAIL_CHECK(prepare_findability(i, fig_L));
        {
            // can the background hide it here at all? (its texture at the figure's feature scale)
            double hv = 0;
            CAMO_DETAIL_ASSIGN(hv, detail::hideability_at_impl(bg_L_.cview(), placed_[i].bbox, opt_.hideability));
            hide_.push_back(hv);
            if (hv < opt_.hideability.min_hideability)
                prepare_warnings_.push_back(
                    specs_[i].name + " sits where the background cannot hide it (hideability " + detail::num(hv) +
                    " < " + detail::num(opt_.hideability.min_hideability) +
                    ": too little texture at the figure's scale of " +
                    detail::num(detail::hideability_scale(placed_[i].bbox.w, placed_[i].bbox.h, opt_.hideability)) +
                    " px); its shape or the fill's joins will show: choose a busier place (camo search)");
        }
        if (fl.low_contrast)
            prepare_warnings_.push_back(
                specs_[i].name + " has low luminance contrast (" + detail::num(fl.contrast) +
                " L* between its 5th and 95th percentiles): it may end up either fully hidden or "
                "plainly visible (the paper's stated limitation)");
        critical_count_.push_back(critical_[i].empty() ? 0 : count_nonzero(critical_[i].cview()));
        feature_share_.push_back(double(critical_count_.back()) /
                                 double(std::max<std::size_t>(1, count_nonzero(placed_[i].mask.cview()))));
        prepared_.push_back(std::move(fl));
        if (!critical_[i].empty()) {  // (the synthesis keeps them at full resolution)
            const int W = bg_rgb_.width(), H = bg_rgb_.height();
            const Limits& lim = opt_.context.limits;
            if (detail_.empty()) {
                CAMO_DETAIL_ASSIGN(detail_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
            }
            const Rect& b = placed_[i].bbox;  // (a critical mask lies in its figure)
            for (int y = b.y; y < b.bottom(); ++y)
                for (int x = b.x; x < b.right(); ++x)
                    if (critical_[i].at(x, y)) detail_.at(x, y) = 255;
        }
    }
    prepare_ms_.push_back({"graph", clock.lap()});
    return Status();
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_SESSION_PREPARE_HPP
