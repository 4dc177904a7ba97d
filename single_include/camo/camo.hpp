// camo single-header edition, version 0.1.0.
// GENERATED FILE -- DO NOT EDIT. It is generated from include/camo by tools/amalgamate.py;
// edit the headers under include/camo and run `python3 tools/amalgamate.py` instead.

// camo - camouflage images (Chu et al., "Camouflage Images", SIGGRAPH 2010), header-only C++17.
// SPDX-License-Identifier: MIT
// The umbrella header: includes every public header (the engine under detail/ comes with them).
#ifndef CAMO_CAMO_HPP
#define CAMO_CAMO_HPP

// #include "config.hpp" (amalgamated)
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
// #include "error.hpp" (amalgamated)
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

// #include "config.hpp" (amalgamated)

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

// #include "detail/macro_scope.hpp" (amalgamated)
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
// #include "detail/macro_unscope.hpp" (amalgamated)

// (the internal macros CAMO_TRY, CAMO_DETAIL_CHECK, ... are in detail/macro_scope.hpp)

#endif  // CAMO_ERROR_HPP
// #include "hooks.hpp" (amalgamated)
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

// #include "config.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// camo - images: owning Image<T> and non-owning ImageView<T> over caller memory.
// SPDX-License-Identifier: MIT
//
// Pixels are interleaved (RGBRGB..., or one channel), rows `stride` elements apart (stride >=
// width*channels; a view may wrap a game engine's buffer with padding). Coordinates: x to the
// right, y down, pixel (x, y) covers [x, x+1) x [y, y+1) and its centre is (x+0.5, y+0.5).
// Masks are single-channel 8-bit images: nonzero means inside.
#ifndef CAMO_IMAGE_HPP
#define CAMO_IMAGE_HPP

// #include "error.hpp" (amalgamated)

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// Size limits checked before any allocation (Options carries one).
struct Limits {
    std::size_t max_pixels = CAMO_DEFAULT_MAX_PIXELS;  ///< per image
    /// estimated peak of one call: 4 GiB, or all of a 32-bit address space
    std::size_t max_memory_bytes =
        static_cast<std::size_t>(std::min<unsigned long long>(4ull << 30, std::numeric_limits<std::size_t>::max()));
};

template <class T>
class ImageView {
public:
    using value_type = std::remove_const_t<T>;

    ImageView() = default;
    /// Wraps caller memory. stride is in elements (not bytes); 0 means width*channels.
    ImageView(T* data, int width, int height, int channels, std::ptrdiff_t stride = 0)
        : data_(data), w_(width), h_(height), c_(channels),
          stride_(stride ? stride : std::ptrdiff_t(width) * channels) {}

    /// A view of const pixels converts implicitly from a view of mutable ones.
    template <class U, class = std::enable_if_t<std::is_same<const U, T>::value && !std::is_same<U, T>::value>>
    ImageView(const ImageView<U>& o)  // NOLINT: implicit by design
        : data_(o.data()), w_(o.width()), h_(o.height()), c_(o.channels()), stride_(o.stride()) {}

    int width() const noexcept { return w_; }
    int height() const noexcept { return h_; }
    int channels() const noexcept { return c_; }
    std::ptrdiff_t stride() const noexcept { return stride_; }
    std::size_t pixel_count() const noexcept { return std::size_t(w_) * std::size_t(h_); }
    bool empty() const noexcept { return data_ == nullptr || w_ <= 0 || h_ <= 0 || c_ <= 0; }
    T* data() const noexcept { return data_; }
    T* row(int y) const noexcept { return data_ + std::ptrdiff_t(y) * stride_; }
    T* px(int x, int y) const noexcept { return row(y) + std::ptrdiff_t(x) * c_; }
    T& at(int x, int y, int ch = 0) const noexcept { return px(x, y)[ch]; }
    bool contains(int x, int y) const noexcept { return x >= 0 && y >= 0 && x < w_ && y < h_; }
    /// A rectangular part of this view (clipped to it).
    ImageView sub(int x, int y, int w, int h) const noexcept {
        x = std::max(0, x);
        y = std::max(0, y);
        w = std::max(0, std::min(w, w_ - x));
        h = std::max(0, std::min(h, h_ - y));
        return ImageView(w && h ? px(x, y) : nullptr, w, h, c_, stride_);
    }

private:
    T* data_ = nullptr;
    int w_ = 0, h_ = 0, c_ = 0;
    std::ptrdiff_t stride_ = 0;
};

template <class T>
using ConstImageView = ImageView<const T>;

namespace detail {

/// Checks image dimensions for sanity and for overflow of the element and byte counts.
inline Status check_dims(const char* name, long long w, long long h, long long c, std::size_t elem_size,
                         const Limits& lim = Limits()) {
    if (w <= 0 || h <= 0)
        return error(Errc::empty_input, name, " has size ", w, "x", h, ": width and height must be at least 1");
    if (c != 1 && c != 2 && c != 3 && c != 4)
        return error(Errc::invalid_argument, name, " has ", c, " channels: 1, 2, 3 or 4 are allowed");
    const unsigned long long maxs = std::numeric_limits<std::size_t>::max();
    const unsigned long long uw = static_cast<unsigned long long>(w), uh = static_cast<unsigned long long>(h);
    if (w > (1ll << 30) || h > (1ll << 30))
        return error(Errc::limit_exceeded, name, " of ", w, "x", h, "x", c, " overflows the addressable size");
    // (the pixel limit first: the same message on 32- and 64-bit targets)
    const unsigned long long px = uw * uh;
    if (px > lim.max_pixels)
        return error(Errc::limit_exceeded, name, " has ", px, " pixels (", w, "x", h, "); the limit is ",
                     static_cast<double>(lim.max_pixels), " pixels (Limits::max_pixels)");
    if (uw > maxs / uh || uw * uh > maxs / static_cast<unsigned long long>(c) / elem_size)
        return error(Errc::limit_exceeded, name, " of ", w, "x", h, "x", c, " overflows the addressable size");
    return Status();
}

/// Checks a view argument: not empty, channel count among `allowed` (bit k set = k channels).
template <class T>
Status check_view(const char* name, const ImageView<T>& v, unsigned allowed_channels_mask = 0x1E) {
    if (v.data() == nullptr || v.width() <= 0 || v.height() <= 0)
        return error(Errc::empty_input, name, " is empty (", v.width(), "x", v.height(),
                     "): an image of at least 1x1 pixels is required");
    if (v.channels() <= 0 || v.channels() > 4 || !((allowed_channels_mask >> v.channels()) & 1u)) {
        std::string allowed;
        for (int k = 1; k <= 4; ++k)
            if ((allowed_channels_mask >> k) & 1u) allowed += (allowed.empty() ? "" : " or ") + num(k);
        return error(Errc::invalid_argument, name, " has ", v.channels(), " channels: ", allowed, " allowed");
    }
    if (v.stride() < std::ptrdiff_t(v.width()) * v.channels())
        return error(Errc::invalid_argument, name, " has row stride ", static_cast<double>(v.stride()),
                     " elements, less than width*channels = ", static_cast<double>(v.width()) * v.channels());
    return Status();
}

template <class A, class B>
Status check_same_size(const char* na, const ImageView<A>& a, const char* nb, const ImageView<B>& b) {
    if (a.width() != b.width() || a.height() != b.height())
        return error(Errc::size_mismatch, nb, " is ", b.width(), "x", b.height(), " but ", na, " is ", a.width(), "x",
                     a.height(), ": they must have the same size");
    return Status();
}

}  // namespace detail

template <class T>
class Image;

namespace detail {
/// The engine of Image<T>::create(): the size checked against `lim` (and only against it),
/// returns its error (never raises); never ok() with an empty image.
template <class T>
Expected<Image<T>> create_image(int width, int height, int channels, T fill, const Limits& lim);
}  // namespace detail

/// An owning image (std::vector-backed, rows packed: stride == width*channels).
template <class T>
class Image {
public:
    Image() = default;
    /// Allocates width x height x channels filled with `fill`. Invalid or too large sizes (the
    /// default Limits) throw camo::Error (exceptions mode) or leave the image empty (see create()
    /// to get the Status and to give your own Limits). The library itself never allocates with
    /// this constructor: it would undo a raised Options::context.limits (see detail::image_like).
    Image(int width, int height, int channels = 1, T fill = T()) {
        Status s = detail::check_dims("image", width, height, channels, sizeof(T));
        if (!s.ok()) {
            detail::raise(s);
            return;
        }
        w_ = width;
        h_ = height;
        c_ = channels;
        data_.assign(std::size_t(width) * std::size_t(height) * std::size_t(channels), fill);
    }
    /// Allocation with the size check (against `lim`, and only against it) reported as a
    /// Status: never ok() with an empty image.
    static Expected<Image> create(int width, int height, int channels = 1, T fill = T(), const Limits& lim = Limits()) {
        return detail::raise(detail::create_image<T>(width, height, channels, fill, lim));
    }
    /// Deep copy of a view (any stride) into a packed image.
    static Image copy_of(const ConstImageView<T>& v) {
        Image r;
        if (v.empty()) return r;
        r.w_ = v.width();
        r.h_ = v.height();
        r.c_ = v.channels();
        r.data_.resize(std::size_t(r.w_) * std::size_t(r.h_) * std::size_t(r.c_));
        for (int y = 0; y < r.h_; ++y) std::copy(v.row(y), v.row(y) + std::ptrdiff_t(r.w_) * r.c_, r.row(y));
        return r;
    }

    int width() const noexcept { return w_; }
    int height() const noexcept { return h_; }
    int channels() const noexcept { return c_; }
    std::ptrdiff_t stride() const noexcept { return std::ptrdiff_t(w_) * c_; }
    std::size_t pixel_count() const noexcept { return std::size_t(w_) * std::size_t(h_); }
    bool empty() const noexcept { return data_.empty(); }
    T* data() noexcept { return data_.data(); }
    const T* data() const noexcept { return data_.data(); }
    std::vector<T>& storage() noexcept { return data_; }
    const std::vector<T>& storage() const noexcept { return data_; }
    T* row(int y) noexcept { return data_.data() + std::ptrdiff_t(y) * stride(); }
    const T* row(int y) const noexcept { return data_.data() + std::ptrdiff_t(y) * stride(); }
    T* px(int x, int y) noexcept { return row(y) + std::ptrdiff_t(x) * c_; }
    const T* px(int x, int y) const noexcept { return row(y) + std::ptrdiff_t(x) * c_; }
    T& at(int x, int y, int ch = 0) noexcept { return px(x, y)[ch]; }
    const T& at(int x, int y, int ch = 0) const noexcept { return px(x, y)[ch]; }
    bool contains(int x, int y) const noexcept { return x >= 0 && y >= 0 && x < w_ && y < h_; }
    void fill(T v) { std::fill(data_.begin(), data_.end(), v); }

    ImageView<T> view() noexcept { return ImageView<T>(data_.empty() ? nullptr : data_.data(), w_, h_, c_); }
    ConstImageView<T> view() const noexcept { return cview(); }
    ConstImageView<T> cview() const noexcept {
        return ConstImageView<T>(data_.empty() ? nullptr : data_.data(), w_, h_, c_);
    }
    operator ImageView<T>() noexcept { return view(); }              // NOLINT: implicit by design
    operator ConstImageView<T>() const noexcept { return cview(); }  // NOLINT: implicit by design

    friend bool operator==(const Image& a, const Image& b) {
        return a.w_ == b.w_ && a.h_ == b.h_ && a.c_ == b.c_ && a.data_ == b.data_;
    }
    friend bool operator!=(const Image& a, const Image& b) { return !(a == b); }

private:
    template <class U>
    friend Expected<Image<U>> detail::create_image(int width, int height, int channels, U fill, const Limits& lim);

    int w_ = 0, h_ = 0, c_ = 0;
    std::vector<T> data_;
};

using Mask = Image<std::uint8_t>;

namespace detail {

template <class T>
Expected<Image<T>> create_image(int width, int height, int channels, T fill, const Limits& lim) {
    CAMO_DETAIL_CHECK(detail::check_dims("image", width, height, channels, sizeof(T), lim));
    Image<T> r;
    r.w_ = width;
    r.h_ = height;
    r.c_ = channels;
    r.data_.assign(std::size_t(width) * std::size_t(height) * std::size_t(channels), fill);
    return r;
}

/// How the library allocates its images, so that a caller's Limits hold end to end (issue 13):
///  * a size the caller's Limits must admit (an entry point's input, a size given as numbers):
///    the entry point checks it against the Limits it was given, and allocates with
///    Image::create(..., limits) (a Status, never ok() with an empty image);
///  * an image the size of one that exists already (an input view, a label map, an earlier
///    stage's image: `like`) with no more bytes per pixel than it: image_like(). Its size passed
///    the caller's Limits where `like` was made, so Limits::max_pixels is not checked again (the
///    default Limits would undo a raised limit), and its element count cannot overflow.
/// The Image(w, h, c) constructor, which checks the default Limits, is for users only.
template <class T, class U>
Image<T> image_like(const ConstImageView<U>& like, int channels, T fill = T()) {
    if (like.empty()) return Image<T>();
    Limits lim;
    lim.max_pixels = std::max(lim.max_pixels, like.pixel_count());
    Expected<Image<T>> r = create_image<T>(like.width(), like.height(), channels, fill, lim);
    return std::move(r).value();  // (valid by the contract above: channels 1..4, no overflow)
}
template <class T, class U>
Image<T> image_like(const Image<U>& like, int channels, T fill = T()) {
    return image_like<T>(like.cview(), channels, fill);
}

}  // namespace detail

/// Integer rectangle [x, x+w) x [y, y+h).
struct Rect {
    int x = 0, y = 0, w = 0, h = 0;
    bool empty() const noexcept { return w <= 0 || h <= 0; }
    int right() const noexcept { return x + w; }
    int bottom() const noexcept { return y + h; }
    friend bool operator==(const Rect& a, const Rect& b) {
        return a.x == b.x && a.y == b.y && a.w == b.w && a.h == b.h;
    }
};

/// Bounding box of the nonzero pixels of a mask (empty Rect if none).
template <class T>
Rect mask_bbox(const ConstImageView<T>& m) {
    int x0 = m.width(), y0 = m.height(), x1 = -1, y1 = -1;
    for (int y = 0; y < m.height(); ++y) {
        const T* r = m.row(y);
        for (int x = 0; x < m.width(); ++x)
            if (r[std::ptrdiff_t(x) * m.channels()] != T(0)) {
                x0 = std::min(x0, x);
                x1 = std::max(x1, x);
                y0 = std::min(y0, y);
                y1 = std::max(y1, y);
            }
    }
    if (x1 < 0) return Rect();
    return Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

/// Number of nonzero pixels of a single-channel image.
template <class T>
std::size_t count_nonzero(const ConstImageView<T>& m) {
    std::size_t n = 0;
    for (int y = 0; y < m.height(); ++y) {
        const T* r = m.row(y);
        for (int x = 0; x < m.width(); ++x) n += r[std::ptrdiff_t(x) * m.channels()] != T(0);
    }
    return n;
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_IMAGE_HPP

#include <cstddef>
#include <functional>

// #include "detail/macro_scope.hpp" (amalgamated)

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
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_HOOKS_HPP
// #include "image.hpp" (amalgamated)
// #include "color.hpp" (amalgamated)
// camo - sRGB <-> CIELab (D65, 2 degree observer). L* is "luminance" everywhere in camo.
// SPDX-License-Identifier: MIT
//
// The transcendental parts (gamma, cube root) are computed with the library's own Newton
// iterations on IEEE basic operations, not libm, so that the same 8-bit input gives the same
// bits on every compiler and under WebAssembly (libm pow/cbrt may differ in the last bit).
#ifndef CAMO_COLOR_HPP
#define CAMO_COLOR_HPP

// #include "hooks.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// #include "detail/parallel.hpp" (amalgamated)
// camo - the parallel-for hook's chunking (the hook itself and its contract: hooks.hpp).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_PARALLEL_HPP
#define CAMO_DETAIL_PARALLEL_HPP

// #include "../error.hpp" (amalgamated)
// #include "../hooks.hpp" (amalgamated)

#include <cstddef>
#include <functional>
#include <type_traits>
#include <utility>
#include <vector>
#if !CAMO_NOEXCEPTION
#include <exception>
#endif

// #include "macro_scope.hpp" (amalgamated)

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
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_PARALLEL_HPP
// #include "detail/bilinear.hpp" (amalgamated)
// camo - bilinear sampling of images at real coordinates.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_BILINEAR_HPP
#define CAMO_DETAIL_BILINEAR_HPP

// #include "../image.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <type_traits>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// How samples outside the image are treated.
enum class Border { clamp, zero };

namespace detail {

/// Bilinear sample of all channels at real position (x, y) in pixel units, where the centre of
/// pixel (i, j) is (i + 0.5, j + 0.5). Writes channels() floats to `out`.
/// Border::clamp repeats the edge pixels; Border::zero treats outside pixels as 0.
template <class T>
void sample_bilinear(const ConstImageView<T>& img, double x, double y, float* out, Border border = Border::clamp) {
    const int c = img.channels();
    // far or non-finite positions: clamped to just outside the image (no undefined casts)
    x = std::isfinite(x) ? std::max(-2.0, std::min(double(img.width()) + 2.0, x)) : -2.0;
    y = std::isfinite(y) ? std::max(-2.0, std::min(double(img.height()) + 2.0, y)) : -2.0;
    const double fx = x - 0.5, fy = y - 0.5;
    const double flx = std::floor(fx), fly = std::floor(fy);
    int x0 = static_cast<int>(flx), y0 = static_cast<int>(fly);
    const float ax = static_cast<float>(fx - flx), ay = static_cast<float>(fy - fly);
    int xs[2] = {x0, x0 + 1}, ys[2] = {y0, y0 + 1};
    float w[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
    for (int ch = 0; ch < c; ++ch) out[ch] = 0.0f;
    for (int k = 0; k < 4; ++k) {
        int px = xs[k & 1], py = ys[k >> 1];
        if (border == Border::zero) {
            if (!img.contains(px, py)) continue;
        } else {
            px = std::min(std::max(px, 0), img.width() - 1);
            py = std::min(std::max(py, 0), img.height() - 1);
        }
        const T* p = img.px(px, py);
        for (int ch = 0; ch < c; ++ch) out[ch] += w[k] * static_cast<float>(p[ch]);
    }
}

/// Converts a float to an 8-bit value with rounding and clamping.
inline std::uint8_t to_u8(float v) {
    if (!(v > 0.0f)) return 0;
    if (v >= 255.0f) return 255;
    return static_cast<std::uint8_t>(v + 0.5f);
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_BILINEAR_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

/// x^(1/n) for x >= 0 by Newton's method (deterministic: IEEE basic operations only).
/// Starts above the root, where Newton decreases monotonically, and stops when it stalls.
inline double nth_root(double x, int n) {
    if (!(x > 0)) return 0.0;
    int e = 0;
    (void)std::frexp(x, &e);                               // x < 2^e
    const int q = e >= 0 ? (e + n - 1) / n : -((-e) / n);  // ceil(e / n)
    double y = std::ldexp(1.0, q);                         // y >= x^(1/n)
    for (int it = 0; it < 400; ++it) {
        double yp = 1.0;
        for (int k = 0; k < n - 1; ++k) yp *= y;  // y^(n-1)
        const double next = ((n - 1) * y + x / yp) / n;
        if (!(next < y)) break;
        y = next;
    }
    return y;
}

inline double srgb_to_linear(double c) {  // c in [0, 1]
    if (c <= 0.04045) return c / 12.92;
    const double t = (c + 0.055) / 1.055;
    // t^2.4 = t^2 * t^(2/5)
    return t * t * nth_root(t * t, 5);
}
inline double linear_to_srgb(double c) {  // c in [0, 1]
    if (c <= 0.0031308) return 12.92 * c;
    // c^(1/2.4) = c^(5/12)
    const double c5 = c * c * c * c * c;
    return 1.055 * nth_root(c5, 12) - 0.055;
}

constexpr double kXn = 0.95047, kYn = 1.0, kZn = 1.08883;
constexpr double kEps = 216.0 / 24389.0, kKappa = 24389.0 / 27.0;

/// Cube root for x > 0 with a fixed number of IEEE operations (deterministic everywhere): a
/// linear start on the mantissa (1.2% error) and two Halley steps (cubic convergence: 1e-6,
/// then below the double's rounding).
inline double cube_root(double x) {
    if (!(x > 0)) return 0.0;
    int e = 0;
    double m;
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int biased = static_cast<int>((bits >> 52) & 0x7ff);
    if (biased == 0 || biased == 0x7ff) {
        m = std::frexp(x, &e);  // subnormal or infinite: the library call
    } else {                    // x = m 2^e, m in [0.5, 1), read off the bits
        e = biased - 1022;
        const std::uint64_t mb = (bits & ((std::uint64_t(1) << 52) - 1)) | (std::uint64_t(1022) << 52);
        std::memcpy(&m, &mb, sizeof m);
    }
    int q = e / 3, r = e - 3 * q;
    if (r < 0) r += 3, q -= 1;
    double y = 0.5874 + 0.4126 * m;
    if (r == 1) y *= 1.2599210498948732;
    if (r == 2) y *= 1.5874010519681994;
    if (q > -1022 && q < 1023) {  // times 2^q, built from its bits
        const std::uint64_t pb = std::uint64_t(q + 1023) << 52;
        double p2;
        std::memcpy(&p2, &pb, sizeof p2);
        y *= p2;
    } else {
        y = std::ldexp(y, q);
    }
    for (int it = 0; it < 2; ++it) {
        const double y3 = y * y * y;
        y = y * (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    return y;
}

inline double lab_f(double t) { return t > kEps ? cube_root(t) : (kKappa * t + 16.0) / 116.0; }
inline double lab_finv(double f) {
    const double f3 = f * f * f;
    return f3 > kEps ? f3 : (116.0 * f - 16.0) / kKappa;
}

/// The 256 linearised sRGB values (computed per conversion call; 256 Newton roots).
struct LinearTable {
    double v[256];
    LinearTable() {
        for (int i = 0; i < 256; ++i) v[i] = srgb_to_linear(i / 255.0);
    }
};

inline void linear_rgb_to_lab(double r, double g, double b, float* lab) {
    const double X = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
    const double Y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
    const double Z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
    const double fx = lab_f(X / kXn), fy = lab_f(Y / kYn), fz = lab_f(Z / kZn);
    lab[0] = static_cast<float>(116.0 * fy - 16.0);
    lab[1] = static_cast<float>(500.0 * (fx - fy));
    lab[2] = static_cast<float>(200.0 * (fy - fz));
}

}  // namespace detail

/// One 8-bit sRGB colour to CIELab (L* in [0, 100]).
inline void srgb8_to_lab(std::uint8_t r, std::uint8_t g, std::uint8_t b, float* lab) {
    static const detail::LinearTable t;  // immutable once built
    detail::linear_rgb_to_lab(t.v[r], t.v[g], t.v[b], lab);
}

/// One CIELab colour to 8-bit sRGB (out of gamut values are clamped).
inline void lab_to_srgb8(float L, float a, float b, std::uint8_t* rgb) {
    const double fy = (L + 16.0) / 116.0, fx = fy + a / 500.0, fz = fy - b / 200.0;
    const double X = detail::kXn * detail::lab_finv(fx);
    const double Y = L > detail::kKappa * detail::kEps ? fy * fy * fy : L / detail::kKappa;
    const double Z = detail::kZn * detail::lab_finv(fz);
    const double lin[3] = {3.2404542 * X - 1.5371385 * Y - 0.4985314 * Z,
                           -0.9692660 * X + 1.8760108 * Y + 0.0415560 * Z,
                           0.0556434 * X - 0.2040259 * Y + 1.0572252 * Z};
    for (int k = 0; k < 3; ++k) {
        double c = lin[k] < 0 ? 0 : (lin[k] > 1 ? 1 : lin[k]);
        rgb[k] = detail::to_u8(static_cast<float>(detail::linear_to_srgb(c) * 255.0));
    }
}

namespace detail {
inline constexpr std::size_t color_grain_rows = 16;  // rows per parallel chunk (fixed)

/// The shared body of to_lab and to_luminance: checks `img`, then fills an `OutC`-channel float
/// image row by row (chunks of color_grain_rows through parallel_chunks). `px(lut, s, c, d)`
/// converts one pixel: `s` points to its `c` 8-bit channels, `d` to its `OutC` output floats,
/// `lut` maps an 8-bit channel value to linear light.
template <int OutC, class PixelFn>
Expected<Image<float>> convert_rows_u8(const ConstImageView<std::uint8_t>& img, const Limits& lim,
                                       const ParallelFor& parallel, const PixelFn& px) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), OutC, sizeof(float), lim));
    const LinearTable lut;
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(img.width(), img.height(), OutC, 0.0f, lim));
    const int c = img.channels(), w = img.width();
    CAMO_DETAIL_CHECK(parallel_chunks(parallel, static_cast<std::size_t>(img.height()), color_grain_rows,
                                      [&](std::size_t, std::size_t y0, std::size_t y1) {
                                          for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                                              const std::uint8_t* s = img.row(y);
                                              float* d = out.row(y);
                                              for (int x = 0; x < w; ++x, s += c, d += OutC) px(lut, s, c, d);
                                          }
                                      }));
    return out;
}

/// The engine of to_lab(): returns its error (never raises).
inline Expected<Image<float>> to_lab_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    return detail::convert_rows_u8<3>(img, ctx.limits, ctx.parallel,
                                      [](const detail::LinearTable& lut, const std::uint8_t* s, int c, float* d) {
                                          if (c >= 3)
                                              detail::linear_rgb_to_lab(lut.v[s[0]], lut.v[s[1]], lut.v[s[2]], d);
                                          else
                                              detail::linear_rgb_to_lab(lut.v[s[0]], lut.v[s[0]], lut.v[s[0]], d);
                                      });
}

/// The engine of to_luminance(): returns its error (never raises).
inline Expected<Image<float>> to_luminance_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    // L* depends on Y only: tabulate per 8-bit channel value.
    return detail::convert_rows_u8<1>(
        img, ctx.limits, ctx.parallel, [](const detail::LinearTable& lut, const std::uint8_t* s, int c, float* d) {
            const double Y = c >= 3 ? 0.2126729 * lut.v[s[0]] + 0.7151522 * lut.v[s[1]] + 0.0721750 * lut.v[s[2]]
                                    : (0.2126729 + 0.7151522 + 0.0721750) * lut.v[s[0]];
            d[0] = static_cast<float>(116.0 * detail::lab_f(Y) - 16.0);
        });
}

/// The engine of lab_to_srgb(): returns its error (never raises).
inline Expected<Image<std::uint8_t>> lab_to_srgb_impl(const ConstImageView<float>& lab, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("lab", lab, 1u << 3));
    CAMO_DETAIL_CHECK(check_dims("lab", lab.width(), lab.height(), 3, 1, ctx.limits));
    CAMO_DETAIL_ASSIGN(Image<std::uint8_t> out,
                       create_image<std::uint8_t>(lab.width(), lab.height(), 3, 0, ctx.limits));
    const int w = lab.width();
    CAMO_DETAIL_CHECK(parallel_chunks(ctx.parallel, static_cast<std::size_t>(lab.height()), color_grain_rows,
                                      [&](std::size_t, std::size_t y0, std::size_t y1) {
                                          for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                                              const float* s = lab.row(y);
                                              std::uint8_t* d = out.row(y);
                                              for (int x = 0; x < w; ++x, s += 3, d += 3)
                                                  lab_to_srgb8(s[0], s[1], s[2], d);
                                          }
                                      }));
    return out;
}

/// The float path of to_lab_fast(): four pixels at a time in single precision. A lane type V
/// (a GCC/Clang vector of 4 floats, or a plain float where vector extensions are missing) runs
/// the same IEEE single-precision operations in the same order either way, so both give the same
/// bits. The cube root starts from the exponent divided by 3 on the float's bits (Kahan's
/// integer trick, 3.5% off) and takes two Halley steps (cubic convergence: 4e-5, then below
/// float's rounding).
struct FastLab {
    static constexpr float kEpsF = float(kEps), kKappaF = float(kKappa);
    static constexpr float kIXn = float(1.0 / kXn), kIZn = float(1.0 / kZn);
    float lin[256];
    FastLab() {
        const LinearTable t;
        for (int i = 0; i < 256; ++i) lin[i] = static_cast<float>(t.v[i]);
    }
    // The lane operations f() needs, for one float and (below) for four: t > eps as a mask, and
    // the choice by a mask.
    static bool above(float t, float e) { return t > e; }
    static float select(bool m, float a, float b) { return m ? a : b; }
    template <class V>
    static void cube_root_start(const V& t, V& y) {  // y ~ t^(1/3), 3.5% off: exponent / 3 on the bits
        static_assert(sizeof(V) % 4 == 0, "lanes of 32 bits");
        std::uint32_t u[sizeof(V) / 4];
        std::memcpy(u, &t, sizeof u);
        for (std::uint32_t& v : u) v = v / 3u + 709921077u;
        std::memcpy(&y, u, sizeof u);
    }
    /// f(t) of CIELab, on one float or on four lanes: the same operations either way.
    template <class V>
    static V f(V t) {
        const auto big = above(t, splat<V>(kEpsF));
        const V tv = select(big, t, splat<V>(1.0f));
        V y;
        cube_root_start(tv, y);
        for (int it = 0; it < 2; ++it) {
            const V y3 = y * y * y;
            y = y * (y3 + 2.0f * tv) / (2.0f * y3 + tv);
        }
        const V lin = (kKappaF * t + 16.0f) * (1.0f / 116.0f);
        return select(big, y, lin);
    }
    template <class V>
    static V splat(float v) {
        V r;
        set_all(r, v);
        return r;
    }
    static void set_all(float& r, float v) { r = v; }
    /// One pixel from its linear r, g, b.
    static void pixel(float r, float g, float b, float* d) {
        const float X = (0.4124564f * r + 0.3575761f * g + 0.1804375f * b) * kIXn;
        const float Y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
        const float Z = (0.0193339f * r + 0.1191920f * g + 0.9503041f * b) * kIZn;
        const float fx = f(X), fy = f(Y), fz = f(Z);
        d[0] = 116.0f * fy - 16.0f;
        d[1] = 500.0f * (fx - fy);
        d[2] = 200.0f * (fy - fz);
    }
#if defined(__GNUC__) || defined(__clang__)
    typedef float F4 __attribute__((vector_size(16)));
    typedef std::uint32_t U4 __attribute__((vector_size(16)));
    static void set_all(F4& r, float v) { r = F4{v, v, v, v}; }
    static U4 above(F4 t, F4 e) {
        const auto gt = t > e;  // (a vector of int: all ones where true)
        U4 m;
        std::memcpy(&m, &gt, sizeof m);
        return m;
    }
    static F4 select(U4 m, F4 a, F4 b) {
        U4 ua, ub, r;
        std::memcpy(&ua, &a, sizeof ua);
        std::memcpy(&ub, &b, sizeof ub);
        r = (ua & m) | (ub & ~m);
        F4 o;
        std::memcpy(&o, &r, sizeof o);
        return o;
    }
    /// Four pixels of 3 or 4 channels (c) at s to d.
    void four(const std::uint8_t* s, int c, float* d) const {
        const F4 r = {lin[s[0]], lin[s[c]], lin[s[2 * c]], lin[s[3 * c]]};
        const F4 g = {lin[s[1]], lin[s[c + 1]], lin[s[2 * c + 1]], lin[s[3 * c + 1]]};
        const F4 b = {lin[s[2]], lin[s[c + 2]], lin[s[2 * c + 2]], lin[s[3 * c + 2]]};
        const F4 X = (0.4124564f * r + 0.3575761f * g + 0.1804375f * b) * kIXn;
        const F4 Y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
        const F4 Z = (0.0193339f * r + 0.1191920f * g + 0.9503041f * b) * kIZn;
        const F4 fx = f(X), fy = f(Y), fz = f(Z);
        const F4 L = 116.0f * fy - 16.0f, A = 500.0f * (fx - fy), B = 200.0f * (fy - fz);
        for (int k = 0; k < 4; ++k) {
            d[3 * k] = L[k];
            d[3 * k + 1] = A[k];
            d[3 * k + 2] = B[k];
        }
    }
    static constexpr bool kVector = true;
#else
    void four(const std::uint8_t* s, int c, float* d) const {
        for (int k = 0; k < 4; ++k) pixel(lin[s[k * c]], lin[s[k * c + 1]], lin[s[k * c + 2]], d + 3 * k);
    }
    static constexpr bool kVector = false;
#endif
    /// A row of w pixels of c channels (1 or 2: grey, the value in r, g and b alike).
    void row(const std::uint8_t* s, int c, int w, float* d) const {
        int x = 0;
        if (c >= 3)
            for (; x + 4 <= w; x += 4, s += 4 * c, d += 12) four(s, c, d);
        for (; x < w; ++x, s += c, d += 3) {
            const float v = lin[s[0]];
            pixel(v, c >= 3 ? lin[s[1]] : v, c >= 3 ? lin[s[2]] : v, d);
        }
    }
};

/// The engine of to_lab_fast() into a caller's image: returns its error (never raises).
inline Status to_lab_fast_into_impl(const ConstImageView<std::uint8_t>& img, ImageView<float> out, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), 3, sizeof(float), ctx.limits));
    CAMO_DETAIL_CHECK(check_view("out", out, 1u << 3));
    if (out.width() != img.width() || out.height() != img.height())
        return error(Errc::invalid_argument, "out is ", out.width(), "x", out.height(), ": must be the image's size, ",
                     img.width(), "x", img.height());
    static const FastLab fl;  // immutable once built
    const int c = img.channels(), w = img.width();
    return parallel_chunks(ctx.parallel, static_cast<std::size_t>(img.height()), color_grain_rows,
                           [&](std::size_t, std::size_t y0, std::size_t y1) {
                               for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
                                   fl.row(img.row(y), c, w, out.row(y));
                           });
}

/// The engine of to_lab_fast(): returns its error (never raises).
inline Expected<Image<float>> to_lab_fast_impl(const ConstImageView<std::uint8_t>& img, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("image", img));
    CAMO_DETAIL_CHECK(check_dims("image", img.width(), img.height(), 3, sizeof(float), ctx.limits));
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(img.width(), img.height(), 3, 0.0f, ctx.limits));
    CAMO_DETAIL_CHECK(to_lab_fast_into_impl(img, out.view(), ctx));
    return out;
}

}  // namespace detail

/// An 8-bit image (1 channel grey, 2 grey+alpha, 3 RGB, 4 RGBA; alpha ignored) to a 3-channel
/// float CIELab image. The image is checked against ctx.limits; ctx.parallel (optional) spreads
/// the rows over a job system (hooks.hpp): the result is the same bytes with or without it.
inline Expected<Image<float>> to_lab(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_impl(img, ctx));
}

/// to_lab() in single precision, four pixels at a time: about 6x faster than to_lab() and as
/// fast as OpenCV's float cvtColor on one thread (tools/peers_bench.sh), with L* within 1e-4 of
/// to_lab()'s and a*, b* within 5e-4 over all 2^24 colours (OpenCV's float path: L* 0.19 off).
/// The same bits on every compiler, with or without vector extensions or ctx.parallel (IEEE
/// single-precision basic operations in a fixed order; like the rest of the library it expects
/// a*b + c not to be contracted to a fused multiply-add: the default on x86-64 and WebAssembly,
/// -ffp-contract=off elsewhere). The pipeline keeps to_lab(), so its outputs do not change.
inline Expected<Image<float>> to_lab_fast(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_fast_impl(img, ctx));
}
/// to_lab_fast() into the caller's 3-channel float image `out` of the image's size (any
/// stride): no allocation, so a caller converting frame after frame reuses one buffer. The
/// same bits as to_lab_fast(); a bad argument is refused before anything is written.
inline Status to_lab_fast(const ConstImageView<std::uint8_t>& img, ImageView<float> out, const Context& ctx = {}) {
    return detail::raise(detail::to_lab_fast_into_impl(img, out, ctx));
}

/// L* only (1-channel float image in [0, 100]). `ctx` as for to_lab.
inline Expected<Image<float>> to_luminance(const ConstImageView<std::uint8_t>& img, const Context& ctx = {}) {
    return detail::raise(detail::to_luminance_impl(img, ctx));
}

/// A 3-channel float CIELab image to 8-bit sRGB (3 channels). `ctx` as for to_lab.
inline Expected<Image<std::uint8_t>> lab_to_srgb(const ConstImageView<float>& lab, const Context& ctx = {}) {
    return detail::raise(detail::lab_to_srgb_impl(lab, ctx));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_COLOR_HPP
// #include "placement.hpp" (amalgamated)
// camo - placing a figure (image + mask) into background coordinates, and alpha -> binary mask.
// SPDX-License-Identifier: MIT
#ifndef CAMO_PLACEMENT_HPP
#define CAMO_PLACEMENT_HPP

// #include "detail/geometry.hpp" (amalgamated)
// camo - small geometry types: 2-D points and the similarity transform of a figure placement.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_GEOMETRY_HPP
#define CAMO_DETAIL_GEOMETRY_HPP

// #include "../config.hpp" (amalgamated)

#include <cmath>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct Vec2 {
    double x = 0, y = 0;
    Vec2() = default;
    Vec2(double x_, double y_) : x(x_), y(y_) {}
    friend Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
    friend Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
    friend Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
    friend Vec2 operator*(Vec2 a, double s) { return {s * a.x, s * a.y}; }
    friend bool operator==(Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }
    friend bool operator!=(Vec2 a, Vec2 b) { return !(a == b); }
};
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm2(Vec2 a) { return dot(a, a); }
inline double norm(Vec2 a) { return std::sqrt(dot(a, a)); }
/// Perpendicular (rotated by +90 degrees in the y-down frame: (x, y) -> (-y, x)).
inline Vec2 perp(Vec2 a) { return {-a.y, a.x}; }

/// 2x3 affine map: (x, y) -> (a*x + b*y + c, d*x + e*y + f).
struct Affine2 {
    double a = 1, b = 0, c = 0, d = 0, e = 1, f = 0;
    Vec2 operator()(Vec2 p) const { return {a * p.x + b * p.y + c, d * p.x + e * p.y + f}; }
    /// Inverse map (requires a non-singular linear part).
    Affine2 inverse() const {
        const double det = a * e - b * d;
        Affine2 r;
        r.a = e / det;
        r.b = -b / det;
        r.d = -d / det;
        r.e = a / det;
        r.c = -(r.a * c + r.b * f);
        r.f = -(r.d * c + r.e * f);
        return r;
    }
};

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_GEOMETRY_HPP
// #include "image.hpp" (amalgamated)
// #include "detail/bilinear.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// Where a figure goes: its centre (x, y) in background pixels, a rotation in degrees
/// (positive = counter-clockwise on screen) and a uniform scale.
struct Placement {
    double x = 0, y = 0;
    double angle_deg = 0;
    double scale = 1;
};

/// The map from figure pixel coordinates to background coordinates of a placement.
inline Affine2 placement_transform(const Placement& p, int figure_width, int figure_height) {
    const double t = p.angle_deg * (3.14159265358979323846 / 180.0);
    const double c = std::cos(t) * p.scale, s = std::sin(t) * p.scale;
    const double cx = figure_width * 0.5, cy = figure_height * 0.5;
    // y points down: a counter-clockwise turn on screen is (x, y) -> (x c + y s, -x s + y c)
    Affine2 m;
    m.a = c;
    m.b = s;
    m.d = -s;
    m.e = c;
    m.c = p.x - (m.a * cx + m.b * cy);
    m.f = p.y - (m.d * cx + m.e * cy);
    return m;
}

/// Checks the numbers of a placement (finite, scale in (0, 64], |angle| <= 3600).
inline Status check_placement(const Placement& p, const char* what = "placement") {
    if (!std::isfinite(p.x) || !std::isfinite(p.y))
        return detail::error(Errc::invalid_argument, what, " position (", detail::num(p.x), ", ", detail::num(p.y),
                             ") is not allowed: coordinates must be finite numbers");
    if (!std::isfinite(p.scale) || !(p.scale >= 1e-6) || p.scale > 64)
        return detail::error(Errc::invalid_argument, what, " scale = ", detail::num(p.scale),
                             " is not allowed: must be a finite number in [1e-6, 64]");
    if (!std::isfinite(p.angle_deg) || std::fabs(p.angle_deg) > 3600)
        return detail::error(Errc::invalid_argument, what, " angle_deg = ", detail::num(p.angle_deg),
                             " is not allowed: must be a finite number in [-3600, 3600]");
    return Status();
}

namespace detail {
/// The engine of binarize(): returns its error (never raises).
inline Expected<Mask> binarize_impl(const ConstImageView<std::uint8_t>& img, int channel, std::uint8_t threshold,
                                    const Limits& lim) {
    CAMO_DETAIL_CHECK(detail::check_view("image", img));
    CAMO_DETAIL_CHECK(detail::check_dims("image", img.width(), img.height(), 1, 1, lim));
    CAMO_DETAIL_CHECK(detail::check_view("image", img));
    if (channel < 0 || channel >= img.channels())
        return detail::error(Errc::invalid_argument, "channel = ", channel,
                             " is not allowed: the image has channels 0..", img.channels() - 1);
    if (threshold == 0)
        return detail::error(Errc::invalid_argument,
                             "threshold = 0 is not allowed: must be in [1, 255] (0 would select every pixel)");
    Mask m = image_like<std::uint8_t>(img, 1);
    for (int y = 0; y < img.height(); ++y) {
        const std::uint8_t* s = img.row(y);
        std::uint8_t* d = m.row(y);
        for (int x = 0; x < img.width(); ++x)
            d[x] = s[std::ptrdiff_t(x) * img.channels() + channel] >= threshold ? 255 : 0;
    }
    return m;
}
}  // namespace detail

/// Soft alpha (or any single channel) to a binary mask: 255 where value >= threshold, else 0.
/// The image's size is checked against `lim`.
inline Expected<Mask> binarize(const ConstImageView<std::uint8_t>& img, int channel, std::uint8_t threshold = 128,
                               const Limits& lim = Limits()) {
    return detail::raise(detail::binarize_impl(img, channel, threshold, lim));
}

/// A figure resampled into background coordinates (full background size).
struct PlacedFigure {
    Image<std::uint8_t> rgb;  ///< 3 channels, figure colours where mask is set, 0 elsewhere
    Mask mask;                ///< 255 inside the placed figure
    Rect bbox;                ///< bounding box of mask
    Affine2 figure_to_background;
};

namespace detail {

/// Bounding box in background coordinates of the mask's box under a placement.
inline void placed_box(const Affine2& fwd, const Rect& mb, double& x0, double& y0, double& x1, double& y1) {
    x0 = y0 = 1e300;
    x1 = y1 = -1e300;
    const double cx[2] = {double(mb.x), double(mb.right())}, cy[2] = {double(mb.y), double(mb.bottom())};
    for (double u : cx)
        for (double v : cy) {
            const Vec2 q = fwd(Vec2(u, v));
            x0 = std::min(x0, q.x);
            y0 = std::min(y0, q.y);
            x1 = std::max(x1, q.x);
            y1 = std::max(y1, q.y);
        }
}

/// The engine of place_figure(): returns its error (never raises).
inline Expected<PlacedFigure> place_figure_impl(const ConstImageView<std::uint8_t>& figure,
                                                const ConstImageView<std::uint8_t>& mask, const Placement& at,
                                                int bg_width, int bg_height, const char* name, const Limits& lim) {
    CAMO_DETAIL_CHECK(detail::check_view(name, figure));
    CAMO_DETAIL_CHECK(detail::check_dims(name, figure.width(), figure.height(), figure.channels(), 1, lim));
    CAMO_DETAIL_CHECK(check_placement(at, name));
    CAMO_DETAIL_CHECK(detail::check_dims("background", bg_width, bg_height, 3, 1, lim));
    Mask own;
    ConstImageView<std::uint8_t> m = mask;
    if (m.empty()) {
        if (figure.channels() != 2 && figure.channels() != 4)
            return detail::error(Errc::invalid_argument, name, " has ", figure.channels(),
                                 " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
        CAMO_DETAIL_ASSIGN(own, binarize_impl(figure, figure.channels() - 1, 128, lim));
        m = own.cview();
    } else {
        CAMO_DETAIL_CHECK(detail::check_view("mask", m, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size(name, figure, "mask", m));
    }
    const std::size_t inside = count_nonzero(m);
    if (inside == 0) return detail::error(Errc::empty_input, name, "'s mask has no pixel inside: nothing to hide");

    const Affine2 fwd = placement_transform(at, figure.width(), figure.height());
    const Affine2 inv = fwd.inverse();
    // Bounding box of the mask's box corners in the background.
    const Rect mb = mask_bbox(m);
    double x0, y0, x1, y1;
    placed_box(fwd, mb, x0, y0, x1, y1);
    if (x1 <= 0 || y1 <= 0 || x0 >= bg_width || y0 >= bg_height)
        return detail::error(Errc::out_of_bounds, name, " placed at (", detail::num(at.x), ", ", detail::num(at.y),
                             ") with scale ", detail::num(at.scale), " lies entirely outside the ", bg_width, "x",
                             bg_height, " background");
    PlacedFigure out;
    out.figure_to_background = fwd;
    CAMO_DETAIL_ASSIGN(out.rgb, create_image<std::uint8_t>(bg_width, bg_height, 3, 0, lim));
    CAMO_DETAIL_ASSIGN(out.mask, create_image<std::uint8_t>(bg_width, bg_height, 1, 0, lim));
    // (clamped to the background before the casts: a huge figure's box may exceed int)
    auto clampd = [](double v, int lo, int hi) { return std::max(double(lo), std::min(double(hi), v)); };
    const int px0 = std::max(0, static_cast<int>(std::floor(clampd(x0, -2, bg_width + 2))) - 1);
    const int py0 = std::max(0, static_cast<int>(std::floor(clampd(y0, -2, bg_height + 2))) - 1);
    const int px1 = std::min(bg_width - 1, static_cast<int>(std::ceil(clampd(x1, -2, bg_width + 2))) + 1);
    const int py1 = std::min(bg_height - 1, static_cast<int>(std::ceil(clampd(y1, -2, bg_height + 2))) + 1);
    const int fc = figure.channels();
    bool clipped = false;
    for (int y = py0; y <= py1; ++y)
        for (int x = px0; x <= px1; ++x) {
            const Vec2 f = inv(Vec2(x + 0.5, y + 0.5));
            float a = 0;
            sample_bilinear(m, f.x, f.y, &a, Border::zero);
            if (a < 127.5f) continue;
            // colour: bilinear over inside pixels only
            const double fx = f.x - 0.5, fy = f.y - 0.5;
            const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
            const double ax = fx - ix, ay = fy - iy;
            double acc[3] = {0, 0, 0}, wsum = 0;
            for (int k = 0; k < 4; ++k) {
                const int sx = ix + (k & 1), sy = iy + (k >> 1);
                if (!m.contains(sx, sy) || m.at(sx, sy) == 0) continue;
                const double w = ((k & 1) ? ax : 1 - ax) * ((k >> 1) ? ay : 1 - ay);
                const std::uint8_t* p = figure.px(sx, sy);
                for (int ch = 0; ch < 3; ++ch) acc[ch] += w * p[fc >= 3 ? ch : 0];
                wsum += w;
            }
            if (wsum <= 0) continue;
            std::uint8_t* d = out.rgb.px(x, y);
            for (int ch = 0; ch < 3; ++ch) d[ch] = to_u8(static_cast<float>(acc[ch] / wsum));
            out.mask.at(x, y) = 255;
            if (x == 0 || y == 0 || x == bg_width - 1 || y == bg_height - 1) clipped = true;
        }
    // A figure touching the border was cut by it (or would be): refuse rather than hide half of it.
    if (clipped || x0 < 0 || y0 < 0 || x1 > bg_width || y1 > bg_height) {
        bool any_out = clipped;
        if (!any_out) {
            // the box extends out; check whether mask pixels actually map outside
            for (int v = mb.y; v < mb.bottom() && !any_out; ++v)
                for (int u = mb.x; u < mb.right(); ++u) {
                    if (!m.at(u, v)) continue;
                    const Vec2 q = fwd(Vec2(u + 0.5, v + 0.5));
                    if (q.x < 0.5 || q.y < 0.5 || q.x > bg_width - 0.5 || q.y > bg_height - 0.5) {
                        any_out = true;
                        break;
                    }
                }
        }
        if (any_out)
            return detail::error(Errc::out_of_bounds, name, " placed at (", detail::num(at.x), ", ", detail::num(at.y),
                                 ") with scale ", detail::num(at.scale), " and angle ", detail::num(at.angle_deg),
                                 " extends past the edge of the ", bg_width, "x", bg_height,
                                 " background: move it inside or scale it down");
    }
    out.bbox = mask_bbox(out.mask.cview());
    if (out.bbox.empty())
        return detail::error(Errc::empty_input, name, " at scale ", detail::num(at.scale),
                             " covers no background pixel: scale it up");
    return out;
}
}  // namespace detail

/// Resamples a figure (1..4 channels; its mask is `mask`, or its alpha channel if `mask` is
/// empty and the figure has 2 or 4 channels) into a background of bg_width x bg_height by inverse
/// mapping with bilinear interpolation. Colours are averaged over inside pixels only (no dark
/// fringe). A figure partly or entirely outside the background is an error. The figure's and
/// the background's sizes are checked against `lim`.
inline Expected<PlacedFigure> place_figure(const ConstImageView<std::uint8_t>& figure,
                                           const ConstImageView<std::uint8_t>& mask, const Placement& at, int bg_width,
                                           int bg_height, const char* name = "figure", const Limits& lim = Limits()) {
    return detail::raise(detail::place_figure_impl(figure, mask, at, bg_width, bg_height, name, lim));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_PLACEMENT_HPP
// #include "segment.hpp" (amalgamated)
// camo - segment: luminance quantization, flood-fill segmentation, speck merging, per-segment
// statistics, and the boundary contacts between a figure map and a background map.
// SPDX-License-Identifier: MIT
//
// Paper, section 4 ("Quantization and segmentation"): the L* image is quantized into a few levels
// and cut into connected segments by flood fill; background segments are cropped by the figures.
//
//  * fit_quantization: optimal 1-D k-means of the L* values over a 1000-bin histogram (bin width
//    0.1 L*), solved exactly by dynamic programming (divide-and-conquer over the monotone split
//    points). "Optimal" means: no other partition of the pixels into `levels` groups whose
//    boundaries fall between histogram bins has a smaller sum of squared deviations from the group
//    means (the bins are narrow, so this is the optimum for the image up to 0.1 L*).
//  * segment: optional Gaussian pre-smoothing (over the domain pixels only), quantization, an
//    iterative flood fill (explicit stack), then merging of specks into the neighbour they share
//    the longest boundary with, smallest first.
//
// All maps share one frame, the background's pixel grid. A domain mask limits the work to its
// pixels (labels are -1 elsewhere); the work is done in the domain's bounding box, so a small
// figure in a large frame costs little.
#ifndef CAMO_SEGMENT_HPP
#define CAMO_SEGMENT_HPP

// #include "error.hpp" (amalgamated)
// #include "hooks.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// #include "detail/parallel.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

// (CAMO_RESTRICT, from detail/macro_scope.hpp: restrict-qualified pointers let the compilers
// vectorize the smoothing loops at -O2)

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// Levels of L*: level k holds the values v with thresholds[k-1] <= v < thresholds[k].
struct Quantization {
    std::vector<float> thresholds;  ///< levels()-1 values, strictly ascending
    std::vector<float> values;      ///< levels() values: the mean L* of the pixels of each level
    int levels() const noexcept { return static_cast<int>(values.size()); }
    /// The level of a value: the number of thresholds <= L.
    int level_of(float L) const noexcept {
        return static_cast<int>(std::upper_bound(thresholds.begin(), thresholds.end(), L) - thresholds.begin());
    }
};

namespace detail {

inline constexpr int quant_bins = 1000;                // histogram bins over [0, 100]: 0.1 L* each
inline constexpr int max_quant_levels = 64;            // levels are stored in 8 bits (254, 255 are markers)
inline constexpr double max_smooth_sigma = 64.0;       // pre-smoothing radius limit (pixels)
inline constexpr std::size_t segment_grain_rows = 64;  // rows per parallel chunk of the row checks

inline int quant_bin(float v) noexcept {
    // Monotone in v: two values in different bins are strictly ordered like their bins.
    const float t = v * 10.0f;
    if (!(t >= 0.0f)) return 0;
    if (t >= static_cast<float>(quant_bins - 1)) return quant_bins - 1;
    return static_cast<int>(t);
}

/// Per-bin statistics: count, sums of (v - c) and (v - c)^2 about the bin centre c (small
/// numbers, so the DP's sums keep their precision), and the smallest and largest value.
struct QuantHistogram {
    std::vector<double> n, s, q;
    std::vector<float> lo, hi;
    QuantHistogram()
        : n(quant_bins, 0.0), s(quant_bins, 0.0), q(quant_bins, 0.0),
          lo(quant_bins, std::numeric_limits<float>::infinity()),
          hi(quant_bins, -std::numeric_limits<float>::infinity()) {}
    static double centre(int b) noexcept { return (b + 0.5) * 0.1; }
    void add(float v) noexcept { add(v, quant_bin(v)); }
    void add(float v, int b) noexcept {
        const std::size_t i = static_cast<std::size_t>(b);
        const double d = static_cast<double>(v) - centre(b);
        n[i] += 1.0;
        s[i] += d;
        q[i] += d * d;
        lo[i] = std::min(lo[i], v);
        hi[i] = std::max(hi[i], v);
    }
};

/// Optimal 1-D k-means over the nonempty bins (weighted points), exact dynamic programming.
/// D[c][j] = min_t D[c-1][t] + cost(t, j) over the first j points; the leftmost optimal t is
/// monotone in j (the cost obeys the quadrangle inequality), so each layer is solved by
/// divide and conquer in O(m log m) with an explicit stack.
inline Quantization fit_from_histogram(const QuantHistogram& h, int levels) {
    std::vector<int> bins;
    double total = 0, total_sum = 0;
    for (int b = 0; b < quant_bins; ++b) {
        const std::size_t i = static_cast<std::size_t>(b);
        if (h.n[i] > 0) {
            bins.push_back(b);
            total += h.n[i];
            total_sum += h.s[i] + h.n[i] * QuantHistogram::centre(b);
        }
    }
    const int m = static_cast<int>(bins.size());
    const double mu = total_sum / total;
    // Prefix sums of weight, shifted sum and shifted square sum (shift by the global mean).
    std::vector<double> W(static_cast<std::size_t>(m) + 1, 0.0), S(W), Q(W);
    for (int p = 0; p < m; ++p) {
        const std::size_t i = static_cast<std::size_t>(bins[static_cast<std::size_t>(p)]);
        const double c = QuantHistogram::centre(bins[static_cast<std::size_t>(p)]) - mu;
        const std::size_t u = static_cast<std::size_t>(p);
        W[u + 1] = W[u] + h.n[i];
        S[u + 1] = S[u] + h.s[i] + h.n[i] * c;
        Q[u + 1] = Q[u] + h.q[i] + 2.0 * c * h.s[i] + h.n[i] * c * c;
    }
    auto cost = [&](int a, int b) {  // points [a, b), a < b
        const std::size_t ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
        const double w = W[ub] - W[ua], s = S[ub] - S[ua];
        const double c = (Q[ub] - Q[ua]) - s * s / w;
        return c > 0 ? c : 0.0;
    };
    const int k = std::min(levels, m);
    const std::size_t stride = static_cast<std::size_t>(m) + 1;
    std::vector<double> prev(stride, std::numeric_limits<double>::infinity()), cur(prev);
    std::vector<int> opt(static_cast<std::size_t>(k + 1) * stride, 0);
    for (int j = 1; j <= m; ++j) prev[static_cast<std::size_t>(j)] = cost(0, j);
    struct Task {
        int jlo, jhi, tlo, thi;
    };
    std::vector<Task> stack;
    for (int c = 2; c <= k; ++c) {
        std::fill(cur.begin(), cur.end(), std::numeric_limits<double>::infinity());
        stack.clear();
        stack.push_back(Task{c, m, c - 1, m - 1});
        while (!stack.empty()) {
            const Task t = stack.back();
            stack.pop_back();
            if (t.jlo > t.jhi) continue;
            const int j = t.jlo + (t.jhi - t.jlo) / 2;
            int best_t = -1;
            double best = std::numeric_limits<double>::infinity();
            const int hi = std::min(j - 1, t.thi);
            for (int s = std::max(t.tlo, c - 1); s <= hi; ++s) {
                const double v = prev[static_cast<std::size_t>(s)] + cost(s, j);
                if (v < best || best_t < 0) {
                    best = v;
                    best_t = s;
                }
            }
            cur[static_cast<std::size_t>(j)] = best;
            opt[static_cast<std::size_t>(c) * stride + static_cast<std::size_t>(j)] = best_t;
            stack.push_back(Task{t.jlo, j - 1, t.tlo, best_t});
            stack.push_back(Task{j + 1, t.jhi, best_t, t.thi});
        }
        std::swap(prev, cur);
    }
    // Backtrack the cluster starts.
    std::vector<int> start(static_cast<std::size_t>(k) + 1, 0);
    start[static_cast<std::size_t>(k)] = m;
    for (int c = k, end = m; c >= 2; --c) {
        end = opt[static_cast<std::size_t>(c) * stride + static_cast<std::size_t>(end)];
        start[static_cast<std::size_t>(c - 1)] = end;
    }
    Quantization q;
    for (int c = 0; c < k; ++c) {
        const int a = start[static_cast<std::size_t>(c)], b = start[static_cast<std::size_t>(c) + 1];
        const std::size_t ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
        q.values.push_back(static_cast<float>(mu + (S[ub] - S[ua]) / (W[ub] - W[ua])));
    }
    for (int c = 1; c < k; ++c) {
        // Any threshold in (largest value below, smallest value above] splits the data the same
        // way; take the midpoint of the two level values (nearest-level rule for other images),
        // clamped into that interval so that level_of reproduces the partition exactly.
        const int a = start[static_cast<std::size_t>(c)];
        const float below = h.hi[static_cast<std::size_t>(bins[static_cast<std::size_t>(a) - 1])];
        const float above = h.lo[static_cast<std::size_t>(bins[static_cast<std::size_t>(a)])];
        float t = 0.5f * (q.values[static_cast<std::size_t>(c) - 1] + q.values[static_cast<std::size_t>(c)]);
        if (!(t > below)) t = above;
        if (t > above) t = above;
        q.thresholds.push_back(t);
    }
    return q;
}

inline Status check_mask_arg(const char* name, const ConstImageView<std::uint8_t>& mask, const char* ref_name,
                             const ConstImageView<float>& ref) {
    if (mask.empty()) return Status();
    CAMO_DETAIL_CHECK(check_view(name, mask, 1u << 1));
    return check_same_size(ref_name, ref, name, mask);
}

inline Status check_levels(int levels) {
    if (levels < 2 || levels > max_quant_levels)
        return error(Errc::invalid_argument, "levels = ", levels, " is not allowed: must be an integer in [2, ",
                     max_quant_levels, "]");
    return Status();
}

/// Bounding box and count of the domain (nonzero mask pixels; all pixels if the mask is empty).
inline Rect domain_bbox(const ConstImageView<std::uint8_t>& mask, int w, int h, std::size_t& count) {
    count = 0;
    if (mask.empty()) {
        count = std::size_t(w) * std::size_t(h);
        return Rect{0, 0, w, h};
    }
    int x0 = w, x1 = -1, y0 = h, y1 = -1;
    for (int y = 0; y < h; ++y) {
        const std::uint8_t* row = mask.row(y);
        std::size_t c = 0;
        for (int x = 0; x < w; ++x) c += row[x] != 0;
        if (c == 0) continue;
        count += c;
        y0 = std::min(y0, y);
        y1 = y;
        int a = 0, b = w - 1;
        while (!row[a]) ++a;
        while (!row[b]) --b;
        x0 = std::min(x0, a);
        x1 = std::max(x1, b);
    }
    if (count == 0) return Rect();
    return Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

}  // namespace detail

/// Fits `levels` luminance levels to the L* values under `mask` (an empty view means all pixels):
/// optimal 1-D k-means over a 1000-bin histogram of [0, 100] (values outside fall into the end
/// bins but keep their value in the means), exact by dynamic programming.
/// With fewer distinct bins than `levels` the empty levels are merged away: the result then has
/// as many levels as nonempty bins (one per distinct value when values are 0.1 apart or more).
/// Errors: empty or multi-channel L, mask of another size, mask without a pixel, levels outside
/// [2, 64], a non-finite L* under the mask.
inline Expected<Quantization> fit_quantization(const ConstImageView<float>& L,
                                               const ConstImageView<std::uint8_t>& mask = {}, int levels = 5) {
    CAMO_TRY(detail::check_view("L", L, 1u << 1));
    CAMO_TRY(detail::check_mask_arg("mask", mask, "L", L));
    CAMO_TRY(detail::check_levels(levels));
    std::size_t count = 0;
    const Rect r = detail::domain_bbox(mask, L.width(), L.height(), count);
    if (count == 0)
        return detail::raise(detail::error(Errc::empty_input, "mask has no nonzero pixel: nothing to quantize"));
    detail::QuantHistogram hist;
    for (int y = r.y; y < r.bottom(); ++y) {
        const float* row = L.row(y);
        const std::uint8_t* mrow = mask.empty() ? nullptr : mask.row(y);
        for (int x = r.x; x < r.right(); ++x) {
            if (mrow && !mrow[x]) continue;
            const float v = row[x];
            if (!std::isfinite(v))
                return detail::raise(detail::error(Errc::invalid_argument, "L at (", x, ", ", y, ") = ", detail::num(v),
                                                   " is not allowed: must be a finite L* value"));
            hist.add(v);
        }
    }
    return detail::fit_from_histogram(hist, levels);
}

enum class Connectivity { four, eight };

struct SegmentOptions {
    int levels = 5;                                  ///< quantization levels (ignored when a Quantization is given)
    Connectivity connectivity = Connectivity::four;  ///< flood-fill neighbourhood
    /// Gaussian pre-smoothing of L* before quantizing (pixels; 0 = none). Only domain pixels
    /// contribute (normalised convolution), so values outside the domain never leak in.
    double smooth_sigma = 1.0;
    /// Segments smaller than max(min_segment_pixels, ceil(min_segment_fraction * domain pixels))
    /// are merged into the neighbour with the longest shared boundary. The defaults give about
    /// 100-400 segments on ~512-pixel-wide photos (fewer on smooth ones, more on grass or bark).
    double min_segment_fraction = 0.00025;
    int min_segment_pixels = 16;
    // The parallel hook (row checks, smoothing, per-pixel level codes) and the size limits L is
    // checked against are the Context, segment()'s last argument.
};

/// Checks the rules of SegmentOptions that do not depend on the inputs: smooth_sigma in
/// [0, 64], min_segment_fraction in [0, 1], min_segment_pixels >= 0, a valid connectivity.
/// (`levels` is checked by segment() only when no Quantization is given.)
/// Returns the first violation (never raises); a nonempty prefix p names the fields "p.field".
inline Status check(const SegmentOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    CAMO_DETAIL_CHECK(detail::check_range((p + "smooth_sigma").c_str(), o.smooth_sigma, 0.0, detail::max_smooth_sigma));
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_segment_fraction").c_str(), o.min_segment_fraction, 0.0, 1.0));
    if (o.min_segment_pixels < 0)
        return detail::error(Errc::invalid_argument, p, "min_segment_pixels = ", o.min_segment_pixels,
                             " is not allowed: must be >= 0");
    if (o.connectivity != Connectivity::four && o.connectivity != Connectivity::eight)
        return detail::error(Errc::invalid_argument, p, "connectivity = ", static_cast<int>(o.connectivity),
                             " is not allowed: must be Connectivity::four or Connectivity::eight");
    return Status();
}

struct Segment {
    int level = 0;     ///< quantization level
    float value = 0;   ///< the level's representative L* (the paper's luminance l_i)
    float mean_L = 0;  ///< mean of the original (unsmoothed) L* over the segment
    std::size_t pixels = 0;
    double area = 0;  ///< pixels / pixel count of the whole image (the paper's a(q))
    /// 4-neighbour pixel edges between this segment and any different label of this map,
    /// including -1 (outside the domain), not counting the image border.
    double boundary_length = 0;
    Rect bbox;
};

struct Segmentation {
    Image<std::int32_t> labels;     ///< segment id per pixel, -1 outside the domain
    std::vector<Segment> segments;  ///< indexed by id
    Quantization quant;             ///< the levels used (fitted or given)
    /// Bounding box of the labelled pixels: every label outside it is -1. Functions reading a
    /// Segmentation rely on this; an empty Rect means "the whole image".
    Rect domain;
    std::size_t size() const noexcept { return segments.size(); }
};

namespace detail {

/// out[x] = sum_{|k|<=R} g[|k|] in[x + R + k] (in padded by R on both sides), summed as
/// g0 c0 + g1 (c-1 + c1) + g2 (c-2 + c2) + ... in that order. Blocks of 8 outputs with a fixed
/// trip count and restrict pointers let compilers vectorize at -O2 without changing a bit.
template <int R>
void conv_row_fixed(const float* CAMO_RESTRICT in, float* CAMO_RESTRICT out, std::size_t n,
                    const float* CAMO_RESTRICT g) {
    float gg[R + 1];
    for (int k = 0; k <= R; ++k) gg[k] = g[k];
    std::size_t x = 0;
    for (; x + 8 <= n; x += 8) {
        const float* c = in + x + R;
        float acc[8];
        for (int i = 0; i < 8; ++i) acc[i] = gg[0] * c[i];
        for (int k = 1; k <= R; ++k)
            for (int i = 0; i < 8; ++i) acc[i] += gg[k] * (c[i - k] + c[i + k]);
        for (int i = 0; i < 8; ++i) out[x + static_cast<std::size_t>(i)] = acc[i];
    }
    for (; x < n; ++x) {
        const float* c = in + x + R;
        float acc = gg[0] * c[0];
        for (int k = 1; k <= R; ++k) acc += gg[k] * (c[-k] + c[k]);
        out[x] = acc;
    }
}
inline void conv_row(const float* in, float* out, std::size_t n, const float* g, int R) {
    switch (R) {
        case 1: conv_row_fixed<1>(in, out, n, g); return;
        case 2: conv_row_fixed<2>(in, out, n, g); return;
        case 3: conv_row_fixed<3>(in, out, n, g); return;
        case 4: conv_row_fixed<4>(in, out, n, g); return;
        default: break;
    }
    for (std::size_t x = 0; x < n; ++x) {
        const float* c = in + x + R;
        float acc = g[0] * c[0];
        for (int k = 1; k <= R; ++k) acc += g[k] * (c[-k] + c[k]);
        out[x] = acc;
    }
}
inline void scale_row(const float* CAMO_RESTRICT in, float* CAMO_RESTRICT out, std::size_t n, float g) {
    std::size_t x = 0;
    for (; x + 8 <= n; x += 8)
        for (std::size_t i = 0; i < 8; ++i) out[x + i] = g * in[x + i];
    for (; x < n; ++x) out[x] = g * in[x];
}
inline void add_pair_row(float* CAMO_RESTRICT out, const float* CAMO_RESTRICT a, const float* CAMO_RESTRICT b,
                         std::size_t n, float g) {
    std::size_t x = 0;
    for (; x + 8 <= n; x += 8)
        for (std::size_t i = 0; i < 8; ++i) out[x + i] += g * (a[x + i] + b[x + i]);
    for (; x < n; ++x) out[x] += g * (a[x] + b[x]);
}
/// out[x] = sum_{|k|<=R} g[|k|] rows[R + k][x] (2R+1 row pointers; zero rows outside the
/// image), in the same order as conv_row.
inline void conv_col(const float* const* rows, float* out, std::size_t n, const float* g, int R) {
    scale_row(rows[R], out, n, g[0]);
    for (int k = 1; k <= R; ++k) add_pair_row(out, rows[R - k], rows[R + k], n, g[k]);
}
/// out[x] /= a[x] * b (the separable denominator of a row inside the domain).
inline void divide_row(float* CAMO_RESTRICT out, const float* CAMO_RESTRICT a, std::size_t n, float b) {
    std::size_t x = 0;
    for (; x + 8 <= n; x += 8)
        for (std::size_t i = 0; i < 8; ++i) out[x + i] /= a[x + i] * b;
    for (; x < n; ++x) out[x] /= a[x] * b;
}

/// The kernel of smooth_rows: g[k] = g(|k|) for k <= R = ceil(3 sigma), and the sums of the
/// kernel truncated to a row (hs) and to a column (vs), the denominators of full rows.
struct SmoothKernel {
    int R = 0;
    std::vector<float> g, hs, vs;
    SmoothKernel(int w, int h, double sigma) : R(static_cast<int>(std::ceil(3.0 * sigma))) {
        g.resize(static_cast<std::size_t>(R) + 1);
        for (int k = 0; k <= R; ++k)
            g[static_cast<std::size_t>(k)] = static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)));
        hs = sums(w);
        vs = sums(h);
    }

private:
    std::vector<float> sums(int n) const {  // the kernel truncated to [0, n)
        std::vector<float> s(static_cast<std::size_t>(n), 0.0f);
        for (int i = 0; i < n; ++i)
            for (int k = -R; k <= R; ++k)
                if (i + k >= 0 && i + k < n)
                    s[static_cast<std::size_t>(i)] += g[static_cast<std::size_t>(k < 0 ? -k : k)];
        return s;
    }
};

/// Output rows [y0, y1) of smooth_rows: reads the input rows [y0 - R, y1 + R) inside the image
/// (each through src once, in increasing order) into its own ring buffers. Every output row is
/// computed from the same filtered rows in the same order whatever the band, so bands give the
/// bits of one pass over the image.
template <class Src, class Sink>
void smooth_band(const SmoothKernel& kn, int w, int h, const std::vector<char>& full, int y0, int y1, Src&& src,
                 Sink&& sink) {
    const int R = kn.R;
    const std::size_t uR = static_cast<std::size_t>(R), K = 2 * uR + 1, W = static_cast<std::size_t>(w);
    const float* g = kn.g.data();
    std::vector<float> ring_n(K * W), ring_d(K * W), padv(W + 2 * uR, 0.0f), padm(W + 2 * uR, 0.0f);
    std::vector<float> zero(W, 0.0f), out(W), den(W);
    std::vector<const float*> rn(K), rd(K);
    for (int yin = std::max(0, y0 - R); yin < y1 + R; ++yin) {
        if (yin < h) {
            const std::size_t slot = static_cast<std::size_t>(yin) % K;
            src(yin, padv.data() + uR, padm.data() + uR);
            conv_row(padv.data(), ring_n.data() + slot * W, W, g, R);
            if (!full[static_cast<std::size_t>(yin)]) conv_row(padm.data(), ring_d.data() + slot * W, W, g, R);
        }
        const int y = yin - R;
        if (y < y0) continue;
        bool any_partial = false;
        for (int k = -R; k <= R; ++k) {
            const int yy = y + k;
            const std::size_t t = static_cast<std::size_t>(k + R);
            if (yy < 0 || yy >= h) {
                rn[t] = zero.data();
                rd[t] = zero.data();
                continue;
            }
            const std::size_t slot = static_cast<std::size_t>(yy) % K;
            rn[t] = ring_n.data() + slot * W;
            const bool f = full[static_cast<std::size_t>(yy)] != 0;
            rd[t] = f ? kn.hs.data() : ring_d.data() + slot * W;
            any_partial = any_partial || !f;
        }
        conv_col(rn.data(), out.data(), W, g, R);
        if (!any_partial) {
            divide_row(out.data(), kn.hs.data(), W, kn.vs[static_cast<std::size_t>(y)]);
        } else {
            conv_col(rd.data(), den.data(), W, g, R);
            for (std::size_t x = 0; x < W; ++x) out[x] = den[x] > 0.0f ? out[x] / den[x] : 0.0f;
        }
        sink(y, out.data());
    }
}

/// Streams the normalised Gaussian convolution G*(v m) / G*m (m in {0, 1}; outside the image
/// counts as m = 0) row by row through ring buffers of 2R+1 filtered rows, R = ceil(3 sigma).
/// src(y, v, m) fills row y (w values, v = 0 where m = 0); sink(y, out) receives the smoothed
/// row (meaningful where m = 1). full[y] says row y has m = 1 everywhere: rows whose whole
/// window is full skip the denominator (the product of the truncated 1-D kernel sums).
/// src is called once per row in increasing order, and full[y] is read only after src(y).
template <class Src, class Sink>
void smooth_rows(int w, int h, double sigma, const std::vector<char>& full, Src&& src, Sink&& sink) {
    const SmoothKernel kn(w, h, sigma);
    smooth_band(kn, w, h, full, 0, h, src, sink);
}

/// Output rows per band of smooth_rows_parallel: at least 64, and 4 R (R = ceil(3 sigma)) so
/// that the 2 R rows each band filters again stay a small share.
inline std::size_t smooth_band_rows(double sigma) {
    const std::size_t R = static_cast<std::size_t>(std::ceil(3.0 * sigma));
    return std::max<std::size_t>(64, 4 * R);
}

/// smooth_rows in bands of smooth_band_rows(sigma) output rows through the hook (serially
/// without one): the same output bits. src must not depend on the order or number of calls (a
/// band reads the 2R rows around it again) and full[] must be filled beforehand; sink(y, out) is
/// called once per row, from any thread, and must write only what belongs to row y.
template <class Src, class Sink>
Status smooth_rows_parallel(const ParallelFor& hook, int w, int h, double sigma, const std::vector<char>& full,
                            Src&& src, Sink&& sink) {
    const SmoothKernel kn(w, h, sigma);
    return parallel_chunks(hook, static_cast<std::size_t>(h), smooth_band_rows(sigma),
                           [&](std::size_t, std::size_t y0, std::size_t y1) {
                               smooth_band(kn, w, h, full, static_cast<int>(y0), static_cast<int>(y1), src, sink);
                           });
}

inline int find_root(std::vector<int>& parent, int a) {
    int r = a;
    while (parent[static_cast<std::size_t>(r)] != r) r = parent[static_cast<std::size_t>(r)];
    while (parent[static_cast<std::size_t>(a)] != r) {
        const int next = parent[static_cast<std::size_t>(a)];
        parent[static_cast<std::size_t>(a)] = r;
        a = next;
    }
    return r;
}

/// A maximal horizontal span of equal level inside the domain (columns local to the box; the
/// row is implied by the run's position in the row index).
struct Run {
    std::int32_t x0, x1;  ///< inclusive
    std::int32_t label;
};

/// Calls fn(i, j, n) for every run i of [a0, a1) and run j of [b0, b1) (two adjacent rows) that
/// overlap in n >= 1 columns.
template <class Fn>
void for_each_vertical_overlap(const std::vector<Run>& runs, std::size_t a0, std::size_t a1, std::size_t b0,
                               std::size_t b1, Fn&& fn) {
    std::size_t i = a0, j = b0;
    while (i < a1 && j < b1) {
        const Run& A = runs[i];
        const Run& B = runs[j];
        const std::int32_t lo = std::max(A.x0, B.x0), hi = std::min(A.x1, B.x1);
        if (lo <= hi) fn(i, j, hi - lo + 1);
        if (A.x1 < B.x1)
            ++i;
        else
            ++j;
    }
}

/// Merges every segment smaller than `min_px` into the neighbour with which it shares the most
/// 4-neighbour pixel edges (ties: the lower id); the smallest segment (ties: the lower id) goes
/// first, so the target is never smaller than the speck and the merged segment keeps the
/// target's level, the level of the larger one. A speck without a neighbour inside the domain
/// stays. Each merge removes one segment, so it terminates; no step depends on anything but the
/// sizes, ids and edge counts, so it is deterministic. `for_each_edge(fn)` must call fn(a, b, n)
/// for every adjacent pair of segments (any order, repeats allowed: the counts add up).
/// On return parent[] leads each initial segment to its root (find_root).
template <class ForEachEdge>
void merge_specks(std::vector<std::size_t>& size, std::size_t min_px, ForEachEdge&& for_each_edge,
                  std::vector<int>& parent) {
    const int n = static_cast<int>(size.size());
    parent.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) parent[static_cast<std::size_t>(i)] = i;
    std::vector<char> small(static_cast<std::size_t>(n), 0);
    std::size_t nsmall = 0;
    for (int i = 0; i < n; ++i)
        if (size[static_cast<std::size_t>(i)] < min_px) {
            small[static_cast<std::size_t>(i)] = 1;
            ++nsmall;
        }
    if (nsmall == 0) return;
    struct Entry {
        int id;
        std::size_t count;
    };
    // Adjacency lists of the small segments (CSR, one entry per reported pair).
    std::vector<std::size_t> off(static_cast<std::size_t>(n) + 1, 0);
    for_each_edge([&](int a, int b, std::size_t) {
        if (small[static_cast<std::size_t>(a)]) ++off[static_cast<std::size_t>(a) + 1];
        if (small[static_cast<std::size_t>(b)]) ++off[static_cast<std::size_t>(b) + 1];
    });
    for (int i = 0; i < n; ++i) off[static_cast<std::size_t>(i) + 1] += off[static_cast<std::size_t>(i)];
    std::vector<Entry> pool(off.back());
    {
        std::vector<std::size_t> fill(off.begin(), off.end() - 1);
        for_each_edge([&](int a, int b, std::size_t c) {
            if (small[static_cast<std::size_t>(a)]) pool[fill[static_cast<std::size_t>(a)]++] = Entry{b, c};
            if (small[static_cast<std::size_t>(b)]) pool[fill[static_cast<std::size_t>(b)]++] = Entry{a, c};
        });
    }
    std::vector<std::size_t> begin(off.begin(), off.end() - 1), len(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
        len[static_cast<std::size_t>(i)] = off[static_cast<std::size_t>(i) + 1] - off[static_cast<std::size_t>(i)];
    // Min-heap of (size, id); stale entries are skipped when popped.
    using Key = std::pair<std::size_t, int>;
    std::vector<Key> heap;
    heap.reserve(nsmall);
    for (int i = 0; i < n; ++i)
        if (small[static_cast<std::size_t>(i)]) heap.push_back(Key{size[static_cast<std::size_t>(i)], i});
    std::make_heap(heap.begin(), heap.end(), std::greater<Key>());
    while (!heap.empty()) {
        std::pop_heap(heap.begin(), heap.end(), std::greater<Key>());
        const Key top = heap.back();
        heap.pop_back();
        const int a = top.second;
        const std::size_t ua = static_cast<std::size_t>(a);
        if (parent[ua] != a || size[ua] != top.first || size[ua] >= min_px) continue;
        // Resolve the neighbours to their current roots and add up the shared edges.
        Entry* e = pool.data() + begin[ua];
        const std::size_t m = len[ua];
        for (std::size_t t = 0; t < m; ++t) e[t].id = find_root(parent, e[t].id);
        std::sort(e, e + m, [](const Entry& p, const Entry& q) { return p.id < q.id; });
        std::size_t o = 0;
        for (std::size_t t = 0; t < m; ++t) {
            if (e[t].id == a) continue;
            if (o > 0 && e[o - 1].id == e[t].id)
                e[o - 1].count += e[t].count;
            else
                e[o++] = e[t];
        }
        len[ua] = o;
        if (o == 0) continue;  // isolated: nothing to merge into
        std::size_t best = 0;
        for (std::size_t t = 1; t < o; ++t)
            if (e[t].count > e[best].count) best = t;
        const int r = e[best].id;
        const std::size_t ur = static_cast<std::size_t>(r);
        const bool r_was_small = size[ur] < min_px;
        parent[ua] = r;
        size[ur] += size[ua];
        if (r_was_small) {
            // r may be merged again: it inherits a's neighbours (resolved lazily).
            const std::size_t nb = pool.size();
            pool.resize(nb + len[ur] + o);
            std::copy(pool.begin() + static_cast<std::ptrdiff_t>(begin[ur]),
                      pool.begin() + static_cast<std::ptrdiff_t>(begin[ur] + len[ur]),
                      pool.begin() + static_cast<std::ptrdiff_t>(nb));
            std::copy(pool.begin() + static_cast<std::ptrdiff_t>(begin[ua]),
                      pool.begin() + static_cast<std::ptrdiff_t>(begin[ua] + o),
                      pool.begin() + static_cast<std::ptrdiff_t>(nb + len[ur]));
            begin[ur] = nb;
            len[ur] += o;
            if (size[ur] < min_px) {
                heap.push_back(Key{size[ur], r});
                std::push_heap(heap.begin(), heap.end(), std::greater<Key>());
            }
        }
    }
}

/// Checks a Quantization given to segment(): 1 to 64 finite values, one threshold fewer, the
/// thresholds finite and strictly ascending.
inline Status check_given_quantization(const Quantization& g) {
    if (g.values.empty() || g.values.size() > static_cast<std::size_t>(max_quant_levels) ||
        g.thresholds.size() + 1 != g.values.size())
        return error(Errc::invalid_argument, "given quantization has ", g.values.size(), " values and ",
                     g.thresholds.size(), " thresholds: must have 1 to 64 values and one threshold fewer");
    for (std::size_t i = 0; i < g.values.size(); ++i)
        if (!std::isfinite(g.values[i]))
            return error(Errc::invalid_argument, "given quantization value[", i, "] = ", num(g.values[i]),
                         " is not allowed: must be finite");
    for (std::size_t i = 0; i < g.thresholds.size(); ++i)
        if (!std::isfinite(g.thresholds[i]) || (i > 0 && !(g.thresholds[i] > g.thresholds[i - 1])))
            return error(Errc::invalid_argument, "given quantization threshold[", i, "] = ", num(g.thresholds[i]),
                         " is not allowed: thresholds must be finite and strictly ascending");
    return Status();
}

/// The first non-finite L* of the domain in raster order (found by segment's row checks).
struct SegmentBadValue {
    bool bad = false;
    int x = 0, y = 0;
    float v = 0;
};

/// The engine of segment() over checked arguments, one member per step, called by run() in
/// this order: row coding (row checks, smoothing, a code per pixel in the label image), the
/// levels (fitted or given), the runs of equal level, the flood-fill labels over the runs, the
/// speck merge, the renumbering in raster order and the per-segment statistics. It returns
/// its errors (never raises). All work is in the domain's bounding box r (local coordinates).
class Segmenter {
public:
    Segmenter(const ConstImageView<float>& L_in, const ConstImageView<std::uint8_t>& domain_in,
              const SegmentOptions& options_in, const Quantization* given_in, const Context& ctx_in)
        : L(L_in), domain(domain_in), options(options_in), given(given_in), ctx(ctx_in), hook(ctx_in.parallel) {}

    Expected<Segmentation> run() {
        r = domain_bbox(domain, L.width(), L.height(), count);
        if (count == 0) return error(Errc::empty_input, "domain has no nonzero pixel: nothing to segment");
        w = r.w;
        h = r.h;
        W = static_cast<std::size_t>(w);
        full.assign(static_cast<std::size_t>(h), 1);
        CAMO_DETAIL_ASSIGN(out.labels, detail::create_image<std::int32_t>(L.width(), L.height(), 1, -1, ctx.limits));
        out.domain = r;
        CAMO_DETAIL_CHECK(code_rows());
        fit_levels();
        build_runs();
        CAMO_DETAIL_CHECK(flood_fill_labels());
        merge_small_segments();
        renumber();
        CAMO_DETAIL_CHECK(statistics());
        return std::move(out);
    }

private:
    const ConstImageView<float>& L;
    const ConstImageView<std::uint8_t>& domain;
    const SegmentOptions& options;
    const Quantization* given;
    const Context& ctx;
    const ParallelFor& hook;

    Rect r;                 // the domain's bounding box
    std::size_t count = 0;  // domain pixels
    int w = 0, h = 0;       // r's size
    std::size_t W = 0;
    Segmentation out;
    std::vector<char> full;  // full[y]: row y lies in the domain
    SegmentBadValue bad;     // the first non-finite L* of the domain in raster order
    QuantHistogram hist;
    std::vector<std::uint8_t> given_lut;      // level per bin, 254 where a threshold falls inside it
    std::vector<std::uint8_t> level_of_code;  // fitted levels: level per histogram bin
    std::vector<Run> runs;                    // runs of equal level, in raster order
    std::vector<std::uint8_t> run_level;
    std::vector<std::size_t> row_start;  // runs of row y: [row_start[y], row_start[y + 1])
    std::size_t nr = 0;                  // runs.size()
    int ext = 0;                         // 1 with Connectivity::eight (diagonal contacts)
    std::vector<std::size_t> size;       // pixels per flood-fill segment
    std::vector<std::uint8_t> seg_level;
    std::vector<int> parent;         // the speck merge's union-find over the flood-fill segments
    std::vector<int> root_of_final;  // the root of each final id
    std::size_t ns = 0;              // final segments

    const std::uint8_t* mrow(int y) const { return domain.empty() ? nullptr : domain.row(r.y + y) + r.x; }
    const float* lrow(int y) const { return L.row(r.y + y) + r.x; }
    std::int32_t* code_row(int y) { return out.labels.row(r.y + y) + r.x; }

    // ---- 1-2. Row coding ----
    // Rows are checked as they are read (before anything is returned): full[y] says the row
    // lies in the domain, a non-finite L* in the domain is an error.
    void check_row(int y, SegmentBadValue& first) {
        const std::uint8_t* mr = mrow(y);
        const float* lr = lrow(y);
        bool f = true, finite = true;
        if (mr) {
            for (int x = 0; x < w; ++x) {
                f = f && mr[x] != 0;
                finite = finite && (!mr[x] || std::isfinite(lr[x]));
            }
        } else {
            for (int x = 0; x < w; ++x) finite = finite && std::isfinite(lr[x]);
        }
        full[static_cast<std::size_t>(y)] = f ? 1 : 0;
        if (!finite && !first.bad) {
            for (int x = 0; x < w; ++x)
                if ((!mr || mr[x]) && !std::isfinite(lr[x])) {
                    first.bad = true;
                    first.x = r.x + x;
                    first.y = r.y + y;
                    first.v = lr[x];
                    break;
                }
        }
    }
    void build_given_lut() {
        given_lut.assign(static_cast<std::size_t>(quant_bins), 0);
        for (std::size_t b = 0; b < given_lut.size(); ++b) {
            unsigned below = 0;
            bool inside = false;
            for (float t : given->thresholds) {
                const std::size_t tb = static_cast<std::size_t>(quant_bin(t));
                below += tb < b;
                inside = inside || tb == b;
            }
            given_lut[b] = inside ? std::uint8_t(254) : static_cast<std::uint8_t>(below);
        }
    }
    void given_codes(int y, const float* vals) {  // writes row y only
        const std::uint8_t* mr = mrow(y);
        std::int32_t* cr = code_row(y);
        for (int x = 0; x < w; ++x) {
            if (mr && !mr[x]) continue;
            std::uint8_t lv = given_lut[static_cast<std::size_t>(quant_bin(vals[x]))];
            if (lv == 254) lv = static_cast<std::uint8_t>(given->level_of(vals[x]));
            cr[x] = lv;
        }
    }
    void fitted_codes(int y, const float* vals) {  // the histogram: rows in raster order
        const std::uint8_t* mr = mrow(y);
        std::int32_t* cr = code_row(y);
        for (int x = 0; x < w; ++x) {
            if (mr && !mr[x]) continue;
            const int b = quant_bin(vals[x]);
            hist.add(vals[x], b);
            cr[x] = b;
        }
    }
    void code_values(int y, const float* vals) {  // the serial smoothing's sink
        if (bad.bad) return;
        if (given)
            given_codes(y, vals);
        else
            fitted_codes(y, vals);
    }
    void load_row(int y, float* v, float* m) const {  // the smoothing's input row y
        const std::uint8_t* mr = mrow(y);
        const float* lr = lrow(y);
        if (!mr) {
            std::copy(lr, lr + w, v);
            std::fill(m, m + w, 1.0f);
        } else {
            for (int x = 0; x < w; ++x) {
                const bool in = mr[x] != 0;
                v[x] = in ? lr[x] : 0.0f;
                m[x] = in ? 1.0f : 0.0f;
            }
        }
    }
    void keep_values(int y, const float* vals) {  // the parallel smoothing's sink: writes row y only
        if (given) {
            given_codes(y, vals);
            return;
        }
        const std::uint8_t* mr = mrow(y);
        std::int32_t* cr = code_row(y);
        for (int x = 0; x < w; ++x)
            if (!mr || mr[x]) std::memcpy(cr + x, vals + x, sizeof(float));
    }
    void code_rows_serial(bool smooth) {
        if (smooth) {
            smooth_rows(
                w, h, options.smooth_sigma, full,
                [&](int y, float* v, float* m) {
                    check_row(y, bad);
                    load_row(y, v, m);
                    if (bad.bad) std::fill(v, v + w, 0.0f);  // keep the arithmetic finite
                },
                [&](int y, const float* vals) { code_values(y, vals); });
        } else {
            for (int y = 0; y < h; ++y) {
                check_row(y, bad);
                code_values(y, lrow(y));
            }
        }
    }
    // Through the hook, the same values in three steps: the rows are checked in chunks
    // (full[] and the first bad value in raster order); they are smoothed in bands, each
    // smoothed row turned into levels at once (given levels) or kept in its code row as
    // float bits; the histogram of fitted levels is then filled serially in raster order.
    Status code_rows_parallel(bool smooth) {
        const std::size_t H = static_cast<std::size_t>(h), grain = segment_grain_rows;
        std::vector<SegmentBadValue> first_bad(Chunks(H, grain).count());
        CAMO_DETAIL_CHECK(parallel_chunks(hook, H, grain, [&](std::size_t c, std::size_t y0, std::size_t y1) {
            for (std::size_t y = y0; y < y1; ++y) check_row(static_cast<int>(y), first_bad[c]);
        }));
        for (const SegmentBadValue& b : first_bad)
            if (b.bad) {
                bad = b;
                break;
            }
        if (bad.bad) return Status();
        static_assert(sizeof(float) == sizeof(std::int32_t), "smoothed values are kept in the label image");
        if (smooth)
            CAMO_DETAIL_CHECK(smooth_rows_parallel(
                hook, w, h, options.smooth_sigma, full, [&](int y, float* v, float* m) { load_row(y, v, m); },
                [&](int y, const float* vals) { keep_values(y, vals); }));
        else if (given)
            CAMO_DETAIL_CHECK(parallel_chunks(hook, H, grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (std::size_t y = y0; y < y1; ++y) given_codes(static_cast<int>(y), lrow(static_cast<int>(y)));
            }));
        if (!given) {
            std::vector<float> vals(W);
            for (int y = 0; y < h; ++y) {
                const float* v = lrow(y);
                if (smooth) {
                    std::memcpy(vals.data(), code_row(y), W * sizeof(float));
                    v = vals.data();
                }
                fitted_codes(y, v);
            }
        }
        return Status();
    }
    // Smoothed values, streamed into a code per pixel, kept in the output label image (no
    // extra buffer): the histogram bin when the levels are fitted (every value of a bin falls
    // into the same fitted level), the level when they are given; -1 outside the domain.
    Status code_rows() {
        if (given) build_given_lut();
        const bool smooth = options.smooth_sigma > 1e-6;  // (below, sigma^2 underflows: no smoothing)
        if (!hook)
            code_rows_serial(smooth);
        else
            CAMO_DETAIL_CHECK(code_rows_parallel(smooth));
        if (bad.bad)
            return error(Errc::invalid_argument, "L at (", bad.x, ", ", bad.y, ") = ", num(bad.v),
                         " is not allowed: must be a finite L* value");
        return Status();
    }

    // ---- The levels: the given ones, or fitted to the histogram (a level per bin) ----
    void fit_levels() {
        if (given) {
            out.quant = *given;
        } else {
            out.quant = fit_from_histogram(hist, options.levels);
            level_of_code.assign(static_cast<std::size_t>(quant_bins), 0);
            for (std::size_t b = 0; b < level_of_code.size(); ++b)
                if (hist.n[b] > 0) level_of_code[b] = static_cast<std::uint8_t>(out.quant.level_of(hist.lo[b]));
        }
    }

    // ---- 3a. Runs of equal level, row by row (raster order) ----
    void build_runs() {
        const Quantization& q = out.quant;
        row_start.assign(static_cast<std::size_t>(h) + 1, 0);
        {
            // Level per code (255 outside the domain), then maximal runs of equal level per row.
            std::vector<std::uint8_t> lut_store(static_cast<std::size_t>(quant_bins) + 1, 255);
            const std::uint8_t* lut = lut_store.data() + 1;  // lut[-1] = 255: outside the domain
            if (given)
                for (int l = 0; l < q.levels(); ++l)
                    lut_store[static_cast<std::size_t>(l) + 1] = static_cast<std::uint8_t>(l);
            else
                for (std::size_t b = 0; b < level_of_code.size(); ++b) lut_store[b + 1] = level_of_code[b];
            std::vector<std::uint8_t> lev(W);
            for (int y = 0; y < h; ++y) {
                row_start[static_cast<std::size_t>(y)] = runs.size();
                std::int32_t* cr = code_row(y);
                for (std::size_t x = 0; x < W; ++x) lev[x] = lut[cr[x]];
                std::fill(cr, cr + w, -1);  // the codes are no longer needed: labels start at -1
                for (int x = 0; x < w;) {
                    const std::uint8_t lv = lev[static_cast<std::size_t>(x)];
                    int e = x + 1;
                    while (e < w && lev[static_cast<std::size_t>(e)] == lv) ++e;
                    if (lv != 255) {
                        runs.push_back(Run{x, e - 1, -1});
                        run_level.push_back(lv);
                    }
                    x = e;
                }
            }
        }
        row_start[static_cast<std::size_t>(h)] = runs.size();
        nr = runs.size();
        ext = options.connectivity == Connectivity::eight ? 1 : 0;
    }

    // ---- 3b. The flood fill over the runs ----
    // For each run, the first run of the row above and of the row below that can touch it
    // (ends at or after x0 - ext), found by one merge-like sweep per pair of rows.
    Status find_touching_runs(std::vector<std::uint32_t>& first_up, std::vector<std::uint32_t>& first_dn) {
        return parallel_chunks(hook, static_cast<std::size_t>(h), segment_grain_rows,
                               [&](std::size_t, std::size_t ya, std::size_t yb) {
                                   for (int y = static_cast<int>(ya); y < static_cast<int>(yb); ++y) {
                                       const std::size_t b = row_start[static_cast<std::size_t>(y)],
                                                         e = row_start[static_cast<std::size_t>(y) + 1];
                                       if (y > 0) {
                                           std::size_t t = row_start[static_cast<std::size_t>(y) - 1];
                                           for (std::size_t i = b; i < e; ++i) {
                                               while (t < b && runs[t].x1 < runs[i].x0 - ext) ++t;
                                               first_up[i] = static_cast<std::uint32_t>(t);
                                           }
                                       }
                                       if (y + 1 < h) {
                                           const std::size_t nb = row_start[static_cast<std::size_t>(y) + 2];
                                           std::size_t t = e;
                                           for (std::size_t i = b; i < e; ++i) {
                                               while (t < nb && runs[t].x1 < runs[i].x0 - ext) ++t;
                                               first_dn[i] = static_cast<std::uint32_t>(t);
                                           }
                                       }
                                   }
                               });
    }
    // Connected segments of equal level (an explicit stack): label, size and level per segment.
    Status flood_fill_labels() {
        std::vector<std::uint32_t> first_up(nr), first_dn(nr);  // nr <= pixels < 2^31
        CAMO_DETAIL_CHECK(find_touching_runs(first_up, first_dn));
        std::vector<std::pair<std::size_t, int>> stack;  // (run, row)
        std::size_t s = 0;
        for (int sy = 0; sy < h; ++sy) {
            for (; s < row_start[static_cast<std::size_t>(sy) + 1]; ++s) {
                if (runs[s].label >= 0) continue;
                const std::int32_t id = static_cast<std::int32_t>(size.size());
                const std::uint8_t lv = run_level[s];
                std::size_t cnt = 0;
                runs[s].label = id;
                stack.emplace_back(s, sy);
                while (!stack.empty()) {
                    const std::size_t ci = stack.back().first;
                    const int cy = stack.back().second;
                    stack.pop_back();
                    const std::int32_t cx1 = runs[ci].x1 + ext;
                    cnt += static_cast<std::size_t>(runs[ci].x1 - runs[ci].x0 + 1);
                    if (cy > 0)
                        for (std::size_t t = first_up[ci], e = row_start[static_cast<std::size_t>(cy)];
                             t < e && runs[t].x0 <= cx1; ++t)
                            if (runs[t].label < 0 && run_level[t] == lv) {
                                runs[t].label = id;
                                stack.emplace_back(t, cy - 1);
                            }
                    if (cy + 1 < h)
                        for (std::size_t t = first_dn[ci], e = row_start[static_cast<std::size_t>(cy) + 2];
                             t < e && runs[t].x0 <= cx1; ++t)
                            if (runs[t].label < 0 && run_level[t] == lv) {
                                runs[t].label = id;
                                stack.emplace_back(t, cy + 1);
                            }
                }
                size.push_back(cnt);
                seg_level.push_back(lv);
            }
        }
        return Status();
    }

    // ---- 4. Speck merging over the segment adjacency (4-neighbour pixel edges, counted on runs) ----
    template <class Fn>
    void for_each_adjacency(Fn&& fn) const {
        for (int y = 0; y < h; ++y) {
            const std::size_t b = row_start[static_cast<std::size_t>(y)];
            const std::size_t e = row_start[static_cast<std::size_t>(y) + 1];
            for (std::size_t t = b; t + 1 < e; ++t)
                if (runs[t].x1 + 1 == runs[t + 1].x0 && runs[t].label != runs[t + 1].label)
                    fn(runs[t].label, runs[t + 1].label, std::size_t(1));
            if (y + 1 < h)
                for_each_vertical_overlap(runs, b, e, e, row_start[static_cast<std::size_t>(y) + 2],
                                          [&](std::size_t i, std::size_t j, std::int32_t n) {
                                              if (runs[i].label != runs[j].label)
                                                  fn(runs[i].label, runs[j].label, static_cast<std::size_t>(n));
                                          });
        }
    }
    void merge_small_segments() {
        const double frac_px = std::ceil(options.min_segment_fraction * static_cast<double>(count));
        const std::size_t min_px =
            std::max(static_cast<std::size_t>(options.min_segment_pixels), static_cast<std::size_t>(frac_px));
        merge_specks(
            size, min_px, [&](auto&& fn) { for_each_adjacency(fn); }, parent);
    }

    // ---- 5. Final ids in raster order of the first pixel ----
    void renumber() {
        std::vector<std::int32_t> final_id(parent.size(), -1);
        for (std::size_t t = 0; t < nr; ++t) {
            const int root = find_root(parent, runs[t].label);
            std::int32_t& f = final_id[static_cast<std::size_t>(root)];
            if (f < 0) {
                f = static_cast<std::int32_t>(root_of_final.size());
                root_of_final.push_back(root);
            }
            runs[t].label = f;
        }
        ns = root_of_final.size();
    }

    // ---- 6. Labels and statistics, per run ----
    double label_run(int y, std::size_t t) {  // fills the labels of run t of row y, returns its L* sum
        const Run& run = runs[t];
        std::int32_t* orow = out.labels.row(r.y + y) + r.x;
        std::fill(orow + run.x0, orow + run.x1 + 1, run.label);
        const float* lr = lrow(y);
        double s = 0;
        for (std::int32_t x = run.x0; x <= run.x1; ++x) s += static_cast<double>(lr[x]);
        return s;
    }
    // Boundary edges: every pixel edge to an in-image pixel of another label (or -1); vertical
    // ones as run length minus the overlap with same-label runs.
    Status statistics() {
        std::vector<double> sumL(ns, 0.0);
        std::vector<std::size_t> px(ns, 0);
        std::vector<std::int64_t> edges(ns, 0);
        std::vector<int> x0(ns, w), x1(ns, -1), y0(ns, h), y1(ns, -1);
        const int IW = L.width(), IH = L.height();
        // With a hook, the per-pixel part first (labels, the L* sum of each run) in chunks of rows;
        // the per-segment totals below then add the same run sums in the same order.
        std::vector<double> run_sum;
        if (hook) {
            run_sum.resize(nr);
            CAMO_DETAIL_CHECK(parallel_chunks(hook, static_cast<std::size_t>(h), segment_grain_rows,
                                              [&](std::size_t, std::size_t ya, std::size_t yb) {
                                                  for (std::size_t y = ya; y < yb; ++y)
                                                      for (std::size_t t = row_start[y]; t < row_start[y + 1]; ++t)
                                                          run_sum[t] = label_run(static_cast<int>(y), t);
                                              }));
        }
        for (int y = 0; y < h; ++y) {
            const std::size_t b = row_start[static_cast<std::size_t>(y)],
                              e = row_start[static_cast<std::size_t>(y) + 1];
            const bool has_up = r.y + y > 0, has_down = r.y + y + 1 < IH;
            for (std::size_t t = b; t < e; ++t) {
                const Run& run = runs[t];
                const std::size_t a = static_cast<std::size_t>(run.label);
                const std::int32_t len = run.x1 - run.x0 + 1;
                sumL[a] += hook ? run_sum[t] : label_run(y, t);
                px[a] += static_cast<std::size_t>(len);
                x0[a] = std::min<std::int32_t>(x0[a], run.x0);  // (newlib's int32_t is long, not int)
                x1[a] = std::max<std::int32_t>(x1[a], run.x1);
                y0[a] = std::min<std::int32_t>(y0[a], y);
                y1[a] = std::max<std::int32_t>(y1[a], y);
                if (r.x + run.x0 > 0)
                    edges[a] += !(t > b && runs[t - 1].x1 + 1 == run.x0 && runs[t - 1].label == run.label);
                if (r.x + run.x1 + 1 < IW)
                    edges[a] += !(t + 1 < e && runs[t + 1].x0 == run.x1 + 1 && runs[t + 1].label == run.label);
                edges[a] += (has_up ? len : 0) + (has_down ? len : 0);
            }
            if (y + 1 < h)
                for_each_vertical_overlap(runs, b, e, e, row_start[static_cast<std::size_t>(y) + 2],
                                          [&](std::size_t i, std::size_t j, std::int32_t n) {
                                              if (runs[i].label == runs[j].label)
                                                  edges[static_cast<std::size_t>(runs[i].label)] -= 2 * n;
                                          });
        }
        const Quantization& q = out.quant;
        const double total_px = static_cast<double>(L.pixel_count());
        out.segments.resize(ns);
        for (std::size_t i = 0; i < ns; ++i) {
            Segment& s = out.segments[i];
            s.level = seg_level[static_cast<std::size_t>(root_of_final[i])];
            s.value = q.values[static_cast<std::size_t>(s.level)];
            s.pixels = px[i];
            s.mean_L = static_cast<float>(sumL[i] / static_cast<double>(px[i]));
            s.area = static_cast<double>(px[i]) / total_px;
            s.boundary_length = static_cast<double>(edges[i]);
            s.bbox = Rect{r.x + x0[i], r.y + y0[i], x1[i] - x0[i] + 1, y1[i] - y0[i] + 1};
        }
        return Status();
    }
};

/// The engine of segment(): checks its arguments, returns its error (never raises).
inline Expected<Segmentation> segment_impl(const ConstImageView<float>& L, const ConstImageView<std::uint8_t>& domain,
                                           const SegmentOptions& options, const Quantization* given,
                                           const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("L", L, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_dims("L", L.width(), L.height(), 1, sizeof(std::int32_t) * 4, ctx.limits));
    CAMO_DETAIL_CHECK(detail::check_mask_arg("domain", domain, "L", L));
    if (!given) CAMO_DETAIL_CHECK(detail::check_levels(options.levels));
    CAMO_DETAIL_CHECK(check(options));
    if (given) CAMO_DETAIL_CHECK(detail::check_given_quantization(*given));
    return Segmenter(L, domain, options, given, ctx).run();
}

}  // namespace detail
/// Quantizes and segments the L* image over `domain` (nonzero pixels; an empty view means all):
/// 1. Gaussian pre-smoothing (options.smooth_sigma, domain pixels only);
/// 2. levels: fitted to the smoothed domain values by fit_quantization, or `given` (used as is,
///    thresholds and values; options.levels is then ignored);
/// 3. connected segments of equal level by an iterative flood fill (options.connectivity) over
///    the horizontal runs of equal level, with an explicit stack;
/// 4. specks (see SegmentOptions) merged into the neighbour with the longest shared boundary,
///    smallest first; the merged segment keeps the level of the larger of the two.
/// Ids are numbered in raster order of each segment's first pixel. Segment::value is the level's
/// value from the quantization, Segment::mean_L the mean of the unsmoothed L*.
/// Errors: empty or multi-channel L, domain of another size, a domain without a pixel, levels
/// outside [2, 64], smooth_sigma outside [0, 64], min_segment_fraction outside [0, 1],
/// min_segment_pixels < 0, a malformed given quantization, a non-finite L* in the domain, an L
/// over ctx.limits. ctx.parallel (optional) runs the row loops: the same bytes with or without it.
inline Expected<Segmentation> segment(const ConstImageView<float>& L, const ConstImageView<std::uint8_t>& domain = {},
                                      const SegmentOptions& options = {}, const Quantization* given = nullptr,
                                      const Context& ctx = {}) {
    return detail::raise(detail::segment_impl(L, domain, options, given, ctx));
}

/// An RGB picture of a segmentation for stage images: a fixed colour per id (from a hash of the
/// id), black where the label is -1.
inline Image<std::uint8_t> false_colour(const Segmentation& s) {
    if (s.labels.empty()) return Image<std::uint8_t>();
    Image<std::uint8_t> img = detail::image_like<std::uint8_t>(s.labels, 3, 0);
    for (int y = 0; y < img.height(); ++y) {
        const std::int32_t* row = s.labels.row(y);
        std::uint8_t* o = img.row(y);
        for (int x = 0; x < img.width(); ++x) {
            if (row[x] < 0) continue;
            std::uint64_t z = static_cast<std::uint64_t>(row[x]) * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
            z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
            z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
            z ^= z >> 31;
            o[3 * x + 0] = static_cast<std::uint8_t>(48 + (z & 0xFF) % 208);
            o[3 * x + 1] = static_cast<std::uint8_t>(48 + ((z >> 8) & 0xFF) % 208);
            o[3 * x + 2] = static_cast<std::uint8_t>(48 + ((z >> 16) & 0xFF) % 208);
        }
    }
    return img;
}

// ---------------------------------------------------------------------------------------------
// Boundary contacts between a figure map F and a background map B in the same frame.

/// A shared boundary of a figure segment with another segment.
struct Contact {
    int id = 0;           ///< segment id in the figure map (figure contacts) or background map
    double length = 0;    ///< shared 4-neighbour pixel edges
    double fraction = 0;  ///< the paper's b(q_i, q_j) = length / boundary_length of the figure segment
};

struct SegmentContacts {
    /// Edges from this figure segment to a pixel that carries a different figure label, or no
    /// figure label (-1) but a background label. Not counted: the image border, and edges to a
    /// pixel that is -1 in both maps (for instance another figure segmented separately).
    double boundary_length = 0;
    std::vector<Contact> figure;      ///< touching figure segments, ascending id
    std::vector<Contact> background;  ///< touching background segments, ascending id
};

/// Per figure segment (index = figure id): its combined boundary length and its contacts.
struct BoundaryStats {
    std::vector<SegmentContacts> segments;
};

namespace detail {

/// The rectangle a Segmentation's labels live in (its domain, clipped; the image if empty).
inline Rect label_rect(const Segmentation& s) {
    const int w = s.labels.width(), h = s.labels.height();
    Rect r = s.domain;
    if (r.empty()) return Rect{0, 0, w, h};
    const int x0 = std::max(0, r.x), y0 = std::max(0, r.y);
    const int x1 = std::min(w, r.right()), y1 = std::min(h, r.bottom());
    if (x1 <= x0 || y1 <= y0) return Rect{0, 0, 0, 0};
    return Rect{x0, y0, x1 - x0, y1 - y0};
}

/// Checks that a Segmentation is usable and that its labels in `r` lie in [-1, size()).
inline Status check_labels(const char* name, const Segmentation& s, const Rect& r) {
    const std::uint32_t n1 = static_cast<std::uint32_t>(s.segments.size()) + 1u;
    for (int y = r.y; y < r.bottom(); ++y) {
        const std::int32_t* row = s.labels.row(y);
        std::uint32_t bad = 0;  // label + 1 must lie in [0, n]
        for (int x = r.x; x < r.right(); ++x)
            bad |= static_cast<std::uint32_t>(static_cast<std::uint32_t>(row[x]) + 1u >= n1);
        if (!bad) continue;
        for (int x = r.x; x < r.right(); ++x)
            if (static_cast<std::uint32_t>(row[x]) + 1u >= n1)
                return error(Errc::invalid_argument, name, " has label ", row[x], " at (", x, ", ", y,
                             "): labels must be -1 or a segment id in [0, ", n1 - 1u, ")");
    }
    return Status();
}

inline Status check_segmentation(const char* name, const Segmentation& s) {
    if (s.labels.empty() || s.labels.channels() != 1)
        return error(Errc::empty_input, name, " has an empty label image: segment() it first");
    if (s.segments.empty()) return error(Errc::empty_input, name, " has no segment: at least one is required");
    if (s.segments.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
        return error(Errc::limit_exceeded, name, " has too many segments");
    return Status();
}

/// Rectangle r grown by one pixel on each side, clipped to w x h.
inline Rect grow1(const Rect& r, int w, int h) {
    const int x0 = std::max(0, r.x - 1), y0 = std::max(0, r.y - 1);
    const int x1 = std::min(w, r.right() + 1), y1 = std::min(h, r.bottom() + 1);
    return Rect{x0, y0, x1 - x0, y1 - y0};
}

}  // namespace detail

/// Shared boundary lengths of every figure segment with the figure and background segments it
/// touches (4-neighbour pixel edges), its combined boundary length (see SegmentContacts) and
/// b(q_i, q_j) = shared / boundary_length (0 when the boundary length is 0). The fractions of
/// one segment add up to 1 over all its contacts. Where both maps label a pixel (they should not
/// overlap), the figure label wins.
/// Errors: empty segmentations, label images of different sizes, labels out of range.
inline Expected<BoundaryStats> boundary_stats(const Segmentation& figure, const Segmentation& background) {
    CAMO_TRY(detail::check_segmentation("figure", figure));
    CAMO_TRY(detail::check_segmentation("background", background));
    CAMO_TRY(detail::check_same_size("figure labels", figure.labels.cview(), "background labels",
                                     background.labels.cview()));
    const int w = figure.labels.width(), h = figure.labels.height();
    const Rect fr = detail::label_rect(figure);
    const Rect gr = detail::grow1(fr, w, h);
    CAMO_TRY(detail::check_labels("figure", figure, fr));
    CAMO_TRY(detail::check_labels("background", background, gr));
    const std::size_t nf = figure.segments.size();
    // Encoded neighbour: figure id j -> j, background id j -> nf + j. CSR by figure segment.
    auto flabel = [&](int x, int y) -> std::int32_t {
        return (x >= fr.x && x < fr.right() && y >= fr.y && y < fr.bottom()) ? figure.labels.at(x, y) : -1;
    };
    auto for_each_edge = [&](auto&& fn) {
        for (int y = fr.y; y < fr.bottom(); ++y) {
            const std::int32_t* row = figure.labels.row(y);
            for (int x = fr.x; x < fr.right(); ++x) {
                const std::int32_t a = row[x];
                if (a < 0) continue;
                auto look = [&](int xx, int yy) {
                    const std::int32_t f = flabel(xx, yy);
                    if (f == a) return;
                    if (f >= 0) {
                        fn(a, static_cast<std::size_t>(f));
                        return;
                    }
                    const std::int32_t b = background.labels.at(xx, yy);
                    if (b >= 0) fn(a, nf + static_cast<std::size_t>(b));
                };
                if (x > 0) look(x - 1, y);
                if (x + 1 < w) look(x + 1, y);
                if (y > 0) look(x, y - 1);
                if (y + 1 < h) look(x, y + 1);
            }
        }
    };
    std::vector<std::size_t> off(nf + 1, 0);
    for_each_edge([&](std::int32_t a, std::size_t) { ++off[static_cast<std::size_t>(a) + 1]; });
    for (std::size_t i = 0; i < nf; ++i) off[i + 1] += off[i];
    std::vector<std::size_t> code(off.back());
    {
        std::vector<std::size_t> fill(off.begin(), off.end() - 1);
        for_each_edge([&](std::int32_t a, std::size_t c) { code[fill[static_cast<std::size_t>(a)]++] = c; });
    }
    BoundaryStats st;
    st.segments.resize(nf);
    for (std::size_t i = 0; i < nf; ++i) {
        SegmentContacts& sc = st.segments[i];
        auto b = code.begin() + static_cast<std::ptrdiff_t>(off[i]);
        auto e = code.begin() + static_cast<std::ptrdiff_t>(off[i + 1]);
        std::sort(b, e);
        const double total = static_cast<double>(off[i + 1] - off[i]);
        sc.boundary_length = total;
        for (auto it = b; it != e;) {
            auto jt = it;
            while (jt != e && *jt == *it) ++jt;
            Contact c;
            const double len = static_cast<double>(jt - it);
            c.length = len;
            c.fraction = len / total;
            if (*it < nf) {
                c.id = static_cast<int>(*it);
                sc.figure.push_back(c);
            } else {
                c.id = static_cast<int>(*it - nf);
                sc.background.push_back(c);
            }
            it = jt;
        }
    }
    return st;
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_SEGMENT_HPP
// #include "luminance.hpp" (amalgamated)
// camo - the luminance assignment stage of one figure (paper section 4, first half):
// segment the placed figure, build its luminance graph against the background segments, and
// pick new luminances from the background's by alpha-beta swap on equation (3).
// SPDX-License-Identifier: MIT
#ifndef CAMO_LUMINANCE_HPP
#define CAMO_LUMINANCE_HPP

// #include "detail/draw.hpp" (amalgamated)
// camo - tiny raster drawing for stage images and answer overlays (lines, discs, digits).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_DRAW_HPP
#define CAMO_DETAIL_DRAW_HPP

// #include "../image.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// An 8-bit RGB colour.
struct Rgb {
    std::uint8_t r = 0, g = 0, b = 0;
};

namespace detail {

/// Blends `c` into pixel (x, y) of an RGB(A) image with opacity a in [0, 1] (clipped to the image).
inline void blend_pixel(ImageView<std::uint8_t> img, int x, int y, Rgb c, float a = 1.0f) {
    if (!img.contains(x, y) || img.channels() < 3) return;
    std::uint8_t* p = img.px(x, y);
    const float col[3] = {static_cast<float>(c.r), static_cast<float>(c.g), static_cast<float>(c.b)};
    for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(float(p[k]) + (col[k] - float(p[k])) * a + 0.5f);
}

/// A filled disc of radius r centred at (cx, cy).
inline void fill_disc(ImageView<std::uint8_t> img, double cx, double cy, double r, Rgb c, float a = 1.0f) {
    const int x0 = static_cast<int>(std::floor(cx - r)), x1 = static_cast<int>(std::ceil(cx + r));
    const int y0 = static_cast<int>(std::floor(cy - r)), y1 = static_cast<int>(std::ceil(cy + r));
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
            if (dx * dx + dy * dy <= r * r) blend_pixel(img, x, y, c, a);
        }
}

/// A line of the given width from (x0, y0) to (x1, y1) (pixel-centre coordinates).
inline void draw_line(ImageView<std::uint8_t> img, double x0, double y0, double x1, double y1, double width, Rgb c,
                      float a = 1.0f) {
    const double r = std::max(0.5, width * 0.5);
    const int bx0 = static_cast<int>(std::floor(std::min(x0, x1) - r)),
              bx1 = static_cast<int>(std::ceil(std::max(x0, x1) + r));
    const int by0 = static_cast<int>(std::floor(std::min(y0, y1) - r)),
              by1 = static_cast<int>(std::ceil(std::max(y0, y1) + r));
    const double vx = x1 - x0, vy = y1 - y0, len2 = vx * vx + vy * vy;
    for (int y = std::max(0, by0); y <= std::min(img.height() - 1, by1); ++y)
        for (int x = std::max(0, bx0); x <= std::min(img.width() - 1, bx1); ++x) {
            const double px = x + 0.5 - x0, py = y + 0.5 - y0;
            double t = len2 > 0 ? (px * vx + py * vy) / len2 : 0;
            t = std::min(1.0, std::max(0.0, t));
            const double dx = px - t * vx, dy = py - t * vy;
            if (dx * dx + dy * dy <= r * r) blend_pixel(img, x, y, c, a);
        }
}

/// Draws decimal digits with a 3x5 pixel font scaled by `scale` (top-left at x, y).
inline void draw_number(ImageView<std::uint8_t> img, int x, int y, int number, int scale, Rgb c) {
    static constexpr std::uint16_t glyph[10] = {0x7B6F, 0x2492, 0x73E7, 0x73CF, 0x5BC9,
                                                0x79CF, 0x79EF, 0x7249, 0x7BEF, 0x7BCF};
    char buf[16];
    int n = 0;
    unsigned v = number < 0 ? 0u : static_cast<unsigned>(number);
    do {
        buf[n++] = static_cast<char>('0' + v % 10);
        v /= 10;
    } while (v && n < 15);
    for (int i = 0; i < n; ++i) {
        const int d = buf[n - 1 - i] - '0';
        for (int gy = 0; gy < 5; ++gy)
            for (int gx = 0; gx < 3; ++gx)
                if ((glyph[d] >> (14 - (gy * 3 + gx))) & 1)
                    for (int sy = 0; sy < scale; ++sy)
                        for (int sx = 0; sx < scale; ++sx)
                            blend_pixel(img, x + (i * 4 + gx) * scale + sx, y + gy * scale + sy, c);
    }
}

/// A deterministic, well-spread colour for an integer id (false-colour maps).
inline Rgb id_colour(std::uint32_t id) {
    std::uint32_t h = id * 2654435761u + 0x9E3779B9u;
    h ^= h >> 15;
    h *= 2246822519u;
    h ^= h >> 13;
    return Rgb{static_cast<std::uint8_t>(64 + (h & 0xBF)), static_cast<std::uint8_t>(64 + ((h >> 8) & 0xBF)),
               static_cast<std::uint8_t>(64 + ((h >> 16) & 0xBF))};
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_DRAW_HPP
// #include "detail/geometry.hpp" (amalgamated)
// #include "detail/graph.hpp" (amalgamated)
// camo - graph: the luminance graph of the paper (Figure 5, equations 1-3).
// SPDX-License-Identifier: MIT
//
// Nodes are the figure segments Q_F (values l_i^F, to be replaced) and the background segments
// Q_B (values l_j^B, fixed). Standout edges join figure segments that share a boundary; immersion
// edges join each figure segment to its k nearest background segments by closest Euclidean
// distance. With b(q_i, q_j) the shared boundary length over the boundary length of q_i
// (boundary_stats) and a(q) the segment area over the image area:
//   w_I(f, b) = b(f, b) a(b)              if f and b share a boundary,
//             = a(b) exp(-d(f, b) / sigma) otherwise,  sigma = sigma_fraction * bbox diagonal of F;
//   w_S(i, j) = (b(i, j) a(i) + b(j, i) a(j)) / 2;
//   E_I = sum w_I (l'_f - l_b)^2,  E_S = sum w_S ((l'_i - l'_j) - (l_i - l_j))^2,
//   E = lambda E_I + (1 - lambda) E_S.
#ifndef CAMO_DETAIL_GRAPH_HPP
#define CAMO_DETAIL_GRAPH_HPP

// #include "distance.hpp" (amalgamated)
// camo - distance: closest Euclidean distance between segments, and k nearest segments.
// SPDX-License-Identifier: MIT
//
// The closest distance between segments S and T is the minimum, over pixel pairs (p in S, q in
// T), of the Euclidean distance between pixel centres: 0 if they share a pixel, 1 if they touch
// (4-neighbours), sqrt(2) if they touch only diagonally, and so on. The paper uses it for the
// immersion edges (k nearest background segments of each figure segment, weight exp(-d/sigma)).
//
// Why boundary pixels suffice. Call p in S a boundary pixel of S if one of its 4-neighbours
// inside the image is not in S. Let S and T be disjoint and (p, q) a closest pair, d = q - p != 0
// (an integer vector). Pick an axis k with d_k != 0 and let p' = p + sign(d_k) e_k; p' lies in
// the bounding box of p and q, so inside the image, and |q - p'|^2 = |d|^2 - 2|d_k| + 1 <
// |d|^2. If p were not a boundary pixel, p' would be in S and (p', q) would be closer: a
// contradiction. So p is a boundary pixel of S, and by the same argument q is one of T. Shared
// pixels (distance 0) are found separately, by a scan of the overlap of the two maps.
//
// The search works on squared integer distances (exact, and deterministic whatever the order of
// the work). For a pair (S, T) with a cutoff c ("only distances below c matter"): T's boundary
// pixels sit in a k-d tree (built on first use; nodes carry bounding boxes); S's boundary pixels
// (sorted by row) outside the band of rows within sqrt(c) of T's bounding box are skipped, and so
// is every p whose distance to T's bounding box is no smaller than the best found so far; the
// others query the tree, which prunes every node whose box is no closer than the best. For the
// k nearest segments of S, the candidates T are taken in order of the lower bound "distance
// between bounding boxes" and the loop stops as soon as that bound exceeds the k-th best so far;
// each candidate is searched with the k-th best as the cutoff, so far candidates cost little.
// Only the `to` pixels in a window around S's map are indexed at first; a segment whose k-th
// distance D is not below the distance to the outside of the window (so that something outside
// might be nearer) is searched again in a window grown by D + 1, which is then exact.
#ifndef CAMO_DETAIL_DISTANCE_HPP
#define CAMO_DETAIL_DISTANCE_HPP

// #include "../error.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)
// #include "../segment.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

/// One neighbour in the result of nearest_segments.
struct SegmentDistance {
    int id = 0;                    ///< segment id in the `to` segmentation
    double distance = 0;           ///< closest Euclidean distance (pixel centres)
    std::int64_t distance_sq = 0;  ///< its exact square (an integer)
};

inline constexpr std::int64_t no_distance = std::numeric_limits<std::int64_t>::max();

/// Boundary pixels of every segment and their bounding boxes, with k-d trees built on demand.
struct BoundaryPixels {
    std::vector<std::size_t> start;  ///< n+1 offsets into x, y
    /// Per segment sorted by row, then column -- until the segment's tree is built, which
    /// reorders its slice into tree order.
    std::vector<std::int32_t> x, y;
    std::vector<std::int32_t> bx0, bx1, by0, by1;  ///< bbox of the boundary pixels (bx0 > bx1: none)
    struct Node {
        std::int32_t x0, x1, y0, y1;  ///< bounding box of the node's points
        std::size_t lo, hi;           ///< its points [lo, hi)
        std::int32_t left, right;     ///< children; left < 0: a leaf
    };
    std::vector<Node> nodes;
    std::vector<std::int32_t> root;  ///< per segment: root node, -1 while not built
    /// Bounding boxes of runs of chunk_size consecutive pixels of each segment (make_chunks),
    /// 4 values (x0, x1, y0, y1) per chunk; segment i's first chunk is chunk_base[i].
    std::vector<std::int32_t> chunk_box;
    std::vector<std::size_t> chunk_base;
    bool has(std::size_t i) const noexcept { return bx0[i] <= bx1[i]; }
};

inline constexpr std::size_t chunk_size = 32;

/// Fills the chunk boxes (for the side whose pixels stay sorted by row).
inline void make_chunks(BoundaryPixels& A) {
    const std::size_t n = A.bx0.size();
    A.chunk_base.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i)
        A.chunk_base[i + 1] = A.chunk_base[i] + (A.start[i + 1] - A.start[i] + chunk_size - 1) / chunk_size;
    A.chunk_box.assign(4 * A.chunk_base[n], 0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t c = A.chunk_base[i]; c < A.chunk_base[i + 1]; ++c) {
            const std::size_t lo = A.start[i] + (c - A.chunk_base[i]) * chunk_size;
            const std::size_t hi = std::min(A.start[i + 1], lo + chunk_size);
            std::int32_t* bx = A.chunk_box.data() + 4 * c;
            bx[0] = bx[1] = A.x[lo];
            bx[2] = bx[3] = A.y[lo];
            for (std::size_t t = lo + 1; t < hi; ++t) {
                bx[0] = std::min(bx[0], A.x[t]);
                bx[1] = std::max(bx[1], A.x[t]);
                bx[2] = std::min(bx[2], A.y[t]);
                bx[3] = std::max(bx[3], A.y[t]);
            }
        }
}

/// Collects the boundary pixels of the segments of `s` inside `r` (labels outside r are -1,
/// Segmentation::domain, so neighbours are read from the image directly). Two passes: count,
/// then fill in raster order.
/// f[x - x0] = 1 where the label at x differs from one of its 4-neighbours inside the image (rows
/// up and dn are the row itself at the image border), for x in [x0, x1) of a row of width w.
/// Blocks of 8 with a fixed trip count, so compilers vectorize it at -O2.
inline void boundary_flags(const std::int32_t* CAMO_RESTRICT row, const std::int32_t* CAMO_RESTRICT up,
                           const std::int32_t* CAMO_RESTRICT dn, int x0, int x1, int w, std::uint8_t* CAMO_RESTRICT f) {
    auto one = [&](int x) {
        const std::int32_t a = row[x];
        const std::int32_t l = x > 0 ? row[x - 1] : a, r = x + 1 < w ? row[x + 1] : a;
        f[x - x0] = static_cast<std::uint8_t>((l != a) | (r != a) | (up[x] != a) | (dn[x] != a));
    };
    int x = x0;
    if (x < x1 && x == 0) one(x++);
    const int xe = std::min(x1, w - 1);  // interior columns: both horizontal neighbours exist
    for (; x + 8 <= xe; x += 8)
        for (int i = 0; i < 8; ++i) {
            const std::int32_t a = row[x + i];
            f[x + i - x0] = static_cast<std::uint8_t>((row[x + i - 1] != a) | (row[x + i + 1] != a) | (up[x + i] != a) |
                                                      (dn[x + i] != a));
        }
    for (; x < x1; ++x) one(x);
}

/// With only >= 0, just the segment `only`, stored as segment 0 of the result.
inline BoundaryPixels extract_boundary(const Segmentation& s, const Rect& r, std::int32_t only = -1) {
    const std::size_t n = only >= 0 ? 1 : s.segments.size();
    const int w = s.labels.width(), h = s.labels.height();
    BoundaryPixels B;
    B.start.assign(n + 1, 0);
    B.bx0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.by0.assign(n, std::numeric_limits<std::int32_t>::max());
    B.bx1.assign(n, -1);
    B.by1.assign(n, -1);
    B.root.assign(n, -1);
    std::vector<std::uint8_t> flag_row(static_cast<std::size_t>(r.w > 0 ? r.w : 0));
    auto scan = [&](auto&& fn) {
        for (int y = r.y; y < r.bottom(); ++y) {
            const std::int32_t* row = s.labels.row(y);
            const std::int32_t* up = y > 0 ? s.labels.row(y - 1) : row;
            const std::int32_t* dn = y + 1 < h ? s.labels.row(y + 1) : row;
            boundary_flags(row, up, dn, r.x, r.right(), w, flag_row.data());
            const std::uint8_t* f = flag_row.data() - r.x;
            for (int x = r.x; x < r.right(); ++x) {
                if (!f[x]) continue;
                const std::int32_t a = row[x];
                if (a < 0 || (only >= 0 && a != only)) continue;
                fn(only >= 0 ? std::size_t(0) : static_cast<std::size_t>(a), x, y);
            }
        }
    };
    scan([&](std::size_t a, int, int) { ++B.start[a + 1]; });
    for (std::size_t i = 0; i < n; ++i) B.start[i + 1] += B.start[i];
    B.x.resize(B.start.back());
    B.y.resize(B.start.back());
    std::vector<std::size_t> fill(B.start.begin(), B.start.end() - 1);
    scan([&](std::size_t a, int x, int y) {
        const std::size_t k = fill[a]++;
        B.x[k] = x;
        B.y[k] = y;
        B.bx0[a] = std::min<std::int32_t>(B.bx0[a], x);  // (newlib's int32_t is long, not int)
        B.bx1[a] = std::max<std::int32_t>(B.bx1[a], x);
        B.by0[a] = std::min<std::int32_t>(B.by0[a], y);
        B.by1[a] = std::max<std::int32_t>(B.by1[a], y);
    });
    return B;
}

inline std::int64_t sq(std::int64_t v) noexcept { return v * v; }

/// Squared distance from pixel (x, y) to the box [x0, x1] x [y0, y1].
inline std::int64_t box_dist_sq(std::int64_t x, std::int64_t y, std::int64_t x0, std::int64_t x1, std::int64_t y0,
                                std::int64_t y1) noexcept {
    const std::int64_t dx = x < x0 ? x0 - x : (x > x1 ? x - x1 : 0);
    const std::int64_t dy = y < y0 ? y0 - y : (y > y1 ? y - y1 : 0);
    return dx * dx + dy * dy;
}

/// Squared distance between the boundary boxes of segment i of A and segment j of B.
inline std::int64_t boxes_dist_sq(const BoundaryPixels& A, std::size_t i, const BoundaryPixels& B, std::size_t j) {
    const std::int64_t dx = std::max<std::int64_t>(
        0, std::max<std::int64_t>(std::int64_t(B.bx0[j]) - A.bx1[i], std::int64_t(A.bx0[i]) - B.bx1[j]));
    const std::int64_t dy = std::max<std::int64_t>(
        0, std::max<std::int64_t>(std::int64_t(B.by0[j]) - A.by1[i], std::int64_t(A.by0[i]) - B.by1[j]));
    return dx * dx + dy * dy;
}

/// Largest r >= 0 with r*r < c (c >= 1), clamped to 2^31.
inline std::int64_t radius_below(std::int64_t c) {
    if (c > (std::int64_t(1) << 62)) return std::int64_t(1) << 31;
    std::int64_t r = static_cast<std::int64_t>(std::sqrt(static_cast<double>(c)));
    while (r > 0 && r * r >= c) --r;
    while ((r + 1) * (r + 1) < c) ++r;
    return r;
}

inline constexpr std::size_t kd_leaf = 32;

/// Builds the k-d tree of segment j's boundary pixels (median splits along the wider side,
/// explicit stack). The tree's shape may differ between standard libraries (nth_element), its
/// answers do not: they are exact minima.
inline void build_tree(BoundaryPixels& B, std::size_t j) {
    const std::size_t lo = B.start[j], hi = B.start[j + 1];
    std::vector<std::pair<std::int32_t, std::int32_t>> pts(hi - lo);
    for (std::size_t t = lo; t < hi; ++t) pts[t - lo] = {B.x[t], B.y[t]};
    B.root[j] = static_cast<std::int32_t>(B.nodes.size());
    B.nodes.push_back(BoundaryPixels::Node{B.bx0[j], B.bx1[j], B.by0[j], B.by1[j], lo, hi, -1, -1});
    std::vector<std::size_t> todo(1, B.nodes.size() - 1);
    while (!todo.empty()) {
        const std::size_t id = todo.back();
        todo.pop_back();
        const BoundaryPixels::Node nd = B.nodes[id];
        if (nd.hi - nd.lo <= kd_leaf) continue;
        const bool by_x = nd.x1 - nd.x0 >= nd.y1 - nd.y0;
        const std::size_t mid = nd.lo + (nd.hi - nd.lo) / 2;
        auto* first = pts.data() + (nd.lo - lo);
        auto* nth = pts.data() + (mid - lo);
        auto* last = pts.data() + (nd.hi - lo);
        if (by_x)
            std::nth_element(first, nth, last, [](const auto& a, const auto& b) { return a.first < b.first; });
        else
            std::nth_element(first, nth, last, [](const auto& a, const auto& b) { return a.second < b.second; });
        std::int32_t child[2];
        const std::size_t range[3] = {nd.lo, mid, nd.hi};
        for (int c = 0; c < 2; ++c) {
            BoundaryPixels::Node k{std::numeric_limits<std::int32_t>::max(),
                                   -1,
                                   std::numeric_limits<std::int32_t>::max(),
                                   -1,
                                   range[c],
                                   range[c + 1],
                                   -1,
                                   -1};
            for (std::size_t t = k.lo; t < k.hi; ++t) {
                const auto& p = pts[t - lo];
                k.x0 = std::min(k.x0, p.first);
                k.x1 = std::max(k.x1, p.first);
                k.y0 = std::min(k.y0, p.second);
                k.y1 = std::max(k.y1, p.second);
            }
            child[c] = static_cast<std::int32_t>(B.nodes.size());
            B.nodes.push_back(k);
            todo.push_back(B.nodes.size() - 1);
        }
        B.nodes[id].left = child[0];
        B.nodes[id].right = child[1];
    }
    for (std::size_t t = lo; t < hi; ++t) {
        B.x[t] = pts[t - lo].first;
        B.y[t] = pts[t - lo].second;
    }
}

/// Lowers `best` to the squared distance from (px, py) to the nearest boundary pixel of segment
/// j if that is smaller.
inline void tree_nearest(const BoundaryPixels& B, std::size_t j, std::int64_t px, std::int64_t py, std::int64_t& best) {
    struct Item {
        std::int32_t node;
        std::int64_t lb;
    };
    Item stack[2 * 64];  // depth <= log2(2^31 / kd_leaf) < 32; at most one extra item per level
    int top = 0;
    const BoundaryPixels::Node* nodes = B.nodes.data();
    const std::int32_t r = B.root[j];
    stack[top++] = Item{r, box_dist_sq(px, py, nodes[r].x0, nodes[r].x1, nodes[r].y0, nodes[r].y1)};
    while (top > 0) {
        const Item it = stack[--top];
        if (it.lb >= best) continue;
        const BoundaryPixels::Node& nd = nodes[it.node];
        if (nd.left < 0) {
            for (std::size_t t = nd.lo; t < nd.hi; ++t) best = std::min(best, sq(B.x[t] - px) + sq(B.y[t] - py));
            continue;
        }
        const BoundaryPixels::Node& a = nodes[nd.left];
        const BoundaryPixels::Node& b = nodes[nd.right];
        const std::int64_t la = box_dist_sq(px, py, a.x0, a.x1, a.y0, a.y1);
        const std::int64_t lb = box_dist_sq(px, py, b.x0, b.x1, b.y0, b.y1);
        // Nearer child on top of the stack.
        if (la <= lb) {
            if (lb < best) stack[top++] = Item{nd.right, lb};
            if (la < best) stack[top++] = Item{nd.left, la};
        } else {
            if (la < best) stack[top++] = Item{nd.left, la};
            if (lb < best) stack[top++] = Item{nd.right, lb};
        }
    }
}

/// Smallest squared distance below `cutoff` between the boundary pixels of segment i of A
/// (sorted by row, with chunks) and segment j of B (its tree is built if needed); `cutoff` if
/// there is none.
/// The segments must not share a pixel.
inline std::int64_t closest_sq(const BoundaryPixels& A, std::size_t i, BoundaryPixels& B, std::size_t j,
                               std::int64_t cutoff) {
    if (!A.has(i) || !B.has(j) || cutoff <= 0) return cutoff;
    const std::int64_t rad = radius_below(cutoff);
    const std::int64_t ylo = std::int64_t(B.by0[j]) - rad, yhi = std::int64_t(B.by1[j]) + rad;
    const std::int32_t* ay = A.y.data();
    const std::int32_t* ax = A.x.data();
    const std::size_t b =
        static_cast<std::size_t>(std::lower_bound(ay + A.start[i], ay + A.start[i + 1],
                                                  static_cast<std::int32_t>(std::max<std::int64_t>(ylo, -1))) -
                                 ay);
    const std::size_t e = static_cast<std::size_t>(
        std::upper_bound(
            ay + A.start[i], ay + A.start[i + 1],
            static_cast<std::int32_t>(std::min<std::int64_t>(yhi, std::numeric_limits<std::int32_t>::max()))) -
        ay);
    if (b >= e) return cutoff;
    const std::int64_t x0 = B.bx0[j], x1 = B.bx1[j], y0 = B.by0[j], y1 = B.by1[j];
    // Chunks of i's pixels overlapping [b, e), each with a box: whole chunks are skipped when
    // their box is no closer to j's box than the best so far.
    const std::size_t c0 = A.chunk_base[i] + (b - A.start[i]) / chunk_size;
    const std::size_t c1 = A.chunk_base[i] + (e - 1 - A.start[i]) / chunk_size + 1;
    auto chunk_lb = [&](std::size_t c) {
        const std::int32_t* bx = A.chunk_box.data() + 4 * c;
        const std::int64_t dx = std::max<std::int64_t>(0, std::max<std::int64_t>(x0 - bx[1], bx[0] - x1));
        const std::int64_t dy = std::max<std::int64_t>(0, std::max<std::int64_t>(y0 - bx[3], bx[2] - y1));
        return dx * dx + dy * dy;
    };
    auto chunk_range = [&](std::size_t c, std::size_t& lo, std::size_t& hi) {
        lo = std::max(b, A.start[i] + (c - A.chunk_base[i]) * chunk_size);
        hi = std::min(e, A.start[i] + (c - A.chunk_base[i] + 1) * chunk_size);
    };
    // Seed with the pixel nearest to j's box (in the nearest chunk), so that `best` is small
    // from the start.
    std::size_t seed_chunk = c0;
    std::int64_t seed_lb = no_distance;
    for (std::size_t c = c0; c < c1; ++c) {
        const std::int64_t lb = chunk_lb(c);
        if (lb < seed_lb) {
            seed_lb = lb;
            seed_chunk = c;
        }
    }
    std::int64_t best = cutoff;
    if (seed_lb >= best) return cutoff;
    std::size_t lo, hi, seed = 0;
    chunk_range(seed_chunk, lo, hi);
    seed_lb = no_distance;
    for (std::size_t t = lo; t < hi; ++t) {
        const std::int64_t lb = box_dist_sq(ax[t], ay[t], x0, x1, y0, y1);
        if (lb < seed_lb) {
            seed_lb = lb;
            seed = t;
        }
    }
    if (B.root[j] < 0) build_tree(B, j);
    tree_nearest(B, j, ax[seed], ay[seed], best);
    for (std::size_t c = c0; c < c1 && best > 1; ++c) {  // disjoint segments are never closer than 1
        if (chunk_lb(c) >= best) continue;
        chunk_range(c, lo, hi);
        for (std::size_t t = lo; t < hi && best > 1; ++t) {
            if (t == seed || box_dist_sq(ax[t], ay[t], x0, x1, y0, y1) >= best) continue;
            tree_nearest(B, j, ax[t], ay[t], best);
        }
    }
    return best;
}

/// For each segment of `from`, the sorted ids of the `to` segments it shares a pixel with.
inline void overlaps(const Segmentation& from, const Rect& fr, const Segmentation& to, const Rect& tr,
                     std::vector<std::size_t>& off, std::vector<std::int32_t>& ids) {
    const std::size_t nf = from.segments.size();
    std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
    const int x0 = std::max(fr.x, tr.x), x1 = std::min(fr.right(), tr.right());
    const int y0 = std::max(fr.y, tr.y), y1 = std::min(fr.bottom(), tr.bottom());
    for (int y = y0; y < y1; ++y) {
        const std::int32_t* a = from.labels.row(y);
        const std::int32_t* b = to.labels.row(y);
        for (int x = x0; x < x1; ++x) {
            if (a[x] < 0 || b[x] < 0) continue;
            const std::pair<std::int32_t, std::int32_t> p(a[x], b[x]);
            if (pairs.empty() || pairs.back() != p) pairs.push_back(p);
        }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    off.assign(nf + 1, 0);
    ids.resize(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        ++off[static_cast<std::size_t>(pairs[k].first) + 1];
        ids[k] = pairs[k].second;
    }
    for (std::size_t i = 0; i < nf; ++i) off[i + 1] += off[i];
}

inline Status check_pair(const Segmentation& from, const Segmentation& to) {
    CAMO_DETAIL_CHECK(check_segmentation("from", from));
    CAMO_DETAIL_CHECK(check_segmentation("to", to));
    return check_same_size("from labels", from.labels.cview(), "to labels", to.labels.cview());
}

using NearCand = std::pair<std::int64_t, std::int32_t>;  // (distance^2 or bound^2, id)

/// The k nearest `to` segments of `from` segment i among the boundary pixels in B (and the
/// overlaps ob..oe, at distance 0), into `top` (sorted by (d^2, id)).
inline void nearest_of(const BoundaryPixels& A, std::size_t i, BoundaryPixels& B, const std::int32_t* ob,
                       const std::int32_t* oe, std::size_t k, std::vector<NearCand>& cand, std::vector<NearCand>& top) {
    top.clear();
    for (const std::int32_t* o = ob; o != oe && top.size() < k; ++o) top.push_back(NearCand{0, *o});
    if (top.size() >= k || !A.has(i)) return;
    cand.clear();
    const std::size_t nt = B.bx0.size();
    for (std::size_t j = 0; j < nt; ++j) {
        if (!B.has(j) || std::binary_search(ob, oe, static_cast<std::int32_t>(j))) continue;
        cand.push_back(NearCand{boxes_dist_sq(A, i, B, j), static_cast<std::int32_t>(j)});
    }
    std::sort(cand.begin(), cand.end());
    for (const NearCand& c : cand) {
        std::int64_t cutoff = no_distance;
        if (top.size() == k) {
            if (top.back() < c) break;  // every later candidate is bounded below by c
            // Entering the top needs (d^2, id) < top.back().
            cutoff = c.second < top.back().second ? top.back().first + 1 : top.back().first;
        }
        const std::int64_t d = closest_sq(A, i, B, static_cast<std::size_t>(c.second), cutoff);
        if (d >= cutoff) continue;
        const NearCand e{d, c.second};
        top.insert(std::lower_bound(top.begin(), top.end(), e), e);
        if (top.size() > k) top.pop_back();
    }
}

/// The engine of nearest_segments(), its argument checks included: returns its error, never raises.
inline Expected<std::vector<std::vector<SegmentDistance>>> nearest_segments_impl(const Segmentation& from,
                                                                                 const Segmentation& to, int k) {
    CAMO_DETAIL_CHECK(detail::check_pair(from, to));
    if (k < 1) return detail::error(Errc::invalid_argument, "k = ", k, " is not allowed: must be at least 1");
    const Rect fr = detail::label_rect(from), tr = detail::label_rect(to);
    CAMO_DETAIL_CHECK(detail::check_labels("from", from, fr));
    CAMO_DETAIL_CHECK(detail::check_labels("to", to, tr));
    detail::BoundaryPixels A = detail::extract_boundary(from, fr);
    detail::make_chunks(A);
    std::vector<std::size_t> ooff;
    std::vector<std::int32_t> oids;
    detail::overlaps(from, fr, to, tr, ooff, oids);
    const std::size_t nf = from.segments.size();
    const std::size_t kk = static_cast<std::size_t>(k);
    std::vector<std::vector<SegmentDistance>> result(nf);
    std::vector<detail::NearCand> cand, top;
    std::vector<std::size_t> pending(nf), next;
    for (std::size_t i = 0; i < nf; ++i) pending[i] = i;
    // First a window: from's rectangle grown by a margin, inside to's rectangle. A segment whose
    // k-th distance D found there does not prove exact (something outside might be nearer) is
    // searched again in a window covering its boundary box grown by D + 1: the k-th distance
    // over a larger window is at most D, so that second search is exact.
    auto clip = [&](long long x0, long long y0, long long x1, long long y1) {
        x0 = std::max<long long>(x0, tr.x);
        y0 = std::max<long long>(y0, tr.y);
        x1 = std::min<long long>(x1, tr.right());
        y1 = std::min<long long>(y1, tr.bottom());
        return x1 > x0 && y1 > y0 ? Rect{static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0),
                                         static_cast<int>(y1 - y0)}
                                  : Rect{tr.x, tr.y, 0, 0};
    };
    const long long m0 = std::max(24, std::max(fr.w, fr.h) / 4);
    Rect win = clip(fr.x - m0, fr.y - m0, fr.right() + m0, fr.bottom() + m0);
    while (!pending.empty()) {
        const bool has_left = win.x > tr.x, has_right = win.right() < tr.right();
        const bool has_top = win.y > tr.y, has_bottom = win.bottom() < tr.bottom();
        const bool whole = !has_left && !has_right && !has_top && !has_bottom;
        detail::BoundaryPixels B = detail::extract_boundary(to, whole ? tr : win);
        next.clear();
        bool need_whole = false;
        long long nx0 = win.x, ny0 = win.y, nx1 = win.right(), ny1 = win.bottom();
        for (std::size_t i : pending) {
            const std::int32_t* ob = oids.data() + ooff[i];
            const std::int32_t* oe = oids.data() + ooff[i + 1];
            detail::nearest_of(A, i, B, ob, oe, kk, cand, top);
            bool exact = whole || !A.has(i) || (top.size() == kk && top.back().first == 0);
            if (!exact) {
                // Every `to` pixel outside the window is at least `gap` away from segment i.
                std::int64_t gap = detail::no_distance;
                if (has_left) gap = std::min<std::int64_t>(gap, std::int64_t(A.bx0[i]) - (win.x - 1));
                if (has_right) gap = std::min<std::int64_t>(gap, std::int64_t(win.right()) - A.bx1[i]);
                if (has_top) gap = std::min<std::int64_t>(gap, std::int64_t(A.by0[i]) - (win.y - 1));
                if (has_bottom) gap = std::min<std::int64_t>(gap, std::int64_t(win.bottom()) - A.by1[i]);
                exact = gap > 0 && top.size() == kk && top.back().first < gap * gap;
            }
            if (!exact) {
                next.push_back(i);
                if (top.size() < kk) {
                    need_whole = true;
                } else {
                    const long long m = detail::radius_below(top.back().first + 1) + 2;  // > sqrt(D^2) + 1
                    nx0 = std::min<long long>(nx0, A.bx0[i] - m);
                    ny0 = std::min<long long>(ny0, A.by0[i] - m);
                    nx1 = std::max<long long>(nx1, A.bx1[i] + 1 + m);
                    ny1 = std::max<long long>(ny1, A.by1[i] + 1 + m);
                }
                continue;
            }
            auto& out = result[i];
            out.reserve(top.size());
            for (const detail::NearCand& c : top) {
                SegmentDistance sd;
                sd.id = c.second;
                sd.distance_sq = c.first;
                sd.distance = std::sqrt(static_cast<double>(c.first));
                out.push_back(sd);
            }
        }
        pending.swap(next);
        const Rect grown = need_whole ? tr : clip(nx0, ny0, nx1, ny1);
        win = grown == win ? tr : grown;  // (cannot happen: a failed check means the window grows)
    }
    return result;
}

/// For every segment of `from` (index = its id), the k segments of `to` with the smallest closest
/// distance, ascending, ties to the lower id, each with its distance. Exact. Fewer than k when
/// `to` has fewer segments (segments without pixels are never returned). `from` and `to` may be
/// the same segmentation (each segment is then its own nearest, at distance 0).
/// The search first looks only at the `to` pixels in a window around `from`'s domain (grown by
/// a quarter of its larger side, at least 24 pixels); a segment whose k-th distance D there is
/// not below the distance to the outside of the window is searched again in the window of its
/// boundary box grown by D + 1 (exact, since D bounds the true k-th distance from above).
/// Errors: empty segmentations, label images of different sizes, labels out of range, k < 1.
inline Expected<std::vector<std::vector<SegmentDistance>>> nearest_segments(const Segmentation& from,
                                                                            const Segmentation& to, int k) {
    return detail::raise(detail::nearest_segments_impl(from, to, k));
}

/// The engine of closest_distance(), its argument checks included: returns its error, never raises.
inline Expected<double> closest_distance_impl(const Segmentation& a, int i, const Segmentation& b, int j) {
    CAMO_DETAIL_CHECK(detail::check_pair(a, b));
    if (i < 0 || static_cast<std::size_t>(i) >= a.segments.size())
        return detail::error(Errc::out_of_bounds, "i = ", i, " is not allowed: must be a segment id in [0, ",
                             a.segments.size(), ")");
    if (j < 0 || static_cast<std::size_t>(j) >= b.segments.size())
        return detail::error(Errc::out_of_bounds, "j = ", j, " is not allowed: must be a segment id in [0, ",
                             b.segments.size(), ")");
    const Rect ar = detail::label_rect(a), br = detail::label_rect(b);
    CAMO_DETAIL_CHECK(detail::check_labels("a", a, ar));
    CAMO_DETAIL_CHECK(detail::check_labels("b", b, br));
    const int x0 = std::max(ar.x, br.x), x1 = std::min(ar.right(), br.right());
    const int y0 = std::max(ar.y, br.y), y1 = std::min(ar.bottom(), br.bottom());
    for (int y = y0; y < y1; ++y) {
        const std::int32_t* ra = a.labels.row(y);
        const std::int32_t* rb = b.labels.row(y);
        for (int x = x0; x < x1; ++x)
            if (ra[x] == i && rb[x] == j) return 0.0;
    }
    detail::BoundaryPixels A = detail::extract_boundary(a, ar, i);
    detail::make_chunks(A);
    detail::BoundaryPixels B = detail::extract_boundary(b, br, j);
    const std::int64_t d = detail::closest_sq(A, 0, B, 0, detail::no_distance);
    if (d == detail::no_distance) return std::numeric_limits<double>::infinity();
    return std::sqrt(static_cast<double>(d));
}

/// The closest Euclidean distance between segment i of `a` and segment j of `b` (which may be
/// the same segmentation): 0 if they share a pixel, 1 if they touch; +infinity if either has no
/// pixel. Errors: empty segmentations, different sizes, labels or ids out of range.
inline Expected<double> closest_distance(const Segmentation& a, int i, const Segmentation& b, int j) {
    return detail::raise(detail::closest_distance_impl(a, i, b, j));
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_DISTANCE_HPP
// #include "../error.hpp" (amalgamated)
// #include "labeling.hpp" (amalgamated)
// camo - multi-label optimisation of the luminance assignment: alpha-beta swap and exact solver.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_LABELING_HPP
#define CAMO_DETAIL_LABELING_HPP

// #include "../error.hpp" (amalgamated)
// #include "../hooks.hpp" (amalgamated)
// #include "maxflow.hpp" (amalgamated)
// camo - max-flow / min-cut (Boykov-Kolmogorov search trees) for swap moves and seams.
// SPDX-License-Identifier: MIT
//
// MaxFlow<Cap> computes a maximum s-t flow and a minimum cut of a directed graph with the
// augmenting-path algorithm of Boykov and Kolmogorov ("An Experimental Comparison of
// Min-Cut/Max-Flow Algorithms for Energy Minimization in Vision", PAMI 2004): two search trees
// (one rooted at the source, one at the sink) grow until they touch, the path found is
// augmented, and the tree nodes cut off by saturated arcs (orphans) are re-adopted or freed.
// The trees are kept between augmentations, which makes it fast on the short-path graphs of
// vision (grids, swap moves).
//
// Storage is contiguous: one vector of nodes and one vector of arcs, each edge stored as two
// arcs (2k, 2k+1) that are each other's reverse; per-node arc lists are linked through arc
// indices, so adding nodes and edges never allocates per node, and clear() keeps the memory.
//
// Errors. add_node / add_tweights / add_edge return nothing (they sit in hot loops); a bad
// call (node id out of range, a negative / NaN / infinite capacity, a total capacity that
// would overflow Cap) is ignored and recorded: status() returns the first such failure, later
// calls are still validated but do not replace it, and solve() then reports that Status through
// the error scheme (throws camo::Error, or returns it inside Expected under CAMO_NOEXCEPTION);
// try_solve() returns it without raising (for the engines). clear() resets the status.
//
// Floating-point capacities: an arc is saturated when its residual is <= 0 and usable when it
// is > 0. Every augmentation pushes the exact bottleneck, so the bottleneck arc becomes exactly
// 0 and no residual ever becomes negative: there is no epsilon and no drift into endless tiny
// augmentations. The returned flow is the sum of the pushed amounts (it can differ from the
// cut capacity recomputed from the inputs by rounding).
#ifndef CAMO_DETAIL_MAXFLOW_HPP
#define CAMO_DETAIL_MAXFLOW_HPP

// #include "../error.hpp" (amalgamated)

#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

/// Max-flow / min-cut on a graph with terminal links. Cap is the capacity type: int,
/// long long, float or double. The caller keeps the total of all capacities it adds within
/// std::numeric_limits<Cap>::max() (checked: a call that would exceed it is recorded as an
/// Errc::limit_exceeded error), which guarantees that no flow or residual value overflows.
///
/// Typical use:
///   detail::MaxFlow<double> g(n, m);
///   g.add_tweights(i, cost_if_sink_side, cost_if_source_side);
///   g.add_edge(i, j, cost_if_i_source_j_sink, cost_if_j_source_i_sink);
///   double cut = g.solve();      // Expected<double>
///   bool s = g.on_source_side(i);
///
/// add_tweights / add_edge may also be called after solve(): the next solve() continues from
/// the residual graph and returns the total maximum flow of the enlarged graph.
template <class Cap>
class MaxFlow {
    static_assert(std::is_arithmetic<Cap>::value && std::is_signed<Cap>::value,
                  "MaxFlow<Cap>: Cap must be a signed arithmetic type (int, long long, float, double)");

public:
    /// Creates `nodes` nodes (ids 0..nodes-1) and reserves room for `edges_hint` edges.
    explicit MaxFlow(int nodes = 0, int edges_hint = 0) {
        reserve(nodes, edges_hint);
        if (nodes != 0) add_node(nodes);
    }

    /// Reserves memory for `nodes` nodes and `edges` edges in total (negative values ignored).
    void reserve(int nodes, int edges) {
        if (nodes > 0) nodes_.reserve(std::size_t(nodes));
        if (edges > 0) arcs_.reserve(2 * std::size_t(edges));
    }

    /// Adds `n` >= 0 nodes with no links; returns the id of the first one (the node count
    /// before the call). A negative `n` or a count beyond int is recorded as an error.
    int add_node(int n = 1) {
        const int first = node_count();
        if (n < 0) {
            record(
                detail::error(Errc::invalid_argument, "MaxFlow::add_node: n = ", n, " is not allowed: must be >= 0"));
            return first;
        }
        if (n > std::numeric_limits<int>::max() - first) {
            record(detail::error(Errc::limit_exceeded, "MaxFlow::add_node: n = ", n, " is not allowed: ", first,
                                 " nodes exist and the total must fit in int"));
            return first;
        }
        nodes_.resize(nodes_.size() + std::size_t(n));
        return first;
    }

    /// Adds capacity `cap_source` to the link source -> i and `cap_sink` to the link i -> sink
    /// (both >= 0). Repeated calls accumulate. Only the difference is kept as one residual
    /// terminal link; the common part min(source, sink) is flow that every cut pays and goes
    /// straight into the flow value.
    void add_tweights(int i, Cap cap_source, Cap cap_sink) {
        if (!check_node("MaxFlow::add_tweights", "i", i) ||
            !check_cap("MaxFlow::add_tweights", "cap_source", cap_source) ||
            !check_cap("MaxFlow::add_tweights", "cap_sink", cap_sink) ||
            !check_total("MaxFlow::add_tweights", cap_source, cap_sink))
            return;
        Node& nd = nodes_[std::size_t(i)];
        if (nd.tr > 0) {
            cap_source += nd.tr;
        } else {
            cap_sink -= nd.tr;
        }
        flow_ += cap_source < cap_sink ? cap_source : cap_sink;
        nd.tr = cap_source - cap_sink;
    }

    /// Adds the edge pair i -> j (capacity cap_ij) and j -> i (capacity cap_ji), both >= 0.
    /// Parallel edges are allowed; a self-loop (i == j) is validated and then ignored, since it
    /// can carry no s-t flow and no cut separates it.
    void add_edge(int i, int j, Cap cap_ij, Cap cap_ji) {
        if (!check_node("MaxFlow::add_edge", "i", i) || !check_node("MaxFlow::add_edge", "j", j) ||
            !check_cap("MaxFlow::add_edge", "cap_ij", cap_ij) || !check_cap("MaxFlow::add_edge", "cap_ji", cap_ji) ||
            !check_total("MaxFlow::add_edge", cap_ij, cap_ji))
            return;
        if (i == j) return;
        if (arcs_.size() > std::size_t(std::numeric_limits<int>::max() - 2)) {
            record(detail::error(Errc::limit_exceeded, "MaxFlow::add_edge: the number of edges must stay below ",
                                 std::numeric_limits<int>::max() / 2));
            return;
        }
        const int a = int(arcs_.size());
        Node& ni = nodes_[std::size_t(i)];
        Node& nj = nodes_[std::size_t(j)];
        arcs_.push_back(Arc{j, ni.first, cap_ij});
        arcs_.push_back(Arc{i, nj.first, cap_ji});
        ni.first = a;
        nj.first = a + 1;
    }

    /// Computes the maximum flow (total, including the flow of previous solve() calls and the
    /// common parts of the terminal links). Fails with the first recorded bad call, if any.
    Expected<Cap> solve() { return detail::raise(try_solve()); }

    /// solve() for the library's engines: the same computation, but a recorded bad call comes
    /// back inside the Expected and is never raised (solve() raises it once at the boundary).
    Expected<Cap> try_solve() {
        if (!status_.ok()) return status_;
        init_trees();
        int cur = -1;
        for (;;) {
            if (cur < 0 || nodes_[std::size_t(cur)].parent == kNone) {
                cur = pop_active();
                if (cur < 0) break;
            }
            const int mid = grow(cur);
            if (mid < 0) {  // cur has no more usable arcs: it stays in its tree as a passive node
                cur = -1;
                continue;
            }
            ++time_;
            augment(mid);
            adopt_orphans();
        }
        return flow_;
    }

    /// After solve(): true if node i is on the source side of the minimum cut. The source side
    /// is exactly the set of nodes reachable from the source in the residual graph (the
    /// smallest minimum-cut source set). False for ids out of range.
    bool on_source_side(int i) const {
        if (i < 0 || i >= node_count()) return false;
        const Node& nd = nodes_[std::size_t(i)];
        return nd.parent != kNone && nd.tree == 0;
    }

    int node_count() const noexcept { return int(nodes_.size()); }
    int edge_count() const noexcept { return int(arcs_.size() / 2); }
    /// The flow computed so far (the value returned by the last solve()).
    Cap flow() const noexcept { return flow_; }
    /// Success, or the first bad call made since construction or the last clear().
    const Status& status() const noexcept { return status_; }

    /// Removes all nodes and edges and resets the flow and the status; keeps the memory.
    void clear() {
        nodes_.clear();
        arcs_.clear();
        orphans_.clear();
        flow_ = 0;
        total_ = 0;
        time_ = 0;
        first_active_ = last_active_ = -1;
        status_ = Status();
    }

private:
    static constexpr int kNone = -1;      // parent of a free node
    static constexpr int kTerminal = -2;  // parent of a tree root (linked to its terminal)
    static constexpr int kOrphan = -3;    // parent of a node cut off from its tree

    struct Node {
        int first = -1;      // first outgoing arc (linked through Arc::next), -1 if none
        int parent = kNone;  // arc from this node to its parent in its tree, or kNone/kTerminal/kOrphan
        int next = -1;       // next node in the active queue; itself if last; -1 if not queued
        int ts = 0;          // time stamp of the last check that this node leads to its terminal
        int dist = 0;        // distance to the terminal along the tree (valid when ts is recent)
        int tree = 0;        // 0: source tree, 1: sink tree (meaningful when parent != kNone)
        Cap tr = 0;          // residual terminal link: > 0 from the source, < 0 to the sink
    };
    struct Arc {
        int head;  // node the arc points to
        int next;  // next arc out of the same tail node, -1 if none
        Cap r;     // residual capacity
    };

    void record(Status s) {
        if (status_.ok()) status_ = std::move(s);
    }
    bool check_node(const char* fn, const char* name, int i) {
        if (i >= 0 && i < node_count()) return true;
        return bad_node(fn, name, i);
    }
    bool bad_node(const char* fn, const char* name, int i) {
        record(detail::error(Errc::out_of_bounds, fn, ": ", name, " = ", i,
                             " is not allowed: must be a node id in [0, ", node_count(), ")"));
        return false;
    }
    // (the checks are small enough to inline into the hot loops; the messages are built apart)
    bool check_cap(const char* fn, const char* name, Cap v) {
        // Written so that NaN fails too.
        if (v >= Cap(0) && v <= std::numeric_limits<Cap>::max()) return true;
        return bad_cap(fn, name, v);
    }
    bool check_total(const char* fn, Cap a, Cap b) {
        const Cap room = std::numeric_limits<Cap>::max() - total_;
        if (a <= room && b <= room - a) {
            total_ += a;
            total_ += b;
            return true;
        }
        return bad_total(fn);
    }
    bool bad_cap(const char* fn, const char* name, Cap v) {
        record(detail::error(Errc::invalid_argument, fn, ": ", name, " = ", v,
                             " is not allowed: must be a finite capacity >= 0"));
        return false;
    }
    bool bad_total(const char* fn) {
        record(detail::error(Errc::limit_exceeded, fn,
                             ": the total of all capacities added would exceed the largest value of the capacity "
                             "type (",
                             std::numeric_limits<Cap>::max(), "); use a wider Cap or smaller capacities"));
        return false;
    }

    void activate(int i) {
        Node& nd = nodes_[std::size_t(i)];
        if (nd.next >= 0) return;
        nd.next = i;
        if (last_active_ >= 0) {
            nodes_[std::size_t(last_active_)].next = i;
        } else {
            first_active_ = i;
        }
        last_active_ = i;
    }
    // Next queued node that still belongs to a tree, or -1.
    int pop_active() {
        while (first_active_ >= 0) {
            const int i = first_active_;
            Node& nd = nodes_[std::size_t(i)];
            if (nd.next == i) {
                first_active_ = last_active_ = -1;
            } else {
                first_active_ = nd.next;
            }
            nd.next = -1;
            if (nd.parent != kNone) return i;
        }
        return -1;
    }

    void init_trees() {
        first_active_ = last_active_ = -1;
        orphans_.clear();
        time_ = 0;
        for (std::size_t k = 0; k < nodes_.size(); ++k) {
            Node& nd = nodes_[k];
            nd.next = -1;
            nd.ts = 0;
            nd.dist = 1;
            if (nd.tr > 0) {
                nd.tree = 0;
                nd.parent = kTerminal;
                activate(int(k));
            } else if (nd.tr < 0) {
                nd.tree = 1;
                nd.parent = kTerminal;
                activate(int(k));
            } else {
                nd.parent = kNone;
            }
        }
    }

    // Grows the tree of active node i over its arcs with residual capacity. Returns the arc
    // from a source-tree node to a sink-tree node where the trees touch, or -1.
    int grow(int i) {
        Node& ni = nodes_[std::size_t(i)];
        const bool src = ni.tree == 0;
        for (int a = ni.first; a >= 0; a = arcs_[std::size_t(a)].next) {
            // Residual in the direction the tree grows: i -> j (source tree), j -> i (sink tree).
            if (arcs_[std::size_t(src ? a : (a ^ 1))].r <= 0) continue;
            const int j = arcs_[std::size_t(a)].head;
            Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone) {
                nj.tree = ni.tree;
                nj.parent = a ^ 1;
                nj.ts = ni.ts;
                nj.dist = ni.dist + 1;
                activate(j);
            } else if (nj.tree != ni.tree) {
                return src ? a : (a ^ 1);
            } else if (nj.ts <= ni.ts && nj.dist > ni.dist) {
                // Heuristic of the paper: re-hang j under i when that shortens its path.
                nj.parent = a ^ 1;
                nj.ts = ni.ts;
                nj.dist = ni.dist + 1;
            }
        }
        return -1;
    }

    void make_orphan(int i) {
        nodes_[std::size_t(i)].parent = kOrphan;
        orphans_.push_back(i);
    }

    // Pushes the bottleneck flow along source -> ... -> tail(mid) -> head(mid) -> ... -> sink and
    // turns the nodes below saturated tree arcs into orphans.
    void augment(int mid) {
        const int s_end = arcs_[std::size_t(mid ^ 1)].head;
        const int t_end = arcs_[std::size_t(mid)].head;
        Cap b = arcs_[std::size_t(mid)].r;
        int i = s_end;
        for (int p = nodes_[std::size_t(i)].parent; p != kTerminal; p = nodes_[std::size_t(i)].parent) {
            const Cap r = arcs_[std::size_t(p ^ 1)].r;  // parent -> i
            if (r < b) b = r;
            i = arcs_[std::size_t(p)].head;
        }
        if (nodes_[std::size_t(i)].tr < b) b = nodes_[std::size_t(i)].tr;
        i = t_end;
        for (int p = nodes_[std::size_t(i)].parent; p != kTerminal; p = nodes_[std::size_t(i)].parent) {
            const Cap r = arcs_[std::size_t(p)].r;  // i -> parent
            if (r < b) b = r;
            i = arcs_[std::size_t(p)].head;
        }
        if (-nodes_[std::size_t(i)].tr < b) b = -nodes_[std::size_t(i)].tr;

        arcs_[std::size_t(mid)].r -= b;
        arcs_[std::size_t(mid ^ 1)].r += b;
        i = s_end;
        for (;;) {
            Node& nd = nodes_[std::size_t(i)];
            const int p = nd.parent;
            if (p == kTerminal) {
                nd.tr -= b;
                if (nd.tr <= 0) {
                    nd.tr = 0;
                    make_orphan(i);
                }
                break;
            }
            arcs_[std::size_t(p)].r += b;
            Cap& r = arcs_[std::size_t(p ^ 1)].r;
            r -= b;
            const int up = arcs_[std::size_t(p)].head;
            if (r <= 0) make_orphan(i);
            i = up;
        }
        i = t_end;
        for (;;) {
            Node& nd = nodes_[std::size_t(i)];
            const int p = nd.parent;
            if (p == kTerminal) {
                nd.tr += b;
                if (nd.tr >= 0) {
                    nd.tr = 0;
                    make_orphan(i);
                }
                break;
            }
            arcs_[std::size_t(p ^ 1)].r += b;
            Cap& r = arcs_[std::size_t(p)].r;
            r -= b;
            const int up = arcs_[std::size_t(p)].head;
            if (r <= 0) make_orphan(i);
            i = up;
        }
        flow_ += b;
    }

    void adopt_orphans() {
        for (std::size_t k = 0; k < orphans_.size(); ++k) adopt(orphans_[k]);
        orphans_.clear();
    }

    // Finds orphan i a new parent in its own tree (a neighbour with residual towards i, itself
    // connected to the terminal), preferring the shortest path; if none, frees i and makes its
    // children orphans.
    void adopt(int i) {
        const int tree = nodes_[std::size_t(i)].tree;
        const bool src = tree == 0;
        const int first = nodes_[std::size_t(i)].first;
        int best_arc = -1;
        int best_d = std::numeric_limits<int>::max();
        for (int a = first; a >= 0; a = arcs_[std::size_t(a)].next) {
            if (arcs_[std::size_t(src ? (a ^ 1) : a)].r <= 0) continue;
            const int j = arcs_[std::size_t(a)].head;
            const Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone || nj.tree != tree) continue;
            // Walk up from j to a terminal, a node checked in this round, or an orphan.
            int d = 0;
            int k = j;
            bool rooted = false;
            for (;;) {
                Node& nk = nodes_[std::size_t(k)];
                if (nk.ts == time_) {
                    d += nk.dist;
                    rooted = true;
                    break;
                }
                const int p = nk.parent;
                ++d;
                if (p == kTerminal) {
                    nk.ts = time_;
                    nk.dist = 1;
                    rooted = true;
                    break;
                }
                if (p < 0) break;  // orphan (free nodes never occur on a tree path)
                k = arcs_[std::size_t(p)].head;
            }
            if (!rooted) continue;
            if (d < best_d) {
                best_d = d;
                best_arc = a;
            }
            // Stamp the path so that later walks in this round stop early.
            for (k = j; nodes_[std::size_t(k)].ts != time_;
                 k = arcs_[std::size_t(nodes_[std::size_t(k)].parent)].head) {
                nodes_[std::size_t(k)].ts = time_;
                nodes_[std::size_t(k)].dist = d--;
            }
        }
        Node& ni = nodes_[std::size_t(i)];
        if (best_arc >= 0) {
            ni.parent = best_arc;
            ni.ts = time_;
            ni.dist = best_d + 1;
            return;
        }
        for (int a = first; a >= 0; a = arcs_[std::size_t(a)].next) {
            const int j = arcs_[std::size_t(a)].head;
            Node& nj = nodes_[std::size_t(j)];
            if (nj.parent == kNone || nj.tree != tree) continue;
            if (arcs_[std::size_t(src ? (a ^ 1) : a)].r > 0) activate(j);  // j may grow into i later
            if (nj.parent >= 0 && arcs_[std::size_t(nj.parent)].head == i) make_orphan(j);
        }
        ni.parent = kNone;
    }

    std::vector<Node> nodes_;
    std::vector<Arc> arcs_;
    std::vector<int> orphans_;
    Cap flow_ = 0;
    Cap total_ = 0;
    int time_ = 0;
    int first_active_ = -1;
    int last_active_ = -1;
    Status status_;
};

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_MAXFLOW_HPP
// #include "progress.hpp" (amalgamated)
// camo - progress reporting and cancellation for long stages (the callback: hooks.hpp).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_PROGRESS_HPP
#define CAMO_DETAIL_PROGRESS_HPP

// #include "../error.hpp" (amalgamated)
// #include "../hooks.hpp" (amalgamated)

#include <functional>

// #include "macro_scope.hpp" (amalgamated)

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
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_PROGRESS_HPP

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// A labeling problem of the form of the paper's equation (3):
///   E(x) = sum_i unary[i * L + x_i] + sum_(a,b,w,d) w * ((labels[x_a] - labels[x_b]) - d)^2
/// over assignments x_i in [0, L) of `num_nodes` nodes, L = labels.size().
struct LabelingProblem {
    std::vector<double> labels;  ///< label values (background luminances), size L
    int num_nodes = 0;
    std::vector<double> unary;  ///< num_nodes * L costs, unary[i * L + l]
    struct Edge {
        int a = 0, b = 0;
        double w = 0;  ///< weight >= 0
        double d = 0;  ///< target difference labels[x_a] - labels[x_b]
    };
    std::vector<Edge> edges;
};

/// The energy of an assignment (one label index per node).
inline double labeling_energy(const LabelingProblem& p, const std::vector<int>& x) {
    const std::size_t L = p.labels.size();
    double e = 0;
    for (int i = 0; i < p.num_nodes; ++i) e += p.unary[std::size_t(i) * L + std::size_t(x[std::size_t(i)])];
    for (const auto& ed : p.edges) {
        const double t =
            (p.labels[std::size_t(x[std::size_t(ed.a)])] - p.labels[std::size_t(x[std::size_t(ed.b)])]) - ed.d;
        e += ed.w * t * t;
    }
    return e;
}

/// Options of alpha_beta_swap().
struct SwapOptions {
    /// Upper limit on the number of sweeps (one sweep tries every label pair once); >= 0.
    int max_sweeps = 100;
    /// Starting assignment (num_nodes labels in [0, L)); empty: each node's unary argmin
    /// (lowest label index on ties).
    std::vector<int> initial;
    // Context::progress is called as ("labeling", fraction) before every sweep and once at the
    // end; returning false cancels (Errc::cancelled).
};

/// Checks the rules of SwapOptions that do not depend on the problem (max_sweeps >= 0; the
/// size and labels of `initial` are checked by alpha_beta_swap()). Returns the first violation
/// (never raises). The fields are named "options.field" as in alpha_beta_swap()'s messages, or
/// "p.field" with a nonempty prefix p.
inline Status check(const SwapOptions& o, const std::string& prefix = "") {
    const std::string p = (prefix.empty() ? std::string("options") : prefix) + ".";
    if (o.max_sweeps < 0)
        return detail::error(Errc::invalid_argument, p, "max_sweeps = ", o.max_sweeps, " is not allowed: must be >= 0");
    return Status();
}

/// An assignment and its energy.
struct LabelingResult {
    std::vector<int> label;     ///< one label index per node
    double energy = 0;          ///< labeling_energy(problem, label)
    int sweeps = 0;             ///< sweeps run (the last one made no improvement unless max_sweeps stopped it)
    int moves_accepted = 0;     ///< swap moves that lowered the energy
    double initial_energy = 0;  ///< energy of the starting assignment
};

/// Checks that a problem is well formed: at least one label, finite label values,
/// num_nodes >= 0, unary of size num_nodes * L with finite values, edge endpoints in
/// [0, num_nodes), finite weights >= 0 and finite targets d, and an energy that cannot overflow.
/// Returns the first violation (it does not throw: it is a query). alpha_beta_swap() and
/// solve_exact() call it and report its failure through the error scheme.
inline Status validate(const LabelingProblem& p) {
    using detail::error;
    const std::size_t L = p.labels.size();
    if (L < 1) return error(Errc::invalid_argument, "problem.labels.size() = 0 is not allowed: must be >= 1");
    if (L > std::size_t(std::numeric_limits<int>::max()))
        return error(Errc::limit_exceeded, "problem.labels.size() = ", double(L), " is not allowed: must fit in int");
    double lmin = p.labels[0], lmax = p.labels[0];
    for (std::size_t l = 0; l < L; ++l) {
        const double v = p.labels[l];
        if (!std::isfinite(v))
            return error(Errc::invalid_argument, "problem.labels[", l, "] = ", v, " is not allowed: must be finite");
        if (v < lmin) lmin = v;
        if (v > lmax) lmax = v;
    }
    if (p.num_nodes < 0)
        return error(Errc::invalid_argument, "problem.num_nodes = ", p.num_nodes, " is not allowed: must be >= 0");
    const std::size_t n = std::size_t(p.num_nodes);
    if (n != 0 && L > std::numeric_limits<std::size_t>::max() / n)
        return error(Errc::limit_exceeded, "problem.num_nodes * labels.size() overflows size_t");
    if (p.unary.size() != n * L)
        return error(Errc::size_mismatch, "problem.unary.size() = ", double(p.unary.size()),
                     " is not allowed: must be num_nodes * labels.size() = ", double(n * L));
    const double huge = std::numeric_limits<double>::max();
    double bound = 0;  // sum over terms of the largest magnitude each can take
    for (std::size_t i = 0; i < n; ++i) {
        double m = 0;
        for (std::size_t l = 0; l < L; ++l) {
            const double v = p.unary[i * L + l];
            if (!std::isfinite(v))
                return error(Errc::invalid_argument, "problem.unary[", double(i * L + l), "] = ", v,
                             " is not allowed: must be finite");
            if (std::fabs(v) > m) m = std::fabs(v);
        }
        bound += m;
    }
    const double range = lmax - lmin;
    for (std::size_t k = 0; k < p.edges.size(); ++k) {
        const auto& e = p.edges[k];
        if (e.a < 0 || e.a >= p.num_nodes)
            return error(Errc::out_of_bounds, "problem.edges[", double(k), "].a = ", e.a,
                         " is not allowed: must be a node id in [0, ", p.num_nodes, ")");
        if (e.b < 0 || e.b >= p.num_nodes)
            return error(Errc::out_of_bounds, "problem.edges[", double(k), "].b = ", e.b,
                         " is not allowed: must be a node id in [0, ", p.num_nodes, ")");
        if (!(e.w >= 0) || !std::isfinite(e.w))
            return error(Errc::invalid_argument, "problem.edges[", double(k), "].w = ", e.w,
                         " is not allowed: must be a finite weight >= 0");
        if (!std::isfinite(e.d))
            return error(Errc::invalid_argument, "problem.edges[", double(k), "].d = ", e.d,
                         " is not allowed: must be finite");
        const double t = range + std::fabs(e.d);
        bound += e.w * t * t;
    }
    if (!std::isfinite(range) || !(bound <= huge))
        return error(Errc::limit_exceeded,
                     "problem: the energy can overflow (the sum of the largest possible unary and pairwise terms is "
                     "not a finite double); scale the costs down");
    return Status();
}

namespace detail {

// Unary argmin per node, lowest index on ties.
inline std::vector<int> unary_argmin(const LabelingProblem& p) {
    const std::size_t L = p.labels.size();
    std::vector<int> x(std::size_t(p.num_nodes), 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double* u = &p.unary[i * L];
        int best = 0;
        for (std::size_t l = 1; l < L; ++l)
            if (u[l] < u[std::size_t(best)]) best = int(l);
        x[i] = best;
    }
    return x;
}

}  // namespace detail

namespace detail {

/// The engine of alpha_beta_swap() over checked arguments (it returns its errors, never raises):
/// sweeps over the label pairs, each pair's move built as a binary min-cut (the move's nodes,
/// its graph), solved and kept only if it lowers the energy.
class SwapSolver {
public:
    SwapSolver(const LabelingProblem& problem_in, const SwapOptions& options_in, const Context& ctx)
        : problem(problem_in), options(options_in), L(int(problem_in.labels.size())), n(problem_in.num_nodes),
          Ls(std::size_t(L)), lv(problem_in.labels), progress(&ctx.progress) {}

    Expected<LabelingResult> run() {
        res.label = options.initial.empty() ? unary_argmin(problem) : options.initial;
        energy = labeling_energy(problem, res.label);
        res.initial_energy = energy;

        g.reserve(n,
                  int(problem.edges.size() < (std::size_t(1) << 24) ? problem.edges.size() : (std::size_t(1) << 24)));
        loc.assign(std::size_t(n), -1);
        act.reserve(std::size_t(n));
        du.reserve(std::size_t(n));
        saved.reserve(std::size_t(n));

        for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
            CAMO_DETAIL_CHECK(progress.report("labeling", double(sweep) / double(options.max_sweeps)));
            ++res.sweeps;
            bool improved = false;
            for (int alpha = 0; alpha + 1 < L; ++alpha) {
                for (int beta = alpha + 1; beta < L; ++beta) {
                    CAMO_DETAIL_CHECK(try_swap(alpha, beta, improved));
                }
            }
            if (!improved) break;
        }
        CAMO_DETAIL_CHECK(progress.report("labeling", 1.0));
        res.energy = energy;
        return std::move(res);
    }

private:
    const LabelingProblem& problem;
    const SwapOptions& options;
    const int L;
    const int n;
    const std::size_t Ls;
    const std::vector<double>& lv;
    Progress progress;
    LabelingResult res;
    double energy = 0;
    MaxFlow<double> g;
    std::vector<int> loc;    // local id in the current move, -1 if not in it
    std::vector<int> act;    // nodes of the current move
    std::vector<double> du;  // cost(beta) - cost(alpha) per move node
    std::vector<int> saved;  // labels before the move, to undo it

    /// The nodes labelled alpha or beta (act, their local ids in loc); false if there is none.
    bool collect_move_nodes(int alpha, int beta) {
        const std::vector<int>& x = res.label;
        act.clear();
        for (int i = 0; i < n; ++i) {
            const int xi = x[std::size_t(i)];
            if (xi == alpha || xi == beta) {
                loc[std::size_t(i)] = int(act.size());
                act.push_back(i);
            } else {
                loc[std::size_t(i)] = -1;
            }
        }
        return !act.empty();
    }
    /// The move's min-cut graph: the unary differences du, the pairwise terms inside the move as
    /// edges, those to fixed nodes folded into du, and du as terminal links.
    void build_move_graph(int alpha, int beta) {
        const std::vector<int>& x = res.label;
        const int m = int(act.size());
        du.resize(act.size());
        for (std::size_t k = 0; k < act.size(); ++k) {
            const double* u = &problem.unary[std::size_t(act[k]) * Ls];
            du[k] = u[beta] - u[alpha];
        }
        // Binary variable y: 0 = alpha (source side), 1 = beta (sink side).
        const double la = lv[std::size_t(alpha)], lb = lv[std::size_t(beta)];
        const double delta = la - lb;
        g.clear();
        g.add_node(m);
        for (const auto& e : problem.edges) {
            if (e.w == 0 || e.a == e.b) continue;  // zero term / constant term
            const int ka = loc[std::size_t(e.a)], kb = loc[std::size_t(e.b)];
            if (ka < 0 && kb < 0) continue;
            if (ka >= 0 && kb >= 0) {
                // V(y_a, y_b) = A + (C-A) y_a + (D-C) y_b + (B+C-A-D)(1-y_a) y_b with
                // A = V(al,al) = D = V(be,be) = w d^2, B = V(al,be), C = V(be,al).
                const double A = e.w * e.d * e.d;
                const double tc = -delta - e.d;
                const double C = e.w * tc * tc;
                du[std::size_t(ka)] += C - A;
                du[std::size_t(kb)] += A - C;
                const double cap = 2.0 * e.w * delta * delta;  // B + C - A - D, exactly >= 0
                if (cap > 0) g.add_edge(ka, kb, cap, 0.0);
            } else if (ka >= 0) {
                const double lo = lv[std::size_t(x[std::size_t(e.b)])];
                const double t1 = lb - lo - e.d, t0 = la - lo - e.d;
                du[std::size_t(ka)] += e.w * t1 * t1 - e.w * t0 * t0;
            } else {
                const double lo = lv[std::size_t(x[std::size_t(e.a)])];
                const double t1 = lo - lb - e.d, t0 = lo - la - e.d;
                du[std::size_t(kb)] += e.w * t1 * t1 - e.w * t0 * t0;
            }
        }
        // Cost of y = 1 on the source link (cut when the node is on the sink side),
        // cost of y = 0 on the sink link.
        for (int k = 0; k < m; ++k) {
            const double v = du[std::size_t(k)];
            if (v > 0) {
                g.add_tweights(k, v, 0.0);
            } else if (v < 0) {
                g.add_tweights(k, 0.0, -v);
            }
        }
    }
    /// The best alpha-beta swap move, kept if it lowers the energy (then `improved` is set).
    Status try_swap(int alpha, int beta, bool& improved) {
        if (!collect_move_nodes(alpha, beta)) return Status();
        build_move_graph(alpha, beta);
        auto flow = g.try_solve();
        if (!flow.ok()) return flow.status();
        std::vector<int>& x = res.label;
        const int m = int(act.size());
        saved.clear();
        bool changed = false;
        for (int k = 0; k < m; ++k) {
            const std::size_t i = std::size_t(act[std::size_t(k)]);
            saved.push_back(x[i]);
            const int nl = g.on_source_side(k) ? alpha : beta;
            if (nl != x[i]) changed = true;
            x[i] = nl;
        }
        if (!changed) return Status();
        const double e_new = labeling_energy(problem, x);
        if (e_new < energy - 1e-12 * std::fabs(energy)) {
            energy = e_new;
            ++res.moves_accepted;
            improved = true;
        } else {
            for (int k = 0; k < m; ++k) x[std::size_t(act[std::size_t(k)])] = saved[std::size_t(k)];
        }
        return Status();
    }
};

/// The engine of alpha_beta_swap(): its arguments checked, returns its error (never raises).
inline Expected<LabelingResult> alpha_beta_swap_impl(const LabelingProblem& problem, const SwapOptions& options,
                                                     const Context& ctx) {
    CAMO_DETAIL_CHECK(validate(problem));
    CAMO_DETAIL_CHECK(check(options));
    const int L = int(problem.labels.size());
    const int n = problem.num_nodes;
    if (!options.initial.empty()) {
        if (options.initial.size() != std::size_t(n))
            return detail::error(Errc::size_mismatch, "options.initial.size() = ", double(options.initial.size()),
                                 " is not allowed: must be 0 or problem.num_nodes = ", n);
        for (std::size_t i = 0; i < options.initial.size(); ++i)
            if (options.initial[i] < 0 || options.initial[i] >= L)
                return detail::error(Errc::invalid_argument, "options.initial[", double(i), "] = ", options.initial[i],
                                     " is not allowed: must be a label in [0, ", L, ")");
    }
    return SwapSolver(problem, options, ctx).run();
}

}  // namespace detail

/// Minimises the energy of `problem` (paper eq. 3) by alpha-beta swap moves (Boykov, Veksler,
/// Zabih 2001). A move for labels alpha < beta lets every node labelled alpha or beta take
/// either of the two; the best such move is an exact binary min-cut (MaxFlow<double>, the
/// Kolmogorov-Zabih construction), since the pairwise term w*((la-lb)-d)^2 is submodular for
/// two labels: V(a,a)+V(b,b) = 2wd^2 <= V(a,b)+V(b,a) = 2wd^2 + 2w(la-lb)^2. A move is kept only
/// if it lowers the energy by more than 1e-12 relative. Sweeps go over the pairs (0,1), (0,2),
/// ..., (L-2,L-1) in this order until a sweep improves nothing or max_sweeps is reached.
/// Deterministic. The result is a local minimum: no single swap move lowers its energy.
/// ctx.progress (optional) is called before every sweep and can cancel.
inline Expected<LabelingResult> alpha_beta_swap(const LabelingProblem& problem, const SwapOptions& options = {},
                                                const Context& ctx = {}) {
    return detail::raise(detail::alpha_beta_swap_impl(problem, options, ctx));
}

/// The exact minimum of `problem` by depth-first branch and bound over all L^num_nodes
/// assignments (bound: partial energy plus the smallest unary of each unassigned node, valid
/// since the pairwise terms are >= 0). Fails with Errc::limit_exceeded when L^num_nodes >
/// max_states. Among assignments of equal energy the lexicographically first is returned;
/// optimal up to floating-point rounding of the sums. sweeps and moves_accepted are 0,
/// initial_energy equals energy.
inline Expected<LabelingResult> solve_exact(const LabelingProblem& problem, std::size_t max_states = std::size_t(1)
                                                                                                     << 22) {
    CAMO_TRY(validate(problem));
    const std::size_t L = problem.labels.size();
    const std::size_t n = std::size_t(problem.num_nodes);
    {
        std::size_t states = 1;
        for (std::size_t i = 0; i < n && L > 1; ++i) {
            if (states > max_states / L) {
                return detail::raise(detail::error(Errc::limit_exceeded, "solve_exact: labels^num_nodes = ", double(L),
                                                   "^", double(n), " states exceeds max_states = ", double(max_states),
                                                   "; use alpha_beta_swap() or raise max_states"));
            }
            states *= L;
        }
        if (states > max_states)
            return detail::raise(detail::error(Errc::limit_exceeded, "solve_exact: labels^num_nodes = ", double(L), "^",
                                               double(n), " states exceeds max_states = ", double(max_states),
                                               "; use alpha_beta_swap() or raise max_states"));
    }
    LabelingResult res;
    if (n == 0 || L == 1) {
        res.label.assign(n, 0);
        res.energy = res.initial_energy = labeling_energy(problem, res.label);
        return res;
    }
    // Edges grouped by their later endpoint (in node order); self-edges are a constant.
    struct Back {
        int other;
        int later_is_a;
        double w, d;
    };
    double constant = 0;
    std::vector<std::size_t> start(n + 1, 0);
    for (const auto& e : problem.edges) {
        if (e.a == e.b) {
            constant += e.w * e.d * e.d;
        } else {
            ++start[std::size_t(e.a > e.b ? e.a : e.b) + 1];
        }
    }
    for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<Back> back(start[n]);
    {
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (const auto& e : problem.edges) {
            if (e.a == e.b) continue;
            const bool a_later = e.a > e.b;
            const std::size_t k = std::size_t(a_later ? e.a : e.b);
            back[fill[k]++] = Back{a_later ? e.b : e.a, a_later ? 1 : 0, e.w, e.d};
        }
    }
    // suffix[k] = sum over nodes j >= k of min_l unary(j, l).
    std::vector<double> suffix(n + 1, 0.0);
    for (std::size_t k = n; k-- > 0;) {
        const double* u = &problem.unary[k * L];
        double m = u[0];
        for (std::size_t l = 1; l < L; ++l)
            if (u[l] < m) m = u[l];
        suffix[k] = suffix[k + 1] + m;
    }
    const std::vector<double>& lv = problem.labels;
    std::vector<int> x(n, -1);
    std::vector<double> partial(n + 1, 0.0);
    std::vector<int> best_x(n, 0);
    double best = std::numeric_limits<double>::infinity();
    partial[0] = constant;
    std::size_t k = 0;
    for (;;) {
        if (++x[k] == int(L)) {
            x[k] = -1;
            if (k == 0) break;
            --k;
            continue;
        }
        double e = partial[k] + problem.unary[k * L + std::size_t(x[k])];
        const double lk = lv[std::size_t(x[k])];
        for (std::size_t q = start[k]; q < start[k + 1]; ++q) {
            const Back& b = back[q];
            const double lo = lv[std::size_t(x[std::size_t(b.other)])];
            const double t = (b.later_is_a ? lk - lo : lo - lk) - b.d;
            e += b.w * t * t;
        }
        if (e + suffix[k + 1] >= best) continue;
        if (k + 1 == n) {
            best = e;
            best_x = x;
            continue;
        }
        partial[k + 1] = e;
        ++k;
    }
    res.label = std::move(best_x);
    res.energy = res.initial_energy = labeling_energy(problem, res.label);
    return res;
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_LABELING_HPP
// #include "../segment.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct GraphOptions {
    int k = 6;                    ///< immersion edges per figure segment (nearest background segments)
    double sigma_fraction = 0.1;  ///< sigma = fraction * diagonal of the figure's bounding box
};

struct ImmersionEdge {
    int f = 0;              ///< figure segment
    int b = 0;              ///< background segment
    double distance = 0;    ///< closest Euclidean distance d(f, b) (1 when touching)
    bool touching = false;  ///< f and b share a boundary
    double weight = 0;      ///< w_I
};

struct StandoutEdge {
    int i = 0, j = 0;   ///< figure segments, i < j
    double weight = 0;  ///< w_S
};

struct LuminanceGraph {
    std::vector<float> figure_values;      ///< l_i^F (Segment::value of the figure segments)
    std::vector<float> background_values;  ///< l_j^B (Segment::value of the background segments)
    /// Grouped by figure segment (ascending); within a group nearest first.
    std::vector<ImmersionEdge> immersion;
    std::vector<StandoutEdge> standout;  ///< ascending (i, j)
    double sigma = 0;
    std::vector<float> labels;  ///< distinct background luminances L_B, ascending
};

namespace detail {

inline Status check_graph_rules(const GraphOptions& o) {
    if (o.k < 1) return error(Errc::invalid_argument, "k = ", o.k, " is not allowed: must be at least 1");
    if (!std::isfinite(o.sigma_fraction) || !(o.sigma_fraction > 0))
        return error(Errc::invalid_argument, "sigma_fraction = ", num(o.sigma_fraction),
                     " is not allowed: must be a finite number > 0");
    return Status();
}

}  // namespace detail

/// Checks every rule of GraphOptions (k >= 1, sigma_fraction a finite number > 0; returns the
/// error, never raises), naming the fields "prefix.field" for a non-empty prefix.
inline Status check(const GraphOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_graph_rules(o));
}

namespace detail {

/// The engine of build_luminance_graph(): checks its arguments, returns its error (never raises).
inline Expected<LuminanceGraph> build_luminance_graph_impl(const Segmentation& figure, const Segmentation& background,
                                                           const GraphOptions& options) {
    CAMO_DETAIL_CHECK(check_segmentation("figure", figure));
    CAMO_DETAIL_CHECK(check_segmentation("background", background));
    CAMO_DETAIL_CHECK(
        check_same_size("figure labels", figure.labels.cview(), "background labels", background.labels.cview()));
    CAMO_DETAIL_CHECK(check(options));
    CAMO_DETAIL_ASSIGN(const BoundaryStats stats, boundary_stats(figure, background));
    CAMO_DETAIL_ASSIGN(const auto nearest, detail::nearest_segments_impl(figure, background, options.k));

    LuminanceGraph g;
    const std::size_t nf = figure.segments.size(), nb = background.segments.size();
    g.figure_values.resize(nf);
    g.background_values.resize(nb);
    for (std::size_t i = 0; i < nf; ++i) g.figure_values[i] = figure.segments[i].value;
    for (std::size_t j = 0; j < nb; ++j) g.background_values[j] = background.segments[j].value;
    g.labels = g.background_values;
    std::sort(g.labels.begin(), g.labels.end());
    g.labels.erase(std::unique(g.labels.begin(), g.labels.end()), g.labels.end());

    // sigma from the bounding box of all figure pixels.
    {
        const Rect r = detail::label_rect(figure);
        int x0 = r.right(), x1 = r.x - 1, y0 = r.bottom(), y1 = r.y - 1;
        for (int y = r.y; y < r.bottom(); ++y) {
            const std::int32_t* row = figure.labels.row(y);
            for (int x = r.x; x < r.right(); ++x)
                if (row[x] >= 0) {
                    x0 = std::min(x0, x);
                    x1 = std::max(x1, x);
                    y0 = std::min(y0, y);
                    y1 = std::max(y1, y);
                }
        }
        const double bw = x1 >= x0 ? x1 - x0 + 1 : 0, bh = y1 >= y0 ? y1 - y0 + 1 : 0;
        g.sigma = options.sigma_fraction * std::sqrt(bw * bw + bh * bh);
        if (!(g.sigma > 0)) return error(Errc::empty_input, "figure has no labelled pixel");
    }

    // Immersion edges: touching background segments plus the k nearest, ranked by
    // (distance, longer shared boundary, id), first k kept.
    struct Cand {
        std::int64_t d2;
        double shared;
        int id;
        double fraction;
    };
    std::vector<Cand> cand;
    const std::size_t k = static_cast<std::size_t>(options.k);
    for (std::size_t i = 0; i < nf; ++i) {
        cand.clear();
        const SegmentContacts& sc = stats.segments[i];
        for (const Contact& c : sc.background) cand.push_back(Cand{1, c.length, c.id, c.fraction});
        for (const SegmentDistance& n : nearest[i]) {
            auto it = std::find_if(cand.begin(), cand.end(), [&](const Cand& c) { return c.id == n.id; });
            if (it != cand.end())
                it->d2 = n.distance_sq;
            else
                cand.push_back(Cand{n.distance_sq, 0.0, n.id, 0.0});
        }
        std::sort(cand.begin(), cand.end(), [](const Cand& a, const Cand& b) {
            if (a.d2 != b.d2) return a.d2 < b.d2;
            if (a.shared != b.shared) return a.shared > b.shared;
            return a.id < b.id;
        });
        if (cand.size() > k) cand.resize(k);
        for (const Cand& c : cand) {
            ImmersionEdge e;
            e.f = static_cast<int>(i);
            e.b = c.id;
            e.distance = std::sqrt(static_cast<double>(c.d2));
            e.touching = c.shared > 0;
            const double a = background.segments[static_cast<std::size_t>(c.id)].area;
            e.weight = e.touching ? c.fraction * a : a * std::exp(-e.distance / g.sigma);
            g.immersion.push_back(e);
        }
    }

    // Standout edges between touching figure segments.
    for (std::size_t i = 0; i < nf; ++i) {
        for (const Contact& c : stats.segments[i].figure) {
            if (static_cast<std::size_t>(c.id) <= i) continue;
            const SegmentContacts& other = stats.segments[static_cast<std::size_t>(c.id)];
            double back = 0;  // b(j, i): the same shared edges over j's boundary length
            for (const Contact& o : other.figure)
                if (o.id == static_cast<int>(i)) back = o.fraction;
            StandoutEdge e;
            e.i = static_cast<int>(i);
            e.j = c.id;
            e.weight = 0.5 * (c.fraction * figure.segments[i].area +
                              back * figure.segments[static_cast<std::size_t>(c.id)].area);
            g.standout.push_back(e);
        }
    }
    return g;
}

}  // namespace detail

/// Builds the luminance graph of a figure map and a background map in the same frame (they
/// should not overlap: the background is segmented with the figures cut out). Immersion edges go
/// to the k nearest background segments by closest distance; among segments at the same
/// distance (notably the touching ones, all at distance 1) a longer shared boundary goes first,
/// then the lower id. Fewer than k when the background has fewer segments.
/// Errors: empty segmentations, label images of different sizes, labels out of range, k < 1,
/// sigma_fraction not a finite number > 0.
inline Expected<LuminanceGraph> build_luminance_graph(const Segmentation& figure, const Segmentation& background,
                                                      const GraphOptions& options = {}) {
    return detail::raise(detail::build_luminance_graph_impl(figure, background, options));
}

struct EnergyTerms {
    double immersion = 0;  ///< E_I
    double standout = 0;   ///< E_S
    double total = 0;      ///< lambda E_I + (1 - lambda) E_S
};

namespace detail {
inline Status check_graph_nodes(const LuminanceGraph& g) {
    const std::size_t nf = g.figure_values.size(), nb = g.background_values.size();
    for (const ImmersionEdge& e : g.immersion)
        if (e.f < 0 || static_cast<std::size_t>(e.f) >= nf || e.b < 0 || static_cast<std::size_t>(e.b) >= nb)
            return error(Errc::invalid_argument, "graph has an immersion edge (", e.f, ", ", e.b, ") outside its ", nf,
                         " figure and ", nb, " background nodes");
    for (const StandoutEdge& e : g.standout)
        if (e.i < 0 || static_cast<std::size_t>(e.i) >= nf || e.j < 0 || static_cast<std::size_t>(e.j) >= nf)
            return error(Errc::invalid_argument, "graph has a standout edge (", e.i, ", ", e.j, ") outside its ", nf,
                         " figure nodes");
    return Status();
}

/// The engine of luminance_energy(): checks its arguments, returns its error (never raises).
inline Expected<EnergyTerms> luminance_energy_impl(const LuminanceGraph& g, const std::vector<float>& assigned,
                                                   double lambda) {
    if (assigned.size() != g.figure_values.size())
        return error(Errc::size_mismatch, "assigned has ", assigned.size(), " values but the graph has ",
                     g.figure_values.size(), " figure segments: one value per figure segment is required");
    for (std::size_t i = 0; i < assigned.size(); ++i)
        if (!std::isfinite(assigned[i]))
            return error(Errc::invalid_argument, "assigned[", i, "] = ", num(assigned[i]),
                         " is not allowed: must be finite");
    CAMO_DETAIL_CHECK(check_range("lambda", lambda, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_graph_nodes(g));
    EnergyTerms t;
    for (const ImmersionEdge& e : g.immersion) {
        const double d = static_cast<double>(assigned[static_cast<std::size_t>(e.f)]) -
                         static_cast<double>(g.background_values[static_cast<std::size_t>(e.b)]);
        t.immersion += e.weight * d * d;
    }
    for (const StandoutEdge& e : g.standout) {
        const std::size_t i = static_cast<std::size_t>(e.i), j = static_cast<std::size_t>(e.j);
        const double d = (static_cast<double>(assigned[i]) - static_cast<double>(assigned[j])) -
                         (static_cast<double>(g.figure_values[i]) - static_cast<double>(g.figure_values[j]));
        t.standout += e.weight * d * d;
    }
    t.total = lambda * t.immersion + (1.0 - lambda) * t.standout;
    return t;
}

/// The engine of to_labeling_problem(): checks its arguments, returns its error (never raises).
inline Expected<LabelingProblem> to_labeling_problem_impl(const LuminanceGraph& g, double lambda) {
    CAMO_DETAIL_CHECK(check_range("lambda", lambda, 0.0, 1.0));
    if (g.labels.empty()) return error(Errc::empty_input, "graph has no labels: the background has no segment");
    CAMO_DETAIL_CHECK(check_graph_nodes(g));
    LabelingProblem p;
    const std::size_t L = g.labels.size();
    p.labels.assign(g.labels.begin(), g.labels.end());
    p.num_nodes = static_cast<int>(g.figure_values.size());
    p.unary.assign(static_cast<std::size_t>(p.num_nodes) * L, 0.0);
    for (const ImmersionEdge& e : g.immersion) {
        const double lb = static_cast<double>(g.background_values[static_cast<std::size_t>(e.b)]);
        double* u = p.unary.data() + static_cast<std::size_t>(e.f) * L;
        for (std::size_t l = 0; l < L; ++l) {
            const double d = p.labels[l] - lb;
            u[l] += lambda * e.weight * d * d;
        }
    }
    p.edges.reserve(g.standout.size());
    for (const StandoutEdge& e : g.standout) {
        LabelingProblem::Edge ed;
        ed.a = e.i;
        ed.b = e.j;
        ed.w = (1.0 - lambda) * e.weight;
        ed.d = static_cast<double>(g.figure_values[static_cast<std::size_t>(e.i)]) -
               static_cast<double>(g.figure_values[static_cast<std::size_t>(e.j)]);
        p.edges.push_back(ed);
    }
    return p;
}

}  // namespace detail

/// The energies of an assignment of new luminances l'_i (one per figure segment).
/// Errors: assigned.size() != number of figure segments, a non-finite value, lambda outside
/// [0, 1] or NaN, edges referring to missing nodes.
inline Expected<EnergyTerms> luminance_energy(const LuminanceGraph& g, const std::vector<float>& assigned,
                                              double lambda) {
    return detail::raise(detail::luminance_energy_impl(g, assigned, lambda));
}

/// The graph as a LabelingProblem (labeling.hpp) over the labels L_B: unary[i][l] =
/// lambda * sum over i's immersion edges of w_I (labels[l] - l_b)^2, and one pairwise edge per
/// standout edge with w = (1 - lambda) w_S and d = l_i^F - l_j^F. labeling_energy of an
/// assignment x equals luminance_energy(...).total of the values labels[x_i].
/// Errors: lambda outside [0, 1] or NaN, a graph without labels, edges referring to missing nodes.
inline Expected<LabelingProblem> to_labeling_problem(const LuminanceGraph& g, double lambda) {
    return detail::raise(detail::to_labeling_problem_impl(g, lambda));
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_GRAPH_HPP
// #include "detail/labeling.hpp" (amalgamated)
// #include "detail/bilinear.hpp" (amalgamated)
// #include "segment.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct LuminanceOptions {
    /// Immersion weight of equation (3), in [0, 1]. With `balanced` it is a balance t instead
    /// and the paper's lambda is derived per figure (see balanced_lambda()).
    double lambda = 0.6;
    /// Equation (3)'s two sums have very different scales: w_I carries background segment areas,
    /// w_S figure segment areas, so E_S is typically 100 times smaller and any lambda above
    /// ~0.05 means pure immersion. Balanced mode maps a balance t to
    ///   lambda = t Z_S / (t Z_S + (1 - t) Z_I),   Z_I = sum of w_I, Z_S = sum of w_S,
    /// which makes t = 0.5 weigh both terms' mean squared luminance errors equally.
    bool balanced = false;
    /// Local areas: a(q_B) in w_I counts only the part of q_B within local_area_radius sigmas
    /// of the figure's bounding box, instead of the whole segment (the paper). Without it a
    /// huge segment such as the sky, 1 sigma away, outweighs the cliff the figure sits on.
    bool local_area = false;
    double local_area_radius = 3.0;
    /// Contrast stretch: the figure's levels (fitted to its own histogram) take the background's
    /// level values of the same rank as l^F, so the standout term keeps the figure's luminance
    /// layout at the background's contrast. Without it a dark, low-contrast figure (a tabby cat
    /// on a dark photo) has level differences of 2-4 L*, which no standout weight can keep
    /// against immersion: the figure vanishes completely (the paper's Figure 12 limitation).
    bool stretch = false;
    /// Local labels: only background luminances that cover at least 3% of the figure's
    /// surroundings (local_area_radius sigmas around its box) are offered, so a figure on a
    /// mountain is not dressed in the sky's texture. The paper offers every background level.
    bool local_labels = false;
    GraphOptions graph;           ///< k nearest background segments, sigma
    SegmentOptions segmentation;  ///< how the figure is quantized and segmented
    int max_sweeps = 100;         ///< alpha-beta swap sweeps at most
    double low_contrast = 12.0;   ///< L* spread (5th..95th percentile) below which a warning is due
};

namespace detail {

/// The rules solve_luminance() reads: lambda in [0, 1], max_sweeps >= 1.
inline Status check_luminance_solve_rules(const LuminanceOptions& o) {
    CAMO_DETAIL_CHECK(check_range("lambda", o.lambda, 0.0, 1.0));
    if (o.max_sweeps < 1)
        return error(Errc::invalid_argument, "max_sweeps = ", o.max_sweeps, " is not allowed: must be at least 1");
    return Status();
}

inline Status check_luminance_rules(const LuminanceOptions& o) {
    CAMO_DETAIL_CHECK(check_luminance_solve_rules(o));
    CAMO_DETAIL_CHECK(check_range("local_area_radius", o.local_area_radius, 0.0, 1000.0));
    CAMO_DETAIL_CHECK(check_range("graph.sigma_fraction", o.graph.sigma_fraction, 1e-6, 100.0));
    return Status();
}

}  // namespace detail

/// Checks the rules of LuminanceOptions that prepare_luminance() checks before its inputs
/// (lambda in [0, 1], max_sweeps >= 1, local_area_radius in [0, 1000], graph.sigma_fraction in
/// [1e-6, 100]; the other graph and segmentation rules are checked by their stages), returning
/// the error (never raising), with the fields named "prefix.field" for a non-empty prefix.
inline Status check(const LuminanceOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_luminance_rules(o));
}

struct FigureLuminance {
    Segmentation segmentation;  ///< the figure's segments (background frame)
    LuminanceGraph graph;
    LabelingResult labeling;
    std::vector<float> assigned;  ///< l'_i per figure segment (values from graph.labels)
    EnergyTerms energy_original;  ///< at l' = l^F (the figure's own luminances)
    EnergyTerms energy_initial;   ///< at the swap's starting point
    EnergyTerms energy_final;
    std::size_t background_segments_used = 0;  ///< distinct background segments on immersion edges
    double lambda = 0;                         ///< the lambda of equation (3) that was used
    double contrast = 0;                       ///< L* spread of the figure (5th..95th percentile)
    bool low_contrast = false;
};

/// The lambda of equation (3) that weighs the two terms' mean errors as t : (1 - t).
inline double balanced_lambda(const LuminanceGraph& g, double t) {
    double zi = 0, zs = 0;
    for (const ImmersionEdge& e : g.immersion) zi += e.weight;
    for (const StandoutEdge& e : g.standout) zs += e.weight;
    if (!(zi > 0) || !(zs > 0)) return t;
    const double num = t * zs, den = t * zs + (1.0 - t) * zi;
    return den > 0 ? num / den : t;
}

namespace detail {
/// The bounding box of the figure's non-empty segments (empty when there is none).
inline Rect figure_box(const Segmentation& figure) {
    Rect fb;
    bool first = true;
    for (const Segment& sg : figure.segments) {
        if (sg.pixels == 0) continue;
        if (first) {
            fb = sg.bbox;
            first = false;
            continue;
        }
        const int x0 = std::min(fb.x, sg.bbox.x), y0 = std::min(fb.y, sg.bbox.y);
        const int x1 = std::max(fb.right(), sg.bbox.right()), y1 = std::max(fb.bottom(), sg.bbox.bottom());
        fb = Rect{x0, y0, x1 - x0, y1 - y0};
    }
    return fb;
}
}  // namespace detail

/// Pixel counts of each background segment within `radius` sigmas of the figure's bounding box.
inline std::vector<std::size_t> local_counts(const LuminanceGraph& g, const Segmentation& figure,
                                             const Segmentation& background, double radius) {
    std::vector<std::size_t> count(background.size(), 0);
    const Rect fb = detail::figure_box(figure);
    if (fb.empty() || background.labels.empty()) return count;
    const int W = background.labels.width(), H = background.labels.height();
    const int R = static_cast<int>(std::ceil(radius * g.sigma));
    const int x0 = std::max(0, fb.x - R), y0 = std::max(0, fb.y - R);
    const int x1 = std::min(W, fb.right() + R), y1 = std::min(H, fb.bottom() + R);
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const std::int32_t id = background.labels.at(x, y);
            if (id >= 0) ++count[std::size_t(id)];
        }
    return count;
}

namespace detail {

/// What textured labels (Options::textured_labels) read of each label l near the figure:
/// texture[l] = the mean over the background pixels of its segments within `radius` sigmas of the
/// figure's box of |L* - the mean of its 3 x 3|; footprint[l] = the share of the pixels under the
/// figure whose background L* falls in l's level; `under` = the mean |L* - the mean of its 3 x 3|
/// over the pixels under the figure.
struct LabelTextures {
    std::vector<double> texture, footprint;
    double under = 0;
};

inline LabelTextures label_textures(const LuminanceGraph& g, const Segmentation& figure, const Segmentation& background,
                                    const ConstImageView<float>& bg_L, const ConstImageView<std::uint8_t>& mask,
                                    double radius) {
    LabelTextures t;
    const std::size_t L = g.labels.size();
    t.texture.assign(L, 0.0);
    t.footprint.assign(L, 0.0);
    const Rect fb = figure_box(figure);
    if (fb.empty() || background.labels.empty() || L == 0) return t;
    auto label_of_value = [&](float v) {  // L when no label has this value
        return std::size_t(std::find(g.labels.begin(), g.labels.end(), v) - g.labels.begin());
    };
    // the label of every background segment and of every quantization level, looked up once
    std::vector<std::size_t> of_segment(background.size()), of_level(background.quant.values.size());
    for (std::size_t b = 0; b < background.size(); ++b) of_segment[b] = label_of_value(background.segments[b].value);
    for (std::size_t q = 0; q < of_level.size(); ++q) of_level[q] = label_of_value(background.quant.values[q]);
    const int W = bg_L.width(), H = bg_L.height();
    const int R = static_cast<int>(std::ceil(radius * g.sigma));
    const int x0 = std::max(1, fb.x - R), y0 = std::max(1, fb.y - R);
    const int x1 = std::min(W - 1, fb.right() + R), y1 = std::min(H - 1, fb.bottom() + R);
    std::vector<double> sum(L, 0.0), cnt(L, 0.0), foot(L, 0.0);
    double su = 0, nu = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            double m = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) m += double(bg_L.at(x + dx, y + dy));
            const double d = std::fabs(double(bg_L.at(x, y)) - m / 9.0);
            if (mask.at(x, y)) {
                su += d;
                nu += 1;
                const std::size_t l = of_level[std::size_t(background.quant.level_of(bg_L.at(x, y)))];
                if (l < L) foot[l] += 1;
            }
            const std::int32_t id = background.labels.at(x, y);
            if (id < 0) continue;
            const std::size_t l = of_segment[std::size_t(id)];
            if (l < L) {
                sum[l] += d;
                cnt[l] += 1;
            }
        }
    for (std::size_t l = 0; l < L; ++l) {
        t.texture[l] = cnt[l] > 0 ? sum[l] / cnt[l] : 0.0;
        t.footprint[l] = nu > 0 ? foot[l] / nu : 0.0;
    }
    t.under = nu > 0 ? su / nu : 0.0;
    return t;
}

/// Textured labels: drops the labels that are smooth near the figure (texture below
/// kSmoothLabel of the texture under it) and absent from its footprint (less than
/// kForeignLabel of it), keeping at least two labels.
inline constexpr double kSmoothLabel = 0.4, kForeignLabel = 0.02;
inline void keep_textured_labels(LuminanceGraph& g, const LabelTextures& t) {
    std::vector<float> kept;
    for (std::size_t l = 0; l < g.labels.size(); ++l)
        if (t.texture[l] >= kSmoothLabel * t.under || t.footprint[l] >= kForeignLabel) kept.push_back(g.labels[l]);
    if (kept.size() >= 2) g.labels = kept;
}

}  // namespace detail

/// Recomputes the immersion weights with local areas: a(q_B) becomes the share of the image
/// covered by q_B near the figure (local_counts). b(f, q_B) and the distances are unchanged, so
/// w_I = b * a_local if touching, a_local * exp(-d / sigma) otherwise.
inline void localise_areas(LuminanceGraph& g, const Segmentation& background, const std::vector<std::size_t>& count) {
    if (background.labels.empty()) return;
    const double total = double(background.labels.width()) * double(background.labels.height());
    for (ImmersionEdge& e : g.immersion) {
        const Segment& sb = background.segments[std::size_t(e.b)];
        const double a_paper = sb.area, a_local = double(count[std::size_t(e.b)]) / total;
        e.weight = a_paper > 0 ? e.weight * (a_local / a_paper) : 0.0;
    }
}

namespace detail {

/// The engine of prepare_luminance(): checks its arguments, returns its error (never raises).
/// With background_L (the background's L*, its size), textured labels (keep_textured_labels)
/// after the local labels.
inline Expected<FigureLuminance> prepare_luminance_impl(const ConstImageView<float>& figure_L,
                                                        const ConstImageView<std::uint8_t>& figure_mask,
                                                        const Segmentation& background, const LuminanceOptions& o,
                                                        const Context& ctx,
                                                        const ConstImageView<float>* background_L = nullptr) {
    CAMO_DETAIL_CHECK(check(o));
    CAMO_DETAIL_CHECK(check_view("figure_L", figure_L, 1u << 1));
    CAMO_DETAIL_CHECK(check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("figure_L", figure_L, "figure_mask", figure_mask));
    // segment()'s own checks that the ones above do not cover (segment_impl() assumes them)
    CAMO_DETAIL_CHECK(check_dims("L", figure_L.width(), figure_L.height(), 1, sizeof(std::int32_t) * 4, ctx.limits));
    CAMO_DETAIL_CHECK(check_levels(o.segmentation.levels));
    CAMO_DETAIL_CHECK(check(o.segmentation));
    FigureLuminance r;
    CAMO_DETAIL_ASSIGN(r.segmentation, segment_impl(figure_L, figure_mask, o.segmentation, nullptr, ctx));
    CAMO_DETAIL_ASSIGN(r.graph, build_luminance_graph_impl(r.segmentation, background, o.graph));
    if (o.local_area || o.local_labels) {
        const std::vector<std::size_t> count = local_counts(r.graph, r.segmentation, background, o.local_area_radius);
        if (o.local_area) localise_areas(r.graph, background, count);
        if (o.local_labels) {
            // keep the luminances that cover at least 3% of the figure's surroundings
            std::size_t total = 0;
            for (std::size_t c : count) total += c;
            std::vector<double> share(r.graph.labels.size(), 0.0);
            for (std::size_t b = 0; b < count.size(); ++b) {
                const float v = background.segments[b].value;
                for (std::size_t l = 0; l < r.graph.labels.size(); ++l)
                    if (r.graph.labels[l] == v) share[l] += total ? double(count[b]) / double(total) : 0.0;
            }
            std::vector<float> kept;
            for (std::size_t l = 0; l < share.size(); ++l)
                if (share[l] >= 0.03) kept.push_back(r.graph.labels[l]);
            if (!kept.empty()) r.graph.labels = kept;
        }
    }
    if (background_L && background_L->width() == figure_mask.width() && background_L->height() == figure_mask.height())
        keep_textured_labels(r.graph, label_textures(r.graph, r.segmentation, background, *background_L, figure_mask,
                                                     o.local_area_radius));
    if (o.stretch && !r.graph.labels.empty()) {
        const int m = r.segmentation.quant.levels(), L = static_cast<int>(r.graph.labels.size());
        for (std::size_t i = 0; i < r.graph.figure_values.size(); ++i) {
            const int lev = r.segmentation.segments[i].level;
            const int k = m > 1 ? static_cast<int>(std::lround(double(lev) * double(L - 1) / double(m - 1))) : L / 2;
            r.graph.figure_values[i] = r.graph.labels[std::size_t(std::min(std::max(k, 0), L - 1))];
        }
    }
    // contrast: 5th..95th percentile of L* inside the mask (histogram of 0.1 L* bins)
    std::vector<std::size_t> hist(1001, 0);
    std::size_t n = 0;
    for (int y = 0; y < figure_L.height(); ++y)
        for (int x = 0; x < figure_L.width(); ++x)
            if (figure_mask.at(x, y)) {
                const float v = std::min(100.0f, std::max(0.0f, figure_L.at(x, y)));
                ++hist[std::size_t(v * 10.0f + 0.5f)];
                ++n;
            }
    std::size_t acc = 0;
    int p5 = -1, p95 = -1;
    for (int b = 0; b <= 1000; ++b) {
        acc += hist[std::size_t(b)];
        if (p5 < 0 && double(acc) >= 0.05 * double(n)) p5 = b;
        if (p95 < 0 && double(acc) >= 0.95 * double(n)) p95 = b;
    }
    r.contrast = (p95 - p5) / 10.0;
    r.low_contrast = r.contrast < o.low_contrast || r.segmentation.size() < 2;
    return r;
}

/// The engine of solve_luminance(): checks its options, returns its error (never raises).
inline Status solve_luminance_impl(FigureLuminance& r, const LuminanceOptions& o, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_luminance_solve_rules(o));
    r.lambda = o.balanced ? balanced_lambda(r.graph, o.lambda) : o.lambda;
    LabelingProblem p;
    CAMO_DETAIL_ASSIGN(p, to_labeling_problem_impl(r.graph, r.lambda));
    SwapOptions so;
    so.max_sweeps = o.max_sweeps;
    // alpha_beta_swap()'s own checks (alpha_beta_swap_impl() assumes them; `r` may come from a caller)
    CAMO_DETAIL_CHECK(validate(p));
    CAMO_DETAIL_CHECK(check(so));
    CAMO_DETAIL_ASSIGN(r.labeling, alpha_beta_swap_impl(p, so, ctx));
    r.assigned.resize(r.labeling.label.size());
    for (std::size_t i = 0; i < r.assigned.size(); ++i)
        r.assigned[i] = r.graph.labels[std::size_t(r.labeling.label[i])];
    std::vector<float> init(r.assigned.size());
    const std::vector<int> x0 = unary_argmin(p);
    for (std::size_t i = 0; i < init.size(); ++i) init[i] = r.graph.labels[std::size_t(x0[i])];
    CAMO_DETAIL_ASSIGN(r.energy_original, luminance_energy_impl(r.graph, r.graph.figure_values, r.lambda));
    CAMO_DETAIL_ASSIGN(r.energy_initial, luminance_energy_impl(r.graph, init, r.lambda));
    CAMO_DETAIL_ASSIGN(r.energy_final, luminance_energy_impl(r.graph, r.assigned, r.lambda));
    std::vector<int> used;
    for (const ImmersionEdge& e : r.graph.immersion) used.push_back(e.b);
    std::sort(used.begin(), used.end());
    r.background_segments_used = std::size_t(std::unique(used.begin(), used.end()) - used.begin());
    return Status();
}

/// The engine of assign_luminance(): prepare_luminance_impl() then solve_luminance_impl().
inline Expected<FigureLuminance> assign_luminance_impl(const ConstImageView<float>& figure_L,
                                                       const ConstImageView<std::uint8_t>& figure_mask,
                                                       const Segmentation& background, const LuminanceOptions& o,
                                                       const Context& ctx) {
    FigureLuminance r;
    CAMO_DETAIL_ASSIGN(r, prepare_luminance_impl(figure_L, figure_mask, background, o, ctx));
    CAMO_DETAIL_CHECK(solve_luminance_impl(r, o, ctx));
    return r;
}

}  // namespace detail

/// The part of the stage that does not depend on lambda: segments the figure whose L*
/// (background frame) and mask are given, builds its luminance graph against the background
/// segmentation (cropped by all figures), applies local areas, local labels and the contrast
/// stretch, and measures the figure's contrast. solve_luminance() finishes the stage.
/// ctx.limits bound the figure's size; ctx.parallel runs its segmentation's row loops.
inline Expected<FigureLuminance> prepare_luminance(const ConstImageView<float>& figure_L,
                                                   const ConstImageView<std::uint8_t>& figure_mask,
                                                   const Segmentation& background, const LuminanceOptions& o,
                                                   const Context& ctx = {}) {
    return detail::raise(detail::prepare_luminance_impl(figure_L, figure_mask, background, o, ctx));
}

/// The lambda-dependent part: equation (3)'s lambda (balanced or given), the alpha-beta swap,
/// the assigned luminances and the energies. `r` comes from prepare_luminance() with the same
/// graph options; only lambda, balanced and max_sweeps of `o` are read. ctx.progress (optional)
/// is called before every sweep of the swap and can cancel.
inline Status solve_luminance(FigureLuminance& r, const LuminanceOptions& o, const Context& ctx = {}) {
    return detail::raise(detail::solve_luminance_impl(r, o, ctx));
}

/// Runs the stage for one figure: prepare_luminance() then solve_luminance().
inline Expected<FigureLuminance> assign_luminance(const ConstImageView<float>& figure_L,
                                                  const ConstImageView<std::uint8_t>& figure_mask,
                                                  const Segmentation& background, const LuminanceOptions& o,
                                                  const Context& ctx = {}) {
    return detail::raise(detail::assign_luminance_impl(figure_L, figure_mask, background, o, ctx));
}

/// The luminance graph drawn over the background like the paper's Figure 5: figure segments
/// (blue nodes) over their quantized grey map, background segments (green nodes), immersion
/// edges in orange and standout edges in light blue, thickness by relative weight.
inline Image<std::uint8_t> draw_luminance_graph(const ConstImageView<std::uint8_t>& background,
                                                const FigureLuminance& fl, const Segmentation& bg_seg) {
    const int W = background.width(), H = background.height();
    // (the figure's label map has the background's size and 4 bytes a pixel)
    Image<std::uint8_t> out = detail::image_like<std::uint8_t>(fl.segmentation.labels, 3);
    const int bc = background.channels();
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t id = fl.segmentation.labels.at(x, y);
            std::uint8_t* d = out.px(x, y);
            if (id >= 0) {
                const std::uint8_t v = detail::to_u8(fl.segmentation.segments[std::size_t(id)].value * 2.55f);
                d[0] = d[1] = d[2] = v;
            } else {
                const std::uint8_t* s = background.px(x, y);
                for (int c = 0; c < 3; ++c) d[c] = static_cast<std::uint8_t>(s[bc >= 3 ? c : 0] / 2);
            }
        }
    auto centroids = [](const Segmentation& s) {
        std::vector<Vec2> c(s.size(), Vec2(0, 0));
        std::vector<double> n(s.size(), 0);
        for (int y = 0; y < s.labels.height(); ++y)
            for (int x = 0; x < s.labels.width(); ++x) {
                const std::int32_t id = s.labels.at(x, y);
                if (id < 0) continue;
                c[std::size_t(id)] = c[std::size_t(id)] + Vec2(x + 0.5, y + 0.5);
                n[std::size_t(id)] += 1;
            }
        for (std::size_t i = 0; i < c.size(); ++i)
            if (n[i] > 0) c[i] = c[i] * (1.0 / n[i]);
        return c;
    };
    const std::vector<Vec2> cf = centroids(fl.segmentation), cb = centroids(bg_seg);
    double wi = 0, ws = 0;
    for (const ImmersionEdge& e : fl.graph.immersion) wi = std::max(wi, e.weight);
    for (const StandoutEdge& e : fl.graph.standout) ws = std::max(ws, e.weight);
    ImageView<std::uint8_t> v = out.view();
    for (const ImmersionEdge& e : fl.graph.immersion) {
        const Vec2 a = cf[std::size_t(e.f)], b = cb[std::size_t(e.b)];
        detail::draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (wi > 0 ? e.weight / wi : 0), Rgb{255, 150, 30}, 0.85f);
    }
    for (const StandoutEdge& e : fl.graph.standout) {
        const Vec2 a = cf[std::size_t(e.i)], b = cf[std::size_t(e.j)];
        detail::draw_line(v, a.x, a.y, b.x, b.y, 0.6 + 3.4 * (ws > 0 ? e.weight / ws : 0), Rgb{120, 200, 255}, 0.9f);
    }
    std::vector<std::uint8_t> used(bg_seg.size(), 0);
    for (const ImmersionEdge& e : fl.graph.immersion) used[std::size_t(e.b)] = 1;
    for (std::size_t i = 0; i < cb.size(); ++i)
        if (used[i]) detail::fill_disc(v, cb[i].x, cb[i].y, 2.5, Rgb{40, 200, 60});
    for (const Vec2& c : cf) detail::fill_disc(v, c.x, c.y, 2.5, Rgb{40, 80, 255});
    return out;
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_LUMINANCE_HPP
// #include "synthesis.hpp" (amalgamated)
// camo - camouflaged foreground synthesis (paper section 4, second half).
// SPDX-License-Identifier: MIT
//
// The figure region is dressed in background texture so that its luminance layout follows the
// optimised segment map (the only clue left). It is the analogy of Hertzmann et al. 2001: a
// database of patch pairs (t, s) -- t the CIELab texture patch, s the segment-map luminance patch
// -- is taken from the background; for each query position in the figure we form (t_q, s_q) from
// what is known (the target map everywhere, texture where it already exists) and paste the texture
// of the best pair under
//     alpha * D(s, s_q) + (1 - alpha) * D(t, t_q),   alpha = 1 if t_q is empty, 0.7 otherwise,
// D the mean squared difference over the pixels that count (all of s, the known pixels of t).
//
// Order (what makes it work): a bucket queue always takes the query window with the most known
// pixels. Phase 1, the scaffold, only takes windows centred on the boundaries of the target map
// (including the figure's outer outline, whose windows see the real background around it: that is
// how the outline is matched to its surroundings). Phase 2 fills the interiors in the same order.
// Overlaps are joined along min-cut seams (Kwatra et al. 2003) computed with detail::MaxFlow, and a
// coherence candidate (continue a neighbour's source, Ashikhmin 2001) is taken when it is nearly as
// good as the database match, so whole structures are copied at their own scale.
//
// Every output pixel of the region records its provenance: the index y*width+x of the background
// pixel it was copied from. The composite copies the original background bytes, so the figure
// wears nothing but background pixels.
#ifndef CAMO_SYNTHESIS_HPP
#define CAMO_SYNTHESIS_HPP

// #include "image.hpp" (amalgamated)
// #include "detail/hideability.hpp" (amalgamated)
// camo - hideability: how well the background can hide a figure of a given size at each place.
// SPDX-License-Identifier: MIT
//
// A figure is hidden by the background's texture at the scale of the figure's own details: on a
// smooth background (sky, water, bokeh) whatever the synthesis does, the figure's layout or the
// patches' joins show. For a figure whose box is bw x bh pixels the feature scale is
//     s = max(1, min(bw, bh) * feature_fraction)  pixels (default 1/16 of the shorter side),
// the band-pass of L* around it is D = G_{s/2} * L - G_s * L (G_sigma: a Gaussian of standard
// deviation sigma, approximated by three box filters, borders clamped), and the texture energy
// at a place p is the RMS of D over the bw x bh box centred on p:
//     E(p) = sqrt(mean over the box of D^2)  (L* units),
//     hideability(p) = E(p) / (E(p) + jnd)   in [0, 1)   (jnd: one just-noticeable difference).
// 0.5 = one JND of texture at the figure's scale. Below HideabilityOptions::min_hideability
// (0.5) a place cannot hide the figure: the global placement search skips such places when it
// can, and the pipeline's report warns.
#ifndef CAMO_DETAIL_HIDEABILITY_HPP
#define CAMO_DETAIL_HIDEABILITY_HPP

// #include "../error.hpp" (amalgamated)
// #include "../hooks.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct HideabilityOptions {
    double feature_fraction = 1.0 / 16.0;  ///< feature scale as a share of the box's shorter side, in (0, 1]
    double jnd = 2.3;                      ///< L* of texture that counts as one JND, > 0
    double min_hideability = 0.4;          ///< below this a place cannot hide the figure, in [0, 1]
};

/// Checks every rule of HideabilityOptions (returns the error, never raises), naming the fields
/// "prefix.field" for a non-empty prefix.
inline Status check(const HideabilityOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (!std::isfinite(o.feature_fraction) || !(o.feature_fraction > 0) || o.feature_fraction > 1)
        return detail::error(Errc::invalid_argument, p, "feature_fraction = ", detail::num(o.feature_fraction),
                             " is not allowed: must be in (0, 1]");
    if (!std::isfinite(o.jnd) || !(o.jnd > 0) || o.jnd > 100)
        return detail::error(Errc::invalid_argument, p, "jnd = ", detail::num(o.jnd),
                             " is not allowed: must be in (0, 100]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_hideability").c_str(), o.min_hideability, 0.0, 1.0));
    return Status();
}

namespace detail {

/// The part of `a` inside `b` (empty if none).
inline Rect clip_rect(const Rect& a, const Rect& b) {
    const int x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    const int x1 = std::min(a.right(), b.right()), y1 = std::min(a.bottom(), b.bottom());
    return x1 > x0 && y1 > y0 ? Rect{x0, y0, x1 - x0, y1 - y0} : Rect{};
}

/// One box filter of odd width 2r+1 along rows (horizontal) or columns, borders clamped, in place.
inline void box_pass(std::vector<double>& v, int w, int h, int r, bool horizontal) {
    if (r <= 0) return;
    const int n = horizontal ? w : h, lines = horizontal ? h : w;
    const std::size_t step = horizontal ? 1 : std::size_t(w);
    std::vector<double> line(static_cast<std::size_t>(n)), pre(static_cast<std::size_t>(n) + 1);
    for (int l = 0; l < lines; ++l) {
        const std::size_t base = horizontal ? std::size_t(l) * std::size_t(w) : std::size_t(l);
        for (int i = 0; i < n; ++i) line[std::size_t(i)] = v[base + std::size_t(i) * step];
        pre[0] = 0;
        for (int i = 0; i < n; ++i) pre[std::size_t(i) + 1] = pre[std::size_t(i)] + line[std::size_t(i)];
        for (int i = 0; i < n; ++i) {
            // clamped border: the samples past an edge repeat the edge value
            const int a = i - r, b = i + r;
            double s = pre[std::size_t(std::min(b, n - 1)) + 1] - pre[std::size_t(std::max(a, 0))];
            if (a < 0) s += double(-a) * line[0];
            if (b > n - 1) s += double(b - (n - 1)) * line[std::size_t(n - 1)];
            v[base + std::size_t(i) * step] = s / double(2 * r + 1);
        }
    }
}

/// A Gaussian of standard deviation sigma approximated by three box filters per axis (their
/// variances sum to about sigma^2).
inline void gaussian3(std::vector<double>& v, int w, int h, double sigma) {
    // three boxes of width 2r+1: variance 3 ((2r+1)^2 - 1) / 12 = r (r + 1)
    const int r = std::max(0, static_cast<int>(std::lround((std::sqrt(1.0 + 4.0 * sigma * sigma) - 1.0) / 2.0)));
    for (int k = 0; k < 3; ++k) {
        box_pass(v, w, h, r, true);
        box_pass(v, w, h, r, false);
    }
}

/// The feature scale s of a bw x bh figure box.
inline double hideability_scale(int bw, int bh, const HideabilityOptions& o) {
    return std::max(1.0, double(std::min(bw, bh)) * o.feature_fraction);
}

/// The squared band-pass D^2 of L over the w x h grid of `L` (row-major).
inline std::vector<double> band_energy(std::vector<double> L, int w, int h, double s) {
    std::vector<double> fine = L;
    gaussian3(fine, w, h, 0.5 * s);
    gaussian3(L, w, h, s);
    for (std::size_t i = 0; i < L.size(); ++i) {
        const double d = fine[i] - L[i];
        L[i] = d * d;
    }
    return L;
}

/// The hideability map (see the file comment) of an L* image for a bw x bh figure box; through
/// ctx.limits for its size. Never raises.
inline Expected<Image<float>> hideability_map_impl(const ConstImageView<float>& L, int bw, int bh,
                                                   const HideabilityOptions& o, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_view("L", L, 1u << 1));
    CAMO_DETAIL_CHECK(check_dims("L", L.width(), L.height(), 1, sizeof(double) * 4, ctx.limits));
    CAMO_DETAIL_CHECK(check(o, "options"));
    if (bw < 1 || bh < 1)
        return error(Errc::invalid_argument, "figure box ", bw, "x", bh, " is not allowed: must be at least 1x1");
    const int w = L.width(), h = L.height();
    std::vector<double> v(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float p = L.at(x, y);
            if (!std::isfinite(p))
                return error(Errc::invalid_argument, "L at (", x, ", ", y, ") = ", num(p),
                             " is not allowed: must be finite");
            v[std::size_t(y) * std::size_t(w) + std::size_t(x)] = p;
        }
    std::vector<double> e = band_energy(std::move(v), w, h, hideability_scale(bw, bh, o));
    // the mean over the figure's box centred on each place (clamped borders: near an edge the
    // box repeats the edge's texture)
    box_pass(e, w, h, bw / 2, true);
    box_pass(e, w, h, bh / 2, false);
    CAMO_DETAIL_ASSIGN(Image<float> out, create_image<float>(w, h, 1, 0.0f, ctx.limits));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double E = std::sqrt(std::max(0.0, e[std::size_t(y) * std::size_t(w) + std::size_t(x)]));
            out.at(x, y) = static_cast<float>(E / (E + o.jnd));
        }
    return out;
}

/// The hideability of the place whose figure box is `box` (the mean of D^2 over exactly that
/// box, the band-pass computed on the box and a margin of 3 s around it). Never raises.
inline Expected<double> hideability_at_impl(const ConstImageView<float>& L, const Rect& box,
                                            const HideabilityOptions& o) {
    CAMO_DETAIL_CHECK(check_view("L", L, 1u << 1));
    CAMO_DETAIL_CHECK(check(o, "options"));
    const Rect b = clip_rect(box, Rect{0, 0, L.width(), L.height()});
    if (b.empty())
        return error(Errc::invalid_argument, "box (", box.x, ", ", box.y, ", ", box.w, "x", box.h,
                     ") is not allowed: it must overlap the ", L.width(), "x", L.height(), " image");
    const double s = hideability_scale(box.w, box.h, o);
    const int m = static_cast<int>(std::ceil(3.0 * s)) + 2;
    const Rect c = clip_rect(Rect{b.x - m, b.y - m, b.w + 2 * m, b.h + 2 * m}, Rect{0, 0, L.width(), L.height()});
    std::vector<double> v(std::size_t(c.w) * std::size_t(c.h));
    for (int y = 0; y < c.h; ++y)
        for (int x = 0; x < c.w; ++x) {
            const float p = L.at(c.x + x, c.y + y);
            v[std::size_t(y) * std::size_t(c.w) + std::size_t(x)] = std::isfinite(p) ? double(p) : 0.0;
        }
    const std::vector<double> e = band_energy(std::move(v), c.w, c.h, s);
    double sum = 0;
    for (int y = b.y - c.y; y < b.bottom() - c.y; ++y)
        for (int x = b.x - c.x; x < b.right() - c.x; ++x) sum += e[std::size_t(y) * std::size_t(c.w) + std::size_t(x)];
    const double E = std::sqrt(sum / double(b.w) / double(b.h));
    return E / (E + o.jnd);
}

}  // namespace detail

/// The hideability map of a background's L* for a figure whose box is bw x bh pixels: in [0, 1),
/// 0.5 = one JND of texture at the figure's feature scale (see detail/hideability.hpp).
inline Expected<Image<float>> hideability_map(const ConstImageView<float>& L, int bw, int bh,
                                              const HideabilityOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::hideability_map_impl(L, bw, bh, options, ctx));
}

/// The hideability of one place: the figure's box `box` (image coordinates) on the L* image.
inline Expected<double> hideability_at(const ConstImageView<float>& L, const Rect& box,
                                       const HideabilityOptions& options = {}) {
    return detail::raise(detail::hideability_at_impl(L, box, options));
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_HIDEABILITY_HPP
// #include "detail/maxflow.hpp" (amalgamated)
// #include "detail/patch_index.hpp" (amalgamated)
// camo - nearest-neighbour search over row vectors with per-dimension weights.
// SPDX-License-Identifier: MIT
//
// The synthesis stage looks up, for a query patch vector q and weights w (0 for the unknown
// texture pixels of the query), the database row x minimising
//     dist(x) = sum_d w_d (x_d - q_d)^2  (+ an optional per-row bias).
// Two modes:
//  * exact: brute force over all rows. Each distance is accumulated 8 dimensions at a time (the
//    8-wide chunks with a nonzero weight only, those with the largest weight * variance first)
//    and abandoned as soon as the partial sum exceeds the best so far (all terms are >= 0 and
//    float addition is monotone, so this never changes the result).
//  * accelerated (paper section 4): the rows are reduced by PCA (the components holding
//    `pca_energy` of the variance, at least `min_components`), clustered by k-means on the
//    reduced vectors, and stored cluster by cluster with each cluster's mean and bounding box.
//    A query ranks the clusters by  lb + mean_distance / 8, where lb, the weighted distance from
//    q to the cluster's bounding box, is a lower bound for every row of the cluster and respects
//    the weights exactly (PCA coordinates would not); the mean distance breaks the ties of lb
//    (q inside many boxes when few dimensions are weighted). It then searches, in that order,
//    up to `probe_clusters` clusters exactly (with early exit), skipping a cluster whose lb cannot
//    beat the best row found so far. The answer is exact whenever the nearest row lies in a
//    searched cluster, and otherwise a near one.
//    The clustering is two-level for speed (see SearchIndexOptions::two_level).
// Results are deterministic (the same bits with GCC and Clang at any -O level; note that
// -march flags allowing FMA contraction change float results everywhere unless
// -ffp-contract=off): ties go to the lower original row index in both modes.
#ifndef CAMO_DETAIL_PATCH_INDEX_HPP
#define CAMO_DETAIL_PATCH_INDEX_HPP

// #include "../error.hpp" (amalgamated)
// #include "kmeans.hpp" (amalgamated)
// camo - k-means clustering: k-means++ seeding and Lloyd iterations with Hamerly's bounds.
// SPDX-License-Identifier: MIT
//
// Used by the search index of the synthesis stage (paper section 4: the PCA coefficients of the
// patch database are clustered into about 1000 clusters). Everything is deterministic for a
// fixed seed: draws come from detail::Rng, sums run in a fixed order, ties go to the lower index.
//
// Speed. Seeding: a new seed c can take a row only if |c - c_a| < 2 |row - c_a| (c_a its
// current seed), an O(1) test per row before any distance; D^2 sampling walks sums of 64-row
// blocks. Lloyd iterations (Hamerly 2010, plus sorted neighbour lists in the spirit of Elkan's
// and Newling & Fleuret's "exponion" bounds): every row keeps a lower bound on the distance to
// its second-nearest centroid; a row whose distance to its own centroid is below that bound, or
// below half the distance from its centroid to the nearest other one, stays without any other
// comparison. Otherwise only the centroids near its own are tried, nearest first, stopping as
// soon as the triangle inequality rules out the rest (when that list is long, all centroids are
// compared 8 at a time from a transposed table). Every skip is a proof (with a relative margin
// of 1e-5 against float rounding), so the result is that of plain Lloyd iterations (up to the
// float rounding of near ties).
#ifndef CAMO_DETAIL_KMEANS_HPP
#define CAMO_DETAIL_KMEANS_HPP

// #include "../error.hpp" (amalgamated)
// #include "parallel.hpp" (amalgamated)
// #include "progress.hpp" (amalgamated)
// #include "random.hpp" (amalgamated)
// camo - the library's own seeded random generator (same stream on every platform).
// SPDX-License-Identifier: MIT
//
// std::uniform_int_distribution and friends differ between standard libraries, so the library
// never uses them: every random choice goes through Rng, whose draws are defined here bit for bit
// (xoshiro256** seeded by splitmix64, Lemire's unbiased bounded integers, 53-bit doubles).
#ifndef CAMO_DETAIL_RANDOM_HPP
#define CAMO_DETAIL_RANDOM_HPP

// #include "../config.hpp" (amalgamated)

#include <cmath>
#include <cstdint>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

class Rng {
public:
    explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

    void reseed(std::uint64_t seed) {
        std::uint64_t x = seed;
        for (auto& w : s_) w = splitmix64(x);
    }

    /// A child generator for an independent sub-task (stream `k`), deterministic in (state, k).
    Rng fork(std::uint64_t k) const {
        Rng r(0);
        std::uint64_t x = s_[0] ^ (s_[3] * 0x9E3779B97F4A7C15ull) ^ (k * 0xD1B54A32D192ED03ull);
        for (auto& w : r.s_) w = splitmix64(x);
        return r;
    }

    /// Next 64 random bits.
    std::uint64_t next() {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    /// Uniform integer in [0, n), unbiased; n == 0 gives 0.
    std::uint64_t below(std::uint64_t n) {
        if (n == 0) return 0;
        // Lemire's nearly-divisionless method with a 128-bit product built from 64-bit halves.
        std::uint64_t x = next();
        std::uint64_t hi, lo;
        mul128(x, n, hi, lo);
        if (lo < n) {
            const std::uint64_t threshold = (0 - n) % n;
            while (lo < threshold) {
                x = next();
                mul128(x, n, hi, lo);
            }
        }
        return hi;
    }

    /// Uniform integer in [lo, hi] (inclusive); requires lo <= hi.
    std::int64_t between(std::int64_t lo, std::int64_t hi) {
        const std::uint64_t span = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
        if (span == ~std::uint64_t(0)) return static_cast<std::int64_t>(next());
        return static_cast<std::int64_t>(static_cast<std::uint64_t>(lo) + below(span + 1));
    }

    /// Uniform double in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }

    /// Uniform double in [a, b).
    double uniform(double a, double b) { return a + (b - a) * uniform(); }

    /// Standard normal draw (Box-Muller). Uses libm, so use it for test data, not for decisions
    /// that must be bit-identical across platforms.
    double normal() {
        double u1 = uniform();
        while (u1 <= 0.0) u1 = uniform();
        const double u2 = uniform();
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }

private:
    static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    static std::uint64_t splitmix64(std::uint64_t& x) {
        std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    static void mul128(std::uint64_t a, std::uint64_t b, std::uint64_t& hi, std::uint64_t& lo) {
        const std::uint64_t a0 = a & 0xFFFFFFFFu, a1 = a >> 32, b0 = b & 0xFFFFFFFFu, b1 = b >> 32;
        const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
        const std::uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
        lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
        hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    }
    std::uint64_t s_[4];
};

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_RANDOM_HPP

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

struct KMeansOptions {
    int k = 1000;             ///< clusters requested (>= 1); see KMeans::k for the number made
    int max_iterations = 20;  ///< Lloyd iterations after the seeding (>= 0)
    std::uint64_t seed = 1;   ///< seed of the k-means++ draws
    double tolerance = 1e-4;  ///< stop when an iteration lowers the objective by less than this fraction
    /// Greedy k-means++ (Arthur and Vassilvitskii 2007, section 6; OpenCV draws 3, scikit-learn
    /// 2 + ln k): each new seed is the best of this many D^2 draws, the one that lowers the
    /// seeding's objective most (ties to the earliest draw). 1 = plain k-means++, the pipeline's
    /// choice (its bytes). On 24000 clustered rows of 16, k = 1000: 3 draws give a 7% lower
    /// seeding objective and 0.6% lower after 10 iterations, for 2.1x the time.
    int seed_candidates = 1;
    // The Context (kmeans()'s last argument): its progress is called once per iteration with
    // stage "kmeans"; its parallel hook runs the row loops (seeding, assignment, own distances),
    // the mean update and the centroid neighbour lists, with the same bytes with or without it.
};

/// Checks the rules of KMeansOptions: k >= 1, max_iterations >= 0, a finite tolerance >= 0,
/// seed_candidates in [1, 64].
/// Returns the first violation (never raises); a nonempty prefix p names the fields "p.field".
inline Status check(const KMeansOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.k < 1) return detail::error(Errc::invalid_argument, p, "k = ", o.k, " is not allowed: must be at least 1");
    if (o.max_iterations < 0)
        return detail::error(Errc::invalid_argument, p, "max_iterations = ", o.max_iterations,
                             " is not allowed: must be 0 or more");
    if (!std::isfinite(o.tolerance) || o.tolerance < 0)
        return detail::error(Errc::invalid_argument, p, "tolerance = ", o.tolerance,
                             " is not allowed: must be a finite number >= 0");
    if (o.seed_candidates < 1 || o.seed_candidates > 64)
        return detail::error(Errc::invalid_argument, p, "seed_candidates = ", o.seed_candidates,
                             " is not allowed: must be in [1, 64]");
    return Status();
}

/// The result. The number of clusters `k` is min(options.k, number of distinct rows): the
/// k-means++ seeding stops when every row coincides with a seed. assignment[i] is the cluster
/// of row i, computed against `centroids` (each row goes to its nearest centroid, the lower index on
/// a tie). A cluster can be empty only when it was left so by the last assignment step; an empty
/// cluster found before an iteration is moved onto the row farthest from its centroid.
struct KMeans {
    int k = 0, dim = 0;
    std::vector<float> centroids;           ///< k x dim, row-major
    std::vector<int> assignment;            ///< one cluster per row
    std::vector<double> objective_history;  ///< sum of squared distances: [0] after seeding, [t] after iteration t
    int iterations = 0;                     ///< Lloyd iterations run
};

/// Rows per parallel chunk (a multiple of the seeding's 64-row blocks) and centroids per chunk;
/// fixed, so chunk boundaries depend on the problem size only.
inline constexpr std::size_t km_row_grain = 1024;
inline constexpr std::size_t km_cluster_grain = 32;
/// A seeding step goes through the hook only when it is worth a hook call: rows + (distances
/// computed by the previous step) * dim / 4 at least this much (about 0.2 ms of work).
inline constexpr std::size_t km_min_parallel_work = std::size_t(1) << 16;

/// Squared Euclidean distance, summed in float over 4 interleaved lanes (lane l takes the
/// dimensions l, l+4, ...; then (l0 + l1) + (l2 + l3)): a fixed order on every platform.
inline float km_sqdist(const float* a, const float* b, std::size_t n) {
    float acc[4] = {0, 0, 0, 0};
    std::size_t j = 0;
    for (; j + 4 <= n; j += 4)
        for (std::size_t l = 0; l < 4; ++l) {
            const float t = a[j + l] - b[j + l];
            acc[l] += t * t;
        }
    for (std::size_t l = 0; j + l < n; ++l) {
        const float t = a[j + l] - b[j + l];
        acc[l] += t * t;
    }
    return (acc[0] + acc[1]) + (acc[2] + acc[3]);
}

/// Centroids stored for 8-at-a-time distance evaluation: block g holds centroids 8g..8g+7 as
/// dim x 8 floats (lane l = centroid 8g+l); lanes past k are zero and ignored.
struct CentroidBlocks {
    std::size_t k = 0, dim = 0, blocks = 0;
    std::vector<float> v;
    void build(const float* c, std::size_t k_, std::size_t dim_) {
        k = k_;
        dim = dim_;
        blocks = (k + 7) / 8;
        v.assign(blocks * dim * 8, 0.0f);
        for (std::size_t i = 0; i < k; ++i)
            for (std::size_t d = 0; d < dim; ++d) v[(i / 8) * dim * 8 + d * 8 + (i % 8)] = c[i * dim + d];
    }
    /// out[i] = squared distance from x to centroid i, for all i < k (out has room for
    /// blocks*8); each value is summed in dimension order (not the order of km_sqdist).
    void all_distances(const float* x, float* out) const {
        for (std::size_t g = 0; g < blocks; ++g) {
            const float* b = v.data() + g * dim * 8;
            float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
            for (std::size_t d = 0; d < dim; ++d) {
                const float xd = x[d];
                for (int l = 0; l < 8; ++l) {
                    const float t = xd - b[d * 8 + std::size_t(l)];
                    acc[l] += t * t;
                }
            }
            for (int l = 0; l < 8; ++l) out[g * 8 + std::size_t(l)] = acc[l];
        }
    }
};

/// For every centroid a: the other centroids c with |c - a| < radius[a], sorted by that
/// distance (then index), as (distance, index) pairs in list[start[a] .. start[a+1]); and
/// half[a] = half the distance to the nearest other centroid (Hamerly's s). Built in chunks of
/// centroids (through the hook when one is set), concatenated in chunk order.
struct NeighbourLists {
    std::vector<std::size_t> start;
    std::vector<std::pair<double, int>> list;
    std::vector<double> half;
    Status build(const std::vector<float>& c, std::size_t k, std::size_t dim, const CentroidBlocks& cb,
                 const std::vector<double>& radius, const ParallelFor& hook) {
        half.assign(k, std::numeric_limits<double>::infinity());
        std::vector<std::size_t> len(k, 0);
        std::vector<std::vector<std::pair<double, int>>> part(Chunks(k, km_cluster_grain).count());
        Status s = parallel_chunks(hook, k, km_cluster_grain, [&](std::size_t ci, std::size_t a0, std::size_t a1) {
            std::vector<float> scratch(cb.blocks * 8);
            std::vector<std::pair<double, int>>& out = part[ci];
            for (std::size_t a = a0; a < a1; ++a) {
                cb.all_distances(&c[a * dim], scratch.data());
                float best = std::numeric_limits<float>::infinity();
                const double r2 = radius[a] * radius[a];
                const std::size_t first = out.size();
                for (std::size_t j = 0; j < k; ++j) {
                    if (j == a) continue;
                    const float d = scratch[j];
                    if (d < best) best = d;
                    if (double(d) < r2) out.emplace_back(std::sqrt(double(d)), int(j));
                }
                std::sort(out.begin() + std::ptrdiff_t(first), out.end());
                len[a] = out.size() - first;
                half[a] = 0.5 * std::sqrt(double(best));
            }
        });
        if (!s.ok()) return s;
        start.assign(k + 1, 0);
        for (std::size_t a = 0; a < k; ++a) start[a + 1] = start[a] + len[a];
        list.clear();
        list.reserve(start[k]);
        for (const auto& p : part) list.insert(list.end(), p.begin(), p.end());
        return Status();
    }
};

/// The engine of kmeans() over checked arguments (it returns its errors, never raises): the
/// k-means++ seeding (seed_first, draw_seed_row, add_seed), then the Lloyd iterations with
/// Hamerly's bounds (update_means, fill_empty_clusters, move_bounds, build_neighbour_lists,
/// reassign), each a member over the shared state.
class KMeansSolver {
public:
    KMeansSolver(const float* data_in, std::size_t rows, int dim_in, const KMeansOptions& opt_in, const Context& ctx)
        : data(data_in), n(rows), dim(dim_in), D(std::size_t(dim_in)), opt(opt_in), hook(ctx.parallel),
          progress(&ctx.progress), kmax(std::min(std::size_t(opt_in.k), rows)), rng(opt_in.seed),
          nblocks((rows + B - 1) / B) {}

    Expected<KMeans> run() {
        CAMO_DETAIL_CHECK(progress.report("kmeans", 0.0));
        CAMO_DETAIL_CHECK(seed());
        CAMO_DETAIL_CHECK(progress.report("kmeans", 0.0));
        res.k = int(K);
        res.dim = dim;
        res.objective_history.push_back(objective());
        CAMO_DETAIL_CHECK(iterate());
        res.centroids = std::move(cent);
        res.assignment = std::move(assign);
        return std::move(res);
    }

private:
    static constexpr std::size_t B = 64;  // rows per block of the D^2 sampling
    const float* data;
    const std::size_t n;
    const int dim;
    const std::size_t D;
    const KMeansOptions& opt;
    const ParallelFor& hook;
    const ParallelFor no_hook;
    Progress progress;
    const std::size_t kmax;
    KMeans res;

    // ---- k-means++ seeding ----
    // mind[i]: squared distance of row i to its nearest seed assign[i]. A new seed c can only
    // take row i if |c - c_a| < 2 |row - c_a| (triangle inequality), which is checked first.
    // D^2 sampling walks the sums of blocks of 64 rows, then the rows of the chosen block; a
    // block sum is recomputed (in row order) only when a row of the block changed.
    Rng rng;
    std::vector<float> cent;
    std::vector<float> mind;
    std::vector<int> assign;
    const std::size_t nblocks;
    std::vector<double> bsum;
    std::vector<char> dirty;
    std::size_t tested = 0;  // rows whose distance to the newest seed was computed
    std::vector<double> cc4;
    std::size_t K = 1;

    // ---- Lloyd iterations ----
    std::vector<double> lower;  // lower bound on the distance to the second-nearest centroid
    std::vector<double> drift, radius;
    NeighbourLists nb;
    std::vector<std::size_t> count, mstart, members, fill;
    std::vector<float> oldc;
    CentroidBlocks blocks;

    const float* X(std::size_t i) const { return data + i * D; }
    void block_sum(std::size_t b) {
        double s = 0;
        for (std::size_t i = b * B, e = std::min(n, b * B + B); i < e; ++i) s += double(mind[i]);
        bsum[b] = s;
    }
    double objective() const {
        double obj = 0;
        for (std::size_t i = 0; i < n; ++i) obj += double(mind[i]);
        return obj;
    }

    /// The first seed, a uniform draw, and every row's distance to it.
    Status seed_first() {
        cent.reserve(kmax * D);
        mind.resize(n);
        assign.assign(n, 0);
        bsum.assign(nblocks, 0.0);
        dirty.assign(nblocks, 0);
        tested = n;
        const std::size_t first = std::size_t(rng.below(n));
        cent.insert(cent.end(), X(first), X(first) + D);
        return parallel_chunks(hook, n, km_row_grain, [&](std::size_t, std::size_t b0, std::size_t b1) {
            for (std::size_t i = b0; i < b1; ++i) mind[i] = km_sqdist(X(i), X(first), D);
            for (std::size_t b = b0 / B; b * B < b1; ++b) block_sum(b);
        });
    }
    /// D^2 sampling of the next seed row; false when every row coincides with a seed.
    bool draw_seed_row(std::size_t& pick) {
        double total = 0;
        for (double v : bsum) total += v;
        if (!(total > 0)) return false;  // every row coincides with a seed
        const double target = rng.uniform() * total;
        std::size_t blk = nblocks - 1;
        double cum = 0;
        for (std::size_t b = 0; b < nblocks; ++b) {
            if (cum + bsum[b] > target) {
                blk = b;
                break;
            }
            cum += bsum[b];
        }
        pick = n;
        for (std::size_t i = blk * B, e = std::min(n, blk * B + B); i < e; ++i) {
            if (!(mind[i] > 0)) continue;
            pick = i;  // the crossing row, or the last positive one after rounding
            cum += double(mind[i]);
            if (cum > target) break;
        }
        if (pick == n)  // rounding left no weight in the block: the last row with weight
            for (std::size_t i = n; i-- > 0;)
                if (mind[i] > 0) {
                    pick = i;
                    break;
                }
        return true;
    }
    /// Adds row `pick` as seed K: the rows it is nearer to move to it (tested rows only).
    Status add_seed(std::size_t pick) {
        const float* c = X(pick);
        cc4.resize(K);
        // (the margin keeps the proof safe from rounding)
        for (std::size_t j = 0; j < K; ++j) cc4[j] = 0.25 * double(km_sqdist(c, &cent[j * D], D)) * (1.0 - 1e-5);
        cent.insert(cent.end(), c, c + D);
        // Through the hook only when the step is large enough to pay for a hook call (every row
        // and block is updated alike either way).
        const ParallelFor& seed_hook = n + tested * D / 4 >= km_min_parallel_work ? hook : no_hook;
        tested = 0;
        return parallel_reduce(
            seed_hook, n, km_row_grain, tested,
            [&](std::size_t, std::size_t b0, std::size_t b1) {
                std::size_t t = 0;
                for (std::size_t i = b0; i < b1; ++i) {
                    if (!(cc4[std::size_t(assign[i])] < double(mind[i]))) continue;
                    ++t;
                    const float d = km_sqdist(X(i), c, D);
                    if (d < mind[i]) {
                        mind[i] = d;
                        assign[i] = int(K);
                        dirty[i / B] = 1;
                    }
                }
                for (std::size_t b = b0 / B; b * B < b1; ++b)
                    if (dirty[b]) {
                        block_sum(b);
                        dirty[b] = 0;
                    }
                return t;
            },
            [](std::size_t a, std::size_t v) { return a + v; });
    }
    /// How much row `pick` as the next seed would lower the seeding's objective: the sum over
    /// rows of how much nearer it is than their seed (the same test as add_seed's first).
    Status seed_gain(std::size_t pick, double& gain) {
        const float* c = X(pick);
        cc4.resize(K);
        for (std::size_t j = 0; j < K; ++j) cc4[j] = 0.25 * double(km_sqdist(c, &cent[j * D], D)) * (1.0 - 1e-5);
        const ParallelFor& gain_hook = n + tested * D / 4 >= km_min_parallel_work ? hook : no_hook;
        gain = 0;
        return parallel_reduce(
            gain_hook, n, km_row_grain, gain,
            [&](std::size_t, std::size_t b0, std::size_t b1) {
                double g = 0;
                for (std::size_t i = b0; i < b1; ++i) {
                    if (!(cc4[std::size_t(assign[i])] < double(mind[i]))) continue;
                    const float d = km_sqdist(X(i), c, D);
                    if (d < mind[i]) g += double(mind[i]) - double(d);
                }
                return g;
            },
            [](double a, double v) { return a + v; });
    }
    /// The next seed: one D^2 draw, or the best of opt.seed_candidates (greedy k-means++; ties to
    /// the earliest draw). False when every row coincides with a seed.
    Status next_seed(std::size_t& pick, bool& found) {
        found = draw_seed_row(pick);
        if (!found || opt.seed_candidates <= 1) return Status();
        double best = -1;
        std::size_t chosen = pick;
        for (int t = 0; t < opt.seed_candidates; ++t) {
            std::size_t cand = pick;
            if (t > 0 && !draw_seed_row(cand)) break;
            double g = 0;
            CAMO_DETAIL_CHECK(seed_gain(cand, g));
            if (g > best) {
                best = g;
                chosen = cand;
            }
        }
        pick = chosen;
        return Status();
    }
    Status seed() {
        // Row chunks are whole blocks (km_row_grain is a multiple of B), so a chunk owns its blocks.
        static_assert(km_row_grain % 64 == 0, "row chunks must be whole blocks");
        CAMO_DETAIL_CHECK(seed_first());
        while (K < kmax) {
            std::size_t pick = n;
            bool found = false;
            CAMO_DETAIL_CHECK(next_seed(pick, found));
            if (!found) break;
            CAMO_DETAIL_CHECK(add_seed(pick));
            ++K;
        }
        return Status();
    }

    // ---- Lloyd iterations with Hamerly's bounds ----
    Status own_distances() {
        return parallel_chunks(hook, n, km_row_grain, [&](std::size_t, std::size_t b0, std::size_t b1) {
            for (std::size_t i = b0; i < b1; ++i) mind[i] = km_sqdist(X(i), &cent[std::size_t(assign[i]) * D], D);
        });
    }
    // mean update: the members of each cluster in row order (a counting sort), then each
    // cluster's sums in that order, so every sum is formed as by one pass over the rows
    Status update_means() {
        std::fill(count.begin(), count.end(), std::size_t(0));
        for (std::size_t i = 0; i < n; ++i) ++count[std::size_t(assign[i])];
        for (std::size_t j = 0; j < K; ++j) mstart[j + 1] = mstart[j] + count[j];
        std::copy(mstart.begin(), mstart.end() - 1, fill.begin());
        for (std::size_t i = 0; i < n; ++i) members[fill[std::size_t(assign[i])]++] = i;
        oldc = cent;
        return parallel_chunks(hook, K, km_cluster_grain, [&](std::size_t, std::size_t j0, std::size_t j1) {
            std::vector<double> sum(D);
            for (std::size_t j = j0; j < j1; ++j) {
                if (count[j] == 0) continue;
                std::fill(sum.begin(), sum.end(), 0.0);
                for (std::size_t m = mstart[j]; m < mstart[j + 1]; ++m) {
                    const float* x = X(members[m]);
                    for (std::size_t d = 0; d < D; ++d) sum[d] += double(x[d]);
                }
                const double cnt = double(count[j]);
                for (std::size_t d = 0; d < D; ++d) cent[j * D + d] = static_cast<float>(sum[d] / cnt);
            }
        });
    }
    // own distances after the update; empty clusters take the farthest rows
    Status fill_empty_clusters(bool& relocated) {
        relocated = false;
        CAMO_DETAIL_CHECK(own_distances());
        for (std::size_t j = 0; j < K; ++j) {
            if (count[j] != 0) continue;
            std::size_t far = 0;
            for (std::size_t i = 1; i < n; ++i)
                if (mind[i] > mind[far]) far = i;
            if (!(mind[far] > 0)) break;  // cannot happen while K <= distinct rows
            std::copy(X(far), X(far) + D, &cent[j * D]);
            // the moved centroid has no members yet: the objective of the assignment is unchanged;
            // mark the rows it now covers so the next empty cluster picks a different row
            for (std::size_t i = 0; i < n; ++i) {
                const float d = km_sqdist(X(i), &cent[j * D], D);
                if (d < mind[i]) mind[i] = d;
            }
            relocated = true;
        }
        if (relocated) CAMO_DETAIL_CHECK(own_distances());
        return Status();
    }
    // bounds follow the centroid motion
    void move_bounds(bool relocated) {
        double max1 = 0, max2 = 0;
        std::size_t arg1 = 0;
        for (std::size_t j = 0; j < K; ++j) {
            drift[j] = std::sqrt(double(km_sqdist(&cent[j * D], &oldc[j * D], D)));
            if (drift[j] > max1) {
                max2 = max1;
                max1 = drift[j];
                arg1 = j;
            } else if (drift[j] > max2) {
                max2 = drift[j];
            }
        }
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t a = std::size_t(assign[i]);
            lower[i] -= (a == arg1 ? max2 : max1);
            if (relocated) lower[i] = 0;
        }
    }
    // neighbour lists: a row of cluster a can only be nearer to a centroid c with
    // |c - a| < 2 |row - a|, so radius 2 * (largest member distance) covers every member
    Status build_neighbour_lists() {
        std::fill(radius.begin(), radius.end(), 0.0);
        for (std::size_t i = 0; i < n; ++i) {
            double& r = radius[std::size_t(assign[i])];
            r = std::max(r, 2.0 * std::sqrt(double(mind[i])) * (1.0 + 1e-5) + 1e-30);
        }
        blocks.build(cent.data(), K, D);
        return nb.build(cent, K, D, blocks, radius, hook);
    }
    /// Row i's nearest centroid (assign, mind) and its new lower bound; true if it changed.
    bool reassign_row(std::size_t i, std::vector<float>& scratch) {
        const std::size_t a = std::size_t(assign[i]);
        const double u = std::sqrt(double(mind[i]));
        const double m = std::max(nb.half[a], lower[i]);
        // the relative margins keep the proofs safe from the float rounding of the distances
        if (u < m * (1.0 - 1e-5)) return false;
        float b1 = mind[i];
        std::size_t arg = a;
        float b2 = std::numeric_limits<float>::infinity();  // squared distance to the second nearest
        bool complete = false;
        const float* x = X(i);
        if (4 * (nb.start[a + 1] - nb.start[a]) >= K) {
            // a long list: comparing with all centroids, 8 at a time, is faster
            blocks.all_distances(x, scratch.data());
            b1 = std::numeric_limits<float>::infinity();
            for (std::size_t c = 0; c < K; ++c) {
                const float d = scratch[c];
                if (d < b1) {
                    b2 = b1;
                    b1 = d;
                    arg = c;
                } else if (d < b2) {
                    b2 = d;
                }
            }
            assign[i] = int(arg);
            mind[i] = b1;
            lower[i] = K > 1 ? std::sqrt(double(b2)) : std::numeric_limits<double>::infinity();
            return arg != a;
        }
        for (std::size_t e = nb.start[a];; ++e) {
            if (e == nb.start[a + 1]) {
                complete = true;
                break;
            }
            // no later centroid can be nearer than the second nearest so far once
            // |c - a| - u >= sqrt(b2) (a margin keeps it safe from rounding)
            const double gap = (nb.list[e].first - u) * (1.0 - 1e-5);
            if (gap > 0 && gap * gap >= double(b2)) break;
            const std::size_t c = std::size_t(nb.list[e].second);
            const float d = km_sqdist(x, &cent[c * D], D);
            if (d < b1 || (d == b1 && c < arg)) {
                b2 = b1;
                b1 = d;
                arg = c;
            } else if (d < b2) {
                b2 = d;
            }
        }
        double second = std::sqrt(double(b2));
        // centroids outside the list are at least radius - u away
        if (complete) second = std::min(second, (radius[a] - u) * (1.0 - 1e-5));
        assign[i] = int(arg);
        mind[i] = b1;
        lower[i] = K > 1 ? second : std::numeric_limits<double>::infinity();
        return arg != a;
    }
    // assignment: rows are independent; the changes are counted per chunk and the objective
    // is summed afterwards in row order
    Status reassign(std::size_t& changed) {
        changed = 0;
        return parallel_reduce(
            hook, n, km_row_grain, changed,
            [&](std::size_t, std::size_t i0, std::size_t i1) {
                std::size_t ch = 0;
                std::vector<float> scratch(blocks.blocks * 8);
                for (std::size_t i = i0; i < i1; ++i)
                    if (reassign_row(i, scratch)) ++ch;
                return ch;
            },
            [](std::size_t acc, std::size_t v) { return acc + v; });
    }
    Status iterate() {
        lower.assign(n, 0.0);
        drift.resize(K);
        radius.resize(K);
        count.resize(K);
        mstart.assign(K + 1, 0);
        members.resize(n);
        fill.resize(K);
        for (int it = 1; it <= opt.max_iterations; ++it) {
            CAMO_DETAIL_CHECK(update_means());
            bool relocated = false;
            CAMO_DETAIL_CHECK(fill_empty_clusters(relocated));
            move_bounds(relocated);
            CAMO_DETAIL_CHECK(build_neighbour_lists());
            std::size_t changed = 0;
            CAMO_DETAIL_CHECK(reassign(changed));
            const double obj = objective();
            const double prev = res.objective_history.back();
            res.objective_history.push_back(obj);
            res.iterations = it;
            CAMO_DETAIL_CHECK(progress.report("kmeans", double(it) / double(opt.max_iterations)));
            if (changed == 0 || prev - obj <= opt.tolerance * prev) break;
        }
        return Status();
    }
};

/// The engine of kmeans(): checks its arguments and returns its error (never raises).
inline Expected<KMeans> kmeans_impl(const float* data, std::size_t rows, int dim, const KMeansOptions& opt,
                                    const Context& ctx) {
    if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
    if (data == nullptr)
        return detail::error(Errc::invalid_argument, "data = null is not allowed: ", rows, " rows were announced");
    if (dim < 1) return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be at least 1");
    if (rows > std::size_t(std::numeric_limits<int>::max()))
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " is too large: at most 2^31-1 rows");
    CAMO_DETAIL_CHECK(check(opt));
    const std::size_t D = std::size_t(dim);
    if (rows > std::numeric_limits<std::size_t>::max() / D / 8)
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
    for (std::size_t i = 0; i < rows * D; ++i)
        if (!std::isfinite(data[i]))
            return detail::error(Errc::invalid_argument, "data[", i, "] = ", data[i],
                                 " is not allowed: every value must be finite");
    return KMeansSolver(data, rows, dim, opt, ctx).run();
}

/// Clusters `rows` row vectors of `dim` floats (row-major) into at most options.k clusters.
/// Seeding is k-means++ (D^2 sampling with detail::Rng); then up to max_iterations Lloyd
/// iterations (mean update, reassignment), stopping early when no row changes cluster or the
/// objective falls by less than `tolerance` of its value. The objective never rises from one
/// entry of objective_history to the next (up to float rounding of the centroids).
/// ctx.progress (optional) is called once per iteration and can cancel; ctx.parallel runs the
/// row loops (the same bytes with or without it).
inline Expected<KMeans> kmeans(const float* data, std::size_t rows, int dim, const KMeansOptions& opt,
                               const Context& ctx = {}) {
    return detail::raise(detail::kmeans_impl(data, rows, dim, opt, ctx));
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_KMEANS_HPP
// #include "parallel.hpp" (amalgamated)
// #include "pca.hpp" (amalgamated)
// camo - principal component analysis and the library's symmetric eigen-solver.
// SPDX-License-Identifier: MIT
//
// The synthesis stage reduces its patch vectors by PCA before clustering them (paper section 4:
// keep the components with the top 80% of the energy). fit_pca computes the covariance in double
// precision and diagonalises it with symmetric_eigen: Householder reduction to tridiagonal form,
// then implicit QR steps with Wilkinson shifts (Golub & Van Loan, section 8.3), all in double.
// Deterministic: no random choices, fixed summation orders, and a fixed sign for every
// eigenvector (its component of largest magnitude, the first one on a tie, is positive).
#ifndef CAMO_DETAIL_PCA_HPP
#define CAMO_DETAIL_PCA_HPP

// #include "../error.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

/// A fitted PCA: x ~ mean + sum_c coeff_c * basis_row_c.
struct Pca {
    int dim = 0;                      ///< input dimension
    int components = 0;               ///< rows of `basis` (kept components), 1 <= components <= dim
    std::vector<float> mean;          ///< dim values
    std::vector<float> basis;         ///< components x dim, row-major, rows orthonormal
    std::vector<double> eigenvalues;  ///< all dim covariance eigenvalues, descending
    double retained_energy = 0;       ///< sum of the kept eigenvalues / sum of all (1 if all are 0)

    /// Coefficients of x (dim values) in the basis: out[c] = basis_c . (x - mean), `components` values.
    /// Each sum runs over j = 0, 1, ... in double; four components are summed side by side (four
    /// independent chains, the same bits as one at a time).
    void project(const float* x, float* out) const {
        const std::size_t d = std::size_t(dim), nc = std::size_t(components);
        double xc_small[64];
        std::vector<double> xc_big;
        double* xc = xc_small;
        if (d > 64) {
            xc_big.resize(d);
            xc = xc_big.data();
        }
        for (std::size_t j = 0; j < d; ++j) xc[j] = double(x[j]) - double(mean[j]);
        std::size_t c = 0;
        for (; c + 4 <= nc; c += 4) {
            const float* b0 = basis.data() + c * d;
            const float *b1 = b0 + d, *b2 = b1 + d, *b3 = b2 + d;
            double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
            for (std::size_t j = 0; j < d; ++j) {
                s0 += double(b0[j]) * xc[j];
                s1 += double(b1[j]) * xc[j];
                s2 += double(b2[j]) * xc[j];
                s3 += double(b3[j]) * xc[j];
            }
            out[c] = static_cast<float>(s0);
            out[c + 1] = static_cast<float>(s1);
            out[c + 2] = static_cast<float>(s2);
            out[c + 3] = static_cast<float>(s3);
        }
        for (; c < nc; ++c) {
            const float* b = basis.data() + c * d;
            double s = 0;
            for (std::size_t j = 0; j < d; ++j) s += double(b[j]) * xc[j];
            out[c] = static_cast<float>(s);
        }
    }
    /// The point of the input space with the given `components` coefficients (dim values out).
    void reconstruct(const float* coeffs, float* out) const {
        const std::size_t d = std::size_t(dim);
        std::vector<double> acc(mean.begin(), mean.end());
        for (int c = 0; c < components; ++c) {
            const float* b = basis.data() + std::size_t(c) * d;
            const double k = coeffs[c];
            for (std::size_t j = 0; j < d; ++j) acc[j] += k * double(b[j]);
        }
        for (std::size_t j = 0; j < d; ++j) out[j] = static_cast<float>(acc[j]);
    }
};

/// Householder reduction of the symmetric n x n matrix `m` (row-major) to tridiagonal form
/// T = Q^T A Q: diagonal `a` (n), off-diagonal `b` (n-1, b[i] couples i and i+1). Q = H_0 H_1 ...
/// H_{n-3} is kept as its reflectors H_k = I - betas[k] v v^T, v in row k of `m` (columns k+1..);
/// the rest of `m` is destroyed. form_q() and apply_q() below use them.
inline void tridiagonal_reduce(std::vector<double>& m, std::size_t n, std::vector<double>& a, std::vector<double>& b,
                               std::vector<double>& betas) {
    a.assign(n, 0.0);
    b.assign(n > 1 ? n - 1 : 0, 0.0);
    betas.assign(n, 0.0);
    std::vector<double> p(n), w(n);
    // Step k reflects x = A[k+1.., k] onto alpha * e_1; v is kept in row k of m (columns k+1..).
    for (std::size_t k = 0; k + 2 < n; ++k) {
        double* x = &m[k * n + k + 1];
        const std::size_t len = n - k - 1;
        double scale = 0;
        for (std::size_t i = 0; i < len; ++i) scale = std::max(scale, std::fabs(x[i]));
        a[k] = m[k * n + k];
        if (scale == 0) {
            b[k] = 0;
            betas[k] = 0;
            continue;
        }
        double ss = 0;
        for (std::size_t i = 0; i < len; ++i) ss += (x[i] / scale) * (x[i] / scale);
        // v is kept divided by s2, the power of two of `scale`: H = I - beta v v^T does not
        // depend on v's length, and unscaled a column of 1e-155 gives a v^T v that underflows
        // to 0, beta = inf and NaN (rank-deficient matrices shrink their columns that fast).
        // Dividing by a power of two is exact: where the unscaled arithmetic did not underflow,
        // the results are the same bit for bit.
        int e = 0;
        (void)std::frexp(scale, &e);
        const double s2 = std::ldexp(1.0, e);
        const double sigma = (scale / s2) * std::sqrt(ss);  // |x| / s2
        for (std::size_t i = 0; i < len; ++i) x[i] /= s2;
        const double alpha = x[0] > 0 ? -sigma : sigma;
        const double vtv = 2.0 * sigma * sigma - 2.0 * x[0] * alpha;
        x[0] -= alpha;  // x is now v / s2
        const double beta = 2.0 / vtv;
        betas[k] = beta;
        b[k] = alpha * s2;
        // p = beta * S v over the trailing block S = m[k+1.., k+1..]
        double vp = 0;
        for (std::size_t i = 0; i < len; ++i) {
            const double* row = &m[(k + 1 + i) * n + k + 1];
            double s = 0;
            for (std::size_t j = 0; j < len; ++j) s += row[j] * x[j];
            p[i] = beta * s;
            vp += x[i] * p[i];
        }
        const double kk = 0.5 * beta * vp;
        for (std::size_t i = 0; i < len; ++i) w[i] = p[i] - kk * x[i];
        // S -= v w^T + w v^T
        for (std::size_t i = 0; i < len; ++i) {
            double* row = &m[(k + 1 + i) * n + k + 1];
            const double vi = x[i], wi = w[i];
            for (std::size_t j = 0; j < len; ++j) row[j] -= vi * w[j] + wi * x[j];
        }
    }
    if (n >= 2) {
        a[n - 2] = m[(n - 2) * n + n - 2];
        a[n - 1] = m[(n - 1) * n + n - 1];
        b[n - 2] = m[(n - 2) * n + n - 1];
    } else {
        a[0] = m[0];
    }
}

/// Q = H_0 H_1 ... H_{n-3} of tridiagonal_reduce() (row-major n x n into `q`), accumulated
/// backwards so every step touches its trailing block only.
inline void form_q(const std::vector<double>& m, std::size_t n, const std::vector<double>& betas,
                   std::vector<double>& q) {
    q.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) q[i * n + i] = 1.0;
    std::vector<double> u(n);
    for (std::size_t kk = n >= 3 ? n - 2 : 0; kk-- > 0;) {
        const double beta = betas[kk];
        if (beta == 0) continue;
        const double* v = &m[kk * n + kk + 1];
        const std::size_t off = kk + 1, len = n - off;
        std::fill(u.begin(), u.begin() + std::ptrdiff_t(len), 0.0);
        for (std::size_t i = 0; i < len; ++i) {
            const double vi = v[i];
            const double* row = &q[(off + i) * n + off];
            for (std::size_t j = 0; j < len; ++j) u[j] += vi * row[j];
        }
        for (std::size_t i = 0; i < len; ++i) {
            const double f = beta * v[i];
            double* row = &q[(off + i) * n + off];
            for (std::size_t j = 0; j < len; ++j) row[j] -= f * u[j];
        }
    }
}

/// y = Q y for the Q of tridiagonal_reduce() (n values): H_{n-3} first, the order form_q()
/// accumulates in, so y = e_j gives column j of form_q()'s Q bit for bit.
inline void apply_q(const std::vector<double>& m, std::size_t n, const std::vector<double>& betas, double* y) {
    for (std::size_t kk = n >= 3 ? n - 2 : 0; kk-- > 0;) {
        const double beta = betas[kk];
        if (beta == 0) continue;
        const double* v = &m[kk * n + kk + 1];
        double* yo = y + kk + 1;
        const std::size_t len = n - kk - 1;
        double s = 0;
        for (std::size_t i = 0; i < len; ++i) s += v[i] * yo[i];
        for (std::size_t i = 0; i < len; ++i) yo[i] -= (beta * v[i]) * s;
    }
}

/// One Givens rotation of tridiagonal_qr(): rows p and p + 1 of its `vt` became c f + s g and
/// c g - s f.
struct Rotation {
    std::size_t p;
    double c, s;
};

/// Diagonalises the tridiagonal (a, b) by implicit symmetric QR steps with Wilkinson shifts,
/// rotating the rows of `vt` (row r = column r of the accumulated orthogonal matrix), or, with
/// `rotations`, appending every rotation there in order instead (vt is not read).
inline bool tridiagonal_qr(std::vector<double>& a, std::vector<double>& b, std::vector<double>& vt, std::size_t n,
                           std::vector<Rotation>* rotations = nullptr) {
    const double eps = std::numeric_limits<double>::epsilon();
    std::size_t hi = n - 1;
    std::size_t steps = 0;
    const std::size_t max_steps = 40 * n + 40;
    // a coupling is negligible relative to its two diagonal entries, or absolutely, against the
    // matrix's norm (LAPACK's rule too: a block of zero eigenvalues never deflates relatively)
    double tnorm = 0;
    for (std::size_t i = 0; i < n; ++i) tnorm = std::max(tnorm, std::fabs(a[i]) + (i + 1 < n ? std::fabs(b[i]) : 0.0));
    const double tiny = eps * tnorm;
    auto negligible = [&](std::size_t k) {  // coupling b[k] between k and k+1
        const double v = std::fabs(b[k]);
        return v <= eps * (std::fabs(a[k]) + std::fabs(a[k + 1])) || v <= tiny;
    };
    while (hi > 0) {
        // deflate negligible couplings at the bottom of the active range
        if (negligible(hi - 1)) {
            b[hi - 1] = 0;
            --hi;
            continue;
        }
        std::size_t lo = hi - 1;
        while (lo > 0 && !negligible(lo - 1)) --lo;
        if (lo > 0) b[lo - 1] = 0;
        if (++steps > max_steps) return false;
        // Wilkinson shift: the eigenvalue of the trailing 2x2 block nearer to a[hi].
        const double d = 0.5 * (a[hi - 1] - a[hi]);
        const double e2 = b[hi - 1] * b[hi - 1];
        const double den = d + (d >= 0 ? 1.0 : -1.0) * std::hypot(d, b[hi - 1]);
        const double mu = den != 0 ? a[hi] - e2 / den : a[hi];
        double x = a[lo] - mu, z = b[lo];
        for (std::size_t k = lo; k < hi; ++k) {
            const double r = std::hypot(x, z);
            double c = 1, s = 0;
            if (r != 0) {
                c = x / r;
                s = z / r;
            }
            const std::size_t p = k, qn = k + 1;
            if (k > lo) b[k - 1] = r;  // the bulge folds into the coupling of k-1 and k
            const double ap = a[p], aq = a[qn], bp = b[p];
            a[p] = c * c * ap + 2 * c * s * bp + s * s * aq;
            a[qn] = s * s * ap - 2 * c * s * bp + c * c * aq;
            b[p] = c * s * (aq - ap) + (c * c - s * s) * bp;
            if (k + 1 < hi) {
                z = s * b[qn];  // new bulge at (k, k+2)
                b[qn] = c * b[qn];
                x = b[p];
            }
            if (rotations) {
                rotations->push_back(Rotation{p, c, s});
                continue;
            }
            double* vp = &vt[p * n];
            double* vq = &vt[qn * n];
            for (std::size_t j = 0; j < n; ++j) {
                const double f = vp[j], g = vq[j];
                vp[j] = c * f + s * g;
                vq[j] = c * g - s * f;
            }
        }
    }
    return true;
}

/// The engine of symmetric_eigen(), its argument checks included: returns its error, never raises.
inline Status symmetric_eigen_impl(const std::vector<double>& A, int n, std::vector<double>& values,
                                   std::vector<double>& vectors, int k = 0) {
    if (n < 1) return detail::error(Errc::invalid_argument, "n = ", n, " is not allowed: must be at least 1");
    if (n > 46340) return detail::error(Errc::limit_exceeded, "n = ", n, " is too large: at most 46340 is allowed");
    if (k < 0) return detail::error(Errc::invalid_argument, "k = ", k, " is not allowed: must be 0 (all) or positive");
    const std::size_t N = std::size_t(n);
    if (A.size() != N * N)
        return detail::error(Errc::size_mismatch, "A has ", A.size(), " values but n = ", n, " requires n*n = ", N * N);
    double amax = 0;
    for (std::size_t i = 0; i < N * N; ++i) {
        if (!std::isfinite(A[i]))
            return detail::error(Errc::invalid_argument, "A[", i, "] = ", A[i],
                                 " is not allowed: every entry must be finite");
        amax = std::max(amax, std::fabs(A[i]));
    }
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = i + 1; j < N; ++j)
            if (std::fabs(A[i * N + j] - A[j * N + i]) > 1e-9 * amax)
                return detail::error(Errc::invalid_argument, "A is not symmetric: A[", i, ",", j, "] = ", A[i * N + j],
                                     " but A[", j, ",", i, "] = ", A[j * N + i], "; a symmetric matrix is required");
    // The work is done on A / 2^e with its largest entry in [0.5, 1): squares of the
    // couplings neither overflow (A ~ 1e300) nor underflow (A ~ 1e-300), and scaling by a power
    // of two is exact, so for a matrix of ordinary size the results are the unscaled ones, bit
    // for bit. The eigenvalues are scaled back at the end.
    int e = 0;
    if (amax > 0) (void)std::frexp(amax, &e);
    std::vector<double> m(N * N);
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t j = 0; j < N; ++j)
            m[i * N + j] = 0.5 * (std::ldexp(A[i * N + j], -e) + std::ldexp(A[j * N + i], -e));
    std::vector<double> a, b, betas;
    detail::tridiagonal_reduce(m, N, a, b, betas);
    const std::size_t K = k > 0 && std::size_t(k) < N ? std::size_t(k) : N;
    std::vector<double> vt;           // K < N: empty
    std::vector<Rotation> rotations;  // K = N: empty
    if (K == N) {                     // vt = Q^T (row r is column r of Q), rotated by the QR steps
        std::vector<double> q;
        detail::form_q(m, N, betas, q);
        vt.resize(N * N);
        for (std::size_t i = 0; i < N; ++i)
            for (std::size_t j = 0; j < N; ++j) vt[j * N + i] = q[i * N + j];
    }
    if (N > 1 && !detail::tridiagonal_qr(a, b, vt, N, K < N ? &rotations : nullptr))
        return detail::error(Errc::internal, "symmetric_eigen: the QR iteration did not converge for n = ", n);
    std::vector<std::size_t> order(N);
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y) { return a[x] > a[y] || (a[x] == a[y] && x < y); });
    values.assign(N, 0.0);
    for (std::size_t r = 0; r < N; ++r) values[r] = std::ldexp(a[order[r]], e);
    vectors.assign(K * N, 0.0);
    std::vector<double> y(K < N ? N : 0);
    for (std::size_t r = 0; r < K; ++r) {
        const double* src = K == N ? &vt[order[r] * N] : y.data();
        if (K < N) {  // column order[r] of the rotations' product, then Q times it
            std::fill(y.begin(), y.end(), 0.0);
            y[order[r]] = 1.0;
            for (std::size_t t = rotations.size(); t-- > 0;) {
                const Rotation& g = rotations[t];
                const double f = y[g.p], h = y[g.p + 1];
                y[g.p] = g.c * f - g.s * h;
                y[g.p + 1] = g.s * f + g.c * h;
            }
            detail::apply_q(m, N, betas, y.data());
        }
        std::size_t big = 0;
        for (std::size_t j = 1; j < N; ++j)
            if (std::fabs(src[j]) > std::fabs(src[big])) big = j;
        const double sign = src[big] < 0 ? -1.0 : 1.0;
        for (std::size_t j = 0; j < N; ++j) vectors[r * N + j] = sign * src[j] + 0.0;
    }
    return Status();
}

/// Eigen-decomposition of a real symmetric n x n matrix A (row-major, n*n values):
/// A = V diag(values) V^T. On success `values` holds the n eigenvalues in descending order and
/// `vectors` the n x n row-major matrix whose row i is the unit eigenvector of values[i]
/// (vectors[i*n + j] = its component j); each row's component of largest magnitude (the first
/// one on a tie) is positive. A must be symmetric up to 1e-9 of its largest entry (its mean with
/// the transpose is used). Runs in O(n^3): about 10 ms for n = 200. With 0 < k < n only the
/// eigenvectors of the k largest eigenvalues are computed (`vectors` is k x n, `values` still
/// holds all n): the QR steps' rotations are recorded and replayed on k vectors instead of n,
/// and Q is applied to those k vectors instead of formed (for n = 196 and k = 32, the synthesis's
/// PCA, two thirds of the time). These vectors equal the full run's to rounding, not bit for bit.
inline Status symmetric_eigen(const std::vector<double>& A, int n, std::vector<double>& values,
                              std::vector<double>& vectors, int k = 0) {
    return detail::raise(detail::symmetric_eigen_impl(A, n, values, vectors, k));
}

/// Adds the outer products of `rows` centred rows to the upper triangle of cov (dim x dim):
/// blocks of rows are transposed into double so that every entry is a contiguous dot product.
inline void accumulate_covariance(const float* data, std::size_t rows, std::size_t dim, const double* mean,
                                  std::vector<double>& cov) {
    const std::size_t B = 64;
    std::vector<double> xt(dim * B);
    for (std::size_t r0 = 0; r0 < rows; r0 += B) {
        const std::size_t nb = std::min(B, rows - r0);
        for (std::size_t r = 0; r < B; ++r) {
            for (std::size_t j = 0; j < dim; ++j)
                xt[j * B + r] = r < nb ? double(data[(r0 + r) * dim + j]) - mean[j] : 0.0;
        }
        for (std::size_t i = 0; i < dim; ++i) {
            const double* xi = &xt[i * B];
            double* crow = &cov[i * dim];
            for (std::size_t j = i; j < dim; ++j) {
                const double* xj = &xt[j * B];
                double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
                for (std::size_t r = 0; r < B; r += 4) {
                    s0 += xi[r] * xj[r];
                    s1 += xi[r + 1] * xj[r + 1];
                    s2 += xi[r + 2] * xj[r + 2];
                    s3 += xi[r + 3] * xj[r + 3];
                }
                crow[j] += (s0 + s1) + (s2 + s3);
            }
        }
    }
}

/// The engine of fit_pca(), its argument checks included: returns its error, never raises.
inline Expected<Pca> fit_pca_impl(const float* data, std::size_t rows, int dim, double energy, int max_components) {
    if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
    if (data == nullptr)
        return detail::error(Errc::invalid_argument, "data = null is not allowed: ", rows, " rows were announced");
    if (dim < 1 || dim > 46340)
        return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be in [1, 46340]");
    if (!std::isfinite(energy) || energy <= 0 || energy > 1)
        return detail::error(Errc::invalid_argument, "energy = ", energy,
                             " is not allowed: must be a finite number in (0, 1]");
    if (max_components < 0)
        return detail::error(Errc::invalid_argument, "max_components = ", max_components,
                             " is not allowed: must be 0 (no cap) or positive");
    const std::size_t D = std::size_t(dim);
    if (rows > std::numeric_limits<std::size_t>::max() / D)
        return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
    std::vector<double> mean(D, 0.0);
    for (std::size_t r = 0; r < rows; ++r) {
        const float* x = data + r * D;
        for (std::size_t j = 0; j < D; ++j) {
            if (!std::isfinite(x[j]))
                return detail::error(Errc::invalid_argument, "data[", r * D + j, "] = ", x[j],
                                     " is not allowed: every value must be finite");
            mean[j] += double(x[j]);
        }
    }
    for (double& v : mean) v /= double(rows);
    std::vector<double> cov(D * D, 0.0);
    detail::accumulate_covariance(data, rows, D, mean.data(), cov);
    const double norm = rows > 1 ? 1.0 / double(rows - 1) : 1.0;
    for (std::size_t i = 0; i < D; ++i)
        for (std::size_t j = i; j < D; ++j) {
            const double v = cov[i * D + j] * norm;
            cov[i * D + j] = v;
            cov[j * D + i] = v;
        }
    std::vector<double> values, vectors;
    CAMO_DETAIL_CHECK(detail::symmetric_eigen_impl(cov, dim, values, vectors, max_components));
    Pca p;
    p.dim = dim;
    p.eigenvalues = values;
    double total = 0;
    for (double v : values) total += std::max(0.0, v);
    int keep = 1;
    double kept = std::max(0.0, values[0]);
    if (total > 0) {
        while (keep < dim && kept < energy * total) kept += std::max(0.0, values[std::size_t(keep++)]);
    }
    if (max_components > 0 && keep > max_components) {
        keep = max_components;
        kept = 0;
        for (int c = 0; c < keep; ++c) kept += std::max(0.0, values[std::size_t(c)]);
    }
    p.components = keep;
    p.retained_energy = total > 0 ? std::min(1.0, kept / total) : 1.0;
    p.mean.resize(D);
    for (std::size_t j = 0; j < D; ++j) p.mean[j] = static_cast<float>(mean[j]);
    p.basis.resize(std::size_t(keep) * D);
    for (std::size_t i = 0; i < std::size_t(keep) * D; ++i) p.basis[i] = static_cast<float>(vectors[i]);
    return p;
}

/// Fits a PCA to `rows` row vectors of `dim` floats (row-major). The covariance (divided by
/// rows - 1, or by 1 for a single row) is computed in double; the kept components are the fewest
/// leading ones whose eigenvalues sum to at least `energy` (in (0, 1]) of the total, capped at
/// `max_components` when that is positive (then retained_energy may be below `energy`).
/// At least one component is kept; if the data has no variance, retained_energy is 1.
inline Expected<Pca> fit_pca(const float* data, std::size_t rows, int dim, double energy = 0.8,
                             int max_components = 0) {
    return detail::raise(detail::fit_pca_impl(data, rows, dim, energy, max_components));
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_PCA_HPP
// #include "progress.hpp" (amalgamated)
// #include "random.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

enum class SearchMode { exact, accelerated };

namespace detail {

struct SearchIndexOptions {
    SearchMode mode = SearchMode::accelerated;
    double pca_energy = 0.8;     ///< fraction of the variance kept by the PCA, in (0, 1] ...
    int min_components = 8;      ///< ... but at least this many components (see below) ...
    int max_components = 32;     ///< ... and at most this many (0: no cap): bounds the k-means cost
    int pca_sample_rows = 2048;  ///< the PCA is fitted to at most this many evenly spaced rows; 0: all
    int clusters = 1000;         ///< k-means clusters requested ...
    int min_cluster_rows = 32;   ///< ... but at most rows / min_cluster_rows of them (and at least 1)
    int probe_clusters = 8;      ///< clusters searched per query at most, best ranked first
    int kmeans_iterations = 5;   ///< Lloyd iterations of the clustering (more: same search quality, slower)
    bool two_level = true;       ///< over 64 clusters: k-means into sqrt(clusters) groups first, then
                                 ///< each group into a share proportional to its rows (much faster)
    std::uint64_t seed = 1;      ///< k-means++ seed
    // The Context (build()'s last argument): its progress gets the stages "pca" and "kmeans";
    // its parallel hook runs the PCA projection of the rows, the k-means and the cluster boxes
    // (and, in exact mode, is kept for nearest() / nearest_k(), which then scan the rows in
    // parallel chunks). The same results with or without it.
};
// Why min_components: when one direction dominates the variance (flat segment-map levels that
// are large next to the texture values), 80% of the energy is a single component, and k-means
// on it cuts the database into slabs that are useless for nearest-neighbour search.

/// Checks every rule of SearchIndexOptions (as SearchIndex::build does) and returns the first
/// broken one (never raises). With a prefix p the fields are named "p.field".
inline Status check(const SearchIndexOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.mode != SearchMode::exact && o.mode != SearchMode::accelerated)
        return detail::error(Errc::invalid_argument, p, "mode = ", int(o.mode),
                             " is not allowed: must be SearchMode::exact or SearchMode::accelerated");
    if (!std::isfinite(o.pca_energy) || o.pca_energy <= 0 || o.pca_energy > 1)
        return detail::error(Errc::invalid_argument, p, "pca_energy = ", o.pca_energy,
                             " is not allowed: must be a finite number in (0, 1]");
    if (o.min_components < 0)
        return detail::error(Errc::invalid_argument, p, "min_components = ", o.min_components,
                             " is not allowed: must be 0 or more");
    if (o.max_components < 0)
        return detail::error(Errc::invalid_argument, p, "max_components = ", o.max_components,
                             " is not allowed: must be 0 (no cap) or positive");
    if (o.pca_sample_rows < 0)
        return detail::error(Errc::invalid_argument, p, "pca_sample_rows = ", o.pca_sample_rows,
                             " is not allowed: must be 0 (all rows) or positive");
    if (o.clusters < 1)
        return detail::error(Errc::invalid_argument, p, "clusters = ", o.clusters,
                             " is not allowed: must be at least 1");
    if (o.min_cluster_rows < 1)
        return detail::error(Errc::invalid_argument, p, "min_cluster_rows = ", o.min_cluster_rows,
                             " is not allowed: must be at least 1");
    if (o.probe_clusters < 1)
        return detail::error(Errc::invalid_argument, p, "probe_clusters = ", o.probe_clusters,
                             " is not allowed: must be at least 1");
    if (o.kmeans_iterations < 0)
        return detail::error(Errc::invalid_argument, p, "kmeans_iterations = ", o.kmeans_iterations,
                             " is not allowed: must be 0 or more");
    return Status();
}

/// Rows and clusters per parallel chunk (fixed: the chunk boundaries never depend on the hook).
inline constexpr std::size_t nn_grain_rows = 1024;
inline constexpr std::size_t nn_grain_clusters = 16;
inline constexpr std::size_t nn_grain_scan = 4096;  // rows per chunk of an exact search

inline float nn_lane_sum(const float* a) { return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])); }

/// The dimensions a query uses: the 8-wide chunks holding a positive weight (their offsets),
/// and the partial chunk at the end [tail, dim) if it holds one (tail == dim otherwise).
struct NnChunks {
    std::vector<std::uint32_t> full;
    std::size_t tail = 0, dim = 0;
};

// The two kernels below keep 8 float lanes (lane l takes dimension o + l of every chunk o) and
// sum them as nn_lane_sum does. With GCC or Clang the lanes are held in two 4-float vectors
// (their vector extension; the compilers do not vectorise the portable loop well, GCC -O3 least);
// the arithmetic is the same lane by lane, so both versions give the same bits.
#if defined(__GNUC__)
#define CAMO_DETAIL_NN_VECTOR 1
typedef float nn_f4 __attribute__((vector_size(16)));
inline nn_f4 nn_load4(const float* p) {
    nn_f4 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void nn_store8(const nn_f4& lo, const nn_f4& hi, float* out) {
    std::memcpy(out, &lo, sizeof lo);
    std::memcpy(out + 4, &hi, sizeof hi);
}
inline float nn_sum8(const nn_f4& a, const nn_f4& b) {
    return ((a[0] + a[1]) + (a[2] + a[3])) + ((b[0] + b[1]) + (b[2] + b[3]));
}
#else
#define CAMO_DETAIL_NN_VECTOR 0
#endif

/// bias + sum_d w_d (x_d - q_d)^2 over the query's chunks (the other dimensions have weight 0).
/// Returns early, with a value > limit, once the partial sum exceeds `limit`, so a returned value
/// <= limit is always the complete distance.
inline float nn_weighted_distance(const float* x, const float* q, const float* w, const NnChunks& ch, float bias,
                                  float limit) {
    const std::uint32_t* chunks = ch.full.data();
    const std::size_t n = ch.full.size();
    std::size_t c = 0;
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
#if CAMO_DETAIL_NN_VECTOR
    nn_f4 a = {0, 0, 0, 0}, b = {0, 0, 0, 0};
    while (c < n) {
        const std::size_t end = std::min(n, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const nn_f4 t0 = nn_load4(x + o) - nn_load4(q + o), t1 = nn_load4(x + o + 4) - nn_load4(q + o + 4);
            a += nn_load4(w + o) * (t0 * t0);
            b += nn_load4(w + o + 4) * (t1 * t1);
        }
        const float s = nn_sum8(a, b) + bias;
        if (s > limit) return s;
    }
    nn_store8(a, b, acc);
#else
    while (c < n) {
        const std::size_t end = std::min(n, c + 4);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            for (std::size_t l = 0; l < 8; ++l) {
                const float t = x[o + l] - q[o + l];
                acc[l] += w[o + l] * (t * t);
            }
        }
        const float s = nn_lane_sum(acc) + bias;
        if (s > limit) return s;
    }
#endif
    for (std::size_t d = ch.tail; d < ch.dim; ++d) {
        const float t = x[d] - q[d];
        acc[d - ch.tail] += w[d] * (t * t);
    }
    return nn_lane_sum(acc) + bias;
}

/// The cluster boxes (bounding boxes and means) of K clusters, stored chunk-major so that a pass
/// over all clusters reads each used chunk as one sequential stream: for every full 8-wide chunk
/// j of dimensions and every cluster c, 24 floats at (j * K + c) * 24: the 8 lows, the 8 highs,
/// the 8 means; the partial chunk at the end [dim / 8 * 8, dim) separately, per cluster its nt
/// lows, nt highs, nt means (nt = dim % 8).
struct NnBoxes {
    std::size_t K = 0, dim = 0;
    std::vector<float> full, tail;
    void reset(std::size_t k, std::size_t d) {
        K = k;
        dim = d;
        full.assign(k * (d / 8) * 24, 0.0f);
        tail.assign(k * 3 * (d % 8), 0.0f);
    }
    void set(std::size_t c, const float* lo, const float* hi, const float* mean) {
        const std::size_t t0 = dim / 8 * 8, nt = dim - t0;
        for (std::size_t o = 0; o < t0; o += 8) {
            float* b = full.data() + ((o / 8) * K + c) * 24;
            for (std::size_t l = 0; l < 8; ++l) b[l] = lo[o + l], b[8 + l] = hi[o + l], b[16 + l] = mean[o + l];
        }
        float* t = tail.data() + c * 3 * nt;
        for (std::size_t j = 0; j < nt; ++j) t[j] = lo[t0 + j], t[nt + j] = hi[t0 + j], t[2 * nt + j] = mean[t0 + j];
    }
    const float* chunk(std::size_t o, std::size_t c) const { return full.data() + ((o / 8) * K + c) * 24; }
    const float* tail_of(std::size_t c) const { return tail.data() + c * 3 * (dim % 8); }
};

/// The 16 float lanes of a cluster key (8 for the bound, 8 for the mean term): dimension o + l of
/// every 8-wide chunk o goes to lane l, the partial chunk at the end to the lanes from 0.
struct NnLanes {
    float a[8];
    float b[8];
    static NnLanes zero() {
        NnLanes l;
        for (std::size_t k = 0; k < 8; ++k) l.a[k] = l.b[k] = 0.0f;
        return l;
    }
    float bound() const { return nn_lane_sum(a); }
    float key() const { return nn_lane_sum(a) + 0.125f * nn_lane_sum(b); }
};

/// Adds the query's chunks [c0, c1) (indices into ch.full) to the lanes of cluster cl, and after
/// every `step` of them (counted from c0) checks the key so far: false, with partial lanes, as
/// soon as it exceeds `limit` (every term is >= 0 and float addition is monotone, so the
/// complete key would too).
/// `fresh`: the lanes start at 0 (their contents are not read).
inline bool nn_key_chunks(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                          std::size_t c0, std::size_t c1, std::size_t step, float limit, NnLanes& lanes,
                          bool fresh = false) {
    const std::uint32_t* chunks = ch.full.data();
    std::size_t c = c0;
#if CAMO_DETAIL_NN_VECTOR
    const nn_f4 zero = {0, 0, 0, 0};
    nn_f4 a0 = zero, a1 = zero, b0 = zero, b1 = zero;
    if (!fresh) a0 = nn_load4(lanes.a), a1 = nn_load4(lanes.a + 4), b0 = nn_load4(lanes.b), b1 = nn_load4(lanes.b + 4);
    bool ok = true;
    while (c < c1) {
        const std::size_t end = std::min(c1, c + step);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* bo = bx.chunk(o, cl);
            for (std::size_t h = 0; h < 8; h += 4) {
                const nn_f4 qv = nn_load4(q + o + h), wv = nn_load4(w + o + h);
                const nn_f4 below = nn_load4(bo + h) - qv, above = qv - nn_load4(bo + 8 + h);
                nn_f4 out = below > above ? below : above;
                out = out > zero ? out : zero;
                const nn_f4 t = nn_load4(bo + 16 + h) - qv;
                if (h == 0) {
                    a0 += wv * (out * out);
                    b0 += wv * (t * t);
                } else {
                    a1 += wv * (out * out);
                    b1 += wv * (t * t);
                }
            }
        }
        if (nn_sum8(a0, a1) + 0.125f * nn_sum8(b0, b1) > limit) {
            ok = false;
            break;
        }
    }
    nn_store8(a0, a1, lanes.a);
    nn_store8(b0, b1, lanes.b);
    return ok;
#else
    float* a = lanes.a;
    float* b = lanes.b;
    if (fresh)
        for (std::size_t l = 0; l < 8; ++l) a[l] = b[l] = 0.0f;
    while (c < c1) {
        const std::size_t end = std::min(c1, c + step);
        for (; c < end; ++c) {
            const std::size_t o = chunks[c];
            const float* bo = bx.chunk(o, cl);
            for (std::size_t l = 0; l < 8; ++l) {
                const float below = bo[l] - q[o + l], above = q[o + l] - bo[8 + l];
                float out = below > above ? below : above;
                out = out > 0.0f ? out : 0.0f;
                const float t = bo[16 + l] - q[o + l];
                a[l] += w[o + l] * (out * out);
                b[l] += w[o + l] * (t * t);
            }
        }
        if (lanes.key() > limit) return false;
    }
    return true;
#endif
}

/// Adds the query's partial chunk at the end (if used) to the lanes and returns the key (the
/// bound in `lb`).
inline float nn_key_finish(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                           NnLanes& lanes, float& lb) {
    const std::size_t t0 = ch.dim / 8 * 8, nt = ch.dim - t0;
    const float* bt = ch.tail < ch.dim ? bx.tail_of(cl) : nullptr;
    for (std::size_t d = ch.tail; d < ch.dim; ++d) {
        const std::size_t j = d - t0;
        const float below = bt[j] - q[d], above = q[d] - bt[nt + j];
        float out = below > above ? below : above;
        out = out > 0.0f ? out : 0.0f;
        const float t = bt[2 * nt + j] - q[d];
        lanes.a[d - ch.tail] += w[d] * (out * out);
        lanes.b[d - ch.tail] += w[d] * (t * t);
    }
    lb = lanes.bound();
    return lanes.key();
}

/// Rank key of cluster c: lb + (sum_d w_d (mean_d - q_d)^2) / 8, where lb = sum_d w_d *
/// (distance from q_d to [lo_d, hi_d])^2 is a lower bound on the distance of every row of the
/// cluster (stored in `lb`). Returns early, with a value > limit, once the key exceeds `limit`.
inline float nn_cluster_key(const NnBoxes& bx, std::size_t cl, const float* q, const float* w, const NnChunks& ch,
                            float limit, float& lb) {
    NnLanes lanes = NnLanes::zero();
    if (!nn_key_chunks(bx, cl, q, w, ch, 0, ch.full.size(), 4, limit, lanes)) {
        lb = lanes.bound();
        return lanes.key();
    }
    return nn_key_finish(bx, cl, q, w, ch, lanes, lb);
}

// The steps of SearchIndex::build in accelerated mode (SearchIndex::build_impl runs them).

/// Per dimension: the mean squared difference of two rows (2 x variance, on at most 4096 evenly
/// spaced rows), to order a query's chunks.
inline std::vector<double> nn_row_spread(const std::vector<float>& data, std::size_t rows, std::size_t D) {
    const std::size_t m = std::min<std::size_t>(rows, 4096);
    std::vector<double> s1(D, 0.0), s2(D, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
        const float* x = data.data() + std::size_t((static_cast<unsigned long long>(k) * rows) / m) * D;
        for (std::size_t d = 0; d < D; ++d) {
            s1[d] += double(x[d]);
            s2[d] += double(x[d]) * double(x[d]);
        }
    }
    std::vector<double> spread(D);
    for (std::size_t d = 0; d < D; ++d) {
        const double mu = s1[d] / double(m);
        spread[d] = std::max(0.0, 2.0 * (s2[d] / double(m) - mu * mu));
    }
    return spread;
}

/// PCA on evenly spaced rows (opt.pca_sample_rows), keeping at most max_components, then cut to
/// the fewest components holding pca_energy of the variance, but at least min_components.
inline Expected<Pca> nn_fit_pca(const std::vector<float>& data, std::size_t rows, int dim,
                                const SearchIndexOptions& opt) {
    const std::size_t D = std::size_t(dim);
    const std::size_t sample = opt.pca_sample_rows == 0 ? rows : std::min(rows, std::size_t(opt.pca_sample_rows));
    const int cap = opt.max_components > 0 ? std::min(opt.max_components, dim) : dim;
    Pca pca;
    if (sample == rows) {
        CAMO_DETAIL_ASSIGN(pca, detail::fit_pca_impl(data.data(), rows, dim, 1.0, cap));
    } else {
        std::vector<float> sub(sample * D);
        for (std::size_t s = 0; s < sample; ++s) {
            const std::size_t r = std::size_t((static_cast<unsigned long long>(s) * rows) / sample);
            std::copy(data.begin() + std::ptrdiff_t(r * D), data.begin() + std::ptrdiff_t(r * D + D),
                      sub.begin() + std::ptrdiff_t(s * D));
        }
        CAMO_DETAIL_ASSIGN(pca, detail::fit_pca_impl(sub.data(), sample, dim, 1.0, cap));
    }
    // the fewest components holding pca_energy of the variance, but at least min_components
    double total = 0, kept = 0;
    for (double v : pca.eigenvalues) total += std::max(0.0, v);
    int keep = 0;
    while (keep < pca.components && (keep < opt.min_components || kept < opt.pca_energy * total))
        kept += std::max(0.0, pca.eigenvalues[std::size_t(keep++)]);
    keep = std::max(keep, 1);
    pca.components = keep;
    pca.basis.resize(std::size_t(keep) * D);
    pca.retained_energy = total > 0 ? std::min(1.0, kept / total) : 1.0;
    return pca;
}

/// Every row projected on the PCA basis (rows x pca.components into `proj`): 8 components at a
/// time from a transposed basis.
inline Status nn_project_rows(const std::vector<float>& data, std::size_t rows, std::size_t D, const Pca& pca,
                              const ParallelFor& parallel, std::vector<float>& proj) {
    const std::size_t P = std::size_t(pca.components);
    proj.assign(rows * P, 0.0f);
    CentroidBlocks bt;  // its layout, with "centroid" c = basis row c
    bt.build(pca.basis.data(), P, D);
    return parallel_chunks(parallel, rows, nn_grain_rows, [&](std::size_t, std::size_t i0, std::size_t i1) {
        std::vector<float> xc(D);
        for (std::size_t i = i0; i < i1; ++i) {
            const float* x = data.data() + i * D;
            for (std::size_t d = 0; d < D; ++d) xc[d] = x[d] - pca.mean[d];
            float* out = proj.data() + i * P;
            for (std::size_t g = 0; g < bt.blocks; ++g) {
                const float* b = bt.v.data() + g * D * 8;
                float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
                for (std::size_t d = 0; d < D; ++d) {
                    const float v = xc[d];
                    for (int l = 0; l < 8; ++l) acc[l] += v * b[d * 8 + std::size_t(l)];
                }
                const std::size_t m = std::min<std::size_t>(8, P - g * 8);
                for (std::size_t l = 0; l < m; ++l) out[g * 8 + l] = acc[l];
            }
        }
    });
}

/// The two-level clustering's shares: for the groups [first[t], first[t+1]) of `rows` rows,
/// want * rows_t / rows rounded by largest remainder (sum exactly `want`), and at least 1 for a
/// non-empty group (taken from the largest share). The sum is exactly `want` whenever there are
/// at most `want` non-empty groups (nn_split_groups: at most round(sqrt(want)) < want); with more,
/// every non-empty group gets 1 and the sum is their number, more than `want`.
inline std::vector<std::size_t> nn_group_shares(const std::vector<std::size_t>& first, std::size_t want,
                                                std::size_t rows) {
    const std::size_t ktop = first.size() - 1;
    std::vector<std::size_t> share(ktop, 0);
    std::vector<std::pair<unsigned long long, std::size_t>> rem;
    std::size_t given = 0;
    for (std::size_t t = 0; t < ktop; ++t) {
        const unsigned long long q = static_cast<unsigned long long>(want) * (first[t + 1] - first[t]);
        share[t] = std::size_t(q / rows);
        given += share[t];
        rem.emplace_back(q % rows, t);
    }
    std::sort(
        rem.begin(), rem.end(),
        [](const std::pair<unsigned long long, std::size_t>& x, const std::pair<unsigned long long, std::size_t>& y) {
            return x.first > y.first || (x.first == y.first && x.second < y.second);
        });
    for (std::size_t r = 0; given < want && r < rem.size(); ++r, ++given) ++share[rem[r].second];
    for (std::size_t t = 0; t < ktop; ++t) {
        if (share[t] > 0 || first[t + 1] == first[t]) continue;
        const std::size_t big = std::size_t(std::max_element(share.begin(), share.end()) - share.begin());
        if (share[big] > 1) --share[big];
        share[t] = 1;
    }
    return share;
}

/// The second level: every top cluster (the `nlabels` labels of `label`) split by k-means into
/// its share of the `want` clusters; the labels are renumbered group by group.
inline Status nn_split_groups(const std::vector<float>& proj, std::size_t rows, std::size_t P, std::size_t want,
                              const SearchIndexOptions& opt, const Context& ctx, Progress& progress,
                              std::vector<int>& label, std::size_t& nlabels) {
    // split every top cluster into a share of the clusters proportional to its rows
    const std::size_t ktop = nlabels;
    std::vector<std::size_t> first(ktop + 1, 0), members(rows);
    for (int a : label) ++first[std::size_t(a) + 1];
    for (std::size_t t = 0; t < ktop; ++t) first[t + 1] += first[t];
    {
        std::vector<std::size_t> fill(first.begin(), first.end() - 1);
        for (std::size_t i = 0; i < rows; ++i) members[fill[std::size_t(label[i])]++] = i;
    }
    const std::vector<std::size_t> share = nn_group_shares(first, want, rows);
    std::vector<float> sub;
    nlabels = 0;
    const Rng seeds(opt.seed);
    Context quiet = ctx;  // the groups' k-means report through `progress`, once per group
    quiet.progress = nullptr;
    for (std::size_t t = 0; t < ktop; ++t) {
        const std::size_t m0 = first[t], cnt = first[t + 1] - m0;
        if (cnt == 0) continue;
        sub.resize(cnt * P);
        for (std::size_t m = 0; m < cnt; ++m)
            std::copy(proj.begin() + std::ptrdiff_t(members[m0 + m] * P),
                      proj.begin() + std::ptrdiff_t(members[m0 + m] * P + P), sub.begin() + std::ptrdiff_t(m * P));
        KMeansOptions so;
        so.k = int(share[t]);
        so.max_iterations = opt.kmeans_iterations;
        so.seed = seeds.fork(t).next();
        KMeans part;
        CAMO_DETAIL_ASSIGN(part, detail::kmeans_impl(sub.data(), cnt, int(P), so, quiet));
        for (std::size_t m = 0; m < cnt; ++m) label[members[m0 + m]] = int(nlabels) + part.assignment[m];
        nlabels += std::size_t(part.k);
        CAMO_DETAIL_CHECK(progress.report("kmeans", double(t + 1) / double(ktop)));
    }
    return Status();
}

/// k-means on the reduced vectors (rows x P in `proj`) into `want` clusters, two-level over 64
/// when opt.two_level: each row's label in [0, nlabels).
inline Status nn_cluster_rows(const std::vector<float>& proj, std::size_t rows, std::size_t P, std::size_t want,
                              const SearchIndexOptions& opt, const Context& ctx, Progress& progress,
                              std::vector<int>& label, std::size_t& nlabels) {
    KMeansOptions ko;
    ko.max_iterations = opt.kmeans_iterations;
    ko.seed = opt.seed;
    const std::size_t top = opt.two_level && want > 64 ? std::size_t(std::lround(std::sqrt(double(want)))) : want;
    ko.k = int(top);
    Context top_ctx = ctx;  // one level: its iterations report; two levels: the groups do
    if (top != want) top_ctx.progress = nullptr;
    KMeans km;
    CAMO_DETAIL_ASSIGN(km, detail::kmeans_impl(proj.data(), rows, int(P), ko, top_ctx));
    label = std::move(km.assignment);
    nlabels = std::size_t(km.k);
    if (top != want) CAMO_DETAIL_CHECK(nn_split_groups(proj, rows, P, want, opt, ctx, progress, label, nlabels));
    return Status();
}

/// Reorders the rows (D floats each) in place so that position p holds original row order[p],
/// by following the cycles of the permutation.
inline void nn_permute_rows(std::vector<float>& data, const std::vector<std::uint32_t>& order, std::size_t D) {
    const std::size_t rows = order.size();
    std::vector<float> tmp(D);
    std::vector<char> done(rows, 0);
    for (std::size_t p0 = 0; p0 < rows; ++p0) {
        if (done[p0] || order[p0] == p0) continue;
        std::copy(data.begin() + std::ptrdiff_t(p0 * D), data.begin() + std::ptrdiff_t(p0 * D + D), tmp.begin());
        std::size_t p = p0;
        for (;;) {
            done[p] = 1;
            const std::size_t src = order[p];  // slot src still holds original row src
            if (src == p0) {
                std::copy(tmp.begin(), tmp.end(), data.begin() + std::ptrdiff_t(p * D));
                break;
            }
            std::copy(data.begin() + std::ptrdiff_t(src * D), data.begin() + std::ptrdiff_t(src * D + D),
                      data.begin() + std::ptrdiff_t(p * D));
            p = src;
        }
    }
}

class SearchIndex {
public:
    struct Match {
        std::size_t index;  ///< original row index, or SearchIndex::npos when no row qualifies
        float distance;     ///< sum_d w_d (x_d - q_d)^2 + bias[index] (+inf with npos)
    };
    static constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();

    /// An empty index (rows() == 0); use build().
    SearchIndex() = default;

    /// Builds an index over `rows` row vectors of `dim` floats (row-major in `data`, which is
    /// taken over: pass it with std::move to avoid a copy; it is reordered in place). In
    /// accelerated mode the number of clusters is at most max(1, min(clusters, rows /
    /// min_cluster_rows)), fewer only when there are fewer distinct rows or k-means leaves a
    /// cluster empty (empty clusters are dropped). ctx.progress gets the stages "pca" and
    /// "kmeans"; ctx.parallel runs the build's loops (and, in exact mode, the queries' scans).
    static Expected<SearchIndex> build(std::vector<float> data, std::size_t rows, int dim,
                                       const SearchIndexOptions& opt = SearchIndexOptions(), const Context& ctx = {}) {
        return detail::raise(try_build(std::move(data), rows, dim, opt, ctx));
    }

    /// build() for the library's engines: the same checks (same order, same messages) and the
    /// same index, but a failure comes back inside the Expected and is never raised (build()
    /// raises it once at the boundary).
    static Expected<SearchIndex> try_build(std::vector<float> data, std::size_t rows, int dim,
                                           const SearchIndexOptions& opt = SearchIndexOptions(),
                                           const Context& ctx = {}) {
        if (rows == 0) return detail::error(Errc::empty_input, "rows = 0 is not allowed: at least one row is required");
        if (dim < 1 || dim > (1 << 24))
            return detail::error(Errc::invalid_argument, "dim = ", dim, " is not allowed: must be in [1, 2^24]");
        if (rows > std::size_t(std::numeric_limits<std::uint32_t>::max() / 2))
            return detail::error(Errc::limit_exceeded, "rows = ", rows, " is too large: at most 2^31-1 rows");
        const std::size_t D = std::size_t(dim);
        if (rows > std::numeric_limits<std::size_t>::max() / D / sizeof(float))
            return detail::error(Errc::limit_exceeded, "rows = ", rows, " times dim = ", dim, " overflows");
        if (data.size() != rows * D)
            return detail::error(Errc::size_mismatch, "data has ", data.size(), " values but rows = ", rows,
                                 " and dim = ", dim, " require rows*dim = ", rows * D);
        CAMO_DETAIL_CHECK(detail::check(opt));
        double max_abs = 0;
        for (std::size_t i = 0; i < data.size(); ++i) {
            if (!std::isfinite(data[i]))
                return detail::error(Errc::invalid_argument, "data[", i, "] = ", data[i],
                                     " is not allowed: every value must be finite");
            max_abs = std::max(max_abs, double(std::fabs(data[i])));
        }
        return build_impl(std::move(data), rows, dim, opt, ctx, max_abs);
    }

    std::size_t rows() const noexcept { return rows_; }
    int dim() const noexcept { return dim_; }
    SearchMode mode() const noexcept { return mode_; }
    /// Number of (non-empty) clusters; 0 in exact mode.
    int clusters() const noexcept { return clusters_; }
    /// Rows in cluster c (accelerated mode), c < clusters().
    std::size_t cluster_size(int c) const { return start_[std::size_t(c) + 1] - start_[std::size_t(c)]; }
    /// The cluster holding original row i (accelerated mode), i < rows().
    int cluster_of(std::size_t i) const {
        const std::size_t p = position_[i];
        return int(std::upper_bound(start_.begin(), start_.end(), p) - start_.begin()) - 1;
    }
    /// Mean of cluster c (dim() floats).
    const float* cluster_mean(int c) const { return centroids_.data() + std::size_t(c) * std::size_t(dim_); }
    /// The PCA used for the clustering (accelerated mode; empty in exact mode).
    const Pca& pca() const noexcept { return pca_; }
    /// Row i of the database as given to build() (dim() floats).
    const float* row(std::size_t i) const {
        return data_.data() + (position_.empty() ? i : std::size_t(position_[i])) * std::size_t(dim_);
    }

    /// The weighted distance of row i to the query (no bias); weights as for nearest().
    float distance(std::size_t i, const float* query, const float* weights = nullptr) const {
        const Query qr(*this, query, weights);
        return detail::nn_weighted_distance(row(i), qr.q.data(), qr.w, qr.ch, 0.0f,
                                            std::numeric_limits<float>::infinity());
    }

    /// The row nearest to `query` (dim() floats) under `weights` (dim() floats, or null for all
    /// ones). Weights that are not finite and > 0 count as 0, and the query's values at those
    /// dimensions are ignored (they may be NaN). `row_bias`, if given, has rows() values indexed
    /// by original row and is added to each row's distance: use negative values to prefer rows
    /// and +inf to exclude them (an excluded row is never returned; npos if all are). In
    /// accelerated mode the clusters are ranked without the bias; if every row of the searched
    /// clusters is excluded, further clusters are searched in rank order until a row is found.
    Match nearest(const float* query, const float* weights = nullptr, const float* row_bias = nullptr) const {
        std::vector<Match> m = search(query, weights, row_bias, 1);
        return m.empty() ? Match{npos, std::numeric_limits<float>::infinity()} : m[0];
    }

    /// The `count` nearest rows, sorted by distance (then index); fewer if fewer qualify. In
    /// accelerated mode the clusters are searched as for nearest() (the skip test uses the
    /// count-th best distance), and more clusters in rank order while fewer than `count` rows
    /// have been found.
    std::vector<Match> nearest_k(const float* query, const float* weights, int count,
                                 const float* row_bias = nullptr) const {
        if (count <= 0) return {};
        return search(query, weights, row_bias, std::size_t(count));
    }

private:
    /// A query: zero-weight dimensions zeroed (so NaN there is harmless), active chunks listed.
    struct Query {
        std::vector<float> q, wv;
        const float* w = nullptr;
        detail::NnChunks ch;
        Query(const SearchIndex& ix, const float* query, const float* weights) {
            const std::size_t D = std::size_t(ix.dim_);
            q.assign(D, 0.0f);
            if (weights == nullptr) {
                w = ix.ones_.data();
                for (std::size_t d = 0; d < D; ++d) q[d] = query[d];
            } else {
                wv.assign(D, 0.0f);
                for (std::size_t d = 0; d < D; ++d) {
                    const float wd = weights[d];
                    if (wd > 0 && wd <= std::numeric_limits<float>::max()) {
                        wv[d] = wd;
                        q[d] = query[d];
                    }
                }
                w = wv.data();
            }
            ch.dim = D;
            ch.tail = D / 8 * 8;
            ch.full.reserve(D / 8);
            std::vector<std::pair<double, std::uint32_t>> order;
            for (std::size_t o = 0; o < ch.tail; o += 8) {
                double e = 0;
                bool any = false;
                for (std::size_t l = 0; l < 8; ++l) {
                    any = any || w[o + l] != 0.0f;
                    e += double(w[o + l]) * ix.spread_[o + l];
                }
                if (any) order.emplace_back(-e, std::uint32_t(o));
            }
            // the chunks that add the most on average first: the partial sums pass the limit sooner
            std::sort(order.begin(), order.end());
            for (const auto& e : order) ch.full.push_back(e.second);
            bool tail_used = false;
            for (std::size_t d = ch.tail; d < D; ++d) tail_used = tail_used || w[d] != 0.0f;
            if (!tail_used) ch.tail = D;
        }
    };

    /// Keeps the `cap` best (distance, index) pairs, sorted.
    struct Best {
        std::vector<Match> m;
        std::size_t cap;
        explicit Best(std::size_t c) : cap(c) { m.reserve(std::min<std::size_t>(c, 1024) + 1); }
        float limit() const { return m.size() < cap ? std::numeric_limits<float>::infinity() : m.back().distance; }
        void offer(float d, std::size_t idx) {
            if (!(d <= limit())) return;
            if (m.size() == cap && d == m.back().distance && idx > m.back().index) return;
            std::size_t pos = m.size();
            while (pos > 0 && (m[pos - 1].distance > d || (m[pos - 1].distance == d && m[pos - 1].index > idx))) --pos;
            m.insert(m.begin() + std::ptrdiff_t(pos), Match{idx, d});
            if (m.size() > cap) m.pop_back();
        }
    };

    struct Candidate {
        float key, lb;
        std::size_t cluster;
    };

    void scan(const Query& qr, std::size_t p0, std::size_t p1, const float* bias, Best& best) const {
        const std::size_t D = std::size_t(dim_);
        for (std::size_t p = p0; p < p1; ++p) {
            const std::size_t idx = order_.empty() ? p : std::size_t(order_[p]);
            const float b = bias ? bias[idx] : 0.0f;
            if (b == std::numeric_limits<float>::infinity()) continue;
            const float d =
                detail::nn_weighted_distance(data_.data() + p * D, qr.q.data(), qr.w, qr.ch, b, best.limit());
            best.offer(d, idx);
        }
    }

    float cluster_key(std::size_t c, const Query& qr, float limit, float& lb) const {
        return detail::nn_cluster_key(boxes_, c, qr.q.data(), qr.w, qr.ch, limit, lb);
    }

    /// The `ncand` clusters of smallest rank key, sorted by (key, cluster), with their bounds: as
    /// if every key were computed in cluster order and kept in a sorted list (ties: the lower
    /// cluster first; early exits only once the list is full). Two passes when no key can be NaN:
    /// the key of the first 4 chunks of every cluster (a lower bound of its key: all terms are
    /// >= 0 and float addition is monotone), then the complete keys of the ncand smallest
    /// bounds, which set the limit, and of every other cluster whose bound does not exceed the
    /// limit (few: the limit is tight from the start). Same list, fewer chunks read.
    static constexpr std::size_t kRankStep = 2;  // chunks between the limit checks of the second pass
    void rank_clusters(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        // No key is NaN when no difference can overflow (then no square is infinite and no weight
        // multiplies an infinity by 0): |lo|, |hi|, |mean| <= max_abs_, and |q| on the used dimensions.
        double qmax = 0;
        for (std::size_t o : qr.ch.full)
            for (std::size_t l = 0; l < 8; ++l) qmax = std::max(qmax, double(std::fabs(qr.q[o + l])));
        for (std::size_t d = qr.ch.tail; d < qr.ch.dim; ++d) qmax = std::max(qmax, double(std::fabs(qr.q[d])));
        if (!(max_abs_ + qmax <= 1e18) || K <= ncand)
            rank_clusters_in_order(qr, ncand, cand);
        else
            rank_clusters_by_bounds(qr, ncand, cand);
    }

    /// The rank order: by key, then by cluster.
    static bool ranks_before(const Candidate& x, const Candidate& y) {
        return x.key < y.key || (x.key == y.key && x.cluster < y.cluster);
    }

    /// rank_clusters in one pass in cluster order (the definition).
    void rank_clusters_in_order(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        const float inf = std::numeric_limits<float>::infinity();
        for (std::size_t c = 0; c < K; ++c) {
            const float limit = cand.size() < ncand ? inf : cand.back().key;
            float lb = 0;
            const float key = cluster_key(c, qr, limit, lb);
            if (!(key < limit) && cand.size() == ncand) continue;
            std::size_t pos = cand.size();
            while (pos > 0 && cand[pos - 1].key > key) --pos;
            cand.insert(cand.begin() + std::ptrdiff_t(pos), Candidate{key, lb, c});
            if (cand.size() > ncand) cand.pop_back();
        }
    }

    /// rank_clusters in two passes (no key can be NaN, more clusters than ncand): the bounds of
    /// the first chunks, then the complete keys of the clusters whose bound can enter the list.
    void rank_clusters_by_bounds(const Query& qr, std::size_t ncand, std::vector<Candidate>& cand) const {
        const std::size_t K = std::size_t(clusters_);
        const float inf = std::numeric_limits<float>::infinity();
        const std::size_t pf = std::min<std::size_t>(qr.ch.full.size(), 4);  // the chunks every key reads first
        const std::size_t n = qr.ch.full.size();
        std::unique_ptr<detail::NnLanes[]> lanes(new detail::NnLanes[K]);  // after the first pf chunks
        std::vector<Candidate> bound(K);
        for (std::size_t c = 0; c < K; ++c) {
            detail::nn_key_chunks(boxes_, c, qr.q.data(), qr.w, qr.ch, 0, pf, std::max<std::size_t>(pf, 1), inf,
                                  lanes[c], true);
            bound[c] = Candidate{lanes[c].key(), 0.0f, c};
        }
        // the ncand smallest bounds (by bound, then cluster): their complete keys fill the list
        std::vector<Candidate> first;  // sorted, at most ncand
        first.reserve(ncand + 1);
        for (const Candidate& b : bound) {
            if (first.size() == ncand && !ranks_before(b, first.back())) continue;
            std::size_t pos = first.size();
            while (pos > 0 && ranks_before(b, first[pos - 1])) --pos;
            first.insert(first.begin() + std::ptrdiff_t(pos), b);
            if (first.size() > ncand) first.pop_back();
        }
        std::vector<char> done(K, 0);
        for (const Candidate& f : first) {
            detail::NnLanes l = lanes[f.cluster];
            detail::nn_key_chunks(boxes_, f.cluster, qr.q.data(), qr.w, qr.ch, pf, n, n, inf, l);
            float lb = 0;
            const float key = detail::nn_key_finish(boxes_, f.cluster, qr.q.data(), qr.w, qr.ch, l, lb);
            cand.push_back(Candidate{key, lb, f.cluster});
            done[f.cluster] = 1;
        }
        std::sort(cand.begin(), cand.end(), ranks_before);
        for (std::size_t c = 0; c < K; ++c) {
            const float limit = cand.back().key;
            if (done[c] || bound[c].key > limit) continue;  // its key > limit: it cannot enter
            detail::NnLanes l = lanes[c];
            if (!detail::nn_key_chunks(boxes_, c, qr.q.data(), qr.w, qr.ch, pf, n, kRankStep, limit, l)) continue;
            float lb = 0;
            const float key = detail::nn_key_finish(boxes_, c, qr.q.data(), qr.w, qr.ch, l, lb);
            const Candidate nc{key, lb, c};
            if (!ranks_before(nc, cand.back())) continue;
            std::size_t pos = cand.size() - 1;  // the last one leaves
            while (pos > 0 && ranks_before(nc, cand[pos - 1])) --pos;
            cand.pop_back();
            cand.insert(cand.begin() + std::ptrdiff_t(pos), nc);
        }
    }

    std::vector<Match> search(const float* query, const float* weights, const float* bias, std::size_t count) const {
        if (rows_ == 0) return {};
        const Query qr(*this, query, weights);
        if (mode_ == SearchMode::exact) return search_exact(qr, bias, count);
        Best best(count);
        // the 2 * probe best ranked clusters
        const std::size_t K = std::size_t(clusters_);
        const std::size_t probe = std::min(K, std::size_t(probe_));
        const std::size_t ncand = std::min(K, 2 * probe);
        std::vector<Candidate> cand;
        cand.reserve(ncand + 1);
        rank_clusters(qr, ncand, cand);
        // search them in rank order, skipping a cluster whose bound cannot beat the result so far
        std::size_t searched = 0;
        for (Candidate& cd : cand) {
            if (searched == probe) break;
            if (cd.lb > best.limit()) continue;
            scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
            cd.lb = -1;  // marks it searched
            ++searched;
        }
        if (best.m.size() < count && searched < K) search_remaining(qr, cand, bias, count, best);
        return best.m;
    }

    /// Exact mode: every row, in parallel chunks with the hook.
    std::vector<Match> search_exact(const Query& qr, const float* bias, std::size_t count) const {
        Best best(count);
        if (!parallel_ || rows_ <= detail::nn_grain_scan) {
            scan(qr, 0, rows_, bias, best);
            return best.m;
        }
        // rows in chunks, each with its own best list, merged in chunk order: the `count`
        // smallest (distance, index) pairs whatever the order (the early exit only drops rows
        // that cannot enter a chunk's list, hence not the merged one)
        const detail::Chunks chunks(rows_, detail::nn_grain_scan);
        std::vector<Best> part(chunks.count(), Best(count));
        const Status st = detail::parallel_chunks(
            parallel_, rows_, detail::nn_grain_scan,
            [&](std::size_t c, std::size_t r0, std::size_t r1) { scan(qr, r0, r1, bias, part[c]); });
        if (!st.ok()) {  // a broken hook: the serial scan
            scan(qr, 0, rows_, bias, best);
            return best.m;
        }
        for (const Best& b : part)
            for (const Match& m : b.m) best.offer(m.distance, m.index);
        return best.m;
    }

    /// Fewer rows found than asked (the bias excludes them): go on through all the clusters not
    /// searched yet (those of `cand` with lb < 0 were), in rank order.
    void search_remaining(const Query& qr, const std::vector<Candidate>& cand, const float* bias, std::size_t count,
                          Best& best) const {
        const std::size_t K = std::size_t(clusters_);
        std::vector<char> done(K, 0);
        for (const Candidate& cd : cand)
            if (cd.lb < 0) done[cd.cluster] = 1;
        std::vector<Candidate> all;
        all.reserve(K);
        for (std::size_t c = 0; c < K; ++c) {
            if (done[c]) continue;
            float lb = 0;
            const float key = cluster_key(c, qr, std::numeric_limits<float>::infinity(), lb);
            all.push_back(Candidate{key, lb, c});
        }
        std::sort(all.begin(), all.end(), ranks_before);
        for (const Candidate& cd : all) {
            if (best.m.size() >= count) break;
            scan(qr, start_[cd.cluster], start_[cd.cluster + 1], bias, best);
        }
    }

    /// The engine of build() (returns its error, never raises), after its argument checks:
    /// `max_abs` is the largest |value| of the (finite) data.
    static Expected<SearchIndex> build_impl(std::vector<float> data, std::size_t rows, int dim,
                                            const SearchIndexOptions& opt, const Context& ctx, double max_abs) {
        const std::size_t D = std::size_t(dim);
        SearchIndex ix;
        ix.mode_ = opt.mode;
        ix.rows_ = rows;
        ix.dim_ = dim;
        ix.probe_ = opt.probe_clusters;
        ix.max_abs_ = max_abs;
        ix.ones_.assign(D, 1.0f);
        ix.spread_ = detail::nn_row_spread(data, rows, D);
        if (opt.mode == SearchMode::exact) {
            ix.data_ = std::move(data);
            ix.parallel_ = ctx.parallel;
            return ix;
        }

        detail::Progress progress(&ctx.progress);
        CAMO_DETAIL_CHECK(progress.report("pca", 0.0));
        Pca pca;
        CAMO_DETAIL_ASSIGN(pca, detail::nn_fit_pca(data, rows, dim, opt));
        CAMO_DETAIL_CHECK(progress.report("pca", 1.0));
        const std::size_t P = std::size_t(pca.components);
        std::vector<float> proj;
        CAMO_DETAIL_CHECK(detail::nn_project_rows(data, rows, D, pca, ctx.parallel, proj));
        const std::size_t want =
            std::max<std::size_t>(1, std::min(std::size_t(opt.clusters), rows / std::size_t(opt.min_cluster_rows)));
        std::vector<int> label;
        std::size_t nlabels = 0;
        CAMO_DETAIL_CHECK(detail::nn_cluster_rows(proj, rows, P, want, opt, ctx, progress, label, nlabels));
        proj.clear();
        proj.shrink_to_fit();
        const std::size_t K = ix.order_clusters(label, nlabels);
        detail::nn_permute_rows(data, ix.order_, D);
        ix.data_ = std::move(data);
        CAMO_DETAIL_CHECK(ix.set_cluster_boxes(K, ctx.parallel));
        ix.clusters_ = int(K);
        ix.pca_ = std::move(pca);
        return ix;
    }

    /// Cluster c (the non-empty labels, in label order) holds positions [start_[c], start_[c+1]),
    /// its rows in original order: sets start_, order_ and position_; returns the cluster count.
    std::size_t order_clusters(const std::vector<int>& label, std::size_t nlabels) {
        const std::size_t rows = rows_;
        std::vector<std::size_t> count(nlabels, 0);
        for (int a : label) ++count[std::size_t(a)];
        std::vector<std::size_t> remap(nlabels, npos);
        std::size_t K = 0;
        start_.push_back(0);
        for (std::size_t c = 0; c < nlabels; ++c)
            if (count[c] > 0) {
                remap[c] = K++;
                start_.push_back(start_.back() + count[c]);
            }
        order_.resize(rows);
        position_.resize(rows);
        std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
        for (std::size_t i = 0; i < rows; ++i) {
            const std::size_t p = fill[remap[std::size_t(label[i])]]++;
            order_[p] = std::uint32_t(i);
            position_[i] = std::uint32_t(p);
        }
        return K;
    }

    /// The means (centroids_) and bounding boxes (boxes_) of the K clusters of the stored rows.
    Status set_cluster_boxes(std::size_t K, const ParallelFor& parallel) {
        const std::size_t D = std::size_t(dim_);
        centroids_.assign(K * D, 0.0f);
        boxes_.reset(K, D);
        return detail::parallel_chunks(
            parallel, K, detail::nn_grain_clusters, [&](std::size_t, std::size_t c0, std::size_t c1) {
                std::vector<double> sum(D);
                std::vector<float> lov(D), hiv(D);
                for (std::size_t c = c0; c < c1; ++c) {
                    float* lo = lov.data();
                    float* hi = hiv.data();
                    const float* first = data_.data() + start_[c] * D;
                    std::copy(first, first + D, lo);
                    std::copy(first, first + D, hi);
                    std::fill(sum.begin(), sum.end(), 0.0);
                    for (std::size_t p = start_[c]; p < start_[c + 1]; ++p) {
                        const float* x = data_.data() + p * D;
                        for (std::size_t d = 0; d < D; ++d) {
                            sum[d] += double(x[d]);
                            lo[d] = std::min(lo[d], x[d]);
                            hi[d] = std::max(hi[d], x[d]);
                        }
                    }
                    const double cnt = double(start_[c + 1] - start_[c]);
                    for (std::size_t d = 0; d < D; ++d) centroids_[c * D + d] = static_cast<float>(sum[d] / cnt);
                    boxes_.set(c, lo, hi, centroids_.data() + c * D);  // each chunk writes its own clusters
                }
            });
    }

    SearchMode mode_ = SearchMode::exact;
    std::size_t rows_ = 0;
    int dim_ = 0;
    int clusters_ = 0;
    int probe_ = 1;
    std::vector<float> data_;              // rows x dim, in cluster order (accelerated) or as given
    std::vector<float> ones_;              // default weights
    std::vector<double> spread_;           // per dimension: mean squared difference of two rows (2 * variance)
    std::vector<std::uint32_t> order_;     // stored position -> original row (accelerated)
    std::vector<std::uint32_t> position_;  // original row -> stored position (accelerated)
    std::vector<std::size_t> start_;       // cluster c holds positions [start_[c], start_[c+1])
    std::vector<float> centroids_;         // clusters x dim: member means
    detail::NnBoxes boxes_;                // bounding boxes and means of the clusters (chunk-major)
    double max_abs_ = 0;                   // the largest |value| of the rows
    Pca pca_;
    ParallelFor parallel_;  // exact mode: the hook of the row scan (the build's Context::parallel)
};

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_PATCH_INDEX_HPP
// #include "detail/parallel.hpp" (amalgamated)
// #include "detail/progress.hpp" (amalgamated)
// #include "detail/random.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct SynthesisOptions {
    int patch_size = 7;                           ///< odd, >= 3: the side of the patch pairs
    SearchMode search = SearchMode::accelerated;  ///< exact brute force or PCA + k-means
    int clusters = 1000;         ///< k-means clusters of the accelerated search (capped by database size)
    double pca_energy = 0.8;     ///< share of the variance the PCA keeps
    double alpha_known = 0.7;    ///< segment-map weight when the query has texture
    double covered_bonus = 4.0;  ///< prefer sources under the figures: subtracted from their distance
    /// Prefer sources near the figures: added to a source's distance, per image diagonal of its
    /// distance to the nearest figure pixel (0: anywhere is as good; the sky across the image
    /// then dresses a figure on a cliff in the sky's texture).
    double distance_penalty = 24.0;
    double coherence = 0.25;                ///< take a neighbour-continuing source if within (1 + c) of the best match
    std::size_t max_database_rows = 24000;  ///< database size cap (rows are subsampled evenly beyond it)
    int boundary_stride = 1;                ///< sampling step along background segment boundaries
    int interior_stride = 4;                ///< sampling step inside background segments
    bool seams = true;                      ///< min-cut seams (false: new pixels only, no seam optimisation)
    bool stage_images = true;               ///< fill SynthesisResult::scaffold and ::seams (false: leave them empty)
    int seam_sweeps = 1;  ///< global seam refinement: expansion sweeps over the pasted offsets (0: off; a second sweep
                          ///< lowers the energy by only 2-4% more)
    double map_weight = 2.0;  ///< refinement: cost per pixel and L* unit of segment-map mismatch
    /// Texture energy kept (issue #18): each source window's L* standard deviation is compared
    /// with the one the background has around the region (interpolated inwards), at this cost
    /// per squared L* unit (the segment map's mismatch costs alpha_known per squared L* unit).
    /// Without it the fill drifts to smooth sources, whose uniform map level matches a figure
    /// segment's uniform target best: a blurry patch among sharp stones. 0 = off (the paper).
    double texture_weight = 0.0;
    /// Keep foreign colours out: added to a source's distance, per share of its window's pixels
    /// whose colour (a*, b*) the background around the region does not have (ForeignColours).
    /// Without it a bright target on a grey cliff takes the brightest source whatever its colour:
    /// a piece of blue sky or green leaves in the rock (issue #18: on the cliff at easy the share of
    /// foreign pixels in the fill went from 0.5-2.3% to 0.1-0.3% over four seeds, the texture
    /// unchanged on the other scenes). 0 = off (the paper).
    double foreign_penalty = 60.0;
    /// Keep smooth pieces out of a textured place (issue #18): added to a source's distance, in
    /// the share by which its window's L* spread (standard deviation over the patch) falls short
    /// of smooth_below times the median, over the region, of the spread the background has
    /// around it (carried inwards as for texture_weight): smooth_penalty x max(0, 1 - spread /
    /// (smooth_below x median)). A figure segment's uniform map level draws the fill to the
    /// smoothest sources of that level: on the bundled sample, flat grey pieces of the water
    /// in the rock. With several figures, one median over all of them. Not for the queries of
    /// SynthesisInput::keep_smooth (camouflage(): a face at easy). 0 = off (the paper).
    double smooth_penalty = 60.0;
    double smooth_below = 0.5;  ///< in [0, 1]: the share of that median below which a source is smooth (0: off)
    /// Structure scale (issue #18), in [1, 8]: 1 = the paper (pieces of patch_size pixels). f > 1
    /// runs the fill on the background and maps box-averaged f x f (pieces of f * patch_size
    /// pixels, so a stone or a tuft of grass is copied whole, not as a smudge of 7x7 fragments),
    /// copies every pixel at full resolution from the source its block took, fills the pixels of
    /// SynthesisInput::detail again at full resolution, and refines the seams at full resolution
    /// among the pieces' offsets. The database is built on the coarse images then (and a second
    /// one at full resolution for the detail pixels).
    int structure_scale = 1;
    /// The luminance map matched at this scale (issue #18): both maps blurred by a Gaussian of this
    /// standard deviation in pixels before the matching and the seam refinement's map term (three
    /// box passes per axis). 0 = the paper: pixel by pixel, which on stones or grass draws the fill
    /// to pieces of one map level and so to a smudge without the gaps between them. In [0, 256].
    double map_sigma = 0;
    /// With structure_scale > 1 (issue #18): the full-resolution seam refinement switches only
    /// pixels within this many pixels (Chebyshev) of a seam of the scaled fill; the rest keep the
    /// piece they were copied from. 0: every pixel a move reaches. On the gallery's five scenes at
    /// scale (seeds 1-4, 60 results) 3 made the fill's texture score better by over 0.05 on 20 and
    /// worse on 7 (the mean of the gravel at easy 1.27 -> 1.18), the refinement's work 15% less at
    /// 512^2; 2 loosened the cliff's outline at easy (1.17), 6 and f won less. In [0, 1024].
    int seam_band = 3;
    std::uint64_t seed = 1;
    // The Context (the last argument of build_patch_database() and synthesize()): its progress
    // gets the stages "patch database", "pca", "kmeans", "synthesis" and "seams"; its parallel
    // hook runs the database's rows and search index, and synthesize()'s output rows. The same
    // bytes with or without it.
};

/// Checks every rule of the options (returns the error, never raises): those synthesize() and
/// build_patch_database() check first, and search and pca_energy (the search index's). With a
/// prefix p the fields are named "p.field" (camouflage() passes "synthesis").
inline Status check(const SynthesisOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? prefix : prefix + ".";
    if (o.patch_size < 3 || o.patch_size % 2 == 0 || o.patch_size > 15)
        return detail::error(Errc::invalid_argument, p, "patch_size = ", o.patch_size,
                             " is not allowed: must be odd and in [3, 15]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "alpha_known").c_str(), o.alpha_known, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "covered_bonus").c_str(), o.covered_bonus, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "distance_penalty").c_str(), o.distance_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "map_weight").c_str(), o.map_weight, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "texture_weight").c_str(), o.texture_weight, 0.0, 1e3));
    CAMO_DETAIL_CHECK(detail::check_range((p + "foreign_penalty").c_str(), o.foreign_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "smooth_penalty").c_str(), o.smooth_penalty, 0.0, 1e6));
    CAMO_DETAIL_CHECK(detail::check_range((p + "smooth_below").c_str(), o.smooth_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "map_sigma").c_str(), o.map_sigma, 0.0, 256.0));
    if (o.seam_band < 0 || o.seam_band > 1024)
        return detail::error(Errc::invalid_argument, p, "seam_band = ", o.seam_band,
                             " is not allowed: must be in [0, 1024]");
    if (o.structure_scale < 1 || o.structure_scale > 8)
        return detail::error(Errc::invalid_argument, p, "structure_scale = ", o.structure_scale,
                             " is not allowed: must be in [1, 8]");
    if (o.seam_sweeps < 0)
        return detail::error(Errc::invalid_argument, p, "seam_sweeps = ", o.seam_sweeps,
                             " is not allowed: must be >= 0");
    CAMO_DETAIL_CHECK(detail::check_range((p + "coherence").c_str(), o.coherence, 0.0, 10.0));
    if (o.clusters < 1)
        return detail::error(Errc::invalid_argument, p, "clusters = ", o.clusters,
                             " is not allowed: must be at least 1");
    if (o.boundary_stride < 1 || o.interior_stride < 1)
        return detail::error(Errc::invalid_argument, p, "boundary_stride = ", o.boundary_stride, ", ", p,
                             "interior_stride = ", o.interior_stride,
                             " are not allowed: sampling strides must be at least 1");
    if (o.max_database_rows < 16)
        return detail::error(Errc::invalid_argument, p, "max_database_rows = ", o.max_database_rows,
                             " is not allowed: must be at least 16");
    if (o.search != SearchMode::exact && o.search != SearchMode::accelerated)
        return detail::error(Errc::invalid_argument, p, "search = ", static_cast<int>(o.search),
                             " is not allowed: must be SearchMode::exact or SearchMode::accelerated");
    if (!std::isfinite(o.pca_energy) || !(o.pca_energy > 0) || o.pca_energy > 1)
        return detail::error(Errc::invalid_argument, p, "pca_energy = ", detail::num(o.pca_energy),
                             " is not allowed: must be a finite number in (0, 1]");
    return Status();
}

struct SynthesisInput {
    ConstImageView<std::uint8_t> background_rgb;  ///< 3 or 4 channels (sources are copied from here)
    ConstImageView<float> background_lab;         ///< 3 channels, same size
    ConstImageView<float> background_map;         ///< segment-map luminance of the whole background (uncovered)
    ConstImageView<float> target_map;     ///< wanted map: optimised figure map inside region, background map outside
    ConstImageView<std::uint8_t> region;  ///< nonzero: pixels to synthesise (all figures)
    /// Optional, same size: region pixels that keep the full resolution and the map as it is
    /// when structure_scale > 1 (a figure's key features: eyes, nose and mouth on a face). After
    /// the coarse fill they are synthesised again with patch_size pieces against the unblurred
    /// map. Empty: none.
    ConstImageView<std::uint8_t> detail;
    /// Optional, same size: region pixels whose windows may take smooth sources (no
    /// SynthesisOptions::smooth_penalty for their queries). camouflage() marks the figures at
    /// easy whose key features are a large share of them: a face is found by its smooth skin and
    /// flat eyes. Empty: none.
    ConstImageView<std::uint8_t> keep_smooth;
};

struct SynthesisResult {
    Image<std::uint8_t> image;       ///< composite: background with the region synthesised (3 channels)
    Image<std::int32_t> provenance;  ///< source pixel index y*width+x for region pixels, -1 elsewhere
    Image<std::uint8_t> scaffold;    ///< stage image: the scaffold alone over a dimmed background
    Image<std::uint8_t> seams;       ///< stage image: seams between copied pieces, drawn in red
    std::size_t database_rows = 0;
    int clusters = 0;
    std::size_t scaffold_patches = 0, interior_patches = 0, coherent_patches = 0;
    double mean_match_distance = 0;
};

namespace detail {

/// The state of one synthesis run. The per-pixel state of the target lives in a box: the
/// region's bounding box grown by r + 2 pixels and clamped to the image. It holds every pixel
/// that a query window, a seam grid (window + ring) or a seam-refinement move (windows grown by
/// 2) around a region pixel can touch, so a lookup at such a pixel never leaves it; pixels
/// outside the box are never region pixels. Image-wide data (lab, maps) is indexed y*w+x.
struct SynthState {
    int w = 0, h = 0, P = 7, r = 3;
    const float* lab = nullptr;            // packed 3 channels, whole image
    const float* bmap = nullptr;           // packed, whole image
    const float* tmap = nullptr;           // packed, whole image
    const float* energy = nullptr;         // whole image: L* sd of the window centred there (texture_weight > 0)
    const float* tenergy = nullptr;        // whole image: the energy wanted there (inside the region)
    int bx = 0, by = 0, bw = 0, bh = 0;    // the box [bx, bx + bw) x [by, by + bh)
    std::vector<std::uint8_t> region;      // box: 1 = to synthesise
    std::vector<std::int32_t> prov;        // box: source index y*w+x, -1 unknown / outside the region
    std::vector<std::int32_t> offx, offy;  // box: source offset (prov - pixel) of known region pixels, else 0
    // Structure scale with detail pixels (SynthesisInput::detail): box, 1 = a detail pixel, whose
    // seam refinement reads the maps as they are (sharp_bmap, sharp_tmap) instead of bmap, tmap.
    std::vector<std::uint8_t> detail;
    const float* sharp_bmap = nullptr;
    const float* sharp_tmap = nullptr;

    std::size_t gi(int x, int y) const { return std::size_t(y) * std::size_t(w) + std::size_t(x); }
    std::size_t li(int x, int y) const { return std::size_t(y - by) * std::size_t(bw) + std::size_t(x - bx); }
    /// Sets the box to the bounding box [x0, x1] x [y0, y1] grown by `margin` (clamped) and clears
    /// region and prov.
    void set_box(int x0, int y0, int x1, int y1, int margin) {
        bx = std::max(0, x0 - margin);
        by = std::max(0, y0 - margin);
        bw = std::min(w - 1, x1 + margin) - bx + 1;
        bh = std::min(h - 1, y1 + margin) - by + 1;
        const std::size_t n = std::size_t(bw) * std::size_t(bh);
        region.assign(n, 0);
        prov.assign(n, -1);
        offx.assign(n, 0);
        offy.assign(n, 0);
    }
    /// Gives region pixel (x, y) the source at offset (ox, oy).
    void set_source(std::size_t l, int x, int y, int ox, int oy) {
        prov[l] = static_cast<std::int32_t>(gi(x + ox, y + oy));
        offx[l] = ox;
        offy[l] = oy;
    }
};

/// Builds the query vector and weights of the window centred at region pixel (cx, cy): the
/// target map everywhere, the known texture (outside the region: the background itself) where it
/// exists. Layout: P*P segment-map values, then P*P*3 Lab values. Returns the number of known
/// pixels.
inline int build_query(const SynthState& s, int cx, int cy, double alpha_known, float* q, float* wts,
                       double texture_weight = 0) {
    const int P = s.P, r = s.r, n = P * P;
    // where each window pixel's texture comes from: nullptr = unknown or outside the image
    const float* tex[15 * 15];
    int known = 0, inside = 0;
    const int xa = std::max(0, cx - r) - (cx - r), xb = std::min(s.w - 1, cx + r) - (cx - r);  // in-image columns
    for (int gy = 0; gy < P; ++gy) {
        const int y = cy - r + gy;
        const bool row_in = y >= 0 && y < s.h;
        for (int gx = 0; gx < P; ++gx) tex[gy * P + gx] = nullptr;
        if (!row_in) continue;
        inside += xb - xa + 1;
        const std::size_t l0 = s.li(cx - r + xa, y);
        for (int gx = xa; gx <= xb; ++gx) {
            const std::size_t l = l0 + std::size_t(gx - xa);
            const float* t = !s.region[l] ? s.lab + 3 * s.gi(cx - r + gx, y)
                                          : (s.prov[l] < 0 ? nullptr : s.lab + 3 * std::size_t(s.prov[l]));
            tex[gy * P + gx] = t;
            known += t != nullptr;
        }
    }
    // the weights as the unit weights (1 where there is a value, else 0) times these
    const double alpha = known ? alpha_known : 1.0;
    const float ws = static_cast<float>(alpha / std::max(1, inside));
    const float wt = known ? static_cast<float>((1.0 - alpha) / (3.0 * known)) : 0.0f;
    for (int gy = 0; gy < P; ++gy) {
        const int y = cy - r + gy;
        const bool row_in = y >= 0 && y < s.h;
        for (int gx = 0; gx < P; ++gx) {
            const int k = gy * P + gx;
            float* qt = q + n + 3 * k;
            float* wk = wts + n + 3 * k;
            const bool in = row_in && gx >= xa && gx <= xb;
            q[k] = in ? s.tmap[s.gi(cx - r + gx, y)] : 0.0f;
            wts[k] = in ? 1.0f * ws : 0.0f * ws;
            const float* t = tex[k];
            if (t) {
                qt[0] = t[0], qt[1] = t[1], qt[2] = t[2];
                wk[0] = wk[1] = wk[2] = 1.0f * wt;
            } else {
                qt[0] = qt[1] = qt[2] = 0;
                wk[0] = wk[1] = wk[2] = 0.0f * wt;
            }
        }
    }
    if (s.energy) {  // the texture energy wanted at the window's centre
        q[4 * n] = s.tenergy[s.gi(cx, cy)];
        wts[4 * n] = static_cast<float>(texture_weight);
    }
    return known;
}

/// The patch-pair vector of the background window centred at (cx, cy) (fully inside).
inline void build_row(const SynthState& s, int cx, int cy, float* v) {
    const int P = s.P, r = s.r, n = P * P;
    for (int dy = -r; dy <= r; ++dy) {
        const std::size_t i0 = s.gi(cx - r, cy + dy);
        const float* bm = s.bmap + i0;
        const float* lb = s.lab + 3 * i0;
        float* vm = v + (dy + r) * P;
        float* vl = v + n + 3 * (dy + r) * P;
        for (int k = 0; k < P; ++k) vm[k] = bm[k];
        for (int k = 0; k < 3 * P; ++k) vl[k] = lb[k];
        if (s.energy) v[4 * n] = s.energy[s.gi(cx, cy)];
    }
}

/// The weighted distance sum_k w_k (v_k - q_k)^2 (in double, k in order) of the patch-pair vector
/// v of the background window centred at (cx, cy) (fully inside; build_row's layout, read from
/// the images). The partial sums only grow (every term is >= 0 or NaN); once stop(partial) holds
/// the sum so far is returned with `complete` false.
template <class Stop>
double window_distance(const SynthState& s, int cx, int cy, const float* q, const float* w, Stop&& stop,
                       bool& complete) {
    const int P = s.P, r = s.r, n = P * P;
    double d = 0;
    complete = false;
    for (int dy = -r; dy <= r; ++dy) {
        const float* bm = s.bmap + s.gi(cx - r, cy + dy);
        const int k0 = (dy + r) * P;
        for (int k = 0; k < P; ++k) {
            const double t = double(bm[k]) - double(q[k0 + k]);
            d += double(w[k0 + k]) * t * t;
        }
    }
    if (stop(d)) return d;
    for (int dy = -r; dy <= r; ++dy) {
        const float* lb = s.lab + 3 * s.gi(cx - r, cy + dy);
        const int k0 = n + 3 * (dy + r) * P;
        for (int k = 0; k < 3 * P; ++k) {
            const double t = double(lb[k]) - double(q[k0 + k]);
            d += double(w[k0 + k]) * t * t;
        }
        if (dy < r && stop(d)) return d;
    }
    if (s.energy) {
        const double t = double(s.energy[s.gi(cx, cy)]) - double(q[4 * n]);
        d += double(w[4 * n]) * t * t;
    }
    complete = true;
    return d;
}

struct PasteRecord {
    int tx, ty;  ///< window centre in the target
    int ox, oy;  ///< source offset
};

/// |I(p + a) - I(p + b)| in CIELab (Euclidean), or 1e3 when p + a or p + b is outside the image.
inline double seam_term(const SynthState& s, int px, int py, int ax, int ay, int bx, int by) {
    const int xa = px + ax, ya = py + ay, xb = px + bx, yb = py + by;
    if (xa < 0 || ya < 0 || xa >= s.w || ya >= s.h || xb < 0 || yb < 0 || xb >= s.w || yb >= s.h) return 1e3;
    const float* A = s.lab + 3 * s.gi(xa, ya);
    const float* B = s.lab + 3 * s.gi(xb, yb);
    double d2 = 0;
    for (int ch = 0; ch < 3; ++ch) d2 += double(A[ch] - B[ch]) * double(A[ch] - B[ch]);
    return std::sqrt(d2);
}

/// Seam cost of neighbours p, q (pixel indices) carrying offsets a and b (Kwatra et al. 2003):
/// |I(p+a) - I(p+b)| + |I(q+a) - I(q+b)| in CIELab; 0 when a == b.
inline double seam_cost(const SynthState& s, int px, int py, int qx, int qy, int ax, int ay, int bx, int by) {
    if (ax == bx && ay == by) return 0.0;
    double c = 1e-3;
    c += seam_term(s, px, py, ax, ay, bx, by);
    c += seam_term(s, qx, qy, ax, ay, bx, by);
    return c;
}

/// Global seam optimisation after the greedy fill (refine_seams() below): alpha-expansion over
/// the offsets that were pasted, each move restricted to the windows that used that offset. Its
/// steps: group_offsets() (the labels and their windows), collect_candidates() (the pixels each
/// move may switch), then per sweep and label expand() (gather_members(), add_member_terms() per
/// member, the cut and the switch).
struct SeamRefiner {
    SynthState& s;
    const SynthesisOptions& o;
    const int w, h, r;
    // distinct offsets in first-use order, with their windows
    std::vector<std::pair<int, int>> labels;
    std::vector<std::vector<int>> windows;  // indices into pastes
    // Per label: the region pixels its windows (grown by 2) reach whose source at that label's
    // offset is inside the image, in first-visit order (windows in order, each in raster order).
    // A move takes those whose offset is not already the label, in that order. The lists depend
    // on nothing that changes, so they are collected once.
    std::vector<std::int32_t> cand_start, cand, cand_x, cand_y;  // box index, coordinates
    std::vector<int> node;                      // box: the node of a member of the current move, else -1
    std::vector<std::int32_t> members, mx, my;  // box index and coordinates of each node
    std::vector<double> sterm;                  // per node: |I(p + c_p) - I(p + a)|
    MaxFlow<double> g;

    const std::vector<std::uint8_t>* band;  // box: the pixels a move may switch (null: all)

    SeamRefiner(SynthState& state, const SynthesisOptions& options, const std::vector<std::uint8_t>* b)
        : s(state), o(options), w(state.w), h(state.h), r(state.r), band(b) {}

    /// labels: the distinct pasted offsets in first-use order; windows: the pastes of each.
    void group_offsets(const std::vector<PasteRecord>& pastes) {
        std::vector<std::pair<std::pair<int, int>, int>> keyed;
        keyed.reserve(pastes.size());
        for (std::size_t i = 0; i < pastes.size(); ++i) keyed.push_back({{pastes[i].ox, pastes[i].oy}, int(i)});
        std::stable_sort(keyed.begin(), keyed.end(),
                         [](const std::pair<std::pair<int, int>, int>& a,
                            const std::pair<std::pair<int, int>, int>& b) { return a.first < b.first; });
        std::vector<std::pair<int, int>> first_use;  // (first paste index, group index)
        std::vector<std::vector<int>> groups;
        for (std::size_t i = 0; i < keyed.size();) {
            std::size_t j = i;
            std::vector<int> group;
            while (j < keyed.size() && keyed[j].first == keyed[i].first) group.push_back(keyed[j++].second);
            first_use.push_back({group.front(), int(labels.size())});
            labels.push_back(keyed[i].first);
            groups.push_back(std::move(group));
            i = j;
        }
        std::sort(first_use.begin(), first_use.end());
        std::vector<std::pair<int, int>> l2;
        l2.reserve(labels.size());
        windows.reserve(labels.size());
        for (const auto& f : first_use) {
            l2.push_back(labels[std::size_t(f.second)]);
            windows.push_back(std::move(groups[std::size_t(f.second)]));
        }
        labels.swap(l2);
    }

    /// cand_start, cand, cand_x, cand_y: the candidate pixels of every label's moves.
    void collect_candidates(const std::vector<PasteRecord>& pastes) {
        cand_start.assign(labels.size() + 1, 0);
        std::vector<std::uint32_t> seen(s.region.size(), 0);
        const int reach = r + 2;
        for (std::size_t L = 0; L < labels.size(); ++L) {
            const int ax = labels[L].first, ay = labels[L].second;
            const std::uint32_t tag = static_cast<std::uint32_t>(L + 1);
            for (int pi : windows[L]) {
                const PasteRecord& pr = pastes[std::size_t(pi)];
                const int xa = std::max({0, pr.tx - reach, -ax}), xb = std::min({w - 1, pr.tx + reach, w - 1 - ax});
                const int ya = std::max({0, pr.ty - reach, -ay}), yb = std::min({h - 1, pr.ty + reach, h - 1 - ay});
                for (int y = ya; y <= yb; ++y) {
                    std::size_t l = s.li(xa, y);
                    for (int x = xa; x <= xb; ++x, ++l) {
                        if (!s.region[l] || seen[l] == tag || (band && !(*band)[l])) continue;
                        seen[l] = tag;
                        cand.push_back(static_cast<std::int32_t>(l));
                        cand_x.push_back(x);
                        cand_y.push_back(y);
                    }
                }
            }
            cand_start[L + 1] = static_cast<std::int32_t>(cand.size());
        }
    }

    double data_cost(int x, int y, int ox, int oy) const {
        const int sx = x + ox, sy = y + oy;
        if (sx < 0 || sy < 0 || sx >= w || sy >= h) return 1e9;
        const bool sharp = !s.detail.empty() && s.detail[s.li(x, y)];
        const float* bm = sharp ? s.sharp_bmap : s.bmap;
        const float* tm = sharp ? s.sharp_tmap : s.tmap;
        return o.map_weight * std::fabs(double(bm[s.gi(sx, sy)]) - double(tm[s.gi(x, y)]));
    }

    /// The members of label L's move: its candidates whose offset is not (ax, ay) yet, numbered in
    /// `node`, with their seam terms. Returns whether there is any.
    bool gather_members(std::size_t L, int ax, int ay) {
        members.clear();
        mx.clear();
        my.clear();
        sterm.clear();
        for (std::int32_t k = cand_start[L]; k < cand_start[L + 1]; ++k) {
            const std::size_t l = std::size_t(cand[std::size_t(k)]);
            if (s.offx[l] == ax && s.offy[l] == ay) continue;
            node[l] = int(members.size());
            members.push_back(static_cast<std::int32_t>(l));
            const int x = cand_x[std::size_t(k)], y = cand_y[std::size_t(k)];
            mx.push_back(x);
            my.push_back(y);
            sterm.push_back(seam_term(s, x, y, s.offx[l], s.offy[l], ax, ay));
        }
        return !members.empty();
    }

    /// The terms of member m in the move to offset (ax, ay): its data costs, the seam costs to its
    /// fixed neighbours and the pair terms with the members after it.
    void add_member_terms(std::size_t m, int ax, int ay) {
        // the current offset of every box pixel (0 outside the region and where nothing is known)
        const std::vector<std::int32_t>& offx = s.offx;
        const std::vector<std::int32_t>& offy = s.offy;
        const std::ptrdiff_t bws = s.bw;
        const std::size_t i = std::size_t(members[m]);
        const int x = mx[m], y = my[m];
        const int cx = offx[i], cy = offy[i];
        const double sp = sterm[m];
        double keep = data_cost(x, y, cx, cy), sw = data_cost(x, y, ax, ay);
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& d : nb) {
            const int qx = x + d[0], qy = y + d[1];
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const std::size_t q = std::size_t(std::ptrdiff_t(i) + d[0] + d[1] * bws);
            const int dx = offx[q], dy = offy[q];
            const bool same = dx == cx && dy == cy;
            if (node[q] >= 0) {
                if (node[q] < int(m)) continue;  // each pair once
                const double sq = sterm[std::size_t(node[q])];
                // E00 = V(c_p, c_q), E01 = V(c_p, a), E10 = V(a, c_q), E11 = 0
                double A = 0.0, Bc = 1e-3, C = 1e-3;
                if (!same) {
                    A += 1e-3;
                    A += seam_term(s, x, y, cx, cy, dx, dy);
                    A += seam_term(s, qx, qy, cx, cy, dx, dy);
                }
                Bc += sp;
                Bc += same ? sq : seam_term(s, qx, qy, cx, cy, ax, ay);
                C += same ? sp : seam_term(s, x, y, ax, ay, dx, dy);
                C += sq;
                const int u = int(m), v = node[q];
                // E = A + (C - A) x_u + (0 - C) x_v + (B + C - A) (1 - x_u) x_v
                if (C - A > 0)
                    g.add_tweights(u, C - A, 0.0);
                else
                    g.add_tweights(u, 0.0, A - C);
                g.add_tweights(v, 0.0, C);  // -C x_v == C (1 - x_v) - C
                const double e = Bc + C - A;
                g.add_edge(u, v, e > 0 ? e : 0.0, 0.0);
                continue;
            }
            // fixed neighbour
            if (!same) {
                double c = 1e-3;
                c += seam_term(s, x, y, cx, cy, dx, dy);
                c += seam_term(s, qx, qy, cx, cy, dx, dy);
                keep += c;
            }
            if (dx != ax || dy != ay) {
                double c = 1e-3;
                c += same ? sp : seam_term(s, x, y, ax, ay, dx, dy);
                c += seam_term(s, qx, qy, ax, ay, dx, dy);
                sw += c;
            }
        }
        g.add_tweights(int(m), sw, keep);  // (paid if switched, paid if kept)
    }

    /// The expansion move of label L: the members switch to its offset where the cut says so.
    void expand(std::size_t L) {
        const int ax = labels[L].first, ay = labels[L].second;
        if (!gather_members(L, ax, ay)) return;
        g.clear();
        g.add_node(int(members.size()));
        // x = 0 keeps the current offset (source side), x = 1 switches to alpha (sink side).
        // Seam costs as seam_cost() computes them (1e-3 + the term at p + the term at q), with
        // the terms that are known already taken from sterm (the terms are symmetric in the
        // two offsets, bit for bit).
        for (std::size_t m = 0; m < members.size(); ++m) add_member_terms(m, ax, ay);
        Expected<double> f = g.try_solve();
        const bool solved = f.ok();
        for (std::size_t m = 0; m < members.size(); ++m) {
            const std::size_t i = std::size_t(members[m]);
            if (solved && !g.on_source_side(int(m))) s.set_source(i, mx[m], my[m], ax, ay);
            node[i] = -1;
        }
    }

    void run(const std::vector<PasteRecord>& pastes) {
        group_offsets(pastes);
        node.assign(s.region.size(), -1);
        collect_candidates(pastes);
        for (int sweep = 0; sweep < o.seam_sweeps; ++sweep)
            for (std::size_t L = 0; L < labels.size(); ++L) expand(L);
    }
};

/// Global seam optimisation after the greedy fill: alpha-expansion over the offsets that were
/// pasted, each move restricted to the windows that used that offset (dilated by the patch
/// radius). Energy: sum over region pixels of map_weight * |S_B(p + o_p) - T(p)| plus the seam
/// cost of every 4-neighbour pair (pixels outside the region keep offset 0: the real background).
/// The seam cost obeys the triangle inequality, so every expansion move is an exact min-cut and
/// the energy never rises.
inline void refine_seams(SynthState& s, const std::vector<PasteRecord>& pastes, const SynthesisOptions& o,
                         const std::vector<std::uint8_t>* band = nullptr) {
    SeamRefiner(s, o, band).run(pastes);
}

/// The box pixels within Chebyshev distance d of a seam of s's labelling: a 4-neighbour pair of
/// box pixels with different offsets (pixels outside the region have offset 0, the background).
inline std::vector<std::uint8_t> seam_band(const SynthState& s, int d) {
    const int bw = s.bw, bh = s.bh;
    const std::size_t n = std::size_t(bw) * std::size_t(bh);
    std::vector<std::uint8_t> seam(n, 0), row(n, 0), band(n, 0);
    for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (x + 1 < bw && (s.offx[l] != s.offx[l + 1] || s.offy[l] != s.offy[l + 1])) seam[l] = seam[l + 1] = 1;
            const std::size_t u = l + std::size_t(bw);
            if (y + 1 < bh && (s.offx[l] != s.offx[u] || s.offy[l] != s.offy[u])) seam[l] = seam[u] = 1;
        }
    for (int y = 0; y < bh; ++y) {  // dilation: rows, then columns, by running distances
        const std::size_t l0 = std::size_t(y) * std::size_t(bw);
        int last = -(1 << 20);
        for (int x = 0; x < bw; ++x) {
            if (seam[l0 + std::size_t(x)]) last = x;
            if (x - last <= d) row[l0 + std::size_t(x)] = 1;
        }
        last = 1 << 20;
        for (int x = bw - 1; x >= 0; --x) {
            if (seam[l0 + std::size_t(x)]) last = x;
            if (last - x <= d) row[l0 + std::size_t(x)] = 1;
        }
    }
    for (int x = 0; x < bw; ++x) {
        int last = -(1 << 20);
        for (int y = 0; y < bh; ++y) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (row[l]) last = y;
            if (y - last <= d) band[l] = 1;
        }
        last = 1 << 20;
        for (int y = bh - 1; y >= 0; --y) {
            const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
            if (row[l]) last = y;
            if (last - y <= d) band[l] = 1;
        }
    }
    return band;
}

}  // namespace detail

/// What a pixel of a seam grid may do.
enum class SeamConstraint : std::uint8_t {
    free,     ///< the cut decides: old (A) or new (B)
    force_a,  ///< keeps A (already there and fixed)
    force_b,  ///< takes B (nothing there yet)
    absent    ///< not part of the grid (no pixel, no cost)
};

namespace detail {

/// Reusable buffers of min_cut_seam_into.
struct SeamScratch {
    std::vector<double> diff;
    std::vector<int> node;
    std::vector<std::uint8_t> out;  ///< the labels of the last call
};

/// The cut of min_cut_seam_into from the differences |A(p) - B(p)| (`diff`, read only where a
/// free pixel or a neighbour of one is).
inline Status min_cut_seam_graph(const double* diff, const SeamConstraint* con, int w, int h, MaxFlow<double>& g,
                                 SeamScratch& sc) {
    const std::size_t n = std::size_t(w) * std::size_t(h);
    sc.out.assign(n, 0);
    sc.node.assign(n, -1);
    int* node = sc.node.data();
    std::uint8_t* out = sc.out.data();
    int nodes = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (con[i] == SeamConstraint::force_b) out[i] = 1;
        if (con[i] == SeamConstraint::free) node[i] = nodes++;
    }
    if (nodes == 0) return Status();
    g.clear();
    g.add_node(nodes);
    // source side = A, sink side = B; the 1e-9 keeps ties deterministic (prefer A)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t p = std::size_t(y) * std::size_t(w) + std::size_t(x);
            if (con[p] == SeamConstraint::absent) continue;
            const std::size_t nb[2] = {x + 1 < w ? p + 1 : p, y + 1 < h ? p + std::size_t(w) : p};
            for (const std::size_t q : nb) {
                if (q == p || con[q] == SeamConstraint::absent) continue;
                const int u = node[p], v = node[q];
                if (u < 0 && v < 0) continue;  // two forced pixels: no cost to cut
                const double cost = diff[p] + diff[q];
                if (u >= 0 && v >= 0) {
                    g.add_edge(u, v, cost, cost);
                } else {
                    const int f = u >= 0 ? u : v;
                    const SeamConstraint other = u >= 0 ? con[q] : con[p];
                    // a free pixel next to a forced one pays the cost if it takes the other label
                    if (other == SeamConstraint::force_a)
                        g.add_tweights(f, cost, 0.0);
                    else
                        g.add_tweights(f, 0.0, cost);
                }
            }
        }
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) g.add_tweights(node[i], 1e-9, 0.0);
    Expected<double> f = g.try_solve();
    if (!f.ok()) return f.status();
    for (std::size_t i = 0; i < n; ++i)
        if (node[i] >= 0) out[i] = g.on_source_side(node[i]) ? 0 : 1;
    return Status();
}

/// min_cut_seam (below) on checked arguments, into sc.out, with the graph g (cleared first).
inline Status min_cut_seam_into(const float* a, const float* b, const SeamConstraint* con, int w, int h, int channels,
                                MaxFlow<double>& g, SeamScratch& sc) {
    const std::size_t n = std::size_t(w) * std::size_t(h);
    sc.diff.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (con[i] == SeamConstraint::absent) continue;  // its difference is never used
        double d2 = 0;
        for (int c = 0; c < channels; ++c) {
            const double t = double(a[i * std::size_t(channels) + std::size_t(c)]) -
                             double(b[i * std::size_t(channels) + std::size_t(c)]);
            d2 += t * t;
        }
        sc.diff[i] = std::sqrt(d2);
    }
    return min_cut_seam_graph(sc.diff.data(), con, w, h, g, sc);
}

/// min_cut_seam (below) on checked arguments (returns its error, never raises).
inline Expected<std::vector<std::uint8_t>> min_cut_seam_impl(const float* a, const float* b, const SeamConstraint* con,
                                                             int w, int h, int channels, MaxFlow<double>* scratch) {
    MaxFlow<double> own;
    SeamScratch sc;
    CAMO_DETAIL_CHECK(min_cut_seam_into(a, b, con, w, h, channels, scratch ? *scratch : own, sc));
    return std::move(sc.out);
}

}  // namespace detail

/// The min-cut seam of Kwatra et al. 2003 between an old patch A and a new patch B over a
/// w x h grid of `channels`-channel pixels (row-major, a and b hold w*h*channels floats): a
/// labelling (0 = A, 1 = B) of the free pixels that minimises the sum, over 4-neighbour pairs
/// (p, q) that end up with different labels, of |A(p) - B(p)| + |A(q) - B(q)| (Euclidean norm
/// over the channels). Forced pixels keep their label; absent ones take no part. Returns one
/// label per grid pixel (forced and absent pixels: their label, absent = 0). `scratch` may
/// pass a MaxFlow to reuse its memory.
inline Expected<std::vector<std::uint8_t>> min_cut_seam(const float* a, const float* b, const SeamConstraint* con,
                                                        int w, int h, int channels,
                                                        detail::MaxFlow<double>* scratch = nullptr) {
    if (w < 1 || h < 1 || channels < 1)
        return detail::raise(detail::error(Errc::invalid_argument, "seam grid of ", w, "x", h, "x", channels,
                                           " is not allowed: all sizes must be at least 1"));
    if (!a || !b || !con) return detail::raise(detail::error(Errc::invalid_argument, "seam grid data is null"));
    return detail::raise(detail::min_cut_seam_impl(a, b, con, w, h, channels, scratch));
}

/// Checks the inputs of synthesize().
inline Status validate(const SynthesisInput& in, const SynthesisOptions& o) {
    CAMO_DETAIL_CHECK(detail::check_view("background_rgb", in.background_rgb, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_DETAIL_CHECK(detail::check_view("background_map", in.background_map, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("target_map", in.target_map, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("region", in.region, 1u << 1));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background_rgb", in.background_rgb, "background_lab", in.background_lab));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background_rgb", in.background_rgb, "background_map", in.background_map));
    CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "target_map", in.target_map));
    CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "region", in.region));
    if (!in.detail.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view("detail", in.detail, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "detail", in.detail));
    }
    if (!in.keep_smooth.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view("keep_smooth", in.keep_smooth, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("background_rgb", in.background_rgb, "keep_smooth", in.keep_smooth));
    }
    CAMO_DETAIL_CHECK(check(o));
    if (o.patch_size > in.background_rgb.width() || o.patch_size > in.background_rgb.height())
        return detail::error(Errc::invalid_argument, "patch_size = ", o.patch_size, " is larger than the ",
                             in.background_rgb.width(), "x", in.background_rgb.height(), " background");
    if (count_nonzero(in.region) == 0)
        return detail::error(Errc::empty_input, "region has no pixel: nothing to synthesise");
    return Status();
}

/// A patch-pair database over the background with its search index (reusable across runs
/// that share the background and its segment map).
struct PatchDatabase {
    int patch_size = 0;
    int width = 0, height = 0;
    std::vector<std::int32_t> centres;  ///< background pixel index of each row's window centre
    /// per row: centre lies under a figure of the region it was built with (informational:
    /// synthesize() takes the covered bonus from its own input's region, so a database is reused
    /// with another region safely)
    std::vector<std::uint8_t> covered;
    detail::SearchIndex index;
    int structure_scale = 1;  ///< the options it was built with (its rows are the coarse images' then)
    double map_sigma = 0;     ///< ... and the blur of the map its rows carry
};

namespace detail {

/// Image rows per parallel chunk, and database rows per parallel chunk (fixed: the chunk
/// boundaries never depend on the hook).
inline constexpr std::size_t synth_grain_rows = 32;
inline constexpr std::size_t synth_grain_db = 512;

/// A packed pointer to the view's floats: the view itself when packed, else a copy kept in `copy`.
inline const float* packed_floats(const ConstImageView<float>& v, Image<float>& copy) {
    if (v.stride() == std::ptrdiff_t(v.width()) * v.channels()) return v.data();
    copy = Image<float>::copy_of(v);
    return copy.data();
}

/// The state's frame (size, patch, radius) and its packed background L*a*b* and segment map
/// (`lab`, `bmap` keep copies of views that are not packed).
/// The L* standard deviation of the P x P window centred on every pixel (clipped to the image).
inline std::vector<float> window_energy(const float* lab, int w, int h, int P) {
    const std::size_t W1 = std::size_t(w) + 1;
    std::vector<double> s1(W1 * (std::size_t(h) + 1), 0.0), s2(s1.size(), 0.0);
    for (int y = 0; y < h; ++y) {
        double a = 0, b = 0;
        for (int x = 0; x < w; ++x) {
            const double L = lab[3 * (std::size_t(y) * std::size_t(w) + std::size_t(x))];
            a += L;
            b += L * L;
            s1[(std::size_t(y) + 1) * W1 + std::size_t(x) + 1] = s1[std::size_t(y) * W1 + std::size_t(x) + 1] + a;
            s2[(std::size_t(y) + 1) * W1 + std::size_t(x) + 1] = s2[std::size_t(y) * W1 + std::size_t(x) + 1] + b;
        }
    }
    const int r = P / 2;
    std::vector<float> e(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t x0 = std::size_t(std::max(0, x - r)), x1 = std::size_t(std::min(w, x + r + 1));
            const std::size_t y0 = std::size_t(std::max(0, y - r)), y1 = std::size_t(std::min(h, y + r + 1));
            auto box = [&](const std::vector<double>& s) {
                return s[y1 * W1 + x1] - s[y0 * W1 + x1] - s[y1 * W1 + x0] + s[y0 * W1 + x0];
            };
            const double n = double((x1 - x0) * (y1 - y0)), m = box(s1) / n;
            e[std::size_t(y) * std::size_t(w) + std::size_t(x)] =
                static_cast<float>(std::sqrt(std::max(0.0, box(s2) / n - m * m)));
        }
    return e;
}

/// The energy wanted inside the region: the background's own energy outside it, carried inwards
/// by normalised convolution (a Gaussian of `sigma` over the outside pixels, divided by its
/// weight); where even a wider one (sigma_far) has little weight, the mean outside. Smooth by
/// construction, so it is computed on a grid of 4 x 4 blocks and interpolated bilinearly.
inline std::vector<float> wanted_energy(const std::vector<float>& e, const ConstImageView<std::uint8_t>& region, int w,
                                        int h, double sigma, double sigma_far) {
    constexpr int F = 4;
    const int cw = (w + F - 1) / F, ch = (h + F - 1) / F;
    const std::size_t CN = std::size_t(cw) * std::size_t(ch);
    std::vector<double> num(CN, 0.0), den(CN, 0.0);
    double all = 0, cnt = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (!region.at(x, y)) {
                const std::size_t c = std::size_t(y / F) * std::size_t(cw) + std::size_t(x / F);
                const double v = e[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                num[c] += v;
                den[c] += 1.0;
                all += v;
                cnt += 1.0;
            }
    const double mean = cnt > 0 ? all / cnt : 0.0;
    std::vector<double> n1 = num, d1 = den, n2 = std::move(num), d2 = std::move(den);
    gaussian3(n1, cw, ch, sigma / F);
    gaussian3(d1, cw, ch, sigma / F);
    gaussian3(n2, cw, ch, sigma_far / F);
    gaussian3(d2, cw, ch, sigma_far / F);
    const double full = double(F * F);  // a block's weight when all of it is outside
    std::vector<float> t(e);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!region.at(x, y)) continue;
            // bilinear in the grid of block centres
            const double gx = std::min(double(cw - 1), std::max(0.0, (x + 0.5) / F - 0.5));
            const double gy = std::min(double(ch - 1), std::max(0.0, (y + 0.5) / F - 0.5));
            const int x0 = int(gx), y0 = int(gy), x1 = std::min(cw - 1, x0 + 1), y1 = std::min(ch - 1, y0 + 1);
            const double ax = gx - x0, ay = gy - y0;
            auto lerp = [&](const std::vector<double>& g) {
                auto at = [&](int u, int v) { return g[std::size_t(v) * std::size_t(cw) + std::size_t(u)]; };
                return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x1, y0)) +
                       ay * ((1 - ax) * at(x0, y1) + ax * at(x1, y1));
            };
            const double a1 = lerp(d1), a2 = lerp(d2);
            const double v = a1 > 0.05 * full ? lerp(n1) / a1 : (a2 > 1e-3 * full ? lerp(n2) / a2 : mean);
            t[std::size_t(y) * std::size_t(w) + std::size_t(x)] = static_cast<float>(v);
        }
    return t;
}

/// The colours the background around a region has: a histogram of a* and b* in bins of 4 units
/// over [-64, 64) (clamped) of the pixels outside the region within `radius` of it (chamfer 3-4
/// units: 3 per pixel). A colour is foreign when its bin and the 8 around it hold less than
/// kRare of those pixels: the tolerance of a bin either side keeps the ring's own variation in.
class ForeignColours {
public:
    static constexpr int kBins = 32;
    static constexpr double kRare = 0.002;

    /// lab: packed 3 channels, whole image (w x h); dist(i): the chamfer distance of image pixel
    /// i to the region (0 inside it); the pixels of box [x0, x1) x [y0, y1) are looked at.
    template <class Dist>
    void build(const float* lab, int w, int x0, int y0, int x1, int y1, double radius, Dist&& dist) {
        std::vector<double> hist(std::size_t(kBins) * kBins, 0.0);
        double n = 0;
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                const double d = double(dist(i));
                if (d <= 0 || d > 3.0 * radius) continue;
                hist[bin(lab + 3 * i)] += 1;
                n += 1;
            }
        rare_.assign(hist.size(), 1);
        if (n <= 0) {  // no ring: nothing is foreign
            rare_.assign(hist.size(), 0);
            return;
        }
        for (int a = 0; a < kBins; ++a)
            for (int b = 0; b < kBins; ++b) {
                double s = 0;
                for (int da = std::max(0, a - 1); da <= std::min(kBins - 1, a + 1); ++da)
                    for (int db = std::max(0, b - 1); db <= std::min(kBins - 1, b + 1); ++db)
                        s += hist[std::size_t(da) * kBins + std::size_t(db)];
                rare_[std::size_t(a) * kBins + std::size_t(b)] = s < kRare * n ? 1 : 0;
            }
    }
    bool empty() const noexcept { return rare_.empty(); }
    /// Whether the colour of the Lab pixel p is foreign.
    bool foreign(const float* p) const { return rare_[bin(p)] != 0; }
    /// The share of foreign pixels in the P x P window centred at (cx, cy) (fully inside).
    double share(const float* lab, int w, int cx, int cy, int P) const {
        const int r = P / 2;
        int k = 0;
        for (int y = cy - r; y <= cy + r; ++y) {
            const float* p = lab + 3 * (std::size_t(y) * std::size_t(w) + std::size_t(cx - r));
            for (int x = 0; x < P; ++x, p += 3) k += rare_[bin(p)];
        }
        return double(k) / double(P * P);
    }

private:
    std::vector<std::uint8_t> rare_;
    static std::size_t bin(const float* p) {
        // floor((v + 64) / 4) clamped to the bins (truncation is the floor of a positive value;
        // NaN goes to bin 0)
        auto q = [](float v) {
            const float t = (v + 64.0f) * 0.25f;
            return !(t > 0.0f) ? std::size_t(0) : (t >= float(kBins - 1) ? std::size_t(kBins - 1) : std::size_t(t));
        };
        return q(p[1]) * kBins + q(p[2]);
    }
};

inline void set_up_state(SynthState& st, const SynthesisInput& in, int patch_size, Image<float>& lab,
                         Image<float>& bmap) {
    st.w = in.background_rgb.width();
    st.h = in.background_rgb.height();
    st.P = patch_size;
    st.r = patch_size / 2;
    st.lab = packed_floats(in.background_lab, lab);
    st.bmap = packed_floats(in.background_map, bmap);
}

/// The window energies (and, with a region, the energies wanted in it) when texture_weight > 0.
inline void set_up_energy(SynthState& st, const SynthesisInput& in, std::vector<float>& energy,
                          std::vector<float>* wanted) {
    energy = window_energy(st.lab, st.w, st.h, st.P);
    st.energy = energy.data();
    if (!wanted) return;
    const Rect b = mask_bbox(in.region);
    const double far = std::max(2.0 * st.P, 0.5 * double(std::max(b.w, b.h)));
    *wanted = wanted_energy(energy, in.region, st.w, st.h, 2.0 * st.P, far);
    st.tenergy = wanted->data();
}

/// row[x] = min(row[x], nb[x] + 3, nb[x - 1] + 4, nb[x + 1] + 4) for the pixels x of a row whose
/// neighbours in the adjacent row nb lie in the image (min is exact and order-free).
template <class T>
void chamfer_from_row(T* row, const T* nb, int w) {
    auto relax = [](T& d, std::int32_t v) {
        if (v < std::int32_t(d)) d = static_cast<T>(v);
    };
    relax(row[0], std::int32_t(nb[0]) + 3);
    if (w == 1) return;
    relax(row[0], std::int32_t(nb[1]) + 4);
    int x = 1;
#if defined(__GNUC__)
    if constexpr (std::is_same<T, std::uint16_t>::value) {  // 8 at a time (inf <= 65531: no sum wraps)
        typedef std::uint16_t u16x8 __attribute__((vector_size(16)));
        const u16x8 three = {3, 3, 3, 3, 3, 3, 3, 3}, four = {4, 4, 4, 4, 4, 4, 4, 4};
        auto load = [](const T* p) {
            u16x8 v;
            std::memcpy(&v, p, sizeof v);
            return v;
        };
        for (; x + 8 < w; x += 8) {
            const u16x8 a = load(nb + x) + three, b = load(nb + x - 1) + four, c = load(nb + x + 1) + four;
            u16x8 m = b < c ? b : c;
            m = a < m ? a : m;
            u16x8 d = load(row + x);
            d = m < d ? m : d;
            std::memcpy(row + x, &d, sizeof d);
        }
    }
#endif
    for (; x + 1 < w; ++x) {
        relax(row[x], std::int32_t(nb[x]) + 3);
        relax(row[x], std::int32_t(nb[x - 1]) + 4);
        relax(row[x], std::int32_t(nb[x + 1]) + 4);
    }
    relax(row[w - 1], std::int32_t(nb[w - 1]) + 3);
    relax(row[w - 1], std::int32_t(nb[w - 2]) + 4);
}

/// Chamfer 3-4 distance (within 8% of Euclid) of every image pixel to the nearest region pixel
/// of the box, in `dist` (w*h values; `inf` must exceed every distance by more than 4, and for
/// 16-bit values be at most 65531 so that inf + 4 fits).
template <class T>
void chamfer_to_region(const SynthState& st, T inf, std::vector<T>& dist) {
    const int w = st.w, h = st.h;
    dist.assign(std::size_t(w) * std::size_t(h), inf);
    for (int y = st.by; y < st.by + st.bh; ++y)
        for (int x = st.bx; x < st.bx + st.bw; ++x)
            if (st.region[st.li(x, y)]) dist[st.gi(x, y)] = 0;
    // the two passes of the 3-4 mask; per row first the three neighbours of the previous row
    // (free of dependencies), then the running one along the row
    auto relax = [](T& d, std::int32_t v) {
        if (v < std::int32_t(d)) d = static_cast<T>(v);
    };
    for (int y = 0; y < h; ++y) {
        T* row = dist.data() + std::size_t(y) * std::size_t(w);
        if (y > 0) chamfer_from_row(row, row - w, w);
        for (int x = 1; x < w; ++x) relax(row[x], std::int32_t(row[x - 1]) + 3);
    }
    for (int y = h - 1; y >= 0; --y) {
        T* row = dist.data() + std::size_t(y) * std::size_t(w);
        if (y + 1 < h) chamfer_from_row(row, row + w, w);
        for (int x = w - 2; x >= 0; --x) relax(row[x], std::int32_t(row[x + 1]) + 3);
    }
}

}  // namespace detail

namespace detail {

/// A copy of the packed w x h plane `src` blurred by a Gaussian of standard deviation sigma
/// (three box passes per axis, borders clamped).
inline std::vector<float> blurred_plane(const float* src, int w, int h, double sigma) {
    std::vector<double> v(src, src + std::size_t(w) * std::size_t(h));
    gaussian3(v, w, h, sigma);
    return std::vector<float>(v.begin(), v.end());
}

/// The images of a structure-scale run: background, maps and region box-averaged f x f (the
/// last blocks of a side not divisible by f average the pixels they have); a coarse pixel is in
/// the region when any of its block is.
struct CoarseInput {
    Image<std::uint8_t> rgb;
    Image<float> lab, bmap, tmap;
    Image<std::uint8_t> region, keep_smooth;
    SynthesisInput in;

    CoarseInput(const SynthesisInput& fine, int f) {
        const int w = fine.background_rgb.width(), h = fine.background_rgb.height();
        const int W = (w + f - 1) / f, H = (h + f - 1) / f, bc = fine.background_rgb.channels();
        rgb = Image<std::uint8_t>(W, H, 3);
        lab = Image<float>(W, H, 3);
        bmap = Image<float>(W, H, 1);
        tmap = Image<float>(W, H, 1);
        region = Image<std::uint8_t>(W, H, 1);
        // a row of blocks at a time, row by row: each block's sums in the order of its pixels
        // (rows, then columns), as a loop over the block alone would add them
        const std::size_t Wn = std::size_t(W);
        std::vector<double> sum(Wn * 8);
        std::vector<std::uint8_t> any(Wn);
        const int bmc = fine.background_map.channels(), tmc = fine.target_map.channels(), rc = fine.region.channels(),
                  lc = fine.background_lab.channels();
        const int g1 = bc >= 3 ? 1 : 0, g2 = bc >= 3 ? 2 : 0;  // grey: its one channel three times
        for (int Y = 0; Y < H; ++Y) {
            std::fill(sum.begin(), sum.end(), 0.0);
            std::fill(any.begin(), any.end(), std::uint8_t(0));
            const int y1 = std::min(h, Y * f + f);
            for (int y = Y * f; y < y1; ++y) {
                const std::uint8_t* p = fine.background_rgb.row(y);
                const float* q = fine.background_lab.row(y);
                const float* bm = fine.background_map.row(y);
                const float* tm = fine.target_map.row(y);
                const std::uint8_t* rg = fine.region.row(y);
                for (int X = 0; X < W; ++X) {
                    // the running sums in registers, each added to in pixel order (the colour
                    // sums are of integers: exact in any order)
                    double* a = &sum[std::size_t(X) * 8];
                    double l0 = a[3], l1 = a[4], l2 = a[5], m0 = a[6], m1 = a[7];
                    unsigned c0 = 0, c1 = 0, c2 = 0, hit = 0;
                    const int x1 = std::min(w, X * f + f);
                    for (int x = X * f; x < x1; ++x) {
                        const std::uint8_t* px = p + std::ptrdiff_t(x) * bc;
                        const float* lx = q + std::ptrdiff_t(x) * lc;
                        c0 += px[0];
                        c1 += px[g1];
                        c2 += px[g2];
                        l0 += lx[0];
                        l1 += lx[1];
                        l2 += lx[2];
                        m0 += bm[std::ptrdiff_t(x) * bmc];
                        m1 += tm[std::ptrdiff_t(x) * tmc];
                        hit |= rg[std::ptrdiff_t(x) * rc];
                    }
                    a[0] += double(c0);
                    a[1] += double(c1);
                    a[2] += double(c2);
                    a[3] = l0;
                    a[4] = l1;
                    a[5] = l2;
                    a[6] = m0;
                    a[7] = m1;
                    any[std::size_t(X)] = any[std::size_t(X)] || hit != 0;
                }
            }
            for (int X = 0; X < W; ++X) {
                const double* a = &sum[std::size_t(X) * 8];
                const double n = double((y1 - Y * f) * (std::min(w, X * f + f) - X * f));
                for (int ch = 0; ch < 3; ++ch) {
                    rgb.at(X, Y, ch) = static_cast<std::uint8_t>(std::lround(a[ch] / n));
                    lab.at(X, Y, ch) = static_cast<float>(a[3 + ch] / n);
                }
                bmap.at(X, Y) = static_cast<float>(a[6] / n);
                tmap.at(X, Y) = static_cast<float>(a[7] / n);
                region.at(X, Y) = any[std::size_t(X)] ? 255 : 0;
            }
        }
        in.background_rgb = rgb.cview();
        in.background_lab = lab.cview();
        in.background_map = bmap.cview();
        in.target_map = tmap.cview();
        in.region = region.cview();
        if (!fine.keep_smooth.empty()) {  // a block keeps smooth sources if any of its pixels does
            keep_smooth = Image<std::uint8_t>(W, H, 1, 0);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    if (fine.keep_smooth.at(x, y)) keep_smooth.at(x / f, y / f) = 255;
            in.keep_smooth = keep_smooth.cview();
        }
    }
};

/// The options of a structure-scale run's coarse fill: the paper's scale on the coarse images,
/// the map blurred by the same amount in their pixels.
inline SynthesisOptions coarse_options(const SynthesisOptions& o) {
    SynthesisOptions oc = o;
    oc.structure_scale = 1;
    oc.map_sigma = o.map_sigma / o.structure_scale;
    return oc;
}

/// build_patch_database() on validated arguments (returns its error, never raises).
inline Expected<PatchDatabase> build_patch_database_run(const SynthesisInput& in, const SynthesisOptions& o,
                                                        const Context& ctx) {
    detail::Progress progress(&ctx.progress);
    CAMO_DETAIL_CHECK(progress.report("patch database", 0.0));
    const int w = in.background_rgb.width(), h = in.background_rgb.height(), P = o.patch_size, r = P / 2;
    Image<float> lab, bmap;  // copies only of views that are not packed
    detail::SynthState st;
    detail::set_up_state(st, in, P, lab, bmap);
    PatchDatabase db;
    db.patch_size = P;
    db.width = w;
    db.height = h;
    {
        // centres row by row (rows in parallel, joined in row order)
        const std::size_t rows = std::size_t(std::max(0, h - 2 * r));
        const detail::Chunks ch(rows, detail::synth_grain_rows);
        std::vector<std::vector<std::int32_t>> part(ch.count());
        const float* bm = st.bmap;  // (the boundaries of the map as it is)
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx.parallel, rows, detail::synth_grain_rows, [&](std::size_t c, std::size_t b0, std::size_t b1) {
                std::vector<std::int32_t>& out = part[c];
                for (int y = r + int(b0); y < r + int(b1); ++y)
                    for (int x = r; x < w - r; ++x) {
                        const std::size_t i = st.gi(x, y);
                        const float v = bm[i];
                        const bool boundary = bm[i - 1] != v || bm[i + 1] != v || bm[i - std::size_t(w)] != v ||
                                              bm[i + std::size_t(w)] != v;
                        const bool take = boundary ? (x % o.boundary_stride == 0 && y % o.boundary_stride == 0)
                                                   : (x % o.interior_stride == 0 && y % o.interior_stride == 0);
                        if (take) out.push_back(y * w + x);
                    }
            }));
        std::size_t total = 0;
        for (const auto& p : part) total += p.size();
        db.centres.reserve(total);
        for (const auto& p : part) db.centres.insert(db.centres.end(), p.begin(), p.end());
    }
    if (db.centres.empty())
        return detail::error(Errc::invalid_argument, "background of ", w, "x", h, " is too small for patch_size = ", P);
    if (db.centres.size() > o.max_database_rows) {  // even subsampling, deterministic
        std::vector<std::int32_t> kept;
        kept.reserve(o.max_database_rows);
        const double step = double(db.centres.size()) / double(o.max_database_rows);
        for (std::size_t k = 0; k < o.max_database_rows; ++k) kept.push_back(db.centres[std::size_t(double(k) * step)]);
        db.centres.swap(kept);
    }
    std::vector<float> energy, blurred;
    if (o.texture_weight > 0) detail::set_up_energy(st, in, energy, nullptr);
    if (o.map_sigma > 0) {
        blurred = detail::blurred_plane(st.bmap, w, h, o.map_sigma);
        st.bmap = blurred.data();
    }
    const int dim = 4 * P * P + (o.texture_weight > 0 ? 1 : 0);
    const std::size_t rows = db.centres.size();
    std::vector<float> data(rows * std::size_t(dim));
    db.covered.resize(rows);
    CAMO_DETAIL_CHECK(detail::parallel_chunks(
        ctx.parallel, rows, detail::synth_grain_db, [&](std::size_t, std::size_t k0, std::size_t k1) {
            for (std::size_t k = k0; k < k1; ++k) {
                const int c = db.centres[k];
                detail::build_row(st, c % w, c / w, data.data() + k * std::size_t(dim));
                db.covered[k] = in.region.at(c % w, c / w) != 0;
            }
        }));
    CAMO_DETAIL_CHECK(progress.report("patch database", 0.3));
    SearchIndexOptions so;
    so.mode = o.search;
    so.clusters = o.clusters;
    so.pca_energy = o.pca_energy;
    so.seed = o.seed;
    CAMO_DETAIL_ASSIGN(db.index, SearchIndex::try_build(std::move(data), rows, dim, so, ctx));
    CAMO_DETAIL_CHECK(progress.report("patch database", 1.0));
    return db;
}

}  // namespace detail

/// Builds the database: windows centred densely on background segment boundaries
/// (boundary_stride) and sparsely inside segments (interior_stride), all fully inside the image.
namespace detail {
/// The engine of build_patch_database(): checks its arguments, returns its error (never raises).
inline Expected<PatchDatabase> build_patch_database_impl(const SynthesisInput& in, const SynthesisOptions& o,
                                                         const Context& ctx) {
    CAMO_DETAIL_CHECK(validate(in, o));
    PatchDatabase db;
    if (o.structure_scale > 1) {
        const CoarseInput ci(in, o.structure_scale);
        const SynthesisOptions oc = coarse_options(o);
        CAMO_DETAIL_CHECK(validate(ci.in, oc));
        CAMO_DETAIL_ASSIGN(db, build_patch_database_run(ci.in, oc, ctx));
    } else {
        CAMO_DETAIL_ASSIGN(db, build_patch_database_run(in, o, ctx));
    }
    db.structure_scale = o.structure_scale;
    db.map_sigma = o.map_sigma;
    return db;
}
}  // namespace detail

inline Expected<PatchDatabase> build_patch_database(const SynthesisInput& in, const SynthesisOptions& o,
                                                    const Context& ctx = {}) {
    return detail::raise(detail::build_patch_database_impl(in, o, ctx));
}

namespace detail {

/// One run of synthesize() on validated arguments and a fitting database (see the file comment).
/// The steps of run(), in order: set_up() (packed views, the box and the region in it),
/// count_window_pixels(), mark_scaffold_centres(), distance_to_region() and source_bias(), fill()
/// (the scaffold and the interior phases of the bucket queue, every window by process(): choose
/// a source, paste() it with its seam), refine_seams(), composite() and stage_images(). The
/// engine returns its errors and never raises.
struct Synthesizer {
    const SynthesisInput& in;
    const SynthesisOptions& o;
    const Context& ctx;
    const PatchDatabase* db;
    detail::Progress progress;
    const int w, h, P, r;
    const int n, dim;
    // packed views are read in place; others are copied once
    Image<float> lab, bmap, tmap;
    std::vector<float> energy, wanted;  // texture_weight > 0: window energies, and those wanted in the region
    detail::SynthState st;
    std::size_t todo = 0, total = 0;  // region pixels still unknown, and in all
    int bx0 = 0, by0 = 0, bw = 0, bh = 0;
    std::size_t B = 0;
    // known[c]: known pixels in the window centred at c (only maintained for region pixels);
    // window_size[c]: its pixels inside the image. Box indices.
    std::vector<std::int16_t> known, window_size;
    // mark: bit 0 = scaffold centre (a region pixel on a boundary of the target map or on the
    // region outline), bit 1 = filled by the scaffold. Box indices.
    std::vector<std::uint8_t> mark;
    SynthesisResult res;
    std::vector<float> query, wts;
    // distance of every pixel to the nearest region pixel (chamfer 3-4, within 8% of Euclid), as
    // a penalty per image diagonal; 16-bit distances when they fit (they are at most 4 (w + h))
    std::vector<std::uint16_t> dist16;
    std::vector<std::int32_t> dist32;
    bool use_penalty = false, small = false;
    double diag = 0, foreign_w = 0;
    detail::ForeignColours foreign;  // foreign_penalty > 0: the colours around the region
    // smooth_penalty > 0: the window spreads (energy's when texture_weight > 0, else own_spread)
    // and the spread below which a source is smooth (0: no penalty)
    std::vector<float> own_spread;
    const float* spread = nullptr;
    double smooth_bar = 0;
    Rect region_box;               // the region's bounding box (set_up())
    std::vector<float> bias;       // per database row: the covered bonus and the penalties (source_bias())
    std::vector<float> bias_kept;  // the same without the smooth-source penalty (SynthesisInput::keep_smooth)
    // Seam scratch: the (P+2)^2 grid of the window and its ring.
    std::vector<double> seam_diff;
    std::vector<SeamConstraint> seam_con;
    detail::SeamScratch seam_scratch;
    MaxFlow<double> graph;
    double match_sum = 0;
    std::size_t matches = 0;
    std::vector<detail::PasteRecord> pastes;
    // Bucket queue keyed by the known count (box indices).
    int maxk = 0;
    std::vector<std::vector<std::int32_t>> bucket;
    // the database matches so far (their mean is the bar of a coherence candidate)
    double db_sum = 0;
    std::size_t db_count = 0;
    int box_margin = 0;  // the state box's margin around the region (0: r + 2)
    // map_sigma > 0: both maps blurred (what the matching reads); the target map as it is (its
    // boundaries are the scaffold's centres)
    std::vector<float> bmap_blur, tmap_blur;
    const float* tmap_cut = nullptr;

    Synthesizer(const SynthesisInput& input, const SynthesisOptions& options, const Context& context,
                const PatchDatabase& database)
        : in(input), o(options), ctx(context), db(&database), progress(&context.progress),
          w(input.background_rgb.width()), h(input.background_rgb.height()), P(options.patch_size),
          r(options.patch_size / 2), n(options.patch_size * options.patch_size),
          dim(4 * options.patch_size * options.patch_size + (options.texture_weight > 0 ? 1 : 0)) {}

    /// The packed views, the region's bounding box and the box of the per-pixel state around it.
    void set_up(bool blur_maps = true) {
        detail::set_up_state(st, in, P, lab, bmap);
        st.tmap = detail::packed_floats(in.target_map, tmap);
        tmap_cut = st.tmap;
        if (o.map_sigma > 0 && blur_maps) {
            bmap_blur = detail::blurred_plane(st.bmap, w, h, o.map_sigma);
            tmap_blur = detail::blurred_plane(st.tmap, w, h, o.map_sigma);
            st.bmap = bmap_blur.data();
            st.tmap = tmap_blur.data();
        }
        if (o.texture_weight > 0) detail::set_up_energy(st, in, energy, &wanted);
        {
            int x0 = w, y0 = h, x1 = -1, y1 = -1;
            for (int y = 0; y < h; ++y) {
                const std::uint8_t* m = in.region.row(y);
                for (int x = 0; x < w; ++x)
                    if (m[x]) {
                        x0 = std::min(x0, x);
                        x1 = std::max(x1, x);
                        y0 = std::min(y0, y);
                        y1 = y;
                        ++todo;
                    }
            }
            st.set_box(x0, y0, x1, y1, box_margin > 0 ? box_margin : r + 2);
            region_box = x1 >= x0 ? Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1} : Rect{};
            for (int y = y0; y <= y1; ++y) {
                const std::uint8_t* m = in.region.row(y);
                for (int x = x0; x <= x1; ++x)
                    if (m[x]) st.region[st.li(x, y)] = 1;
            }
        }
        total = todo;
        bx0 = st.bx, by0 = st.by, bw = st.bw, bh = st.bh;
        B = std::size_t(bw) * std::size_t(bh);
    }

    /// known and window_size of every region pixel (known: the window's pixels outside the region
    /// or with a source already).
    void count_window_pixels() {
        known.assign(B, 0);
        window_size.assign(B, 0);
        // region pixels per window from a summed-area table of the box (every window of a region
        // pixel, clamped to the image, lies inside the box)
        const std::size_t W1 = std::size_t(bw) + 1;
        std::vector<std::int32_t> sat(W1 * (std::size_t(bh) + 1), 0);
        for (int y = 0; y < bh; ++y) {
            std::int32_t run = 0;
            for (int x = 0; x < bw; ++x) {
                const std::size_t l = std::size_t(y) * std::size_t(bw) + std::size_t(x);
                run += st.region[l] && st.prov[l] < 0;  // (the unknown pixels)
                sat[std::size_t(y + 1) * W1 + std::size_t(x + 1)] = sat[std::size_t(y) * W1 + std::size_t(x + 1)] + run;
            }
        }
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const int xa = std::max(x - r, 0) - bx0, xb = std::min(x + r, w - 1) - bx0 + 1;
                const int ya = std::max(y - r, 0) - by0, yb = std::min(y + r, h - 1) - by0 + 1;
                const int ws = (xb - xa) * (yb - ya);
                const std::int32_t inside =
                    sat[std::size_t(yb) * W1 + std::size_t(xb)] - sat[std::size_t(ya) * W1 + std::size_t(xb)] -
                    sat[std::size_t(yb) * W1 + std::size_t(xa)] + sat[std::size_t(ya) * W1 + std::size_t(xa)];
                known[c] = static_cast<std::int16_t>(ws - inside);
                window_size[c] = static_cast<std::int16_t>(ws);
            }
    }

    /// Bit 0 of mark: the scaffold centres.
    void mark_scaffold_centres() {
        mark.assign(B, 0);
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const float v = tmap_cut[st.gi(x, y)];
                const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
                for (const auto& d : nb) {
                    const int xx = x + d[0], yy = y + d[1];
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    if (!st.region[st.li(xx, yy)] || tmap_cut[st.gi(xx, yy)] != v) mark[c] = 1;
                }
            }
    }

    /// dist16 or dist32 (when there is a distance penalty or a foreign-colour penalty), and the
    /// colours around the region (ForeignColours: within max(2 P, 15% of the region's larger
    /// side) of it).
    void distance_to_region() {
        use_penalty = o.distance_penalty > 0;
        const double foreign_penalty = o.foreign_penalty;
        small = 4 * (std::int64_t(w) + std::int64_t(h)) < 65000;
        if (use_penalty || foreign_penalty > 0) {
            if (small)
                detail::chamfer_to_region<std::uint16_t>(st, std::uint16_t(65531), dist16);
            else
                detail::chamfer_to_region<std::int32_t>(st, std::numeric_limits<std::int32_t>::max() / 2, dist32);
        }
        diag = std::sqrt(double(w) * w + double(h) * h);
        foreign_w = foreign_penalty;
        if (foreign_penalty > 0) {
            const Rect b = region_box;
            const double radius = std::max(2.0 * P, 0.15 * double(std::max(b.w, b.h)));
            const int m = static_cast<int>(std::ceil(radius)) + 1;
            foreign.build(st.lab, w, std::max(0, b.x - m), std::max(0, b.y - m), std::min(w, b.right() + m),
                          std::min(h, b.bottom() + m), radius,
                          [&](std::size_t i) { return small ? std::int32_t(dist16[i]) : dist32[i]; });
        }
        if (o.smooth_penalty > 0 && o.smooth_below > 0) smooth_sources();
    }

    /// smooth_penalty: the window spreads, and the bar below which a source is smooth:
    /// smooth_below times the median over the region of the spread wanted there (the
    /// background's around it carried inwards, wanted_energy; texture_weight's). No region
    /// pixel, or a wanted median of 0: no bar.
    void smooth_sources() {
        smooth_bar = 0;
        std::vector<float> own_wanted;
        const float* want = st.tenergy;
        spread = st.energy;
        if (!spread || !want) {
            own_spread = detail::window_energy(st.lab, w, h, P);
            const Rect b = region_box;
            const double far = std::max(2.0 * P, 0.5 * double(std::max(b.w, b.h)));
            own_wanted = detail::wanted_energy(own_spread, in.region, w, h, 2.0 * P, far);
            spread = own_spread.data();
            want = own_wanted.data();
        }
        std::vector<float> wr;
        for (int y = region_box.y; y < region_box.bottom(); ++y)
            for (int x = region_box.x; x < region_box.right(); ++x)
                if (in.region.at(x, y)) {
                    const float v = want[std::size_t(y) * std::size_t(w) + std::size_t(x)];
                    if (std::isfinite(v)) wr.push_back(v);  // (nth_element needs an order)
                }
        if (wr.empty()) return;
        const auto mid = wr.begin() + std::ptrdiff_t((wr.size() - 1) / 2);
        std::nth_element(wr.begin(), mid, wr.end());
        smooth_bar = o.smooth_below * double(*mid);
    }

    /// The smooth-source penalty of a source centred at image pixel c.
    float smooth_pen(std::size_t c) const {
        if (!(smooth_bar > 0)) return 0.0f;
        const double t = 1.0 - double(spread[c]) / smooth_bar;
        return t > 0 ? static_cast<float>(o.smooth_penalty * t) : 0.0f;
    }

    /// The foreign-colour penalty of a source centred at image pixel c (its window fully inside).
    float foreign_pen(std::size_t c) const {
        if (foreign.empty()) return 0.0f;
        return static_cast<float>(foreign_w *
                                  foreign.share(st.lab, w, int(c % std::size_t(w)), int(c / std::size_t(w)), P));
    }

    /// The distance penalty of a source centred at image pixel c, plus its foreign-colour and
    /// (unless `kept`: SynthesisInput::keep_smooth) smooth-source penalties.
    float near_pen(std::size_t c, bool kept = false) const {
        const float smooth = kept ? 0.0f : smooth_pen(c);
        if (!use_penalty) return foreign_pen(c) + smooth;
        const std::int32_t d = small ? std::int32_t(dist16[c]) : dist32[c];
        return static_cast<float>(o.distance_penalty * (d / 3.0) / diag) + foreign_pen(c) + smooth;
    }

    /// Whether the query centred at (x, y) may take smooth sources (SynthesisInput::keep_smooth).
    bool kept_smooth(int x, int y) const { return !in.keep_smooth.empty() && in.keep_smooth.at(x, y) != 0; }

    /// The bias of every database row: minus the covered bonus under the figures of this input's
    /// region (not the database's `covered`, which holds the region it was built with), plus the
    /// distance, foreign-colour and smooth-source penalties; bias_kept without the smooth-source
    /// penalty, for the queries of SynthesisInput::keep_smooth (empty when there are none, or no
    /// penalty).
    void source_bias() {
        bias.resize(db->centres.size());
        const bool two = smooth_bar > 0 && !in.keep_smooth.empty();
        bias_kept.assign(two ? bias.size() : 0, 0.0f);
        for (std::size_t k = 0; k < bias.size(); ++k) {
            const int c = db->centres[k];
            const float cover = in.region.at(c % w, c / w) != 0 ? -float(o.covered_bonus) : 0.0f;
            bias[k] = cover + near_pen(std::size_t(c));
            if (two) bias_kept[k] = cover + near_pen(std::size_t(c), true);
        }
    }

    void push(std::size_t c) { bucket[std::size_t(known[c])].push_back(static_cast<std::int32_t>(c)); }

    /// (known is read for region pixels only, so the whole window is counted: it lies in the box)
    void mark_known(int x, int y) {
        const int xa = std::max(0, x - r), xb = std::min(w - 1, x + r);
        for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
            std::int16_t* k = known.data() + st.li(xa, yy);
            for (int xx = xa; xx <= xb; ++xx) ++*k++;
        }
    }

    /// The seam grid of a paste at target (tx, ty) with offset `off`: the window plus a one-pixel
    /// ring. A = what is there (old), B = the new patch. In the window: unknown region pixels must
    /// take B, pixels outside the region keep A, known region pixels are free; on the ring
    /// everything known keeps A. Returns whether any pixel is free.
    bool seam_constraints(int tx, int ty, std::int64_t off) {
        const int G = P + 2;
        bool any_free = false;
        for (int gy = 0; gy < G; ++gy) {
            const int y = ty - r - 1 + gy;
            SeamConstraint* con = seam_con.data() + std::size_t(gy) * std::size_t(G);
            if (y < 0 || y >= h) {
                for (int gx = 0; gx < G; ++gx) con[gx] = SeamConstraint::absent;
                continue;
            }
            const bool ring_row = gy == 0 || gy == G - 1;
            for (int gx = 0; gx < G; ++gx) {
                const int x = tx - r - 1 + gx;
                con[gx] = SeamConstraint::absent;
                if (x < 0 || x >= w) continue;
                const bool ring = ring_row || gx == 0 || gx == G - 1;
                const std::size_t lc = st.li(x, y);
                if (!st.region[lc]) {
                    con[gx] = SeamConstraint::force_a;
                } else if (st.prov[lc] < 0) {  // unknown region pixel
                    if (!ring) con[gx] = SeamConstraint::force_b;
                } else if (ring) {
                    con[gx] = SeamConstraint::force_a;
                } else if (std::int64_t(st.prov[lc]) == std::int64_t(st.gi(x, y)) + off) {
                    con[gx] = SeamConstraint::force_b;
                } else {
                    con[gx] = o.seams ? SeamConstraint::free : SeamConstraint::force_a;
                    any_free = any_free || o.seams;
                }
            }
        }
        return any_free;
    }

    /// The differences |A - B| of the seam grid, only where a pair with a free pixel reads them.
    void seam_differences(int tx, int ty, int sx, int sy) {
        const int G = P + 2;
        auto is_free = [&](int gx, int gy) {
            return gx >= 0 && gy >= 0 && gx < G && gy < G &&
                   seam_con[std::size_t(gy) * std::size_t(G) + std::size_t(gx)] == SeamConstraint::free;
        };
        for (int gy = 0; gy < G; ++gy)
            for (int gx = 0; gx < G; ++gx) {
                const std::size_t k = std::size_t(gy) * std::size_t(G) + std::size_t(gx);
                if (seam_con[k] == SeamConstraint::absent) continue;
                if (!is_free(gx, gy) && !is_free(gx - 1, gy) && !is_free(gx + 1, gy) && !is_free(gx, gy - 1) &&
                    !is_free(gx, gy + 1))
                    continue;
                const int x = tx - r - 1 + gx, y = ty - r - 1 + gy;
                const std::size_t lc = st.li(x, y);
                const float* a = !st.region[lc] ? st.lab + 3 * st.gi(x, y)
                                                : (st.prov[lc] < 0 ? nullptr : st.lab + 3 * std::size_t(st.prov[lc]));
                const int bx = x + (sx - tx), by = y + (sy - ty);
                const bool b_in = bx >= 0 && by >= 0 && bx < w && by < h;
                const float* b = b_in ? st.lab + 3 * st.gi(bx, by) : a;
                // as min_cut_seam_into on the grids A = a (0 if unknown), B = b (0 if none)
                double d2 = 0;
                for (int ch = 0; ch < 3; ++ch) {
                    const double t = double(a ? a[ch] : 0.0f) - double(b ? b[ch] : 0.0f);
                    d2 += t * t;
                }
                seam_diff[k] = std::sqrt(d2);
            }
    }

    /// Pastes the source window centred at (sx, sy) onto the target window centred at (tx, ty):
    /// the unknown pixels take it, the known ones where the min-cut seam says so.
    Status paste(int tx, int ty, int sx, int sy, bool scaffold_phase) {
        const std::int64_t off = std::int64_t(sy - ty) * w + (sx - tx);
        const int G = P + 2;
        // the constraints first (they need no pixel values) ...
        const bool any_free = seam_constraints(tx, ty, off);
        // ... the differences |A - B| only when there is a seam to cut
        if (any_free) {
            seam_differences(tx, ty, sx, sy);
            CAMO_DETAIL_CHECK(detail::min_cut_seam_graph(seam_diff.data(), seam_con.data(), G, G, graph, seam_scratch));
        }
        for (int y = std::max(0, ty - r); y <= std::min(h - 1, ty + r); ++y)
            for (int x = std::max(0, tx - r); x <= std::min(w - 1, tx + r); ++x) {
                const std::size_t lc = st.li(x, y);
                if (!st.region[lc]) continue;
                const std::size_t k = std::size_t(y - ty + r + 1) * std::size_t(G) + std::size_t(x - tx + r + 1);
                if (st.prov[lc] < 0) {
                    st.set_source(lc, x, y, sx - tx, sy - ty);
                    --todo;
                    mark_known(x, y);
                    if (scaffold_phase) mark[lc] |= 2;
                } else if (any_free && seam_con[k] == SeamConstraint::free && seam_scratch.out[k]) {
                    st.set_source(lc, x, y, sx - tx, sy - ty);
                }
            }
        return Status();
    }

    /// The best coherence candidate of the query at (tx, ty) (Ashikhmin 2001): the windows
    /// continuing the sources of up to 8 known neighbours, with their bias. Returns its centre
    /// (-1: none) and its distance in coh_d.
    int coherence_candidate(int tx, int ty, double& coh_d) {
        const bool kept = kept_smooth(tx, ty);
        int coh = -1;
        int tried[8];
        int ntried = 0;
        const int cxa = std::max(0, tx - r), cxb = std::min(w - 1, tx + r);
        for (int y = std::max(0, ty - r); y <= std::min(h - 1, ty + r) && ntried < 8; ++y)
            for (int x = cxa; x <= cxb && ntried < 8; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c] || st.prov[c] < 0) continue;
                // the window continuing this pixel's source: the centre moved by its offset
                const int sx = tx + st.offx[c], sy = ty + st.offy[c];
                if (sx < r || sy < r || sx >= w - r || sy >= h - r) continue;
                const int cs = sy * w + sx;
                bool seen = false;
                for (int t = 0; t < ntried; ++t) seen = seen || tried[t] == cs;
                if (seen) continue;
                tried[ntried++] = cs;
                // d = (distance - covered bonus) + penalty grows with the distance: a candidate
                // is dropped as soon as it cannot come below the best one
                const bool covered = in.region.at(sx, sy) != 0;
                const double pen = double(near_pen(std::size_t(cs), kept));
                auto with_bias = [&](double sum) {
                    double d = sum;
                    if (covered) d -= o.covered_bonus;
                    d += pen;
                    return d;
                };
                bool complete = false;
                const double sum = detail::window_distance(
                    st, sx, sy, query.data(), wts.data(),
                    [&](double part) { return coh >= 0 && with_bias(part) >= coh_d; }, complete);
                if (!complete) continue;
                const double d = with_bias(sum);
                if (coh < 0 || d < coh_d) coh = cs, coh_d = d;
            }
        return coh;
    }

    /// One query: coherence candidates first (continue the sources of known neighbours, Ashikhmin
    /// 2001); if the best of them is at least as good as the matches found so far, take it
    /// without searching, else search the database and keep the candidate only if it is within
    /// (1 + coherence) of the database match. Then the paste.
    Status process(int tx, int ty, bool scaffold_phase) {
        const int nk = detail::build_query(st, tx, ty, o.alpha_known, query.data(), wts.data(), o.texture_weight);
        int best = -1;
        double best_d = 0;
        bool coherent = false;
        int coh = -1;
        double coh_d = 0;
        if (nk > 0 && o.coherence > 0) coh = coherence_candidate(tx, ty, coh_d);
        const double mean_db = db_count ? db_sum / double(db_count) : -1e300;
        if (coh >= 0 && coh_d <= mean_db) {
            best = coh;
            best_d = coh_d;
            coherent = true;
        } else {
            const std::vector<float>& b = !bias_kept.empty() && kept_smooth(tx, ty) ? bias_kept : bias;
            const SearchIndex::Match m = db->index.nearest(query.data(), wts.data(), b.data());
            best = db->centres[m.index];
            best_d = double(m.distance);
            db_sum += best_d;
            ++db_count;
            const double unbiased = double(m.distance) - double(b[m.index]);
            if (coh >= 0 && coh_d <= double(m.distance) + o.coherence * unbiased) {
                best = coh;
                best_d = coh_d;
                coherent = true;
            }
        }
        match_sum += best_d;
        ++matches;
        if (coherent) ++res.coherent_patches;
        (scaffold_phase ? res.scaffold_patches : res.interior_patches)++;
        pastes.push_back(detail::PasteRecord{tx, ty, best % w - tx, best / w - ty});
        return paste(tx, ty, best % w, best / w, scaffold_phase);
    }

    /// Phase 0 (the scaffold: the marked centres) or 1 (the interiors): processes the windows
    /// with the most known pixels first; a stale entry is re-queued.
    Status fill_phase(int phase) {
        for (auto& b : bucket) b.clear();
        for (std::size_t c = 0; c < B; ++c)
            if (st.region[c] && st.prov[c] < 0 && (phase == 1 || (mark[c] & 1))) push(c);
        int top = maxk;
        std::size_t steps = 0;
        while (top >= 0) {
            if (bucket[std::size_t(top)].empty()) {
                --top;
                continue;
            }
            const std::size_t c = static_cast<std::size_t>(bucket[std::size_t(top)].back());
            bucket[std::size_t(top)].pop_back();
            if (known[c] >= window_size[c]) continue;  // window complete
            if (known[c] != top) {                     // stale: re-queue at its current count
                push(c);
                top = std::max(top, int(known[c]));
                continue;
            }
            // a centre whose own pixel is known but whose window is not: still useful in phase 1
            // (the boundary must be drawn), in phase 2 only unknown centres are queued
            if (phase == 1 && st.prov[c] >= 0) continue;
            const int x = bx0 + int(c % std::size_t(bw)), y = by0 + int(c / std::size_t(bw));
            CAMO_DETAIL_CHECK(process(x, y, phase == 0));
            // the window's centres gained known pixels: re-queue them at their new counts
            const int qxa = std::max(0, x - r), qxb = std::min(w - 1, x + r);
            for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy) {
                const std::size_t q0 = st.li(qxa, yy);
                for (std::size_t q = q0; q <= q0 + std::size_t(qxb - qxa); ++q) {
                    if (!st.region[q] || known[q] >= window_size[q]) continue;
                    if (phase == 0 && !(mark[q] & 1)) continue;
                    if (phase == 1 && st.prov[q] >= 0) continue;
                    push(q);
                    top = std::max(top, int(known[q]));
                }
            }
            if ((++steps & 63) == 0) {
                const double f = total ? double(total - todo) / double(total) : 1.0;
                CAMO_DETAIL_CHECK(progress.report("synthesis", f));
            }
        }
        return Status();
    }

    /// The outputs: the background everywhere, the region from its sources.
    Status composite() {
        const int bc = in.background_rgb.channels();
        const ConstImageView<std::uint8_t>& bg = in.background_rgb;
        // (of the size of background_lab, which has 12 bytes a pixel)
        res.image = detail::image_like<std::uint8_t>(in.background_lab, 3);
        res.provenance = detail::image_like<std::int32_t>(in.background_lab, 1, -1);
        return detail::parallel_chunks(ctx.parallel, std::size_t(h), detail::synth_grain_rows,
                                       [&](std::size_t, std::size_t y0, std::size_t y1) {
                                           for (int y = int(y0); y < int(y1); ++y) {
                                               const std::uint8_t* s = bg.row(y);
                                               std::uint8_t* d = res.image.row(y);
                                               if (bc == 3) {
                                                   std::memcpy(d, s, std::size_t(w) * 3);
                                               } else if (bc > 3) {
                                                   for (int x = 0; x < w; ++x, s += bc, d += 3)
                                                       d[0] = s[0], d[1] = s[1], d[2] = s[2];
                                               } else {
                                                   for (int x = 0; x < w; ++x, s += bc, d += 3)
                                                       d[0] = d[1] = d[2] = s[0];
                                               }
                                               if (y < by0 || y >= by0 + bh) continue;
                                               for (int x = bx0; x < bx0 + bw; ++x) {
                                                   const std::size_t c = st.li(x, y);
                                                   if (!st.region[c]) continue;
                                                   const int src = st.prov[c];
                                                   const std::uint8_t* p = bg.px(x + st.offx[c], y + st.offy[c]);
                                                   std::uint8_t* q = res.image.px(x, y);
                                                   for (int ch = 0; ch < 3; ++ch) q[ch] = p[bc >= 3 ? ch : 0];
                                                   res.provenance.at(x, y) = src;
                                               }
                                           }
                                       });
    }

    /// The stage images: the scaffold alone over a dimmed background, and the seams in red.
    Status stage_images() {
        const int bc = in.background_rgb.channels();
        const ConstImageView<std::uint8_t>& bg = in.background_rgb;
        auto in_box = [&](int x, int y) { return x >= bx0 && y >= by0 && x < bx0 + bw && y < by0 + bh; };
        res.scaffold = detail::image_like<std::uint8_t>(in.background_lab, 3);
        res.seams = Image<std::uint8_t>::copy_of(res.image.cview());
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx.parallel, std::size_t(h), detail::synth_grain_rows, [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = int(y0); y < int(y1); ++y)
                    for (int x = 0; x < w; ++x) {
                        const std::uint8_t* orig = bg.px(x, y);
                        std::uint8_t* sc = res.scaffold.px(x, y);
                        const bool reg = in_box(x, y) && st.region[st.li(x, y)];
                        if (!reg) {
                            for (int ch = 0; ch < 3; ++ch)
                                sc[ch] = static_cast<std::uint8_t>(orig[bc >= 3 ? ch : 0] / 3);
                            continue;
                        }
                        const std::uint8_t* d = res.image.px(x, y);
                        const bool scaffold = (mark[st.li(x, y)] & 2) != 0;
                        for (int ch = 0; ch < 3; ++ch) sc[ch] = scaffold ? d[ch] : 128;
                    }
            }));
        // seams: region pixels whose right or lower neighbour comes from a different source offset
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t c = st.li(x, y);
                if (!st.region[c]) continue;
                const std::int64_t oc = std::int64_t(st.prov[c]) - std::int64_t(st.gi(x, y));
                bool seam = false;
                if (x + 1 < w && st.region[c + 1])
                    seam = seam || std::int64_t(st.prov[c + 1]) - std::int64_t(st.gi(x + 1, y)) != oc;
                if (y + 1 < h && st.region[c + std::size_t(bw)])
                    seam = seam || std::int64_t(st.prov[c + std::size_t(bw)]) - std::int64_t(st.gi(x, y + 1)) != oc;
                if (seam) {
                    std::uint8_t* se = res.seams.px(x, y);
                    se[0] = 255;
                    se[1] = 0;
                    se[2] = 0;
                }
            }
        return Status();
    }

    Expected<SynthesisResult> run() {
        set_up();
        count_window_pixels();
        mark_scaffold_centres();
        res.database_rows = db->centres.size();
        res.clusters = db->index.clusters();
        CAMO_DETAIL_CHECK(fill_unknown());
        if (o.seams && o.seam_sweeps > 0) {
            CAMO_DETAIL_CHECK(progress.report("seams", 0.0));
            detail::refine_seams(st, pastes, o);
            CAMO_DETAIL_CHECK(progress.report("seams", 1.0));
        }
        CAMO_DETAIL_CHECK(progress.report("synthesis", 1.0));
        res.mean_match_distance = matches ? match_sum / double(matches) : 0.0;
        CAMO_DETAIL_CHECK(composite());
        if (o.stage_images) CAMO_DETAIL_CHECK(stage_images());
        return std::move(res);
    }

    /// The fill of the unknown region pixels (known, window_size and mark set): the scratch, the
    /// penalties and the bias of this database, then the scaffold and the interior phases.
    Status fill_unknown() {
        query.assign(static_cast<std::size_t>(dim), 0.0f);
        wts.assign(static_cast<std::size_t>(dim), 0.0f);
        distance_to_region();
        source_bias();
        const std::size_t G2 = std::size_t(P + 2) * std::size_t(P + 2);
        seam_diff.assign(G2, 0.0);
        seam_con.assign(G2, SeamConstraint{});
        maxk = n;
        bucket.assign(std::size_t(maxk + 1), std::vector<std::int32_t>());
        for (int phase = 0; phase < 2; ++phase) CAMO_DETAIL_CHECK(fill_phase(phase));
        if (todo != 0) return detail::error(Errc::internal, "synthesis left ", todo, " pixels unfilled");
        return Status();
    }

    /// The detail pixels of the input, filled again at full resolution (the fill of run() on
    /// them, the other region pixels known) from database `fine` against the maps `b`, `t` as
    /// they are; st.r is the refinement's reach on entry and on return.
    Status fill_detail(const PatchDatabase& fine, const float* b, const float* t) {
        const int reach = st.r;
        const float* rb = st.bmap;
        const float* rt = st.tmap;
        st.r = r;
        st.bmap = b;
        st.tmap = t;
        tmap_cut = t;
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t l = st.li(x, y);
                if (!st.region[l] || !in.detail.at(x, y)) continue;
                if (st.detail.empty()) st.detail.assign(B, 0);
                st.detail[l] = 1;
                st.prov[l] = -1;
                st.offx[l] = st.offy[l] = 0;
                ++todo;
            }
        total = todo;
        if (todo > 0) {
            db = &fine;
            count_window_pixels();
            for (std::size_t l = 0; l < B; ++l) mark[l] &= 2;  // (the scaffold bits of the coarse fill)
            std::vector<std::uint8_t> coarse_marks = mark;
            mark_scaffold_centres();
            for (std::size_t l = 0; l < B; ++l) mark[l] |= coarse_marks[l];
            // (quiet: the coarse run has reported "synthesis" up to 1 already; a cancel is seen
            // at the report after it)
            detail::Progress loud = progress;
            progress = detail::Progress();
            const Status filled = fill_unknown();
            progress = loud;
            CAMO_DETAIL_CHECK(filled);
            CAMO_DETAIL_CHECK(progress.report("synthesis", 1.0));
        }
        st.r = reach;
        st.bmap = rb;
        st.tmap = rt;
        st.sharp_bmap = b;
        st.sharp_tmap = t;
        return Status();
    }

    /// The structure-scale run at full resolution from the coarse run `c` (factor f): every
    /// region pixel takes the source of its block, the offset scaled by f (clamped to the image),
    /// then the seams are refined among the scaled offsets with windows f times larger.
    Expected<SynthesisResult> run_from(const Synthesizer& c, int f, const PatchDatabase* detail_db) {
        box_margin = f * (r + 2) + 2;  // reach beyond a block f - 1 before the region
        set_up(false);
        const float* sharp_b = st.bmap;
        const float* sharp_t = st.tmap;
        if (o.map_sigma > 0) {  // the coarse run's blurred maps, each block's value on its pixels
            bmap_blur.resize(std::size_t(w) * std::size_t(h));
            tmap_blur.resize(bmap_blur.size());
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t k = std::size_t(y) * std::size_t(w) + std::size_t(x);
                    bmap_blur[k] = c.st.bmap[c.st.gi(x / f, y / f)];
                    tmap_blur[k] = c.st.tmap[c.st.gi(x / f, y / f)];
                }
            st.bmap = bmap_blur.data();
            st.tmap = tmap_blur.data();
        }
        st.r = f * (r + 1);  // the refinement's reach: a coarse window grown by 2 fine pixels
        mark.assign(B, 0);
        for (int y = by0; y < by0 + bh; ++y)
            for (int x = bx0; x < bx0 + bw; ++x) {
                const std::size_t l = st.li(x, y);
                if (!st.region[l]) continue;
                const std::size_t lc = c.st.li(x / f, y / f);
                const int sx = std::min(w - 1, std::max(0, x + f * int(c.st.offx[lc])));
                const int sy = std::min(h - 1, std::max(0, y + f * int(c.st.offy[lc])));
                st.set_source(l, x, y, sx - x, sy - y);
                mark[l] = c.mark[lc];
            }
        todo = 0;
        pastes.clear();
        pastes.reserve(c.pastes.size());
        for (const detail::PasteRecord& p : c.pastes)
            pastes.push_back(detail::PasteRecord{f * p.tx + (f - 1) / 2, f * p.ty + (f - 1) / 2, f * p.ox, f * p.oy});
        res.database_rows = c.res.database_rows;
        res.clusters = c.res.clusters;
        res.scaffold_patches = c.res.scaffold_patches;
        res.interior_patches = c.res.interior_patches;
        res.coherent_patches = c.res.coherent_patches;
        res.mean_match_distance = c.res.mean_match_distance;
        if (detail_db) CAMO_DETAIL_CHECK(fill_detail(*detail_db, sharp_b, sharp_t));
        if (o.seams && o.seam_sweeps > 0) {
            if (o.seam_band > 0) {
                const std::vector<std::uint8_t> band = detail::seam_band(st, o.seam_band);
                detail::refine_seams(st, pastes, o, &band);
            } else {
                detail::refine_seams(st, pastes, o);
            }
        }
        CAMO_DETAIL_CHECK(composite());
        if (o.stage_images) CAMO_DETAIL_CHECK(stage_images());
        return std::move(res);
    }
};

/// The options of the full-resolution database of SynthesisInput::detail: the paper's matching
/// (with half its rows and clusters the face judge found 16 of 21 faces at easy instead of 19).
inline SynthesisOptions detail_options(const SynthesisOptions& o) {
    SynthesisOptions d = o;
    d.structure_scale = 1;
    d.map_sigma = 0;
    return d;
}

/// Whether database `db` (called `what` in the message) was built for this input with options
/// `o`: its patch size, its size (of the coarse images with a structure scale), the blur of its
/// map and whether its rows carry texture energies.
inline Status check_database_fits(const char* what, const PatchDatabase& db, const SynthesisInput& in,
                                  const SynthesisOptions& o) {
    const int f = o.structure_scale;
    if (db.patch_size != o.patch_size || db.width != (in.background_rgb.width() + f - 1) / f ||
        db.height != (in.background_rgb.height() + f - 1) / f || db.structure_scale != f)
        return detail::error(Errc::invalid_argument, what, " of ", db.width, "x", db.height, " with patch_size ",
                             db.patch_size, " and structure_scale ", db.structure_scale,
                             " does not fit this input with structure_scale ", f);
    if (db.map_sigma != o.map_sigma)
        return detail::error(Errc::invalid_argument, what, " built with map_sigma = ", detail::num(db.map_sigma),
                             " does not fit map_sigma = ", detail::num(o.map_sigma),
                             ": build it with the same options");
    if (db.index.rows() > 0 && (db.index.dim() > 4 * o.patch_size * o.patch_size) != (o.texture_weight > 0))
        return detail::error(Errc::invalid_argument, what, " built with", o.texture_weight > 0 ? "out" : "",
                             " texture energies does not fit texture_weight = ", detail::num(o.texture_weight),
                             ": build it with the same options");
    return Status();
}

/// synthesize() on validated arguments (`db` fits the input, or nullptr to build it here).
inline Expected<SynthesisResult> synthesize_impl(const SynthesisInput& in, const SynthesisOptions& o,
                                                 const PatchDatabase* db, const Context& ctx,
                                                 const PatchDatabase* detail_db = nullptr) {
    CAMO_DETAIL_CHECK(validate(in, o));
    // (a database built here always fits)
    if (db) CAMO_DETAIL_CHECK(check_database_fits("patch database", *db, in, o));
    if (detail_db) CAMO_DETAIL_CHECK(check_database_fits("detail patch database", *detail_db, in, detail_options(o)));
    PatchDatabase own;
    if (o.structure_scale > 1) {
        const CoarseInput ci(in, o.structure_scale);
        SynthesisOptions oc = coarse_options(o);
        oc.stage_images = false;
        CAMO_DETAIL_CHECK(validate(ci.in, oc));
        if (!db) {
            CAMO_DETAIL_ASSIGN(own, detail::build_patch_database_run(ci.in, oc, ctx));
            db = &own;
        }
        Synthesizer coarse(ci.in, oc, ctx, *db);
        SynthesisResult cr;
        CAMO_DETAIL_ASSIGN(cr, coarse.run());
        PatchDatabase own_detail;
        if (!in.detail.empty() && !detail_db) {
            CAMO_DETAIL_ASSIGN(own_detail, detail::build_patch_database_run(in, detail_options(o), ctx));
            detail_db = &own_detail;
        }
        Synthesizer fine(in, o, ctx, *db);
        return fine.run_from(coarse, o.structure_scale, in.detail.empty() ? nullptr : detail_db);
    }
    if (!db) {
        CAMO_DETAIL_ASSIGN(own, detail::build_patch_database_run(in, o, ctx));
        db = &own;
    }
    Synthesizer s(in, o, ctx, *db);
    return s.run();
}

}  // namespace detail

/// Synthesises the region (see the file comment). `db` must come from build_patch_database()
/// on the same background (with any region: the covered bonus follows `in.region`); pass
/// nullptr to build it here. ctx: see SynthesisOptions.
inline Expected<SynthesisResult> synthesize(const SynthesisInput& in, const SynthesisOptions& o,
                                            const PatchDatabase* db = nullptr, const Context& ctx = {}) {
    return detail::raise(detail::synthesize_impl(in, o, db, ctx));
}

namespace detail {

/// synthesis_energy()'s checks: the four images it reads (background_lab, background_map,
/// target_map, region) and the provenance of one size, every provenance value it reads (at a
/// region pixel) -1 or a pixel index inside the background, map_weight finite.
inline Status check_energy_input(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                 double map_weight) {
    CAMO_DETAIL_CHECK(check_view("background_lab", in.background_lab, 1u << 3));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "provenance", provenance));
    CAMO_DETAIL_CHECK(check_view("provenance", provenance, 1u << 1));
    CAMO_DETAIL_CHECK(check_view("background_map", in.background_map, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "background_map", in.background_map));
    CAMO_DETAIL_CHECK(check_view("target_map", in.target_map, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "target_map", in.target_map));
    CAMO_DETAIL_CHECK(check_view("region", in.region, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_lab", in.background_lab, "region", in.region));
    CAMO_DETAIL_CHECK(check_finite("map_weight", map_weight));
    const int w = provenance.width(), h = provenance.height();
    const std::int64_t n = std::int64_t(w) * std::int64_t(h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::int32_t p = provenance.at(x, y);
            if (in.region.at(x, y) && (p < -1 || p >= n))
                return error(Errc::out_of_bounds, "provenance at (", x, ", ", y, ") = ", p,
                             " is not allowed: a region pixel's provenance must be -1 or a background pixel index "
                             "y*width+x in [0, ",
                             static_cast<double>(n), ")");
        }
    return Status();
}

/// synthesis_energy() (returns its error, never raises).
inline Expected<double> synthesis_energy_impl(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                              double map_weight) {
    CAMO_DETAIL_CHECK(check_energy_input(in, provenance, map_weight));
    Image<float> lab = Image<float>::copy_of(in.background_lab);
    SynthState st;
    st.w = lab.width();
    st.h = lab.height();
    st.lab = lab.data();
    const int w = st.w, h = st.h;
    auto off = [&](int x, int y, int& ox, int& oy) {
        const std::int32_t p = in.region.at(x, y) ? provenance.at(x, y) : -1;
        if (p < 0) {
            ox = oy = 0;
            return;
        }
        ox = p % w - x;
        oy = p / w - y;
    };
    double e = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            int ox, oy;
            off(x, y, ox, oy);
            if (in.region.at(x, y))
                e += map_weight *
                     std::fabs(double(in.background_map.at(x + ox, y + oy)) - double(in.target_map.at(x, y)));
            if (x + 1 < w) {
                int qx, qy;
                off(x + 1, y, qx, qy);
                e += seam_cost(st, x, y, x + 1, y, ox, oy, qx, qy);
            }
            if (y + 1 < h) {
                int qx, qy;
                off(x, y + 1, qx, qy);
                e += seam_cost(st, x, y, x, y + 1, ox, oy, qx, qy);
            }
        }
    return e;
}

}  // namespace detail

/// The energy the seam refinement lowers, for a given provenance map: map_weight times the
/// segment-map mismatch |S_B(source) - T(p)| summed over the region, plus the seam cost of every
/// 4-neighbour pair with different offsets (pixels outside the region have offset 0).
/// background_lab (3 channels), background_map, target_map, region and provenance (1 channel)
/// must have one size; the provenance of a region pixel must be -1 (no source) or a pixel index
/// y*width+x of the background (values outside the region are not read); map_weight finite.
inline Expected<double> synthesis_energy(const SynthesisInput& in, const ConstImageView<std::int32_t>& provenance,
                                         double map_weight) {
    return detail::raise(detail::synthesis_energy_impl(in, provenance, map_weight));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_SYNTHESIS_HPP
// #include "distractors.hpp" (amalgamated)
// camo - distracting segments (paper section 5, "Adding distracting segments").
// SPDX-License-Identifier: MIT
//
// After the luminance optimisation, background segments that lie wholly or partly under a figure
// are copied onto the figure's optimised map: inside the figure, the pixels of a chosen segment
// take that segment's background level. Their outlines cut across the figure's own segment
// boundaries, so the figure's shape is harder to find.
//
// Which segments are candidates. The segmentation must be of the whole background (not cropped
// by the figures): a segment's "footprint" is the set of its pixels inside the figure mask. A
// segment is a candidate when
//  * its paintable footprint (footprint minus critical pixels) has at least
//    max(min_overlap_pixels, ceil(min_overlap_fraction * figure pixels)) pixels: specks are
//    ignored, they would only add noise the synthesis cannot follow;
//  * its footprint is at most max_segment_fraction_of_figure * figure pixels: a segment that
//    covers most of the figure would replace the figure's map wholesale (the paper notes that
//    "larger-area segments" change the result noticeably), not distract from it;
//  * with skip_segments_touching_critical, its footprint does not touch the critical mask.
// Both wholly covered segments and segments that reach out of the figure qualify.
//
// Nesting. The candidates (in ascending id order) are shuffled by a Fisher-Yates shuffle driven
// by detail::Rng(seed); the chosen ones are the first round(ratio * n) of that order. The order does
// not depend on the ratio, so with the same seed the easy (0.5), medium (0.8) and hard (1.0) sets
// are nested: each is a prefix of the next.
//
// Critical regions. Pixels of the critical mask are never painted (the rest of a segment that
// reaches into the critical region is still painted, unless skip_segments_touching_critical is
// set, which drops such segments altogether). Background segments are disjoint, so the painted
// pixels of different segments never compete and the painting order is irrelevant.
#ifndef CAMO_DISTRACTORS_HPP
#define CAMO_DISTRACTORS_HPP

// #include "error.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// #include "detail/random.hpp" (amalgamated)
// #include "segment.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct DistractorOptions {
    double ratio = 0.8;                   ///< share of the candidates pasted, in [0, 1]
    std::uint64_t seed = 1;               ///< drives the candidate order
    double min_overlap_fraction = 0.002;  ///< smallest paintable footprint, share of the figure's pixels
    int min_overlap_pixels = 16;          ///< smallest paintable footprint in pixels
    /// Largest footprint, share of the figure's pixels. On the bundled sample (85 background
    /// segments, 12 under the cat) 0.35 let a 31% and an 18% segment in, and ratio 0.5 repainted
    /// half the figure; 0.15 keeps the distractors to breaking boundaries.
    double max_segment_fraction_of_figure = 0.15;
    bool skip_segments_touching_critical = false;  ///< drop segments whose footprint meets the critical mask
};

struct DistractorPlan {
    /// Candidate background segment ids in the seeded order (see the top of this file).
    std::vector<std::int32_t> candidates;
    /// Footprint (pixels inside the figure) of each candidate, parallel to `candidates`.
    std::vector<std::size_t> footprint;
    /// The chosen ids: the first round(ratio * candidates.size()) candidates, in the same order.
    std::vector<std::int32_t> chosen;
    /// 255 where a pixel is to be painted (figure pixel of a chosen segment, not critical).
    Mask painted;
    std::size_t pixels_painted = 0;
    std::size_t figure_pixels = 0;
};

namespace detail {

inline Status check_distractor_options(const DistractorOptions& o) {
    CAMO_DETAIL_CHECK(check_range("ratio", o.ratio, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_range("min_overlap_fraction", o.min_overlap_fraction, 0.0, 1.0));
    CAMO_DETAIL_CHECK(check_range("max_segment_fraction_of_figure", o.max_segment_fraction_of_figure, 0.0, 1.0));
    if (o.min_overlap_pixels < 0)
        return error(Errc::invalid_argument, "min_overlap_pixels = ", o.min_overlap_pixels,
                     " is not allowed: must be >= 0");
    return Status();
}

}  // namespace detail

/// Checks every rule of DistractorOptions (returns the error, never raises); the fields are
/// named "prefix.field" for a non-empty prefix (the pipeline's "distractors").
inline Status check(const DistractorOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_distractor_options(o));
}

namespace detail {

/// Number of the first candidates chosen for a ratio: round(ratio * n), monotone in ratio.
inline std::size_t distractor_count(double ratio, std::size_t n) {
    const double k = std::floor(ratio * static_cast<double>(n) + 0.5);
    if (!(k > 0)) return 0;
    return std::min(n, static_cast<std::size_t>(k));
}

/// The engine of plan_distractors(): checks its arguments, returns its error (never raises).
inline Expected<DistractorPlan> plan_distractors_impl(const Segmentation& background_full,
                                                      const ConstImageView<std::uint8_t>& figure_mask,
                                                      const ConstImageView<std::uint8_t>& critical,
                                                      const DistractorOptions& options) {
    CAMO_DETAIL_CHECK(check_distractor_options(options));
    CAMO_DETAIL_CHECK(check_segmentation("background_full", background_full));
    const ConstImageView<std::int32_t> labels = background_full.labels.cview();
    CAMO_DETAIL_CHECK(check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "figure_mask", figure_mask));
    if (!critical.empty()) {
        CAMO_DETAIL_CHECK(check_view("critical", critical, 1u << 1));
        CAMO_DETAIL_CHECK(check_same_size("figure_mask", figure_mask, "critical", critical));
    }
    const Rect box = mask_bbox(figure_mask);
    if (box.empty()) return error(Errc::empty_input, "figure_mask has no nonzero pixel: no figure to distract from");
    CAMO_DETAIL_CHECK(check_labels("background_full", background_full, box));
    const std::size_t ns = background_full.size();
    std::vector<std::size_t> foot(ns, 0), paintable(ns, 0);
    std::vector<std::uint8_t> touches(ns, 0);
    std::size_t nf = 0;
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* m = figure_mask.row(y);
        const std::int32_t* l = labels.row(y);
        const std::uint8_t* c = critical.empty() ? nullptr : critical.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!m[x]) continue;
            const std::int32_t id = l[x];
            if (id < 0)
                return error(Errc::invalid_argument, "background_full has label -1 at figure pixel (", x, ", ", y,
                             "): pass the segmentation of the whole background, not one cropped by the figures");
            ++nf;
            const std::size_t s = static_cast<std::size_t>(id);
            ++foot[s];
            if (c && c[x])
                touches[s] = 1;
            else
                ++paintable[s];
        }
    }
    const double fnf = static_cast<double>(nf);
    const double min_px =
        std::max(static_cast<double>(options.min_overlap_pixels), std::ceil(options.min_overlap_fraction * fnf));
    const double max_px = options.max_segment_fraction_of_figure * fnf;
    DistractorPlan plan;
    plan.figure_pixels = nf;
    for (std::size_t s = 0; s < ns; ++s) {
        if (foot[s] == 0) continue;
        if (static_cast<double>(paintable[s]) < min_px || paintable[s] == 0) continue;
        if (static_cast<double>(foot[s]) > max_px) continue;
        if (options.skip_segments_touching_critical && touches[s]) continue;
        plan.candidates.push_back(static_cast<std::int32_t>(s));
    }
    Rng rng(options.seed);
    for (std::size_t i = plan.candidates.size(); i > 1; --i) {
        const std::size_t j = static_cast<std::size_t>(rng.below(i));
        std::swap(plan.candidates[i - 1], plan.candidates[j]);
    }
    for (std::int32_t id : plan.candidates) plan.footprint.push_back(foot[static_cast<std::size_t>(id)]);
    const std::size_t k = distractor_count(options.ratio, plan.candidates.size());
    plan.chosen.assign(plan.candidates.begin(), plan.candidates.begin() + static_cast<std::ptrdiff_t>(k));
    std::vector<std::uint8_t> is_chosen(ns, 0);
    for (std::int32_t id : plan.chosen) is_chosen[static_cast<std::size_t>(id)] = 1;
    plan.painted = image_like<std::uint8_t>(figure_mask, 1, 0);
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* m = figure_mask.row(y);
        const std::int32_t* l = labels.row(y);
        const std::uint8_t* c = critical.empty() ? nullptr : critical.row(y);
        std::uint8_t* p = plan.painted.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!m[x] || (c && c[x]) || !is_chosen[static_cast<std::size_t>(l[x])]) continue;
            p[x] = 255;
            ++plan.pixels_painted;
        }
    }
    return plan;
}

/// The engine of apply_distractors(): checks its arguments, returns its error (never raises).
inline Expected<std::size_t> apply_distractors_impl(const DistractorPlan& plan, const Segmentation& background_full,
                                                    const ImageView<float>& target_map) {
    CAMO_DETAIL_CHECK(check_segmentation("background_full", background_full));
    const ConstImageView<std::int32_t> labels = background_full.labels.cview();
    CAMO_DETAIL_CHECK(check_view("target_map", target_map, 1u << 1));
    CAMO_DETAIL_CHECK(
        check_same_size("background_full labels", labels, "target_map", ConstImageView<float>(target_map)));
    CAMO_DETAIL_CHECK(check_view("plan.painted", plan.painted.cview(), 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "plan.painted", plan.painted.cview()));
    const Rect box = mask_bbox(plan.painted.cview());
    if (box.empty()) return std::size_t(0);
    CAMO_DETAIL_CHECK(check_labels("background_full", background_full, box));
    for (int y = box.y; y < box.bottom(); ++y) {  // check first: nothing is written on an error
        const std::uint8_t* p = plan.painted.row(y);
        const std::int32_t* l = labels.row(y);
        for (int x = box.x; x < box.right(); ++x)
            if (p[x] && l[x] < 0)
                return error(Errc::invalid_argument, "plan.painted marks pixel (", x, ", ", y,
                             ") which background_full does not label: the plan was made for another segmentation");
    }
    std::size_t changed = 0;
    for (int y = box.y; y < box.bottom(); ++y) {
        const std::uint8_t* p = plan.painted.row(y);
        const std::int32_t* l = labels.row(y);
        float* t = target_map.row(y);
        for (int x = box.x; x < box.right(); ++x) {
            if (!p[x]) continue;
            const float v = background_full.segments[static_cast<std::size_t>(l[x])].value;
            changed += t[x] != v;
            t[x] = v;
        }
    }
    return changed;
}

}  // namespace detail

/// Plans the distracting segments of one figure: the candidates of `background_full` (the
/// segmentation of the whole, uncut background) under `figure_mask`, their seeded order and the
/// chosen prefix (see the top of this file). `critical` (same frame, may be empty) is never
/// painted. All images are in the background frame.
/// Errors: a bad segmentation, masks that are empty, multi-channel or of another size, a figure
/// mask without a pixel or with a pixel the segmentation does not label, options out of range
/// (ratio NaN or outside [0, 1], fractions outside [0, 1], min_overlap_pixels < 0).
inline Expected<DistractorPlan> plan_distractors(const Segmentation& background_full,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<std::uint8_t>& critical,
                                                 const DistractorOptions& options = {}) {
    return detail::raise(detail::plan_distractors_impl(background_full, figure_mask, critical, options));
}

/// Paints a plan onto the optimised target map (L*, background frame): every painted pixel takes
/// the level value (Segment::value) of its background segment. Returns the number of pixels whose
/// value changed. Errors: a bad segmentation, an empty or multi-channel target map, a plan or map
/// of another size than the segmentation, a painted pixel the segmentation does not label.
inline Expected<std::size_t> apply_distractors(const DistractorPlan& plan, const Segmentation& background_full,
                                               const ImageView<float>& target_map) {
    return detail::raise(detail::apply_distractors_impl(plan, background_full, target_map));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DISTRACTORS_HPP
// #include "background_warp.hpp" (amalgamated)
// camo - background warping (paper section 5, "Background warping", Figure 9).
// SPDX-License-Identifier: MIT
//
// A figure placed near the silhouette of a background object (the contour of a mountain against
// the sky) may protrude across it: its ear sticks out into the sky and gives it away. The paper
// warps the background border "to fit the figure contour" with Moving Least Squares (Schaefer et
// al. 2006). Here:
//
// 1. Strong contour. Around the figure (its bounding box grown by R = radius_fraction x its
//    diagonal: the window, the only part of the image that may change) the level values of the
//    full background segmentation are split into a dark and a bright class at the threshold that
//    maximises the between-class variance (Otsu, exact over the few level values). The split is a
//    strong contour only if the two class means differ by at least min_contrast L*; otherwise
//    nothing is warped. The figure's home class is the class of most of the background under it,
//    the other one is the minor class.
// 2. Protrusion. A connected component (4-neighbours, inside the window) of the minor class is a
//    region the figure protrudes into when its pixels outside the figure are at least as many as
//    those under it, and at least min_region_fraction x the figure's pixels (so a dark rock hidden
//    under the figure, or a speck next to it, is not one). The figure's outline pixels (figure
//    pixels with a 4-neighbour outside it) that lie in such a region lie across the contour:
//    outline_crossing_share() is their share of all outline pixels. It is what the warp lowers.
// 3. Handles. The figure grown by `margin` (a square) meets the protruded-into regions in one or
//    more protrusions (8-connected). Contour points are home-class pixels next to such a region;
//    each has a normal into the region (from the classes in a 7x7 neighbourhood), and each
//    protrusion takes the mean normal of its contour points as its direction. From every contour
//    point of a protrusion a ray runs in that direction; if it reaches the grown figure through
//    the region, the point is moved to where the ray leaves the grown figure (moves are capped
//    at R/2). Parallel rays never cross, so the moved handles (handle_spacing apart) cannot fold
//    the warp; they pull the home region over the protrusion and `margin` pixels beyond. Fixed
//    handles (from == to) keep the warp local: contour points and figure-outline points at least
//    a taper distance (1.5 x the largest move, and 2 handle spacings) from every moved handle,
//    and a ring on the window's border.
// 4. Warp. The MLS map of the handles (backward: to -> from, as mls_warp) is evaluated at every
//    window pixel (or on a grid_step grid and interpolated); its displacement fades to zero over
//    the outer half of R towards the window's sides that lie inside the image (a smoothstep), so
//    every pixel outside the window is unchanged, bit for bit. The background is resampled bilinearly through that map
//    (BackgroundWarp::source_map; remap() with it gives exactly BackgroundWarp::warped).
//
// crossing_after is measured on the warped class map (each window pixel takes the class of the
// source pixel the map points into, same threshold and home class): a figure that protruded and
// now lies inside its home region has a share near 0. The pipeline should re-segment the warped
// background before anything else runs (luminance, distractors, synthesis).
//
// Determinism: + - * / sqrt and comparisons only (MLS with alpha 1), fixed raster orders.
#ifndef CAMO_BACKGROUND_WARP_HPP
#define CAMO_BACKGROUND_WARP_HPP

// #include "error.hpp" (amalgamated)
// #include "detail/geometry.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// #include "detail/bilinear.hpp" (amalgamated)
// #include "segment.hpp" (amalgamated)
// #include "detail/mls.hpp" (amalgamated)
// camo - Moving Least Squares image deformation with point handles: affine, similarity and rigid
// (Schaefer, McPhail, Warren, "Image Deformation Using Moving Least Squares", SIGGRAPH 2006).
// SPDX-License-Identifier: MIT
//
// The deformation f moves handle p_i = from[i] to q_i = to[i]. At a point v each handle gets the
// weight w_i = 1 / |p_i - v|^(2 alpha); with the weighted centroids p* = sum w_i p_i / sum w_i,
// q* (likewise) and the hat vectors p^_i = p_i - p*, q^_i = q_i - q*, the paper's closed forms are
//   affine:      f(v) = (v - p*) M + q*,  M = (sum w_i p^_i^T p^_i)^-1 sum w_j p^_j^T q^_j
//   similarity:  f(v) = (v - p*) M + q*,  M = (1/mu_s) sum w_i [p^_i; -p^_i^perp]^T [q^_i; -q^_i^perp],
//                mu_s = sum w_i |p^_i|^2   (a rotation + uniform scale)
//   rigid:       the similarity's M normalised to a pure rotation
// (row vectors, as in the paper). f is exact at the handles: f(p_i) = q_i.
//
// How it is evaluated here (the same maps, arranged for accuracy and speed):
//  * the weights are scaled by the smallest |p_i - v|^(2 alpha), so the nearest handle weighs 1;
//    the scale cancels in every formula and nothing over- or underflows near or far from handles;
//  * coordinates are taken relative to v, and the map is written as v + displacement with the
//    handle displacements t_i = q_i - p_i, so identical handles (from == to) give exactly v and a
//    common translation of all handles is reproduced to rounding;
//  * the similarity and rigid fits use the complex-number form z = sum w conj(p^) q^ / mu_s;
//  * where a local affine system is numerically singular (det <= 1e-12 trace^2, only for nearly
//    collinear weighted handles) the similarity fit is used there; where the similarity has no
//    spread (mu_s = 0) the translation q* - p* is used. No NaN is ever produced for finite v.
// A call costs O(number of handles); handle data is stored as contiguous arrays (SoA).
//
// Image warps (mls_warp, mls_source_map) move the content at `from` to `to`: output(v) =
// src(f^-1(v)). They use backward mapping: the MLS map g with the roles swapped (handles to ->
// from) is evaluated at each output pixel centre and src is sampled bilinearly there. g is exact at
// the handles (output(to_i) = src(from_i)) but in between it only approximates f^-1 (an MLS map's
// inverse is not an MLS map); for moderate deformations the two are close. grid_step = n > 0
// evaluates g on every n-th pixel centre and interpolates the displacement bilinearly (fast mode,
// not exact at handles that fall between grid nodes).
//
// Determinism: only +, -, *, /, sqrt and comparisons are used for alpha in {0.5, 1, 1.5, 2};
// other alpha values call std::pow.
#ifndef CAMO_DETAIL_MLS_HPP
#define CAMO_DETAIL_MLS_HPP

// #include "../error.hpp" (amalgamated)
// #include "geometry.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)
// #include "parallel.hpp" (amalgamated)
// #include "progress.hpp" (amalgamated)
// #include "bilinear.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// Which family of local transforms the MLS deformation fits at each point.
enum class MlsKind { affine, similarity, rigid };

/// "affine", "similarity" or "rigid".
inline const char* mls_kind_name(MlsKind k) noexcept {
    switch (k) {
        case MlsKind::affine: return "affine";
        case MlsKind::similarity: return "similarity";
        case MlsKind::rigid: return "rigid";
    }
    return "unknown";
}

/// Options of the image warps.
struct MlsOptions {
    MlsKind kind = MlsKind::rigid;
    double alpha = 1.0;  ///< weight falloff exponent, w_i = 1 / |p_i - v|^(2 alpha); finite, > 0
    /// 0 = evaluate the map at every pixel (exact); n > 0 = evaluate it on a grid every n pixels
    /// and interpolate the displacement bilinearly (fast mode; 8 or 16 is usually invisible).
    int grid_step = 0;
    Border border = Border::clamp;  ///< how the source is sampled outside its bounds
    // The Context (the warps' last argument): its progress gets the stages "mls_warp" /
    // "mls_source_map"; its parallel hook runs the rows (the same bytes with or without it; with
    // a hook, progress is reported between batches of rows, on the calling thread); the output
    // is checked against its limits.
};

class MlsDeformation;

namespace detail {

/// Largest handle coordinate magnitude accepted (keeps every intermediate far from overflow).
inline constexpr double mls_max_coordinate = 1e15;
/// Source-coordinate maps are clamped to +-2^24 (where float still resolves whole pixels).
inline constexpr double mls_map_limit = 16777216.0;

inline Status mls_build(MlsDeformation& out, std::vector<Vec2> p, std::vector<Vec2> q, MlsKind kind, double alpha,
                        const char* pname, const char* qname);
inline Expected<MlsDeformation> mls_create_impl(std::vector<Vec2> from, std::vector<Vec2> to, MlsKind kind,
                                                double alpha);

inline std::string mls_point_text(Vec2 v) { return cat("(", num(v.x), ", ", num(v.y), ")"); }

}  // namespace detail

/// A Moving Least Squares deformation of the plane with point handles (see the top of this file).
/// A default-constructed deformation is the identity.
class MlsDeformation {
public:
    MlsDeformation() = default;

    /// Builds the deformation that moves from[i] to to[i]. Checks: equal sizes; finite coordinates
    /// (|c| <= 1e15); alpha finite and > 0; repeated `from` points must have equal targets (exact
    /// repeats are merged); affine needs >= 3 distinct, not collinear handles, similarity and
    /// rigid >= 2 distinct handles.
    static Expected<MlsDeformation> create(std::vector<Vec2> from, std::vector<Vec2> to, MlsKind kind,
                                           double alpha = 1.0) {
        return detail::raise(detail::mls_create_impl(std::move(from), std::move(to), kind, alpha));
    }

    /// f(v). Exact at the handles (returns to[i] when v == from[i]); finite for every finite v.
    Vec2 operator()(Vec2 v) const {
        const std::size_t n = px_.size();
        if (n <= 64) {
            double buf[64];
            return eval(v, buf);
        }
        std::vector<double> scratch(n);
        return eval(v, scratch.data());
    }

    /// Maps n points (in[k] -> out[k]; in and out may be the same array). Faster than n calls.
    void map_points(const Vec2* in, Vec2* out, std::size_t n) const {
        std::vector<double> scratch(px_.size());
        for (std::size_t k = 0; k < n; ++k) out[k] = eval(in[k], scratch.data());
    }

    MlsKind kind() const noexcept { return kind_; }
    double alpha() const noexcept { return alpha_; }
    /// Number of handles after merging exact repeats.
    std::size_t handle_count() const noexcept { return px_.size(); }
    Vec2 from(std::size_t i) const noexcept { return {px_[i], py_[i]}; }
    Vec2 to(std::size_t i) const noexcept { return {qx_[i], qy_[i]}; }

private:
    friend Status detail::mls_build(MlsDeformation&, std::vector<Vec2>, std::vector<Vec2>, MlsKind, double, const char*,
                                    const char*);

    enum class WeightMode { one, two, half, three_halves, general };

    double weight(double r) const {  // r = (min d^2) / d_i^2 in (0, 1]
        switch (wmode_) {
            case WeightMode::one: return r;
            case WeightMode::two: return r * r;
            case WeightMode::half: return std::sqrt(r);
            case WeightMode::three_halves: return r * std::sqrt(r);
            case WeightMode::general: break;
        }
        return std::pow(r, alpha_);
    }

    /// The map at v; s is scratch for handle_count() doubles.
    Vec2 eval(Vec2 v, double* s) const {
        const std::size_t n = px_.size();
        if (n == 0) return v;
        const double* px = px_.data();
        const double* py = py_.data();
        const double* tx = tx_.data();
        const double* ty = ty_.data();
        // pass 1: squared distances and their minimum
        double m = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < n; ++i) {
            const double dx = px[i] - v.x, dy = py[i] - v.y;
            const double d2 = dx * dx + dy * dy;
            s[i] = d2;
            m = d2 < m ? d2 : m;
        }
        if (m == 0) {  // on a handle: the weight is infinite, the map is the handle's target
            for (std::size_t i = 0; i < n; ++i)
                if (px[i] == v.x && py[i] == v.y) return {qx_[i], qy_[i]};
            for (std::size_t i = 0; i < n; ++i)  // |p_i - v|^2 underflowed: v is within 1e-154
                if (s[i] == 0) return {qx_[i], qy_[i]};
        }
        // pass 2: weights (the nearest handle weighs 1), centroids relative to v
        double sw = 0, spx = 0, spy = 0, stx = 0, sty = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const double w = weight(m / s[i]);
            s[i] = w;
            sw += w;
            spx += w * (px[i] - v.x);
            spy += w * (py[i] - v.y);
            stx += w * tx[i];
            sty += w * ty[i];
        }
        const double cx = spx / sw, cy = spy / sw;      // p* - v
        const double ts_x = stx / sw, ts_y = sty / sw;  // t* = q* - p*
        const double xx = -cx, xy = -cy;                // v - p*
        // pass 3: weighted moments of the hat vectors p^ and t^ = q^ - p^
        double dxv = 0, dyv = 0;  // displacement beyond t*
        if (kind_ == MlsKind::affine) {
            double a = 0, b = 0, c = 0, t00 = 0, t01 = 0, t10 = 0, t11 = 0;
            for (std::size_t i = 0; i < n; ++i) {
                const double hx = (px[i] - v.x) - cx, hy = (py[i] - v.y) - cy;
                const double ux = tx[i] - ts_x, uy = ty[i] - ts_y;
                const double wx = s[i] * hx, wy = s[i] * hy;
                a += wx * hx;
                b += wx * hy;
                c += wy * hy;
                t00 += wx * ux;
                t01 += wx * uy;
                t10 += wy * ux;
                t11 += wy * uy;
            }
            const double det = a * c - b * b, tr = a + c;
            if (det > 1e-12 * tr * tr && std::isfinite(det)) {
                // (v - p*) P^-1 T with P = [a b; b c] symmetric
                const double y0 = (c * xx - b * xy) / det, y1 = (a * xy - b * xx) / det;
                dxv = y0 * t00 + y1 * t10;
                dyv = y0 * t01 + y1 * t11;
            } else {
                similarity_part(tr, t00 + t11, t01 - t10, xx, xy, dxv, dyv);
            }
        } else {
            double mu = 0, dt = 0, cr = 0;
            for (std::size_t i = 0; i < n; ++i) {
                const double hx = (px[i] - v.x) - cx, hy = (py[i] - v.y) - cy;
                const double ux = tx[i] - ts_x, uy = ty[i] - ts_y;
                const double wx = s[i] * hx, wy = s[i] * hy;
                mu += wx * hx + wy * hy;
                dt += wx * ux + wy * uy;
                cr += wx * uy - wy * ux;
            }
            if (kind_ == MlsKind::similarity) {
                similarity_part(mu, dt, cr, xx, xy, dxv, dyv);
            } else {
                // rotation = direction of sum w conj(p^) q^ = (mu + dt, cr)
                double zr = mu + dt, zi = cr;
                double rr = 1, ri = 0;
                const double mm = std::max(std::fabs(zr), std::fabs(zi));
                if (mm > 0 && std::isfinite(mm)) {
                    zr /= mm;
                    zi /= mm;
                    const double len = std::sqrt(zr * zr + zi * zi);
                    rr = zr / len;
                    ri = zi / len;
                }
                const double er = rr - 1;
                dxv = xx * er - xy * ri;
                dyv = xx * ri + xy * er;
            }
        }
        Vec2 r(v.x + (ts_x + dxv), v.y + (ts_y + dyv));
        if (!std::isfinite(r.x) || !std::isfinite(r.y)) r = Vec2(v.x + ts_x, v.y + ts_y);
        return r;
    }

    /// (v - p*) * (dt + i cr) / mu as a complex product, 0 when mu is 0 or the ratio overflows.
    static void similarity_part(double mu, double dt, double cr, double xx, double xy, double& ox, double& oy) {
        double za = 0, zb = 0;
        if (mu > 0) {
            za = dt / mu;
            zb = cr / mu;
            if (!std::isfinite(za) || !std::isfinite(zb)) za = zb = 0;
        }
        ox = xx * za - xy * zb;
        oy = xx * zb + xy * za;
    }

    std::vector<double> px_, py_, qx_, qy_, tx_, ty_;
    MlsKind kind_ = MlsKind::rigid;
    double alpha_ = 1.0;
    WeightMode wmode_ = WeightMode::one;
};

namespace detail {

inline Status mls_build(MlsDeformation& out, std::vector<Vec2> p, std::vector<Vec2> q, MlsKind kind, double alpha,
                        const char* pname, const char* qname) {
    if (kind != MlsKind::affine && kind != MlsKind::similarity && kind != MlsKind::rigid)
        return error(Errc::invalid_argument, "kind = ", static_cast<int>(kind),
                     " is not allowed: must be MlsKind::affine, MlsKind::similarity or MlsKind::rigid");
    if (!std::isfinite(alpha) || !(alpha > 0))
        return error(Errc::invalid_argument, "alpha = ", num(alpha), " is not allowed: must be a finite number > 0");
    if (p.size() != q.size())
        return error(Errc::size_mismatch, qname, " has ", static_cast<double>(q.size()), " handles but ", pname,
                     " has ", static_cast<double>(p.size()), ": they must have the same number of handles");
    const std::size_t n = p.size();
    for (int pass = 0; pass < 2; ++pass) {
        const std::vector<Vec2>& a = pass == 0 ? p : q;
        for (std::size_t i = 0; i < n; ++i)
            if (!std::isfinite(a[i].x) || !std::isfinite(a[i].y) || std::fabs(a[i].x) > mls_max_coordinate ||
                std::fabs(a[i].y) > mls_max_coordinate)
                return error(Errc::invalid_argument, pass == 0 ? pname : qname, "[", static_cast<double>(i),
                             "] = ", mls_point_text(a[i]),
                             " is not allowed: coordinates must be finite numbers with magnitude at most 1e15");
    }
    // repeated source points: merge exact repeats, reject conflicting targets
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&p](std::size_t i, std::size_t j) {
        if (p[i].x != p[j].x) return p[i].x < p[j].x;
        if (p[i].y != p[j].y) return p[i].y < p[j].y;
        return i < j;
    });
    std::vector<char> keep(n, 1);
    std::size_t first = n ? order[0] : 0;  // smallest index of the current run of equal points
    for (std::size_t k = 1; k < n; ++k) {
        const std::size_t j = order[k];
        if (p[j] != p[first]) {
            first = j;
            continue;
        }
        if (q[first] != q[j])
            return error(Errc::invalid_argument, pname, "[", static_cast<double>(j), "] = ", mls_point_text(p[j]),
                         " is not allowed: it repeats ", pname, "[", static_cast<double>(first), "] but ", qname, "[",
                         static_cast<double>(j), "] = ", mls_point_text(q[j]), " differs from ", qname, "[",
                         static_cast<double>(first), "] = ", mls_point_text(q[first]),
                         "; equal handles must have equal targets");
        keep[j] = 0;
    }
    std::vector<Vec2> ps, qs;
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) {
            ps.push_back(p[i]);
            qs.push_back(q[i]);
        }
    const std::size_t need = kind == MlsKind::affine ? 3 : 2;
    if (ps.size() < need)
        return error(Errc::invalid_argument, pname, " has ", static_cast<double>(ps.size()), " distinct handles (",
                     static_cast<double>(n), " given): ", mls_kind_name(kind), " MLS needs at least ",
                     static_cast<double>(need),
                     kind == MlsKind::affine ? " distinct, non-collinear handles" : " distinct handles");
    if (kind == MlsKind::affine) {
        // the line through ps[0] and the handle farthest from it; collinear if all lie within
        // 1e-6 of that distance from the line
        std::size_t far = 1;
        double best = 0;
        for (std::size_t i = 1; i < ps.size(); ++i) {
            const double d = norm2(ps[i] - ps[0]);
            if (d > best) {
                best = d;
                far = i;
            }
        }
        const Vec2 dir = ps[far] - ps[0];
        const double len = norm(dir);
        double off = 0;
        for (std::size_t i = 1; i < ps.size(); ++i) off = std::max(off, std::fabs(cross(dir, ps[i] - ps[0])) / len);
        if (!(off > 1e-6 * len))
            return error(Errc::invalid_argument, pname, " has all ", static_cast<double>(ps.size()),
                         " distinct handles on one line (through ", pname, " points ", mls_point_text(ps[0]), " and ",
                         mls_point_text(ps[far]), "; largest distance from it ", num(off),
                         "): affine MLS needs at least 3 non-collinear handles");
    }
    MlsDeformation d;
    const std::size_t m = ps.size();
    d.px_.resize(m);
    d.py_.resize(m);
    d.qx_.resize(m);
    d.qy_.resize(m);
    d.tx_.resize(m);
    d.ty_.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
        d.px_[i] = ps[i].x;
        d.py_[i] = ps[i].y;
        d.qx_[i] = qs[i].x;
        d.qy_[i] = qs[i].y;
        d.tx_[i] = qs[i].x - ps[i].x;
        d.ty_[i] = qs[i].y - ps[i].y;
    }
    d.kind_ = kind;
    d.alpha_ = alpha;
    d.wmode_ = alpha == 1.0   ? MlsDeformation::WeightMode::one
               : alpha == 2.0 ? MlsDeformation::WeightMode::two
               : alpha == 0.5 ? MlsDeformation::WeightMode::half
               : alpha == 1.5 ? MlsDeformation::WeightMode::three_halves
                              : MlsDeformation::WeightMode::general;
    out = std::move(d);
    return Status();
}

/// The engine of MlsDeformation::create(), its checks included: returns its error, never raises.
inline Expected<MlsDeformation> mls_create_impl(std::vector<Vec2> from, std::vector<Vec2> to, MlsKind kind,
                                                double alpha) {
    MlsDeformation d;
    CAMO_DETAIL_CHECK(detail::mls_build(d, std::move(from), std::move(to), kind, alpha, "from", "to"));
    return d;
}

inline Status mls_check_options(const MlsOptions& opt) {
    if (opt.grid_step < 0)
        return error(Errc::invalid_argument, "grid_step = ", opt.grid_step,
                     " is not allowed: must be 0 (evaluate per pixel) or a grid spacing >= 1 in pixels");
    if (opt.border != Border::clamp && opt.border != Border::zero)
        return error(Errc::invalid_argument, "border = ", static_cast<int>(opt.border),
                     " is not allowed: must be Border::clamp or Border::zero");
    return Status();
}

}  // namespace detail

/// Checks every rule of MlsOptions (returns the error, never raises), naming the fields
/// "prefix.field" for a non-empty prefix.
inline Status check(const MlsOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::mls_check_options(o));
}

namespace detail {

/// The backward map of a warp that moves from -> to: validates both directions (names refer to
/// the caller's arguments), then builds the MLS map to -> from.
inline Status mls_backward(MlsDeformation& out, const std::vector<Vec2>& from, const std::vector<Vec2>& to,
                           const MlsOptions& opt) {
    {
        MlsDeformation forward;  // validation of the forward map only (from must be a valid handle set)
        Status s = mls_build(forward, from, to, opt.kind, opt.alpha, "from", "to");
        if (!s.ok()) return s;
    }
    return mls_build(out, to, from, opt.kind, opt.alpha, "to", "from");
}

inline float mls_map_value(double v) {
    return static_cast<float>(v < -mls_map_limit ? -mls_map_limit : (v > mls_map_limit ? mls_map_limit : v));
}

/// Produces the source coordinates of a backward map row by row (rows in increasing order).
class MlsRows {
public:
    MlsRows(const MlsDeformation& g, int width, int height, int step) : g_(&g), w_(width), step_(step) {
        if (step_ == 0) {
            pts_.resize(static_cast<std::size_t>(w_));
        } else {
            nx_ = static_cast<std::size_t>((static_cast<long long>(w_) - 2 + step_) / step_ + 1);
            pts_.resize(nx_);
            for (int k = 0; k < 2; ++k) {
                ndx_[k].resize(nx_);
                ndy_[k].resize(nx_);
            }
            rdx_.resize(nx_);
            rdy_.resize(nx_);
            // fractions fx / step for the offsets a row actually has (fx < min(step, width))
            const int nf = std::min(step_, std::max(width, height));
            frac_.resize(static_cast<std::size_t>(nf));
            for (int k = 0; k < nf; ++k) frac_[static_cast<std::size_t>(k)] = static_cast<double>(k) / step_;
        }
    }

    void row(int y, float* sx, float* sy) {
        const double vy = y + 0.5;
        if (step_ == 0) {
            for (int x = 0; x < w_; ++x) pts_[static_cast<std::size_t>(x)] = Vec2(x + 0.5, vy);
            g_->map_points(pts_.data(), pts_.data(), pts_.size());
            for (int x = 0; x < w_; ++x) {
                sx[x] = mls_map_value(pts_[static_cast<std::size_t>(x)].x);
                sy[x] = mls_map_value(pts_[static_cast<std::size_t>(x)].y);
            }
            return;
        }
        const long long j = y / step_;
        const int fy = y - static_cast<int>(j) * step_;
        load(0, j);
        if (fy == 0) {
            rdx_ = ndx_[0];
            rdy_ = ndy_[0];
        } else {
            load(1, j + 1);
            const double t = frac_[static_cast<std::size_t>(fy)];
            for (std::size_t i = 0; i < nx_; ++i) {
                rdx_[i] = ndx_[0][i] + t * (ndx_[1][i] - ndx_[0][i]);
                rdy_[i] = ndy_[0][i] + t * (ndy_[1][i] - ndy_[0][i]);
            }
        }
        std::size_t i = 0;
        int fx = 0;
        for (int x = 0; x < w_; ++x) {
            double dx = rdx_[i], dy = rdy_[i];
            if (fx != 0) {
                const double t = frac_[static_cast<std::size_t>(fx)];
                dx += t * (rdx_[i + 1] - rdx_[i]);
                dy += t * (rdy_[i + 1] - rdy_[i]);
            }
            sx[x] = mls_map_value((x + 0.5) + dx);
            sy[x] = mls_map_value(vy + dy);
            if (++fx == step_) {
                fx = 0;
                ++i;
            }
        }
    }

private:
    /// Makes node row j available in slot k (rows arrive in increasing order, so a row that was
    /// in slot 1 moves to slot 0).
    void load(int k, long long j) {
        if (loaded_[k] == j) return;
        if (k == 0 && loaded_[1] == j) {
            std::swap(ndx_[0], ndx_[1]);
            std::swap(ndy_[0], ndy_[1]);
            std::swap(loaded_[0], loaded_[1]);
            return;
        }
        const double vy = static_cast<double>(j) * step_ + 0.5;
        for (std::size_t i = 0; i < nx_; ++i) pts_[i] = Vec2(static_cast<double>(i) * step_ + 0.5, vy);
        g_->map_points(pts_.data(), pts_.data(), nx_);
        for (std::size_t i = 0; i < nx_; ++i) {
            ndx_[k][i] = pts_[i].x - (static_cast<double>(i) * step_ + 0.5);
            ndy_[k][i] = pts_[i].y - vy;
        }
        loaded_[k] = j;
    }

    const MlsDeformation* g_;
    int w_, step_;
    std::size_t nx_ = 0;
    std::vector<Vec2> pts_;
    std::vector<double> ndx_[2], ndy_[2], rdx_, rdy_, frac_;
    long long loaded_[2] = {-1, -1};
};

/// Bilinear sample at a map position, clamped to [-1, size + 1] first (same result as any
/// farther position, and safe for the integer conversion). Same arithmetic as sample_bilinear,
/// with a direct path when all four taps are inside.
template <class T>
void mls_sample(const ConstImageView<T>& src, float sx, float sy, float* out, Border border) {
    const int w = src.width(), h = src.height();
    double x = sx, y = sy;
    x = !(x >= -1.0) ? -1.0 : (x > w + 1.0 ? w + 1.0 : x);
    y = !(y >= -1.0) ? -1.0 : (y > h + 1.0 ? h + 1.0 : y);
    const double fx = x - 0.5, fy = y - 0.5;
    // floor without a libm call (|fx|, |fy| < 2^30 here); equal to std::floor
    int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
    x0 -= static_cast<double>(x0) > fx;
    y0 -= static_cast<double>(y0) > fy;
    const double flx = x0, fly = y0;
    if (x0 < 0 || y0 < 0 || x0 + 1 >= w || y0 + 1 >= h) {
        sample_bilinear(src, x, y, out, border);
        return;
    }
    const float ax = static_cast<float>(fx - flx), ay = static_cast<float>(fy - fly);
    const float w0 = (1 - ax) * (1 - ay), w1 = ax * (1 - ay), w2 = (1 - ax) * ay, w3 = ax * ay;
    const int c = src.channels();
    const T* p = src.px(x0, y0);
    const T* q = p + src.stride();
    for (int ch = 0; ch < c; ++ch) {
        float v = 0.0f;
        v += w0 * static_cast<float>(p[ch]);
        v += w1 * static_cast<float>(p[c + ch]);
        v += w2 * static_cast<float>(q[ch]);
        v += w3 * static_cast<float>(q[c + ch]);
        out[ch] = v;
    }
}

template <class T>
T mls_from_float(float v) {
    if constexpr (std::is_same<T, std::uint8_t>::value) {
        return to_u8(v);
    } else if constexpr (std::is_floating_point<T>::value) {
        return static_cast<T>(v);
    } else {
        const double lo = static_cast<double>(std::numeric_limits<T>::lowest());
        const double hi = static_cast<double>(std::numeric_limits<T>::max());
        double r = std::floor(static_cast<double>(v) + 0.5);
        r = !(r >= lo) ? lo : (r > hi ? hi : r);
        return static_cast<T>(r);
    }
}

/// Rows per parallel chunk of an MLS map: 16, or whole grid cells (a multiple of grid_step, at
/// least 32 rows) so that few grid rows are evaluated twice (each chunk makes its own MlsRows).
inline std::size_t mls_grain_rows(int step) {
    if (step <= 0) return 16;
    const std::size_t s = static_cast<std::size_t>(step);
    return s * ((32 + s - 1) / s);
}

/// Calls fn(y, sx, sy) for every row y of a width x height backward map, with the row's source
/// coordinates (as MlsRows makes them). Serially: rows in order, progress every 16 rows. With a
/// hook: batches of 16 chunks of mls_grain_rows(step) rows through the hook, progress before
/// each batch; fn must then write only what belongs to row y. The coordinates of a row do not
/// depend on where MlsRows started, so both give the same rows.
template <class RowFn>
Status mls_for_rows(const ParallelFor& hook, Progress& prog, const char* stage, const MlsDeformation& g, int width,
                    int height, int step, RowFn&& fn) {
    const std::size_t W = static_cast<std::size_t>(width), H = static_cast<std::size_t>(height);
    if (!hook) {
        MlsRows rows(g, width, height, step);
        std::vector<float> sx(W), sy(W);
        for (int y = 0; y < height; ++y) {
            if (y % 16 == 0) {
                Status s = prog.report(stage, static_cast<double>(y) / height);
                if (!s.ok()) return s;
            }
            rows.row(y, sx.data(), sy.data());
            fn(y, sx.data(), sy.data());
        }
        return Status();
    }
    const std::size_t grain = mls_grain_rows(step), batch = 16 * grain;
    for (std::size_t y0 = 0; y0 < H; y0 += batch) {
        Status s = prog.report(stage, static_cast<double>(y0) / static_cast<double>(H));
        if (!s.ok()) return s;
        s = parallel_chunks(hook, std::min(batch, H - y0), grain, [&](std::size_t, std::size_t b, std::size_t e) {
            MlsRows rows(g, width, height, step);
            std::vector<float> sx(W), sy(W);
            for (std::size_t y = y0 + b; y < y0 + e; ++y) {
                rows.row(static_cast<int>(y), sx.data(), sy.data());
                fn(static_cast<int>(y), sx.data(), sy.data());
            }
        });
        if (!s.ok()) return s;
    }
    return Status();
}

}  // namespace detail

namespace detail {

/// The engine of mls_warp(), its argument checks included: returns its error, never raises.
template <class T>
Expected<Image<T>> mls_warp_impl(const ConstImageView<T>& src, const std::vector<Vec2>& from,
                                 const std::vector<Vec2>& to, const MlsOptions& opt, const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("src", src));
    CAMO_DETAIL_CHECK(detail::mls_check_options(opt));
    MlsDeformation g;
    CAMO_DETAIL_CHECK(detail::mls_backward(g, from, to, opt));
    CAMO_DETAIL_ASSIGN(Image<T> out,
                       detail::create_image<T>(src.width(), src.height(), src.channels(), T(), ctx.limits));
    detail::Progress prog(&ctx.progress);
    const int w = src.width(), h = src.height(), c = src.channels();
    CAMO_DETAIL_CHECK(detail::mls_for_rows(
        ctx.parallel, prog, "mls_warp", g, w, h, opt.grid_step, [&](int y, const float* sx, const float* sy) {
            float pix[4];
            T* o = out.row(y);
            for (int x = 0; x < w; ++x) {
                detail::mls_sample(src, sx[x], sy[x], pix, opt.border);
                for (int ch = 0; ch < c; ++ch) o[std::ptrdiff_t(x) * c + ch] = detail::mls_from_float<T>(pix[ch]);
            }
        }));
    CAMO_DETAIL_CHECK(prog.report("mls_warp", 1.0));
    return out;
}

}  // namespace detail

/// Warps src so that the content at from[i] moves to to[i] (see the top of this file: backward
/// mapping with the MLS map to -> from, which approximates the inverse of the forward map and is
/// exact at the handles). The output has the size and channels of src. T = std::uint8_t (rounded
/// and clamped), float, or another arithmetic type. ctx: see MlsOptions.
template <class T>
Expected<Image<T>> mls_warp(const ConstImageView<T>& src, const std::vector<Vec2>& from, const std::vector<Vec2>& to,
                            const MlsOptions& opt = {}, const Context& ctx = {}) {
    return detail::raise(detail::mls_warp_impl(src, from, to, opt, ctx));
}

template <class T>
Expected<Image<T>> mls_warp(const Image<T>& src, const std::vector<Vec2>& from, const std::vector<Vec2>& to,
                            const MlsOptions& opt = {}, const Context& ctx = {}) {
    return detail::raise(detail::mls_warp_impl(src.cview(), from, to, opt, ctx));
}

namespace detail {

/// The engine of mls_source_map(), its argument checks included: returns its error, never raises.
inline Expected<Image<float>> mls_source_map_impl(int width, int height, const std::vector<Vec2>& from,
                                                  const std::vector<Vec2>& to, const MlsOptions& opt,
                                                  const Context& ctx) {
    if (width <= 0 || height <= 0)
        return detail::error(Errc::empty_input, "width x height = ", width, " x ", height,
                             " is not allowed: the map needs at least 1 x 1 pixels");
    CAMO_DETAIL_CHECK(detail::check_dims("source map", width, height, 2, sizeof(float), ctx.limits));
    CAMO_DETAIL_CHECK(detail::mls_check_options(opt));
    MlsDeformation g;
    CAMO_DETAIL_CHECK(detail::mls_backward(g, from, to, opt));
    CAMO_DETAIL_ASSIGN(Image<float> map, detail::create_image<float>(width, height, 2, 0.0f, ctx.limits));
    detail::Progress prog(&ctx.progress);
    CAMO_DETAIL_CHECK(detail::mls_for_rows(ctx.parallel, prog, "mls_source_map", g, width, height, opt.grid_step,
                                           [&](int y, const float* sx, const float* sy) {
                                               float* o = map.row(y);
                                               for (int x = 0; x < width; ++x) {
                                                   o[2 * std::ptrdiff_t(x)] = sx[x];
                                                   o[2 * std::ptrdiff_t(x) + 1] = sy[x];
                                               }
                                           }));
    CAMO_DETAIL_CHECK(prog.report("mls_source_map", 1.0));
    return map;
}

}  // namespace detail

/// The source-coordinate map of mls_warp for a width x height output: a 2-channel float image
/// whose pixel (x, y) holds the source position (pixel units, centre of pixel i at i + 0.5) that
/// mls_warp samples for output pixel (x, y), clamped to +-2^24. remap(img, map, border) then
/// gives exactly mls_warp(img, from, to, opt) for any image of that size; use it to warp several
/// images (an image and its mask) identically. opt.border is not used here. ctx: see MlsOptions.
inline Expected<Image<float>> mls_source_map(int width, int height, const std::vector<Vec2>& from,
                                             const std::vector<Vec2>& to, const MlsOptions& opt = {},
                                             const Context& ctx = {}) {
    return detail::raise(detail::mls_source_map_impl(width, height, from, to, opt, ctx));
}

namespace detail {

/// The engine of remap(), its argument checks included: returns its error, never raises.
template <class T>
Expected<Image<T>> remap_impl(const ConstImageView<T>& src, const ConstImageView<float>& map, Border border,
                              const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("src", src));
    CAMO_DETAIL_CHECK(detail::check_view("map", map, 1u << 2));
    if (border != Border::clamp && border != Border::zero)
        return detail::error(Errc::invalid_argument, "border = ", static_cast<int>(border),
                             " is not allowed: must be Border::clamp or Border::zero");
    for (int y = 0; y < map.height(); ++y) {
        const float* m = map.row(y);
        for (int x = 0; x < map.width(); ++x)
            if (!std::isfinite(m[2 * std::ptrdiff_t(x)]) || !std::isfinite(m[2 * std::ptrdiff_t(x) + 1]))
                return detail::error(
                    Errc::invalid_argument, "map(", x, ", ", y, ") = (", detail::num(m[2 * std::ptrdiff_t(x)]), ", ",
                    detail::num(m[2 * std::ptrdiff_t(x) + 1]), ") is not allowed: source coordinates must be finite");
    }
    CAMO_DETAIL_ASSIGN(Image<T> out,
                       detail::create_image<T>(map.width(), map.height(), src.channels(), T(), ctx.limits));
    const int c = src.channels();
    CAMO_DETAIL_CHECK(detail::parallel_chunks(
        ctx.parallel, static_cast<std::size_t>(map.height()), 16, [&](std::size_t, std::size_t y0, std::size_t y1) {
            float pix[4];
            for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                const float* m = map.row(y);
                T* o = out.row(y);
                for (int x = 0; x < map.width(); ++x) {
                    detail::mls_sample(src, m[2 * std::ptrdiff_t(x)], m[2 * std::ptrdiff_t(x) + 1], pix, border);
                    for (int ch = 0; ch < c; ++ch) o[std::ptrdiff_t(x) * c + ch] = detail::mls_from_float<T>(pix[ch]);
                }
            }
        }));
    return out;
}

}  // namespace detail

/// Resamples src through a source-coordinate map (2 channels: source x, source y in pixel units,
/// as made by mls_source_map): out(x, y) = bilinear sample of src at map(x, y). The output has the
/// map's size and src's channels; map values must be finite. ctx.parallel (optional) spreads the
/// rows over a job system (hooks.hpp): the same bytes with or without it; the output is checked
/// against ctx.limits.
template <class T>
Expected<Image<T>> remap(const ConstImageView<T>& src, const ConstImageView<float>& map, Border border = Border::clamp,
                         const Context& ctx = {}) {
    return detail::raise(detail::remap_impl(src, map, border, ctx));
}

template <class T>
Expected<Image<T>> remap(const Image<T>& src, const ConstImageView<float>& map, Border border = Border::clamp,
                         const Context& ctx = {}) {
    return detail::raise(detail::remap_impl(src.cview(), map, border, ctx));
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_MLS_HPP

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct BackgroundWarpOptions {
    /// Reach of the warp: the window is the figure's bounding box grown by this share of the box
    /// diagonal (at least 4 margins + 8 pixels), R. Moves are capped at R/2: a contour point whose
    /// ray does not reach the grown figure within R/2 stays, and a longer move is shortened to R/2.
    double radius_fraction = 0.5;
    double min_contrast = 25.0;         ///< L* between the two class means for a contour to be strong
    double min_region_fraction = 0.05;  ///< smallest protruded-into region outside the figure, share of figure pixels
    double margin = 3.0;                ///< pixels the contour is pushed beyond the figure's outline
    double handle_spacing = 4.0;        ///< pixels between moved handles on the contour
    int max_handles = 400;              ///< all handles (moved + fixed); spacings grow to fit
    MlsKind kind = MlsKind::rigid;
    double alpha = 1.0;  ///< MLS weight falloff exponent
    /// 0 = evaluate the MLS map at every window pixel; n > 0 = on every n-th pixel, displacement
    /// interpolated bilinearly in between (as MlsOptions::grid_step; 4 is invisible and faster).
    int grid_step = 4;
    // The background's size is checked against the limits of the Context, warp_background()'s
    // last argument.
};

struct BackgroundWarp {
    Image<std::uint8_t> warped;  ///< the warped background (size and channels of the input)
    /// 2 channels, full size: the source position each pixel was sampled from (pixel centres
    /// outside `window`). remap(img, source_map) warps any other image of this size the same way.
    Image<float> source_map;
    Rect window;                 ///< pixels that may differ from the input (empty: nothing warped)
    std::vector<Vec2> from, to;  ///< the handles: first `moved` are moved contour points, then fixed ones
    std::size_t moved = 0;
    double crossing_before = 0;         ///< outline_crossing_share before the warp
    double crossing_after = 0;          ///< the same share on the warped class map (see the top of this file)
    std::size_t protruding_pixels = 0;  ///< figure pixels inside protruded-into regions, before
    float threshold = 0;                ///< L* level split of the two classes
    double contrast = 0;                ///< difference of the two class means (L*)
    bool home_bright = false;           ///< the figure's home class is the bright one
};

/// Checks every rule of BackgroundWarpOptions (the ranges listed at warp_background) and returns
/// the first broken one (never raises). With a prefix p the fields are named "p.field".
inline Status check(const BackgroundWarpOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (!std::isfinite(o.radius_fraction) || !(o.radius_fraction > 0) || o.radius_fraction > 4)
        return detail::error(Errc::invalid_argument, p, "radius_fraction = ", detail::num(o.radius_fraction),
                             " is not allowed: must be a finite number in (0, 4]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_contrast").c_str(), o.min_contrast, 0.0, 100.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_region_fraction").c_str(), o.min_region_fraction, 0.0, 1000.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "margin").c_str(), o.margin, 0.0, 64.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "handle_spacing").c_str(), o.handle_spacing, 1.0, 256.0));
    if (o.max_handles < 16 || o.max_handles > 100000)
        return detail::error(Errc::invalid_argument, p, "max_handles = ", o.max_handles,
                             " is not allowed: must be an integer in [16, 100000]");
    if (o.kind != MlsKind::affine && o.kind != MlsKind::similarity && o.kind != MlsKind::rigid)
        return detail::error(Errc::invalid_argument, p, "kind = ", static_cast<int>(o.kind),
                             " is not allowed: must be MlsKind::affine, MlsKind::similarity or MlsKind::rigid");
    if (o.grid_step < 0 || o.grid_step > 64)
        return detail::error(Errc::invalid_argument, p, "grid_step = ", o.grid_step,
                             " is not allowed: must be 0 (every pixel) or a grid spacing in [1, 64] pixels");
    if (!std::isfinite(o.alpha) || !(o.alpha > 0) || o.alpha > 16)
        return detail::error(Errc::invalid_argument, p, "alpha = ", detail::num(o.alpha),
                             " is not allowed: must be a finite number in (0, 16]");
    return Status();
}

namespace detail {

/// check(o) (kept for the callers of this name).
inline Status check_bgwarp_options(const BackgroundWarpOptions& o) { return ::camo::check(o); }

/// The classes, masks and regions of one figure in its window (local coordinates).
struct ContourFrame {
    Rect win;
    int R = 0;
    std::size_t figure_pixels = 0;
    bool active = false;  ///< a strong contour exists in the window
    float threshold = 0;
    double contrast = 0;
    signed char home = 0;             ///< 0 dark, 1 bright
    std::vector<signed char> cls;     ///< -1 unknown, 0 dark, 1 bright
    std::vector<std::uint8_t> fig;    ///< 1 inside the figure
    std::vector<std::uint8_t> minor;  ///< 1 in a protruded-into minor region
    std::size_t idx(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(win.w) + static_cast<std::size_t>(x);
    }
};

/// Validates the shared arguments; fills the window, the figure and the labels' class values.
inline Status contour_frame_setup(const Segmentation& seg, const ConstImageView<std::uint8_t>& mask,
                                  const BackgroundWarpOptions& o, ContourFrame& f) {
    CAMO_DETAIL_CHECK(::camo::check(o));
    CAMO_DETAIL_CHECK(check_segmentation("background_full", seg));
    const ConstImageView<std::int32_t> labels = seg.labels.cview();
    CAMO_DETAIL_CHECK(check_view("figure_mask", mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background_full labels", labels, "figure_mask", mask));
    const Rect box = mask_bbox(mask);
    if (box.empty()) return error(Errc::empty_input, "figure_mask has no nonzero pixel: no figure to fit");
    const int W = labels.width(), H = labels.height();
    const double diag = std::sqrt(double(box.w) * box.w + double(box.h) * box.h);
    f.R =
        std::max(static_cast<int>(std::ceil(o.radius_fraction * diag)), static_cast<int>(std::ceil(4 * o.margin)) + 8);
    const int x0 = std::max(0, box.x - f.R), y0 = std::max(0, box.y - f.R);
    const int x1 = std::min(W, box.right() + f.R), y1 = std::min(H, box.bottom() + f.R);
    f.win = Rect{x0, y0, x1 - x0, y1 - y0};
    CAMO_DETAIL_CHECK(check_labels("background_full", seg, f.win));
    const std::size_t n = static_cast<std::size_t>(f.win.w) * static_cast<std::size_t>(f.win.h);
    f.fig.assign(n, 0);
    f.cls.assign(n, -1);
    f.minor.assign(n, 0);
    f.figure_pixels = 0;
    for (int y = 0; y < f.win.h; ++y) {
        const std::uint8_t* m = mask.row(f.win.y + y) + f.win.x;
        const std::int32_t* l = labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x) {
            if (!m[x]) continue;
            if (l[x] < 0)
                return error(Errc::invalid_argument, "background_full has label -1 at figure pixel (", f.win.x + x,
                             ", ", f.win.y + y,
                             "): pass the segmentation of the whole background, not one cropped by the figures");
            f.fig[f.idx(x, y)] = 1;
            ++f.figure_pixels;
        }
    }
    return Status();
}

/// Otsu split of the window's level values (exact over the distinct values; ties: the lower one).
inline void contour_classes(const Segmentation& seg, ContourFrame& f, const BackgroundWarpOptions& o) {
    std::vector<std::size_t> count(seg.size(), 0);
    for (int y = 0; y < f.win.h; ++y) {
        const std::int32_t* l = seg.labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x)
            if (l[x] >= 0) ++count[static_cast<std::size_t>(l[x])];
    }
    std::vector<std::pair<float, double>> vc;
    for (std::size_t s = 0; s < count.size(); ++s)
        if (count[s]) vc.push_back({seg.segments[s].value, static_cast<double>(count[s])});
    std::sort(vc.begin(), vc.end());
    std::vector<std::pair<float, double>> merged;
    for (const auto& p : vc) {
        if (!merged.empty() && merged.back().first == p.first)
            merged.back().second += p.second;
        else
            merged.push_back(p);
    }
    f.active = false;
    if (merged.size() < 2) return;
    double tot_n = 0, tot_s = 0;
    for (const auto& p : merged) {
        tot_n += p.second;
        tot_s += p.second * p.first;
    }
    double best = -1, n0 = 0, s0 = 0;
    std::size_t best_k = 0;
    double best_m0 = 0, best_m1 = 0;
    for (std::size_t k = 0; k + 1 < merged.size(); ++k) {
        n0 += merged[k].second;
        s0 += merged[k].second * merged[k].first;
        const double n1 = tot_n - n0, m0 = s0 / n0, m1 = (tot_s - s0) / n1;
        const double v = n0 * n1 * (m1 - m0) * (m1 - m0);
        if (v > best) {
            best = v;
            best_k = k;
            best_m0 = m0;
            best_m1 = m1;
        }
    }
    f.threshold = 0.5f * (merged[best_k].first + merged[best_k + 1].first);
    f.contrast = best_m1 - best_m0;
    f.active = f.contrast >= o.min_contrast;
}

/// Class of a label under the frame's threshold.
inline signed char class_of_label(const Segmentation& seg, std::int32_t id, float threshold) {
    if (id < 0) return -1;
    return seg.segments[static_cast<std::size_t>(id)].value >= threshold ? 1 : 0;
}

/// Marks the protruded-into minor regions (see the top of this file) from f.cls and f.fig.
inline void contour_regions(ContourFrame& f, const BackgroundWarpOptions& o) {
    const int w = f.win.w, h = f.win.h;
    std::fill(f.minor.begin(), f.minor.end(), 0);
    if (!f.active) return;
    const signed char mc = static_cast<signed char>(1 - f.home);
    std::vector<std::int32_t> comp(f.cls.size(), -1);
    std::vector<std::size_t> stack, members;
    const double need = o.min_region_fraction * static_cast<double>(f.figure_pixels);
    std::int32_t next = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t s = f.idx(x, y);
            if (f.cls[s] != mc || comp[s] >= 0) continue;
            members.clear();
            stack.assign(1, s);
            comp[s] = next;
            std::size_t inside = 0, outside = 0;
            while (!stack.empty()) {
                const std::size_t p = stack.back();
                stack.pop_back();
                members.push_back(p);
                if (f.fig[p])
                    ++inside;
                else
                    ++outside;
                const int px = static_cast<int>(p % static_cast<std::size_t>(w)),
                          py = static_cast<int>(p / static_cast<std::size_t>(w));
                const int nx[4] = {px - 1, px + 1, px, px}, ny[4] = {py, py, py - 1, py + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
                    const std::size_t q = f.idx(nx[k], ny[k]);
                    if (f.cls[q] != mc || comp[q] >= 0) continue;
                    comp[q] = next;
                    stack.push_back(q);
                }
            }
            ++next;
            if (inside > 0 && outside >= inside && static_cast<double>(outside) >= need)
                for (std::size_t p : members) f.minor[p] = 1;
        }
}

/// Home class: the class of most figure pixels (ties: dark).
inline void contour_home(ContourFrame& f) {
    std::size_t n[2] = {0, 0};
    for (std::size_t i = 0; i < f.fig.size(); ++i)
        if (f.fig[i] && f.cls[i] >= 0) ++n[static_cast<std::size_t>(f.cls[i])];
    f.home = n[1] > n[0] ? 1 : 0;
}

/// Outline pixels and those of them in protruded-into regions.
inline double contour_share(const ContourFrame& f, std::size_t* protruding = nullptr) {
    const int w = f.win.w, h = f.win.h;
    std::size_t outline = 0, across = 0, prot = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t s = f.idx(x, y);
            if (!f.fig[s]) continue;
            prot += f.minor[s];
            // outside the window counts as outside the figure (the window is clipped by the image)
            const bool edge = (x == 0 || !f.fig[s - 1]) || (x + 1 == w || !f.fig[s + 1]) ||
                              (y == 0 || !f.fig[s - static_cast<std::size_t>(w)]) ||
                              (y + 1 == h || !f.fig[s + static_cast<std::size_t>(w)]);
            if (!edge) continue;
            ++outline;
            across += f.minor[s];
        }
    if (protruding) *protruding = prot;
    return outline ? static_cast<double>(across) / static_cast<double>(outline) : 0.0;
}

/// Dilation of a 0/1 mask (w x h) by a square of side 2r+1 (two passes of running counts).
inline std::vector<std::uint8_t> dilate_square(const std::vector<std::uint8_t>& m, int w, int h, int r) {
    if (r <= 0) return m;
    std::vector<std::uint8_t> tmp(m.size(), 0), out(m.size(), 0);
    const std::size_t W = static_cast<std::size_t>(w);
    for (int y = 0; y < h; ++y) {
        const std::size_t row = static_cast<std::size_t>(y) * W;
        int cnt = 0;
        for (int x = 0; x < std::min(r, w); ++x) cnt += m[row + static_cast<std::size_t>(x)];
        for (int x = 0; x < w; ++x) {
            if (x + r < w) cnt += m[row + static_cast<std::size_t>(x + r)];
            if (x - r - 1 >= 0) cnt -= m[row + static_cast<std::size_t>(x - r - 1)];
            tmp[row + static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(cnt > 0);
        }
    }
    for (int x = 0; x < w; ++x) {
        int cnt = 0;
        for (int y = 0; y < std::min(r, h); ++y)
            cnt += tmp[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)];
        for (int y = 0; y < h; ++y) {
            if (y + r < h) cnt += tmp[static_cast<std::size_t>(y + r) * W + static_cast<std::size_t>(x)];
            if (y - r - 1 >= 0) cnt -= tmp[static_cast<std::size_t>(y - r - 1) * W + static_cast<std::size_t>(x)];
            out[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(cnt > 0);
        }
    }
    return out;
}

inline double smoothstep01(double t) {
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return t * t * (3 - 2 * t);
}

/// Greedy spacing filter: true if p is at least `d` from every point of `pts`.
inline bool far_from_all(const std::vector<Vec2>& pts, Vec2 p, double d) {
    const double d2 = d * d;
    for (const Vec2& q : pts)
        if (norm2(q - p) < d2) return false;
    return true;
}

/// The window's classes under the frame's threshold, the home class and the protruded-into
/// regions (after contour_classes found a strong contour).
inline void contour_mark_regions(const Segmentation& seg, ContourFrame& f, const BackgroundWarpOptions& o) {
    for (int y = 0; y < f.win.h; ++y) {
        const std::int32_t* l = seg.labels.row(f.win.y + y) + f.win.x;
        for (int x = 0; x < f.win.w; ++x) f.cls[f.idx(x, y)] = class_of_label(seg, l[x], f.threshold);
    }
    contour_home(f);
    contour_regions(f, o);
}

/// The engine of outline_crossing_share (returns its error, never raises).
inline Expected<double> outline_crossing_share_impl(const Segmentation& background_full,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const BackgroundWarpOptions& options) {
    ContourFrame f;
    CAMO_DETAIL_CHECK(contour_frame_setup(background_full, figure_mask, options, f));
    contour_classes(background_full, f, options);
    if (!f.active) return 0.0;
    contour_mark_regions(background_full, f, options);
    return contour_share(f);
}

/// The steps of warp_background (the numbers at the top of this file), one member function each,
/// over the state they share: the frame, the protrusions, the handles and the output.
/// Coordinates are local to the window unless noted.
struct BackgroundWarper {
    /// A contour point: its centre, its normal into the region, its protrusion (-1: none).
    struct Contour {
        Vec2 c, n;
        std::int32_t k;
    };
    /// A handle candidate of a contour point: moved (from != to) or fixed.
    struct Cand {
        Vec2 from, to;
        bool moved;
    };

    const ConstImageView<std::uint8_t>& background;
    const Segmentation& background_full;
    const BackgroundWarpOptions& options;
    const Context& ctx;
    const ConstImageView<std::int32_t> labels;
    int W = 0, H = 0;  ///< the image
    ContourFrame f;
    BackgroundWarp out;
    // the window (set_geometry)
    int w = 0, h = 0;
    double R = 0, feather = 0, max_move = 0;
    bool side_l = false, side_t = false, side_r = false, side_b = false;  ///< window sides inside the image
    std::vector<std::uint8_t> grown;                                      ///< the figure grown by the margin
    // step 3 (handles)
    std::vector<std::int32_t> comp;  ///< protrusion of each pixel (-1: none)
    std::int32_t ncomp = 0;
    std::vector<Contour> contour;
    std::vector<Vec2> dir;  ///< per protrusion: the mean normal of its contour points
    std::vector<Cand> cands;
    double largest = 0;        ///< the largest move
    std::vector<Vec2> mf, mt;  ///< moved handles (from, to)
    double taper = 0;
    std::vector<Vec2> ring, anchors;  ///< border ring; all fixed handles (ring last)

    BackgroundWarper(const ConstImageView<std::uint8_t>& bg, const Segmentation& seg, const BackgroundWarpOptions& o,
                     const Context& context)
        : background(bg), background_full(seg), options(o), ctx(context), labels(seg.labels.cview()) {}

    /// The frame, and the output as an unchanged copy with the identity source map.
    Status start(const ConstImageView<std::uint8_t>& figure_mask) {
        CAMO_DETAIL_CHECK(contour_frame_setup(background_full, figure_mask, options, f));
        W = background.width();
        H = background.height();
        out.warped = Image<std::uint8_t>::copy_of(background);
        CAMO_DETAIL_ASSIGN(out.source_map, detail::create_image<float>(W, H, 2, 0.0f, ctx.limits));
        for (int y = 0; y < H; ++y) {
            float* m = out.source_map.row(y);
            for (int x = 0; x < W; ++x) {
                m[2 * std::ptrdiff_t(x)] = static_cast<float>(x) + 0.5f;
                m[2 * std::ptrdiff_t(x) + 1] = static_cast<float>(y) + 0.5f;
            }
        }
        return Status();
    }

    /// Steps 1 and 2: the strong contour and the protrusion. False: nothing to warp.
    bool find_protrusion() {
        contour_classes(background_full, f, options);
        out.threshold = f.threshold;
        out.contrast = f.contrast;
        if (!f.active) return false;
        contour_mark_regions(background_full, f, options);
        out.home_bright = f.home == 1;
        out.crossing_before = contour_share(f, &out.protruding_pixels);
        out.crossing_after = out.crossing_before;
        return out.protruding_pixels != 0;
    }

    /// The window's sizes, reach and sides, and the figure grown by the margin.
    void set_geometry() {
        w = f.win.w;
        h = f.win.h;
        R = f.R;
        feather = 0.5 * R;
        max_move = 0.5 * R;
        // falloff towards the window sides inside the image
        side_l = f.win.x > 0;
        side_t = f.win.y > 0;
        side_r = f.win.right() < W;
        side_b = f.win.bottom() < H;
        // the figure grown by the margin (a square of side 2m+1: at least m pixels in x and in y)
        const int mg = static_cast<int>(std::ceil(options.margin));
        grown = dilate_square(f.fig, w, h, mg);
    }

    /// The share of the warp's displacement at image point p (1 inside, 0 at the sides inside the image).
    double falloff(Vec2 p) const {
        double d = 1e300;
        if (side_l) d = std::min(d, p.x - f.win.x);
        if (side_t) d = std::min(d, p.y - f.win.y);
        if (side_r) d = std::min(d, f.win.right() - p.x);
        if (side_b) d = std::min(d, f.win.bottom() - p.y);
        return d >= feather ? 1.0 : smoothstep01(d / feather);
    }
    bool in_win(double x, double y) const { return x >= 0 && y >= 0 && x < w && y < h; }
    bool minor_at(Vec2 p) const {
        if (!in_win(p.x, p.y)) return false;
        return f.minor[f.idx(static_cast<int>(p.x), static_cast<int>(p.y))] != 0;
    }
    bool grown_at(Vec2 p) const {
        if (!in_win(p.x, p.y)) return false;
        return grown[f.idx(static_cast<int>(p.x), static_cast<int>(p.y))] != 0;
    }

    /// Protrusions: 8-connected components of (grown figure) x (protruded-into region).
    void label_protrusions() {
        comp.assign(f.fig.size(), -1);
        ncomp = 0;
        std::vector<std::size_t> stack;
        for (std::size_t s0 = 0; s0 < comp.size(); ++s0) {
            if (!grown[s0] || !f.minor[s0] || comp[s0] >= 0) continue;
            comp[s0] = ncomp;
            stack.assign(1, s0);
            while (!stack.empty()) {
                const std::size_t p = stack.back();
                stack.pop_back();
                const int px = static_cast<int>(p % static_cast<std::size_t>(w)),
                          py = static_cast<int>(p / static_cast<std::size_t>(w));
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int qx = px + dx, qy = py + dy;
                        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                        const std::size_t q = f.idx(qx, qy);
                        if (!grown[q] || !f.minor[q] || comp[q] >= 0) continue;
                        comp[q] = ncomp;
                        stack.push_back(q);
                    }
            }
            ++ncomp;
        }
    }

    /// Contour points: home pixels with a 4-neighbour in a protruded-into region; each belongs to
    /// the protrusion of such a neighbour (if any), and has a normal into the region. Then every
    /// protrusion's direction: the mean normal of its contour points.
    void find_contour_points() {
        dir.assign(static_cast<std::size_t>(ncomp), Vec2(0, 0));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t s = f.idx(x, y);
                if (f.cls[s] != f.home || f.minor[s]) continue;
                std::int32_t k = -1;
                bool touch = false;
                const int nx4[4] = {x - 1, x + 1, x, x}, ny4[4] = {y, y, y - 1, y + 1};
                for (int e = 0; e < 4; ++e) {
                    if (nx4[e] < 0 || ny4[e] < 0 || nx4[e] >= w || ny4[e] >= h) continue;
                    const std::size_t q = f.idx(nx4[e], ny4[e]);
                    if (!f.minor[q]) continue;
                    touch = true;
                    if (comp[q] >= 0 && (k < 0 || comp[q] < k)) k = comp[q];
                }
                if (!touch) continue;
                const Vec2 n = normal_into_region(x, y);
                contour.push_back(Contour{Vec2(x + 0.5, y + 0.5), n, k});
                if (k >= 0) dir[static_cast<std::size_t>(k)] = dir[static_cast<std::size_t>(k)] + n;
            }
        for (Vec2& d : dir) {
            const double len = norm(d);
            d = len > 0 ? (1.0 / len) * d : Vec2(0, 0);
        }
    }

    /// The unit normal into the region at pixel (x, y): sum of +-(q - c) over a 7x7 neighbourhood.
    Vec2 normal_into_region(int x, int y) const {
        double nx = 0, ny = 0;
        for (int dy = -3; dy <= 3; ++dy)
            for (int dx = -3; dx <= 3; ++dx) {
                const int qx = x + dx, qy = y + dy;
                if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                const std::size_t q = f.idx(qx, qy);
                const double sgn = f.minor[q] ? 1.0 : (f.cls[q] == f.home ? -1.0 : 0.0);
                nx += sgn * dx;
                ny += sgn * dy;
            }
        const double len = std::sqrt(nx * nx + ny * ny);
        return len > 0 ? Vec2(nx / len, ny / len) : Vec2(0, 0);
    }

    /// Moves: every contour point of a protrusion runs along the protrusion's mean normal
    /// (parallel rays never cross, so the warp does not fold) through the region into the grown
    /// figure and is moved to where the ray leaves it.
    void propose_moves() {
        for (const Contour& ct : contour) {
            if (ct.k < 0 || norm2(dir[static_cast<std::size_t>(ct.k)]) == 0) {
                cands.push_back(Cand{ct.c, ct.c, false});
                continue;
            }
            const Vec2 n = dir[static_cast<std::size_t>(ct.k)], c = ct.c;
            double t = 0;
            bool hit = false;
            for (; t <= max_move; t += 0.5) {
                const Vec2 p = c + t * n;
                if (grown_at(p)) {
                    hit = true;
                    break;
                }
                if (t > 1.5 && !minor_at(p)) break;  // the first samples may still be in c's pixel
            }
            if (!hit) {
                cands.push_back(Cand{c, c, false});
                continue;
            }
            bool left = false;
            for (; t <= 2.0 * R; t += 0.5) {
                const Vec2 p = c + t * n;
                if (!grown_at(p)) {
                    left = minor_at(p);
                    break;
                }
            }
            if (!left) continue;
            // moves longer than max_move are shortened to it: a protrusion too tall for a subtle
            // warp is still lowered evenly, not fixed in some places and left in others
            const double move = std::min(t, max_move);
            const Vec2 target = c + move * n;
            if (falloff(target + Vec2(f.win.x, f.win.y)) < 1.0) continue;
            cands.push_back(Cand{c, target, true});
            largest = std::max(largest, move);
        }
    }

    /// Moved handles: at least `spacing` apart (both ends), at most half of max_handles; and the
    /// taper distance. False: no moved handle.
    bool space_moved_handles() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        for (double sp = options.handle_spacing;; sp *= 1.25) {
            mf.clear();
            mt.clear();
            for (const Cand& c : cands)
                if (c.moved && far_from_all(mf, c.from, sp) && far_from_all(mt, c.to, 1.0)) {
                    mf.push_back(c.from);
                    mt.push_back(c.to);
                }
            if (mf.size() <= cap / 2) break;
        }
        if (mf.empty()) return false;
        taper = std::max(1.5 * largest, 2.0 * options.handle_spacing);
        return true;
    }
    bool far_from_moved(Vec2 p) const { return far_from_all(mf, p, taper) && far_from_all(mt, p, taper); }

    /// Ring anchors on the window border.
    void ring_anchors() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        const double ex = w, ey = h;
        const double sp = std::max(std::max(4.0, R / 3.0), 2.0 * (ex + ey) / (0.25 * static_cast<double>(cap)));
        const int nxs = std::max(1, static_cast<int>(std::ceil(ex / sp))),
                  nys = std::max(1, static_cast<int>(std::ceil(ey / sp)));
        for (int i = 0; i <= nxs; ++i) {
            const double px = ex * i / nxs;
            ring.push_back(Vec2(px, 0));
            ring.push_back(Vec2(px, ey));
        }
        for (int j = 1; j < nys; ++j) {
            const double py = ey * j / nys;
            ring.push_back(Vec2(0, py));
            ring.push_back(Vec2(ex, py));
        }
    }

    /// Fixed handles: contour and outline points beyond the taper distance (spaced to fit the
    /// handle budget), then the ring points not on a moved handle.
    void fixed_anchors() {
        const std::size_t cap = static_cast<std::size_t>(options.max_handles);
        std::vector<Vec2> fixed_c;
        for (const Cand& c : cands)
            if (!c.moved && far_from_moved(c.from)) fixed_c.push_back(c.from);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t s = f.idx(x, y);
                if (!f.fig[s] || f.minor[s]) continue;
                const bool edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h || !f.fig[s - 1] || !f.fig[s + 1] ||
                                  !f.fig[s - static_cast<std::size_t>(w)] || !f.fig[s + static_cast<std::size_t>(w)];
                if (edge && far_from_moved(Vec2(x + 0.5, y + 0.5))) fixed_c.push_back(Vec2(x + 0.5, y + 0.5));
            }
        const std::size_t budget = cap > mf.size() + ring.size() ? cap - mf.size() - ring.size() : 0;
        for (double sp = 2.0 * options.handle_spacing;; sp *= 1.25) {
            anchors.clear();
            for (const Vec2& p : fixed_c)
                if (far_from_all(anchors, p, sp) && far_from_all(ring, p, sp)) anchors.push_back(p);
            if (anchors.size() <= budget) break;
        }
        for (const Vec2& p : ring)
            if (far_from_all(mt, p, 1.0) && far_from_all(mf, p, 1.0)) anchors.push_back(p);
    }

    /// The handles in image coordinates into the output: the moved ones first, then the fixed.
    void emit_handles() {
        const Vec2 off(f.win.x, f.win.y);
        for (std::size_t i = 0; i < mf.size(); ++i) {
            out.from.push_back(mf[i] + off);
            out.to.push_back(mt[i] + off);
        }
        out.moved = mf.size();
        for (const Vec2& p : anchors) {
            out.from.push_back(p + off);
            out.to.push_back(p + off);
        }
    }

    /// Step 4's MLS map: backward (to -> from) in window coordinates; the forward map must be
    /// valid as well (as mls_warp checks).
    Expected<MlsDeformation> backward_map() const {
        MlsDeformation forward;
        CAMO_DETAIL_ASSIGN(forward, detail::mls_create_impl(out.from, out.to, options.kind, options.alpha));
        std::vector<Vec2> lf(mf), lt(mt);
        lf.insert(lf.end(), anchors.begin(), anchors.end());
        lt.insert(lt.end(), anchors.begin(), anchors.end());
        return detail::mls_create_impl(lt, lf, options.kind, options.alpha);
    }

    /// Step 4: every window pixel resampled through the faded map g; then crossing_after on the
    /// warped class map.
    void resample(const MlsDeformation& g) {
        out.window = f.win;
        MlsRows rows(g, w, h, options.grid_step);
        std::vector<float> rx(static_cast<std::size_t>(w)), ry(static_cast<std::size_t>(w));
        std::vector<signed char> cls_after(f.cls.size(), -1);
        const int ch = background.channels();
        float pix[4];
        for (int y = 0; y < h; ++y) {
            const int gy = f.win.y + y;
            rows.row(y, rx.data(), ry.data());
            float* m = out.source_map.row(gy);
            std::uint8_t* o = out.warped.row(gy);
            for (int x = 0; x < w; ++x) {
                const int gx = f.win.x + x;
                const Vec2 v(gx + 0.5, gy + 0.5);
                const double k = falloff(v);
                const Vec2 src(static_cast<double>(rx[static_cast<std::size_t>(x)]) + f.win.x,
                               static_cast<double>(ry[static_cast<std::size_t>(x)]) + f.win.y);
                const Vec2 s = v + k * (src - v);
                const float sx = mls_map_value(s.x), sy = mls_map_value(s.y);
                m[2 * std::ptrdiff_t(x + f.win.x)] = sx;
                m[2 * std::ptrdiff_t(x + f.win.x) + 1] = sy;
                mls_sample(background, sx, sy, pix, Border::clamp);
                for (int c = 0; c < ch; ++c) o[std::ptrdiff_t(gx) * ch + c] = mls_from_float<std::uint8_t>(pix[c]);
                // nearest source pixel's class
                int ix = static_cast<int>(std::floor(static_cast<double>(sx))),
                    iy = static_cast<int>(std::floor(static_cast<double>(sy)));
                ix = std::min(std::max(ix, 0), W - 1);
                iy = std::min(std::max(iy, 0), H - 1);
                cls_after[f.idx(x, y)] = class_of_label(background_full, labels.at(ix, iy), f.threshold);
            }
        }
        f.cls = std::move(cls_after);
        contour_regions(f, options);
        out.crossing_after = contour_share(f);
    }
};

/// The engine of warp_background (returns its error, never raises): the steps of BackgroundWarper.
inline Expected<BackgroundWarp> warp_background_impl(const ConstImageView<std::uint8_t>& background,
                                                     const Segmentation& background_full,
                                                     const ConstImageView<std::uint8_t>& figure_mask,
                                                     const BackgroundWarpOptions& options, const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("background", background));
    CAMO_DETAIL_CHECK(
        detail::check_dims("background", background.width(), background.height(), 2, sizeof(float), ctx.limits));
    CAMO_DETAIL_CHECK(check(options));
    CAMO_DETAIL_CHECK(detail::check_segmentation("background_full", background_full));
    CAMO_DETAIL_CHECK(
        detail::check_same_size("background", background, "background_full labels", background_full.labels.cview()));
    BackgroundWarper wk(background, background_full, options, ctx);
    CAMO_DETAIL_CHECK(wk.start(figure_mask));
    if (!wk.find_protrusion()) return std::move(wk.out);
    wk.set_geometry();
    wk.label_protrusions();
    wk.find_contour_points();
    wk.propose_moves();
    if (!wk.space_moved_handles()) return std::move(wk.out);
    wk.ring_anchors();
    wk.fixed_anchors();
    wk.emit_handles();
    MlsDeformation g;
    CAMO_DETAIL_ASSIGN(g, wk.backward_map());
    wk.resample(g);
    return std::move(wk.out);
}

}  // namespace detail

/// The share of the figure's outline pixels that lie across a strong background contour, i.e.
/// inside a region of the other class that the figure protrudes into (see the top of this file).
/// 0 when there is no strong contour around the figure. `background_full` must be the
/// segmentation of the whole background (not cropped by the figures); images in its frame.
/// Errors: as warp_background.
inline Expected<double> outline_crossing_share(const Segmentation& background_full,
                                               const ConstImageView<std::uint8_t>& figure_mask,
                                               const BackgroundWarpOptions& options = {}) {
    CAMO_TRY(check(options));
    return detail::raise(detail::outline_crossing_share_impl(background_full, figure_mask, options));
}

/// Warps the background so that strong contours the figure protrudes across go around it (see the
/// top of this file). `background` (1..4 channels), `background_full` (its segmentation, whole
/// image, not cropped) and `figure_mask` share one frame. Without a strong contour crossing the
/// figure the result is an unchanged copy with an empty window and no handles.
/// Errors: empty or mismatched images, a background larger than ctx.limits, a multi-channel
/// mask, a mask without a pixel or with a pixel the segmentation does not label, a bad
/// segmentation, options out of range
/// (radius_fraction in (0, 4], min_contrast in [0, 100], min_region_fraction in [0, 1000],
/// margin in [0, 64], handle_spacing in [1, 256], max_handles in [16, 100000], a valid kind,
/// alpha in (0, 16], grid_step in [0, 64]).
inline Expected<BackgroundWarp> warp_background(const ConstImageView<std::uint8_t>& background,
                                                const Segmentation& background_full,
                                                const ConstImageView<std::uint8_t>& figure_mask,
                                                const BackgroundWarpOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::warp_background_impl(background, background_full, figure_mask, options, ctx));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_BACKGROUND_WARP_HPP
// #include "scores.hpp" (amalgamated)
// camo - how well a figure is hidden and how findable it is: the measures of the report.
// SPDX-License-Identifier: MIT
//
//  * quality (detail/quality.hpp): QualityOptions, QualityScores, score_figure() and the reusable
//    QualityContext: immersion (texture against the ring around the figure), outline (the edge
//    across it) and recognisability (the figure's layout kept).
//  * findability (detail/findability.hpp): FindabilityOptions, Findability, score_findability()
//    and FindabilityContext / ClueLayout: how strongly the figure's layout stands out at its place
//    against everywhere else, normalised between nothing pasted (0) and the figure pasted (1),
//    the score difficulty aims at.
//  * hideability (detail/hideability.hpp): HideabilityOptions, hideability_map(),
//    hideability_at(): how much texture the background has at a figure's feature scale, i.e.
//    whether a place can hide the figure at all.
#ifndef CAMO_SCORES_HPP
#define CAMO_SCORES_HPP

// #include "detail/quality.hpp" (amalgamated)
// camo - quality scores of one hidden figure: immersion, outline, recognisability.
// SPDX-License-Identifier: MIT
//
// score_figure() measures a finished composite (the background with one figure hidden in it)
// against the figure's mask and the figure's own luminance. All three scores are computed in
// CIELab (color.hpp) and are deterministic (fixed summation order; std::sort only orders values).
//
// Notation. F = the figure's pixels (mask nonzero). Ring R = the pixels outside F whose centre is
// within distance r of the centre of a pixel of F (exact Euclidean distance transform), where
//     r = max(min_ring_width, ring_width * sqrt(|F|))   (pixels; default 0.25 sqrt(area), >= 3).
// The ring is clipped to the image.
//
// immersion, in (0, 1], higher is better. A window x window box around a pixel (clipped to the
// image) has five texture features: mean L*, standard deviation of L*, mean a*, mean b*, and mean
// gradient magnitude |grad L*| (central differences, coordinates clamped at the image border), all
// in Lab units. The samples are the boxes of the tiling of the image by window x window tiles that
// lie wholly in F (figure samples) or wholly in R (ring samples); a set without such a tile uses
// the boxes centred on each of its pixels instead. Two samples are neighbours when their centres
// are at most `window` apart in x and in y (adjacent tiles); neighbours are never matched, so the
// spatial correlation of adjacent boxes does not count as similarity. With nn(s, e) the Euclidean
// feature distance from sample s to the nearest non-neighbouring ring sample whose centre is at
// least e pixels from that of s,
//     D     = mean of nn(s, 0) over the figure samples (how foreign the figure's texture is),
//     D_ref = mean of nn(s, rho) over the ring samples (how well the surroundings match themselves),
//     immersion = (D_ref + jnd) / (max(D, D_ref) + jnd),
// rho = the mean depth of the figure samples (distance from their centre to the nearest pixel
// outside F): a figure sample's match lies at least its depth away, and on a background whose
// look drifts slowly (haze, a gradient sky) a match nearby is easier, so the ring's own matches
// are sought at the same distance. A sample with no eligible ring sample is left out of its
// mean (a mean over no sample is 0).
// 1 means each piece of the figure looks like some piece of its surroundings as closely as the
// surroundings' pieces look like each other; a flat patch in a busy texture, a foreign texture or
// foreign colours score low. Matching pieces one by one (not comparing pooled statistics) keeps
// a figure on the horizon honest: pooled over sky and rock, a dark furry patch looks average.
//
// outline, >= 0, lower is better, reported as the ratio (not inverted):
//     outline = (mean over outline pairs of |Lab(p) - Lab(q)| + jnd)
//             / (mean over ring pairs of |Lab(p) - Lab(q)| + jnd),
// outline pairs = 4-neighbour pairs (p, q) inside the image with exactly one of them in F, ring
// pairs = 4-neighbour pairs with both in R, |.| the Euclidean norm over L*, a*, b*. About 1: the
// outline is no stronger than any edge of the background around it; well above 1: a visible edge.
//
// recognisability, in [-1, 1], higher = easier to recognise: the Pearson correlation, over the
// pixels of F, of G*L_result and G*L_original, where G* is a normalised Gaussian smoothing of
// standard deviation sigma restricted to F (sum over F of g v / sum over F of g, so nothing from
// outside the figure leaks in; sigma = 0: no smoothing). 1 for a result whose L* inside F is an
// increasing affine function of the original, about 0 for unrelated content, negative for an
// inverted figure. If either smoothed luminance is constant over F it is 0.
#ifndef CAMO_DETAIL_QUALITY_HPP
#define CAMO_DETAIL_QUALITY_HPP

// #include "../color.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)
// #include "parallel.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct QualityOptions {
    double ring_width = 0.25;     ///< ring radius as a share of sqrt(figure area), in [0, 100]
    double min_ring_width = 3.0;  ///< ... but at least this many pixels, in [1, 10000]
    int window = 7;               ///< side of the local-statistics box (odd, 3..101)
    double sigma = 2.5;           ///< recognisability smoothing (pixels, in [0, 1000]; 0 = none)
    int max_samples = 1500;       ///< about this many figure boxes at most (larger figures: sparser tiles), >= 16
    double jnd = 2.3;  ///< Lab units added to both sides of the immersion and outline ratios (> 0): one just-noticeable
                       ///< difference of CIELab
    /// Scales of the texture measure (QualityScores::scales, detail/texture_scales.hpp): levels
    /// k = 0 .. scales look at L* through 2^k x 2^k box averages (1, 2, 4, 8 px), in [0, 4].
    int scales = 3;
    // The Context (the last argument of score_figure() and QualityContext::create()): the
    // images are checked against its limits; its parallel hook runs the colour conversion, the
    // distance transforms, the gradients, the nearest-sample searches and the smoothing (the
    // scores are the same bits with or without it).
};

/// Checks every rule of QualityOptions (returns the error, never raises). The field is named
/// "prefix.field" (just "field" for an empty prefix); score_figure() and QualityContext::create()
/// check with "options".
inline Status check(const QualityOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    CAMO_DETAIL_CHECK(detail::check_range((p + "ring_width").c_str(), o.ring_width, 0.0, 100.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "min_ring_width").c_str(), o.min_ring_width, 1.0, 10000.0));
    if (o.window < 3 || o.window > 101 || o.window % 2 == 0)
        return detail::error(Errc::invalid_argument, p, "window = ", o.window,
                             " is not allowed: must be an odd number in [3, 101]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "sigma").c_str(), o.sigma, 0.0, 1000.0));
    if (o.max_samples < 16)
        return detail::error(Errc::invalid_argument, p, "max_samples = ", o.max_samples,
                             " is not allowed: must be at least 16");
    if (o.scales < 0 || o.scales > 4)
        return detail::error(Errc::invalid_argument, p, "scales = ", o.scales, " is not allowed: must be in [0, 4]");
    if (!std::isfinite(o.jnd) || !(o.jnd > 0) || o.jnd > 1e6)
        return detail::error(Errc::invalid_argument, p, "jnd = ", detail::num(o.jnd),
                             " is not allowed: must be a finite number in (0, 1e6]");
    return Status();
}

/// The texture of the figure against its ring at one scale (detail/texture_scales.hpp).
struct TextureScale {
    int block = 0;                    ///< side of the box average in pixels (1, 2, 4, 8, 16)
    double distance = 0;              ///< chi^2 of the figure's and the ring's LBP code histograms
    double background_distance = -1;  ///< the same on the background alone (-1: none given)
    /// sqrt((distance + n) / (background_distance + n)), n the larger of the chi^2 of sampling
    /// noise and a just-visible difference: 1 = the figure differs from its ring as much as the
    /// background did there; 0 without a background.
    double ratio = 0;
    double contrast = 0;             ///< the figure's mean 3x3 contrast / the ring's
    double background_contrast = 0;  ///< the same on the background alone (0: none given)
    std::size_t figure_blocks = 0, ring_blocks = 0;
};

struct QualityScores {
    double immersion = 0;           ///< (0, 1]; 1 = as close to the ring as the ring is to itself
    double outline = 0;             ///< >= 0; ~1 = no visible outline, > 1 = visible edge (lower is better)
    double recognisability = 0;     ///< [-1, 1]; Pearson correlation of smoothed L* with the original
    double texture_distance = 0;    ///< D of the immersion score: mean nearest-ring distance of figure samples
    double texture_reference = 0;   ///< D_ref of the immersion score: the same for the ring samples
    double outline_contrast = 0;    ///< mean |delta Lab| across the outline
    double ring_contrast = 0;       ///< mean |delta Lab| between neighbours in the ring
    double ring_radius = 0;         ///< r used (pixels)
    double reference_distance = 0;  ///< rho of the immersion reference (pixels)
    std::size_t figure_pixels = 0, ring_pixels = 0;
    std::size_t figure_samples = 0, ring_samples = 0;  ///< immersion samples (boxes)
    /// The texture at the scales QualityOptions::scales asks for and the figure can fill (a
    /// small figure skips the coarsest), finest first.
    std::vector<TextureScale> scales;
    /// Against the background's own values (QualityContext::set_background; the pipeline sets
    /// it; 0 without): texture_ratio = the largest TextureScale::ratio, outline_ratio = outline
    /// over the background's own outline score for the same mask. About 1: the figure's region
    /// looks as it did; a smudge of fragments among pebbles or blocks in bokeh: well above 1.
    double texture_ratio = 0;
    double background_outline = 0;  ///< the outline score of the background alone (0: none given)
    double outline_ratio = 0;
    /// min(immersion, 1 / texture_ratio) with a background, else immersion: the immersion
    /// score at several scales. A fill that keeps the 7x7 statistics but not the background's
    /// large structures scores low here while `immersion` stays high.
    double multiscale_immersion = 0;
    /// Against the background's own too (0 without): the figure's box in square cells of about a
    /// 16th of its longer side (at least 8 px), each cell at least half figure; per cell the mean
    /// 3x3 standard deviation of L* over its figure pixels, in the result (r) and the background
    /// (b). smooth_share = the share of cells with (r + 1) / (b + 1) < 0.5: places that lost half
    /// their grain, a smudge or a smooth blob in one part of the figure that the whole figure's
    /// texture measures average away (the canyon's lion at easy). busy_share: the share above 2
    /// (seams or blocks on a smooth place).
    double smooth_share = 0;
    double busy_share = 0;
    std::size_t cells = 0;  ///< the cells counted
};

namespace detail {

/// Lines per parallel chunk of the distance transform and the masked smoothing (fixed).
inline constexpr std::size_t quality_grain = 16;

/// The side of the cells of QualityScores::smooth_share for a figure's box: a 16th of its
/// longer side, at least 8 px (also the band match's detail-transfer windows).
inline int smooth_cell_side(const Rect& bb) { return std::max(8, (std::max(bb.w, bb.h) + 15) / 16); }

/// The 1-D pass of the distance transform (lower envelope of parabolas) with its own buffers.
struct EnvelopePass {
    std::vector<double> f, d, z;
    std::vector<std::size_t> v;
    double inf;
    EnvelopePass(std::size_t n, double inf_) : f(n), d(n), z(n + 1), v(n), inf(inf_) {}
    void run(std::size_t len) {  // d[0..len) from f[0..len)
        std::size_t k = 0;
        v[0] = 0;
        z[0] = -inf;
        z[1] = inf;
        bool any = f[0] < inf;
        for (std::size_t q = 1; q < len; ++q) {
            if (!(f[q] < inf)) continue;
            if (!any) {
                v[0] = q;
                any = true;
                continue;
            }
            const double dq = static_cast<double>(q);
            double s = 0;
            for (;;) {  // z[0] = -inf stops the loop at k = 0 (s is finite)
                const double dv = static_cast<double>(v[k]);
                s = ((f[q] + dq * dq) - (f[v[k]] + dv * dv)) / (2.0 * dq - 2.0 * dv);
                if (s > z[k]) break;
                --k;
            }
            ++k;
            v[k] = q;
            z[k] = s;
            z[k + 1] = inf;
        }
        if (!any) {
            for (std::size_t q = 0; q < len; ++q) d[q] = inf;
            return;
        }
        k = 0;
        for (std::size_t q = 0; q < len; ++q) {
            while (z[k + 1] < static_cast<double>(q)) ++k;
            const double t = static_cast<double>(q) - static_cast<double>(v[k]);
            d[q] = t * t + f[v[k]];
        }
    }
};

/// Exact squared Euclidean distance transform of a w x h grid (Felzenszwalb-Huttenlocher):
/// d2[i] = squared distance from cell i to the nearest cell with site[i] != 0 (pixel centres),
/// or `inf` if there is no site. Columns, then rows, in chunks through the hook (each line is
/// independent, so the result is the same with or without it).
inline Status distance_transform_sq(std::vector<double>& d2, const std::vector<std::uint8_t>& site, int w, int h,
                                    const ParallelFor& hook, double inf = 1e30) {
    const std::size_t W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h);
    d2.assign(W * H, inf);
    const std::size_t n = std::max(W, H);
    Status st = parallel_chunks(hook, W, quality_grain, [&](std::size_t, std::size_t x0, std::size_t x1) {
        EnvelopePass p(n, inf);
        for (std::size_t x = x0; x < x1; ++x) {
            for (std::size_t y = 0; y < H; ++y) p.f[y] = site[y * W + x] ? 0.0 : inf;
            p.run(H);
            for (std::size_t y = 0; y < H; ++y) d2[y * W + x] = p.d[y];
        }
    });
    if (!st.ok()) return st;
    return parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        EnvelopePass p(n, inf);
        for (std::size_t y = y0; y < y1; ++y) {
            for (std::size_t x = 0; x < W; ++x) p.f[x] = d2[y * W + x];
            p.run(W);
            for (std::size_t x = 0; x < W; ++x) d2[y * W + x] = p.d[x];
        }
    });
}

inline std::vector<double> distance_transform_sq(const std::vector<std::uint8_t>& site, int w, int h,
                                                 double inf = 1e30) {
    std::vector<double> d2;
    (void)distance_transform_sq(d2, site, w, h, ParallelFor(), inf);  // serially nothing fails
    return d2;
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)
// #include "texture_scales.hpp" (amalgamated)
// camo - the texture of a hidden figure at several scales, against the background's own: does
// the fill carry the background's large structures (pebble outlines, leaf veins) and its
// smoothness (bokeh), not only its 7x7 statistics?
// SPDX-License-Identifier: MIT
//
// Part of detail/quality.hpp, which includes it after its distance transform: not a header of
// its own.
//
// Level k = 0 .. QualityOptions::scales looks at L* through a box average of f x f pixels,
// f = 2^k: coarse pixel (u, v) is the mean L* of the block [x0 + u f, x0 + (u + 1) f) x
// [y0 + v f, y0 + (v + 1) f) of the level's crop (x0, y0 multiples of f). On that grid:
//   F_k = the blocks wholly inside the figure whose 8 neighbours are too; R_k = the blocks
//   wholly outside it, their 8 neighbours too, within r_k = max(R, 10 f) fine pixels of a block
//   of F_k (R: QualityScores::ring_radius), so the ring holds enough blocks for a small figure;
//   each block's code is the rotation-invariant uniform local binary pattern of its 8
//   neighbours (Ojala et al. 2002: 10 codes; a neighbour counts when its L* >= the centre's);
//   h_F, h_R are the code histograms of F_k and R_k (shares), and
//       distance_k = chi^2(h_F, h_R) = 1/2 sum_c (h_F(c) - h_R(c))^2 / (h_F(c) + h_R(c)),
//       contrast_k = mean over F_k of the 3x3 standard deviation of coarse L* / the same over R_k.
// A level is scored when F_k and R_k each hold at least kMinBlocks blocks (a small figure skips
// the coarse levels it cannot fill). The same numbers for the background alone (the figure's
// pixels as they were: QualityContext::set_background) are its own values, and
//       ratio_k = sqrt((distance_k + n_k) / (background distance_k + n_k)),
// n_k = max(kVisible, 9/4 (1/|F_k| + 1/|R_k|)): the chi^2 of two samples of these sizes from one
// distribution (so a level of few blocks is not read as a difference) or a just-visible one
// (so a background that matches itself to 1e-4 does not turn an invisible change of single
// pixels into a large ratio), whichever is larger. ratio_k is the texture measure: 1 = the
// figure's texture differs from its surroundings as much as the background did there; a smudge
// of 7x7 fragments among pebbles 50 px across scores well above 1 at 8 to 32 px, a blocky fill
// of bokeh at 1 to 4 px.
#ifndef CAMO_DETAIL_TEXTURE_SCALES_HPP
#define CAMO_DETAIL_TEXTURE_SCALES_HPP

#ifndef CAMO_DETAIL_QUALITY_HPP
#error "camo/detail/texture_scales.hpp is a part of camo/detail/quality.hpp: include <camo/detail/quality.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

/// The geometry of the levels of one figure (made once, from its mask), and the code histograms
/// of a result at every level.
class TextureScales {
public:
    static constexpr std::size_t kMinBlocks = 24;
    static constexpr int kCodes = 10;

    /// One level's numbers for one image: the code histograms of F and R and the mean 3x3
    /// contrast of each.
    struct Measure {
        int block = 0;
        double hist_f[kCodes] = {}, hist_r[kCodes] = {};
        double contrast_f = 0, contrast_r = 0;
        std::size_t blocks_f = 0, blocks_r = 0;
    };

    /// Sets up levels 0 .. levels for the figure `mask` with box `bb` and fine ring radius R.
    void create(const ConstImageView<std::uint8_t>& mask, const Rect& bb, double R, int levels) {
        levels_.clear();
        for (int k = 0; k <= levels; ++k) {
            Level lv;
            if (make_level(mask, bb, R, 1 << k, lv)) levels_.push_back(std::move(lv));
        }
        if (levels_.empty()) return;
        int x0 = mask.width(), y0 = mask.height(), x1 = 0, y1 = 0;
        for (const Level& lv : levels_) {
            x0 = std::min(x0, lv.crop.x);
            y0 = std::min(y0, lv.crop.y);
            x1 = std::max(x1, lv.crop.right());
            y1 = std::max(y1, lv.crop.bottom());
        }
        union_ = Rect{x0, y0, x1 - x0, y1 - y0};
    }

    bool empty() const noexcept { return levels_.empty(); }

    /// The measures of an sRGB image (3 or 4 channels, the mask's size) at every level.
    std::vector<Measure> measure(const ConstImageView<std::uint8_t>& rgb) const {
        std::vector<Measure> out;
        if (levels_.empty()) return out;
        const std::vector<double> L = fine_luminance(rgb, union_);
        for (const Level& lv : levels_) out.push_back(measure_level(lv, L, union_));
        return out;
    }

    /// measure()'s first level alone (the finest), the same bits, reading that level's crop only.
    /// Requires !empty().
    Measure measure_finest(const ConstImageView<std::uint8_t>& rgb) const {
        const Level& lv = levels_.front();
        return measure_level(lv, fine_luminance(rgb, lv.crop), lv.crop);
    }

    /// chi^2 distance of two code histograms.
    static double chi2(const double* a, const double* b) {
        double s = 0;
        for (int i = 0; i < kCodes; ++i)
            if (a[i] + b[i] > 0) s += (a[i] - b[i]) * (a[i] - b[i]) / (a[i] + b[i]);
        return 0.5 * s;
    }
    /// The floor of a ratio's distances: the chi^2 of two samples of one distribution of the
    /// measure's sizes, or kVisible, whichever is larger.
    static double noise(const Measure& m) {
        return std::max(kVisible, 2.25 * (1.0 / double(std::max<std::size_t>(1, m.blocks_f)) +
                                          1.0 / double(std::max<std::size_t>(1, m.blocks_r))));
    }
    /// A chi^2 below this is not read as a difference (code shares differing by about 5% of
    /// themselves): without it a background that matches itself to 1e-4 would make any
    /// invisible change of single pixels a large ratio.
    static constexpr double kVisible = 0.002;

private:
    static constexpr std::uint8_t kF = 1, kR = 2;
    struct Level {
        int f = 1;
        Rect crop;  // fine pixels; origin a multiple of f (image coordinates), size a multiple of f
        int cw = 0, ch = 0;
        std::vector<std::uint8_t> sets;  // kF, kR or 0 per coarse pixel
    };
    std::vector<Level> levels_;
    Rect union_;

    static bool make_level(const ConstImageView<std::uint8_t>& mask, const Rect& bb, double R, int f, Level& lv) {
        const int W = mask.width(), H = mask.height();
        const double rk = std::max(R, 10.0 * f);
        const int margin = static_cast<int>(std::ceil(rk)) + 2 * f;
        const int x0 = std::max(0, (bb.x - margin) / f * f), y0 = std::max(0, (bb.y - margin) / f * f);
        const int cw = (std::min(W, bb.right() + margin) - x0) / f, ch = (std::min(H, bb.bottom() + margin) - y0) / f;
        if (cw < 3 || ch < 3) return false;
        lv.f = f;
        lv.crop = Rect{x0, y0, cw * f, ch * f};
        lv.cw = cw;
        lv.ch = ch;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        std::vector<std::uint8_t> full(N, 0), none(N, 0);
        for (int v = 0; v < ch; ++v)
            for (int u = 0; u < cw; ++u) {
                int n = 0;
                for (int y = y0 + v * f; y < y0 + (v + 1) * f; ++y)
                    for (int x = x0 + u * f; x < x0 + (u + 1) * f; ++x) n += mask.at(x, y) != 0;
                const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(cw) + std::size_t(u);
                full[i] = n == f * f;
                none[i] = n == 0;
            }
        const std::vector<double> d2 = distance_transform_sq(full, cw, ch);
        const double rc = rk / f;
        lv.sets.assign(N, 0);
        std::size_t nf = 0, nr = 0;
        for (int v = 1; v + 1 < ch; ++v)
            for (int u = 1; u + 1 < cw; ++u) {
                bool all_f = true, all_o = true;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const std::size_t j = static_cast<std::size_t>(v + dv) * std::size_t(cw) + std::size_t(u + du);
                        all_f = all_f && full[j];
                        all_o = all_o && none[j];
                    }
                const std::size_t i = static_cast<std::size_t>(v) * std::size_t(cw) + std::size_t(u);
                if (all_f) {
                    lv.sets[i] = kF;
                    ++nf;
                } else if (all_o && d2[i] <= rc * rc) {
                    lv.sets[i] = kR;
                    ++nr;
                }
            }
        return nf >= kMinBlocks && nr >= kMinBlocks;
    }

public:
    /// The rotation-invariant uniform LBP code (0..9) of coarse pixel i of a cw-wide grid: the
    /// number of neighbours >= the centre when the circular pattern of the 8 has at most two
    /// 0/1 transitions, else 9.
    static int lbp_code(const std::vector<double>& L, std::size_t i, std::size_t cw) {
        const double c = L[i];
        const std::size_t n[8] = {i - cw - 1, i - cw, i - cw + 1, i + 1, i + cw + 1, i + cw, i + cw - 1, i - 1};
        int bits[8], ones = 0, changes = 0;
        for (int k = 0; k < 8; ++k) {
            bits[k] = L[n[k]] >= c ? 1 : 0;
            ones += bits[k];
        }
        for (int k = 0; k < 8; ++k) changes += bits[k] != bits[(k + 1) % 8];
        return changes <= 2 ? ones : 9;
    }

public:
    /// The L* of rgb's pixels in rectangle r, row-major.
    static std::vector<double> fine_luminance(const ConstImageView<std::uint8_t>& rgb, const Rect& r) {
        const LinearTable lut;
        const std::size_t UW = static_cast<std::size_t>(r.w);
        std::vector<double> L(UW * static_cast<std::size_t>(r.h));
        const int c = rgb.channels();
        for (int y = 0; y < r.h; ++y) {
            const std::uint8_t* p = rgb.row(r.y + y) + std::size_t(r.x) * std::size_t(c);
            double* d = L.data() + static_cast<std::size_t>(y) * UW;
            for (int x = 0; x < r.w; ++x, p += c) {
                const double Y = 0.2126729 * lut.v[p[0]] + 0.7151522 * lut.v[p[1]] + 0.0721750 * lut.v[p[2]];
                d[x] = 116.0 * lab_f(Y) - 16.0;  // as to_luminance()
            }
        }
        return L;
    }

private:
    /// Level `lv` of an image whose fine L* over `area` (which holds lv.crop) is `fine`.
    Measure measure_level(const Level& lv, const std::vector<double>& fine, const Rect& area) const {
        const int f = lv.f, cw = lv.cw, ch = lv.ch;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), W = std::size_t(cw);
        const std::size_t UW = static_cast<std::size_t>(area.w);
        std::vector<double> L(N);
        for (int v = 0; v < ch; ++v)
            for (int u = 0; u < cw; ++u) {
                double s = 0;
                const int fy0 = lv.crop.y - area.y + v * f, fx0 = lv.crop.x - area.x + u * f;
                for (int y = fy0; y < fy0 + f; ++y) {
                    const double* p = fine.data() + static_cast<std::size_t>(y) * UW + std::size_t(fx0);
                    for (int x = 0; x < f; ++x) s += p[x];
                }
                L[static_cast<std::size_t>(v) * W + std::size_t(u)] = s / double(f * f);
            }
        Measure m;
        m.block = f;
        for (int v = 1; v + 1 < ch; ++v)
            for (int u = 1; u + 1 < cw; ++u) {
                const std::size_t i = static_cast<std::size_t>(v) * W + std::size_t(u);
                if (!lv.sets[i]) continue;
                double s = 0, s2 = 0;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const double x = L[static_cast<std::size_t>(v + dv) * W + std::size_t(u + du)];
                        s += x;
                        s2 += x * x;
                    }
                const double sd = std::sqrt(std::max(0.0, s2 / 9.0 - (s / 9.0) * (s / 9.0)));
                const int code = lbp_code(L, i, W);
                if (lv.sets[i] == kF) {
                    m.hist_f[code] += 1;
                    m.contrast_f += sd;
                    ++m.blocks_f;
                } else {
                    m.hist_r[code] += 1;
                    m.contrast_r += sd;
                    ++m.blocks_r;
                }
            }
        for (int k = 0; k < kCodes; ++k) {
            m.hist_f[k] /= double(m.blocks_f);
            m.hist_r[k] /= double(m.blocks_r);
        }
        m.contrast_f /= double(m.blocks_f);
        m.contrast_r /= double(m.blocks_r);
        return m;
    }
};

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_TEXTURE_SCALES_HPP
// #include "macro_scope.hpp" (amalgamated)
CAMO_NAMESPACE_BEGIN
namespace detail {

/// The separable Gaussian sum of masked_gaussian(): out[i] = sum over the window of g * f(j)
/// restricted to m, for the pixels of m (0 elsewhere); rows, then columns, in chunks through the
/// hook. f(j) gives the value of pixel j.
template <class F>
Status masked_gaussian_sum(std::vector<double>& out, const F& f, const std::vector<std::uint8_t>& m, int w, int h,
                           double sigma, const ParallelFor& hook) {
    const std::size_t W = static_cast<std::size_t>(w), H = static_cast<std::size_t>(h), N = W * H;
    out.assign(N, 0.0);
    const int R = static_cast<int>(std::ceil(3.0 * sigma));
    std::vector<double> g(static_cast<std::size_t>(2 * R + 1));
    for (int k = -R; k <= R; ++k) g[static_cast<std::size_t>(k + R)] = std::exp(-0.5 * k * k / (sigma * sigma));
    std::vector<double> t(N, 0.0);  // the horizontal pass
    Status st = parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
            for (int x = 0; x < w; ++x) {
                double sum = 0;
                for (int k = -R; k <= R; ++k) {
                    const int xx = x + k;
                    if (xx < 0 || xx >= w) continue;
                    const std::size_t j = static_cast<std::size_t>(y) * W + static_cast<std::size_t>(xx);
                    if (m[j]) sum += g[static_cast<std::size_t>(k + R)] * f(j);
                }
                t[static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x)] = sum;
            }
    });
    if (!st.ok()) return st;
    return parallel_chunks(hook, H, quality_grain, [&](std::size_t, std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * W + static_cast<std::size_t>(x);
                if (!m[i]) continue;
                double sum = 0;
                for (int k = -R; k <= R; ++k) {
                    const int yy = y + k;
                    if (yy < 0 || yy >= h) continue;
                    sum += g[static_cast<std::size_t>(k + R)] *
                           t[static_cast<std::size_t>(yy) * W + static_cast<std::size_t>(x)];
                }
                out[i] = sum;
            }
    });
}

/// G*m of masked_gaussian() (its denominator; 0 outside m), which depends on the mask alone.
inline Status masked_gaussian_weights(std::vector<double>& den, const std::vector<std::uint8_t>& m, int w, int h,
                                      double sigma, const ParallelFor& hook) {
    if (!(sigma > 0)) {
        den.assign(m.size(), 0.0);
        return Status();
    }
    return masked_gaussian_sum(
        den, [](std::size_t) { return 1.0; }, m, w, h, sigma, hook);
}

/// Normalised Gaussian smoothing restricted to m (m in {0, 1}) over a w x h grid: out = G*(v m) / G*m
/// where m = 1 (0 elsewhere). sigma <= 0 copies v. Rows in chunks through the hook (the same
/// result with or without it). `den` (optional): masked_gaussian_weights() of the same m, w, h
/// and sigma, for smoothing several images under one mask (the same result, less work).
inline Status masked_gaussian(std::vector<double>& out, const std::vector<double>& v,
                              const std::vector<std::uint8_t>& m, int w, int h, double sigma, const ParallelFor& hook,
                              const std::vector<double>* den = nullptr) {
    if (!(sigma > 0)) {
        out.assign(v.size(), 0.0);
        for (std::size_t i = 0; i < v.size(); ++i) out[i] = m[i] ? v[i] : 0.0;
        return Status();
    }
    std::vector<double> own;
    if (!den) {
        CAMO_DETAIL_CHECK(masked_gaussian_weights(own, m, w, h, sigma, hook));
        den = &own;
    }
    CAMO_DETAIL_CHECK(masked_gaussian_sum(
        out, [&](std::size_t j) { return v[j]; }, m, w, h, sigma, hook));
    for (std::size_t i = 0; i < out.size(); ++i)
        if (m[i]) out[i] = (*den)[i] > 0 ? out[i] / (*den)[i] : v[i];
    return Status();
}

inline std::vector<double> masked_gaussian(const std::vector<double>& v, const std::vector<std::uint8_t>& m, int w,
                                           int h, double sigma) {
    std::vector<double> out;
    (void)masked_gaussian(out, v, m, w, h, sigma, ParallelFor());  // serially nothing fails
    return out;
}

/// Pearson correlation of a and b over the indices where m != 0 (0 if either is constant there).
inline double masked_pearson(const std::vector<double>& a, const std::vector<double>& b,
                             const std::vector<std::uint8_t>& m) {
    double n = 0, sa = 0, sb = 0;
    for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i]) {
            n += 1;
            sa += a[i];
            sb += b[i];
        }
    if (n < 2) return 0.0;
    const double ma = sa / n, mb = sb / n;
    double caa = 0, cbb = 0, cab = 0;
    for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i]) {
            const double da = a[i] - ma, db = b[i] - mb;
            caa += da * da;
            cbb += db * db;
            cab += da * db;
        }
    // constant within rounding: relative to the mean square of the values
    const double ta = 1e-20 * n * (ma * ma + 1.0), tb = 1e-20 * n * (mb * mb + 1.0);
    if (!(caa > ta) || !(cbb > tb)) return 0.0;
    const double r = cab / std::sqrt(caa * cbb);
    return std::max(-1.0, std::min(1.0, r));
}

/// Forwards to check(o, "options") (today's messages, "options.window = ..."), for callers
/// that prefix them.
inline Status check_quality_options(const QualityOptions& o) { return check(o, "options"); }

}  // namespace detail

namespace detail {
/// The ring radius of a figure of `area` pixels (QualityScores::ring_radius).
inline double quality_ring_radius(std::size_t area, const QualityOptions& o) {
    return std::max(o.min_ring_width, o.ring_width * std::sqrt(static_cast<double>(area)));
}
/// Tiles every `stride` pixels: the window side, or wider for large figures so that about
/// max_samples figure boxes are compared (the nearest-box search is quadratic).
inline int quality_stride(std::size_t area, const QualityOptions& o) {
    return std::max(o.window, static_cast<int>(std::ceil(std::sqrt(double(area) / double(o.max_samples)))));
}
/// The part of a W x H image score_figure() reads for a figure with bounding box `bb` and
/// `area` pixels: everything a ring pixel's window and its gradients can touch, its origin
/// aligned to the tiling. Scoring views cropped to this box gives the same scores as the whole
/// image (the crop of the crop is the crop itself), which lets a caller hold only this box.
inline Rect quality_crop(const Rect& bb, std::size_t area, int W, int H, const QualityOptions& o) {
    const int R = static_cast<int>(std::ceil(quality_ring_radius(area, o)));
    const int margin = R + o.window + 1;
    const int stride = quality_stride(area, o);
    const int cx0 = std::max(0, (bb.x - margin) / stride * stride);
    const int cy0 = std::max(0, (bb.y - margin) / stride * stride);
    const int cx1 = std::min(W, bb.right() + margin), cy1 = std::min(H, bb.bottom() + margin);
    return Rect{cx0, cy0, cx1 - cx0, cy1 - cy0};
}
}  // namespace detail

class QualityContext;

namespace detail {
/// The engine of score_figure() (arguments checked by score_figure; never raises).
inline Expected<QualityScores> score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<float>& original_L, const QualityOptions& options,
                                                 const Context& ctx);
}  // namespace detail

/// What score_figure() derives from the figure's mask and its own luminance alone (the crop,
/// the figure and ring sets, the sample boxes, rho and the smoothed original L*), kept for
/// scoring several results of the same figure: a Session's re-runs score each new result with
/// the context made at create time. score() gives exactly score_figure()'s scores.
class QualityContext {
public:
    QualityContext() = default;

    /// figure_mask and original_L as for score_figure() (both copied where needed; the views
    /// may go away). Errors as score_figure()'s for these arguments.
    /// ctx: see QualityOptions (the context keeps a copy for score()).
    static Expected<QualityContext> create(const ConstImageView<std::uint8_t>& figure_mask,
                                           const ConstImageView<float>& original_L, const QualityOptions& options = {},
                                           const Context& ctx = {}) {
        return detail::raise(try_create(figure_mask, original_L, options, ctx));
    }

    /// create() for the library's engines: the same checks and context, but a failure comes back
    /// inside the Expected and is never raised.
    static Expected<QualityContext> try_create(const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& original_L,
                                               const QualityOptions& options = {}, const Context& ctx = {}) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("original_L", original_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "original_L", original_L));
        CAMO_DETAIL_CHECK(detail::check_dims("figure_mask", figure_mask.width(), figure_mask.height(), 3,
                                             sizeof(double) * 4, ctx.limits));
        CAMO_DETAIL_CHECK(check(options, "options"));
        return create_impl(figure_mask, original_L, options, ctx);
    }

    int width() const noexcept { return W_; }
    int height() const noexcept { return H_; }
    /// The part of the image score() reads (detail::quality_crop).
    Rect crop() const noexcept { return crop_; }

    /// Scores a result of the mask's size (3 or 4 channels, alpha ignored). Optional
    /// reference_rgb (3 or 4 channels) with reference_lab (3 channels, exactly to_lab() of
    /// reference_rgb), both of the same size: a pixel whose colour equals the reference's takes
    /// the reference's Lab instead of being converted again (the same scores; less work when a
    /// result differs from its background only around the figure).
    Expected<QualityScores> score(const ConstImageView<std::uint8_t>& result_rgb,
                                  const ConstImageView<std::uint8_t>& reference_rgb = {},
                                  const ConstImageView<float>& reference_lab = {}) const {
        return detail::raise(try_score(result_rgb, reference_rgb, reference_lab));
    }

    /// The checks of a result to score: a context made by create(), 3 or 4 channels, its size.
    Status check_result(const ConstImageView<std::uint8_t>& result_rgb) const {
        if (W_ == 0)
            return detail::error(Errc::invalid_argument,
                                 "QualityContext is empty: make it with QualityContext::create()");
        CAMO_DETAIL_CHECK(detail::check_view("result_rgb", result_rgb, (1u << 3) | (1u << 4)));
        if (result_rgb.width() != W_ || result_rgb.height() != H_)
            return detail::error(Errc::size_mismatch, "result_rgb is ", result_rgb.width(), "x", result_rgb.height(),
                                 " but the figure mask of this context is ", W_, "x", H_,
                                 ": they must be the same size");
        return Status();
    }

    /// score() for the library's engines: the same checks and scores, never raising.
    Expected<QualityScores> try_score(const ConstImageView<std::uint8_t>& result_rgb,
                                      const ConstImageView<std::uint8_t>& reference_rgb = {},
                                      const ConstImageView<float>& reference_lab = {}) const {
        CAMO_DETAIL_CHECK(check_result(result_rgb));
        const bool use_ref = !reference_rgb.empty() || !reference_lab.empty();
        if (use_ref) {
            CAMO_DETAIL_CHECK(detail::check_view("reference_rgb", reference_rgb, (1u << 3) | (1u << 4)));
            CAMO_DETAIL_CHECK(detail::check_view("reference_lab", reference_lab, 1u << 3));
            CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "reference_rgb", reference_rgb));
            CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "reference_lab", reference_lab));
        }
        return score_impl(result_rgb, reference_rgb, reference_lab, use_ref);
    }

    /// The finest of QualityScores::scales alone, as score() gives it (the same bits), for a
    /// fraction of its work: only that scale's pixels are read. Empty (block 0) where score()
    /// gives no scale.
    Expected<TextureScale> finest_scale(const ConstImageView<std::uint8_t>& result_rgb) const {
        return detail::raise(try_finest_scale(result_rgb));
    }
    /// finest_scale() for the library's engines (never raises).
    Expected<TextureScale> try_finest_scale(const ConstImageView<std::uint8_t>& result_rgb) const {
        CAMO_DETAIL_CHECK(check_result(result_rgb));
        if (scales_.empty()) return TextureScale();
        return texture_scale(0, scales_.measure_finest(result_rgb));
    }

    /// Gives the background alone (3 or 4 channels, the mask's size: the figure's pixels as they
    /// were), whose own texture and outline numbers every later score is compared with
    /// (QualityScores::texture_ratio, outline_ratio, multiscale_immersion).
    Status set_background(const ConstImageView<std::uint8_t>& background_rgb) {
        return detail::raise(try_set_background(background_rgb));
    }
    /// set_background() for the library's engines (never raises).
    Status try_set_background(const ConstImageView<std::uint8_t>& background_rgb) {
        if (W_ == 0)
            return detail::error(Errc::invalid_argument,
                                 "QualityContext is empty: make it with QualityContext::create()");
        CAMO_DETAIL_CHECK(detail::check_view("background_rgb", background_rgb, (1u << 3) | (1u << 4)));
        if (background_rgb.width() != W_ || background_rgb.height() != H_)
            return detail::error(Errc::size_mismatch, "background_rgb is ", background_rgb.width(), "x",
                                 background_rgb.height(), " but the figure mask of this context is ", W_, "x", H_,
                                 ": they must be the same size");
        background_scales_ = scales_.measure(background_rgb);
        background_cells_ = cell_contrasts(background_rgb);
        Image<float> lab;
        CAMO_DETAIL_ASSIGN(lab, crop_lab(background_rgb, {}, {}, false));
        QualityScores s;
        score_outline(lab, s);
        background_outline_ = s.outline;
        has_background_ = true;
        return Status();
    }
    bool has_background() const noexcept { return has_background_; }

private:
    friend Expected<QualityScores> detail::score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                             const ConstImageView<std::uint8_t>& figure_mask,
                                                             const ConstImageView<float>& original_L,
                                                             const QualityOptions& options, const Context& ctx);
    static constexpr std::uint8_t kF = 1, kR = 2;  // bits of sets_
    static constexpr int kFeatures = 5;
    struct Sample {
        int x, y;
        double f[kFeatures];
    };
    int W_ = 0, H_ = 0;
    QualityOptions opt_;
    Context ctx_;  // a copy: the hook, the callback and the limits of create()
    std::size_t area_ = 0, ring_pixels_ = 0;
    double ring_radius_ = 0, rho_ = 0;
    Rect bb_, crop_;                                       // bb_ in image coordinates, inside crop_
    std::vector<std::uint8_t> sets_;                       // per crop pixel: kF, kR or 0
    std::vector<std::pair<int, int>> fig_pos_, ring_pos_;  // sample box centres (crop coordinates)
    std::vector<std::uint8_t> box_mask_;                   // bb_: 1 = in F
    std::vector<double> smooth_weights_;                   // bb_: G * (F), the smoothing's denominator
    std::vector<double> smooth_original_;                  // bb_: G * original L* restricted to F
    detail::TextureScales scales_;                         // the scales' geometry
    bool has_background_ = false;                          // set_background() was called
    std::vector<detail::TextureScales::Measure> background_scales_;
    std::vector<double> background_cells_;  // cell_contrasts() of the background
    double background_outline_ = 0;

    /// Index of crop pixel (x, y).
    std::size_t at(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(crop_.w) + static_cast<std::size_t>(x);
    }

    // --- create() steps

    /// The engine of create() (arguments checked by create): the checks that read the mask and
    /// the original L*, then the steps below in order.
    static Expected<QualityContext> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                                const ConstImageView<float>& original_L, const QualityOptions& options,
                                                const Context& ctx) {
        const int W = figure_mask.width(), H = figure_mask.height();
        const std::size_t area = count_nonzero(figure_mask);
        if (area == 0)
            return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no figure to score");
        if (area == figure_mask.pixel_count())
            return detail::error(Errc::invalid_argument,
                                 "figure_mask covers the whole image: there is no background around the "
                                 "figure to compare it with");
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                if (figure_mask.at(x, y) && !std::isfinite(original_L.at(x, y)))
                    return detail::error(Errc::invalid_argument, "original_L at (", x, ", ", y,
                                         ") = ", detail::num(original_L.at(x, y)),
                                         " is not allowed: must be finite inside figure_mask");
        QualityContext q;
        q.W_ = W;
        q.H_ = H;
        q.opt_ = options;
        q.ctx_ = ctx;
        q.area_ = area;
        q.ring_radius_ = detail::quality_ring_radius(area, options);
        q.bb_ = mask_bbox(figure_mask);
        q.crop_ = detail::quality_crop(q.bb_, area, W, H, options);
        const ParallelFor& hook = ctx.parallel;
        std::vector<std::uint8_t> inF;
        CAMO_DETAIL_CHECK(q.mark_sets(figure_mask, hook, inF));
        if (q.ring_pixels_ == 0)
            return detail::error(Errc::internal,
                                 "score_figure: empty ring around a figure that is not the whole image");
        q.sample_positions(kF, q.fig_pos_);
        q.sample_positions(kR, q.ring_pos_);
        q.scales_.create(figure_mask, q.bb_, q.ring_radius_, options.scales);
        q.has_background_ = false;
        CAMO_DETAIL_CHECK(q.reference_depth(inF, hook));
        CAMO_DETAIL_CHECK(q.smooth_original(figure_mask, original_L, hook));
        return q;
    }

    /// 1. The figure (inF, kF) and the ring (kR: outside F, within ring_radius_ of it) over the crop.
    Status mark_sets(const ConstImageView<std::uint8_t>& figure_mask, const ParallelFor& hook,
                     std::vector<std::uint8_t>& inF) {
        const int cx0 = crop_.x, cy0 = crop_.y, cw = crop_.w, ch = crop_.h;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        inF.assign(N, 0);
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x) inF[at(x, y)] = figure_mask.at(cx0 + x, cy0 + y) != 0;
        sets_.assign(N, 0);
        std::vector<double> d2;
        CAMO_DETAIL_CHECK(detail::distance_transform_sq(d2, inF, cw, ch, hook));
        const double r2 = ring_radius_ * ring_radius_;
        for (std::size_t i = 0; i < N; ++i) {
            sets_[i] = inF[i] ? kF : 0;
            if (!inF[i] && d2[i] <= r2) {
                sets_[i] = kR;
                ++ring_pixels_;
            }
        }
        return Status();
    }

    /// 2. The sample boxes of a set: the tiles wholly in the set (the crop origin is a multiple
    /// of the stride in image coordinates), or every pixel of the set when no tile is.
    void sample_positions(std::uint8_t bit, std::vector<std::pair<int, int>>& out) const {
        const int cw = crop_.w, ch = crop_.h;
        const int half = opt_.window / 2, stride = detail::quality_stride(area_, opt_);
        for (int y = half; y < ch; y += stride)
            for (int x = half; x < cw; x += stride) {
                if (x - half < 0 || y - half < 0 || x + half + 1 > cw || y + half + 1 > ch) continue;
                bool full = true;
                for (int v = y - half; v <= y + half && full; ++v)
                    for (int u = x - half; u <= x + half; ++u)
                        if (!(sets_[at(u, v)] & bit)) {
                            full = false;
                            break;
                        }
                if (full) out.push_back({x, y});
            }
        if (out.empty())
            for (int y = 0; y < ch; ++y)
                for (int x = 0; x < cw; ++x)
                    if (sets_[at(x, y)] & bit) out.push_back({x, y});
    }

    /// 3. rho: mean depth of the figure samples (distance from their centre to the nearest
    /// pixel outside F), so the ring is compared with itself at the distances the figure is
    /// compared at.
    Status reference_depth(const std::vector<std::uint8_t>& inF, const ParallelFor& hook) {
        const int cw = crop_.w, ch = crop_.h;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        std::vector<std::uint8_t> outF(N);
        for (std::size_t i = 0; i < N; ++i) outF[i] = !inF[i];
        std::vector<double> d2;
        CAMO_DETAIL_CHECK(detail::distance_transform_sq(d2, outF, cw, ch, hook));
        for (const auto& p : fig_pos_) rho_ += std::sqrt(d2[at(p.first, p.second)]);
        rho_ /= static_cast<double>(fig_pos_.size());
        return Status();
    }

    /// 4. The original's smoothed L* over the figure's box (and the smoothing's weights).
    Status smooth_original(const ConstImageView<std::uint8_t>& figure_mask, const ConstImageView<float>& original_L,
                           const ParallelFor& hook) {
        const Rect bb = bb_;
        const std::size_t BW = static_cast<std::size_t>(bb.w), BN = BW * static_cast<std::size_t>(bb.h);
        std::vector<std::uint8_t> m(BN, 0);
        std::vector<double> lo(BN, 0.0);
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const int gx = bb.x + x, gy = bb.y + y;
                if (!figure_mask.at(gx, gy)) continue;
                const std::size_t i = static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x);
                m[i] = 1;
                lo[i] = original_L.at(gx, gy);
            }
        CAMO_DETAIL_CHECK(detail::masked_gaussian_weights(smooth_weights_, m, bb.w, bb.h, opt_.sigma, hook));
        CAMO_DETAIL_CHECK(
            detail::masked_gaussian(smooth_original_, lo, m, bb.w, bb.h, opt_.sigma, hook, &smooth_weights_));
        box_mask_ = std::move(m);
        return Status();
    }

    // --- score() steps

    /// The engine of score() (arguments checked by score): the crop's Lab, then the three scores.
    Expected<QualityScores> score_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                       const ConstImageView<std::uint8_t>& reference_rgb,
                                       const ConstImageView<float>& reference_lab, bool use_ref) const {
        QualityScores s;
        s.figure_pixels = area_;
        s.ring_radius = ring_radius_;
        s.ring_pixels = ring_pixels_;
        s.reference_distance = rho_;
        Image<float> lab;
        CAMO_DETAIL_ASSIGN(lab, crop_lab(result_rgb, reference_rgb, reference_lab, use_ref));
        CAMO_DETAIL_CHECK(score_immersion(lab, s));
        score_outline(lab, s);
        score_scales(result_rgb, s);
        CAMO_DETAIL_CHECK(score_recognisability(lab, s));
        return s;
    }

    /// 1. The result's Lab over the crop (with use_ref: the reference's Lab where the result's
    /// colour equals the reference's).
    Expected<Image<float>> crop_lab(const ConstImageView<std::uint8_t>& result_rgb,
                                    const ConstImageView<std::uint8_t>& reference_rgb,
                                    const ConstImageView<float>& reference_lab, bool use_ref) const {
        const ParallelFor& hook = ctx_.parallel;
        const int cx0 = crop_.x, cy0 = crop_.y, cw = crop_.w, ch = crop_.h;
        Image<float> lab;
        if (!use_ref) {
            CAMO_DETAIL_ASSIGN(lab, detail::to_lab_impl(result_rgb.sub(cx0, cy0, cw, ch), ctx_));
            return Expected<Image<float>>(std::move(lab));
        }
        const detail::LinearTable lut;
        CAMO_DETAIL_ASSIGN(lab, detail::create_image<float>(cw, ch, 3, 0.0f, ctx_.limits));
        const int rc = result_rgb.channels(), fc = reference_rgb.channels();
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            hook, static_cast<std::size_t>(ch), detail::color_grain_rows,
            [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
                    const std::uint8_t* p = result_rgb.row(cy0 + y) + std::size_t(cx0) * std::size_t(rc);
                    const std::uint8_t* r = reference_rgb.row(cy0 + y) + std::size_t(cx0) * std::size_t(fc);
                    const float* rl = reference_lab.row(cy0 + y) + std::size_t(cx0) * 3;
                    float* d = lab.row(y);
                    for (int x = 0; x < cw; ++x, p += rc, r += fc, rl += 3, d += 3) {
                        if (p[0] == r[0] && p[1] == r[1] && p[2] == r[2]) {
                            d[0] = rl[0];
                            d[1] = rl[1];
                            d[2] = rl[2];
                        } else {
                            detail::linear_rgb_to_lab(lut.v[p[0]], lut.v[p[1]], lut.v[p[2]], d);
                        }
                    }
                }
            }));
        return Expected<Image<float>>(std::move(lab));
    }

    /// 2a. |grad L*| over the crop (central differences, clamped at the crop edge).
    Status gradient_magnitude(const Image<float>& lab, std::vector<double>& grad) const {
        const int cw = crop_.w, ch = crop_.h;
        grad.assign(static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), 0.0);
        return detail::parallel_chunks(
            ctx_.parallel, static_cast<std::size_t>(ch), detail::quality_grain,
            [&](std::size_t, std::size_t y0, std::size_t y1) {
                for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y)
                    for (int x = 0; x < cw; ++x) {
                        // clamp at the image border (the crop edge is an
                        // image edge or beyond every box)
                        const int xl = std::max(0, x - 1), xr = std::min(cw - 1, x + 1);
                        const int yu = std::max(0, y - 1), yd = std::min(ch - 1, y + 1);
                        const double gx = 0.5 * (double(lab.at(xr, y, 0)) - double(lab.at(xl, y, 0)));
                        const double gy = 0.5 * (double(lab.at(x, yd, 0)) - double(lab.at(x, yu, 0)));
                        grad[at(x, y)] = std::sqrt(gx * gx + gy * gy);
                    }
            });
    }

    /// 2b. The features of the box centred on (x, y), clipped to the image, summed directly.
    Sample box_sample(const Image<float>& lab, const std::vector<double>& grad, int x, int y) const {
        const int half = opt_.window / 2, cw = crop_.w, ch = crop_.h;
        const int x0 = std::max(0, x - half), x1 = std::min(cw, x + half + 1);
        const int y0 = std::max(0, y - half), y1 = std::min(ch, y + half + 1);
        double sum[5] = {0, 0, 0, 0, 0};
        for (int v = y0; v < y1; ++v)
            for (int u = x0; u < x1; ++u) {
                const float* p = lab.px(u, v);
                sum[0] += p[0];
                sum[1] += double(p[0]) * double(p[0]);
                sum[2] += p[1];
                sum[3] += p[2];
                sum[4] += grad[at(u, v)];
            }
        const double n = static_cast<double>((x1 - x0) * (y1 - y0));
        Sample smp{x, y, {0, 0, 0, 0, 0}};
        const double mL = sum[0] / n, var = std::max(0.0, sum[1] / n - mL * mL);
        smp.f[0] = mL;
        smp.f[1] = std::sqrt(var);
        smp.f[2] = sum[2] / n;
        smp.f[3] = sum[3] / n;
        smp.f[4] = sum[4] / n;
        return smp;
    }

    std::vector<Sample> box_samples(const Image<float>& lab, const std::vector<double>& grad,
                                    const std::vector<std::pair<int, int>>& pos) const {
        std::vector<Sample> out;
        out.reserve(pos.size());
        for (const auto& p : pos) out.push_back(box_sample(lab, grad, p.first, p.second));
        return out;
    }

    /// 2c. The feature distance d from a to the nearest non-neighbouring ring sample at least
    /// `exclude` pixels away; false if there is none.
    bool nearest_ring(const std::vector<Sample>& ring_s, const Sample& a, double exclude, double& d) const {
        double best = std::numeric_limits<double>::infinity();
        for (const Sample& b : ring_s) {
            if (std::abs(a.x - b.x) <= opt_.window && std::abs(a.y - b.y) <= opt_.window) continue;
            const double ex = a.x - b.x, ey = a.y - b.y;
            if (ex * ex + ey * ey < exclude * exclude) continue;
            double e = 0;
            for (int k = 0; k < kFeatures; ++k) e += (a.f[k] - b.f[k]) * (a.f[k] - b.f[k]);
            best = std::min(best, e);
        }
        if (!(best < std::numeric_limits<double>::infinity())) return false;
        d = std::sqrt(best);
        return true;
    }

    /// 2d. The nearest distances per sample of `set` (through the hook), then their mean in
    /// sample order (over the samples that have one).
    Status mean_nearest(const std::vector<Sample>& ring_s, const std::vector<Sample>& set, double exclude,
                        double& mean) const {
        std::vector<double> dist(set.size(), 0.0);
        std::vector<std::uint8_t> found(set.size(), 0);
        CAMO_DETAIL_CHECK(detail::parallel_chunks(
            ctx_.parallel, set.size(), detail::quality_grain, [&](std::size_t, std::size_t i0, std::size_t i1) {
                for (std::size_t i = i0; i < i1; ++i) found[i] = nearest_ring(ring_s, set[i], exclude, dist[i]) ? 1 : 0;
            }));
        double sum = 0;
        std::size_t n = 0;
        for (std::size_t i = 0; i < set.size(); ++i)
            if (found[i]) {
                sum += dist[i];
                ++n;
            }
        mean = n ? sum / static_cast<double>(n) : 0.0;
        return Status();
    }

    /// 2. immersion: box features over the crop, nearest-sample distances.
    Status score_immersion(const Image<float>& lab, QualityScores& s) const {
        std::vector<double> grad;
        CAMO_DETAIL_CHECK(gradient_magnitude(lab, grad));
        const std::vector<Sample> fig_s = box_samples(lab, grad, fig_pos_), ring_s = box_samples(lab, grad, ring_pos_);
        s.figure_samples = fig_s.size();
        s.ring_samples = ring_s.size();
        CAMO_DETAIL_CHECK(mean_nearest(ring_s, fig_s, 0.0, s.texture_distance));
        CAMO_DETAIL_CHECK(mean_nearest(ring_s, ring_s, rho_, s.texture_reference));
        s.immersion = (s.texture_reference + opt_.jnd) / (std::max(s.texture_distance, s.texture_reference) + opt_.jnd);
        return Status();
    }

    /// 2e. The texture at every scale, against the background's own numbers when given.
    /// The TextureScale of level k from its measure m.
    TextureScale texture_scale(std::size_t k, const detail::TextureScales::Measure& m) const {
        TextureScale t;
        t.block = m.block;
        t.distance = detail::TextureScales::chi2(m.hist_f, m.hist_r);
        t.contrast = m.contrast_r > 0 ? m.contrast_f / m.contrast_r : 1.0;
        t.figure_blocks = m.blocks_f;
        t.ring_blocks = m.blocks_r;
        if (has_background_) {
            const detail::TextureScales::Measure& b = background_scales_[k];
            t.background_distance = detail::TextureScales::chi2(b.hist_f, b.hist_r);
            const double n = detail::TextureScales::noise(m);
            t.ratio = std::sqrt((t.distance + n) / (t.background_distance + n));
            t.background_contrast = b.contrast_r > 0 ? b.contrast_f / b.contrast_r : 1.0;
        }
        return t;
    }

    /// The side of the cells of QualityScores::smooth_share.
    int cell_side() const { return detail::smooth_cell_side(bb_); }

    /// Per cell of the figure's box (cell_side(), row-major from bb_'s corner): the mean 3x3
    /// standard deviation of L* (neighbours clamped to the image) over the cell's figure pixels,
    /// or -1 where fewer than half the cell's pixels are figure.
    std::vector<double> cell_contrasts(const ConstImageView<std::uint8_t>& rgb) const {
        const int S = cell_side(), nx = (bb_.w + S - 1) / S, ny = (bb_.h + S - 1) / S;
        const int gx0 = std::max(0, bb_.x - 1), gy0 = std::max(0, bb_.y - 1);
        const Rect grown{gx0, gy0, std::min(W_, bb_.x + bb_.w + 1) - gx0, std::min(H_, bb_.y + bb_.h + 1) - gy0};
        const std::vector<double> L = detail::TextureScales::fine_luminance(rgb, grown);
        const std::size_t GW = std::size_t(grown.w), BW = std::size_t(bb_.w);
        std::vector<double> sum(std::size_t(nx) * std::size_t(ny), 0.0);
        std::vector<std::size_t> count(sum.size(), 0);
        for (int y = 0; y < bb_.h; ++y)
            for (int x = 0; x < bb_.w; ++x) {
                if (!box_mask_[std::size_t(y) * BW + std::size_t(x)]) continue;
                const int gx = bb_.x + x - grown.x, gy = bb_.y + y - grown.y;
                double a = 0, a2 = 0;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const int u = std::min(grown.w - 1, std::max(0, gx + du));
                        const int v = std::min(grown.h - 1, std::max(0, gy + dv));
                        const double l = L[std::size_t(v) * GW + std::size_t(u)];
                        a += l;
                        a2 += l * l;
                    }
                const std::size_t c = std::size_t(y / S) * std::size_t(nx) + std::size_t(x / S);
                sum[c] += std::sqrt(std::max(0.0, a2 / 9.0 - (a / 9.0) * (a / 9.0)));
                ++count[c];
            }
        for (std::size_t c = 0; c < sum.size(); ++c)
            sum[c] = 2 * count[c] >= std::size_t(S) * std::size_t(S) ? sum[c] / double(count[c]) : -1.0;
        return sum;
    }

    /// QualityScores::smooth_share, busy_share and cells from the result's cell contrasts.
    void score_cells(const ConstImageView<std::uint8_t>& result_rgb, QualityScores& s) const {
        const std::vector<double> r = cell_contrasts(result_rgb);
        std::size_t n = 0, smooth = 0, busy = 0;
        for (std::size_t c = 0; c < r.size(); ++c) {
            if (r[c] < 0) continue;
            const double q = (r[c] + 1.0) / (background_cells_[c] + 1.0);
            ++n;
            smooth += q < 0.5;
            busy += q > 2.0;
        }
        s.cells = n;
        s.smooth_share = n > 0 ? double(smooth) / double(n) : 0.0;
        s.busy_share = n > 0 ? double(busy) / double(n) : 0.0;
    }

    void score_scales(const ConstImageView<std::uint8_t>& result_rgb, QualityScores& s) const {
        const std::vector<detail::TextureScales::Measure> ms = scales_.measure(result_rgb);
        s.scales.clear();
        s.texture_ratio = 0;
        for (std::size_t k = 0; k < ms.size(); ++k) {
            const TextureScale t = texture_scale(k, ms[k]);
            if (has_background_) s.texture_ratio = std::max(s.texture_ratio, t.ratio);
            s.scales.push_back(t);
        }
        s.multiscale_immersion = s.immersion;
        if (has_background_) {
            score_cells(result_rgb, s);
            s.background_outline = background_outline_;
            s.outline_ratio = s.outline / background_outline_;
            if (s.texture_ratio > 1) s.multiscale_immersion = std::min(s.immersion, 1.0 / s.texture_ratio);
        }
    }

    /// 3. outline: contrast across the outline vs between ring neighbours.
    void score_outline(const Image<float>& lab, QualityScores& s) const {
        const int cw = crop_.w, ch = crop_.h;
        const std::uint8_t* sets = sets_.data();
        double so = 0, sr = 0;
        std::size_t no = 0, nr = 0;
        auto pair = [&](std::size_t p, std::size_t q) {
            const bool fp = (sets[p] & kF) != 0, fq = (sets[q] & kF) != 0;
            if (fp == fq && !((sets[p] & kR) && (sets[q] & kR))) return;
            const float* a = lab.data() + p * 3;
            const float* b = lab.data() + q * 3;
            const double d0 = double(a[0]) - b[0], d1 = double(a[1]) - b[1], d2 = double(a[2]) - b[2];
            const double e = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
            if (fp != fq) {
                so += e;
                ++no;
            } else {
                sr += e;
                ++nr;
            }
        };
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x) {
                if (x + 1 < cw) pair(at(x, y), at(x + 1, y));
                if (y + 1 < ch) pair(at(x, y), at(x, y + 1));
            }
        s.outline_contrast = no ? so / static_cast<double>(no) : 0.0;
        s.ring_contrast = nr ? sr / static_cast<double>(nr) : 0.0;
        s.outline = (s.outline_contrast + opt_.jnd) / (s.ring_contrast + opt_.jnd);
    }

    /// 4. recognisability: correlation of smoothed L* inside the figure.
    Status score_recognisability(const Image<float>& lab, QualityScores& s) const {
        const Rect bb = bb_;
        const int cx0 = crop_.x, cy0 = crop_.y;
        const std::size_t BW = static_cast<std::size_t>(bb.w), BN = BW * static_cast<std::size_t>(bb.h);
        const std::vector<std::uint8_t>& m = box_mask_;
        std::vector<double> lr(BN, 0.0);
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x);
                if (m[i]) lr[i] = lab.at(bb.x + x - cx0, bb.y + y - cy0, 0);
            }
        std::vector<double> sr;
        CAMO_DETAIL_CHECK(detail::masked_gaussian(sr, lr, m, bb.w, bb.h, opt_.sigma, ctx_.parallel, &smooth_weights_));
        s.recognisability = detail::masked_pearson(sr, smooth_original_, m);
        return Status();
    }
};

namespace detail {
inline Expected<QualityScores> score_figure_impl(const ConstImageView<std::uint8_t>& result_rgb,
                                                 const ConstImageView<std::uint8_t>& figure_mask,
                                                 const ConstImageView<float>& original_L, const QualityOptions& options,
                                                 const Context& ctx) {
    CAMO_DETAIL_CHECK(detail::check_view("result_rgb", result_rgb, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_view("original_L", original_L, 1u << 1));
    CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "figure_mask", figure_mask));
    CAMO_DETAIL_CHECK(detail::check_same_size("result_rgb", result_rgb, "original_L", original_L));
    CAMO_DETAIL_CHECK(
        detail::check_dims("result_rgb", result_rgb.width(), result_rgb.height(), 3, sizeof(double) * 4, ctx.limits));
    // QualityContext::create()'s checks of the same views pass when these do
    CAMO_DETAIL_CHECK(check(options, "options"));
    QualityContext q;
    CAMO_DETAIL_ASSIGN(q, QualityContext::create_impl(figure_mask, original_L, options, ctx));
    return q.score_impl(result_rgb, {}, {}, false);
}
}  // namespace detail

/// Scores one hidden figure (definitions in the header comment).
///  result_rgb:  the composite, 3 or 4 channels (alpha ignored).
///  figure_mask: 1 channel, same size, nonzero = the figure; not empty, not the whole image.
///  original_L:  1 channel, same size: the placed figure's own L* (e.g. to_luminance of
///               PlacedFigure::rgb); read inside the mask only, where it must be finite.
/// Scoring several results of one figure: QualityContext (the same scores).
inline Expected<QualityScores> score_figure(const ConstImageView<std::uint8_t>& result_rgb,
                                            const ConstImageView<std::uint8_t>& figure_mask,
                                            const ConstImageView<float>& original_L, const QualityOptions& options = {},
                                            const Context& ctx = {}) {
    return detail::raise(detail::score_figure_impl(result_rgb, figure_mask, original_L, options, ctx));
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_QUALITY_HPP
// #include "detail/findability.hpp" (amalgamated)
// camo - findability: does the figure's luminance layout stand out at its place?
// SPDX-License-Identifier: MIT
//
// A camouflage image fails two ways: the figure shows at first glance, or nothing is left to
// find. The immersion and outline scores (quality.hpp) catch the first; this score catches the
// second. The clue a viewer searches for is the figure's coarse luminance layout, and it only
// helps if it stands out of the background's own variation at that scale. So the score is a
// matched filter: the figure's own blurred L* layout is slid over the whole result, and the
// response at the figure's place is set against the responses everywhere else.
//
// Definitions. B = the bounding box of the figure's mask. The image is cut into square cells of
// side c pixels on a grid aligned with B's corner, with
//     c = max(1, ceil(max(B.w, B.h) / cells))
// (so the figure spans about `cells` cells along its longer side), raised until
// places x template cells <= max_work so a small figure on a huge image stays cheap. A cell's
// value is the mean L* of its pixels inside the image; the grid of values is then blurred by a
// Gaussian of `blur` cells (clamped at the border). The template: per cell of B, the mean of the
// figure's own L* over the mask pixels in it; cells at least half inside the mask are the
// template's support T (n cells), blurred by the same Gaussian restricted to T, then made zero
// mean and unit norm over T. The response at grid offset p is the normalised cross-correlation
//     r(p) = sum_{k in T} t_k I(p + k) / sqrt(sum_{k in T} I(p + k)^2 - (sum_{k in T} I(p + k))^2 / n)
// (0 where the window is flat), over every offset whose window lies inside the grid.
//   response    = max of r over the offsets within one cell of the figure's own place (a layout
//                 that came out one cell off is still there);
//   elsewhere   = the offsets whose window is shifted by at least `exclusion` of the template's
//                 width or height from the figure's place;
//   rank        = 1 + the number of offsets elsewhere with r > response (1: the best response in
//                 the image, the figure is what the eye finds first);
//   prominence  = (response - mean elsewhere) / standard deviation elsewhere.
// Calibration (per figure and scene): the prominence of two ends, `none` = the background
// alone (no clue at all: exactly the texture the figure's place had) and `pasted` = the figure
// pasted as is (the top), gives
//     normalised  = (prominence - none) / (pasted - none)
// about 0 for an erased figure, 1 for one as findable as the pasted figure (it may exceed 1).
#ifndef CAMO_DETAIL_FINDABILITY_HPP
#define CAMO_DETAIL_FINDABILITY_HPP

// #include "../color.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)
// #include "quality.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct FindabilityOptions {
    int cells = 32;          ///< cells along the figure box's longer side, in [4, 256]
    double blur = 1.0;       ///< Gaussian sigma of the layout blur in cells, in [0, 16] (0 = none)
    double exclusion = 0.5;  ///< share of the template's size an offset must be away to count as elsewhere, in (0, 1]
    double max_work = 4e7;   ///< places x template cells at most (cells grow beyond it), >= 1e4
    // The figure's frame is checked against the limits of the Context, the last argument of
    // FindabilityContext::create() and score_findability().
};

struct Findability {
    double response = 0;        ///< NCC at the figure's place, [-1, 1]
    double best_elsewhere = 0;  ///< the largest NCC elsewhere
    double mean_elsewhere = 0, sd_elsewhere = 0;
    double prominence = 0;        ///< (response - mean elsewhere) / sd elsewhere
    std::size_t rank = 0;         ///< 1 + places elsewhere with a higher response
    std::size_t places = 0;       ///< places elsewhere
    bool calibrated = false;      ///< the two ends are known (FindabilityContext::calibrate)
    double none = 0, pasted = 0;  ///< the prominences of the ends (when calibrated)
    double normalised = 0;        ///< (prominence - none) / (pasted - none) when calibrated, else 0
    int cell = 0;                 ///< cell side c in pixels
};

namespace detail {

/// L* of the pixels of an 8-bit sRGB view, as value(x, y).
struct RgbLuminance {
    ConstImageView<std::uint8_t> rgb;
    double operator()(int x, int y) const {
        const std::uint8_t* p = rgb.px(x, y);
        float lab[3];
        srgb8_to_lab(p[0], p[1], p[2], lab);
        return double(lab[0]);
    }
};

/// Normalised 1-D Gaussian taps of standard deviation s (radius ceil(3 s)); {1} for s <= 0.
inline std::vector<double> gaussian_taps(double s) {
    if (!(s > 0)) return {1.0};
    const int r = static_cast<int>(std::ceil(3.0 * s));
    std::vector<double> g(std::size_t(2 * r + 1));
    double sum = 0;
    for (int i = -r; i <= r; ++i) sum += g[std::size_t(i + r)] = std::exp(-0.5 * double(i) * double(i) / (s * s));
    for (double& v : g) v /= sum;
    return g;
}

/// Separable blur of a w x h grid; `w8` (optional, same size) restricts it to the cells with a
/// nonzero weight and normalises by the weights that were summed (cells outside stay as they were).
inline void blur_grid(std::vector<double>& v, int w, int h, double sigma, const std::vector<double>* w8 = nullptr) {
    const std::vector<double> g = gaussian_taps(sigma);
    if (g.size() == 1) return;
    const int r = static_cast<int>(g.size() / 2);
    const std::size_t N = std::size_t(w) * std::size_t(h);
    std::vector<double> num(N), den(N), tn(N), td(N);
    for (std::size_t i = 0; i < N; ++i) {
        const double m = w8 ? ((*w8)[i] != 0 ? 1.0 : 0.0) : 1.0;
        num[i] = v[i] * m;
        den[i] = m;
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double a = 0, b = 0;
            for (int k = -r; k <= r; ++k) {
                const int xx = std::min(w - 1, std::max(0, x + k));
                const std::size_t j = std::size_t(y) * std::size_t(w) + std::size_t(xx);
                a += g[std::size_t(k + r)] * num[j];
                b += g[std::size_t(k + r)] * den[j];
            }
            tn[std::size_t(y) * std::size_t(w) + std::size_t(x)] = a;
            td[std::size_t(y) * std::size_t(w) + std::size_t(x)] = b;
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double a = 0, b = 0;
            for (int k = -r; k <= r; ++k) {
                const int yy = std::min(h - 1, std::max(0, y + k));
                const std::size_t j = std::size_t(yy) * std::size_t(w) + std::size_t(x);
                a += g[std::size_t(k + r)] * tn[j];
                b += g[std::size_t(k + r)] * td[j];
            }
            const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
            if (den[i] > 0 && b > 0) v[i] = a / b;
        }
}

inline Status check_findability_rules(const FindabilityOptions& o) {
    if (o.cells < 4 || o.cells > 256)
        return error(Errc::invalid_argument, "cells = ", o.cells, " is not allowed: must be in [4, 256]");
    CAMO_DETAIL_CHECK(check_range("blur", o.blur, 0.0, 16.0));
    if (!(o.exclusion > 0) || !(o.exclusion <= 1))
        return error(Errc::invalid_argument, "exclusion = ", num(o.exclusion), " is not allowed: must be in (0, 1]");
    if (!(o.max_work >= 1e4) || !std::isfinite(o.max_work))
        return error(Errc::invalid_argument, "max_work = ", num(o.max_work),
                     " is not allowed: must be a finite number >= 10000");
    return Status();
}

}  // namespace detail

/// Checks every rule of FindabilityOptions (returns the error, never raises), naming the fields
/// "prefix.field"; the library's own calls use the prefix "findability" (Options::findability).
inline Status check(const FindabilityOptions& o, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_findability_rules(o));
}

namespace detail {
/// (the messages of the pipeline and of FindabilityContext::create: "findability.cells = ...")
inline Status check_findability_options(const FindabilityOptions& o) { return check(o, "findability"); }

}  // namespace detail

namespace detail {
/// The engine of score_findability(): checks its arguments, returns its error (never raises).
inline Expected<Findability> score_findability_impl(const ConstImageView<float>& result_L,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const ConstImageView<float>& background_L,
                                                    const FindabilityOptions& options, const Context& ctx);
}  // namespace detail

/// What the findability score derives from the figure's mask and own L* alone (the template and
/// the grid), made once per figure; score() then measures any result of the same size.
class FindabilityContext {
public:
    FindabilityContext() = default;

    /// figure_mask: nonzero inside the figure, the result's size; figure_L: the figure's own L*
    /// in the same frame (read inside the mask only).
    static Expected<FindabilityContext> create(const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& figure_L,
                                               const FindabilityOptions& options = {}, const Context& ctx = {}) {
        return detail::raise(create_impl(figure_mask, figure_L, options, ctx));
    }

    bool empty() const noexcept { return tk_.empty(); }
    /// The figure's L* is flat over its mask at the score's scale (fewer than two template cells
    /// or no variation): there is no layout to find, and score() says so.
    bool flat() const noexcept { return flat_; }
    int cell() const noexcept { return c_; }

    /// Scores a result given as its L* (the result's size).
    Expected<Findability> score(const ConstImageView<float>& L) const { return detail::raise(score_impl(L)); }

    /// The L* the pixels of score_rgb() outside its `changed` box take (usually the background).
    Status set_base(const ConstImageView<float>& base_L) { return detail::raise(set_base_impl(base_L)); }

    /// Scores an 8-bit sRGB result (3 or 4 channels) of which only the pixels inside `changed`
    /// may differ from the base given to set_base(): only the cells touching it are converted.
    Expected<Findability> score_rgb(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        return detail::raise(score_rgb_impl(rgb, changed));
    }

    /// Per grid cell (sum of L*, pixel count) of an 8-bit sRGB result whose pixels outside
    /// `changed` equal the base (set_base()): the state score_sums() and replace_sums() work on.
    Expected<std::vector<double>> sums_rgb(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        return detail::raise(sums_rgb_impl(rgb, changed));
    }
    /// The pixel box of the whole cells that `r` touches (clipped to the image).
    Rect cells_box(const Rect& r) const {
        int u0, v0, u1, v1;
        cell_range(r, u0, v0, u1, v1);
        if (u1 < u0 || v1 < v0) return Rect();
        int x0, y0, x1, y1, a0, b0, a1, b1;
        cell_box(u0, v0, x0, y0, a1, b1);
        cell_box(u1, v1, a0, b0, x1, y1);
        return Rect{x0, y0, x1 - x0, y1 - y0};
    }
    /// Recomputes the sums of the cells touching `r` from value(x, y) (for their whole pixels).
    template <class Fn>
    void replace_sums(std::vector<double>& s, Fn value, const Rect& r) const {
        int u0, v0, u1, v1;
        cell_range(r, u0, v0, u1, v1);
        for (int v = v0; v <= v1; ++v)
            for (int u = u0; u <= u1; ++u) {
                int x0, y0, x1, y1;
                cell_box(u, v, x0, y0, x1, y1);
                double a = 0, n = 0;
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        a += value(x, y);
                        n += 1;
                    }
                const std::size_t i = 2 * (std::size_t(v) * std::size_t(GW_) + std::size_t(u));
                s[i] = a;
                s[i + 1] = n;
            }
    }
    /// Scores cell sums (from sums_rgb(), possibly changed by replace_sums()).
    Expected<Findability> score_sums(const std::vector<double>& s) const { return detail::raise(score_sums_impl(s)); }

    /// Sets the two ends of the normalised score from the L* of the background alone (no clue)
    /// and of the figure pasted as is.
    Status calibrate(const ConstImageView<float>& none_L, const ConstImageView<float>& pasted_L) {
        return detail::raise(calibrate_impl(none_L, pasted_L));
    }
    /// The ends directly (prominences), e.g. kept from an earlier context.
    void calibrate(double none, double pasted) {
        none_ = none;
        pasted_ = pasted;
        calibrated_ = true;
    }
    bool calibrated() const noexcept { return calibrated_; }
    double none() const noexcept { return none_; }
    double pasted() const noexcept { return pasted_; }

private:
    friend class Session;
    friend Expected<Findability> detail::score_findability_impl(const ConstImageView<float>& result_L,
                                                                const ConstImageView<std::uint8_t>& figure_mask,
                                                                const ConstImageView<float>& figure_L,
                                                                const ConstImageView<float>& background_L,
                                                                const FindabilityOptions& options, const Context& ctx);

    /// The engine of create(): checks its arguments, returns its error (never raises).
    static Expected<FindabilityContext> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const FindabilityOptions& options, const Context& ctx) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("figure_L", figure_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "figure_L", figure_L));
        CAMO_DETAIL_CHECK(
            detail::check_dims("figure_mask", figure_mask.width(), figure_mask.height(), 1, sizeof(float), ctx.limits));
        CAMO_DETAIL_CHECK(detail::check_findability_options(options));
        const Rect bb = mask_bbox(figure_mask);
        if (bb.empty())
            return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no figure to find");
        for (int y = bb.y; y < bb.bottom(); ++y)
            for (int x = bb.x; x < bb.right(); ++x)
                if (figure_mask.at(x, y) && !std::isfinite(figure_L.at(x, y)))
                    return detail::error(Errc::invalid_argument, "figure_L at (", x, ", ", y,
                                         ") = ", detail::num(figure_L.at(x, y)),
                                         " is not allowed: must be finite inside figure_mask");
        FindabilityContext f;
        f.W_ = figure_mask.width();
        f.H_ = figure_mask.height();
        f.opt_ = options;
        f.bb_ = bb;
        int c = std::max(1, (std::max(bb.w, bb.h) + options.cells - 1) / options.cells);
        for (;;) {
            f.set_grid(c);
            f.make_template(figure_mask, figure_L);
            const double places = double(f.GW_ - f.TW_ + 1) * double(f.GH_ - f.TH_ + 1);
            if (places * double(f.tk_.size()) <= options.max_work || f.tk_.size() <= 16) break;
            c = std::max(c + 1, int(std::ceil(double(c) * 1.25)));
        }
        f.flat_ = f.tk_.size() < 2 || !(f.tnorm_ > 1e-9);
        return f;
    }

    /// The engine of score() (never raises).
    Expected<Findability> score_impl(const ConstImageView<float>& L) const {
        CAMO_DETAIL_CHECK(check_input("L", L.width(), L.height(), L.channels()));
        std::vector<double> g = cells_of([&](int x, int y) { return double(L.at(x, y)); }, Rect{0, 0, W_, H_}, nullptr);
        return finish(std::move(g));
    }

    /// The engine of set_base() (never raises).
    Status set_base_impl(const ConstImageView<float>& base_L) {
        CAMO_DETAIL_CHECK(check_input("base_L", base_L.width(), base_L.height(), base_L.channels()));
        base_ = cells_sums([&](int x, int y) { return double(base_L.at(x, y)); }, Rect{0, 0, W_, H_});
        return Status();
    }

    /// The engine of score_rgb() (never raises).
    Expected<Findability> score_rgb_impl(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        CAMO_DETAIL_CHECK(check_input("rgb", rgb.width(), rgb.height(), 1));
        if (rgb.channels() < 3)
            return detail::error(Errc::invalid_argument, "rgb has ", rgb.channels(),
                                 " channels: must have 3 or 4 (sRGB)");
        if (base_.empty()) return detail::error(Errc::invalid_argument, "score_rgb needs set_base() first");
        std::vector<double> g = cells_of(detail::RgbLuminance{rgb}, changed, &base_);
        return finish(std::move(g));
    }

    /// The engine of sums_rgb() (never raises).
    Expected<std::vector<double>> sums_rgb_impl(const ConstImageView<std::uint8_t>& rgb, const Rect& changed) const {
        CAMO_DETAIL_CHECK(check_input("rgb", rgb.width(), rgb.height(), 1));
        if (rgb.channels() < 3)
            return detail::error(Errc::invalid_argument, "rgb has ", rgb.channels(),
                                 " channels: must have 3 or 4 (sRGB)");
        if (base_.empty()) return detail::error(Errc::invalid_argument, "sums_rgb needs set_base() first");
        std::vector<double> s = base_;
        replace_sums(s, detail::RgbLuminance{rgb}, changed);
        return s;
    }

    /// The engine of score_sums() (never raises).
    Expected<Findability> score_sums_impl(const std::vector<double>& s) const {
        const std::size_t G = std::size_t(GW_) * std::size_t(GH_);
        if (empty() || s.size() != 2 * G)
            return detail::error(Errc::invalid_argument, "score_sums: ", s.size(), " values given, ", 2 * G,
                                 " expected (2 per grid cell)");
        std::vector<double> g(G, 0.0);
        for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
        return finish(std::move(g));
    }

    /// The engine of calibrate() (never raises).
    Status calibrate_impl(const ConstImageView<float>& none_L, const ConstImageView<float>& pasted_L) {
        Findability a, b;
        CAMO_DETAIL_ASSIGN(a, score_impl(none_L));
        CAMO_DETAIL_ASSIGN(b, score_impl(pasted_L));
        none_ = a.prominence;
        pasted_ = b.prominence;
        calibrated_ = true;
        return Status();
    }

    Status check_input(const char* name, int w, int h, int ch) const {
        if (empty()) return detail::error(Errc::invalid_argument, "FindabilityContext is empty: make it with create()");
        if (flat_)
            return detail::error(Errc::invalid_argument,
                                 "the figure's L* is flat over its mask at the findability scale (", tk_.size(),
                                 " cells of ", c_, " px): there is no layout to find");
        if (w != W_ || h != H_)
            return detail::error(Errc::invalid_argument, name, " is ", w, "x", h, ": must be ", W_, "x", H_,
                                 ", the size of the figure mask the context was made with");
        if (ch < 1) return detail::error(Errc::invalid_argument, name, " has no channel");
        return Status();
    }

    /// The cells [u0, u1] x [v0, v1] that the pixel rect r touches (u1 < u0 if none).
    void cell_range(const Rect& r, int& u0, int& v0, int& u1, int& v1) const {
        const int cx0 = std::max(0, r.x), cy0 = std::max(0, r.y);
        const int cx1 = std::min(W_, r.right()), cy1 = std::min(H_, r.bottom());
        if (cx0 >= cx1 || cy0 >= cy1) {
            u0 = v0 = 0;
            u1 = v1 = -1;
            return;
        }
        u0 = cx0 < ox_ ? 0 : std::min(GW_ - 1, (cx0 - ox_) / c_);
        v0 = cy0 < oy_ ? 0 : std::min(GH_ - 1, (cy0 - oy_) / c_);
        u1 = (cx1 - 1) < ox_ ? 0 : std::min(GW_ - 1, (cx1 - 1 - ox_) / c_);
        v1 = (cy1 - 1) < oy_ ? 0 : std::min(GH_ - 1, (cy1 - 1 - oy_) / c_);
    }
    void set_grid(int c) {
        c_ = c;
        ox_ = bb_.x % c;
        oy_ = bb_.y % c;
        GW_ = (W_ - ox_ + c - 1) / c;
        GH_ = (H_ - oy_ + c - 1) / c;
        tu_ = (bb_.x - ox_) / c;
        tv_ = (bb_.y - oy_) / c;
        TW_ = (bb_.w + c - 1) / c;
        TH_ = (bb_.h + c - 1) / c;
    }
    /// The pixel box of grid cell (u, v), clipped to the image.
    void cell_box(int u, int v, int& x0, int& y0, int& x1, int& y1) const {
        x0 = u == 0 ? 0 : ox_ + u * c_;
        y0 = v == 0 ? 0 : oy_ + v * c_;
        x1 = std::min(W_, ox_ + (u + 1) * c_);
        y1 = std::min(H_, oy_ + (v + 1) * c_);
    }

    void make_template(const ConstImageView<std::uint8_t>& mask, const ConstImageView<float>& L) {
        const std::size_t N = std::size_t(TW_) * std::size_t(TH_);
        std::vector<double> val(N, 0.0), inside(N, 0.0);
        for (int v = 0; v < TH_; ++v)
            for (int u = 0; u < TW_; ++u) {
                int x0, y0, x1, y1;
                cell_box(tu_ + u, tv_ + v, x0, y0, x1, y1);
                double s = 0, n = 0, all = 0;
                for (int y = y0; y < y1; ++y)
                    for (int x = x0; x < x1; ++x) {
                        all += 1;
                        if (!mask.at(x, y)) continue;
                        s += L.at(x, y);
                        n += 1;
                    }
                const std::size_t i = std::size_t(v) * std::size_t(TW_) + std::size_t(u);
                if (all > 0 && n >= 0.5 * all) {
                    inside[i] = 1;
                    val[i] = s / n;
                }
            }
        detail::blur_grid(val, TW_, TH_, opt_.blur, &inside);
        tk_.clear();
        tu_off_.clear();
        tv_off_.clear();
        double mean = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (inside[i] != 0) {
                tk_.push_back(val[i]);
                tu_off_.push_back(int(i % std::size_t(TW_)));
                tv_off_.push_back(int(i / std::size_t(TW_)));
                mean += val[i];
            }
        if (tk_.empty()) {
            tnorm_ = 0;
            return;
        }
        mean /= double(tk_.size());
        double ss = 0;
        for (double& t : tk_) {
            t -= mean;
            ss += t * t;
        }
        tnorm_ = std::sqrt(ss);
        if (tnorm_ > 1e-9)
            for (double& t : tk_) t /= tnorm_;
    }

    /// Per cell: (sum of values, pixel count) over the cell's pixels inside `box`.
    template <class Fn>
    std::vector<double> cells_sums(Fn value, const Rect& box) const {
        std::vector<double> s(2 * std::size_t(GW_) * std::size_t(GH_), 0.0);
        const int bx0 = std::max(0, box.x), by0 = std::max(0, box.y);
        const int bx1 = std::min(W_, box.right()), by1 = std::min(H_, box.bottom());
        for (int y = by0; y < by1; ++y) {
            const int v = y < oy_ ? 0 : std::min(GH_ - 1, (y - oy_) / c_);
            for (int x = bx0; x < bx1; ++x) {
                const int u = x < ox_ ? 0 : std::min(GW_ - 1, (x - ox_) / c_);
                const std::size_t i = 2 * (std::size_t(v) * std::size_t(GW_) + std::size_t(u));
                s[i] += value(x, y);
                s[i + 1] += 1;
            }
        }
        return s;
    }

    /// Cell means: from `base` sums, with the cells touching `changed` recomputed from `value`
    /// (base == nullptr: every cell from `value`, `changed` the whole image).
    template <class Fn>
    std::vector<double> cells_of(Fn value, const Rect& changed, const std::vector<double>* base) const {
        const std::size_t G = std::size_t(GW_) * std::size_t(GH_);
        std::vector<double> g(G, 0.0);
        if (!base) {
            const std::vector<double> s = cells_sums(value, Rect{0, 0, W_, H_});
            for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
            return g;
        }
        std::vector<double> s = *base;
        replace_sums(s, value, changed);
        for (std::size_t i = 0; i < G; ++i) g[i] = s[2 * i + 1] > 0 ? s[2 * i] / s[2 * i + 1] : 0.0;
        return g;
    }

    /// r(p) at offset (u, v) of the grid g.
    double ncc(const std::vector<double>& g, int u, int v) const {
        const std::size_t n = tk_.size();
        double st = 0, s1 = 0, s2 = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const double I = g[std::size_t(v + tv_off_[k]) * std::size_t(GW_) + std::size_t(u + tu_off_[k])];
            st += tk_[k] * I;
            s1 += I;
            s2 += I * I;
        }
        const double var = s2 - s1 * s1 / double(n);
        return var > 1e-9 ? st / std::sqrt(var) : 0.0;
    }

    Expected<Findability> finish(std::vector<double> g) const {
        detail::blur_grid(g, GW_, GH_, opt_.blur);
        Findability f;
        f.cell = c_;
        const int PU = GW_ - TW_ + 1, PV = GH_ - TH_ + 1;
        f.response = -2;
        for (int dv = -1; dv <= 1; ++dv)
            for (int du = -1; du <= 1; ++du) {
                const int u = tu_ + du, v = tv_ + dv;
                if (u < 0 || v < 0 || u >= PU || v >= PV) continue;
                f.response = std::max(f.response, ncc(g, u, v));
            }
        const double ex = opt_.exclusion;
        double sum = 0, sum2 = 0;
        f.best_elsewhere = -1;
        std::size_t above = 0, n = 0;
        for (int v = 0; v < PV; ++v)
            for (int u = 0; u < PU; ++u) {
                if (std::abs(u - tu_) < ex * TW_ && std::abs(v - tv_) < ex * TH_) continue;
                const double r = ncc(g, u, v);
                ++n;
                sum += r;
                sum2 += r * r;
                f.best_elsewhere = std::max(f.best_elsewhere, r);
                above += r > f.response;
            }
        f.places = n;
        f.rank = above + 1;
        if (n > 0) {
            f.mean_elsewhere = sum / double(n);
            f.sd_elsewhere = std::sqrt(std::max(0.0, sum2 / double(n) - f.mean_elsewhere * f.mean_elsewhere));
        } else {
            f.best_elsewhere = 0;
        }
        f.prominence = (f.response - f.mean_elsewhere) / std::max(f.sd_elsewhere, 1e-3);
        if (calibrated_) {
            f.calibrated = true;
            f.none = none_;
            f.pasted = pasted_;
            const double span = pasted_ - none_;
            f.normalised = std::fabs(span) > 1e-9 ? (f.prominence - none_) / span : 0.0;
        }
        return f;
    }

    int W_ = 0, H_ = 0;
    FindabilityOptions opt_;
    Rect bb_;
    int c_ = 1, ox_ = 0, oy_ = 0, GW_ = 0, GH_ = 0, tu_ = 0, tv_ = 0, TW_ = 0, TH_ = 0;
    std::vector<double> tk_;            // template values over its support (zero mean, unit norm)
    std::vector<int> tu_off_, tv_off_;  // their cell offsets in the template box
    double tnorm_ = 0;
    bool flat_ = false;
    std::vector<double> base_;  // set_base(): per cell (sum, count)
    bool calibrated_ = false;
    double none_ = 0, pasted_ = 0;
};

/// The figure's coarse luminance layout as a field that can be measured in a result and made
/// stronger or weaker there: the control the difficulty loop turns (pipeline.hpp).
///
/// On the figure's box (plus one pixel), u = (G*L_fig - mean) / sd over the mask, G* the Gaussian
/// of `sigma` pixels restricted to the mask (masked_gaussian), so u has zero mean and unit
/// variance over the mask. The layout amplitude of a result is the projection of its own masked
/// smoothed L* on u:  amplitude = mean over the mask of (G*L_res - its mean) u, in L* units (the
/// figure pasted as is has amplitude sd). apply(img, delta) adds o = delta * u * w to L* of every
/// mask pixel (colour kept: a* and b* unchanged, back to sRGB), with w = min(1, d / taper), d the
/// distance to the nearest pixel outside the mask, so nothing changes at the outline itself; a
/// pixel is pushed no further than the range [lo, hi] (set_range(), e.g. the background's own
/// L* range around the figure) and never pulled back: L' = max(L, min(L + o, hi)) for o > 0,
/// min(L, max(L + o, lo)) for o < 0. The texture stays the synthesised one; only its coarse
/// shading follows the figure more or less. a* and b* follow the L* change along the slopes
/// given to set_chroma_slopes() (the background's own colour-with-lightness trend around the
/// figure: a sepia rock turns paler as it lightens), so the shading keeps the background's colours.
///
/// Key features. A face is found by its eyes, nose and mouth, which carry little of the layout's
/// variance: a dark crack of the background across the eyes survives any amplitude. Over the
/// feature mask (set_features(), e.g. the critical region) the clue also takes out the result's
/// own coarse structure that is not the figure's, r = (G*L_res - mean) - amplitude u, in
/// proportion k = min(1, delta / sd) of the clue raised: o += -k f r w, f the feature weight
/// (the mask smoothed by 2 pixels), so at a strong clue the features read as the figure's own.
class ClueLayout {
public:
    ClueLayout() = default;

    static Expected<ClueLayout> create(const ConstImageView<std::uint8_t>& figure_mask,
                                       const ConstImageView<float>& figure_L, double sigma, double taper) {
        return detail::raise(create_impl(figure_mask, figure_L, sigma, taper));
    }

    bool empty() const noexcept { return m_.empty(); }
    /// The L* range pixels are pushed within (default [0, 100]).
    void set_range(double lo, double hi) noexcept {
        lo_ = std::max(0.0, std::min(lo, hi));
        hi_ = std::min(100.0, std::max(lo, hi));
    }
    /// d a* / d L* and d b* / d L* of the shading (default 0: a* and b* kept).
    void set_chroma_slopes(double da, double db) noexcept {
        da_ = std::isfinite(da) ? da : 0.0;
        db_ = std::isfinite(db) ? db : 0.0;
    }
    double range_low() const noexcept { return lo_; }
    double range_high() const noexcept { return hi_; }
    /// What the clue needs of a result: its layout amplitude and the rest of its coarse structure.
    struct Measure {
        double amplitude = 0;
        std::vector<float> rest;  // per box pixel: (G*L_res - mean) - amplitude u (mask pixels)
    };
    /// The key-feature mask (the mask's frame, nonzero = feature); empty clears it.
    void set_features(const ConstImageView<std::uint8_t>& features) {
        f_.clear();
        if (features.empty()) return;
        std::vector<double> v(m_.size(), 0.0);
        bool any = false;
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                if (m_[i] && features.at(box_.x + x, box_.y + y)) {
                    v[i] = 1.0;
                    any = true;
                }
            }
        if (!any) return;
        std::vector<double> f;
        (void)detail::masked_gaussian(f, v, m_, box_.w, box_.h, 2.0, ParallelFor());  // serial: cannot fail
        f_.assign(f.begin(), f.end());
    }
    /// The new L* of pixel (x, y) (image frame) whose L* is L, for a change of delta (`m`: the
    /// measure of the result L comes from, for the key features; nullptr: none).
    double shifted(int x, int y, double L, double delta, const Measure* m = nullptr) const {
        const int bx = x - box_.x, by = y - box_.y;
        if (bx < 0 || by < 0 || bx >= box_.w || by >= box_.h) return L;
        const std::size_t i = std::size_t(by) * std::size_t(box_.w) + std::size_t(bx);
        if (!m_[i]) return L;
        double o = delta * u_[i];
        if (m && !f_.empty() && delta > 0 && !m->rest.empty())
            o -= std::min(1.0, delta / std::max(sd_, 1.0)) * f_[i] * m->rest[i];
        o *= w_[i];
        if (o > 0) return std::max(L, std::min(L + o, hi_));
        if (o < 0) return std::min(L, std::max(L + o, lo_));
        return L;
    }
    /// delta * u * w at pixel (x, y) (image frame; 0 outside the mask): the clue's unclamped
    /// offset, e.g. for a luminance map before synthesis.
    double offset(int x, int y, double delta) const {
        const int bx = x - box_.x, by = y - box_.y;
        if (bx < 0 || by < 0 || bx >= box_.w || by >= box_.h) return 0.0;
        const std::size_t i = std::size_t(by) * std::size_t(box_.w) + std::size_t(bx);
        return m_[i] ? delta * u_[i] * w_[i] : 0.0;
    }
    /// The figure's own layout amplitude (sd of its smoothed L* over the mask).
    double own_amplitude() const noexcept { return sd_; }
    /// The Gaussian of the layout, in pixels (create()'s sigma).
    double sigma() const noexcept { return sigma_; }
    const Rect& box() const noexcept { return box_; }

    /// The layout amplitude of an 8-bit sRGB result (3 or 4 channels, the mask's frame).
    double amplitude(const ConstImageView<std::uint8_t>& rgb) const { return measure(rgb).amplitude; }
    /// The weights v (per box pixel, 0 outside the mask) with amplitude(rgb) = the sum of v * L*
    /// over the box (amplitude_with()): the masked blur is linear and its kernel symmetric, so the
    /// projection of the smoothed L* on the layout is that of L* itself on the layout smoothed
    /// back through the blur's denominator (the same up to rounding, without a blur per image).
    std::vector<double> amplitude_weights() const {
        const std::size_t N = m_.size();
        double ub = 0;  // (u has zero mean over the mask but for its float rounding)
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) ub += double(u_[i]);
        ub /= double(std::max<std::size_t>(1, n_));
        std::vector<double> v(N, 0.0);
        if (sigma_ > 0)
            (void)detail::masked_gaussian_sum(
                v, [&](std::size_t i) { return (double(u_[i]) - ub) / double(den_[i]); }, m_, box_.w, box_.h, sigma_,
                ParallelFor());  // serial: cannot fail
        else
            for (std::size_t i = 0; i < N; ++i) v[i] = m_[i] ? double(u_[i]) - ub : 0.0;
        for (std::size_t i = 0; i < N; ++i) v[i] = m_[i] ? v[i] / double(n_) : 0.0;
        return v;
    }
    /// amplitude(rgb) through amplitude_weights() `v`: one pass over the box, no blur.
    double amplitude_with(const ConstImageView<std::uint8_t>& rgb, const std::vector<double>& v) const {
        double a = 0;
        for_mask_L(rgb, [&](std::size_t i, float L) { a += v[i] * double(L); });
        return a;
    }
    Measure measure(const ConstImageView<std::uint8_t>& rgb) const {
        const std::size_t N = m_.size();
        std::vector<double> v(N, 0.0), g;
        for_mask_L(rgb, [&](std::size_t i, float L) { v[i] = L; });
        {
            const std::vector<double> den(den_.begin(), den_.end());
            (void)detail::masked_gaussian(g, v, m_, box_.w, box_.h, sigma_, ParallelFor(),
                                          &den);  // serial: cannot fail
        }
        double mean = 0, dot = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) mean += g[i];
        mean /= double(n_);
        for (std::size_t i = 0; i < N; ++i)
            if (m_[i]) dot += (g[i] - mean) * u_[i];
        Measure r;
        r.amplitude = dot / double(n_);
        if (!f_.empty()) {
            r.rest.assign(N, 0.0f);
            for (std::size_t i = 0; i < N; ++i)
                if (m_[i]) r.rest[i] = static_cast<float>(g[i] - mean - r.amplitude * u_[i]);
        }
        return r;
    }

    /// dst = src with delta * u * w added to L* inside the mask (only the box is written; src and
    /// dst may be the same image).
    void apply(const ConstImageView<std::uint8_t>& src, ImageView<std::uint8_t> dst, double delta,
               const Measure* m = nullptr) const {
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                const std::uint8_t* p = src.px(box_.x + x, box_.y + y);
                std::uint8_t* q = dst.px(box_.x + x, box_.y + y);
                if (!m_[i] || delta == 0.0) {
                    if (p != q) std::copy(p, p + 3, q);
                    continue;
                }
                float lab[3];
                srgb8_to_lab(p[0], p[1], p[2], lab);
                const double L = shifted(box_.x + x, box_.y + y, double(lab[0]), delta, m);
                if (L == double(lab[0])) {
                    if (p != q) std::copy(p, p + 3, q);
                    continue;
                }
                const double dL = L - double(lab[0]);
                lab_to_srgb8(static_cast<float>(L), static_cast<float>(lab[1] + da_ * dL),
                             static_cast<float>(lab[2] + db_ * dL), q);
            }
    }

private:
    friend class Session;

    /// f(i, L*) for every mask pixel of the box (i: its box index) of an 8-bit sRGB image, in
    /// raster order.
    template <class F>
    void for_mask_L(const ConstImageView<std::uint8_t>& rgb, const F& f) const {
        for (int y = 0; y < box_.h; ++y)
            for (int x = 0; x < box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(box_.w) + std::size_t(x);
                if (!m_[i]) continue;
                const std::uint8_t* p = rgb.px(box_.x + x, box_.y + y);
                float lab[3];
                srgb8_to_lab(p[0], p[1], p[2], lab);
                f(i, lab[0]);
            }
    }

    /// The engine of create(): checks its arguments, returns its error (never raises).
    static Expected<ClueLayout> create_impl(const ConstImageView<std::uint8_t>& figure_mask,
                                            const ConstImageView<float>& figure_L, double sigma, double taper) {
        CAMO_DETAIL_CHECK(detail::check_view("figure_mask", figure_mask, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_view("figure_L", figure_L, 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size("figure_mask", figure_mask, "figure_L", figure_L));
        CAMO_DETAIL_CHECK(detail::check_range("clue sigma", sigma, 0.0, 1000.0));
        CAMO_DETAIL_CHECK(detail::check_range("clue taper", taper, 0.0, 1000.0));
        const Rect bb = mask_bbox(figure_mask);
        if (bb.empty()) return detail::error(Errc::empty_input, "figure_mask has no pixel inside: there is no layout");
        ClueLayout c;
        c.sigma_ = sigma;
        const int W = figure_mask.width(), H = figure_mask.height();
        const int x0 = std::max(0, bb.x - 1), y0 = std::max(0, bb.y - 1);
        c.box_ = Rect{x0, y0, std::min(W, bb.right() + 1) - x0, std::min(H, bb.bottom() + 1) - y0};
        const std::size_t N = std::size_t(c.box_.w) * std::size_t(c.box_.h);
        c.m_.assign(N, 0);
        std::vector<double> v(N, 0.0);
        std::vector<std::uint8_t> outside(N, 0);
        for (int y = 0; y < c.box_.h; ++y)
            for (int x = 0; x < c.box_.w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(c.box_.w) + std::size_t(x);
                const bool in = figure_mask.at(c.box_.x + x, c.box_.y + y) != 0;
                c.m_[i] = in ? 1 : 0;
                outside[i] = in ? 0 : 1;
                if (in) {
                    v[i] = figure_L.at(c.box_.x + x, c.box_.y + y);
                    ++c.n_;
                }
            }
        std::vector<double> den, g;
        CAMO_DETAIL_CHECK(detail::masked_gaussian_weights(den, c.m_, c.box_.w, c.box_.h, sigma, ParallelFor()));
        CAMO_DETAIL_CHECK(detail::masked_gaussian(g, v, c.m_, c.box_.w, c.box_.h, sigma, ParallelFor(), &den));
        c.den_.assign(den.begin(), den.end());  // (kept in float: per-pixel fields of a large figure add up)
        double mean = 0, ss = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (c.m_[i]) mean += g[i];
        mean /= double(c.n_);
        for (std::size_t i = 0; i < N; ++i)
            if (c.m_[i]) ss += (g[i] - mean) * (g[i] - mean);
        c.sd_ = std::sqrt(ss / double(c.n_));
        c.u_.assign(N, 0.0f);
        c.w_.assign(N, 0.0f);
        // the box has a frame of outside pixels except where the figure touches the image border
        bool any_outside = false;
        for (std::uint8_t o : outside) any_outside = any_outside || o;
        std::vector<double> d2 =
            any_outside ? detail::distance_transform_sq(outside, c.box_.w, c.box_.h) : std::vector<double>(N, 1e30);
        for (std::size_t i = 0; i < N; ++i) {
            if (!c.m_[i]) continue;
            c.u_[i] = static_cast<float>(c.sd_ > 1e-9 ? (g[i] - mean) / c.sd_ : 0.0);
            c.w_[i] = static_cast<float>(taper > 0 ? std::min(1.0, std::sqrt(d2[i]) / taper) : 1.0);
        }
        return c;
    }

    Rect box_;
    double sigma_ = 0, sd_ = 0, lo_ = 0, hi_ = 100, da_ = 0, db_ = 0;
    std::size_t n_ = 0;
    std::vector<std::uint8_t> m_;
    std::vector<float> den_, u_, w_, f_;
};

namespace detail {
inline Expected<Findability> score_findability_impl(const ConstImageView<float>& result_L,
                                                    const ConstImageView<std::uint8_t>& figure_mask,
                                                    const ConstImageView<float>& figure_L,
                                                    const ConstImageView<float>& background_L,
                                                    const FindabilityOptions& options, const Context& context) {
    FindabilityContext ctx;
    CAMO_DETAIL_ASSIGN(ctx, FindabilityContext::create_impl(figure_mask, figure_L, options, context));
    CAMO_DETAIL_CHECK(check_same_size("figure_mask", figure_mask, "background_L", background_L));
    Image<float> pasted = Image<float>::copy_of(background_L);
    for (int y = 0; y < pasted.height(); ++y)
        for (int x = 0; x < pasted.width(); ++x)
            if (figure_mask.at(x, y)) pasted.at(x, y) = figure_L.at(x, y);
    CAMO_DETAIL_CHECK(ctx.calibrate_impl(background_L, pasted.cview()));
    return ctx.score_impl(result_L);
}
}  // namespace detail

/// One-shot findability of a figure in a result (all views the same size): the context made from
/// figure_mask and figure_L, calibrated with background_L (no clue) and the figure pasted into it.
inline Expected<Findability> score_findability(const ConstImageView<float>& result_L,
                                               const ConstImageView<std::uint8_t>& figure_mask,
                                               const ConstImageView<float>& figure_L,
                                               const ConstImageView<float>& background_L,
                                               const FindabilityOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::score_findability_impl(result_L, figure_mask, figure_L, background_L, options, ctx));
}

namespace detail {

/// What layout_texture_ratio needs of a figure's clue layout and background, made once: the
/// clue's shading without its range (`shading`: a copy with the range [0, 100], so the reference
/// keeps the background's texture where the pipeline's clue would clamp it flat), its amplitude
/// weights (ClueLayout::amplitude_weights), the layout amplitude of the background alone, and the
/// amplitude one L* of the shading adds to it (the sum of weight * u * taper, before 8-bit
/// rounding).
struct LayoutReference {
    ClueLayout shading;
    std::vector<double> weights;
    double background_amplitude = 0, gain = 0;
};

inline LayoutReference layout_reference(const ClueLayout& cl, const ConstImageView<std::uint8_t>& background) {
    LayoutReference r;
    if (cl.empty()) return r;
    r.shading = cl;
    r.shading.set_range(0.0, 100.0);
    r.weights = cl.amplitude_weights();
    r.background_amplitude = cl.amplitude_with(background, r.weights);
    const Rect& b = cl.box();
    for (int y = 0; y < b.h; ++y)
        for (int x = 0; x < b.w; ++x)
            r.gain += r.weights[std::size_t(y) * std::size_t(b.w) + std::size_t(x)] * cl.offset(b.x + x, b.y + y, 1.0);
    return r;
}

/// The texture ratio of the layout reference of `img` for one figure: `scratch` (a copy of
/// `background`, which this leaves as it found it) with the figure's smoothed layout added by
/// ref.shading (ClueLayout::apply, the clue's chroma slopes, no range), as much of it as gives the
/// reference the layout amplitude `img` has (by ref.gain: to within 8-bit rounding and the ends
/// of L*), scored by `q` (which has the background: QualityContext::set_background).
/// background_lab: to_lab() of background (or empty).
inline Expected<double> layout_texture_ratio(const QualityContext& q, const LayoutReference& ref,
                                             const ConstImageView<std::uint8_t>& background,
                                             const ConstImageView<float>& background_lab,
                                             const ConstImageView<std::uint8_t>& img, Image<std::uint8_t>& scratch) {
    const ClueLayout& cl = ref.shading;
    if (cl.empty()) return 0.0;
    const double need = cl.amplitude_with(img, ref.weights) - ref.background_amplitude;
    cl.apply(background, scratch.view(), ref.gain > 0 ? need / ref.gain : need);
    Expected<QualityScores> s = background_lab.empty() ? q.try_score(scratch.cview())
                                                       : q.try_score(scratch.cview(), background, background_lab);
    const Rect& b = cl.box();
    const int c = background.channels();
    for (int y = b.y; y < b.bottom(); ++y)
        std::copy(background.row(y) + std::ptrdiff_t(b.x) * c, background.row(y) + std::ptrdiff_t(b.right()) * c,
                  scratch.row(y) + std::ptrdiff_t(b.x) * c);
    if (!s.ok()) return s.status();  // (scratch is restored either way)
    return s->texture_ratio;
}

}  // namespace detail

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_FINDABILITY_HPP
// #include "detail/hideability.hpp" (amalgamated)

#endif  // CAMO_SCORES_HPP
// #include "baselines.hpp" (amalgamated)
// camo - the baselines of the paper's Figure 3: alpha blending, Poisson cloning, texture transfer,
// and Poisson cloning followed by texture transfer.
// SPDX-License-Identifier: MIT
//
// Every baseline takes the same three images of one size:
//  * background: 3 or 4 channels (alpha ignored),
//  * figure:     3 or 4 channels, the figure already placed in background coordinates (as
//                PlacedFigure::rgb from place_figure(); read inside the mask only),
//  * mask:       1 channel, nonzero = the figure (PlacedFigure::mask),
// and returns the composite, a 3-channel image of the background's size that equals the
// background byte for byte outside the mask.
//
// alpha_blend:   inside the mask, round((1 - alpha) background + alpha figure).
// poisson_clone: seamless cloning (Perez et al. 2003), per RGB channel: the f on the mask that
//   minimises sum over 4-neighbour pairs (p, q) touching the mask of (f_p - f_q - v_pq)^2 with
//   f = background outside the mask, i.e. for each mask pixel p
//       |N_p| f_p - sum_{q in N_p, in mask} f_q = sum_{q in N_p, in mask} (g_p - g_q) + sum_{q in N_p, not in mask}
//       bg_q,
//   g the figure, N_p the 4-neighbours of p inside the image (the image border is a free,
//   Neumann, boundary). The guidance across the outline is 0 (v_pq = 0 when q is outside the
//   mask: the placed figure has no colours there). Solved by the library's own conjugate
//   gradient (matrix-free 5-point Laplacian) with an SSOR preconditioner (omega = 1.9, forward and
//   backward Gauss-Seidel sweeps in raster order): about 45 iterations for a 200 x 200 figure,
//   against about 440 with a diagonal preconditioner. The order of every sum is fixed.
// texture_transfer: image quilting texture transfer (Efros and Freeman 2001). The figure's box is
//   tiled with patch x patch blocks, patch - overlap apart, in raster order (blocks without a
//   mask pixel are skipped). The target is the figure inside the mask and the background outside
//   it. Each block is copied from a background window that does not touch the mask, chosen by
//       w * mean (L*_source - L*_target)^2 + (1 - w) * mean over already-filled pixels |Lab_source - Lab_canvas|^2
//   (w = correspondence_weight; a block with no filled pixel yet uses the first term alone, with
//   weight 1), uniformly (detail::Rng) among the candidates within (1 + tolerance) of the best. The
//   candidates are the windows whose corner has x and y divisible by the smallest stride that
//   leaves at most max_candidates of them (about 0.25 s for a 200 x 200 figure in 512 x 512). Blocks
//   are joined along minimum-error boundary cuts (dynamic programming, vertical in the left
//   overlap, horizontal in the top one). The composite copies background bytes: every pixel in
//   the mask is a background pixel from outside the mask (its index y*width+x is the provenance).
//   When the solve does not reach PoissonOptions::tolerance within max_iterations on a channel,
//   poisson_clone returns Errc::limit_exceeded instead of an unconverged composite.
// poisson_texture: poisson_clone, then texture_transfer with the cloned composite as the target.
#ifndef CAMO_BASELINES_HPP
#define CAMO_BASELINES_HPP

// #include "color.hpp" (amalgamated)
// #include "image.hpp" (amalgamated)
// #include "detail/random.hpp" (amalgamated)
// #include "detail/bilinear.hpp" (amalgamated)

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// The Figure 3 baselines.
enum class Baseline { alpha, poisson, texture_transfer, poisson_texture };

/// "alpha", "poisson", "texture-transfer", "poisson-texture".
inline const char* baseline_name(Baseline b) noexcept {
    switch (b) {
        case Baseline::alpha: return "alpha";
        case Baseline::poisson: return "poisson";
        case Baseline::texture_transfer: return "texture-transfer";
        case Baseline::poisson_texture: return "poisson-texture";
    }
    return "unknown";
}

/// Parses a name of baseline_name(); false (and `out` unchanged) for anything else.
inline bool parse_baseline(const std::string& s, Baseline& out) {
    const Baseline all[] = {Baseline::alpha, Baseline::poisson, Baseline::texture_transfer, Baseline::poisson_texture};
    for (const Baseline b : all)
        if (s == baseline_name(b)) {
            out = b;
            return true;
        }
    return false;
}

/// The preconditioner of the Poisson solves' conjugate gradient (poisson_clone, and the
/// pipeline's seam and outline blends through Options::poisson_solver).
enum class PoissonSolver {
    /// symmetric successive over-relaxation (omega 1.9): the default, and the bits every golden
    /// hash was made with
    ssor,
    /// a multigrid V-cycle (aggregation of 2 x 2 blocks, Gauss-Seidel sweeps): the same
    /// tolerance in a quarter to a tenth of the iterations, 1.6-3x faster on 31k-503k unknowns;
    /// an image differs from ssor's by at most one 8-bit step, at the few pixels whose solution
    /// rounds the other way
    multigrid
};

struct PoissonOptions {
    int max_iterations = 20000;  ///< conjugate-gradient iterations per channel, >= 1
    double tolerance = 1e-6;     ///< stop when |residual| <= tolerance |right-hand side| (2-norm), in (0, 1)
    PoissonSolver solver = PoissonSolver::ssor;  ///< the preconditioner
    // The background's size is checked against the limits of the Context (the last argument).
};

/// Checks every rule of PoissonOptions (returns the error, never raises). The field is named
/// "prefix.field" (just "field" for an empty prefix); poisson_clone() checks with "options".
inline Status check(const PoissonOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.max_iterations < 1)
        return detail::error(Errc::invalid_argument, p, "max_iterations = ", o.max_iterations,
                             " is not allowed: must be at least 1");
    if (!std::isfinite(o.tolerance) || !(o.tolerance > 0) || !(o.tolerance < 1))
        return detail::error(Errc::invalid_argument, p, "tolerance = ", detail::num(o.tolerance),
                             " is not allowed: must be a finite number in (0, 1)");
    if (o.solver != PoissonSolver::ssor && o.solver != PoissonSolver::multigrid)
        return detail::error(Errc::invalid_argument, p, "solver = ", static_cast<int>(o.solver),
                             " is not allowed: must be PoissonSolver::ssor or PoissonSolver::multigrid");
    return Status();
}

struct TextureTransferOptions {
    int patch = 15;                      ///< block side, 3..64
    int overlap = 5;                     ///< overlap of neighbouring blocks, 0..patch/2
    double correspondence_weight = 0.7;  ///< w in [0, 1]: weight of the luminance correspondence
    double tolerance = 0.1;              ///< choose among candidates within (1 + tolerance) of the best, in [0, 10]
    int max_candidates = 6000;           ///< source windows tried per block (a stride grid), >= 1
    std::uint64_t seed = 1;
    // The background's size is checked against the limits of the Context (the last argument).
};

/// Checks every rule of TextureTransferOptions that does not depend on the images (returns the
/// error, never raises; texture_transfer() also needs a background of at least patch x patch).
/// The field is named "prefix.field" (just "field" for an empty prefix); texture_transfer()
/// checks with "options".
inline Status check(const TextureTransferOptions& o, const std::string& prefix = "") {
    const std::string p = prefix.empty() ? std::string() : prefix + ".";
    if (o.patch < 3 || o.patch > 64)
        return detail::error(Errc::invalid_argument, p, "patch = ", o.patch, " is not allowed: must be in [3, 64]");
    if (o.overlap < 0 || o.overlap > o.patch / 2)
        return detail::error(Errc::invalid_argument, p, "overlap = ", o.overlap,
                             " is not allowed: must be in [0, patch/2] = [0, ", o.patch / 2, "]");
    CAMO_DETAIL_CHECK(detail::check_range((p + "correspondence_weight").c_str(), o.correspondence_weight, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range((p + "tolerance").c_str(), o.tolerance, 0.0, 10.0));
    if (o.max_candidates < 1)
        return detail::error(Errc::invalid_argument, p, "max_candidates = ", o.max_candidates,
                             " is not allowed: must be at least 1");
    return Status();
}

namespace detail {

inline Status check_baseline_inputs(const ConstImageView<std::uint8_t>& background,
                                    const ConstImageView<std::uint8_t>& figure,
                                    const ConstImageView<std::uint8_t>& mask, const Limits& lim = Limits()) {
    CAMO_DETAIL_CHECK(check_view("background", background, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(check_view("figure", figure, (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(check_view("mask", mask, 1u << 1));
    CAMO_DETAIL_CHECK(check_same_size("background", background, "figure", figure));
    CAMO_DETAIL_CHECK(check_same_size("background", background, "mask", mask));
    CAMO_DETAIL_CHECK(check_dims("background", background.width(), background.height(), 3, 1, lim));
    if (count_nonzero(mask) == 0)
        return error(Errc::empty_input, "mask has no pixel inside: there is no figure to blend");
    return Status();
}

inline Status check_not_full(const ConstImageView<std::uint8_t>& mask) {
    if (count_nonzero(mask) == mask.pixel_count())
        return error(Errc::invalid_argument, "mask covers the whole background: there is no background to blend into");
    return Status();
}

/// The background's RGB bytes (3 channels) as the starting composite (bg has 3 or 4).
inline Image<std::uint8_t> rgb_copy(const ConstImageView<std::uint8_t>& bg) {
    Image<std::uint8_t> out = image_like<std::uint8_t>(bg, 3);
    const std::ptrdiff_t C = bg.channels(), W = bg.width();
    for (int y = 0; y < bg.height(); ++y) {
        const std::uint8_t* in = bg.row(y);
        std::uint8_t* o = out.row(y);
        if (C == 3) {
            std::copy(in, in + 3 * W, o);
            continue;
        }
        for (std::ptrdiff_t x = 0; x < W; ++x)
            for (std::ptrdiff_t c = 0; c < 3; ++c) o[3 * x + c] = in[C * x + c];
    }
    return out;
}

/// The linear system of poisson_clone over the mask pixels (unknowns in raster order).
struct PoissonSystem {
    int width = 0, height = 0;
    std::vector<std::int32_t> pixel;  ///< unknown -> pixel index y*width+x
    std::vector<std::int32_t> nbr;    ///< 4 per unknown (left, right, up, down): the neighbouring unknown, or n (none)
    std::vector<std::int32_t> fixed;  ///< 4 per unknown: the neighbouring pixel outside the mask, or -1
    std::vector<double> diag;         ///< |N_p|: neighbours inside the image
    std::vector<double> inv_diag;     ///< 1 / diag
};

inline PoissonSystem poisson_system(const ConstImageView<std::uint8_t>& mask) {
    PoissonSystem s;
    s.width = mask.width();
    s.height = mask.height();
    const int W = s.width, H = s.height;
    // the unknowns' index over the mask's box alone (a pixel outside it is outside the mask)
    const Rect box = mask_bbox(mask);
    const std::size_t bw = static_cast<std::size_t>(box.w);
    std::vector<std::int32_t> index(bw * static_cast<std::size_t>(box.h), -1);
    const std::ptrdiff_t mc = mask.channels();
    for (int y = box.y; y < box.y + box.h; ++y) {
        const std::uint8_t* row = mask.row(y);
        std::int32_t* id = index.data() + static_cast<std::size_t>(y - box.y) * bw;
        for (int x = box.x; x < box.x + box.w; ++x)
            if (row[mc * x]) {
                id[x - box.x] = static_cast<std::int32_t>(s.pixel.size());
                s.pixel.push_back(y * W + x);
            }
    }
    const auto index_at = [&](int qx, int qy) {
        if (qx < box.x || qy < box.y || qx >= box.x + box.w || qy >= box.y + box.h) return std::int32_t(-1);
        return index[static_cast<std::size_t>(qy - box.y) * bw + static_cast<std::size_t>(qx - box.x)];
    };
    const std::size_t n = s.pixel.size();
    s.nbr.assign(4 * n, static_cast<std::int32_t>(n));
    s.fixed.assign(4 * n, -1);
    s.diag.assign(n, 0.0);
    const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
    for (std::size_t k = 0; k < n; ++k) {
        const int x = s.pixel[k] % W, y = s.pixel[k] / W;
        for (int j = 0; j < 4; ++j) {
            const int qx = x + dx[j], qy = y + dy[j];
            if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
            const int q = qy * W + qx;
            s.diag[k] += 1.0;
            const std::int32_t u = index_at(qx, qy);
            if (u >= 0)
                s.nbr[4 * k + static_cast<std::size_t>(j)] = u;
            else
                s.fixed[4 * k + static_cast<std::size_t>(j)] = q;
        }
    }
    s.inv_diag.resize(n);
    for (std::size_t k = 0; k < n; ++k) s.inv_diag[k] = 1.0 / s.diag[k];
    return s;
}

struct PoissonStats {
    int iterations = 0;
    double residual = 0;  ///< final |r| / |b|
    bool converged = false;
};

/// y = A x for the system (A = diag - adjacency of unknowns); x and y hold n + 1 values, the
/// last one 0 (the slot that missing neighbours point at).
inline void poisson_apply(const PoissonSystem& s, const std::vector<double>& x, std::vector<double>& y) {
    const std::size_t n = s.diag.size();
    const std::int32_t* nb = s.nbr.data();
    for (std::size_t k = 0; k < n; ++k, nb += 4)
        y[k] = s.diag[k] * x[k] - ((x[static_cast<std::size_t>(nb[0])] + x[static_cast<std::size_t>(nb[1])]) +
                                   (x[static_cast<std::size_t>(nb[2])] + x[static_cast<std::size_t>(nb[3])]));
}

/// z = M^-1 r for the SSOR preconditioner M = (D + wL) D^-1 (D + wU) / (w (2 - w)): a forward
/// and a backward Gauss-Seidel sweep in raster order (left and upper neighbours come first).
inline void poisson_ssor(const PoissonSystem& s, double omega, const std::vector<double>& r, std::vector<double>& z) {
    const std::size_t n = s.diag.size();
    for (std::size_t k = 0; k < n; ++k) {
        const std::int32_t* nb = s.nbr.data() + 4 * k;
        z[k] =
            (r[k] + omega * (z[static_cast<std::size_t>(nb[0])] + z[static_cast<std::size_t>(nb[2])])) * s.inv_diag[k];
    }
    for (std::size_t k = n; k-- > 0;) {
        const std::int32_t* nb = s.nbr.data() + 4 * k;
        z[k] += omega * (z[static_cast<std::size_t>(nb[1])] + z[static_cast<std::size_t>(nb[3])]) * s.inv_diag[k];
    }
    const double f = omega * (2.0 - omega);
    for (std::size_t k = 0; k < n; ++k) z[k] *= f;
}

inline double dot(const std::vector<double>& a, const std::vector<double>& b, std::size_t n) {
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += a[i] * b[i];
    return s;
}

/// Solves A x = b (n unknowns; x holds the start value) by conjugate gradient with the SSOR
/// preconditioner of relaxation omega in (0, 2).
inline PoissonStats poisson_pcg(const PoissonSystem& s, const std::vector<double>& b, std::vector<double>& x,
                                int max_iterations, double tolerance, double omega = 1.9) {
    PoissonStats st;
    const std::size_t n = b.size();
    const double bn = std::sqrt(dot(b, b, n));
    if (n == 0) {
        st.converged = true;
        return st;
    }
    if (!(bn > 0)) {
        std::fill(x.begin(), x.end(), 0.0);
        st.converged = true;
        return st;
    }
    // n + 1 slots: the last stays 0 for missing neighbours
    std::vector<double> r(n), z(n + 1, 0.0), p(n + 1, 0.0), ap(n), xs(n + 1, 0.0);
    std::copy(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n), xs.begin());
    poisson_apply(s, xs, ap);
    for (std::size_t i = 0; i < n; ++i) r[i] = b[i] - ap[i];
    double rn = std::sqrt(dot(r, r, n));
    if (rn <= tolerance * bn) {
        st.residual = rn / bn;
        st.converged = true;
        return st;
    }
    poisson_ssor(s, omega, r, z);
    std::copy(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(n), p.begin());
    double rz = dot(r, z, n);
    for (int it = 1; it <= max_iterations; ++it) {
        poisson_apply(s, p, ap);
        const double pap = dot(p, ap, n);
        if (!(pap > 0)) break;  // exact solution reached (p = 0)
        const double a = rz / pap;
        for (std::size_t i = 0; i < n; ++i) {
            x[i] += a * p[i];
            r[i] -= a * ap[i];
        }
        st.iterations = it;
        rn = std::sqrt(dot(r, r, n));
        if (rn <= tolerance * bn) {
            st.converged = true;
            break;
        }
        poisson_ssor(s, omega, r, z);
        const double rz2 = dot(r, z, n);
        const double beta = rz2 / rz;
        rz = rz2;
        for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    st.residual = rn / bn;
    return st;
}

/// An order of the unknowns for the SSOR sweeps that computes every value from the same inputs
/// as raster order, with independent chains side by side. The forward sweep's value at an
/// unknown reads its left and upper neighbours' values of the same sweep, so any order that puts
/// both before it gives the same bits. This one takes the rows in bands of `band`, and in a band
/// the unknowns of row j at column x at step x + j (a wavefront): the left neighbour came at the
/// step before, the upper one at the step before too (or in the band above). Each step holds up
/// to `band` independent values. Its reverse puts the right and lower neighbours first, as the
/// backward sweep needs.
inline std::vector<std::int32_t> poisson_wavefront(const PoissonSystem& s, int band = 4) {
    const std::size_t n = s.pixel.size();
    std::vector<std::int32_t> order;
    order.reserve(n);
    std::size_t k0 = 0;
    while (k0 < n) {
        // the rows y0 .. y0 + band - 1 (of the image): their unknowns are k0 .. k1 in raster order
        const int y0 = s.pixel[k0] / s.width;
        std::size_t k1 = k0;
        while (k1 < n && s.pixel[k1] / s.width < y0 + band) ++k1;
        // row j of the band holds the unknowns [next[j], end[j]) (empty: k1, k1)
        std::vector<std::size_t> next(static_cast<std::size_t>(band), k1), end(static_cast<std::size_t>(band), k1);
        for (std::size_t k = k0; k < k1; ++k) {
            const std::size_t j = static_cast<std::size_t>(s.pixel[k] / s.width - y0);
            if (next[j] == k1) next[j] = k;
            end[j] = k + 1;
        }
        // step t: each row j emits its next unknown if that one's column + j <= t; a step where none
        // can jumps to the first that can (a figure far from x = 0, a gap in the rows)
        std::size_t left = k1 - k0;
        int t = 0;
        while (left > 0) {
            int first = std::numeric_limits<int>::max();
            for (int j = 0; j < band; ++j) {
                std::size_t& q = next[static_cast<std::size_t>(j)];
                if (q >= end[static_cast<std::size_t>(j)]) continue;
                const int at = s.pixel[q] % s.width + j;
                if (at <= t) {
                    order.push_back(static_cast<std::int32_t>(q++));
                    --left;
                    first = std::min(first, t + 1);
                } else {
                    first = std::min(first, at);
                }
            }
            t = std::max(t + 1, first);
        }
        k0 = k1;
    }
    return order;
}

// Two lanes of doubles in one value: GCC's and Clang's vector extension (one SSE2, NEON or
// WebAssembly SIMD register), else a pair (also with CAMO_DETAIL_POISSON_PAIR defined, as the
// tests do to check it). The arithmetic is lane by lane either way, with no reassociation, so
// both give the bits of the scalar code where a*b + c is not contracted to a fused multiply-add
// (the default on x86-64 and WebAssembly; -ffp-contract=off elsewhere, as for every camo image).
#if defined(__GNUC__) && !defined(CAMO_DETAIL_POISSON_PAIR)
typedef double poisson_v2 __attribute__((vector_size(16)));
#else
struct poisson_v2 {
    double a, b;
};
inline poisson_v2 operator+(poisson_v2 x, poisson_v2 y) { return poisson_v2{x.a + y.a, x.b + y.b}; }
inline poisson_v2 operator-(poisson_v2 x, poisson_v2 y) { return poisson_v2{x.a - y.a, x.b - y.b}; }
inline poisson_v2 operator*(poisson_v2 x, poisson_v2 y) { return poisson_v2{x.a * y.a, x.b * y.b}; }
inline poisson_v2& operator+=(poisson_v2& x, poisson_v2 y) { return x = x + y; }
#endif
inline poisson_v2 pv_load(const double* p) {
    poisson_v2 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void pv_store(double* p, const poisson_v2& v) { std::memcpy(p, &v, sizeof v); }
inline poisson_v2 pv_all(double a) { return poisson_v2{a, a}; }

/// The lanes' stride in PoissonLanes and PoissonMultigrid: K rounded up to an even count, so an
/// unknown's lanes are whole poisson_v2 values. The padding lanes have b = 0 and are computed
/// along, unread.
template <std::size_t K>
constexpr std::size_t poisson_stride() {
    return (K + 1) / 2 * 2;
}

/// A multigrid V-cycle for a PoissonSystem, as the preconditioner of conjugate gradient
/// (PoissonSolver::multigrid). Level 0 is the system; level l + 1 aggregates the 2 x 2 blocks of
/// level l's grid that hold an unknown: the prolongation P is piecewise constant, the
/// restriction P^T, the coarse operator P^T A P (a 5-point stencil with weights: a fine pair in
/// one block adds to the diagonal only). The coarsening stops at kCoarsest unknowns, which are
/// solved exactly (dense Cholesky). A V-cycle on r: z = 0, a forward Gauss-Seidel sweep, the
/// residual restricted, the coarse V-cycle, its correction prolonged and scaled by kOver, a
/// backward sweep. That is symmetric, and positive definite for a scale in (0, 2), as conjugate
/// gradient needs. The scale: constant prolongation undershoots smooth errors by about half;
/// 1.8 takes the iterations to 1e-6 from 19-32 to 10-12 (discs of 31k-503k unknowns). K lanes
/// (systems with one matrix) run side by side, lane c of unknown k at k * P + c (P = poisson_stride<K>()), each with
/// the arithmetic of its own: its bits do not depend on the other lanes.
template <std::size_t K>
class PoissonMultigrid {
public:
    static constexpr std::size_t kCoarsest = 64;
    static constexpr double kOver = 1.8;
    static constexpr std::size_t P = poisson_stride<K>();  ///< the lanes' stride

    explicit PoissonMultigrid(const PoissonSystem& s) {
        Level a;
        a.n = s.diag.size();
        a.nbr.assign(4 * a.n, static_cast<std::int32_t>(a.n));
        a.w.assign(4 * a.n, 0.0);
        for (std::size_t k = 0; k < 4 * a.n; ++k)
            if (static_cast<std::size_t>(s.nbr[k]) < a.n) {
                a.nbr[k] = s.nbr[k];
                a.w[k] = 1.0;
            }
        a.diag = s.diag;
        // the grid: the unknowns' box (a small figure in a large image), the rows found in
        // order (raster order) without a division per unknown
        a.xy.resize(2 * a.n);
        std::int32_t x0 = s.width, x1 = 0, y = 0;
        for (std::size_t k = 0; k < a.n; ++k) {
            while (s.pixel[k] >= (y + 1) * s.width) ++y;
            a.xy[2 * k] = s.pixel[k] - y * s.width;
            a.xy[2 * k + 1] = y;
            x0 = std::min(x0, a.xy[2 * k]);
            x1 = std::max(x1, a.xy[2 * k]);
        }
        const std::int32_t y0 = a.n ? a.xy[1] : 0;
        for (std::size_t k = 0; k < a.n; ++k) {
            a.xy[2 * k] -= x0;
            a.xy[2 * k + 1] -= y0;
        }
        a.gw = a.n ? x1 - x0 + 1 : 1;
        a.gh = a.n ? y - y0 + 1 : 1;
        L_.push_back(std::move(a));
        while (L_.back().n > kCoarsest && L_.back().gw * L_.back().gh > 1) L_.push_back(coarsen(L_.back()));
        for (Level& l : L_) {
            l.inv.resize(l.n);
            for (std::size_t k = 0; k < l.n; ++k) l.inv[k] = 1.0 / l.diag[k];
            if (&l == &L_[0]) continue;  // (level 0's r and z are the caller's: precondition_lanes)
            l.r.assign((l.n + 1) * P, 0.0);
            l.z.assign((l.n + 1) * P, 0.0);
        }
        factor(L_.back());
        order_ = poisson_wavefront(s);
    }

    std::size_t levels() const noexcept { return L_.size(); }
    /// False when the system is singular (a piece of the mask with no pixel outside it next to
    /// it): the V-cycle is then no preconditioner, and poisson_mgcg_lanes uses SSOR instead.
    bool positive() const noexcept { return positive_; }

    /// z = M^-1 r for the K lanes (both (n + 1) * K values, lane c of unknown k at k * K + c;
    /// slot n of z left 0).
    void precondition(const std::vector<double>& r, std::vector<double>& z) {
        std::vector<double> rp((L_[0].n + 1) * P, 0.0), zp(rp.size(), 0.0);
        for (std::size_t k = 0; k < L_[0].n; ++k)
            for (std::size_t c = 0; c < K; ++c) rp[k * P + c] = r[k * K + c];
        precondition_lanes(rp, zp);
        for (std::size_t k = 0; k < L_[0].n; ++k)
            for (std::size_t c = 0; c < K; ++c) z[k * K + c] = zp[k * P + c];
    }

    /// precondition() on vectors of stride P (poisson_stride<K>(): lane c of unknown k at
    /// k * P + c), as PoissonLanes holds them: (n + 1) * P values each, slot n of z 0. They are
    /// level 0's own for the cycle (swapped in and out, not copied).
    void precondition_lanes(std::vector<double>& r, std::vector<double>& z) {
        L_[0].r.swap(r);
        L_[0].z.swap(z);
        vcycle(0);
        L_[0].r.swap(r);
        L_[0].z.swap(z);
    }

private:
    struct Level {
        std::size_t n = 0;
        int gw = 0, gh = 0;                // the grid of this level
        std::vector<std::int32_t> nbr;     // 4 per unknown (left, right, up, down), n = none
        std::vector<double> w;             // 4 per unknown: the off-diagonal's magnitude
        std::vector<double> diag, inv;     // the diagonal and its inverse
        std::vector<std::int32_t> xy;      // 2 per unknown: its grid cell
        std::vector<std::int32_t> parent;  // per unknown: its unknown at the next level
        std::vector<double> chol;          // the coarsest level: lower Cholesky factor, n x n
        std::vector<double> r, z;          // (n + 1) * P: the V-cycle's right-hand side and result
    };
    std::vector<Level> L_;
    std::vector<std::int32_t> order_;  // level 0's sweep order (poisson_wavefront)
    bool positive_ = true;             // the coarsest level's Cholesky factor exists

    /// The next level of f (and f.parent).
    static Level coarsen(Level& f) {
        Level c;
        c.gw = (f.gw + 1) / 2;
        c.gh = (f.gh + 1) / 2;
        const std::size_t cw = static_cast<std::size_t>(c.gw);
        std::vector<std::int32_t> grid(cw * static_cast<std::size_t>(c.gh), -1);
        const auto cell = [&](std::size_t k) {
            return static_cast<std::size_t>(f.xy[2 * k + 1] / 2) * cw + static_cast<std::size_t>(f.xy[2 * k] / 2);
        };
        for (std::size_t k = 0; k < f.n; ++k) grid[cell(k)] = 0;
        for (int y = 0; y < c.gh; ++y)  // the coarse unknowns in raster order
            for (int x = 0; x < c.gw; ++x) {
                std::int32_t& g = grid[static_cast<std::size_t>(y) * cw + static_cast<std::size_t>(x)];
                if (g != 0) continue;
                g = static_cast<std::int32_t>(c.n++);
                c.xy.push_back(x);
                c.xy.push_back(y);
            }
        c.nbr.assign(4 * c.n, static_cast<std::int32_t>(c.n));
        c.w.assign(4 * c.n, 0.0);
        c.diag.assign(c.n, 0.0);
        f.parent.resize(f.n);
        for (std::size_t k = 0; k < f.n; ++k) f.parent[k] = grid[cell(k)];
        for (std::size_t k = 0; k < f.n; ++k) {
            const std::size_t I = static_cast<std::size_t>(f.parent[k]);
            c.diag[I] += f.diag[k];
            for (std::size_t j = 0; j < 4; ++j) {
                const std::size_t u = static_cast<std::size_t>(f.nbr[4 * k + j]);
                if (u >= f.n) continue;
                const std::size_t J = static_cast<std::size_t>(f.parent[u]);
                if (J == I) {
                    c.diag[I] -= f.w[4 * k + j];
                    continue;
                }
                const int dx = c.xy[2 * J] - c.xy[2 * I], dy = c.xy[2 * J + 1] - c.xy[2 * I + 1];
                const std::size_t d = dx < 0 ? 0 : dx > 0 ? 1 : dy < 0 ? 2 : 3;
                c.nbr[4 * I + d] = static_cast<std::int32_t>(J);
                c.w[4 * I + d] += f.w[4 * k + j];
            }
        }
        return c;
    }

    /// The dense Cholesky factor of the coarsest level's matrix (positive_ false if it has none).
    void factor(Level& c) {
        const std::size_t n = c.n;
        c.chol.assign(n * n, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            c.chol[k * n + k] = c.diag[k];
            for (std::size_t j = 0; j < 4; ++j) {
                const std::size_t u = static_cast<std::size_t>(c.nbr[4 * k + j]);
                if (u < n) c.chol[k * n + u] -= c.w[4 * k + j];
            }
        }
        for (std::size_t j = 0; j < n; ++j) {
            double d = c.chol[j * n + j];
            for (std::size_t k = 0; k < j; ++k) d -= c.chol[j * n + k] * c.chol[j * n + k];
            if (!(d > 1e-9 * c.diag[j])) {  // singular (a piece with no fixed neighbour): not positive definite
                positive_ = false;
                d = 1.0;
            }
            d = std::sqrt(d);
            c.chol[j * n + j] = d;
            for (std::size_t i = j + 1; i < n; ++i) {
                double v = c.chol[i * n + j];
                for (std::size_t k = 0; k < j; ++k) v -= c.chol[i * n + k] * c.chol[j * n + k];
                c.chol[i * n + j] = v / d;
            }
        }
    }

    /// One Gauss-Seidel sweep of level l on l.z for l.r, forward (raster order, from l.z = 0;
    /// level 0's z is not cleared, as its forward sweep reads no value it has not made) or
    /// backward. Level 0 (unit weights) runs in poisson_wavefront's order, which gives raster
    /// order's values (left and upper neighbours first, and the reverse for the backward sweep)
    /// with independent chains side by side.
    void sweep(Level& l, bool forward) const {
        const bool fine = &l == &L_[0];
        double* Z = l.z.data();
        const double* R = l.r.data();
        for (std::size_t t = 0; t < l.n; ++t) {
            const std::size_t m = forward ? t : l.n - 1 - t;
            const std::size_t k = fine ? static_cast<std::size_t>(order_[m]) : m;
            const std::int32_t* nb = l.nbr.data() + 4 * k;
            const double *z0 = Z + static_cast<std::size_t>(nb[0]) * P, *z1 = Z + static_cast<std::size_t>(nb[1]) * P;
            const double *z2 = Z + static_cast<std::size_t>(nb[2]) * P, *z3 = Z + static_cast<std::size_t>(nb[3]) * P;
            const poisson_v2 inv = pv_all(l.inv[k]);
            double* zk = Z + k * P;
            const double* rk = R + k * P;
            if (fine && forward) {  // the right and lower neighbours count as 0 (not read: the same sums)
                for (std::size_t o = 0; o < P; o += 2)
                    pv_store(zk + o, (pv_load(rk + o) + (pv_load(z0 + o) + pv_load(z2 + o))) * inv);
                continue;
            }
            if (fine) {
                for (std::size_t o = 0; o < P; o += 2)
                    pv_store(zk + o, (pv_load(rk + o) +
                                      ((pv_load(z0 + o) + pv_load(z1 + o)) + (pv_load(z2 + o) + pv_load(z3 + o)))) *
                                         inv);
                continue;
            }
            const double* w = l.w.data() + 4 * k;
            const poisson_v2 w0 = pv_all(w[0]), w1 = pv_all(w[1]), w2 = pv_all(w[2]), w3 = pv_all(w[3]);
            for (std::size_t o = 0; o < P; o += 2)
                pv_store(zk + o, (pv_load(rk + o) + ((w0 * pv_load(z0 + o) + w1 * pv_load(z1 + o)) +
                                                     (w2 * pv_load(z2 + o) + w3 * pv_load(z3 + o)))) *
                                     inv);
        }
    }

    /// c.r += the residual r - A z of level l, summed over each coarse unknown's fine ones. Unit:
    /// level 0, whose weights are 1 (or 0 towards slot n, whose z is 0): the same values
    /// without the weights' loads and products.
    template <bool Unit>
    static void restrict_residual(const Level& l, Level& c) {
        const double *Z = l.z.data(), *R = l.r.data();
        for (std::size_t k = 0; k < l.n; ++k) {
            const std::int32_t* nb = l.nbr.data() + 4 * k;
            const double *z0 = Z + static_cast<std::size_t>(nb[0]) * P, *z1 = Z + static_cast<std::size_t>(nb[1]) * P;
            const double *z2 = Z + static_cast<std::size_t>(nb[2]) * P, *z3 = Z + static_cast<std::size_t>(nb[3]) * P;
            const double* w = l.w.data() + 4 * k;
            const poisson_v2 w0 = pv_all(w[0]), w1 = pv_all(w[1]), w2 = pv_all(w[2]), w3 = pv_all(w[3]);
            const poisson_v2 dk = pv_all(l.diag[k]);
            double* cr = c.r.data() + static_cast<std::size_t>(l.parent[k]) * P;
            for (std::size_t o = 0; o < P; o += 2) {
                const poisson_v2 nsum = Unit ? (pv_load(z0 + o) + pv_load(z1 + o)) + (pv_load(z2 + o) + pv_load(z3 + o))
                                             : (w0 * pv_load(z0 + o) + w1 * pv_load(z1 + o)) +
                                                   (w2 * pv_load(z2 + o) + w3 * pv_load(z3 + o));
                pv_store(cr + o, pv_load(cr + o) + (pv_load(R + k * P + o) - (dk * pv_load(Z + k * P + o) - nsum)));
            }
        }
    }

    /// The V-cycle of level li on its r, into its z.
    void vcycle(std::size_t li) {
        Level& l = L_[li];
        const std::size_t n = l.n;
        if (li + 1 == L_.size()) {  // exact: L L^T z = r
            const double* C = l.chol.data();
            for (std::size_t c = 0; c < P; ++c) {
                for (std::size_t i = 0; i < n; ++i) {
                    double v = l.r[i * P + c];
                    for (std::size_t k = 0; k < i; ++k) v -= C[i * n + k] * l.z[k * P + c];
                    l.z[i * P + c] = v / C[i * n + i];
                }
                for (std::size_t i = n; i-- > 0;) {
                    double v = l.z[i * P + c];
                    for (std::size_t k = i + 1; k < n; ++k) v -= C[k * n + i] * l.z[k * P + c];
                    l.z[i * P + c] = v / C[i * n + i];
                }
            }
            return;
        }
        // (level 0's forward sweep reads only values it has made: its z need not be cleared)
        if (li > 0) std::fill(l.z.begin(), l.z.end(), 0.0);
        sweep(l, true);
        Level& c = L_[li + 1];
        std::fill(c.r.begin(), c.r.end(), 0.0);
        if (li == 0)
            restrict_residual<true>(l, c);
        else
            restrict_residual<false>(l, c);
        vcycle(li + 1);
        const poisson_v2 over = pv_all(kOver);
        for (std::size_t k = 0; k < n; ++k) {  // the coarse correction, prolonged and scaled
            const double* cz = c.z.data() + static_cast<std::size_t>(l.parent[k]) * P;
            double* zk = l.z.data() + k * P;
            for (std::size_t o = 0; o < P; o += 2) pv_store(zk + o, pv_load(zk + o) + over * pv_load(cz + o));
        }
        sweep(l, false);
    }
};

/// poisson_pcg on K systems A x_c = b_c at once, the lanes interleaved: each lane runs
/// poisson_pcg's arithmetic in poisson_pcg's order (its sums, its stopping rules), so its x and
/// stats are the bits poisson_pcg gives it alone. The lanes share the index loads of every
/// sweep, the sweeps run in poisson_wavefront's order, and the independent chains of both fill
/// each other's latency (in raster order a sweep is one chain of dependent loads and
/// multiplies). Every loop runs over all P lanes without a branch (a compiler vectorises it):
/// a lane that has stopped gets the step 0 and its x is taken out when it stops. Every b_c
/// holds s.diag.size() values; every x_c holds them and the start value.
template <std::size_t K>
class PoissonLanes {
public:
    static constexpr std::size_t P = poisson_stride<K>();

    /// mg: the multigrid preconditioner instead of SSOR (nullptr: SSOR of relaxation omega).
    PoissonLanes(const PoissonSystem& s, double omega, PoissonMultigrid<K>* mg = nullptr)
        : s_(s), n_(s.diag.size()), omega_(omega), f_(omega * (2.0 - omega)), mg_(mg) {
        if (!mg_) order_ = poisson_wavefront(s);
        // lane c of unknown k at k * P + c; slot n stays 0
        const std::size_t nk = (n_ + 1) * P;
        for (std::vector<double>* v : {&r_, &z_, &p_, &ap_, &X_}) v->assign(nk, 0.0);
    }

    std::array<PoissonStats, K> run(const std::array<const std::vector<double>*, K>& b,
                                    const std::array<std::vector<double>*, K>& x, int max_iterations,
                                    double tolerance) {
        tol_ = tolerance;
        x_ = x;
        for (std::size_t c = 0; c < K; ++c)
            for (std::size_t i = 0; i < n_; ++i) {
                r_[i * P + c] = (*b[c])[i];  // (b, until start() makes r = b - A x of it)
                X_[i * P + c] = (*x[c])[i];
            }
        start();
        for (int it = 1; it <= max_iterations && any(); ++it)
            if (!step(it)) break;
        for (std::size_t c = 0; c < K; ++c)  // the lanes that ran out of iterations
            if (on_[c]) finish(c);
        return st_;
    }

private:
    const PoissonSystem& s_;
    std::size_t n_;
    double omega_, f_, tol_ = 0;
    PoissonMultigrid<K>* mg_;
    std::vector<std::int32_t> order_;
    std::vector<double> r_, z_, p_, ap_, X_;
    std::array<std::vector<double>*, K> x_{};
    std::array<double, P> bn_{}, rn_{}, rz_{}, d_{};
    std::array<bool, P> on_{};
    std::array<PoissonStats, K> st_{};

    bool any() const { return std::find(on_.begin(), on_.end(), true) != on_.end(); }

    /// Lane c stops: its x and residual are taken out (a lane with b = 0 is 0).
    void finish(std::size_t c) {
        on_[c] = false;
        if (c >= K || !(bn_[c] > 0)) return;
        for (std::size_t i = 0; i < n_; ++i) (*x_[c])[i] = X_[i * P + c];
        st_[c].residual = rn_[c] / bn_[c];
    }

    /// poisson_pcg up to its loop: |b|, r = b - A x (r holds b), the lanes already done, z, p
    /// and r.z.
    void start() {
        std::array<poisson_v2, P / 2> acc{};
        for (std::size_t k = 0; k < n_ * P; k += P)
            for (std::size_t o = 0; o < P; o += 2) acc[o / 2] += pv_load(&r_[k + o]) * pv_load(&r_[k + o]);
        lanes_of(acc);
        for (std::size_t c = 0; c < P; ++c) {
            bn_[c] = std::sqrt(d_[c]);
            on_[c] = c < K && bn_[c] > 0;
            if (c < K && !on_[c]) {
                std::fill(x_[c]->begin(), x_[c]->end(), 0.0);
                st_[c].converged = true;
            }
        }
        apply(X_, ap_);
        acc = {};
        for (std::size_t k = 0; k < n_ * P; k += P)
            for (std::size_t o = 0; o < P; o += 2) {
                const poisson_v2 r = pv_load(&r_[k + o]) - pv_load(&ap_[k + o]);
                pv_store(&r_[k + o], r);
                acc[o / 2] += r * r;
            }
        lanes_of(acc);
        stop_converged();
        ssor();
        rz_ = d_;
        std::copy(z_.begin(), z_.begin() + static_cast<std::ptrdiff_t>(n_ * P), p_.begin());
    }

    /// d = the lanes of the accumulators.
    void lanes_of(const std::array<poisson_v2, P / 2>& acc) {
        for (std::size_t o = 0; o < P; o += 2) pv_store(d_.data() + o, acc[o / 2]);
    }

    /// Iteration `it` of poisson_pcg's loop for the lanes still on; false once none is.
    bool step(int it) {
        std::array<double, P> a{}, beta{};  // 0 for the lanes that are off (their x was taken out)
        apply(p_, ap_);
        for (std::size_t c = 0; c < K; ++c) {
            if (!on_[c]) continue;
            if (!(d_[c] > 0)) {  // exact solution reached (p = 0)
                finish(c);
                continue;
            }
            a[c] = rz_[c] / d_[c];
            st_[c].iterations = it;
        }
        std::array<poisson_v2, P / 2> acc{};
        for (std::size_t k = 0; k < n_ * P; k += P)
            for (std::size_t o = 0; o < P; o += 2) {
                const poisson_v2 ao = pv_load(a.data() + o);
                pv_store(&X_[k + o], pv_load(&X_[k + o]) + ao * pv_load(&p_[k + o]));
                const poisson_v2 r = pv_load(&r_[k + o]) - ao * pv_load(&ap_[k + o]);
                pv_store(&r_[k + o], r);
                acc[o / 2] += r * r;
            }
        lanes_of(acc);
        stop_converged();
        if (!any()) return false;
        ssor();
        for (std::size_t c = 0; c < K; ++c) {
            if (!on_[c]) continue;
            beta[c] = d_[c] / rz_[c];
            rz_[c] = d_[c];
        }
        for (std::size_t k = 0; k < n_ * P; k += P)
            for (std::size_t o = 0; o < P; o += 2)
                pv_store(&p_[k + o], pv_load(&z_[k + o]) + pv_load(beta.data() + o) * pv_load(&p_[k + o]));
        return true;
    }

    /// rn = sqrt(d) for the lanes on; those within the tolerance are done.
    void stop_converged() {
        for (std::size_t c = 0; c < K; ++c) {
            if (!on_[c]) continue;
            rn_[c] = std::sqrt(d_[c]);
            if (rn_[c] <= tol_ * bn_[c]) {
                st_[c].converged = true;
                finish(c);
            }
        }
    }

    /// y = A u as poisson_apply, and d = the lanes' dot(u, y).
    void apply(const std::vector<double>& u, std::vector<double>& y) {
        std::array<poisson_v2, P / 2> acc{};
        const std::int32_t* nb = s_.nbr.data();
        const double* U = u.data();
        for (std::size_t k = 0; k < n_; ++k, nb += 4) {
            const double *u0 = U + static_cast<std::size_t>(nb[0]) * P, *u1 = U + static_cast<std::size_t>(nb[1]) * P;
            const double *u2 = U + static_cast<std::size_t>(nb[2]) * P, *u3 = U + static_cast<std::size_t>(nb[3]) * P;
            const poisson_v2 dk = pv_all(s_.diag[k]);
            for (std::size_t o = 0; o < P; o += 2) {
                const poisson_v2 uk = pv_load(U + k * P + o);
                const poisson_v2 v =
                    dk * uk - ((pv_load(u0 + o) + pv_load(u1 + o)) + (pv_load(u2 + o) + pv_load(u3 + o)));
                pv_store(&y[k * P + o], v);
                acc[o / 2] += uk * v;
            }
        }
        lanes_of(acc);
    }

    /// z = M^-1 r as poisson_ssor (the same values, in wavefront order) or by the multigrid
    /// V-cycle, and d = dot(r, z).
    void ssor() {
        double* Z = z_.data();
        if (mg_) {
            mg_->precondition_lanes(r_, z_);
        } else {
            const poisson_v2 om = pv_all(omega_), f = pv_all(f_);
            for (const std::int32_t o : order_) {
                const std::size_t k = static_cast<std::size_t>(o);
                const std::int32_t* nb = s_.nbr.data() + 4 * k;
                const double *z0 = Z + static_cast<std::size_t>(nb[0]) * P,
                             *z2 = Z + static_cast<std::size_t>(nb[2]) * P;
                const poisson_v2 inv = pv_all(s_.inv_diag[k]);
                for (std::size_t h = 0; h < P; h += 2)
                    pv_store(Z + k * P + h, (pv_load(&r_[k * P + h]) + om * (pv_load(z0 + h) + pv_load(z2 + h))) * inv);
            }
            for (std::size_t m = n_; m-- > 0;) {
                const std::size_t k = static_cast<std::size_t>(order_[m]);
                const std::int32_t* nb = s_.nbr.data() + 4 * k;
                const double *z1 = Z + static_cast<std::size_t>(nb[1]) * P,
                             *z3 = Z + static_cast<std::size_t>(nb[3]) * P;
                const poisson_v2 inv = pv_all(s_.inv_diag[k]);
                for (std::size_t h = 0; h < P; h += 2)
                    pv_store(Z + k * P + h, pv_load(Z + k * P + h) + om * (pv_load(z1 + h) + pv_load(z3 + h)) * inv);
            }
            for (std::size_t k = 0; k < n_ * P; k += 2) pv_store(Z + k, pv_load(Z + k) * f);
        }
        std::array<poisson_v2, P / 2> acc{};
        for (std::size_t k = 0; k < n_ * P; k += P)
            for (std::size_t o = 0; o < P; o += 2) acc[o / 2] += pv_load(&r_[k + o]) * pv_load(Z + k + o);
        lanes_of(acc);
    }
};

/// The stats of K lanes of a system without unknowns: every lane converged at once.
template <std::size_t K>
inline std::array<PoissonStats, K> poisson_nothing() {
    std::array<PoissonStats, K> st{};
    for (PoissonStats& t : st) t.converged = true;
    return st;
}

template <std::size_t K>
inline std::array<PoissonStats, K> poisson_pcg_lanes(const PoissonSystem& s,
                                                     const std::array<const std::vector<double>*, K>& b,
                                                     const std::array<std::vector<double>*, K>& x, int max_iterations,
                                                     double tolerance, double omega = 1.9) {
    if (s.diag.empty()) return poisson_nothing<K>();
    // (each sum of poisson_pcg's is taken in its order, k = 0, 1, ..., in the pass that makes its
    // terms where it can: the same bits, fewer passes over memory)
    PoissonLanes<K> lanes(s, omega);
    return lanes.run(b, x, max_iterations, tolerance);
}

/// poisson_pcg_lanes with the multigrid V-cycle as the preconditioner (PoissonSolver::multigrid):
/// the same conjugate gradient and stopping rule, about a tenth of the iterations.
template <std::size_t K>
inline std::array<PoissonStats, K> poisson_mgcg_lanes(const PoissonSystem& s,
                                                      const std::array<const std::vector<double>*, K>& b,
                                                      const std::array<std::vector<double>*, K>& x, int max_iterations,
                                                      double tolerance) {
    if (s.diag.empty()) return poisson_nothing<K>();
    PoissonMultigrid<K> mg(s);
    if (!mg.positive()) return poisson_pcg_lanes<K>(s, b, x, max_iterations, tolerance);
    PoissonLanes<K> lanes(s, 1.0, &mg);
    return lanes.run(b, x, max_iterations, tolerance);
}

/// The solver's lanes: poisson_pcg_lanes (SSOR) or poisson_mgcg_lanes (multigrid).
template <std::size_t K>
inline std::array<PoissonStats, K> poisson_solve_lanes(PoissonSolver solver, const PoissonSystem& s,
                                                       const std::array<const std::vector<double>*, K>& b,
                                                       const std::array<std::vector<double>*, K>& x, int max_iterations,
                                                       double tolerance) {
    return solver == PoissonSolver::multigrid ? poisson_mgcg_lanes<K>(s, b, x, max_iterations, tolerance)
                                              : poisson_pcg_lanes<K>(s, b, x, max_iterations, tolerance);
}

/// The right-hand side b and the start x of poisson_solve (below) for one channel, the guide
/// and the boundary read through guide(x, y) and boundary(x, y) at pixel (x, y).
template <class Guide, class Boundary>
inline void poisson_rhs_xy(const PoissonSystem& s, const Guide& guide, const Boundary& boundary, std::vector<double>& b,
                           std::vector<double>& x) {
    const std::size_t n = s.pixel.size();
    b.assign(n, 0.0);
    x.assign(n, 0.0);
    double offset = 0;
    std::size_t pairs = 0;
    const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
    int py = 0;
    for (std::size_t k = 0; k < n; ++k) {
        while (s.pixel[k] >= (py + 1) * s.width) ++py;  // (raster order: the rows come in order)
        const int px = s.pixel[k] - py * s.width;
        const double gp = guide(px, py);
        x[k] = gp;
        double v = 0;
        for (std::size_t j = 0; j < 4; ++j) {
            const std::int32_t u = s.nbr[4 * k + j], q = s.fixed[4 * k + j];
            const int qx = px + dx[j], qy = py + dy[j];  // the neighbour: unknown u, or the fixed pixel q
            if (static_cast<std::size_t>(u) < n) v += gp - guide(qx, qy);
            if (q >= 0) {
                const double bq = boundary(qx, qy);
                v += bq;
                offset += bq - gp;
                ++pairs;
            }
        }
        b[k] = v;
    }
    // start: the guide shifted by its mean offset to the boundary
    if (pairs) offset /= static_cast<double>(pairs);
    for (std::size_t k = 0; k < n; ++k) x[k] += offset;
}

/// poisson_rhs_xy with the guide and the boundary read through guide(p) and boundary(p) for
/// pixel index p = y*width+x.
template <class Guide, class Boundary>
inline void poisson_rhs_by(const PoissonSystem& s, const Guide& guide, const Boundary& boundary, std::vector<double>& b,
                           std::vector<double>& x) {
    const int W = s.width;
    poisson_rhs_xy(
        s, [&](int px, int py) { return guide(static_cast<std::int32_t>(py * W + px)); },
        [&](int px, int py) { return boundary(static_cast<std::int32_t>(py * W + px)); }, b, x);
}

/// poisson_rhs_by on full-image planes (width*height values, row-major).
inline void poisson_rhs(const PoissonSystem& s, const std::vector<double>& guide, const std::vector<double>& boundary,
                        std::vector<double>& b, std::vector<double>& x) {
    poisson_rhs_by(
        s, [&](std::int32_t p) { return guide[static_cast<std::size_t>(p)]; },
        [&](std::int32_t p) { return boundary[static_cast<std::size_t>(p)]; }, b, x);
}

/// One channel of poisson_clone: guide and boundary are full-image planes (width*height values,
/// row-major); returns the solution on the unknowns (order of s.pixel).
inline PoissonStats poisson_solve(const PoissonSystem& s, const std::vector<double>& guide,
                                  const std::vector<double>& boundary, std::vector<double>& x, int max_iterations,
                                  double tolerance, double omega = 1.9) {
    std::vector<double> b;
    poisson_rhs(s, guide, boundary, b, x);
    return poisson_pcg(s, b, x, max_iterations, tolerance, omega);
}

/// The minimum-error boundary cut of image quilting: over a band of `len` lines of `band` cells
/// (cost[i*band + j] >= 0 for line i, offset j), the path seam[0..len) with |seam[i+1] - seam[i]|
/// <= 1 that minimises sum_i cost[i*band + seam[i]] (dynamic programming; ties go to the smaller
/// offset at the last line, then to the straight continuation, then to the smaller offset).
/// Returns the path's cost. `cum` is scratch.
inline float boundary_cut(const std::vector<float>& cost, int len, int band, std::vector<float>& cum,
                          std::vector<int>& seam) {
    const std::size_t ub = static_cast<std::size_t>(band);
    cum.assign(static_cast<std::size_t>(len) * ub, 0.0f);
    for (int i = 0; i < len; ++i)
        for (int j = 0; j < band; ++j) {
            float m = 0;
            if (i > 0) {
                const float* pr = cum.data() + static_cast<std::size_t>(i - 1) * ub;
                m = pr[j];
                if (j > 0) m = std::min(m, pr[j - 1]);
                if (j + 1 < band) m = std::min(m, pr[j + 1]);
            }
            const std::size_t k = static_cast<std::size_t>(i) * ub + static_cast<std::size_t>(j);
            cum[k] = cost[k] + m;
        }
    seam.assign(static_cast<std::size_t>(len), 0);
    int j = 0;
    const float* last = cum.data() + static_cast<std::size_t>(len - 1) * ub;
    for (int k = 1; k < band; ++k)
        if (last[k] < last[j]) j = k;
    const float total = last[j];
    seam[static_cast<std::size_t>(len - 1)] = j;
    for (int i = len - 2; i >= 0; --i) {
        const float* pr = cum.data() + static_cast<std::size_t>(i) * ub;
        int bj = j;
        if (j > 0 && pr[j - 1] < pr[bj]) bj = j - 1;
        if (j + 1 < band && pr[j + 1] < pr[bj]) bj = j + 1;
        j = bj;
        seam[static_cast<std::size_t>(i)] = j;
    }
    return total;
}

}  // namespace detail

namespace detail {

/// The argument checks of alpha_blend() (returned, never raised).
inline Status check_alpha_blend_args(const ConstImageView<std::uint8_t>& background,
                                     const ConstImageView<std::uint8_t>& figure,
                                     const ConstImageView<std::uint8_t>& mask, double alpha, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_baseline_inputs(background, figure, mask, ctx.limits));
    CAMO_DETAIL_CHECK(check_range("alpha", alpha, 0.0, 1.0));
    return Status();
}

/// The engine of alpha_blend(): its argument checks, then the blend (never raises).
inline Expected<Image<std::uint8_t>> alpha_blend_impl(const ConstImageView<std::uint8_t>& background,
                                                      const ConstImageView<std::uint8_t>& figure,
                                                      const ConstImageView<std::uint8_t>& mask, double alpha,
                                                      const Context& ctx) {
    CAMO_DETAIL_CHECK(check_alpha_blend_args(background, figure, mask, alpha, ctx));
    Image<std::uint8_t> out = rgb_copy(background);
    const float a = static_cast<float>(alpha);
    for (int y = 0; y < background.height(); ++y)
        for (int x = 0; x < background.width(); ++x) {
            if (!mask.at(x, y)) continue;
            for (int c = 0; c < 3; ++c)
                out.at(x, y, c) = to_u8((1.0f - a) * static_cast<float>(background.at(x, y, c)) +
                                        a * static_cast<float>(figure.at(x, y, c)));
        }
    return out;
}

/// The argument checks of poisson_clone() (returned, never raised).
inline Status check_poisson_clone_args(const ConstImageView<std::uint8_t>& background,
                                       const ConstImageView<std::uint8_t>& figure,
                                       const ConstImageView<std::uint8_t>& mask, const PoissonOptions& options,
                                       const Context& ctx) {
    CAMO_DETAIL_CHECK(check_baseline_inputs(background, figure, mask, ctx.limits));
    CAMO_DETAIL_CHECK(check_not_full(mask));
    CAMO_DETAIL_CHECK(check(options, "options"));
    return Status();
}

/// poisson_clone() on arguments checked by check_poisson_clone_args.
inline Expected<Image<std::uint8_t>> poisson_clone_run(const ConstImageView<std::uint8_t>& background,
                                                       const ConstImageView<std::uint8_t>& figure,
                                                       const ConstImageView<std::uint8_t>& mask,
                                                       const PoissonOptions& options) {
    const int W = background.width();
    const PoissonSystem sys = poisson_system(mask);
    Image<std::uint8_t> out = rgb_copy(background);
    std::array<std::vector<double>, 3> b, x;
    for (int c = 0; c < 3; ++c)  // (the bytes' values as poisson_rhs would read them from planes)
        poisson_rhs_xy(
            sys, [&](int px, int py) { return double(figure.at(px, py, c)); },
            [&](int px, int py) { return double(background.at(px, py, c)); }, b[std::size_t(c)], x[std::size_t(c)]);
    // the three channels solved together (each lane the bits of its own poisson_solve)
    const std::array<PoissonStats, 3> st = poisson_solve_lanes<3>(
        options.solver, sys, {&b[0], &b[1], &b[2]}, {&x[0], &x[1], &x[2]}, options.max_iterations, options.tolerance);
    for (int c = 0; c < 3; ++c) {
        const PoissonStats& t = st[std::size_t(c)];
        if (!t.converged && !(t.residual <= options.tolerance))
            return error(Errc::limit_exceeded, "options.max_iterations = ", options.max_iterations,
                         " conjugate-gradient iterations did not reach options.tolerance = ", num(options.tolerance),
                         " (relative residual ", num(t.residual), " on channel ", c,
                         "): raise options.max_iterations or options.tolerance");
    }
    for (std::size_t k = 0; k < sys.pixel.size(); ++k) {
        const int p = sys.pixel[k];
        std::uint8_t* o = out.px(p % W, p / W);
        for (std::size_t c = 0; c < 3; ++c) o[c] = to_u8(static_cast<float>(x[c][k]));
    }
    return out;
}

/// The argument checks of texture_transfer() (returned, never raised): the images, the options
/// and a background of at least patch x patch.
inline Status check_texture_transfer_args(const ConstImageView<std::uint8_t>& background,
                                          const ConstImageView<std::uint8_t>& figure,
                                          const ConstImageView<std::uint8_t>& mask, const TextureTransferOptions& o,
                                          const Context& ctx) {
    CAMO_DETAIL_CHECK(check_baseline_inputs(background, figure, mask, ctx.limits));
    CAMO_DETAIL_CHECK(check_not_full(mask));
    CAMO_DETAIL_CHECK(check(o, "options"));
    const int W = background.width(), H = background.height(), P = o.patch;
    if (P > W || P > H)
        return error(Errc::invalid_argument, "options.patch = ", P, " is not allowed: the ", W, "x", H,
                     " background has no window of that size");
    return Status();
}

/// The state of one texture_transfer() run (image quilting; see the header comment), its steps
/// in the order run() calls them. Arguments checked by check_texture_transfer_args.
struct TextureTransferEngine {
    const ConstImageView<std::uint8_t>& background;
    const ConstImageView<std::uint8_t>& figure;
    const ConstImageView<std::uint8_t>& mask;
    const TextureTransferOptions& o;
    const Context& ctx;
    const int W, H, P;
    const std::size_t UW;
    std::vector<std::int32_t> mi;    // mask integral image, (W + 1) x (H + 1)
    std::vector<std::int32_t> cand;  // top-left corners y*W+x of the candidate source windows
    Image<float> bglab;              // background Lab
    std::vector<float> bgL;          // background L*
    Rect bb;                         // the figure's box
    std::size_t BW = 0, BN = 0;
    std::vector<float> tgt, canvas;  // over bb: target L*, canvas Lab
    std::vector<std::uint8_t> filled;
    std::vector<std::int32_t> prov;
    // per block
    std::vector<int> fdx, fdy;  // filled pixels of the block (offsets)
    std::vector<float> fval;    // their canvas Lab
    std::vector<std::pair<float, std::int32_t>> near;
    std::vector<float> err, cost, cum;
    std::vector<int> vseam, hseam;

    TextureTransferEngine(const ConstImageView<std::uint8_t>& background_, const ConstImageView<std::uint8_t>& figure_,
                          const ConstImageView<std::uint8_t>& mask_, const TextureTransferOptions& o_,
                          const Context& ctx_)
        : background(background_), figure(figure_), mask(mask_), o(o_), ctx(ctx_), W(background_.width()),
          H(background_.height()), P(o_.patch), UW(static_cast<std::size_t>(background_.width())) {}

    std::int32_t& mref(int x, int y) {
        return mi[static_cast<std::size_t>(y) * (UW + 1) + static_cast<std::size_t>(x)];
    }
    std::int32_t mask_sum(int x, int y, int w, int h) {
        return mref(x + w, y + h) - mref(x, y + h) - mref(x + w, y) + mref(x, y);
    }

    Expected<Image<std::uint8_t>> run(Image<std::int32_t>* provenance) {
        build_mask_integral();
        CAMO_DETAIL_CHECK(choose_candidates());
        CAMO_DETAIL_CHECK(build_planes());
        CAMO_DETAIL_CHECK(fill_blocks());
        return compose(provenance);
    }

    /// 1. Mask integral image: source windows must not touch the mask.
    void build_mask_integral() {
        mi.assign((UW + 1) * (static_cast<std::size_t>(H) + 1), 0);
        for (int y = 0; y < H; ++y) {
            std::int32_t row = 0;
            for (int x = 0; x < W; ++x) {
                row += mask.at(x, y) ? 1 : 0;
                mref(x + 1, y + 1) = mref(x + 1, y) + row;
            }
        }
    }

    /// 2. The candidate windows: those outside the mask whose corner lies on the smallest
    /// stride grid that leaves at most max_candidates of them.
    Status choose_candidates() {
        std::vector<std::int32_t> valid;  // top-left corners y*W+x of windows outside the mask
        for (int y = 0; y + P <= H; ++y)
            for (int x = 0; x + P <= W; ++x)
                if (mask_sum(x, y, P, P) == 0) valid.push_back(y * W + x);
        if (valid.empty())
            return error(Errc::empty_input, "no ", P, "x", P,
                         " window of the background lies outside the mask: there is no texture to "
                         "transfer (use a smaller options.patch or a smaller figure)");
        for (int stride = 1;; ++stride) {
            cand.clear();
            for (const std::int32_t v : valid)
                if ((v % W) % stride == 0 && (v / W) % stride == 0) cand.push_back(v);
            if (cand.size() <= static_cast<std::size_t>(o.max_candidates) || cand.size() <= 1) break;
        }
        if (cand.empty()) cand.push_back(valid.front());
        return Status();
    }

    /// 3. Planes: background Lab, background L*, target L* over the figure's box.
    Status build_planes() {
        CAMO_DETAIL_ASSIGN(bglab, detail::to_lab_impl(background, ctx));
        bgL.resize(background.pixel_count());
        for (std::size_t i = 0; i < bgL.size(); ++i) bgL[i] = bglab.data()[3 * i];
        bb = mask_bbox(mask);
        BW = static_cast<std::size_t>(bb.w);
        BN = BW * static_cast<std::size_t>(bb.h);
        Image<float> figL;
        CAMO_DETAIL_ASSIGN(figL, detail::to_luminance_impl(figure.sub(bb.x, bb.y, bb.w, bb.h), ctx));
        tgt.assign(BN, 0.0f);
        canvas.assign(3 * BN, 0.0f);
        filled.assign(BN, 0);
        prov.assign(BN, -1);
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const int gx = bb.x + x, gy = bb.y + y;
                tgt[static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x)] =
                    mask.at(gx, gy) ? figL.at(x, y)
                                    : bgL[static_cast<std::size_t>(gy) * UW + static_cast<std::size_t>(gx)];
            }
        return Status();
    }

    /// 4. The blocks in raster order, patch - overlap apart (blocks without a mask pixel are
    /// skipped): each one's source window chosen, cut along the overlaps and pasted.
    Status fill_blocks() {
        Rng rng(o.seed);
        const int step = P - o.overlap;
        for (int ty = bb.y; ty < bb.bottom(); ty += step)
            for (int tx = bb.x; tx < bb.right(); tx += step) {
                const int pw = std::min(P, bb.right() - tx), ph = std::min(P, bb.bottom() - ty);
                if (mask_sum(tx, ty, pw, ph) == 0) continue;
                const int ox = tx - bb.x, oy = ty - bb.y;  // block origin in the box
                gather_filled(ox, oy, pw, ph);
                std::int32_t chosen = 0;
                CAMO_DETAIL_CHECK(choose_source(ox, oy, pw, ph, rng, chosen));
                const int sx = chosen % W, sy = chosen / W;
                const std::size_t nf = fdx.size();
                const bool left = tx > bb.x && o.overlap > 0 && nf > 0;
                const bool top = ty > bb.y && o.overlap > 0 && nf > 0;
                boundary_cuts(pw, ph, sx, sy, left, top);
                paste(ox, oy, pw, ph, sx, sy, left, top);
            }
        return Status();
    }

    /// 4a. The already-filled pixels of the block at (ox, oy) in the box and their canvas Lab.
    void gather_filled(int ox, int oy, int pw, int ph) {
        fdx.clear();
        fdy.clear();
        fval.clear();
        for (int dy = 0; dy < ph; ++dy)
            for (int dx = 0; dx < pw; ++dx) {
                const std::size_t i = static_cast<std::size_t>(oy + dy) * BW + static_cast<std::size_t>(ox + dx);
                if (!filled[i]) continue;
                fdx.push_back(dx);
                fdy.push_back(dy);
                fval.insert(fval.end(), canvas.begin() + static_cast<std::ptrdiff_t>(3 * i),
                            canvas.begin() + static_cast<std::ptrdiff_t>(3 * i + 3));
            }
    }

    /// 4b. The error of every candidate (stopping early above (1 + tolerance) times the best so
    /// far), then one drawn uniformly among those within (1 + tolerance) of the best.
    Status choose_source(int ox, int oy, int pw, int ph, Rng& rng, std::int32_t& chosen) {
        const float wcorr = static_cast<float>(o.correspondence_weight);
        const float tol = static_cast<float>(1.0 + o.tolerance);
        const std::size_t nf = fdx.size();
        const float wc = (nf ? wcorr : 1.0f) / static_cast<float>(pw * ph);
        const float wo = nf ? (1.0f - wcorr) / static_cast<float>(nf) : 0.0f;
        float best = std::numeric_limits<float>::infinity();
        near.clear();
        for (const std::int32_t c : cand) {
            const int sx = c % W, sy = c / W;
            const float thr = tol * best;
            float e = 0;
            bool out = false;
            for (int dy = 0; dy < ph && !out; ++dy) {
                const float* s = bgL.data() + static_cast<std::size_t>(sy + dy) * UW + static_cast<std::size_t>(sx);
                const float* t = tgt.data() + static_cast<std::size_t>(oy + dy) * BW + static_cast<std::size_t>(ox);
                float r = 0;
                for (int dx = 0; dx < pw; ++dx) {
                    const float d = s[dx] - t[dx];
                    r += d * d;
                }
                e += wc * r;
                out = e > thr;
            }
            for (std::size_t k = 0; k < nf && !out; k += 16) {
                float r = 0;
                const std::size_t kend = std::min(nf, k + 16);
                for (std::size_t m = k; m < kend; ++m) {
                    const float* s = bglab.data() + 3 * (static_cast<std::size_t>(sy + fdy[m]) * UW +
                                                         static_cast<std::size_t>(sx + fdx[m]));
                    const float* v = fval.data() + 3 * m;
                    const float d0 = s[0] - v[0], d1 = s[1] - v[1], d2 = s[2] - v[2];
                    r += d0 * d0 + d1 * d1 + d2 * d2;
                }
                e += wo * r;
                out = e > thr;
            }
            if (out) continue;
            near.emplace_back(e, c);
            best = std::min(best, e);
        }
        std::size_t keep = 0;
        for (const auto& q : near)
            if (q.first <= tol * best) near[keep++] = q;
        if (keep == 0) return error(Errc::internal, "texture_transfer: no candidate kept for a block");
        chosen = near[static_cast<std::size_t>(rng.below(keep))].second;
        return Status();
    }

    /// 4c. Minimum-error boundary cuts through the overlaps (squared Lab error; unfilled = 0):
    /// vseam in the left one, hseam in the top one.
    void boundary_cuts(int pw, int ph, int sx, int sy, bool left, bool top) {
        const std::size_t nf = fdx.size();
        const std::size_t upw = static_cast<std::size_t>(pw), uph = static_cast<std::size_t>(ph);
        err.assign(upw * uph, 0.0f);
        for (std::size_t m = 0; m < nf; ++m) {
            const float* s =
                bglab.data() + 3 * (static_cast<std::size_t>(sy + fdy[m]) * UW + static_cast<std::size_t>(sx + fdx[m]));
            const float* v = fval.data() + 3 * m;
            const float d0 = s[0] - v[0], d1 = s[1] - v[1], d2 = s[2] - v[2];
            err[static_cast<std::size_t>(fdy[m]) * upw + static_cast<std::size_t>(fdx[m])] =
                d0 * d0 + d1 * d1 + d2 * d2;
        }
        if (left) {
            const int band = std::min(o.overlap, pw);
            cost.resize(uph * static_cast<std::size_t>(band));
            for (int i = 0; i < ph; ++i)
                for (int j = 0; j < band; ++j)
                    cost[static_cast<std::size_t>(i * band + j)] =
                        err[static_cast<std::size_t>(i) * upw + static_cast<std::size_t>(j)];
            boundary_cut(cost, ph, band, cum, vseam);
        }
        if (top) {
            const int band = std::min(o.overlap, ph);
            cost.resize(upw * static_cast<std::size_t>(band));
            for (int i = 0; i < pw; ++i)
                for (int j = 0; j < band; ++j)
                    cost[static_cast<std::size_t>(i * band + j)] =
                        err[static_cast<std::size_t>(j) * upw + static_cast<std::size_t>(i)];
            boundary_cut(cost, pw, band, cum, hseam);
        }
    }

    /// 4d. Copies the source window (sx, sy) onto the block's unfilled pixels and onto its
    /// filled ones beyond the cuts.
    void paste(int ox, int oy, int pw, int ph, int sx, int sy, bool left, bool top) {
        for (int dy = 0; dy < ph; ++dy)
            for (int dx = 0; dx < pw; ++dx) {
                const std::size_t i = static_cast<std::size_t>(oy + dy) * BW + static_cast<std::size_t>(ox + dx);
                const bool take = !filled[i] || ((!left || dx >= vseam[static_cast<std::size_t>(dy)]) &&
                                                 (!top || dy >= hseam[static_cast<std::size_t>(dx)]));
                if (!take) continue;
                const std::size_t src = static_cast<std::size_t>(sy + dy) * UW + static_cast<std::size_t>(sx + dx);
                for (int k = 0; k < 3; ++k)
                    canvas[3 * i + static_cast<std::size_t>(k)] = bglab.data()[3 * src + static_cast<std::size_t>(k)];
                prov[i] = static_cast<std::int32_t>(src);
                filled[i] = 1;
            }
    }

    /// 5. The composite: the background with every mask pixel copied from its source pixel;
    /// the provenance image if asked for.
    Expected<Image<std::uint8_t>> compose(Image<std::int32_t>* provenance) {
        Image<std::uint8_t> out = rgb_copy(background);
        Image<std::int32_t> pv;
        if (provenance) {
            CAMO_DETAIL_ASSIGN(pv, detail::create_image<std::int32_t>(W, H, 1, -1, ctx.limits));
        }
        for (int y = 0; y < bb.h; ++y)
            for (int x = 0; x < bb.w; ++x) {
                const int gx = bb.x + x, gy = bb.y + y;
                if (!mask.at(gx, gy)) continue;
                const std::int32_t src = prov[static_cast<std::size_t>(y) * BW + static_cast<std::size_t>(x)];
                if (src < 0)
                    return error(Errc::internal, "texture_transfer: mask pixel (", gx, ", ", gy, ") left unfilled");
                for (int c = 0; c < 3; ++c) out.at(gx, gy, c) = background.at(src % W, src / W, c);
                if (provenance) pv.at(gx, gy) = src;
            }
        if (provenance) *provenance = std::move(pv);
        return out;
    }
};

/// The engine of poisson_clone(): its argument checks, then the clone (never raises).
inline Expected<Image<std::uint8_t>> poisson_clone_impl(const ConstImageView<std::uint8_t>& background,
                                                        const ConstImageView<std::uint8_t>& figure,
                                                        const ConstImageView<std::uint8_t>& mask,
                                                        const PoissonOptions& options, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_poisson_clone_args(background, figure, mask, options, ctx));
    return poisson_clone_run(background, figure, mask, options);
}

/// The engine of texture_transfer(): its argument checks, then TextureTransferEngine (never
/// raises).
inline Expected<Image<std::uint8_t>> texture_transfer_impl(const ConstImageView<std::uint8_t>& background,
                                                           const ConstImageView<std::uint8_t>& figure,
                                                           const ConstImageView<std::uint8_t>& mask,
                                                           const TextureTransferOptions& options,
                                                           Image<std::int32_t>* provenance, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_texture_transfer_args(background, figure, mask, options, ctx));
    TextureTransferEngine e(background, figure, mask, options, ctx);
    return e.run(provenance);
}

/// The argument checks of poisson_texture(): poisson_clone()'s, then texture_transfer()'s
/// (the cloned composite passes the figure's checks whenever the figure does).
inline Status check_poisson_texture_args(const ConstImageView<std::uint8_t>& background,
                                         const ConstImageView<std::uint8_t>& figure,
                                         const ConstImageView<std::uint8_t>& mask, const PoissonOptions& poisson,
                                         const TextureTransferOptions& transfer, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_poisson_clone_args(background, figure, mask, poisson, ctx));
    CAMO_DETAIL_CHECK(check_texture_transfer_args(background, figure, mask, transfer, ctx));
    return Status();
}

/// The engine of poisson_texture(): both stages' argument checks first, then the clone and the
/// transfer (never raises).
inline Expected<Image<std::uint8_t>> poisson_texture_impl(const ConstImageView<std::uint8_t>& background,
                                                          const ConstImageView<std::uint8_t>& figure,
                                                          const ConstImageView<std::uint8_t>& mask,
                                                          const PoissonOptions& poisson,
                                                          const TextureTransferOptions& transfer,
                                                          Image<std::int32_t>* provenance, const Context& ctx) {
    CAMO_DETAIL_CHECK(check_poisson_texture_args(background, figure, mask, poisson, transfer, ctx));
    Image<std::uint8_t> cloned;
    CAMO_DETAIL_ASSIGN(cloned, poisson_clone_run(background, figure, mask, poisson));
    return texture_transfer_impl(background, cloned.cview(), mask, transfer, provenance, ctx);
}

/// The engine of run_baseline(): the chosen baseline's argument checks, then its engine.
inline Expected<Image<std::uint8_t>> run_baseline_impl(Baseline which, const ConstImageView<std::uint8_t>& background,
                                                       const ConstImageView<std::uint8_t>& figure,
                                                       const ConstImageView<std::uint8_t>& mask, std::uint64_t seed,
                                                       const Context& ctx) {
    TextureTransferOptions t;
    t.seed = seed;
    const PoissonOptions p;
    switch (which) {
        case Baseline::alpha: return alpha_blend_impl(background, figure, mask, 0.5, ctx);
        case Baseline::poisson: return poisson_clone_impl(background, figure, mask, p, ctx);
        case Baseline::texture_transfer: return texture_transfer_impl(background, figure, mask, t, nullptr, ctx);
        case Baseline::poisson_texture: return poisson_texture_impl(background, figure, mask, p, t, nullptr, ctx);
    }
    return error(Errc::invalid_argument, "baseline = ", static_cast<int>(which),
                 " is not allowed: must be a camo::Baseline value");
}

}  // namespace detail

/// Alpha blending: round((1 - alpha) background + alpha figure) inside the mask. The background's
/// size is checked against ctx.limits (as in every baseline).
inline Expected<Image<std::uint8_t>> alpha_blend(const ConstImageView<std::uint8_t>& background,
                                                 const ConstImageView<std::uint8_t>& figure,
                                                 const ConstImageView<std::uint8_t>& mask, double alpha = 0.5,
                                                 const Context& ctx = {}) {
    return detail::raise(detail::alpha_blend_impl(background, figure, mask, alpha, ctx));
}

/// Seamless cloning (Perez et al. 2003); see the header comment for the equations. A solve that
/// stops at options.max_iterations with a relative residual above options.tolerance (on any
/// channel) is Errc::limit_exceeded, naming both; the defaults converge well within the limit.
inline Expected<Image<std::uint8_t>> poisson_clone(const ConstImageView<std::uint8_t>& background,
                                                   const ConstImageView<std::uint8_t>& figure,
                                                   const ConstImageView<std::uint8_t>& mask,
                                                   const PoissonOptions& options = {}, const Context& ctx = {}) {
    return detail::raise(detail::poisson_clone_impl(background, figure, mask, options, ctx));
}

/// Image quilting texture transfer (Efros and Freeman 2001); see the header comment. If
/// `provenance` is given it receives a 1-channel image: the source pixel index y*width+x of
/// every mask pixel, -1 elsewhere.
inline Expected<Image<std::uint8_t>> texture_transfer(const ConstImageView<std::uint8_t>& background,
                                                      const ConstImageView<std::uint8_t>& figure,
                                                      const ConstImageView<std::uint8_t>& mask,
                                                      const TextureTransferOptions& options = {},
                                                      Image<std::int32_t>* provenance = nullptr,
                                                      const Context& ctx = {}) {
    return detail::raise(detail::texture_transfer_impl(background, figure, mask, options, provenance, ctx));
}

/// Poisson cloning followed by texture transfer with the cloned composite as the target.
inline Expected<Image<std::uint8_t>> poisson_texture(
    const ConstImageView<std::uint8_t>& background, const ConstImageView<std::uint8_t>& figure,
    const ConstImageView<std::uint8_t>& mask, const PoissonOptions& poisson = {},
    const TextureTransferOptions& transfer = {}, Image<std::int32_t>* provenance = nullptr, const Context& ctx = {}) {
    return detail::raise(detail::poisson_texture_impl(background, figure, mask, poisson, transfer, provenance, ctx));
}

/// One baseline with its default options (texture transfer seeded with `seed`; sizes checked
/// against ctx.limits).
inline Expected<Image<std::uint8_t>> run_baseline(Baseline which, const ConstImageView<std::uint8_t>& background,
                                                  const ConstImageView<std::uint8_t>& figure,
                                                  const ConstImageView<std::uint8_t>& mask, std::uint64_t seed = 1,
                                                  const Context& ctx = {}) {
    return detail::raise(detail::run_baseline_impl(which, background, figure, mask, seed, ctx));
}

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_BASELINES_HPP
// #include "pipeline.hpp" (amalgamated)
// camo - the whole pipeline: camo::camouflage(scene, options).
// SPDX-License-Identifier: MIT
//
// background, figures + placements
//   -> colour (CIELab) -> placement -> segmentation (background cropped by the figures)
//   -> per figure: luminance graph + alpha-beta swap (luminance.hpp)
//   -> synthesis of all figures at once (synthesis.hpp) -> composite, answer key, report
#ifndef CAMO_PIPELINE_HPP
#define CAMO_PIPELINE_HPP

// #include "background_warp.hpp" (amalgamated)
// #include "baselines.hpp" (amalgamated)
// #include "color.hpp" (amalgamated)
// #include "distractors.hpp" (amalgamated)
// #include "detail/draw.hpp" (amalgamated)
// #include "detail/findability.hpp" (amalgamated)
// #include "detail/json.hpp" (amalgamated)
// camo - a minimal JSON writer for reports (no I/O: builds a std::string).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_JSON_HPP
#define CAMO_DETAIL_JSON_HPP

// #include "../config.hpp" (amalgamated)

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN
namespace detail {

/// Streaming JSON writer with two-space indentation. Numbers are written with up to 10
/// significant digits; NaN and infinities become null (JSON has no such numbers).
class JsonWriter {
public:
    JsonWriter& begin_object() { return open('{'); }
    JsonWriter& end_object() { return close('}'); }
    JsonWriter& begin_array() { return open('['); }
    JsonWriter& end_array() { return close(']'); }
    JsonWriter& key(const std::string& k) {
        comma();
        newline();
        string_literal(k);
        out_ += ": ";
        after_key_ = true;
        return *this;
    }
    JsonWriter& value(double v) {
        item();
        if (!std::isfinite(v)) {
            out_ += "null";
        } else {
            char buf[40];
            if (v == std::floor(v) && std::fabs(v) < 1e15)
                std::snprintf(buf, sizeof buf, "%.0f", v);
            else
                std::snprintf(buf, sizeof buf, "%.10g", v);
            out_ += buf;
        }
        return *this;
    }
    JsonWriter& value(int v) { return value(static_cast<double>(v)); }
    JsonWriter& value(long long v) { return value(static_cast<double>(v)); }
    JsonWriter& value(std::size_t v) { return value(static_cast<double>(v)); }
    /// An unsigned 64-bit integer, written exactly (value(double) rounds above 2^53): seeds.
    JsonWriter& integer(std::uint64_t v) {
        item();
        out_ += std::to_string(v);
        return *this;
    }
    JsonWriter& value(bool v) {
        item();
        out_ += v ? "true" : "false";
        return *this;
    }
    JsonWriter& value(const std::string& v) {
        item();
        string_literal(v);
        return *this;
    }
    JsonWriter& value(const char* v) { return value(std::string(v)); }
    template <class T>
    JsonWriter& kv(const std::string& k, const T& v) {
        key(k);
        return value(v);
    }
    /// An array of numbers on one line.
    template <class T>
    JsonWriter& numbers(const std::vector<T>& v) {
        item();
        out_ += '[';
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (i) out_ += ", ";
            JsonWriter w;
            w.value(static_cast<double>(v[i]));
            out_ += w.str();
        }
        out_ += ']';
        return *this;
    }
    const std::string& str() const { return out_; }

private:
    JsonWriter& open(char c) {
        item();
        out_ += c;
        first_.push_back(true);
        return *this;
    }
    JsonWriter& close(char c) {
        const bool empty = first_.empty() || first_.back();
        if (!first_.empty()) first_.pop_back();
        if (!empty) newline();
        out_ += c;
        return *this;
    }
    void comma() {
        if (!first_.empty()) {
            if (!first_.back()) out_ += ',';
            first_.back() = false;
        }
    }
    void item() {
        if (after_key_) {
            after_key_ = false;
            return;
        }
        if (!first_.empty()) {
            comma();
            newline();
        }
    }
    void newline() {
        out_ += '\n';
        out_.append(2 * first_.size(), ' ');
    }
    void string_literal(const std::string& s) {
        out_ += '"';
        for (char ch : s) {
            const unsigned char c = static_cast<unsigned char>(ch);
            if (c == '"' || c == '\\') {
                out_ += '\\';
                out_ += ch;
            } else if (c < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
                out_ += buf;
            } else {
                out_ += ch;
            }
        }
        out_ += '"';
    }
    std::string out_;
    std::vector<bool> first_;
    bool after_key_ = false;
};

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_JSON_HPP
// #include "luminance.hpp" (amalgamated)
// #include "detail/outline.hpp" (amalgamated)
// camo - outlines of masks: exact pixel-boundary tracing and polygon simplification.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_OUTLINE_HPP
#define CAMO_DETAIL_OUTLINE_HPP

// #include "geometry.hpp" (amalgamated)
// #include "../image.hpp" (amalgamated)

#include <cmath>
#include <cstdint>
#include <vector>

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

/// Douglas-Peucker simplification of a closed polygon (keeps vertex 0 and the farthest one).
inline void simplify_closed(const std::vector<Vec2>& in, double tol, std::vector<Vec2>& out) {
    out.clear();
    const std::size_t n = in.size();
    if (n < 4 || tol <= 0) {
        out = in;
        return;
    }
    std::size_t far = 0;
    double best = -1;
    for (std::size_t i = 1; i < n; ++i) {
        const double d = norm2(in[i] - in[0]);
        if (d > best) best = d, far = i;
    }
    std::vector<std::uint8_t> keep(n, 0);
    keep[0] = keep[far] = 1;
    struct Span {
        std::size_t a, b;
    };
    std::vector<Span> stack{{0, far}, {far, n}};
    while (!stack.empty()) {
        const Span s = stack.back();
        stack.pop_back();
        if (s.b - s.a < 2) continue;
        const Vec2 A = in[s.a], B = in[s.b % n];
        const Vec2 AB = B - A;
        const double len = norm(AB);
        double dmax = -1;
        std::size_t imax = s.a;
        for (std::size_t i = s.a + 1; i < s.b; ++i) {
            const double d = len > 0 ? std::fabs(cross(AB, in[i] - A)) / len : norm(in[i] - A);
            if (d > dmax) dmax = d, imax = i;
        }
        if (dmax > tol) {
            keep[imax] = 1;
            stack.push_back({s.a, imax});
            stack.push_back({imax, s.b});
        }
    }
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) out.push_back(in[i]);
}

}  // namespace detail

/// The outer outline of the largest (by enclosed area) component of a mask, as a closed
/// polygon on pixel corners (clockwise on screen), simplified to within `tolerance` pixels
/// (0 = the exact staircase). Empty if the mask is empty.
inline std::vector<Vec2> trace_outline(const ConstImageView<std::uint8_t>& mask, double tolerance = 1.0) {
    const int w = mask.width(), h = mask.height();
    std::vector<Vec2> best;
    if (mask.empty()) return best;
    auto in = [&](int x, int y) { return x >= 0 && y >= 0 && x < w && y < h && mask.at(x, y) != 0; };
    // Directed boundary edges with the inside on the right; at most 4 per corner. Corner id:
    // y * (w + 1) + x. Each corner keeps up to two outgoing edges (pinch corners have two).
    const std::size_t W = std::size_t(w) + 1, H = std::size_t(h) + 1;
    std::vector<std::int32_t> out1(W * H, -1), out2(W * H, -1);
    std::vector<std::uint8_t> used1(W * H, 0), used2(W * H, 0);
    auto cid = [&](int x, int y) { return std::size_t(y) * W + std::size_t(x); };
    auto add = [&](int x0, int y0, int x1, int y1) {
        const std::size_t a = cid(x0, y0);
        const std::int32_t b = static_cast<std::int32_t>(cid(x1, y1));
        if (out1[a] < 0)
            out1[a] = b;
        else
            out2[a] = b;
    };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!in(x, y)) continue;
            if (!in(x, y - 1)) add(x, y, x + 1, y);
            if (!in(x + 1, y)) add(x + 1, y, x + 1, y + 1);
            if (!in(x, y + 1)) add(x + 1, y + 1, x, y + 1);
            if (!in(x - 1, y)) add(x, y + 1, x, y);
        }
    double best_area = 0;
    std::vector<Vec2> loop;
    for (std::size_t s = 0; s < W * H; ++s) {
        if (out1[s] < 0 || used1[s]) continue;
        loop.clear();
        std::size_t cur = s;
        int dx_prev = 0, dy_prev = 0;
        bool first = true;
        for (;;) {
            // choose the outgoing edge: at a pinch corner, turn right (keeps components apart)
            std::int32_t next = -1;
            const int cx = int(cur % W), cy = int(cur / W);
            if (out2[cur] >= 0 && !first) {
                const std::int32_t c1 = out1[cur], c2 = out2[cur];
                const int d1x = int(std::size_t(c1) % W) - cx, d1y = int(std::size_t(c1) / W) - cy;
                // right turn of (dx, dy) in the y-down frame is (-dy, dx)
                const bool c1_right = d1x == -dy_prev && d1y == dx_prev;
                if ((c1_right && !used1[cur]) || used2[cur])
                    next = c1, used1[cur] = 1;
                else
                    next = c2, used2[cur] = 1;
            } else if (!used1[cur]) {
                next = out1[cur];
                used1[cur] = 1;
            } else if (out2[cur] >= 0 && !used2[cur]) {
                next = out2[cur];
                used2[cur] = 1;
            }
            if (next < 0) break;
            first = false;
            loop.push_back(Vec2(cx, cy));
            dx_prev = int(std::size_t(next) % W) - cx;
            dy_prev = int(std::size_t(next) / W) - cy;
            cur = std::size_t(next);
            if (cur == s) break;
        }
        // signed area (shoelace); outer loops run clockwise on screen = positive in y-down
        double area = 0;
        for (std::size_t i = 0; i < loop.size(); ++i) {
            const Vec2 a = loop[i], b = loop[(i + 1) % loop.size()];
            area += a.x * b.y - b.x * a.y;
        }
        area *= 0.5;
        if (area > best_area) {
            best_area = area;
            best = loop;
        }
    }
    // drop collinear staircase points, then simplify
    std::vector<Vec2> corners;
    for (std::size_t i = 0; i < best.size(); ++i) {
        const Vec2 a = best[(i + best.size() - 1) % best.size()], b = best[i], c = best[(i + 1) % best.size()];
        if (cross(b - a, c - b) != 0) corners.push_back(b);
    }
    std::vector<Vec2> simple;
    detail::simplify_closed(corners, tolerance, simple);
    return simple;
}

/// Twice the signed area of a polygon (positive when clockwise on screen, y down).
inline double polygon_area(const std::vector<Vec2>& p) {
    double a = 0;
    for (std::size_t i = 0; i < p.size(); ++i) a += cross(p[i], p[(i + 1) % p.size()]);
    return 0.5 * a;
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_OUTLINE_HPP
// #include "detail/parallel.hpp" (amalgamated)
// #include "detail/progress.hpp" (amalgamated)
// #include "detail/quality.hpp" (amalgamated)
// #include "detail/hideability.hpp" (amalgamated)
// #include "segment.hpp" (amalgamated)
// #include "synthesis.hpp" (amalgamated)
// #include "placement.hpp" (amalgamated)

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

// #include "detail/stage_clock.hpp" (amalgamated)
// camo - per-stage wall-clock timings of the report (CAMO_NO_CLOCK: all zero).
// SPDX-License-Identifier: MIT
//
// Part of the pipeline (pipeline.hpp includes it; not a public header).
#ifndef CAMO_DETAIL_STAGE_CLOCK_HPP
#define CAMO_DETAIL_STAGE_CLOCK_HPP

// #include "../config.hpp" (amalgamated)

#ifndef CAMO_NO_CLOCK
#include <chrono>
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

class StageClock {
public:
    StageClock() : start_(now()), last_(start_) {}
    /// Milliseconds since the previous lap.
    double lap() {
        const double t = now();
        const double d = t - last_;
        last_ = t;
        return d;
    }
    double total() const { return now() - start_; }

private:
    static double now() {
#ifndef CAMO_NO_CLOCK
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
#else
        return 0.0;
#endif
    }
    double start_, last_;
};

}  // namespace detail

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_STAGE_CLOCK_HPP

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

/// How hard the figures are to find.
enum class Difficulty { easy, medium, hard };

inline const char* difficulty_name(Difficulty d) {
    switch (d) {
        case Difficulty::easy: return "easy";
        case Difficulty::medium: return "medium";
        case Difficulty::hard: return "hard";
    }
    return "medium";
}

/// What a difficulty means. The balance t (share of immersion in equation (3), see README) and
/// the share of distracting segments give the texture its character; the findability band is the
/// target: the pipeline measures the normalised findability (scores.hpp) of each figure and
/// turns its clue amplitude (ClueLayout) until the score lands in the band, within 0.04 of the
/// target (detail::clue_tolerance) where the tries allow (closed loop, see
/// Options::closed_loop). `rank` 1: the figure must be the best response in the image; -1: it
/// must not be; 0: either.
struct DifficultyPreset {
    double balance;                      ///< t of LuminanceOptions::balanced: share of immersion in [0, 1]
    double distractor_ratio;             ///< share of the candidate distracting segments pasted
    double band_low, target, band_high;  ///< normalised findability band and the value aimed at
    int rank;
};
inline DifficultyPreset difficulty_preset(Difficulty d) {
    switch (d) {
        case Difficulty::easy: return {0.2, 0.5, 0.6, 0.64, 1.0, 1};
        case Difficulty::medium: return {0.5, 0.8, 0.26, 0.36, 0.48, 0};
        case Difficulty::hard: return {0.8, 1.0, 0.08, 0.12, 0.19, -1};
    }
    return {0.5, 0.8, 0.26, 0.36, 0.48, 0};
}

namespace detail {
/// The closed loop stops within this distance of the band's target (normalised findability).
inline constexpr double clue_tolerance = 0.04;
/// The smallest Gaussian of the clue at easy (Options::sharp_easy_clue), in pixels: below it the
/// clue is at the grain the texture measure reads at 1 and 2 px (on a 58 x 44 px face, cell 2,
/// the texture read 1.25 -> 1.40 at sigma 1).
inline constexpr double sharp_clue_min_sigma = 2.0;
}  // namespace detail

/// A figure to hide.
struct FigureSpec {
    Image<std::uint8_t> image;    ///< 1..4 channels
    Mask mask;                    ///< empty: the image's alpha channel (2 or 4 channels) is the mask
    Mask critical;                ///< optional, figure frame: never covered by distractors
    Placement at;                 ///< centre in background pixels, angle, scale
    bool has_difficulty = false;  ///< true: `difficulty` overrides Options::difficulty
    Difficulty difficulty = Difficulty::medium;
    double lambda = std::nan("");  ///< finite: overrides the difficulty's lambda
    std::string name;              ///< used in messages and the report
};

/// A background and the figures to hide in it.
struct Scene {
    Image<std::uint8_t> background;  ///< 1, 3 or 4 channels (alpha ignored)
    std::vector<FigureSpec> figures;

    Scene() = default;
    explicit Scene(const ConstImageView<std::uint8_t>& bg) : background(Image<std::uint8_t>::copy_of(bg)) {}
    /// Adds a figure (copied) and returns it for further settings.
    FigureSpec& add_figure(const ConstImageView<std::uint8_t>& image, const Placement& at,
                           const ConstImageView<std::uint8_t>& mask = {}) {
        FigureSpec f;
        f.image = Image<std::uint8_t>::copy_of(image);
        if (!mask.empty()) f.mask = Image<std::uint8_t>::copy_of(mask);
        f.at = at;
        f.name = "figure " + detail::num(double(figures.size() + 1));
        figures.push_back(std::move(f));
        return figures.back();
    }
};

/// Figures are segmented more coarsely than backgrounds: their own fine texture is what the
/// synthesis replaces, only the rough luminance layout is the clue (paper section 4).
inline SegmentOptions default_figure_segmentation() {
    SegmentOptions s;
    s.smooth_sigma = 2.0;
    s.min_segment_fraction = 0.01;
    s.min_segment_pixels = 24;
    return s;
}

struct Options {
    Difficulty difficulty = Difficulty::medium;
    double lambda = std::nan("");            ///< finite: overrides the preset of every figure
    double distractor_ratio = std::nan("");  ///< finite: overrides the preset share of distractors
    double balance = std::nan("");           ///< finite: overrides the preset balance t (share of immersion, [0, 1])
    /// Difficulty as a target: each figure's clue amplitude is chosen so that its normalised
    /// findability lands in the difficulty's band (DifficultyPreset). Off, with an explicit
    /// lambda, balance, distractor share or clue, or with findability_scores off (the loop needs
    /// the score), the pipeline is the paper's open loop.
    bool closed_loop = true;
    double findability_target = std::nan("");  ///< finite: aim at this normalised findability (band +-0.05, any rank)
    double clue = std::nan("");                ///< finite: the clue amplitude in L* (open loop; ClueLayout)
    int max_tries = 8;                         ///< findability evaluations per figure in the closed loop, in [1, 32]
    /// Distractors keep off the figure's distinguishing features: its small segments of the
    /// highest contrast to their neighbours (eyes, nose and mouth on a face). A figure's own
    /// critical mask replaces this.
    bool auto_critical = true;
    /// The closed loop puts the clue into the luminance map before synthesis too (levels of the
    /// background, predicted findability), so the texture follows the clue's luminance; the pixel
    /// clue after synthesis then only closes the rest.
    bool map_clue = true;
    /// At easy, the clue follows the figure's layout at half the findability cell, tapering to
    /// the outline over one cell (elsewhere a cell and two cells), except where the figure's place
    /// is smooth (hideability below seam_blend_below). A strong clue at the coarse scale shows as a
    /// blurred blob with a soft rim, a smudge at first glance, where the background's own shapes
    /// are sharp (the mudstone's dog, the canyon's lion face a pale glow); at half the scale it
    /// reads as the figure's shape, as the background's shadows do. On an out-of-focus
    /// background a soft shape is the background's own, and the coarse clue stays; so it does for
    /// a small figure whose half cell is below 2 px (detail::sharp_clue_min_sigma: the clue would
    /// be the figure's grain). With an explicit clue amplitude (Options::clue) at easy too.
    bool sharp_easy_clue = true;
    bool findability_scores = true;  ///< score every figure's findability (FigureReport::findability)
    FindabilityOptions findability;
    std::uint64_t seed = 1;
    int levels = 5;            ///< quantization levels of L*
    int k = 6;                 ///< immersion edges per figure segment
    bool local_area = true;    ///< local segment areas in w_I (LuminanceOptions::local_area)
    bool stretch = true;       ///< figure levels at the background's contrast (LuminanceOptions::stretch)
    bool local_labels = true;  ///< only luminances found around the figure (LuminanceOptions::local_labels)
    /// Textured labels (issue #18): a luminance level whose segments around the figure are
    /// smooth (a mean |L* - its 3 x 3 mean| below 0.4 of the one under the figure) and which is
    /// not under the figure (less than 2% of its footprint) is not offered: on the bundled
    /// sample the cat's bright parts took the cream sky's level and were synthesised from the
    /// sky, smooth cream patches in the canyon's rock (texture 1.83 -> 1.42 at easy, 1.49 ->
    /// 1.30 at hard over seeds 1-4). At least two levels stay.
    bool textured_labels = true;
    // The stage options below are used as given, except for the fields the pipeline sets from its
    // own members: segmentation.levels and figure_segmentation.levels (from `levels`),
    // synthesis.seed (from `seed`), distractors.ratio (per figure, from the preset or
    // `distractor_ratio`) and distractors.seed (per figure, from `seed`). validate() refuses any
    // of these set to something other than its default or the member's own value, so nothing
    // the caller sets is silently replaced. synthesis.stage_images is honoured together with
    // `stage_images` (both must be on for the scaffold and seam images).
    SegmentOptions segmentation;                                         ///< background segmentation
    SegmentOptions figure_segmentation = default_figure_segmentation();  ///< figure segmentation
    SynthesisOptions synthesis;
    DistractorOptions distractors;
    bool warp_background = false;  ///< MLS-warp background contours the figures protrude across
    BackgroundWarpOptions warp;
    /// Gradient-domain outline blend: within this many pixels inside each figure's outline the
    /// synthesised texture gets the harmonic offset that meets the background across the outline
    /// (Perez et al. 2003 with zero guidance on the offset: the texture itself is kept), so the
    /// outline leaves no luminance step. 0 = off (then every figure pixel is a background pixel's
    /// bytes exactly, see Result::provenance, unless the seam blend, the band match or a clue
    /// shading ran for it).
    int outline_blend = 6;
    /// The preconditioner of the Poisson solves of the seam and outline blends (issue #15):
    /// PoissonSolver::ssor is the default and the bits every golden hash was made with;
    /// PoissonSolver::multigrid solves to the same tolerance 1.6-3x faster (the seam blend at
    /// 2048^2: 1.68 -> 0.6 s; peak memory +18% there), and an image may then differ from ssor's
    /// by one 8-bit step at some pixels of the blends.
    PoissonSolver poisson_solver = PoissonSolver::ssor;
    /// Gradient-domain seam blend for smooth backgrounds (issue #18): for every figure whose
    /// place has a hideability below this, the joins of the pasted pieces and the outline carry
    /// the texture's own steps instead of the jump between two pieces (a Poisson solve over the
    /// figure that keeps every piece's own gradients, detail::blend_seams; before the outline
    /// blend). On bokeh it takes the blocky patchwork out (outline 1.3-1.7 -> 1.0); on busy
    /// backgrounds it can take fine texture off the joins, so by default it runs where the
    /// background cannot hide the figure (below min_hideability's default, 0.4).
    /// 0 = never, 1 = for every figure; in [0, 1].
    double seam_blend_below = 0.4;
    /// Also try the seam blend on every other figure, and keep it where it brings the figure's
    /// texture and outline closer to the background's own: where max(texture_ratio / 1.3,
    /// outline_ratio / 1.15) (QualityScores, after the outline blend) comes out lower with it.
    /// Among grass blades and pebbles the blend takes out the patchwork of pasted pieces (meadow
    /// texture 5.0 -> 3.9 at easy, gravel 2.1 -> 1.5); on bark or rock it would smooth the
    /// texture, and is left off. Needs quality_scores (without them only seam_blend_below decides).
    /// Each figure is chosen on its own score (with figures close together, approximately: a
    /// figure's ring can hold a near one's pixels).
    bool seam_blend_by_score = true;
    /// A fill that came out smoother than the background around it is synthesised again with the
    /// texture energy kept (SynthesisOptions::texture_weight = retry_texture_weight) and the
    /// retry kept where it scores better (the worse of texture_ratio / 1.3 and outline_ratio /
    /// 1.15, both after the seam blend of smooth places and the outline blend, as
    /// seam_blend_by_score). Each figure is chosen on its own score; a figure's ring can hold a
    /// near one's pixels, so with figures close together the choice is approximate. Smoother: the fill's finest-scale
    /// contrast against its ring, over the same on the background alone, below this (QualityScores::scales[0]). A
    /// figure segment's uniform map draws the fill to the smoothest sources: on the alps' snow a grey smudge of sky
    /// (texture 3.4 -> 1.6 at easy). 0 = never; needs quality_scores; not when synthesis.texture_weight is set already.
    double texture_retry_below = 0.9;
    double retry_texture_weight = 0.3;  ///< the texture_weight of the retry (> 0)
    /// The band match (detail/band_match.hpp): after the difficulty loop, each figure's fill gets
    /// the detail at 0.7-5.6 px that the background had where the figure lies (per band of
    /// differences of Gaussians, the gain that gives the fill the background's energy there, at
    /// most 2). Kept always on smooth places (hideability below seam_blend_below), elsewhere
    /// where it scores better (the worse of texture_ratio / 1.3 and outline_ratio / 1.15, as
    /// seam_blend_by_score, with the 3x3 contrast at 1 and 2 px against the background's own
    /// counted as texture too: grain_excess), and never where it takes a figure out of its
    /// difficulty's band. On
    /// a background out of focus it takes out the sharp steps and speckle of pasted pieces and
    /// segment edges; a smudge among sharp stones gets its detail back. Needs quality_scores.
    bool band_match = true;
    /// With the band match: where a part of a fill (a window of a 16th of the figure's box)
    /// lacks the detail the background had there, the background's own detail at 0.7-5.6 px is
    /// carried over, as luma, in the share that makes up the difference (the detail transfer,
    /// detail/band_match.hpp), and the gains raise no part beyond the background's energy there.
    /// A smooth blob in one part of a figure, which a gain for the whole figure cannot raise,
    /// gets the background's grain; the coarse layout stays the fill's. It is a second candidate
    /// beside the gains alone, chosen the same way.
    bool detail_transfer = true;
    /// Synthesis at the figure's scale (issue #18): the texture follows the luminance map only as
    /// finely as the findability score reads the layout, the cell c of the smallest figure
    /// (FindabilityOptions::cells; SynthesisOptions::map_sigma = c), and copies pieces f times
    /// the patch size, the largest f <= 4 with f * patch_size <= 3 c (structure_scale), so a
    /// stone or a tuft of grass 20-30 px across is copied whole instead of as a smudge of 7x7
    /// fragments. Over seeds 1-4 of the gallery: gravel texture at easy / medium 1.9 / 1.5 ->
    /// 1.3 / 1.2, meadow at hard 2.1 -> 1.2, the findability ladder unchanged. At easy a figure
    /// whose key features (critical mask) are 8% of it or more, as a face's eyes, nose and mouth
    /// are, has its map blurred by c / 2 only, so the layout around them stays; the key features
    /// themselves are filled again at full resolution (SynthesisInput::detail). Off (or
    /// synthesis.structure_scale or map_sigma set by the caller): the paper's 7x7 matching of
    /// the map pixel by pixel. Report::structure_scale and map_sigma give what a run used.
    bool scale_synthesis = true;
    bool quality_scores = true;  ///< score every figure (FigureReport::quality)
    /// Also score the texture each figure's layout alone costs (FigureReport::layout_texture_ratio
    /// and fill_texture_ratio; with quality_scores and findability_scores). Off by default: its
    /// reference image and one more quality score per figure cost about 3% of a run (the
    /// CLI and the gallery turn it on).
    bool layout_texture_scores = false;
    QualityOptions quality;
    bool stage_images = false;  ///< fill Result::stages
    /// Hideability (scores.hpp): each figure's place is measured and the report warns below
    /// min_hideability; the global placement search skips such places when others exist.
    HideabilityOptions hideability;
    /// What the run runs with (hooks.hpp), given unchanged to every stage it runs: the size
    /// limits (validate() checks the scene against them once; every image a stage allocates is
    /// checked too, so a raised limit holds end to end), the progress callback ((stage,
    /// fraction); return false to cancel) and the parallel-for hook of your job system (colour
    /// conversion, segmentation smoothing, patch database, k-means, quality scores; the result is
    /// byte-identical with and without it). The stages' options hold none of these.
    Context context;
};

/// The lambda and distractor share a figure gets (its own settings, else the options').
struct PresetChoice {
    std::string name;
    bool balanced = true;  ///< presets give a balance t; a user lambda is the paper's own
    double balance = 0.5;
    double lambda = 0;
    double distractor_ratio = 0;
    DifficultyPreset preset{};
    bool closed_loop = false;  ///< the clue amplitude is chosen by the findability loop
};
/// A figure's difficulty: its own, or the options'.
inline Difficulty figure_difficulty(const FigureSpec& f, const Options& o) {
    return f.has_difficulty ? f.difficulty : o.difficulty;
}

inline PresetChoice choose_preset(const FigureSpec& f, const Options& o) {
    const Difficulty d = figure_difficulty(f, o);
    const DifficultyPreset p = difficulty_preset(d);
    PresetChoice c;
    c.name = difficulty_name(d);
    c.balance = std::isfinite(o.balance) ? o.balance : p.balance;
    if (std::isfinite(f.lambda)) {
        c.lambda = f.lambda;
        c.balanced = false;
        c.name = "custom";
    } else if (!f.has_difficulty && std::isfinite(o.lambda)) {
        c.lambda = o.lambda;
        c.balanced = false;
        c.name = "custom";
    }
    c.distractor_ratio = std::isfinite(o.distractor_ratio) ? o.distractor_ratio : p.distractor_ratio;
    c.preset = p;
    if (std::isfinite(o.findability_target)) {
        c.preset.target = o.findability_target;
        c.preset.band_low = o.findability_target - 0.05;
        c.preset.band_high = o.findability_target + 0.05;
        c.preset.rank = 0;
    }
    c.closed_loop = o.closed_loop && c.balanced && !std::isfinite(o.balance) && !std::isfinite(o.distractor_ratio) &&
                    !std::isfinite(o.clue) && o.findability_scores;
    return c;
}

/// Per-figure numbers of the report.
struct FigureReport {
    std::string name;
    Rect bbox;
    std::string difficulty;
    double lambda = 0;    ///< equation (3)'s lambda as used
    double balance = -1;  ///< the preset's balance t (-1: the user gave lambda)
    double distractor_ratio = 0;
    std::size_t figure_segments = 0;
    std::size_t background_segments = 0;  ///< background segments reached by its immersion edges
    std::size_t immersion_edges = 0, standout_edges = 0;
    EnergyTerms energy_original;  ///< at the figure's own luminances (l' = l^F)
    EnergyTerms energy_initial;   ///< at the swap's start
    EnergyTerms energy_final;     ///< after the swap
    int swap_sweeps = 0;
    int swap_moves = 0;
    Placement placement;  ///< as used (after any refinement by the caller)
    std::size_t distractor_candidates = 0, distractors_chosen = 0, distractor_pixels = 0;
    /// The background's hideability at the figure's place (hideability_at() of its box, in
    /// [0, 1); below Options::hideability.min_hideability the report warns); -1 for baselines.
    double hideability = -1;
    /// The seam blend ran for it (its place is smooth: Options::seam_blend_below, or it scored
    /// better so: Options::seam_blend_by_score).
    bool seam_blended = false;
    /// Its fill was synthesised again with the texture energy kept, and that was kept
    /// (Options::texture_retry_below). (Report::database_rows, mean_match_distance and the patch
    /// counts describe the first synthesis.)
    bool texture_retried = false;
    /// Its fill's fine detail was taken down to the background's own there, and that was kept
    /// (Options::band_match).
    bool band_matched = false;
    /// The band match kept carried the background's own detail over where a part of the fill
    /// lacked it (Options::detail_transfer).
    bool detail_transferred = false;
    bool warped = false;                             ///< the background was warped around this figure
    double crossing_before = 0, crossing_after = 0;  ///< outline_crossing_share (with warp_background)
    bool has_quality = false;
    QualityScores quality;
    /// The texture the figure's layout alone costs (issue #18), at the layout amplitude the
    /// result has: QualityScores::texture_ratio of the background with the figure's smoothed
    /// layout added as the pixel clue adds it (the run's ClueLayout: FigureReport::clue_sigma), nothing else
    /// changed. On a smooth background a findable layout is itself a texture change (the bokeh
    /// at easy: 2.9), on a busy one it hides (about 1). 0: not scored (Options::layout_texture_scores
    /// off, no quality scores, no findability context, or a baseline).
    double layout_texture_ratio = 0;
    /// quality.texture_ratio / max(1, layout_texture_ratio): the texture the fill adds beyond
    /// what its layout costs (1 = none; a smudge of fragments or a blocky fill: well above 1).
    double fill_texture_ratio = 0;
    std::size_t critical_pixels = 0;  ///< pixels kept clear of distractors
    bool critical_auto = false;       ///< they were chosen automatically (Options::auto_critical)
    bool has_findability = false;
    Findability findability;                              ///< of the final image (scores.hpp)
    bool closed_loop = false;                             ///< the clue amplitude was chosen by the findability loop
    double band_low = 0, band_target = 0, band_high = 0;  ///< the difficulty's band (closed loop)
    int band_rank = 0;
    bool band_reached = false;               ///< the final findability lies in the band (closed loop)
    double clue_before = 0, clue_after = 0;  ///< the layout amplitude (L*) synthesis gave and the one chosen
    /// The clue's Gaussian in pixels: the findability cell, or half of it (Options::sharp_easy_clue);
    /// also in the open loop, where a clue may not be applied; 0 without findability
    double clue_sigma = 0;
    int findability_tries = 0;  ///< findability evaluations made
};

struct Report {
    int width = 0, height = 0;
    std::uint64_t seed = 0;
    std::vector<std::pair<std::string, double>> timings_ms;  ///< per stage, in order
    double total_ms = 0;
    std::size_t background_segments = 0;
    std::vector<float> background_levels;
    std::vector<FigureReport> figures;
    std::size_t database_rows = 0;
    int clusters = 0;
    double mean_match_distance = 0;
    std::size_t scaffold_patches = 0, interior_patches = 0, coherent_patches = 0;
    int structure_scale = 1;  ///< the synthesis' SynthesisOptions::structure_scale (Options::scale_synthesis)
    double map_sigma = 0;     ///< the synthesis' SynthesisOptions::map_sigma
    std::vector<std::string> warnings;
    std::string to_json() const;
};

/// Where each figure ended up (the answer key in vector form).
struct FigureKey {
    int id = 0;  ///< 1-based, the value in Result::answer_key
    Rect bbox;
    std::vector<Vec2> outline;  ///< closed polygon on pixel corners, background coordinates
};

struct StageImage {
    std::string name;  ///< file-name-like, e.g. "02_background_segments"
    Image<std::uint8_t> image;
};

struct Result {
    Image<std::uint8_t> image;       ///< the camouflage image (3 channels, background size)
    Mask answer_key;                 ///< 0 background, k for the pixels of figure k
    Image<float> target_map;         ///< the optimised luminance map the synthesis followed (L*)
    Image<std::int32_t> provenance;  ///< per figure pixel the background pixel (y*width+x) it came from, -1 elsewhere
    std::vector<FigureKey> figures;
    std::vector<StageImage> stages;
    Report report;
};

/// An upper estimate of the peak memory (bytes) camouflage() needs for a scene: per background
/// pixel the colour planes, segmentations, maps and synthesis state (about 90 bytes), per figure
/// and background pixel its placed planes (12 bytes), the patch database, and a fixed part.
/// Measured peaks (camo-bench, resident set, the caller's images included): 57 MiB at 512x512
/// and 403 MiB at 2048x2048 with one figure of 200 / 800 px; this estimate gives 239 and
/// 1023 MiB there (the trials and the band match counted as if all were alive at once).
inline double estimate_peak_bytes(const Scene& scene, const Options& opt);

/// Checks a scene and options without running anything (returns the error, never throws).
inline Status validate(const Scene& scene, const Options& opt);

/// Runs the whole pipeline. Errors as everywhere (camo::Error, or the Status in no-exceptions
/// mode); a cancelled run returns Errc::cancelled and no partial result.
inline Expected<Result> camouflage(const Scene& scene, const Options& opt);

/// The scene made by one of the paper's Figure 3 baselines instead of camo (figures one after
/// another, each into the result of the previous): the image, the answer key, the figure keys and
/// a report with the quality scores, for comparison with camouflage().
inline Expected<Result> camouflage_baseline(const Scene& scene, Baseline method, const Options& opt);

/// camouflage() that never throws: errors come back in the Expected in both modes.
inline Expected<Result> try_camouflage(const Scene& scene, const Options& opt);

/// The result dimmed, each figure outlined and numbered (for people checking the answer).
inline Image<std::uint8_t> answer_overlay(const Result& r);

/// A scene prepared once and generated many times (the paper caches its databases for
/// interactive use). create() runs colour, placement, segmentation, the figures' segmentations
/// and luminance graphs; run() runs the luminance optimisation, distractors and synthesis, and
/// builds the patch database on its first call (or after set_seed). Changing the difficulty,
/// lambda or distractor share between runs re-runs only those stages; every run gives the same
/// bytes as camouflage() with the same scene and options.
class Session {
public:
    static Expected<Session> create(const Scene& scene, const Options& opt) {
        CAMO_TRY(validate(scene, opt));  // (CAMO_TRY raises in exceptions mode)
        Session s;
        s.scene_ = &scene;
        s.opt_ = opt;
        CAMO_TRY(s.prepare());
        return s;
    }

    const Options& options() const noexcept { return opt_; }
    /// Re-runnable settings (each keeps the caches).
    Status set_difficulty(Difficulty d) {
        if (d != Difficulty::easy && d != Difficulty::medium && d != Difficulty::hard)
            CAMO_TRY(detail::error(Errc::invalid_argument, "difficulty = ", static_cast<int>(d),
                                   " is not allowed: must be Difficulty::easy, medium or hard"));
        opt_.difficulty = d;
        opt_.lambda = std::nan("");
        return Status();
    }
    /// Equation (3)'s lambda for every figure without its own setting; NaN clears it.
    Status set_lambda(double lambda) {
        if (!std::isnan(lambda)) CAMO_TRY(detail::check_range("lambda", lambda, 0.0, 1.0));
        opt_.lambda = lambda;
        return Status();
    }
    /// Share of distracting segments for every figure; NaN restores the presets.
    Status set_distractor_ratio(double r) {
        if (!std::isnan(r)) CAMO_TRY(detail::check_range("distractor_ratio", r, 0.0, 1.0));
        opt_.distractor_ratio = r;
        return Status();
    }
    /// Balance t of every figure without its own lambda; NaN restores the presets.
    Status set_balance(double t) {
        if (!std::isnan(t)) CAMO_TRY(detail::check_range("balance", t, 0.0, 1.0));
        opt_.balance = t;
        return Status();
    }
    /// The clue amplitude (L*) of every figure, an open-loop setting; NaN: the loop chooses it.
    Status set_clue(double a) {
        if (!std::isnan(a)) CAMO_TRY(detail::check_range("clue", a, 0.0, 100.0));
        opt_.clue = a;
        return Status();
    }
    /// The normalised findability aimed at instead of the difficulty's band; NaN restores the bands.
    Status set_findability_target(double t) {
        if (!std::isnan(t)) CAMO_TRY(detail::check_range("findability_target", t, -1.0, 2.0));
        opt_.findability_target = t;
        return Status();
    }
    /// A new seed: the patch database is rebuilt on the next run.
    void set_seed(std::uint64_t seed) {
        if (seed != opt_.seed) db_valid_ = retry_db_valid_ = detail_db_valid_ = false;
        opt_.seed = seed;
    }
    void set_stage_images(bool on) { opt_.stage_images = on; }
    void set_progress(ProgressFn fn) { opt_.context.progress = std::move(fn); }

    /// Generates the image with the current settings. A cancelled run returns Errc::cancelled
    /// and leaves the session usable.
    Expected<Result> run();

private:
    // create(): the steps of the preparation, in order
    Status prepare();
    Status prepare_colour(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_placement(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_segmentation(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so);
    Status prepare_warp(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so);
    Status prepare_figures(detail::Progress& progress, detail::StageClock& clock);
    Status prepare_findability(std::size_t i, const Image<float>& fig_L);
    /// Which of a figure's clues a run uses (Options::sharp_easy_clue): 0 or 1.
    std::size_t clue_kind(std::size_t i) const;
    const ClueLayout& clue(std::size_t i) const { return clue_[i][clue_kind(i)]; }
    const detail::LayoutReference& layout_ref(std::size_t i) const { return layout_ref_[i][clue_kind(i)]; }
    // run(): the steps of a run, in order (each returns its error; run() raises it once)
    Expected<Result> run_impl();
    double start_report(Report& rep) const;
    Status run_luminance(detail::Progress& progress, Image<float>& target, Report& rep);
    Status blend_smooth_figures(SynthesisResult& sr, Report& rep, detail::StageClock& clock);
    Status retry_smooth_fills(SynthesisResult& sr, const Image<float>& target, detail::StageClock& clock, Report& rep,
                              detail::Progress& progress);
    Expected<Image<std::uint8_t>> finished_copy(const SynthesisResult& r) const;
    SynthesisOptions synthesis_options() const;
    SynthesisInput synthesis_input(const Image<float>& target) const;
    Status mark_keep_smooth();
    bool feature_rich_at_easy(std::size_t i) const;
    std::vector<std::uint8_t> smooth_places() const;
    Expected<Mask> figures_mask(const std::vector<std::uint8_t>& which) const;
    template <class T>
    void take_figures(Image<T>& dst, const Image<T>& src, const std::vector<std::uint8_t>& which) const;
    Status blend_outlines(SynthesisResult& sr, Report& rep, detail::StageClock& clock, detail::Progress& progress);
    Status blend_where_better(SynthesisResult& sr, const Image<std::uint8_t>& unblended, Report& rep);
    Status score_findability(std::size_t i, const Image<std::uint8_t>& img, FigureReport& fr) const;
    /// Which of the band match's candidates (Options::band_match, detail_transfer) figure i
    /// keeps: 0 the result as it is, 1 the gains alone, 2 with the detail transfer (null: none).
    Status choose_band_match(std::size_t i, const Image<std::uint8_t>& now, const Image<std::uint8_t>* gained,
                             const Image<std::uint8_t>* moved, const FigureReport& fr, std::uint8_t& take) const;
    /// The band match (Options::band_match) of every figure, kept where it scores better (after
    /// the difficulty loop; the findability of a figure in its band stays in it).
    Status match_bands_where_better(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                    detail::Progress& progress);
    FigureReport figure_report(std::size_t i, const PresetChoice& choice, const DistractorPlan& plan,
                               std::size_t changed) const;
    Expected<SynthesisResult> run_synthesis(const Image<float>& target, detail::StageClock& clock, Report& rep);
    Status run_difficulty(detail::Progress& progress, detail::StageClock& clock, Image<std::uint8_t>& img, Report& rep);
    Status run_quality(detail::Progress& progress, detail::StageClock& clock, const Image<std::uint8_t>& img,
                       Report& rep);
    // per figure: FigureReport::layout_texture_ratio and fill_texture_ratio (detail::layout_texture_ratio)
    Status score_layout_texture(const Image<std::uint8_t>& img, Report& rep);
    Status add_stage_images(const Image<float>& target, SynthesisResult& sr, Result& res) const;
    /// The warning of a figure whose closed loop ended outside its band.
    std::string clue_warning(std::size_t i, const PresetChoice& choice, double a, const Findability& f, int need) const;
    /// The closed loop of one figure: the clue amplitude that lands its findability in the band.
    Status choose_clue(std::size_t i, const PresetChoice& choice, Image<std::uint8_t>& img, FigureReport& fr,
                       std::vector<std::string>& warnings);
    /// Before synthesis: the clue in the luminance map itself (levels of the background), so the
    /// texture synthesis picks at each place a texture of the luminance the clue asks for.
    Status map_clue(std::size_t i, const PresetChoice& choice, Image<float>& target);

    const Scene* scene_ = nullptr;  // valid during create() only
    Options opt_;
    int W_ = 0, H_ = 0;
    Image<std::uint8_t> bg_rgb_;  // 3 channels
    Image<float> bg_lab_, bg_L_, bg_map_;
    std::vector<PlacedFigure> placed_;
    std::vector<FigureSpec> specs_;  // without their images (settings and names only)
    std::vector<Mask> critical_;     // background frame, empty if none
    Mask region_, answer_key_;
    Segmentation bg_full_, bg_seg_;
    std::vector<FigureLuminance> prepared_;
    std::vector<QualityContext> quality_;   // per figure (with quality_scores): made from its mask and own L*
    std::vector<FindabilityContext> find_;  // per figure (with findability_scores; empty: no layout to find)
    // per figure, beside find_: the clue at the findability cell [0] and at half of it [1]
    // (Options::sharp_easy_clue; clue() chooses), each with its reference (score_layout_texture)
    std::vector<std::array<ClueLayout, 2>> clue_;
    std::vector<std::array<detail::LayoutReference, 2>> layout_ref_;
    Image<std::uint8_t> layout_scratch_;       // a copy of bg_rgb_ (score_layout_texture), kept between runs
    std::vector<Rect> cells_box_;              // per figure: the findability cells around its clue box
    std::vector<std::vector<float>> cells_L_;  // ... and the background's L* over them (the map clue's prediction)
    std::vector<std::uint8_t> critical_auto_;  // per figure: its critical mask was chosen automatically
    std::vector<double> hide_;                 // per figure: the background's hideability at its place
    std::vector<std::size_t> critical_count_;  // per figure: pixels of its critical mask
    std::vector<double> feature_share_;        // per figure: its critical pixels over its pixels
    std::vector<std::vector<Vec2>> outlines_;  // per figure: its traced outline (FigureKey::outline)
    Rect region_box_;                          // mask_bbox(region_)
    std::vector<std::pair<bool, std::pair<double, double>>> warp_;  // per figure: warped, crossing before/after
    Image<std::uint8_t> warp_stage_;                                // the handles drawn on the warped background
    std::vector<std::pair<std::string, double>> prepare_ms_;
    std::vector<std::string> prepare_warnings_;
    bool first_run_ = true;
    PatchDatabase db_;
    bool db_valid_ = false;
    Mask detail_;              // the figures' critical masks together (SynthesisInput::detail; empty if none)
    Mask keep_smooth_;         // this run's SynthesisInput::keep_smooth (empty if none)
    PatchDatabase detail_db_;  // its full-resolution database (Options::scale_synthesis)
    bool detail_db_valid_ = false;
    PatchDatabase retry_db_;  // with the texture energies (Options::texture_retry_below)
    bool retry_db_valid_ = false;
};

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

// the implementation, by concern
// #include "detail/report_json.hpp" (amalgamated)
// camo - the report as JSON (Report::to_json).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_REPORT_JSON_HPP
#define CAMO_DETAIL_REPORT_JSON_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/report_json.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {
/// A figure's difficulty loop, as a "difficulty_loop" object.
inline void write_difficulty_loop(detail::JsonWriter& j, const FigureReport& f) {
    j.key("difficulty_loop").begin_object().kv("closed", f.closed_loop);
    if (f.closed_loop)
        j.kv("band_low", f.band_low)
            .kv("target", f.band_target)
            .kv("band_high", f.band_high)
            .kv("rank", f.band_rank)
            .kv("reached", f.band_reached)
            .kv("tries", f.findability_tries);
    j.kv("clue_before", f.clue_before).kv("clue_after", f.clue_after).kv("clue_sigma", f.clue_sigma).end_object();
}

/// The texture scales of a quality report, as a "scales" array.
inline void write_scales(detail::JsonWriter& j, const std::vector<TextureScale>& scales) {
    j.key("scales").begin_array();
    for (const TextureScale& t : scales)
        j.begin_object()
            .kv("block", t.block)
            .kv("ratio", t.ratio)
            .kv("contrast", t.contrast)
            .kv("background_contrast", t.background_contrast)
            .end_object();
    j.end_array();
}
}  // namespace detail

inline std::string Report::to_json() const {
    detail::JsonWriter j;
    j.begin_object();
    j.key("library")
        .begin_object()
        .kv("name", "camo")
        .kv("version", detail::cat(CAMO_VERSION_MAJOR, ".", CAMO_VERSION_MINOR, ".", CAMO_VERSION_PATCH))
        .end_object();
    j.key("image").begin_object().kv("width", width).kv("height", height).end_object();
    j.key("seed").integer(seed);
    j.key("timings_ms").begin_object();
    j.kv("total", total_ms);
    for (const auto& t : timings_ms) j.kv(t.first, t.second);
    j.end_object();
    j.key("background").begin_object().kv("segments", background_segments);
    j.key("levels").numbers(background_levels);
    j.end_object();
    j.key("synthesis").begin_object().kv("database_rows", database_rows).kv("clusters", clusters);
    j.kv("mean_match_distance", mean_match_distance).kv("scaffold_patches", scaffold_patches);
    j.kv("interior_patches", interior_patches).kv("coherent_patches", coherent_patches);
    j.kv("structure_scale", structure_scale).kv("map_sigma", map_sigma).end_object();
    j.key("figures").begin_array();
    for (const FigureReport& f : figures) {
        j.begin_object();
        j.kv("name", f.name);
        j.key("bbox").numbers(std::vector<int>{f.bbox.x, f.bbox.y, f.bbox.w, f.bbox.h});
        j.kv("difficulty", f.difficulty).kv("lambda", f.lambda);
        if (f.balance >= 0) j.kv("balance", f.balance);
        j.kv("distractor_ratio", f.distractor_ratio);
        j.kv("figure_segments", f.figure_segments).kv("background_segments", f.background_segments);
        j.kv("immersion_edges", f.immersion_edges).kv("standout_edges", f.standout_edges);
        auto energy = [&](const char* k, const EnergyTerms& e) {
            j.key(k)
                .begin_object()
                .kv("immersion", e.immersion)
                .kv("standout", e.standout)
                .kv("total", e.total)
                .end_object();
        };
        energy("energy_original", f.energy_original);
        energy("energy_initial", f.energy_initial);
        energy("energy_final", f.energy_final);
        j.kv("swap_sweeps", f.swap_sweeps).kv("swap_moves", f.swap_moves);
        j.key("placement")
            .begin_object()
            .kv("x", f.placement.x)
            .kv("y", f.placement.y)
            .kv("angle", f.placement.angle_deg)
            .kv("scale", f.placement.scale)
            .end_object();
        j.key("distractors")
            .begin_object()
            .kv("candidates", f.distractor_candidates)
            .kv("chosen", f.distractors_chosen)
            .kv("pixels", f.distractor_pixels)
            .end_object();
        j.key("background_warp")
            .begin_object()
            .kv("warped", f.warped)
            .kv("crossing_before", f.crossing_before)
            .kv("crossing_after", f.crossing_after)
            .end_object();
        if (f.has_quality) {
            const QualityScores& q = f.quality;
            j.key("quality")
                .begin_object()
                .kv("immersion", q.immersion)
                .kv("outline", q.outline)
                .kv("recognisability", q.recognisability)
                .kv("multiscale_immersion", q.multiscale_immersion)
                .kv("texture_ratio", q.texture_ratio)
                .kv("outline_ratio", q.outline_ratio)
                .kv("smooth_share", q.smooth_share)
                .kv("busy_share", q.busy_share);
            detail::write_scales(j, q.scales);
            j.end_object();
            j.kv("layout_texture_ratio", f.layout_texture_ratio);
            j.kv("fill_texture_ratio", f.fill_texture_ratio);
        }
        j.kv("hideability", f.hideability);
        j.kv("seam_blended", f.seam_blended);
        j.kv("texture_retried", f.texture_retried);
        j.kv("band_matched", f.band_matched);
        j.kv("detail_transferred", f.detail_transferred);
        j.key("critical").begin_object().kv("pixels", f.critical_pixels).kv("automatic", f.critical_auto).end_object();
        if (f.has_findability) {
            const Findability& q = f.findability;
            j.key("findability")
                .begin_object()
                .kv("normalised", q.normalised)
                .kv("rank", q.rank)
                .kv("places", q.places)
                .kv("prominence", q.prominence)
                .kv("response", q.response)
                .kv("best_elsewhere", q.best_elsewhere)
                .kv("none", q.none)
                .kv("pasted", q.pasted)
                .kv("cell", q.cell)
                .end_object();
            write_difficulty_loop(j, f);
        }
        j.end_object();
    }
    j.end_array();
    j.key("warnings").begin_array();
    for (const std::string& w : warnings) j.value(w);
    j.end_array();
    j.end_object();
    return j.str() + "\n";
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_REPORT_JSON_HPP
// #include "detail/band_match.hpp" (amalgamated)
// camo - the band match: a figure's fill gets the detail at each fine scale that the background
// had where the figure lies (issue #18: bokeh, out-of-focus grass, smudges among stones).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
//
// The texture synthesis copies 7x7 pieces, and the figure's luminance layout has segment edges:
// on a background out of focus both give the fill sharp steps and speckle that the background
// nowhere has. The band match brings them to the background's own level, scale by scale, and
// leaves the coarse layout (the clue a viewer searches for) as it is (at easy the clue at half
// the cell, Options::sharp_easy_clue, reaches into the coarsest band: the choice keeps a figure
// in its findability band). The other way too: a fill
// smoother than the background there (a smudge of fragments among sharp stones, grey blots on
// snow) gets its detail raised, at most kMaxGain times.
//
// On a crop C (the figure's box grown by kMargin, clamped), with G_s a Gaussian of standard
// deviation s (borders clamped) and s_0 .. s_3 = 0.7, 1.4, 2.8, 5.6 px (s_{-1} = 0: G_0 I = I),
// the bands of an image I are the differences of Gaussians
//     B_k(I) = G_{s_{k-1}} I - G_{s_k} I,   k = 0 .. 3,   I = G_{s_3} I + sum_k B_k(I).
// Over the figure's pixels F, with L the result's L* and L_b the background's L* (the pixels the
// figure covers, as they were):
//     g_k = min(kMaxGain, sqrt(sum_F B_k(L_b)^2 / sum_F B_k(L)^2))   (1 when the sum for L is 0),
// the gain that gives band k of the fill the background's energy there. Every colour channel c
// of every pixel p of F then becomes
//     I'_c(p) = I_c(p) - w(p) sum_k (1 - g_k) B_k(I_c)(p),
//     w(p) = clamp(2 (G_2 1_F)(p) - 1, 0, 1),
// a weight that is 1 deep inside the figure and falls to about 0.1 on its outline pixels, so the
// outline blend that ran before keeps its seam. Pixels outside F are never changed. Nothing
// changes when every g_k is within kMinChange of 1 (match_bands returns false).
//
// A gain cannot raise what a part of the fill does not have: a smooth blob in one part of the
// figure (the canyon's lion at easy: its dark mane filled from the shadowed water) has next to no
// detail to raise, and the other parts keep the figure's g_k near 1. With the background's colours
// given, the band match also carries the background's own detail over where the fill lacks it,
// part by part (the detail transfer). Per band k and figure pixel p, over the window Q(p) of side
// 2 floor(S / 2) + 1 px centred on p, S = max(8, ceil(longest side of the box / 16)) (about the
// cells of QualityScores::smooth_share; clamped to the crop), with e_r, e_b and e_c the sums over
// the figure's pixels in Q(p) of B_k(L)^2, B_k(L_b)^2 and B_k(L) B_k(L_b), the part takes a
// local gain
//     gamma_k(p) = g_k where g_k <= 1, else min(g_k, max(1, sqrt(e_b / e_r)))   (1 where e_r = 0)
// (a gain that raises the figure's detail raises no part beyond the background's energy there:
// with a smooth part pulling g_k up, the figure's other parts would otherwise come out busier
// than the background; on the mudstone at hard its 3x3 contrast came out 1.27 times the ring's
// where the background's is 1.06), and with e_f = gamma_k^2 e_r, c = gamma_k e_c the fill's
// energy and its cross sum with the background after that gain (c = max(0, gamma_k e_c): an
// anti-correlated part is taken as uncorrelated, so a_k falls to 0 as e_f nears e_b whatever
// the sign), a_k(p) is the share
// of the background's band that, added to the fill's, gives the part the background's energy
// there: the root of e_f + 2 a c + a^2 e_b = e_b,
//     a_k(p) = min(1, (sqrt(c^2 + e_b (e_b - e_f)) - c) / e_b)   (0 where e_f >= e_b),
// sqrt(1 - e_f / e_b) for a fill uncorrelated with the background, less for one that is a
// blurred copy of the background's own detail there (a smudge of the pieces the synthesis took
// from under the figure); the colour channels become
//     I'_c(p) = I_c(p) - w(p) (sum_k (1 - gamma_k(p)) B_k(I_c)(p) - sum_k a_k(p) B_k(I_b)(p)),
// with I_b the background's luma (0.2126 R + 0.7152 G + 0.0722 B of its sRGB values, the
// weights of L*'s Y): the detail comes over grey, so the background's colour edges there (the
// grey and orange of burnt bark) do not come into the fill's colours. Over the gallery's scenes,
// seeds 1-4, luma did as well as per channel or better: the bokeh at easy texture 3.63 -> 3.43,
// the meadow at easy 3.05 -> 2.98, every other mean within 0.02. The coarse layout (G_{s_3}) is
// the fill's still; a part whose detail is the background's energy or more is left as the
// gains make it (a_k = 0). The transfer runs only for a figure with a part that lacks much
// (transfer_shares): a window's worth of pixels missing half the background's energy or more.
// band_match_candidates() makes both candidates, the gains alone and with the transfer, from the
// same bands; the pipeline keeps the one that scores better (Session::choose_band_match).
#ifndef CAMO_DETAIL_BAND_MATCH_HPP
#define CAMO_DETAIL_BAND_MATCH_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/band_match.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

struct BandMatch {
    static constexpr int kBands = 4;
    static constexpr double kSigma[kBands] = {0.7, 1.4, 2.8, 5.6};
    static constexpr int kMargin = 18;          ///< crop margin: past 3 sigma of the coarsest Gaussian
    static constexpr double kMaxGain = 2.0;     ///< the most a band of the fill is raised
    static constexpr double kMinChange = 0.02;  ///< gains within this of 1: the fill is left as it is
    static constexpr double kLacking = 0.5;     ///< the detail transfer: the energy share a part lacks
    double gain[kBands] = {1, 1, 1, 1};
};

/// t[x] += g s[x] for x < n (apart arrays: the loop vectorises; each t[x] is summed as before).
inline void add_scaled(double* CAMO_RESTRICT t, const double* CAMO_RESTRICT s, double g, int n) {
    for (int x = 0; x < n; ++x) t[x] += g * s[x];
}

/// Separable Gaussian blur of a w x h grid, borders clamped (gaussian_taps(sigma)), into `out`.
inline void gauss_clamped(const std::vector<double>& in, int w, int h, double sigma, std::vector<double>& out,
                          std::vector<double>& tmp) {
    const std::vector<double> g = gaussian_taps(sigma);
    const int r = static_cast<int>(g.size() / 2);
    const std::size_t W = std::size_t(w);
    tmp.assign(in.size(), 0.0);
    out.assign(in.size(), 0.0);
    // per pixel the taps are summed from -r to r, in that order, in both passes (tap by tap over
    // the row, so the loops run over contiguous pixels; a sample past an edge is the edge's)
    for (int y = 0; y < h; ++y) {
        const double* row = in.data() + std::size_t(y) * W;
        double* t = tmp.data() + std::size_t(y) * W;
        for (int k = -r; k <= r; ++k) {
            const double gk = g[std::size_t(k + r)];
            const int lo = std::min(w, std::max(0, -k)), hi = std::max(lo, std::min(w, w - k));
            for (int x = 0; x < lo; ++x) t[x] += gk * row[0];
            if (hi > lo) add_scaled(t + lo, row + lo + k, gk, hi - lo);
            for (int x = hi; x < w; ++x) t[x] += gk * row[w - 1];
        }
    }
    for (int y = 0; y < h; ++y) {
        double* o = out.data() + std::size_t(y) * W;
        for (int k = -r; k <= r; ++k) {
            const double* t = tmp.data() + std::size_t(std::min(h - 1, std::max(0, y + k))) * W;
            const double gk = g[std::size_t(k + r)];
            add_scaled(o, t, gk, w);
        }
    }
}

/// Calls visit(k, band) for the bands B_0 .. B_3 of a w x h grid (see the top of this file),
/// one at a time: a band's storage is reused for the next, so the memory is 4 grids whatever
/// the number of bands.
template <class Visit>
void for_each_band(const std::vector<double>& v, int w, int h, Visit&& visit) {
    std::vector<double> prev = v, next, tmp, band(v.size());
    for (int k = 0; k < BandMatch::kBands; ++k) {
        gauss_clamped(v, w, h, BandMatch::kSigma[k], next, tmp);
        for (std::size_t i = 0; i < v.size(); ++i) band[i] = prev[i] - next[i];
        visit(k, band);
        prev.swap(next);
    }
}

/// The L* of `img` (sRGB, 3 channels) over `crop`, row-major.
inline std::vector<double> crop_luminance(const ConstImageView<std::uint8_t>& img, const Rect& crop) {
    std::vector<double> L(std::size_t(crop.w) * std::size_t(crop.h));
    for (int y = 0; y < crop.h; ++y)
        for (int x = 0; x < crop.w; ++x) {
            float lab[3];
            srgb8_to_lab(img.at(crop.x + x, crop.y + y, 0), img.at(crop.x + x, crop.y + y, 1),
                         img.at(crop.x + x, crop.y + y, 2), lab);
            L[std::size_t(y) * std::size_t(crop.w) + std::size_t(x)] = double(lab[0]);
        }
    return L;
}

/// Channel 0 of `lab` (L*) over `crop`, row-major.
inline std::vector<double> crop_luminance(const ConstImageView<float>& lab, const Rect& crop) {
    std::vector<double> L(std::size_t(crop.w) * std::size_t(crop.h));
    for (int y = 0; y < crop.h; ++y)
        for (int x = 0; x < crop.w; ++x)
            L[std::size_t(y) * std::size_t(crop.w) + std::size_t(x)] = double(lab.at(crop.x + x, crop.y + y, 0));
    return L;
}

/// The detail transfer's window sums (see the top of this file): per band and crop pixel, the
/// sums over the window Q(p) (of half side r) of B_k(L)^2 (fill), B_k(L_b)^2 (background) and
/// B_k(L) B_k(L_b) (cross) over the figure's pixels.
struct BandWindows {
    int r = 0;
    std::vector<std::vector<float>> fill, background, cross;
};

/// The sums of a w x h grid over the windows of side 2 r + 1 centred on each cell, clipped to
/// the grid (a summed-area table: the same sums in the same order on every target).
inline std::vector<double> window_sums(const std::vector<double>& v, int w, int h, int r) {
    const std::size_t W1 = std::size_t(w) + 1;
    std::vector<double> t(W1 * (std::size_t(h) + 1), 0.0);
    for (int y = 0; y < h; ++y) {
        double row = 0;
        for (int x = 0; x < w; ++x) {
            row += v[std::size_t(y) * std::size_t(w) + std::size_t(x)];
            t[std::size_t(y + 1) * W1 + std::size_t(x + 1)] = t[std::size_t(y) * W1 + std::size_t(x + 1)] + row;
        }
    }
    std::vector<double> out(v.size());
    for (int y = 0; y < h; ++y) {
        const std::size_t ya = std::size_t(std::max(0, y - r)), yb = std::size_t(std::min(h, y + r + 1));
        for (int x = 0; x < w; ++x) {
            const std::size_t xa = std::size_t(std::max(0, x - r)), xb = std::size_t(std::min(w, x + r + 1));
            out[std::size_t(y) * std::size_t(w) + std::size_t(x)] =
                (t[yb * W1 + xb] - t[ya * W1 + xb]) - (t[yb * W1 + xa] - t[ya * W1 + xa]);
        }
    }
    return out;
}

/// The band gains of figure `id` (the pixels where `key` is id; `bbox` holds them) of `img`
/// against the background L* `bg_lab` (channel 0) it covers, and the crop they are taken on;
/// with `windows`, the detail transfer's window energies too (from the same bands).
inline BandMatch band_gains(const ConstImageView<std::uint8_t>& img, const ConstImageView<float>& bg_lab,
                            const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox, Rect& crop,
                            BandWindows* windows = nullptr) {
    BandMatch bm;
    const int m = BandMatch::kMargin;
    const int x0 = std::max(0, bbox.x - m), y0 = std::max(0, bbox.y - m);
    const int x1 = std::min(img.width(), bbox.right() + m), y1 = std::min(img.height(), bbox.bottom() + m);
    crop = Rect{x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
    if (crop.empty()) return bm;
    const int w = crop.w, h = crop.h;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    std::vector<double> sq, cr;
    std::vector<std::vector<float>> fill_band;  // (windows: the fill's bands, for the cross sums)
    if (windows) {
        windows->r = smooth_cell_side(bbox) / 2;
        windows->fill.assign(BandMatch::kBands, {});
        windows->background.assign(BandMatch::kBands, {});
        windows->cross.assign(BandMatch::kBands, {});
        fill_band.assign(BandMatch::kBands, {});
        sq.resize(N);
        cr.resize(N);
    }
    // the result's L*, then the background's: each band's energy over the figure's pixels
    double e[2][BandMatch::kBands] = {};
    for (int which = 0; which < 2; ++which) {
        const std::vector<double> L = which == 0 ? crop_luminance(img, crop) : crop_luminance(bg_lab, crop);
        for_each_band(L, w, h, [&](int k, const std::vector<double>& b) {
            double s = 0;
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                    const bool in = key.at(x0 + x, y0 + y) == id;
                    if (in) s += b[i] * b[i];
                    if (!windows) continue;
                    sq[i] = in ? b[i] * b[i] : 0.0;
                    if (which == 1) cr[i] = in ? double(fill_band[std::size_t(k)][i]) * b[i] : 0.0;
                }
            e[which][k] = s;
            if (!windows) return;
            const std::size_t kk = std::size_t(k);
            const std::vector<double> ws = window_sums(sq, w, h, windows->r);
            (which == 0 ? windows->fill : windows->background)[kk].assign(ws.begin(), ws.end());
            if (which == 0) {
                fill_band[kk].assign(b.begin(), b.end());
            } else {
                const std::vector<double> wc = window_sums(cr, w, h, windows->r);
                windows->cross[kk].assign(wc.begin(), wc.end());
                fill_band[kk] = std::vector<float>();
            }
        });
    }
    for (int k = 0; k < BandMatch::kBands; ++k) {
        const double er = e[0][k], eb = e[1][k];
        bm.gain[k] = er > 0 ? std::min(BandMatch::kMaxGain, std::sqrt(eb / er)) : 1.0;
    }
    return bm;
}

/// The detail transfer's local gains gamma_k and shares a_k (see the top of this file) per band,
/// per pixel of a crop (gain 1 and share 0 outside the figure).
struct TransferShares {
    std::vector<std::vector<float>> gain, share;
};

/// transfer_shares() from the window sums `win` and the gains `bm` (`gains`: whether they are
/// applied at all, i.e. one is off 1 by more than kMinChange); `any` says whether the transfer is
/// worth a try: whether at least S^2 figure pixels (a window's worth) lack kLacking of the
/// background's energy or more, on the mean over the bands (mean over k of
/// max(0, 1 - gamma_k^2 e_r / e_b) >= kLacking).
inline TransferShares transfer_shares(const BandWindows& win, const BandMatch& bm, bool gains,
                                      const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox,
                                      const Rect& crop, bool& any) {
    const int w = crop.w, h = crop.h;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    TransferShares ts;
    ts.gain.assign(BandMatch::kBands, std::vector<float>(N, 1.0f));
    ts.share.assign(BandMatch::kBands, std::vector<float>(N, 0.0f));
    std::size_t lacking = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (key.at(crop.x + x, crop.y + y) != id) continue;
            const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
            double m = 0;
            for (int k = 0; k < BandMatch::kBands; ++k) {
                const std::size_t kk = std::size_t(k);
                // (a window sum of nothing may round below 0)
                const double eb = std::max(0.0, double(win.background[kk][i]));
                const double er = std::max(0.0, double(win.fill[kk][i]));
                // the figure's gain, but a raising one only up to the background's energy here
                double g = gains ? bm.gain[k] : 1.0;
                if (g > 1.0) g = er > 0 ? std::min(g, std::max(1.0, std::sqrt(eb / er))) : 1.0;
                const double ef = g * g * er, c = std::max(0.0, g * double(win.cross[kk][i]));
                double a = 0;
                if (eb > 0 && ef < eb) {  // the root of ef + 2 a c + a^2 eb = eb, at most 1
                    a = std::min(1.0, std::max(0.0, (std::sqrt(c * c + eb * (eb - ef)) - c) / eb));
                    m += 1.0 - ef / eb;
                }
                ts.gain[kk][i] = static_cast<float>(g);
                ts.share[kk][i] = static_cast<float>(a);
            }
            lacking += m >= BandMatch::kLacking * BandMatch::kBands;
        }
    const std::size_t S = std::size_t(smooth_cell_side(bbox));
    any = lacking >= S * S;
    return ts;
}

/// transfer_shares() of figure `id` of `img` against `bg_lab` for the gains `bm` (applied; the
/// window sums computed afresh).
inline TransferShares transfer_shares(const ConstImageView<std::uint8_t>& img, const ConstImageView<float>& bg_lab,
                                      const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox,
                                      const Rect& crop, const BandMatch& bm, bool& any) {
    BandWindows win;
    Rect c;
    band_gains(img, bg_lab, key, id, bbox, c, &win);
    if (!(c.x == crop.x && c.y == crop.y && c.w == crop.w && c.h == crop.h)) {  // (not band_gains' crop)
        any = false;
        return TransferShares();
    }
    return transfer_shares(win, bm, true, key, id, bbox, c, any);
}

/// Which of band_match_candidates()'s outputs were written.
struct BandMatchOutcome {
    bool gained = false;       ///< `gained` changed: a band's gain is off 1 by more than kMinChange
    bool moved = false;        ///< `moved` changed: a part of the figure lacked detail (the transfer ran)
    bool transferred = false;  ///< the transfer ran and `moved` was written
};

/// The band match's two candidates for figure `id` of `src` (3 channels; see the top of this
/// file) against the background's Lab `bg_lab`: into `gained` (if given) the gains alone, into
/// `moved` (if given, with the background's colours `bg_rgb`) the gains and the detail
/// transfer, written only when the transfer is worth a try (transfer_shares). Only the figure's
/// pixels are written; src may be either output (each channel of it is read before it is
/// written, `gained` first), and what changed is told against src.
inline BandMatchOutcome band_match_candidates(const ConstImageView<std::uint8_t>& src,
                                              const ConstImageView<float>& bg_lab,
                                              const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox,
                                              ImageView<std::uint8_t>* gained, ImageView<std::uint8_t>* moved,
                                              const ConstImageView<std::uint8_t>* bg_rgb) {
    BandMatchOutcome out;
    Rect crop;
    BandWindows win;
    const bool try_transfer = moved && bg_rgb;
    const BandMatch bm = band_gains(src, bg_lab, key, id, bbox, crop, try_transfer ? &win : nullptr);
    bool gains = false;
    for (double g : bm.gain) gains = gains || std::fabs(g - 1.0) > BandMatch::kMinChange;
    bool transfer = false;
    TransferShares ts;
    if (try_transfer && !crop.empty()) ts = transfer_shares(win, bm, gains, key, id, bbox, crop, transfer);
    win = BandWindows();
    const bool write_gained = gained && gains;
    if (!write_gained && !transfer) return out;
    const int w = crop.w, h = crop.h;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    std::vector<double> inside(N), wt, tmp;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            inside[std::size_t(y) * std::size_t(w) + std::size_t(x)] = key.at(crop.x + x, crop.y + y) == id ? 1.0 : 0.0;
    gauss_clamped(inside, w, h, 2.0, wt, tmp);
    for (std::size_t i = 0; i < N; ++i) wt[i] = inside[i] > 0 ? std::min(1.0, std::max(0.0, 2.0 * wt[i] - 1.0)) : 0.0;
    inside = std::vector<double>();  // (the weight is all that is needed of it now)
    tmp = std::vector<double>();
    std::vector<double> v(N), d(N), dm(transfer ? N : 0), t(transfer ? N : 0), vb(transfer ? N : 0);
    // writes dst = v - w d (the gains) or v - w (dm - t) (the transfer) over the figure's pixels
    // of channel c; true if one changed
    const auto write = [&](ImageView<std::uint8_t>& dst, int c, bool with_transfer) {
        bool changed = false;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                if (!(wt[i] > 0)) continue;
                const double dd = with_transfer ? dm[i] - t[i] : d[i];
                const std::uint8_t q = to_u8(static_cast<float>(v[i] - wt[i] * dd));
                changed = changed || q != std::uint8_t(v[i]);
                dst.at(crop.x + x, crop.y + y, c) = q;
            }
        return changed;
    };
    for (int c = 0; c < 3; ++c) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                v[std::size_t(y) * std::size_t(w) + std::size_t(x)] = double(src.at(crop.x + x, crop.y + y, c));
        // d = sum over k of (1 - g_k) B_k (none when every gain is within kMinChange of 1) and
        // dm the same with the local gains, the bands added in order; t = sum over k of
        // a_k B_k(I_b), I_b the background's luma
        std::fill(d.begin(), d.end(), 0.0);
        std::fill(dm.begin(), dm.end(), 0.0);
        if (gains)
            for_each_band(v, w, h, [&](int k, const std::vector<double>& b) {
                const double f = 1.0 - bm.gain[k];
                for (std::size_t i = 0; i < N; ++i)
                    if (wt[i] > 0) d[i] += f * b[i];
                if (!transfer) return;
                const std::vector<float>& g = ts.gain[std::size_t(k)];
                for (std::size_t i = 0; i < N; ++i)
                    if (wt[i] > 0) dm[i] += (1.0 - double(g[i])) * b[i];
            });
        if (transfer && c == 0) {  // (the same for every channel)
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const std::uint8_t* p = bg_rgb->px(crop.x + x, crop.y + y);
                    vb[std::size_t(y) * std::size_t(w) + std::size_t(x)] =
                        0.2126 * double(p[0]) + 0.7152 * double(p[1]) + 0.0722 * double(p[2]);
                }
            for_each_band(vb, w, h, [&](int k, const std::vector<double>& b) {
                const std::vector<float>& a = ts.share[std::size_t(k)];
                for (std::size_t i = 0; i < N; ++i)
                    if (wt[i] > 0) t[i] += double(a[i]) * b[i];
            });
        }
        if (write_gained) out.gained = write(*gained, c, false) || out.gained;
        if (transfer) out.moved = write(*moved, c, true) || out.moved;
    }
    out.transferred = transfer;
    return out;
}

/// The band match of figure `id` of `img` (3 channels; see the top of this file) against
/// the background's Lab `bg_lab`, with the detail transfer when the background's colours
/// `bg_rgb` (3 channels) are given and a part lacks detail. Returns whether any pixel was
/// changed (false: every band of the fill has the background's energy, within kMinChange, and
/// no part lacks much).
inline bool match_bands(ImageView<std::uint8_t> img, const ConstImageView<float>& bg_lab,
                        const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox,
                        const ConstImageView<std::uint8_t>* bg_rgb = nullptr) {
    const BandMatchOutcome o = band_match_candidates(img, bg_lab, key, id, bbox, &img, bg_rgb ? &img : nullptr, bg_rgb);
    return o.transferred ? o.moved : o.gained;  // (the transfer, when it ran, overwrote the gains)
}

}  // namespace detail
CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_BAND_MATCH_HPP
// #include "detail/pipeline_checks.hpp" (amalgamated)
// camo - validate(): every check of a scene and its options, and the memory estimate.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_PIPELINE_CHECKS_HPP
#define CAMO_DETAIL_PIPELINE_CHECKS_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/pipeline_checks.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

inline double estimate_peak_bytes(const Scene& scene, const Options& opt) {
    const double px = double(scene.background.width()) * double(scene.background.height());
    const double P = double(opt.synthesis.patch_size);
    const double rows = double(opt.synthesis.max_database_rows);
    const double database = rows * (P * P * 4.0) * 4.0 * 3.0;  // rows, their projections, k-means
    double figures = 0;
    for (const FigureSpec& f : scene.figures)
        figures += 12.0 * px + 16.0 * double(f.image.width()) * double(f.image.height());
    double trials = 0;
    const bool retry = opt.quality_scores && opt.texture_retry_below > 0 && !(opt.synthesis.texture_weight > 0);
    if (retry) trials += database + 13.0 * px;                              // the retry's database and second result
    if (opt.quality_scores && opt.seam_blend_by_score) trials += 7.0 * px;  // the trial blend's copies
    // the smooth-source penalty's window spreads and wanted spreads (4 bytes a pixel each), the
    // spreads' two summed-area tables of doubles (16) and the keep_smooth mask (1)
    if (opt.synthesis.smooth_penalty > 0 && opt.synthesis.smooth_below > 0 && !(opt.synthesis.texture_weight > 0))
        trials += 25.0 * px;
    if (opt.quality_scores && opt.band_match) {
        // the trial copy (two with the detail transfer), and the band match's 8 grids of doubles
        // on the crop of the largest figure (its box at any angle within its scaled diagonal, and
        // the margin; 15 with the transfer's shares, local gains and window sums)
        double crop = 0;
        for (const FigureSpec& f : scene.figures) {
            const double d = std::hypot(double(f.image.width()), double(f.image.height())) * std::fabs(f.at.scale) +
                             2.0 * detail::BandMatch::kMargin;
            crop = std::max(crop, std::min(px, d * d));
        }
        trials += opt.detail_transfer ? 6.0 * px + 120.0 * crop : 3.0 * px + 64.0 * crop;
    }
    if (opt.findability_scores) {
        // per figure and clue layout (two with Options::sharp_easy_clue) 17 bytes a box pixel,
        // and with the layout texture its shading's copy and weights (25), beside the reference
        // image
        const bool layout = opt.quality_scores && opt.layout_texture_scores;
        const double clues = opt.sharp_easy_clue ? 2.0 : 1.0;
        if (layout) trials += 3.0 * px;
        for (const FigureSpec& f : scene.figures) {
            const double d = std::hypot(double(f.image.width()), double(f.image.height())) * std::fabs(f.at.scale);
            const double box = std::min(px, d * d);
            figures += clues * 17.0 * box;
            if (layout) trials += clues * 25.0 * box;
        }
    }
    if (opt.scale_synthesis || opt.synthesis.structure_scale > 1 || opt.synthesis.map_sigma > 0) {
        // the coarse images (24 bytes a coarse pixel at f >= 2), the blurred and upsampled maps,
        // the full-resolution detail database and the blur's double planes
        trials += 6.0 * px + 8.0 * px + database + 16.0 * px;
    }
    return 100.0 * px + figures + database + trials + 24.0 * 1024 * 1024;
}

namespace detail {
inline bool valid_difficulty(Difficulty d) {
    return d == Difficulty::easy || d == Difficulty::medium || d == Difficulty::hard;
}

/// validate(): the synthesis options (those its stages check only after the work before them).
inline Status check_pipeline_synthesis(const Scene& scene, const Options& opt) {
    CAMO_DETAIL_CHECK(check(opt.synthesis, "synthesis"));
    const int P = opt.synthesis.patch_size;
    if (P > scene.background.width() || P > scene.background.height())
        return detail::error(Errc::invalid_argument, "synthesis.patch_size = ", P, " is larger than the ",
                             scene.background.width(), "x", scene.background.height(), " background");
    return Status();
}

/// A stage option the pipeline sets from an Options member of its own: left at its default it
/// takes that member's value; set to that same value it is kept; anything else is refused
/// (nothing the caller sets is silently replaced).
template <class T>
Status check_not_overridden(const char* field, const T& value, const T& default_value, const char* member,
                            const T& member_value) {
    if (value == default_value || value == member_value) return Status();
    return error(Errc::invalid_argument, field, " = ", value, " is not allowed: the pipeline sets it from ", member,
                 " = ", member_value, "; set ", member, " instead (or leave ", field, " at its default ", default_value,
                 ")");
}

/// validate(): the stage options the pipeline sets from its own members (check_not_overridden).
inline Status check_pipeline_overrides(const Options& opt) {
    const SegmentOptions seg;
    CAMO_DETAIL_CHECK(
        check_not_overridden("segmentation.levels", opt.segmentation.levels, seg.levels, "levels", opt.levels));
    CAMO_DETAIL_CHECK(check_not_overridden("figure_segmentation.levels", opt.figure_segmentation.levels, seg.levels,
                                           "levels", opt.levels));
    const SynthesisOptions syn;
    CAMO_DETAIL_CHECK(check_not_overridden("synthesis.seed", opt.synthesis.seed, syn.seed, "seed", opt.seed));
    const DistractorOptions dis;
    if (opt.distractors.ratio != dis.ratio)
        return error(Errc::invalid_argument, "distractors.ratio = ", num(opt.distractors.ratio),
                     " is not allowed: the pipeline sets each figure's share from the difficulty preset or from "
                     "distractor_ratio; set distractor_ratio instead (or leave distractors.ratio at its default ",
                     num(dis.ratio), ")");
    if (opt.distractors.seed != dis.seed)
        return error(Errc::invalid_argument, "distractors.seed = ", opt.distractors.seed,
                     " is not allowed: the pipeline derives each figure's distractor seed from seed; set seed "
                     "instead (or leave distractors.seed at its default ",
                     dis.seed, ")");
    return Status();
}

/// validate(): the segmentations' and later stages' options, prefixed with their Options member.
inline Status check_pipeline_stages(const Options& opt) {
    CAMO_DETAIL_CHECK(check_pipeline_overrides(opt));
    // the segmentations' options (their `levels` is Options::levels, checked below)
    CAMO_DETAIL_CHECK(check(opt.segmentation, "segmentation"));
    CAMO_DETAIL_CHECK(check(opt.figure_segmentation, "figure_segmentation"));
    // the later stages' own option checks, prefixed with the Options member they come from
    DistractorOptions d = opt.distractors;
    d.ratio = 0;  // (replaced per figure: Options::distractor_ratio or the difficulty's)
    CAMO_DETAIL_CHECK(check(d, "distractors"));
    if (opt.warp_background) CAMO_DETAIL_CHECK(check(opt.warp, "warp"));
    if (opt.quality_scores) CAMO_DETAIL_CHECK(check(opt.quality, "quality"));
    CAMO_DETAIL_CHECK(check(opt.hideability, "hideability"));
    CAMO_DETAIL_CHECK(detail::check_range("seam_blend_below", opt.seam_blend_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("texture_retry_below", opt.texture_retry_below, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("retry_texture_weight", opt.retry_texture_weight, 0.0, 1e3));
    if (opt.texture_retry_below > 0 && !(opt.retry_texture_weight > 0))
        return detail::error(
            Errc::invalid_argument, "retry_texture_weight = ", detail::num(opt.retry_texture_weight),
            " is not allowed with texture_retry_below = ", detail::num(opt.texture_retry_below),
            ": the retry keeps the texture energy, so it must be > 0 (or set texture_retry_below = 0)");
    return Status();
}

/// validate(): figure i of the scene.
inline Status check_pipeline_figure(const FigureSpec& f, std::size_t i, const Options& opt) {
    const std::string name = f.name.empty() ? detail::cat("figure ", i + 1) : f.name;
    CAMO_DETAIL_CHECK(detail::check_view(name.c_str(), f.image.cview()));
    CAMO_DETAIL_CHECK(
        detail::check_dims(name.c_str(), f.image.width(), f.image.height(), 4, sizeof(float), opt.context.limits));
    CAMO_DETAIL_CHECK(check_placement(f.at, name.c_str()));
    if (!std::isnan(f.lambda)) CAMO_DETAIL_CHECK(detail::check_range((name + " lambda").c_str(), f.lambda, 0.0, 1.0));
    if (f.has_difficulty && !detail::valid_difficulty(f.difficulty))
        return detail::error(Errc::invalid_argument, name, " difficulty = ", static_cast<int>(f.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    if (!f.critical.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view((name + "'s critical mask").c_str(), f.critical.cview()));
        CAMO_DETAIL_CHECK(
            detail::check_same_size(name.c_str(), f.image.cview(), "its critical mask", f.critical.cview()));
    }
    // the mask (or the alpha channel place_figure binarizes at 128) has a pixel inside
    std::size_t inside = 0;
    if (!f.mask.empty()) {
        CAMO_DETAIL_CHECK(detail::check_view((name + "'s mask").c_str(), f.mask.cview(), 1u << 1));
        CAMO_DETAIL_CHECK(detail::check_same_size(name.c_str(), f.image.cview(), "its mask", f.mask.cview()));
        inside = count_nonzero(f.mask.cview());
    } else {
        const int c = f.image.channels();
        if (c != 2 && c != 4)
            return detail::error(Errc::invalid_argument, name, " has ", c,
                                 " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
        for (int y = 0; y < f.image.height() && inside == 0; ++y)
            for (int x = 0; x < f.image.width(); ++x)
                if (f.image.at(x, y, c - 1) >= 128) {
                    ++inside;
                    break;
                }
    }
    if (inside == 0) return detail::error(Errc::empty_input, name, "'s mask has no pixel inside: nothing to hide");
    return Status();
}
}  // namespace detail

inline Status validate(const Scene& scene, const Options& opt) {
    CAMO_DETAIL_CHECK(detail::check_view("background", scene.background.cview(), (1u << 1) | (1u << 3) | (1u << 4)));
    CAMO_DETAIL_CHECK(detail::check_dims("background", scene.background.width(), scene.background.height(), 4,
                                         sizeof(float), opt.context.limits));
    if (scene.figures.empty())
        return detail::error(Errc::empty_input, "scene has no figure: add one with Scene::add_figure");
    if (!detail::valid_difficulty(opt.difficulty))
        return detail::error(Errc::invalid_argument, "difficulty = ", static_cast<int>(opt.difficulty),
                             " is not allowed: must be Difficulty::easy, medium or hard");
    CAMO_DETAIL_CHECK(detail::check_pipeline_synthesis(scene, opt));
    CAMO_DETAIL_CHECK(detail::check_pipeline_stages(opt));
    {
        const double need = estimate_peak_bytes(scene, opt);
        if (need > double(opt.context.limits.max_memory_bytes))
            return detail::error(Errc::limit_exceeded, "the ", scene.background.width(), "x", scene.background.height(),
                                 " background with ", scene.figures.size(), " figure(s) needs about ",
                                 detail::num(need / 1048576.0), " MB at its peak; the limit is ",
                                 detail::num(double(opt.context.limits.max_memory_bytes) / 1048576.0),
                                 " MB (Limits::max_memory_bytes)");
    }
    if (!std::isnan(opt.lambda)) CAMO_DETAIL_CHECK(detail::check_range("lambda", opt.lambda, 0.0, 1.0));
    if (!std::isnan(opt.distractor_ratio))
        CAMO_DETAIL_CHECK(detail::check_range("distractor_ratio", opt.distractor_ratio, 0.0, 1.0));
    if (!std::isnan(opt.balance)) CAMO_DETAIL_CHECK(detail::check_range("balance", opt.balance, 0.0, 1.0));
    if (!std::isnan(opt.findability_target))
        CAMO_DETAIL_CHECK(detail::check_range("findability_target", opt.findability_target, -1.0, 2.0));
    if (!std::isnan(opt.clue)) CAMO_DETAIL_CHECK(detail::check_range("clue", opt.clue, 0.0, 100.0));
    if (opt.max_tries < 1 || opt.max_tries > 32)
        return detail::error(Errc::invalid_argument, "max_tries = ", opt.max_tries,
                             " is not allowed: must be in [1, 32]");
    CAMO_DETAIL_CHECK(check(opt.findability, "findability"));
    if (opt.levels < 2 || opt.levels > 64)
        return detail::error(Errc::invalid_argument, "levels = ", opt.levels, " is not allowed: must be in [2, 64]");
    if (opt.k < 1) return detail::error(Errc::invalid_argument, "k = ", opt.k, " is not allowed: must be at least 1");
    if (opt.poisson_solver != PoissonSolver::ssor && opt.poisson_solver != PoissonSolver::multigrid)
        return detail::error(Errc::invalid_argument, "poisson_solver = ", static_cast<int>(opt.poisson_solver),
                             " is not allowed: must be PoissonSolver::ssor or PoissonSolver::multigrid");
    if (opt.outline_blend < 0 || opt.outline_blend > 64)
        return detail::error(Errc::invalid_argument, "outline_blend = ", opt.outline_blend,
                             " is not allowed: must be in [0, 64] pixels");
    if (scene.figures.size() > 255)
        return detail::error(Errc::invalid_argument, "scene has ", scene.figures.size(),
                             " figures: at most 255 fit the 8-bit answer key");
    for (std::size_t i = 0; i < scene.figures.size(); ++i)
        CAMO_DETAIL_CHECK(detail::check_pipeline_figure(scene.figures[i], i, opt));
    return Status();
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_PIPELINE_CHECKS_HPP
// #include "detail/outline_blend.hpp" (amalgamated)
// camo - the gradient-domain outline blend (Options::outline_blend).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_OUTLINE_BLEND_HPP
#define CAMO_DETAIL_OUTLINE_BLEND_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/outline_blend.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {
/// The outline blend of Options::outline_blend on `img` (3 channels): for the region pixels
/// within `band` pixels (4-neighbour steps) of a non-region pixel, solves Laplace(o) = 0 with
/// o = background - img across the outline (img taken from the region side) and o = 0 deeper
/// inside, and adds o. Pixels outside the band are untouched.
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                             PoissonSolver solver = PoissonSolver::ssor);
/// (works on the box around the region grown by one pixel: the same result, less memory)
/// `box`: the region's bounding box when the caller knows it (mask_bbox(region)).
inline void blend_outline(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                          const Rect* box = nullptr, PoissonSolver solver = PoissonSolver::ssor) {
    const Rect b = box ? *box : mask_bbox(region);
    if (b.empty()) return;
    const int x0 = std::max(0, b.x - 1), y0 = std::max(0, b.y - 1);
    const int x1 = std::min(img.width(), b.right() + 1), y1 = std::min(img.height(), b.bottom() + 1);
    blend_outline_in(img.sub(x0, y0, x1 - x0, y1 - y0), region.sub(x0, y0, x1 - x0, y1 - y0), band, solver);
}
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                             PoissonSolver solver) {
    const int W = img.width(), H = img.height();
    const std::size_t N = std::size_t(W) * std::size_t(H);
    std::vector<int> depth(N, 0);  // 4-neighbour steps to the nearest non-region pixel (0 outside)
    std::vector<std::size_t> frontier, next;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::size_t i = std::size_t(y) * std::size_t(W) + std::size_t(x);
            if (!region.at(x, y)) continue;
            depth[i] = band + 1;
            const bool edge = (x > 0 && !region.at(x - 1, y)) || (x + 1 < W && !region.at(x + 1, y)) ||
                              (y > 0 && !region.at(x, y - 1)) || (y + 1 < H && !region.at(x, y + 1));
            if (edge) {
                depth[i] = 1;
                frontier.push_back(i);
            }
        }
    for (int d = 2; d <= band && !frontier.empty(); ++d) {
        next.clear();
        for (std::size_t i : frontier) {
            const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4; ++k) {
                if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
                const std::size_t j = std::size_t(ny[k]) * std::size_t(W) + std::size_t(nx[k]);
                if (depth[j] > d) {
                    depth[j] = d;
                    next.push_back(j);
                }
            }
        }
        frontier.swap(next);
    }
    Mask bandm = image_like<std::uint8_t>(region, 1, 0);
    std::size_t nb = 0;
    for (std::size_t i = 0; i < N; ++i)
        if (depth[i] >= 1 && depth[i] <= band) {
            bandm.storage()[i] = 255;
            ++nb;
        }
    if (nb == 0) return;
    const PoissonSystem sys = poisson_system(bandm.cview());
    std::vector<double> guide(N, 0.0), bnd(N, 0.0);
    std::array<std::vector<double>, 3> b, x;
    for (int c = 0; c < 3; ++c) {
        // boundary values of the offset: outside the region, background minus the mean of its
        // region neighbours; deeper inside, 0
        std::fill(bnd.begin(), bnd.end(), 0.0);
        for (int y = 0; y < H; ++y)
            for (int xx = 0; xx < W; ++xx) {
                if (region.at(xx, y)) continue;
                double sum = 0;
                int n = 0;
                const int nx[4] = {xx - 1, xx + 1, xx, xx}, ny[4] = {y, y, y - 1, y + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H || !region.at(nx[k], ny[k])) continue;
                    sum += img.at(nx[k], ny[k], c);
                    ++n;
                }
                if (n) bnd[std::size_t(y) * std::size_t(W) + std::size_t(xx)] = double(img.at(xx, y, c)) - sum / n;
            }
        poisson_rhs(sys, guide, bnd, b[std::size_t(c)], x[std::size_t(c)]);
    }
    // (each channel's offset reads only its own channel: the three are solved together, each
    // lane the bits of its own poisson_solve)
    (void)poisson_solve_lanes<3>(solver, sys, {&b[0], &b[1], &b[2]}, {&x[0], &x[1], &x[2]}, 2000, 1e-6);
    for (int c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < sys.pixel.size(); ++k) {
            const int p = sys.pixel[k];
            std::uint8_t& v = img.at(p % W, p / W, c);
            v = to_u8(static_cast<float>(double(v) + x[std::size_t(c)][k]));
        }
}

/// The seam blend of Options::seam_blend on `img` (3 channels), whose region pixels were
/// copied from `source` (the background) at the pixels in `provenance` (y*width+x, -1 outside
/// the region): over all region pixels, the offset o minimising the sum over 4-neighbour pairs
/// (p, q) of
///     (o_p - o_q - (t_pq - (img_p - img_q)))^2,
///     t_pq = img_p - img_q                          inside one pasted piece (same source offset),
///     t_pq = (step of p's piece + step of q's) / 2  across a join or the outline,
/// where a piece's step is the source's own difference across the same edge at the piece's place
/// (outside the region, q's piece is the background itself), with o = 0 outside the region, is
/// added (a Poisson equation, Perez et al. 2003). The joins then carry the texture's own steps
/// instead of the jump between two pieces: on a smooth background (bokeh) the blocky patchwork
/// goes, and the texture inside every piece stays.
inline void blend_seams(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region,
                        const ConstImageView<std::int32_t>& provenance, const ConstImageView<std::uint8_t>& source,
                        PoissonSolver solver = PoissonSolver::ssor) {
    const int W = img.width(), H = img.height();
    const PoissonSystem sys = poisson_system(region);
    const std::size_t n = sys.pixel.size();
    if (n == 0) return;
    auto src_of = [&](int x, int y) {  // the source pixel of (x, y): its provenance, or itself outside
        return region.at(x, y) ? int(provenance.at(x, y)) : y * W + x;
    };
    auto value = [&](int s, int c) { return double(source.at(s % W, s / W, std::min(c, source.channels() - 1))); };
    const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
    std::array<std::vector<double>, 3> bs, xs;
    for (int c = 0; c < 3; ++c) {
        std::vector<double>& b = bs[std::size_t(c)];
        std::vector<double>& x = xs[std::size_t(c)];
        b.assign(n, 0.0);
        x.assign(n, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            const int p = sys.pixel[k], px = p % W, py = p / W, sp = src_of(px, py);
            double sum = 0;
            for (int j = 0; j < 4; ++j) {
                const int qx = px + dx[j], qy = py + dy[j];
                if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
                const int sq = src_of(qx, qy);
                const int spx = sp % W + dx[j], spy = sp / W + dy[j];  // p's piece, one step on
                const int sqx = sq % W - dx[j], sqy = sq / W - dy[j];  // q's piece, one step back
                if (spx == sq % W && spy == sq / W) continue;          // one piece: t = img_p - img_q
                const bool a_in = spx >= 0 && spy >= 0 && spx < W && spy < H;
                const bool b_in = sqx >= 0 && sqy >= 0 && sqx < W && sqy < H;
                double t = 0;
                int m = 0;
                if (a_in) {
                    t += value(sp, c) - value(spy * W + spx, c);
                    ++m;
                }
                if (b_in) {
                    t += value(sqy * W + sqx, c) - value(sq, c);
                    ++m;
                }
                if (m) t /= m;
                sum += t - (double(img.at(px, py, c)) - double(img.at(qx, qy, c)));
            }
            b[k] = sum;
        }
    }
    // (each channel's right-hand side reads only its own channel: solved together, each lane the
    // bits of its own poisson_pcg)
    (void)poisson_solve_lanes<3>(solver, sys, {&bs[0], &bs[1], &bs[2]}, {&xs[0], &xs[1], &xs[2]}, 4000, 1e-6);
    for (int c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < n; ++k) {
            const int p = sys.pixel[k];
            std::uint8_t& v = img.at(p % W, p / W, c);
            v = to_u8(static_cast<float>(double(v) + xs[std::size_t(c)][k]));
        }
}
}  // namespace detail

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_OUTLINE_BLEND_HPP
// #include "detail/key_features.hpp" (amalgamated)
// camo - the automatic key features (Options::auto_critical).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_KEY_FEATURES_HPP
#define CAMO_DETAIL_KEY_FEATURES_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/key_features.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

/// The figure's distinguishing features (Options::auto_critical): its interior segments (not
/// touching the outline) of at most 6% of its pixels whose mean L* differs from a neighbour's by
/// at least max(6, 0.4 x the largest such difference) L*, the most contrasted first, until they
/// cover a quarter of the figure, plus the segments they enclose (all of whose neighbours are
/// chosen: the core of a mouth inside its rim); grown by max(2, 3% of sqrt(area)) pixels and kept
/// inside the figure. Empty if none qualifies.
inline Mask auto_critical(const FigureLuminance& fl, const Mask& figure_mask) {
    const Segmentation& sg = fl.segmentation;
    const std::size_t n = sg.size();
    const int W = figure_mask.width(), H = figure_mask.height();
    std::size_t total = 0;
    for (const Segment& s : sg.segments) total += s.pixels;
    std::vector<double> step(n, 0.0);  // the strongest mean L* step to a neighbour
    for (const StandoutEdge& e : fl.graph.standout) {
        const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
        const double d = std::fabs(double(sg.segments[a].mean_L) - double(sg.segments[b].mean_L));
        step[a] = std::max(step[a], d);
        step[b] = std::max(step[b], d);
    }
    // segments touching the outline (or the image border) are not features
    std::vector<std::uint8_t> edge(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const Rect b = sg.segments[i].bbox;
        for (int y = b.y; y < b.bottom() && !edge[i]; ++y)
            for (int x = b.x; x < b.right(); ++x) {
                if (sg.labels.at(x, y) != std::int32_t(i)) continue;
                const bool out = x == 0 || y == 0 || x == W - 1 || y == H - 1 || !figure_mask.at(x - 1, y) ||
                                 !figure_mask.at(x + 1, y) || !figure_mask.at(x, y - 1) || !figure_mask.at(x, y + 1);
                if (out) {
                    edge[i] = 1;
                    break;
                }
            }
    }
    std::vector<double> contrast(n, 0.0);
    const double small = 0.06 * double(total);
    double top = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (edge[i] || double(sg.segments[i].pixels) > small) continue;
        contrast[i] = step[i];
        top = std::max(top, contrast[i]);
    }
    const double need = std::max(6.0, 0.4 * top);
    std::vector<std::size_t> pick;
    for (std::size_t i = 0; i < n; ++i)
        if (contrast[i] >= need && sg.segments[i].pixels > 0) pick.push_back(i);
    std::stable_sort(pick.begin(), pick.end(), [&](std::size_t a, std::size_t b) { return contrast[a] > contrast[b]; });
    std::vector<std::uint8_t> chosen(n, 0);
    std::size_t covered = 0;
    Rect box;
    for (std::size_t i : pick) {
        if (double(covered) >= 0.25 * double(total)) break;
        chosen[i] = 1;
        const Rect b = sg.segments[i].bbox;
        if (covered == 0) {
            box = b;
        } else {
            const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
            box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
        }
        covered += sg.segments[i].pixels;
    }
    if (covered == 0) return Mask();
    // the interior segments all of whose neighbours are chosen
    for (bool grew = true; grew;) {
        grew = false;
        std::vector<int> open(n, 0), any(n, 0);
        for (const StandoutEdge& e : fl.graph.standout) {
            const std::size_t a = std::size_t(e.i), b = std::size_t(e.j);
            any[a] = any[b] = 1;
            if (!chosen[b]) open[a] = 1;
            if (!chosen[a]) open[b] = 1;
        }
        for (std::size_t i = 0; i < n; ++i)
            if (!chosen[i] && !edge[i] && any[i] && !open[i] && double(sg.segments[i].pixels) <= small) {
                chosen[i] = 1;
                grew = true;
                const Rect b = sg.segments[i].bbox;
                const int x0 = std::min(box.x, b.x), y0 = std::min(box.y, b.y);
                box = Rect{x0, y0, std::max(box.right(), b.right()) - x0, std::max(box.bottom(), b.bottom()) - y0};
            }
    }
    Mask crit = image_like<std::uint8_t>(figure_mask, 1, 0);
    const int g = std::max(2, static_cast<int>(std::lround(0.03 * std::sqrt(double(total)))));
    for (int y = box.y; y < box.bottom(); ++y)
        for (int x = box.x; x < box.right(); ++x) {
            const std::int32_t id = sg.labels.at(x, y);
            if (id < 0 || !chosen[std::size_t(id)]) continue;
            for (int v = std::max(0, y - g); v <= std::min(H - 1, y + g); ++v)
                for (int u = std::max(0, x - g); u <= std::min(W - 1, x + g); ++u)
                    if (figure_mask.at(u, v)) crit.at(u, v) = 255;
        }
    return crit;
}

}  // namespace detail

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_KEY_FEATURES_HPP
// #include "detail/session_prepare.hpp" (amalgamated)
// camo - Session::create()'s steps: colour, placement, segmentation, background warp, the figures' graphs.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_SESSION_PREPARE_HPP
#define CAMO_DETAIL_SESSION_PREPARE_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/session_prepare.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

inline LuminanceOptions luminance_options(const PresetChoice& c, const Options& o) {
    LuminanceOptions lo;
    lo.lambda = c.balanced ? c.balance : c.lambda;
    lo.balanced = c.balanced;
    lo.local_area = o.local_area;
    lo.stretch = o.stretch;
    lo.local_labels = o.local_labels;
    lo.graph.k = o.k;
    lo.segmentation = o.figure_segmentation;
    lo.segmentation.levels = o.levels;
    return lo;
}

inline std::string figure_name(const FigureSpec& f, std::size_t i) {
    return f.name.empty() ? detail::cat("figure ", i + 1) : f.name;
}
/// Writes figure i (1-based value i + 1) into the answer key; an already marked pixel is an
/// overlap error naming both figures.
inline Status mark_figure(Mask& key, const PlacedFigure& pf, std::size_t i, const Scene& scene) {
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
            if (!pf.mask.at(x, y)) continue;
            if (const int other = key.at(x, y))
                return error(Errc::overlap, figure_name(scene.figures[i], i), " overlaps ",
                             figure_name(scene.figures[std::size_t(other - 1)], std::size_t(other - 1)),
                             " (first shared pixel at ", x, ", ", y, "): figures must not cover the same pixels");
            key.at(x, y) = static_cast<std::uint8_t>(i + 1);
        }
    return Status();
}

}  // namespace detail

inline Status Session::prepare() {
    detail::Progress progress(&opt_.context.progress);
    detail::StageClock clock;
    W_ = scene_->background.width();
    H_ = scene_->background.height();
    CAMO_DETAIL_CHECK(prepare_colour(progress, clock));
    CAMO_DETAIL_CHECK(prepare_placement(progress, clock));
    SegmentOptions so = opt_.segmentation;
    so.levels = opt_.levels;
    CAMO_DETAIL_CHECK(prepare_segmentation(progress, clock, so));
    CAMO_DETAIL_CHECK(prepare_figures(progress, clock));
    bg_L_ = Image<float>();  // not needed by the runs
    for (PlacedFigure& pf : placed_) pf.rgb = Image<std::uint8_t>();
    scene_ = nullptr;
    return Status();
}

inline Status Session::prepare_colour(detail::Progress& progress, detail::StageClock& clock) {
    const int W = W_, H = H_;
    const ConstImageView<std::uint8_t> bg = scene_->background.cview();
    // (validate() checked W x H against opt_.context.limits; every image of that size below is allocated
    // with them, not with the default Limits)
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_ASSIGN(bg_rgb_, detail::create_image<std::uint8_t>(W, H, 3, 0, lim));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) bg_rgb_.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);

    // colour
    CAMO_DETAIL_CHECK(progress.report("colour", 0.0));
    CAMO_DETAIL_ASSIGN(bg_lab_, detail::to_lab_impl(bg_rgb_.cview(), opt_.context));
    CAMO_DETAIL_ASSIGN(bg_L_, detail::create_image<float>(W, H, 1, 0.0f, lim));
    for (std::size_t i = 0; i < bg_L_.storage().size(); ++i) bg_L_.storage()[i] = bg_lab_.storage()[3 * i];
    prepare_ms_.push_back({"colour", clock.lap()});
    return Status();
}

inline Status Session::prepare_placement(detail::Progress& progress, detail::StageClock& clock) {
    const Scene& scene = *scene_;
    const int W = W_, H = H_;
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_CHECK(progress.report("placement", 0.0));
    CAMO_DETAIL_ASSIGN(region_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    CAMO_DETAIL_ASSIGN(answer_key_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf,
                           detail::place_figure_impl(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(), lim));
        CAMO_DETAIL_CHECK(detail::mark_figure(answer_key_, pf, i, scene));
        Mask crit;
        if (!f.critical.empty()) {
            // the critical mask resampled like the figure's colours, thresholded at half
            Mask fm;
            if (f.mask.empty()) {
                CAMO_DETAIL_ASSIGN(fm, detail::binarize_impl(f.image.cview(), f.image.channels() - 1, 128, lim));
            } else {
                fm = Image<std::uint8_t>::copy_of(f.mask.cview());
            }
            PlacedFigure pc;
            CAMO_DETAIL_ASSIGN(
                pc, detail::place_figure_impl(f.critical.cview(), fm.cview(), f.at, W, H, name.c_str(), lim));
            CAMO_DETAIL_ASSIGN(crit, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) crit.at(x, y) = (pf.mask.at(x, y) && pc.rgb.at(x, y, 0) >= 128) ? 255 : 0;
        }
        critical_.push_back(std::move(crit));
        placed_.push_back(std::move(pf));
        FigureSpec settings;
        settings.at = f.at;
        settings.has_difficulty = f.has_difficulty;
        settings.difficulty = f.difficulty;
        settings.lambda = f.lambda;
        settings.name = name;
        specs_.push_back(std::move(settings));
    }
    for (std::size_t k = 0; k < region_.storage().size(); ++k)
        region_.storage()[k] = answer_key_.storage()[k] ? 255 : 0;
    region_box_ = mask_bbox(region_.cview());
    for (const PlacedFigure& pf : placed_) outlines_.push_back(trace_outline(pf.mask.cview(), 1.0));
    prepare_ms_.push_back({"placement", clock.lap()});
    return Status();
}

inline Status Session::prepare_segmentation(detail::Progress& progress, detail::StageClock& clock,
                                            const SegmentOptions& so) {
    // segmentation: the whole background (for the patch database), then cropped by the figures
    const int W = W_, H = H_;
    const Limits& lim = opt_.context.limits;
    CAMO_DETAIL_CHECK(progress.report("segmentation", 0.0));
    CAMO_DETAIL_ASSIGN(bg_full_,
                       detail::segment_impl(bg_L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt_.context));
    warp_.assign(placed_.size(), {false, {0.0, 0.0}});
    if (opt_.warp_background) CAMO_DETAIL_CHECK(prepare_warp(progress, clock, so));
    Mask outside;
    CAMO_DETAIL_ASSIGN(outside, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
    for (std::size_t i = 0; i < outside.storage().size(); ++i) outside.storage()[i] = region_.storage()[i] ? 0 : 255;
    CAMO_DETAIL_ASSIGN(bg_seg_,
                       detail::segment_impl(bg_L_.cview(), outside.cview(), so, &bg_full_.quant, opt_.context));
    CAMO_DETAIL_ASSIGN(bg_map_, detail::create_image<float>(W, H, 1, 0.0f, lim));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t id = bg_full_.labels.at(x, y);
            bg_map_.at(x, y) = id >= 0 ? bg_full_.segments[std::size_t(id)].value : bg_L_.at(x, y);
        }
    prepare_ms_.push_back({"segmentation", clock.lap()});
    return Status();
}

inline Status Session::prepare_warp(detail::Progress& progress, detail::StageClock& clock, const SegmentOptions& so) {
    // background contours the figures protrude across bend around them (paper Figure 9)
    bool any = false;
    std::vector<std::pair<Vec2, Vec2>> handles;
    const BackgroundWarpOptions& wo = opt_.warp;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("background warp", double(i) / double(placed_.size())));
        BackgroundWarp bw;
        CAMO_DETAIL_ASSIGN(
            bw, detail::warp_background_impl(bg_rgb_.cview(), bg_full_, placed_[i].mask.cview(), wo, opt_.context));
        warp_[i] = {!bw.window.empty(), {bw.crossing_before, bw.crossing_after}};
        if (bw.window.empty()) continue;
        any = true;
        for (std::size_t h = 0; h < bw.moved; ++h) handles.push_back({bw.from[h], bw.to[h]});
        bg_rgb_ = std::move(bw.warped);
        CAMO_DETAIL_ASSIGN(bg_lab_, detail::to_lab_impl(bg_rgb_.cview(), opt_.context));
        for (std::size_t k = 0; k < bg_L_.storage().size(); ++k) bg_L_.storage()[k] = bg_lab_.storage()[3 * k];
        CAMO_DETAIL_ASSIGN(
            bg_full_, detail::segment_impl(bg_L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt_.context));
    }
    if (any && opt_.stage_images) {
        warp_stage_ = Image<std::uint8_t>::copy_of(bg_rgb_.cview());
        for (const auto& h : handles) {
            detail::draw_line(warp_stage_.view(), h.first.x, h.first.y, h.second.x, h.second.y, 1.0, Rgb{255, 60, 60});
            detail::fill_disc(warp_stage_.view(), h.second.x, h.second.y, 1.5, Rgb{255, 220, 0});
        }
    }
    prepare_ms_.push_back({"background warp", clock.lap()});
    return Status();
}

inline Status Session::prepare_figures(detail::Progress& progress, detail::StageClock& clock) {
    // the figures' segmentations and luminance graphs (independent of lambda)
    critical_auto_.assign(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("graph", double(i) / double(placed_.size())));
        LuminanceOptions lo = detail::luminance_options(choose_preset(specs_[i], opt_), opt_);
        Image<float> fig_L;
        CAMO_DETAIL_ASSIGN(fig_L, detail::to_luminance_impl(placed_[i].rgb.cview(), opt_.context));
        FigureLuminance fl;
        const ConstImageView<float> bg_L = bg_L_.cview();
        CAMO_DETAIL_ASSIGN(fl, detail::prepare_luminance_impl(fig_L.cview(), placed_[i].mask.cview(), bg_seg_, lo,
                                                              opt_.context, opt_.textured_labels ? &bg_L : nullptr));
        if (opt_.quality_scores) {
            // what the scores need of the figure's mask and own L* (the context keeps only its crop)
            QualityContext ctx;
            CAMO_DETAIL_ASSIGN(
                ctx, QualityContext::try_create(placed_[i].mask.cview(), fig_L.cview(), opt_.quality, opt_.context));
            CAMO_DETAIL_CHECK(ctx.try_set_background(bg_rgb_.cview()));  // its own numbers, for the ratios
            quality_.push_back(std::move(ctx));
        }
        if (critical_[i].empty() && opt_.auto_critical) {
            critical_[i] = detail::auto_critical(fl, placed_[i].mask);
            critical_auto_[i] = 1;
        }
        find_.emplace_back();
        clue_.emplace_back();
        layout_ref_.emplace_back();
        cells_box_.emplace_back();
        cells_L_.emplace_back();
        if (opt_.findability_scores) CAMO_DETAIL_CHECK(prepare_findability(i, fig_L));
        {
            // can the background hide it here at all? (its texture at the figure's feature scale)
            double hv = 0;
            CAMO_DETAIL_ASSIGN(hv, detail::hideability_at_impl(bg_L_.cview(), placed_[i].bbox, opt_.hideability));
            hide_.push_back(hv);
            if (hv < opt_.hideability.min_hideability)
                prepare_warnings_.push_back(
                    specs_[i].name + " sits where the background cannot hide it (hideability " + detail::num(hv) +
                    " < " + detail::num(opt_.hideability.min_hideability) +
                    ": too little texture at the figure's scale of " +
                    detail::num(detail::hideability_scale(placed_[i].bbox.w, placed_[i].bbox.h, opt_.hideability)) +
                    " px); its shape or the fill's joins will show: choose a busier place (camo search)");
        }
        if (fl.low_contrast)
            prepare_warnings_.push_back(
                specs_[i].name + " has low luminance contrast (" + detail::num(fl.contrast) +
                " L* between its 5th and 95th percentiles): it may end up either fully hidden or "
                "plainly visible (the paper's stated limitation)");
        critical_count_.push_back(critical_[i].empty() ? 0 : count_nonzero(critical_[i].cview()));
        feature_share_.push_back(double(critical_count_.back()) /
                                 double(std::max<std::size_t>(1, count_nonzero(placed_[i].mask.cview()))));
        prepared_.push_back(std::move(fl));
        if (!critical_[i].empty()) {  // (the synthesis keeps them at full resolution)
            const int W = bg_rgb_.width(), H = bg_rgb_.height();
            const Limits& lim = opt_.context.limits;
            if (detail_.empty()) {
                CAMO_DETAIL_ASSIGN(detail_, detail::create_image<std::uint8_t>(W, H, 1, 0, lim));
            }
            const Rect& b = placed_[i].bbox;  // (a critical mask lies in its figure)
            for (int y = b.y; y < b.bottom(); ++y)
                for (int x = b.x; x < b.right(); ++x)
                    if (critical_[i].at(x, y)) detail_.at(x, y) = 255;
        }
    }
    prepare_ms_.push_back({"graph", clock.lap()});
    return Status();
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_SESSION_PREPARE_HPP
// #include "detail/difficulty_loop.hpp" (amalgamated)
// camo - the closed loop of difficulty as a target: the findability context, the map clue and the pixel clue.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_DIFFICULTY_LOOP_HPP
#define CAMO_DETAIL_DIFFICULTY_LOOP_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/difficulty_loop.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

inline Status Session::prepare_findability(std::size_t i, const Image<float>& fig_L) {
    const PlacedFigure& pf = placed_[i];
    FindabilityContext ctx;
    CAMO_DETAIL_ASSIGN(ctx,
                       FindabilityContext::create_impl(pf.mask.cview(), fig_L.cview(), opt_.findability, opt_.context));
    if (ctx.flat()) {
        prepare_warnings_.push_back(specs_[i].name +
                                    " has no findability score: its L* is flat at the figure's scale (" +
                                    detail::num(ctx.cell()) + " px cells), there is no layout to find or to keep");
        return Status();
    }
    CAMO_DETAIL_CHECK(ctx.set_base_impl(bg_L_.cview()));
    // the two ends: the background alone, and the figure pasted into it (in place, then undone)
    Findability none, pasted;
    CAMO_DETAIL_ASSIGN(none, ctx.score_impl(bg_L_.cview()));
    std::vector<float> keep;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) {
                keep.push_back(bg_L_.at(x, y));
                bg_L_.at(x, y) = fig_L.at(x, y);
            }
    Expected<Findability> top = ctx.score_impl(bg_L_.cview());  // (returns its error: bg_L_ is restored below)
    std::size_t k = 0;
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) bg_L_.at(x, y) = keep[k++];
    if (!top.ok()) return top.status();
    pasted = top.value();
    ctx.calibrate(none.prominence, pasted.prominence);
    if (!(pasted.prominence - none.prominence > 0.5))
        prepare_warnings_.push_back(specs_[i].name +
                                    ": its luminance layout hardly stands out even pasted as is (prominence " +
                                    detail::num(pasted.prominence) + " against " + detail::num(none.prominence) +
                                    " for the background alone): the findability scale is unreliable for it");
    // the clue at the findability cell, and at half of it tapering over one cell
    // (Options::sharp_easy_clue; not below detail::sharp_clue_min_sigma)
    std::array<ClueLayout, 2> cl;
    const double c = double(ctx.cell());
    CAMO_DETAIL_ASSIGN(cl[0], ClueLayout::create(pf.mask.cview(), fig_L.cview(), c, 2.0 * c));
    if (opt_.sharp_easy_clue && 0.5 * c >= detail::sharp_clue_min_sigma) {
        CAMO_DETAIL_ASSIGN(cl[1], ClueLayout::create(pf.mask.cview(), fig_L.cview(), 0.5 * c, c));
    }
    {
        // the clue stays within the background's own L* around the figure (2nd..98th percentile
        // of the pixels outside it within a quarter of its size): no foreign black or white
        const int m = std::max(4, std::max(pf.bbox.w, pf.bbox.h) / 4);
        const int x0 = std::max(0, pf.bbox.x - m), y0 = std::max(0, pf.bbox.y - m);
        const int x1 = std::min(W_, pf.bbox.right() + m), y1 = std::min(H_, pf.bbox.bottom() + m);
        std::vector<std::size_t> hist(1001, 0);
        std::size_t n = 0;
        double sl = 0, sll = 0, sa = 0, sla = 0, sb = 0, slb = 0;  // least squares of a*, b* on L*
        for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
                if (region_.at(x, y)) continue;
                const double v = std::min(100.0, std::max(0.0, double(bg_L_.at(x, y))));
                ++hist[std::size_t(v * 10.0 + 0.5)];
                ++n;
                const float* lab = bg_lab_.px(x, y);
                sl += lab[0];
                sll += double(lab[0]) * lab[0];
                sa += lab[1];
                sla += double(lab[0]) * lab[1];
                sb += lab[2];
                slb += double(lab[0]) * lab[2];
            }
        const double N = double(n), var = N > 1 ? sll - sl * sl / N : 0.0;
        if (var > 1e-6 * N)
            for (ClueLayout& one : cl) one.set_chroma_slopes((sla - sl * sa / N) / var, (slb - sl * sb / N) / var);
        if (n > 0) {
            std::size_t acc = 0;
            int p2 = -1, p98 = -1;
            for (int b = 0; b <= 1000; ++b) {
                acc += hist[std::size_t(b)];
                if (p2 < 0 && double(acc) >= 0.02 * double(n)) p2 = b;
                if (p98 < 0 && double(acc) >= 0.98 * double(n)) p98 = b;
            }
            for (ClueLayout& one : cl) one.set_range(p2 / 10.0, p98 / 10.0);
        }
    }
    if (!critical_[i].empty())
        for (ClueLayout& one : cl) one.set_features(critical_[i].cview());
    cells_box_[i] = ctx.cells_box(cl[0].box());  // (both clues have the figure's box)
    {
        const Rect& P = cells_box_[i];
        cells_L_[i].resize(std::size_t(P.w) * std::size_t(P.h));
        for (int y = 0; y < P.h; ++y)
            for (int x = 0; x < P.w; ++x)
                cells_L_[i][std::size_t(y) * std::size_t(P.w) + std::size_t(x)] = bg_L_.at(P.x + x, P.y + y);
    }
    find_[i] = std::move(ctx);
    clue_[i] = std::move(cl);
    if (opt_.layout_texture_scores)
        for (std::size_t s = 0; s < 2; ++s)
            if (!clue_[i][s].empty()) layout_ref_[i][s] = detail::layout_reference(clue_[i][s], bg_rgb_.cview());
    return Status();
}

inline std::size_t Session::clue_kind(std::size_t i) const {
    const bool easy = figure_difficulty(specs_[i], opt_) == Difficulty::easy;
    return !clue_[i][1].empty() && easy && !(hide_[i] < opt_.seam_blend_below) ? 1 : 0;
}

inline Status Session::map_clue(std::size_t i, const PresetChoice& choice, Image<float>& target) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue(i);
    const DifficultyPreset& p = choice.preset;
    const Rect& P = cells_box_[i];
    const std::vector<float>& levels = bg_full_.quant.values;
    if (levels.empty() || P.empty()) return Status();
    // predicted L* of a pixel: the background's, moved by the change of its map level
    auto level_of = [&](double v) {
        float best = levels[0];
        for (float l : levels)
            if (std::fabs(double(l) - v) < std::fabs(double(best) - v)) best = l;
        return best;
    };
    std::vector<double> sums0;
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb_impl(bg_rgb_.cview(), Rect{}));  // the background's own cells
    std::vector<double> sums;
    auto predict = [&](double delta) -> Expected<double> {
        sums = sums0;
        fc.replace_sums(
            sums,
            [&](int x, int y) {
                const double L = cells_L_[i][std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)];
                if (!placed_[i].mask.at(x, y)) return L;
                const double t = target.at(x, y), moved = level_of(t + cl.offset(x, y, delta));
                return L + (moved - double(bg_map_.at(x, y)));
            },
            P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums_impl(sums));
        return f.normalised;
    };
    // regula falsi on the predicted findability over delta in [-own, 3 own + 10]
    const double own = cl.own_amplitude();
    double lo = -own, hi = 3.0 * own + 10.0, flo = 0, fhi = 0, f0 = 0;
    CAMO_DETAIL_ASSIGN(f0, predict(0.0));
    // a figure meant to be found at once keeps the layout its map already has: taken out of the
    // map it also loses its rank (the mudstone's dog: 0.61 at rank 433 after synthesis), and the
    // pixel clue then puts back more than was taken out
    if (p.rank > 0 && f0 >= p.target) return Status();
    double best = 0.0;
    if (std::fabs(f0 - p.target) > 0.05) {
        if (f0 < p.target) {
            lo = 0.0;
            flo = f0;
            CAMO_DETAIL_ASSIGN(fhi, predict(hi));
        } else {
            hi = 0.0;
            fhi = f0;
            CAMO_DETAIL_ASSIGN(flo, predict(lo));
        }
        best = f0 < p.target ? hi : lo;
        if ((flo - p.target) * (fhi - p.target) <= 0) {
            for (int k = 0; k < 6; ++k) {
                double d = 0.5 * (lo + hi);
                if (fhi - flo > 1e-6) d = lo + (p.target - flo) / (fhi - flo) * (hi - lo);
                d = std::min(hi - 0.1 * (hi - lo), std::max(lo + 0.1 * (hi - lo), d));
                double fd = 0;
                CAMO_DETAIL_ASSIGN(fd, predict(d));
                best = d;
                if (std::fabs(fd - p.target) <= 0.05) break;
                if (fd < p.target)
                    lo = d, flo = fd;
                else
                    hi = d, fhi = fd;
            }
        }
    }
    if (best == 0.0) return Status();
    const PlacedFigure& pf = placed_[i];
    for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
        for (int x = pf.bbox.x; x < pf.bbox.right(); ++x)
            if (pf.mask.at(x, y)) target.at(x, y) = level_of(double(target.at(x, y)) + cl.offset(x, y, best));
    return Status();
}

inline std::string Session::clue_warning(std::size_t i, const PresetChoice& choice, double a, const Findability& f,
                                         int need) const {
    const DifficultyPreset& p = choice.preset;
    const char* why =
        need > 0 ? "even at the largest clue amplitude the background around it varies as much at the figure's "
                   "scale as the figure's own layout: try another place (camo search) or a larger figure"
                 : "even with its layout taken out, the background at that place already carries it: try another "
                   "place or a harder figure";
    return detail::cat(specs_[i].name, ": ", choice.name, " wants a normalised findability in [",
                       detail::num(p.band_low), ", ", detail::num(p.band_high), "]",
                       p.rank > 0 ? " at rank 1" : (p.rank < 0 ? " below rank 1" : ""), "; reached ",
                       detail::num(f.normalised), " at rank ", f.rank, " (clue ", detail::num(a), " L*): ", why);
}

inline Status Session::choose_clue(std::size_t i, const PresetChoice& choice, Image<std::uint8_t>& img,
                                   FigureReport& fr, std::vector<std::string>& warnings) {
    const FindabilityContext& fc = find_[i];
    const ClueLayout& cl = clue(i);
    const DifficultyPreset& p = choice.preset;
    const ClueLayout::Measure ms = cl.measure(img.cview());
    const double beta = ms.amplitude;
    fr.clue_before = fr.clue_after = beta;
    fr.clue_sigma = cl.sigma();
    fr.closed_loop = choice.closed_loop;
    if (!choice.closed_loop) {
        if (std::isfinite(opt_.clue)) {
            cl.apply(img.cview(), img.view(), opt_.clue - beta, &ms);
            fr.clue_after = opt_.clue;
        }
        return Status();
    }
    fr.band_low = p.band_low;
    fr.band_target = p.target;
    fr.band_high = p.band_high;
    fr.band_rank = p.rank;
    struct Try {
        double a;
        Findability f;
        int need;  // +1: findable too little, -1: too much, 0: in the band
    };
    auto need = [&](const Findability& f) {
        if (f.normalised < p.band_low || (p.rank > 0 && f.rank > 1)) return 1;
        if (f.normalised > p.band_high || (p.rank < 0 && f.rank == 1)) return -1;
        return 0;
    };
    // each try changes only the L* of the cells around the figure: their pixels' L* are
    // converted once, the try shifts them (ClueLayout::shifted) and scores the grid
    std::vector<double> sums0;
    CAMO_DETAIL_ASSIGN(sums0, fc.sums_rgb_impl(img.cview(), region_box_));
    const Rect P = fc.cells_box(cl.box());
    std::vector<double> Lp(std::size_t(P.w) * std::size_t(P.h));
    for (int y = 0; y < P.h; ++y)
        for (int x = 0; x < P.w; ++x) {
            const std::uint8_t* q = img.px(P.x + x, P.y + y);
            float lab[3];
            srgb8_to_lab(q[0], q[1], q[2], lab);
            Lp[std::size_t(y) * std::size_t(P.w) + std::size_t(x)] = lab[0];
        }
    int tries = 0;
    std::vector<double> sums;
    auto eval = [&](double a) -> Expected<Try> {
        sums = sums0;
        const double delta = a - beta;
        fc.replace_sums(
            sums,
            [&](int x, int y) {
                return cl.shifted(x, y, Lp[std::size_t(y - P.y) * std::size_t(P.w) + std::size_t(x - P.x)], delta, &ms);
            },
            P);
        Findability f;
        CAMO_DETAIL_ASSIGN(f, fc.score_sums_impl(sums));
        ++tries;
        return Try{a, f, need(f)};
    };
    // the direction of the next try: +1 more clue, -1 less, 0 done. The search does not stop at
    // the first try inside the band but goes on to within clue_tolerance of the target: any clue
    // beyond what the band needs shows at first glance (an easy figure accepted at 0.78 instead of
    // 0.64 cost the gallery 3% immersion)
    auto dir = [&](const Try& x) {
        if (x.need != 0) return x.need;
        if (std::fabs(x.f.normalised - p.target) <= detail::clue_tolerance) return 0;
        return x.f.normalised < p.target ? 1 : -1;
    };
    std::vector<Try> seen;
    Try t;
    CAMO_DETAIL_ASSIGN(t, eval(beta));
    seen.push_back(t);
    const double a_max = std::max(beta, 2.5 * cl.own_amplitude() + 10.0);
    if (dir(t) != 0 && tries < opt_.max_tries) {
        Try lo = t, hi = t;
        bool bracketed = true;
        if (dir(t) > 0) {
            CAMO_DETAIL_ASSIGN(hi, eval(a_max));
            seen.push_back(hi);
            bracketed = dir(hi) <= 0;
        } else {
            // below the synthesis' own amplitude, down to an inverted layout of half the figure's
            // (a small negative amplitude is noise, not a visible negative)
            CAMO_DETAIL_ASSIGN(lo, eval(std::min(0.0, beta) - 0.5 * cl.own_amplitude()));
            seen.push_back(lo);
            bracketed = dir(lo) >= 0;
        }
        t = seen.back();
        while (bracketed && dir(t) != 0 && tries < opt_.max_tries) {
            // regula falsi on the normalised findability, kept off the bracket's ends
            const double span = hi.a - lo.a, df = hi.f.normalised - lo.f.normalised;
            double a = lo.a + 0.5 * span;
            if (df > 1e-6) a = lo.a + (p.target - lo.f.normalised) / df * span;
            a = std::min(hi.a - 0.1 * span, std::max(lo.a + 0.1 * span, a));
            CAMO_DETAIL_ASSIGN(t, eval(a));
            seen.push_back(t);
            if (dir(t) > 0) lo = t;
            if (dir(t) < 0) hi = t;
        }
        if (dir(t) != 0) {
            // the closest try: in the right rank first, then in the band, then nearest the target
            auto cost = [&](const Try& x) {
                const bool rank_ok = !((p.rank > 0 && x.f.rank > 1) || (p.rank < 0 && x.f.rank == 1));
                return (rank_ok ? 0.0 : 10.0) + (x.need != 0 ? 1.0 : 0.0) + std::fabs(x.f.normalised - p.target);
            };
            t = seen.front();
            for (const Try& x : seen)
                if (cost(x) < cost(t)) t = x;
        }
    }
    fr.findability_tries = tries;
    cl.apply(img.cview(), img.view(), t.a - beta, &ms);
    fr.clue_after = t.a;
    if (t.need != 0) warnings.push_back(clue_warning(i, choice, t.a, t.f, t.need));
    return Status();
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_DIFFICULTY_LOOP_HPP
// #include "detail/stage_images.hpp" (amalgamated)
// camo - the stage images (Options::stage_images) and the answer overlay.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_STAGE_IMAGES_HPP
#define CAMO_DETAIL_STAGE_IMAGES_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/stage_images.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {

inline Image<std::uint8_t> grey_map(const ConstImageView<float>& m, const ConstImageView<std::uint8_t>& region,
                                    std::uint8_t outside) {
    Image<std::uint8_t> out = image_like<std::uint8_t>(m, 3, outside);
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!region.empty() && !region.at(x, y)) continue;
            const std::uint8_t v = to_u8(m.at(x, y) * 2.55f);
            std::uint8_t* p = out.px(x, y);
            p[0] = p[1] = p[2] = v;
        }
    return out;
}

}  // namespace detail

inline Status Session::add_stage_images(const Image<float>& target, SynthesisResult& sr, Result& res) const {
    const int W = W_, H = H_;
    const ConstImageView<std::uint8_t> bg = bg_rgb_.cview();
    auto add = [&](const char* name, Image<std::uint8_t> img) {
        res.stages.push_back(StageImage{name, std::move(img)});
    };
    if (!warp_stage_.empty()) add("00_background_warped", Image<std::uint8_t>::copy_of(warp_stage_.cview()));
    add("01_background_quantized", detail::grey_map(bg_map_.cview(), ConstImageView<std::uint8_t>(), 0));
    add("02_background_segments", false_colour(bg_seg_));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        const std::string p = "03_figure" + detail::num(double(i + 1));
        const Segmentation& fs = prepared_[i].segmentation;
        Image<float> own;
        CAMO_DETAIL_ASSIGN(own, detail::create_image<float>(W, H, 1, 0.0f, opt_.context.limits));
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const std::int32_t id = fs.labels.at(x, y);
                if (id >= 0) own.at(x, y) = fs.segments[std::size_t(id)].value;
            }
        res.stages.push_back({p + "_quantized", detail::grey_map(own.cview(), placed_[i].mask.cview(), 0)});
        res.stages.push_back({p + "_segments", false_colour(fs)});
        res.stages.push_back({p + "_graph", draw_luminance_graph(bg, prepared_[i], bg_seg_)});
        if (!critical_[i].empty()) {
            // the key features kept clear of distractors (red) over the figure's quantized map
            Image<std::uint8_t> crit = Image<std::uint8_t>::copy_of(res.stages[res.stages.size() - 3].image.cview());
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    if (critical_[i].at(x, y)) {
                        std::uint8_t* d = crit.px(x, y);
                        d[0] = 255;
                        d[1] = static_cast<std::uint8_t>(d[1] / 2);
                        d[2] = static_cast<std::uint8_t>(d[2] / 2);
                    }
            res.stages.push_back({p + "_critical", std::move(crit)});
        }
    }
    add("04_optimised_map", detail::grey_map(target.cview(), ConstImageView<std::uint8_t>(), 0));
    add("05_scaffold", std::move(sr.scaffold));
    add("06_seams", std::move(sr.seams));
    Image<std::uint8_t> prov;  // source x in red, source y in green
    CAMO_DETAIL_ASSIGN(prov, detail::create_image<std::uint8_t>(W, H, 3, 0, opt_.context.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::int32_t p = res.provenance.at(x, y);
            std::uint8_t* d = prov.px(x, y);
            if (p < 0) {
                d[0] = d[1] = d[2] = static_cast<std::uint8_t>(res.image.at(x, y, 0) / 4);
                continue;
            }
            d[0] = static_cast<std::uint8_t>(255 * (p % W) / std::max(1, W - 1));
            d[1] = static_cast<std::uint8_t>(255 * (p / W) / std::max(1, H - 1));
            d[2] = 128;
        }
    add("06_provenance", std::move(prov));
    add("07_result", Image<std::uint8_t>::copy_of(res.image.cview()));
    return Status();
}

/// The result dimmed, each figure outlined and numbered (for people checking the answer).
inline Image<std::uint8_t> answer_overlay(const Result& r) {
    Image<std::uint8_t> out = Image<std::uint8_t>::copy_of(r.image.cview());
    for (auto& v : out.storage()) v = static_cast<std::uint8_t>(v * 2 / 5);
    ImageView<std::uint8_t> ov = out.view();
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            if (r.answer_key.at(x, y)) {
                const std::uint8_t* s = r.image.px(x, y);
                std::uint8_t* d = out.px(x, y);
                for (int c = 0; c < 3; ++c) d[c] = s[c];
            }
    for (const FigureKey& k : r.figures) {
        const Rgb c = Rgb{255, 220, 0};
        for (std::size_t i = 0; i < k.outline.size(); ++i) {
            const Vec2 a = k.outline[i], b = k.outline[(i + 1) % k.outline.size()];
            detail::draw_line(ov, a.x, a.y, b.x, b.y, 2.0, c);
        }
        detail::draw_number(ov, k.bbox.x, std::max(0, k.bbox.y - 14), k.id, 2, c);
    }
    return out;
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_STAGE_IMAGES_HPP
// #include "detail/session_run.hpp" (amalgamated)
// camo - Session::run()'s steps: luminance, distractors, synthesis, outline blend, difficulty loop, scores.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_SESSION_RUN_HPP
#define CAMO_DETAIL_SESSION_RUN_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/session_run.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

inline Expected<Result> Session::run() { return detail::raise(run_impl()); }

inline Expected<Result> Session::run_impl() {
    detail::Progress progress(&opt_.context.progress);
    detail::StageClock clock;
    Result res;
    Report& rep = res.report;
    const double pre_ms = start_report(rep);
    Image<float> target = Image<float>::copy_of(bg_map_.cview());
    CAMO_DETAIL_CHECK(run_luminance(progress, target, rep));
    rep.timings_ms.push_back({"luminance", clock.lap()});
    SynthesisResult sr;
    CAMO_DETAIL_CHECK(mark_keep_smooth());
    CAMO_DETAIL_ASSIGN(sr, run_synthesis(target, clock, rep));
    CAMO_DETAIL_CHECK(retry_smooth_fills(sr, target, clock, rep, progress));
    CAMO_DETAIL_CHECK(blend_smooth_figures(sr, rep, clock));
    CAMO_DETAIL_CHECK(blend_outlines(sr, rep, clock, progress));
    CAMO_DETAIL_CHECK(run_difficulty(progress, clock, sr.image, rep));
    CAMO_DETAIL_CHECK(match_bands_where_better(sr, rep, clock, progress));
    CAMO_DETAIL_CHECK(run_quality(progress, clock, sr.image, rep));

    // result
    res.image = std::move(sr.image);
    res.provenance = std::move(sr.provenance);
    res.answer_key = Image<std::uint8_t>::copy_of(answer_key_.cview());
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        FigureKey k;
        k.id = int(i + 1);
        k.bbox = placed_[i].bbox;
        k.outline = outlines_[i];
        res.figures.push_back(std::move(k));
    }
    if (opt_.stage_images) CAMO_DETAIL_CHECK(add_stage_images(target, sr, res));
    res.target_map = std::move(target);
    rep.timings_ms.push_back({"composite", clock.lap()});
    rep.total_ms = pre_ms + clock.total();
    CAMO_DETAIL_CHECK(progress.report("done", 1.0));
    first_run_ = false;
    return res;
}

inline double Session::start_report(Report& rep) const {
    rep.width = W_;
    rep.height = H_;
    rep.seed = opt_.seed;
    double pre_ms = 0;
    if (first_run_)
        for (const auto& t : prepare_ms_) {
            rep.timings_ms.push_back(t);
            pre_ms += t.second;
        }
    rep.background_segments = bg_seg_.size();
    rep.background_levels = bg_full_.quant.values;
    rep.warnings = prepare_warnings_;
    return pre_ms;
}

namespace detail {
/// The share of a figure's pixels its key features (critical mask) must reach for
/// Options::scale_synthesis to blur the map by half the cell at easy: a face's eyes, nose and
/// mouth are 11-17% of it, an animal's eyes and markings 0-5% (the gallery's figures).
constexpr double feature_rich_share = 0.08;
}  // namespace detail

/// Figure i is at easy and its key features are a large share of it (a face's eyes, nose and
/// mouth): the map at half the cell (synthesis_options) and smooth sources kept (keep_smooth).
inline bool Session::feature_rich_at_easy(std::size_t i) const {
    return figure_difficulty(specs_[i], opt_) == Difficulty::easy && feature_share_[i] >= detail::feature_rich_share;
}

/// The synthesis options of a run (the stage's, with the pipeline's seed and stage images).
inline SynthesisOptions Session::synthesis_options() const {
    SynthesisOptions syo = opt_.synthesis;
    syo.seed = opt_.seed;
    syo.stage_images = opt_.stage_images && opt_.synthesis.stage_images;
    if (opt_.scale_synthesis && syo.structure_scale == 1 && !(syo.map_sigma > 0) && !placed_.empty()) {
        // the findability cell of the smallest figure (FindabilityContext's c, before max_work)
        int c = std::numeric_limits<int>::max();
        // (a figure at easy whose key features are a large share of it, a face's eyes, nose and
        // mouth: the map at half the cell, so the layout around them stays)
        bool features = false;
        for (std::size_t i = 0; i < placed_.size(); ++i) {
            const Rect& b = placed_[i].bbox;
            c = std::min(c, std::max(1, (std::max(b.w, b.h) + opt_.findability.cells - 1) / opt_.findability.cells));
            features = features || feature_rich_at_easy(i);
        }
        const int P = syo.patch_size;
        const int side = std::min(bg_rgb_.width(), bg_rgb_.height());
        int f = std::min(4, 3 * c / P);
        while (f > 1 && side / f < 2 * P) --f;  // the coarse background holds the patches
        if (f >= 3) {  // (at f <= 2 the sample's and the bokeh's fills came out worse, see Options)
            syo.structure_scale = f;
            syo.map_sigma = features ? 0.5 * c : double(c);
        }
    }
    return syo;
}

inline SynthesisInput Session::synthesis_input(const Image<float>& target) const {
    SynthesisInput sin;
    sin.background_rgb = bg_rgb_.cview();
    sin.background_lab = bg_lab_.cview();
    sin.background_map = bg_map_.cview();
    sin.target_map = target.cview();
    sin.region = region_.cview();
    if (!detail_.empty()) sin.detail = detail_.cview();
    if (!keep_smooth_.empty()) sin.keep_smooth = keep_smooth_.cview();
    return sin;
}

/// SynthesisInput::keep_smooth of this run: the pixels of the figures at easy whose key features
/// are a large share of them (a face is found by its smooth skin and dark, flat eyes: the face
/// judge found 15 of 21 faces at easy with the smooth-source penalty on them, 18 without).
/// Empty when there are none.
inline Status Session::mark_keep_smooth() {
    std::vector<std::uint8_t> keep(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        keep[i] = feature_rich_at_easy(i);
        any = any || keep[i];
    }
    keep_smooth_ = Mask();
    if (!any) return Status();
    CAMO_DETAIL_ASSIGN(keep_smooth_, detail::create_image<std::uint8_t>(W_, H_, 1, 0, opt_.context.limits));
    for (std::size_t k = 0; k < keep_smooth_.storage().size(); ++k) {
        const std::uint8_t id = answer_key_.storage()[k];
        keep_smooth_.storage()[k] = id > 0 && keep[std::size_t(id) - 1] ? 255 : 0;
    }
    return Status();
}

/// Per figure: its place is smooth (hideability below seam_blend_below).
inline std::vector<std::uint8_t> Session::smooth_places() const {
    std::vector<std::uint8_t> smooth(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) smooth[i] = hide_[i] < opt_.seam_blend_below;
    return smooth;
}

/// 255 on the pixels of the figures with which[i] set (by the answer key), 0 elsewhere.
inline Expected<Mask> Session::figures_mask(const std::vector<std::uint8_t>& which) const {
    Mask part;
    CAMO_DETAIL_ASSIGN(part, detail::create_image<std::uint8_t>(W_, H_, 1, 0, opt_.context.limits));
    for (int y = region_box_.y; y < region_box_.bottom(); ++y)
        for (int x = region_box_.x; x < region_box_.right(); ++x) {
            const int id = answer_key_.at(x, y);
            if (id > 0 && which[std::size_t(id - 1)]) part.at(x, y) = 255;
        }
    return part;
}

/// dst takes src's values on the pixels of the figures with which[i] set (same size and channels).
template <class T>
inline void Session::take_figures(Image<T>& dst, const Image<T>& src, const std::vector<std::uint8_t>& which) const {
    for (int y = region_box_.y; y < region_box_.bottom(); ++y)
        for (int x = region_box_.x; x < region_box_.right(); ++x) {
            const int id = answer_key_.at(x, y);
            if (id > 0 && which[std::size_t(id - 1)])
                for (int c = 0; c < dst.channels(); ++c) dst.at(x, y, c) = src.at(x, y, c);
        }
}

inline Status Session::blend_smooth_figures(SynthesisResult& sr, Report& rep, detail::StageClock& clock) {
    // the seam blend, for the figures placed where the background is smooth
    const std::vector<std::uint8_t> smooth = smooth_places();
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        rep.figures[i].seam_blended = smooth[i] != 0;
        any = any || smooth[i];
    }
    if (!any) return Status();
    Mask part;
    CAMO_DETAIL_ASSIGN(part, figures_mask(smooth));
    detail::blend_seams(sr.image.view(), part.cview(), sr.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    rep.timings_ms.push_back({"seam blend", clock.lap()});
    return Status();
}

/// The worse of a figure's texture and outline against the background's own, each over its bound
/// (issue #18: 1.3 and 1.15): below 1 both are met.
inline double texture_outline_excess(double texture, double outline) { return std::max(texture / 1.3, outline / 1.15); }
inline double texture_outline_excess(const QualityScores& q) {
    return texture_outline_excess(q.texture_ratio, q.outline_ratio);
}

/// texture_outline_excess() with the texture read for its grain too: at the scales of grain (1
/// and 2 px) the figure's mean 3x3 contrast against the ring's, over the background's own (r),
/// counts as a texture ratio of max(r, 1 / r). The LBP codes of the texture measure are blind to
/// a fill with the background's patterns and less of its contrast: on the mudstone at hard a
/// grey haze over the dog's head and tail (3x3 contrast 0.77 of the background's own at 1 px)
/// scored 1.05 there. (Not the coarser scales: there the contrast is the figure's layout, which
/// at easy is meant to show.) Plus QualityScores::smooth_share: the whole figure's measures
/// average a hazy part away, and a fill whose haze the detail transfer takes out can read worse
/// to the LBP codes (the mudstone at medium, seed 1: 1.11 -> 1.27, scikit-image's LBP agreeing,
/// 0.91 -> 1.33) while the haze is what shows at first glance: a tenth of its cells smooth
/// costs 0.1. The band match chooses by this.
inline double grain_excess(const QualityScores& q) {
    double t = q.texture_ratio;
    for (const TextureScale& s : q.scales)
        if (s.block <= 2 && s.background_contrast > 0) {  // (a flat fill: contrast 0, as 1e3)
            const double r = s.contrast / s.background_contrast;
            t = std::max(t, r > 1e-3 ? std::max(r, 1.0 / r) : 1e3);
        }
    return texture_outline_excess(t, q.outline_ratio) + q.smooth_share;
}

/// A synthesis result's image as the run would finish it before the difficulty loop: the seam
/// blend for the figures on smooth places (seam_blend_below), then the outline blend.
inline Expected<Image<std::uint8_t>> Session::finished_copy(const SynthesisResult& r) const {
    Image<std::uint8_t> img;
    CAMO_DETAIL_ASSIGN(img, detail::create_image<std::uint8_t>(W_, H_, 3, 0, opt_.context.limits));
    std::copy(r.image.storage().begin(), r.image.storage().end(), img.storage().begin());
    const std::vector<std::uint8_t> smooth = smooth_places();
    if (std::find(smooth.begin(), smooth.end(), std::uint8_t(1)) != smooth.end()) {
        Mask part;
        CAMO_DETAIL_ASSIGN(part, figures_mask(smooth));
        detail::blend_seams(img.view(), part.cview(), r.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    }
    if (opt_.outline_blend > 0)
        detail::blend_outline(img.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
    return img;
}

inline Status Session::retry_smooth_fills(SynthesisResult& sr, const Image<float>& target, detail::StageClock& clock,
                                          Report& rep, detail::Progress& progress) {
    if (!(opt_.texture_retry_below > 0) || !opt_.quality_scores || opt_.synthesis.texture_weight > 0) return Status();
    // the figures whose fill is smoother than the background around them
    std::vector<std::uint8_t> smooth(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        TextureScale t;  // (the finest scale only: a whole score took 1.6 G instructions at 2048^2)
        CAMO_DETAIL_ASSIGN(t, quality_[i].try_finest_scale(sr.image.cview()));
        if (t.block == 0) continue;
        smooth[i] = t.background_contrast > 0 && t.contrast < opt_.texture_retry_below * t.background_contrast;
        any = any || smooth[i];
    }
    if (!any) {
        rep.timings_ms.push_back({"texture retry", clock.lap()});  // (the scores it took to know)
        return Status();
    }
    CAMO_DETAIL_CHECK(progress.report("texture retry", 0.0));
    Context quiet = opt_.context;  // (the database and synthesis stages have reported already)
    quiet.progress = nullptr;
    SynthesisOptions syo = synthesis_options();
    syo.texture_weight = opt_.retry_texture_weight;
    const SynthesisInput sin = synthesis_input(target);
    if (!retry_db_valid_ || !detail::check_database_fits("", retry_db_, sin, syo).ok()) {
        CAMO_DETAIL_ASSIGN(retry_db_, detail::build_patch_database_impl(sin, syo, quiet));
        retry_db_valid_ = true;
    }
    SynthesisResult again;
    CAMO_DETAIL_ASSIGN(again, detail::synthesize_impl(sin, syo, &retry_db_, quiet));
    // both compared as the run goes on with them: blended where it would blend them
    Image<std::uint8_t> a, b;
    CAMO_DETAIL_ASSIGN(a, finished_copy(sr));
    CAMO_DETAIL_ASSIGN(b, finished_copy(again));
    std::vector<std::uint8_t> take(placed_.size(), 0);
    bool taken = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!smooth[i]) continue;
        QualityScores qa, qb;
        CAMO_DETAIL_ASSIGN(qa, quality_[i].try_score(a.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        CAMO_DETAIL_ASSIGN(qb, quality_[i].try_score(b.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        take[i] = texture_outline_excess(qb) < texture_outline_excess(qa);
        rep.figures[i].texture_retried = take[i] != 0;
        taken = taken || take[i];
    }
    if (taken) {  // the retried figures' pixels, provenance and stage images from the retry
        take_figures(sr.image, again.image, take);
        take_figures(sr.provenance, again.provenance, take);
        if (!sr.scaffold.empty() && !again.scaffold.empty()) {
            take_figures(sr.scaffold, again.scaffold, take);
            take_figures(sr.seams, again.seams, take);
        }
    }
    CAMO_DETAIL_CHECK(progress.report("texture retry", 1.0));
    rep.timings_ms.push_back({"texture retry", clock.lap()});
    return Status();
}

inline Status Session::blend_outlines(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                      detail::Progress& progress) {
    // the figures the seam blend may still help: scored with and without it (seam_blend_by_score)
    bool any = false;
    for (const FigureReport& f : rep.figures) any = any || !f.seam_blended;
    const bool by_score = opt_.seam_blend_by_score && opt_.quality_scores && any;
    Image<std::uint8_t> unblended;
    if (by_score) unblended = Image<std::uint8_t>::copy_of(sr.image.cview());
    if (opt_.outline_blend > 0) {
        CAMO_DETAIL_CHECK(progress.report("blend", 0.0));
        detail::blend_outline(sr.image.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
        rep.timings_ms.push_back({"blend", clock.lap()});
    }
    if (!by_score) return Status();
    CAMO_DETAIL_CHECK(blend_where_better(sr, unblended, rep));
    rep.timings_ms.push_back({"seam blend test", clock.lap()});
    return Status();
}

inline Status Session::blend_where_better(SynthesisResult& sr, const Image<std::uint8_t>& unblended, Report& rep) {
    // the seam blend over every figure not blended yet, then the outline blend as on the result
    std::vector<std::uint8_t> trial(placed_.size(), 0);
    for (std::size_t i = 0; i < placed_.size(); ++i) trial[i] = !rep.figures[i].seam_blended;
    Mask part;
    CAMO_DETAIL_ASSIGN(part, figures_mask(trial));
    Image<std::uint8_t> blended = Image<std::uint8_t>::copy_of(unblended.cview());
    detail::blend_seams(blended.view(), part.cview(), sr.provenance.cview(), bg_rgb_.cview(), opt_.poisson_solver);
    if (opt_.outline_blend > 0)
        detail::blend_outline(blended.view(), region_.cview(), opt_.outline_blend, &region_box_, opt_.poisson_solver);
    // per figure: the one nearer the background's own texture and outline
    std::vector<std::uint8_t> take(placed_.size(), 0);
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!trial[i]) continue;
        QualityScores a, b;
        CAMO_DETAIL_ASSIGN(a, quality_[i].try_score(sr.image.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        CAMO_DETAIL_ASSIGN(b, quality_[i].try_score(blended.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        take[i] = texture_outline_excess(b) < texture_outline_excess(a);
        rep.figures[i].seam_blended = take[i] != 0;
        any = any || take[i];
    }
    if (any) take_figures(sr.image, blended, take);
    return Status();
}

inline Status Session::match_bands_where_better(SynthesisResult& sr, Report& rep, detail::StageClock& clock,
                                                detail::Progress& progress) {
    if (!opt_.band_match || !opt_.quality_scores) return Status();
    CAMO_DETAIL_CHECK(progress.report("band match", 0.0));
    // two candidates per figure: the band gains alone (in place, one figure after another, each
    // against the gains of those before it), and with the detail transfer
    Image<std::uint8_t> matched = Image<std::uint8_t>::copy_of(sr.image.cview());
    Image<std::uint8_t> moved;
    if (opt_.detail_transfer) moved = Image<std::uint8_t>::copy_of(sr.image.cview());
    const ConstImageView<std::uint8_t> bg = bg_rgb_.cview();
    std::vector<std::uint8_t> gained(placed_.size(), 0), transferred(placed_.size(), 0);
    ImageView<std::uint8_t> gv = matched.view(), mv = moved.view();
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        const detail::BandMatchOutcome o =
            detail::band_match_candidates(matched.cview(), bg_lab_.cview(), answer_key_.cview(), int(i + 1),
                                          placed_[i].bbox, &gv, opt_.detail_transfer ? &mv : nullptr, &bg);
        gained[i] = o.gained;
        transferred[i] = o.moved;
    }
    // per figure: the one whose texture and outline come out nearest the background's own, the
    // result as it is too (on a smooth place only the two candidates: there the finest texture
    // level reads any smooth fill as foreign against the background's own noise, which no eye
    // sees), and a figure in its difficulty's band stays in it
    std::vector<std::uint8_t> take(placed_.size(), 0);  // 0: as it is, 1: gains, 2: with the transfer
    bool any = false;
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (!gained[i] && !transferred[i]) continue;
        CAMO_DETAIL_CHECK(choose_band_match(i, sr.image, gained[i] ? &matched : nullptr,
                                            transferred[i] ? &moved : nullptr, rep.figures[i], take[i]));
        rep.figures[i].band_matched = take[i] != 0;
        rep.figures[i].detail_transferred = take[i] == 2;
        any = any || take[i];
    }
    if (any) {
        std::vector<std::uint8_t> pick(placed_.size(), 0);
        for (int which = 1; which <= 2; ++which) {
            for (std::size_t i = 0; i < placed_.size(); ++i) pick[i] = take[i] == which;
            if (std::find(pick.begin(), pick.end(), std::uint8_t(1)) != pick.end())
                take_figures(sr.image, which == 1 ? matched : moved, pick);
        }
        for (std::size_t i = 0; i < placed_.size(); ++i)
            CAMO_DETAIL_CHECK(score_findability(i, sr.image, rep.figures[i]));
    }
    CAMO_DETAIL_CHECK(progress.report("band match", 1.0));
    rep.timings_ms.push_back({"band match", clock.lap()});
    return Status();
}

inline Status Session::choose_band_match(std::size_t i, const Image<std::uint8_t>& now,
                                         const Image<std::uint8_t>* gained, const Image<std::uint8_t>* moved,
                                         const FigureReport& fr, std::uint8_t& take) const {
    const bool smooth = hide_[i] < opt_.seam_blend_below;
    double best = 0;
    take = 0;
    if (!smooth) {
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(now.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        best = grain_excess(q);
    }
    const Image<std::uint8_t>* cand[2] = {gained, moved};
    for (int c = 0; c < 2; ++c) {
        if (!cand[c]) continue;
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(cand[c]->cview(), bg_rgb_.cview(), bg_lab_.cview()));
        const double e = grain_excess(q);
        const bool first_on_smooth = smooth && take == 0;  // (kept there unless the other is better)
        if (!first_on_smooth && !(e < best)) continue;
        if (fr.band_reached) {
            FigureReport trial = fr;
            CAMO_DETAIL_CHECK(score_findability(i, *cand[c], trial));
            if (!trial.band_reached) continue;
        }
        best = e;
        take = std::uint8_t(c + 1);
    }
    return Status();
}

inline Status Session::run_luminance(detail::Progress& progress, Image<float>& target, Report& rep) {
    // luminance optimisation per figure
    // (solved in place: the swap reads only the prepared graph and overwrites its own results)
    std::vector<FigureLuminance>& lum = prepared_;
    for (std::size_t i = 0; i < lum.size(); ++i) {
        CAMO_DETAIL_CHECK(progress.report("luminance", double(i) / double(lum.size())));
        const PresetChoice choice = choose_preset(specs_[i], opt_);
        const LuminanceOptions lo = detail::luminance_options(choice, opt_);
        CAMO_DETAIL_CHECK(detail::solve_luminance_impl(lum[i], lo, opt_.context));
        const FigureLuminance& fl = lum[i];
        const PlacedFigure& pf = placed_[i];
        for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
            for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
                const std::int32_t id = fl.segmentation.labels.at(x, y);
                if (id >= 0 && pf.mask.at(x, y)) target.at(x, y) = fl.assigned[std::size_t(id)];
            }
        // distracting segments: background segments under the figure pasted onto its map (the
        // seed depends on the scene's seed and the figure only, so easy's are a subset of
        // medium's, medium's of hard's)
        DistractorOptions d = opt_.distractors;
        d.ratio = choice.distractor_ratio;
        d.seed = opt_.seed * 0x9E3779B97F4A7C15ull + std::uint64_t(i) + 1;
        // automatic key features, for a figure meant to be found at once: no distractor reaches
        // them at all (a crack across the eyes cuts a face apart even if the eyes are left);
        // harder levels keep only the features' own pixels clear
        if (critical_auto_[i] && choice.preset.rank > 0) d.skip_segments_touching_critical = true;
        DistractorPlan plan;
        CAMO_DETAIL_ASSIGN(plan, detail::plan_distractors_impl(bg_full_, pf.mask.cview(), critical_[i].cview(), d));
        std::size_t changed = 0;
        CAMO_DETAIL_ASSIGN(changed, detail::apply_distractors_impl(plan, bg_full_, target.view()));
        rep.figures.push_back(figure_report(i, choice, plan, changed));
    }
    if (opt_.map_clue)
        for (std::size_t i = 0; i < lum.size(); ++i) {
            if (find_[i].empty()) continue;
            const PresetChoice choice = choose_preset(specs_[i], opt_);
            if (choice.closed_loop) CAMO_DETAIL_CHECK(map_clue(i, choice, target));
        }
    return Status();
}

inline FigureReport Session::figure_report(std::size_t i, const PresetChoice& choice, const DistractorPlan& plan,
                                           std::size_t changed) const {
    const FigureLuminance& fl = prepared_[i];
    const PlacedFigure& pf = placed_[i];
    FigureReport fr;
    fr.name = specs_[i].name;
    fr.bbox = pf.bbox;
    fr.placement = specs_[i].at;
    fr.distractor_candidates = plan.candidates.size();
    fr.distractors_chosen = plan.chosen.size();
    fr.distractor_pixels = changed;
    fr.critical_pixels = critical_count_[i];
    fr.critical_auto = critical_auto_[i] != 0;
    fr.hideability = hide_[i];
    fr.warped = warp_[i].first;
    fr.crossing_before = warp_[i].second.first;
    fr.crossing_after = warp_[i].second.second;
    fr.difficulty = choice.name;
    fr.lambda = fl.lambda;
    fr.balance = choice.balanced ? choice.balance : -1.0;
    fr.distractor_ratio = choice.distractor_ratio;
    fr.figure_segments = fl.segmentation.size();
    fr.background_segments = fl.background_segments_used;
    fr.immersion_edges = fl.graph.immersion.size();
    fr.standout_edges = fl.graph.standout.size();
    fr.energy_original = fl.energy_original;
    fr.energy_initial = fl.energy_initial;
    fr.energy_final = fl.energy_final;
    fr.swap_sweeps = fl.labeling.sweeps;
    fr.swap_moves = fl.labeling.moves_accepted;
    return fr;
}

inline Expected<SynthesisResult> Session::run_synthesis(const Image<float>& target, detail::StageClock& clock,
                                                        Report& rep) {
    const SynthesisOptions syo = synthesis_options();
    const SynthesisInput sin = synthesis_input(target);
    // (a face at easy blurs the map by half as much: its database does not fit the other levels)
    if (!db_valid_ || !detail::check_database_fits("", db_, sin, syo).ok()) {
        CAMO_DETAIL_ASSIGN(db_, detail::build_patch_database_impl(sin, syo, opt_.context));
        db_valid_ = true;
        rep.timings_ms.push_back({"database", clock.lap()});
    }
    if (syo.structure_scale > 1 && !detail_.empty() && !detail_db_valid_) {
        Context quiet = opt_.context;  // (the database stages have reported already)
        quiet.progress = nullptr;
        CAMO_DETAIL_ASSIGN(detail_db_, detail::build_patch_database_impl(sin, detail::detail_options(syo), quiet));
        detail_db_valid_ = true;
        rep.timings_ms.push_back({"detail database", clock.lap()});
    }
    SynthesisResult sr;
    CAMO_DETAIL_ASSIGN(sr,
                       detail::synthesize_impl(sin, syo, &db_, opt_.context, detail_db_valid_ ? &detail_db_ : nullptr));
    rep.timings_ms.push_back({"synthesis", clock.lap()});
    rep.database_rows = sr.database_rows;
    rep.clusters = sr.clusters;
    rep.mean_match_distance = sr.mean_match_distance;
    rep.scaffold_patches = sr.scaffold_patches;
    rep.interior_patches = sr.interior_patches;
    rep.coherent_patches = sr.coherent_patches;
    rep.structure_scale = syo.structure_scale;
    rep.map_sigma = syo.map_sigma;
    return sr;
}

inline Status Session::run_difficulty(detail::Progress& progress, detail::StageClock& clock, Image<std::uint8_t>& img,
                                      Report& rep) {
    // difficulty as a target: each figure's clue amplitude (closed loop) or the given one. After
    // the outline blend: the clue is zero on the outline, so the blended seam stays as it is.
    bool any_find = false;
    for (const FindabilityContext& fc : find_) any_find = any_find || !fc.empty();
    if (!any_find) return Status();
    CAMO_DETAIL_CHECK(progress.report("findability", 0.0));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        if (find_[i].empty()) continue;
        CAMO_DETAIL_CHECK(choose_clue(i, choose_preset(specs_[i], opt_), img, rep.figures[i], rep.warnings));
    }
    rep.timings_ms.push_back({"difficulty loop", clock.lap()});
    for (std::size_t i = 0; i < placed_.size(); ++i) CAMO_DETAIL_CHECK(score_findability(i, img, rep.figures[i]));
    rep.timings_ms.push_back({"findability", clock.lap()});
    return Status();
}

/// A figure's findability in `img`, and whether it is in its difficulty's band (closed loop).
inline Status Session::score_findability(std::size_t i, const Image<std::uint8_t>& img, FigureReport& fr) const {
    if (find_[i].empty()) return Status();
    CAMO_DETAIL_ASSIGN(fr.findability, find_[i].score_rgb_impl(img.cview(), region_box_));
    fr.has_findability = true;
    if (fr.closed_loop) {
        const Findability& f = fr.findability;
        fr.band_reached = f.normalised >= fr.band_low && f.normalised <= fr.band_high &&
                          !(fr.band_rank > 0 && f.rank > 1) && !(fr.band_rank < 0 && f.rank == 1);
    }
    return Status();
}

inline Status Session::run_quality(detail::Progress& progress, detail::StageClock& clock,
                                   const Image<std::uint8_t>& img, Report& rep) {
    // quality scores per figure
    if (!opt_.quality_scores) return Status();
    CAMO_DETAIL_CHECK(progress.report("quality", 0.0));
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        // (reads only its crop; the pixels the synthesis left as they were take the background's Lab)
        QualityScores q;
        CAMO_DETAIL_ASSIGN(q, quality_[i].try_score(img.cview(), bg_rgb_.cview(), bg_lab_.cview()));
        rep.figures[i].has_quality = true;
        rep.figures[i].quality = q;
    }
    if (opt_.layout_texture_scores) CAMO_DETAIL_CHECK(score_layout_texture(img, rep));
    rep.timings_ms.push_back({"quality", clock.lap()});
    return Status();
}

/// Per figure with a clue layout and a background to compare with: the texture its layout alone
/// costs at the layout amplitude `img` has (FigureReport::layout_texture_ratio), and the part
/// the fill adds beyond it (fill_texture_ratio). The reference is the background with the
/// figure's smoothed layout added by the clue's own shading (ClueLayout::apply, its range and
/// chroma slopes), amplitude(img) - amplitude(background) in L*: one copy of the background,
/// each figure's box written and put back.
inline Status Session::score_layout_texture(const Image<std::uint8_t>& img, Report& rep) {
    for (std::size_t i = 0; i < placed_.size(); ++i) {
        FigureReport& fr = rep.figures[i];
        if (!fr.has_quality || clue(i).empty() || !quality_[i].has_background()) continue;
        if (layout_scratch_.empty()) layout_scratch_ = Image<std::uint8_t>::copy_of(bg_rgb_.cview());
        CAMO_DETAIL_ASSIGN(fr.layout_texture_ratio,
                           detail::layout_texture_ratio(quality_[i], layout_ref(i), bg_rgb_.cview(), bg_lab_.cview(),
                                                        img.cview(), layout_scratch_));
        fr.fill_texture_ratio = fr.quality.texture_ratio / std::max(1.0, fr.layout_texture_ratio);
    }
    return Status();
}

/// Runs the whole pipeline. Errors as everywhere (camo::Error, or the Status in no-exceptions
/// mode); a cancelled run returns Errc::cancelled and no partial result.
inline Expected<Result> camouflage(const Scene& scene, const Options& opt) {
    Session s;
    CAMO_TRY_ASSIGN(s, Session::create(scene, opt));
    return s.run();
}

/// camouflage() that never throws: errors come back in the Expected in both modes.
inline Expected<Result> try_camouflage(const Scene& scene, const Options& opt) {
#if !CAMO_NOEXCEPTION
    try {
        return camouflage(scene, opt);
    } catch (const Error& e) {
        return e.status();
    }
#else
    return camouflage(scene, opt);
#endif
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_SESSION_RUN_HPP
// #include "detail/baseline_pipeline.hpp" (amalgamated)
// camo - camouflage_baseline(): a scene made by one of the paper's Figure 3 baselines.
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_BASELINE_PIPELINE_HPP
#define CAMO_DETAIL_BASELINE_PIPELINE_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/baseline_pipeline.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

// #include "macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

namespace detail {
/// The engine of camouflage_baseline(): returns its error (never raises).
inline Expected<Result> camouflage_baseline_impl(const Scene& scene, Baseline method, const Options& opt) {
    CAMO_DETAIL_CHECK(validate(scene, opt));
    detail::Progress progress(&opt.context.progress);
    detail::StageClock clock;
    const int W = scene.background.width(), H = scene.background.height();
    const ConstImageView<std::uint8_t> bg = scene.background.cview();
    Result res;
    CAMO_DETAIL_ASSIGN(res.image, detail::create_image<std::uint8_t>(W, H, 3, 0, opt.context.limits));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) res.image.at(x, y, c) = bg.at(x, y, bg.channels() >= 3 ? c : 0);
    // the background alone, for the scores' own values
    const Image<std::uint8_t> bg_rgb =
        opt.quality_scores ? Image<std::uint8_t>::copy_of(res.image.cview()) : Image<std::uint8_t>();
    CAMO_DETAIL_ASSIGN(res.answer_key, detail::create_image<std::uint8_t>(W, H, 1, 0, opt.context.limits));
    res.report.width = W;
    res.report.height = H;
    res.report.seed = opt.seed;
    std::vector<PlacedFigure> placed;
    for (std::size_t i = 0; i < scene.figures.size(); ++i) {
        const FigureSpec& f = scene.figures[i];
        const std::string name = detail::figure_name(f, i);
        CAMO_DETAIL_CHECK(progress.report(baseline_name(method), double(i) / double(scene.figures.size())));
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, detail::place_figure_impl(f.image.cview(), f.mask.cview(), f.at, W, H, name.c_str(),
                                                         opt.context.limits));
        CAMO_DETAIL_CHECK(detail::mark_figure(res.answer_key, pf, i, scene));
        Image<std::uint8_t> out;
        CAMO_DETAIL_ASSIGN(out, detail::run_baseline_impl(method, res.image.cview(), pf.rgb.cview(), pf.mask.cview(),
                                                          opt.seed + i, opt.context));
        res.image = std::move(out);
        FigureKey k;
        k.id = int(i + 1);
        k.bbox = pf.bbox;
        k.outline = trace_outline(pf.mask.cview(), 1.0);
        res.figures.push_back(std::move(k));
        FigureReport fr;
        fr.name = name;
        fr.bbox = pf.bbox;
        fr.difficulty = baseline_name(method);
        fr.placement = f.at;
        res.report.figures.push_back(fr);
        placed.push_back(std::move(pf));
    }
    res.report.timings_ms.push_back({baseline_name(method), clock.lap()});
    if (opt.quality_scores) {
        for (std::size_t i = 0; i < placed.size(); ++i) {
            Image<float> L;
            CAMO_DETAIL_ASSIGN(L, detail::to_luminance_impl(placed[i].rgb.cview(), opt.context));
            QualityContext qc;
            CAMO_DETAIL_ASSIGN(qc,
                               QualityContext::try_create(placed[i].mask.cview(), L.cview(), opt.quality, opt.context));
            CAMO_DETAIL_CHECK(qc.try_set_background(bg_rgb.cview()));
            QualityScores q;
            CAMO_DETAIL_ASSIGN(q, qc.try_score(res.image.cview()));
            res.report.figures[i].has_quality = true;
            res.report.figures[i].quality = q;
        }
        res.report.timings_ms.push_back({"quality", clock.lap()});
    }
    res.report.total_ms = clock.total();
    CAMO_DETAIL_CHECK(progress.report("done", 1.0));
    return res;
}
}  // namespace detail

/// The scene made by one of the paper's Figure 3 baselines instead of camo (figures one after
/// another, each into the result of the previous): the image, the answer key, the figure keys and
/// a report with the quality scores, for comparison with camouflage().
inline Expected<Result> camouflage_baseline(const Scene& scene, Baseline method, const Options& opt) {
    return detail::raise(detail::camouflage_baseline_impl(scene, method, opt));
}

CAMO_NAMESPACE_END
// #include "macro_unscope.hpp" (amalgamated)

#endif  // CAMO_DETAIL_BASELINE_PIPELINE_HPP

#endif  // CAMO_PIPELINE_HPP
// #include "placement_search.hpp" (amalgamated)
// camo - embedding location search (paper section 5): where in the background a figure hides
// best, by equation (3)'s energy after the luminance optimisation.
// SPDX-License-Identifier: MIT
//
// The energy of a placement comes from the luminance stage run there: the figure is placed, the
// background around it (a window of the figure's box grown by `window_margin` box diagonals,
// cut by the figure) is segmented with the levels of the whole background, the luminance graph
// is built and solved by alpha-beta swap exactly as the pipeline does (balanced lambda, local
// labels, contrast stretch), giving luminances a_i for the figure's segments of own luminance
// l_i. Equation (3)'s two terms are then made comparable across places by normalising each:
//   E(p) = t e_I + (1 - t) e_S,
//   e_I = E_I(a) / (Z_I V)                    (Z_I the sum of the immersion weights, V the
//                                              variance of the background's L*: 0 immersed),
//   e_S = 1 - sum w_S da dl / sqrt(sum w_S da^2 sum w_S dl^2)
//         over standout edges, da = a_i - a_j, dl = l_i - l_j (0 layout kept at any contrast,
//         1 flattened, 2 inverted),
// t the difficulty's balance (or the user's lambda). Lower hides better. The raw energy would
// send every low-contrast figure to the flattest place (the sky), where it is erased rather
// than hidden; e_S makes "hidden" keep the figure findable.
//
// Local mode: a pattern search over (x, y, angle) inside +-position_range of the image diagonal
// and +-angle_range degrees around the start, steps halving when no neighbour improves.
// Global mode: the figure's centre sampled on a grid (spacing `grid_spacing` of the figure's box
// size), the best samples, at least half a figure apart, refined locally; the `top` best
// placements returned with their energies, ascending.
#ifndef CAMO_PLACEMENT_SEARCH_HPP
#define CAMO_PLACEMENT_SEARCH_HPP

// #include "pipeline.hpp" (amalgamated)

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

// #include "detail/macro_scope.hpp" (amalgamated)

CAMO_NAMESPACE_BEGIN

struct SearchOptions {
    double position_range = 0.01;  ///< local: +- this share of the image diagonal
    double angle_range = 10.0;     ///< local: +- degrees
    int max_evaluations = 36;      ///< local: energy evaluations per refinement at most (global: a third)
    int top = 10;                  ///< global: placements returned
    double grid_spacing = 0.5;     ///< global: sample spacing, share of the figure's box size
    int refine = 0;                ///< global: samples refined (0: top + top / 2)
    double window_margin = 0.3;    ///< background window around the figure, in box diagonals (3 sigma)
};

namespace detail {
inline Status check_search_rules(const SearchOptions& so) {
    CAMO_DETAIL_CHECK(detail::check_range("position_range", so.position_range, 0.0, 1.0));
    CAMO_DETAIL_CHECK(detail::check_range("angle_range", so.angle_range, 0.0, 180.0));
    CAMO_DETAIL_CHECK(detail::check_range("grid_spacing", so.grid_spacing, 0.01, 10.0));
    CAMO_DETAIL_CHECK(detail::check_range("window_margin", so.window_margin, 0.0, 10.0));
    if (so.max_evaluations < 1)
        return detail::error(Errc::invalid_argument, "max_evaluations = ", so.max_evaluations,
                             " is not allowed: must be at least 1");
    if (so.top < 1)
        return detail::error(Errc::invalid_argument, "top = ", so.top, " is not allowed: must be at least 1");
    if (so.refine < 0)
        return detail::error(Errc::invalid_argument, "refine = ", so.refine, " is not allowed: must be >= 0");
    return Status();
}
}  // namespace detail

/// Checks every rule of SearchOptions (returns the error, never raises), naming the fields
/// "prefix.field" for a non-empty prefix.
inline Status check(const SearchOptions& so, const std::string& prefix = "") {
    return detail::prefixed(prefix, detail::check_search_rules(so));
}

struct PlacementScore {
    Placement at;
    double energy = std::numeric_limits<double>::infinity();
    int evaluations = 0;  ///< energy evaluations spent on it
    /// How well the background there can hide the figure: hideability_at() of the placed
    /// figure's box on the background's L*, the value camouflage() reports for a figure at this
    /// placement without warp_background (FigureReport::hideability, measured on the warped
    /// background with it; below Options::hideability.min_hideability it warns).
    double hideability = 0;
};

namespace detail {}  // namespace detail

/// Evaluates and searches placements of one figure in one background. Keeps the background's
/// L* and quantization, so each evaluation costs only the window around the figure.
class PlacementSearch {
public:
    /// `figure` 1..4 channels, `mask` as in place_figure (empty: alpha). The options give the
    /// levels, k, segmentations and the figure's difficulty or lambda (`difficulty`, `lambda`).
    static Expected<PlacementSearch> create(const ConstImageView<std::uint8_t>& background,
                                            const ConstImageView<std::uint8_t>& figure,
                                            const ConstImageView<std::uint8_t>& mask, const Options& opt,
                                            const FigureSpec& settings = FigureSpec()) {
        return detail::raise(create_impl(background, figure, mask, opt, settings));
    }

    int background_width() const noexcept { return W_; }
    int background_height() const noexcept { return H_; }

    /// True when the figure at `p` lies inside the background (a pixel margin all round).
    bool fits(const Placement& p) const {
        if (!check_placement(p).ok()) return false;
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(p, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        return x0 >= 1 && y0 >= 1 && x1 <= W_ - 1 && y1 <= H_ - 1;
    }

    /// The normalised energy at `p` (+infinity where the figure does not fit). Errors only for
    /// a malformed placement (NaN, scale <= 0).
    Expected<double> energy(const Placement& p, double window_margin = 0.3) const {
        return detail::raise(energy_impl(p, window_margin));
    }

    /// Local mode: the best placement found from `start` (see the file comment).
    Expected<PlacementScore> refine(const Placement& start, const SearchOptions& so = SearchOptions()) const {
        return detail::raise(refine_impl(start, so));
    }

    /// Global mode: the `top` best placements over the whole background at the scale and angle
    /// of `like` (its position is ignored), ascending by energy. Progress goes to the callback
    /// of the Options' context given to create() (stage "placement search"), which can cancel.
    Expected<std::vector<PlacementScore>> global(const Placement& like,
                                                 const SearchOptions& so = SearchOptions()) const {
        return detail::raise(global_impl(like, so));
    }

private:
    /// The engine of create(): returns its error (never raises).
    static Expected<PlacementSearch> create_impl(const ConstImageView<std::uint8_t>& background,
                                                 const ConstImageView<std::uint8_t>& figure,
                                                 const ConstImageView<std::uint8_t>& mask, const Options& opt,
                                                 const FigureSpec& settings) {
        CAMO_DETAIL_CHECK(detail::check_view("background", background, (1u << 1) | (1u << 3) | (1u << 4)));
        CAMO_DETAIL_CHECK(detail::check_dims("background", background.width(), background.height(), 4, sizeof(float),
                                             opt.context.limits));
        CAMO_DETAIL_CHECK(detail::check_view("figure", figure));
        if (opt.levels < 2 || opt.levels > 64)
            return detail::error(Errc::invalid_argument, "levels = ", opt.levels,
                                 " is not allowed: must be in [2, 64]");
        if (opt.k < 1)
            return detail::error(Errc::invalid_argument, "k = ", opt.k, " is not allowed: must be at least 1");
        if (!std::isnan(opt.lambda)) CAMO_DETAIL_CHECK(detail::check_range("lambda", opt.lambda, 0.0, 1.0));
        CAMO_DETAIL_CHECK(check(opt.hideability, "hideability"));  // (every result measures it)
        PlacementSearch s;
        s.W_ = background.width();
        s.H_ = background.height();
        if (mask.empty()) {
            if (figure.channels() != 2 && figure.channels() != 4)
                return detail::error(Errc::invalid_argument, "figure has ", figure.channels(),
                                     " channels and no mask: give a mask or an image with alpha (2 or 4 channels)");
            CAMO_DETAIL_ASSIGN(s.mask_, detail::binarize_impl(figure, figure.channels() - 1, 128, opt.context.limits));
        } else {
            CAMO_DETAIL_CHECK(detail::check_view("mask", mask, 1u << 1));
            CAMO_DETAIL_CHECK(detail::check_same_size("figure", figure, "mask", mask));
            s.mask_ = Image<std::uint8_t>::copy_of(mask);
        }
        s.mask_box_ = mask_bbox(s.mask_.cview());
        if (s.mask_box_.empty())
            return detail::error(Errc::empty_input, "figure's mask has no pixel inside: nothing to hide");
        if (s.mask_box_.w > s.W_ || s.mask_box_.h > s.H_)
            return detail::error(Errc::invalid_argument, "figure (", s.mask_box_.w, "x", s.mask_box_.h,
                                 " pixels inside its mask) is larger than the ", s.W_, "x", s.H_,
                                 " background: nothing to search");
        s.opt_ = opt;
        s.quiet_ = opt.context;
        s.quiet_.progress = nullptr;
        s.lum_ = detail::luminance_options(choose_preset(settings, opt), opt);
        s.balance_ = s.lum_.lambda;
        s.lum_.local_labels = false;
        CAMO_DETAIL_ASSIGN(s.L_, detail::to_luminance_impl(background, opt.context));
        s.raw_L_ = Image<float>::copy_of(s.L_.cview());
        SegmentOptions so = opt.segmentation;
        so.levels = opt.levels;
        // the levels of the whole background, as the pipeline fits them (on the smoothed L*)
        Segmentation full;
        CAMO_DETAIL_ASSIGN(
            full, detail::segment_impl(s.L_.cview(), ConstImageView<std::uint8_t>(), so, nullptr, opt.context));
        s.quant_ = std::move(full.quant);
        // The background smoothed once: each window is then segmented without smoothing (the
        // pipeline smooths outside the figures only, which differs within 3 sigma of the outline).
        if (so.smooth_sigma > 1e-6) {
            Image<float> sm = detail::image_like<float>(s.L_, 1);
            const std::vector<char> all(std::size_t(s.H_), 1);
            const ConstImageView<float> Lv = s.L_.cview();
            detail::smooth_rows(
                s.W_, s.H_, so.smooth_sigma, all,
                [&](int y, float* v, float* m) {
                    std::copy(Lv.row(y), Lv.row(y) + s.W_, v);
                    std::fill(m, m + s.W_, 1.0f);
                },
                [&](int y, const float* row) { std::copy(row, row + s.W_, sm.row(y)); });
            s.L_ = std::move(sm);
        }
        so.smooth_sigma = 0;
        s.seg_ = so;
        {
            double sum = 0, sum2 = 0;
            for (float v : s.L_.storage()) {
                sum += v;
                sum2 += double(v) * v;
            }
            const double n = double(s.L_.storage().size()), mean = sum / n;
            s.variance_ = std::max(1.0, sum2 / n - mean * mean);
        }
        s.figure_ = Image<std::uint8_t>::copy_of(figure);
        return s;
    }

    /// The engine of energy(): returns its error (never raises).
    Expected<double> energy_impl(const Placement& p, double window_margin) const {
        CAMO_DETAIL_CHECK(check_placement(p));
        CAMO_DETAIL_CHECK(detail::check_range("window_margin", window_margin, 0.0, 10.0));
        if (!fits(p)) return std::numeric_limits<double>::infinity();
        Rect win;
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, place_in_window(p, window_margin, win));
        const int wx0 = win.x, wy0 = win.y, ww = win.w, wh = win.h;
        const ConstImageView<float> Lw = L_.cview().sub(wx0, wy0, ww, wh);
        Mask outside = detail::image_like<std::uint8_t>(pf.mask, 1, 0);
        for (int y = 0; y < wh; ++y)
            for (int x = 0; x < ww; ++x) outside.at(x, y) = pf.mask.at(x, y) ? 0 : 255;
        Segmentation bg;
        CAMO_DETAIL_ASSIGN(bg, detail::segment_impl(Lw, outside.cview(), seg_, &quant_, quiet_));
        Image<float> fig_L;
        CAMO_DETAIL_ASSIGN(fig_L, detail::create_image<float>(ww, wh, 1, 0.0f, opt_.context.limits));
        for (int y = pf.bbox.y; y < pf.bbox.bottom(); ++y)
            for (int x = pf.bbox.x; x < pf.bbox.right(); ++x) {
                if (!pf.mask.at(x, y)) continue;
                const std::uint8_t* c = pf.rgb.px(x, y);  // as to_luminance()
                const double Y = 0.2126729 * lin_.v[c[0]] + 0.7151522 * lin_.v[c[1]] + 0.0721750 * lin_.v[c[2]];
                fig_L.at(x, y) = static_cast<float>(116.0 * detail::lab_f(Y) - 16.0);
            }
        FigureLuminance fl;
        CAMO_DETAIL_ASSIGN(fl, detail::assign_luminance_impl(fig_L.cview(), pf.mask.cview(), bg, lum_, quiet_));
        // Scored against the figure's own luminances l: what the pipeline makes of the figure
        // there (local labels, stretch: luminances a) against what the figure looked like.
        std::vector<float> own(fl.segmentation.size());
        for (std::size_t i = 0; i < own.size(); ++i) own[i] = fl.segmentation.segments[i].value;
        EnergyTerms e_now;
        CAMO_DETAIL_ASSIGN(e_now, detail::luminance_energy_impl(fl.graph, fl.assigned, fl.lambda));
        // immersion: the mean squared luminance error to the neighbouring background segments
        // over the background's own L* variance (0 immersed; 1 as far off as the background varies)
        double zi = 0;
        for (const ImmersionEdge& e : fl.graph.immersion) zi += e.weight;
        const double ei = zi > 0 ? e_now.immersion / zi / variance_ : 0.0;
        // standout: 1 - weighted cosine of the luminance steps across the figure's own
        // boundaries, a_i - a_j against l_i - l_j (scale-free: a stretched layout is kept
        // layout; a flattened one scores 1, an inverted one 2)
        double sab = 0, saa = 0, sbb = 0;
        for (const StandoutEdge& e : fl.graph.standout) {
            const double da = double(fl.assigned[std::size_t(e.i)]) - fl.assigned[std::size_t(e.j)];
            const double dl = double(own[std::size_t(e.i)]) - own[std::size_t(e.j)];
            sab += e.weight * da * dl;
            saa += e.weight * da * da;
            sbb += e.weight * dl * dl;
        }
        const double es = (saa > 0 && sbb > 0) ? 1.0 - sab / std::sqrt(saa * sbb) : (sbb > 0 ? 1.0 : 0.0);
        return balance_ * ei + (1.0 - balance_) * es;
    }

    /// The engine of refine(): returns its error (never raises).
    Expected<PlacementScore> refine_impl(const Placement& start, const SearchOptions& so) const {
        CAMO_DETAIL_CHECK(check_search_options(so));
        CAMO_DETAIL_CHECK(check_placement(start, "start placement"));
        if (!fits(start))
            return detail::error(Errc::out_of_bounds, "start placement (", detail::num(start.x), ", ",
                                 detail::num(start.y), ") with scale ", detail::num(start.scale),
                                 " puts the figure past the edge of the ", W_, "x", H_, " background");
        PlacementScore r;
        CAMO_DETAIL_ASSIGN(r, refine_unchecked(start, so, so.max_evaluations));
        CAMO_DETAIL_ASSIGN(r.hideability, hideability_impl(r.at));
        return r;
    }

    /// The figure placed at p (which fits) in the window around its box grown by window_margin
    /// times its diagonal plus 2 pixels (clamped to the background), in the window's coordinates.
    Expected<PlacedFigure> place_in_window(const Placement& p, double window_margin, Rect& win) const {
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(p, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        const double diag = std::sqrt((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0));
        const int m = static_cast<int>(std::ceil(window_margin * diag)) + 2;
        const int wx0 = std::max(0, static_cast<int>(std::floor(x0)) - m),
                  wy0 = std::max(0, static_cast<int>(std::floor(y0)) - m);
        const int wx1 = std::min(W_, static_cast<int>(std::ceil(x1)) + m),
                  wy1 = std::min(H_, static_cast<int>(std::ceil(y1)) + m);
        win = Rect{wx0, wy0, wx1 - wx0, wy1 - wy0};
        Placement local = p;
        local.x -= wx0;
        local.y -= wy0;
        return detail::place_figure_impl(figure_.cview(), mask_.cview(), local, win.w, win.h, "figure",
                                         opt_.context.limits);
    }

    /// PlacementScore::hideability of a placement that fits: the placed figure's box (rasterised
    /// as the pipeline does, in a window around it) on the unsmoothed L*.
    Expected<double> hideability_impl(const Placement& p) const {
        Rect win;
        PlacedFigure pf;
        CAMO_DETAIL_ASSIGN(pf, place_in_window(p, 0.0, win));
        Rect box = pf.bbox;
        box.x += win.x;
        box.y += win.y;
        return detail::hideability_at_impl(raw_L_.cview(), box, opt_.hideability);
    }

    /// The engine of global(): returns its error (never raises).
    Expected<std::vector<PlacementScore>> global_impl(const Placement& like, const SearchOptions& so) const {
        CAMO_DETAIL_CHECK(check_search_options(so));
        Placement probe = like;
        probe.x = W_ * 0.5;
        probe.y = H_ * 0.5;
        CAMO_DETAIL_CHECK(check_placement(probe, "placement"));
        double x0, y0, x1, y1;
        detail::placed_box(placement_transform(probe, figure_.width(), figure_.height()), mask_box_, x0, y0, x1, y1);
        const double bw = x1 - x0, bh = y1 - y0;
        if (bw > W_ - 2 || bh > H_ - 2)
            return detail::error(Errc::invalid_argument, "figure at scale ", detail::num(like.scale), " is ",
                                 detail::num(bw), "x", detail::num(bh), " pixels: it does not fit the ", W_, "x", H_,
                                 " background with a pixel to spare");
        detail::Progress prog(&opt_.context.progress);
        const double step = std::max(2.0, so.grid_spacing * std::max(bw, bh));
        // grid of centres where the whole box fits, centred in the free range
        const double cx0 = probe.x - x0 + 1, cx1 = W_ - 1 - (x1 - probe.x);
        const double cy0 = probe.y - y0 + 1, cy1 = H_ - 1 - (y1 - probe.y);
        const int nx = 1 + static_cast<int>(std::floor((cx1 - cx0) / step));
        const int ny = 1 + static_cast<int>(std::floor((cy1 - cy0) / step));
        const double ox = cx0 + 0.5 * ((cx1 - cx0) - (nx - 1) * step), oy = cy0 + 0.5 * ((cy1 - cy0) - (ny - 1) * step);
        // places that cannot hide the figure (hideability below Options::hideability's minimum)
        // are left out when any other place fits
        Image<float> hide;
        if (opt_.hideability.min_hideability > 0) {
            CAMO_DETAIL_ASSIGN(hide,
                               detail::hideability_map_impl(raw_L_.cview(), static_cast<int>(std::ceil(bw)),
                                                            static_cast<int>(std::ceil(bh)), opt_.hideability, quiet_));
        }
        const double box_dx = 0.5 * (x0 + x1) - probe.x, box_dy = 0.5 * (y0 + y1) - probe.y;
        std::vector<PlacementScore> samples, unhideable;
        const int n_refine = so.refine > 0 ? so.refine : so.top + so.top / 2;
        const double total_work = double(nx) * ny + double(n_refine) * so.max_evaluations / 3.0;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                CAMO_DETAIL_CHECK(prog.report("placement search", double(j * nx + i) / total_work));
                PlacementScore s;
                s.at = like;
                s.at.x = ox + i * step;
                s.at.y = oy + j * step;
                if (!fits(s.at)) continue;
                CAMO_DETAIL_ASSIGN(s.energy, energy_impl(s.at, so.window_margin));
                s.evaluations = 1;
                const int hx = std::min(W_ - 1, std::max(0, static_cast<int>(std::floor(s.at.x + box_dx))));
                const int hy = std::min(H_ - 1, std::max(0, static_cast<int>(std::floor(s.at.y + box_dy))));
                if (!hide.empty() && hide.at(hx, hy) < opt_.hideability.min_hideability)
                    unhideable.push_back(s);
                else
                    samples.push_back(s);
            }
        if (samples.empty()) samples = std::move(unhideable);  // nowhere can hide it: the best of all
        std::stable_sort(samples.begin(), samples.end(),
                         [](const PlacementScore& a, const PlacementScore& b) { return a.energy < b.energy; });
        // the best samples, at least half a figure apart
        const double sep2 = 0.25 * std::max(bw, bh) * std::max(bw, bh);
        std::vector<PlacementScore> picked;
        for (const PlacementScore& s : samples) {
            if (int(picked.size()) >= n_refine) break;
            bool near = false;
            for (const PlacementScore& q : picked)
                near = near || (s.at.x - q.at.x) * (s.at.x - q.at.x) + (s.at.y - q.at.y) * (s.at.y - q.at.y) < sep2;
            if (!near) picked.push_back(s);
        }
        const double done = double(nx) * ny;
        for (std::size_t i = 0; i < picked.size(); ++i) {
            CAMO_DETAIL_CHECK(
                prog.report("placement search", (done + double(i) * so.max_evaluations / 3.0) / total_work));
            PlacementScore r;
            CAMO_DETAIL_ASSIGN(
                r, refine_unchecked(picked[i].at, so, std::max(8, so.max_evaluations / 3), picked[i].energy));
            r.evaluations += picked[i].evaluations;
            CAMO_DETAIL_ASSIGN(r.hideability, hideability_impl(r.at));
            picked[i] = r;
        }
        std::stable_sort(picked.begin(), picked.end(),
                         [](const PlacementScore& a, const PlacementScore& b) { return a.energy < b.energy; });
        if (int(picked.size()) > so.top) picked.resize(std::size_t(so.top));
        CAMO_DETAIL_CHECK(prog.report("placement search", 1.0));
        return picked;
    }

    static Status check_search_options(const SearchOptions& so) { return check(so); }

    Expected<PlacementScore> refine_unchecked(const Placement& start, const SearchOptions& so, int budget,
                                              double start_energy = std::numeric_limits<double>::quiet_NaN()) const {
        const double diag = std::sqrt(double(W_) * W_ + double(H_) * H_);
        const double rpos = so.position_range * diag, rang = so.angle_range;
        PlacementScore best;
        best.at = start;
        if (std::isnan(start_energy)) {
            CAMO_DETAIL_ASSIGN(best.energy, energy_impl(start, so.window_margin));
            best.evaluations = 1;
        } else {
            best.energy = start_energy;
        }
        double sp = 0.5 * rpos, sa = 0.5 * rang;
        const double min_sp = 0.75, min_sa = 0.5;
        while (best.evaluations < budget && (sp >= min_sp || sa >= min_sa)) {
            bool moved = false;
            for (int d = 0; d < 6 && best.evaluations < budget; ++d) {
                const int axis = d / 2;
                const double sign = (d % 2) ? -1.0 : 1.0;
                if ((axis < 2 && sp < min_sp) || (axis == 2 && sa < min_sa)) continue;
                Placement q = best.at;
                if (axis == 0) q.x += sign * sp;
                if (axis == 1) q.y += sign * sp;
                if (axis == 2) q.angle_deg += sign * sa;
                if (std::fabs(q.x - start.x) > rpos + 1e-9 || std::fabs(q.y - start.y) > rpos + 1e-9 ||
                    std::fabs(q.angle_deg - start.angle_deg) > rang + 1e-9 || !fits(q))
                    continue;
                double e;
                CAMO_DETAIL_ASSIGN(e, energy_impl(q, so.window_margin));
                ++best.evaluations;
                if (e < best.energy) {
                    best.at = q;
                    best.energy = e;
                    moved = true;
                }
            }
            if (!moved) {
                sp *= 0.5;
                sa *= 0.5;
            }
        }
        return best;
    }

    int W_ = 0, H_ = 0;
    Image<std::uint8_t> figure_;
    Mask mask_;
    Rect mask_box_;
    Options opt_;
    Context quiet_;       // opt_.context without its progress callback (for the evaluations inside a search)
    Image<float> raw_L_;  // the background's L* before smoothing (for hideability)
    LuminanceOptions lum_;
    SegmentOptions seg_;
    Quantization quant_;
    Image<float> L_;
    double balance_ = 0.5;
    double variance_ = 1.0;  // of the background's L* (at least 1)
    detail::LinearTable lin_;
};

CAMO_NAMESPACE_END
// #include "detail/macro_unscope.hpp" (amalgamated)

#endif  // CAMO_PLACEMENT_SEARCH_HPP

#endif  // CAMO_CAMO_HPP

// camo - undefines the internal macros of macro_scope.hpp at the end of a header's body (no
// include guard on purpose).
// SPDX-License-Identifier: MIT
#undef CAMO_TRY
#undef CAMO_TRY_ASSIGN
#undef CAMO_DETAIL_TRY_ASSIGN
#undef CAMO_DETAIL_CHECK
#undef CAMO_DETAIL_ASSIGN
#undef CAMO_DETAIL_ASSIGN_
#undef CAMO_DETAIL_CAT
#undef CAMO_DETAIL_CAT2
#undef CAMO_RESTRICT
#undef CAMO_DETAIL_NN_VECTOR
