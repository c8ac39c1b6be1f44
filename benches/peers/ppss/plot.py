"""Rate–distortion curves of PPSS and Draco from run.sh's TSVs: mean MLS-to-MLS error
(relative to the diagonal) against bits per input point, one panel a set."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

out, sets = sys.argv[1], sys.argv[2:]
fig, axes = plt.subplots(1, len(sets), figsize=(4.2 * len(sets), 4), squeeze=False)
for ax, name in zip(axes[0], sets):
    rows = list(csv.DictReader(open(f"{out}/{name}.tsv"), delimiter="\t"))
    for coder, style in (("ppss", "o-"), ("draco", "s--")):
        pts = sorted(
            (float(r["bits_per_input_point"]), float(r["mean"]))
            for r in rows
            if r["coder"] == coder and r["mean"]
        )
        if pts:
            ax.plot(*zip(*pts), style, label=coder.upper() if coder == "ppss" else "Draco")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bits per input point")
    ax.set_ylabel("mean MLS error / diagonal")
    ax.set_title(name)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
fig.tight_layout()
fig.savefig(f"{out}/rd.png", dpi=110)
