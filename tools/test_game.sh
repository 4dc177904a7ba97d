#!/usr/bin/env bash
# The SDL2 game (examples/game/game.cpp): builds it against Debian's libsdl2-dev (pkg-config
# sdl2), then plays a scripted round under SDL's offscreen video driver (--autoplay: a miss, a
# hit, a hint that makes the image easier and new, the last hit, a screenshot compared with the
# answer key) and runs the cancel test (closing the window during generation stops the run, the
# session runs again). Both use the 2-thread job pool as Options::context.parallel.
#
#   tools/test_game.sh       build dir <repo>/build-game (CAMO_GAME_BUILD_DIR to change)
#
# Installs libsdl2-dev, pkg-config, g++ and stb (apt-get) when missing. Exits non-zero on the
# first failure; the screenshot is left in the build dir (autoplay.bmp).
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_GAME_BUILD_DIR:-$ROOT/build-game}
SCRIPT_NAME=test_game  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

missing=()
have_pkg libsdl2-dev || missing+=(libsdl2-dev)
have_cmd pkg-config || missing+=(pkg-config)
have_cmd g++ || missing+=(g++)
[[ -f /usr/include/stb/stb_image.h ]] || missing+=(libstb-dev)
apt_install "${missing[@]}"

mkdir -p "$BUILD/stb"
cp -u /usr/include/stb/stb_image.h /usr/include/stb/stb_image_write.h "$BUILD/stb/"
note "g++ examples/game/game.cpp (SDL $(pkg-config --modversion sdl2))"
# shellcheck disable=SC2046  # (pkg-config's flags are words)
g++ -std=c++17 -O2 -Wall -Wextra -Wshadow -Wconversion -Werror -Iinclude -Iexamples -isystem "$BUILD/stb" \
    -DCAMO_ASSET_DIR="\"$ROOT/examples/assets\"" $(pkg-config --cflags sdl2) examples/game/game.cpp \
    examples/stb_impl.cpp -o "$BUILD/camo-game" $(pkg-config --libs sdl2) -lpthread || die "build of examples/game/game.cpp"
rm -f "$BUILD/autoplay.bmp"
note "autoplay round (SDL_VIDEODRIVER=offscreen, 2 threads)"
SDL_VIDEODRIVER=offscreen "$BUILD/camo-game" --threads 2 --autoplay "$BUILD/autoplay.bmp" || die "the autoplay round"
[[ -s $BUILD/autoplay.bmp ]] || die "no screenshot"
note "cancel test"
SDL_VIDEODRIVER=offscreen "$BUILD/camo-game" --threads 2 --cancel-test || die "the cancel test"
SDL_VIDEODRIVER=offscreen "$BUILD/camo-game" --threads 0 2>/dev/null && die "--threads 0 was accepted"
note "ok (screenshot $BUILD/autoplay.bmp)"
