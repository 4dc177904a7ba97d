#!/usr/bin/env bash
# Fuzzing (issue #8). Two libFuzzer harnesses, built with clang++ -fsanitize=fuzzer,address,undefined:
#   pipeline  tests/fuzz/fuzz_pipeline.cpp: camo::try_camouflage on small random scenes and options
#   load      tests/fuzz/fuzz_load.cpp: the CLI's image loading (examples/io.hpp, stb_image)
# For each: replay tests/fuzz/regressions/<harness>/*, then fuzz a bounded run. Any crash,
# sanitizer report, timeout (-timeout=10 s per input) or OOM (-rss_limit_mb=2048) fails the run;
# the reproducer is left in the build directory (artifacts/) with the command to replay it.
#
#   tools/test_fuzz.sh              install clang's fuzzer runtime if missing, build, replay, fuzz
#   tools/test_fuzz.sh pipeline     only the named harnesses (pipeline, load)
#
# The bounded run is reproducible: a fixed libFuzzer seed (CAMO_FUZZ_SEED, default 2010) and a
# fixed number of executions (CAMO_FUZZ_RUNS_PIPELINE, default 8000; CAMO_FUZZ_RUNS_LOAD,
# default 100000; about a minute each here), from the generated seed corpus, so a run that passes
# here passes in CI. CAMO_FUZZ_SECONDS caps each run's time (default 180; the runs stop early on
# a slow machine, a prefix of the same sequence). CAMO_FUZZ_SEED=random with CAMO_FUZZ_RUNS_*=-1
# fuzzes without bounds on executions (exploration; new finds go to regressions/).
# Environment: CAMO_FUZZ_BUILD_DIR
# (default <repo>/build-fuzz; the corpora there grow from run to run), CAMO_FUZZ_ALL=1 (also run
# the inputs of known open bugs, see camo_fuzz::known_open in tests/fuzz/fuzz_scene.hpp),
# CAMO_FUZZ_STB_UBSAN=1 (UBSan also inside stb_image, see SAN_STB below).
# Regression inputs named open-* reproduce a known open bug: they are replayed with
# CAMO_FUZZ_ALL=1 and reported, but do not fail the run; drop the prefix once the bug is fixed.
# The last line is `N passed, 0 failed` (N = harnesses).
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}
FUZZ_SECONDS=${CAMO_FUZZ_SECONDS:-180}
FUZZ_SEED=${CAMO_FUZZ_SEED:-2010}
[[ $FUZZ_SEED == random ]] && FUZZ_SEED=0  # libFuzzer: 0 = a seed from the clock
HARNESSES=(pipeline load)

note() { echo "-- $*"; }
die() {
    echo "test_fuzz.sh: $*" >&2
    exit 1
}

selected=()
for arg in "$@"; do
    case $arg in
        -h | --help)
            sed -n '2,20p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
            exit 0
            ;;
        pipeline | load) selected+=("$arg") ;;
        *) die "unknown argument '$arg' (harnesses: ${HARNESSES[*]})" ;;
    esac
done
[[ ${#selected[@]} -gt 0 ]] || selected=("${HARNESSES[@]}")

# ------------------------------------------------------------------------------------------------
# clang and its libFuzzer runtime

command -v clang++ >/dev/null 2>&1 || die "clang++ not found (tools/deps.sh installs it)"
CLANG_MAJOR=$(clang++ -dumpversion | cut -d. -f1)
fuzzer_runtime() {
    local lib
    lib=$(clang++ -print-file-name="libclang_rt.fuzzer-$(uname -m).a" 2>/dev/null) || return 1
    [[ $lib == /* && -f $lib ]]
}
if ! fuzzer_runtime; then
    # Debian/Ubuntu: libclang-rt-N-dev (bookworm and later); older: libclang-common-N-dev.
    command -v apt-get >/dev/null 2>&1 || die "libclang_rt.fuzzer is missing and apt-get is not available"
    if [[ $(id -u) -eq 0 ]]; then
        as_root=(env DEBIAN_FRONTEND=noninteractive)
    elif command -v sudo >/dev/null 2>&1; then
        as_root=(sudo env DEBIAN_FRONTEND=noninteractive)
    else
        die "libclang_rt.fuzzer is missing: install libclang-rt-$CLANG_MAJOR-dev (as root)"
    fi
    note "installing clang's fuzzer runtime (libclang-rt-$CLANG_MAJOR-dev)"
    "${as_root[@]}" apt-get update -q
    pkg=libclang-rt-$CLANG_MAJOR-dev
    apt-cache show "$pkg" >/dev/null 2>&1 || pkg=libclang-common-$CLANG_MAJOR-dev
    "${as_root[@]}" apt-get install -y -q --no-install-recommends "$pkg"
    fuzzer_runtime || die "clang++ still finds no libclang_rt.fuzzer after installing $pkg"
fi

STB_DIR=
for d in /usr/include/stb /usr/local/include/stb; do
    [[ -f $d/stb_image.h ]] && STB_DIR=$d && break
done
[[ -n $STB_DIR ]] || die "stb_image.h not found (install libstb-dev; tools/deps.sh does)"

# ------------------------------------------------------------------------------------------------
# build (only what is out of date)

mkdir -p "$BUILD/artifacts" "$BUILD/corpus"
SAN=(-fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# stb_image itself (Debian's 2.27, not our code) gets coverage and ASan: memory errors in it fail
# the run; its undefined arithmetic on corrupt JPEG entropy data (shift exponents from a
# negative bit count, regressions/load/stb-jpeg-entropy-shift) is upstream's and cannot be
# checked for before decoding, so UBSan covers it only with CAMO_FUZZ_STB_UBSAN=1.
STB_UBSAN=
[[ ${CAMO_FUZZ_STB_UBSAN:-0} == 1 ]] && STB_UBSAN=1
SAN_STB=(-fsanitize=fuzzer-no-link,address${STB_UBSAN:+,undefined} -fno-sanitize-recover=all -fno-omit-frame-pointer)
WARN=(-Wall -Wextra -Wshadow -Wconversion -pedantic -Werror)
CXXFLAGS=(-std=c++17 -O1 -g)

# stale TARGET DEP...: true if TARGET is missing or older than a DEP (files or directories' files)
stale() {
    local t=$1
    shift
    [[ -f $t ]] || return 0
    [[ -n $(find "$@" -type f -newer "$t" -print -quit 2>/dev/null) ]]
}

LIB_DEPS=(include/camo tests/fuzz/fuzz_scene.hpp "${BASH_SOURCE[0]}")
want() {
    local x
    for x in "${selected[@]}"; do [[ $x == "$1" ]] && return 0; done
    return 1
}
if want pipeline && stale "$BUILD/fuzz_pipeline" tests/fuzz/fuzz_pipeline.cpp "${LIB_DEPS[@]}"; then
    note "building $BUILD/fuzz_pipeline"
    clang++ "${CXXFLAGS[@]}" "${SAN[@]}" "${WARN[@]}" -Iinclude tests/fuzz/fuzz_pipeline.cpp \
        -o "$BUILD/fuzz_pipeline"
fi
if want load; then
    if stale "$BUILD/stb_impl.o" examples/stb_impl.cpp "${BASH_SOURCE[0]}" ||
        [[ $(cat "$BUILD/stb_impl.flavour" 2>/dev/null) != "ubsan=${STB_UBSAN:-0}" ]]; then
        note "building $BUILD/stb_impl.o (instrumented: coverage + ASan${STB_UBSAN:+ + UBSan})"
        clang++ "${CXXFLAGS[@]}" "${SAN_STB[@]}" -w -isystem "$STB_DIR" -c examples/stb_impl.cpp -o "$BUILD/stb_impl.o"
        echo "ubsan=${STB_UBSAN:-0}" >"$BUILD/stb_impl.flavour"
    fi
    if stale "$BUILD/fuzz_load" tests/fuzz/fuzz_load.cpp examples/io.hpp "$BUILD/stb_impl.o" "${LIB_DEPS[@]}"; then
        note "building $BUILD/fuzz_load"
        clang++ "${CXXFLAGS[@]}" "${SAN[@]}" "${WARN[@]}" -Iinclude -Iexamples -isystem "$STB_DIR" \
            tests/fuzz/fuzz_load.cpp "$BUILD/stb_impl.o" -o "$BUILD/fuzz_load"
    fi
fi
# the seed corpora (generated, not committed)
SEED=$BUILD/corpus/seed
if stale "$SEED/.done" tests/fuzz/make_corpus.cpp examples/assets; then
    note "making the seed corpora in $SEED"
    rm -rf "$SEED"
    mkdir -p "$SEED/load" "$SEED/pipeline"
    clang++ -std=c++17 -O1 -w -isystem "$STB_DIR" tests/fuzz/make_corpus.cpp examples/stb_impl.cpp \
        -o "$BUILD/make_corpus"
    "$BUILD/make_corpus" examples/assets "$SEED"
    cp examples/assets/*.png "$SEED/load/"
    touch "$SEED/.done"
fi

# ------------------------------------------------------------------------------------------------
# replay + fuzz

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# max input length per harness (two of the sample PNGs are larger: libFuzzer truncates them)
max_len() { [[ $1 == load ]] && echo 32768 || echo 4096; }
runs() { [[ $1 == load ]] && echo "${CAMO_FUZZ_RUNS_LOAD:-100000}" || echo "${CAMO_FUZZ_RUNS_PIPELINE:-8000}"; }

PASSED=0
FAILED=0
for h in "${selected[@]}"; do
    bin=$BUILD/fuzz_$h
    log=$BUILD/fuzz_$h.log
    ok=1
    echo
    note "harness $h"
    # regressions: fixed bugs must stay fixed; open-* ones are reported only
    reg=()
    open=()
    if [[ -d tests/fuzz/regressions/$h ]]; then
        while IFS= read -r f; do
            if [[ $(basename "$f") == open-* ]]; then open+=("$f"); else reg+=("$f"); fi
        done < <(find "tests/fuzz/regressions/$h" -type f ! -name '*.md' | LC_ALL=C sort)
    fi
    if [[ ${#reg[@]} -gt 0 ]]; then
        if "$bin" -rss_limit_mb=2048 -timeout=10 "${reg[@]}" >"$log" 2>&1; then
            note "$h: ${#reg[@]} regression inputs replayed: ok"
        else
            tail -n 40 "$log"
            echo "FAILED: a regression input of $h crashes again (log: $log)"
            ok=0
        fi
    fi
    for f in "${open[@]}"; do
        if CAMO_FUZZ_ALL=1 "$bin" -rss_limit_mb=2048 -timeout=3 "$f" >"$log.open" 2>&1; then
            note "$h: $f passes now: rename it without 'open-' (and drop its known_open entry)"
        else
            why=$(grep -m1 -E '^fuzz_(pipeline|load): [^R]|SUMMARY: ' "$log.open" || true)
            note "$h: known open bug still reproduces: $f (${why:-see $log.open})"
        fi
    done
    if [[ $ok -eq 1 ]]; then
        # the bounded run starts from the seed corpus alone (reproducible); exploration runs keep
        # their corpus in $BUILD/corpus/<harness>
        corpus=$BUILD/corpus/$h
        [[ $FUZZ_SEED != 0 ]] && corpus=$BUILD/corpus/$h-bounded && rm -rf "$corpus"
        mkdir -p "$corpus"
        set +e
        timeout $((FUZZ_SECONDS * 3 + 120)) "$bin" -seed="$FUZZ_SEED" -runs="$(runs "$h")" \
            -max_total_time="$FUZZ_SECONDS" -rss_limit_mb=2048 -timeout=10 \
            -max_len="$(max_len "$h")" -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$h-" \
            "$corpus" "$SEED/$h" >"$log" 2>&1
        rc=$?
        set -e
        execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n1)
        rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n1)
        rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -n1)
        files=$(find "$corpus" -type f | wc -l)
        if [[ $rc -ne 0 ]]; then
            grep -v -E '^#[0-9]+|NEW_FUNC' "$log" | tail -n 60
            artifact=$(sed -n "s/.*Test unit written to \(.*\)$/\1/p" "$log" | tail -n1)
            echo "FAILED: fuzz_$h (exit $rc) after ${execs:-?} executions; log: $log"
            if [[ -n $artifact ]]; then
                echo "  reproducer: $artifact"
                echo "  replay:     $bin $artifact"
                echo "  keep it:    cp $artifact tests/fuzz/regressions/$h/<name>"
            fi
            ok=0
        else
            echo "fuzz_$h: ${execs:-?} executions (seed $FUZZ_SEED, ${rate:-?}/s), peak RSS ${rss:-?} MB," \
                 "corpus $files inputs, no crash"
        fi
    fi
    if [[ $ok -eq 1 ]]; then PASSED=$((PASSED + 1)); else FAILED=$((FAILED + 1)); fi
done

echo
echo "$PASSED passed, $FAILED failed"
[[ $FAILED -eq 0 ]]
