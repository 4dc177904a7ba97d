#!/usr/bin/env bash
# End-to-end checks of the camo CLI (exit codes, refusing to overwrite inputs, complete-or-nothing
# outputs, the answer key's format, the report's keys). Usage: tools/test_cli.sh PATH/TO/camo
set -euo pipefail
CAMO=${1:?usage: test_cli.sh PATH/TO/camo}
[[ $CAMO == */* ]] && CAMO=$(cd "$(dirname "$CAMO")" && pwd)/$(basename "$CAMO")
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ASSETS=$ROOT/examples/assets
T=$(mktemp -d)
trap 'umount "$T/i13/tiny" 2>/dev/null || true; rm -rf "$T"' EXIT
pass=0
fail=0
check() {  # check NAME EXPECTED_EXIT CMD...
    local name=$1 want=$2
    shift 2
    local got=0
    "$@" >"$T/out.txt" 2>"$T/err.txt" || got=$?
    if [[ $got == "$want" ]]; then
        pass=$((pass + 1))
    else
        fail=$((fail + 1))
        echo "FAIL: $name: exit $got, expected $want"
        sed 's/^/    /' "$T/err.txt" | head -5
    fi
}
expect_in_err() {  # expect_in_err NAME TEXT
    if grep -q -- "$2" "$T/err.txt"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $1: stderr lacks '$2'"; sed 's/^/    /' "$T/err.txt" | head -5; fi
}
py() { /usr/bin/python3 "$@" 2>/dev/null || python3 "$@"; }

check "help" 0 "$CAMO" --help
check "no command" 2 "$CAMO"
check "unknown command" 2 "$CAMO" frobnicate
check "generate without --output" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182
check "bad --at" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150 --output "$T/o.png"
expect_in_err "bad --at message" "--at 150 is not allowed"
check "missing input" 3 "$CAMO" generate --background "$T/nope.png" --figure "$ASSETS/cat_face.png" --at 150,182 --output "$T/o.png"
expect_in_err "missing input names the file" "nope.png"
head -c 300 "$ASSETS/background.png" >"$T/truncated.png"
check "truncated PNG" 3 "$CAMO" generate --background "$T/truncated.png" --figure "$ASSETS/cat_face.png" --at 150,182 --output "$T/o.png"
expect_in_err "truncated PNG says so" "truncated or corrupt PNG: chunk IDAT"
printf 'BM this is not a bitmap' >"$T/garbage.bmp"
check "corrupt BMP" 3 "$CAMO" generate --background "$T/garbage.bmp" --figure "$ASSETS/cat_face.png" --at 150,182 --output "$T/o.png"
expect_in_err "stb's reason" "not a readable image"
cp "$ROOT/tests/fuzz/regressions/load/stb-jpeg-undefined-huffman-table" "$T/bad.jpg"
check "JPEG scan with an undefined Huffman table" 3 "$CAMO" generate --background "$T/bad.jpg" --figure "$ASSETS/cat_face.png" --at 150,182 --output "$T/o.png"
expect_in_err "the JPEG check names the table" "Huffman table no DHT defined"
# a legal PNG with an empty IDAT chunk (stb 2.27 alone would memcpy from NULL): loads
py - "$ASSETS/cat_face.png" "$T/empty_idat.png" <<'PY'
import struct, sys, zlib
b = open(sys.argv[1], 'rb').read()
i = b.index(b'IDAT') - 4
empty = struct.pack('>I', 0) + b'IDAT' + struct.pack('>I', zlib.crc32(b'IDAT') & 0xffffffff)
open(sys.argv[2], 'wb').write(b[:i] + empty + b[i:])
PY
check "PNG with an empty IDAT chunk" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$T/empty_idat.png" --at 150,182 --scale 0.6 --output "$T/o_idat.png" --quiet
cp "$ASSETS/background.png" "$T/bg.png"
before=$(md5sum <"$T/bg.png")
check "output equal to an input" 2 "$CAMO" generate --background "$T/bg.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --output "$T/bg.png" --quiet
expect_in_err "refusal says why" "refusing to overwrite an input"
[[ $(md5sum <"$T/bg.png") == "$before" ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: input changed"; }
# a figure on the sample's flat sky cannot hide: the CLI warns (and on the rock it does not)
check "figure in the sky" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 80,40 --scale 0.3 --output "$T/o_sky.png"
expect_in_err "sky warns it cannot hide" "sits where the background cannot hide it"
check "figure on the rock" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --output "$T/o_rock.png"
if grep -q "cannot hide" "$T/err.txt"; then fail=$((fail + 1)); echo "FAIL: the rock warned it cannot hide"; else pass=$((pass + 1)); fi
check "figure outside" 4 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 5000,182 --output "$T/o.png" --quiet
expect_in_err "outside message" "outside the"
[[ ! -e $T/o.png ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: a failed run left an output file"; }
check "unwritable output" 5 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --output "$T/no/dir/o.png" --quiet
[[ -z $(ls "$T" | grep '\.tmp') ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: temporary file left behind"; }

check "generate" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 \
    --difficulty hard --seed 3 --output "$T/out.png" --answer-key "$T/key.png" --answer-overlay "$T/overlay.png" --report "$T/report.json" --stages "$T/stages" --quiet
py - "$T" <<'PY' && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: output format"; }
import json, struct, sys, zlib, os
t = sys.argv[1]
def ihdr(p):
    b = open(p, 'rb').read(33)
    assert b[:8] == b'\x89PNG\r\n\x1a\n', p
    w, h, depth, ctype = struct.unpack('>IIBB', b[16:26])
    return w, h, depth, ctype
w, h, d, c = ihdr(os.path.join(t, 'out.png'))
kw, kh, kd, kc = ihdr(os.path.join(t, 'key.png'))
assert (kw, kh) == (w, h) == (512, 375), (w, h, kw, kh)
assert kd == 8 and kc == 0, 'answer key must be 8-bit grey'
r = json.load(open(os.path.join(t, 'report.json')))
assert r['timings_ms']['total'] > 0
assert len(r['figures']) == 1 and len(r['figures'][0]['bbox']) == 4
assert r['figures'][0]['difficulty'] == 'hard'
assert len(os.listdir(os.path.join(t, 'stages'))) >= 8
PY
check "same seed, same image" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 \
    --difficulty hard --seed 3 --output "$T/out2.png" --quiet
cmp -s "$T/out.png" "$T/out2.png" && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: not deterministic"; }
check "demo" 0 "$CAMO" demo --output-dir "$T/demo" --quiet
for f in camouflage.png answer_key.png answer_overlay.png report.json; do
    [[ -s $T/demo/$f ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: demo did not write $f"; }
done

# placement search, --refine, --method, --warp, --critical
check "search global" 0 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --scale 0.5 --top 3 --quiet
py - "$T/out.txt" <<'PY' && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: search JSON"; }
import json, sys
r = json.load(open(sys.argv[1]))
p = r['placements']
assert r['mode'] == 'global' and 1 <= len(p) <= 3, r
assert all(p[i]['energy'] <= p[i + 1]['energy'] for i in range(len(p) - 1))
assert all(0 < q['x'] < 512 and 0 < q['y'] < 375 and q['scale'] == 0.5 for q in p)
assert all(0 <= q['hideability'] <= 1 for q in p), p  # how well each place hides the figure
PY
check "search local" 0 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --scale 0.6 --at 150,182 --output "$T/search.json"
py -c "import json,sys; r=json.load(open('$T/search.json')); q=r['placements'][0]; assert r['mode']=='local' and 0 <= q['hideability'] <= 1 and abs(q['x']-150)<=6.4 and abs(q['y']-182)<=6.4 and abs(q['angle'])<=10" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: local search stays within 1% of the diagonal and 10 degrees"; }
check "search: figure larger than background" 4 "$CAMO" search --background "$ASSETS/cat_face.png" --figure "$ASSETS/background.png" --mask "$ASSETS/background.png"
check "search needs one figure" 2 "$CAMO" search --background "$ASSETS/background.png"
check "bad --top" 2 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --top 0
# difficulty as a findability band: the summary line, --target, --clue, --open-loop
check "generate easy prints its findability" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" \
    --at 150,182 --scale 0.6 --difficulty easy --output "$T/f_easy.png" --report "$T/f_easy.json"
expect_in_err "the findability line" "cat_face.png: findability 0\.[6-9]"
expect_in_err "the texture line" "cat_face.png: texture [0-9.]* of the background's own there (its layout alone [0-9.]*, the fill [0-9.]* beyond it"
expect_in_err "the band and whether it was reached" "easy band \[0.60, 1.00\] at rank 1 reached"
check "generate --target 0.5" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" \
    --at 150,182 --scale 0.6 --target 0.5 --output "$T/f_target.png" --report "$T/f_target.json" --quiet
py - "$T/f_easy.json" "$T/f_target.json" <<'PY' && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: findability in the report"; }
import json, sys
e = json.load(open(sys.argv[1]))['figures'][0]
t = json.load(open(sys.argv[2]))['figures'][0]
assert e['difficulty_loop']['closed'] and e['difficulty_loop']['reached'], e
assert e['findability']['normalised'] >= 0.6 and e['findability']['rank'] == 1, e
# at easy the clue at half the findability cell (Options::sharp_easy_clue), at the target the cell
assert e['difficulty_loop']['clue_sigma'] == 0.5 * e['findability']['cell'], (e['difficulty_loop'], e['findability'])
assert t['difficulty_loop']['clue_sigma'] == t['findability']['cell'], t['difficulty_loop']
assert abs(t['findability']['normalised'] - 0.5) <= 0.05 + 1e-9, t
# the texture the layout alone costs, and the fill's part beyond it
lt, ft, tr = e['layout_texture_ratio'], e['fill_texture_ratio'], e['quality']['texture_ratio']
assert lt > 0.5 and abs(ft - tr / max(1.0, lt)) <= 1e-6 * tr, (lt, ft, tr)
PY
check "generate --open-loop" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" \
    --at 150,182 --scale 0.6 --open-loop --output "$T/f_open.png" --report "$T/f_open.json" --quiet
py -c "import json; f=json.load(open('$T/f_open.json'))['figures'][0]; assert not f['difficulty_loop']['closed'] and 'findability' in f" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: --open-loop is reported as the open loop, still scored"; }
check "generate --clue 8" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" \
    --at 150,182 --scale 0.6 --clue 8 --output "$T/f_clue.png" --report "$T/f_clue.json" --quiet
py -c "import json; f=json.load(open('$T/f_clue.json'))['figures'][0]; assert f['difficulty_loop']['clue_after'] == 8" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: --clue is applied as given"; }
for bad in "--target nan" "--target 3" "--clue -1" "--clue 1e9"; do
    check "bad ${bad%% *} ${bad#* }" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 \
        $bad --output "$T/f_bad.png" --quiet
    expect_in_err "the message names ${bad%% *}" "${bad%% *}"
done
[[ ! -e $T/f_bad.png ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: no output from the refused findability flags"; }
check "generate --refine" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --refine --output "$T/refined.png" --report "$T/refined.json"
expect_in_err "refine prints the move" "refined"
for m in alpha poisson texture-transfer poisson-texture; do
    check "method $m" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --method $m --output "$T/m_$m.png" --report "$T/m_$m.json" --quiet
    py -c "import json; r=json.load(open('$T/m_$m.json')); q=r['figures'][0]['quality']; assert 0 < q['immersion'] <= 1 and q['outline'] > 0" \
        && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: method $m report has no quality"; }
done
check "bad --method" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --method blur --output "$T/o.png"
check "generate --warp" 0 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,140 --scale 0.6 --warp --output "$T/warp.png" --report "$T/warp.json" --stages "$T/warp_stages" --quiet
py -c "import json; f=json.load(open('$T/warp.json'))['figures'][0]['background_warp']; assert f['warped'] and f['crossing_after'] < f['crossing_before'], f" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: --warp lowers the crossing share"; }
[[ -s $T/warp_stages/00_background_warped.png ]] && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: warp stage image"; }
check "critical of the wrong size" 4 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --critical "$ASSETS/background.png" --output "$T/o.png" --quiet
expect_in_err "critical message" "critical mask"
check "distractors out of range" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --distractors 1.5 --output "$T/o.png" --quiet
expect_in_err "distractor message names the flag" "--distractors 1.5 is not allowed"
# ---- issue 13: nothing lost, nothing overwritten ----
G=(generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --quiet)
ok_if() {  # ok_if NAME CONDITION...: one check from a shell condition
    local name=$1
    shift
    if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL: $name"; fi
}
no_temp() { [[ -z $(find "$1" -maxdepth 2 -name '.camo-*' 2>/dev/null) && -z $(find "$1" -maxdepth 2 -name '*.tmp[0-9]*' 2>/dev/null) ]]; }
is_png() { [[ $(head -c 8 "$1" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; }
skip() { echo "skip: $1"; }
not_in_err() { ! grep -q -- "$1" "$T/err.txt"; }  # the last check's stderr lacks TEXT
ROOTUSER=0
[[ $(id -u) == 0 ]] && ROOTUSER=1

# outputs into device nodes and links are written straight into them, the node is never replaced.
# As root, private nodes made with mknod stand in for /dev/null and /dev/full: a CLI that replaces
# the node must not break the machine's /dev/null (an old build did). Without root /dev is safe.
D=$T/i13
mkdir -p "$D"
cd "$D"  # a CLI that takes '-' or '--quiet' for a file name leaves it here, not in the caller's directory
NULLDEV=/dev/null
FULLDEV=/dev/full
if [[ $ROOTUSER == 1 ]]; then
    if mknod -m 666 "$D/null" c 1 3 2>/dev/null && mknod -m 666 "$D/full" c 1 7 2>/dev/null; then
        NULLDEV=$D/null
        FULLDEV=$D/full
    else
        NULLDEV=
        skip "device outputs (root, but mknod failed: not writing into the real /dev nodes)"
    fi
fi
if [[ -n $NULLDEV ]]; then
    check "--output into a null device" 0 "$CAMO" "${G[@]}" --output "$NULLDEV" --report "$NULLDEV"
    ok_if "the null device is still a character device" test -c "$NULLDEV"
    check "--output into a full device: ENOSPC is an output error" 5 "$CAMO" "${G[@]}" --output "$FULLDEV"
    expect_in_err "full device message" "No space left on device"
    ok_if "the full device is still a character device" test -c "$FULLDEV"
fi
ln -s /proc/self/fd/1 "$D/stdout_link.png"
"$CAMO" "${G[@]}" --output "$D/stdout_link.png" | cat >"$D/piped.png" && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: output through a link to stdout (a pipe)"; }
ok_if "the link to stdout is still a link" test -L "$D/stdout_link.png"
ok_if "the PNG came through the pipe" is_png "$D/piped.png"
check "--output - writes the PNG to stdout" 0 "$CAMO" "${G[@]}" --output - --answer-key "$D/key_dash.png"
ok_if "stdout holds the PNG" is_png "$T/out.txt"
check "two outputs on stdout" 2 "$CAMO" "${G[@]}" --output - --answer-key -
mkfifo "$D/fifo.png"
(timeout 60 cat "$D/fifo.png" >"$D/from_fifo.png" &)
check "--output FIFO is written into" 0 timeout 60 "$CAMO" "${G[@]}" --output "$D/fifo.png"
sleep 0.2
ok_if "the FIFO is still a FIFO" test -p "$D/fifo.png"
ok_if "the PNG came through the FIFO" is_png "$D/from_fifo.png"
check "--output FIFO without a reader is refused, not blocking" 5 timeout 60 "$CAMO" "${G[@]}" --output "$D/fifo.png"
expect_in_err "no reader message" "no reader"
check "--output a directory" 5 "$CAMO" "${G[@]}" --output "$D"
expect_in_err "directory output message" "is a directory"
ln -s "$D/missing/x.png" "$D/dangling.png"
check "--output a dangling link" 5 "$CAMO" "${G[@]}" --output "$D/dangling.png"
cp "$ASSETS/cat.png" "$D/real.png"
ln -s real.png "$D/link.png"
check "--output a link to a regular file" 0 "$CAMO" "${G[@]}" --output "$D/link.png"
ok_if "the link is kept" test -L "$D/link.png"
ok_if "the file it points to is replaced" cmp -s "$D/real.png" "$D/piped.png"
chmod 640 "$D/real.png"
check "replacing a file keeps its mode" 0 "$CAMO" "${G[@]}" --output "$D/real.png"
ok_if "mode 640 kept" test "$(stat -c %a "$D/real.png")" = 640
(umask 027 && "$CAMO" "${G[@]}" --output "$D/umask.png") && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: umask run"; }
ok_if "a new file has 0666 minus the umask" test "$(stat -c %a "$D/umask.png")" = 640

# full disk and file size limit: exit 5, nothing left behind
(ulimit -f 16 && exec "$CAMO" "${G[@]}" --output "$D/big.png" --answer-key "$D/big_key.png") 2>"$T/err.txt" && got=0 || got=$?
ok_if "ulimit -f: exit 5 (got $got)" test "$got" = 5
expect_in_err "ulimit -f message" "File too large"
ok_if "ulimit -f: no output left" test ! -e "$D/big.png" -a ! -e "$D/big_key.png"
ok_if "ulimit -f: no temporary file left" no_temp "$D"
if [[ $ROOTUSER == 1 ]] && mkdir -p "$D/tiny" && mount -t tmpfs -o size=64k tmpfs "$D/tiny" 2>/dev/null; then
    check "a full 64 KB tmpfs: exit 5" 5 "$CAMO" "${G[@]}" --output "$D/tiny/out.png"
    expect_in_err "full disk message" "No space left on device"
    ok_if "full disk: nothing left behind" test -z "$(ls -A "$D/tiny")"
    umount "$D/tiny"
else
    skip "full tmpfs (needs root and mount)"
fi

# the temporary file: random, exclusive, never through a link (the old name was OUT.tmpPID)
echo "victim" >"$D/victim.txt"
bash -c 'ln -s "$1/victim.txt" "$1/hijack.png.tmp$$"; exec "$0" "${@:2}"' "$CAMO" "$D" "${G[@]}" --output "$D/hijack.png" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: run with a planted temporary link"; }
ok_if "a planted link at the old temporary name changes nothing" test "$(cat "$D/victim.txt")" = victim
ok_if "the output is there" is_png "$D/hijack.png"
rm -f "$D"/hijack.png.tmp*
long=$(printf 'a%.0s' {1..250}).png
check "a 254-character output name" 0 "$CAMO" "${G[@]}" --output "$D/$long"
ok_if "the long name was written" is_png "$D/$long"
ok_if "no temporary file after the runs" no_temp "$D"

# outputs distinct from each other and from every input, all checked before any work
check "--output X --answer-key X" 2 "$CAMO" "${G[@]}" --output "$D/same.png" --answer-key "$D/same.png"
expect_in_err "same-file message names both flags" "--answer-key"
check "--output X --report ./X" 2 "$CAMO" "${G[@]}" --output "$D/same.png" --report "$D/./same.png"
ok_if "no output for outputs naming one file" test ! -e "$D/same.png"
cp "$ASSETS/cat_face.png" "$D/face.png"
check "--answer-key onto the figure" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$D/face.png" --at 150,182 --scale 0.6 --output "$D/o1.png" --answer-key "$D/../i13/face.png" --quiet
ok_if "the figure is unchanged" cmp -s "$D/face.png" "$ASSETS/cat_face.png"
mkdir -p "$D/S"
cp "$ASSETS/cat_face.png" "$D/S/05_scaffold.png"
check "--stages holding an input stage image name" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$D/S/05_scaffold.png" --at 150,182 --scale 0.6 --output "$D/o2.png" --stages "$D/S" --quiet
expect_in_err "stages message" "holds the input"
ok_if "the input in the stage directory is unchanged" cmp -s "$D/S/05_scaffold.png" "$ASSETS/cat_face.png"
ok_if "refused before any work: no output" test ! -e "$D/o2.png"
check "--answer-key in a missing directory" 5 "$CAMO" "${G[@]}" --output "$D/o3.png" --answer-key "$D/nodir/key.png"
ok_if "no output left: checked before the work" test ! -e "$D/o3.png"
check "--stages naming a file" 5 "$CAMO" "${G[@]}" --output "$D/o4.png" --stages "$D/victim.txt"
expect_in_err "stages file message" "not a directory"
ok_if "no output left (stages a file)" test ! -e "$D/o4.png"
check "--stages with a missing parent" 5 "$CAMO" "${G[@]}" --output "$D/o5.png" --stages "$D/missing/S"
ok_if "no output left (stages parent)" test ! -e "$D/o5.png" -a ! -e "$D/missing"
check "--report in a missing directory" 5 "$CAMO" "${G[@]}" --output "$D/o6.png" --report "$D/nodir/r.json"
ok_if "no output left (report)" test ! -e "$D/o6.png"
if [[ $ROOTUSER == 0 ]]; then
    mkdir -p "$D/ro" && chmod 555 "$D/ro"
    check "an unwritable directory" 5 "$CAMO" "${G[@]}" --output "$D/ro/o.png"
    expect_in_err "unwritable directory message" "Permission denied"
else
    skip "unwritable directory (root writes anywhere)"
fi

# signals during the write remove the temporary files (test hook: raise the signal right after
# the first temporary file is written), and exit 128 + the signal
for sig in 2:130 15:143 25:153; do
    check "signal ${sig%%:*} during the write" "${sig##*:}" env CAMO_CLI_TEST_RAISE="${sig%%:*}" "$CAMO" "${G[@]}" --output "$D/sig.png" --answer-key "$D/sig_key.png" --stages "$D/sig_stages"
    ok_if "signal ${sig%%:*}: no temporary file, no output, no stage directory" test ! -e "$D/sig.png" -a ! -e "$D/sig_key.png" -a ! -e "$D/sig_stages"
    ok_if "signal ${sig%%:*}: no temporary file" no_temp "$D"
done
"$CAMO" "${G[@]}" --output "$D/sigrun.png" --stages "$D/sigrun_stages" &
pid=$!
sleep 0.3
kill -TERM $pid 2>/dev/null || true
wait $pid && got=0 || got=$?
ok_if "SIGTERM during the run: 143 or a finished run (got $got)" test "$got" = 143 -o "$got" = 0
ok_if "SIGTERM during the run: no temporary file" no_temp "$D"

check "search --output onto its figure" 2 "$CAMO" search --background "$ASSETS/background.png" --figure "$D/face.png" --scale 0.5 --top 1 --quiet --output "$D/face.png"
ok_if "search left the figure unchanged" cmp -s "$D/face.png" "$ASSETS/cat_face.png"
check "search --output -" 0 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --scale 0.5 --top 1 --quiet --output -
ok_if "search JSON on stdout" grep -q '"placements"' "$T/out.txt"

# stdout write errors
check "search > /dev/full" 5 sh -c '"$0" search --background "$1/background.png" --figure "$1/cat_face.png" --scale 0.5 --top 1 --quiet >/dev/full' "$CAMO" "$ASSETS"
check "--help > /dev/full" 5 sh -c '"$0" --help >/dev/full' "$CAMO"

# strict numbers: exit 2 naming the flag
for bad in "--lambda nan" "--lambda inf" "--lambda 2" "--distractors nan" "--distractors 5" "--angle inf" "--angle 1e999" \
    "--scale 0" "--scale -1" "--scale 1e9" "--scale 1x" "--scale 0x10" "--seed 1180591620717411303424" "--seed -5" "--seed 1.5" \
    "--seed 18446744073709551616"; do
    flag=${bad%% *}
    value=${bad#* }
    check "$bad" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 "$flag" "$value" --output "$D/num.png" --quiet
    expect_in_err "$bad names the flag" "$flag"
done
check "--scale ' 1' (leading space)" 2 "$CAMO" "${G[@]}" --scale " 1" --output "$D/num.png"
check "--seed ' -5'" 2 "$CAMO" "${G[@]}" --seed " -5" --output "$D/num.png"
check "--seed ' 5'" 2 "$CAMO" "${G[@]}" --seed " 5" --output "$D/num.png"
check "--at nan,nan" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at nan,nan --output "$D/num.png" --quiet
check "--at 1e999,5" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 1e999,5 --output "$D/num.png" --quiet
check "--top 5x" 2 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --top 5x
ok_if "no output from the bad numbers" test ! -e "$D/num.png"
check "--seed 2^64-1" 0 "$CAMO" "${G[@]}" --seed 18446744073709551615 --output "$D/seed.png" --report "$D/seed.json"
ok_if "the report holds the seed exactly" grep -q '"seed": 18446744073709551615,' "$D/seed.json"
check "--seed 2^53+1" 0 "$CAMO" "${G[@]}" --seed 9007199254740993 --output "$D/seed.png" --report "$D/seed.json"
ok_if "the report holds 2^53+1 exactly" grep -q '"seed": 9007199254740993,' "$D/seed.json"
# the library's names in its messages come back under the CLI's (cli_names in camo_cli.cpp). The
# flag rewrites (distractor_ratio, angle_deg, scale, lambda, findability_target, clue) cannot be
# reached: the CLI checks each of those flags against the library's own range before the library
# sees it (the loop above). Nor can "(Limits::max_memory_bytes)": the CLI refuses the same
# estimate from the image headers first. These two can:
py - "$D/limit.png" <<'PY'
import struct, sys, zlib
w = h = 8193  # 8193^2 > 2^26, the default Limits::max_pixels (refused from the header, never decoded)
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
open(sys.argv[1], 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 0, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(b'\0' * 64)) + chunk(b'IEND', b''))
PY
check "a background above the pixel limit" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/limit.png}" --output "$D/lim.png"
expect_in_err "pixel limit message: the CLI's name" "(the pixel limit)"
ok_if "pixel limit message: not the library's name" not_in_err "Limits::max_pixels"
py - "$D/tiny_bg.png" "$D/tiny_fig.png" <<'PY'
import struct, sys, zlib
def png(path, w, h, ctype, px):
    def chunk(t, d):
        return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
    raw = b''.join(b'\0' + px * w for _ in range(h))
    open(path, 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, ctype, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
png(sys.argv[1], 6, 6, 2, bytes([120, 100, 80]))      # RGB, smaller than the 7x7 patch
png(sys.argv[2], 2, 2, 6, bytes([30, 30, 30, 255]))   # RGBA, opaque
PY
check "a background smaller than the patch" 4 "$CAMO" generate --background "$D/tiny_bg.png" --figure "$D/tiny_fig.png" --at 3,3 --output "$D/tiny.png" --quiet
expect_in_err "patch size message: the CLI's name" "the patch size = 7 is larger than the 6x6 background"
ok_if "patch size message: not the library's name" not_in_err "synthesis.patch_size"
ok_if "no output from the refused runs" test ! -e "$D/lim.png" -a ! -e "$D/tiny.png"
check "--output --quiet: a flag is not a value" 2 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --output --quiet
expect_in_err "swallow message" "not the option --quiet"
ok_if "no file named --quiet" test ! -e ./--quiet -a ! -e "$D/--quiet"

# inputs: non-regular files refused at once, reasons given, heavy inputs refused from the header
mkfifo "$D/in.fifo"
check "a FIFO as --background (no writer): refused, not blocking" 3 timeout 20 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/in.fifo}" --output "$D/in.png"
expect_in_err "FIFO input message" "FIFO"
check "/dev/zero as --background" 3 timeout 20 "$CAMO" "${G[@]/$ASSETS\/background.png//dev/zero}" --output "$D/in.png"
expect_in_err "device input message" "character device"
check "a directory as --figure" 3 "$CAMO" generate --background "$ASSETS/background.png" --figure "$D" --at 150,182 --output "$D/in.png" --quiet
expect_in_err "directory input message" "is a directory"
check "a missing input says why" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/nope.png}" --output "$D/in.png"
expect_in_err "missing input reason" "No such file or directory"
ln -s loop "$D/loop"
check "a symlink loop as input says why" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/loop}" --output "$D/in.png"
expect_in_err "loop reason" "Too many levels of symbolic links"
if [[ $ROOTUSER == 0 ]]; then
    cp "$ASSETS/background.png" "$D/noread.png" && chmod 000 "$D/noread.png"
    check "an unreadable input says why" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/noread.png}" --output "$D/in.png"
    expect_in_err "permission reason" "Permission denied"
else
    skip "unreadable input (root reads anything)"
fi
py - "$D/huge.png" <<'PY'
import struct, sys, zlib
w = h = 8000
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
raw = zlib.compress(b'\0' * ((w + 1) * h), 1)
open(sys.argv[1], 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 0, 0, 0, 0)) + chunk(b'IDAT', raw) + chunk(b'IEND', b''))
PY
start=$(date +%s%N)
check "an 8000x8000 background: refused from its header" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/huge.png}" --output "$D/in.png"
ms=$(( ($(date +%s%N) - start) / 1000000 ))
expect_in_err "header estimate message" "before decoding"
ok_if "refused in under 2 s (took $ms ms)" test "$ms" -lt 2000
py - "$D/scans.jpg" "$D/cut.jpg" <<'PY'
import struct, sys
def seg(m, d):
    return b'\xff' + bytes([m]) + struct.pack('>H', len(d) + 2) + d
head = b'\xff\xd8' + seg(0xDB, b'\x00' + b'\x01' * 64) + seg(0xC2, struct.pack('>BHHB', 8, 8, 8, 1) + b'\x01\x11\x00')
head += seg(0xC4, b'\x00' + b'\x01' + b'\x00' * 15 + b'\x00') + seg(0xC4, b'\x10' + b'\x01' + b'\x00' * 15 + b'\x00')
scan = seg(0xDA, b'\x01\x01\x00\x00\x00\x00') + b'\x00'
open(sys.argv[1], 'wb').write(head + scan * 300 + b'\xff\xd9')
open(sys.argv[2], 'wb').write(head.replace(b'\xff\xc2', b'\xff\xc0') + seg(0xDA, b'\x01\x01\x00\x00\x3f\x00') + b'\x12\x34')
PY
check "a progressive JPEG with 300 scans" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/scans.jpg}" --output "$D/in.png"
expect_in_err "scan bound message" "more than 256 scans"
check "a truncated JPEG" 3 "$CAMO" "${G[@]/$ASSETS\/background.png/$D/cut.jpg}" --output "$D/in.png"
expect_in_err "truncated JPEG says so" "truncated JPEG"
py - "$ASSETS/cat_face.png" "$D/alpha127.png" <<'PY'
import struct, sys, zlib
w = h = 16
def chunk(t, d):
    return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
raw = b''.join(b'\0' + bytes([90, 90, 90, 127]) * w for _ in range(h))
open(sys.argv[2], 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 6, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
PY
check "a figure with alpha 127" 3 "$CAMO" generate --background "$ASSETS/background.png" --figure "$D/alpha127.png" --at 150,182 --output "$D/in.png" --quiet
expect_in_err "alpha threshold message" "128"
ok_if "no output from the refused inputs" test ! -e "$D/in.png"
ok_if "no temporary file at the end" no_temp "$T"
echo "cli: $pass passed, $fail failed"
[[ $fail == 0 ]]
