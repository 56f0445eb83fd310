"""Shared fixtures: paths to the shipped hands and the authors' reference data."""

from __future__ import annotations

import copy
import fcntl
import os
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
HANDS = ROOT / "hands"
DATA = ROOT / "tests" / "data"
REFERENCE_MOTION = DATA / "tips_to_tips_master.csv"
"""The authors' 801-frame motion (their reference CSV, copied so a clone tests on its own)."""
SHADOW_URDF = ROOT / "tests" / "hands" / "shadow_hand_right.urdf"
"""Shadow Hand URDF, Apache-2.0 (LICENSE.shadow_hand beside it)."""
SHADOW_HAND = ROOT / "tests" / "hands" / "shadow.yaml"


@pytest.fixture
def write_yaml(tmp_path):
    """Write a dict as YAML into tmp_path and return the file path."""

    def _write(name: str, doc: dict) -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(doc), encoding="utf-8")
        return path

    return _write


@pytest.fixture
def paradigmatic_doc() -> dict:
    """The shipped master hand file as a dict, to be mutated by a test."""
    return copy.deepcopy(yaml.safe_load((HANDS / "paradigmatic.yaml").read_text()))


BUILDER_CODE = ("hhm_cli/model", "hhm_cli/build", "hhm_cli/errors.py", "hhm_cli/atomic.py")
"""The code an artifact is made by: a change to any of it is a new cache folder."""


def builder_code_sha256() -> str:
    """A hash of every source file of :data:`BUILDER_CODE` (paths and bytes): artifacts built
    by one version of the builder are never reused by another."""
    import hashlib

    digest = hashlib.sha256()
    for entry in BUILDER_CODE:
        path = ROOT / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            digest.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def build_cache_dir() -> Path:
    """Where the test run keeps the shipped pairs' artifacts between runs: ``HHM_TEST_CACHE``,
    else ``$XDG_CACHE_HOME/hhm/test-builds`` (``~/.cache``), one folder per builder version.
    ``ensure_artifact`` still checks each file's input hash (hand, pair and model files, build
    parameters), so an edited hand file is rebuilt whatever the folder."""
    import os

    base = os.environ.get("HHM_TEST_CACHE")
    if base is None:
        home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = str(Path(home) / "hhm" / "test-builds")
    return Path(base) / builder_code_sha256()


def free_port() -> int:
    """A TCP port free on loopback now (for a test's explicit ``tcp/127.0.0.1:<port>``)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred, timeout: float = 5.0) -> bool:
    """Poll ``pred`` every 20 ms until it holds (True) or ``timeout`` seconds pass (False)."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return False


def kept_dir(name: str) -> Path:
    """A folder of :func:`build_cache_dir` kept between runs, for builds named by their input
    hash (``ensure_artifact`` rebuilds whatever does not match its inputs)."""
    path = build_cache_dir() / name
    path.mkdir(parents=True, exist_ok=True)
    return path


def cached_pinches(mapper, seeds) -> list:
    """``draw_pinches(mapper, seeds)``, kept between runs beside the test builds: drawing is
    bounded least squares from random starts, about a second a motion (fifty were 90 s of a
    CI run), and it is deterministic given its code, the master hand and numpy/scipy. So the
    key holds all of those; any change draws anew."""
    import hashlib
    import json

    import numpy as np
    import scipy

    from hhm_cli.evaluation.motion import Motion
    from hhm_cli.evaluation.pinches import draw_pinches

    digest = hashlib.sha256()
    for folder in ("hhm_cli/evaluation", "hhm_cli/model"):
        for f in sorted((ROOT / folder).rglob("*.py")):
            digest.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes() + b"\0")
    for f in mapper.master.hand.source_files:
        digest.update(Path(f).read_bytes())
    paired = [p.master_finger for p in mapper.pair_runtimes]
    digest.update(json.dumps([np.__version__, scipy.__version__, paired, list(seeds)]).encode())
    path = build_cache_dir() / "pinches" / f"{digest.hexdigest()[:20]}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            return [
                Motion(
                    tuple(m["joint_names"]),
                    data[f"q{i}"],
                    tuple(m["pair"]),
                    tuple(m["contact_rows"]),
                    tuple(tuple(t) for t in m["touching"]),
                )
                for i, m in enumerate(meta)
            ]
    motions = draw_pinches(mapper, list(seeds))
    meta = [
        {
            "joint_names": list(m.joint_names),
            "pair": list(m.pair),
            "contact_rows": list(m.contact_rows),
            "touching": [list(t) for t in m.touching],
        }
        for m in motions
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    scratch = path.with_name(f".{path.stem}.{os.getpid()}.npz")
    np.savez(scratch, meta=json.dumps(meta), **{f"q{i}": m.q for i, m in enumerate(motions)})
    os.replace(scratch, path)  # whole or not at all, whichever worker writes it
    return motions


@pytest.fixture(scope="session")
def shared_build():
    """``ensure_artifact`` of a shipped pair, built once however many pytest-xdist workers and
    test runs ask for it: into a cache folder kept between runs (:func:`build_cache_dir`,
    keyed on the builder's code), under a lock per pair, so a second worker waits for the
    first's build and then reads it (a build takes 20-60 s; five of them were a third of a
    fresh CI run)."""
    from hhm_cli.build.builder import ensure_artifact

    shared = build_cache_dir()
    shared.mkdir(parents=True, exist_ok=True)

    def _build(pair_file: Path):
        out = shared / f"{pair_file.stem}.h5"
        with open(shared / f"{pair_file.stem}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            return ensure_artifact(pair_file, out)

    return _build


@pytest.fixture(scope="session")
def seed_build(shared_build):
    """The seed pair built once per test run at the default parameters (about 25 s)."""
    return shared_build(HANDS / "paradigmatic_ubhand.yaml")


@pytest.fixture(scope="session")
def seed_pair():
    from hhm_cli.model.pair_file import load_pair

    return load_pair(HANDS / "paradigmatic_ubhand.yaml")


@pytest.fixture(scope="session")
def seed_mapper(seed_build):
    from hhm_cli.mapping.mapper import HybridMapper

    return HybridMapper.from_files(seed_build.path, HANDS / "paradigmatic_ubhand.yaml")


@pytest.fixture(scope="session")
def reference_motion():
    import numpy as np

    return np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)


@pytest.fixture(scope="session")
def seed_batch(seed_mapper, reference_motion):
    return seed_mapper.map_batch(reference_motion)


SLOW_FIXTURES = {"shared_build", "seed_build", "seed_mapper", "seed_batch"}
"""A test that needs a shipped pair's artifact is slow on a fresh machine (a build, 20-60 s,
and the mapping kernels' compile)."""
SLOW_MODULES = {
    "test_view",  # a real headless browser
    "test_serve",  # live Zenoh services
    "test_track",  # MediaPipe on a video
    "test_coupling",  # builds a coupled hand's artifact
    "test_pair_init",  # pair init fits and builds
    "test_shipped_slaves",
    "test_pinch_rounds",
    "test_step_floor",
    "test_compare",
    "test_closure",
}
"""Modules whose tests build, serve, browse or track."""


def pytest_collection_modifyitems(config, items):
    """Mark as ``slow`` every test that builds, serves, browses or tracks, so that
    ``pytest -m "not slow"`` is the quick loop of a change (the README's test command runs
    all of them)."""
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        if module in SLOW_MODULES or SLOW_FIXTURES & set(item.fixturenames):
            item.add_marker(pytest.mark.slow)
