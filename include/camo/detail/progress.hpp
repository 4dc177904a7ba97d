// camo - progress reporting and cancellation for long stages (the callback: hooks.hpp).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_PROGRESS_HPP
#define CAMO_DETAIL_PROGRESS_HPP

#include "../error.hpp"
#include "../hooks.hpp"

#include <functional>

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

/// Wraps an optional ProgressFn; report() returns a cancelled Status once the callback says stop.
class Progress {
public:
    Progress() = default;
    explicit Progress(const ProgressFn* fn) : fn_(fn && *fn ? fn : nullptr) {}
    Status report(const char* stage, double fraction) {
        if (cancelled_) return cancelled_status(stage);
        if (fn_ && !(*fn_)(stage, fraction < 0 ? 0 : (fraction > 1 ? 1 : fraction))) {
            cancelled_ = true;
            return cancelled_status(stage);
        }
        return Status();
    }
    bool cancelled() const noexcept { return cancelled_; }

private:
    static Status cancelled_status(const char* stage) {
        return error(Errc::cancelled, "cancelled by the progress callback during stage '", stage, "'");
    }
    const ProgressFn* fn_ = nullptr;
    bool cancelled_ = false;
};

}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_PROGRESS_HPP
