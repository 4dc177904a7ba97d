#include "camo_test.hpp"

// The internal macros of detail/macro_scope.hpp end with each header's body: none leaks out.
#if defined(CAMO_TRY) || defined(CAMO_TRY_ASSIGN) || defined(CAMO_DETAIL_CHECK) || defined(CAMO_DETAIL_ASSIGN) || \
    defined(CAMO_DETAIL_TRY_ASSIGN) || defined(CAMO_DETAIL_CAT) || defined(CAMO_RESTRICT) || defined(CAMO_DETAIL_NN_VECTOR)
#error "an internal macro of camo leaked out of its headers"
#endif

// (a namespace of its own: the unity batches of tools/test.sh quick keep each file's helpers apart)
namespace unit_core {

TEST_CASE("rng: deterministic stream and unbiased bounded draws") {
    camo::Rng a(42), b(42), c(43);
    int differ = 0;
    for (int i = 0; i < 100; ++i) {
        const auto x = a.next();
        CHECK(x == b.next());
        differ += x != c.next();  // a neighbouring seed gives another stream
    }
    CHECK(differ == 100);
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

}  // namespace unit_core
