// camo - the library's internal macros, for the body of a header (no include guard on purpose).
// SPDX-License-Identifier: MIT
//
// Every header includes this file after its own #includes, right before its body, and
// macro_unscope.hpp right after it, so no internal macro outlives a camo header (as nlohmann/json's
// macro_scope.hpp / macro_unscope.hpp). The configuration macros users set or read are in
// config.hpp; none of these is one.
//   CAMO_TRY(expr)               a public entry point's check: raises (exceptions mode) or returns
//                                the Status of `expr` if it is an error
//   CAMO_TRY_ASSIGN(var, expr)   the same for an Expected, assigning its value to `var`
//   CAMO_DETAIL_CHECK(expr)      the engine's: returns the Status of `expr` without raising
//   CAMO_DETAIL_ASSIGN(var, expr) the engine's for an Expected (the entry point raises once)
//   CAMO_RESTRICT                the compiler's restrict qualifier (or nothing)

/// Returns (after raising) the Status of `expr` from the enclosing function if it is an error.
#undef CAMO_TRY
#define CAMO_TRY(expr)                                                                         \
    do {                                                                                       \
        ::camo::Status camo_try_status_ = (expr);                                              \
        if (!camo_try_status_.ok()) return ::camo::detail::raise(std::move(camo_try_status_)); \
    } while (0)

/// Returns the Status of `expr` from the enclosing function if it is an error, without raising
/// it: for checks that report (validate(), check()) and for the engine, not for public entries.
#undef CAMO_DETAIL_CHECK
#define CAMO_DETAIL_CHECK(expr)                                  \
    do {                                                         \
        ::camo::Status camo_check_status_ = (expr);              \
        if (!camo_check_status_.ok()) return camo_check_status_; \
    } while (0)

#undef CAMO_DETAIL_CAT2
#undef CAMO_DETAIL_CAT
#define CAMO_DETAIL_CAT2(a, b) a##b
#define CAMO_DETAIL_CAT(a, b) CAMO_DETAIL_CAT2(a, b)

/// Declares `var` from an Expected-returning `expr`, returning (after raising) its error from the
/// enclosing function if there is one.
#undef CAMO_TRY_ASSIGN
#undef CAMO_DETAIL_TRY_ASSIGN
#define CAMO_TRY_ASSIGN(var, expr) CAMO_DETAIL_TRY_ASSIGN(var, expr, CAMO_DETAIL_CAT(camo_try_e_, __LINE__))
#define CAMO_DETAIL_TRY_ASSIGN(var, expr, tmp)                 \
    auto tmp = (expr);                                         \
    if (!tmp.ok()) return ::camo::detail::raise(tmp.status()); \
    var = std::move(tmp).value()

/// The engine's CAMO_TRY_ASSIGN: returns the error of `expr` from the enclosing function without
/// raising it (the public entry point that called the engine raises it once).
#undef CAMO_DETAIL_ASSIGN
#undef CAMO_DETAIL_ASSIGN_
#define CAMO_DETAIL_ASSIGN(var, expr) CAMO_DETAIL_ASSIGN_(var, expr, CAMO_DETAIL_CAT(camo_assign_e_, __LINE__))
#define CAMO_DETAIL_ASSIGN_(var, expr, tmp) \
    auto tmp = (expr);                      \
    if (!tmp.ok()) return tmp.status();     \
    var = std::move(tmp).value()

#undef CAMO_RESTRICT
#if defined(__GNUC__) || defined(__clang__) || defined(_MSC_VER)
#define CAMO_RESTRICT __restrict
#else
#define CAMO_RESTRICT
#endif
