// camo - warp (being written)
#pragma once
#include "config.hpp"
