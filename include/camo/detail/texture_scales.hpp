// camo - the texture of a hidden figure at several scales, against the background's own: does
// the fill carry the background's large structures (pebble outlines, leaf veins) and its
// smoothness (bokeh), not only its 7x7 statistics?
// SPDX-License-Identifier: MIT
//
// Part of detail/quality.hpp, which includes it after its distance transform: not a header of
// its own.
//
// Level k = 0 .. QualityOptions::scales looks at L* through a box average of f x f pixels,
// f = 2^k: coarse pixel (u, v) is the mean L* of the block [x0 + u f, x0 + (u + 1) f) x
// [y0 + v f, y0 + (v + 1) f) of the level's crop (x0, y0 multiples of f). On that grid:
//   F_k = the blocks wholly inside the figure whose 8 neighbours are too; R_k = the blocks
//   wholly outside it, their 8 neighbours too, within r_k = max(R, 10 f) fine pixels of a block
//   of F_k (R: QualityScores::ring_radius), so the ring holds enough blocks for a small figure;
//   each block's code is the rotation-invariant uniform local binary pattern of its 8
//   neighbours (Ojala et al. 2002: 10 codes; a neighbour counts when its L* >= the centre's);
//   h_F, h_R are the code histograms of F_k and R_k (shares), and
//       distance_k = chi^2(h_F, h_R) = 1/2 sum_c (h_F(c) - h_R(c))^2 / (h_F(c) + h_R(c)),
//       contrast_k = mean over F_k of the 3x3 standard deviation of coarse L* / the same over R_k.
// A level is scored when F_k and R_k each hold at least kMinBlocks blocks (a small figure skips
// the coarse levels it cannot fill). The same numbers for the background alone (the figure's
// pixels as they were: QualityContext::set_background) are its own values, and
//       ratio_k = sqrt((distance_k + n_k) / (background distance_k + n_k)),
// n_k = max(kVisible, 9/4 (1/|F_k| + 1/|R_k|)): the chi^2 of two samples of these sizes from one
// distribution (so a level of few blocks is not read as a difference) or a just-visible one
// (so a background that matches itself to 1e-4 does not turn an invisible change of single
// pixels into a large ratio), whichever is larger. ratio_k is the texture measure: 1 = the
// figure's texture differs from its surroundings as much as the background did there; a smudge
// of 7x7 fragments among pebbles 50 px across scores well above 1 at 8 to 32 px, a blocky fill
// of bokeh at 1 to 4 px.
#ifndef CAMO_DETAIL_TEXTURE_SCALES_HPP
#define CAMO_DETAIL_TEXTURE_SCALES_HPP

#ifndef CAMO_DETAIL_QUALITY_HPP
#error "camo/detail/texture_scales.hpp is a part of camo/detail/quality.hpp: include <camo/detail/quality.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN
namespace detail {

/// The geometry of the levels of one figure (made once, from its mask), and the code histograms
/// of a result at every level.
class TextureScales {
public:
    static constexpr std::size_t kMinBlocks = 24;
    static constexpr int kCodes = 10;

    /// One level's numbers for one image: the code histograms of F and R and the mean 3x3
    /// contrast of each.
    struct Measure {
        int block = 0;
        double hist_f[kCodes] = {}, hist_r[kCodes] = {};
        double contrast_f = 0, contrast_r = 0;
        std::size_t blocks_f = 0, blocks_r = 0;
    };

    /// Sets up levels 0 .. levels for the figure `mask` with box `bb` and fine ring radius R.
    void create(const ConstImageView<std::uint8_t>& mask, const Rect& bb, double R, int levels) {
        levels_.clear();
        for (int k = 0; k <= levels; ++k) {
            Level lv;
            if (make_level(mask, bb, R, 1 << k, lv)) levels_.push_back(std::move(lv));
        }
        if (levels_.empty()) return;
        int x0 = mask.width(), y0 = mask.height(), x1 = 0, y1 = 0;
        for (const Level& lv : levels_) {
            x0 = std::min(x0, lv.crop.x);
            y0 = std::min(y0, lv.crop.y);
            x1 = std::max(x1, lv.crop.right());
            y1 = std::max(y1, lv.crop.bottom());
        }
        union_ = Rect{x0, y0, x1 - x0, y1 - y0};
    }

    bool empty() const noexcept { return levels_.empty(); }

    /// The measures of an sRGB image (3 or 4 channels, the mask's size) at every level.
    std::vector<Measure> measure(const ConstImageView<std::uint8_t>& rgb) const {
        std::vector<Measure> out;
        if (levels_.empty()) return out;
        const std::vector<double> L = fine_luminance(rgb, union_);
        for (const Level& lv : levels_) out.push_back(measure_level(lv, L, union_));
        return out;
    }

    /// measure()'s first level alone (the finest), the same bits, reading that level's crop only.
    /// Requires !empty().
    Measure measure_finest(const ConstImageView<std::uint8_t>& rgb) const {
        const Level& lv = levels_.front();
        return measure_level(lv, fine_luminance(rgb, lv.crop), lv.crop);
    }

    /// chi^2 distance of two code histograms.
    static double chi2(const double* a, const double* b) {
        double s = 0;
        for (int i = 0; i < kCodes; ++i)
            if (a[i] + b[i] > 0) s += (a[i] - b[i]) * (a[i] - b[i]) / (a[i] + b[i]);
        return 0.5 * s;
    }
    /// The floor of a ratio's distances: the chi^2 of two samples of one distribution of the
    /// measure's sizes, or kVisible, whichever is larger.
    static double noise(const Measure& m) {
        return std::max(kVisible, 2.25 * (1.0 / double(std::max<std::size_t>(1, m.blocks_f)) +
                                          1.0 / double(std::max<std::size_t>(1, m.blocks_r))));
    }
    /// A chi^2 below this is not read as a difference (code shares differing by about 5% of
    /// themselves): without it a background that matches itself to 1e-4 would make any
    /// invisible change of single pixels a large ratio.
    static constexpr double kVisible = 0.002;

private:
    static constexpr std::uint8_t kF = 1, kR = 2;
    struct Level {
        int f = 1;
        Rect crop;  // fine pixels; origin a multiple of f (image coordinates), size a multiple of f
        int cw = 0, ch = 0;
        std::vector<std::uint8_t> sets;  // kF, kR or 0 per coarse pixel
    };
    std::vector<Level> levels_;
    Rect union_;

    static bool make_level(const ConstImageView<std::uint8_t>& mask, const Rect& bb, double R, int f, Level& lv) {
        const int W = mask.width(), H = mask.height();
        const double rk = std::max(R, 10.0 * f);
        const int margin = static_cast<int>(std::ceil(rk)) + 2 * f;
        const int x0 = std::max(0, (bb.x - margin) / f * f), y0 = std::max(0, (bb.y - margin) / f * f);
        const int cw = (std::min(W, bb.right() + margin) - x0) / f, ch = (std::min(H, bb.bottom() + margin) - y0) / f;
        if (cw < 3 || ch < 3) return false;
        lv.f = f;
        lv.crop = Rect{x0, y0, cw * f, ch * f};
        lv.cw = cw;
        lv.ch = ch;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
        std::vector<std::uint8_t> full(N, 0), none(N, 0);
        for (int v = 0; v < ch; ++v)
            for (int u = 0; u < cw; ++u) {
                int n = 0;
                for (int y = y0 + v * f; y < y0 + (v + 1) * f; ++y)
                    for (int x = x0 + u * f; x < x0 + (u + 1) * f; ++x) n += mask.at(x, y) != 0;
                const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(cw) + std::size_t(u);
                full[i] = n == f * f;
                none[i] = n == 0;
            }
        const std::vector<double> d2 = distance_transform_sq(full, cw, ch);
        const double rc = rk / f;
        lv.sets.assign(N, 0);
        std::size_t nf = 0, nr = 0;
        for (int v = 1; v + 1 < ch; ++v)
            for (int u = 1; u + 1 < cw; ++u) {
                bool all_f = true, all_o = true;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const std::size_t j = static_cast<std::size_t>(v + dv) * std::size_t(cw) + std::size_t(u + du);
                        all_f = all_f && full[j];
                        all_o = all_o && none[j];
                    }
                const std::size_t i = static_cast<std::size_t>(v) * std::size_t(cw) + std::size_t(u);
                if (all_f) {
                    lv.sets[i] = kF;
                    ++nf;
                } else if (all_o && d2[i] <= rc * rc) {
                    lv.sets[i] = kR;
                    ++nr;
                }
            }
        return nf >= kMinBlocks && nr >= kMinBlocks;
    }

public:
    /// The rotation-invariant uniform LBP code (0..9) of coarse pixel i of a cw-wide grid: the
    /// number of neighbours >= the centre when the circular pattern of the 8 has at most two
    /// 0/1 transitions, else 9.
    static int lbp_code(const std::vector<double>& L, std::size_t i, std::size_t cw) {
        const double c = L[i];
        const std::size_t n[8] = {i - cw - 1, i - cw, i - cw + 1, i + 1, i + cw + 1, i + cw, i + cw - 1, i - 1};
        int bits[8], ones = 0, changes = 0;
        for (int k = 0; k < 8; ++k) {
            bits[k] = L[n[k]] >= c ? 1 : 0;
            ones += bits[k];
        }
        for (int k = 0; k < 8; ++k) changes += bits[k] != bits[(k + 1) % 8];
        return changes <= 2 ? ones : 9;
    }

public:
    /// The L* of rgb's pixels in rectangle r, row-major.
    static std::vector<double> fine_luminance(const ConstImageView<std::uint8_t>& rgb, const Rect& r) {
        const LinearTable lut;
        const std::size_t UW = static_cast<std::size_t>(r.w);
        std::vector<double> L(UW * static_cast<std::size_t>(r.h));
        const int c = rgb.channels();
        for (int y = 0; y < r.h; ++y) {
            const std::uint8_t* p = rgb.row(r.y + y) + std::size_t(r.x) * std::size_t(c);
            double* d = L.data() + static_cast<std::size_t>(y) * UW;
            for (int x = 0; x < r.w; ++x, p += c) {
                const double Y = 0.2126729 * lut.v[p[0]] + 0.7151522 * lut.v[p[1]] + 0.0721750 * lut.v[p[2]];
                d[x] = 116.0 * lab_f(Y) - 16.0;  // as to_luminance()
            }
        }
        return L;
    }

private:
    /// Level `lv` of an image whose fine L* over `area` (which holds lv.crop) is `fine`.
    Measure measure_level(const Level& lv, const std::vector<double>& fine, const Rect& area) const {
        const int f = lv.f, cw = lv.cw, ch = lv.ch;
        const std::size_t N = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch), W = std::size_t(cw);
        const std::size_t UW = static_cast<std::size_t>(area.w);
        std::vector<double> L(N);
        for (int v = 0; v < ch; ++v)
            for (int u = 0; u < cw; ++u) {
                double s = 0;
                const int fy0 = lv.crop.y - area.y + v * f, fx0 = lv.crop.x - area.x + u * f;
                for (int y = fy0; y < fy0 + f; ++y) {
                    const double* p = fine.data() + static_cast<std::size_t>(y) * UW + std::size_t(fx0);
                    for (int x = 0; x < f; ++x) s += p[x];
                }
                L[static_cast<std::size_t>(v) * W + std::size_t(u)] = s / double(f * f);
            }
        Measure m;
        m.block = f;
        for (int v = 1; v + 1 < ch; ++v)
            for (int u = 1; u + 1 < cw; ++u) {
                const std::size_t i = static_cast<std::size_t>(v) * W + std::size_t(u);
                if (!lv.sets[i]) continue;
                double s = 0, s2 = 0;
                for (int dv = -1; dv <= 1; ++dv)
                    for (int du = -1; du <= 1; ++du) {
                        const double x = L[static_cast<std::size_t>(v + dv) * W + std::size_t(u + du)];
                        s += x;
                        s2 += x * x;
                    }
                const double sd = std::sqrt(std::max(0.0, s2 / 9.0 - (s / 9.0) * (s / 9.0)));
                const int code = lbp_code(L, i, W);
                if (lv.sets[i] == kF) {
                    m.hist_f[code] += 1;
                    m.contrast_f += sd;
                    ++m.blocks_f;
                } else {
                    m.hist_r[code] += 1;
                    m.contrast_r += sd;
                    ++m.blocks_r;
                }
            }
        for (int k = 0; k < kCodes; ++k) {
            m.hist_f[k] /= double(m.blocks_f);
            m.hist_r[k] /= double(m.blocks_r);
        }
        m.contrast_f /= double(m.blocks_f);
        m.contrast_r /= double(m.blocks_r);
        return m;
    }
};

}  // namespace detail
CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_TEXTURE_SCALES_HPP
