// camo - the whole pipeline: camo::camouflage(scene, options).
// SPDX-License-Identifier: MIT
//
// background, figures + placements
//   -> colour (CIELab) -> placement -> segmentation (background cropped by the figures)
//   -> per figure: luminance graph + alpha-beta swap (luminance.hpp)
//   -> synthesis of all figures at once (synthesis.hpp) -> composite, answer key, report
#ifndef CAMO_PIPELINE_HPP
#define CAMO_PIPELINE_HPP

#include "background_warp.hpp"
#include "baselines.hpp"
#include "color.hpp"
#include "distractors.hpp"
#include "detail/draw.hpp"
#include "detail/findability.hpp"
#include "detail/json.hpp"
#include "luminance.hpp"
#include "detail/outline.hpp"
#include "detail/parallel.hpp"
#include "detail/progress.hpp"
#include "detail/quality.hpp"
#include "detail/hideability.hpp"
#include "segment.hpp"
#include "synthesis.hpp"
#include "placement.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "detail/stage_clock.hpp"

#include "detail/macro_scope.hpp"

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
/// target: the pipeline measures the normalised findability (scores.hpp) of each figure and
/// turns its clue amplitude (ClueLayout) until the score lands in the band, within 0.04 of the
/// target (detail::clue_tolerance) where the tries allow (closed loop, see
/// Options::closed_loop). `rank` 1: the figure must be the best response in the image; -1: it
/// must not be; 0: either.
struct DifficultyPreset {
    double balance;                      ///< t of LuminanceOptions::balanced: share of immersion in [0, 1]
    double distractor_ratio;             ///< share of the candidate distracting segments pasted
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
/// The smallest Gaussian of the clue at easy (Options::sharp_easy_clue), in pixels: below it the
/// clue is at the grain the texture measure reads at 1 and 2 px (on a 58 x 44 px face, cell 2,
/// the texture read 1.25 -> 1.40 at sigma 1).
inline constexpr double sharp_clue_min_sigma = 2.0;
}  // namespace detail

/// A figure to hide.
struct FigureSpec {
    Image<std::uint8_t> image;    ///< 1..4 channels
    Mask mask;                    ///< empty: the image's alpha channel (2 or 4 channels) is the mask
    Mask critical;                ///< optional, figure frame: never covered by distractors
    Placement at;                 ///< centre in background pixels, angle, scale
    bool has_difficulty = false;  ///< true: `difficulty` overrides Options::difficulty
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
    double clue = std::nan("");                ///< finite: the clue amplitude in L* (open loop; ClueLayout)
    int max_tries = 8;                         ///< findability evaluations per figure in the closed loop, in [1, 32]
    /// Distractors keep off the figure's distinguishing features: its small segments of the
    /// highest contrast to their neighbours (eyes, nose and mouth on a face). A figure's own
    /// critical mask replaces this.
    bool auto_critical = true;
    /// The closed loop puts the clue into the luminance map before synthesis too (levels of the
    /// background, predicted findability), so the texture follows the clue's luminance; the pixel
    /// clue after synthesis then only closes the rest.
    bool map_clue = true;
    /// At easy, the clue follows the figure's layout at half the findability cell, tapering to
    /// the outline over one cell (elsewhere a cell and two cells), except where the figure's place
    /// is smooth (hideability below seam_blend_below). A strong clue at the coarse scale shows as a
    /// blurred blob with a soft rim, a smudge at first glance, where the background's own shapes
    /// are sharp (the mudstone's dog, the canyon's lion face a pale glow); at half the scale it
    /// reads as the figure's shape, as the background's shadows do. On an out-of-focus
    /// background a soft shape is the background's own, and the coarse clue stays; so it does for
    /// a small figure whose half cell is below 2 px (detail::sharp_clue_min_sigma: the clue would
    /// be the figure's grain). With an explicit clue amplitude (Options::clue) at easy too.
    bool sharp_easy_clue = true;
    bool findability_scores = true;  ///< score every figure's findability (FigureReport::findability)
    FindabilityOptions findability;
    std::uint64_t seed = 1;
    int levels = 5;            ///< quantization levels of L*
    int k = 6;                 ///< immersion edges per figure segment
    bool local_area = true;    ///< local segment areas in w_I (LuminanceOptions::local_area)
    bool stretch = true;       ///< figure levels at the background's contrast (LuminanceOptions::stretch)
    bool local_labels = true;  ///< only luminances found around the figure (LuminanceOptions::local_labels)
    /// Textured labels (issue #18): a luminance level whose segments around the figure are
    /// smooth (a mean |L* - its 3 x 3 mean| below 0.4 of the one under the figure) and which is
    /// not under the figure (less than 2% of its footprint) is not offered: on the bundled
    /// sample the cat's bright parts took the cream sky's level and were synthesised from the
    /// sky, smooth cream patches in the canyon's rock (texture 1.83 -> 1.42 at easy, 1.49 ->
    /// 1.30 at hard over seeds 1-4). At least two levels stay.
    bool textured_labels = true;
    // The stage options below are used as given, except for the fields the pipeline sets from its
    // own members: segmentation.levels and figure_segmentation.levels (from `levels`),
    // synthesis.seed (from `seed`), distractors.ratio (per figure, from the preset or
    // `distractor_ratio`) and distractors.seed (per figure, from `seed`). validate() refuses any
    // of these set to something other than its default or the member's own value, so nothing
    // the caller sets is silently replaced. synthesis.stage_images is honoured together with
    // `stage_images` (both must be on for the scaffold and seam images).
    SegmentOptions segmentation;                                         ///< background segmentation
    SegmentOptions figure_segmentation = default_figure_segmentation();  ///< figure segmentation
    SynthesisOptions synthesis;
    DistractorOptions distractors;
    bool warp_background = false;  ///< MLS-warp background contours the figures protrude across
    BackgroundWarpOptions warp;
    /// Gradient-domain outline blend: within this many pixels inside each figure's outline the
    /// synthesised texture gets the harmonic offset that meets the background across the outline
    /// (Perez et al. 2003 with zero guidance on the offset: the texture itself is kept), so the
    /// outline leaves no luminance step. 0 = off (then every figure pixel is a background pixel's
    /// bytes exactly, see Result::provenance, unless the seam blend, the band match or a clue
    /// shading ran for it).
    int outline_blend = 6;
    /// The preconditioner of the Poisson solves of the seam and outline blends (issue #15):
    /// PoissonSolver::ssor is the default and the bits every golden hash was made with;
    /// PoissonSolver::multigrid solves to the same tolerance 1.6-3x faster (the seam blend at
    /// 2048^2: 1.68 -> 0.6 s; peak memory +18% there), and an image may then differ from ssor's
    /// by one 8-bit step at some pixels of the blends.
    PoissonSolver poisson_solver = PoissonSolver::ssor;
    /// Gradient-domain seam blend for smooth backgrounds (issue #18): for every figure whose
    /// place has a hideability below this, the joins of the pasted pieces and the outline carry
    /// the texture's own steps instead of the jump between two pieces (a Poisson solve over the
    /// figure that keeps every piece's own gradients, detail::blend_seams; before the outline
    /// blend). On bokeh it takes the blocky patchwork out (outline 1.3-1.7 -> 1.0); on busy
    /// backgrounds it can take fine texture off the joins, so by default it runs where the
    /// background cannot hide the figure (below min_hideability's default, 0.4).
    /// 0 = never, 1 = for every figure; in [0, 1].
    double seam_blend_below = 0.4;
    /// Also try the seam blend on every other figure, and keep it where it brings the figure's
    /// texture and outline closer to the background's own: where max(texture_ratio / 1.3,
    /// outline_ratio / 1.15) (QualityScores, after the outline blend) comes out lower with it.
    /// Among grass blades and pebbles the blend takes out the patchwork of pasted pieces (meadow
    /// texture 5.0 -> 3.9 at easy, gravel 2.1 -> 1.5); on bark or rock it would smooth the
    /// texture, and is left off. Needs quality_scores (without them only seam_blend_below decides).
    /// Each figure is chosen on its own score (with figures close together, approximately: a
    /// figure's ring can hold a near one's pixels).
    bool seam_blend_by_score = true;
    /// A fill that came out smoother than the background around it is synthesised again with the
    /// texture energy kept (SynthesisOptions::texture_weight = retry_texture_weight) and the
    /// retry kept where it scores better (the worse of texture_ratio / 1.3 and outline_ratio /
    /// 1.15, both after the seam blend of smooth places and the outline blend, as
    /// seam_blend_by_score). Each figure is chosen on its own score; a figure's ring can hold a
    /// near one's pixels, so with figures close together the choice is approximate. Smoother: the fill's finest-scale
    /// contrast against its ring, over the same on the background alone, below this (QualityScores::scales[0]). A
    /// figure segment's uniform map draws the fill to the smoothest sources: on the alps' snow a grey smudge of sky
    /// (texture 3.4 -> 1.6 at easy). 0 = never; needs quality_scores; not when synthesis.texture_weight is set already.
    double texture_retry_below = 0.9;
    double retry_texture_weight = 0.3;  ///< the texture_weight of the retry (> 0)
    /// The band match (detail/band_match.hpp): after the difficulty loop, each figure's fill gets
    /// the detail at 0.7-5.6 px that the background had where the figure lies (per band of
    /// differences of Gaussians, the gain that gives the fill the background's energy there, at
    /// most 2). Kept always on smooth places (hideability below seam_blend_below), elsewhere
    /// where it scores better (the worse of texture_ratio / 1.3 and outline_ratio / 1.15, as
    /// seam_blend_by_score, with the 3x3 contrast at 1 and 2 px against the background's own
    /// counted as texture too: grain_excess), and never where it takes a figure out of its
    /// difficulty's band. On
    /// a background out of focus it takes out the sharp steps and speckle of pasted pieces and
    /// segment edges; a smudge among sharp stones gets its detail back. Needs quality_scores.
    bool band_match = true;
    /// With the band match: where a part of a fill (a window of a 16th of the figure's box)
    /// lacks the detail the background had there, the background's own detail at 0.7-5.6 px is
    /// carried over, as luma, in the share that makes up the difference (the detail transfer,
    /// detail/band_match.hpp), and the gains raise no part beyond the background's energy there.
    /// A smooth blob in one part of a figure, which a gain for the whole figure cannot raise,
    /// gets the background's grain; the coarse layout stays the fill's. It is a second candidate
    /// beside the gains alone, chosen the same way.
    bool detail_transfer = true;
    /// Synthesis at the figure's scale (issue #18): the texture follows the luminance map only as
    /// finely as the findability score reads the layout, the cell c of the smallest figure
    /// (FindabilityOptions::cells; SynthesisOptions::map_sigma = c), and copies pieces f times
    /// the patch size, the largest f <= 4 with f * patch_size <= 3 c (structure_scale), so a
    /// stone or a tuft of grass 20-30 px across is copied whole instead of as a smudge of 7x7
    /// fragments. Over seeds 1-4 of the gallery: gravel texture at easy / medium 1.9 / 1.5 ->
    /// 1.3 / 1.2, meadow at hard 2.1 -> 1.2, the findability ladder unchanged. At easy a figure
    /// whose key features (critical mask) are 8% of it or more, as a face's eyes, nose and mouth
    /// are, has its map blurred by c / 2 only, so the layout around them stays; the key features
    /// themselves are filled again at full resolution (SynthesisInput::detail). Off (or
    /// synthesis.structure_scale or map_sigma set by the caller): the paper's 7x7 matching of
    /// the map pixel by pixel. Report::structure_scale and map_sigma give what a run used.
    bool scale_synthesis = true;
    bool quality_scores = true;  ///< score every figure (FigureReport::quality)
    /// Also score the texture each figure's layout alone costs (FigureReport::layout_texture_ratio
    /// and fill_texture_ratio; with quality_scores and findability_scores). Off by default: its
    /// reference image and one more quality score per figure cost about 3% of a run (the
    /// CLI and the gallery turn it on).
    bool layout_texture_scores = false;
    QualityOptions quality;
    bool stage_images = false;  ///< fill Result::stages
    /// Hideability (scores.hpp): each figure's place is measured and the report warns below
    /// min_hideability; the global placement search skips such places when others exist.
    HideabilityOptions hideability;
    /// What the run runs with (hooks.hpp), given unchanged to every stage it runs: the size
    /// limits (validate() checks the scene against them once; every image a stage allocates is
    /// checked too, so a raised limit holds end to end), the progress callback ((stage,
    /// fraction); return false to cancel) and the parallel-for hook of your job system (colour
    /// conversion, segmentation smoothing, patch database, k-means, quality scores; the result is
    /// byte-identical with and without it). The stages' options hold none of these.
    Context context;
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
/// A figure's difficulty: its own, or the options'.
inline Difficulty figure_difficulty(const FigureSpec& f, const Options& o) {
    return f.has_difficulty ? f.difficulty : o.difficulty;
}

inline PresetChoice choose_preset(const FigureSpec& f, const Options& o) {
    const Difficulty d = figure_difficulty(f, o);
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
    double lambda = 0;    ///< equation (3)'s lambda as used
    double balance = -1;  ///< the preset's balance t (-1: the user gave lambda)
    double distractor_ratio = 0;
    std::size_t figure_segments = 0;
    std::size_t background_segments = 0;  ///< background segments reached by its immersion edges
    std::size_t immersion_edges = 0, standout_edges = 0;
    EnergyTerms energy_original;  ///< at the figure's own luminances (l' = l^F)
    EnergyTerms energy_initial;   ///< at the swap's start
    EnergyTerms energy_final;     ///< after the swap
    int swap_sweeps = 0;
    int swap_moves = 0;
    Placement placement;  ///< as used (after any refinement by the caller)
    std::size_t distractor_candidates = 0, distractors_chosen = 0, distractor_pixels = 0;
    /// The background's hideability at the figure's place (hideability_at() of its box, in
    /// [0, 1); below Options::hideability.min_hideability the report warns); -1 for baselines.
    double hideability = -1;
    /// The seam blend ran for it (its place is smooth: Options::seam_blend_below, or it scored
    /// better so: Options::seam_blend_by_score).
    bool seam_blended = false;
    /// Its fill was synthesised again with the texture energy kept, and that was kept
    /// (Options::texture_retry_below). (Report::database_rows, mean_match_distance and the patch
    /// counts describe the first synthesis.)
    bool texture_retried = false;
    /// Its fill's fine detail was taken down to the background's own there, and that was kept
    /// (Options::band_match).
    bool band_matched = false;
    /// The band match kept carried the background's own detail over where a part of the fill
    /// lacked it (Options::detail_transfer).
    bool detail_transferred = false;
    bool warped = false;                             ///< the background was warped around this figure
    double crossing_before = 0, crossing_after = 0;  ///< outline_crossing_share (with warp_background)
    bool has_quality = false;
    QualityScores quality;
    /// The texture the figure's layout alone costs (issue #18), at the layout amplitude the
    /// result has: QualityScores::texture_ratio of the background with the figure's smoothed
    /// layout added as the pixel clue adds it (the run's ClueLayout: FigureReport::clue_sigma), nothing else
    /// changed. On a smooth background a findable layout is itself a texture change (the bokeh
    /// at easy: 2.9), on a busy one it hides (about 1). 0: not scored (Options::layout_texture_scores
    /// off, no quality scores, no findability context, or a baseline).
    double layout_texture_ratio = 0;
    /// quality.texture_ratio / max(1, layout_texture_ratio): the texture the fill adds beyond
    /// what its layout costs (1 = none; a smudge of fragments or a blocky fill: well above 1).
    double fill_texture_ratio = 0;
    std::size_t critical_pixels = 0;  ///< pixels kept clear of distractors
    bool critical_auto = false;       ///< they were chosen automatically (Options::auto_critical)
    bool has_findability = false;
    Findability findability;                              ///< of the final image (scores.hpp)
    bool closed_loop = false;                             ///< the clue amplitude was chosen by the findability loop
    double band_low = 0, band_target = 0, band_high = 0;  ///< the difficulty's band (closed loop)
    int band_rank = 0;
    bool band_reached = false;               ///< the final findability lies in the band (closed loop)
    double clue_before = 0, clue_after = 0;  ///< the layout amplitude (L*) synthesis gave and the one chosen
    /// The clue's Gaussian in pixels: the findability cell, or half of it (Options::sharp_easy_clue);
    /// also in the open loop, where a clue may not be applied; 0 without findability
    double clue_sigma = 0;
    int findability_tries = 0;  ///< findability evaluations made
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
    int structure_scale = 1;  ///< the synthesis' SynthesisOptions::structure_scale (Options::scale_synthesis)
    double map_sigma = 0;     ///< the synthesis' SynthesisOptions::map_sigma
    std::vector<std::string> warnings;
    std::string to_json() const;
};

/// Where each figure ended up (the answer key in vector form).
struct FigureKey {
    int id = 0;  ///< 1-based, the value in Result::answer_key
    Rect bbox;
    std::vector<Vec2> outline;  ///< closed polygon on pixel corners, background coordinates
};

struct StageImage {
    std::string name;  ///< file-name-like, e.g. "02_background_segments"
    Image<std::uint8_t> image;
};

struct Result {
    Image<std::uint8_t> image;       ///< the camouflage image (3 channels, background size)
    Mask answer_key;                 ///< 0 background, k for the pixels of figure k
    Image<float> target_map;         ///< the optimised luminance map the synthesis followed (L*)
    Image<std::int32_t> provenance;  ///< per figure pixel the background pixel (y*width+x) it came from, -1 elsewhere
    std::vector<FigureKey> figures;
    std::vector<StageImage> stages;
    Report report;
};

/// An upper estimate of the peak memory (bytes) camouflage() needs for a scene: per background
/// pixel the colour planes, segmentations, maps and synthesis state (about 90 bytes), per figure
/// and background pixel its placed planes (12 bytes), the patch database, and a fixed part.
/// Measured peaks (camo-bench, resident set, the caller's images included): 57 MiB at 512x512
/// and 403 MiB at 2048x2048 with one figure of 200 / 800 px; this estimate gives 239 and
/// 1023 MiB there (the trials and the band match counted as if all were alive at once).
inline double estimate_peak_bytes(const Scene& scene, const Options& opt);

/// Checks a scene and options without running anything (returns the error, never throws).
inline Status validate(const Scene& scene, const Options& opt);

/// Runs the whole pipeline. Errors as everywhere (camo::Error, or the Status in no-exceptions
/// mode); a cancelled run returns Errc::cancelled and no partial result.
inline Expected<Result> camouflage(const Scene& scene, const Options& opt);

/// The scene made by one of the paper's Figure 3 baselines instead of camo (figures one after
/// another, each into the result of the previous): the image, the answer key, the figure keys and
/// a report with the quality scores, for comparison with camouflage().
inline Expected<Result> camouflage_baseline(const Scene& scene, Baseline method, const Options& opt);

/// camouflage() that never throws: errors come back in the Expected in both modes.
inline Expected<Result> try_camouflage(const Scene& scene, const Options& opt);

/// The result dimmed, each figure outlined and numbered (for people checking the answer).
inline Image<std::uint8_t> answer_overlay(const Result& r);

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
        if (seed != opt_.seed) db_valid_ = retry_db_valid_ = detail_db_valid_ = false;
        opt_.seed = seed;
    }
    void set_stage_images(bool on) { opt_.stage_images = on; }
    void set_progress(ProgressFn fn) { opt_.context.progress = std::move(fn); }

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
    /// Which of a figure's clues a run uses (Options::sharp_easy_clue): 0 or 1.
    std::size_t clue_kind(std::size_t i) const;
    const ClueLayout& clue(std::size_t i) const { return clue_[i][clue_kind(i)]; }
    const detail::LayoutReference& layout_ref(std::size_t i) const { return layout_ref_[i][clue_kind(i)]; }
    // run(): the steps of a run, in order (each returns its error; run() raises it once)
    Expected<Result> run_impl();
    double start_report(Report& rep) const;
    Status run_luminance(detail::Progress& progress, Image<float>& target, Report& rep);
    Status blend_smooth_figures(SynthesisResult& sr, Report& rep, detail::StageClock& clock);
    Status retry_smooth_fills(SynthesisResult& sr, const Image<float>& target, detail::StageClock& clock, Report& rep,
                              detail::Progress& progress);
    Expected<Image<std::uint8_t>> finished_copy(const SynthesisResult& r) const;
    SynthesisOptions synthesis_options() const;
    SynthesisInput synthesis_input(const Image<float>& target) const;
    Status mark_keep_smooth();
    bool feature_rich_at_easy(std::size_t i) const;
    std::vector<std::uint8_t> smooth_places() const;
    Expected<Mask> figures_mask(const std::vector<std::uint8_t>& which) const;
    template <class T>
    void take_figures(Image<T>& dst, const Image<T>& src, const std::vector<std::uint8_t>& which) const;
    Status blend_outlines(SynthesisResult& sr, Report& rep, detail::StageClock& clock, detail::Progress& progress);
    Status blend_where_better(SynthesisResult& sr, const Image<std::uint8_t>& unblended, Report& rep);
    Status score_findability(std::size_t i, const Image<std::uint8_t>& img, FigureReport& fr) const;
    /// Which of the band match's candidates (Options::band_match, detail_transfer) figure i
    /// keeps: 0 the result as it is, 1 the gains alone, 2 with the detail transfer (null: none).
    Status choose_band_match(std::size_t i, const Image<std::uint8_t>& now, const Image<std::uint8_t>* gained,
                             const Image<std::uint8_t>* moved, const FigureReport& fr, std::uint8_t& take) const;
    /// The band match (Options::band_match) of every figure, kept where it scores better (after
    /// the difficulty loop; the findability of a figure in its band stays in it).
    Status match_bands_where_better(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                    detail::Progress& progress);
    FigureReport figure_report(std::size_t i, const PresetChoice& choice, const DistractorPlan& plan,
                               std::size_t changed) const;
    Expected<SynthesisResult> run_synthesis(const Image<float>& target, detail::StageClock& clock, Report& rep);
    Status run_difficulty(detail::Progress& progress, detail::StageClock& clock, Image<std::uint8_t>& img, Report& rep);
    Status run_quality(detail::Progress& progress, detail::StageClock& clock, const Image<std::uint8_t>& img,
                       Report& rep);
    // per figure: FigureReport::layout_texture_ratio and fill_texture_ratio (detail::layout_texture_ratio)
    Status score_layout_texture(const Image<std::uint8_t>& img, Report& rep);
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
    std::vector<QualityContext> quality_;   // per figure (with quality_scores): made from its mask and own L*
    std::vector<FindabilityContext> find_;  // per figure (with findability_scores; empty: no layout to find)
    // per figure, beside find_: the clue at the findability cell [0] and at half of it [1]
    // (Options::sharp_easy_clue; clue() chooses), each with its reference (score_layout_texture)
    std::vector<std::array<ClueLayout, 2>> clue_;
    std::vector<std::array<detail::LayoutReference, 2>> layout_ref_;
    Image<std::uint8_t> layout_scratch_;       // a copy of bg_rgb_ (score_layout_texture), kept between runs
    std::vector<Rect> cells_box_;              // per figure: the findability cells around its clue box
    std::vector<std::vector<float>> cells_L_;  // ... and the background's L* over them (the map clue's prediction)
    std::vector<std::uint8_t> critical_auto_;  // per figure: its critical mask was chosen automatically
    std::vector<double> hide_;                 // per figure: the background's hideability at its place
    std::vector<std::size_t> critical_count_;  // per figure: pixels of its critical mask
    std::vector<double> feature_share_;        // per figure: its critical pixels over its pixels
    std::vector<std::vector<Vec2>> outlines_;  // per figure: its traced outline (FigureKey::outline)
    Rect region_box_;                          // mask_bbox(region_)
    std::vector<std::pair<bool, std::pair<double, double>>> warp_;  // per figure: warped, crossing before/after
    Image<std::uint8_t> warp_stage_;                                // the handles drawn on the warped background
    std::vector<std::pair<std::string, double>> prepare_ms_;
    std::vector<std::string> prepare_warnings_;
    bool first_run_ = true;
    PatchDatabase db_;
    bool db_valid_ = false;
    Mask detail_;              // the figures' critical masks together (SynthesisInput::detail; empty if none)
    Mask keep_smooth_;         // this run's SynthesisInput::keep_smooth (empty if none)
    PatchDatabase detail_db_;  // its full-resolution database (Options::scale_synthesis)
    bool detail_db_valid_ = false;
    PatchDatabase retry_db_;  // with the texture energies (Options::texture_retry_below)
    bool retry_db_valid_ = false;
};

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

// the implementation, by concern
#include "detail/report_json.hpp"
#include "detail/band_match.hpp"
#include "detail/pipeline_checks.hpp"
#include "detail/outline_blend.hpp"
#include "detail/key_features.hpp"
#include "detail/session_prepare.hpp"
#include "detail/difficulty_loop.hpp"
#include "detail/stage_images.hpp"
#include "detail/session_run.hpp"
#include "detail/baseline_pipeline.hpp"

#endif  // CAMO_PIPELINE_HPP
