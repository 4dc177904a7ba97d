#!/usr/bin/env bash
# Lists the functions in include/camo longer than a limit (default 120 lines, the structure
# rule) with their length, file and line; exits 1 if there is one. Needs Universal Ctags.
#   tools/function_lengths.sh [limit] [files...]
set -euo pipefail
cd "$(dirname "$0")/.."
limit=${1:-120}
shift || true
files=("$@")
if [ ${#files[@]} -eq 0 ]; then mapfile -t files < <(find include/camo -name '*.hpp' | sort); fi
if ! ctags --version 2>/dev/null | grep -q "Universal Ctags"; then
    echo "function_lengths.sh: needs Universal Ctags (apt-get install universal-ctags)" >&2
    exit 2
fi
long=$(ctags --languages=C++ --language-force=C++ --kinds-C++=f --fields=+ne --output-format=u-ctags -f - "${files[@]}" |
    awk -F'\t' -v lim="$limit" '!/^!/ {
        ln = 0; en = 0
        for (i = 4; i <= NF; i++) { if ($i ~ /^line:/) ln = substr($i, 6); if ($i ~ /^end:/) en = substr($i, 5) }
        if (en > 0 && en - ln + 1 > lim) printf "%5d  %s:%d  %s\n", en - ln + 1, $2, ln, $1
    }' | sort -rn)
if [ -n "$long" ]; then
    echo "functions over $limit lines:"
    echo "$long"
    exit 1
fi
echo "no function in ${#files[@]} header(s) is over $limit lines"
