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

#include "macro_scope.hpp"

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
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_BAND_MATCH_HPP
