"""Tables of the held-out denoising benchmark (split.sh) from the rows of
crates/denoise/examples/heldout.rs:

    python3 tables.py rows.tsv

For each set (tuning, measured): the mean face-normal error per method at each noise level
(the mean over the set's meshes of each mesh's mean over the seeds), the largest ratio to the
best peer on a single mesh, and the means of the other metrics over every noise level."""

import collections
import math
import sys

PEERS = ["laplacian", "taubin", "openmesh", "cgal", "meshlab", "sdfilter"]

rows = []
with open(sys.argv[1]) as f:
    header = f.readline().rstrip("\n").split("\t")
    for line in f:
        r = dict(zip(header, line.rstrip("\n").split("\t")))
        rows.append(r)


def num(x):
    try:
        v = float(x)
        return v if math.isfinite(v) else None
    except ValueError:
        return None


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def fmt(x, digits=2):
    return "n/a" if x is None else f"{x:.{digits}f}"


for s in ["tuning", "measured"]:
    rs = [r for r in rows if r["set"] == s]
    if not rs:
        continue
    methods = list(dict.fromkeys(r["method"] for r in rs))
    meshes = list(dict.fromkeys(r["mesh"] for r in rs))
    sigmas = sorted({r["sigma"] for r in rs}, key=float)
    # per (method, mesh, sigma): mean over seeds
    cell = collections.defaultdict(list)
    for r in rs:
        cell[(r["method"], r["mesh"], r["sigma"])].append(r)
    def m(method, mesh, sigma, key):
        return mean(num(r[key]) for r in cell[(method, mesh, sigma)])
    kinds = {r["mesh"]: r["kind"] for r in rs}
    print(f"\n### {s} set: " + ", ".join(f"{x} ({kinds[x]})" for x in meshes) + "\n")
    print("Mean face-normal error (degrees), mean over the meshes of the mean over the seeds:\n")
    print("| method | " + " | ".join(f"σ {x}" for x in sigmas) + " | all |")
    print("|---" * (len(sigmas) + 2) + "|")
    for k in methods:
        per = [mean(m(k, x, sg, "normal_deg") for x in meshes) for sg in sigmas]
        print(f"| {k} | " + " | ".join(fmt(v) for v in per) + f" | {fmt(mean(per))} |")
    print("\nPer mesh, mean over the noise levels and seeds (normal error, degrees):\n")
    print("| method | " + " | ".join(meshes) + " |")
    print("|---" * (len(meshes) + 1) + "|")
    for k in methods:
        print(f"| {k} | " + " | ".join(
            fmt(mean(m(k, x, sg, "normal_deg") for sg in sigmas)) for x in meshes) + " |")
    print("\nOther metrics, mean over the meshes, noise levels and seeds (distances in % of the "
          "bounding-box diagonal; volume change of closed meshes; dihedral error over the clean "
          "meshes' edges above 30°; seconds per run):\n")
    print("| method | mean distance | Hausdorff | volume change (%) | max abs volume change (%) "
          "| sharp-edge error (deg) | seconds |")
    print("|---|---|---|---|---|---|---|")
    for k in methods:
        kr = [r for r in rs if r["method"] == k]
        vols = [num(r["volume_pct"]) for r in kr]
        vols = [v for v in vols if v is not None]
        print(f"| {k} | {fmt(mean(num(r['mean_dist_pct']) for r in kr), 3)} | "
              f"{fmt(mean(num(r['hausdorff_pct']) for r in kr), 3)} | "
              f"{fmt(mean(vols), 3)} | {fmt(max(map(abs, vols)) if vols else None, 3)} | "
              f"{fmt(mean(num(r['sharp_deg']) for r in kr))} | "
              f"{fmt(mean(num(r['seconds']) for r in kr), 3)} |")
    ours = [k for k in methods if k not in PEERS and k != "noisy"]
    peers = [k for k in methods if k in PEERS]
    if peers:
        print("\nWorst single-mesh ratio to the best peer (normal error, per mesh and noise "
              "level, mean over seeds; above 1.10 loses by more than 10%):\n")
        print("| method | worst ratio | where |")
        print("|---|---|---|")
        for k in ours:
            worst = (0.0, "")
            for x in meshes:
                for sg in sigmas:
                    best = [m(p, x, sg, "normal_deg") for p in peers]
                    best = [b for b in best if b is not None]
                    mine = m(k, x, sg, "normal_deg")
                    if best and mine is not None:
                        ratio = mine / min(best)
                        if ratio > worst[0]:
                            worst = (ratio, f"{x} σ {sg}")
            print(f"| {k} | {worst[0]:.2f} | {worst[1]} |")
