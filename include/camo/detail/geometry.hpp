// camo - small geometry types: 2-D points and the similarity transform of a figure placement.
// SPDX-License-Identifier: MIT
#ifndef CAMO_DETAIL_GEOMETRY_HPP
#define CAMO_DETAIL_GEOMETRY_HPP

#include "../config.hpp"

#include <cmath>

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_GEOMETRY_HPP
