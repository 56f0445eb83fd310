"""Hand and master-slave pair description files: YAML in, frozen dataclasses out.

A *hand file* describes one hand: its fingers, each either a Denavit-Hartenberg chain or a
chain cut out of a URDF/MJCF model. A *pair file* names a master and a slave hand file, which
slave finger follows which master finger, the joint mapping of eq. (24) and the build
parameters (granularity d and hull scale s, section III). The schema is documented in
``docs/hands.md``.

Everything is validated at load so that a mistake surfaces as one line naming the file and the
key (:class:`~hhm_cli.errors.HandFileError`), never later as a NaN. Inside, all lengths are
metres and all angles radians; a file says its own length unit (and, optionally, angle unit).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hhm_cli.errors import HandFileError

ROLES: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
"""Finger roles, in the joint order used everywhere (paper Fig. 1, KINEMATICS.md)."""

LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
ANGLE_UNITS: dict[str, float] = {"rad": 1.0, "deg": math.pi / 180.0}
MODEL_SUFFIXES: dict[str, str] = {".urdf": "urdf", ".xml": "mjcf", ".mjcf": "mjcf"}
MAX_LENGTH_M = 1.0
"""No link, offset or finger base of a hand is a metre away: a longer one is a unit mistake
(and would make the build's voxel grid astronomically large)."""

HANDS_DIR = Path(__file__).resolve().parent.parent / "hands"
"""The shipped hand and pair files (a source checkout or editable install)."""

DEFAULT_PAIR_FILE = HANDS_DIR / "paradigmatic_ubhand.yaml"
MAX_SCALE = 10.0
"""Largest hull scale s of eq. (9): beyond it H_s covers the whole hand (the paper uses 1.2)."""


# --------------------------------------------------------------------------------------------
# Dataclasses
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Joint:
    """One revolute joint of a finger, with its limits in radians."""

    name: str
    lower_rad: float
    upper_rad: float


@dataclass(frozen=True)
class DhRow:
    """Standard DH parameters of one joint: ``T = Rz(q) Tz(d) Tx(a) Rx(alpha)``."""

    alpha_rad: float
    a_m: float
    d_m: float


@dataclass(frozen=True)
class DhChain:
    """A finger given as a DH table. ``transform_finger_base_in_hand`` is 4x4, metres."""

    transform_finger_base_in_hand: np.ndarray
    rows: tuple[DhRow, ...]


@dataclass(frozen=True)
class ModelChain:
    """A finger cut out of a URDF or MJCF model, from ``base_frame`` to ``tip_frame``.

    ``transform_root_in_hand`` places the model's base frame in the hand frame (the hand
    file's ``root`` transform); joints outside the chain are locked at zero.
    """

    model_path: Path
    model_format: str
    base_frame: str | None
    tip_frame: str
    limit_overrides_rad: Mapping[str, tuple[float, float]]
    transform_root_in_hand: np.ndarray


@dataclass(frozen=True)
class PlaneNormals:
    """Unit normals, in the hand frame, of a finger's frontal and sagittal planes (Fig. 1).

    The frontal normal is the {G} x axis (toward the palm side), the sagittal normal the {G} y
    axis (along the flexion axis).
    """

    frontal_normal: np.ndarray
    sagittal_normal: np.ndarray


@dataclass(frozen=True)
class Finger:
    """One finger of a hand description.

    ``joints`` is filled for DH fingers from the file; for model fingers it is filled by the
    kinematics layer from the model (see :func:`hhm_cli.kinematics.build_finger`), so here it
    may be empty.
    """

    role: str
    chain: DhChain | ModelChain
    joints: tuple[Joint, ...]
    planes: PlaneNormals | None


@dataclass(frozen=True)
class Hand:
    """A validated hand description."""

    name: str
    path: Path
    length_unit: str
    fingers: tuple[Finger, ...]
    source_files: tuple[Path, ...] = field(default=())
    """The hand file and every model file it references (for hashing)."""

    def finger(self, role: str) -> Finger:
        """Return the finger with ``role``; raise naming the roles the hand has."""
        for f in self.fingers:
            if f.role == role:
                return f
        have = ", ".join(f.role for f in self.fingers)
        raise HandFileError(self.path, "fingers", f"no finger with role '{role}' (has: {have})")

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(f.role for f in self.fingers)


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

    def as_dict(self) -> dict[str, float]:
        return {
            "granularity_m": self.granularity_m,
            "scale": self.scale,
            "tip_step_m": self.tip_step_m,
            "master_limit_margin_rad": self.master_limit_margin_rad,
        }


@dataclass(frozen=True)
class MappingParams:
    """Online mapping and IK parameters (section II-B, footnote 2)."""

    orientation_weight: float = 1e-4
    """Weight of the orientation residual relative to the length-normalised position one."""
    posture_weight: float = 1e-4
    """Weight pulling the IK toward the joint-mapped configuration; keeps it unique."""
    max_iterations: int = 60
    tolerance_rad: float = 1e-10
    transition: str = "radial"
    """'radial' (continuous, default) or 'rbf' (the paper's RBF of eq. 10), docs/build.md."""
    pull_into_slave_hull: bool = False
    """Pull Cartesian targets outside the slave hull onto it (see frames.CartesianMap). Off
    by default: it moves the thumb's and the finger's targets by different amounts, which
    in a transition band distorts the pinch distance (docs/mapping.md)."""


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
# Validation helpers
# --------------------------------------------------------------------------------------------


class _Ctx:
    """Carries the file path so that every error names file and key."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, problem: str) -> HandFileError:
        return HandFileError(self.path, key, problem)

    def mapping(
        self,
        value: Any,
        key: str,
        required: Sequence[str] = (),
        optional: Sequence[str] = (),
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key or "(top level)", f"expected a mapping, got {_kind(value)}")
        allowed = (*required, *optional)
        for k in value:
            if k not in allowed:
                raise self.fail(
                    _join(key, str(k)), f"unknown key (valid keys: {', '.join(allowed)})"
                )
        for k in required:
            if k not in value:
                raise self.fail(_join(key, k), "missing key")
        return value

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {_kind(value)}")
        try:
            out = float(value)
        except OverflowError:  # a YAML integer beyond any float (10**400)
            raise self.fail(key, "number too large") from None
        if not math.isfinite(out):
            raise self.fail(key, f"expected a finite number, got {value}")
        return out

    def length(self, value: Any, key: str, scale_m: float) -> float:
        """A length in the file's unit, as metres, no longer than :data:`MAX_LENGTH_M`."""
        out = self.number(value, key) * scale_m
        if abs(out) > MAX_LENGTH_M:
            raise self.fail(
                key,
                f"{value:g} {_unit_name(scale_m)} is longer than any hand "
                f"(at most {MAX_LENGTH_M / scale_m:g} {_unit_name(scale_m)}; check length_unit)",
            )
        return out

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {_kind(value)}")
        return value

    def vector(self, value: Any, key: str, length: int) -> np.ndarray:
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(key, f"expected a list of {length} numbers, got {_kind(value)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def choice(self, value: Any, key: str, choices: Sequence[str]) -> str:
        if value not in choices:
            raise self.fail(key, f"'{value}' is not one of: {', '.join(choices)}")
        return str(value)


def _unit_name(scale_m: float) -> str:
    return next((u for u, s in LENGTH_UNITS.items() if s == scale_m), "m")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return type(value).__name__ if value is not None else "nothing"


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise HandFileError(path, "", "file not found")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8-sig"))
    except OSError as exc:
        raise HandFileError(path, "", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise HandFileError(
            path, "", f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})"
        ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else ""
        raise HandFileError(
            path, where, f"not valid YAML ({getattr(exc, 'problem', exc)})"
        ) from None


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF convention: ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _rotation(ctx: _Ctx, value: Any, key: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise ctx.fail(key, f"expected 3 rows of 3 numbers, got {_kind(value)}")
    rot = np.array([ctx.vector(row, f"{key}[{i}]", 3) for i, row in enumerate(value)])
    err = float(np.abs(rot.T @ rot - np.eye(3)).max())
    if err > 1e-6 or np.linalg.det(rot) < 0:
        raise ctx.fail(
            key,
            f"rotation is not orthonormal with det +1 (|R^T R - I| = {err:.2e}, "
            f"det = {np.linalg.det(rot):.6f})",
        )
    # Re-orthonormalise the (already nearly orthonormal) matrix so FK stays exact.
    u, _, vt = np.linalg.svd(rot)
    return u @ vt


def _transform(ctx: _Ctx, value: Any, key: str, length_scale: float, angle_scale: float):
    spec = ctx.mapping(value, key, optional=("rotation", "rpy", "translation"))
    if "rotation" in spec and "rpy" in spec:
        raise ctx.fail(key, "give either 'rotation' or 'rpy', not both")
    out = np.eye(4)
    if "rotation" in spec:
        out[:3, :3] = _rotation(ctx, spec["rotation"], _join(key, "rotation"))
    if "rpy" in spec:
        out[:3, :3] = rpy_matrix(*(ctx.vector(spec["rpy"], _join(key, "rpy"), 3) * angle_scale))
    if "translation" in spec:
        tkey = _join(key, "translation")
        raw = spec["translation"]
        ctx.vector(raw, tkey, 3)
        out[:3, 3] = [ctx.length(v, f"{tkey}[{i}]", length_scale) for i, v in enumerate(raw)]
    return out


def _limits(ctx: _Ctx, lo: float, hi: float, key: str) -> tuple[float, float]:
    if lo > hi:
        raise ctx.fail(key, f"lower limit {lo:g} is above upper limit {hi:g}")
    return lo, hi


def resolve_model_file(ctx: _Ctx, spec: Mapping[str, Any], key: str) -> Path:
    """Find a model file by path relative to the hand file, or inside a Python distribution.

    ``{file: rel/path.urdf}`` is relative to the hand file; ``{package: example-robot-data,
    path: robots/.../x.urdf}`` is looked up among the files the installed distribution ships,
    by path suffix, so the same hand file works in any virtual environment.
    """
    if "file" in spec and "package" in spec:
        raise ctx.fail(key, "give either 'file' or 'package' with 'path', not both")
    if "file" in spec:
        path = (ctx.path.parent / ctx.string(spec["file"], _join(key, "file"))).resolve()
        if not path.is_file():
            raise ctx.fail(_join(key, "file"), f"model file not found: {path}")
        return path
    if "package" not in spec:
        raise ctx.fail(key, "missing key 'file' (or 'package' with 'path')")
    package = ctx.string(spec["package"], _join(key, "package"))
    if "path" not in spec:
        raise ctx.fail(_join(key, "path"), "missing key (the file inside the package)")
    inner = ctx.string(spec["path"], _join(key, "path")).strip("/")
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        raise ctx.fail(
            _join(key, "package"),
            f"Python distribution '{package}' is not installed (pip install {package})",
        ) from None
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(inner):
            return Path(str(dist.locate_file(f))).resolve()
    raise ctx.fail(_join(key, "path"), f"'{inner}' is not among the files of '{package}'")


# --------------------------------------------------------------------------------------------
# Hand files
# --------------------------------------------------------------------------------------------


def load_hand(path: str | Path) -> Hand:
    """Load and validate a hand file.

    Args:
        path: The YAML hand file.

    Returns:
        The hand, all lengths in metres and angles in radians.

    Raises:
        HandFileError: Naming file and key for any problem.
    """
    path = Path(path).resolve()
    ctx = _Ctx(path)
    doc = ctx.mapping(
        _read_yaml(path),
        "",
        required=("name", "length_unit", "fingers"),
        optional=("description", "angle_unit", "root"),
    )
    name = ctx.string(doc["name"], "name")
    length_unit = ctx.choice(doc["length_unit"], "length_unit", tuple(LENGTH_UNITS))
    angle_unit = ctx.choice(doc.get("angle_unit", "rad"), "angle_unit", tuple(ANGLE_UNITS))
    ls, ang = LENGTH_UNITS[length_unit], ANGLE_UNITS[angle_unit]
    root = np.eye(4)
    if "root" in doc:
        root = _transform(ctx, doc["root"], "root", ls, ang)
    if not isinstance(doc["fingers"], list) or not doc["fingers"]:
        raise ctx.fail("fingers", "expected a non-empty list of fingers")

    fingers: list[Finger] = []
    sources: list[Path] = [path]
    for i, raw in enumerate(doc["fingers"]):
        key = f"fingers[{i}]"
        spec = ctx.mapping(raw, key, required=("role",), optional=("dh", "model", "planes"))
        role = ctx.choice(spec["role"], _join(key, "role"), ROLES)
        if any(f.role == role for f in fingers):
            raise ctx.fail(_join(key, "role"), f"role '{role}' appears twice")
        planes = _planes(ctx, spec["planes"], _join(key, "planes")) if "planes" in spec else None
        if ("dh" in spec) == ("model" in spec):
            raise ctx.fail(key, "give exactly one of 'dh' or 'model'")
        if "dh" in spec:
            chain, joints = _dh_chain(ctx, spec["dh"], _join(key, "dh"), role, root, ls, ang)
        else:
            chain = _model_chain(ctx, spec["model"], _join(key, "model"), root, ang)
            joints = ()
            if chain.model_path not in sources:
                sources.append(chain.model_path)
        fingers.append(Finger(role=role, chain=chain, joints=joints, planes=planes))

    if "thumb" not in {f.role for f in fingers}:
        raise ctx.fail("fingers", "a hand needs a finger with role 'thumb'")
    fingers.sort(key=lambda f: ROLES.index(f.role))
    names = [j.name for f in fingers for j in f.joints]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ctx.fail("fingers", f"joint names must be unique, repeated: {', '.join(dupes)}")
    return Hand(
        name=name,
        path=path,
        length_unit=length_unit,
        fingers=tuple(fingers),
        source_files=tuple(sources),
    )


def _planes(ctx: _Ctx, raw: Any, key: str) -> PlaneNormals:
    spec = ctx.mapping(raw, key, required=("frontal_normal", "sagittal_normal"))
    x = ctx.vector(spec["frontal_normal"], _join(key, "frontal_normal"), 3)
    y = ctx.vector(spec["sagittal_normal"], _join(key, "sagittal_normal"), 3)
    nx, ny = np.linalg.norm(x), np.linalg.norm(y)
    if nx < 1e-9 or ny < 1e-9:
        raise ctx.fail(key, "plane normals must be non-zero")
    x, y = x / nx, y / ny
    if abs(float(x @ y)) > 1e-3:
        raise ctx.fail(key, f"frontal and sagittal normals must be orthogonal (dot = {x @ y:.4f})")
    y = y - (x @ y) * x
    return PlaneNormals(frontal_normal=x, sagittal_normal=y / np.linalg.norm(y))


def _dh_chain(
    ctx: _Ctx, raw: Any, key: str, role: str, root: np.ndarray, ls: float, ang: float
) -> tuple[DhChain, tuple[Joint, ...]]:
    spec = ctx.mapping(raw, key, required=("joints",), optional=("base",))
    base = np.eye(4)
    if "base" in spec:
        base = _transform(ctx, spec["base"], _join(key, "base"), ls, ang)
    rows_raw = spec["joints"]
    if not isinstance(rows_raw, list) or not rows_raw:
        raise ctx.fail(_join(key, "joints"), "expected a non-empty list of joints")
    rows: list[DhRow] = []
    joints: list[Joint] = []
    for j, row in enumerate(rows_raw):
        jkey = f"{key}.joints[{j}]"
        if isinstance(row, list):
            # Compact row form: [alpha, a, d, lower, upper]
            if len(row) != 5:
                raise ctx.fail(
                    jkey, f"a joint row has 5 entries [alpha, a, d, lower, upper], got {len(row)}"
                )
            values = [ctx.number(v, f"{jkey}[{n}]") for n, v in enumerate(row)]
            alpha, a, d, lo, hi = values
            name = f"{role}_{j + 1}"
        else:
            js = ctx.mapping(
                row, jkey, required=("alpha", "a", "d", "lower", "upper"), optional=("name",)
            )
            alpha, a, d, lo, hi = (
                ctx.number(js[k], _join(jkey, k)) for k in ("alpha", "a", "d", "lower", "upper")
            )
            name = ctx.string(js.get("name", f"{role}_{j + 1}"), _join(jkey, "name"))
        lo, hi = _limits(ctx, lo, hi, jkey)
        lo_rad, hi_rad = lo * ang, hi * ang
        a_key, d_key = (
            (f"{jkey}[1]", f"{jkey}[2]")
            if isinstance(row, list)
            else (
                _join(jkey, "a"),
                _join(jkey, "d"),
            )
        )
        rows.append(
            DhRow(alpha_rad=alpha * ang, a_m=ctx.length(a, a_key, ls), d_m=ctx.length(d, d_key, ls))
        )
        joints.append(Joint(name=name, lower_rad=lo_rad, upper_rad=hi_rad))
    chain = DhChain(transform_finger_base_in_hand=root @ base, rows=tuple(rows))
    return chain, tuple(joints)


def _model_chain(ctx: _Ctx, raw: Any, key: str, root: np.ndarray, ang: float) -> ModelChain:
    spec = ctx.mapping(
        raw,
        key,
        required=("tip_frame",),
        optional=("file", "package", "path", "base_frame", "limits"),
    )
    model_path = resolve_model_file(ctx, spec, key)
    fmt = MODEL_SUFFIXES.get(model_path.suffix.lower())
    if fmt is None:
        raise ctx.fail(
            key, f"model file suffix '{model_path.suffix}' unknown ({', '.join(MODEL_SUFFIXES)})"
        )
    overrides: dict[str, tuple[float, float]] = {}
    if "limits" in spec:
        raw_lim = spec["limits"]
        lim = ctx.mapping(
            raw_lim,
            _join(key, "limits"),
            optional=tuple(raw_lim) if isinstance(raw_lim, dict) else (),
        )
        for jname, pair in lim.items():
            lkey = f"{key}.limits.{jname}"
            vec = ctx.vector(pair, lkey, 2)
            lo, hi = _limits(ctx, float(vec[0]), float(vec[1]), lkey)
            overrides[str(jname)] = (lo * ang, hi * ang)
    base_frame = None
    if "base_frame" in spec:
        base_frame = ctx.string(spec["base_frame"], _join(key, "base_frame"))
    return ModelChain(
        model_path=model_path,
        model_format=fmt,
        base_frame=base_frame,
        tip_frame=ctx.string(spec["tip_frame"], _join(key, "tip_frame")),
        limit_overrides_rad=overrides,
        transform_root_in_hand=root,
    )


# --------------------------------------------------------------------------------------------
# Pair files
# --------------------------------------------------------------------------------------------


def load_pair(path: str | Path, resolve_joints: bool = True) -> PairSpec:
    """Load and validate a master-slave pair file and both hands it names.

    Args:
        path: The YAML pair file.
        resolve_joints: Build the model fingers' joint lists (needs Pinocchio) so the joint map
            can be checked against real joint names. Leave True except in tooling that only
            lists files.

    Returns:
        The validated pair; the joint map has exactly one entry per slave joint.

    Raises:
        HandFileError: Naming file and key for any problem.
    """
    path = Path(path).resolve()
    ctx = _Ctx(path)
    doc = ctx.mapping(
        _read_yaml(path),
        "",
        required=("name", "master", "slave"),
        optional=("description", "angle_unit", "fingers", "joint_map", "build", "mapping"),
    )
    name = ctx.string(doc["name"], "name")
    ang = ANGLE_UNITS[ctx.choice(doc.get("angle_unit", "rad"), "angle_unit", tuple(ANGLE_UNITS))]
    master = load_hand(path.parent / ctx.string(doc["master"], "master"))
    slave = load_hand(path.parent / ctx.string(doc["slave"], "slave"))
    if resolve_joints:
        # Imported here: kinematics depends on hands, not the reverse; this fills the model
        # fingers' joint lists so that the joint map can be validated by name.
        from hhm_cli.kinematics import resolve_hand_joints

        master = resolve_hand_joints(master)
        slave = resolve_hand_joints(slave)

    finger_map = _finger_map(ctx, doc.get("fingers"), master, slave)
    joint_map = _joint_map(ctx, doc.get("joint_map", {}), master, slave, finger_map, ang)
    build = _build_params(ctx, doc.get("build", {}), ang)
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


def _finger_map(ctx: _Ctx, raw: Any, master: Hand, slave: Hand) -> dict[str, str]:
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
    ctx: _Ctx,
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
                    source = ctx.string(source, _join(key, "source"))
                    if source not in master_names:
                        raise ctx.fail(
                            _join(key, "source"),
                            f"'{source}' is not a master joint "
                            f"(master joints: {', '.join(master_names)})",
                        )
                scale = ctx.number(js.get("scale", 1.0), _join(key, "scale"))
                offset = ctx.number(js.get("offset", 0.0), _join(key, "offset")) * ang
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


def _build_params(ctx: _Ctx, raw: Any, ang: float) -> BuildParams:
    spec = ctx.mapping(
        raw,
        "build",
        optional=("granularity_mm", "scale", "tip_step_mm", "master_limit_margin"),
    )
    p = BuildParams()
    g = ctx.number(spec.get("granularity_mm", p.granularity_m * 1000), "build.granularity_mm")
    s = ctx.number(spec.get("scale", p.scale), "build.scale")
    step = ctx.number(spec.get("tip_step_mm", p.tip_step_m * 1000), "build.tip_step_mm")
    margin = ctx.number(spec.get("master_limit_margin", 0.0), "build.master_limit_margin") * ang
    return validated_build_params(g / 1000.0, s, step / 1000.0, ctx.fail, margin)


def validated_build_params(
    granularity_m: float,
    scale: float,
    tip_step_m: float,
    fail=None,
    master_limit_margin_rad: float = 0.0,
) -> BuildParams:
    """Check build parameters (from a pair file or the command line).

    Raises:
        HandFileError: Via ``fail(key, problem)``; a plain ``HhmError`` subclass without it.
    """
    from hhm_cli.errors import BuildError

    def _fail(key: str, problem: str) -> Exception:
        return fail(key, problem) if fail is not None else BuildError(f"{key}: {problem}")

    if not 0.05e-3 <= granularity_m <= 20e-3:
        raise _fail(
            "build.granularity_mm", f"must be within [0.05, 20] mm, got {granularity_m * 1e3:g}"
        )
    if not 1.0 < scale <= MAX_SCALE:
        raise _fail(
            "build.scale",
            f"the hull scale s must be within (1, {MAX_SCALE:g}] (eq. 9), got {scale:g}",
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
    )


def _mapping_params(ctx: _Ctx, raw: Any) -> MappingParams:
    names = ("orientation_weight", "posture_weight", "max_iterations", "tolerance_rad")
    spec = ctx.mapping(raw, "mapping", optional=(*names, "transition", "pull_into_slave_hull"))
    d = MappingParams()
    pull = spec.get("pull_into_slave_hull", d.pull_into_slave_hull)
    if not isinstance(pull, bool):
        raise ctx.fail("mapping.pull_into_slave_hull", f"expected true or false, got {pull!r}")
    transition = ctx.choice(
        spec.get("transition", d.transition), "mapping.transition", ("radial", "rbf")
    )
    values = {n: ctx.number(spec.get(n, getattr(d, n)), f"mapping.{n}") for n in names}
    for n in ("orientation_weight", "posture_weight"):
        if values[n] < 0:
            raise ctx.fail(f"mapping.{n}", f"must be >= 0, got {values[n]:g}")
    if values["max_iterations"] < 1 or values["max_iterations"] != int(values["max_iterations"]):
        raise ctx.fail("mapping.max_iterations", "must be a whole number >= 1")
    return MappingParams(
        orientation_weight=values["orientation_weight"],
        posture_weight=values["posture_weight"],
        max_iterations=int(values["max_iterations"]),
        tolerance_rad=values["tolerance_rad"],
        transition=transition,
        pull_into_slave_hull=pull,
    )


# --------------------------------------------------------------------------------------------
# Files on disk
# --------------------------------------------------------------------------------------------


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def is_pair_file(path: Path) -> bool:
    """True if the YAML document has the keys of a pair file (``master`` and ``slave``)."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(doc, dict) and "master" in doc and "slave" in doc


def shipped_files() -> list[Path]:
    """Hand and pair files shipped in ``hands/``."""
    return sorted(HANDS_DIR.glob("*.yaml"))
