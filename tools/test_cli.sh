#!/usr/bin/env bash
# End-to-end checks of the camo CLI (exit codes, refusing to overwrite inputs, complete-or-nothing
# outputs, the answer key's format, the report's keys). Usage: tools/test_cli.sh PATH/TO/camo
set -euo pipefail
CAMO=${1:?usage: test_cli.sh PATH/TO/camo}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
ASSETS=$ROOT/examples/assets
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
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
PY
check "search local" 0 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --scale 0.6 --at 150,182 --output "$T/search.json"
py -c "import json,sys; r=json.load(open('$T/search.json')); q=r['placements'][0]; assert r['mode']=='local' and abs(q['x']-150)<=6.4 and abs(q['y']-182)<=6.4 and abs(q['angle'])<=10" \
    && pass=$((pass + 1)) || { fail=$((fail + 1)); echo "FAIL: local search stays within 1% of the diagonal and 10 degrees"; }
check "search: figure larger than background" 4 "$CAMO" search --background "$ASSETS/cat_face.png" --figure "$ASSETS/background.png" --mask "$ASSETS/background.png"
check "search needs one figure" 2 "$CAMO" search --background "$ASSETS/background.png"
check "bad --top" 2 "$CAMO" search --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --top 0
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
check "distractors out of range" 4 "$CAMO" generate --background "$ASSETS/background.png" --figure "$ASSETS/cat_face.png" --at 150,182 --scale 0.6 --distractors 1.5 --output "$T/o.png" --quiet
expect_in_err "distractor message" "distractor_ratio"
echo "cli: $pass passed, $fail failed"
[[ $fail == 0 ]]
