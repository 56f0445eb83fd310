"""The build artifact: one HDF5 file holding everything the online mapping needs.

Schema (documented for users in ``docs/artifact.md``, readable with plain h5py)::

    /                       attrs: format="hhm-artifact", format_version, hhm_version,
                                   created_utc, pair_name, input_sha256, build_seconds
    /params                 attrs: granularity_m, scale, tip_step_m, master_limit_margin_rad,
                                   finger_scales (JSON {finger: s}, only where a pair has its own)
    /inputs/<i>             text dataset per input file; attrs: role, path, sha256
    /pairs/<finger>         attrs: master_finger, b
      /master, /slave       attrs: point_count, interior_count, volume_m3
        hull_vertices_m (V,3), hull_faces (F,3), hull_equations (F,4),
        scaled_vertices_m (V,3), scaled_equations (F,4), centroid_m (3,),
        transform_g_in_hand (4,4), points_index (N,3) int32 + attrs grid_origin_m, granularity_m
      /master/rbf           nodes_m (M,3), node_values (M,), weights (M,), poly (4,)
    /orientation/<finger>   R_SM (3,3) of eqs. (18)-(19); attr master_finger
    /excluded               attrs: <finger> = reason (pairs whose tips cannot meet)

Every dataset carries a ``unit`` attribute. Files are written to a temporary name in the
target directory and renamed, so a reader never sees a half-written artifact.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from hhm_cli import __version__
from hhm_cli.atomic import atomic_path
from hhm_cli.build.hull import Hull, RbfTransition
from hhm_cli.errors import ArtifactError, StaleArtifactError
from hhm_cli.model.hand_file import file_sha256
from hhm_cli.model.pair_file import BuildParams, PairSpec

FORMAT = "hhm-artifact"
FORMAT_VERSION = 3
"""3: the RBF's surface nodes refined where its error is largest (same layout, other values:
older artifacts rebuild). 2: R_SM between the consistent tip frames of
:func:`hhm_cli.model.kinematics.consistent_tip_axes` (1: between the files' own tip frames)."""


@dataclass(frozen=True)
class InputFile:
    """One input of the build: the pair file, a hand file or a model file."""

    role: str
    """'pair', 'master', 'slave', 'master-model' or 'slave-model'."""
    path: str
    sha256: str
    text: str


@dataclass(frozen=True)
class SideHull:
    """One hand's hull of one thumb-finger pair (eqs. 6-9) and its {G} frame."""

    hull: Hull
    scaled: Hull
    """H_s of eq. (9) (used on the master side; kept on both for plots)."""
    centroid_m: np.ndarray
    transform_g_in_hand: np.ndarray
    point_count: int
    """|P| of eq. (6)."""
    interior_count: int
    """n_V of eq. (8)."""
    points_index: np.ndarray
    """(N, 3) int32 grid indices of P."""
    grid_origin_m: np.ndarray
    granularity_m: float

    @property
    def points_m(self) -> np.ndarray:
        """(N, 3) the voxel centres of P."""
        return self.grid_origin_m + self.points_index * self.granularity_m


@dataclass(frozen=True)
class PairArtifact:
    """Everything of one thumb-finger pair."""

    finger: str
    """Slave finger role."""
    master_finger: str
    master: SideHull
    slave: SideHull
    b: float
    """Eq. (21)."""
    rbf: RbfTransition
    """The paper's linear-RBF transition on the master side (eq. 10)."""


@dataclass(frozen=True)
class Artifact:
    """A loaded (or freshly built) artifact."""

    pair_name: str
    params: BuildParams
    inputs: tuple[InputFile, ...]
    input_sha256: str
    pairs: tuple[PairArtifact, ...]
    orientation_compensation: Mapping[str, np.ndarray]
    """slave finger role (thumb included) -> R_SM."""
    excluded: Mapping[str, str]
    """slave finger role -> why its pair was left out."""
    notes: tuple[str, ...] = ()
    """What the build wants the user to know (e.g. a contact refinement cut short)."""
    hhm_version: str = __version__
    format_version: int = FORMAT_VERSION
    created_utc: str = ""
    build_seconds: float = 0.0

    def pair(self, finger: str) -> PairArtifact:
        for p in self.pairs:
            if p.finger == finger:
                return p
        raise ArtifactError(
            f"artifact has no pair for '{finger}' (pairs: {', '.join(self.pair_fingers)})"
        )

    @property
    def pair_fingers(self) -> tuple[str, ...]:
        return tuple(p.finger for p in self.pairs)


# --------------------------------------------------------------------------------------------
# Input identity
# --------------------------------------------------------------------------------------------


def collect_inputs(pair: PairSpec) -> tuple[InputFile, ...]:
    """The pair file, both hand files and every model file they reference."""
    items: list[tuple[str, Path]] = [("pair", pair.path), ("master", pair.master.path)]
    items += [("master-model", p) for p in pair.master.source_files[1:]]
    items.append(("slave", pair.slave.path))
    items += [("slave-model", p) for p in pair.slave.source_files[1:]]
    out = []
    for role, path in items:
        out.append(InputFile(role, str(path), file_sha256(path), path.read_text(encoding="utf-8")))
    return tuple(out)


def input_hash(inputs: tuple[InputFile, ...], params: BuildParams) -> str:
    """SHA-256 over the format version, the build parameters and every input's hash."""
    doc = {
        "format_version": FORMAT_VERSION,
        "params": params.as_dict(),
        "inputs": [[i.role, i.sha256] for i in inputs],
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def check_fresh(artifact: Artifact, pair: PairSpec, where: str) -> None:
    """Refuse an artifact built from other input files than ``pair``'s current ones.

    Files are compared by role and content (SHA-256), not by path, so a moved or copied
    checkout keeps its artifacts.

    Raises:
        StaleArtifactError: Naming the first file that differs, and saying to rebuild.
    """
    current = collect_inputs(pair)
    rebuild = f"rebuild with `hhm build {pair.path} --force`"
    if [i.role for i in current] != [i.role for i in artifact.inputs]:
        raise StaleArtifactError(
            f"{where}: stale artifact: built from other input files "
            f"({', '.join(i.path for i in artifact.inputs)}); {rebuild}"
        )
    for now, then in zip(current, artifact.inputs):
        if now.sha256 != then.sha256:
            raise StaleArtifactError(
                f"{where}: stale artifact: {now.path} changed since it was built "
                f"(sha256 {now.sha256[:12]}, built from {then.sha256[:12]}); {rebuild}"
            )


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _dataset(group: h5py.Group, name: str, data: np.ndarray, unit: str) -> None:
    ds = group.create_dataset(name, data=data)
    ds.attrs["unit"] = unit


def _write_hull(group: h5py.Group, side: SideHull) -> None:
    group.attrs["point_count"] = side.point_count
    group.attrs["interior_count"] = side.interior_count
    group.attrs["volume_m3"] = side.hull.volume_m3
    _dataset(group, "hull_vertices_m", side.hull.vertices_m, "m")
    _dataset(group, "hull_faces", side.hull.faces.astype(np.int32), "index")
    _dataset(group, "hull_equations", side.hull.equations, "unit normal, m")
    _dataset(group, "scaled_vertices_m", side.scaled.vertices_m, "m")
    _dataset(group, "scaled_equations", side.scaled.equations, "unit normal, m")
    _dataset(group, "centroid_m", side.centroid_m, "m")
    _dataset(group, "transform_g_in_hand", side.transform_g_in_hand, "m (homogeneous)")
    _dataset(group, "points_index", side.points_index.astype(np.int32), "grid index")
    group["points_index"].attrs["grid_origin_m"] = side.grid_origin_m
    group["points_index"].attrs["granularity_m"] = side.granularity_m


def write_artifact(artifact: Artifact, path: Path) -> Path:
    """Write ``artifact`` to ``path`` atomically (temporary file, then rename)."""
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = artifact.format_version
        f.attrs["hhm_version"] = artifact.hhm_version
        f.attrs["created_utc"] = artifact.created_utc
        f.attrs["pair_name"] = artifact.pair_name
        f.attrs["input_sha256"] = artifact.input_sha256
        f.attrs["build_seconds"] = artifact.build_seconds
        params = f.create_group("params")
        for key, value in artifact.params.as_dict().items():
            params.attrs[key] = json.dumps(value) if isinstance(value, dict) else value
        inputs = f.create_group("inputs")
        for n, item in enumerate(artifact.inputs):
            ds = inputs.create_dataset(str(n), data=item.text, dtype=h5py.string_dtype())
            ds.attrs["role"] = item.role
            ds.attrs["path"] = item.path
            ds.attrs["sha256"] = item.sha256
        pairs = f.create_group("pairs")
        for pair in artifact.pairs:
            g = pairs.create_group(pair.finger)
            g.attrs["master_finger"] = pair.master_finger
            g.attrs["b"] = pair.b
            _write_hull(g.create_group("master"), pair.master)
            _write_hull(g.create_group("slave"), pair.slave)
            rbf = g["master"].create_group("rbf")
            _dataset(rbf, "nodes_m", pair.rbf.nodes_m, "m")
            _dataset(rbf, "node_values", pair.rbf.node_values, "1")
            _dataset(rbf, "weights", pair.rbf.weights, "1/m")
            _dataset(rbf, "poly", pair.rbf.poly, "(1, 1/m, 1/m, 1/m)")
        orient = f.create_group("orientation")
        for finger, rot in artifact.orientation_compensation.items():
            _dataset(orient, finger, rot, "1 (rotation)")
        excluded = f.create_group("excluded")
        for finger, reason in artifact.excluded.items():
            excluded.attrs[finger] = reason
        f.attrs["notes"] = json.dumps(list(artifact.notes))
    return Path(path)


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


class _DamagedError(Exception):
    """A dataset of the wrong shape or with non-finite values (becomes an ArtifactError)."""


def _array(group: h5py.Group, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """A numeric dataset of ``shape`` (None: any length), all finite."""
    ds = group[name]
    value = np.asarray(ds[()])
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    fits = value.ndim == len(shape) and all(s in (None, v) for s, v in zip(shape, value.shape))
    if not fits:
        raise _DamagedError(f"{ds.name} has shape {value.shape}, expected {want}")
    if value.dtype.kind not in "iuf":
        raise _DamagedError(f"{ds.name} holds {value.dtype}, expected numbers")
    if value.dtype.kind == "f" and not np.isfinite(value).all():
        raise _DamagedError(f"{ds.name} holds non-finite values")
    return value


def _read_hull(group: h5py.Group) -> SideHull:
    faces = _array(group, "hull_faces", (None, 3)).astype(np.int64)
    vertices = _array(group, "hull_vertices_m", (None, 3))
    scaled = _array(group, "scaled_vertices_m", (len(vertices), 3))
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise _DamagedError(f"{group.name}/hull_faces index vertices that do not exist")
    idx = group["points_index"]
    return SideHull(
        hull=Hull(vertices, faces, _array(group, "hull_equations", (len(faces), 4))),
        scaled=Hull(scaled, faces.copy(), _array(group, "scaled_equations", (len(faces), 4))),
        centroid_m=_array(group, "centroid_m", (3,)),
        transform_g_in_hand=_array(group, "transform_g_in_hand", (4, 4)),
        point_count=int(group.attrs["point_count"]),
        interior_count=int(group.attrs["interior_count"]),
        points_index=_array(group, "points_index", (None, 3)),
        grid_origin_m=np.asarray(idx.attrs["grid_origin_m"]),
        granularity_m=float(idx.attrs["granularity_m"]),
    )


def _read_params(group: h5py.Group) -> BuildParams:
    attrs = dict(group.attrs)
    scales = json.loads(_text(attrs.pop("finger_scales", "{}")))
    if not isinstance(scales, dict):
        raise _DamagedError(f"{group.name} finger_scales is not a mapping of finger to s")
    return BuildParams(
        **{k: float(v) for k, v in attrs.items()},
        finger_scales=tuple((str(k), float(v)) for k, v in scales.items()),
    )


def _text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_artifact(path: str | Path, pair: PairSpec | None = None) -> Artifact:
    """Open an artifact into frozen dataclasses.

    Args:
        path: The HDF5 file.
        pair: If given, the artifact must have been built from exactly these input files.

    Raises:
        ArtifactError: Missing, truncated, foreign or other-format-version file.
        StaleArtifactError: ``pair``'s files differ from the ones the artifact was built from.
    """
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(f"{path}: artifact not found (build it with `hhm build`)")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ArtifactError(
            f"{path}: not a readable HDF5 file (truncated or not an artifact: {exc})"
        ) from None
    try:
        with f:
            if _text(f.attrs.get("format", "")) != FORMAT:
                raise ArtifactError(f"{path}: an HDF5 file but not an hhm artifact")
            version = int(f.attrs["format_version"])
            if version != FORMAT_VERSION:
                raise ArtifactError(
                    f"{path}: artifact format version {version}, this hhm reads "
                    f"{FORMAT_VERSION}; rebuild with `hhm build --force`"
                )
            params = _read_params(f["params"])
            inputs = tuple(
                InputFile(
                    role=_text(ds.attrs["role"]),
                    path=_text(ds.attrs["path"]),
                    sha256=_text(ds.attrs["sha256"]),
                    text=ds.asstr()[()],
                )
                for _, ds in sorted(f["inputs"].items(), key=lambda kv: int(kv[0]))
            )
            pairs = []
            for finger, g in f["pairs"].items():
                master = _read_hull(g["master"])
                slave = _read_hull(g["slave"])
                r = g["master"]["rbf"]
                nodes = _array(r, "nodes_m", (None, 3))
                rbf = RbfTransition(
                    nodes,
                    _array(r, "node_values", (len(nodes),)),
                    _array(r, "weights", (len(nodes),)),
                    _array(r, "poly", (4,)),
                    master.hull,
                    master.scaled,
                )
                pairs.append(
                    PairArtifact(
                        finger=finger,
                        master_finger=_text(g.attrs["master_finger"]),
                        master=master,
                        slave=slave,
                        b=float(g.attrs["b"]),
                        rbf=rbf,
                    )
                )
            from hhm_cli.model.hand_file import ROLES

            pairs.sort(key=lambda p: ROLES.index(p.finger))
            artifact = Artifact(
                pair_name=_text(f.attrs["pair_name"]),
                params=params,
                inputs=inputs,
                input_sha256=_text(f.attrs["input_sha256"]),
                pairs=tuple(pairs),
                orientation_compensation={
                    k: _array(f["orientation"], k, (3, 3)) for k in f["orientation"]
                },
                excluded={k: _text(v) for k, v in f["excluded"].attrs.items()},
                notes=tuple(json.loads(_text(f.attrs.get("notes", "[]")))),
                hhm_version=_text(f.attrs["hhm_version"]),
                format_version=version,
                created_utc=_text(f.attrs["created_utc"]),
                build_seconds=float(f.attrs["build_seconds"]),
            )
    except _DamagedError as exc:
        raise ArtifactError(
            f"{path}: damaged artifact: {exc}; rebuild with `hhm build --force`"
        ) from None
    except (KeyError, ValueError, TypeError, OSError) as exc:
        raise ArtifactError(f"{path}: incomplete or damaged artifact ({exc})") from None
    if pair is not None:
        check_fresh(artifact, pair, str(path))
    return artifact
