// camo - graph (being written)
#pragma once
#include "config.hpp"
