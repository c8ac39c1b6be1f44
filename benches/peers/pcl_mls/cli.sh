#!/usr/bin/env bash
# What users run: `pss project` (the command, not an example) against PCL's MovingLeastSquares
# program, on the 362K raw bunny scans (bun.conf) and on a real scan that is not the bunny
# (PCL's milk-carton depth capture), at ~50 neighbours, degree 2, on THREADS threads.
#
#   benches/peers/pcl_mls/cli.sh                 # 2 threads, 3 rounds
#   THREADS=1 ROUNDS=5 benches/peers/pcl_mls/cli.sh
#
# For each input: R is the radius holding ~50 neighbours (peer_data radius). PCL weighs by
# exp(-d²/R²) within R; pss's Gaussian neglects points beyond 2.63 h (where θ < 1e-3), so it
# runs with h = R / 2.628: the same neighbours within R. Two figures each, median of ROUNDS
# interleaved rounds:
#   - projection throughput: PCL's own timed call (kd-tree included) against the
#     "projected N of M points in T s" line of `pss project` (index and h apart);
#   - whole process: wall time of the program from start to exit (read, index, project,
#     orient or not, write), /usr/bin/time; and the peak resident memory.
# Installs libpcl-dev when missing (apt).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
# shellcheck source=lib.sh
. "$(dirname "$0")/lib.sh"
cd "$root"
threads="${THREADS:-2}"
rounds="${ROUNDS:-3}"
work="${WORK:-${CARGO_TARGET_DIR:-$root/target}/peers/pcl_cli}"
mkdir -p "$work"
pcl_modules="pcl_surface pcl_io pcl_search pcl_kdtree pcl_common"
if ! pkg-config --exists $pcl_modules 2>/dev/null; then
    echo "installing libpcl-dev (apt-get)" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends libpcl-dev cmake g++ pkg-config >/dev/null
fi
command -v /usr/bin/time >/dev/null || apt-get install -y -qq time >/dev/null
g++ -O2 -DNDEBUG -o "$work/pcl_mls" benches/peers/pcl_mls/pcl_mls.cpp $(pkg-config --cflags --libs $pcl_modules) 2>"$work/g++.log" \
    || { cat "$work/g++.log" >&2; exit 1; }
cargo build -q --release --bin pss
cargo build -q --release -p pss-mls --example peer_data
pss="${CARGO_TARGET_DIR:-$root/target}/release/pss"
peer="${CARGO_TARGET_DIR:-$root/target}/release/examples/peer_data"
echo "PCL $(pkg-config --modversion pcl_surface); $(nproc) CPUs; $(lscpu | grep 'Model name' | sed 's/  */ /g'); $threads threads"

"$pss" -q convert ../shared/data/bunny/scans/bun.conf -o "$work/scans.xyz"
"$pss" -q convert ../shared/data/points/milk.pcd -o "$work/milk.xyz"
# Runs a command with its wall seconds and peak kB written to $work/time as "SECONDS KB".
timed() { /usr/bin/time -f '%e %M' -o "$work/time" "$@"; }
for data in scans milk; do
    "$peer" points "$work/$data.xyz" "$work/$data.pcd"
    read -r radius _ < <("$peer" radius "$work/$data.xyz" 50)
    h=$(awk -v r="$radius" 'BEGIN { printf "%.10g", r / 2.628 }')
    points=$(wc -l < "$work/$data.xyz")
    echo
    echo "== $data ($points points): R = $radius (~50 neighbours), pss h = R/2.628; median of $rounds rounds"
    printf '%-24s %14s %14s %12s %10s %10s\n' method "project pts/s" "vs PCL" "process s" "vs PCL" "peak MB"
    rm -rf "$work/s"; mkdir -p "$work/s"
    for _ in $(seq "$rounds"); do
        timed "$work/pcl_mls" "$work/$data.pcd" "$work/pcl.ply" "$radius" "$radius" "$threads" simple 1 2>/dev/null \
            | rate >> "$work/s/pcl.rate"
        cat "$work/time" >> "$work/s/pcl.proc"
        for frame in fixed pca thesis; do
            timed "$pss" project "$work/$data.xyz" -o "$work/pss-$frame.ply" --h "$h" --domain $frame --threads "$threads" >/dev/null 2>"$work/err"
            sed -n 's/^projected \([0-9]*\) of [0-9]* points in \([0-9.]*\) s.*/\1 \2/p' "$work/err" \
                | awk '{printf "%d\n", $1/$2}' >> "$work/s/$frame.rate"
            cat "$work/time" >> "$work/s/$frame.proc"
            grep '^stages' "$work/err" > "$work/s/$frame.stages" || true
        done
    done
    base_rate=$(median < "$work/s/pcl.rate")
    base_proc=$(awk '{print $1}' "$work/s/pcl.proc" | median)
    for m in pcl fixed pca thesis; do
        r=$(median < "$work/s/$m.rate")
        p=$(awk '{print $1}' "$work/s/$m.proc" | median)
        mem=$(awk '{print $2}' "$work/s/$m.proc" | median)
        label="PCL SIMPLE"; [ $m != pcl ] && label="pss project --domain $m"
        awk -v l="$label" -v r="$r" -v br="$base_rate" -v p="$p" -v bp="$base_proc" -v m="$mem" \
            'BEGIN { printf "%-24s %14d %13.2fx %12.2f %9.2fx %10.0f\n", l, r, r / br, p, bp / p, m / 1024 }'
    done
    for frame in fixed pca thesis; do echo "  $frame: $(tail -1 "$work/s/$frame.stages")"; done
done
