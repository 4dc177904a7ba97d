#include "camo_test.hpp"

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_image {

TEST_CASE("image: owning image, views with stride, sub-views and deep copies") {
    camo::Image<std::uint8_t> img(5, 4, 3, 7);
    CHECK(img.width() == 5);
    CHECK(img.height() == 4);
    CHECK(img.channels() == 3);
    CHECK(img.storage().size() == 60);
    img.at(2, 1, 2) = 99;
    CHECK(img.view().at(2, 1, 2) == 99);

    // A caller buffer with padding: 5 pixels of 3 channels in rows of 20 bytes.
    std::vector<std::uint8_t> buf(20 * 4, 0);
    camo::ImageView<std::uint8_t> v(buf.data(), 5, 4, 3, 20);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 5; ++x) v.at(x, y, 1) = static_cast<std::uint8_t>(10 * y + x);
    CHECK(buf[std::size_t(20 * 2 + 3 * 3 + 1)] == 23);
    camo::Image<std::uint8_t> c = camo::Image<std::uint8_t>::copy_of(v);
    CHECK(c.stride() == 15);
    CHECK(c.at(3, 2, 1) == 23);
    camo::ConstImageView<std::uint8_t> s = v.sub(1, 1, 10, 2);  // clipped to 4x2
    CHECK(s.width() == 4);
    CHECK(s.height() == 2);
    CHECK(s.at(0, 0, 1) == 11);
    CHECK(s.at(3, 1, 1) == 24);
    CHECK(v.sub(9, 9, 2, 2).empty());
}

TEST_CASE("image: sizes are checked for overflow and limits before allocating") {
    CHECK(camo::detail::check_dims("a", 0, 5, 1, 1).code() == camo::Errc::empty_input);
    CHECK(camo::detail::check_dims("a", 5, 5, 5, 1).code() == camo::Errc::invalid_argument);
    CHECK(camo::detail::check_dims("a", 1ll << 40, 1ll << 40, 3, 4).code() == camo::Errc::limit_exceeded);
    camo::Limits lim;
    lim.max_pixels = 100;
    const camo::Status st = camo::detail::check_dims("background", 20, 10, 3, 1, lim);
    CHECK(st.code() == camo::Errc::limit_exceeded);
    CHECK(st.message().find("200 pixels") != std::string::npos);
    CHECK(st.message().find("limit is 100") != std::string::npos);
    CAMO_CHECK_ERROR(camo::Image<float>::create(20, 10, 1, 0.0f, lim), camo::Errc::limit_exceeded);
    auto ok = camo::Image<float>::create(10, 10, 1, 1.5f, lim);
    REQUIRE(ok.ok());
    CHECK(ok->at(9, 9) == 1.5f);
    CAMO_CHECK_ERROR(camo::Image<float>::create(0, 10), camo::Errc::empty_input);
    CAMO_CHECK_ERROR(camo::Image<std::uint8_t>::create(4, 4, 5), camo::Errc::invalid_argument);
    // the engine's form returns the same Status and never raises (in both modes)
    const camo::Expected<camo::Image<float>> e = camo::detail::create_image<float>(20, 10, 1, 0.0f, lim);
    CHECK(e.status().code() == camo::Errc::limit_exceeded);
    CHECK(e.status().message() == camo_test::expected_of([&] { return camo::Image<float>::create(20, 10, 1, 0.0f, lim); })
                                      .status()
                                      .message());
    const camo::Expected<camo::Mask> m = camo::detail::create_image<std::uint8_t>(3, 2, 1, 9, camo::Limits());
    REQUIRE(m.ok());
    CHECK(m->width() == 3);
    CHECK(m->height() == 2);
    CHECK(m->at(2, 1) == 9);
}

TEST_CASE("image: view validation names the argument") {
    camo::ImageView<const std::uint8_t> empty;
    const camo::Status st = camo::detail::check_view("background", empty);
    CHECK(st.code() == camo::Errc::empty_input);
    CHECK(st.message().find("background") != std::string::npos);
    std::vector<std::uint8_t> buf(16);
    camo::ImageView<const std::uint8_t> bad(buf.data(), 2, 2, 3, 4);  // stride < 6
    CHECK(camo::detail::check_view("x", bad).code() == camo::Errc::invalid_argument);
    camo::ImageView<const std::uint8_t> two(buf.data(), 2, 2, 2);
    CHECK(camo::detail::check_view("mask", two, 1u << 1).message().find("1 allowed") != std::string::npos);
}

TEST_CASE("image: mask bbox and counts against direct enumeration") {
    camo::detail::Rng rng(3);
    for (int t = 0; t < 50; ++t) {
        const int w = int(1 + rng.below(12)), h = int(1 + rng.below(12));
        camo::Mask m(w, h, 1, 0);
        std::size_t n = 0;
        int x0 = w, y0 = h, x1 = -1, y1 = -1;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if (rng.below(5) == 0) {
                    m.at(x, y) = 1;
                    ++n;
                    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
                }
        const camo::Rect r = camo::mask_bbox(m.cview());
        CHECK(camo::count_nonzero(m.cview()) == n);
        if (n == 0) {
            CHECK(r.empty());
        } else {
            CHECK(r == camo::Rect{x0, y0, x1 - x0 + 1, y1 - y0 + 1});
        }
    }
}

TEST_CASE("sampling: bilinear is exact on affine ramps and at pixel centres") {
    camo::Image<float> img(6, 5, 1);
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 6; ++x) img.at(x, y) = float(3 * x - 2 * y + 1);
    camo::detail::Rng rng(5);
    for (int k = 0; k < 200; ++k) {
        const double x = rng.uniform(0.5, 5.5), y = rng.uniform(0.5, 4.5);
        float v = 0;
        camo::detail::sample_bilinear(img.cview(), x, y, &v);
        CHECK(v == doctest::Approx(3 * (x - 0.5) - 2 * (y - 0.5) + 1).epsilon(1e-5));
    }
    float v = 0;
    camo::detail::sample_bilinear(img.cview(), 2.5, 3.5, &v);
    CHECK(v == img.at(2, 3));
    camo::detail::sample_bilinear(img.cview(), -10, 2.5, &v);  // clamped to column 0
    CHECK(v == img.at(0, 2));
    camo::detail::sample_bilinear(img.cview(), -10, 2.5, &v, camo::Border::zero);
    CHECK(v == 0.0f);
}

// ---------------------------------------------------------------------------------------------
// Regressions (issues #8 and 13; moved from test_validation.cpp, where the pipeline-level ones
// stay): each "fixed: ..." case says what went wrong before. Helpers from camo_test.hpp.

using camo::Errc;
using camo_test::expected_of;

TEST_CASE("fixed: Image::create honours the caller's Limits, never ok() with an empty image (issue 13)") {
    // create() checked `lim`, then called the constructor, which checked the default Limits
    // again: a raised max_pixels threw (exceptions) or gave ok() with an empty image (without).
    camo::Limits raised;
    raised.max_pixels = std::size_t(1) << 28;
    const int n = 8193;  // 8193^2 > 2^26, the default limit
    REQUIRE(std::size_t(n) * std::size_t(n) > camo::Limits().max_pixels);
    const camo::Expected<camo::Image<std::uint8_t>> big =
        expected_of([&] { return camo::Image<std::uint8_t>::create(n, n, 1, 3, raised); });
    INFO(big.status().message());
    REQUIRE(big.ok());
    CHECK(!big->empty());
    CHECK(big->width() == n);
    CHECK(big->height() == n);
    CHECK(big->storage().size() == std::size_t(n) * std::size_t(n));
    CHECK(big->at(n - 1, n - 1) == 3);
    CHECK_ERROR_NAMING(camo::Image<std::uint8_t>::create(n, n, 1, 0), Errc::limit_exceeded, "max_pixels");
    camo::Limits lowered;
    lowered.max_pixels = 100;
    CHECK_ERROR_NAMING(camo::Image<float>::create(11, 10, 1, 0.0f, lowered), Errc::limit_exceeded, "limit is 100");
    const camo::Expected<camo::Image<float>> fits =
        expected_of([&] { return camo::Image<float>::create(10, 10, 2, 1.5f, lowered); });
    REQUIRE(fits.ok());
    CHECK(fits->storage().size() == 200);
    CHECK(fits->at(9, 9, 1) == 1.5f);
}

}  // namespace unit_image
