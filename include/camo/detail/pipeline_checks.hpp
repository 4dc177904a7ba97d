// camo - validate(): every check of a scene and its options, and the memory estimate.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_PIPELINE_CHECKS_HPP
#define CAMO_DETAIL_PIPELINE_CHECKS_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/pipeline_checks.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

inline double estimate_peak_bytes(const Scene& scene, const Options& opt) {
    const double px = double(scene.background.width()) * double(scene.background.height());
    const double P = double(opt.synthesis.patch_size);
    const double rows = double(opt.synthesis.max_database_rows);
    const double database = rows * (P * P * 4.0) * 4.0 * 3.0;  // rows, their projections, k-means
    double figures = 0;
    for (const FigureSpec& f : scene.figures)
        figures += 12.0 * px + 16.0 * double(f.image.width()) * double(f.image.height());
    double trials = 0;
    const bool retry = opt.quality_scores && opt.texture_retry_below > 0 && !(opt.synthesis.texture_weight > 0);
    if (retry) trials += database + 13.0 * px;                              // the retry's database and second result
    if (opt.quality_scores && opt.seam_blend_by_score) trials += 7.0 * px;  // the trial blend's copies
    // the smooth-source penalty's window spreads and wanted spreads (4 bytes a pixel each), the
    // spreads' two summed-area tables of doubles (16) and the keep_smooth mask (1)
    if (opt.synthesis.smooth_penalty > 0 && opt.synthesis.smooth_below > 0 && !(opt.synthesis.texture_weight > 0))
        trials += 25.0 * px;
    if (opt.quality_scores && opt.band_match) {
        // the trial copy (two with the detail transfer), and the band match's 8 grids of doubles
        // on the crop of the largest figure (its box at any angle within its scaled diagonal, and
        // the margin; 15 with the transfer's shares, local gains and window sums)
        double crop = 0;
        for (const FigureSpec& f : scene.figures) {
            const double d = std::hypot(double(f.image.width()), double(f.image.height())) * std::fabs(f.at.scale) +
                             2.0 * detail::BandMatch::kMargin;
            crop = std::max(crop, std::min(px, d * d));
        }
        trials += opt.detail_transfer ? 6.0 * px + 120.0 * crop : 3.0 * px + 64.0 * crop;
    }
    if (opt.findability_scores) {
        // per figure and clue layout (two with Options::sharp_easy_clue) 17 bytes a box pixel,
        // and with the layout texture its shading's copy and weights (25), beside the reference
        // image
        const bool layout = opt.quality_scores && opt.layout_texture_scores;
        const double clues = opt.sharp_easy_clue ? 2.0 : 1.0;
        if (layout) trials += 3.0 * px;
        for (const FigureSpec& f : scene.figures) {
            const double d = std::hypot(double(f.image.width()), double(f.image.height())) * std::fabs(f.at.scale);
            const double box = std::min(px, d * d);
            figures += clues * 17.0 * box;
            if (layout) trials += clues * 25.0 * box;
        }
    }
    if (opt.scale_synthesis || opt.synthesis.structure_scale > 1 || opt.synthesis.map_sigma > 0) {
        // the coarse images (24 bytes a coarse pixel at f >= 2), the blurred and upsampled maps,
        // the full-resolution detail database and the blur's double planes
        trials += 6.0 * px + 8.0 * px + database + 16.0 * px;
    }
    return 100.0 * px + figures + database + trials + 24.0 * 1024 * 1024;
}

namespace detail {
inline bool valid_difficulty(Difficulty d) {
    return d == Difficulty::easy || d == Difficulty::medium || d == Difficulty::hard;
}

/// validate(): the synthesis options (those its stages check only after the work before them).
inline Status check_pipeline_synthesis(const Scene& scene, const Options& opt) {
    CAMO_DETAIL_CHECK(check(opt.synthesis, "synthesis"));
    const int P = opt.synthesis.patch_size;
    if (P > scene.background.width() || P > scene.background.height())
        return detail::error(Errc::invalid_argument, "synthesis.patch_size = ", P, " is larger than the ",
                             scene.background.width(), "x", scene.background.height(), " background");
    return Status();
}

/// A stage option the pipeline sets from an Options member of its own: left at its default it
/// takes that member's value; set to that same value it is kept; anything else is refused
/// (nothing the caller sets is silently replaced).
template <class T>
Status check_not_overridden(const char* field, const T& value, const T& default_value, const char* member,
                            const T& member_value) {
    if (value == default_value || value == member_value) return Status();
    return error(Errc::invalid_argument, field, " = ", value, " is not allowed: the pipeline sets it from ", member,
                 " = ", member_value, "; set ", member, " instead (or leave ", field, " at its default ", default_value,
                 ")");
}

/// validate(): the stage options the pipeline sets from its own members (check_not_overridden).
inline Status check_pipeline_overrides(const Options& opt) {
    const SegmentOptions seg;
    CAMO_DETAIL_CHECK(
        check_not_overridden("segmentation.levels", opt.segmentation.levels, seg.levels, "levels", opt.levels));
    CAMO_DETAIL_CHECK(check_not_overridden("figure_segmentation.levels", opt.figure_segmentation.levels, seg.levels,
                                           "levels", opt.levels));
    const SynthesisOptions syn;
    CAMO_DETAIL_CHECK(check_not_overridden("synthesis.seed", opt.synthesis.seed, syn.seed, "seed", opt.seed));
    const DistractorOptions dis;
    if (opt.distractors.ratio != dis.ratio)
        return error(Errc::invalid_argument, "distractors.ratio = ", num(opt.distractors.ratio),
                     " is not allowed: the pipeline sets each figure's share from the difficulty preset or from "
                     "distractor_ratio; set distractor_ratio instead (or leave distractors.ratio at its default ",
                     num(dis.ratio), ")");
    if (opt.distractors.seed != dis.seed)
        return error(Errc::invalid_argument, "distractors.seed = ", opt.distractors.seed,
                     " is not allowed: the pipeline derives each figure's distractor seed from seed; set seed "
                     "instead (or leave distractors.seed at its default ",
                     dis.seed, ")");
    return Status();
}

/// validate(): the segmentations' and later stages' options, prefixed with their Options member.
inline Status check_pipeline_stages(const Options& opt) {
    CAMO_DETAIL_CHECK(check_pipeline_overrides(opt));
    // the segmentations' options (their `levels` is Options::levels, checked below)
    CAMO_DETAIL_CHECK(check(opt.segmentation, "segmentation"));
    CAMO_DETAIL_CHECK(check(opt.figure_segmentation, "figure_segmentation"));
    // the later stages' own option checks, prefixed with the Options member they come from
    DistractorOptions d = opt.distractors;
    d.ratio = 0;  // (replaced per figure: Options::distractor_ratio or the difficulty's)
    CAMO_DETAIL_CHECK(check(d, "distractors"));
    if (opt.warp_background) CAMO_DETAIL_CHECK(check(opt.warp, "warp"));
    if (opt.quality_scores) CAMO_DETAIL_CHECK(check(opt.quality, "quality"));
    CAMO_DETAIL_CHECK(check(opt.hideability, "hideability"));
    CAMO_DETAIL_CHECK(detail::check_range("seam_blend_below", opt.seam_blend_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("texture_retry_below", opt.texture_retry_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("retry_texture_weight", opt.retry_texture_weight, 0.0, 1e3));
    if (opt.texture_retry_below > 0 && !(opt.retry_texture_weight > 0))
        return detail::error(
            Errc::invalid_argument, "retry_texture_weight = ", detail::num(opt.retry_texture_weight),
            " is not allowed with texture_retry_below = ", detail::num(opt.texture_retry_below),
            ": the retry keeps the texture energy, so it must be > 0 (or set texture_retry_below = 0)");
    return Status();
}

/// validate(): figure i of the scene.
inline Status check_pipeline_figure(const FigureSpec& f, std::size_t i, const Options& opt) {
    const std::string name = f.name.empty() ? detail::cat("figure ", i + 1) : f.name;
    CAMO_DETAIL_CHECK(detail::check_view(name.c_str(), f.image.cview()));
    CAMO_DETAIL_CHECK(
        detail::check_dims(name.c_str(), f.image.width(), f.image.height(), 4, sizeof(float), opt.context.limits));
    CAMO_DETAIL_CHECK(check_placement(f.at, name.c_str()));
    if (!std::isnan(f.lambda)) CAMO_DETAIL_CHECK(detail::check_range((name + " lambda").c_str(), f.lambda, 0.0, 1.0));
    if (f.has_difficulty && !detail::valid_difficulty(f.difficulty))
        return detail::error(Errc::invalid_argument, name, " difficulty = ", static_cast<int>(f.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    if (!f.critical.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view((name + "'s critical mask").c_str(), f.critical.cview()));
        CAMO_DETAIL_CHECK(
            detail::check_same_size(name.c_str(), f.image.cview(), "its critical mask", f.critical.cview()));
    }
    // the mask (or the alpha channel place_figure binarizes at 128) has a pixel inside
    std::size_t inside = 0;
    if (!f.mask.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view((name + "'s mask").c_str(), f.mask.cview(), 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size(name.c_str(), f.image.cview(), "its mask", f.mask.cview()));
        inside = count_nonzero(f.mask.cview());
    } else {
        const int c = f.image.channels();
        if (c != 2 && c != 4)
            return detail::error(Errc::invalid_argument, name, " has ", c,
                                 " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
        for (int y = 0; y < f.image.height() && inside == 0; ++y)
            for (int x = 0; x < f.image.width(); ++x)
                if (f.image.at(x, y, c - 1) >= 128) {
                    ++inside;
                    break;
                }
    }
    if (inside == 0) return detail::error(Errc::empty_input, name, "'s mask has no pixel inside: nothing to hide");
    return Status();
}
}  // namespace detail

inline Status validate(const Scene& scene, const Options& opt) {
    CAMO_DETAIL_CHECK(detail::check_view("background", scene.background.cview(), (1u << 1) | (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_dims("background", scene.background.width(), scene.background.height(), 4,
                                         sizeof(float), opt.context.limits));
    if (scene.figures.empty())
        return detail::error(Errc::empty_input, "scene has no figure: add one with Scene::add_figure");
    if (!detail::valid_difficulty(opt.difficulty))
        return detail::error(Errc::invalid_argument, "difficulty = ", static_cast<int>(opt.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    CAMO_DETAIL_CHECK(detail::check_pipeline_synthesis(scene, opt));
    CAMO_DETAIL_CHECK(detail::check_pipeline_stages(opt));
    {
        const double need = estimate_peak_bytes(scene, opt);
        if (need > double(opt.context.limits.max_memory_bytes))
            return detail::error(Errc::limit_exceeded, "the ", scene.background.width(), "x", scene.background.height(),
                                 " background with ", scene.figures.size(), " figure(s) needs about ",
                                 detail::num(need / 1048576.0), " MB at its peak; the limit is ",
                                 detail::num(double(opt.context.limits.max_memory_bytes) / 1048576.0),
                                 " MB (Limits::max_memory_bytes)");
    }
    if (!std::isnan(opt.lambda)) CAMO_DETAIL_CHECK(detail::check_range("lambda", opt.lambda, 0.0, 1.0));
    if (!std::isnan(opt.distractor_ratio))
        CAMO_DETAIL_CHECK(detail::check_range("distractor_ratio", opt.distractor_ratio, 0.0, 1.0));
    if (!std::isnan(opt.balance)) CAMO_DETAIL_CHECK(detail::check_range("balance", opt.balance, 0.0, 1.0));
    if (!std::isnan(opt.findability_target))
        CAMO_DETAIL_CHECK(detail::check_range("findability_target", opt.findability_target, -1.0, 2.0));
    if (!std::isnan(opt.clue)) CAMO_DETAIL_CHECK(detail::check_range("clue", opt.clue, 0.0, 100.0));
    if (opt.max_tries < 1 || opt.max_tries > 32)
        return detail::error(Errc::invalid_argument, "max_tries = ", opt.max_tries,
                             " is not allowed: must be in [1, 32]");
    CAMO_DETAIL_CHECK(check(opt.findability, "findability"));
    if (opt.levels < 2 || opt.levels > 64)
        return detail::error(Errc::invalid_argument, "levels = ", opt.levels, " is not allowed: must be in [2, 64]");
    if (opt.k < 1) return detail::error(Errc::invalid_argument, "k = ", opt.k, " is not allowed: must be at least 1");
    if (opt.poisson_solver != PoissonSolver::ssor && opt.poisson_solver != PoissonSolver::multigrid)
        return detail::error(Errc::invalid_argument, "poisson_solver = ", static_cast<int>(opt.poisson_solver),
                             " is not allowed: must be PoissonSolver::ssor or PoissonSolver::multigrid");
    if (opt.outline_blend < 0 || opt.outline_blend > 64)
        return detail::error(Errc::invalid_argument, "outline_blend = ", opt.outline_blend,
                             " is not allowed: must be in [0, 64] pixels");
    if (scene.figures.size() > 255)
        return detail::error(Errc::invalid_argument, "scene has ", scene.figures.size(),
                             " figures: at most 255 fit the 8-bit answer key");
    for (std::size_t i = 0; i < scene.figures.size(); ++i)
        CAMO_DETAIL_CHECK(detail::check_pipeline_figure(scene.figures[i], i, opt));
    return Status();
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_PIPELINE_CHECKS_HPP
