// camo - the band match: a figure's fill gets the detail at each fine scale that the background
// had where the figure lies (issue #18: bokeh, out-of-focus grass, smudges among stones).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
//
// The texture synthesis copies 7x7 pieces, and the figure's luminance layout has segment edges:
// on a background out of focus both give the fill sharp steps and speckle that the background
// nowhere has. The band match brings them to the background's own level, scale by scale, and
// leaves the coarse layout (the clue a viewer searches for) as it is. The other way too: a fill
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
#ifndef CAMO_DETAIL_BAND_MATCH_HPP
#define CAMO_DETAIL_BAND_MATCH_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/band_match.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {

struct BandMatch {
    static constexpr int kBands = 4;
    static constexpr double kSigma[kBands] = {0.7, 1.4, 2.8, 5.6};
    static constexpr int kMargin = 18;          ///< crop margin: past 3 sigma of the coarsest Gaussian
    static constexpr double kMaxGain = 2.0;     ///< the most a band of the fill is raised
    static constexpr double kMinChange = 0.02;  ///< gains within this of 1: the fill is left as it is
    double gain[kBands] = {1, 1, 1, 1};
};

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
            for (int x = lo; x < hi; ++x) t[x] += gk * row[x + k];
            for (int x = hi; x < w; ++x) t[x] += gk * row[w - 1];
        }
    }
    for (int y = 0; y < h; ++y) {
        double* o = out.data() + std::size_t(y) * W;
        for (int k = -r; k <= r; ++k) {
            const double* t = tmp.data() + std::size_t(std::min(h - 1, std::max(0, y + k))) * W;
            const double gk = g[std::size_t(k + r)];
            for (int x = 0; x < w; ++x) o[x] += gk * t[x];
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

/// The band gains of figure `id` (the pixels where `key` is id; `bbox` holds them) of `img`
/// against the background L* `bg_lab` (channel 0) it covers, and the crop they are taken on.
inline BandMatch band_gains(const ConstImageView<std::uint8_t>& img, const ConstImageView<float>& bg_lab,
                            const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox, Rect& crop) {
    BandMatch bm;
    const int m = BandMatch::kMargin;
    const int x0 = std::max(0, bbox.x - m), y0 = std::max(0, bbox.y - m);
    const int x1 = std::min(img.width(), bbox.right() + m), y1 = std::min(img.height(), bbox.bottom() + m);
    crop = Rect{x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
    if (crop.empty()) return bm;
    const int w = crop.w, h = crop.h;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    // the result's L*, then the background's: each band's energy over the figure's pixels
    double e[2][BandMatch::kBands] = {};
    for (int which = 0; which < 2; ++which) {
        std::vector<double> L(N);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double v = 0;
                if (which == 0) {
                    float lab[3];
                    srgb8_to_lab(img.at(x0 + x, y0 + y, 0), img.at(x0 + x, y0 + y, 1), img.at(x0 + x, y0 + y, 2), lab);
                    v = double(lab[0]);
                } else {
                    v = double(bg_lab.at(x0 + x, y0 + y, 0));
                }
                L[std::size_t(y) * std::size_t(w) + std::size_t(x)] = v;
            }
        for_each_band(L, w, h, [&](int k, const std::vector<double>& b) {
            double s = 0;
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    if (key.at(x0 + x, y0 + y) != id) continue;
                    const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                    s += b[i] * b[i];
                }
            e[which][k] = s;
        });
    }
    for (int k = 0; k < BandMatch::kBands; ++k) {
        const double er = e[0][k], eb = e[1][k];
        bm.gain[k] = er > 0 ? std::min(BandMatch::kMaxGain, std::sqrt(eb / er)) : 1.0;
    }
    return bm;
}

/// The band match of figure `id` of `img` (3 channels; see the top of this file) against
/// the background's Lab `bg_lab`. Returns whether any pixel was changed (false: every band of
/// the fill has the background's energy, within kMinChange).
inline bool match_bands(ImageView<std::uint8_t> img, const ConstImageView<float>& bg_lab,
                        const ConstImageView<std::uint8_t>& key, int id, const Rect& bbox) {
    Rect crop;
    const BandMatch bm = band_gains(img, bg_lab, key, id, bbox, crop);
    bool any = false;
    for (double g : bm.gain) any = any || std::fabs(g - 1.0) > BandMatch::kMinChange;
    if (!any) return false;
    const int w = crop.w, h = crop.h;
    const std::size_t N = std::size_t(w) * std::size_t(h);
    std::vector<double> inside(N), wt, tmp;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            inside[std::size_t(y) * std::size_t(w) + std::size_t(x)] = key.at(crop.x + x, crop.y + y) == id ? 1.0 : 0.0;
    gauss_clamped(inside, w, h, 2.0, wt, tmp);
    for (std::size_t i = 0; i < N; ++i) wt[i] = inside[i] > 0 ? std::min(1.0, std::max(0.0, 2.0 * wt[i] - 1.0)) : 0.0;
    inside = std::vector<double>();  // (the weight is all that is needed of it now)
    std::vector<double> v(N), d(N);
    bool changed = false;
    for (int c = 0; c < 3; ++c) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                v[std::size_t(y) * std::size_t(w) + std::size_t(x)] = double(img.at(crop.x + x, crop.y + y, c));
        // d = sum over k of (1 - g_k) B_k, the bands added in order
        std::fill(d.begin(), d.end(), 0.0);
        for_each_band(v, w, h, [&](int k, const std::vector<double>& b) {
            const double f = 1.0 - bm.gain[k];
            for (std::size_t i = 0; i < N; ++i)
                if (wt[i] > 0) d[i] += f * b[i];
        });
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
                if (!(wt[i] > 0)) continue;
                std::uint8_t& p = img.at(crop.x + x, crop.y + y, c);
                const std::uint8_t q = to_u8(static_cast<float>(v[i] - wt[i] * d[i]));
                changed = changed || q != p;
                p = q;
            }
    }
    return changed;
}

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_BAND_MATCH_HPP
