// camo - tiny raster drawing for stage images and answer overlays (lines, discs, digits).
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_DRAW_HPP
#define CAMO_DETAIL_DRAW_HPP

#include "../image.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_DRAW_HPP
