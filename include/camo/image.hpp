// camo - images: owning Image<T> and non-owning ImageView<T> over caller memory.
// SPDX-License-Identifier: MIT
//
// Pixels are interleaved (RGBRGB..., or one channel), rows `stride` elements apart (stride >=
// width*channels; a view may wrap a game engine's buffer with padding). Coordinates: x to the
// right, y down, pixel (x, y) covers [x, x+1) x [y, y+1) and its centre is (x+0.5, y+0.5).
// Masks are single-channel 8-bit images: nonzero means inside.
#ifndef CAMO_IMAGE_HPP
#define CAMO_IMAGE_HPP

#include "error.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "detail/macro_scope.hpp"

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
#include "detail/macro_unscope.hpp"

#endif  // CAMO_IMAGE_HPP
