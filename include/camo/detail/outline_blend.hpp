// camo - the gradient-domain outline blend (Options::outline_blend).
// SPDX-License-Identifier: MIT
//
// Part of pipeline.hpp, which includes it at its end: not a header of its own.
#ifndef CAMO_DETAIL_OUTLINE_BLEND_HPP
#define CAMO_DETAIL_OUTLINE_BLEND_HPP

#ifndef CAMO_PIPELINE_HPP
#error "camo/detail/outline_blend.hpp is a part of camo/pipeline.hpp: include <camo/pipeline.hpp>"
#endif

#include "macro_scope.hpp"

CAMO_NAMESPACE_BEGIN

namespace detail {
/// The outline blend of Options::outline_blend on `img` (3 channels): for the region pixels
/// within `band` pixels (4-neighbour steps) of a non-region pixel, solves Laplace(o) = 0 with
/// o = background - img across the outline (img taken from the region side) and o = 0 deeper
/// inside, and adds o. Pixels outside the band are untouched.
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                             PoissonSolver solver = PoissonSolver::ssor);
/// (works on the box around the region grown by one pixel: the same result, less memory)
/// `box`: the region's bounding box when the caller knows it (mask_bbox(region)).
inline void blend_outline(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                          const Rect* box = nullptr, PoissonSolver solver = PoissonSolver::ssor) {
    const Rect b = box ? *box : mask_bbox(region);
    if (b.empty()) return;
    const int x0 = std::max(0, b.x - 1), y0 = std::max(0, b.y - 1);
    const int x1 = std::min(img.width(), b.right() + 1), y1 = std::min(img.height(), b.bottom() + 1);
    blend_outline_in(img.sub(x0, y0, x1 - x0, y1 - y0), region.sub(x0, y0, x1 - x0, y1 - y0), band, solver);
}
inline void blend_outline_in(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region, int band,
                             PoissonSolver solver) {
    const int W = img.width(), H = img.height();
    const std::size_t N = std::size_t(W) * std::size_t(H);
    std::vector<int> depth(N, 0);  // 4-neighbour steps to the nearest non-region pixel (0 outside)
    std::vector<std::size_t> frontier, next;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::size_t i = std::size_t(y) * std::size_t(W) + std::size_t(x);
            if (!region.at(x, y)) continue;
            depth[i] = band + 1;
            const bool edge = (x > 0 && !region.at(x - 1, y)) || (x + 1 < W && !region.at(x + 1, y)) ||
                              (y > 0 && !region.at(x, y - 1)) || (y + 1 < H && !region.at(x, y + 1));
            if (edge) {
                depth[i] = 1;
                frontier.push_back(i);
            }
        }
    for (int d = 2; d <= band && !frontier.empty(); ++d) {
        next.clear();
        for (std::size_t i : frontier) {
            const int x = int(i % std::size_t(W)), y = int(i / std::size_t(W));
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
            for (int k = 0; k < 4; ++k) {
                if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
                const std::size_t j = std::size_t(ny[k]) * std::size_t(W) + std::size_t(nx[k]);
                if (depth[j] > d) {
                    depth[j] = d;
                    next.push_back(j);
                }
            }
        }
        frontier.swap(next);
    }
    Mask bandm = image_like<std::uint8_t>(region, 1, 0);
    std::size_t nb = 0;
    for (std::size_t i = 0; i < N; ++i)
        if (depth[i] >= 1 && depth[i] <= band) {
            bandm.storage()[i] = 255;
            ++nb;
        }
    if (nb == 0) return;
    const PoissonSystem sys = poisson_system(bandm.cview());
    std::vector<double> guide(N, 0.0), bnd(N, 0.0);
    std::array<std::vector<double>, 3> b, x;
    for (int c = 0; c < 3; ++c) {
        // boundary values of the offset: outside the region, background minus the mean of its
        // region neighbours; deeper inside, 0
        std::fill(bnd.begin(), bnd.end(), 0.0);
        for (int y = 0; y < H; ++y)
            for (int xx = 0; xx < W; ++xx) {
                if (region.at(xx, y)) continue;
                double sum = 0;
                int n = 0;
                const int nx[4] = {xx - 1, xx + 1, xx, xx}, ny[4] = {y, y, y - 1, y + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H || !region.at(nx[k], ny[k])) continue;
                    sum += img.at(nx[k], ny[k], c);
                    ++n;
                }
                if (n) bnd[std::size_t(y) * std::size_t(W) + std::size_t(xx)] = double(img.at(xx, y, c)) - sum / n;
            }
        poisson_rhs(sys, guide, bnd, b[std::size_t(c)], x[std::size_t(c)]);
    }
    // (each channel's offset reads only its own channel: the three are solved together, each
    // lane the bits of its own poisson_solve)
    (void)poisson_solve_lanes<3>(solver, sys, {&b[0], &b[1], &b[2]}, {&x[0], &x[1], &x[2]}, 2000, 1e-6);
    for (int c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < sys.pixel.size(); ++k) {
            const int p = sys.pixel[k];
            std::uint8_t& v = img.at(p % W, p / W, c);
            v = to_u8(static_cast<float>(double(v) + x[std::size_t(c)][k]));
        }
}

/// The seam blend of Options::seam_blend on `img` (3 channels), whose region pixels were
/// copied from `source` (the background) at the pixels in `provenance` (y*width+x, -1 outside
/// the region): over all region pixels, the offset o minimising the sum over 4-neighbour pairs
/// (p, q) of
///     (o_p - o_q - (t_pq - (img_p - img_q)))^2,
///     t_pq = img_p - img_q                          inside one pasted piece (same source offset),
///     t_pq = (step of p's piece + step of q's) / 2  across a join or the outline,
/// where a piece's step is the source's own difference across the same edge at the piece's place
/// (outside the region, q's piece is the background itself), with o = 0 outside the region, is
/// added (a Poisson equation, Perez et al. 2003). The joins then carry the texture's own steps
/// instead of the jump between two pieces: on a smooth background (bokeh) the blocky patchwork
/// goes, and the texture inside every piece stays.
inline void blend_seams(ImageView<std::uint8_t> img, const ConstImageView<std::uint8_t>& region,
                        const ConstImageView<std::int32_t>& provenance, const ConstImageView<std::uint8_t>& source,
                        PoissonSolver solver = PoissonSolver::ssor) {
    const int W = img.width(), H = img.height();
    const PoissonSystem sys = poisson_system(region);
    const std::size_t n = sys.pixel.size();
    if (n == 0) return;
    auto src_of = [&](int x, int y) {  // the source pixel of (x, y): its provenance, or itself outside
        return region.at(x, y) ? int(provenance.at(x, y)) : y * W + x;
    };
    auto value = [&](int s, int c) { return double(source.at(s % W, s / W, std::min(c, source.channels() - 1))); };
    const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
    std::array<std::vector<double>, 3> bs, xs;
    for (int c = 0; c < 3; ++c) {
        std::vector<double>& b = bs[std::size_t(c)];
        std::vector<double>& x = xs[std::size_t(c)];
        b.assign(n, 0.0);
        x.assign(n, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            const int p = sys.pixel[k], px = p % W, py = p / W, sp = src_of(px, py);
            double sum = 0;
            for (int j = 0; j < 4; ++j) {
                const int qx = px + dx[j], qy = py + dy[j];
                if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
                const int sq = src_of(qx, qy);
                const int spx = sp % W + dx[j], spy = sp / W + dy[j];  // p's piece, one step on
                const int sqx = sq % W - dx[j], sqy = sq / W - dy[j];  // q's piece, one step back
                if (spx == sq % W && spy == sq / W) continue;          // one piece: t = img_p - img_q
                const bool a_in = spx >= 0 && spy >= 0 && spx < W && spy < H;
                const bool b_in = sqx >= 0 && sqy >= 0 && sqx < W && sqy < H;
                double t = 0;
                int m = 0;
                if (a_in) {
                    t += value(sp, c) - value(spy * W + spx, c);
                    ++m;
                }
                if (b_in) {
                    t += value(sqy * W + sqx, c) - value(sq, c);
                    ++m;
                }
                if (m) t /= m;
                sum += t - (double(img.at(px, py, c)) - double(img.at(qx, qy, c)));
            }
            b[k] = sum;
        }
    }
    // (each channel's right-hand side reads only its own channel: solved together, each lane the
    // bits of its own poisson_pcg)
    (void)poisson_solve_lanes<3>(solver, sys, {&bs[0], &bs[1], &bs[2]}, {&xs[0], &xs[1], &xs[2]}, 4000, 1e-6);
    for (int c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < n; ++k) {
            const int p = sys.pixel[k];
            std::uint8_t& v = img.at(p % W, p / W, c);
            v = to_u8(static_cast<float>(double(v) + xs[std::size_t(c)][k]));
        }
}
}  // namespace detail

CAMO_NAMESPACE_END
#include "macro_unscope.hpp"

#endif  // CAMO_DETAIL_OUTLINE_BLEND_HPP
