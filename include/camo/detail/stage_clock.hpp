// camo - per-stage wall-clock timings of the report (CAMO_NO_CLOCK: all zero).
// SPDX-License-Identifier: MIT
//
// Part of the pipeline (pipeline.hpp includes it; not a public header).
#ifndef CAMO_DETAIL_STAGE_CLOCK_HPP
#define CAMO_DETAIL_STAGE_CLOCK_HPP

#include "../config.hpp"

#ifndef CAMO_NO_CLOCK
#include <chrono>
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

class StageClock {
public:
    StageClock() : start_(now()), last_(start_) {}
    /// Milliseconds since the previous lap.
    double lap() {
        const double t = now();
        const double d = t - last_;
        last_ = t;
        return d;
    }
    double total() const { return now() - start_; }

private:
    static double now() {
#ifndef CAMO_NO_CLOCK
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
#else
        return 0.0;
#endif
    }
    double start_, last_;
};

}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_STAGE_CLOCK_HPP
