// camo - camouflage_baseline(): a scene made by one of the paper's Figure 3 baselines.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_BASELINE_PIPELINE_HPP
#define CAMO_DETAIL_BASELINE_PIPELINE_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/baseline_pipeline.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {
/// The engine of camouflage_baseline(): returns its error (never raises).
inline Expected<Result> camouflage_baseline_impl(const Scene& scene, Baseline method, const Options& opt) {
    CAMO_DETAIL_CHECK(validate(scene, opt));
    detail::Progress progress(&opt.context.progress);
    detail::StageClock clock;
    const int W = scene.background.width(), H = scene.background.height();
    const ConstImageView<std::uint8_t> bg = scene.background.cview();
    Result res;
    CAMO_DETAIL_ASSIGN(res.image, detail::create_image<std::uint8_t>(W, H, 3, 0, opt.context.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) res.image.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);
    // the background alone, for the scores' own values
    const Image<std::uint8_t> bg_rgb =
        opt.quality_scores ? Image<std::uint8_t>::copy_of(res.image.cview()) : Image<std::uint8_t>();
    CAMO_DETAIL_ASSIGN(res.answer_key, detail::create_image<std::uint8_t>(W, H, 1, 0, opt.context.limits));
    res.report.width = W;
    res.report.height = H;
    res.report.seed = opt.seed;
    std::vector<PlacedFigure> placed;
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        CAMO_DETAIL_CHECK(progress.report(baseline_name(method), double(i) / double(scene.figures.size())));
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, detail::place_figure_impl(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(),
                                                         opt.context.limits));
        CAMO_DETAIL_CHECK(detail::mark_figure(res.answer_key, pf, i, scene));
        Image<std::uint8_t> out;
        CAMO_DETAIL_ASSIGN(out, detail::run_baseline_impl(method, res.image.cview(), pf.rgb.cview(), pf.mask.cview(),
                                                          opt.seed + i, opt.context));
        res.image = std::move(out);
        FigureKey k;
        k.id = int(i + 1);
        k.bbox = pf.bbox;
        k.outline = trace_outline(pf.mask.cview(), 1.0);
        res.figures.push_back(std::move(k));
        FigureReport fr;
        fr.name = name;
        fr.bbox = pf.bbox;
        fr.difficulty = baseline_name(method);
        fr.placement = f.at;
        res.report.figures.push_back(fr);
        placed.push_back(std::move(pf));
    }
    res.report.timings_ms.push_back({baseline_name(method), clock.lap()});
    if (opt.quality_scores) {
        for (std::size_t i = 0; i < placed.size(); ++i) {
            Image<float> L;
            CAMO_DETAIL_ASSIGN(L, detail::to_luminance_impl(placed[i].rgb.cview(), opt.context));
            QualityContext qc;
            CAMO_DETAIL_ASSIGN(qc,
                               QualityContext::try_create(placed[i].mask.cview(), L.cview(), opt.quality, opt.context));
            CAMO_DETAIL_CHECK(qc.try_set_background(bg_rgb.cview()));
            QualityScores q;
            CAMO_DETAIL_ASSIGN(q, qc.try_score(res.image.cview()));
            res.report.figures[i].has_quality = true;
            res.report.figures[i].quality = q;
        }
        res.report.timings_ms.push_back({"quality", clock.lap()});
    }
    res.report.total_ms = clock.total();
    CAMO_DETAIL_CHECK(progress.report("done", 1.0));
    return res;
}
}  // namespace detail

/// The scene made by one of the paper's Figure 3 baselines instead of camo (figures one after
/// another, each into the result of the previous): the image, the answer key, the figure keys and
/// a report with the quality scores, for comparison with camouflage().
inline Expected<Result> camouflage_baseline(const Scene& scene, Baseline method, const Options& opt) {
    return detail::raise(detail::camouflage_baseline_impl(scene, method, opt));
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_BASELINE_PIPELINE_HPP
