// Reads the binary PNM test images (P6 RGB, P7 RGB_ALPHA) so the tests need no image library.
#ifndef CAMO_TESTS_PNM_HPP
#define CAMO_TESTS_PNM_HPP

#include <camo/camo.hpp>

#include <cstdio>
#include <cstring>
#include <string>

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

}  // namespace camo_test

#endif
