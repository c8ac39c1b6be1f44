#!/usr/bin/env bash
# Peer comparison of `pss downsample` / `pss upsample` (thesis section 2.4) with CGAL's
# grid_simplify_point_set and wlop_simplify_and_regularize_point_set (down-sampling) and
# PCL's MovingLeastSquares up-sampling (SAMPLE_LOCAL_PLANE and RANDOM_UNIFORM_DENSITY).
#
#   benches/peers/resample/run.sh [WORK_DIR]
#   THREADS="1 2" SIZES="10000 5000" SPARSE=5000 benches/peers/resample/run.sh
#
# THREADS names two thread counts (the table has a time column for each).
#
# (PSS=/path/to/pss uses that binary instead of building one.) The protocol is in README.md.
# Installs libcgal-dev, libtbb-dev and libpcl-dev (apt-get, through sudo when not root)
# when missing, compiles cgal_simplify.cpp and pcl_upsample.cpp with g++, builds `pss` and
# the `resample_peer` example in release, runs every method on the same inputs and prints
# one table. Every output is measured the same way:
#
#   error       `pss distance REFERENCE OUTPUT --json`: samples near the reference's MLS
#               surface (every reference point, jittered, projected onto it), projected
#               onto both MLS surfaces (thesis solver, degree 2, each set's default radius):
#               mean / RMS / max distance in % of the reference's bounding-box diagonal,
#               and the samples that did not project onto both (left out of the figures).
#               Again with `--domain pca` (PCA-plane surfaces, which almost never fail to
#               project, so nearly every sample counts).
#               The reference is the full bunny (35,947 points) for both tasks; for
#               up-sampling also the sparse input itself.
#   uniformity  `resample_peer uniformity`: nearest-neighbour distance min / median / max
#               (in units of 1e-3 of the bunny's diagonal) and the largest empty circle on
#               the tangent planes over the mean spacing (about 0.6 for a hexagonal sampling).
#   time        each program's own timing of the resampling call (file I/O excluded):
#               pss downsample/upsample's call, CGAL's simplification call, PCL's process().
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
threads="${THREADS:-1 2}"
sizes="${SIZES:-10000 5000}"
sparse_n="${SPARSE:-5000}"
work="${1:-${CARGO_TARGET_DIR:-$root/target}/peers/resample}"
mkdir -p "$work"

# --- peers -------------------------------------------------------------------------------
pcl_modules="pcl_surface pcl_search pcl_kdtree pcl_common"
if ! pkg-config --exists $pcl_modules 2>/dev/null ||
    [ ! -f /usr/include/CGAL/wlop_simplify_and_regularize_point_set.h ] ||
    [ ! -f /usr/include/tbb/global_control.h ] || ! command -v jq >/dev/null; then
    echo "installing libcgal-dev libtbb-dev libpcl-dev (apt-get)" >&2
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq --no-install-recommends libcgal-dev libtbb-dev libgmp-dev \
        libmpfr-dev libpcl-dev g++ pkg-config jq >/dev/null
fi
# -march=native would break Eigen's alignment against the packaged PCL: plain -O2 for both.
g++ -O2 -DNDEBUG -std=c++17 -DCGAL_LINKED_WITH_TBB "$here/cgal_simplify.cpp" \
    -o "$work/cgal_simplify" -ltbb -lgmp -lmpfr 2>"$work/g++-cgal.log" ||
    { cat "$work/g++-cgal.log" >&2; exit 1; }
g++ -O2 -DNDEBUG -std=c++17 "$here/pcl_upsample.cpp" -o "$work/pcl_upsample" \
    $(pkg-config --cflags --libs $pcl_modules) 2>"$work/g++-pcl.log" ||
    { cat "$work/g++-pcl.log" >&2; exit 1; }

# --- pss ---------------------------------------------------------------------------------
# shellcheck source=common.sh
. "$here/common.sh"

echo "machine: $(nproc) CPUs, $(lscpu | sed -n 's/^Model name: *//p'); threads: $threads"
echo "CGAL $(sed -n 's/^#define CGAL_VERSION \([0-9.]*\).*/\1/p' /usr/include/CGAL/version.h)," \
    "TBB $(dpkg-query -W -f '${Version}' libtbb-dev 2>/dev/null)," \
    "PCL $(pkg-config --modversion pcl_surface), pss $("$pss" --version | cut -d' ' -f2)"
echo "load average at start: $(uptime | sed 's/.*load average: //')"

# --- data --------------------------------------------------------------------------------
bunny="$root/data/bunny.ply"
"$peer" subset "$bunny" "$work/bunny.xyz" 35947 0 # positions only, for the peers
"$peer" subset "$bunny" "$work/sparse.xyz" "$sparse_n" 1
diag=$("$pss" distance "$bunny" "$bunny" --json --quiet --samples 1 | jq .diagonal)

# --- measuring ---------------------------------------------------------------------------
# metrics OUT REF [REF2]: "count | mean / RMS / max error vs REF (thesis solver) | the same
# with PCA-plane surfaces | the same vs REF2 (thesis solver) or - | nn min / median / max |
# largest empty circle / mean spacing"
# With COMMON set (files, space-separated), the errors are taken only over the samples that
# also project onto each of those sets' surfaces (`pss distance --common-with`), so that
# outputs compared in one table are measured on the same samples: an output's failed
# samples, which lie in its holes, would otherwise drop out of its own figures.
metrics() {
    local out="$1" u errs c common=()
    for c in ${COMMON:-}; do common+=(--common-with "$c"); done
    errs="$(err "$2" "$out" "${common[@]}") | $(err "$2" "$out" --domain pca "${common[@]}") | "
    if [ $# -gt 2 ]; then errs+="$(err "$3" "$out" "${common[@]}") | "; else errs+="- | "; fi
    u=$("$peer" uniformity "$out")
    echo "$(echo "$u" | jq .points) | $errs$(echo "$u" | jq -r --argjson d "$diag" \
        '[.nn_min, .nn_median, .nn_max] | map(. / $d * 1e6 | round / 1e3 | tostring) | join(" / ")') | $(echo "$u" |
        jq -r '.circle_to_spacing * 100 | round / 100')"
}
# pss_time LOG: the seconds `pss downsample` or `pss upsample` printed
pss_time() { sed -n 's/.* points in \([0-9.]*\) s.*/\1/p' "$1"; }
peer_time() { sed -n 's/.* points in \([0-9.]*\) s$/\1/p'; }
rate() { awk -v n="$1" -v t="$2" 'BEGIN { printf "%.0f", n / t }'; }

table=()
row() { table+=("$*"); }

# --- down-sampling -----------------------------------------------------------------------
for size in $sizes; do
    # CGAL grid: the cell size bisected to land near $size; pss then keeps exactly as many.
    line=$("$work/cgal_simplify" grid "$work/bunny.xyz" "$work/grid-$size.xyz" "$size" 5)
    echo "$line" >&2
    grid_n=$(echo "$line" | sed -n 's/.* -> \([0-9]*\) points.*/\1/p')
    cell=$(echo "$line" | sed -n 's/.*cell \([^ ]*\) .*/\1/p')
    t=$(echo "$line" | peer_time)
    row "down $size | CGAL grid_simplify (cell $cell) | $t | - | $(rate $((35947 - grid_n)) "$t") | $(metrics "$work/grid-$size.xyz" "$bunny")"
    # pss at the grid's count and the round one (default coverage guard), and at the grid's
    # count by least contribution alone (--cover 0, the thesis's rule).
    runs="$grid_n:1"
    [ "$grid_n" != "$size" ] && runs+=" $size:1"
    runs+=" $grid_n:0"
    for run in $runs; do
        n=${run%%:*} cover=${run##*:}
        times=()
        for t in $threads; do
            RAYON_NUM_THREADS=$t "$pss" downsample "$bunny" -o "$work/pss-$n-c$cover.ply" --count "$n" \
                --cover "$cover" 2>"$work/pss-down-$n-c$cover-$t.log"
            times+=("$(pss_time "$work/pss-down-$n-c$cover-$t.log")")
        done
        name="pss downsample --count $n (PCA plane)"
        [ "$cover" = 0 ] && name="pss downsample --count $n --cover 0 (least contribution alone)"
        row "down $size | $name | ${times[0]} | ${times[1]:--} | $(rate $((35947 - n)) "${times[0]}") | $(metrics "$work/pss-$n-c$cover.ply" "$bunny")"
    done
    times=()
    for t in $threads; do
        line=$("$work/cgal_simplify" wlop "$work/bunny.xyz" "$work/wlop-$size-$t.xyz" "$size" "$t")
        echo "$line" >&2
        times+=("$(echo "$line" | peer_time)")
    done
    pct=$(echo "$line" | sed -n 's/.*select_percentage \([^ ]*\) .*/\1/p')
    first=${threads%% *}
    row "down $size | CGAL WLOP ($pct %, default radius, 35 iterations) | ${times[0]} | ${times[1]:--} | $(rate $((35947 - size)) "${times[0]}") | $(metrics "$work/wlop-$size-$first.xyz" "$bunny")"
    "$peer" subset "$bunny" "$work/random-$size.xyz" "$size" 2
    row "down $size | random subset (baseline) | - | - | - | $(metrics "$work/random-$size.xyz" "$bunny")"
done

# --- up-sampling -------------------------------------------------------------------------
# pss fills the sparse subset's empty circles down to the full bunny's mean spacing; the
# PCL methods are tuned to the same output count, with pss's default radius of the sparse
# set as their search radius.
spacing=$("$peer" uniformity "$bunny" | jq .nn_mean)
times=()
for t in $threads; do
    RAYON_NUM_THREADS=$t "$pss" upsample "$work/sparse.xyz" -o "$work/pss-up.ply" --spacing "$spacing" 2>"$work/pss-up-$t.log"
    times+=("$(pss_time "$work/pss-up-$t.log")")
done
times_pss=("${times[@]}")
radius=$(sed -n 's/.*radius = \([0-9.e-]*\) .*/\1/p' "$work/pss-up-${threads%% *}.log")
inserted=$(sed -n 's/^inserted \([0-9]*\) points.*/\1/p' "$work/pss-up-${threads%% *}.log")
up_n=$((sparse_n + inserted))
for method in local density; do
    times=()
    for t in $threads; do
        line=$("$work/pcl_upsample" "$method" "$work/sparse.xyz" "$work/pcl-$method-$t.xyz" "$radius" "$up_n" "$t" 3)
        echo "$line" >&2
        times+=("$(echo "$line" | peer_time)")
    done
    out_n=$(echo "$line" | sed -n 's/.* -> \([0-9]*\) points.*/\1/p')
    param=$(echo "$line" | sed -n 's/.*\(step\|density\) \([^ ]*\) threads.*/\1 \2/p')
    declare "pcl_${method}_row=$method|${times[0]}|${times[1]:--}|$out_n|$param"
done
# The up-sampled sets are measured on the samples that all three project (COMMON).
first=${threads%% *}
ups="$work/pss-up.ply $work/pcl-local-$first.xyz $work/pcl-density-$first.xyz"
row "up $sparse_n | sparse input (random subset, seed 1) | - | - | - | $(metrics "$work/sparse.xyz" "$bunny")"
row "up $sparse_n | pss upsample --spacing $spacing (PCA plane) | ${times_pss[0]} | ${times_pss[1]:--} | $(rate "$inserted" "${times_pss[0]}") | $(COMMON="$ups" metrics "$work/pss-up.ply" "$bunny" "$work/sparse.xyz")"
for method in local density; do
    var="pcl_${method}_row"
    IFS='|' read -r _ t1 t2 out_n param <<<"${!var}"
    name="SAMPLE_LOCAL_PLANE (up-radius R/2, $param)"
    [ "$method" = density ] && name="RANDOM_UNIFORM_DENSITY ($param)"
    row "up $sparse_n | PCL MLS $name, R = $radius | $t1 | $t2 | $(rate $((out_n - sparse_n)) "$t1") | $(COMMON="$ups" metrics "$work/pcl-$method-$first.xyz" "$bunny" "$work/sparse.xyz")"
done

echo "load average at end: $(uptime | sed 's/.*load average: //')"
echo
echo "task | method | time $(echo "$threads" | sed 's/ / thr (s) | time /g') thr (s) | removed or inserted points/s (${threads%% *} thr) | output points | error vs bunny, mean / RMS / max (% diag) | the same, PCA-plane surfaces | up: error vs sparse input | NN distance min / median / max (1e-3 diag) | largest empty circle / mean spacing"
echo "--- | --- | --- | --- | --- | --- | --- | --- | --- | --- | ---"
printf '%s\n' "${table[@]}"
