#include "camo_test.hpp"

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_color {

namespace {
struct Ref {
    int r, g, b;
    double L, a, bb;
};
}  // namespace

TEST_CASE("color: sRGB to CIELab (D65) matches published reference values to 0.01") {
    // Reference values: Lindbloom's calculator / CIE formulas, sRGB with D65 white.
    const Ref refs[] = {
        {255, 0, 0, 53.2408, 80.0925, 67.2032},      {0, 255, 0, 87.7347, -86.1827, 83.1793},
        {0, 0, 255, 32.2970, 79.1875, -107.8602},    {255, 255, 0, 97.1393, -21.5537, 94.4780},
        {0, 255, 255, 91.1132, -48.0875, -14.1312},  {255, 0, 255, 60.3242, 98.2343, -60.8249},
        {255, 255, 255, 100.0, 0.0, 0.0},            {0, 0, 0, 0.0, 0.0, 0.0},
        {128, 128, 128, 53.5850, 0.0, 0.0},
    };
    for (const Ref& r : refs) {
        float lab[3];
        camo::srgb8_to_lab(std::uint8_t(r.r), std::uint8_t(r.g), std::uint8_t(r.b), lab);
        CHECK(std::fabs(lab[0] - r.L) < 0.01);
        CHECK(std::fabs(lab[1] - r.a) < 0.01);
        CHECK(std::fabs(lab[2] - r.bb) < 0.01);
    }
}

TEST_CASE("color: Lab round trip returns every grey and random colours exactly") {
    for (int v = 0; v < 256; ++v) {
        float lab[3];
        std::uint8_t out[3];
        camo::srgb8_to_lab(std::uint8_t(v), std::uint8_t(v), std::uint8_t(v), lab);
        camo::lab_to_srgb8(lab[0], lab[1], lab[2], out);
        CHECK(int(out[0]) == v);
        CHECK(int(out[1]) == v);
        CHECK(int(out[2]) == v);
        CHECK(std::fabs(lab[1]) < 1e-3);
    }
    camo::detail::Rng rng(11);
    for (int k = 0; k < 2000; ++k) {
        const std::uint8_t c[3] = {std::uint8_t(rng.below(256)), std::uint8_t(rng.below(256)), std::uint8_t(rng.below(256))};
        float lab[3];
        std::uint8_t out[3];
        camo::srgb8_to_lab(c[0], c[1], c[2], lab);
        camo::lab_to_srgb8(lab[0], lab[1], lab[2], out);
        for (int ch = 0; ch < 3; ++ch) CHECK(int(out[ch]) == int(c[ch]));
    }
}

TEST_CASE("color: own n-th root agrees with libm and image conversions agree with the pixel function") {
    camo::detail::Rng rng(2);
    for (int k = 0; k < 500; ++k) {
        const double x = std::ldexp(rng.uniform(0.5, 1.0), int(rng.between(-40, 40)));
        CHECK(camo::detail::nth_root(x, 3) == doctest::Approx(std::cbrt(x)).epsilon(1e-15));
        CHECK(camo::detail::cube_root(x) == doctest::Approx(std::cbrt(x)).epsilon(1e-15));
        CHECK(camo::detail::nth_root(x, 5) == doctest::Approx(std::pow(x, 0.2)).epsilon(1e-15));
    }
    camo::Image<std::uint8_t> img(7, 3, 4);
    for (auto& v : img.storage()) v = std::uint8_t(rng.below(256));
    camo::Image<float> lab = camo::to_lab(img.cview());
    camo::Image<float> L = camo::to_luminance(img.cview());
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 7; ++x) {
            float ref[3];
            const std::uint8_t* p = img.px(x, y);
            camo::srgb8_to_lab(p[0], p[1], p[2], ref);
            for (int c = 0; c < 3; ++c) CHECK(lab.at(x, y, c) == ref[c]);
            CHECK(L.at(x, y) == doctest::Approx(ref[0]).epsilon(1e-6));
        }
    CAMO_CHECK_ERROR(camo::to_lab(camo::ConstImageView<std::uint8_t>()), camo::Errc::empty_input);
}

TEST_CASE("color: the conversions refuse bad images with their Errc, in both modes") {
    std::vector<std::uint8_t> buf(64, 7);
    camo::Limits lim;
    lim.max_pixels = 3;
    CAMO_CHECK_ERROR(camo::to_lab(camo::ConstImageView<std::uint8_t>(buf.data(), 2, 2, 3), camo_test::with_limits(lim)), camo::Errc::limit_exceeded);
    CAMO_CHECK_ERROR(camo::to_luminance(camo::ConstImageView<std::uint8_t>()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::to_luminance(camo::ConstImageView<std::uint8_t>(buf.data(), 2, 2, 3, 4)),
                     camo::Errc::invalid_argument);  // stride < width*channels
    CAMO_CHECK_ERROR(camo::to_luminance(camo::ConstImageView<std::uint8_t>(buf.data(), 2, 2, 3), camo_test::with_limits(lim)),
                     camo::Errc::limit_exceeded);
    std::vector<float> fbuf(64, 50.0f);
    CAMO_CHECK_ERROR(camo::lab_to_srgb(camo::ConstImageView<float>()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::lab_to_srgb(camo::ConstImageView<float>(fbuf.data(), 2, 2, 1)), camo::Errc::invalid_argument);
    const camo::Image<std::uint8_t> rgb = camo::lab_to_srgb(camo::ConstImageView<float>(fbuf.data(), 2, 2, 3));
    CHECK(rgb.channels() == 3);
}

}  // namespace unit_color
