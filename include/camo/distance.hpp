// camo - distance (being written)
#pragma once
#include "config.hpp"
