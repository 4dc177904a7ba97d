# shellcheck shell=bash
# Helpers shared by the tools/ scripts. Not a script of its own: source it after setting
# SCRIPT_NAME, the prefix of the messages, e.g.
#
#   SCRIPT_NAME=test_wasm
#   source "$ROOT/tools/lib.sh"
#
#   note TEXT...         "-- SCRIPT_NAME: TEXT" on stdout ("-- TEXT" when SCRIPT_NAME is empty)
#   die TEXT...          "SCRIPT_NAME: FAILED: TEXT" on stderr, then exit 1
#   now_ms               milliseconds since the epoch
#   fmt_s MS             MS as seconds, "12.3 s"
#   have_pkg PKG         PKG is installed as a Debian package (not merely known to dpkg)
#   have_cmd CMD         CMD is on the PATH
#   apt_install PKG...   apt-get install PKG... (as root, or through sudo; dies if neither);
#                        a no-op without arguments
#
# Defines functions only: the caller keeps its own `set -euo pipefail`, LC_ALL and ROOT.

note() { echo "-- ${SCRIPT_NAME:+$SCRIPT_NAME: }$*"; }
die() { echo "${SCRIPT_NAME:-}: FAILED: $*" >&2; exit 1; }
now_ms() { date +%s%3N; }
fmt_s() { awk -v ms="$1" 'BEGIN { printf "%.1f s", ms / 1000 }'; }

have_pkg() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'; }
have_cmd() { command -v "$1" >/dev/null 2>&1; }

apt_install() {
    [[ $# -gt 0 ]] || return 0
    local as_root=(env DEBIAN_FRONTEND=noninteractive)
    if [[ $(id -u) -ne 0 ]]; then
        have_cmd sudo || die "missing $*: run as root or install them"
        as_root=(sudo env DEBIAN_FRONTEND=noninteractive)
    fi
    note "installing $*"
    "${as_root[@]}" apt-get -o DPkg::Lock::Timeout=600 update -q
    "${as_root[@]}" apt-get -o DPkg::Lock::Timeout=600 install -y -q --no-install-recommends "$@"
}
