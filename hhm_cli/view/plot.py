"""Figures of an artifact: master and slave hulls per pair, as in the paper's Fig. 5.

matplotlib with the Agg backend, so no display is needed. What the figure has to make
visible, in this order: the contact hulls H (solid), where the transition starts (H_s, faint so
that a large s does not bury H), each hull's centroid g and {G} axes (drawn on top), and the
hand at home for scale and context. Pair colours avoid red, green and blue, which are the
{G} axes'.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from hhm_cli.atomic import save_figure
from hhm_cli.build.artifact import Artifact, SideHull
from hhm_cli.model.kinematics import HandKinematics
from hhm_cli.view.colours import AXIS_COLOURS, pair_colour

AXIS_LENGTH_MM = 15.0
MM = 1e3


def _draw_side(ax, side: SideHull, colour: str) -> None:
    inner = side.hull.vertices_m[side.hull.faces] * MM
    outer = side.scaled.vertices_m[side.scaled.faces] * MM
    ax.add_collection3d(
        Poly3DCollection(outer, facecolor=colour, alpha=0.05, edgecolor="none", zorder=1)
    )
    ax.add_collection3d(
        Poly3DCollection(
            inner, facecolor=colour, alpha=0.45, edgecolor=colour, linewidth=0.15, zorder=2
        )
    )


def _draw_frame(ax, side: SideHull) -> None:
    g = side.centroid_m * MM
    for axis, colour in enumerate(AXIS_COLOURS):
        tip = g + side.transform_g_in_hand[:3, axis] * AXIS_LENGTH_MM
        ax.plot(*zip(g, tip), color=colour, linewidth=2.2, zorder=10)
    ax.scatter(*g, s=36, color="black", edgecolors="white", depthshade=False, zorder=11)


def _draw_hand(ax, hand: HandKinematics) -> np.ndarray:
    """The fingers at home (q = 0 clamped into the limits) as grey polylines; their points."""
    points = []
    for chain in hand.fingers:
        home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
        pts = chain.joint_positions(home) * MM
        ax.plot(*pts.T, color="0.45", linewidth=1.4, marker="o", markersize=2.5, zorder=5)
        points.append(pts)
    return np.vstack(points)


def plot_hulls(
    artifact: Artifact,
    output: Path,
    hands: tuple[HandKinematics, HandKinematics] | None = None,
) -> Path:
    """Draw master (left) and slave (right) hulls of every pair: solid H, faint H_s (eq. 9),
    centroid g and {G} axes on top, and with ``hands`` (master, slave) each hand at home."""
    fig = plt.figure(figsize=(14, 7.2))
    for col, side_name in enumerate(("master", "slave")):
        ax = fig.add_subplot(1, 2, col + 1, projection="3d", computed_zorder=False)
        pts = []
        for pair in artifact.pairs:
            side = pair.master if side_name == "master" else pair.slave
            _draw_side(ax, side, pair_colour(pair.finger))
            pts.append(side.scaled.vertices_m * MM)
        if hands is not None:
            pts.append(_draw_hand(ax, hands[col]))
        for pair in artifact.pairs:
            _draw_frame(ax, pair.master if side_name == "master" else pair.slave)
        if pts:
            allp = np.vstack(pts)
            centre = 0.5 * (allp.max(axis=0) + allp.min(axis=0))
            half = 0.5 * (allp.max(axis=0) - allp.min(axis=0)).max()
            ax.set_xlim(centre[0] - half, centre[0] + half)
            ax.set_ylim(centre[1] - half, centre[1] + half)
            ax.set_zlim(centre[2] - half, centre[2] + half)
            ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        name = hands[col].hand.name if hands is not None else side_name
        ax.set_title(f"{side_name}: {name}", fontsize=11, pad=2)
    handles = [
        Patch(facecolor=pair_colour(p.finger), alpha=0.6, label=f"thumb-{p.finger}")
        for p in artifact.pairs
    ]
    handles += [
        Line2D([], [], color=c, linewidth=2.2, label=f"{{G}} {a}")
        for a, c in zip("xyz", AXIS_COLOURS)
    ]
    handles.append(Line2D([], [], color="black", marker="o", linestyle="", label="centroid g"))
    if hands is not None:
        handles.append(Line2D([], [], color="0.45", marker="o", markersize=3, label="hand at home"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9, frameon=False)
    fig.suptitle(
        f"{artifact.pair_name}: contact hulls H (solid) and H_s (faint, s = "
        f"{artifact.params.scale:g}"
        + "".join(f"; {f}: {v:g}" for f, v in artifact.params.finger_scales)
        + "), centroids and {G} frames",
        fontsize=12,
    )
    fig.subplots_adjust(left=0.02, right=0.98, top=0.90, bottom=0.08, wspace=0.05)
    save_figure(fig, output, dpi=110)
    plt.close(fig)
    return output


def plot_artifact(
    artifact: Artifact, output: Path, pair_file: str | Path | None = None
) -> tuple[Path, str]:
    """:func:`plot_hulls` with both hands drawn from ``pair_file`` (default: the pair file the
    artifact was built from). Returns the figure's path and a note: empty, or why no hand is
    drawn (the recorded pair file is gone), so that the caller can say so."""
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import load_pair

    if pair_file is None:
        recorded = [i.path for i in artifact.inputs if i.role == "pair"]
        if not recorded or not Path(recorded[0]).is_file():
            where = recorded[0] if recorded else "none recorded"
            return plot_hulls(artifact, output), f"hands not drawn: pair file {where} not found"
        pair_file = recorded[0]
    pair = load_pair(pair_file)
    return plot_hulls(artifact, output, (build_hand(pair.master), build_hand(pair.slave))), ""
