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

#include "../error.hpp"
#include "geometry.hpp"
#include "../image.hpp"
#include "parallel.hpp"
#include "progress.hpp"
#include "bilinear.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_MLS_HPP
