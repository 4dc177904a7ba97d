// camo - pca (being written)
#pragma once
#include "config.hpp"
