// camo - camouflage images (Chu et al., SIGGRAPH 2010) as a header-only C++17 library.
// SPDX-License-Identifier: MIT
//
// Every configuration macro, in one place. Define them before the first camo include (or with
// -D on the command line); each has a default.
//   CAMO_NOEXCEPTION         1: no exceptions; every fallible function returns its error as a
//                            Status inside camo::Expected. Default: 1 exactly when the compiler
//                            has exceptions off (-fno-exceptions), else 0 (errors throw camo::Error).
//   CAMO_DEFAULT_MAX_PIXELS  the default Limits::max_pixels, per image (default 2^26 = 64 Mpx).
//   CAMO_NO_CLOCK            defined: no <chrono>; the report's timings are all 0 (targets without
//                            a clock, bit-exact reports).
// Read-only:
//   CAMO_VERSION_MAJOR, CAMO_VERSION_MINOR, CAMO_VERSION_PATCH   the version (CMake reads it here)
//   CAMO_ABI_NAMESPACE, CAMO_NAMESPACE_BEGIN, CAMO_NAMESPACE_END   the versioned inline namespace
// The library's internal macros (CAMO_TRY, CAMO_DETAIL_CHECK, CAMO_RESTRICT, ...) are defined in
// detail/macro_scope.hpp for each header's body and undefined after it: none leaks to your code.
#ifndef CAMO_CONFIG_HPP
#define CAMO_CONFIG_HPP

/// Version of the library.
#define CAMO_VERSION_MAJOR 0
#define CAMO_VERSION_MINOR 1
#define CAMO_VERSION_PATCH 0

#define CAMO_DETAIL_CAT3(a, b, c) v##a##_##b##_##c
#define CAMO_DETAIL_ABI(a, b, c) CAMO_DETAIL_CAT3(a, b, c)
#define CAMO_ABI_NAMESPACE CAMO_DETAIL_ABI(CAMO_VERSION_MAJOR, CAMO_VERSION_MINOR, CAMO_VERSION_PATCH)

/// Everything lives in camo:: inside a versioned inline namespace, so two copies of
/// different versions linked into one program cannot clash.
#define CAMO_NAMESPACE_BEGIN \
    namespace camo {         \
    inline namespace CAMO_ABI_NAMESPACE {
#define CAMO_NAMESPACE_END \
    }                      \
    }

/// Exceptions: on by default when the compiler has them. Define CAMO_NOEXCEPTION to force the
/// no-exceptions mode, in which every fallible public function returns its error as a Status
/// inside camo::Expected instead of throwing camo::Error.
#ifndef CAMO_NOEXCEPTION
#if defined(__cpp_exceptions) || defined(__EXCEPTIONS) || defined(_CPPUNWIND)
#define CAMO_NOEXCEPTION 0
#else
#define CAMO_NOEXCEPTION 1
#endif
#endif

/// Default limit on the pixel count of any image the library allocates (per image).
#ifndef CAMO_DEFAULT_MAX_PIXELS
#define CAMO_DEFAULT_MAX_PIXELS (std::size_t(1) << 26) /* 64 Mpx */
#endif

#endif  // CAMO_CONFIG_HPP
