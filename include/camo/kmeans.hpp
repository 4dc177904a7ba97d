// camo - kmeans (being written)
#pragma once
#include "config.hpp"
