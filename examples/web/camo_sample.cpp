// camo_sample: runs the whole pipeline on the bundled sample (the `camo demo` scene: the cat's
// face at (150, 182), scale 0.6, on the Black Canyon) and prints the time it took and an FNV-1a
// hash of the output bytes. Built with g++, clang++ and em++ (run under node with NODERAWFS) by
// tools/test_wasm.sh, so the three hashes can be compared and the wasm time put next to the
// native one. Not part of the library.
//
//   camo_sample [--assets DIR] [--runs N] [--seed S] [--difficulty easy|medium|hard]
//               [--at X,Y] [--angle DEG] [--scale S] [--out RESULT.png]
//               [--raw-bg FILE W H C] [--raw-fig FILE W H C]
//
// --raw-bg / --raw-fig read interleaved 8-bit pixels instead of the PNGs (tools/test_web.sh
// passes the pixels the browser decoded, to compare the browser's result with a native run).
// Output (one `key: value` per line): size, time_ms, report_total_ms, hash_image, hash_key.
// SPDX-License-Identifier: MIT
#include <camo/camo.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Weverything"
#elif defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#endif
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>
#include <stb_image_write.h>
#if defined(__clang__)
#pragma clang diagnostic pop
#elif defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#ifndef CAMO_ASSET_DIR
#define CAMO_ASSET_DIR "examples/assets"
#endif

namespace {

std::uint64_t fnv1a64(const std::vector<std::uint8_t>& bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::uint8_t b : bytes) {
        h ^= b;
        h *= 1099511628211ull;
    }
    return h;
}

bool load_png(const std::string& path, camo::Image<std::uint8_t>& out) {
    int w = 0, h = 0, c = 0;
    unsigned char* data = stbi_load(path.c_str(), &w, &h, &c, 0);
    if (!data) {
        std::fprintf(stderr, "camo_sample: %s: cannot read (%s)\n", path.c_str(), stbi_failure_reason());
        return false;
    }
    out = camo::Image<std::uint8_t>::copy_of(camo::ConstImageView<std::uint8_t>(data, w, h, c));
    stbi_image_free(data);
    return true;
}

bool load_raw(const std::string& path, int w, int h, int c, camo::Image<std::uint8_t>& out) {
    if (w <= 0 || h <= 0 || c < 1 || c > 4) {
        std::fprintf(stderr, "camo_sample: %s: bad size %dx%dx%d\n", path.c_str(), w, h, c);
        return false;
    }
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        std::fprintf(stderr, "camo_sample: %s: cannot open\n", path.c_str());
        return false;
    }
    out = camo::Image<std::uint8_t>(w, h, c, 0);
    const std::size_t n = out.storage().size();
    const std::size_t got = std::fread(out.storage().data(), 1, n, f);
    std::fclose(f);
    if (got != n) {
        std::fprintf(stderr, "camo_sample: %s: %zu bytes, expected %zu\n", path.c_str(), got, n);
        return false;
    }
    return true;
}

int usage(const char* why) {
    std::fprintf(stderr, "camo_sample: %s (see the comment at the top of examples/web/camo_sample.cpp)\n", why);
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::string assets = CAMO_ASSET_DIR, out_png, raw_bg, raw_fig;
    int bw = 0, bh = 0, bc = 0, fw = 0, fh = 0, fc = 0, runs = 1;
    camo::Options opt;
    camo::Placement at;
    at.x = 150;
    at.y = 182;
    at.scale = 0.6;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto need = [&](int n) { return i + n < argc; };
        if (a == "--assets" && need(1)) assets = argv[++i];
        else if (a == "--runs" && need(1)) runs = std::max(1, std::atoi(argv[++i]));
        else if (a == "--seed" && need(1)) opt.seed = std::strtoull(argv[++i], nullptr, 10);
        else if (a == "--difficulty" && need(1)) {
            const std::string d = argv[++i];
            if (d == "easy") opt.difficulty = camo::Difficulty::easy;
            else if (d == "medium") opt.difficulty = camo::Difficulty::medium;
            else if (d == "hard") opt.difficulty = camo::Difficulty::hard;
            else return usage("--difficulty must be easy, medium or hard");
        } else if (a == "--at" && need(1)) {
            if (std::sscanf(argv[++i], "%lf,%lf", &at.x, &at.y) != 2) return usage("--at needs X,Y");
        } else if (a == "--angle" && need(1)) at.angle_deg = std::atof(argv[++i]);
        else if (a == "--scale" && need(1)) at.scale = std::atof(argv[++i]);
        else if (a == "--out" && need(1)) out_png = argv[++i];
        else if (a == "--raw-bg" && need(4)) {
            raw_bg = argv[i + 1];
            bw = std::atoi(argv[i + 2]);
            bh = std::atoi(argv[i + 3]);
            bc = std::atoi(argv[i + 4]);
            i += 4;
        } else if (a == "--raw-fig" && need(4)) {
            raw_fig = argv[i + 1];
            fw = std::atoi(argv[i + 2]);
            fh = std::atoi(argv[i + 3]);
            fc = std::atoi(argv[i + 4]);
            i += 4;
        } else return usage(("unknown or incomplete option " + a).c_str());
    }

    camo::Image<std::uint8_t> bg, fig;
    if (!(raw_bg.empty() ? load_png(assets + "/background.png", bg) : load_raw(raw_bg, bw, bh, bc, bg))) return 3;
    if (!(raw_fig.empty() ? load_png(assets + "/cat_face.png", fig) : load_raw(raw_fig, fw, fh, fc, fig))) return 3;
    camo::Scene scene(bg.cview());
    scene.add_figure(fig.cview(), at);

    std::vector<double> ms;
    camo::Result result;
    for (int r = 0; r < runs; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        camo::Expected<camo::Result> res = camo::try_camouflage(scene, opt);
        const auto t1 = std::chrono::steady_clock::now();
        if (!res.ok()) {
            std::fprintf(stderr, "camo_sample: %s\n", res.status().message().c_str());
            return 4;
        }
        ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        result = std::move(res).value();
    }
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    std::printf("size: %dx%d, figure %dx%d at %g,%g angle %g scale %g, %s, seed %llu\n", bg.width(), bg.height(),
                fig.width(), fig.height(), at.x, at.y, at.angle_deg, at.scale, camo::difficulty_name(opt.difficulty),
                static_cast<unsigned long long>(opt.seed));
    std::printf("time_ms: median %.1f min %.1f runs %d\n", sorted[sorted.size() / 2], sorted.front(), runs);
    std::printf("report_total_ms: %.1f", result.report.total_ms);
    for (const auto& t : result.report.timings_ms) std::printf(" %s=%.1f", t.first.c_str(), t.second);
    std::printf("\n");
    std::printf("hash_image: %016llx\n", static_cast<unsigned long long>(fnv1a64(result.image.storage())));
    std::printf("hash_key: %016llx\n", static_cast<unsigned long long>(fnv1a64(result.answer_key.storage())));
    if (!out_png.empty()) {
        const camo::Image<std::uint8_t>& img = result.image;
        if (!stbi_write_png(out_png.c_str(), img.width(), img.height(), img.channels(), img.storage().data(),
                            static_cast<int>(img.stride()))) {
            std::fprintf(stderr, "camo_sample: cannot write %s\n", out_png.c_str());
            return 5;
        }
    }
    return 0;
}
