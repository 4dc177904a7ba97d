// The smallest embedding of camo: pixels in, pixels out, no files. A game engine hands over its
// own RGBA buffers (any row stride) and gets the camouflage image and the answer key back.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include <cstdint>
#include <cstdio>
#include <vector>

int main() {
    // Caller-owned pixels: a 320x240 RGB "photo" (bands of bark-like texture) and a 96x96 RGBA
    // figure (a disc, darker on one side). Any source will do: a decoded PNG, a render target.
    const int W = 320, H = 240, F = 96;
    std::vector<std::uint8_t> bg(W * H * 3), fig(F * F * 4, 0);
    std::uint32_t noise = 3;  // a small LCG: any texture will do
    auto next = [&noise](std::uint32_t n) { return ((noise = noise * 1664525u + 1013904223u) >> 16) % n; };
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c)
                bg[(y * W + x) * 3 + c] = std::uint8_t(70 + 60 * ((x / 23 + y / 31) % 3) + int(next(40)) - c * 10);
    for (int y = 0; y < F; ++y)
        for (int x = 0; x < F; ++x)
            if ((x - 48) * (x - 48) + (y - 48) * (y - 48) < 44 * 44) {
                for (int c = 0; c < 3; ++c) fig[(y * F + x) * 4 + c] = std::uint8_t(x < 48 ? 60 : 190);
                fig[(y * F + x) * 4 + 3] = 255;  // alpha = the figure's mask
            }

    // --- the dozen lines: wrap, describe, run, read back ---
    camo::Scene scene(camo::ConstImageView<std::uint8_t>(bg.data(), W, H, 3));
    camo::Placement at;
    at.x = 160;
    at.y = 120;
    scene.add_figure(camo::ConstImageView<std::uint8_t>(fig.data(), F, F, 4), at);
    camo::Options options;
    options.difficulty = camo::Difficulty::medium;
    options.seed = 42;
    camo::Expected<camo::Result> r = camo::try_camouflage(scene, options);  // never throws
    if (!r.ok()) {
        std::fprintf(stderr, "camo: %s\n", r.status().message().c_str());
        return 1;
    }
    const camo::Image<std::uint8_t>& out = r->image;      // W x H x 3, packed rows
    const camo::Image<std::uint8_t>& key = r->answer_key;  // 0 background, 1 the figure
    // --- end ---

    std::size_t hidden = 0;
    for (std::uint8_t v : key.storage()) hidden += v != 0;
    std::printf("camouflage image %dx%d, figure of %zu pixels in box (%d, %d, %d x %d), %.0f ms\n", out.width(),
                out.height(), hidden, r->figures[0].bbox.x, r->figures[0].bbox.y, r->figures[0].bbox.w,
                r->figures[0].bbox.h, r->report.total_ms);
    return 0;
}
