// The Poisson lanes on their portable pair: camo_limits_tests is built with
// CAMO_DETAIL_POISSON_PAIR (tests/CMakeLists.txt), the poisson_v2 that compilers without GCC's
// vector extension get. Its bits must be the vector extension's, which test_baselines.cpp checks
// against the same constants.
//
// The executable's default pixel limit is test_raised_limits.cpp's: every file of one program
// must see the same library definitions (the one-definition rule), so this one defines it too.
#define CAMO_DEFAULT_MAX_PIXELS (std::size_t(64) * 64)
#include "../camo_test.hpp"

namespace unit_portable_lanes {
namespace {

TEST_CASE("portable lanes: the Poisson lanes on a pair give the vector extension's bits") {
#if !defined(CAMO_DETAIL_POISSON_PAIR)
    FAIL("camo_limits_tests must be built with CAMO_DETAIL_POISSON_PAIR");
#endif
    const std::array<std::uint64_t, 2> h = camo_test::poisson_lanes_bits();
    CHECK(h[0] == camo_test::kPoissonLanesBits[0]);  // SSOR
    CHECK(h[1] == camo_test::kPoissonLanesBits[1]);  // multigrid
}

}  // namespace
}  // namespace unit_portable_lanes
