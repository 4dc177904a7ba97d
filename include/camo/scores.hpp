// camo - how well a figure is hidden and how findable it is: the measures of the report.
// SPDX-License-Identifier: MIT
//
//  * quality (detail/quality.hpp): QualityOptions, QualityScores, score_figure() and the reusable
//    QualityContext: immersion (texture against the ring around the figure), outline (the edge
//    across it) and recognisability (the figure's layout kept).
//  * findability (detail/findability.hpp): FindabilityOptions, Findability, score_findability()
//    and FindabilityContext / ClueLayout: how strongly the figure's layout stands out at its place
//    against everywhere else, normalised between nothing pasted (0) and the figure pasted (1),
//    the score difficulty aims at.
//  * hideability (detail/hideability.hpp): HideabilityOptions, hideability_map(),
//    hideability_at(): how much texture the background has at a figure's feature scale, i.e.
//    whether a place can hide the figure at all.
#ifndef CAMO_SCORES_HPP
#define CAMO_SCORES_HPP

#include "detail/quality.hpp"
#include "detail/findability.hpp"
#include "detail/hideability.hpp"

#endif  // CAMO_SCORES_HPP
