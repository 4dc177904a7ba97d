#!/usr/bin/env bash
# Extra checks run by tools/test.sh after the build steps (CAMO_ROOT, CAMO_BUILD_ROOT are set by
# it): the CLI end to end, on the binary the gcc step built.
set -euo pipefail
ROOT=${CAMO_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
BUILD_ROOT=${CAMO_BUILD_ROOT:-$ROOT/build-test}
CAMO_BIN=$BUILD_ROOT/gcc/examples/camo
if [[ ! -x $CAMO_BIN ]]; then
    echo "test_extra.sh: $CAMO_BIN is missing (the gcc step builds it)" >&2
    exit 1
fi
bash "$ROOT/tools/test_cli.sh" "$CAMO_BIN"
