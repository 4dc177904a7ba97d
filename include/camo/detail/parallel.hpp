// camo - the parallel-for hook's chunking (the hook itself and its contract: hooks.hpp).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_PARALLEL_HPP
#define CAMO_DETAIL_PARALLEL_HPP

#include "../error.hpp"
#include "../hooks.hpp"

#include <cstddef>
#include <functional>
#include <type_traits>
#include <utility>
#include <vector>
#if !CAMO_NOEXCEPTION
#include <exception>
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

/// Chunks of [0, n) of `grain` items each (the last may be shorter): boundaries depend on n and
/// grain only, never on the hook.
struct Chunks {
    std::size_t n = 0, grain = 1;
    Chunks(std::size_t n_, std::size_t grain_) : n(n_), grain(grain_ ? grain_ : 1) {}
    std::size_t count() const noexcept { return n / grain + (n % grain != 0 ? 1 : 0); }
    std::size_t begin(std::size_t c) const noexcept { return c * grain; }
    std::size_t end(std::size_t c) const noexcept {
        const std::size_t b = c * grain;
        return n - b > grain ? b + grain : n;
    }
};

/// Runs body(chunk, begin, end) for every chunk of [0, n) in pieces of `grain`, through the hook
/// when one is set (and there is more than one chunk), else serially in chunk order. The body
/// returns void or a Status. Returns the Status of the first failing chunk in chunk order
/// (serially: the chunks after a failure are not run), or Errc::internal when the hook returned
/// without running every task. In exceptions mode an exception thrown by a chunk is caught on
/// its thread and rethrown here, after the hook returned (the first one in chunk order).
template <class Body>
Status parallel_chunks(const ParallelFor& hook, std::size_t n, std::size_t grain, Body&& body) {
    using R = decltype(body(std::size_t(0), std::size_t(0), std::size_t(0)));
    constexpr bool has_status = std::is_same<std::decay_t<R>, Status>::value;
    static_assert(has_status || std::is_void<R>::value, "parallel_chunks: the body must return void or Status");
    const Chunks ch(n, grain);
    const std::size_t count = ch.count();
    if (count == 0) return Status();
    if (!hook || count == 1) {
        for (std::size_t c = 0; c < count; ++c) {
            if constexpr (has_status) {
                Status s = body(c, ch.begin(c), ch.end(c));
                if (!s.ok()) return s;
            } else {
                body(c, ch.begin(c), ch.end(c));
            }
        }
        return Status();
    }
    std::vector<Status> status(has_status ? count : 0);
    std::vector<unsigned char> done(count, 0);  // one byte per chunk: no two tasks share one
#if !CAMO_NOEXCEPTION
    std::vector<std::exception_ptr> thrown(count);
#endif
    const std::function<void(std::size_t)> task = [&](std::size_t c) {
        if (c >= count) return;
#if !CAMO_NOEXCEPTION
        try {
#endif
            if constexpr (has_status)
                status[c] = body(c, ch.begin(c), ch.end(c));
            else
                body(c, ch.begin(c), ch.end(c));
#if !CAMO_NOEXCEPTION
        } catch (...) {
            thrown[c] = std::current_exception();
        }
#endif
        done[c] = 1;
    };
    hook(count, task);
    for (std::size_t c = 0; c < count; ++c) {
#if !CAMO_NOEXCEPTION
        if (thrown[c]) std::rethrow_exception(thrown[c]);
#endif
        if (!done[c])
            return error(Errc::internal, "the parallel hook returned without running task ", c, " of ", count,
                         ": a ParallelFor must run every task exactly once before it returns");
        if constexpr (has_status)
            if (!status[c].ok()) return std::move(status[c]);
    }
    return Status();
}

/// Per-chunk values folded in chunk order on the calling thread: part(chunk, begin, end) returns
/// a T (computed through the hook), then acc = fold(acc, value) for chunk 0, 1, ... The result is
/// the same for every hook (and without one), as long as part depends on its chunk only.
template <class T, class Part, class Fold>
Status parallel_reduce(const ParallelFor& hook, std::size_t n, std::size_t grain, T& acc, Part&& part, Fold&& fold) {
    std::vector<T> values(Chunks(n, grain).count());
    Status s = parallel_chunks(hook, n, grain,
                               [&](std::size_t c, std::size_t b, std::size_t e) { values[c] = part(c, b, e); });
    if (!s.ok()) return s;
    for (T& v : values) acc = fold(std::move(acc), std::move(v));
    return Status();
}

}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_PARALLEL_HPP
