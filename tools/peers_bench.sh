#!/usr/bin/env bash
# The peers benchmark (tools/peers_bench.cpp): camo's kernels against OpenCV's on the same inputs,
# interleaved in one process. Builds only where Debian's libopencv-dev is installed (pkg-config
# opencv4); with --install it installs the package first. OpenCV is never a dependency of the
# library: only this tool links it. Other arguments go to the benchmark (--reps N, --json).
#
#   tools/peers_bench.sh                 build <repo>/build-peers/camo-peers and run it
#   tools/peers_bench.sh --install --reps 9
#
# Environment: CAMO_PEERS_BUILD_DIR (default <repo>/build-peers), CXX (default g++).
# Exit codes: the benchmark's (0, 2 usage); 0 with a note when OpenCV is missing and --install
# was not given; 1 with "FAILED: ..." when it cannot be installed or built.
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${CAMO_PEERS_BUILD_DIR:-$ROOT/build-peers}
SCRIPT_NAME=peers_bench  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

install=0
args=()
for a in "$@"; do
    if [[ $a == --install ]]; then install=1; else args+=("$a"); fi
done
if ! have_pkg libopencv-dev || ! pkg-config --exists opencv4 2>/dev/null; then
    if [[ $install -eq 0 ]]; then
        note "skipped: Debian's libopencv-dev is not installed (give --install, or apt-get install libopencv-dev)"
        exit 0
    fi
    missing=(libopencv-dev)
    have_cmd pkg-config || missing+=(pkg-config)
    apt_install "${missing[@]}" || die "cannot install ${missing[*]}"
fi
mkdir -p "$BUILD"
# shellcheck disable=SC2046  # (pkg-config's flags are words)
"${CXX:-g++}" -O2 -std=c++17 -Wall -Wextra -I"$ROOT/include" $(pkg-config --cflags opencv4) \
    "$ROOT/tools/peers_bench.cpp" $(pkg-config --libs opencv4) -o "$BUILD/camo-peers" ||
    die "cannot build tools/peers_bench.cpp"
exec "$BUILD/camo-peers" "${args[@]}"
