// Shared includes for the test files: the library (multi-header or single header) and doctest.
#ifndef CAMO_TEST_HPP
#define CAMO_TEST_HPP
#include <camo/camo.hpp>
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace camo_test {
inline camo::Status status_of(const camo::Status& s) { return s; }
template <class T>
camo::Status status_of(const camo::Expected<T>& e) {
    return e.status();
}
/// The Expected of a call, whether the call throws its error (exceptions mode) or returns it.
template <class F>
auto expected_of(F&& f) -> decltype(f()) {
#if !CAMO_NOEXCEPTION
    try {
        return f();
    } catch (const camo::Error& e) {
        return e.status();
    }
#else
    return f();
#endif
}
/// check(o) refuses o with invalid_argument and a message starting "field = ", and check(o, "p")
/// with one starting "p.field = "; returns check(o) for further checks.
template <class Options>
camo::Status check_refuses(const Options& o, const std::string& field) {
    using camo::check;  // (and the engine's own, camo::detail::check, by argument-dependent lookup)
    const camo::Status plain = check(o);
    CHECK(plain.code() == camo::Errc::invalid_argument);
    CHECK_MESSAGE(plain.message().rfind(field + " = ", 0) == 0, plain.message());
    const camo::Status pre = check(o, "p");
    CHECK(pre.code() == camo::Errc::invalid_argument);
    CHECK_MESSAGE(pre.message().rfind("p." + field + " = ", 0) == 0, pre.message());
    return plain;
}

/// A disc of 255 in a w x h mask (pixel centres within r of (cx, cy)), 0 elsewhere.
/// Contexts with one member set (the others default).
inline camo::Context with_limits(const camo::Limits& l) {
    camo::Context c;
    c.limits = l;
    return c;
}
inline camo::Context with_parallel(camo::ParallelFor p) {
    camo::Context c;
    c.parallel = std::move(p);
    return c;
}
inline camo::Context with_progress(camo::ProgressFn f) {
    camo::Context c;
    c.progress = std::move(f);
    return c;
}

inline camo::Mask disc_mask(int w, int h, double cx, double cy, double r) {
    camo::Mask m(w, h, 1, 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
            if (dx * dx + dy * dy <= r * r) m.at(x, y) = 255;
        }
    return m;
}
}  // namespace camo_test

#if CAMO_NOEXCEPTION
// Without exceptions a failure comes back as a Status: CAMO_CHECK_ERROR checks the code.
#define CAMO_CHECK_ERROR(expr, errc) CHECK(camo_test::status_of(expr).code() == (errc))
#else
#define CAMO_CHECK_ERROR(expr, errc)                          \
    do {                                                      \
        bool camo_threw_ = false;                             \
        try {                                                 \
            (void)(expr);                                     \
        } catch (const camo::Error& e) {                      \
            camo_threw_ = true;                               \
            CHECK(e.code() == (errc));                        \
        }                                                     \
        CHECK(camo_threw_);                                   \
    } while (0)
#endif
#endif
