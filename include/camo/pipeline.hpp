// camo - the whole pipeline: camo::camouflage(scene, options).
// SPDX-License-Identifier: MIT
//
// background, figures + placements
//   -> colour (CIELab) -> placement -> segmentation (background cropped by the figures)
//   -> per figure: luminance graph + alpha-beta swap (luminance.hpp)
//   -> synthesis of all figures at once (synthesis.hpp) -> composite, answer key, report
#ifndef CAMO_PIPELINE_HPP
#define CAMO_PIPELINE_HPP

#include "bgwarp.hpp"
#include "baselines.hpp"
#include "color.hpp"
#include "distractors.hpp"
#include "draw.hpp"
#include "findability.hpp"
#include "json.hpp"
#include "luminance.hpp"
#include "outline.hpp"
#include "parallel.hpp"
#include "progress.hpp"
#include "quality.hpp"
#include "segment.hpp"
#include "synthesis.hpp"
#include "transform.hpp"

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#ifndef CAMO_NO_CLOCK
#include <chrono>
#endif

CAMO_NAMESPACE_BEGIN

/// How hard the figures are to find.
enum class Difficulty { easy, medium, hard };

inline const char* difficulty_name(Difficulty d) {
    switch (d) {
        case Difficulty::easy: return "easy";
        case Difficulty::medium: return "medium";
        case Difficulty::hard: return "hard";
    }
    return "medium";
}

/// What a difficulty means. The balance t (share of immersion in equation (3), see README) and
/// the share of distracting segments give the texture its character; the findability band is the
/// target: the pipeline measures the normalised findability (findability.hpp) of each figure and
/// turns its clue amplitude (ClueLayout) until the score lands in the band, within 0.04 of the
/// target (detail::clue_tolerance) where the tries allow (closed loop, see
/// Options::closed_loop). `rank` 1: the figure must be the best response in the image; -1: it
/// must not be; 0: either.
struct DifficultyPreset {
    double balance;           ///< t of LuminanceOptions::balanced: share of immersion in [0, 1]
    double distractor_ratio;  ///< share of the candidate distracting segments pasted
    double band_low, target, band_high;  ///< normalised findability band and the value aimed at
    int rank;
};
inline DifficultyPreset difficulty_preset(Difficulty d) {
    switch (d) {
        case Difficulty::easy: return {0.2, 0.5, 0.6, 0.64, 1.0, 1};
        case Difficulty::medium: return {0.5, 0.8, 0.26, 0.36, 0.48, 0};
        case Difficulty::hard: return {0.8, 1.0, 0.08, 0.12, 0.19, -1};
    }
    return {0.5, 0.8, 0.26, 0.36, 0.48, 0};
}

namespace detail {
/// The closed loop stops within this distance of the band's target (normalised findability).
inline constexpr double clue_tolerance = 0.04;
}  // namespace detail

/// A figure to hide.
struct FigureSpec {
    Image<std::uint8_t> image;     ///< 1..4 channels
    Mask mask;                     ///< empty: the image's alpha channel (2 or 4 channels) is the mask
    Mask critical;                 ///< optional, figure frame: never covered by distractors
    Placement at;                  ///< centre in background pixels, angle, scale
    bool has_difficulty = false;   ///< true: `difficulty` overrides Options::difficulty
    Difficulty difficulty = Difficulty::medium;
    double lambda = std::nan("");  ///< finite: overrides the difficulty's lambda
    std::string name;              ///< used in messages and the report
};

/// A background and the figures to hide in it.
struct Scene {
    Image<std::uint8_t> background;  ///< 1, 3 or 4 channels (alpha ignored)
    std::vector<FigureSpec> figures;

    Scene() = default;
    explicit Scene(const ConstImageView<std::uint8_t>& bg) : background(Image<std::uint8_t>::copy_of(bg)) {}
    /// Adds a figure (copied) and returns it for further settings.
    FigureSpec& add_figure(const ConstImageView<std::uint8_t>& image, const Placement& at,
                           const ConstImageView<std::uint8_t>& mask = {}) {
        FigureSpec f;
        f.image = Image<std::uint8_t>::copy_of(image);
        if (!mask.empty()) f.mask = Image<std::uint8_t>::copy_of(mask);
        f.at = at;
        f.name = "figure " + detail::num(double(figures.size() + 1));
        figures.push_back(std::move(f));
        return figures.back();
    }
};

/// Figures are segmented more coarsely than backgrounds: their own fine texture is what the
/// synthesis replaces, only the rough luminance layout is the clue (paper section 4).
inline SegmentOptions default_figure_segmentation() {
    SegmentOptions s;
    s.smooth_sigma = 2.0;
    s.min_segment_fraction = 0.01;
    s.min_segment_pixels = 24;
    return s;
}

struct Options {
    Difficulty difficulty = Difficulty::medium;
    double lambda = std::nan("");            ///< finite: overrides the preset of every figure
    double distractor_ratio = std::nan("");  ///< finite: overrides the preset share of distractors
    double balance = std::nan("");           ///< finite: overrides the preset balance t (share of immersion, [0, 1])
    /// Difficulty as a target: each figure's clue amplitude is chosen so that its normalised
    /// findability lands in the difficulty's band (DifficultyPreset). Off, with an explicit
    /// lambda, balance, distractor share or clue, or with findability_scores off (the loop needs
    /// the score), the pipeline is the paper's open loop.
    bool closed_loop = true;
    double findability_target = std::nan("");  ///< finite: aim at this normalised findability (band +-0.05, any rank)
    double clue = std::nan("");              ///< finite: the clue amplitude in L* (open loop; ClueLayout)
    int max_tries = 8;                       ///< findability evaluations per figure in the closed loop, in [1, 32]
    /// Distractors keep off the figure's distinguishing features: its small segments of the
    /// highest contrast to their neighbours (eyes, nose and mouth on a face). A figure's own
    /// critical mask replaces this.
    bool auto_critical = true;
    /// The closed loop puts the clue into the luminance map before synthesis too (levels of the
    /// background, predicted findability), so the texture follows the clue's luminance; the pixel
    /// clue after synthesis then only closes the rest.
    bool map_clue = true;
    bool findability_scores = true;          ///< score every figure's findability (FigureReport::findability)
    FindabilityOptions findability;
    std::uint64_t seed = 1;
    int levels = 5;                          ///< quantization levels of L*
    int k = 6;                               ///< immersion edges per figure segment
    bool local_area = true;                  ///< local segment areas in w_I (LuminanceOptions::local_area)
    bool stretch = true;                     ///< figure levels at the background's contrast (LuminanceOptions::stretch)
    bool local_labels = true;                ///< only luminances found around the figure (LuminanceOptions::local_labels)
    SegmentOptions segmentation;             ///< background segmentation (its `levels` is replaced by `levels`)
    SegmentOptions figure_segmentation = default_figure_segmentation();  ///< figure segmentation (same)
    SynthesisOptions synthesis;              ///< (its seed and progress are replaced)
    DistractorOptions distractors;           ///< (its ratio and seed are replaced per figure)
    bool warp_background = false;            ///< MLS-warp background contours the figures protrude across
    BackgroundWarpOptions warp;
    /// Gradient-domain outline blend: within this many pixels inside each figure's outline the
    /// synthesised texture gets the harmonic offset that meets the background across the outline
    /// (Perez et al. 2003 with zero guidance on the offset: the texture itself is kept), so the
    /// outline leaves no luminance step. 0 = off (then every figure pixel is a background pixel's
    /// bytes exactly, see Result::provenance).
    int outline_blend = 6;
    bool quality_scores = true;              ///< score every figure (FigureReport::quality)
    QualityOptions quality;
    bool stage_images = false;               ///< fill Result::stages
    /// Size limits: validate() checks the scene against them once, and every stage the pipeline
    /// runs gets them (they replace the `limits` of segmentation, figure_segmentation, warp and
    /// quality), so a raised limit holds end to end.
    Limits limits;
    ProgressFn progress;                     ///< (stage, fraction); return false to cancel
    /// Optional parallel-for hook (parallel.hpp): your job system runs the heavy stages' chunks
    /// (colour conversion, segmentation smoothing, patch database, k-means, quality scores).
    /// The result is byte-identical with and without it. Replaces the stages' own `parallel`.
    ParallelFor parallel;
};

/// The lambda and distractor share a figure gets (its own settings, else the options').
struct PresetChoice {
    std::string name;
    bool balanced = true;  ///< presets give a balance t; a user lambda is the paper's own
    double balance = 0.5;
    double lambda = 0;
    double distractor_ratio = 0;
    DifficultyPreset preset{};
    bool closed_loop = false;  ///< the clue amplitude is chosen by the findability loop
};
inline PresetChoice choose_preset(const FigureSpec& f, const Options& o) {
    const Difficulty d = f.has_difficulty ? f.difficulty : o.difficulty;
    const DifficultyPreset p = difficulty_preset(d);
    PresetChoice c;
    c.name = difficulty_name(d);
    c.balance = std::isfinite(o.balance) ? o.balance : p.balance;
    if (std::isfinite(f.lambda)) {
        c.lambda = f.lambda;
        c.balanced = false;
        c.name = "custom";
    } else if (!f.has_difficulty && std::isfinite(o.lambda)) {
        c.lambda = o.lambda;
        c.balanced = false;
        c.name = "custom";
    }
    c.distractor_ratio = std::isfinite(o.distractor_ratio) ? o.distractor_ratio : p.distractor_ratio;
    c.preset = p;
    if (std::isfinite(o.findability_target)) {
        c.preset.target = o.findability_target;
        c.preset.band_low = o.findability_target - 0.05;
        c.preset.band_high = o.findability_target + 0.05;
        c.preset.rank = 0;
    }
    c.closed_loop = o.closed_loop && c.balanced && !std::isfinite(o.balance) && !std::isfinite(o.distractor_ratio) &&
                    !std::isfinite(o.clue) && o.findability_scores;
    return c;
}

/// Per-figure numbers of the report.
struct FigureReport {
    std::string name;
    Rect bbox;
    std::string difficulty;
    double lambda = 0;        ///< equation (3)'s lambda as used
    double balance = -1;      ///< the preset's balance t (-1: the user gave lambda)
    double distractor_ratio = 0;
    std::size_t figure_segments = 0;
    std::size_t background_segments = 0;  ///< background segments reached by its immersion edges
    std::size_t immersion_edges = 0, standout_edges = 0;
    EnergyTerms energy_original;  ///< at the figure's own luminances (l' = l^F)
    EnergyTerms energy_initial;   ///< at the swap's start
    EnergyTerms energy_final;     ///< after the swap
    int swap_sweeps = 0;
    int swap_moves = 0;
    Placement placement;                  ///< as used (after any refinement by the caller)
    std::size_t distractor_candidates = 0, distractors_chosen = 0, distractor_pixels = 0;
    bool warped = false;                  ///< the background was warped around this figure
    double crossing_before = 0, crossing_after = 0;  ///< outline_crossing_share (with warp_background)
    bool has_quality = false;
    QualityScores quality;
    std::size_t critical_pixels = 0;      ///< pixels kept clear of distractors
    bool critical_auto = false;           ///< they were chosen automatically (Options::auto_critical)
    bool has_findability = false;
    Findability findability;              ///< of the final image (findability.hpp)
    bool closed_loop = false;             ///< the clue amplitude was chosen by the findability loop
    double band_low = 0, band_target = 0, band_high = 0;  ///< the difficulty's band (closed loop)
    int band_rank = 0;
    bool band_reached = false;            ///< the final findability lies in the band (closed loop)
    double clue_before = 0, clue_after = 0;  ///< the layout amplitude (L*) synthesis gave and the one chosen
    int findability_tries = 0;            ///< findability evaluations made
};

struct Report {
    int width = 0, height = 0;
    std::uint64_t seed = 0;
    std::vector<std::pair<std::string, double>> timings_ms;  ///< per stage, in order
    double total_ms = 0;
    std::size_t background_segments = 0;
    std::vector<float> background_levels;
    std::vector<FigureReport> figures;
    std::size_t database_rows = 0;
    int clusters = 0;
    double mean_match_distance = 0;
    std::size_t scaffold_patches = 0, interior_patches = 0, coherent_patches = 0;
    std::vector<std::string> warnings;
    std::string to_json() const;
};

/// Where each figure ended up (the answer key in vector form).
struct FigureKey {
    int id = 0;                 ///< 1-based, the value in Result::answer_key
    Rect bbox;
    std::vector<Vec2> outline;  ///< closed polygon on pixel corners, background coordinates
};

struct StageImage {
    std::string name;  ///< file-name-like, e.g. "02_background_segments"
    Image<std::uint8_t> image;
};

struct Result {
    Image<std::uint8_t> image;   ///< the camouflage image (3 channels, background size)
    Mask answer_key;             ///< 0 background, k for the pixels of figure k
    Image<float> target_map;     ///< the optimised luminance map the synthesis followed (L*)
    Image<std::int32_t> provenance;  ///< per figure pixel the background pixel (y*width+x) it came from, -1 elsewhere
    std::vector<FigureKey> figures;
    std::vector<StageImage> stages;
    Report report;
};

inline std::string Report::to_json() const {
    JsonWriter j;
    j.begin_object();
    j.key("library").begin_object().kv("name", "camo").kv("version", detail::cat(CAMO_VERSION_MAJOR, ".", CAMO_VERSION_MINOR, ".", CAMO_VERSION_PATCH)).end_object();
    j.key("image").begin_object().kv("width", width).kv("height", height).end_object();
    j.key("seed").integer(seed);
    j.key("timings_ms").begin_object();
    j.kv("total", total_ms);
    for (const auto& t : timings_ms) j.kv(t.first, t.second);
    j.end_object();
    j.key("background").begin_object().kv("segments", background_segments);
    j.key("levels").numbers(background_levels);
    j.end_object();
    j.key("synthesis").begin_object().kv("database_rows", database_rows).kv("clusters", clusters)
        .kv("mean_match_distance", mean_match_distance).kv("scaffold_patches", scaffold_patches)
        .kv("interior_patches", interior_patches).kv("coherent_patches", coherent_patches).end_object();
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
            j.key(k).begin_object().kv("immersion", e.immersion).kv("standout", e.standout).kv("total", e.total).end_object();
        };
        energy("energy_original", f.energy_original);
        energy("energy_initial", f.energy_initial);
        energy("energy_final", f.energy_final);
        j.kv("swap_sweeps", f.swap_sweeps).kv("swap_moves", f.swap_moves);
        j.key("placement").begin_object().kv("x", f.placement.x).kv("y", f.placement.y)
            .kv("angle", f.placement.angle_deg).kv("scale", f.placement.scale).end_object();
        j.key("distractors").begin_object().kv("candidates", f.distractor_candidates).kv("chosen", f.distractors_chosen)
            .kv("pixels", f.distractor_pixels).end_object();
        j.key("background_warp").begin_object().kv("warped", f.warped).kv("crossing_before", f.crossing_before)
            .kv("crossing_after", f.crossing_after).end_object();
        if (f.has_quality)
            j.key("quality").begin_object().kv("immersion", f.quality.immersion).kv("outline", f.quality.outline)
                .kv("recognisability", f.quality.recognisability).end_object();
        j.key("critical").begin_object().kv("pixels", f.critical_pixels).kv("automatic", f.critical_auto).end_object();
        if (f.has_findability) {
            const Findability& q = f.findability;
            j.key("findability").begin_object().kv("normalised", q.normalised).kv("rank", q.rank).kv("places", q.places)
                .kv("prominence", q.prominence).kv("response", q.response).kv("best_elsewhere", q.best_elsewhere)
                .kv("none", q.none).kv("pasted", q.pasted).kv("cell", q.cell).end_object();
            j.key("difficulty_loop").begin_object().kv("closed", f.closed_loop);
            if (f.closed_loop)
                j.kv("band_low", f.band_low).kv("target", f.band_target).kv("band_high", f.band_high)
                    .kv("rank", f.band_rank).kv("reached", f.band_reached).kv("tries", f.findability_tries);
            j.kv("clue_before", f.clue_before).kv("clue_after", f.clue_after).end_object();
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

namespace detail {

class StageClock {
public:
    StageClock() : start_(now()), last_(start_) {}
    /// Milliseconds since the previous lap.
    double lap() {
        const double t = now();
        const double d = t - last_;
        last_ = t;
        return d;
    }
    double total() const { return now() - start_; }

private:
    static double now() {
#ifndef CAMO_NO_CLOCK
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
#else
        return 0.0;
#endif
    }
    double start_, last_;
};

inline LuminanceOptions luminance_options(const PresetChoice& c, const Options& o) {
    LuminanceOptions lo;
    lo.lambda = c.balanced ? c.balance : c.lambda;
    lo.balanced = c.balanced;
    lo.local_area = o.local_area;
    lo.stretch = o.stretch;
    lo.local_labels = o.local_labels;
    lo.graph.k = o.k;
    lo.segmentation = o.figure_segmentation;
    lo.segmentation.parallel = o.parallel;
    lo.segmentation.levels = o.levels;
    lo.segmentation.limits = o.limits;
    return lo;
}

inline Image<std::uint8_t> grey_map(const ConstImageView<float>& m, const ConstImageView<std::uint8_t>& region, std::uint8_t outside) {
    Image<std::uint8_t> out = image_like<std::uint8_t>(m, 3, outside);
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!region.empty() && !region.at(x, y)) continue;
            const std::uint8_t v = to_u8(m.at(x, y) * 2.55f);
            std::uint8_t* p = out.px(x, y);
            p[0] = p[1] = p[2] = v;
        }
    return out;
}

}  // namespace detail

/// An upper estimate of the peak memory (bytes) camouflage() needs for a scene: per background
/// pixel the colour planes, segmentations, maps and synthesis state (about 90 bytes), per figure
/// and background pixel its placed planes (12 bytes), the patch database, and a fixed part.
/// Measured peaks (camo-bench, resident set): 41 MB for the 512x375 sample, 390 MB at 2048x2048;
/// this estimate is 10-20% above them.
inline double estimate_peak_bytes(const Scene& scene, const Options& opt) {
    const double px = double(scene.background.width()) * double(scene.background.height());
    const double P = double(opt.synthesis.patch_size);
    const double rows = double(opt.synthesis.max_database_rows);
    const double database = rows * (P * P * 4.0) * 4.0 * 3.0;  // rows, their projections, k-means
    double figures = 0;
    for (const FigureSpec& f : scene.figures) figures += 12.0 * px + 16.0 * double(f.image.width()) * double(f.image.height());
    return 100.0 * px + figures + database + 24.0 * 1024 * 1024;
}

namespace detail {
inline bool valid_difficulty(Difficulty d) {
    return d == Difficulty::easy || d == Difficulty::medium || d == Difficulty::hard;
}

/// validate(): the synthesis options (those its stages check only after the work before them).
inline Status check_pipeline_synthesis(const Scene& scene, const Options& opt) {
    const int P = opt.synthesis.patch_size;
    if (P < 3 || P % 2 == 0 || P > 15)
        return detail::error(Errc::invalid_argument, "synthesis.patch_size = ", P, " is not allowed: must be odd and in [3, 15]");
    if (P > scene.background.width() || P > scene.background.height())
        return detail::error(Errc::invalid_argument, "synthesis.patch_size = ", P, " is larger than the ",
                             scene.background.width(), "x", scene.background.height(), " background");
    const SynthesisOptions& so = opt.synthesis;
    if (so.search != SearchMode::exact && so.search != SearchMode::accelerated)
        return detail::error(Errc::invalid_argument, "synthesis.search = ", static_cast<int>(so.search),
                             " is not allowed: must be SearchMode::exact or SearchMode::accelerated");
    if (!std::isfinite(so.pca_energy) || !(so.pca_energy > 0) || so.pca_energy > 1)
        return detail::error(Errc::invalid_argument, "synthesis.pca_energy = ", detail::num(so.pca_energy),
                             " is not allowed: must be a finite number in (0, 1]");
    CAMO_DETAIL_CHECK(detail::check_range("synthesis.alpha_known", so.alpha_known, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("synthesis.covered_bonus", so.covered_bonus, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range("synthesis.distance_penalty", so.distance_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range("synthesis.map_weight", so.map_weight, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range("synthesis.coherence", so.coherence, 0.0, 10.0));
    if (so.seam_sweeps < 0)
        return detail::error(Errc::invalid_argument, "synthesis.seam_sweeps = ", so.seam_sweeps,
                             " is not allowed: must be >= 0");
    if (so.clusters < 1)
        return detail::error(Errc::invalid_argument, "synthesis.clusters = ", so.clusters,
                             " is not allowed: must be at least 1");
    if (so.boundary_stride < 1 || so.interior_stride < 1)
        return detail::error(Errc::invalid_argument, "synthesis.boundary_stride = ", so.boundary_stride,
                             ", synthesis.interior_stride = ", so.interior_stride,
                             " are not allowed: sampling strides must be at least 1");
    if (so.max_database_rows < 16)
        return detail::error(Errc::invalid_argument, "synthesis.max_database_rows = ", so.max_database_rows,
                             " is not allowed: must be at least 16");
    return Status();
}

/// validate(): the segmentations' and later stages' options, prefixed with their Options member.
inline Status check_pipeline_stages(const Options& opt) {
    // the segmentations' options (their `levels` is Options::levels, checked below)
    const auto check_segment_options = [](const char* what, const SegmentOptions& so) -> Status {
        const std::string w = what;
        CAMO_DETAIL_CHECK(detail::check_range((w + ".smooth_sigma").c_str(), so.smooth_sigma, 0.0, detail::max_smooth_sigma));
        CAMO_DETAIL_CHECK(detail::check_range((w + ".min_segment_fraction").c_str(), so.min_segment_fraction, 0.0, 1.0));
        if (so.min_segment_pixels < 0)
            return detail::error(Errc::invalid_argument, w, ".min_segment_pixels = ", so.min_segment_pixels,
                                 " is not allowed: must be >= 0");
        if (so.connectivity != Connectivity::four && so.connectivity != Connectivity::eight)
            return detail::error(Errc::invalid_argument, w, ".connectivity = ", static_cast<int>(so.connectivity),
                                 " is not allowed: must be Connectivity::four or Connectivity::eight");
        return Status();
    };
    CAMO_DETAIL_CHECK(check_segment_options("segmentation", opt.segmentation));
    CAMO_DETAIL_CHECK(check_segment_options("figure_segmentation", opt.figure_segmentation));
    // the later stages' own option checks, prefixed with the Options member they come from
    const auto prefixed = [](const char* what, const Status& st) -> Status {
        return st.ok() ? st : detail::error(st.code(), what, st.message());
    };
    DistractorOptions d = opt.distractors;
    d.ratio = 0;  // (replaced per figure: Options::distractor_ratio or the difficulty's)
    CAMO_DETAIL_CHECK(prefixed("distractors.", detail::check_distractor_options(d)));
    if (opt.warp_background)
        CAMO_DETAIL_CHECK(prefixed("warp.", detail::check_bgwarp_options(opt.warp)));
    if (opt.quality_scores)
        CAMO_DETAIL_CHECK(prefixed("quality ", detail::check_quality_options(opt.quality)));
    return Status();
}

/// validate(): figure i of the scene.
inline Status check_pipeline_figure(const FigureSpec& f, std::size_t i, const Options& opt) {
    const std::string name = f.name.empty() ? detail::cat("figure ", i + 1) : f.name;
    CAMO_DETAIL_CHECK(detail::check_view(name.c_str(), f.image.cview()));
    CAMO_DETAIL_CHECK(detail::check_dims(name.c_str(), f.image.width(), f.image.height(), 4, sizeof(float), opt.limits));
    CAMO_DETAIL_CHECK(check_placement(f.at, name.c_str()));
    if (!std::isnan(f.lambda)) CAMO_DETAIL_CHECK(detail::check_range((name + " lambda").c_str(), f.lambda, 0.0, 1.0));
    if (f.has_difficulty && !detail::valid_difficulty(f.difficulty))
        return detail::error(Errc::invalid_argument, name, " difficulty = ", static_cast<int>(f.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    if (!f.critical.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view((name + "'s critical mask").c_str(), f.critical.cview()));
        CAMO_DETAIL_CHECK(detail::check_same_size(name.c_str(), f.image.cview(), "its critical mask", f.critical.cview()));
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
    if (inside == 0)
        return detail::error(Errc::empty_input, name, "'s mask has no pixel inside: nothing to hide");
    return Status();
}
}  // namespace detail

/// Checks a scene and options without running anything (returns the error, never throws).
inline Status validate(const Scene& scene, const Options& opt) {
    CAMO_DETAIL_CHECK(detail::check_view("background", scene.background.cview(), (1u << 1) | (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_dims("background", scene.background.width(), scene.background.height(), 4, sizeof(float),
                                opt.limits));
    if (scene.figures.empty()) return detail::error(Errc::empty_input, "scene has no figure: add one with Scene::add_figure");
    if (!detail::valid_difficulty(opt.difficulty))
        return detail::error(Errc::invalid_argument, "difficulty = ", static_cast<int>(opt.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    CAMO_DETAIL_CHECK(detail::check_pipeline_synthesis(scene, opt));
    CAMO_DETAIL_CHECK(detail::check_pipeline_stages(opt));
    {
        const double need = estimate_peak_bytes(scene, opt);
        if (need > double(opt.limits.max_memory_bytes))
            return detail::error(Errc::limit_exceeded, "the ", scene.background.width(), "x", scene.background.height(),
                                 " background with ", scene.figures.size(), " figure(s) needs about ",
                                 detail::num(need / 1048576.0), " MB at its peak; the limit is ",
                                 detail::num(double(opt.limits.max_memory_bytes) / 1048576.0),
                                 " MB (Limits::max_memory_bytes)");
    }
    if (!std::isnan(opt.lambda)) CAMO_DETAIL_CHECK(detail::check_range("lambda", opt.lambda, 0.0, 1.0));
    if (!std::isnan(opt.distractor_ratio)) CAMO_DETAIL_CHECK(detail::check_range("distractor_ratio", opt.distractor_ratio, 0.0, 1.0));
    if (!std::isnan(opt.balance)) CAMO_DETAIL_CHECK(detail::check_range("balance", opt.balance, 0.0, 1.0));
    if (!std::isnan(opt.findability_target))
        CAMO_DETAIL_CHECK(detail::check_range("findability_target", opt.findability_target, -1.0, 2.0));
    if (!std::isnan(opt.clue)) CAMO_DETAIL_CHECK(detail::check_range("clue", opt.clue, 0.0, 100.0));
    if (opt.max_tries < 1 || opt.max_tries > 32)
        return detail::error(Errc::invalid_argument, "max_tries = ", opt.max_tries, " is not allowed: must be in [1, 32]");
    CAMO_DETAIL_CHECK(detail::check_findability_options(opt.findability));
    if (opt.levels < 2 || opt.levels > 64)
        return detail::error(Errc::invalid_argument, "levels = ", opt.levels, " is not allowed: must be in [2, 64]");
    if (opt.k < 1) return detail::error(Errc::invalid_argument, "k = ", opt.k, " is not allowed: must be at least 1");
    if (opt.outline_blend < 0 || opt.outline_blend > 64)
        return detail::error(Errc::invalid_argument, "outline_blend = ", opt.outline_blend, " is not allowed: must be in [0, 64] pixels");
    if (scene.figures.size() > 255)
        return detail::error(Errc::invalid_argument, "scene has ", scene.figures.size(),
                             " figures: at most 255 fit the 8-bit answer key");
    for (std::size_t i = 0; i < scene.figures.size(); ++i)
        CAMO_DETAIL_CHECK(detail::check_pipeline_figure(scene.figures[i], i, opt));
    return Status();
}

namespace detail {
/// The outline blend of Options::outline_blend on `img` (3 channels): for the region pixels
/// within `band` pixels (4-neighbour steps) of a non-region pixel, solves Laplace(o) = 0 with
/// o = background - img across the outline (img taken from the region side) and o = 0 deeper
/// inside, and adds o. Pixels outside the band are untouched.
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band);
/// (works on the box around the region grown by one pixel: the same result, less memory)
/// `box`: the region's bounding box when the caller knows it (mask_bbox(region)).
inline void blend_outline(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                          const Rect* box = nullptr) {
    const Rect b = box ? *box : mask_bbox(region);
    if (b.empty()) return;
    const int x0 = std::max(0, b.x - 1), y0 = std::max(0, b.y - 1);
    const int x1 = std::min(img.width(), b.right() + 1), y1 = std::min(img.height(), b.bottom() + 1);
    blend_outline_in(img.sub(x0, y0, x1 - x0, y1 - y0), region.sub(x0, y0, x1 - x0, y1 - y0), band);
}
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band) {
    const int W = img.width(), H = img.height();
    const std::size_t N = std::size_t(W) * std::size_t(H);
    std::vector<int> depth(N, 0);  // 4-neighbour steps to the nearest non-region pixel (0 outside)
    std::vector<std::size_t> frontier, next;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::size_t i = std::size_t(y) * std::size_t(W) + std::size_t(x);
            if (!region.at(x, y)) continue;
            depth[i] = band + 1;
            const bool edge = (x > 0 && !region.at(x - 1, y)) || (x + 1 < W && !region.at(x + 1, y)) ||
                              (y > 0 && !region.at(x, y - 1)) || (y + 1 < H && !region.at(x, y + 1));
            if (edge) {
                depth[i] = 1;
                frontier.push_back(i);
            }
        }
    for (int d = 2; d <= band && !frontier.empty(); ++d) {
        next.clear();
        for (std::size_t i : frontier) {
            const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4; ++k) {
                if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
                const std::size_t j = std::size_t(ny[k]) * std::size_t(W) + std::size_t(nx[k]);
                if (depth[j] > d) {
                    depth[j] = d;
                    next.push_back(j);
                }
            }
        }
        frontier.swap(next);
    }
    Mask bandm = image_like<std::uint8_t>(region, 1, 0);
    std::size_t nb = 0;
    for (std::size_t i = 0; i < N; ++i)
        if (depth[i] >= 1 && depth[i] <= band) {
            bandm.storage()[i] = 255;
            ++nb;
        }
    if (nb == 0) return;
    const PoissonSystem sys = poisson_system(bandm.cview());
    std::vector<double> guide(N, 0.0), bnd(N, 0.0), x;
    for (int c = 0; c < 3; ++c) {
        // boundary values of the offset: outside the region, background minus the mean of its
        // region neighbours; deeper inside, 0
        std::fill(bnd.begin(), bnd.end(), 0.0);
        for (int y = 0; y < H; ++y)
            for (int xx = 0; xx < W; ++xx) {
                if (region.at(xx, y)) continue;
                double sum = 0;
                int n = 0;
                const int nx[4] = {xx - 1, xx + 1, xx, xx}, ny[4] = {y, y, y - 1, y + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H || !region.at(nx[k], ny[k])) continue;
                    sum += img.at(nx[k], ny[k], c);
                    ++n;
                }
                if (n) bnd[std::size_t(y) * std::size_t(W) + std::size_t(xx)] = double(img.at(xx, y, c)) - sum / n;
            }
        (void)poisson_solve(sys, guide, bnd, x, 2000, 1e-6);
        for (std::size_t k = 0; k < sys.pixel.size(); ++k) {
            const int p = sys.pixel[k];
            std::uint8_t& v = img.at(p % W, p / W, c);
            v = to_u8(static_cast<float>(double(v) + x[k]));
        }
    }
}
}  // namespace detail

/// A scene prepared once and generated many times (the paper caches its databases for
/// interactive use). create() runs colour, placement, segmentation, the figures' segmentations
/// and luminance graphs; run() runs the luminance optimisation, distractors and synthesis, and
/// builds the patch database on its first call (or after set_seed). Changing the difficulty,
/// lambda or distractor share between runs re-runs only those stages; every run gives the same
/// bytes as camouflage() with the same scene and options.
class Session {
public:
    static Expected<Session> create(const Scene& scene, const Options& opt) {
        CAMO_TRY(validate(scene, opt));  // (CAMO_TRY raises in exceptions mode)
        Session s;
        s.scene_ = &scene;
        s.opt_ = opt;
        CAMO_TRY(s.prepare());
        return s;
    }

    const Options& options() const noexcept { return opt_; }
    /// Re-runnable settings (each keeps the caches).
    Status set_difficulty(Difficulty d) {
        if (d != Difficulty::easy && d != Difficulty::medium && d != Difficulty::hard)
            CAMO_TRY(detail::error(Errc::invalid_argument, "difficulty = ", static_cast<int>(d),
                                   " is not allowed: must be Difficulty::easy, medium or hard"));
        opt_.difficulty = d;
        opt_.lambda = std::nan("");
        return Status();
    }
    /// Equation (3)'s lambda for every figure without its own setting; NaN clears it.
    Status set_lambda(double lambda) {
        if (!std::isnan(lambda)) CAMO_TRY(detail::check_range("lambda", lambda, 0.0, 1.0));
        opt_.lambda = lambda;
        return Status();
    }
    /// Share of distracting segments for every figure; NaN restores the presets.
    Status set_distractor_ratio(double r) {
        if (!std::isnan(r)) CAMO_TRY(detail::check_range("distractor_ratio", r, 0.0, 1.0));
        opt_.distractor_ratio = r;
        return Status();
    }
    /// Balance t of every figure without its own lambda; NaN restores the presets.
    Status set_balance(double t) {
        if (!std::isnan(t)) CAMO_TRY(detail::check_range("balance", t, 0.0, 1.0));
        opt_.balance = t;
        return Status();
    }
    /// The clue amplitude (L*) of every figure, an open-loop setting; NaN: the loop chooses it.
    Status set_clue(double a) {
        if (!std::isnan(a)) CAMO_TRY(detail::check_range("clue", a, 0.0, 100.0));
        opt_.clue = a;
        return Status();
    }
    /// The normalised findability aimed at instead of the difficulty's band; NaN restores the bands.
    Status set_findability_target(double t) {
        if (!std::isnan(t)) CAMO_TRY(detail::check_range("findability_target", t, -1.0, 2.0));
        opt_.findability_target = t;
        return Status();
    }
    /// A new seed: the patch database is rebuilt on the next run.
    void set_seed(std::uint64_t seed) {
        if (seed != opt_.seed) db_valid_ = false;
        opt_.seed = seed;
    }
    void set_stage_images(bool on) { opt_.stage_images = on; }
    void set_progress(ProgressFn fn) { opt_.progress = std::move(fn); }

    /// Generates the image with the current settings. A cancelled run returns Errc::cancelled
    /// and leaves the session usable.
    Expected<Result> run();

private:
    // create(): the steps of the preparation, in order
    Status prepare();
    Status prepare_colour(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_placement(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_segmentation(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so);
    Status prepare_warp(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so);
    Status prepare_figures(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_findability(std::size_t i, const Image<float>& fig_L);
    // run(): the steps of a run, in order (each returns its error; run() raises it once)
    Expected<Result> run_impl();
    double start_report(Report& rep) const;
    Status run_luminance(detail::Progress& progress, Image<float>& target, Report& rep);
    FigureReport figure_report(std::size_t i, const PresetChoice& choice, const DistractorPlan& plan,
                               std::size_t changed) const;
    Expected<SynthesisResult> run_synthesis(const Image<float>& target, detail::StageClock& clock, Report& rep);
    Status run_difficulty(detail::Progress& progress, detail::StageClock& clock, Image<std::uint8_t>& img, Report& rep);
    Status run_quality(detail::Progress& progress, detail::StageClock& clock, const Image<std::uint8_t>& img,
                       Report& rep);
    Status add_stage_images(const Image<float>& target, SynthesisResult& sr, Result& res) const;
    /// The warning of a figure whose closed loop ended outside its band.
    std::string clue_warning(std::size_t i, const PresetChoice& choice, double a, const Findability& f, int need) const;
    /// The closed loop of one figure: the clue amplitude that lands its findability in the band.
    Status choose_clue(std::size_t i, const PresetChoice& choice, Image<std::uint8_t>& img, FigureReport& fr,
                       std::vector<std::string>& warnings);
    /// Before synthesis: the clue in the luminance map itself (levels of the background), so the
    /// texture synthesis picks at each place a texture of the luminance the clue asks for.
    Status map_clue(std::size_t i, const PresetChoice& choice, Image<float>& target);

    const Scene* scene_ = nullptr;  // valid during create() only
    Options opt_;
    int W_ = 0, H_ = 0;
    Image<std::uint8_t> bg_rgb_;  // 3 channels
    Image<float> bg_lab_, bg_L_, bg_map_;
    std::vector<PlacedFigure> placed_;
    std::vector<FigureSpec> specs_;  // without their images (settings and names only)
    std::vector<Mask> critical_;     // background frame, empty if none
    Mask region_, answer_key_;
    Segmentation bg_full_, bg_seg_;
    std::vector<FigureLuminance> prepared_;
    std::vector<QualityContext> quality_;  // per figure (with quality_scores): made from its mask and own L*
    std::vector<FindabilityContext> find_;  // per figure (with findability_scores; empty: no layout to find)
    std::vector<ClueLayout> clue_;          // per figure, beside find_
    std::vector<Rect> cells_box_;            // per figure: the findability cells around its clue box
    std::vector<std::vector<float>> cells_L_;  // ... and the background's L* over them (the map clue's prediction)
    std::vector<std::uint8_t> critical_auto_;  // per figure: its critical mask was chosen automatically
    std::vector<std::size_t> critical_count_;  // per figure: pixels of its critical mask
    std::vector<std::vector<Vec2>> outlines_;  // per figure: its traced outline (FigureKey::outline)
    Rect region_box_;                          // mask_bbox(region_)
    std::vector<std::pair<bool, std::pair<double, double>>> warp_;  // per figure: warped, crossing before/after
    Image<std::uint8_t> warp_stage_;      // the handles drawn on the warped background
    std::vector<std::pair<std::string, double>> prepare_ms_;
    std::vector<std::string> prepare_warnings_;
    bool first_run_ = true;
    PatchDatabase db_;
    bool db_valid_ = false;
};

namespace detail {
/// The figure's distinguishing features (Options::auto_critical): its interior segments (not
/// touching the outline) of at most 6% of its pixels whose mean L* differs from a neighbour's by
/// at least max(6, 0.4 x the largest such difference) L*, the most contrasted first, until they
/// cover a quarter of the figure, plus the segments they enclose (all of whose neighbours are
/// chosen: the core of a mouth inside its rim); grown by max(2, 3% of sqrt(area)) pixels and kept
/// inside the figure. Empty if none qualifies.
inline Mask auto_critical(const FigureLuminance& fl, const Mask& figure_mask) {
    const Segmentation& sg = fl.segmentation;
    const std::size_t n = sg.size();
    const int W = figure_mask.width(), H = figure_mask.height();
    std::size_t total = 0;
    for (const Segment& s : sg.segments) total += s.pixels;
    std::vector<double> step(n, 0.0);  // the strongest mean L* step to a neighbour
    for (const StandoutEdge& e : fl.graph.standout) {
        const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
        const double d = std::fabs(double(sg.segments[a].mean_L) - double(sg.segments[b].mean_L));
        step[a] = std::max(step[a], d);
        step[b] = std::max(step[b], d);
    }
    // segments touching the outline (or the image border) are not features
    std::vector<std::uint8_t> edge(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const Rect b = sg.segments[i].bbox;
        for (int y = b.y; y < b.bottom() && !edge[i]; ++y)
            for (int x = b.x; x < b.right(); ++x) {
                if (sg.labels.at(x, y) != std::int32_t(i)) continue;
                const bool out = x == 0 || y == 0 || x == W - 1 || y == H - 1 || !figure_mask.at(x - 1, y) ||
                                 !figure_mask.at(x + 1, y) || !figure_mask.at(x, y - 1) || !figure_mask.at(x, y + 1);
                if (out) {
                    edge[i] = 1;
                    break;
                }
            }
    }
    std::vector<double> contrast(n, 0.0);
    const double small = 0.06 * double(total);
    double top = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (edge[i] || double(sg.segments[i].pixels) > small) continue;
        contrast[i] = step[i];
        top = std::max(top, contrast[i]);
    }
    const double need = std::max(6.0, 0.4 * top);
    std::vector<std::size_t> pick;
    for (std::size_t i = 0; i < n; ++i)
        if (contrast[i] >= need && sg.segments[i].pixels > 0) pick.push_back(i);
    std::stable_sort(pick.begin(), pick.end(), [&](std::size_t a, std::size_t b) { return contrast[a] > contrast[b]; });
    std::vector<std::uint8_t> chosen(n, 0);
    std::size_t covered = 0;
    Rect box;
    for (std::size_t i : pick) {
        if (double(covered) >= 0.25 * double(total)) break;
        chosen[i] = 1;
        const Rect b = sg.segments[i].bbox;
        if (covered == 0) {
            box = b;
        } else {
            const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
            box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
        }
        covered += sg.segments[i].pixels;
    }
    if (covered == 0) return Mask();
    // the interior segments all of whose neighbours are chosen
    for (bool grew = true; grew;) {
        grew = false;
        std::vector<int> open(n, 0), any(n, 0);
        for (const StandoutEdge& e : fl.graph.standout) {
            const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
            any[a] = any[b] = 1;
            if (!chosen[b]) open[a] = 1;
            if (!chosen[a]) open[b] = 1;
        }
        for (std::size_t i = 0; i < n; ++i)
            if (!chosen[i] && !edge[i] && any[i] && !open[i] && double(sg.segments[i].pixels) <= small) {
                chosen[i] = 1;
                grew = true;
                const Rect b = sg.segments[i].bbox;
                const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
                box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
            }
    }
    Mask crit = image_like<std::uint8_t>(figure_mask, 1, 0);
    const int g = std::max(2, static_cast<int>(std::lround(0.03 * std::sqrt(double(total)))));
    for (int y = box.y; y < box.bottom(); ++y)
        for (int x = box.x; x < box.right(); ++x) {
            const std::int32_t id = sg.labels.at(x, y);
            if (id < 0 || !chosen[std::size_t(id)]) continue;
            for (int v = std::max(0, y - g); v <= std::min(H - 1, y + g); ++v)
                for (int u = std::max(0, x - g); u <= std::min(W - 1, x + g); ++u)
                    if (figure_mask.at(u, v)) crit.at(u, v) = 255;
        }
    return crit;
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
    detail::Progress progress(&opt_.progress);
    detail::StageClock clock;
    W_ = scene_->background.width();
    H_ = scene_->background.height();
    CAMO_DETAIL_CHECK(prepare_colour(progress, clock));
    CAMO_DETAIL_CHECK(prepare_placement(progress, clock));
    SegmentOptions so = opt_.segmentation;
    so.parallel = opt_.parallel;
    so.levels = opt_.levels;
    so.limits = opt_.limits;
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
    // (validate() checked W x H against opt_.limits; every image of that size below is allocated
    // with them, not with the default Limits)
    const Limits& lim = opt_.limits;
    CAMO_DETAIL_ASSIGN(bg_rgb_, Image<std::uint8_t>::create(W, H, 3, 0, lim));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) bg_rgb_.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);

    // colour
    CAMO_DETAIL_CHECK(progress.report("colour", 0.0));
    CAMO_DETAIL_ASSIGN(bg_lab_, to_lab(bg_rgb_.cview(), opt_.limits, opt_.parallel));
    CAMO_DETAIL_ASSIGN(bg_L_, Image<float>::create(W, H, 1, 0.0f, lim));
    for (std::size_t i = 0; i < bg_L_.storage().size(); ++i) bg_L_.storage()[i] = bg_lab_.storage()[3 * i];
    prepare_ms_.push_back({"colour", clock.lap()});
    return Status();
}

inline Status Session::prepare_placement(detail::Progress& progress, detail::StageClock& clock) {
    const Scene& scene = *scene_;
    const int W = W_, H = H_;
    const Limits& lim = opt_.limits;
    CAMO_DETAIL_CHECK(progress.report("placement", 0.0));
    CAMO_DETAIL_ASSIGN(region_, Mask::create(W, H, 1, 0, lim));
    CAMO_DETAIL_ASSIGN(answer_key_, Mask::create(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, place_figure(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(), lim));
        CAMO_DETAIL_CHECK(detail::mark_figure(answer_key_, pf, i, scene));
        Mask crit;
        if (!f.critical.empty()) {
            // the critical mask resampled like the figure's colours, thresholded at half
            Mask fm;
            if (f.mask.empty()) {
                CAMO_DETAIL_ASSIGN(fm, binarize(f.image.cview(), f.image.channels() - 1, 128, lim));
            } else {
                fm = Image<std::uint8_t>::copy_of(f.mask.cview());
            }
            PlacedFigure pc;
            CAMO_DETAIL_ASSIGN(pc, place_figure(f.critical.cview(), fm.cview(), f.at, W, H, name.c_str(), lim));
            CAMO_DETAIL_ASSIGN(crit, Mask::create(W, H, 1, 0, lim));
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
    for (std::size_t k = 0; k < region_.storage().size(); ++k) region_.storage()[k] = answer_key_.storage()[k] ? 255 : 0;
    region_box_ = mask_bbox(region_.cview());
    for (const PlacedFigure& pf : placed_) outlines_.push_back(trace_outline(pf.mask.cview(), 1.0));
    prepare_ms_.push_back({"placement", clock.lap()});
    return Status();
}

inline Status Session::prepare_segmentation(detail::Progress& progress, detail::StageClock& clock,
                                            const SegmentOptions& so) {
    // segmentation: the whole background (for the patch database), then cropped by the figures
    const int W = W_, H = H_;
    const Limits& lim = opt_.limits;
    CAMO_DETAIL_CHECK(progress.report("segmentation", 0.0));
    CAMO_DETAIL_ASSIGN(bg_full_, segment(bg_L_.cview(), ConstImageView<std::uint8_t>(), so));
    warp_.assign(placed_.size(), {false, {0.0, 0.0}});
    if (opt_.warp_background) CAMO_DETAIL_CHECK(prepare_warp(progress, clock, so));
    Mask outside;
    CAMO_DETAIL_ASSIGN(outside, Mask::create(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < outside.storage().size(); ++i) outside.storage()[i] = region_.storage()[i] ? 0 : 255;
    CAMO_DETAIL_ASSIGN(bg_seg_, segment(bg_L_.cview(), outside.cview(), so, &bg_full_.quant));
    CAMO_DETAIL_ASSIGN(bg_map_, Image<float>::create(W, H, 1, 0.0f, lim));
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
    BackgroundWarpOptions wo = opt_.warp;
    wo.limits = opt_.limits;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("background warp", double(i) / double(placed_.size())));
        BackgroundWarp bw;
        CAMO_DETAIL_ASSIGN(bw, warp_background(bg_rgb_.cview(), bg_full_, placed_[i].mask.cview(), wo));
        warp_[i] = {!bw.window.empty(), {bw.crossing_before, bw.crossing_after}};
        if (bw.window.empty()) continue;
        any = true;
        for (std::size_t h = 0; h < bw.moved; ++h) handles.push_back({bw.from[h], bw.to[h]});
        bg_rgb_ = std::move(bw.warped);
        CAMO_DETAIL_ASSIGN(bg_lab_, to_lab(bg_rgb_.cview(), opt_.limits, opt_.parallel));
        for (std::size_t k = 0; k < bg_L_.storage().size(); ++k) bg_L_.storage()[k] = bg_lab_.storage()[3 * k];
        CAMO_DETAIL_ASSIGN(bg_full_, segment(bg_L_.cview(), ConstImageView<std::uint8_t>(), so));
    }
    if (any && opt_.stage_images) {
        warp_stage_ = Image<std::uint8_t>::copy_of(bg_rgb_.cview());
        for (const auto& h : handles) {
            draw_line(warp_stage_.view(), h.first.x, h.first.y, h.second.x, h.second.y, 1.0, Rgb{255, 60, 60});
            fill_disc(warp_stage_.view(), h.second.x, h.second.y, 1.5, Rgb{255, 220, 0});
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
        CAMO_DETAIL_ASSIGN(fig_L, to_luminance(placed_[i].rgb.cview(), opt_.limits, opt_.parallel));
        FigureLuminance fl;
        CAMO_DETAIL_ASSIGN(fl, prepare_luminance(fig_L.cview(), placed_[i].mask.cview(), bg_seg_, lo));
        if (opt_.quality_scores) {
            // what the scores need of the figure's mask and own L* (the context keeps only its crop)
            QualityOptions qo = opt_.quality;
            qo.parallel = opt_.parallel;
            qo.limits = opt_.limits;
            QualityContext ctx;
            CAMO_DETAIL_ASSIGN(ctx, QualityContext::create(placed_[i].mask.cview(), fig_L.cview(), qo));
            quality_.push_back(std::move(ctx));
        }
        if (critical_[i].empty() && opt_.auto_critical) {
            critical_[i] = detail::auto_critical(fl, placed_[i].mask);
            critical_auto_[i] = 1;
        }
        find_.emplace_back();
        clue_.emplace_back();
        cells_box_.emplace_back();
        cells_L_.emplace_back();
        if (opt_.findability_scores) CAMO_DETAIL_CHECK(prepare_findability(i, fig_L));
        if (fl.low_contrast)
            prepare_warnings_.push_back(specs_[i].name + " has low luminance contrast (" + detail::num(fl.contrast) +
                                        " L* between its 5th and 95th percentiles): it may end up either fully hidden or "
                                        "plainly visible (the paper's stated limitation)");
        critical_count_.push_back(critical_[i].empty() ? 0 : count_nonzero(critical_[i].cview()));
        prepared_.push_back(std::move(fl));
    }
    prepare_ms_.push_back({"graph", clock.lap()});
    return Status();
}

inline Status Session::prepare_findability(std::size_t i, const Image<float>& fig_L) {
    const PlacedFigure& pf = placed_[i];
    FindabilityContext ctx;
    CAMO_DETAIL_ASSIGN(ctx, FindabilityContext::create(pf.mask.cview(), fig_L.cview(), opt_.findability));
    if (ctx.flat()) {
        prepare_warnings_.push_back(specs_[i].name + " has no findability score: its L* is flat at the figure's scale (" +
                                    detail::num(ctx.cell()) + " px cells), there is no layout to find or to keep");
        return Status();
    }
    CAMO_DETAIL_CHECK(ctx.set_base(bg_L_.cview()));
    // the two ends: the background alone, and the figure pasted into it (in place, then undone)
    Findability none, pasted;
    CAMO_DETAIL_ASSIGN(none, ctx.score(bg_L_.cview()));
    std::vector<float> keep;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) {
                keep.push_back(bg_L_.at(x, y));
                bg_L_.at(x, y) = fig_L.at(x, y);
            }
    Expected<Findability> top = ctx.score(bg_L_.cview());
    std::size_t k = 0;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) bg_L_.at(x, y) = keep[k++];
    if (!top.ok()) return detail::raise(top.status());
    pasted = top.value();
    ctx.calibrate(none.prominence, pasted.prominence);
    if (!(pasted.prominence - none.prominence > 0.5))
        prepare_warnings_.push_back(specs_[i].name + ": its luminance layout hardly stands out even pasted as is (prominence " +
                                    detail::num(pasted.prominence) + " against " + detail::num(none.prominence) +
                                    " for the background alone): the findability scale is unreliable for it");
    ClueLayout cl;
    CAMO_DETAIL_ASSIGN(cl, ClueLayout::create(pf.mask.cview(), fig_L.cview(), double(ctx.cell()), 2.0 * double(ctx.cell())));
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
            cl.set_chroma_slopes((sla - sl * sa / N) / var, (slb - sl * sb / N) / var);
        if (n > 0) {
            std::size_t acc = 0;
            int p2 = -1, p98 = -1;
            for (int b = 0; b <= 1000; ++b) {
                acc += hist[std::size_t(b)];
                if (p2 < 0 && double(acc) >= 0.02 * double(n)) p2 = b;
                if (p98 < 0 && double(acc) >= 0.98 * double(n)) p98 = b;
            }
            cl.set_range(p2 / 10.0, p98 / 10.0);
        }
    }
    if (!critical_[i].empty()) cl.set_features(critical_[i].cview());
    cells_box_[i] = ctx.cells_box(cl.box());
    {
        const Rect& P = cells_box_[i];
        cells_L_[i].resize(std::size_t(P.w) * std::size_t(P.h));
        for (int y = 0; y < P.h; ++y)
            for (int x = 0; x < P.w; ++x) cells_L_[i][std::size_t(y) * std::size_t(P.w) + std::size_t(x)] = bg_L_.at(P.x + x, P.y + y);
    }
    find_[i] = std::move(ctx);
    clue_[i] = std::move(cl);
    return Status();
}

inline Status Session::map_clue(std::size_t i, const PresetChoice& choice, Image<float>& target) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue_[i];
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
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb(bg_rgb_.cview(), Rect{}));  // the background's own cells
    std::vector<double> sums;
    auto predict = [&](double delta) -> Expected<double> {
        sums = sums0;
        fc.replace_sums(sums, [&](int x, int y) {
            const double L = cells_L_[i][std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)];
            if (!placed_[i].mask.at(x, y)) return L;
            const double t = target.at(x, y), moved = level_of(t + cl.offset(x, y, delta));
            return L + (moved - double(bg_map_.at(x, y)));
        }, P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums(sums));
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
                if (fd < p.target) lo = d, flo = fd;
                else hi = d, fhi = fd;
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
    const char* why = need > 0
                          ? "even at the largest clue amplitude the background around it varies as much at the figure's "
                            "scale as the figure's own layout: try another place (camo search) or a larger figure"
                          : "even with its layout taken out, the background at that place already carries it: try another "
                            "place or a harder figure";
    return detail::cat(specs_[i].name, ": ", choice.name, " wants a normalised findability in [",
                       detail::num(p.band_low), ", ", detail::num(p.band_high), "]",
                       p.rank > 0 ? " at rank 1" : (p.rank < 0 ? " below rank 1" : ""), "; reached ",
                       detail::num(f.normalised), " at rank ", f.rank, " (clue ", detail::num(a), " L*): ", why);
}

inline Status Session::choose_clue(std::size_t i, const PresetChoice& choice, Image<std::uint8_t>& img, FigureReport& fr,
                                   std::vector<std::string>& warnings) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue_[i];
    const DifficultyPreset& p = choice.preset;
    const ClueLayout::Measure ms = cl.measure(img.cview());
    const double beta = ms.amplitude;
    fr.clue_before = fr.clue_after = beta;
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
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb(img.cview(), region_box_));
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
        fc.replace_sums(sums, [&](int x, int y) {
            return cl.shifted(x, y, Lp[std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)], delta, &ms);
        }, P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums(sums));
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

inline Expected<Result> Session::run() { return detail::raise(run_impl()); }

inline Expected<Result> Session::run_impl() {
    detail::Progress progress(&opt_.progress);
    detail::StageClock clock;
    Result res;
    Report& rep = res.report;
    const double pre_ms = start_report(rep);
    Image<float> target = Image<float>::copy_of(bg_map_.cview());
    CAMO_DETAIL_CHECK(run_luminance(progress, target, rep));
    rep.timings_ms.push_back({"luminance", clock.lap()});
    SynthesisResult sr;
    CAMO_DETAIL_ASSIGN(sr, run_synthesis(target, clock, rep));
    if (opt_.outline_blend > 0) {
        CAMO_DETAIL_CHECK(progress.report("blend", 0.0));
        detail::blend_outline(sr.image.view(), region_.cview(), opt_.outline_blend, &region_box_);
        rep.timings_ms.push_back({"blend", clock.lap()});
    }
    CAMO_DETAIL_CHECK(run_difficulty(progress, clock, sr.image, rep));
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

inline Status Session::run_luminance(detail::Progress& progress, Image<float>& target, Report& rep) {
    // luminance optimisation per figure
    // (solved in place: the swap reads only the prepared graph and overwrites its own results)
    std::vector<FigureLuminance>& lum = prepared_;
    for (std::size_t i = 0; i < lum.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("luminance", double(i) / double(lum.size())));
        const PresetChoice choice = choose_preset(specs_[i], opt_);
        LuminanceOptions lo = detail::luminance_options(choice, opt_);
        lo.progress = opt_.progress;
        CAMO_DETAIL_CHECK(solve_luminance(lum[i], lo));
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
        CAMO_DETAIL_ASSIGN(plan, plan_distractors(bg_full_, pf.mask.cview(), critical_[i].cview(), d));
        std::size_t changed = 0;
        CAMO_DETAIL_ASSIGN(changed, apply_distractors(plan, bg_full_, target.view()));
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
    SynthesisOptions syo = opt_.synthesis;
    syo.parallel = opt_.parallel;
    syo.seed = opt_.seed;
    syo.progress = opt_.progress;
    syo.stage_images = opt_.stage_images;
    SynthesisInput sin;
    sin.background_rgb = bg_rgb_.cview();
    sin.background_lab = bg_lab_.cview();
    sin.background_map = bg_map_.cview();
    sin.target_map = target.cview();
    sin.region = region_.cview();
    if (!db_valid_) {
        CAMO_DETAIL_ASSIGN(db_, build_patch_database(sin, syo));
        db_valid_ = true;
        rep.timings_ms.push_back({"database", clock.lap()});
    }
    SynthesisResult sr;
    CAMO_DETAIL_ASSIGN(sr, synthesize(sin, syo, &db_));
    rep.timings_ms.push_back({"synthesis", clock.lap()});
    rep.database_rows = sr.database_rows;
    rep.clusters = sr.clusters;
    rep.mean_match_distance = sr.mean_match_distance;
    rep.scaffold_patches = sr.scaffold_patches;
    rep.interior_patches = sr.interior_patches;
    rep.coherent_patches = sr.coherent_patches;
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

    for (std::size_t i = 0; i < placed_.size(); ++i) {
        FigureReport& fr = rep.figures[i];
        if (find_[i].empty()) continue;
        CAMO_DETAIL_ASSIGN(fr.findability, find_[i].score_rgb(img.cview(), region_box_));
        fr.has_findability = true;
        if (fr.closed_loop) {
            const Findability& f = fr.findability;
            fr.band_reached = f.normalised >= fr.band_low && f.normalised <= fr.band_high &&
                              !(fr.band_rank > 0 && f.rank > 1) && !(fr.band_rank < 0 && f.rank == 1);
        }
    }
    rep.timings_ms.push_back({"findability", clock.lap()});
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
        CAMO_DETAIL_ASSIGN(q, quality_[i].score(img.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        rep.figures[i].has_quality = true;
        rep.figures[i].quality = q;
    }
    rep.timings_ms.push_back({"quality", clock.lap()});
    return Status();
}

inline Status Session::add_stage_images(const Image<float>& target, SynthesisResult& sr, Result& res) const {
    const int W = W_, H = H_;
    const ConstImageView<std::uint8_t> bg = bg_rgb_.cview();
    auto add = [&](const char* name, Image<std::uint8_t> img) { res.stages.push_back(StageImage{name, std::move(img)}); };
    if (!warp_stage_.empty()) add("00_background_warped", Image<std::uint8_t>::copy_of(warp_stage_.cview()));
    add("01_background_quantized", detail::grey_map(bg_map_.cview(), ConstImageView<std::uint8_t>(), 0));
    add("02_background_segments", false_colour(bg_seg_));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        const std::string p = "03_figure" + detail::num(double(i + 1));
        const Segmentation& fs = prepared_[i].segmentation;
        Image<float> own;
        CAMO_DETAIL_ASSIGN(own, Image<float>::create(W, H, 1, 0.0f, opt_.limits));
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const std::int32_t id = fs.labels.at(x, y);
                if (id >= 0) own.at(x, y) = fs.segments[std::size_t(id)].value;
            }
        res.stages.push_back({p + "_quantized", detail::grey_map(own.cview(), placed_[i].mask.cview(), 0)});
        res.stages.push_back({p + "_segments", false_colour(fs)});
        res.stages.push_back({p + "_graph", draw_luminance_graph(bg, prepared_[i], bg_seg_)});
        if (!critical_[i].empty()) {
            // the key features kept clear of distractors (red) over the figure's quantized map
            Image<std::uint8_t> crit = Image<std::uint8_t>::copy_of(res.stages[res.stages.size() - 3].image.cview());
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    if (critical_[i].at(x, y)) {
                        std::uint8_t* d = crit.px(x, y);
                        d[0] = 255;
                        d[1] = static_cast<std::uint8_t>(d[1] / 2);
                        d[2] = static_cast<std::uint8_t>(d[2] / 2);
                    }
            res.stages.push_back({p + "_critical", std::move(crit)});
        }
    }
    add("04_optimised_map", detail::grey_map(target.cview(), ConstImageView<std::uint8_t>(), 0));
    add("05_scaffold", std::move(sr.scaffold));
    add("06_seams", std::move(sr.seams));
    Image<std::uint8_t> prov;  // source x in red, source y in green
    CAMO_DETAIL_ASSIGN(prov, Image<std::uint8_t>::create(W, H, 3, 0, opt_.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t p = res.provenance.at(x, y);
            std::uint8_t* d = prov.px(x, y);
            if (p < 0) {
                d[0] = d[1] = d[2] = static_cast<std::uint8_t>(res.image.at(x, y, 0) / 4);
                continue;
            }
            d[0] = static_cast<std::uint8_t>(255 * (p % W) / std::max(1, W - 1));
            d[1] = static_cast<std::uint8_t>(255 * (p / W) / std::max(1, H - 1));
            d[2] = 128;
        }
    add("06_provenance", std::move(prov));
    add("07_result", Image<std::uint8_t>::copy_of(res.image.cview()));
    return Status();
}

/// Runs the whole pipeline. Errors as everywhere (camo::Error, or the Status in no-exceptions
/// mode); a cancelled run returns Errc::cancelled and no partial result.
inline Expected<Result> camouflage(const Scene& scene, const Options& opt) {
    Session s;
    CAMO_TRY_ASSIGN(s, Session::create(scene, opt));
    return s.run();
}

/// The scene made by one of the paper's Figure 3 baselines instead of camo (figures one after
/// another, each into the result of the previous): the image, the answer key, the figure keys and
/// a report with the quality scores, for comparison with camouflage().
inline Expected<Result> camouflage_baseline(const Scene& scene, Baseline method, const Options& opt) {
    CAMO_TRY(validate(scene, opt));
    detail::Progress progress(&opt.progress);
    detail::StageClock clock;
    const int W = scene.background.width(), H = scene.background.height();
    const ConstImageView<std::uint8_t> bg = scene.background.cview();
    Result res;
    CAMO_TRY_ASSIGN(res.image, Image<std::uint8_t>::create(W, H, 3, 0, opt.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) res.image.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);
    CAMO_TRY_ASSIGN(res.answer_key, Mask::create(W, H, 1, 0, opt.limits));
    res.report.width = W;
    res.report.height = H;
    res.report.seed = opt.seed;
    std::vector<PlacedFigure> placed;
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        CAMO_TRY(progress.report(baseline_name(method), double(i) / double(scene.figures.size())));
        PlacedFigure pf;
        CAMO_TRY_ASSIGN(pf, place_figure(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(), opt.limits));
        CAMO_TRY(detail::mark_figure(res.answer_key, pf, i, scene));
        Image<std::uint8_t> out;
        CAMO_TRY_ASSIGN(out, run_baseline(method, res.image.cview(), pf.rgb.cview(), pf.mask.cview(), opt.seed + i, opt.limits));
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
        QualityOptions qo = opt.quality;
        qo.limits = opt.limits;
        for (std::size_t i = 0; i < placed.size(); ++i) {
            Image<float> L;
            CAMO_TRY_ASSIGN(L, to_luminance(placed[i].rgb.cview(), opt.limits));
            QualityScores q;
            CAMO_TRY_ASSIGN(q, score_figure(res.image.cview(), placed[i].mask.cview(), L.cview(), qo));
            res.report.figures[i].has_quality = true;
            res.report.figures[i].quality = q;
        }
        res.report.timings_ms.push_back({"quality", clock.lap()});
    }
    res.report.total_ms = clock.total();
    CAMO_TRY(progress.report("done", 1.0));
    return res;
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

/// The result dimmed, each figure outlined and numbered (for people checking the answer).
inline Image<std::uint8_t> answer_overlay(const Result& r) {
    Image<std::uint8_t> out = Image<std::uint8_t>::copy_of(r.image.cview());
    for (auto& v : out.storage()) v = static_cast<std::uint8_t>(v * 2 / 5);
    ImageView<std::uint8_t> ov = out.view();
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            if (r.answer_key.at(x, y)) {
                const std::uint8_t* s = r.image.px(x, y);
                std::uint8_t* d = out.px(x, y);
                for (int c = 0; c < 3; ++c) d[c] = s[c];
            }
    for (const FigureKey& k : r.figures) {
        const Rgb c = Rgb{255, 220, 0};
        for (std::size_t i = 0; i < k.outline.size(); ++i) {
            const Vec2 a = k.outline[i], b = k.outline[(i + 1) % k.outline.size()];
            draw_line(ov, a.x, a.y, b.x, b.y, 2.0, c);
        }
        draw_number(ov, k.bbox.x, std::max(0, k.bbox.y - 14), k.id, 2, c);
    }
    return out;
}

CAMO_NAMESPACE_END

#endif  // CAMO_PIPELINE_HPP
