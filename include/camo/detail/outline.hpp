// camo - outlines of masks: exact pixel-boundary tracing and polygon simplification.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_OUTLINE_HPP
#define CAMO_DETAIL_OUTLINE_HPP

#include "geometry.hpp"
#include "../image.hpp"

#include <cmath>
#include <cstdint>
#include <vector>

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_OUTLINE_HPP
