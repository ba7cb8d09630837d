#!/usr/bin/python3
"""Before/after element-quality histograms of a `rverepair repair --json` report.

usage: scripts/plot_quality.py REPORT.json OUT.png

Draws the aspect-ratio and minimum-angle histograms of the input, the output and
the output ring (triangles at a curve vertex) from the report's `quality` object,
with the report's own bin edges. Needs Debian's python3-matplotlib.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def labels(edges, n):
    """Bin i holds edges[i] <= x < edges[i + 1]; without a last edge the bin is open."""
    out = []
    for i in range(n):
        lo = edges[i]
        out.append(f"{lo:g}-{edges[i + 1]:g}" if i + 1 < len(edges) else f">={lo:g}")
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        report = json.load(f)
    q = report.get("quality")
    if q is None:
        sys.exit(f"{sys.argv[1]}: no 'quality' object (not a repair report?)")
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, key, edges_key, title in (
        (axes[0], "aspect_histogram", "aspect_bin_edges", "aspect ratio (1 = equilateral)"),
        (axes[1], "min_angle_histogram", "min_angle_bin_edges", "smallest angle (degrees)"),
    ):
        edges = q["input"][edges_key]
        n = len(q["input"][key])
        x = list(range(n))
        width = 0.27
        for k, (name, colour) in enumerate((("input", "0.6"), ("output", "C0"), ("output_ring", "C3"))):
            counts = [max(c, 0.5) for c in q[name][key]]
            ax.bar([i + (k - 1) * width for i in x], counts, width, label=name.replace("_", " "), color=colour)
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels(labels(edges, n), rotation=45, ha="right")
        ax.set_title(title)
        ax.set_ylabel("triangles")
        ax.legend()
    mode = report.get("quality_mode", "?")
    fig.suptitle(f"element quality, --quality {mode}: {report['quality']['new_min_angle_below_5']} new "
                 f"triangles under 5 degrees")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=120)


if __name__ == "__main__":
    main()
