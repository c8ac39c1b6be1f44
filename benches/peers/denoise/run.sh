#!/usr/bin/env bash
# Peer comparison of `pss denoise` (thesis chapter 4) with OpenMesh, CGAL and MeshSDFilter.
#
#   benches/peers/denoise/run.sh [WORK_DIR]
#
# (PSS=/path/to/pss uses that binary instead of building one.)
#
# Installs the peers (Debian packages: libopenmesh-apps for OpenMesh-Smoothing, libcgal-dev
# for Polygon_mesh_processing::smooth_shape, compiled here from cgal_smooth_shape.cpp, and
# meshsdfilter-tools for MeshDenoiser), builds `pss` in release, then for fandisk and
# bunny_closed (from ../shared/data) at noise 0.2, 0.4 and 0.7 × the mean edge (along the
# normals, seeds 1, 2, 3) runs every method on the same noisy file and measures it against
# the clean model with `pss compare`. Prints one table:
#
#   model | noise | method | normal error (deg) | mean / max distance (% of the bounding-box
#   diagonal) | volume change (% of the clean model's) | time (s)
#
# Time is each tool's own timing of its smoothing (file I/O excluded), as it prints it.
# Settings are fixed, not tuned per input:
#   pss bilateral   defaults: σ_c = mean edge, σ_s from the data, 3 passes, 1-ring normals,
#                   volume kept
#   pss bilateral   --adaptive: the noise rule (BilateralParams::adaptive_from_mesh):
#     (adaptive)    mean-shift 1-ring normals (σ_n 0.5), tangential relaxation, σ_s
#                   re-measured before each pass, passes until one lowers the measured
#                   noise by < 15% (at most 10), volume kept
#   pss laplacian   uniform, λ = 0.5, 4 iterations (OpenMesh's C0 Jacobi smoother, bit for bit)
#   pss taubin      λ = 0.33, μ = −0.34, 60 iterations
#   pss mls         MLS projection, default radius, degree 2, thesis solver, 1 pass
#   openmesh        OpenMesh-Smoothing -c 0 4 (uniform Laplacian, C0, tangential + normal)
#   cgal            smooth_shape, time = 0.25 × mean edge², 3 iterations (volume kept)
#   sdfilter        MeshDenoiser with AliceVision's defaults (λ 2, η 1.5, μ 1.5, ν 0.3,
#                   5 outer iterations, 20 mesh updates)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
data="$(cd "$root/../shared/data" 2>/dev/null && pwd)" || {
    echo "no ../shared/data next to the repository" >&2
    exit 1
}
work="${1:-$(mktemp -d /tmp/pss-denoise-peers.XXXXXX)}"
mkdir -p "$work"

if ! command -v OpenMesh-Smoothing >/dev/null || ! command -v MeshDenoiser >/dev/null ||
    [ ! -f /usr/include/CGAL/Polygon_mesh_processing/smooth_shape.h ]; then
    apt-get install -y libopenmesh-apps libcgal-dev meshsdfilter-tools >&2
fi
g++ -O2 -std=c++17 -I/usr/include/eigen3 -DCGAL_EIGEN3_ENABLED \
    "$here/cgal_smooth_shape.cpp" -o "$work/cgal_smooth_shape" -lgmp -lmpfr
if [ -n "${PSS:-}" ]; then
    pss="$PSS" # a `pss` binary built beforehand
else
    (cd "$root" && cargo build --release -q --bin pss)
    pss="${CARGO_TARGET_DIR:-$root/target}/release/pss"
fi

cat >"$work/sdfilter.txt" <<'EOF'
Lambda 2.0
Eta 1.5
Mu 1.5
Nu 0.3
MeshUpdateClosenessWeight 0.001
MeshUpdateIterations 20
OuterIterations 5
EOF

# row MODEL NOISE METHOD OUT.off SECONDS CLEAN.off
row() {
    "$pss" compare "$4" "$6" --json --quiet | jq -r --arg m "$1" --arg s "$2" --arg k "$3" --arg t "$5" \
        '[$m, $s, $k,
          (if .normal_error_deg == null then "n/a" else (.normal_error_deg * 100 | round / 100 | tostring) end),
          ((.mean_distance / .truth_diagonal * 1e5 | round / 1e3 | tostring) + " / " +
           (.max_distance / .truth_diagonal * 1e5 | round / 1e3 | tostring)),
          (if .volume_change_percent == null then "n/a" else (.volume_change_percent * 1e3 | round / 1e3 | tostring) end),
          $t] | join(" | ")'
}

echo "model | noise | method | normal error (deg) | mean / max distance (% diag) | volume change (%) | time (s)"
echo "--- | --- | --- | --- | --- | --- | ---"
for model in cad/fandisk.off bunny/bunny_closed.off; do
    name="$(basename "$model" .off)"
    clean="$data/$model"
    edge="$("$pss" denoise "$clean" -o "$work/probe.off" --method bilateral --iterations 1 2>&1 |
        sed -n 's/.*sigma-c = \([0-9.e-]*\) (mean edge length).*/\1/p')"
    cgal_time="$(awk -v e="$edge" 'BEGIN { printf "%.3e", 0.25 * e * e }')"
    seed=0
    for noise in 0.2 0.4 0.7; do
        seed=$((seed + 1))
        noisy="$work/$name-$noise.off"
        "$pss" noise "$clean" -o "$noisy" --sigma "$noise" --seed "$seed" --quiet
        row "$name" "$noise" "noisy input" "$noisy" "-" "$clean"
        for spec in "bilateral 3" "laplacian 4" "taubin 60" "mls 1"; do
            set -- $spec
            out="$work/$name-$noise-$1.off"
            t="$("$pss" denoise "$noisy" -o "$out" --method "$1" --iterations "$2" 2>&1 |
                sed -n 's/.* vertices in \([0-9.]*\) s .*/\1/p')"
            row "$name" "$noise" "pss $1" "$out" "$t" "$clean"
        done
        out="$work/$name-$noise-adaptive.off"
        t="$("$pss" denoise "$noisy" -o "$out" --adaptive 2>&1 |
            sed -n 's/.* vertices in \([0-9.]*\) s .*/\1/p')"
        row "$name" "$noise" "pss bilateral (adaptive)" "$out" "$t" "$clean"
        out="$work/$name-$noise-openmesh.off"
        t="$(OpenMesh-Smoothing -c 0 4 "$noisy" "$out" 2>&1 | sed -n 's/.*smoothing...done (\([0-9.e-]*\)s.*/\1/p')"
        row "$name" "$noise" "openmesh laplace" "$out" "$t" "$clean"
        out="$work/$name-$noise-cgal.off"
        t="$("$work/cgal_smooth_shape" "$cgal_time" 3 "$noisy" "$out")"
        row "$name" "$noise" "cgal smooth_shape" "$out" "$t" "$clean"
        out="$work/$name-$noise-sdfilter.off"
        t="$(MeshDenoiser "$work/sdfilter.txt" "$noisy" "$out" 2>&1 | sed -n 's/.*timing: \([0-9.e-]*\).*/\1/p')"
        row "$name" "$noise" "sdfilter" "$out" "$t" "$clean"
    done
done
