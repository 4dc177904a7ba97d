#!/usr/bin/env bash
# Builds camo_core.mjs, the WebAssembly module of the npm package and the browser demo:
# examples/web/camo_web.cpp with em++ as one ES module (the wasm embedded), for browsers and
# workers (node loads it too). Shared by tools/test_npm.sh and tools/test_web.sh.
#
#   tools/build_wasm_module.sh OUT.mjs      (rebuilt only when include/, camo_web.cpp or this changed)
#
# Needs em++ (Debian's emscripten) and NODE_PATH to hold /usr/share/nodejs (its acorn).
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${1:?usage: tools/build_wasm_module.sh OUT.mjs}
SCRIPT_NAME=build_wasm_module  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

EXPORTS=_malloc,_free,_camo_web_alloc,_camo_web_free,_camo_web_run,_camo_web_scene,_camo_web_scene_figure,_camo_web_scene_run,_camo_web_release,_camo_web_width,_camo_web_height,_camo_web_image,_camo_web_overlay,_camo_web_key,_camo_web_hash,_camo_web_report,_camo_web_error,_camo_web_warmup,_camo_web_play,_camo_web_play_run,_camo_web_play_figures,_camo_web_play_at
if [[ -f $OUT ]] && [[ -z $(find include examples/web/camo_web.cpp "${BASH_SOURCE[0]}" -newer "$OUT" -print -quit) ]]; then
    note "$(basename "$OUT") is up to date"
    exit 0
fi
note "$(em++ --version 2>/dev/null | sed -n 1p): examples/web/camo_web.cpp -> $OUT"
mkdir -p "$(dirname "$OUT")"
# -msimd128: the same bytes as native (tools/test_web.sh and tools/test_npm.sh check it)
em++ -std=c++17 -O2 -msimd128 -fno-exceptions -fno-rtti \
    -Wall -Wextra -Wshadow -Wconversion -pedantic -Werror -Iinclude examples/web/camo_web.cpp \
    -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createCamoCore -sSINGLE_FILE=1 \
    -sENVIRONMENT=web,worker -sALLOW_MEMORY_GROWTH=1 -sMAXIMUM_MEMORY=4GB -sTOTAL_STACK=8MB \
    -sEXPORTED_FUNCTIONS=$EXPORTS -sEXPORTED_RUNTIME_METHODS=UTF8ToString,HEAPU8 \
    -o "$OUT.tmp.mjs" || die "em++ camo_web.cpp"
mv "$OUT.tmp.mjs" "$OUT"
