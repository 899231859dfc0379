"""Study 4: pad size: when the patch is clipped by the pad, and what that does to e_n and epsilon.

Five pads from 8 x 12 mm to 30 x 52 mm (width across the finger x height along it) at
press depths of 1 and 4 mm (experiments/pad_size.toml). Per object, pad and depth: the
share of evaluated pads whose patch reaches the pad's edge (``clipped``), the mean e_n and
patch area of all evaluated pads, and the best epsilon.

Run:  .venv/bin/python experiments/pad_size.py [--executor process --workers 2]
Writes figures/pad_size.png and figures/pad_size_summary.csv.
"""

import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from softgrasp.compare import distinct_rows
from softgrasp.sweep import run_sweep
from softgrasp.sweep.analysis import groups, read_table

HERE = os.path.dirname(os.path.abspath(__file__))
FIGURES = os.path.join(HERE, "..", "figures")

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--config", default=os.path.join(HERE, "pad_size.toml"))
parser.add_argument("--out", default=os.path.join(FIGURES, "sweeps", "pad_size"))
parser.add_argument("--executor", default="serial")
parser.add_argument("--workers", type=int, default=None)
parser.add_argument("--prefix", default="pad_size")
args = parser.parse_args()

# --- 1. The sweep ---------------------------------------------------------------------------
run_sweep(args.config, args.out, executor=args.executor, workers=args.workers)
table = read_table(os.path.join(args.out, "results.csv"))

# --- 2. Clipping, e_n and epsilon per (object, pad, depth) ----------------------------------
summary = []
keys = ["object", "gripper.pad_width", "gripper.pad_height", "gripper.press_depth"]
for (obj, width, height, depth), rows in groups(table, keys):
    rows = distinct_rows(table, rows)
    clipped = np.concatenate([table[f"contacts.{i}.clipped"][rows] == "True" for i in (0, 1)])
    en = np.concatenate([table[f"contacts.{i}.en"][rows] for i in (0, 1)])
    area = np.concatenate([table[f"contacts.{i}.area"][rows] for i in (0, 1)])
    best = rows[np.argmax(table["epsilon"][rows])]
    summary.append({
        "object": obj, "pad_width_mm": width, "pad_height_mm": height,
        "press_depth_mm": depth, "grasps": len(rows), "clipped_share": clipped.mean(),
        "mean_en_mm": en.mean(), "mean_en_clipped_mm": en[clipped].mean() if clipped.any()
        else np.nan, "mean_area_mm2": area.mean(),
        "pad_area_share": area.mean() / (width * height),
        "best_epsilon": table["epsilon"][best], "best_surface": table["surface"][best],
    })

with open(os.path.join(FIGURES, f"{args.prefix}_summary.csv"), "w", newline="") as fh:
    writer = csv.DictWriter(fh, fieldnames=list(summary[0]))
    writer.writeheader()
    writer.writerows(summary)
for s in summary:
    print(f"{s['object']:<17} pad {s['pad_width_mm']:>4.0f} x {s['pad_height_mm']:<3.0f} "
          f"depth {s['press_depth_mm']:.0f}: {s['grasps']:>3} grasps, clipped "
          f"{100 * s['clipped_share']:>5.1f} %, mean e_n {s['mean_en_mm']:.2f} mm, "
          f"patch/pad {s['pad_area_share']:.2f}, best epsilon {s['best_epsilon']:.4f}")

# --- 3. Figure ------------------------------------------------------------------------------
objects = list(dict.fromkeys(s["object"] for s in summary))
fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
for obj in objects:
    for depth, style in ((1.0, "o--"), (4.0, "o-")):
        mine = sorted((s for s in summary if s["object"] == obj
                       and s["press_depth_mm"] == depth), key=lambda s: s["pad_width_mm"])
        pad = [s["pad_width_mm"] * s["pad_height_mm"] for s in mine]
        kwargs = {"label": f"{obj}, {depth:g} mm"} if depth == 4.0 else {}
        line, = axes[0].semilogx(pad, [100 * s["clipped_share"] for s in mine], style,
                                 **kwargs)
        color = {"color": line.get_color()}
        axes[1].semilogx(pad, [s["mean_en_mm"] for s in mine], style, **color)
        axes[2].semilogx(pad, [s["best_epsilon"] for s in mine], style, **color)
        if depth == 1.0:
            line.set_color(axes[0].lines[-1].get_color())
axes[0].set(xlabel="pad area (mm²)", ylabel="pads with a clipped patch (%)",
            title="clipping (solid 4 mm, dashed 1 mm)")
axes[1].set(xlabel="pad area (mm²)", ylabel="mean e_n (mm)", title="e_n of evaluated pads")
axes[2].set(xlabel="pad area (mm²)", ylabel="best epsilon", title="best epsilon")
axes[0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(FIGURES, f"{args.prefix}.png"), dpi=130)
print(f"wrote figures/{args.prefix}.png and figures/{args.prefix}_summary.csv")
