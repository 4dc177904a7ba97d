// camo - camouflage images (Chu et al., SIGGRAPH 2010) as a header-only C++17 library.
// SPDX-License-Identifier: MIT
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
