// Shared includes for the test files: the library (multi-header or single header) and doctest.
#ifndef CAMO_TEST_HPP
#define CAMO_TEST_HPP
#include <camo/camo.hpp>
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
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
