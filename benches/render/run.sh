#!/usr/bin/env bash
# The level-of-detail cut of pss-render at work (issue 16): time per frame against the
# points a frame draws, as the camera backs away, on the bunny (35,947 points), the raw
# bunny scans (362,272) and a 4M-point synthetic torus, on the software back-end and on
# wgpu (Mesa's lavapipe here; a GPU where there is one). Writes CSVs and lod.png to
# target/render-lod/ (or $1).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
out=${1:-$root/target/render-lod}
mkdir -p "$out"
cd "$root"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
cargo build --release -q -p pss-render --features gpu --example lod
lod=$root/target/release/examples/lod
"$lod" data/bunny.ply 512 software,gpu "$out/bunny.csv" | tee "$out/bunny.txt"
"$lod" ../shared/data/bunny/scans/bun.conf 512 software,gpu "$out/scans.csv" | tee "$out/scans.txt"
"$lod" torus:4000000 512 software,gpu "$out/torus.csv" | tee "$out/torus.txt"
venv=$root/target/plot-venv
[ -x "$venv/bin/python" ] || { python3 -m venv "$venv" && "$venv/bin/pip" install -q matplotlib; }
"$venv/bin/python" "$root/benches/render/plot.py" "$out" bunny scans torus
