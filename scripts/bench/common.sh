# Sourced by the side-by-side benchmark scripts: run from the repository's
# root, find the binaries and the Python with torch, a temporary folder
# removed on exit, and readers of `/usr/bin/time -v` output.
#   MVRL_BIN (default build/bin), PYTHON (default /usr/bin/python3: Debian's,
#   with python3-torch and python3-numpy; pyenv's python3 has neither).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
BIN=${MVRL_BIN:-build/bin}
PY=${PYTHON:-/usr/bin/python3}

# need_bin NAME...: each is built, or the script stops saying so.
need_bin() {
  local b
  for b in "$@"; do
    [[ -x $BIN/$b ]] || { echo "no $BIN/$b: build mvrl first" >&2; exit 1; }
  done
}

# need_python MODULE...: $PY imports them, or the script stops saying which package to install.
need_python() {
  local m
  for m in "$@"; do
    "$PY" -c "import $m" 2>/dev/null || { echo "$PY lacks $m (apt install python3-$m)" >&2; exit 1; }
  done
}

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

# wall FILE / rss FILE: the wall-clock seconds and peak RSS (MiB) that /usr/bin/time -v wrote to FILE.
wall() { awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(k=1;k<=n;k++) s=s*60+a[k]; print s}' "$1"; }
rss() { awk -F': ' '/Maximum resident/ {printf "%.0f", $2/1024}' "$1"; }
# median FILE: the median of the numbers in FILE, one per line.
median() { sort -g "$1" | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
