#!/usr/bin/env bash
# The browser demo (examples/web/): builds camo_web.cpp with em++ (the npm package's module,
# tools/build_wasm_module.sh) into a static site with the package's camo.mjs, serves it on
# 127.0.0.1 and drives Debian's chromium headless with npm playwright-core
# (examples/web/e2e_test.js): load, drag the figure, rotate/scale, generate, check the result,
# reveal the answer, screenshot. Then runs the same scene natively (g++, from the pixels the
# browser decoded) and checks that the browser's result has the same bytes.
#
#   tools/test_web.sh            build dir <repo>/build-web (CAMO_WEB_BUILD_DIR to change)
#   tools/test_web.sh --serve    build, then serve the demo on http://127.0.0.1:8000/ (Ctrl-C)
#
# Installs emscripten, chromium, node/npm (apt-get) and playwright-core (npm, into the build
# dir) when missing. Self-contained; exits non-zero on the first failure.
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_WEB_BUILD_DIR:-$ROOT/build-web}
SITE=$BUILD/site
PLAYWRIGHT_VERSION=${CAMO_PLAYWRIGHT_VERSION:-1.66.0}
serve=0
[[ ${1:-} == --serve ]] && serve=1

SCRIPT_NAME=test_web  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

# ---------------------------------------------------------------------------------------------
# dependencies
ensure_deps() {
    local missing=()
    have_pkg emscripten || have_cmd em++ || missing+=(emscripten)
    have_cmd node || missing+=(nodejs)
    have_cmd npm || missing+=(npm)
    have_cmd g++ || missing+=(g++)
    [[ -f /usr/include/stb/stb_image.h ]] || missing+=(libstb-dev)
    [[ $serve -eq 1 ]] || have_pkg chromium || [[ -x /usr/bin/chromium ]] || missing+=(chromium)
    apt_install "${missing[@]}"
    if [[ $serve -eq 0 && ! -f $BUILD/node_modules/playwright-core/package.json ]] ||
       [[ $serve -eq 0 && $(node -p "require('$BUILD/node_modules/playwright-core/package.json').version") != "$PLAYWRIGHT_VERSION" ]]; then
        note "npm install playwright-core@$PLAYWRIGHT_VERSION into $BUILD/node_modules"
        mkdir -p "$BUILD"
        [[ -f $BUILD/package.json ]] || echo '{"name": "camo-web-test", "private": true}' >"$BUILD/package.json"
        npm install --prefix "$BUILD" --no-audit --no-fund --loglevel=error "playwright-core@$PLAYWRIGHT_VERSION"
    fi
}
ensure_deps
export NODE_PATH=/usr/share/nodejs${NODE_PATH:+:$NODE_PATH}

# ---------------------------------------------------------------------------------------------
# build the site
mkdir -p "$SITE/assets"
# the npm package's module (examples/npm/camo.mjs over camo_core.mjs): the page's worker imports it
t0=$(now_ms)
rm -f "$SITE/camo_web.js" "$SITE/camo_web.wasm"  # (the classic build of earlier versions)
bash tools/build_wasm_module.sh "$SITE/camo_core.mjs"
version=$(sed -n 's/^#define CAMO_VERSION_\(MAJOR\|MINOR\|PATCH\) \([0-9]*\)$/\2/p' include/camo/config.hpp | paste -sd.)
sed "s/@CAMO_VERSION@/$version/" examples/npm/camo.mjs >"$SITE/camo.mjs"
BUILD_MS=$(($(now_ms) - t0))
cp examples/web/index.html examples/web/app.js examples/web/worker.js "$SITE/"
cp examples/assets/background.png examples/assets/cat_face.png "$SITE/assets/"
note "site in $SITE ($(du -sh "$SITE" | cut -f1); camo_core.mjs $(stat -c %s "$SITE/camo_core.mjs") bytes), built in $(fmt_s $BUILD_MS)"

if [[ $serve -eq 1 ]]; then
    note "serving $SITE on http://127.0.0.1:8000/ (Ctrl-C to stop)"
    exec python3 -m http.server --bind 127.0.0.1 --directory "$SITE" 8000
fi

# ---------------------------------------------------------------------------------------------
# drive chromium
note "chromium $(/usr/bin/chromium --version 2>/dev/null | sed -n 's/^Chromium \([0-9.]*\).*/\1/p'), playwright-core $PLAYWRIGHT_VERSION"
rm -f "$BUILD/screenshot.png" "$BUILD/result.png"
t1=$(now_ms)
out=$(NODE_PATH=$BUILD/node_modules node examples/web/e2e_test.js "$SITE" "$BUILD" 2>&1) || {
    echo "$out"
    die "browser test (examples/web/e2e_test.js)"
}
echo "$out"
E2E_MS=$(($(now_ms) - t1))
json=$(echo "$out" | sed -n 's/^e2e: \({.*}\)$/\1/p')
[[ -n $json ]] || die "no summary line from e2e_test.js"
field() { node -e "const j = JSON.parse(process.argv[1]); const v = j[process.argv[2]]; console.log(Array.isArray(v) ? v.join(' ') : v)" "$json" "$1"; }
[[ -s $BUILD/screenshot.png ]] || die "no screenshot"

# ---------------------------------------------------------------------------------------------
# the same scene natively, from the pixels the browser decoded: the bytes must match
note "native cross-check: g++ camo_sample on the browser's decoded pixels"
mkdir -p "$BUILD/stb"
cp -u /usr/include/stb/stb_image.h /usr/include/stb/stb_image_write.h "$BUILD/stb/"
g++ -std=c++17 -O2 -Iinclude -isystem "$BUILD/stb" examples/web/camo_sample.cpp -o "$BUILD/sample_native" ||
    die "g++ camo_sample.cpp"
read -r bw bh <<<"$(field bg)"
read -r fw fh <<<"$(field fig)"
native=$("$BUILD/sample_native" --raw-bg "$BUILD/browser_bg.rgba" "$bw" "$bh" 4 \
    --raw-fig "$BUILD/browser_fig.rgba" "$fw" "$fh" 4 --at "$(field x),$(field y)" --angle "$(field angle)" \
    --scale "$(field scale)" --difficulty "$(field difficulty)" --seed "$(field seed)") || die "native run"
echo "$native" | sed 's/^/   [g++] /'
native_hash=$(echo "$native" | sed -n 's/^hash_image: //p')
native_ms=$(echo "$native" | sed -n 's/^time_ms: median \([0-9.]*\).*/\1/p')
browser_hash=$(field hash)

echo
echo "================================ web summary ================================"
printf '  %-40s %s\n' "em++ build of camo_web.cpp" "$(fmt_s $BUILD_MS)"
printf '  %-40s %s ms\n' "page load to ready (wasm + sample)" "$(field page_ready_ms)"
printf '  %-40s %s ms\n' "  of which wasm module ready (worker)" "$(field wasm_ready_ms)"
printf '  %-40s %s ms (worker: %s ms)\n' "Generate to result shown" "$(field generate_ms)" "$(field worker_run_ms)"
printf '  %-40s %s ms\n' "time to first image (load + generate)" "$(field first_image_ms)"
printf '  %-40s %s ms\n' "same scene natively (g++ -O2)" "$native_ms"
printf '  %-40s %s\n' "browser test, whole" "$(fmt_s $E2E_MS)"
printf '  %-40s %s\n' "hash_image chromium (wasm)" "$browser_hash"
printf '  %-40s %s\n' "hash_image g++ (same pixels)" "$native_hash"
printf '  %-40s %s\n' "screenshot" "$BUILD/screenshot.png"
[[ $browser_hash == "$native_hash" ]] || die "the browser's result differs from the native one on the same inputs"
echo "test_web: ok"
