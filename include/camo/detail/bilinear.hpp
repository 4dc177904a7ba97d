// camo - bilinear sampling of images at real coordinates.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_BILINEAR_HPP
#define CAMO_DETAIL_BILINEAR_HPP

#include "../image.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_BILINEAR_HPP
