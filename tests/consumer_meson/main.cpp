// Meson consumer of camo: hides a small procedural figure and returns 0 when the library works
// (the version macros match what Meson found, an image comes back of the background's size).
#include <camo/camo.hpp>

#include <cstdio>
#include <cstring>

int main(int argc, char**) {
    if (argc > 1) {  // the version the build found, for the test to compare
        std::printf("%d.%d.%d\n", CAMO_VERSION_MAJOR, CAMO_VERSION_MINOR, CAMO_VERSION_PATCH);
        return 0;
    }
    camo::Image<std::uint8_t> bg(96, 80, 3), fig(40, 30, 4, 0);
    camo::detail::Rng rng(3);
    for (auto& v : bg.storage()) v = static_cast<std::uint8_t>(60 + rng.below(120));
    for (int y = 4; y < 26; ++y)
        for (int x = 4; x < 36; ++x) {
            for (int c = 0; c < 3; ++c) fig.at(x, y, c) = static_cast<std::uint8_t>(x < 20 ? 40 : 200);
            fig.at(x, y, 3) = 255;
        }
    camo::Scene scene(bg.cview());
    camo::Placement at;
    at.x = 48;
    at.y = 40;
    scene.add_figure(fig.cview(), at);
    camo::Options opt;
    opt.difficulty = camo::Difficulty::easy;
    const camo::Expected<camo::Result> r = camo::try_camouflage(scene, opt);
    if (!r.ok()) return std::fprintf(stderr, "consumer: %s\n", r.status().message().c_str()), 1;
    return r->image.width() == 96 && r->image.height() == 80 ? 0 : 1;
}
