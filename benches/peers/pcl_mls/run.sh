#!/usr/bin/env bash
# PCL's MovingLeastSquares against pss-mls: throughput on the Stanford bunny and accuracy on
# a noisy unit sphere, at the same radius (~50 neighbours), the same Gaussian weight, degree 2
# and the same thread count.
#
#   benches/peers/pcl_mls/run.sh            # 1 and 2 threads, 3 rounds
#   THREADS="1" SIGMA=0.01 ROUNDS=7 benches/peers/pcl_mls/run.sh
#
# Each row is the median of ROUNDS samples (each the best of 3 repeats), taken in interleaved
# rounds of every method at one thread count, so that a slow spell of a shared machine
# touches PCL and pss alike; the spread of the samples follows the median.
#
# Installs libpcl-dev (apt) when missing. PCL 1.13's weight is exp(-d²/R²) over the
# neighbours within R, whatever setSqrGaussParam says (measured: the output does not change
# with it), so pss-mls is run with the same weight, `--h R` (a Gaussian of h = R cut off at
# R): both sum the same weights over the same neighbours. PCL times include its kd-tree
# build; pss-mls times are of project_points only (its kd-tree takes ~1% more).
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
# shellcheck source=lib.sh
. "$(dirname "$0")/lib.sh"
cd "$root"
threads="${THREADS:-1 2}"
sigma="${SIGMA:-0.01}"
bunny="${BUNNY:-$root/../shared/data/bunny/bun_zipper.ply}"
work="${WORK:-${CARGO_TARGET_DIR:-$root/target}/peers/pcl_mls}"
mkdir -p "$work"

pcl_modules="pcl_surface pcl_io pcl_search pcl_kdtree pcl_common"
if ! pkg-config --exists $pcl_modules 2>/dev/null; then
    echo "installing libpcl-dev (apt-get)" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends libpcl-dev cmake g++ pkg-config >/dev/null
fi
echo "PCL $(pkg-config --modversion pcl_surface); $(nproc) CPUs; $(lscpu | grep 'Model name' | sed 's/  */ /g')"

# -march=native would break Eigen's alignment against the packaged PCL: plain -O2.
g++ -O2 -DNDEBUG -o "$work/pcl_mls" benches/peers/pcl_mls/pcl_mls.cpp $(pkg-config --cflags --libs $pcl_modules) 2>"$work/g++.log" \
    || { cat "$work/g++.log" >&2; exit 1; }
cargo build -q --release -p pss-mls --example mls_project --example peer_data
bin="${CARGO_TARGET_DIR:-$root/target}/release/examples"

"$bin/peer_data" points "$bunny" "$work/bunny.pcd"
"$bin/peer_data" sphere "$work/sphere.ply" 20000 "$sigma" 1
"$bin/peer_data" points "$work/sphere.ply" "$work/sphere.pcd"

spread() { sort -n | awk 'NR==1{lo=$1} {hi=$1} END {printf "%d–%d", lo, hi}'; }
rounds="${ROUNDS:-3}"
samples="$work/samples"

for data in bunny sphere; do
    input="$work/$data.ply"; [ "$data" = bunny ] && input="$bunny"
    read -r radius _ < <("$bin/peer_data" radius "$input" 50)
    echo
    echo "== $data: radius R = $radius (~50 neighbours), weight exp(-d²/R²) within R, degree 2; median of $rounds rounds"
    printf '%-8s %-26s %12s %10s %12s  %s\n' threads method points/s "vs PCL" "mean |‖p‖−1|" "samples"
    for t in $threads; do
        rm -rf "$samples"; mkdir -p "$samples"
        for _ in $(seq "$rounds"); do
            for method in simple orthogonal; do
                out="$work/$data-pcl-$method-$t.ply"
                "$work/pcl_mls" "$work/$data.pcd" "$out" "$radius" "$radius" "$t" "$method" 3 2>/dev/null \
                    | rate >> "$samples/pcl-$method"
            done
            for precision in f64 f32; do
                flag=""; [ $precision = f32 ] && flag="--f32"
                for domain in fixed pca thesis; do
                    out="$work/$data-pss-$domain-$precision-$t.ply"
                    line=$("$bin/mls_project" "$input" "$out" --radius "$radius" --h "$radius" --domain $domain --threads "$t" --repeat 3 $flag 2>/dev/null)
                    echo "$line" | rate >> "$samples/pss-$domain-$precision"
                    echo "$line" | sed -n 's/.*input \([0-9.]*\) B.*/\1/p' > "$samples/pss-$domain-$precision.mem"
                done
            done
        done
        base=$(median < "$samples/pcl-simple")
        row() { # label, sample file, output file
            local r; r=$(median < "$2")
            local err=""; [ "$data" = sphere ] && err=$("$bin/peer_data" error "$3" | sed 's/.*= \([^,]*\),.*/\1/')
            printf '%-8s %-26s %12s %9.2fx %12s  %s\n' "$t" "$1" "$r" "$(echo "$r/$base" | bc -l)" "$err" "$(spread < "$2")"
        }
        for method in simple orthogonal; do
            row "PCL $method" "$samples/pcl-$method" "$work/$data-pcl-$method-$t.ply"
        done
        for precision in f64 f32; do
            for domain in fixed pca thesis; do
                f="$samples/pss-$domain-$precision"
                row "pss $domain $precision ($(cat "$f.mem") B/pt)" "$f" "$work/$data-pss-$domain-$precision-$t.ply"
            done
        done
    done
    if [ "$data" = sphere ]; then
        echo "input: $("$bin/peer_data" error "$work/sphere.ply" | sed 's/.*: //')"
    fi
done
