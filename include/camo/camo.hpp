// camo - camouflage images (Chu et al., "Camouflage Images", SIGGRAPH 2010), header-only C++17.
// SPDX-License-Identifier: MIT
// The umbrella header: includes every public header (the engine under detail/ comes with them).
#ifndef CAMO_CAMO_HPP
#define CAMO_CAMO_HPP

#include "config.hpp"
#include "error.hpp"
#include "hooks.hpp"
#include "image.hpp"
#include "color.hpp"
#include "placement.hpp"
#include "segment.hpp"
#include "luminance.hpp"
#include "synthesis.hpp"
#include "distractors.hpp"
#include "background_warp.hpp"
#include "scores.hpp"
#include "baselines.hpp"
#include "pipeline.hpp"
#include "placement_search.hpp"

#endif  // CAMO_CAMO_HPP
