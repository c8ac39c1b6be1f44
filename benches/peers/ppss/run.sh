#!/usr/bin/env bash
# Rate–distortion of progressive point set surfaces (thesis Tables 3.1 and 3.2) against
# Google Draco's point-cloud coder, both measured the same way: the MLS surface of the
# decoded points against the input's (section 3.5: `pss distance DECODED INPUT`, thesis
# domain, each surface with its default radius), mean and max relative to the diagonal.
# Coverage is measured too (`pss distance INPUT DECODED`: samples near the input's surface;
# the failures are where the decoded set leaves a hole).
#
#   benches/peers/ppss/run.sh [SET...]     (sets: bunny scans fandisk kitten spot; default all)
#
# Installs Debian's draco (draco_encoder/decoder) if absent, builds pss in release, and
# writes one TSV a set and rd.png under target/ppss-bench/. Bits are counted over the
# input's points (both coders) and, for PPSS, over its output points as the thesis does.
# Tuning set (constants of pss-ppss were chosen on these): kitten, spot.
# Measured set (never tuned on): bunny, scans (the 10 raw range scans), fandisk.
set -euo pipefail
cd "$(dirname "$0")/../../.."
root=$(pwd)
shared=${PSS_SHARED:-$root/../shared/data}
out=$root/target/ppss-bench
mkdir -p "$out"

if ! command -v draco_encoder >/dev/null; then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get install -y -qq draco >/dev/null
fi
cargo build --release -q
pss=$root/target/release/pss

sets=("$@")
[ ${#sets[@]} -gt 0 ] || sets=(bunny scans fandisk kitten spot)
BOUNDS=${BOUNDS:-"1e-4 3e-5 1e-5 3e-6 1e-6 1e-7"}
QPS=${QPS:-"7 8 9 10 11 12 13 14 16"}

# Positions only, as binary float PLY: what both coders read.
prepare() {
  local name=$1 src
  case $name in
    bunny) src=$root/data/bunny.ply ;;
    scans) src=$shared/bunny/scans/bun.conf ;;
    fandisk) src=$root/data/fandisk.off ;;
    kitten) src=$shared/points/kitten.xyz ;;
    spot) src=$shared/meshes/spot.obj ;;
  esac
  [ -f "$out/$name.xyz" ] || "$pss" -q convert "$src" -o "$out/$name.xyz"
  # Positions only (an input's normals or colours would cost Draco bits PPSS does not spend).
  [ -f "$out/$name.ply" ] || python3 - "$out/$name.xyz" "$out/$name.ply" <<'PY'
import struct, sys
rows = [l.split()[:3] for l in open(sys.argv[1]) if l.strip() and not l.startswith("#")]
with open(sys.argv[2], "wb") as f:
    f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\n" % len(rows))
    f.write(b"property float x\nproperty float y\nproperty float z\nend_header\n")
    for r in rows:
        f.write(struct.pack("<3f", *map(float, r)))
PY
}

# "mean max failed" of `pss distance A B`; empty where A has no MLS surface (Draco's
# coarsest settings collapse points onto few cells).
dist() { "$pss" -q distance "$1" "$2" --json 2>/dev/null | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["mean_relative"], d["max_relative"], d["failed"])' 2>/dev/null || echo "  "; }

for name in "${sets[@]}"; do
  prepare "$name"
  in=$out/$name.ply
  n=$("$pss" info "$in" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["points"])')
  tsv=$out/$name.tsv
  echo -e "coder\tsetting\tbytes\tinput_points\toutput_points\tbits_per_input_point\tbits_per_output_point\tbits_per_displacement\tmean\tmax\tcover_mean\tcover_failed\tencode_s\tdecode_s\tencode_peak_kb" > "$tsv"
  for bound in $BOUNDS; do
    f=$out/$name-$bound.ppss
    t0=$(date +%s.%N)
    /usr/bin/time -f %M -o "$out/mem" "$pss" -q ppss encode "$in" -o "$f" --error "$bound" --json > "$out/levels.json"
    t1=$(date +%s.%N)
    "$pss" -q ppss decode "$f" -o "$out/dec.ply"
    t2=$(date +%s.%N)
    bytes=$(stat -c %s "$f")
    m=$("$pss" info "$out/dec.ply" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["points"])')
    bpd=$(python3 -c 'import json,sys; r=json.load(open(sys.argv[1]))[1:]; print(sum(x["bits_per_displacement"]*x["inserted"] for x in r)/max(1,sum(x["inserted"] for x in r)))' "$out/levels.json")
    read -r mean max _ <<<"$(dist "$out/dec.ply" "$in")"
    read -r cmean _ cfail <<<"$(dist "$in" "$out/dec.ply")"
    echo -e "ppss\t$bound\t$bytes\t$n\t$m\t$(python3 -c "print($bytes*8/$n)")\t$(python3 -c "print($bytes*8/$m)")\t$bpd\t$mean\t$max\t$cmean\t$cfail\t$(python3 -c "print($t1-$t0)")\t$(python3 -c "print($t2-$t1)")\t$(cat "$out/mem")" >> "$tsv"
  done
  for qp in $QPS; do
    d=$out/$name-$qp.drc
    t0=$(date +%s.%N)
    draco_encoder -point_cloud -i "$in" -o "$d" -qp "$qp" -cl 10 >/dev/null
    t1=$(date +%s.%N)
    draco_decoder -i "$d" -o "$out/dec.ply" >/dev/null
    t2=$(date +%s.%N)
    bytes=$(stat -c %s "$d")
    read -r mean max _ <<<"$(dist "$out/dec.ply" "$in")"
    read -r cmean _ cfail <<<"$(dist "$in" "$out/dec.ply")"
    echo -e "draco\tqp $qp\t$bytes\t$n\t$n\t$(python3 -c "print($bytes*8/$n)")\t$(python3 -c "print($bytes*8/$n)")\t\t$mean\t$max\t$cmean\t$cfail\t$(python3 -c "print($t1-$t0)")\t$(python3 -c "print($t2-$t1)")\t" >> "$tsv"
  done
  echo "== $name ($n points)"
  column -t -s $'\t' "$tsv"
done

# The rate–distortion curves in one PNG (matplotlib in a venv under target/).
venv=$root/target/plot-venv
[ -x "$venv/bin/python" ] || { python3 -m venv "$venv" && "$venv/bin/pip" install -q matplotlib; }
"$venv/bin/python" "$root/benches/peers/ppss/plot.py" "$out" "${sets[@]}"
echo "wrote $out/rd.png"
