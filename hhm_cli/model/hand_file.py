"""Hand description files: YAML in, frozen dataclasses out (the first stage of Fig. 3).

A *hand file* describes one hand: its fingers, each either a Denavit-Hartenberg chain or a
chain cut out of a URDF/MJCF model. The schema is documented in ``docs/hands.md``. Pair files,
which need the kinematics to check their joint map, are :mod:`hhm_cli.model.pair_file`.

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

HANDS_DIR = Path(__file__).resolve().parents[2] / "hands"
"""The shipped hand and pair files (a source checkout or editable install)."""


# --------------------------------------------------------------------------------------------
# Dataclasses
# --------------------------------------------------------------------------------------------


LIMIT_TOL_RAD = 1e-6
"""A joint value within this of a limit is not outside it (the mapping's count of master
joints beyond the limits, and the keypoint fit's)."""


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
    tip_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The fingertip point in ``tip_frame`` coordinates (for models whose distal link has no
    frame at the tip: the tip is then that far from the link frame's origin)."""
    coupling_overrides: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    """follower -> (driver, multiplier, offset in rad): the hand file's ``couplings``, which
    replace or add to the model's mimic declarations (e.g. a mimic naming a missing joint)."""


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
    kinematics layer from the model (see :func:`hhm_cli.model.kinematics.build_finger`), so here it
    may be empty.
    """

    role: str
    chain: DhChain | ModelChain
    joints: tuple[Joint, ...]
    planes: PlaneNormals | None
    tracked_as: str | None = None
    """Which hand-tracking finger (thumb, index, middle, ring, little) drives this finger when
    the hand is a master fitted to keypoints (:mod:`hhm_cli.fitting`); None: its own role."""

    person_limits_rad: tuple[tuple[float, float], ...] | None = None
    """Per joint, the range of motion of a real person's finger (lower, upper; radians), at
    least the model's: what a fit of a tracked person's keypoints may use
    (:mod:`hhm_cli.fitting`). None: the model's limits."""

    @property
    def tracker_finger(self) -> str:
        return self.tracked_as or self.role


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


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


class KeyContext:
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
                    join_key(key, str(k)), f"unknown key (valid keys: {', '.join(allowed)})"
                )
        for k in required:
            if k not in value:
                raise self.fail(join_key(key, k), "missing key")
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

    def name(self, value: Any, key: str) -> str:
        """A joint or frame name: YAML reads ``12`` or ``1.0`` as numbers, so those are
        refused with the fix (quote it) rather than turned into a string that may differ."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            raise self.fail(key, f"{value!r} is a number in YAML; quote the name: '{value}'")
        return self.string(value, key)

    def vector(self, value: Any, key: str, length: int) -> np.ndarray:
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(key, f"expected a list of {length} numbers, got {_kind(value)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def choice(self, value: Any, key: str, choices: Sequence[str]) -> str:
        if value not in choices:
            raise self.fail(key, f"'{value}' is not one of: {', '.join(choices)}")
        return str(value)


def _person_limits(ctx: KeyContext, value: Any, key: str) -> list[list[float]]:
    """``[[lower, upper], ...]`` in the file's angle unit (checked against the joints later)."""
    if not isinstance(value, list) or not value:
        raise ctx.fail(key, f"expected a list of [lower, upper] per joint, got {_kind(value)}")
    return [list(ctx.vector(row, f"{key}[{i}]", 2)) for i, row in enumerate(value)]


def _check_person_limits(
    ctx: KeyContext, rows: list[list[float]], joints: tuple[Joint, ...], key: str, ang: float
) -> tuple[tuple[float, float], ...]:
    if len(rows) != len(joints):
        raise ctx.fail(key, f"{len(rows)} rows for {len(joints)} joints (one [lower, upper] each)")
    out = []
    for i, ((lo, hi), joint) in enumerate(zip(rows, joints)):
        lo_rad, hi_rad = lo * ang, hi * ang
        if not (lo_rad <= joint.lower_rad + 1e-12 and hi_rad >= joint.upper_rad - 1e-12):
            raise ctx.fail(
                f"{key}[{i}]",
                f"[{lo:g}, {hi:g}] does not contain the model's range of {joint.name} (a "
                "person's range of motion is at least the model's)",
            )
        out.append((lo_rad, hi_rad))
    return tuple(out)


def _unit_name(scale_m: float) -> str:
    return next((u for u, s in LENGTH_UNITS.items() if s == scale_m), "m")


def join_key(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return type(value).__name__ if value is not None else "nothing"


def read_yaml_file(path: Path) -> Any:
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


def _rotation(ctx: KeyContext, value: Any, key: str) -> np.ndarray:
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


def _transform(ctx: KeyContext, value: Any, key: str, length_scale: float, angle_scale: float):
    spec = ctx.mapping(value, key, optional=("rotation", "rpy", "translation"))
    if "rotation" in spec and "rpy" in spec:
        raise ctx.fail(key, "give either 'rotation' or 'rpy', not both")
    out = np.eye(4)
    if "rotation" in spec:
        out[:3, :3] = _rotation(ctx, spec["rotation"], join_key(key, "rotation"))
    if "rpy" in spec:
        out[:3, :3] = rpy_matrix(*(ctx.vector(spec["rpy"], join_key(key, "rpy"), 3) * angle_scale))
    if "translation" in spec:
        tkey = join_key(key, "translation")
        raw = spec["translation"]
        ctx.vector(raw, tkey, 3)
        out[:3, 3] = [ctx.length(v, f"{tkey}[{i}]", length_scale) for i, v in enumerate(raw)]
    return out


def _limits(ctx: KeyContext, lo: float, hi: float, key: str) -> tuple[float, float]:
    if lo > hi:
        raise ctx.fail(key, f"lower limit {lo:g} is above upper limit {hi:g}")
    return lo, hi


def resolve_model_file(ctx: KeyContext, spec: Mapping[str, Any], key: str) -> Path:
    """Find a model file by path relative to the hand file, or inside a Python distribution.

    ``{file: rel/path.urdf}`` is relative to the hand file; ``{package: example-robot-data,
    path: robots/.../x.urdf}`` is looked up among the files the installed distribution ships,
    by path suffix, so the same hand file works in any virtual environment.
    """
    if "file" in spec and "package" in spec:
        raise ctx.fail(key, "give either 'file' or 'package' with 'path', not both")
    if "file" in spec:
        path = (ctx.path.parent / ctx.string(spec["file"], join_key(key, "file"))).resolve()
        if not path.is_file():
            raise ctx.fail(join_key(key, "file"), f"model file not found: {path}")
        return path
    if "package" not in spec:
        raise ctx.fail(key, "missing key 'file' (or 'package' with 'path')")
    package = ctx.string(spec["package"], join_key(key, "package"))
    if "path" not in spec:
        raise ctx.fail(join_key(key, "path"), "missing key (the file inside the package)")
    inner = ctx.string(spec["path"], join_key(key, "path")).strip("/")
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        raise ctx.fail(
            join_key(key, "package"),
            f"Python distribution '{package}' is not installed (pip install {package})",
        ) from None
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(inner):
            return Path(str(dist.locate_file(f))).resolve()
    raise ctx.fail(join_key(key, "path"), f"'{inner}' is not among the files of '{package}'")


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
    ctx = KeyContext(path)
    doc = ctx.mapping(
        read_yaml_file(path),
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
        spec = ctx.mapping(
            raw,
            key,
            required=("role",),
            optional=("dh", "model", "planes", "tracked_as", "person_limits"),
        )
        role = ctx.choice(spec["role"], join_key(key, "role"), ROLES)
        if any(f.role == role for f in fingers):
            raise ctx.fail(join_key(key, "role"), f"role '{role}' appears twice")
        planes = _planes(ctx, spec["planes"], join_key(key, "planes")) if "planes" in spec else None
        if ("dh" in spec) == ("model" in spec):
            raise ctx.fail(key, "give exactly one of 'dh' or 'model'")
        if "dh" in spec:
            chain, joints = _dh_chain(ctx, spec["dh"], join_key(key, "dh"), role, root, ls, ang)
        else:
            chain = _model_chain(ctx, spec["model"], join_key(key, "model"), root, ang, ls)
            joints = ()
            if chain.model_path not in sources:
                sources.append(chain.model_path)
        tracked = None
        if "tracked_as" in spec:
            tracked = ctx.choice(spec["tracked_as"], join_key(key, "tracked_as"), ROLES)
            if any(f.tracker_finger == tracked for f in fingers):
                raise ctx.fail(
                    join_key(key, "tracked_as"), f"tracker finger '{tracked}' drives two fingers"
                )
        person = None
        if "person_limits" in spec:
            rows = _person_limits(ctx, spec["person_limits"], join_key(key, "person_limits"))
            if not joints:
                raise ctx.fail(
                    join_key(key, "person_limits"), "only a DH finger (dh) can have them"
                )
            person = _check_person_limits(ctx, rows, joints, join_key(key, "person_limits"), ang)
        fingers.append(
            Finger(
                role=role,
                chain=chain,
                joints=joints,
                planes=planes,
                tracked_as=tracked,
                person_limits_rad=person,
            )
        )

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


def _planes(ctx: KeyContext, raw: Any, key: str) -> PlaneNormals:
    spec = ctx.mapping(raw, key, required=("frontal_normal", "sagittal_normal"))
    x = ctx.vector(spec["frontal_normal"], join_key(key, "frontal_normal"), 3)
    y = ctx.vector(spec["sagittal_normal"], join_key(key, "sagittal_normal"), 3)
    nx, ny = np.linalg.norm(x), np.linalg.norm(y)
    if nx < 1e-9 or ny < 1e-9:
        raise ctx.fail(key, "plane normals must be non-zero")
    x, y = x / nx, y / ny
    if abs(float(x @ y)) > 1e-3:
        raise ctx.fail(key, f"frontal and sagittal normals must be orthogonal (dot = {x @ y:.4f})")
    y = y - (x @ y) * x
    return PlaneNormals(frontal_normal=x, sagittal_normal=y / np.linalg.norm(y))


def _dh_chain(
    ctx: KeyContext, raw: Any, key: str, role: str, root: np.ndarray, ls: float, ang: float
) -> tuple[DhChain, tuple[Joint, ...]]:
    spec = ctx.mapping(raw, key, required=("joints",), optional=("base",))
    base = np.eye(4)
    if "base" in spec:
        base = _transform(ctx, spec["base"], join_key(key, "base"), ls, ang)
    rows_raw = spec["joints"]
    if not isinstance(rows_raw, list) or not rows_raw:
        raise ctx.fail(join_key(key, "joints"), "expected a non-empty list of joints")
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
                ctx.number(js[k], join_key(jkey, k)) for k in ("alpha", "a", "d", "lower", "upper")
            )
            name = ctx.string(js.get("name", f"{role}_{j + 1}"), join_key(jkey, "name"))
        lo, hi = _limits(ctx, lo, hi, jkey)
        lo_rad, hi_rad = lo * ang, hi * ang
        a_key, d_key = (
            (f"{jkey}[1]", f"{jkey}[2]")
            if isinstance(row, list)
            else (
                join_key(jkey, "a"),
                join_key(jkey, "d"),
            )
        )
        rows.append(
            DhRow(alpha_rad=alpha * ang, a_m=ctx.length(a, a_key, ls), d_m=ctx.length(d, d_key, ls))
        )
        joints.append(Joint(name=name, lower_rad=lo_rad, upper_rad=hi_rad))
    chain = DhChain(transform_finger_base_in_hand=root @ base, rows=tuple(rows))
    return chain, tuple(joints)


def _model_chain(
    ctx: KeyContext, raw: Any, key: str, root: np.ndarray, ang: float, ls: float
) -> ModelChain:
    spec = ctx.mapping(
        raw,
        key,
        required=("tip_frame",),
        optional=("file", "package", "path", "base_frame", "limits", "couplings", "tip_offset"),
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
            join_key(key, "limits"),
            optional=tuple(raw_lim) if isinstance(raw_lim, dict) else (),
        )
        for jname, pair in lim.items():
            lkey = f"{key}.limits.{jname}"
            vec = ctx.vector(pair, lkey, 2)
            lo, hi = _limits(ctx, float(vec[0]), float(vec[1]), lkey)
            overrides[str(jname)] = (lo * ang, hi * ang)
    couplings = {}
    if "couplings" in spec:
        couplings = _couplings(ctx, spec["couplings"], join_key(key, "couplings"), ang)
    tip_offset = (0.0, 0.0, 0.0)
    if "tip_offset" in spec:
        vec = ctx.vector(spec["tip_offset"], join_key(key, "tip_offset"), 3)
        tip_offset = tuple(
            ctx.length(float(v), f"{join_key(key, 'tip_offset')}[{i}]", ls)
            for i, v in enumerate(vec)
        )
    base_frame = None
    if "base_frame" in spec:
        base_frame = ctx.string(spec["base_frame"], join_key(key, "base_frame"))
    return ModelChain(
        model_path=model_path,
        model_format=fmt,
        base_frame=base_frame,
        tip_frame=ctx.string(spec["tip_frame"], join_key(key, "tip_frame")),
        limit_overrides_rad=overrides,
        transform_root_in_hand=root,
        coupling_overrides=couplings,
        tip_offset_m=tip_offset,
    )


def _couplings(
    ctx: KeyContext, raw: Any, key: str, ang: float
) -> dict[str, tuple[str, float, float]]:
    """``couplings: {follower: {joint: driver, multiplier: 1, offset: 0}}`` (offset in the
    file's angle unit)."""
    lim = ctx.mapping(raw, key, optional=tuple(raw) if isinstance(raw, dict) else ())
    out: dict[str, tuple[str, float, float]] = {}
    for follower, entry in lim.items():
        ekey = f"{key}.{follower}"
        spec = ctx.mapping(entry, ekey, required=("joint",), optional=("multiplier", "offset"))
        driver = ctx.name(spec["joint"], join_key(ekey, "joint"))
        if isinstance(follower, (int, float)):
            raise ctx.fail(ekey, f"{follower!r} is a number in YAML; quote the joint name")
        mult = ctx.number(spec.get("multiplier", 1.0), join_key(ekey, "multiplier"))
        if mult == 0.0:
            raise ctx.fail(join_key(ekey, "multiplier"), "must be non-zero")
        offset = ctx.number(spec.get("offset", 0.0), join_key(ekey, "offset")) * ang
        out[str(follower)] = (driver, mult, offset)
    return out


# --------------------------------------------------------------------------------------------
# Files on disk
# --------------------------------------------------------------------------------------------


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def file_kind(path: Path) -> tuple[str, str]:
    """``("pair" | "hand" | "damaged", why damaged)`` of a YAML file by its keys: a pair file
    has ``master`` and ``slave``, a hand file ``fingers``. A file that does not read as YAML,
    or has neither, is damaged, with the reason (it used to be listed as a hand)."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        return "damaged", f"cannot be read ({exc})"
    except yaml.YAMLError as exc:
        return "damaged", "not YAML (" + " ".join(str(exc).split()) + ")"
    if isinstance(doc, dict) and "master" in doc and "slave" in doc:
        return "pair", ""
    if isinstance(doc, dict) and "fingers" in doc:
        return "hand", ""
    return "damaged", "neither a hand file (fingers) nor a pair file (master, slave)"


def shipped_files() -> list[Path]:
    """Hand and pair files shipped in ``hands/``."""
    return sorted(HANDS_DIR.glob("*.yaml"))


def shipped_hand_names() -> tuple[str, ...]:
    """The names of the hand files shipped in ``hands/`` (what a pair file may name)."""
    return tuple(p.stem for p in shipped_files() if file_kind(p)[0] == "hand")


def shipped_or_path(
    ref: str, folder: Path, names: Sequence[str], what: str, base_dir: Path = Path()
) -> Path:
    """A file a user names: a shipped one by its name (its stem in ``folder``, one of
    ``names``), or a file by its path (a value with a folder, or ending in .yaml/.yml),
    relative to ``base_dir``. ValueError naming the valid names for anything else (hands,
    pair settings and glove mappings are all named so)."""
    if "/" in ref or "\\" in ref or ref.endswith((".yaml", ".yml")):
        return base_dir / ref
    if ref in names:
        return folder / f"{ref}.yaml"
    raise ValueError(
        f"'{ref}' is not a shipped {what} (valid: {', '.join(names)}); a file is named by its "
        "path, ending in .yaml"
    )


def hand_reference(ref: str, base_dir: Path) -> Path:
    """Where a pair file's ``master``/``slave`` (or a ``--master``) points: a shipped hand by
    name (``paradigmatic``: ``hands/paradigmatic.yaml``, whichever folder the pair file is
    in, so that a pair written elsewhere survives the checkout moving), or a file path
    relative to ``base_dir`` (:func:`shipped_or_path`)."""
    return shipped_or_path(ref, HANDS_DIR, shipped_hand_names(), "hand", base_dir)


def given_hand_path(ref: str | Path) -> Path:
    """A hand given on the command line (``--master``): a shipped hand's name or a path
    from the working folder; HandFileError naming the valid names otherwise."""
    try:
        return hand_reference(str(ref), Path.cwd())
    except ValueError as exc:
        raise HandFileError(ref, "", str(exc)) from None
