#!/usr/bin/env bash
# Accuracy against radius on run.sh's noisy sphere: PCL's MovingLeastSquares (SIMPLE) at the
# radius R holding ~50 neighbours, and the pss-mls thesis solver at c·R for a few c ≥ 1, both
# with the weight e^{−d²/ρ²} within their radius ρ (PCL 1.13's fixed rule; run.sh explains
# why pss takes the same), degree 2. Prints each one's mean |‖p‖−1| and the median points/s
# of ROUNDS interleaved rounds (each sample the best of REPEAT) at each thread count, so that
# the radius at which pss matches PCL's accuracy, and its throughput there, can be read off.
#
#   benches/peers/pcl_mls/run.sh          # first: builds the peer and the sphere
#   benches/peers/pcl_mls/equal_accuracy.sh
#   SCALES="1.00 1.02" THREADS="1 2" ROUNDS=5 REPEAT=5 benches/peers/pcl_mls/equal_accuracy.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
# shellcheck source=lib.sh
. "$(dirname "$0")/lib.sh"
work="${WORK:-${CARGO_TARGET_DIR:-$root/target}/peers/pcl_mls}"
bin="${CARGO_TARGET_DIR:-$root/target}/release/examples"
scales="${SCALES:-1.00 1.01 1.02 1.03}"
threads="${THREADS:-1 2}"
rounds="${ROUNDS:-5}"
repeat="${REPEAT:-5}"
for f in "$work/pcl_mls" "$work/sphere.ply" "$work/sphere.pcd" "$bin/mls_project" "$bin/peer_data"; do
    [ -e "$f" ] || { echo "missing $f: run benches/peers/pcl_mls/run.sh first" >&2; exit 1; }
done
error() { "$bin/peer_data" error "$1" | sed 's/.*= \([^,]*\),.*/\1/'; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
read -r radius _ < <("$bin/peer_data" radius "$work/sphere.ply" 50)
rho() { awk -v r="$radius" -v c="$1" 'BEGIN {printf "%.17g", r * c}'; }
for _ in $(seq "$rounds"); do
    for t in $threads; do
        "$work/pcl_mls" "$work/sphere.pcd" "$out/pcl.ply" "$radius" "$radius" "$t" simple "$repeat" 2>/dev/null \
            | rate >> "$out/pcl-$t"
        for c in $scales; do
            "$bin/mls_project" "$work/sphere.ply" "$out/pss-$c.ply" --radius "$(rho "$c")" --h "$(rho "$c")" \
                --domain thesis --threads "$t" --repeat "$repeat" 2>/dev/null | rate >> "$out/pss-$c-$t"
        done
    done
done
echo "sphere: R = $radius, weight e^(-d²/ρ²) within ρ, degree 2; median of $rounds rounds"
printf '%-22s %14s' method "mean |‖p‖−1|"
for t in $threads; do printf ' %16s' "points/s, $t thr"; done
echo
row() {
    printf '%-22s %14s' "$1" "$(error "$2")"
    for t in $threads; do printf ' %16s' "$(median < "$3-$t")"; done
    echo
}
row "PCL SIMPLE at R" "$out/pcl.ply" "$out/pcl"
for c in $scales; do
    row "pss thesis at ${c}·R" "$out/pss-$c.ply" "$out/pss-$c"
done
