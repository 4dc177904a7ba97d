// Reads the binary PNM test images (P6 RGB, P7 RGB_ALPHA) so the tests need no image library.
#ifndef CAMO_TESTS_PNM_HPP
#define CAMO_TESTS_PNM_HPP

#include <camo/camo.hpp>

#include <cstdio>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace camo_test {

inline std::string data_path(const char* name) { return std::string(CAMO_SOURCE_DIR) + "/tests/data/" + name; }

/// Loads a P6 or P7 file; returns an empty image on any problem.
inline camo::Image<std::uint8_t> load_pnm(const std::string& path) {
    camo::Image<std::uint8_t> img;
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return img;
    char magic[3] = {0, 0, 0};
    int w = 0, h = 0, c = 0, maxval = 0;
    if (std::fscanf(f, "%2s", magic) != 1) {
        std::fclose(f);
        return img;
    }
    if (std::strcmp(magic, "P6") == 0) {
        if (std::fscanf(f, "%d %d %d", &w, &h, &maxval) != 3) w = 0;
        std::fgetc(f);
        c = 3;
    } else if (std::strcmp(magic, "P7") == 0) {
        char key[32];
        while (std::fscanf(f, "%31s", key) == 1 && std::strcmp(key, "ENDHDR") != 0) {
            if (std::strcmp(key, "WIDTH") == 0 && std::fscanf(f, "%d", &w) != 1) w = 0;
            if (std::strcmp(key, "HEIGHT") == 0 && std::fscanf(f, "%d", &h) != 1) h = 0;
            if (std::strcmp(key, "DEPTH") == 0 && std::fscanf(f, "%d", &c) != 1) c = 0;
            if (std::strcmp(key, "MAXVAL") == 0 && std::fscanf(f, "%d", &maxval) != 1) maxval = 0;
        }
        std::fgetc(f);
    }
    if (w > 0 && h > 0 && c > 0 && maxval == 255) {
        img = camo::Image<std::uint8_t>(w, h, c);
        if (std::fread(img.data(), 1, img.storage().size(), f) != img.storage().size()) img = camo::Image<std::uint8_t>();
    }
    std::fclose(f);
    return img;
}

/// The bundled sample (tests/data): a 256-wide background and the cat face with alpha.
struct Sample {
    camo::Image<std::uint8_t> bg, face;
};
inline const Sample& sample() {
    static const Sample s = [] {
        Sample r;
        r.bg = load_pnm(data_path("sample_bg.ppm"));
        r.face = load_pnm(data_path("sample_face.pam"));
        return r;
    }();
    return s;
}
/// The sample's background with its face at (x, y), at this scale.
inline camo::Scene face_scene(double x, double y, double scale) {
    camo::Scene scene(sample().bg.cview());
    camo::Placement at;
    at.x = x;
    at.y = y;
    at.scale = scale;
    scene.add_figure(sample().face.cview(), at);
    return scene;
}
/// The sample scene: the face at (75, 92), scale 0.6.
inline camo::Scene sample_scene() { return face_scene(75, 92, 0.6); }
/// The face at scale 2.2 (a box of about 211 x 163): a figure large enough for the synthesis at
/// its own scale (Options::scale_synthesis: findability cell 7, structure scale 3).
inline camo::Scene large_face_scene() { return face_scene(128, 94, 2.2); }

/// FNV-1a of a byte vector (the golden hashes).
inline std::uint64_t fnv1a(const std::vector<std::uint8_t>& bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint8_t v : bytes) {
        h ^= v;
        h *= 1099511628211ull;
    }
    return h;
}

/// The same image everywhere: camouflage(sample_scene(), golden_options()) hashes to this on
/// g++ -O2, clang++ -O2, the sanitizer and no-exceptions builds and em++, with and without a
/// parallel hook. A change to any decision of the pipeline changes it; update it only with a
/// note of why. (0x20192b94fd6c948d until the default seam refinement went from two sweeps to
/// one: the second lowered the seam energy by only 2-4% more. 0x3e2f341470089b13 until difficulty
/// became a findability band: the closed loop's map and pixel clue, the automatic key features.
/// 0xd0d8df14f8371586 until the loop went on to within 0.04 of the band's target instead of
/// stopping at the first try in the band, easy aimed at 0.64 instead of 0.68, and easy's map
/// clue stopped taking out a layout the map already had. 0xf32f27f7b5e35539 until the synthesis
/// kept sources much smoother than the place out: SynthesisOptions::smooth_penalty.)
constexpr std::uint64_t golden_sample_hash = 0xa558e2df338e2990ull;
inline camo::Options golden_options() {
    camo::Options o;  // the defaults, but for a smaller k-means
    o.synthesis.clusters = 64;
    o.seed = 2010;
    return o;
}

/// golden_options() at medium in the open loop (explicit lambda and clue), with no outline blend
/// and no automatic key features, and distractors: the pieces' joins show, so the seam blend by
/// score, the band match and the detail transfer all run on the sample.
inline camo::Options open_loop_options() {
    camo::Options o = golden_options();
    o.difficulty = camo::Difficulty::medium;
    o.closed_loop = false;
    o.lambda = 0.3;
    o.clue = 12.0;
    o.auto_critical = false;
    o.outline_blend = 0;
    o.distractor_ratio = 0.5;
    return o;
}

}  // namespace camo_test

#endif
