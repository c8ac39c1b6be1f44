#!/usr/bin/env bash
# Down-sampling on models other than the bundled bunny (the check that the coverage guard of
# `pss downsample` was not tuned to the bunny): CGAL's grid_simplify_point_set against
# `pss downsample --count N` (default guard, --cover 1) and least contribution alone
# (--cover 0), at the count CGAL's bisected cell gives, measured as run.sh measures.
#
#   CARGO_TARGET_DIR=... benches/peers/resample/models.sh [WORK_DIR]
#
# Needs run.sh's peers (it compiles cgal_simplify.cpp here) and ../shared/data next to the
# repository: the closed bunny (37,706 vertices, remeshed), the raw scan bun000 (40,256),
# the kitten (5,210) and fandisk (6,475). PSS=/path/to/pss uses that binary.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
work="${1:-${CARGO_TARGET_DIR:-$root/target}/peers/resample-models}"
data="$(cd "$root/../shared/data" 2>/dev/null && pwd)" || {
    echo "no ../shared/data next to the repository" >&2
    exit 1
}
mkdir -p "$work"
g++ -O2 -DNDEBUG -std=c++17 -DCGAL_LINKED_WITH_TBB "$here/cgal_simplify.cpp" \
    -o "$work/cgal_simplify" -ltbb -lgmp -lmpfr
# shellcheck source=common.sh
. "$here/common.sh"
echo "load average at start: $(uptime | sed 's/.*load average: //')"

# metrics IN OUT: "error thesis | error PCA | NN min / median / max (1e-3 abs) | LEC"
metrics() {
    local u
    u=$("$peer" uniformity "$2")
    echo "$(err "$1" "$2") | $(err "$1" "$2" --domain pca) | $(echo "$u" |
        jq -r '[.nn_min, .nn_median, .nn_max] | map(. * 1e6 | round / 1e3 | tostring) | join(" / ")') | $(echo "$u" |
        jq -r '.circle_to_spacing * 100 | round / 100')"
}

table=()
for spec in bunny/bunny_closed.off:10000 bunny/bunny_closed.off:5000 bunny/bun000_meshed.ply:10000 \
    points/kitten.xyz:1500 cad/fandisk.off:2000; do
    file=${spec%%:*} size=${spec##*:} name=$(basename "${spec%%:*}" | sed 's/\..*//')
    total=$("$peer" uniformity "$data/$file" | jq .points)
    "$peer" subset "$data/$file" "$work/$name.xyz" "$total" 0
    line=$("$work/cgal_simplify" grid "$work/$name.xyz" "$work/$name-grid-$size.xyz" "$size" 1)
    n=$(echo "$line" | sed -n 's/.* -> \([0-9]*\) points.*/\1/p')
    table+=("$name $total → $size | CGAL grid_simplify | $n | $(metrics "$work/$name.xyz" "$work/$name-grid-$size.xyz")")
    for cover in 1 0; do
        out="$work/$name-pss-$size-c$cover.ply"
        "$pss" downsample "$work/$name.xyz" -o "$out" --count "$n" --cover "$cover" --quiet
        table+=("$name $total → $size | pss downsample --cover $cover | $n | $(metrics "$work/$name.xyz" "$out")")
    done
done
echo "load average at end: $(uptime | sed 's/.*load average: //')"
echo
echo "model | method | output points | error mean / RMS / max (% diag), thesis surfaces | the same, PCA-plane surfaces | NN min / median / max (1e-3) | largest empty circle / mean spacing"
echo "--- | --- | --- | --- | --- | --- | ---"
printf '%s\n' "${table[@]}"
