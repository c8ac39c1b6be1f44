"""Time per frame against the points a frame draws (leaves as patches plus sub-pixel nodes
as points), from run.sh's CSVs: one panel a model, one line a back-end, each point a
camera distance (labelled)."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import NullFormatter

out, models = sys.argv[1], sys.argv[2:]
fig, axes = plt.subplots(1, len(models), figsize=(4.4 * len(models), 4), squeeze=False)
for ax, name in zip(axes[0], models):
    rows = list(csv.DictReader(open(f"{out}/{name}.csv")))
    for backend, style in (("software", "o-"), ("gpu", "s--")):
        mine = [r for r in rows if r["backend"] == backend]
        if not mine:
            continue
        xs = [int(r["leaves"]) + int(r["subpixel"]) for r in mine]
        ys = [float(r["frame_ms"]) for r in mine]
        label = "software rasteriser" if backend == "software" else "wgpu (lavapipe)"
        ax.plot(xs, ys, style, label=label)
        if backend == "software":
            for r, x, y in zip(mine, xs, ys):
                ax.annotate(f"{float(r['distance']):g}×", (x, y), fontsize=7,
                            textcoords="offset points", xytext=(4, -9))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("points drawn (patches + sub-pixel points)")
    ax.set_ylabel("ms per frame, 512 × 512")
    ax.set_title(name)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle("pss-render, patches mode: the level-of-detail cut (labels: camera distance / the "
             "default view's; close views draw the same points as more patch triangles)", fontsize=9)
fig.tight_layout()
fig.savefig(f"{out}/lod.png", dpi=110)
print(f"wrote {out}/lod.png")
