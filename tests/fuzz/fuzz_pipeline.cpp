// libFuzzer harness: a small random scene from the fuzz bytes (tests/fuzz/fuzz_scene.hpp) through
// camo::try_camouflage. Any error Status is fine; a crash, a sanitizer report, a hang, an internal
// error or a broken result invariant is a bug (reported by aborting).
// Build and run: tools/test_fuzz.sh.
#include "fuzz_scene.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {
// CAMO_FUZZ_ALL=1: also run the cases of known open bugs (camo_fuzz::known_open).
const bool run_all = [] {
    const char* e = std::getenv("CAMO_FUZZ_ALL");
    return e && std::strcmp(e, "1") == 0;
}();
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string problem = camo_fuzz::run(data, size, nullptr, nullptr, run_all);
    if (!problem.empty()) {
        std::fprintf(stderr, "fuzz_pipeline: %s\n", problem.c_str());
        std::abort();
    }
    return 0;
}
