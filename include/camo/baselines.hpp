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

#include "color.hpp"
#include "image.hpp"
#include "detail/random.hpp"
#include "detail/bilinear.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "detail/macro_scope.hpp"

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
#include "detail/macro_unscope.hpp"

#endif  // CAMO_BASELINES_HPP
