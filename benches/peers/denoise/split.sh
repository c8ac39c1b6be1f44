#!/usr/bin/env bash
# The held-out denoising benchmark (issue 20): a tuning set, on which constants may be
# chosen, and a measured set, which only judges them, against the peers.
#
#   benches/peers/denoise/split.sh [WORK_DIR]
#
# The split and the meshes are in crates/denoise/examples/heldout.rs (files from
# ../shared/data and generated shapes): noise along the normals at 0.1, 0.3, 0.5 and 0.7 ×
# the mean edge, seeds 1 and 2 (SIGMAS and SEEDS override). It writes the clean and noisy
# meshes, runs the peers on every noisy mesh, then measures our methods and the peers'
# outputs against the clean meshes (normal error, mean and Hausdorff distance, volume change,
# dihedral error on sharp edges, time) into WORK_DIR/rows.tsv, and prints the tables of
# tables.py. Peers (fixed settings, as in run.sh):
#   openmesh   OpenMesh-Smoothing -c 0 4 (libopenmesh-apps)
#   cgal       Polygon_mesh_processing::smooth_shape, time 0.25 × mean edge², 3 iterations
#              (libcgal-dev; cgal_smooth_shape.cpp)
#   sdfilter   MeshDenoiser (meshsdfilter-tools) with AliceVision's defaults
#   meshlab    apply_coord_two_steps_smoothing with MeshLab's defaults (pymeshlab, installed
#              with pip into WORK_DIR/venv; skipped, and said so, when it does not install)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
work="${1:-$(mktemp -d /tmp/pss-denoise-split.XXXXXX)}"
mkdir -p "$work"
sigmas="${SIGMAS:-0.1,0.3,0.5,0.7}"
seeds="${SEEDS:-1,2}"

if ! command -v OpenMesh-Smoothing >/dev/null || ! command -v MeshDenoiser >/dev/null ||
    [ ! -f /usr/include/CGAL/Polygon_mesh_processing/smooth_shape.h ]; then
    apt-get install -y libopenmesh-apps libcgal-dev meshsdfilter-tools >&2
fi
g++ -O2 -std=c++17 -I/usr/include/eigen3 -DCGAL_EIGEN3_ENABLED \
    "$here/cgal_smooth_shape.cpp" -o "$work/cgal_smooth_shape" -lgmp -lmpfr
meshlab=""
if [ -x "$work/venv/bin/python" ] || { python3 -m venv "$work/venv" &&
    "$work/venv/bin/pip" install -q pymeshlab >&2; }; then
    meshlab="$work/venv/bin/python"
else
    echo "pymeshlab did not install: MeshLab's two-step smoothing is left out" >&2
fi
(cd "$root" && cargo build --release -q -p pss-denoise --example heldout)
heldout="${CARGO_TARGET_DIR:-$root/target}/release/examples/heldout"

"$heldout" --write "$work" --sigmas "$sigmas" --seeds "$seeds" >/dev/null
cat >"$work/sdfilter.txt" <<'CFG'
Lambda 2.0
Eta 1.5
Mu 1.5
Nu 0.3
MeshUpdateClosenessWeight 0.001
MeshUpdateIterations 20
OuterIterations 5
CFG
mkdir -p "$work/out/openmesh" "$work/out/cgal" "$work/out/sdfilter" "$work/out/meshlab"
for noisy in "$work"/noisy/*.off; do
    stem="$(basename "$noisy" .off)"
    mesh="${stem%-*-*}"
    edge="$(cat "$work/clean/$mesh.edge")"
    o="$work/out/openmesh/$stem"
    OpenMesh-Smoothing -c 0 4 "$noisy" "$o.off" 2>&1 |
        sed -n 's/.*smoothing...done (\([0-9.e-]*\)s.*/\1/p' >"$o.time" || true
    o="$work/out/cgal/$stem"
    "$work/cgal_smooth_shape" "$(awk -v e="$edge" 'BEGIN { printf "%.3e", 0.25 * e * e }')" 3 \
        "$noisy" "$o.off" >"$o.time" || true
    o="$work/out/sdfilter/$stem"
    MeshDenoiser "$work/sdfilter.txt" "$noisy" "$o.off" 2>&1 |
        sed -n 's/.*timing: \([0-9.e-]*\).*/\1/p' | tail -1 >"$o.time" || true
    if [ -n "$meshlab" ]; then
        o="$work/out/meshlab/$stem"
        "$meshlab" "$here/meshlab_two_step.py" "$noisy" "$o.off" >"$o.time" || true
    fi
done
"$heldout" --sigmas "$sigmas" --seeds "$seeds" noisy thesis thesis:fs=10 adaptive laplacian taubin bnf gnf \
    --peer openmesh="$work/out/openmesh" --peer cgal="$work/out/cgal" \
    --peer sdfilter="$work/out/sdfilter" --peer meshlab="$work/out/meshlab" >"$work/rows.tsv"
python3 "$here/tables.py" "$work/rows.tsv"
