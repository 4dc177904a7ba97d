#!/usr/bin/env bash
# The npm package of the WebAssembly build (examples/npm/): builds camo_core.mjs with em++ from
# examples/web/camo_web.cpp (tools/build_wasm_module.sh: one ES module, the wasm embedded),
# assembles the package, packs it (npm pack), installs the tarball into a fresh project offline,
# runs examples/npm/test_package.mjs there under node, then runs the same scene natively (g++,
# examples/web/camo_sample.cpp, from the pixels the test wrote) and checks the bytes are equal.
#
#   tools/test_npm.sh        build dir <repo>/build-npm (CAMO_NPM_BUILD_DIR to change)
#
# Installs emscripten, node/npm, g++ and stb (apt-get) when missing. Exits non-zero on the first
# failure. The tarball is left in the build dir (camo-wasm-VERSION.tgz).
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_NPM_BUILD_DIR:-$ROOT/build-npm}
PKG=$BUILD/package
SCRIPT_NAME=test_npm  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

missing=()
have_pkg emscripten || have_cmd em++ || missing+=(emscripten)
have_cmd node || missing+=(nodejs)
have_cmd npm || missing+=(npm)
have_cmd g++ || missing+=(g++)
[[ -f /usr/include/stb/stb_image.h ]] || missing+=(libstb-dev)
apt_install "${missing[@]}"
export NODE_PATH=/usr/share/nodejs${NODE_PATH:+:$NODE_PATH}  # (Debian's emscripten needs its acorn)

version=$(sed -n 's/^#define CAMO_VERSION_\(MAJOR\|MINOR\|PATCH\) \([0-9]*\)$/\2/p' include/camo/config.hpp | paste -sd.)
[[ $version =~ ^[0-9]+\.[0-9]+\.[0-9]+$ ]] || die "cannot read the version from include/camo/config.hpp"

# ---------------------------------------------------------------------------------------------
# build and assemble
rm -rf "$PKG"
mkdir -p "$PKG"
CORE=$BUILD/camo_core.mjs
t0=$(now_ms)
bash tools/build_wasm_module.sh "$CORE"
BUILD_MS=$(($(now_ms) - t0))
cp "$CORE" examples/npm/camo.d.ts examples/npm/worker.mjs examples/npm/worker_client.mjs \
    examples/npm/worker_client.d.ts examples/npm/README.md LICENSE "$PKG/"
sed "s/@CAMO_VERSION@/$version/" examples/npm/package.json.in >"$PKG/package.json"
sed "s/@CAMO_VERSION@/$version/" examples/npm/camo.mjs >"$PKG/camo.mjs"
note "package camo-wasm@$version assembled in $PKG (camo_core.mjs $(stat -c %s "$PKG/camo_core.mjs") bytes, built in $(fmt_s $BUILD_MS))"

# ---------------------------------------------------------------------------------------------
# pack, install the tarball into a new project (offline: it has no dependencies), run the test
rm -f "$BUILD"/camo-wasm-*.tgz
(cd "$BUILD" && npm pack --silent "$PKG" >/dev/null) || die "npm pack"
TGZ=$BUILD/camo-wasm-$version.tgz
[[ -f $TGZ ]] || die "npm pack wrote no $TGZ"
listing=$(tar -tzf "$TGZ" | sort | tr '\n' ' ')
for f in package/package.json package/camo.mjs package/camo.d.ts package/camo_core.mjs package/worker.mjs \
    package/worker_client.mjs package/worker_client.d.ts package/README.md package/LICENSE; do
    [[ " $listing" == *" $f "* ]] || die "the tarball lacks $f (it holds: $listing)"
done
note "packed $(basename "$TGZ") ($(stat -c %s "$TGZ") bytes): $listing"
APP=$BUILD/consumer
rm -rf "$APP"
mkdir -p "$APP/out"
echo '{"name": "camo-wasm-consumer", "private": true, "type": "module"}' >"$APP/package.json"
npm install --prefix "$APP" --offline --no-audit --no-fund --loglevel=error "$TGZ" || die "npm install of the tarball"
cp examples/npm/test_package.mjs "$APP/"
t1=$(now_ms)
out=$(cd "$APP" && node test_package.mjs "$APP/out" 2>&1) || { echo "$out"; die "node test_package.mjs"; }
echo "$out"
RUN_MS=$(($(now_ms) - t1))
json=$(echo "$out" | sed -n 's/^npm-test: \({.*}\)$/\1/p')
[[ -n $json ]] || die "no summary line from test_package.mjs"
field() { node -e "const j = JSON.parse(process.argv[1]); const v = j[process.argv[2]]; console.log(Array.isArray(v) ? v.join(' ') : v)" "$json" "$1"; }
[[ $(field version) == "$version" ]] || die "the package reports version $(field version), not $version"

# ---------------------------------------------------------------------------------------------
# the same scene natively: the bytes must match
mkdir -p "$BUILD/stb"
cp -u /usr/include/stb/stb_image.h /usr/include/stb/stb_image_write.h "$BUILD/stb/"
g++ -std=c++17 -O2 -Iinclude -isystem "$BUILD/stb" examples/web/camo_sample.cpp -o "$BUILD/sample_native" ||
    die "g++ camo_sample.cpp"
read -r bw bh <<<"$(field bg)"
read -r fw fh <<<"$(field fig)"
native=$("$BUILD/sample_native" --raw-bg "$APP/out/bg.rgba" "$bw" "$bh" 4 --raw-fig "$APP/out/fig.rgba" "$fw" "$fh" 4 \
    --at "$(field x),$(field y)" --angle "$(field angle)" --scale "$(field scale)" \
    --difficulty "$(field difficulty)" --seed "$(field seed)") || die "native run"
native_hash=$(echo "$native" | sed -n 's/^hash_image: //p')
printf '  %-34s %s\n' "hash_image node (camo-wasm)" "$(field hash)" "hash_image g++ (same pixels)" "$native_hash"
[[ $(field hash) == "$native_hash" ]] || die "the package's result differs from the native one on the same inputs"
note "ok: the installed package's result equals the native one ($(fmt_s $RUN_MS) for the test)"
