"""`hhm map` and `hhm motion`: CSV in/out, streaming, errors with line and column."""

from __future__ import annotations

import io
import subprocess
import sys

import numpy as np
import pytest
from conftest import HANDS, REFERENCE_MOTION
from typer.testing import CliRunner

from hhm_cli.cli import app
from hhm_cli.evaluation.motion import tips_to_tips

runner = CliRunner()
PAIR = str(HANDS / "paradigmatic_ubhand.yaml")


def _args(seed_build, *extra):
    return ["map", *extra, "--artifact", str(seed_build.path), "--pair", PAIR]


def _read(text):
    return np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)


def test_map_file_equals_library_batch(seed_build, seed_batch, tmp_path):
    out = tmp_path / "slave.csv"
    result = runner.invoke(app, _args(seed_build, str(REFERENCE_MOTION), "-o", str(out)))
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert header[:4] == ["thumb_1", "thumb_2", "thumb_3", "thumb_4"] and len(header) == 20
    np.testing.assert_allclose(_read(out.read_text()), seed_batch.q_slave, atol=1e-11)
    assert "mapped 801 frames" in result.stderr
    assert "outside the model limits" in result.stderr and "little_3: 17" in result.stderr


def test_columns_are_matched_by_name(seed_build, seed_batch, tmp_path):
    q = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)[:50]
    names = REFERENCE_MOTION.read_text().splitlines()[0].split(",")
    order = np.random.default_rng(0).permutation(20)
    shuffled = tmp_path / "shuffled.csv"
    shuffled.write_text(
        ",".join(names[i] for i in order)
        + "\n"
        + "\n".join(",".join(repr(float(v)) for v in row[order]) for row in q)
        + "\n"
    )
    result = runner.invoke(app, _args(seed_build, str(shuffled)))
    assert result.exit_code == 0, result.output
    np.testing.assert_allclose(_read(result.stdout), seed_batch.q_slave[:50], atol=1e-11)


def test_with_gains_adds_k_and_thumb_pair(seed_build, seed_batch):
    result = runner.invoke(app, _args(seed_build, str(REFERENCE_MOTION), "--with-gains"))
    lines = result.stdout.splitlines()
    assert lines[0].endswith("k_index,k_middle,k_ring,k_little,thumb_pair")
    row100 = lines[101].split(",")
    assert row100[-1] == "index" and float(row100[-5]) == 1.0
    assert lines[1].split(",")[-1] == "none"


@pytest.mark.parametrize(
    ("cell", "fragment"),
    [("abc", "'abc' is not a number"), ("nan", "nan is not finite"), ("inf", "inf is not finite")],
)
def test_bad_cell_names_line_and_column_and_leaves_no_file(seed_build, tmp_path, cell, fragment):
    lines = REFERENCE_MOTION.read_text().splitlines()[:6]
    cells = lines[4].split(",")
    cells[6] = cell
    lines[4] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.csv"
    result = runner.invoke(app, _args(seed_build, str(bad), "-o", str(out)))
    assert result.exit_code == 2
    assert f"line 5, column 'index_3': {fragment}" in result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.output
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_wrong_cell_count_missing_and_unknown_columns(seed_build, tmp_path):
    lines = REFERENCE_MOTION.read_text().splitlines()[:4]
    short = tmp_path / "short.csv"
    short.write_text("\n".join([*lines, "1,2,3"]) + "\n")
    result = runner.invoke(app, _args(seed_build, str(short)))
    assert result.exit_code == 2 and "line 5: 3 cells, the header has 20" in result.stderr
    missing = tmp_path / "missing.csv"
    missing.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    result = runner.invoke(app, _args(seed_build, str(missing)))
    assert result.exit_code == 2 and "missing column 'little_4'" in result.stderr
    unknown = tmp_path / "unknown.csv"
    unknown.write_text("\n".join([lines[0] + ",wrist", *(x + ",0" for x in lines[1:])]) + "\n")
    result = runner.invoke(app, _args(seed_build, str(unknown)))
    assert result.exit_code == 2 and "unknown column 'wrist'" in result.stderr


def test_skip_bad_rows_reports_and_continues(seed_build, tmp_path):
    lines = REFERENCE_MOTION.read_text().splitlines()[:6]
    lines[2] = lines[2].replace("0.0168776387", "x")
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    result = runner.invoke(app, _args(seed_build, str(bad), "--skip-bad-rows"))
    assert result.exit_code == 0
    assert _read(result.stdout).shape == (4, 20)
    assert "skipped" in result.stderr and "line 3" in result.stderr


def test_stdin_streams_row_by_row(seed_build, seed_mapper, reference_motion):
    """From stdin each row is mapped and flushed at once: an output row arrives before the
    input is closed, and the stream equals map() frame by frame."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hhm_cli", *_args(seed_build, "-")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = REFERENCE_MOTION.read_text().splitlines()
    proc.stdin.write(lines[0] + "\n" + lines[1] + "\n")
    proc.stdin.flush()
    header = proc.stdout.readline()
    first = proc.stdout.readline()  # would block forever without per-row flushing
    assert header.startswith("thumb_1,") and first.count(",") == 19
    proc.stdin.write("\n".join(lines[2:121]) + "\n")
    proc.stdin.close()
    rest = proc.stdout.read()
    assert proc.wait(timeout=60) == 0, proc.stderr.read()
    got = _read(header + first + rest)
    seed_mapper.reset()
    expected = np.array([seed_mapper.map(q).q_slave for q in reference_motion[:120]])
    np.testing.assert_allclose(got, expected, atol=1e-11)


def test_motion_generator_reproduces_the_reference(tmp_path):
    """N = 801 reproduces tips_to_tips_master.csv (to its 1e-10 rounding); N = 8000 is Fig. 7's."""
    out = tmp_path / "m.csv"
    result = runner.invoke(app, ["motion", "tips-to-tips", "--samples", "801", "-o", str(out)])
    assert result.exit_code == 0
    ref = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)
    np.testing.assert_allclose(_read(out.read_text()), ref, atol=2e-10)
    assert out.read_text().splitlines()[0] == REFERENCE_MOTION.read_text().splitlines()[0]
    big = tips_to_tips(8000)
    assert big.q.shape == (8000, 20) and big.contact_rows == (1000, 3000, 4999, 6999)
    np.testing.assert_allclose(big.q[0], ref[0])
    np.testing.assert_allclose(big.q[-1], ref[-1])
    result = runner.invoke(app, ["motion", "tips-to-tips", "--samples", "3"])
    assert result.exit_code == 2 and "at least 9" in result.stderr


def test_stdin_to_file_leaves_no_partial_file_on_error(seed_build, tmp_path):
    lines = [*REFERENCE_MOTION.read_text().splitlines()[:5], "1,2,3"]
    out = tmp_path / "out.csv"
    result = runner.invoke(app, _args(seed_build, "-", "-o", str(out)), input="\n".join(lines))
    assert result.exit_code == 2 and "line 6: 3 cells" in result.stderr
    assert list(tmp_path.iterdir()) == []
    good = "\n".join(lines[:5]) + "\n"
    assert runner.invoke(app, _args(seed_build, "-", "-o", str(out)), input=good).exit_code == 0
    assert _read(out.read_text()).shape == (4, 20)


def test_artifact_of_another_pair_is_refused(seed_build):
    """--artifact built from other hand files than --pair: one line saying to rebuild."""
    result = runner.invoke(
        app,
        [
            "map",
            str(REFERENCE_MOTION),
            "--artifact",
            str(seed_build.path),
            "--pair",
            str(HANDS / "paradigmatic_allegro.yaml"),
        ],
    )
    assert result.exit_code == 2
    assert "stale artifact" in result.stderr and "rebuild with `hhm build" in result.stderr
    assert result.stderr.count("\n") == 1
