// camo - error reporting: Status, Error, Expected<T>.
// SPDX-License-Identifier: MIT
//
// Every fallible public function validates its arguments first and reports a bad one with a
// message that names the argument, the value and what is allowed.
//  * Default (exceptions on): it throws camo::Error (derived from std::runtime_error). Its
//    Expected<T> return value then always holds a value and converts to T implicitly, so
//    `camo::Segmentation s = camo::segment(...);` reads as a plain call.
//  * CAMO_NOEXCEPTION (or -fno-exceptions): nothing throws; the same failure comes back as a
//    Status inside the returned Expected<T> with the same message. Check `ok()` first.
#ifndef CAMO_ERROR_HPP
#define CAMO_ERROR_HPP

#include "config.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <type_traits>
#include <utility>
#if !CAMO_NOEXCEPTION
#include <stdexcept>
#endif

#include "detail/macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

/// What kind of failure a Status carries.
enum class Errc : int {
    ok = 0,
    invalid_argument,  ///< a value outside what is allowed (NaN, negative size, even patch, ...)
    size_mismatch,     ///< two inputs that must agree in size do not
    empty_input,       ///< an empty image, an empty mask, no figure
    out_of_bounds,     ///< a placement or coordinate outside the image
    limit_exceeded,    ///< an input larger than the configured limits, or an iteration limit reached first
    overlap,           ///< two figures cover the same pixels
    cancelled,         ///< the progress callback asked to stop
    internal           ///< a broken invariant inside the library (a bug: please report)
};

/// Short stable name of an error code ("invalid_argument", ...).
inline const char* errc_name(Errc c) noexcept {
    switch (c) {
        case Errc::ok: return "ok";
        case Errc::invalid_argument: return "invalid_argument";
        case Errc::size_mismatch: return "size_mismatch";
        case Errc::empty_input: return "empty_input";
        case Errc::out_of_bounds: return "out_of_bounds";
        case Errc::limit_exceeded: return "limit_exceeded";
        case Errc::overlap: return "overlap";
        case Errc::cancelled: return "cancelled";
        case Errc::internal: return "internal";
    }
    return "unknown";
}

/// Success, or an error code with a human-readable message.
class Status {
public:
    Status() = default;
    Status(Errc code, std::string message) : code_(code), message_(std::move(message)) {}
    static Status success() { return Status(); }
    bool ok() const noexcept { return code_ == Errc::ok; }
    explicit operator bool() const noexcept { return ok(); }
    Errc code() const noexcept { return code_; }
    const std::string& message() const noexcept { return message_; }

private:
    Errc code_ = Errc::ok;
    std::string message_;
};

#if !CAMO_NOEXCEPTION
/// The exception thrown for every reported failure (exceptions mode only).
class Error : public std::runtime_error {
public:
    explicit Error(const Status& s) : std::runtime_error(s.message()), code_(s.code()) {}
    Errc code() const noexcept { return code_; }
    Status status() const { return Status(code_, what()); }

private:
    Errc code_;
};
#endif

template <class T>
class Expected;

namespace detail {

/// Formats a number for messages: integers exactly, others with up to 6 significant digits.
inline std::string num(double v) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[48];
    if (v == std::floor(v) && std::fabs(v) < 1e15) {
        std::snprintf(buf, sizeof buf, "%.0f", v);
    } else {
        std::snprintf(buf, sizeof buf, "%.6g", v);
    }
    return buf;
}
inline std::string to_text(const std::string& s) { return s; }
inline std::string to_text(const char* s) { return s; }
inline std::string to_text(char c) { return std::string(1, c); }
template <class T, class = std::enable_if_t<std::is_arithmetic<T>::value>>
std::string to_text(T v) {
    return num(static_cast<double>(v));
}

/// Concatenates strings and numbers into one message.
template <class... A>
std::string cat(const A&... a) {
    std::string s;
    int dummy[] = {0, (s += to_text(a), 0)...};
    (void)dummy;
    return s;
}

template <class... A>
Status error(Errc c, const A&... a) {
    return Status(c, cat(a...));
}

/// Reports a failure: throws camo::Error in exceptions mode, returns the Status otherwise.
inline Status raise(Status s) {
#if !CAMO_NOEXCEPTION
    if (!s.ok()) throw Error(s);
#endif
    return s;
}

/// The one raise of a public entry point over its engine function (which returns its error and
/// never raises): throws camo::Error in exceptions mode, passes the Expected on otherwise.
template <class T>
Expected<T> raise(Expected<T> e) {
#if !CAMO_NOEXCEPTION
    if (!e.ok()) throw Error(e.status());
#endif
    return e;
}

/// A check's Status with its field named "prefix.field" (the message starts with the field's
/// name); unchanged for an empty prefix or success.
inline Status prefixed(const std::string& prefix, Status s) {
    if (s.ok() || prefix.empty()) return s;
    return Status(s.code(), prefix + "." + s.message());
}

/// Checks that a named floating-point argument is finite and inside [lo, hi].
inline Status check_range(const char* name, double v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi)
        return error(Errc::invalid_argument, name, " = ", num(v), " is not allowed: must be a finite number in [",
                     num(lo), ", ", num(hi), "]");
    return Status();
}
inline Status check_finite(const char* name, double v) {
    if (!std::isfinite(v))
        return error(Errc::invalid_argument, name, " = ", num(v), " is not allowed: must be a finite number");
    return Status();
}

}  // namespace detail

namespace detail {
/// Expected<T>'s implicit conversion to T (from an rvalue: it moves the value out). Expected<bool>
/// has none: it would clash with `explicit operator bool()` (which is ok(), not the value), so an
/// Expected<bool>'s value is read with value() or `*`.
template <class E, class T>
struct ExpectedConversion {
    operator T() && { return std::move(static_cast<E&>(*this)).value(); }  // NOLINT: implicit by design
};
template <class E>
struct ExpectedConversion<E, bool> {};
}  // namespace detail

/// A value or the Status of why there is none. In exceptions mode a function returning
/// Expected<T> throws instead of returning an error, so the value is always there.
/// On an rvalue (a call's result) value() and `*` return the value itself, moved out, not a
/// reference into the temporary: `for (auto& x : f().value())` iterates over a live object.
template <class T>
class Expected : public detail::ExpectedConversion<Expected<T>, T> {
public:
    Expected(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
    Expected(Status s) : status_(std::move(s)) {     // NOLINT: implicit by design
        if (status_.ok()) status_ = Status(Errc::internal, "Expected built from a success Status without a value");
    }
    bool ok() const noexcept { return status_.ok(); }
    explicit operator bool() const noexcept { return ok(); }
    const Status& status() const noexcept { return status_; }

    /// The value. On an error it throws camo::Error (exceptions mode) or returns an empty T.
    T& value() & {
        check();
        return value_;
    }
    const T& value() const& {
        check();
        return value_;
    }
    T value() && {
        check();
        return std::move(value_);
    }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }
    T operator*() && { return std::move(*this).value(); }

private:
    void check() const {
#if !CAMO_NOEXCEPTION
        if (!status_.ok()) throw Error(status_);
#endif
    }
    T value_{};
    Status status_;
};

CAMO_NAMESPACE_END
#include "detail/macro_unscope.hpp"

// (the internal macros CAMO_TRY, CAMO_DETAIL_CHECK, ... are in detail/macro_scope.hpp)

#endif  // CAMO_ERROR_HPP
