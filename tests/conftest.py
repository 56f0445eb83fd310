"""Shared fixtures: paths to the shipped hands and the authors' reference data."""

from __future__ import annotations

import copy
import fcntl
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


@pytest.fixture(scope="session")
def shared_build(tmp_path_factory, worker_id):
    """``ensure_artifact`` of a shipped pair, built once per test run however many pytest-xdist
    workers ask for it: into a folder the workers share, under a lock per pair, so a second
    worker waits for the first's build and then reads it (a build takes 20-30 s; two at once
    on two cores take as long as both in a row, and starve the rest of the suite)."""
    from hhm_cli.build.builder import ensure_artifact

    root = tmp_path_factory.getbasetemp()
    shared = (root.parent if worker_id != "master" else root) / "shared_builds"
    shared.mkdir(exist_ok=True)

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
