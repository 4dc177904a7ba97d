#include "camo_test.hpp"
#include "hooks.hpp"

#include <cstring>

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

TEST_CASE("color: to_lab_fast is within 4e-5 L* and 2e-4 a*, b* of to_lab, with the scalar reference's bits") {
    // every r and g, every third b: 5.6 million colours, in rows of 4096 (4-pixel lanes and tails)
    const int W = 4096, H = 86 * 256 * 256 / W;
    camo::Image<std::uint8_t> img(W, H, 3);
    std::size_t i = 0;
    for (int r = 0; r < 256; ++r)
        for (int g = 0; g < 256; ++g)
            for (int b = 0; b < 256; b += 3, ++i) {
                img.storage()[3 * i] = std::uint8_t(r);
                img.storage()[3 * i + 1] = std::uint8_t(g);
                img.storage()[3 * i + 2] = std::uint8_t(b);
            }
    REQUIRE(i == std::size_t(W) * std::size_t(H));
    const camo::Image<float> fast = camo::to_lab_fast(img.cview()).value();
    const camo::Image<float> exact = camo::to_lab(img.cview()).value();
    const camo::detail::FastLab fl;
    double err[3] = {0, 0, 0};
    std::size_t differ = 0;
    for (std::size_t k = 0; k < i; ++k) {
        for (int c = 0; c < 3; ++c)
            err[c] = std::max(err[c], std::fabs(double(fast.storage()[3 * k + std::size_t(c)]) -
                                                double(exact.storage()[3 * k + std::size_t(c)])));
        float ref[3];  // the one-pixel scalar code, which compilers without vector extensions run
        camo::detail::FastLab::pixel(fl.lin[img.storage()[3 * k]], fl.lin[img.storage()[3 * k + 1]],
                                     fl.lin[img.storage()[3 * k + 2]], ref);
        differ += std::memcmp(ref, &fast.storage()[3 * k], sizeof ref) != 0;
    }
    INFO("max error L* " << err[0] << ", a* " << err[1] << ", b* " << err[2]);
    CHECK(err[0] < 4e-5);
    CHECK(err[1] < 2e-4);
    CHECK(err[2] < 2e-4);
    CHECK(differ == 0);
    // grey (1 and 2 channels) and RGBA, odd widths (the 4-pixel lanes' tails): as RGB
    camo::Image<std::uint8_t> rgba(7, 3, 4), grey(5, 2, 2), rgb(7, 3, 3), grey3(5, 2, 3);
    for (std::size_t k = 0; k < 21; ++k)
        for (int c = 0; c < 4; ++c) {
            rgba.storage()[4 * k + std::size_t(c)] = std::uint8_t(k * 41 + std::size_t(c) * 77);
            if (c < 3) rgb.storage()[3 * k + std::size_t(c)] = std::uint8_t(k * 41 + std::size_t(c) * 77);
        }
    for (std::size_t k = 0; k < 10; ++k) {
        grey.storage()[2 * k] = std::uint8_t(k * 29);
        grey.storage()[2 * k + 1] = 255;
        for (int c = 0; c < 3; ++c) grey3.storage()[3 * k + std::size_t(c)] = std::uint8_t(k * 29);
    }
    CHECK(camo::to_lab_fast(rgba.cview()).value().storage() == camo::to_lab_fast(rgb.cview()).value().storage());
    CHECK(camo::to_lab_fast(grey.cview()).value().storage() == camo::to_lab_fast(grey3.cview()).value().storage());
}

TEST_CASE("color: to_lab_fast gives the same bits everywhere and with a parallel hook, and refuses bad images") {
    const camo::Image<std::uint8_t> img = camo_test::texture(133, 71, 3);
    const camo::Image<float> lab = camo::to_lab_fast(img.cview()).value();
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the floats' bits
    for (float v : lab.storage()) {
        std::uint32_t u;
        std::memcpy(&u, &v, sizeof u);
        for (int k = 0; k < 4; ++k) h = (h ^ ((u >> (8 * k)) & 0xffu)) * 1099511628211ull;
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    MESSAGE("to_lab_fast digest " << hex);
    CHECK(std::string(hex) == "78527710b887bbaf");  // (g++, clang++ and em++ alike)
    CHECK(camo::to_lab_fast(img.cview(), camo_test::with_parallel(camo_test::thread_hook(3))).value().storage() ==
          lab.storage());
    // into a caller's buffer (a strided window of a bigger image): the same bits, nothing else written
    camo::Image<float> big(140, 75, 3, -7.0f);
    const camo::ImageView<float> win = big.view().sub(3, 2, 133, 71);
    CHECK(camo::to_lab_fast(img.cview(), win).ok());
    std::size_t differ = 0, outside = 0;
    for (int y = 0; y < 75; ++y)
        for (int x = 0; x < 140; ++x)
            for (int c = 0; c < 3; ++c) {
                const bool in = x >= 3 && x < 136 && y >= 2 && y < 73;
                if (in)
                    differ += std::memcmp(&big.at(x, y, c), &lab.at(x - 3, y - 2, c), sizeof(float)) != 0;
                else
                    outside += big.at(x, y, c) != -7.0f;
            }
    CHECK(differ == 0);
    CHECK(outside == 0);
    // a buffer of the wrong size or channels is refused by name, untouched
    camo::Image<float> small(10, 10, 3, 5.0f), grey(133, 71, 1, 5.0f);
    const camo::Status wrong =
        camo_test::expected_of([&] { return camo::to_lab_fast(img.cview(), small.view()); });
    CHECK(wrong.code() == camo::Errc::invalid_argument);
    CHECK(wrong.message().find("out is 10x10") != std::string::npos);
    CAMO_CHECK_ERROR(camo::to_lab_fast(img.cview(), grey.view()), camo::Errc::invalid_argument);
    std::size_t touched = 0;
    for (float v : small.storage()) touched += v != 5.0f;
    for (float v : grey.storage()) touched += v != 5.0f;
    CHECK(touched == 0);
    std::vector<std::uint8_t> buf(64, 7);
    camo::Limits lim;
    lim.max_pixels = 3;
    CAMO_CHECK_ERROR(camo::to_lab_fast(camo::ConstImageView<std::uint8_t>()), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::to_lab_fast(camo::ConstImageView<std::uint8_t>(buf.data(), 2, 2, 3, 4)),
                     camo::Errc::invalid_argument);
    CAMO_CHECK_ERROR(
        camo::to_lab_fast(camo::ConstImageView<std::uint8_t>(buf.data(), 2, 2, 3), camo_test::with_limits(lim)),
        camo::Errc::limit_exceeded);
}

}  // namespace unit_color
