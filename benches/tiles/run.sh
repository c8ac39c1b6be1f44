#!/usr/bin/env bash
# Streaming `pss project` through tiles against the in-memory run (issue 17):
#   1. a 4M-point noisy sphere, in memory and streamed within 2 GiB: wall time, peak
#      memory, and the outputs compared (positions and unoriented normals bit for bit,
#      the share of orientations that agree);
#   2. a 40M-point sphere streamed within 2 GiB: wall time, peak memory, throughput
#      against the in-memory throughput of run 1.
# Usage: benches/tiles/run.sh WORKDIR [FRAME]   (FRAME: fixed (default), pca or full)
# Needs about 3 GB of disk in WORKDIR (the 40M input, its output and the tiles' spill).
set -euo pipefail
work=${1:?usage: run.sh WORKDIR [FRAME]}
frame=${2:-fixed}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
mkdir -p "$work"
cd "$root"
cargo build --release --bin pss
cargo build --release -p pss-mls --example peer_data >/dev/null
pss=$root/target/release/pss
gen=$root/target/release/examples/peer_data

[ -s "$work/sphere4m.ply" ] || "$gen" sphere "$work/sphere4m.ply" 4000000 0.002 1
[ -s "$work/sphere40m.ply" ] || "$gen" sphere "$work/sphere40m.ply" 40000000 0.0002 1

timed() { # LABEL ARGS...: runs pss, prints wall seconds and peak MB, keeps stderr
  local label=$1; shift
  /usr/bin/time -f '%e %M' -o "$work/time.txt" "$pss" "$@" 2>"$work/$label.err"
  read -r wall kb <"$work/time.txt"
  echo "$label: wall ${wall} s, peak $((kb / 1024)) MB; $(grep -h '^stages' "$work/$label.err")"
  echo "$wall" >"$work/$label.wall"
}

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo); frame $frame, two threads"
timed mem4m project "$work/sphere4m.ply" -o "$work/mem4m.ply" --frame "$frame" --threads 2 --memory 1T
timed tiles4m project "$work/sphere4m.ply" -o "$work/tiles4m.ply" --frame "$frame" --threads 2 --memory 2G
grep -h '^streaming' "$work/tiles4m.err"
python3 "$here/compare.py" "$work/mem4m.ply" "$work/tiles4m.ply"
timed tiles40m project "$work/sphere40m.ply" -o "$work/tiles40m.ply" --frame "$frame" --threads 2 --memory 2G
grep -h '^streaming' "$work/tiles40m.err"
python3 - "$work" <<'EOF'
import sys
w = sys.argv[1]
t = lambda n: float(open(f"{w}/{n}.wall").read())
mem, big = 4e6 / t("mem4m"), 40e6 / t("tiles40m")
print(f"throughput: in memory 4M {mem:,.0f} pts/s, streamed 40M {big:,.0f} pts/s: {big / mem:.2f}x")
EOF
