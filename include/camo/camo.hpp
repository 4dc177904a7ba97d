// camo - camouflage images (Chu et al., "Camouflage Images", SIGGRAPH 2010), header-only C++17.
// SPDX-License-Identifier: MIT
// The umbrella header: includes every stage.
#ifndef CAMO_CAMO_HPP
#define CAMO_CAMO_HPP

#include "config.hpp"
#include "error.hpp"
#include "random.hpp"
#include "progress.hpp"
#include "parallel.hpp"
#include "image.hpp"
#include "geometry.hpp"
#include "sample.hpp"
#include "color.hpp"
#include "transform.hpp"
#include "maxflow.hpp"
#include "labeling.hpp"
#include "segment.hpp"
#include "distance.hpp"
#include "graph.hpp"
#include "pca.hpp"
#include "kmeans.hpp"
#include "nnsearch.hpp"
#include "warp.hpp"
#include "json.hpp"
#include "draw.hpp"
#include "outline.hpp"
#include "luminance.hpp"
#include "synthesis.hpp"
#include "distractors.hpp"
#include "bgwarp.hpp"
#include "quality.hpp"
#include "findability.hpp"
#include "baselines.hpp"
#include "pipeline.hpp"
#include "search.hpp"

#endif  // CAMO_CAMO_HPP
