// camo - the report as JSON (Report::to_json).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_REPORT_JSON_HPP
#define CAMO_DETAIL_REPORT_JSON_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/report_json.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {
/// A figure's difficulty loop, as a "difficulty_loop" object.
inline void write_difficulty_loop(detail::JsonWriter& j, const FigureReport& f) {
    j.key("difficulty_loop").begin_object().kv("closed", f.closed_loop);
    if (f.closed_loop)
        j.kv("band_low", f.band_low)
            .kv("target", f.band_target)
            .kv("band_high", f.band_high)
            .kv("rank", f.band_rank)
            .kv("reached", f.band_reached)
            .kv("tries", f.findability_tries);
    j.kv("clue_before", f.clue_before).kv("clue_after", f.clue_after).kv("clue_sigma", f.clue_sigma).end_object();
}

/// The texture scales of a quality report, as a "scales" array.
inline void write_scales(detail::JsonWriter& j, const std::vector<TextureScale>& scales) {
    j.key("scales").begin_array();
    for (const TextureScale& t : scales)
        j.begin_object()
            .kv("block", t.block)
            .kv("ratio", t.ratio)
            .kv("contrast", t.contrast)
            .kv("background_contrast", t.background_contrast)
            .end_object();
    j.end_array();
}
}  // namespace detail

inline std::string Report::to_json() const {
    detail::JsonWriter j;
    j.begin_object();
    j.key("library")
        .begin_object()
        .kv("name", "camo")
        .kv("version", detail::cat(CAMO_VERSION_MAJOR, ".", CAMO_VERSION_MINOR, ".", CAMO_VERSION_PATCH))
        .end_object();
    j.key("image").begin_object().kv("width", width).kv("height", height).end_object();
    j.key("seed").integer(seed);
    j.key("timings_ms").begin_object();
    j.kv("total", total_ms);
    for (const auto& t : timings_ms) j.kv(t.first, t.second);
    j.end_object();
    j.key("background").begin_object().kv("segments", background_segments);
    j.key("levels").numbers(background_levels);
    j.end_object();
    j.key("synthesis").begin_object().kv("database_rows", database_rows).kv("clusters", clusters);
    j.kv("mean_match_distance", mean_match_distance).kv("scaffold_patches", scaffold_patches);
    j.kv("interior_patches", interior_patches).kv("coherent_patches", coherent_patches);
    j.kv("structure_scale", structure_scale).kv("map_sigma", map_sigma).end_object();
    j.key("figures").begin_array();
    for (const FigureReport& f : figures) {
        j.begin_object();
        j.kv("name", f.name);
        j.key("bbox").numbers(std::vector<int>{f.bbox.x, f.bbox.y, f.bbox.w, f.bbox.h});
        j.kv("difficulty", f.difficulty).kv("lambda", f.lambda);
        if (f.balance >= 0) j.kv("balance", f.balance);
        j.kv("distractor_ratio", f.distractor_ratio);
        j.kv("figure_segments", f.figure_segments).kv("background_segments", f.background_segments);
        j.kv("immersion_edges", f.immersion_edges).kv("standout_edges", f.standout_edges);
        auto energy = [&](const char* k, const EnergyTerms& e) {
            j.key(k)
                .begin_object()
                .kv("immersion", e.immersion)
                .kv("standout", e.standout)
                .kv("total", e.total)
                .end_object();
        };
        energy("energy_original", f.energy_original);
        energy("energy_initial", f.energy_initial);
        energy("energy_final", f.energy_final);
        j.kv("swap_sweeps", f.swap_sweeps).kv("swap_moves", f.swap_moves);
        j.key("placement")
            .begin_object()
            .kv("x", f.placement.x)
            .kv("y", f.placement.y)
            .kv("angle", f.placement.angle_deg)
            .kv("scale", f.placement.scale)
            .end_object();
        j.key("distractors")
            .begin_object()
            .kv("candidates", f.distractor_candidates)
            .kv("chosen", f.distractors_chosen)
            .kv("pixels", f.distractor_pixels)
            .end_object();
        j.key("background_warp")
            .begin_object()
            .kv("warped", f.warped)
            .kv("crossing_before", f.crossing_before)
            .kv("crossing_after", f.crossing_after)
            .end_object();
        if (f.has_quality) {
            const QualityScores& q = f.quality;
            j.key("quality")
                .begin_object()
                .kv("immersion", q.immersion)
                .kv("outline", q.outline)
                .kv("recognisability", q.recognisability)
                .kv("multiscale_immersion", q.multiscale_immersion)
                .kv("texture_ratio", q.texture_ratio)
                .kv("outline_ratio", q.outline_ratio)
                .kv("smooth_share", q.smooth_share)
                .kv("busy_share", q.busy_share);
            detail::write_scales(j, q.scales);
            j.end_object();
            j.kv("layout_texture_ratio", f.layout_texture_ratio);
            j.kv("fill_texture_ratio", f.fill_texture_ratio);
        }
        j.kv("hideability", f.hideability);
        j.kv("seam_blended", f.seam_blended);
        j.kv("texture_retried", f.texture_retried);
        j.kv("band_matched", f.band_matched);
        j.kv("detail_transferred", f.detail_transferred);
        j.key("critical").begin_object().kv("pixels", f.critical_pixels).kv("automatic", f.critical_auto).end_object();
        if (f.has_findability) {
            const Findability& q = f.findability;
            j.key("findability")
                .begin_object()
                .kv("normalised", q.normalised)
                .kv("rank", q.rank)
                .kv("places", q.places)
                .kv("prominence", q.prominence)
                .kv("response", q.response)
                .kv("best_elsewhere", q.best_elsewhere)
                .kv("none", q.none)
                .kv("pasted", q.pasted)
                .kv("cell", q.cell)
                .end_object();
            write_difficulty_loop(j, f);
        }
        j.end_object();
    }
    j.end_array();
    j.key("warnings").begin_array();
    for (const std::string& w : warnings) j.value(w);
    j.end_array();
    j.end_object();
    return j.str() + "\n";
}

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_REPORT_JSON_HPP
