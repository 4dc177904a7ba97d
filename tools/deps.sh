#!/usr/bin/env bash
# Install what camo's build and tests need on Debian/Ubuntu, and nothing that is already there:
# g++, clang++ (with its sanitizer runtime), cmake, ninja, stb, doctest,
# python3, pkg-config, Universal Ctags and clang-format (the hygiene step), meson (a consumer). Runs apt-get (as root, or through sudo) only when something is missing,
# and `apt-get update` once at most. Non-interactive.
set -euo pipefail

have_pkg() {  # installed as a Debian package (not merely known to dpkg)
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'
}
have_cmd() { command -v "$1" >/dev/null 2>&1; }
have_header() {
    local h
    for h in "$@"; do
        [[ -f /usr/include/$h || -f /usr/local/include/$h ]] && return 0
    done
    return 1
}
clang_has_asan() {  # clang can find its AddressSanitizer runtime
    have_cmd clang++ || return 1
    local lib
    lib=$(clang++ -print-file-name="libclang_rt.asan-$(uname -m).a" 2>/dev/null) || return 1
    [[ $lib == /* && -f $lib ]]
}

missing=()
need() {  # need PACKAGE CHECK...: add PACKAGE unless the check passes
    local pkg=$1
    shift
    if ! have_pkg "$pkg" && ! "$@"; then
        missing+=("$pkg")
    fi
}
need g++         have_cmd g++
need clang       have_cmd clang++
need cmake       have_cmd cmake
need ninja-build have_cmd ninja
need python3     have_cmd python3
need pkg-config  have_cmd pkg-config
need libstb-dev  have_header stb/stb_image.h
need doctest-dev have_header doctest/doctest.h
# the hygiene step: function lengths (tools/function_lengths.sh) and the header layout
have_universal_ctags() { ctags --version 2>/dev/null | grep -q "Universal Ctags"; }
need universal-ctags have_universal_ctags
need clang-format    have_cmd clang-format
# the consumers step's Meson consumer
need meson           have_cmd meson
# clang's sanitizer runtime is only a Recommends of clang on Debian; ask for it explicitly.
need_clang_rt=0
if ! clang_has_asan && ! have_pkg libclang-rt-dev; then
    need_clang_rt=1
fi

if [[ ${#missing[@]} -eq 0 && $need_clang_rt -eq 0 ]]; then
    echo "deps.sh: all dependencies present"
    exit 0
fi

if ! have_cmd apt-get; then
    echo "deps.sh: missing ${missing[*]:-clang sanitizer runtime}, and apt-get is not available;" \
         "install them by hand" >&2
    exit 1
fi
if [[ $(id -u) -eq 0 ]]; then
    as_root=(env DEBIAN_FRONTEND=noninteractive)
elif have_cmd sudo; then
    as_root=(sudo env DEBIAN_FRONTEND=noninteractive)
else
    echo "deps.sh: missing ${missing[*]:-clang sanitizer runtime}; run as root or install sudo" >&2
    exit 1
fi

what="${missing[*]:-}"
[[ $need_clang_rt -eq 1 ]] && what="$what (and clang's sanitizer runtime)"
echo "deps.sh: installing:$what"
"${as_root[@]}" apt-get update -q
if [[ $need_clang_rt -eq 1 ]]; then
    # Newer Debian/Ubuntu ship it as libclang-rt-dev (-> libclang-rt-N-dev); older ones put it
    # in libclang-common-N-dev, which clang depends on anyway.
    if apt-cache show libclang-rt-dev >/dev/null 2>&1; then
        missing+=(libclang-rt-dev)
    fi
fi
if [[ ${#missing[@]} -gt 0 ]]; then
    "${as_root[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
echo "deps.sh: done"
