// camo - Session::run()'s steps: luminance, distractors, synthesis, outline blend, difficulty loop, scores.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_SESSION_RUN_HPP
#define CAMO_DETAIL_SESSION_RUN_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/session_run.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

inline Expected<Result> Session::run() { return detail::raise(run_impl()); }

inline Expected<Result> Session::run_impl() {
    detail::Progress progress(&opt_.context.progress);
    detail::StageClock clock;
    Result res;
    Report& rep = res.report;
    const double pre_ms = start_report(rep);
    Image<float> target = Image<float>::copy_of(bg_map_.cview());
    CAMO_DETAIL_CHECK(run_luminance(progress, target, rep));
    rep.timings_ms.push_back({"luminance", clock.lap()});
    SynthesisResult sr;
    CAMO_DETAIL_CHECK(mark_keep_smooth());
    CAMO_DETAIL_ASSIGN(sr, run_synthesis(target, clock, rep));
    CAMO_DETAIL_CHECK(retry_smooth_fills(sr, target, clock, rep, progress));
    CAMO_DETAIL_CHECK(blend_smooth_figures(sr, rep, clock));
    CAMO_DETAIL_CHECK(blend_outlines(sr, rep, clock, progress));
    CAMO_DETAIL_CHECK(run_difficulty(progress, clock, sr.image, rep));
    CAMO_DETAIL_CHECK(match_bands_where_better(sr, rep, clock, progress));
    CAMO_DETAIL_CHECK(run_quality(progress, clock, sr.image, rep));

    // result
    res.image = std::move(sr.image);
    res.provenance = std::move(sr.provenance);
    res.answer_key = Image<std::uint8_t>::copy_of(answer_key_.cview());
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        FigureKey k;
        k.id = int(i + 1);
        k.bbox = placed_[i].bbox;
        k.outline = outlines_[i];
        res.figures.push_back(std::move(k));
    }
    if (opt_.stage_images) CAMO_DETAIL_CHECK(add_stage_images(target, sr, res));
    res.target_map = std::move(target);
    rep.timings_ms.push_back({"composite", clock.lap()});
    rep.total_ms = pre_ms + clock.total();
    CAMO_DETAIL_CHECK(progress.report("done", 1.0));
    first_run_ = false;
    return res;
}

inline double Session::start_report(Report& rep) const {
    rep.width = W_;
    rep.height = H_;
    rep.seed = opt_.seed;
    double pre_ms = 0;
    if (first_run_)
        for (const auto& t : prepare_ms_) {
            rep.timings_ms.push_back(t);
            pre_ms += t.second;
        }
    rep.background_segments = bg_seg_.size();
    rep.background_levels = bg_full_.quant.values;
    rep.warnings = prepare_warnings_;
    return pre_ms;
}

namespace detail {
/// The share of a figure's pixels its key features (critical mask) must reach for
/// Options::scale_synthesis to blur the map by half the cell at easy: a face's eyes, nose and
/// mouth are 11-17% of it, an animal's eyes and markings 0-5% (the gallery's figures).
constexpr double feature_rich_share = 0.08;
}  // namespace detail

/// Figure i is at easy and its key features are a large share of it (a face's eyes, nose and
/// mouth): the map at half the cell (synthesis_options) and smooth sources kept (keep_smooth).
inline bool Session::feature_rich_at_easy(std::size_t i) const {
    return figure_difficulty(specs_[i], opt_) == Difficulty::easy && feature_share_[i] >= detail::feature_rich_share;
}

/// The synthesis options of a run (the stage's, with the pipeline's seed and stage images).
inline SynthesisOptions Session::synthesis_options() const {
    SynthesisOptions syo = opt_.synthesis;
    syo.seed = opt_.seed;
    syo.stage_images = opt_.stage_images && opt_.synthesis.stage_images;
    if (opt_.scale_synthesis && syo.structure_scale == 1 && !(syo.map_sigma > 0) && !placed_.empty()) {
        // the findability cell of the smallest figure (FindabilityContext's c, before max_work)
        int c = std::numeric_limits<int>::max();
        // (a figure at easy whose key features are a large share of it, a face's eyes, nose and
        // mouth: the map at half the cell, so the layout around them stays)
        bool features = false;
        for (std::size_t i = 0; i < placed_.size(); ++i) {
            const Rect& b = placed_[i].bbox;
            c = std::min(c, std::max(1, (std::max(b.w, b.h) + opt_.findability.cells - 1) / opt_.findability.cells));
            features = features || feature_rich_at_easy(i);
        }
        const int P = syo.patch_size;
        const int side = std::min(bg_rgb_.width(), bg_rgb_.height());
        int f = std::min(4, 3 * c / P);
        while (f > 1 && side / f < 2 * P) --f;  // the coarse background holds the patches
        if (f >= 3) {  // (at f <= 2 the sample's and the bokeh's fills came out worse, see Options)
            syo.structure_scale = f;
            syo.map_sigma = features ? 0.5 * c : double(c);
        }
    }
    return syo;
}

inline SynthesisInput Session::synthesis_input(const Image<float>& target) const {
    SynthesisInput sin;
    sin.background_rgb = bg_rgb_.cview();
    sin.background_lab = bg_lab_.cview();
    sin.background_map = bg_map_.cview();
    sin.target_map = target.cview();
    sin.region = region_.cview();
    if (!detail_.empty()) sin.detail = detail_.cview();
    if (!keep_smooth_.empty()) sin.keep_smooth = keep_smooth_.cview();
    return sin;
}

/// SynthesisInput::keep_smooth of this run: the pixels of the figures at easy whose key features
/// are a large share of them (a face is found by its smooth skin and dark, flat eyes: the face
/// judge found 15 of 21 faces at easy with the smooth-source penalty on them, 18 without).
/// Empty when there are none.
inline Status Session::mark_keep_smooth() {
    std::vector<std::uint8_t> keep(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        keep[i] = feature_rich_at_easy(i);
        any = any || keep[i];
    }
    keep_smooth_ = Mask();
    if (!any) return Status();
    CAMO_DETAIL_ASSIGN(keep_smooth_, detail::create_image<std::uint8_t>(W_, H_, 1, 0, opt_.context.limits));
    for (std::size_t k = 0; k < keep_smooth_.storage().size(); ++k) {
        const std::uint8_t id = answer_key_.storage()[k];
        keep_smooth_.storage()[k] = id > 0 && keep[std::size_t(id) - 1] ? 255 : 0;
    }
    return Status();
}

/// Per figure: its place is smooth (hideability below seam_blend_below).
inline std::vector<std::uint8_t> Session::smooth_places() const {
    std::vector<std::uint8_t> smooth(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) smooth[i] = hide_[i] < opt_.seam_blend_below;
    return smooth;
}

/// 255 on the pixels of the figures with which[i] set (by the answer key), 0 elsewhere.
inline Expected<Mask> Session::figures_mask(const std::vector<std::uint8_t>& which) const {
    Mask part;
    CAMO_DETAIL_ASSIGN(part, detail::create_image<std::uint8_t>(W_, H_, 1, 0, opt_.context.limits));
    for (int y = region_box_.y; y < region_box_.bottom(); ++y)
        for (int x = region_box_.x; x < region_box_.right(); ++x) {
            const int id = answer_key_.at(x, y);
            if (id > 0 && which[std::size_t(id - 1)]) part.at(x, y) = 255;
        }
    return part;
}

/// dst takes src's values on the pixels of the figures with which[i] set (same size and channels).
template <class T>
inline void Session::take_figures(Image<T>& dst, const Image<T>& src, const std::vector<std::uint8_t>& which) const {
    for (int y = region_box_.y; y < region_box_.bottom(); ++y)
        for (int x = region_box_.x; x < region_box_.right(); ++x) {
            const int id = answer_key_.at(x, y);
            if (id > 0 && which[std::size_t(id - 1)])
                for (int c = 0; c < dst.channels(); ++c) dst.at(x, y, c) = src.at(x, y, c);
        }
}

inline Status Session::blend_smooth_figures(SynthesisResult& sr, Report& rep, detail::StageClock& clock) {
    // the seam blend, for the figures placed where the background is smooth
    const std::vector<std::uint8_t> smooth = smooth_places();
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        rep.figures[i].seam_blended = smooth[i] != 0;
        any = any || smooth[i];
    }
    if (!any) return Status();
    Mask part;
    CAMO_DETAIL_ASSIGN(part, figures_mask(smooth));
    detail::blend_seams(sr.image.view(), part.cview(), sr.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    rep.timings_ms.push_back({"seam blend", clock.lap()});
    return Status();
}

/// The worse of a figure's texture and outline against the background's own, each over its bound
/// (issue #18: 1.3 and 1.15): below 1 both are met.
inline double texture_outline_excess(double texture, double outline) { return std::max(texture / 1.3, outline / 1.15); }
inline double texture_outline_excess(const QualityScores& q) {
    return texture_outline_excess(q.texture_ratio, q.outline_ratio);
}

/// texture_outline_excess() with the texture read for its grain too: at the scales of grain (1
/// and 2 px) the figure's mean 3x3 contrast against the ring's, over the background's own (r),
/// counts as a texture ratio of max(r, 1 / r). The LBP codes of the texture measure are blind to
/// a fill with the background's patterns and less of its contrast: on the mudstone at hard a
/// grey haze over the dog's head and tail (3x3 contrast 0.77 of the background's own at 1 px)
/// scored 1.05 there. (Not the coarser scales: there the contrast is the figure's layout, which
/// at easy is meant to show.) Plus QualityScores::smooth_share: the whole figure's measures
/// average a hazy part away, and a fill whose haze the detail transfer takes out can read worse
/// to the LBP codes (the mudstone at medium, seed 1: 1.11 -> 1.27, scikit-image's LBP agreeing,
/// 0.91 -> 1.33) while the haze is what shows at first glance: a tenth of its cells smooth
/// costs 0.1. The band match chooses by this.
inline double grain_excess(const QualityScores& q) {
    double t = q.texture_ratio;
    for (const TextureScale& s : q.scales)
        if (s.block <= 2 && s.background_contrast > 0) {  // (a flat fill: contrast 0, as 1e3)
            const double r = s.contrast / s.background_contrast;
            t = std::max(t, r > 1e-3 ? std::max(r, 1.0 / r) : 1e3);
        }
    return texture_outline_excess(t, q.outline_ratio) + q.smooth_share;
}

/// A synthesis result's image as the run would finish it before the difficulty loop: the seam
/// blend for the figures on smooth places (seam_blend_below), then the outline blend.
inline Expected<Image<std::uint8_t>> Session::finished_copy(const SynthesisResult& r) const {
    Image<std::uint8_t> img;
    CAMO_DETAIL_ASSIGN(img, detail::create_image<std::uint8_t>(W_, H_, 3, 0, opt_.context.limits));
    std::copy(r.image.storage().begin(), r.image.storage().end(), img.storage().begin());
    const std::vector<std::uint8_t> smooth = smooth_places();
    if (std::find(smooth.begin(), smooth.end(), std::uint8_t(1)) != smooth.end()) {
        Mask part;
        CAMO_DETAIL_ASSIGN(part, figures_mask(smooth));
        detail::blend_seams(img.view(), part.cview(), r.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    }
    if (opt_.outline_blend > 0)
        detail::blend_outline(img.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
    return img;
}

inline Status Session::retry_smooth_fills(SynthesisResult& sr, const Image<float>& target, detail::StageClock& clock,
                                          Report& rep, detail::Progress& progress) {
    if (!(opt_.texture_retry_below > 0) || !opt_.quality_scores || opt_.synthesis.texture_weight > 0) return Status();
    // the figures whose fill is smoother than the background around them
    std::vector<std::uint8_t> smooth(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        TextureScale t;  // (the finest scale only: a whole score took 1.6 G instructions at 2048^2)
        CAMO_DETAIL_ASSIGN(t, quality_[i].try_finest_scale(sr.image.cview()));
        if (t.block == 0) continue;
        smooth[i] = t.background_contrast > 0 && t.contrast < opt_.texture_retry_below * t.background_contrast;
        any = any || smooth[i];
    }
    if (!any) {
        rep.timings_ms.push_back({"texture retry", clock.lap()});  // (the scores it took to know)
        return Status();
    }
    CAMO_DETAIL_CHECK(progress.report("texture retry", 0.0));
    Context quiet = opt_.context;  // (the database and synthesis stages have reported already)
    quiet.progress = nullptr;
    SynthesisOptions syo = synthesis_options();
    syo.texture_weight = opt_.retry_texture_weight;
    const SynthesisInput sin = synthesis_input(target);
    if (!retry_db_valid_ || !detail::check_database_fits("", retry_db_, sin, syo).ok()) {
        CAMO_DETAIL_ASSIGN(retry_db_, detail::build_patch_database_impl(sin, syo, quiet));
        retry_db_valid_ = true;
    }
    SynthesisResult again;
    CAMO_DETAIL_ASSIGN(again, detail::synthesize_impl(sin, syo, &retry_db_, quiet));
    // both compared as the run goes on with them: blended where it would blend them
    Image<std::uint8_t> a, b;
    CAMO_DETAIL_ASSIGN(a, finished_copy(sr));
    CAMO_DETAIL_ASSIGN(b, finished_copy(again));
    std::vector<std::uint8_t> take(placed_.size(), 0);
    bool taken = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!smooth[i]) continue;
        QualityScores qa, qb;
        CAMO_DETAIL_ASSIGN(qa, quality_[i].try_score(a.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        CAMO_DETAIL_ASSIGN(qb, quality_[i].try_score(b.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        take[i] = texture_outline_excess(qb) < texture_outline_excess(qa);
        rep.figures[i].texture_retried = take[i] != 0;
        taken = taken || take[i];
    }
    if (taken) {  // the retried figures' pixels, provenance and stage images from the retry
        take_figures(sr.image, again.image, take);
        take_figures(sr.provenance, again.provenance, take);
        if (!sr.scaffold.empty() && !again.scaffold.empty()) {
            take_figures(sr.scaffold, again.scaffold, take);
            take_figures(sr.seams, again.seams, take);
        }
    }
    CAMO_DETAIL_CHECK(progress.report("texture retry", 1.0));
    rep.timings_ms.push_back({"texture retry", clock.lap()});
    return Status();
}

inline Status Session::blend_outlines(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                      detail::Progress& progress) {
    // the figures the seam blend may still help: scored with and without it (seam_blend_by_score)
    bool any = false;
    for (const FigureReport& f : rep.figures) any = any || !f.seam_blended;
    const bool by_score = opt_.seam_blend_by_score && opt_.quality_scores && any;
    Image<std::uint8_t> unblended;
    if (by_score) unblended = Image<std::uint8_t>::copy_of(sr.image.cview());
    if (opt_.outline_blend > 0) {
        CAMO_DETAIL_CHECK(progress.report("blend", 0.0));
        detail::blend_outline(sr.image.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
        rep.timings_ms.push_back({"blend", clock.lap()});
    }
    if (!by_score) return Status();
    CAMO_DETAIL_CHECK(blend_where_better(sr, unblended, rep));
    rep.timings_ms.push_back({"seam blend test", clock.lap()});
    return Status();
}

inline Status Session::blend_where_better(SynthesisResult& sr, const Image<std::uint8_t>& unblended, Report& rep) {
    // the seam blend over every figure not blended yet, then the outline blend as on the result
    std::vector<std::uint8_t> trial(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) trial[i] = !rep.figures[i].seam_blended;
    Mask part;
    CAMO_DETAIL_ASSIGN(part, figures_mask(trial));
    Image<std::uint8_t> blended = Image<std::uint8_t>::copy_of(unblended.cview());
    detail::blend_seams(blended.view(), part.cview(), sr.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    if (opt_.outline_blend > 0)
        detail::blend_outline(blended.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
    // per figure: the one nearer the background's own texture and outline
    std::vector<std::uint8_t> take(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!trial[i]) continue;
        QualityScores a, b;
        CAMO_DETAIL_ASSIGN(a, quality_[i].try_score(sr.image.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        CAMO_DETAIL_ASSIGN(b, quality_[i].try_score(blended.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        take[i] = texture_outline_excess(b) < texture_outline_excess(a);
        rep.figures[i].seam_blended = take[i] != 0;
        any = any || take[i];
    }
    if (any) take_figures(sr.image, blended, take);
    return Status();
}

inline Status Session::match_bands_where_better(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                                detail::Progress& progress) {
    if (!opt_.band_match || !opt_.quality_scores) return Status();
    CAMO_DETAIL_CHECK(progress.report("band match", 0.0));
    // two candidates per figure: the band gains alone (in place, one figure after another, each
    // against the gains of those before it), and with the detail transfer
    Image<std::uint8_t> matched = Image<std::uint8_t>::copy_of(sr.image.cview());
    Image<std::uint8_t> moved;
    if (opt_.detail_transfer) moved = Image<std::uint8_t>::copy_of(sr.image.cview());
    const ConstImageView<std::uint8_t> bg = bg_rgb_.cview();
    std::vector<std::uint8_t> gained(placed_.size(), 0), transferred(placed_.size(), 0);
    ImageView<std::uint8_t> gv = matched.view(), mv = moved.view();
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        const detail::BandMatchOutcome o =
            detail::band_match_candidates(matched.cview(), bg_lab_.cview(), answer_key_.cview(), int(i + 1),
                                          placed_[i].bbox, &gv, opt_.detail_transfer ? &mv : nullptr, &bg);
        gained[i] = o.gained;
        transferred[i] = o.moved;
    }
    // per figure: the one whose texture and outline come out nearest the background's own, the
    // result as it is too (on a smooth place only the two candidates: there the finest texture
    // level reads any smooth fill as foreign against the background's own noise, which no eye
    // sees), and a figure in its difficulty's band stays in it
    std::vector<std::uint8_t> take(placed_.size(), 0);  // 0: as it is, 1: gains, 2: with the transfer
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!gained[i] && !transferred[i]) continue;
        CAMO_DETAIL_CHECK(choose_band_match(i, sr.image, gained[i] ? &matched : nullptr,
                                            transferred[i] ? &moved : nullptr, rep.figures[i], take[i]));
        rep.figures[i].band_matched = take[i] != 0;
        rep.figures[i].detail_transferred = take[i] == 2;
        any = any || take[i];
    }
    if (any) {
        std::vector<std::uint8_t> pick(placed_.size(), 0);
        for (int which = 1; which <= 2; ++which) {
            for (std::size_t i = 0; i < placed_.size(); ++i) pick[i] = take[i] == which;
            if (std::find(pick.begin(), pick.end(), std::uint8_t(1)) != pick.end())
                take_figures(sr.image, which == 1 ? matched : moved, pick);
        }
        for (std::size_t i = 0; i < placed_.size(); ++i)
            CAMO_DETAIL_CHECK(score_findability(i, sr.image, rep.figures[i]));
    }
    CAMO_DETAIL_CHECK(progress.report("band match", 1.0));
    rep.timings_ms.push_back({"band match", clock.lap()});
    return Status();
}

inline Status Session::choose_band_match(std::size_t i, const Image<std::uint8_t>& now,
                                         const Image<std::uint8_t>* gained, const Image<std::uint8_t>* moved,
                                         const FigureReport& fr, std::uint8_t& take) const {
    const bool smooth = hide_[i] < opt_.seam_blend_below;
    double best = 0;
    take = 0;
    if (!smooth) {
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(now.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        best = grain_excess(q);
    }
    const Image<std::uint8_t>* cand[2] = {gained, moved};
    for (int c = 0; c < 2; ++c) {
        if (!cand[c]) continue;
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(cand[c]->cview(), bg_rgb_.cview(), bg_lab_.cview()));
        const double e = grain_excess(q);
        const bool first_on_smooth = smooth && take == 0;  // (kept there unless the other is better)
        if (!first_on_smooth && !(e < best)) continue;
        if (fr.band_reached) {
            FigureReport trial = fr;
            CAMO_DETAIL_CHECK(score_findability(i, *cand[c], trial));
            if (!trial.band_reached) continue;
        }
        best = e;
        take = std::uint8_t(c + 1);
    }
    return Status();
}

inline Status Session::run_luminance(detail::Progress& progress, Image<float>& target, Report& rep) {
    // luminance optimisation per figure
    // (solved in place: the swap reads only the prepared graph and overwrites its own results)
    std::vector<FigureLuminance>& lum = prepared_;
    for (std::size_t i = 0; i < lum.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("luminance", double(i) / double(lum.size())));
        const PresetChoice choice = choose_preset(specs_[i], opt_);
        const LuminanceOptions lo = detail::luminance_options(choice, opt_);
        CAMO_DETAIL_CHECK(detail::solve_luminance_impl(lum[i], lo, opt_.context));
        const FigureLuminance& fl = lum[i];
        const PlacedFigure& pf = placed_[i];
        for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
            for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
                const std::int32_t id = fl.segmentation.labels.at(x, y);
                if (id >= 0 && pf.mask.at(x, y)) target.at(x, y) = fl.assigned[std::size_t(id)];
            }
        // distracting segments: background segments under the figure pasted onto its map (the
        // seed depends on the scene's seed and the figure only, so easy's are a subset of
        // medium's, medium's of hard's)
        DistractorOptions d = opt_.distractors;
        d.ratio = choice.distractor_ratio;
        d.seed = opt_.seed * 0x9E3779B97F4A7C15ull + std::uint64_t(i) + 1;
        // automatic key features, for a figure meant to be found at once: no distractor reaches
        // them at all (a crack across the eyes cuts a face apart even if the eyes are left);
        // harder levels keep only the features' own pixels clear
        if (critical_auto_[i] && choice.preset.rank > 0) d.skip_segments_touching_critical = true;
        DistractorPlan plan;
        CAMO_DETAIL_ASSIGN(plan, detail::plan_distractors_impl(bg_full_, pf.mask.cview(), critical_[i].cview(), d));
        std::size_t changed = 0;
        CAMO_DETAIL_ASSIGN(changed, detail::apply_distractors_impl(plan, bg_full_, target.view()));
        rep.figures.push_back(figure_report(i, choice, plan, changed));
    }
    if (opt_.map_clue)
        for (std::size_t i = 0; i < lum.size(); ++i) {
            if (find_[i].empty()) continue;
            const PresetChoice choice = choose_preset(specs_[i], opt_);
            if (choice.closed_loop) CAMO_DETAIL_CHECK(map_clue(i, choice, target));
        }
    return Status();
}

inline FigureReport Session::figure_report(std::size_t i, const PresetChoice& choice, const DistractorPlan& plan,
                                           std::size_t changed) const {
    const FigureLuminance& fl = prepared_[i];
    const PlacedFigure& pf = placed_[i];
    FigureReport fr;
    fr.name = specs_[i].name;
    fr.bbox = pf.bbox;
    fr.placement = specs_[i].at;
    fr.distractor_candidates = plan.candidates.size();
    fr.distractors_chosen = plan.chosen.size();
    fr.distractor_pixels = changed;
    fr.critical_pixels = critical_count_[i];
    fr.critical_auto = critical_auto_[i] != 0;
    fr.hideability = hide_[i];
    fr.warped = warp_[i].first;
    fr.crossing_before = warp_[i].second.first;
    fr.crossing_after = warp_[i].second.second;
    fr.difficulty = choice.name;
    fr.lambda = fl.lambda;
    fr.balance = choice.balanced ? choice.balance : -1.0;
    fr.distractor_ratio = choice.distractor_ratio;
    fr.figure_segments = fl.segmentation.size();
    fr.background_segments = fl.background_segments_used;
    fr.immersion_edges = fl.graph.immersion.size();
    fr.standout_edges = fl.graph.standout.size();
    fr.energy_original = fl.energy_original;
    fr.energy_initial = fl.energy_initial;
    fr.energy_final = fl.energy_final;
    fr.swap_sweeps = fl.labeling.sweeps;
    fr.swap_moves = fl.labeling.moves_accepted;
    return fr;
}

inline Expected<SynthesisResult> Session::run_synthesis(const Image<float>& target, detail::StageClock& clock,
                                                        Report& rep) {
    const SynthesisOptions syo = synthesis_options();
    const SynthesisInput sin = synthesis_input(target);
    // (a face at easy blurs the map by half as much: its database does not fit the other levels)
    if (!db_valid_ || !detail::check_database_fits("", db_, sin, syo).ok()) {
        CAMO_DETAIL_ASSIGN(db_, detail::build_patch_database_impl(sin, syo, opt_.context));
        db_valid_ = true;
        rep.timings_ms.push_back({"database", clock.lap()});
    }
    if (syo.structure_scale > 1 && !detail_.empty() && !detail_db_valid_) {
        Context quiet = opt_.context;  // (the database stages have reported already)
        quiet.progress = nullptr;
        CAMO_DETAIL_ASSIGN(detail_db_, detail::build_patch_database_impl(sin, detail::detail_options(syo), quiet));
        detail_db_valid_ = true;
        rep.timings_ms.push_back({"detail database", clock.lap()});
    }
    SynthesisResult sr;
    CAMO_DETAIL_ASSIGN(sr,
                       detail::synthesize_impl(sin, syo, &db_, opt_.context, detail_db_valid_ ? &detail_db_ : nullptr));
    rep.timings_ms.push_back({"synthesis", clock.lap()});
    rep.database_rows = sr.database_rows;
    rep.clusters = sr.clusters;
    rep.mean_match_distance = sr.mean_match_distance;
    rep.scaffold_patches = sr.scaffold_patches;
    rep.interior_patches = sr.interior_patches;
    rep.coherent_patches = sr.coherent_patches;
    rep.structure_scale = syo.structure_scale;
    rep.map_sigma = syo.map_sigma;
    return sr;
}

inline Status Session::run_difficulty(detail::Progress& progress, detail::StageClock& clock, Image<std::uint8_t>& img,
                                      Report& rep) {
    // difficulty as a target: each figure's clue amplitude (closed loop) or the given one. After
    // the outline blend: the clue is zero on the outline, so the blended seam stays as it is.
    bool any_find = false;
    for (const FindabilityContext& fc : find_) any_find = any_find || !fc.empty();
    if (!any_find) return Status();
    CAMO_DETAIL_CHECK(progress.report("findability", 0.0));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (find_[i].empty()) continue;
        CAMO_DETAIL_CHECK(choose_clue(i, choose_preset(specs_[i], opt_), img, rep.figures[i], rep.warnings));
    }
    rep.timings_ms.push_back({"difficulty loop", clock.lap()});
    for (std::size_t i = 0; i < placed_.size(); ++i) CAMO_DETAIL_CHECK(score_findability(i, img, rep.figures[i]));
    rep.timings_ms.push_back({"findability", clock.lap()});
    return Status();
}

/// A figure's findability in `img`, and whether it is in its difficulty's band (closed loop).
inline Status Session::score_findability(std::size_t i, const Image<std::uint8_t>& img, FigureReport& fr) const {
    if (find_[i].empty()) return Status();
    CAMO_DETAIL_ASSIGN(fr.findability, find_[i].score_rgb_impl(img.cview(), region_box_));
    fr.has_findability = true;
    if (fr.closed_loop) {
        const Findability& f = fr.findability;
        fr.band_reached = f.normalised >= fr.band_low && f.normalised <= fr.band_high &&
                          !(fr.band_rank > 0 && f.rank > 1) && !(fr.band_rank < 0 && f.rank == 1);
    }
    return Status();
}

inline Status Session::run_quality(detail::Progress& progress, detail::StageClock& clock,
                                   const Image<std::uint8_t>& img, Report& rep) {
    // quality scores per figure
    if (!opt_.quality_scores) return Status();
    CAMO_DETAIL_CHECK(progress.report("quality", 0.0));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        // (reads only its crop; the pixels the synthesis left as they were take the background's Lab)
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(img.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        rep.figures[i].has_quality = true;
        rep.figures[i].quality = q;
    }
    if (opt_.layout_texture_scores) CAMO_DETAIL_CHECK(score_layout_texture(img, rep));
    rep.timings_ms.push_back({"quality", clock.lap()});
    return Status();
}

/// Per figure with a clue layout and a background to compare with: the texture its layout alone
/// costs at the layout amplitude `img` has (FigureReport::layout_texture_ratio), and the part
/// the fill adds beyond it (fill_texture_ratio). The reference is the background with the
/// figure's smoothed layout added by the clue's own shading (ClueLayout::apply, its range and
/// chroma slopes), amplitude(img) - amplitude(background) in L*: one copy of the background,
/// each figure's box written and put back.
inline Status Session::score_layout_texture(const Image<std::uint8_t>& img, Report& rep) {
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        FigureReport& fr = rep.figures[i];
        if (!fr.has_quality || clue(i).empty() || !quality_[i].has_background()) continue;
        if (layout_scratch_.empty()) layout_scratch_ = Image<std::uint8_t>::copy_of(bg_rgb_.cview());
        CAMO_DETAIL_ASSIGN(fr.layout_texture_ratio,
                           detail::layout_texture_ratio(quality_[i], layout_ref(i), bg_rgb_.cview(), bg_lab_.cview(),
                                                        img.cview(), layout_scratch_));
        fr.fill_texture_ratio = fr.quality.texture_ratio / std::max(1.0, fr.layout_texture_ratio);
    }
    return Status();
}

/// Runs the whole pipeline. Errors as everywhere (camo::Error, or the Status in no-exceptions
/// mode); a cancelled run returns Errc::cancelled and no partial result.
inline Expected<Result> camouflage(const Scene& scene, const Options& opt) {
    Session s;
    CAMO_TRY_ASSIGN(s, Session::create(scene, opt));
    return s.run();
}

/// camouflage() that never throws: errors come back in the Expected in both modes.
inline Expected<Result> try_camouflage(const Scene& scene, const Options& opt) {
#if !CAMO_NOEXCEPTION
    try {
        return camouflage(scene, opt);
    } catch (const Error& e) {
        return e.status();
    }
#else
    return camouflage(scene, opt);
#endif
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_SESSION_RUN_HPP
