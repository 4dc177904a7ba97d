#include "camo_test.hpp"

TEST_CASE("rng: deterministic stream and unbiased bounded draws") {
    camo::Rng a(42), b(42), c(43);
    for (int i = 0; i < 100; ++i) {
        const auto x = a.next();
        CHECK(x == b.next());
        (void)c.next();
    }
    camo::Rng r(7);
    int counts[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 60000; ++i) counts[r.below(6)]++;
    for (int k = 0; k < 6; ++k) CHECK(std::abs(counts[k] - 10000) < 500);
    for (int i = 0; i < 1000; ++i) {
        const double u = r.uniform();
        CHECK(u >= 0.0);
        CHECK(u < 1.0);
        const auto v = r.between(-3, 3);
        CHECK(v >= -3);
        CHECK(v <= 3);
    }
}
