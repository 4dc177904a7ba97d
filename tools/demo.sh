#!/usr/bin/env bash
# The README's first command: install what is missing, build the camo CLI and run `camo demo` on
# the bundled sample. Writes camo-demo/ (camouflage.png, answer_key.png, answer_overlay.png,
# report.json and the stage images in camo-demo/stages/).
#   tools/demo.sh [extra camo demo options, e.g. --difficulty hard --seed 3]
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
bash tools/deps.sh
GEN=()
command -v ninja >/dev/null 2>&1 && GEN=(-G Ninja)
cmake -S . -B build-demo "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release -DCAMO_BUILD_TESTS=OFF -DCAMO_BUILD_EXAMPLES=ON >/dev/null
cmake --build build-demo -j 2 --target camo_cli
./build-demo/examples/camo demo --output-dir camo-demo --stages camo-demo/stages "$@"
