#!/usr/bin/env bash
# camo's whole test suite: the one command the README gives and .ci/run calls.
#
#   tools/test.sh                 install what is missing, then run every step
#   tools/test.sh quick           the inner loop: the unit tests alone (-O1, unity batches)
#   tools/test.sh gcc consumers   run only the named steps (deps still runs first)
#   tools/test.sh --list          list the steps
#   tools/test.sh judge           the optional face judge (never run unless named or CAMO_JUDGE=1)
#   tools/test.sh peers           the optional OpenCV peers benchmark (named only; installs libopencv-dev)
#
# Options: --no-deps (skip tools/deps.sh), --clean (delete build-test/ first), --help.
# Environment: CAMO_TEST_BUILD_ROOT (default <repo>/build-test), CAMO_TEST_JOBS (default 2),
# CAMO_JUDGE=1 (add the judge step to the run), CAMO_JUDGE_ARGS (extra judge_faces.py arguments).
#
# Each step builds in its own directory under build-test/ (Ninja when available, Release unless
# noted) and stops the run at the first failure. The last line is `N passed, 0 failed`.
set -euo pipefail
export LC_ALL=C  # stable messages and a "." decimal point in the timings

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD_ROOT=${CAMO_TEST_BUILD_ROOT:-$ROOT/build-test}
JOBS=${CAMO_TEST_JOBS:-2}

# name:function:description, in running order: the native builds first, so a broken unit test
# stops the run within minutes; the slow cross targets (wasm, web, bare metal, fuzz) after them.
STEPS=(
    "quick:step_quick:optional (named only): the unit tests alone at -O1, no examples, no header check; the inner loop"
    "gcc:step_gcc:g++, warnings + -Werror on test targets, examples on; build + ctest"
    "clang:step_clang:clang++, warnings + -Werror on test targets; build + ctest"
    "asan-ubsan:step_sanitize:clang++ -fsanitize=address,undefined (-O1, Debug), leak checks; ctest"
    "no-exceptions:step_noexcept:g++ -fno-exceptions -fno-rtti; build + ctest"
    "single-header:step_single_header:amalgamate.py --check, then the tests against the single header"
    "header-hygiene:step_hygiene:single header alone (g++/clang++ -pedantic -Werror), forbidden includes, no I/O, function lengths, clang-format"
    "consumers:step_consumers:install + find_package consumer, pkg-config, add_subdirectory, FetchContent and Meson (pkg-config, wrap) consumers"
    "compile-time:step_compile_time:time to compile #include <camo/camo.hpp> (g++ -O2), informational"
    "wasm:step_wasm:emscripten and node - test suite via ctest, g++/clang++/em++ sample hashes, wasm vs native time"
    "web:step_web:browser demo - em++ build, headless chromium via playwright-core, screenshot"
    "npm:step_npm:npm package camo-wasm - em++ ES module, npm pack, offline install, node test, hash vs native"
    "game:step_game:SDL2 game (examples/game) - offscreen driver, scripted round with a hint, screenshot vs answer key, cancel"
    "baremetal:step_baremetal:arm-none-eabi Cortex-M4 -Os build, code size, QEMU run vs native hash"
    "fuzz:step_fuzz:tools/test_fuzz.sh: libFuzzer+ASan/UBSan on the pipeline and the CLI's image loading, 60 s each"
    "extra:step_extra:tools/test_extra.sh, if present"
    "judge:step_judge:optional (named or CAMO_JUDGE=1): OpenCV face detectors vs camo easy/medium/hard, --check"
    "peers:step_peers:optional (named only): tools/peers_bench.sh, camo's kernels over OpenCV's, interleaved (figures, no pass/fail)"
)
# Steps that run only when named on the command line (or, for judge, with CAMO_JUDGE=1).
OPTIONAL_STEPS=(quick judge peers)

usage() {
    sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
    echo
    list_steps
}
list_steps() {
    local s
    echo "steps:"
    for s in "${STEPS[@]}"; do
        IFS=: read -r name _ desc <<<"$s"
        printf '  %-15s %s\n' "$name" "$desc"
    done
}

run_deps=1
selected=()
for arg in "$@"; do
    case $arg in
        -h|--help) usage; exit 0 ;;
        --list) list_steps; exit 0 ;;
        --no-deps) run_deps=0 ;;
        --clean) rm -rf "$BUILD_ROOT" ;;
        -*) echo "test.sh: unknown option $arg (see --help)" >&2; exit 2 ;;
        *)
            found=0
            for s in "${STEPS[@]}"; do [[ ${s%%:*} == "$arg" ]] && found=1; done
            if [[ $found -eq 0 ]]; then
                echo "test.sh: unknown step '$arg'" >&2
                list_steps >&2
                exit 2
            fi
            selected+=("$arg")
            ;;
    esac
done

# ------------------------------------------------------------------------------------------------
# helpers

detect_generator() {
    if command -v ninja >/dev/null 2>&1; then GENERATOR=Ninja; else GENERATOR="Unix Makefiles"; fi
}
detect_generator

SCRIPT_NAME=  # tools/lib.sh: note, now_ms, fmt_s (no prefix: "-- TEXT")
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

# timed CMD...: run CMD, set TIMED_WALL_MS and TIMED_CPU_MS (user + sys of CMD and its children;
# on a loaded machine the CPU time is the steadier number). Returns CMD's exit status.
timed() {
    local tf rc w u sy had_errexit=0 TIMEFORMAT='%3R %3U %3S'
    tf=$(mktemp)
    # Not `cmd && ... || ...`: that would run CMD in a tested context, where bash ignores set -e
    # even inside CMD's subshell, and a failing command in the middle of a step would go unseen.
    [[ $- == *e* ]] && had_errexit=1
    set +e
    { time "$@" 2>&3; } 3>&2 2>"$tf"
    rc=$?
    if [[ $had_errexit -eq 1 ]]; then set -e; fi
    read -r w u sy <"$tf" || true
    rm -f "$tf"
    TIMED_WALL_MS=$(awk -v a="${w:-0}" 'BEGIN { printf "%d", a * 1000 }')
    TIMED_CPU_MS=$(awk -v a="${u:-0}" -v b="${sy:-0}" 'BEGIN { printf "%d", (a + b) * 1000 }')
    return "$rc"
}

# configure DIR CMAKE-ARGS...: configure the repository in DIR (reused between runs).
configure() {
    local dir=$1
    shift
    local cache=$dir/CMakeCache.txt
    if [[ -f $cache ]] && ! grep -qx "CMAKE_GENERATOR:INTERNAL=$GENERATOR" "$cache"; then
        rm -rf "$dir"  # configured with another generator before
    fi
    cmake -S "$ROOT" -B "$dir" -G "$GENERATOR" -DCAMO_BUILD_TESTS=ON "$@"
}
build() { cmake --build "$1" -j "$JOBS"; }
run_ctest() {
    (cd "$1" && ctest --output-on-failure --no-tests=error --timeout 600 -j "$JOBS")
}
# configure_build_test DIR CMAKE-ARGS...: one complete build job.
configure_build_test() {
    local dir=$1
    configure "$@"
    build "$dir"
    run_ctest "$dir"
}

# ------------------------------------------------------------------------------------------------
# steps (each runs in a subshell with set -euo pipefail)

# The inner loop: only the unit tests (camo_tests, camo_limits_tests), at -O1 (about half the
# compile time of -O2, and the suite still runs in seconds), in unity batches (each batch
# compiles the headers' templates once).
step_quick() {
    local dir=$BUILD_ROOT/quick
    configure "$dir" -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=Release \
        "-DCMAKE_CXX_FLAGS_RELEASE=-O1 -DNDEBUG" -DCMAKE_CXX_FLAGS= -DCAMO_WARNINGS_AS_ERRORS=ON \
        -DCAMO_BUILD_EXAMPLES=OFF -DCAMO_HEADER_CHECK=OFF -DCAMO_SINGLE_HEADER=OFF \
        -DCAMO_TEST_NOEXCEPTIONS=OFF -DCAMO_TEST_UNITY=ON
    cmake --build "$dir" -j "$JOBS" --target camo_tests camo_limits_tests
    run_ctest "$dir"
}

step_gcc() {
    configure_build_test "$BUILD_ROOT/gcc" -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CXX_FLAGS= -DCAMO_WARNINGS_AS_ERRORS=ON -DCAMO_BUILD_EXAMPLES=ON \
        -DCAMO_HEADER_CHECK=ON -DCAMO_SINGLE_HEADER=OFF -DCAMO_TEST_NOEXCEPTIONS=OFF
}

step_clang() {
    configure_build_test "$BUILD_ROOT/clang" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CXX_FLAGS= -DCAMO_WARNINGS_AS_ERRORS=ON -DCAMO_BUILD_EXAMPLES=OFF \
        -DCAMO_HEADER_CHECK=ON -DCAMO_SINGLE_HEADER=OFF -DCAMO_TEST_NOEXCEPTIONS=OFF
}

step_sanitize() {
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1
    export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
    # CMAKE_CXX_FLAGS also reach the link line. Debug keeps assertions; -O1 keeps it fast.
    configure_build_test "$BUILD_ROOT/asan-ubsan" -DCMAKE_CXX_COMPILER=clang++ \
        -DCMAKE_BUILD_TYPE=Debug \
        "-DCMAKE_CXX_FLAGS=-O1 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
        -DCAMO_WARNINGS_AS_ERRORS=ON -DCAMO_BUILD_EXAMPLES=OFF \
        -DCAMO_HEADER_CHECK=OFF -DCAMO_SINGLE_HEADER=OFF -DCAMO_TEST_NOEXCEPTIONS=OFF
}

step_noexcept() {
    configure_build_test "$BUILD_ROOT/no-exceptions" -DCMAKE_CXX_COMPILER=g++ \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS= -DCAMO_WARNINGS_AS_ERRORS=ON \
        -DCAMO_BUILD_EXAMPLES=OFF -DCAMO_HEADER_CHECK=OFF -DCAMO_SINGLE_HEADER=OFF \
        -DCAMO_TEST_NOEXCEPTIONS=ON
}

step_single_header() {
    python3 tools/amalgamate.py --check
    configure_build_test "$BUILD_ROOT/single-header" -DCMAKE_CXX_COMPILER=g++ \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS= -DCAMO_WARNINGS_AS_ERRORS=ON \
        -DCAMO_BUILD_EXAMPLES=OFF -DCAMO_HEADER_CHECK=OFF -DCAMO_SINGLE_HEADER=ON \
        -DCAMO_TEST_NOEXCEPTIONS=OFF
}

# strip_comments FILE: the file without // comments (so prose about fopen() is not flagged).
strip_comments() { sed -E 's://.*$::' "$1"; }

step_hygiene() {
    local single=single_include/camo/camo.hpp tmp=$BUILD_ROOT/hygiene
    [[ -f $single ]] || { echo "missing $single: run python3 tools/amalgamate.py"; return 1; }
    mkdir -p "$tmp"
    printf '#include <camo/camo.hpp>\n' >"$tmp/single_header_alone.cpp"
    local cxx std extra
    for cxx in g++ clang++; do
        for std in c++17 c++20; do
            for extra in "" "-fno-exceptions -fno-rtti"; do
                note "$cxx -std=$std -Wall -Wextra -Werror -pedantic $extra -fsyntax-only (single header)"
                # shellcheck disable=SC2086
                "$cxx" -std=$std -Wall -Wextra -Werror -pedantic $extra -fsyntax-only \
                    -I single_include "$tmp/single_header_alone.cpp"
            done
        done
    done

    local fail=0 hits
    note "single header: no stb include, no <iostream> <fstream> <filesystem> <regex> <thread>"
    hits=$(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*([<"][^>"]*stb[^>"]*[>"]|<(iostream|fstream|filesystem|regex|thread)>)' \
        "$single" || true)
    if [[ -n $hits ]]; then
        echo "forbidden include in $single:"
        echo "$hits"
        fail=1
    fi

    note "core headers (include/camo): no file I/O, no printing, no stb, no forbidden includes"
    local forbidden='\b(fopen|freopen|fclose|fread|fwrite|fprintf|vfprintf|printf|vprintf|puts|fputs|putchar|perror|cout|cerr|clog)[[:space:]]*\(|\bFILE[[:space:]]*\*|\bstd::(cout|cerr|clog)\b|#[[:space:]]*include[[:space:]]*([<"][^>"]*stb[^>"]*[>"]|<(iostream|fstream|filesystem|regex|thread)>)'
    local f
    while IFS= read -r f; do
        hits=$(strip_comments "$f" | grep -nE "$forbidden" || true)
        if [[ -n $hits ]]; then
            echo "$f: forbidden in core headers (file I/O / printing / stb / <iostream> ...):"
            echo "$hits" | sed 's/^/  line /'
            fail=1
        fi
    done < <(find include/camo -type f -name '*.hpp' | LC_ALL=C sort)

    note "no function in include/camo is over 120 lines (tools/function_lengths.sh)"
    tools/function_lengths.sh 120 || fail=1
    note "include/camo laid out by .clang-format (clang-format --dry-run -Werror)"
    local headers
    mapfile -t headers < <(find include/camo -type f -name '*.hpp' | LC_ALL=C sort)
    clang-format --dry-run -Werror "${headers[@]}" || fail=1
    return $fail
}

step_consumers() {
    local inst=$BUILD_ROOT/install prefix=$BUILD_ROOT/prefix
    local version
    version=$(sed -nE 's/^#define CAMO_VERSION_(MAJOR|MINOR|PATCH) +([0-9]+).*/\2/p' \
        include/camo/config.hpp | paste -sd.)
    rm -rf "$prefix" "$BUILD_ROOT/consumer_find_package" "$BUILD_ROOT/consumer_add_subdirectory" \
        "$BUILD_ROOT/consumer_pkg_config" "$BUILD_ROOT/consumer_fetchcontent"

    note "install camo $version to $prefix"
    cmake -S "$ROOT" -B "$inst" -G "$GENERATOR" -DCAMO_BUILD_TESTS=OFF -DCAMO_BUILD_EXAMPLES=OFF \
        -DCAMO_INSTALL=ON
    cmake --install "$inst" --prefix "$prefix"

    note "tests/consumer_find_package against $prefix"
    cmake -S tests/consumer_find_package -B "$BUILD_ROOT/consumer_find_package" -G "$GENERATOR" \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    grep -q "^camo_DIR:PATH=$prefix/" "$BUILD_ROOT/consumer_find_package/CMakeCache.txt" || {
        echo "consumer_find_package did not pick up the camo installed in $prefix"
        return 1
    }
    build "$BUILD_ROOT/consumer_find_package"
    "$BUILD_ROOT/consumer_find_package/consumer"
    note "consumer_find_package: ok"

    note "pkg-config camo (from $prefix)"
    local pcdir cflags
    pcdir=$(dirname "$(find "$prefix" -name camo.pc | head -n1)")
    [[ $(PKG_CONFIG_PATH=$pcdir pkg-config --modversion camo) == "$version" ]] || {
        echo "pkg-config --modversion camo is not $version"
        return 1
    }
    cflags=$(PKG_CONFIG_PATH=$pcdir pkg-config --cflags camo)
    note "pkg-config --cflags camo: $cflags"
    mkdir -p "$BUILD_ROOT/consumer_pkg_config"
    # shellcheck disable=SC2086
    g++ -std=c++17 $cflags tests/consumer_find_package/main.cpp \
        -o "$BUILD_ROOT/consumer_pkg_config/consumer"
    "$BUILD_ROOT/consumer_pkg_config/consumer"
    note "pkg-config consumer: ok"

    note "tests/consumer_add_subdirectory (camo as a subproject: no test targets)"
    cmake -S tests/consumer_add_subdirectory -B "$BUILD_ROOT/consumer_add_subdirectory" \
        -G "$GENERATOR" -DCMAKE_BUILD_TYPE=Release
    build "$BUILD_ROOT/consumer_add_subdirectory"
    "$BUILD_ROOT/consumer_add_subdirectory/consumer"
    note "consumer_add_subdirectory: ok"

    # FetchContent from a source archive of this checkout (what a release tarball holds), offline
    local archive=$BUILD_ROOT/consumer_fetchcontent/camo-$version.tar.gz sha
    mkdir -p "$BUILD_ROOT/consumer_fetchcontent"
    tar -czf "$archive" --transform "s,^,camo-$version/," -C "$ROOT" \
        CMakeLists.txt LICENSE README.md cmake include single_include
    sha=$(sha256sum "$archive" | cut -d' ' -f1)
    note "tests/consumer_fetchcontent (FetchContent_Declare(camo URL file://.../camo-$version.tar.gz))"
    cmake -S tests/consumer_fetchcontent -B "$BUILD_ROOT/consumer_fetchcontent/build" -G "$GENERATOR" \
        -DCMAKE_BUILD_TYPE=Release "-DCAMO_ARCHIVE=$archive" "-DCAMO_ARCHIVE_SHA256=$sha"
    build "$BUILD_ROOT/consumer_fetchcontent/build"
    "$BUILD_ROOT/consumer_fetchcontent/build/consumer"
    note "consumer_fetchcontent: ok"

    # Meson: dependency('camo') from pkg-config (the install above), then from a wrap subproject
    # (the same source archive, tools/meson/meson.build as its overlay, from the package cache:
    # offline)
    local mver
    mver=$(sed -nE "s/^project\('camo', 'cpp', version: '([0-9.]+)'.*/\1/p" tools/meson/meson.build)
    [[ $mver == "$version" ]] || {
        echo "tools/meson/meson.build says version '$mver', include/camo/config.hpp $version"
        return 1
    }
    local msrc=$BUILD_ROOT/consumer_meson/src
    rm -rf "$BUILD_ROOT/consumer_meson"
    mkdir -p "$msrc/subprojects/packagecache" "$msrc/subprojects/packagefiles/camo"
    cp tests/consumer_meson/meson.build tests/consumer_meson/main.cpp "$msrc/"
    cp "$archive" "$msrc/subprojects/packagecache/"
    cp tools/meson/meson.build "$msrc/subprojects/packagefiles/camo/"
    printf '[wrap-file]\ndirectory = camo-%s\nsource_url = https://example.invalid/camo-%s.tar.gz\nsource_filename = camo-%s.tar.gz\nsource_hash = %s\npatch_directory = camo\n\n[provide]\ncamo = camo_dep\n' \
        "$version" "$version" "$version" "$sha" >"$msrc/subprojects/camo.wrap"
    note "tests/consumer_meson: dependency('camo') from pkg-config ($prefix)"
    PKG_CONFIG_PATH=$pcdir meson setup "$BUILD_ROOT/consumer_meson/pc" "$msrc" --wrap-mode=nodownload >/dev/null
    grep -q "Run-time dependency camo found: YES $version" "$BUILD_ROOT/consumer_meson/pc/meson-logs/meson-log.txt" || {
        echo "meson did not find camo $version through pkg-config"
        return 1
    }
    meson compile -C "$BUILD_ROOT/consumer_meson/pc" >/dev/null
    "$BUILD_ROOT/consumer_meson/pc/consumer"
    note "tests/consumer_meson: dependency('camo') from the wrap subproject (offline, overlay tools/meson/meson.build)"
    meson setup "$BUILD_ROOT/consumer_meson/wrap" "$msrc" --wrap-mode=forcefallback >/dev/null
    [[ -f $msrc/subprojects/camo-$version/meson.build && -f $msrc/subprojects/camo-$version/include/camo/camo.hpp ]] || {
        echo "the wrap did not unpack the archive with its overlay"
        return 1
    }
    meson compile -C "$BUILD_ROOT/consumer_meson/wrap" >/dev/null
    "$BUILD_ROOT/consumer_meson/wrap/consumer"
    [[ $("$BUILD_ROOT/consumer_meson/wrap/consumer" --version) == "$version" ]] || {
        echo "the wrap consumer was built against another camo"
        return 1
    }
    note "consumer_meson: ok (pkg-config and wrap)"
}

step_compile_time() {
    local tmp=$BUILD_ROOT/compile-time cxx best_wall best_cpu all
    mkdir -p "$tmp"
    printf '#include <camo/camo.hpp>\n' >"$tmp/umbrella.cpp"
    for cxx in g++ clang++; do
        best_wall=""
        best_cpu=""
        all=""
        for _ in 1 2 3; do
            timed "$cxx" -std=c++17 -O2 -I include -c "$tmp/umbrella.cpp" -o "$tmp/umbrella.o"
            all="$all $TIMED_WALL_MS/$TIMED_CPU_MS"
            if [[ -z $best_wall || $TIMED_WALL_MS -lt $best_wall ]]; then best_wall=$TIMED_WALL_MS; fi
            if [[ -z $best_cpu || $TIMED_CPU_MS -lt $best_cpu ]]; then best_cpu=$TIMED_CPU_MS; fi
        done
        echo "compile time of #include <camo/camo.hpp>, $cxx -std=c++17 -O2:" \
             "best $best_wall ms wall, $best_cpu ms cpu (3 runs, wall/cpu ms:$all)"
    done
    echo "single header: $(wc -l <single_include/camo/camo.hpp 2>/dev/null || echo '?') lines"
}

step_wasm() { CAMO_WASM_BUILD_DIR=$BUILD_ROOT/wasm CAMO_TEST_JOBS=$JOBS bash tools/test_wasm.sh; }
step_web() { CAMO_WEB_BUILD_DIR=$BUILD_ROOT/web bash tools/test_web.sh; }
step_npm() { CAMO_NPM_BUILD_DIR=$BUILD_ROOT/npm bash tools/test_npm.sh; }
step_game() { CAMO_GAME_BUILD_DIR=$BUILD_ROOT/game bash tools/test_game.sh; }
step_baremetal() { CAMO_BAREMETAL_BUILD_DIR=$BUILD_ROOT/baremetal bash tools/test_baremetal.sh; }

# The face judge (tools/judge_faces.sh): installs python3-opencv, opencv-data and python3-skimage,
# builds the CLI in its own directory, and fails when a difficulty target is missed.
step_judge() {
    local extra=()
    # shellcheck disable=SC2206
    [[ -n ${CAMO_JUDGE_ARGS:-} ]] && extra=(${CAMO_JUDGE_ARGS})
    CAMO_JUDGE_BUILD_DIR=$BUILD_ROOT/judge CAMO_JUDGE_BUILD_JOBS=$JOBS bash tools/judge_faces.sh \
        --check --json "$BUILD_ROOT/judge/judge_faces.json" "${extra[@]}"
}

# The peers benchmark (tools/peers_bench.sh): installs libopencv-dev, prints the ratios.
step_peers() { CAMO_PEERS_BUILD_DIR=$BUILD_ROOT/peers bash tools/peers_bench.sh --install; }

step_fuzz() {
    CAMO_FUZZ_BUILD_DIR=$BUILD_ROOT/fuzz bash tools/test_fuzz.sh
}

step_extra() {
    if [[ -f tools/test_extra.sh ]]; then
        export CAMO_ROOT=$ROOT CAMO_BUILD_ROOT=$BUILD_ROOT CAMO_JOBS=$JOBS CAMO_CMAKE_GENERATOR=$GENERATOR
        bash tools/test_extra.sh
    else
        echo "no tools/test_extra.sh: nothing to do"
    fi
}

# ------------------------------------------------------------------------------------------------
# runner

PASSED=0
SUMMARY=()
T_START=$(now_ms)

summary() {
    local line
    echo
    echo "================================ summary ================================"
    for line in "${SUMMARY[@]}"; do echo "$line"; done
    printf '  %-16s %9s wall\n' "total" "$(fmt_s $(($(now_ms) - T_START)))"
}

# run_step NAME FUNCTION DESCRIPTION
run_step() {
    local name=$1 fn=$2 desc=$3 rc times
    echo
    echo "================================================================================"
    echo "== step: $name -- $desc"
    echo "================================================================================"
    set +e
    timed run_in_subshell "$fn"
    rc=$?
    set -e
    times="$(printf '%9s wall %9s cpu' "$(fmt_s "$TIMED_WALL_MS")" "$(fmt_s "$TIMED_CPU_MS")")"
    if [[ $rc -ne 0 ]]; then
        SUMMARY+=("$(printf '  %-16s %s  FAILED (exit %d)' "$name" "$times" "$rc")")
        summary
        echo "FAILED at step: $name"
        echo "$PASSED passed, 1 failed"
        exit 1
    fi
    PASSED=$((PASSED + 1))
    SUMMARY+=("$(printf '  %-16s %s  ok' "$name" "$times")")
    echo "== step $name: ok ($(fmt_s "$TIMED_WALL_MS") wall, $(fmt_s "$TIMED_CPU_MS") cpu)"
}
# A step runs in its own subshell with errexit on (also when called from a tested context).
run_in_subshell() { (set -euo pipefail; "$@"); }

step_deps() { bash "$ROOT/tools/deps.sh"; }

mkdir -p "$BUILD_ROOT"
echo "camo tests: root $ROOT, build dirs under $BUILD_ROOT, generator $GENERATOR, -j$JOBS"
if [[ $run_deps -eq 1 ]]; then
    run_step deps step_deps "tools/deps.sh: install what is missing"
fi
detect_generator  # again: deps.sh may have just installed ninja

for s in "${STEPS[@]}"; do
    IFS=: read -r name fn desc <<<"$s"
    want=1
    [[ ${#selected[@]} -gt 0 ]] && want=0
    for x in "${OPTIONAL_STEPS[@]}"; do [[ $x == "$name" ]] && want=0; done
    for x in "${selected[@]}"; do [[ $x == "$name" ]] && want=1; done
    [[ $name == judge && ${CAMO_JUDGE:-0} == 1 ]] && want=1
    [[ $want -eq 1 ]] || continue
    if [[ $name == extra && ! -f tools/test_extra.sh ]]; then
        continue  # optional hook, not counted when absent
    fi
    run_step "$name" "$fn" "$desc"
done

summary
echo "$PASSED passed, 0 failed"
