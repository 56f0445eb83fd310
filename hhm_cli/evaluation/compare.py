"""Reproduce the paper's evaluation (sec. III, Figs. 6-7): the hybrid mapping against the
direct joint [8], direct Cartesian [6] and virtual-object [12] mappings on a motion.

Every frame belongs to a sub-motion (the finger the thumb moves toward). Both errors of
:mod:`hhm_cli.evaluation.metrics` are split into frames *inside* the sub-motion pair's master
scaled hull
(``f > 0``, where the hybrid mapping differs from the joint mapping) and *outside* it, as
Fig. 7 does, and summarised by median and quartiles. Figures (matplotlib, no display): the
hybrid's slave fingertip positions and gains over time (Fig. 6), box plots per sub-motion
(Fig. 7), and, for the gestures and grasps of Figs. 8-9, master and slave stick figures.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import yaml

from hhm_cli.atomic import atomic_text, save_figure
from hhm_cli.evaluation.baselines.cartesian import CartesianMapping
from hhm_cli.evaluation.baselines.joint import JointMapping
from hhm_cli.evaluation.baselines.virtual_object import VirtualObjectMapping
from hhm_cli.evaluation.metrics import distance_error_mm, shape_error_rad, tip_distance_m
from hhm_cli.mapping.mapper import BatchResult, HybridMapper

POSES = Path(__file__).resolve().parents[1] / "data" / "poses.yaml"
METHOD_ORDER = ("joint", "cartesian", "virtual_object", "hybrid")
LABELS = {
    "joint": "direct joint [8]",
    "cartesian": "direct Cartesian [6]",
    "virtual_object": "virtual object [12]",
    "hybrid": "hybrid (this paper)",
}
COLOURS = {
    "joint": "tab:blue",
    "cartesian": "tab:red",
    "virtual_object": "goldenrod",
    "hybrid": "tab:purple",
}
ProgressFn = Callable[[str, float], None]


@dataclass(frozen=True)
class SummaryRow:
    """Median and quartiles of both errors for one sub-motion, method and region."""

    submotion: str
    method: str
    region: str
    frames: int
    shape_median_rad: float
    shape_q1_rad: float
    shape_q3_rad: float
    distance_median_mm: float
    distance_q1_mm: float
    distance_q3_mm: float
    distance_min_mm: float


@dataclass(frozen=True)
class Comparison:
    """All methods on one motion."""

    q_master: np.ndarray
    submotion: tuple[str, ...]
    """Per frame, the master finger the thumb moves toward."""
    q_slave: dict[str, np.ndarray]
    shape_rad: dict[str, np.ndarray]
    distance_mm: dict[str, np.ndarray]
    inside: np.ndarray
    """(N,) the sub-motion pair's master tips are within its scaled hull (f > 0)."""
    hybrid: BatchResult
    rows: tuple[SummaryRow, ...]
    hybrid_tips_m: dict[str, np.ndarray]
    """Slave fingertip trajectories (N, 3) of the hybrid output, per slave finger."""


def nearest_finger_labels(mapper: HybridMapper, q_master: np.ndarray) -> tuple[str, ...]:
    """For a motion without labels: the master finger whose tip is nearest the thumb tip."""
    fingers = [r for r in mapper.master.hand.roles if r != "thumb"]
    dist = np.stack([tip_distance_m(mapper.master, q_master, f) for f in fingers])
    return tuple(fingers[i] for i in np.argmin(dist, axis=0))


def run_comparison(
    mapper: HybridMapper,
    q_master: np.ndarray,
    submotion: tuple[str, ...] | None = None,
    progress: ProgressFn | None = None,
) -> Comparison:
    """Map ``q_master`` with every method and compute both errors per frame."""
    pair = mapper.pair
    labels = submotion or nearest_finger_labels(mapper, q_master)
    methods = {
        "joint": JointMapping(mapper.joint_map),
        "cartesian": CartesianMapping(pair, mapper.master, mapper.slave, mapper.joint_map),
        "virtual_object": VirtualObjectMapping(pair, mapper.master, mapper.slave, mapper.joint_map),
    }
    q_slave: dict[str, np.ndarray] = {}
    for n, (name, method) in enumerate(methods.items()):
        if progress:
            progress("compare: baselines", n / (len(methods) + 1))
        q_slave[name] = method.map_batch(q_master)
    hybrid = mapper.map_batch(q_master)
    q_slave["hybrid"] = hybrid.q_slave
    if progress:
        progress("compare: baselines", 1.0)
    slave_of = {m: s for s, m in pair.finger_map.items()}
    labels_arr = np.array(labels)
    shape = {m: shape_error_rad(q, q_master, mapper.joint_map) for m, q in q_slave.items()}
    distance = {m: np.full(len(q_master), np.nan) for m in q_slave}
    inside = np.zeros(len(q_master), dtype=bool)
    for finger in dict.fromkeys(labels):
        rows = labels_arr == finger
        s_finger = slave_of.get(finger)
        for m, q in q_slave.items():
            distance[m][rows] = distance_error_mm(
                mapper.master, mapper.slave, q_master[rows], q[rows], finger, s_finger
            )
        if s_finger in hybrid.pairs:
            inside[rows] = hybrid.f[rows, hybrid.pairs.index(s_finger)] > 0.0
    rows_out = summarise(labels, shape, distance, inside)
    tips = {
        f.role: f.tip_positions(hybrid.q_slave[:, mapper.slave.slices[f.role]])
        for f in mapper.slave.fingers
    }
    return Comparison(
        q_master, tuple(labels), q_slave, shape, distance, inside, hybrid, rows_out, tips
    )


def _quartiles(values: np.ndarray) -> tuple[float, float, float]:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return (math.nan,) * 3
    q1, med, q3 = np.percentile(values, [25, 50, 75])
    return float(med), float(q1), float(q3)


def summarise(labels, shape, distance, inside) -> tuple[SummaryRow, ...]:
    labels_arr = np.array(labels)
    out = []
    for finger in dict.fromkeys(labels):
        for region, mask in (("inside", inside), ("outside", ~inside)):
            sel = (labels_arr == finger) & mask
            if not sel.any():
                continue
            for m in METHOD_ORDER:
                s_med, s_q1, s_q3 = _quartiles(shape[m][sel])
                d_med, d_q1, d_q3 = _quartiles(distance[m][sel])
                d = distance[m][sel]
                d_min = float(np.nanmin(d)) if np.isfinite(d).any() else math.nan
                out.append(
                    SummaryRow(
                        finger,
                        m,
                        region,
                        int(sel.sum()),
                        s_med,
                        s_q1,
                        s_q3,
                        d_med,
                        d_q1,
                        d_q3,
                        d_min,
                    )
                )
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Report:
    files: tuple[Path, ...]


def _fmt(v: float, digits: int = 3) -> str:
    return "—" if not math.isfinite(v) else f"{v:.{digits}f}"


def write_report(result: Comparison, out_dir: Path, title: str) -> Report:
    """summary.md, summary.csv, fig6_tips_and_gains.png, fig7_errors.png in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [
        _write_csv(result, out_dir / "summary.csv"),
        _write_md(result, out_dir / "summary.md", title),
        _fig6(result, out_dir / "fig6_tips_and_gains.png", title),
        _fig7(result, out_dir / "fig7_errors.png", title),
    ]
    return Report(tuple(files))


def _write_csv(result: Comparison, path: Path) -> Path:
    fields = list(SummaryRow.__dataclass_fields__)
    with atomic_text(path) as fh:
        writer = csv.writer(fh)
        writer.writerow(fields)
        for row in result.rows:
            writer.writerow([getattr(row, f) for f in fields])
    return path


def _write_md(result: Comparison, path: Path, title: str) -> Path:
    lines = [
        f"# {title}",
        "",
        f"{len(result.q_master)} master frames. Errors per sub-motion (the finger the thumb "
        "moves toward), split into frames inside and outside that pair's master scaled hull. "
        "Median [q1, q3]; shape error in rad, thumb-finger distance error in mm.",
        "",
        "| sub-motion | region | frames | method | shape error (rad) | distance error (mm) "
        "| min distance error (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        lines.append(
            f"| {r.submotion} | {r.region} | {r.frames} | {LABELS[r.method]} | "
            f"{_fmt(r.shape_median_rad)} [{_fmt(r.shape_q1_rad)}, {_fmt(r.shape_q3_rad)}] | "
            f"{_fmt(r.distance_median_mm, 2)} [{_fmt(r.distance_q1_mm, 2)}, "
            f"{_fmt(r.distance_q3_mm, 2)}] | {_fmt(r.distance_min_mm, 3)} |"
        )
    with atomic_text(path) as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def _fig6(result: Comparison, path: Path, title: str) -> Path:
    gains = result.hybrid
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    frames = np.arange(len(result.q_master))
    for axis, label in enumerate("xyz"):
        ax = axes[axis]
        for role, pos in result.hybrid_tips_m.items():
            ax.plot(frames, pos[:, axis] * 1e3, label=role, linewidth=1)
        ax.set_ylabel(f"{label} [mm]")
    axes[0].legend(ncol=5, fontsize=8, loc="upper right")
    for j, pair in enumerate(gains.pairs):
        axes[3].plot(frames, gains.k[:, j], label=f"k thumb-{pair}")
    axes[3].set_ylabel("gain k")
    axes[3].set_xlabel("frame")
    axes[3].legend(ncol=4, fontsize=8, loc="upper right")
    fig.suptitle(f"{title}: slave fingertip positions and gains (hybrid mapping, cf. Fig. 6)")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    return path


def _fig7(result: Comparison, path: Path, title: str) -> Path:
    fingers = list(dict.fromkeys(result.submotion))
    fig, axes = plt.subplots(2, len(fingers), figsize=(3.4 * len(fingers), 7), squeeze=False)
    labels_arr = np.array(result.submotion)
    for c, finger in enumerate(fingers):
        for r, (metric, unit) in enumerate(
            ((result.shape_rad, "shape error [rad]"), (result.distance_mm, "distance error [mm]"))
        ):
            ax = axes[r, c]
            data, colours, ticks = [], [], []
            for region, mask in (("out", ~result.inside), ("in", result.inside)):
                sel = (labels_arr == finger) & mask
                for m in METHOD_ORDER:
                    values = metric[m][sel]
                    data.append(values[np.isfinite(values)] if sel.any() else np.array([]))
                    colours.append(COLOURS[m])
                    ticks.append(region)
            box = ax.boxplot(
                [d if d.size else np.array([np.nan]) for d in data],
                patch_artist=True,
                showfliers=False,
            )
            for patch, colour in zip(box["boxes"], colours):
                patch.set_facecolor(colour)
                patch.set_alpha(0.6)
            ax.set_xticks(range(1, len(ticks) + 1), ticks, fontsize=7)
            if c == 0:
                ax.set_ylabel(unit)
            if r == 0:
                ax.set_title(f"thumb-{finger}")
    handles = [plt.Rectangle((0, 0), 1, 1, color=COLOURS[m], alpha=0.6) for m in METHOD_ORDER]
    fig.legend(handles, [LABELS[m] for m in METHOD_ORDER], loc="lower center", ncol=4)
    fig.suptitle(f"{title}: errors outside / inside the master scaled hull (cf. Fig. 7)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------
# Poses (Figs. 8-9)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PoseRow:
    pose: str
    kind: str
    pinch_finger: str
    """The finger nearest the master thumb in this pose (its distance error is reported)."""
    method: str
    shape_rad: float
    distance_mm: float


def load_poses(mapper: HybridMapper) -> dict[str, tuple[str, np.ndarray]]:
    """name -> (kind, master joint vector) from ``data/poses.yaml``."""
    doc = yaml.safe_load(POSES.read_text(encoding="utf-8"))
    scale = math.pi / 180.0 if doc.get("angle_unit") == "deg" else 1.0
    out = {}
    for name, spec in doc["poses"].items():
        q = np.zeros(len(mapper.master_joint_names))
        q[mapper.master.slices["thumb"]] = np.radians([-90, 0, 0, 0])
        for role in mapper.master.hand.roles:
            if role in spec:
                q[mapper.master.slices[role]] = np.array(spec[role], dtype=float) * scale
        out[name] = (spec["kind"], q)
    return out


def run_poses(mapper: HybridMapper, out_dir: Path) -> tuple[list[PoseRow], list[Path]]:
    """Errors per pose and method, and one master/slave stick-figure PNG per pose."""
    poses = load_poses(mapper)
    q = np.array([v[1] for v in poses.values()])
    result = run_comparison(mapper, q, nearest_finger_labels(mapper, q))
    rows = []
    for i, (name, (kind, _)) in enumerate(poses.items()):
        for m in METHOD_ORDER:
            rows.append(
                PoseRow(
                    name,
                    kind,
                    result.submotion[i],
                    m,
                    float(result.shape_rad[m][i]),
                    float(result.distance_mm[m][i]),
                )
            )
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [_draw_pose(mapper, name, q[i], result, i, out_dir) for i, name in enumerate(poses)]
    md = [
        "# Gestures and grasps (cf. Figs. 8-9)",
        "",
        "| pose | kind | nearest finger | method | shape error (rad) | distance error (mm) |",
        "|---|---|---|---|---|---|",
    ]
    md += [
        f"| {r.pose} | {r.kind} | {r.pinch_finger} | {LABELS[r.method]} | "
        f"{r.shape_rad:.3f} | {_fmt(r.distance_mm, 2)} |"
        for r in rows
    ]
    with atomic_text(out_dir / "poses.md") as fh:
        fh.write("\n".join(md) + "\n")
    files.append(out_dir / "poses.md")
    return rows, files


def _draw_pose(
    mapper: HybridMapper, name: str, q_m: np.ndarray, result: Comparison, i: int, out_dir: Path
) -> Path:
    fig = plt.figure(figsize=(12, 4))
    panels = [("master", mapper.master, q_m)] + [
        (m, mapper.slave, result.q_slave[m][i]) for m in ("joint", "hybrid")
    ]
    for c, (label, hand, q) in enumerate(panels):
        ax = fig.add_subplot(1, 3, c + 1, projection="3d")
        for chain in hand.fingers:
            pts = chain.joint_positions(q[hand.slices[chain.role]]) * 1e3
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], marker="o", markersize=2)
        ax.set_title(label if label == "master" else f"slave: {LABELS[label]}")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z [mm]")
        ax.set_box_aspect((1, 1, 1))
    fig.suptitle(f"{name} (shape error: hybrid {result.shape_rad['hybrid'][i]:.3f} rad)")
    fig.tight_layout()
    path = out_dir / f"pose_{name}.png"
    save_figure(fig, path, dpi=90)
    plt.close(fig)
    return path
