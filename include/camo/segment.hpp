// camo - segment (being written)
#pragma once
#include "config.hpp"
