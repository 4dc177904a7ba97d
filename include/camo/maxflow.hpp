// camo - maxflow (being written)
#pragma once
#include "config.hpp"
