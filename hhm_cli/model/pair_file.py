"""Master-slave pair files: YAML in, a validated :class:`PairSpec` out.

A *pair file* names a master and a slave hand file, which slave finger follows which master
finger, the joint mapping of eq. (24), the build parameters (granularity d and hull scale s,
section III) and the online mapping's. Checking the joint map needs every joint name, and a
model finger's joints come from its URDF/MJCF, so this module sits above
:mod:`hhm_cli.model.kinematics` (hand files sit below it): data flows one way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hhm_cli.errors import BuildError
from hhm_cli.model.hand_file import (
    ANGLE_UNITS,
    HANDS_DIR,
    ROLES,
    Hand,
    KeyContext,
    given_hand_path,
    hand_reference,
    join_key,
    load_hand,
    read_yaml_file,
)
from hhm_cli.model.kinematics import build_hand, joint_tip_directions, resolve_hand_joints
from hhm_cli.model.weights import DEFAULT_ORIENTATION_WEIGHT, DEFAULT_POSTURE_WEIGHT

BY_ORDER_MIN_COSINE = 0.5
"""The by-order default pairs slave joint i with master joint i only if they move their tips
within 60 deg of the same direction in the fingers' {G} frames (cosine at least this);
otherwise the pair file must say (issue 11: by order, one hand's abduction drove another's
flexion, without a word)."""

DEFAULT_PAIR_FILE = HANDS_DIR / "paradigmatic_ubhand.yaml"
MAX_SCALE = 10.0
"""Largest hull scale s of eq. (9): beyond it H_s covers the whole hand (the paper uses 1.2)."""
MAX_PINCH_ROUNDS = 50
"""Most pinch rounds a pair file may ask for (``mapping.pinch_rounds``)."""
SEPARATIONS: tuple[str, ...] = ("scaled", "kept")
"""``mapping.separation``: see :attr:`MappingParams.separation`."""
PINCH_CLOSURES: tuple[str, ...] = ("rounds", "joint")
"""``mapping.pinch_closure``: see :attr:`MappingParams.pinch_closure`."""


@dataclass(frozen=True)
class JointMapEntry:
    """Eq. (24) for one slave joint: ``q_slave = scale * q_master[source] + offset``.

    ``source`` None means the slave joint is held at ``offset_rad``.
    """

    slave_joint: str
    source: str | None
    scale: float
    offset_rad: float


@dataclass(frozen=True)
class BuildParams:
    """Offline build parameters (section III): granularity d, hull scale s, sampling step."""

    granularity_m: float = 0.001
    """d of eq. (4)."""
    scale: float = 1.2
    """s of eq. (9)."""
    tip_step_m: float = 0.003
    """Largest tip displacement of one joint step of the forward sampling (docs/build.md)."""
    master_limit_margin_rad: float = 0.0
    """Widening of every master joint range for the master workspaces only: real operators
    (and the authors' own test motion) exceed a hand model's limits when they pinch."""
    finger_scales: tuple[tuple[str, float], ...] = ()
    """(slave finger, s) for the pairs whose band is not ``scale`` wide. The band must carry
    the slave from its joint map to the pinch, and how far that is differs by pair: the seed
    pair's reference thumb map holds the thumb's first joint at 0, and a little pinch needs it
    near 94 deg, an index pinch far less (docs/mapping.md, "A wider band for one pair")."""

    def scale_of(self, finger: str) -> float:
        """s of eq. (9) for the pair of slave finger ``finger``."""
        return dict(self.finger_scales).get(finger, self.scale)

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {
            "granularity_m": self.granularity_m,
            "scale": self.scale,
            "tip_step_m": self.tip_step_m,
            "master_limit_margin_rad": self.master_limit_margin_rad,
        }
        if self.finger_scales:  # only then: artifacts of pairs without it keep their hash
            out["finger_scales"] = dict(self.finger_scales)
        return out


@dataclass(frozen=True)
class MappingParams:
    """Online mapping and IK parameters (section II-B, footnote 2)."""

    orientation_weight: float = DEFAULT_ORIENTATION_WEIGHT
    """Weight of the orientation residual relative to the length-normalised position one."""
    thumb_orientation_weight: float | None = None
    """The thumb's own orientation weight (None: ``orientation_weight``). The fingers' tip
    frames agree between the hands where the joint map copies them (0.00 deg on the seed
    pair), so their orientation input is one they can meet; the thumb's need not be (96 deg on
    the seed pair, whose reference thumb map does not copy the thumb), and a weight that
    steadies the fingers can swing the thumb (docs/mapping.md)."""
    posture_weight: float = DEFAULT_POSTURE_WEIGHT
    """Weight pulling the IK toward the joint-mapped configuration; keeps it unique."""
    orientation: str = "slerp"
    """Orientation input in the transition band: 'slerp' (from the joint map's tip rotation to
    the mapped one by k, the default) or 'switch' (eqs. 18-19 literally: the mapped rotation as
    soon as k > 0)."""
    priority: str = "weighted"
    """'weighted' (soft position priority, the default) or 'strict' (orientation and posture
    only in the position's null space, :mod:`hhm_cli.model.ik`); docs/mapping.md says why
    the default is still weighted."""
    max_iterations: int = 60
    tolerance_rad: float = 1e-10
    transition: str = "radial"
    """'radial' (continuous, default) or 'rbf' (the paper's RBF of eq. 10), docs/build.md."""
    pull_into_slave_hull: bool = False
    """Pull Cartesian targets outside the slave hull onto it (see frames.CartesianMap). Off
    by default: it moves the thumb's and the finger's targets by different amounts, which
    in a transition band distorts the pinch distance (docs/mapping.md)."""
    separation: str = "scaled"
    """The thumb-finger separation of a pair's Cartesian targets: 'scaled' (eq. 23: every
    position about g_S by b, the separation too, the default) or 'kept' (eq. 23 for the
    midpoint of the two master tips, the tips placed about it at the master's own separation,
    rotated into {S_G}: a 5 mm gap on the human hand is 5 mm on the robot hand whatever b;
    docs/mapping.md "Separation")."""
    pinch_rounds: int = 1
    """Where the pinching pair's k is above 0.5: after the thumb's miss has moved the target of
    the finger it pinches with, the thumb is solved again toward the finger's reached tip,
    then the finger again, up to this many rounds (alternating projections onto the two tips'
    workspaces, docs/mapping.md "Pinch rounds"); 0: one pass, thumb first."""
    pinch_closure: str = "rounds"
    """How the pinching pair's remaining gap is closed where its k is above 0.5: 'rounds'
    (the pinch rounds alone, as many as ``pinch_rounds``) or 'joint' (after the blends, both
    chains together to the configuration nearest the one-pass answer whose tips' gap is that
    of their eq. (16) targets, by the same weight, linear in f: a projection, so it does not
    depend on the path; docs/mapping.md "Pinch closure")."""


@dataclass(frozen=True)
class PairSpec:
    """A validated master-slave pair file: both hands, finger and joint correspondence."""

    name: str
    path: Path
    master: Hand
    slave: Hand
    finger_map: Mapping[str, str]
    """slave role -> master role."""
    joint_map: tuple[JointMapEntry, ...]
    """One entry per slave joint, in the slave joint order."""
    build: BuildParams
    mapping: MappingParams

    @property
    def source_files(self) -> tuple[Path, ...]:
        return (self.path, *self.master.source_files, *self.slave.source_files)


# --------------------------------------------------------------------------------------------
# Pair files
# --------------------------------------------------------------------------------------------


def load_pair(
    path: str | Path, resolve_joints: bool = True, master: str | Path | None = None
) -> PairSpec:
    """Load and validate a master-slave pair file and both hands it names.

    Args:
        path: The YAML pair file.
        resolve_joints: Build the model fingers' joint lists (needs Pinocchio) so the joint map
            can be checked against real joint names. Leave True except in tooling that only
            lists files.
        master: A master hand file in place of the one the pair file names (an operator's,
            from ``hhm calibrate``): the pair is checked against it as if it named it.

    Returns:
        The validated pair; the joint map has exactly one entry per slave joint.

    Raises:
        HandFileError: Naming file and key for any problem.
    """
    path = Path(path).resolve()
    ctx = KeyContext(path)
    doc = ctx.mapping(
        read_yaml_file(path),
        "",
        required=("name", "master", "slave"),
        optional=("description", "angle_unit", "fingers", "joint_map", "build", "mapping"),
    )
    name = ctx.string(doc["name"], "name")
    ang = ANGLE_UNITS[ctx.choice(doc.get("angle_unit", "rad"), "angle_unit", tuple(ANGLE_UNITS))]
    refs = {}
    for key in ("master", "slave"):
        try:
            refs[key] = hand_reference(ctx.string(doc[key], key), path.parent)
        except ValueError as exc:
            raise ctx.fail(key, str(exc)) from None
    if master is not None:  # --master: a shipped hand by name, or a path
        refs["master"] = given_hand_path(master)
    master = load_hand(refs["master"])
    slave = load_hand(refs["slave"])
    if resolve_joints:  # the model fingers' joints, so the joint map is checked by name
        master = resolve_hand_joints(master)
        slave = resolve_hand_joints(slave)

    finger_map = _finger_map(ctx, doc.get("fingers"), master, slave)
    joint_map = _joint_map(ctx, doc.get("joint_map", {}), master, slave, finger_map, ang)
    if resolve_joints:
        _check_by_order(ctx, doc.get("joint_map") or {}, master, slave, finger_map)
    fingers = tuple(r for r in slave.roles if r != "thumb")  # in hand order, for the message
    build = _build_params(ctx, doc.get("build", {}), ang, fingers)
    mapping = _mapping_params(ctx, doc.get("mapping", {}))
    return PairSpec(
        name=name,
        path=path,
        master=master,
        slave=slave,
        finger_map=finger_map,
        joint_map=joint_map,
        build=build,
        mapping=mapping,
    )


def _finger_map(ctx: KeyContext, raw: Any, master: Hand, slave: Hand) -> dict[str, str]:
    if raw is None:
        missing = [r for r in slave.roles if r not in master.roles]
        if missing:
            raise ctx.fail("fingers", f"master has no finger for slave roles {missing}; map them")
        return {r: r for r in slave.roles}
    spec = ctx.mapping(raw, "fingers", optional=ROLES)
    out: dict[str, str] = {}
    for s_role, m_role in spec.items():
        key = f"fingers.{s_role}"
        if s_role not in slave.roles:
            raise ctx.fail(key, f"slave hand has no '{s_role}' (has: {', '.join(slave.roles)})")
        if m_role not in master.roles:
            raise ctx.fail(key, f"master hand has no '{m_role}' (has: {', '.join(master.roles)})")
        out[s_role] = m_role
    unmapped = [r for r in slave.roles if r not in out]
    if unmapped:
        raise ctx.fail(
            f"fingers.{unmapped[0]}",
            f"missing key: every slave finger follows a master finger "
            f"(master fingers: {', '.join(master.roles)})",
        )
    if out.get("thumb") != "thumb":
        raise ctx.fail("fingers.thumb", "the slave thumb must follow the master thumb")
    return out


def _joint_map(
    ctx: KeyContext,
    raw: Any,
    master: Hand,
    slave: Hand,
    finger_map: Mapping[str, str],
    ang: float,
) -> tuple[JointMapEntry, ...]:
    slave_names = [j.name for f in slave.fingers for j in f.joints]
    master_names = [j.name for f in master.fingers for j in f.joints]
    spec = ctx.mapping(raw, "joint_map", optional=tuple(raw) if isinstance(raw, dict) else ())
    for k in spec:
        if isinstance(k, (int, float)) and not isinstance(k, bool):
            raise ctx.fail(f"joint_map.{k}", f"{k!r} is a number in YAML; quote the name: '{k}'")
        if k not in slave_names:
            raise ctx.fail(
                f"joint_map.{k}",
                f"not a slave joint (slave joints: {', '.join(slave_names)})",
            )
    entries: list[JointMapEntry] = []
    for s_finger in slave.fingers:
        m_role = finger_map.get(s_finger.role)
        m_finger = master.finger(m_role) if m_role else None
        for idx, joint in enumerate(s_finger.joints):
            key = f"joint_map.{joint.name}"
            if joint.name in spec:
                js = ctx.mapping(spec[joint.name], key, optional=("source", "scale", "offset"))
                source = js.get("source")
                if source is not None:
                    source = ctx.name(source, join_key(key, "source"))
                    if source not in master_names:
                        raise ctx.fail(
                            join_key(key, "source"),
                            f"'{source}' is not a master joint "
                            f"(master joints: {', '.join(master_names)})",
                        )
                scale = ctx.number(js.get("scale", 1.0), join_key(key, "scale"))
                offset = ctx.number(js.get("offset", 0.0), join_key(key, "offset")) * ang
                entries.append(JointMapEntry(joint.name, source, scale, offset))
            elif m_finger is not None and len(m_finger.joints) == len(s_finger.joints):
                entries.append(JointMapEntry(joint.name, m_finger.joints[idx].name, 1.0, 0.0))
            else:
                raise ctx.fail(
                    key,
                    "missing key: slave and master fingers differ in joint count, so every "
                    "slave joint needs an entry {source, scale, offset}",
                )
    return tuple(entries)


BY_ORDER_POSTURES = (0.5, 0.25)
"""Fractions of the joint ranges at which a by-order entry's two joints are compared (the
first is the one a refusal shows)."""


def _check_by_order(
    ctx: KeyContext, explicit: Mapping, master: Hand, slave: Hand, finger_map: Mapping[str, str]
) -> None:
    """Refuse a by-order default entry whose two joints move their tips differently."""
    by_order = [f for f in slave.fingers if any(j.name not in explicit for j in f.joints)]
    if not by_order:
        return
    m_kin, s_kin = build_hand(master), build_hand(slave)
    for s_finger in by_order:
        m_role = finger_map[s_finger.role]
        m_names = m_kin.finger(m_role).joint_names
        # at a quarter of the ranges too: a finger whose distal segments are long (an
        # operator's, measured by `hhm calibrate`) curls its tip back past the knuckle at
        # mid-range, where an abduction then moves it the other way round
        cosines, shown = [], None
        for fraction in BY_ORDER_POSTURES:
            s_dir = joint_tip_directions(s_kin.finger(s_finger.role), s_finger.planes, fraction)
            m_dir = joint_tip_directions(
                m_kin.finger(m_role), master.finger(m_role).planes, fraction
            )
            cosines.append(np.einsum("ij,ij->i", s_dir, m_dir))
            shown = shown or (s_dir, m_dir)
        s_dir, m_dir = shown
        for i, joint in enumerate(s_finger.joints):
            if joint.name in explicit or max(c[i] for c in cosines) >= BY_ORDER_MIN_COSINE:
                continue
            raise ctx.fail(
                f"joint_map.{joint.name}",
                f"missing key: by joint order it would follow '{m_names[i]}', but the two move "
                f"their tips differently (slave ({', '.join(f'{v:+.2f}' for v in s_dir[i])}), "
                f"master ({', '.join(f'{v:+.2f}' for v in m_dir[i])}) in {{G}} x, y, z; cosine "
                + ", ".join(
                    f"{c[i]:+.2f} at {f:g} of the ranges"
                    for c, f in zip(cosines, BY_ORDER_POSTURES)
                )
                + f" < {BY_ORDER_MIN_COSINE}); give an entry (hhm pair init fits one)",
            )


def _build_params(ctx: KeyContext, raw: Any, ang: float, fingers: tuple[str, ...]) -> BuildParams:
    spec = ctx.mapping(
        raw,
        "build",
        optional=(
            "granularity_mm",
            "scale",
            "scale_by_finger",
            "tip_step_mm",
            "master_limit_margin",
        ),
    )
    p = BuildParams()
    g = ctx.number(spec.get("granularity_mm", p.granularity_m * 1000), "build.granularity_mm")
    s = ctx.number(spec.get("scale", p.scale), "build.scale")
    step = ctx.number(spec.get("tip_step_mm", p.tip_step_m * 1000), "build.tip_step_mm")
    margin = ctx.number(spec.get("master_limit_margin", 0.0), "build.master_limit_margin") * ang
    by_finger = ctx.mapping(
        spec.get("scale_by_finger", {}), "build.scale_by_finger", optional=fingers
    )
    scales = tuple(
        (role, ctx.number(by_finger[role], f"build.scale_by_finger.{role}"))
        for role in fingers
        if role in by_finger
    )
    return validated_build_params(g / 1000.0, s, step / 1000.0, ctx.fail, margin, scales)


def validated_build_params(
    granularity_m: float,
    scale: float,
    tip_step_m: float,
    fail=None,
    master_limit_margin_rad: float = 0.0,
    finger_scales: tuple[tuple[str, float], ...] = (),
) -> BuildParams:
    """Check build parameters (from a pair file or the command line).

    Raises:
        HandFileError: Via ``fail(key, problem)``; a plain ``HhmError`` subclass without it.
    """

    def _fail(key: str, problem: str) -> Exception:
        return fail(key, problem) if fail is not None else BuildError(f"{key}: {problem}")

    if not 0.05e-3 <= granularity_m <= 20e-3:
        raise _fail(
            "build.granularity_mm", f"must be within [0.05, 20] mm, got {granularity_m * 1e3:g}"
        )
    scales = [("build.scale", scale)]
    scales += [(f"build.scale_by_finger.{role}", value) for role, value in finger_scales]
    for key, value in scales:
        if not 1.0 < value <= MAX_SCALE:
            raise _fail(
                key, f"the hull scale s must be within (1, {MAX_SCALE:g}] (eq. 9), got {value:g}"
            )
    if not 0.1e-3 <= tip_step_m <= 50e-3:
        raise _fail("build.tip_step_mm", f"must be within [0.1, 50] mm, got {tip_step_m * 1e3:g}")
    if not 0.0 <= master_limit_margin_rad <= math.pi / 4:
        raise _fail(
            "build.master_limit_margin",
            f"must be within [0, 45] deg, got {math.degrees(master_limit_margin_rad):g} deg",
        )
    return BuildParams(
        granularity_m=granularity_m,
        scale=scale,
        tip_step_m=tip_step_m,
        master_limit_margin_rad=master_limit_margin_rad,
        finger_scales=tuple(finger_scales),
    )


def overridden_build_params(
    params: BuildParams, granularity_m: float | None = None, scale: float | None = None
) -> BuildParams:
    """``params`` with the command line's d and s (``hhm build --granularity-mm --scale``),
    checked as a pair file's are. A given s is every pair's: the pair file's
    ``scale_by_finger`` goes with it, so ``--scale 1.2`` builds the paper's band everywhere."""
    return validated_build_params(
        granularity_m if granularity_m is not None else params.granularity_m,
        scale if scale is not None else params.scale,
        params.tip_step_m,
        master_limit_margin_rad=params.master_limit_margin_rad,
        finger_scales=params.finger_scales if scale is None else (),
    )


def _mapping_params(ctx: KeyContext, raw: Any) -> MappingParams:
    names = ("orientation_weight", "posture_weight", "max_iterations", "tolerance_rad")
    spec = ctx.mapping(
        raw,
        "mapping",
        optional=(
            *names,
            "transition",
            "pull_into_slave_hull",
            "priority",
            "orientation",
            "pinch_rounds",
            "separation",
            "thumb_orientation_weight",
            "pinch_closure",
        ),
    )
    orientation = ctx.choice(
        spec.get("orientation", "slerp"), "mapping.orientation", ("slerp", "switch")
    )
    d = MappingParams()
    priority = ctx.choice(
        spec.get("priority", d.priority), "mapping.priority", ("weighted", "strict")
    )
    pull = spec.get("pull_into_slave_hull", d.pull_into_slave_hull)
    if not isinstance(pull, bool):
        raise ctx.fail("mapping.pull_into_slave_hull", f"expected true or false, got {pull!r}")
    transition = ctx.choice(
        spec.get("transition", d.transition), "mapping.transition", ("radial", "rbf")
    )
    separation = ctx.choice(spec.get("separation", d.separation), "mapping.separation", SEPARATIONS)
    closure = ctx.choice(
        spec.get("pinch_closure", d.pinch_closure), "mapping.pinch_closure", PINCH_CLOSURES
    )
    values = {n: ctx.number(spec.get(n, getattr(d, n)), f"mapping.{n}") for n in names}
    for n in ("orientation_weight", "posture_weight"):
        if values[n] < 0:
            raise ctx.fail(f"mapping.{n}", f"must be >= 0, got {values[n]:g}")
    if values["max_iterations"] < 1 or values["max_iterations"] != int(values["max_iterations"]):
        raise ctx.fail("mapping.max_iterations", "must be a whole number >= 1")
    thumb_w = spec.get("thumb_orientation_weight")
    if thumb_w is not None:
        thumb_w = ctx.number(thumb_w, "mapping.thumb_orientation_weight")
        if thumb_w < 0:
            raise ctx.fail("mapping.thumb_orientation_weight", f"must be >= 0, got {thumb_w:g}")
    rounds = ctx.number(spec.get("pinch_rounds", d.pinch_rounds), "mapping.pinch_rounds")
    if not 0 <= rounds <= MAX_PINCH_ROUNDS or rounds != int(rounds):
        raise ctx.fail(
            "mapping.pinch_rounds", f"must be a whole number from 0 to {MAX_PINCH_ROUNDS}"
        )
    return MappingParams(
        orientation_weight=values["orientation_weight"],
        posture_weight=values["posture_weight"],
        max_iterations=int(values["max_iterations"]),
        tolerance_rad=values["tolerance_rad"],
        transition=transition,
        pull_into_slave_hull=pull,
        priority=priority,
        orientation=orientation,
        pinch_rounds=int(rounds),
        separation=separation,
        thumb_orientation_weight=thumb_w,
        pinch_closure=closure,
    )
