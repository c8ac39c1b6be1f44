#!/usr/bin/env bash
# Streaming `pss project` through tiles against the in-memory run (issue 17):
#   1. a 4M-point noisy sphere in memory (by default through the tiles of a streamed run;
#      with --whole in one piece) and streamed within 2 GiB and 300 MiB: wall time, peak
#      memory, and the outputs compared against the whole set's (positions and unoriented
#      normals bit for bit, the share of orientations that agree);
#   2. a 40M-point sphere streamed within 2 GiB: wall time, peak memory, throughput
#      against the in-memory throughput of run 1.
# Usage: benches/tiles/run.sh WORKDIR [DOMAIN]   (DOMAIN: fixed (default), pca or thesis)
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

# sphere4m: the 4M-point set of BENCHMARKS' whole-program figures (noise about the spacing);
# sphere4m-q and sphere40m: noise a quarter of the spacing, where the orientation of the
# normals is well posed (on sphere4m the in-memory run itself orients 2% of them inward).
[ -s "$work/sphere4m.ply" ] || "$gen" sphere "$work/sphere4m.ply" 4000000 0.002 1
[ -s "$work/sphere4m-q.ply" ] || "$gen" sphere "$work/sphere4m-q.ply" 4000000 0.0005 1
[ -s "$work/sphere40m.ply" ] || "$gen" sphere "$work/sphere40m.ply" 40000000 0.00016 1

timed() { # LABEL ARGS...: runs pss, prints wall seconds and peak MB, keeps stderr
  local label=$1; shift
  /usr/bin/time -f '%e %M' -o "$work/time.txt" "$pss" "$@" 2>"$work/$label.err"
  read -r wall kb <"$work/time.txt"
  echo "$label: wall ${wall} s, peak $((kb / 1024)) MB; $(grep -h '^stages' "$work/$label.err")"
  grep -h '^streaming' "$work/$label.err" || true
  echo "$wall" >"$work/$label.wall"
}
run() { # LABEL INPUT MEMORY [ARGS...]
  local label=$1 input=$2 memory=$3; shift 3
  timed "$label" project "$work/$input.ply" -o "$work/$label.ply" --domain "$frame" --threads 2 --memory "$memory" "$@"
}

echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo); domain $frame, two threads"
# The in-memory reference before and after the 40M run, so that a change in the machine's
# load shows.
run mem4m sphere4m 1T
run whole4m sphere4m 1T --whole
python3 "$here/compare.py" "$work/whole4m.ply" "$work/mem4m.ply"
run tiles4m sphere4m 2G
cmp -s "$work/mem4m.ply" "$work/tiles4m.ply" && echo "tiles4m: the same bytes as mem4m"
run tiles4m-16 sphere4m 300M
python3 "$here/compare.py" "$work/whole4m.ply" "$work/tiles4m-16.ply"
run wholeq sphere4m-q 1T --whole
run tiles4mq-16 sphere4m-q 300M
python3 "$here/compare.py" "$work/wholeq.ply" "$work/tiles4mq-16.ply"
run tiles40m sphere40m 2G
run mem4m-after sphere4m 1T
python3 - "$work" <<'EOF2'
import sys
w = sys.argv[1]
t = lambda n: float(open(f"{w}/{n}.wall").read())
mem = 4e6 / ((t("mem4m") + t("mem4m-after")) / 2)
big = 40e6 / t("tiles40m")
print(f"throughput: in memory 4M {mem:,.0f} pts/s (mean of the runs before and after), "
      f"streamed 40M {big:,.0f} pts/s: {big / mem:.2f}x")
EOF2
