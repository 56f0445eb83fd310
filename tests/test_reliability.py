"""Bad and hostile input: one line naming the file, row, key or field, exit code 2, no traceback,
no file left behind; and checks that can fail before a long job run before it."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from conftest import HANDS, REFERENCE_MOTION
from typer.testing import CliRunner

from hhm_cli.cli import app

runner = CliRunner()
PAIR = str(HANDS / "paradigmatic_ubhand.yaml")
HEADER = REFERENCE_MOTION.read_text().splitlines()[0]


def _one_line_exit_2(result, *needles: str) -> str:
    """The error contract: exit 2, exactly one line on stderr, no traceback, naming things."""
    err = result.stderr
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert err.count("\n") == 1 and err.startswith("hhm: error: "), err
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def _hhm(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args], capture_output=True, timeout=300, **kw
    )


def _proc_one_line_exit_2(proc: subprocess.CompletedProcess, *needles: str) -> str:
    err = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode == 2, (proc.returncode, err)
    lines = [ln for ln in err.splitlines() if not ln.startswith("hhm: ") or "error" in ln]
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def _map_args(seed_build, *extra: str) -> list[str]:
    return ["map", *extra, "--artifact", str(seed_build.path), "--pair", PAIR]


# ------------------------------------------------------------------------------ CSV input


def test_non_utf8_csv_file_names_file_and_line(seed_build, tmp_path):
    bad = tmp_path / "latin1.csv"
    rows = REFERENCE_MOTION.read_bytes().splitlines()[:4]
    bad.write_bytes(b"\n".join([*rows[:3], b"0.1\xe9" + rows[3][3:]]) + b"\n")
    result = runner.invoke(app, _map_args(seed_build, str(bad)))
    _one_line_exit_2(result, "latin1.csv", "line 4", "not UTF-8", "0xe9")


def test_non_utf8_on_stdin_under_a_strict_utf8_locale(seed_build):
    data = (HEADER + "\n").encode() + b"\xff\xfe,0\n"
    env = {**os.environ, "LC_ALL": "C.UTF-8", "PYTHONUTF8": "0"}
    env.pop("PYTHONIOENCODING", None)
    proc = _hhm(*_map_args(seed_build, "-"), input=data, env=env)
    _proc_one_line_exit_2(proc, "<stdin>", "line 2", "not UTF-8")


def test_binary_garbage_is_not_a_csv(seed_build, tmp_path):
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes((HEADER + "\n").encode() + np.random.default_rng(3).bytes(64 * 1024))
    result = runner.invoke(app, _map_args(seed_build, str(garbage)))
    _one_line_exit_2(result, "garbage.csv", "line ")


def test_a_2mb_cell_is_refused_naming_the_line(seed_build, tmp_path):
    big = tmp_path / "big.csv"
    big.write_text(HEADER + "\n" + "1" * 2_000_000 + ",0" * 19 + "\n")
    result = runner.invoke(app, _map_args(seed_build, str(big)))
    _one_line_exit_2(result, "big.csv", "line 2", "longer than 131072 characters")


def test_a_byte_order_mark_is_accepted(seed_build, seed_batch, tmp_path):
    """Spreadsheets write a UTF-8 BOM; it is not part of the first column's name."""
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + b"\n".join(REFERENCE_MOTION.read_bytes().splitlines()[:11]))
    out = tmp_path / "out.csv"
    result = runner.invoke(app, _map_args(seed_build, str(bom), "-o", str(out)))
    assert result.exit_code == 0, result.output
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(got, seed_batch.q_slave[:10], atol=1e-11)


def test_closed_stdin_is_one_line(seed_build):
    proc = subprocess.run(
        [sys.executable, "-m", "hhm_cli", *_map_args(seed_build, "-")],
        capture_output=True,
        stdin=subprocess.DEVNULL,
        preexec_fn=lambda: os.close(0),
        timeout=300,
    )
    _proc_one_line_exit_2(proc, "<stdin>", "standard input is closed")


# ------------------------------------------------------------------------------ output files


def test_stream_and_file_modes_both_create_the_output_folder(seed_build, tmp_path):
    rows = "\n".join(REFERENCE_MOTION.read_text().splitlines()[:6]) + "\n"
    for mode, extra in (("stream", {"input": rows}), ("file", {})):
        out = tmp_path / mode / "deeper" / "slave.csv"
        src = "-" if mode == "stream" else str(REFERENCE_MOTION)
        result = runner.invoke(app, _map_args(seed_build, src, "-o", str(out)), **extra)
        assert result.exit_code == 0, result.output
        assert out.is_file() and out.read_text().startswith("thumb_1,")


def test_unwritable_output_fails_before_mapping(seed_build, tmp_path):
    """The output's folder cannot be made (a file stands in the way): one line, and nothing
    was mapped first. (Tests run as root, for whom permission bits do not stop a write.)"""
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    for src, extra in (("-", {"input": HEADER + "\n"}), (str(REFERENCE_MOTION), {})):
        out = blocker / "slave.csv"
        result = runner.invoke(app, _map_args(seed_build, src, "-o", str(out)), **extra)
        _one_line_exit_2(result, str(out), "cannot create the folder")
        assert "mapped" not in result.stderr


def test_sigterm_while_streaming_to_a_file_leaves_nothing(seed_build, tmp_path):
    out = tmp_path / "out.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hhm_cli", *_map_args(seed_build, "-", "-o", str(out))],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        rows = REFERENCE_MOTION.read_text().splitlines()
        proc.stdin.write(("\n".join(rows[:40]) + "\n").encode())
        proc.stdin.flush()
        tmp = tmp_path / f".out.csv.{proc.pid}.tmp"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (tmp.exists() and tmp.stat().st_size > 100):
            time.sleep(0.05)
        assert tmp.exists(), "the stream never wrote its temporary file"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
    assert list(tmp_path.iterdir()) == []


def test_read_only_cache_fails_before_the_build(tmp_path):
    """The default artifact's folder cannot be written: said before any workspace is sampled."""
    blocker = tmp_path / "cache_is_a_file"
    blocker.write_text("x")
    env = {**os.environ, "HHM_CACHE_DIR": str(blocker / "cache")}
    proc = _hhm("build", PAIR, env=env)
    err = _proc_one_line_exit_2(proc, "cache_is_a_file", "cannot create the folder")
    assert "workspace" not in err


def test_export_stl_to_a_file_name_writes_one_file(seed_build, tmp_path):
    import trimesh

    out = tmp_path / "hulls.stl"
    result = runner.invoke(app, ["export", str(seed_build.path), "--format", "stl", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.is_file()
    faces = sum(2 * len(p.master.hull.faces) for p in seed_build.artifact.pairs)
    faces += sum(2 * len(p.slave.hull.faces) for p in seed_build.artifact.pairs)
    assert len(trimesh.load(out, force="mesh").faces) == faces
    folder = tmp_path / "meshes"
    result = runner.invoke(
        app, ["export", str(seed_build.path), "--format", "ply", "-o", str(folder)]
    )
    assert result.exit_code == 0 and len(list(folder.glob("*.ply"))) == 16
    result = runner.invoke(
        app, ["export", str(seed_build.path), "--format", "glb", "-o", str(tmp_path / "x.stl")]
    )
    _one_line_exit_2(result, "x.stl", "*.glb")


# ------------------------------------------------------------------------------ hand and pair files


def test_finger_map_that_leaves_a_slave_finger_out(write_yaml):
    doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    doc["fingers"] = {"thumb": "thumb", "index": "index", "middle": "middle", "ring": "ring"}
    doc["master"], doc["slave"] = str(HANDS / "paradigmatic.yaml"), str(HANDS / "ubhand.yaml")
    path = write_yaml("pair.yaml", doc)
    for command in (["pair", "show", str(path)], ["build", str(path)]):
        result = runner.invoke(app, command)
        _one_line_exit_2(result, "fingers.little", "thumb, index, middle, ring, little")


@pytest.mark.parametrize("scale", ["inf", "nan", "1", "0.5", "11"])
def test_bad_scale_fails_before_the_build(scale):
    result = runner.invoke(app, ["build", PAIR, "--scale", scale])
    _one_line_exit_2(result, "build.scale", "(1, 10]")


@pytest.mark.parametrize(
    ("by_finger", "key", "needle"),
    [
        ({"thumb": 2.0}, "build.scale_by_finger.thumb", "valid keys: index, middle, ring, little"),
        ({"pinky": 2.0}, "build.scale_by_finger.pinky", "valid keys: index, middle, ring, little"),
        ({"little": 1.0}, "build.scale_by_finger.little", "(1, 10]"),
        ({"little": "wide"}, "build.scale_by_finger.little", "expected a number"),
        ([2.0], "build.scale_by_finger", "expected a mapping"),
    ],
)
def test_bad_scale_by_finger_fails_before_the_build(write_yaml, by_finger, key, needle):
    doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    doc["master"], doc["slave"] = str(HANDS / "paradigmatic.yaml"), str(HANDS / "ubhand.yaml")
    doc["build"]["scale_by_finger"] = by_finger
    path = write_yaml("pair.yaml", doc)
    for command in (["pair", "show", str(path)], ["build", str(path)]):
        _one_line_exit_2(runner.invoke(app, command), "pair.yaml", key, needle)


def test_the_command_lines_scale_is_every_pairs_and_its_d_keeps_the_files_own():
    """``hhm build --scale`` sets s for every pair (the seed pair file's little 2.6 goes);
    ``--granularity-mm`` alone keeps the file's s and per-finger s."""
    from hhm_cli.model.pair_file import load_pair, overridden_build_params

    params = load_pair(HANDS / "paradigmatic_ubhand.yaml").build
    assert [params.scale_of(f) for f in ("index", "little")] == [2.2, 2.6]
    paper = overridden_build_params(params, scale=1.2)
    assert [paper.scale_of(f) for f in ("index", "middle", "ring", "little")] == [1.2] * 4
    coarse = overridden_build_params(params, granularity_m=0.002)
    assert coarse.granularity_m == 0.002 and coarse.finger_scales == params.finger_scales
    assert coarse.scale == 2.2


@pytest.mark.parametrize(
    ("value", "needle"),
    [(1e300, "longer than any hand"), (10**400, "number too large"), (1e5, "longer than any hand")],
)
def test_absurd_link_lengths(write_yaml, paradigmatic_doc, value, needle):
    paradigmatic_doc["fingers"][1]["dh"]["joints"][1][1] = value
    path = write_yaml("h.yaml", paradigmatic_doc)
    result = runner.invoke(app, ["hand", "show", str(path)])
    _one_line_exit_2(result, "fingers[1].dh.joints[1][1]", needle)


def test_far_finger_base_is_refused(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][2]["dh"]["base"]["translation"] = [0, 0, 5000]
    path = write_yaml("h.yaml", paradigmatic_doc)
    result = runner.invoke(app, ["hand", "show", str(path)])
    _one_line_exit_2(result, "fingers[2].dh.base.translation[2]", "longer than any hand")


def test_non_utf8_hand_file(tmp_path):
    path = tmp_path / "h.yaml"
    path.write_bytes((HANDS / "paradigmatic.yaml").read_bytes().replace(b"name:", b"n\xe4me:", 1))
    result = runner.invoke(app, ["hand", "show", str(path)])
    _one_line_exit_2(result, "h.yaml", "not UTF-8", "0xe4")


def test_malformed_urdf_is_one_line_with_the_parsers_reason(tmp_path):
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"/><link name="b"/>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>'
    )
    hand = tmp_path / "h.yaml"
    hand.write_text(
        yaml.safe_dump(
            {
                "name": "bad",
                "length_unit": "m",
                "fingers": [{"role": "thumb", "model": {"file": "bad.urdf", "tip_frame": "b"}}],
            }
        )
    )
    proc = _hhm("hand", "show", str(hand))
    err = proc.stderr.decode()
    assert proc.returncode == 2 and err.count("\n") == 1, err  # nothing from the parser itself
    assert "bad.urdf: not a valid URDF model: Joint [j] is of type REVOLUTE" in err


# ------------------------------------------------------------------------------ artifacts


def test_artifact_dataset_of_the_wrong_shape(seed_build, tmp_path):
    broken = tmp_path / "broken.h5"
    shutil.copy(seed_build.path, broken)
    with h5py.File(broken, "r+") as f:
        del f["pairs/index/master/centroid_m"]
        f["pairs/index/master"].create_dataset("centroid_m", data=np.zeros(2))
    result = runner.invoke(app, ["inspect", str(broken)])
    _one_line_exit_2(result, "broken.h5", "/pairs/index/master/centroid_m", "shape (2,)")


def test_artifact_with_non_finite_values(seed_build, tmp_path):
    broken = tmp_path / "nan.h5"
    shutil.copy(seed_build.path, broken)
    with h5py.File(broken, "r+") as f:
        f["orientation/index"][0, 0] = np.nan
    result = runner.invoke(app, ["inspect", str(broken)])
    _one_line_exit_2(result, "nan.h5", "/orientation/index", "non-finite")


# ------------------------------------------------------------------------------ nothing swallowed


def test_ik_non_convergence_is_reported_by_map(seed_build, seed_pair, tmp_path):
    """Solves that stop at the iteration limit are reported by `hhm map`, and fewer
    iterations leave more of them (the shipped settings leave a few on this motion too)."""
    from hhm_cli.io.batch import map_file
    from hhm_cli.mapping.mapper import HybridMapper

    pair = replace(seed_pair, mapping=replace(seed_pair.mapping, max_iterations=1))
    mapper = HybridMapper(seed_build.artifact, pair)
    report = map_file(mapper, REFERENCE_MOTION, tmp_path / "out.csv")
    assert report.frames == 801 and report.ik_not_converged > 0
    assert f"{report.ik_not_converged} IK solves stopped" in report.summary()
    full = map_file(HybridMapper(seed_build.artifact, seed_pair), REFERENCE_MOTION, tmp_path / "b")
    assert full.ik_not_converged < report.ik_not_converged


def test_out_of_limit_count_is_the_mappers_own(seed_mapper, tmp_path):
    """Stream and batch report the same out-of-limit frames: 32 frames of the authors' motion
    hold a master joint beyond the model's limits (checked here against the limits directly)."""
    from hhm_cli.io.batch import map_file, map_stream

    q = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)
    lo, hi = seed_mapper.master.lower_rad, seed_mapper.master.upper_rad
    expected = int(((q < lo - 1e-6) | (q > hi + 1e-6)).any(axis=1).sum())
    batch = map_file(seed_mapper, REFERENCE_MOTION, tmp_path / "b.csv")
    with REFERENCE_MOTION.open() as src, (tmp_path / "s.csv").open("w") as sink:
        stream = map_stream(seed_mapper, src, sink)
    assert batch.frames_out_of_limits == stream.frames_out_of_limits == expected
    assert batch.out_of_limits_by_joint == stream.out_of_limits_by_joint


@pytest.mark.slow
def test_contact_refinement_cut_short_is_said(seed_pair, monkeypatch):
    """A refinement stopped by its round limit reports itself incomplete, and the build says
    so in the artifact's notes; one run to the end reports complete and contains every voxel
    of the short one."""
    import hhm_cli.build.builder as build_mod
    from hhm_cli.build.workspace import (
        ReachabilityOracle,
        hand_voxels,
        refine_contact_voxels,
    )
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.model.pair_file import BuildParams

    kin = build_hand(seed_pair.master)
    fingers = (kin.finger("thumb"), kin.finger("index"))

    def oracles():
        vox = hand_voxels(fingers, 0.004, 0.008)
        return tuple(
            ReachabilityOracle(kin.finger(r), vox.grid, vox.by_role[r]) for r in ("thumb", "index")
        )

    short = refine_contact_voxels(*oracles(), max_rounds=1)
    full = refine_contact_voxels(*oracles())
    assert not short.complete and short.rounds == 1
    assert full.complete and full.rounds > 1
    assert np.isin(short.flat, full.flat).all()

    def one_round(thumb, finger):
        return refine_contact_voxels(thumb, finger, max_rounds=1)

    monkeypatch.setattr(build_mod, "refine_contact_voxels", one_round)
    coarse = BuildParams(granularity_m=0.004, scale=1.2, tip_step_m=0.008)
    artifact = build_mod.build_artifact(seed_pair, coarse)
    assert artifact.notes and all("stopped after 1 rounds" in n for n in artifact.notes)


def test_progress_prints_plain_lines_when_not_a_terminal():
    import io

    from hhm_cli.cli import StageProgress

    sink = io.StringIO()
    with StageProgress(sink) as progress:
        for frac in (0.0, 0.1, 0.3, 0.3, 0.6, 1.0):
            progress.update("master workspace: thumb", frac)
        assert sink.getvalue().splitlines()[-1] == "hhm: master workspace: thumb: 100%"
    assert sink.getvalue().splitlines() == [
        f"hhm: master workspace: thumb: {p}%" for p in (0, 25, 50, 100)
    ]


def test_pair_show_prints_units_not_a_dict():
    result = runner.invoke(app, ["pair", "show", PAIR])
    assert result.exit_code == 0
    assert "{" not in result.stdout.split("build:")[1]
    assert "d = 1 mm, s = " in result.stdout and "master limit margin" in result.stdout


def test_tests_read_nothing_outside_the_repository():
    """A plain clone tests on its own: no test or test hand file reaches above the checkout
    for the project's shared folder (the pattern is assembled so it does not match itself)."""
    import re

    pattern = re.compile(r"(\.\./)+" + "shared")
    root = Path(__file__).resolve().parent
    for path in [*root.glob("*.py"), *root.glob("hands/*.yaml")]:
        assert not pattern.search(path.read_text()), path


def test_plot_draws_the_hands_or_says_why_not(seed_build, tmp_path):
    from hhm_cli.view.plot import plot_artifact

    png = tmp_path / "hulls.png"
    path, note = plot_artifact(seed_build.artifact, png)
    assert note == "" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    moved = tmp_path / "moved.h5"
    shutil.copy(seed_build.path, moved)
    with h5py.File(moved, "r+") as f:
        for ds in f["inputs"].values():
            if ds.attrs["role"] == "pair":
                ds.attrs["path"] = str(tmp_path / "gone.yaml")
    result = runner.invoke(app, ["plot", str(moved), "-o", str(tmp_path / "b.png")])
    assert result.exit_code == 0 and "hands not drawn: pair file" in result.stderr
    assert (tmp_path / "b.png").is_file()


def test_errors_quoting_input_with_line_breaks_stay_one_line(seed_build, tmp_path, write_yaml):
    """Found by the fuzz tests: a quoted CSV cell or a YAML key holding a newline was echoed
    into the message, which then spanned two lines."""
    csv_file = tmp_path / "cell.csv"
    names = HEADER.split(",")
    csv_file.write_text(HEADER + "\n" + ",".join(['"0\n1"'] + ["0"] * (len(names) - 1)) + "\n")
    _one_line_exit_2(runner.invoke(app, _map_args(seed_build, str(csv_file))), "\\n")
    path = write_yaml("k.yaml", {"name": "x", "length_unit": "m", "fingers": [], "bad\nkey": 1})
    _one_line_exit_2(runner.invoke(app, ["hand", "show", str(path)]), "bad\\nkey")


def test_output_onto_an_existing_folder_is_one_line(seed_build, tmp_path):
    folder = tmp_path / "already_a_folder"
    folder.mkdir()
    result = runner.invoke(app, _map_args(seed_build, str(REFERENCE_MOTION), "-o", str(folder)))
    _one_line_exit_2(result, "already_a_folder", "is a folder, expected a file name")


def test_inspect_says_why_it_skips_the_orientation_report(seed_build, tmp_path):
    """The pair file an artifact was built from is gone: the summary is still printed, and
    the orientation report is replaced by the reason."""
    moved = tmp_path / "moved.h5"
    shutil.copy(seed_build.path, moved)
    with h5py.File(moved, "r+") as f:
        for ds in f["inputs"].values():
            if ds.attrs["role"] == "pair":
                ds.attrs["path"] = str(tmp_path / "gone.yaml")
    result = runner.invoke(app, ["inspect", str(moved)])
    assert result.exit_code == 0, result.output
    assert "orientation mismatch not computed: the pair file it was built from" in result.stdout
    assert "gone.yaml) is gone" in result.stdout


def test_motion_commands_take_another_master_hand(tmp_path, paradigmatic_doc, write_yaml):
    """--master: the same generator on another hand file (here the paradigmatic hand with a
    longer index), whose joint names head the CSV; a bad hand file is one line."""
    paradigmatic_doc["fingers"][1]["dh"]["joints"][1][1] = 45
    hand = write_yaml("long_index.yaml", paradigmatic_doc)
    out = tmp_path / "r.csv"
    result = runner.invoke(
        app,
        [
            "motion",
            "random",
            "--master",
            str(hand),
            "--keys",
            "2",
            "--frames-per-key",
            "5",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert out.read_text().splitlines()[0] == HEADER and len(out.read_text().splitlines()) == 12
    _one_line_exit_2(
        runner.invoke(app, ["motion", "pinches", "--master", str(tmp_path / "none.yaml")]),
        "none.yaml",
        "file not found",
    )
