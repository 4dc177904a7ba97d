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

#include "error.hpp"
#include "hooks.hpp"
#include "image.hpp"
#include "detail/parallel.hpp"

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

#include "detail/macro_scope.hpp"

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
#include "detail/macro_unscope.hpp"

#endif  // CAMO_SEGMENT_HPP
