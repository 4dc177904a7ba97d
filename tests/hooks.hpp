// Parallel-for hooks for the tests: real threads where the platform has them (Emscripten without
// -pthread has none: there they run the tasks on the calling thread in a scrambled order).
#ifndef CAMO_TESTS_HOOKS_HPP
#define CAMO_TESTS_HOOKS_HPP

#include <camo/camo.hpp>

#include <atomic>
#include <cstddef>
#include <functional>
#include <vector>

// Real threads wherever the platform has them; Emscripten without -pthread has none, so there
// the "thread" hooks run the tasks on the calling thread in a scrambled order instead.
#if defined(__EMSCRIPTEN__) && !defined(__EMSCRIPTEN_PTHREADS__)
#define CAMO_TEST_THREADS 0
#else
#define CAMO_TEST_THREADS 1
#endif

#if CAMO_TEST_THREADS
#include <thread>
#endif

namespace camo_test {

#if CAMO_TEST_THREADS
// Dynamic scheduling over `threads` threads (the calling one included): tasks are taken from an
// atomic counter, so the order and the thread of each task vary from run to run.
inline camo::ParallelFor thread_hook(int threads, std::atomic<int>* calls = nullptr) {
    return [threads, calls](std::size_t count, const std::function<void(std::size_t)>& task) {
        if (calls) ++*calls;
        std::atomic<std::size_t> next{0};
        auto work = [&] {
            for (std::size_t i; (i = next.fetch_add(1)) < count;) task(i);
        };
        std::vector<std::thread> pool;
        for (int t = 1; t < threads; ++t) pool.emplace_back(work);
        work();
        for (std::thread& t : pool) t.join();
    };
}

// Static interleaving: thread t runs tasks t, t + threads, ... (the last ones first).
inline camo::ParallelFor strided_hook(int threads) {
    return [threads](std::size_t count, const std::function<void(std::size_t)>& task) {
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t)
            pool.emplace_back([&, t] {
                std::vector<std::size_t> mine;
                for (std::size_t i = std::size_t(t); i < count; i += std::size_t(threads)) mine.push_back(i);
                for (std::size_t k = mine.size(); k-- > 0;) task(mine[k]);
            });
        for (std::thread& t : pool) t.join();
    };
}
#else
inline camo::ParallelFor scrambled_hook(int threads, bool backwards, std::atomic<int>* calls = nullptr) {
    return [threads, backwards, calls](std::size_t count, const std::function<void(std::size_t)>& task) {
        if (calls) ++*calls;
        for (int t = 0; t < threads; ++t) {
            std::vector<std::size_t> mine;
            for (std::size_t i = std::size_t(t); i < count; i += std::size_t(threads)) mine.push_back(i);
            for (std::size_t k = 0; k < mine.size(); ++k) task(mine[backwards ? mine.size() - 1 - k : k]);
        }
    };
}
inline camo::ParallelFor thread_hook(int threads, std::atomic<int>* calls = nullptr) {
    return scrambled_hook(threads, false, calls);
}
inline camo::ParallelFor strided_hook(int threads) { return scrambled_hook(threads, true); }
#endif


}  // namespace camo_test

#endif
