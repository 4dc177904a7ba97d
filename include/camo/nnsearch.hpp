// camo - nnsearch (being written)
#pragma once
#include "config.hpp"
