"""Markdown tables from run.sh's TSVs: PPSS per error bound (thesis Tables 3.1 and 3.2),
Draco per quantisation, and Draco's bits at PPSS's error (log-log interpolation between
Draco's two nearest settings), with the ratio.

    python3 benches/peers/ppss/tables.py target/ppss-bench bunny scans fandisk ..."""
import csv
import math
import os
import struct
import sys

out, sets = sys.argv[1], sys.argv[2:]


def draco_bits_at(rows, error):
    """Draco's bits per input point at mean error `error`, or None outside its range."""
    pts = sorted((float(r["mean"]), float(r["bits_per_input_point"])) for r in rows if r["mean"])
    for (e0, b0), (e1, b1) in zip(pts, pts[1:]):
        if e0 <= error <= e1:
            t = (math.log(error) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return b0 + t * (b1 - b0)
    return None


def base_split(path):
    """(base points, octree bits a point, correction bits a point) of a .ppss file: the
    HEAD block's base count, the BASE block's octree length prefix."""
    b = open(path, "rb").read()
    at = 5
    head_len = struct.unpack("<I", b[at + 4 : at + 8])[0]
    head = b[at + 8 : at + 8 + head_len]
    count = struct.unpack("<I", head[68:72])[0]
    at += 12 + head_len
    base_len, octree_len = struct.unpack("<II", b[at + 4 : at + 12])
    return count, octree_len * 8 / count, (base_len - 4 - octree_len) * 8 / count


for name in sets:
    rows = list(csv.DictReader(open(f"{out}/{name}.tsv"), delimiter="\t"))
    ppss = [r for r in rows if r["coder"] == "ppss"]
    draco = [r for r in rows if r["coder"] == "draco"]
    n = int(ppss[0]["input_points"])
    print(f"\n**{name}** ({n:,} input points)\n")
    print("| bound | output points | b/Δ | b/p (output) | b/p (input) | mean error | max error | input samples not covered | Draco b/p at that error | ratio | encode s | decode s | encode peak MB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in ppss:
        mean = float(r["mean"])
        d = draco_bits_at(draco, mean)
        b = float(r["bits_per_input_point"])
        ratio = f"{d / b:.2f}×" if d else "beyond Draco's range"
        dtext = f"{d:.1f}" if d else "–"
        print(
            f"| {r['setting']} | {int(r['output_points']):,} | {float(r['bits_per_displacement']):.2f} | "
            f"{float(r['bits_per_output_point']):.2f} | {b:.2f} | {mean:.2e} | {float(r['max']):.2e} | "
            f"{int(r['cover_failed'])} ({100 * int(r['cover_failed']) / n:.1f}%) | {dtext} | {ratio} | "
            f"{float(r['encode_s']):.1f} | {float(r['decode_s']):.1f} | {int(r['encode_peak_kb']) / 1024:.0f} |"
        )
    print("\n| bound | base points | octree b/p | normal corrections b/p |\n|---|---|---|---|")
    for r in ppss:
        f = f"{out}/{name}-{r['setting']}.ppss"
        if os.path.exists(f):
            count, octree, corrections = base_split(f)
            print(f"| {r['setting']} | {count:,} | {octree:.2f} | {corrections:.2f} |")
    print("\n| Draco | b/p | mean error | max error |\n|---|---|---|---|")
    for r in draco:
        if not r["mean"]:
            print(f"| {r['setting']} | {float(r['bits_per_input_point']):.2f} | no MLS surface (quantised points collapse) | |")
            continue
        print(f"| {r['setting']} | {float(r['bits_per_input_point']):.2f} | {float(r['mean']):.2e} | {float(r['max']):.2e} |")
