#!/usr/bin/env bash
# camo under WebAssembly (Debian's emscripten + node):
#   1. the whole doctest suite (tests/) built with emcmake/em++ -O2 and run under node by ctest;
#   2. the bundled sample through the whole pipeline (examples/web/camo_sample.cpp) built with
#      g++, clang++ and em++: the three output hashes must be equal (determinism), and the wasm
#      time is printed next to the native one (informational; the target is within 2.5x).
#
#   tools/test_wasm.sh            build dir <repo>/build-wasm (CAMO_WASM_BUILD_DIR to change)
#
# Environment: CAMO_WASM_WERROR=OFF builds the tests without -Werror; CAMO_WASM_RUNS (5) runs
# of the sample per compiler; CAMO_TEST_JOBS (2).
#
# Installs emscripten (and cmake, ninja, node, doctest, stb, g++, clang) with apt-get when they
# are missing. Self-contained; exits non-zero on the first failure.
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_WASM_BUILD_DIR:-$ROOT/build-wasm}
JOBS=${CAMO_TEST_JOBS:-2}
RUNS=${CAMO_WASM_RUNS:-5}
WERROR=${CAMO_WASM_WERROR:-ON}  # -Werror on the test targets (wasm32: 32-bit size_t)

SCRIPT_NAME=test_wasm  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

# ---------------------------------------------------------------------------------------------
# dependencies (apt-get only for what is missing)
ensure_deps() {
    local missing=()
    have_pkg emscripten || have_cmd em++ || missing+=(emscripten)
    have_cmd cmake || missing+=(cmake)
    have_cmd ninja || missing+=(ninja-build)
    have_cmd node || missing+=(nodejs)
    have_cmd g++ || missing+=(g++)
    have_cmd clang++ || missing+=(clang)
    [[ -f /usr/include/doctest/doctest.h ]] || missing+=(doctest-dev)
    [[ -f /usr/include/stb/stb_image.h ]] || missing+=(libstb-dev)
    if [[ ${#missing[@]} -eq 0 ]]; then
        note "dependencies present"
        return 0
    fi
    apt_install "${missing[@]}"
}
ensure_deps

# Debian's emscripten needs Debian's node modules (acorn); node 20 does not search there.
export NODE_PATH=/usr/share/nodejs${NODE_PATH:+:$NODE_PATH}
NODE=$(command -v node)
note "$(em++ --version 2>/dev/null | sed -n 1p), node $($NODE --version)"

mkdir -p "$BUILD"

# doctest under the Emscripten toolchain: find_package(doctest) cannot see the system package
# (find root path mode) and the system include dir breaks em++, so the build gets a private copy
# of the header and a stub doctestConfig.cmake defining doctest::doctest on it (plus doctest's
# own doctest.cmake for doctest_discover_tests). tests/CMakeLists.txt stays as it is.
DOCTEST_DIR=$BUILD/doctest-config
mkdir -p "$DOCTEST_DIR/include/doctest"
cp -u /usr/include/doctest/doctest.h "$DOCTEST_DIR/include/doctest/"
doctest_cmake=$(dirname "$(find /usr/lib/cmake /usr/share/cmake /usr/lib/*/cmake -name doctest.cmake -path '*doctest*' 2>/dev/null | head -n1)")
[[ -f $doctest_cmake/doctestAddTests.cmake ]] || die "doctest.cmake (doctest-dev) not found"
cp -u "$doctest_cmake/doctest.cmake" "$doctest_cmake/doctestAddTests.cmake" "$DOCTEST_DIR/"
cat >"$DOCTEST_DIR/doctestConfig.cmake.new" <<'EOF'
# Written by tools/test_wasm.sh: doctest for the Emscripten build (header copied beside it).
if(NOT TARGET doctest::doctest)
  add_library(doctest::doctest INTERFACE IMPORTED)
  set_target_properties(doctest::doctest PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${CMAKE_CURRENT_LIST_DIR}/include")
endif()
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_LIST_DIR}")
EOF
cmp -s "$DOCTEST_DIR/doctestConfig.cmake.new" "$DOCTEST_DIR/doctestConfig.cmake" 2>/dev/null ||
    mv "$DOCTEST_DIR/doctestConfig.cmake.new" "$DOCTEST_DIR/doctestConfig.cmake"
rm -f "$DOCTEST_DIR/doctestConfig.cmake.new"

# ---------------------------------------------------------------------------------------------
# 1. the test suite under node
# NODERAWFS: the tests read tests/data through the host file system (CAMO_SOURCE_DIR paths).
WASM_LINK="-fexceptions -sWASM_ASYNC_COMPILATION=0 -sNODERAWFS=1 -sALLOW_MEMORY_GROWTH=1 -sMAXIMUM_MEMORY=4GB -sTOTAL_STACK=8MB -sEXIT_RUNTIME=1"
TESTS=$BUILD/tests
note "configure the test suite in $TESTS (emcmake, -O2)"
t0=$(now_ms)
emcmake cmake -S "$ROOT" -B "$TESTS" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" \
    -DCMAKE_CXX_FLAGS="-fexceptions -DDOCTEST_CONFIG_COLORS_NONE" \
    -DCMAKE_EXE_LINKER_FLAGS="$WASM_LINK" \
    -DCMAKE_CROSSCOMPILING_EMULATOR="$NODE" \
    -Ddoctest_DIR="$DOCTEST_DIR" \
    -DCAMO_BUILD_TESTS=ON -DCAMO_BUILD_EXAMPLES=OFF -DCAMO_INSTALL=OFF -DCAMO_HEADER_CHECK=OFF \
    -DCAMO_WARNINGS_AS_ERRORS="$WERROR" -DCAMO_SINGLE_HEADER=OFF -DCAMO_TEST_NOEXCEPTIONS=OFF >"$BUILD/configure.log" 2>&1 ||
    { cat "$BUILD/configure.log"; die "emcmake cmake"; }
note "build (em++ -O2, -j$JOBS)"
cmake --build "$TESTS" -j "$JOBS" || die "build of the test suite with em++"
t1=$(now_ms)
BUILD_MS=$((t1 - t0))
note "run under node: ctest"
# A failing test does not stop the run: the sample below still reports (the exit code is 1).
suite_ok=1
(cd "$TESTS" && ctest --output-on-failure --no-tests=error --timeout 900 -j "$JOBS") || suite_ok=0
t2=$(now_ms)
CTEST_MS=$((t2 - t1))
# Also the whole suite in one process: ctest runs each test case by name, and doctest_discover_tests
# splits a name at ';' (a CMake list), so a test case named "a; b" is never run by ctest.
note "whole suite in one node process (doctest summary, to compare with a native run)"
suite_out=$("$NODE" "$TESTS/tests/camo_tests.js" 2>&1) || suite_ok=0
SUITE_SUMMARY=$(echo "$suite_out" | grep -E '^\[doctest\] (test cases|assertions|Status)') || true
echo "$SUITE_SUMMARY"
if ! echo "$SUITE_SUMMARY" | grep -q 'Status: SUCCESS'; then
    echo "$suite_out" | grep -A8 '^TEST CASE:' | head -n 120
fi

# ---------------------------------------------------------------------------------------------
# 2. the bundled sample: g++, clang++, em++ give the same bytes; time under node vs native
STB=$BUILD/stb
mkdir -p "$STB"
cp -u /usr/include/stb/stb_image.h /usr/include/stb/stb_image_write.h "$STB/"
SRC=examples/web/camo_sample.cpp
FLAGS=(-std=c++17 -O2 -Wall -Wextra -Wshadow -Wconversion -pedantic -Werror -Iinclude -isystem "$STB"
       "-DCAMO_ASSET_DIR=\"$ROOT/examples/assets\"")
note "build $SRC with g++, clang++ and em++ (-O2)"
g++ "${FLAGS[@]}" "$SRC" -o "$BUILD/sample_gcc" &
pid_gcc=$!
clang++ "${FLAGS[@]}" "$SRC" -o "$BUILD/sample_clang" || die "clang++ $SRC"
wait $pid_gcc || die "g++ $SRC"
t3=$(now_ms)
em++ "${FLAGS[@]}" -fno-exceptions -fno-rtti $WASM_LINK "$SRC" -o "$BUILD/sample_wasm.js" || die "em++ $SRC"
em++ "${FLAGS[@]}" -fno-exceptions -fno-rtti -msimd128 $WASM_LINK "$SRC" -o "$BUILD/sample_wasm_simd.js" ||
    die "em++ -msimd128 $SRC"
note "em++ sample builds: $(fmt_s $(($(now_ms) - t3)))"

declare -A HASH TIME TMIN
run_sample() {  # run_sample NAME CMD...
    local name=$1 out
    shift
    out=$("$@" --runs "$RUNS" --seed 1) || die "$name: camo_sample failed"
    echo "$out" | sed "s/^/   [$name] /"
    HASH[$name]=$(echo "$out" | sed -n 's/^hash_image: //p')
    HASH[$name.key]=$(echo "$out" | sed -n 's/^hash_key: //p')
    TIME[$name]=$(echo "$out" | sed -n 's/^time_ms: median \([0-9.]*\).*/\1/p')
    TMIN[$name]=$(echo "$out" | sed -n 's/^time_ms: .* min \([0-9.]*\).*/\1/p')
}
note "bundled sample, seed 1, $RUNS runs each (median)"
run_sample g++ "$BUILD/sample_gcc"
run_sample clang++ "$BUILD/sample_clang"
run_sample em++ "$NODE" "$BUILD/sample_wasm.js"
run_sample em++-simd128 "$NODE" "$BUILD/sample_wasm_simd.js"

fail=0
for n in clang++ em++ em++-simd128; do
    if [[ ${HASH[$n]} != "${HASH[g++]}" || ${HASH[$n.key]} != "${HASH[g++.key]}" ]]; then
        echo "test_wasm: hash of $n (${HASH[$n]} / ${HASH[$n.key]}) differs from g++ (${HASH[g++]} / ${HASH[g++.key]})"
        fail=1
    fi
done
# Ratios of the fastest runs (the steadier number on a shared machine).
ratio=$(awk -v w="${TMIN[em++]}" -v n="${TMIN[g++]}" 'BEGIN { printf "%.2f", w / n }')
ratio_simd=$(awk -v w="${TMIN[em++-simd128]}" -v n="${TMIN[g++]}" 'BEGIN { printf "%.2f", w / n }')
echo
echo "================================ wasm summary ================================"
printf '  %-36s %s\n' "test suite build (emcmake + em++ -O2)" "$(fmt_s $BUILD_MS)"
printf '  %-36s %s\n' "test suite run (ctest under node)" "$(fmt_s $CTEST_MS)"
printf '  %-36s %s\n' "hash_image g++ -O2" "${HASH[g++]}"
printf '  %-36s %s\n' "hash_image clang++ -O2" "${HASH[clang++]}"
printf '  %-36s %s\n' "hash_image em++ -O2 (node)" "${HASH[em++]}"
printf '  %-36s %s\n' "hash_image em++ -O2 -msimd128 (node)" "${HASH[em++-simd128]}"
printf '  %-36s min %s ms, median %s ms\n' "pipeline, g++ -O2" "${TMIN[g++]}" "${TIME[g++]}"
printf '  %-36s min %s ms, median %s ms\n' "pipeline, clang++ -O2" "${TMIN[clang++]}" "${TIME[clang++]}"
printf '  %-36s min %s ms, median %s ms (%sx g++)\n' "pipeline, em++ -O2 under node" "${TMIN[em++]}" "${TIME[em++]}" "$ratio"
printf '  %-36s min %s ms, median %s ms (%sx g++)\n' "pipeline, em++ -O2 -msimd128" "${TMIN[em++-simd128]}" "${TIME[em++-simd128]}" "$ratio_simd"
if awk -v r="$ratio" 'BEGIN { exit !(r > 2.5) }'; then
    echo "  note: wasm is more than 2.5x slower than native here (timings on a shared machine are noisy)"
fi
echo "$SUITE_SUMMARY" | sed 's/^/  /'
[[ $fail -eq 0 ]] || die "output hashes differ between compilers"
[[ $suite_ok -eq 1 ]] || die "ctest under node: some tests failed (see above)"
echo "test_wasm: ok"
