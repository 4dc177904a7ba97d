// camo - the caller's hooks: a parallel-for (game engines bring their own job systems), a
// progress callback that can cancel, and the size limits; together they are the Context that
// every stage takes as its last argument (and Options::context for the pipeline).
//
// The library never starts threads. A caller that wants the heavy stages spread over cores sets
// Context::parallel to a ParallelFor: a function that runs
// `task(i)` once for every i in [0, count), in any order and on any threads, and returns when all
// have finished. An engine forwards that to its job system; tests use a plain loop or std::thread.
//
// Same pixels with and without the hook: the library cuts every parallel loop into chunks whose
// boundaries depend only on the problem size (never on the hook, the thread count or timing),
// each chunk writes only its own outputs, and every reduction (sums, minima) is done per chunk and
// then combined in chunk order on the calling thread, or kept in the serial order altogether
// (each output's floating-point sum is formed in the same order as without the hook). A loop run
// through the hook therefore gives bit-identical results to the same loop run serially.
//
// Requirements on the hook: every task is run exactly once before the hook returns, and the
// hook's return happens after every task (a join, a wait on a counter: any synchronisation that
// makes the tasks' writes visible to the caller). Tasks may run concurrently, so they must not be
// run re-entrantly on a thread already inside one of its tasks unless the job system supports
// nested waits. Tasks do not throw: a chunk's failure is recorded (a Status; in exceptions mode
// an exception such as std::bad_alloc is caught on the worker) and reported by the library on
// the calling thread after the hook returns, the first failing chunk in chunk order. A hook that
// returns without running some task is reported as Errc::internal. Progress callbacks are only
// ever called on the calling thread, between hook calls. Under -fno-exceptions nothing changes.
//
// Cost: a loop of one chunk runs without the hook, and loops that repeat many times with little
// work each (the k-means++ seeding steps) call the hook only while a step is worth about 0.2 ms
// of serial work, so a hook costing some microseconds per call (a job system, a thread pool)
// pays off; a hook that starts threads on every call (tens of microseconds) gains less.
// SPDX-License-Identifier: MIT
#ifndef CAMO_HOOKS_HPP
#define CAMO_HOOKS_HPP

#include "config.hpp"
#include "image.hpp"

#include <cstddef>
#include <functional>

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

/// Runs task(0) ... task(count - 1), each exactly once, possibly concurrently, and returns when
/// all are done. Empty = serial (the library runs the tasks itself, in order).
using ParallelFor = std::function<void(std::size_t count, const std::function<void(std::size_t)>& task)>;

/// Called by long stages with the stage name and the fraction done in [0, 1] of that stage.
/// Return false to cancel: the running call then stops and reports Errc::cancelled, leaving no
/// partial result. May be called from the thread that runs the stage only.
using ProgressFn = std::function<bool(const char* stage, double fraction)>;

/// What a call runs with, as opposed to what it computes: one value for every stage (the last
/// argument of each, defaulted) and the pipeline (Options::context), passed down unchanged to
/// every stage a call runs, so a hook, a callback or a raised limit holds end to end. None of it
/// changes a result: the same inputs give the same bytes with any hook and any callback that
/// does not cancel; a limit either admits the inputs or refuses them. (Calls that only allocate,
/// Image::create, binarize and place_figure, take the Limits alone.)
struct Context {
    /// Optional parallel-for (above) for the heavy loops: colour conversion, segmentation
    /// smoothing, patch database and index, k-means, MLS maps, quality scores. Empty = serial.
    ParallelFor parallel;
    /// Optional progress callback (above); return false to cancel. Stage names are the ones the
    /// report's timings use ("colour", "segmentation", "synthesis", "kmeans", ...).
    ProgressFn progress;
    /// Size limits every input and every image a call allocates is checked against.
    Limits limits;
};

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

#endif  // CAMO_HOOKS_HPP
