#!/usr/bin/env bash
# camo on bare metal (examples/baremetal/): the whole pipeline on procedural 96x96 / 32x32
# pixels in memory, no files, threads, exceptions, RTTI or clock.
#   1. natively (g++ -fno-exceptions -fno-rtti -DCAMO_NO_CLOCK): runs, checks its result;
#   2. cross-compiled for a Cortex-M4 (arm-none-eabi-g++ -mcpu=cortex-m4 -mthumb -Os, newlib-nano,
#      soft-float and hard-float fpv4-sp-d16), code size reported (arm-none-eabi-size);
#   3. both images run on QEMU's MPS2 AN386 board (Cortex-M4) with semihosting: they must pass
#      their checks and give the native run's output bytes (hash).
#
#   tools/test_baremetal.sh      build dir <repo>/build-baremetal (CAMO_BAREMETAL_BUILD_DIR)
#
# Installs gcc-arm-none-eabi, libstdc++-arm-none-eabi-newlib and qemu-system-arm (apt-get) when
# missing (a large download the first time). Self-contained; exits non-zero on failure.
set -euo pipefail
export LC_ALL=C

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=${CAMO_BAREMETAL_BUILD_DIR:-$ROOT/build-baremetal}
INCLUDE=${CAMO_INCLUDE_DIR:-$ROOT/include}  # to try a patched copy of the headers
SRC=examples/baremetal

SCRIPT_NAME=test_baremetal  # message prefix for tools/lib.sh (note, die)
# shellcheck source=tools/lib.sh
source "$ROOT/tools/lib.sh"

ensure_deps() {
    local missing=()
    have_cmd arm-none-eabi-g++ || missing+=(gcc-arm-none-eabi)
    have_pkg libstdc++-arm-none-eabi-newlib || missing+=(libstdc++-arm-none-eabi-newlib)
    have_cmd qemu-system-arm || missing+=(qemu-system-arm)
    have_cmd g++ || missing+=(g++)
    if [[ ${#missing[@]} -eq 0 ]]; then
        note "dependencies present"
        return 0
    fi
    apt_install "${missing[@]}"
}
ensure_deps
mkdir -p "$BUILD"

WARN=(-Wall -Wextra -Wshadow -Wconversion -pedantic -Werror)
CORE=(-std=c++17 -fno-exceptions -fno-rtti -DCAMO_NO_CLOCK -I "$INCLUDE")

# field NAME TEXT: the value of a `NAME: value` line
field() { echo "$2" | sed -n "s/^$1: //p"; }

# ---------------------------------------------------------------------------------------------
# 1. native
note "native: g++ -O2 ${CORE[*]} $SRC/main.cpp"
g++ "${CORE[@]}" -O2 "${WARN[@]}" -DCAMO_BAREMETAL_HOST_REPORT "$SRC/main.cpp" -o "$BUILD/host" ||
    die "native build of $SRC/main.cpp"
host_out=$(CAMO_BAREMETAL_PPM=$BUILD/host.ppm "$BUILD/host") || { echo "$host_out"; die "native run"; }
echo "$host_out" | sed 's/^/   [host] /'
host_hash=$(field hash_image "$host_out")

# ---------------------------------------------------------------------------------------------
# 2. Cortex-M4
ARM=(arm-none-eabi-g++ "${CORE[@]}" -mcpu=cortex-m4 -mthumb -Os -ffunction-sections -fdata-sections
     "${WARN[@]}" -Wno-psabi)
LINK=(-nostartfiles -T "$SRC/mps2_an386.ld" -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs)
note "$(arm-none-eabi-g++ --version | sed -n 1p)"
declare -A SIZE CAMO_BYTES QEMU_OUT
for abi in soft hard; do
    fpu=()
    [[ $abi == hard ]] && fpu=(-mfpu=fpv4-sp-d16)
    elf=$BUILD/camo_m4_$abi.elf
    note "arm-none-eabi-g++ -mcpu=cortex-m4 -mthumb -Os -mfloat-abi=$abi ${fpu[*]} -> $elf"
    t0=$(now_ms)
    "${ARM[@]}" -mfloat-abi=$abi "${fpu[@]}" "$SRC/main.cpp" "$SRC/startup_mps2.cpp" "${LINK[@]}" -o "$elf" ||
        die "cross-compilation for Cortex-M4 ($abi float)"
    note "  built in $(fmt_s $(($(now_ms) - t0)))"
    arm-none-eabi-size "$elf" | sed 's/^/   /'
    SIZE[$abi]=$(arm-none-eabi-size "$elf" | awk 'NR == 2 { print $1 " text, " $2 " data, " $3 " bss" }')
    # bytes of code and constants in camo:: (the rest is newlib, libstdc++, soft-float, libm)
    CAMO_BYTES[$abi]=$(arm-none-eabi-nm -S -C -t d --size-sort "$elf" |
        awk '$3 ~ /^[TtWwRr]$/ && $0 ~ /camo::/ { s += $2 } END { print s + 0 }')
done

# ---------------------------------------------------------------------------------------------
# 3. QEMU
fail=0
for abi in soft hard; do
    elf=$BUILD/camo_m4_$abi.elf
    note "qemu-system-arm -M mps2-an386 (Cortex-M4, $abi float): $elf"
    t0=$(now_ms)
    out=$(timeout 900 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
        -semihosting-config enable=on,target=native -kernel "$elf" 2>&1) || { echo "$out"; die "run on QEMU ($abi)"; }
    echo "$out" | sed "s/^/   [m4-$abi] /"
    note "  ran in $(fmt_s $(($(now_ms) - t0)))"
    QEMU_OUT[$abi]=$out
    [[ $(field status "$out") == 0 ]] || { echo "test_baremetal: $abi: status is not 0"; fail=1; }
    if [[ $(field hash_image "$out") != "$host_hash" ]]; then
        echo "test_baremetal: $abi: hash $(field hash_image "$out") differs from the native $host_hash"
        fail=1
    fi
done

echo
echo "============================= bare-metal summary ============================="
printf '  %-34s %s\n' "native (g++) hash_image" "$host_hash"
printf '  %-34s %s\n' "Cortex-M4 soft-float hash_image" "$(field hash_image "${QEMU_OUT[soft]}")"
printf '  %-34s %s\n' "Cortex-M4 hard-float hash_image" "$(field hash_image "${QEMU_OUT[hard]}")"
printf '  %-34s %s (camo:: %s bytes)\n' "size, -Os soft-float" "${SIZE[soft]}" "${CAMO_BYTES[soft]}"
printf '  %-34s %s (camo:: %s bytes)\n' "size, -Os hard-float" "${SIZE[hard]}" "${CAMO_BYTES[hard]}"
printf '  %-34s %s bytes (native: %s)\n' "peak heap on the M4" "$(field heap_peak_bytes "${QEMU_OUT[soft]}")" \
    "$(field heap_peak_bytes "$host_out")"
[[ $fail -eq 0 ]] || die "bare-metal results differ from the native run"
echo "test_baremetal: ok"
