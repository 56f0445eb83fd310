"""``hhm pair init``: the joint map of eq. (24) chosen from the two hands' kinematics.

Eq. (24) maps each slave joint from one master joint, ``q_s = scale * q_m[source] +
offset``. Which master joint, and with what sign, is a property of how the joints move their
fingertips, so it is chosen from that rather than by joint order (issue 11: a hand whose
chains run flexion before abduction got master abduction driving slave flexion; the shipped
Allegro pair mirrored the abduction).

- **Fingers** copy joint angles (far from the thumb the hand *shape* is kept, sec. II): each
  slave joint follows the master joint that moves the tip in the most similar direction in
  the fingers' {G} frames (x toward the palm, y along the flexion axis, z along the finger;
  :func:`hhm_cli.model.kinematics.joint_tip_directions`, one to one by the Hungarian method;
  a slave finger with fewer joints, e.g. one coupled driver, prefers the master joint that
  moves the tip most), with scale +1 or -1 by that direction's sign and the offset that maps
  home to home. An identical finger gets the identity.
- **The thumb**'s joints do not line up one to one (the seed pair's reference map is a
  permutation with a 90 deg offset), so its sources, scales and offsets are fitted by least
  squares (scipy trust-region reflective, every permutation of sources as a start, then
  single-joint source changes kept while they help):

      min  sum_t w_t | p_s(clamp(scale * q_m,t[source] + offset)) - T(p_m(q_m,t)) |^2

  with ``T`` the similarity from a hand frame made of the non-thumb fingers (origin the mean
  of their bases, axes their mean {G} axes, lengths per their mean reach) to the slave's,
  and ``w_t = exp(-d^2 / 2 sigma^2)`` on the master thumb tip's distance d to the nearest
  master fingertip sample, so that the contact regions count most. After the build,
  :mod:`hhm_cli.mapping.thumb_fit` fits it again against the Cartesian targets of the band.

Residuals (RMS and largest tip distance, mm on the slave hand) go into the file.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares, linear_sum_assignment
from scipy.spatial import cKDTree

from hhm_cli.atomic import atomic_text
from hhm_cli.errors import HandFileError, KinematicsError
from hhm_cli.model.hand_file import HANDS_DIR, ROLES, load_hand, shipped_or_path
from hhm_cli.model.kinematics import (
    FingerChain,
    HandKinematics,
    build_hand,
    home_frame_axes,
    joint_tip_directions,
)
from hhm_cli.model.pair_file import BY_ORDER_MIN_COSINE

SAMPLES = 1500
"""Master configurations per finger in the fit."""
CONTACT_SIGMA_M = 0.01
"""Width of the thumb's weighting toward the contact regions."""
SCALE_BOUND = 4.0
"""|scale| at most this: a larger one turns a master jitter into a slave jump."""


@dataclass(frozen=True)
class FittedJoint:
    slave_joint: str
    source: str | None
    """None: held at ``offset_rad`` (no master joint moves the tip alike)."""
    scale: float
    offset_rad: float


@dataclass(frozen=True)
class FingerFit:
    """The fitted map of one slave finger and how well it fits."""

    role: str
    master_role: str
    joints: tuple[FittedJoint, ...]
    rms_mm: float
    """RMS (weighted, for the thumb) distance of the joint-mapped slave tip to its target,
    on the slave hand."""
    max_mm: float
    frame: str
    """What the tips were compared in (for the file's comments)."""


@dataclass(frozen=True)
class _Frame:
    """A similarity frame: ``x_local = rotation.T @ (p - origin) / length``."""

    origin: np.ndarray
    rotation: np.ndarray
    length: float

    def local(self, points: np.ndarray) -> np.ndarray:
        return (points - self.origin) @ self.rotation / self.length


def _orthonormal(axes: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(axes)
    return u @ vt


def _finger_frame(chain: FingerChain, planes) -> _Frame:
    """{G} axes with the origin at the tip at home: the fit then compares how the joints move
    the tip away from home (the hand shape at home maps to the slave's home, as eq. 24's
    identity map does for identical fingers), not where two differently built fingers put it."""
    home = np.clip(np.zeros(chain.n_joints), chain.lower_rad, chain.upper_rad)
    return _Frame(
        chain.tip_positions(home[None])[0], home_frame_axes(chain, planes), chain.reach_m()
    )


def _hand_frame(kin: HandKinematics) -> _Frame:
    fingers = [f for f in kin.fingers if f.role != "thumb"]
    if not fingers:
        raise KinematicsError(f"hand '{kin.hand.name}' has no finger besides the thumb")
    axes = sum(home_frame_axes(f, kin.hand.finger(f.role).planes) for f in fingers)
    return _Frame(
        np.mean([f.base_origin_in_hand() for f in fingers], axis=0),
        _orthonormal(axes),
        float(np.mean([f.reach_m() for f in fingers])),
    )


class FitProblem:
    """One finger's fit: master samples, slave tip targets and weights; evaluates and fits
    candidate maps (:func:`fit_map`)."""

    def __init__(
        self,
        m_chain: FingerChain,
        s_chain: FingerChain,
        q_master: np.ndarray,
        target_m: np.ndarray,
        weights: np.ndarray | None,
    ):
        """``weights``: None (uniform: a finger, whose angles are copied, offsets mapping
        home to home) or per sample (the thumb: scales and offsets fitted)."""
        self.m, self.s = m_chain, s_chain
        self.q_m = q_master
        self.target = target_m
        self.weighted = weights is not None
        self.weights = np.sqrt(weights) if weights is not None else np.ones(len(q_master))
        self.length = s_chain.reach_m()
        self.home_m = np.clip(np.zeros(m_chain.n_joints), m_chain.lower_rad, m_chain.upper_rad)
        self.home_s = np.clip(np.zeros(s_chain.n_joints), s_chain.lower_rad, s_chain.upper_rad)

    def unpack(self, sources: Sequence[int], x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(scale, offset) per slave joint from the parameters: interleaved pairs for the
        thumb; for a finger its scales (+-1), with offsets that map home to home."""
        x = np.asarray(x, dtype=float)
        if self.weighted:
            return x[0::2], x[1::2]
        return x, self.home_s - x * self.home_m[list(sources)]

    def errors_m(self, sources: Sequence[int], scale, offset) -> np.ndarray:
        """(SAMPLES, 3) slave tip under the map ``scale * q_m[sources] + offset`` (clamped
        into the slave's limits, as the mapping clamps it) minus its target."""
        q_s = np.clip(self.q_m[:, sources] * scale + offset, self.s.lower_rad, self.s.upper_rad)
        return self.s.tip_positions(q_s) - self.target

    def residual(self, sources: Sequence[int], params: np.ndarray) -> np.ndarray:
        err = self.errors_m(sources, *self.unpack(sources, params))
        return (err * self.weights[:, None]).ravel() / self.length

    def solve(self, sources: Sequence[int], start: np.ndarray) -> tuple[np.ndarray, float]:
        n = len(sources)
        lo = np.tile([-SCALE_BOUND, -2 * math.pi], n)
        hi = np.tile([SCALE_BOUND, 2 * math.pi], n)
        sol = least_squares(
            lambda p: self.residual(sources, p),
            np.clip(start, lo + 1e-9, hi - 1e-9),
            bounds=(lo, hi),
            method="trf",
            x_scale=1.0,
            max_nfev=200,
        )
        return sol.x, float(np.sum(sol.fun**2))

    def distances_mm(self, sources, scale, offset) -> tuple[float, float]:
        """(weighted RMS, largest among samples of non-negligible weight) tip distance, mm."""
        w = self.weights**2
        d = np.linalg.norm(self.errors_m(sources, scale, offset), axis=1)
        rms = float(np.sqrt(np.sum(w * d**2) / np.sum(w)) * 1e3)
        return rms, float(d[w > 1e-3 * w.max()].max() * 1e3)


def fit_map(problem: FitProblem, m_planes=None, s_planes=None) -> tuple[list, np.ndarray]:
    """(sources, parameters) of the best map found for ``problem`` (the module docstring
    says how); :meth:`FitProblem.unpack` turns the parameters into scales and offsets."""
    m, s = problem.m, problem.s
    cos = joint_tip_directions(s, s_planes) @ joint_tip_directions(m, m_planes).T  # (n_s, n_m)
    sources = list(np.argmax(np.abs(cos), axis=1))
    unmatched: list[int] = []
    if s.n_joints < m.n_joints:
        # fewer slave joints (a coupled finger's one driver): prefer the master joint that
        # moves the tip most along the slave joint's direction (the MCP, not a distal joint
        # that happens to point a little closer)
        mid = 0.5 * (m.lower_rad + m.upper_rad)
        speed = np.linalg.norm(m.tip_jacobian(mid)[:3], axis=0)
        score = np.abs(cos) * speed / speed.max()
        rows, cols = linear_sum_assignment(-score)
        sources = [int(cols[list(rows).index(j)]) for j in range(s.n_joints)]
    else:  # one to one; extra slave joints (Shadow's palm arch) get no master joint
        rows, cols = linear_sum_assignment(-np.abs(cos))
        matched = dict(zip(rows.tolist(), cols.tolist()))
        unmatched = [j for j in range(s.n_joints) if j not in matched]
        sources = [matched.get(j, sources[j]) for j in range(s.n_joints)]

    def start_for(src):
        start = []
        for j, i in enumerate(src):
            sign = 1.0 if cos[j, i] >= 0 else -1.0
            span_m = m.upper_rad[i] - m.lower_rad[i]
            span_s = s.upper_rad[j] - s.lower_rad[j]
            if problem.weighted:
                scale = sign * (span_s / span_m if span_m > 0 else 1.0)
                lo_m = m.lower_rad[i] if sign > 0 else m.upper_rad[i]
                start += [scale, s.lower_rad[j] - scale * lo_m]
            else:
                start.append(sign)
        return np.array(start)

    if not problem.weighted:  # a finger: sources and signs from the tip directions, angles copied
        signs = start_for(sources)
        # held at home (scale 0): a slave joint left over when the slave finger has more
        # joints, or one that no master joint moves alike (the by-order check's threshold)
        for j, i in enumerate(sources):
            if (s.n_joints > m.n_joints and j in unmatched) or abs(cos[j, i]) < BY_ORDER_MIN_COSINE:
                signs[j] = 0.0
        return sources, signs
    params, cost = problem.solve(sources, start_for(sources))
    if s.n_joints <= m.n_joints:
        # the thumb: its joints do not line up one to one (the seed pair's reference map is
        # a permutation with an offset), so every permutation of sources is a start
        for perm in itertools.permutations(range(m.n_joints), s.n_joints):
            p, c = problem.solve(list(perm), start_for(perm))
            if c < cost:
                sources, params, cost = list(perm), p, c
    improved = True
    while improved:  # single-joint source changes, kept while they lower the residual
        improved = False
        for j, i in itertools.product(range(s.n_joints), range(m.n_joints)):
            if sources[j] == i:
                continue
            trial = list(sources)
            trial[j] = i
            start = params.copy()
            start[2 * j : 2 * j + 2] = start_for(trial)[2 * j : 2 * j + 2]
            p, c = problem.solve(trial, start)
            if c < cost * (1 - 1e-6):
                sources, params, cost, improved = trial, p, c, True
    return sources, params


def fit_pair(
    master: HandKinematics,
    slave: HandKinematics,
    finger_map: dict[str, str],
    seed: int = 0,
) -> list[FingerFit]:
    """The fitted joint map of every slave finger (see the module docstring)."""
    fits = []
    for s_role in slave.hand.roles:
        m_role = finger_map[s_role]
        problem, frame = _problem(master, slave, s_role, m_role, seed)
        planes = (master.hand.finger(m_role).planes, slave.hand.finger(s_role).planes)
        sources, params = fit_map(problem, *planes)
        m_chain, s_chain = problem.m, problem.s
        scale, offset = problem.unpack(sources, params)
        rms, largest = problem.distances_mm(sources, scale, offset)
        fits.append(
            FingerFit(
                role=s_role,
                master_role=m_role,
                joints=tuple(
                    FittedJoint(
                        s_chain.joint_names[j],
                        m_chain.joint_names[i] if scale[j] != 0.0 else None,
                        float(scale[j]),
                        float(offset[j]),
                    )
                    for j, i in enumerate(sources)
                ),
                rms_mm=rms,
                max_mm=largest,
                frame=frame,
            )
        )
    return fits


def _mapped(m_frame: _Frame, s_frame: _Frame, points: np.ndarray) -> np.ndarray:
    """Master points taken to the slave hand by the similarity of the two frames."""
    return s_frame.origin + (m_frame.local(points) * s_frame.length) @ s_frame.rotation.T


def _problem(master, slave, s_role: str, m_role: str, seed: int):
    """The fit problem of one slave finger and what its tips are compared in."""
    m_chain, s_chain = master.finger(m_role), slave.finger(s_role)
    rng = np.random.default_rng(seed)
    q_m = rng.uniform(m_chain.lower_rad, m_chain.upper_rad, (SAMPLES, m_chain.n_joints))
    tips = m_chain.tip_positions(q_m)
    if s_role != "thumb":
        m_frame = _finger_frame(m_chain, master.hand.finger(m_role).planes)
        s_frame = _finger_frame(s_chain, slave.hand.finger(s_role).planes)
        problem = FitProblem(m_chain, s_chain, q_m, _mapped(m_frame, s_frame, tips), None)
        return problem, "in each finger's {G} frame, lengths per reach"
    finger_tips = np.vstack(
        [
            f.tip_positions(rng.uniform(f.lower_rad, f.upper_rad, (4000, f.n_joints)))
            for f in master.fingers
            if f.role != "thumb"
        ]
    )
    d, _ = cKDTree(finger_tips).query(tips)
    weights = np.exp(-0.5 * (d / CONTACT_SIGMA_M) ** 2)
    target = _mapped(_hand_frame(master), _hand_frame(slave), tips)
    problem = FitProblem(m_chain, s_chain, q_m, target, weights)
    return problem, "relative to the fingers, weighted toward the contact regions"


@dataclass(frozen=True)
class PairFit:
    """A fitted pair, ready to be written: its hands, finger map and per-finger fits."""

    master_path: Path
    slave_path: Path
    finger_map: dict[str, str]
    fits: tuple[FingerFit, ...]
    notes: tuple[str, ...] = ()
    """Comment lines written under the fits (e.g. the thumb's band refit)."""
    settings_text: str = ""
    """The ``build:`` and ``mapping:`` sections, verbatim with their comments
    (:func:`read_settings`), written after the joint map."""


def fit_files(
    master_path: str | Path, slave_path: str | Path, finger_map: dict[str, str] | None = None
) -> PairFit:
    """Fit the joint map of two hand files (see the module docstring)."""
    master = build_hand(load_hand(master_path))
    slave = build_hand(load_hand(slave_path))
    if finger_map is None:
        missing = [r for r in slave.hand.roles if r not in master.hand.roles]
        if missing:
            raise KinematicsError(
                f"the master has no finger for slave roles {missing}; give --finger ROLE=ROLE"
            )
        finger_map = {r: r for r in slave.hand.roles}
    for s_role, m_role in finger_map.items():
        if s_role not in slave.hand.roles or m_role not in master.hand.roles:
            raise KinematicsError(
                f"--finger {s_role}={m_role}: roles are {', '.join(ROLES)}; the slave has "
                f"{', '.join(slave.hand.roles)}, the master {', '.join(master.hand.roles)}"
            )
    missing = [r for r in slave.hand.roles if r not in finger_map]
    if missing:
        raise KinematicsError(f"--finger: slave fingers {missing} follow no master finger")
    fits = tuple(fit_pair(master, slave, finger_map))
    return PairFit(Path(master_path), Path(slave_path), dict(finger_map), fits)


def _reference(hand_path: Path, output: Path) -> str:
    """How a written pair names a hand: a shipped one by name (the pair then works from any
    folder, whichever checkout it was written in), any other by its path from the pair."""
    from hhm_cli.model.hand_file import shipped_hand_names

    resolved = hand_path.resolve()
    if resolved.parent == HANDS_DIR.resolve() and resolved.stem in shipped_hand_names():
        return resolved.stem
    return os.path.relpath(resolved, output.parent.resolve())


def write_pair(fit: PairFit, output: str | Path, name: str | None = None) -> Path:
    """Write a fitted pair as a pair file (atomically), the residuals as comments."""
    output = Path(output)
    rel = {
        k: _reference(p, output)
        for k, p in (("master", fit.master_path), ("slave", fit.slave_path))
    }
    lines = [
        "# Written by `hhm pair init`: the joint map of eq. (24) fitted from both hands'",
        "# kinematics (hhm_cli/model/pair_init.py says how). Residuals: RMS / largest distance",
        "# of the joint-mapped slave tip to its target, on the slave hand.",
        f"name: {name or output.stem}",
        f"master: {rel['master']}",
        f"slave: {rel['slave']}",
        "angle_unit: deg",
        "fingers: {" + ", ".join(f"{s}: {m}" for s, m in fit.finger_map.items()) + "}",
        "joint_map:",
    ]
    for finger in fit.fits:
        lines.append(
            f"  # {finger.role} <- master {finger.master_role}: fit RMS {finger.rms_mm:.2f} mm, "
            f"largest {finger.max_mm:.2f} mm ({finger.frame})"
        )
        for j in finger.joints:
            if j.source is None:
                lines.append(
                    f"  '{j.slave_joint}': {{offset: {math.degrees(j.offset_rad):.4f}}}  "
                    f"# held: no master joint moves the tip alike"
                )
                continue
            lines.append(
                f"  '{j.slave_joint}': {{source: '{j.source}', scale: {j.scale:.6g}, "
                f"offset: {math.degrees(j.offset_rad):.4f}}}"
            )
    lines += [f"# {n}" for n in fit.notes]
    if fit.settings_text:
        lines.append(fit.settings_text.rstrip("\n"))
    with atomic_text(output) as fh:
        fh.write("\n".join(lines) + "\n")
    return output


SETTINGS_SECTIONS = ("build", "mapping")
DEFAULT_SETTINGS = "default"
"""What ``hhm pair init`` writes without ``--settings``: ``hands/settings/default.yaml``, the
settings that work on hands nobody tuned them for (its header has the measurements)."""
PAPER_SETTINGS = "paper"
"""No ``build``/``mapping`` sections: the pair file's own defaults, the paper's values where
it gives them (s = 1.2 of eq. 9, the model's limits) and hhm's elsewhere."""


def settings_dir() -> Path:
    """``hands/settings``: the shipped settings files."""
    return HANDS_DIR / "settings"


def settings_names() -> tuple[str, ...]:
    """The names ``--settings`` takes besides a file: ``paper`` and the shipped files."""
    return (PAPER_SETTINGS, *sorted(p.stem for p in settings_dir().glob("*.yaml")))


def settings_file(ref: str | Path | None) -> Path | None:
    """The settings file a ``--settings`` value names: a shipped one by name, ``paper`` for
    none, or a path (a value with a folder or ending in .yaml); None gives the default."""
    ref = DEFAULT_SETTINGS if ref is None else str(ref)
    if ref == PAPER_SETTINGS:
        return None
    try:
        return shipped_or_path(ref, settings_dir(), settings_names(), "settings file")
    except ValueError as exc:
        raise HandFileError(ref, "", str(exc)) from None


def read_settings(path: str | Path) -> str:
    """The text of a settings file for ``hhm pair init --settings``: YAML with only the pair
    file's ``build`` and ``mapping`` sections, kept verbatim (comments included) so that the
    reasons for each setting travel into the pair file. Their values are validated with the
    written pair (:func:`hhm_cli.model.pair_file.load_pair`), before any build."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        doc = yaml.safe_load(text)
    except OSError as exc:
        raise HandFileError(path, "", f"cannot read: {exc.strerror or exc}") from exc
    except yaml.YAMLError as exc:
        raise HandFileError(path, "", f"not valid YAML: {str(exc).splitlines()[0]}") from exc
    if doc is None:
        return ""
    if not isinstance(doc, dict):
        raise HandFileError(path, "", f"expected a mapping of {', '.join(SETTINGS_SECTIONS)}")
    unknown = [k for k in doc if k not in SETTINGS_SECTIONS]
    if unknown:
        raise HandFileError(
            path,
            str(unknown[0]),
            f"unknown key (a settings file holds only: {', '.join(SETTINGS_SECTIONS)})",
        )
    return text
