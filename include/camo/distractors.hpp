// camo - distracting segments (paper section 5, "Adding distracting segments").
// SPDX-License-Identifier: MIT
//
// After the luminance optimisation, background segments that lie wholly or partly under a figure
// are copied onto the figure's optimised map: inside the figure, the pixels of a chosen segment
// take that segment's background level. Their outlines cut across the figure's own segment
// boundaries, so the figure's shape is harder to find.
//
// Which segments are candidates. The segmentation must be of the whole background (not cropped
// by the figures): a segment's "footprint" is the set of its pixels inside the figure mask. A
// segment is a candidate when
//  * its paintable footprint (footprint minus critical pixels) has at least
//    max(min_overlap_pixels, ceil(min_overlap_fraction * figure pixels)) pixels: specks are
//    ignored, they would only add noise the synthesis cannot follow;
//  * its footprint is at most max_segment_fraction_of_figure * figure pixels: a segment that
//    covers most of the figure would replace the figure's map wholesale (the paper notes that
//    "larger-area segments" change the result noticeably), not distract from it;
//  * with skip_segments_touching_critical, its footprint does not touch the critical mask.
// Both wholly covered segments and segments that reach out of the figure qualify.
//
// Nesting. The candidates (in ascending id order) are shuffled by a Fisher-Yates shuffle driven
// by detail::Rng(seed); the chosen ones are the first round(ratio * n) of that order. The order does
// not depend on the ratio, so with the same seed the easy (0.5), medium (0.8) and hard (1.0) sets
// are nested: each is a prefix of the next.
//
// Critical regions. Pixels of the critical mask are never painted (the rest of a segment that
// reaches into the critical region is still painted, unless skip_segments_touching_critical is
// set, which drops such segments altogether). Background segments are disjoint, so the painted
// pixels of different segments never compete and the painting order is irrelevant.
#ifndef CAMO_DISTRACTORS_HPP
#define CAMO_DISTRACTORS_HPP

#include "error.hpp"
#include "image.hpp"
#include "detail/random.hpp"
#include "segment.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

struct DistractorOptions {
    double ratio = 0.8;                   ///< share of the candidates pasted, in [0, 1]
    std::uint64_t seed = 1;               ///< drives the candidate order
    double min_overlap_fraction = 0.002;  ///< smallest paintable footprint, share of the figure's pixels
    int min_overlap_pixels = 16;          ///< smallest paintable footprint in pixels
    /// Largest footprint, share of the figure's pixels. On the bundled sample (85 background
    /// segments, 12 under the cat) 0.35 let a 31% and an 18% segment in, and ratio 0.5 repainted
    /// half the figure; 0.15 keeps the distractors to breaking boundaries.
    double max_segment_fraction_of_figure = 0.15;
    bool skip_segments_touching_critical = false;  ///< drop segments whose footprint meets the critical mask
};

struct DistractorPlan {
    /// Candidate background segment ids in the seeded order (see the top of this file).
    std::vector<std::int32_t> candidates;
    /// Footprint (pixels inside the figure) of each candidate, parallel to `candidates`.
    std::vector<std::size_t> footprint;
    /// The chosen ids: the first round(ratio * candidates.size()) candidates, in the same order.
    std::vector<std::int32_t> chosen;
    /// 255 where a pixel is to be painted (figure pixel of a chosen segment, not critical).
    Mask painted;
    std::size_t pixels_painted = 0;
    std::size_t figure_pixels = 0;
};

namespace detail {

inline Status check_distractor_options(const DistractorOptions& o) {
    CAMO_DETAIL_CHECK(check_range("ratio", o.ratio, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_range("min_overlap_fraction", o.min_overlap_fraction, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_range("max_segment_fraction_of_figure", o.max_segment_fraction_of_figure, 0.0, 1.0));
    if (o.min_overlap_pixels < 0)
        return error(Errc::invalid_argument, "min_overlap_pixels = ", o.min_overlap_pixels,
                     " is not allowed: must be >= 0");
    return Status();
}

}  // namespace detail

/// Checks every rule of DistractorOptions (returns the error, never raises); the fields are
/// named "prefix.field" for a non-empty prefix (the pipeline's "distractors").
inline Status check(const DistractorOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_distractor_options(o));
}

namespace detail {

/// Number of the first candidates chosen for a ratio: round(ratio * n), monotone in ratio.
inline std::size_t distractor_count(double ratio, std::size_t n) {
    const double k = std::floor(ratio * static_cast<double>(n) + 0.5);
    if (!(k > 0)) return 0;
    return std::min(n, static_cast<std::size_t>(k));
}

/// The engine of plan_distractors(): checks its arguments, returns its error (never raises).
inline Expected<DistractorPlan> plan_distractors_impl(const Segmentation& background_full,
                                                      const ConstImageView<std::uint8_t>& figure_mask,
                                                      const ConstImageView<std::uint8_t>& critical,
                                                      const DistractorOptions& options) {
    CAMO_DETAIL_CHECK(check_distractor_options(options));
    CAMO_DETAIL_CHECK(check_segmentation("background_full", background_full));
    const ConstImageView<std::int32_t> labels = background_full.labels.cview();
    CAMO_DETAIL_CHECK(check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "figure_mask", figure_mask));
    if (!critical.empty()) {
        CAMO_DETAIL_CHECK(check_view("critical", critical, 1u << 1));
        CAMO_DETAIL_CHECK(check_same_size("figure_mask", figure_mask, "critical", critical));
    }
    const Rect box = mask_bbox(figure_mask);
    if (box.empty()) return error(Errc::empty_input, "figure_mask has no nonzero pixel: no figure to distract from");
    CAMO_DETAIL_CHECK(check_labels("background_full", background_full, box));
    const std::size_t ns = background_full.size();
    std::vector<std::size_t> foot(ns, 0), paintable(ns, 0);
    std::vector<std::uint8_t> touches(ns, 0);
    std::size_t nf = 0;
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* m = figure_mask.row(y);
        const std::int32_t* l = labels.row(y);
        const std::uint8_t* c = critical.empty() ? nullptr : critical.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!m[x]) continue;
            const std::int32_t id = l[x];
            if (id < 0)
                return error(Errc::invalid_argument, "background_full has label -1 at figure pixel (", x, ", ", y,
                             "): pass the segmentation of the whole background, not one cropped by the figures");
            ++nf;
            const std::size_t s = static_cast<std::size_t>(id);
            ++foot[s];
            if (c && c[x])
                touches[s] = 1;
            else
                ++paintable[s];
        }
    }
    const double fnf = static_cast<double>(nf);
    const double min_px =
        std::max(static_cast<double>(options.min_overlap_pixels), std::ceil(options.min_overlap_fraction * fnf));
    const double max_px = options.max_segment_fraction_of_figure * fnf;
    DistractorPlan plan;
    plan.figure_pixels = nf;
    for (std::size_t s = 0; s < ns; ++s) {
        if (foot[s] == 0) continue;
        if (static_cast<double>(paintable[s]) < min_px || paintable[s] == 0) continue;
        if (static_cast<double>(foot[s]) > max_px) continue;
        if (options.skip_segments_touching_critical && touches[s]) continue;
        plan.candidates.push_back(static_cast<std::int32_t>(s));
    }
    Rng rng(options.seed);
    for (std::size_t i = plan.candidates.size(); i > 1; --i) {
        const std::size_t j = static_cast<std::size_t>(rng.below(i));
        std::swap(plan.candidates[i - 1], plan.candidates[j]);
    }
    for (std::int32_t id : plan.candidates) plan.footprint.push_back(foot[static_cast<std::size_t>(id)]);
    const std::size_t k = distractor_count(options.ratio, plan.candidates.size());
    plan.chosen.assign(plan.candidates.begin(), plan.candidates.begin() + static_cast<std::ptrdiff_t>(k));
    std::vector<std::uint8_t> is_chosen(ns, 0);
    for (std::int32_t id : plan.chosen) is_chosen[static_cast<std::size_t>(id)] = 1;
    plan.painted = image_like<std::uint8_t>(figure_mask, 1, 0);
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* m = figure_mask.row(y);
        const std::int32_t* l = labels.row(y);
        const std::uint8_t* c = critical.empty() ? nullptr : critical.row(y);
        std::uint8_t* p = plan.painted.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!m[x] || (c && c[x]) || !is_chosen[static_cast<std::size_t>(l[x])]) continue;
            p[x] = 255;
            ++plan.pixels_painted;
        }
    }
    return plan;
}

/// The engine of apply_distractors(): checks its arguments, returns its error (never raises).
inline Expected<std::size_t> apply_distractors_impl(const DistractorPlan& plan, const Segmentation& background_full,
                                                    const ImageView<float>& target_map) {
    CAMO_DETAIL_CHECK(check_segmentation("background_full", background_full));
    const ConstImageView<std::int32_t> labels = background_full.labels.cview();
    CAMO_DETAIL_CHECK(check_view("target_map", target_map, 1u << 1));
    CAMO_DETAIL_CHECK(
        check_same_size("background_full labels", labels, "target_map", ConstImageView<float>(target_map)));
    CAMO_DETAIL_CHECK(check_view("plan.painted", plan.painted.cview(), 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "plan.painted", plan.painted.cview()));
    const Rect box = mask_bbox(plan.painted.cview());
    if (box.empty()) return std::size_t(0);
    CAMO_DETAIL_CHECK(check_labels("background_full", background_full, box));
    for (int y = box.y; y < box.bottom(); ++y) {  // check first: nothing is written on an error
        const std::uint8_t* p = plan.painted.row(y);
        const std::int32_t* l = labels.row(y);
        for (int x = box.x; x < box.right(); ++x)
            if (p[x] && l[x] < 0)
                return error(Errc::invalid_argument, "plan.painted marks pixel (", x, ", ", y,
                             ") which background_full does not label: the plan was made for another segmentation");
    }
    std::size_t changed = 0;
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* p = plan.painted.row(y);
        const std::int32_t* l = labels.row(y);
        float* t = target_map.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!p[x]) continue;
            const float v = background_full.segments[static_cast<std::size_t>(l[x])].value;
            changed += t[x] != v;
            t[x] = v;
        }
    }
    return changed;
}

}  // namespace detail

/// Plans the distracting segments of one figure: the candidates of `background_full` (the
/// segmentation of the whole, uncut background) under `figure_mask`, their seeded order and the
/// chosen prefix (see the top of this file). `critical` (same frame, may be empty) is never
/// painted. All images are in the background frame.
/// Errors: a bad segmentation, masks that are empty, multi-channel or of another size, a figure
/// mask without a pixel or with a pixel the segmentation does not label, options out of range
/// (ratio NaN or outside [0, 1], fractions outside [0, 1], min_overlap_pixels < 0).
inline Expected<DistractorPlan> plan_distractors(const Segmentation& background_full,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<std::uint8_t>& critical,
                                                 const DistractorOptions& options = {}) {
    return detail::raise(detail::plan_distractors_impl(background_full, figure_mask, critical, options));
}

/// Paints a plan onto the optimised target map (L*, background frame): every painted pixel takes
/// the level value (Segment::value) of its background segment. Returns the number of pixels whose
/// value changed. Errors: a bad segmentation, an empty or multi-channel target map, a plan or map
/// of another size than the segmentation, a painted pixel the segmentation does not label.
inline Expected<std::size_t> apply_distractors(const DistractorPlan& plan, const Segmentation& background_full,
                                               const ImageView<float>& target_map) {
    return detail::raise(detail::apply_distractors_impl(plan, background_full, target_map));
}

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_DISTRACTORS_HPP
