#!/usr/bin/env bash
# Interleaved A/B of pss-mls binaries against PCL's MovingLeastSquares (SIMPLE) on the bunny:
# ROUNDS rounds of PCL, then each given mls_project binary, for each domain, at THREADS (1) and
# --repeat REPEAT (3; each sample is the best of those); prints every sample and the medians, with the load average before and after.
# Needs the PCL peer built by run.sh (its pcl_mls binary and bunny.pcd under WORK).
#
#   benches/peers/pcl_mls/ab.sh OLD_MLS_PROJECT NEW_MLS_PROJECT
#   ROUNDS=7 REPEAT=10 THREADS=2 DOMAINS="fixed pca" PRECISIONS="f64 f32" benches/peers/pcl_mls/ab.sh A B
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
# shellcheck source=lib.sh
. "$(dirname "$0")/lib.sh"
work="${WORK:-${CARGO_TARGET_DIR:-$root/target}/peers/pcl_mls}"
bunny="${BUNNY:-$root/data/bunny.ply}"
rounds="${ROUNDS:-5}"
domains="${DOMAINS:-fixed pca}"
precisions="${PRECISIONS:-f64}"
bins=("$@")
[ ${#bins[@]} -ge 1 ] || { echo "usage: ab.sh MLS_PROJECT..." >&2; exit 2; }
radius="${RADIUS:-4.9943658227274475e-3}"
repeat="${REPEAT:-3}"
threads="${THREADS:-1}"
out=$(mktemp -d)
echo "threads $threads; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq "$rounds"); do
    "$work/pcl_mls" "$work/bunny.pcd" "$out/pcl.ply" "$radius" "$radius" "$threads" simple "$repeat" 2>/dev/null | rate >> "$out/pcl"
    for p in $precisions; do
        flag=""; [ "$p" = f32 ] && flag="--f32"
        for d in $domains; do
            for i in "${!bins[@]}"; do
                "${bins[$i]}" "$bunny" "$out/o.ply" --radius "$radius" --h "$radius" --domain "$d" \
                    --threads "$threads" --repeat "$repeat" $flag 2>/dev/null | rate >> "$out/$d-$p-$i"
            done
        done
    done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
pcl=$(median < "$out/pcl")
echo "PCL simple: $(tr '\n' ' ' < "$out/pcl")-> median $pcl points/s"
for p in $precisions; do
    for d in $domains; do
        for i in "${!bins[@]}"; do
            m=$(median < "$out/$d-$p-$i")
            printf '%-6s %-4s %-40s %s-> median %s points/s = %.2fx PCL\n' "$d" "$p" "${bins[$i]}" \
                "$(tr '\n' ' ' < "$out/$d-$p-$i")" "$m" "$(echo "$m/$pcl" | bc -l)"
        done
    done
done
rm -rf "$out"
