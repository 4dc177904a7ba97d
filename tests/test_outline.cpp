#include "camo_test.hpp"

#include <string>

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_outline {

TEST_CASE("outline: exact tracing encloses the pixel count of hole-free shapes") {
    camo::Mask rect(10, 8, 1, 0);
    for (int y = 2; y < 6; ++y)
        for (int x = 3; x < 9; ++x) rect.at(x, y) = 1;
    const std::vector<camo::Vec2> p = camo::trace_outline(rect.cview(), 0.0);
    CHECK(p.size() == 4);
    CHECK(camo::polygon_area(p) == doctest::Approx(24.0));
    camo::detail::Rng rng(8);
    for (int t = 0; t < 40; ++t) {
        const int w = 30, h = 25;
        camo::Mask m(w, h, 1, 0);
        const double cx = rng.uniform(8, 22), cy = rng.uniform(8, 17), rx = rng.uniform(2, 7), ry = rng.uniform(2, 7);
        std::size_t n = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double dx = (x + 0.5 - cx) / rx, dy = (y + 0.5 - cy) / ry;
                if (dx * dx + dy * dy <= 1) m.at(x, y) = 255, ++n;
            }
        // a smaller second component far away must be ignored
        m.at(0, 0) = 255;
        const std::vector<camo::Vec2> o = camo::trace_outline(m.cview(), 0.0);
        CHECK(camo::polygon_area(o) == doctest::Approx(double(n)));
        const std::vector<camo::Vec2> s = camo::trace_outline(m.cview(), 1.0);
        CHECK(s.size() <= o.size());
        CHECK(std::fabs(camo::polygon_area(s) - double(n)) < 0.25 * double(n) + 4);
    }
    CHECK(camo::trace_outline(camo::Mask(5, 5, 1, 0).cview()).empty());
}

TEST_CASE("json: nested objects, arrays, escapes and non-finite numbers") {
    camo::detail::JsonWriter j;
    j.begin_object();
    j.kv("a", 1.5).kv("s", "q\"uote\\\n").kv("nan", std::nan("")).kv("yes", true);
    j.key("list").begin_array().value(1).value(2).end_array();
    j.key("nums").numbers(std::vector<int>{3, 4});
    j.key("empty").begin_object().end_object();
    j.end_object();
    const std::string s = j.str();
    CHECK(s.find("\"a\": 1.5") != std::string::npos);
    CHECK(s.find("\"s\": \"q\\\"uote\\\\\\u000a\"") != std::string::npos);
    CHECK(s.find("\"nan\": null") != std::string::npos);
    CHECK(s.find("\"nums\": [3, 4]") != std::string::npos);
    CHECK(s.find("\"empty\": {}") != std::string::npos);
    int depth = 0, max_depth = 0;
    for (char c : s) {
        if (c == '{' || c == '[') max_depth = std::max(max_depth, ++depth);
        if (c == '}' || c == ']') --depth;
    }
    CHECK(depth == 0);
    CHECK(max_depth == 2);
}

TEST_CASE("draw: lines, discs and digits stay inside the image") {
    camo::Image<std::uint8_t> img(20, 10, 3, 0);
    camo::detail::draw_line(img.view(), -5, -5, 40, 40, 3, camo::Rgb{255, 0, 0});
    camo::detail::fill_disc(img.view(), 10, 5, 2, camo::Rgb{0, 255, 0});
    camo::detail::draw_number(img.view(), 1, 1, 42, 1, camo::Rgb{0, 0, 255});
    CHECK(img.at(10, 5, 1) == 255);
    CHECK(img.at(1, 1, 2) == 255);  // top-left of the '4'
    std::size_t red = 0;
    for (int y = 0; y < 10; ++y)
        for (int x = 0; x < 20; ++x) red += img.at(x, y, 0) == 255;
    CHECK(red > 10);
}

}  // namespace unit_outline
