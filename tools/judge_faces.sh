#!/usr/bin/env bash
# The face judge (tools/judge_faces.py): installs its Debian packages when missing
# (python3-opencv, opencv-data, python3-skimage), builds the camo CLI unless --cli is given,
# then runs the judge with /usr/bin/python3. Arguments go to the judge unchanged:
#
#   tools/judge_faces.sh                          build <repo>/build-judge, report only
#   tools/judge_faces.sh --check --json out.json  exit 1 when a target is missed
#   tools/judge_faces.sh --cli /other/build/examples/camo --jobs 2
#
# Environment: CAMO_JUDGE_BUILD_DIR (default <repo>/build-judge), CAMO_JUDGE_BUILD_JOBS (1).
# Exit codes: the judge's (0, 1 target missed with --check, 2 usage, 3 camo failed, 4 set-up),
# or 1 with "FAILED: ..." when the packages cannot be installed or the CLI cannot be built.
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${CAMO_JUDGE_BUILD_DIR:-$ROOT/build-judge}
BUILD_JOBS=${CAMO_JUDGE_BUILD_JOBS:-1}
PY=/usr/bin/python3  # Debian's: the python3 first on PATH may lack numpy / cv2

SCRIPT_NAME=judge_faces  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

missing=()
have_pkg python3-opencv || missing+=(python3-opencv)
have_pkg opencv-data || [[ -f /usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml ]] ||
    missing+=(opencv-data)
have_pkg python3-skimage || missing+=(python3-skimage)
if [[ ${#missing[@]} -gt 0 ]]; then
    apt_install "${missing[@]}" || die "cannot install ${missing[*]}"
fi
"$PY" -c 'import cv2, numpy, skimage' 2>/dev/null ||
    die "$PY cannot import cv2, numpy and skimage (python3-opencv, python3-skimage)"

cli_given=0
for a in "$@"; do [[ $a == --cli || $a == --cli=* ]] && cli_given=1; done
args=("$@")
if [[ $cli_given -eq 0 ]]; then
    have_cmd cmake || die "cmake is missing: run tools/deps.sh, or give --cli PATH"
    gen="Unix Makefiles"
    have_cmd ninja && gen=Ninja
    if [[ -f $BUILD/CMakeCache.txt ]] && ! grep -qx "CMAKE_GENERATOR:INTERNAL=$gen" "$BUILD/CMakeCache.txt"; then
        gen=$(sed -n 's/^CMAKE_GENERATOR:INTERNAL=//p' "$BUILD/CMakeCache.txt")  # keep its own
    fi
    note "building the camo CLI in $BUILD (-j$BUILD_JOBS)"
    cmake -S "$ROOT" -B "$BUILD" -G "$gen" -DCMAKE_BUILD_TYPE=Release -DCAMO_BUILD_TESTS=OFF \
        >/dev/null || die "cannot configure the camo CLI (cmake -S $ROOT -B $BUILD, errors above)"
    cmake --build "$BUILD" -j "$BUILD_JOBS" --target camo_cli ||
        die "cannot build the camo CLI (cmake --build $BUILD --target camo_cli, errors above)"
    [[ -x $BUILD/examples/camo ]] || die "the build made no $BUILD/examples/camo"
    args=(--cli "$BUILD/examples/camo" "${args[@]}")
fi

exec "$PY" "$ROOT/tools/judge_faces.py" "${args[@]}"
