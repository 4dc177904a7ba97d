// Writes the seed corpora of the fuzz harnesses (run by tools/test_fuzz.sh, output not committed):
//   make_corpus ASSET_DIR OUT_DIR
// OUT_DIR/load: small PNG (1 to 4 channels), JPEG (baseline, from stb_image_write), BMP, TGA, HDR
// and PNM files made from the bundled sample, besides the sample PNGs themselves (copied by the
// script). OUT_DIR/pipeline: a few byte strings for fuzz_pipeline (an empty input is a valid scene).
#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

struct Img {
    int w = 0, h = 0, c = 0;
    std::vector<unsigned char> px;
};

Img load(const std::string& path) {
    Img r;
    unsigned char* d = stbi_load(path.c_str(), &r.w, &r.h, &r.c, 0);
    if (!d) {
        std::fprintf(stderr, "make_corpus: cannot read %s\n", path.c_str());
        std::exit(1);
    }
    r.px.assign(d, d + std::size_t(r.w) * std::size_t(r.h) * std::size_t(r.c));
    stbi_image_free(d);
    return r;
}

// Box-filtered to w x h with `c` channels (taken from the first channels, grey = channel mean).
Img shrink(const Img& s, int w, int h, int c) {
    Img r;
    r.w = w;
    r.h = h;
    r.c = c;
    r.px.resize(std::size_t(w) * std::size_t(h) * std::size_t(c));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int x0 = x * s.w / w, x1 = std::max(x0 + 1, (x + 1) * s.w / w);
            const int y0 = y * s.h / h, y1 = std::max(y0 + 1, (y + 1) * s.h / h);
            double acc[4] = {0, 0, 0, 0};
            for (int v = y0; v < y1; ++v)
                for (int u = x0; u < x1; ++u) {
                    const unsigned char* p = &s.px[(std::size_t(v) * std::size_t(s.w) + std::size_t(u)) * std::size_t(s.c)];
                    const double grey = s.c >= 3 ? (p[0] + p[1] + p[2]) / 3.0 : p[0];
                    const double alpha = (s.c == 2 || s.c == 4) ? p[s.c - 1] : 255.0;
                    if (c == 1) acc[0] += grey;
                    if (c == 2) acc[0] += grey, acc[1] += alpha;
                    if (c >= 3)
                        for (int k = 0; k < 3; ++k) acc[k] += s.c >= 3 ? p[k] : p[0];
                    if (c == 4) acc[3] += alpha;
                }
            const double n = double(x1 - x0) * double(y1 - y0);
            for (int k = 0; k < c; ++k)
                r.px[(std::size_t(y) * std::size_t(w) + std::size_t(x)) * std::size_t(c) + std::size_t(k)] =
                    static_cast<unsigned char>(acc[k] / n + 0.5);
        }
    return r;
}

void check(int ok, const std::string& path) {
    if (!ok) {
        std::fprintf(stderr, "make_corpus: cannot write %s\n", path.c_str());
        std::exit(1);
    }
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& b) {
    FILE* f = std::fopen(path.c_str(), "wb");
    check(f != nullptr, path);
    check(b.empty() || std::fwrite(b.data(), 1, b.size(), f) == b.size(), path);
    check(std::fclose(f) == 0, path);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: make_corpus ASSET_DIR OUT_DIR\n");
        return 2;
    }
    const std::string assets = argv[1], out = argv[2], L = out + "/load/", P = out + "/pipeline/";
    const Img bg = load(assets + "/background.png"), face = load(assets + "/cat_face.png");
    const Img bg_small = shrink(bg, 64, 47, 3), face_small = shrink(face, 45, 30, 4);
    check(stbi_write_jpg((L + "background_q75.jpg").c_str(), bg_small.w, bg_small.h, 3, bg_small.px.data(), 75), L);
    const Img face_rgb = shrink(face, 90, 60, 3);
    check(stbi_write_jpg((L + "cat_face_q40.jpg").c_str(), face_rgb.w, face_rgb.h, 3, face_rgb.px.data(), 40), L);
    const Img grey = shrink(bg, 32, 24, 1);
    check(stbi_write_jpg((L + "grey_q90.jpg").c_str(), grey.w, grey.h, 1, grey.px.data(), 90), L);
    check(stbi_write_png((L + "background_small.png").c_str(), bg_small.w, bg_small.h, 3, bg_small.px.data(), 0), L);
    check(stbi_write_png((L + "cat_face_small.png").c_str(), face_small.w, face_small.h, 4, face_small.px.data(), 0), L);
    check(stbi_write_png((L + "grey.png").c_str(), grey.w, grey.h, 1, grey.px.data(), 0), L);
    const Img ga = shrink(face, 20, 14, 2);
    check(stbi_write_png((L + "grey_alpha.png").c_str(), ga.w, ga.h, 2, ga.px.data(), 0), L);
    const Img one = shrink(face, 1, 1, 4);
    check(stbi_write_png((L + "one_pixel.png").c_str(), 1, 1, 4, one.px.data(), 0), L);
    const Img tiny = shrink(bg, 12, 9, 3);
    check(stbi_write_bmp((L + "tiny.bmp").c_str(), tiny.w, tiny.h, 3, tiny.px.data()), L);
    check(stbi_write_tga((L + "tiny.tga").c_str(), tiny.w, tiny.h, 3, tiny.px.data()), L);
    std::vector<float> hdr(tiny.px.size());
    for (std::size_t i = 0; i < hdr.size(); ++i) hdr[i] = tiny.px[i] / 64.0f;
    check(stbi_write_hdr((L + "tiny.hdr").c_str(), tiny.w, tiny.h, 3, hdr.data()), L);
    std::vector<unsigned char> pnm;
    const std::string head = "P6\n12 9\n255\n";
    pnm.assign(head.begin(), head.end());
    pnm.insert(pnm.end(), tiny.px.begin(), tiny.px.end());
    write_bytes(L + "tiny.ppm", pnm);

    // pipeline seeds: empty (a valid 32x32 scene), zeros, and a few pseudo-random strings
    write_bytes(P + "empty", {});
    write_bytes(P + "zeros_128", std::vector<unsigned char>(128, 0));
    std::uint64_t s = 0x9E3779B97F4A7C15ull;
    for (int k = 0; k < 8; ++k) {
        std::vector<unsigned char> b(std::size_t(48 + 64 * k));
        for (unsigned char& v : b) {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            v = static_cast<unsigned char>(s >> 56);
        }
        write_bytes(P + "random_" + std::to_string(k), b);
    }
    std::printf("make_corpus: wrote %s and %s\n", L.c_str(), P.c_str());
    return 0;
}
