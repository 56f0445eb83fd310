"""Figures of an artifact: master and slave hulls per pair, as in the paper's Fig. 5.

matplotlib with the Agg backend, so no display is needed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from hhm_cli.artifact import Artifact, SideHull

COLOURS = {"index": "tab:blue", "middle": "tab:green", "ring": "tab:red", "little": "tab:purple"}


def _draw_side(ax, side: SideHull, colour: str, label: str) -> None:
    mm = 1e3
    inner = side.hull.vertices_m[side.hull.faces] * mm
    outer = side.scaled.vertices_m[side.scaled.faces] * mm
    ax.add_collection3d(Poly3DCollection(inner, facecolor=colour, alpha=0.35, edgecolor="none"))
    ax.add_collection3d(
        Poly3DCollection(outer, facecolor="none", edgecolor=colour, alpha=0.12, linewidth=0.3)
    )
    g = side.centroid_m * mm
    ax.scatter(*g, color="k", s=12)
    length = 12.0
    for axis, style in zip(range(3), ("r", "g", "b")):
        tip = g + side.transform_g_in_hand[:3, axis] * length
        ax.plot(*zip(g, tip), color=style, linewidth=1.2)
    ax.plot([], [], color=colour, label=label)


def plot_hulls(artifact: Artifact, output: Path) -> Path:
    """Draw master (left) and slave (right) hulls of every pair with centroids and {G} axes;
    solid H, wire-frame H_s (eq. 9)."""
    fig = plt.figure(figsize=(12, 6))
    for col, side_name in enumerate(("master", "slave")):
        ax = fig.add_subplot(1, 2, col + 1, projection="3d")
        pts = []
        for pair in artifact.pairs:
            side = pair.master if side_name == "master" else pair.slave
            _draw_side(ax, side, COLOURS.get(pair.finger, "tab:gray"), f"thumb-{pair.finger}")
            pts.append(side.scaled.vertices_m * 1e3)
        if pts:
            import numpy as np

            allp = np.vstack(pts)
            centre = allp.mean(axis=0)
            half = (allp.max(axis=0) - allp.min(axis=0)).max() / 2
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
            ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.set_title(f"{side_name} hand: thumb-finger hulls H (solid), H_s (wire)")
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"{artifact.pair_name}: centroids g and {{G}} axes (x red, y green, z blue)")
    fig.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=110)
    plt.close(fig)
    return output
