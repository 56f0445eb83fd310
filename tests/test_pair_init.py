"""``hhm pair init``: joint maps chosen by how joints move the tips, checked against maps
known by construction."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.kinematics import build_hand
from hhm_cli.model.pair_file import load_pair
from hhm_cli.model.pair_init import fit_files

ROOT = Path(__file__).resolve().parent.parent
HANDS = ROOT / "hands"
TEST_HANDS = Path(__file__).parent / "hands"


def _kept_builds() -> Path:
    """pair init builds: a cache kept between runs beside the shipped pairs' (conftest's
    ``kept_dir``). Artifacts are named by their input hash, so a pair init whose fit writes
    the same pair file reuses the build, and any change to the fit, the hands or the builder
    builds anew (the four builds were 200 s of a CI run)."""
    from conftest import kept_dir

    return kept_dir("pair-init")


def _hhm(*args: str, cache: Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """The CLI with its build cache in ``cache`` (pair init builds), not the repository's."""
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=cwd,
        env={**os.environ, "HHM_CACHE_DIR": str(cache)},
    )


def test_a_hand_fitted_to_itself_gets_the_identity_map():
    """Master = slave: every joint must follow itself with scale 1 and offset 0, the thumb
    included (its fit searches permutations, scales and offsets)."""
    fit = fit_files(HANDS / "paradigmatic.yaml", HANDS / "paradigmatic.yaml")
    for finger in fit.fits:
        for j in finger.joints:
            assert j.source == j.slave_joint, (finger.role, j)
            assert abs(j.scale - 1.0) < 1e-3 and abs(j.offset_rad) < 1e-3, (finger.role, j)
        assert finger.rms_mm < 0.5, finger


def test_joints_are_paired_by_motion_not_by_name(tmp_path):
    """The coupled test hand with the index joints' names swapped: the joint named
    'index_mcp' is now the abduction, and it must follow the master abduction index_1."""
    text = (TEST_HANDS / "coupled_hand.urdf").read_text()
    text = text.replace('"index_abd"', '"TMP"').replace('"index_mcp"', '"index_abd"')
    text = text.replace('"TMP"', '"index_mcp"')
    (tmp_path / "swapped.urdf").write_text(text)
    hand = (
        (TEST_HANDS / "coupled_hand.yaml").read_text().replace("coupled_hand.urdf", "swapped.urdf")
    )
    (tmp_path / "swapped.yaml").write_text(hand)
    fit = fit_files(HANDS / "paradigmatic.yaml", tmp_path / "swapped.yaml")
    index = {j.slave_joint: j for j in next(f for f in fit.fits if f.role == "index").joints}
    assert index["index_mcp"].source == "index_1"  # physically the abduction
    assert index["index_abd"].source in ("index_2", "index_3", "index_4")  # a flexion


def test_pair_init_writes_a_pair_that_loads_builds_and_maps(tmp_path):
    out = tmp_path / "fitted.yaml"
    proc = _hhm(
        "pair", "init", str(HANDS / "paradigmatic.yaml"), str(TEST_HANDS / "coupled_hand.yaml"),
        "-o", str(out), "--finger", "thumb=thumb", "--finger", "index=index", cache=_kept_builds(),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    pair = load_pair(out)
    assert [e.slave_joint for e in pair.joint_map] == [
        "thumb_rot", "thumb_flex", "index_abd", "index_mcp",
    ]  # fmt: skip
    entries = {e.slave_joint: e for e in pair.joint_map}
    assert entries["index_abd"].source == "index_1"
    assert entries["index_mcp"].source == "index_2"  # the one driver: the MCP, the largest lever
    text = out.read_text()
    assert "fit RMS" in text
    # the thumb either was refitted in the band, and then fits better than before, or was
    # kept because the band fit did not improve on it: the numbers the file states say which
    refit = re.search(r"fit RMS ([\d.]+) mm, .*refitted in the band.*before: ([\d.]+) mm", text)
    kept = re.search(r"band fit \(([\d.]+) mm .*did not improve on this map's ([\d.]+) mm", text)
    assert (refit is None) != (kept is None), text
    if refit is not None:
        assert float(refit.group(1)) < float(refit.group(2))
    else:
        assert float(kept.group(1)) >= float(kept.group(2))
    kin = build_hand(load_hand(TEST_HANDS / "coupled_hand.yaml"))
    assert kin.finger("index").n_joints == 2


def _band_samples(pair_file: Path) -> int:
    """The sample count the band fit wrote into the thumb's comment."""
    line = next(x for x in pair_file.read_text().splitlines() if "samples in H_s" in x)
    return int(line.split("refitted in the band to the Cartesian targets, ")[1].split()[0])


def test_pair_init_settings_go_into_the_file_before_the_band_fit(tmp_path):
    """``--settings``: its sections reach the pair file verbatim (comments too), and the
    thumb is fitted to the band they set: a wider s (2.0 against the paper's 1.2) puts more
    of the same master thumb samples inside H_s. Without ``--settings`` the pair gets
    ``hands/settings/default.yaml``; ``paper`` writes no sections (the file format's
    defaults); the master named as a shipped hand from another folder."""
    settings = tmp_path / "settings.yaml"
    settings.write_text("build:\n  # wider, for the thumb's travel\n  scale: 2.0\n")
    args = [str(HANDS / "paradigmatic.yaml"), str(TEST_HANDS / "coupled_hand.yaml")]
    fingers = ["--finger", "thumb=thumb", "--finger", "index=index"]
    paper, wide = tmp_path / "paper.yaml", tmp_path / "wide.yaml"
    for out, extra in ((paper, ["--settings", "paper"]), (wide, ["--settings", str(settings)])):
        proc = _hhm("pair", "init", *args, "-o", str(out), *fingers, *extra, cache=_kept_builds())
        assert proc.returncode == 0, proc.stderr
    assert "  # wider, for the thumb's travel\n  scale: 2.0\n" in wide.read_text()
    assert load_pair(wide).build.scale == 2.0
    assert "build:" not in paper.read_text() and "mapping:" not in paper.read_text()
    assert load_pair(paper).build.scale == 1.2  # eq. (9)'s s in the paper
    assert load_pair(paper).build.master_limit_margin_rad == 0.0
    assert _band_samples(wide) > 1.5 * _band_samples(paper)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    test_hand = os.path.relpath(TEST_HANDS / "coupled_hand.yaml", elsewhere)
    proc = _hhm(
        "pair", "init", "paradigmatic", test_hand, "-o", "mine.yaml", *fingers,
        cache=_kept_builds(), cwd=elsewhere,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    written = (elsewhere / "mine.yaml").read_text()
    assert "\nmaster: paradigmatic\n" in written
    assert (HANDS / "settings" / "default.yaml").read_text().rstrip("\n") in written


def test_a_misspelt_hand_name_is_one_line_before_any_fit(tmp_path):
    """``hhm pair init paradigmatc ...``: one line naming the shipped hands, exit 2, nothing
    written (the name is resolved before the fit and the build)."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    out = tmp_path / "pair.yaml"
    res = CliRunner().invoke(app, ["pair", "init", "paradigmatc", "ubhand", "-o", str(out)])
    assert res.exit_code == 2
    assert "'paradigmatc' is not a shipped hand (valid: " in res.output
    assert res.output.count("\n") == 1 and not out.exists()


def test_settings_are_named_or_given_by_path():
    """``--settings``: a shipped name, ``paper`` (none), a file by path; anything else is
    one error naming the valid names."""
    from hhm_cli.errors import HandFileError
    from hhm_cli.model.pair_init import settings_file

    assert settings_file(None) == HANDS / "settings" / "default.yaml"
    assert settings_file("allegro") == HANDS / "settings" / "allegro.yaml"
    assert settings_file("paper") is None
    assert settings_file("mine.yaml") == Path("mine.yaml")
    with pytest.raises(HandFileError) as info:
        settings_file("alegro")
    assert "valid: paper, ability, allegro, default" in str(info.value)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("build:\n  scale: 2.0\nfingers: {}\n", "fingers: unknown key (a settings file holds only"),
        ("mapping:\n  posture: 1\n", "mapping.posture: unknown key (valid keys: "),
        ("build:\n  scale: -1\n", "build.scale: the hull scale s must be within"),
        ("build: [\n", "not valid YAML"),
        ("- scale\n", "expected a mapping of build, mapping"),
    ],
)  # fmt: skip
def test_bad_settings_are_one_line_naming_the_file_and_nothing_is_written(tmp_path, text, problem):
    (tmp_path / "out").mkdir()
    settings = tmp_path / "out" / "settings.yaml"
    settings.write_text(text)
    out = tmp_path / "out" / "pair.yaml"
    proc = _hhm(
        "pair", "init", str(HANDS / "paradigmatic.yaml"), str(TEST_HANDS / "coupled_hand.yaml"),
        "-o", str(out), "--settings", str(settings), cache=_kept_builds(),
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"hhm: error: {settings}: {problem}")
    assert len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in out.parent.iterdir()) == ["settings.yaml"]


def test_a_slave_joint_no_master_joint_matches_is_held():
    """Shadow's little finger has a palm-arch joint (LFJ5) before the four the master has:
    it follows nothing and is held; the abduction LFJ4 follows master little_1 (mirrored, as
    for every Shadow finger), the flexions follow the flexions in order."""
    fit = fit_files(HANDS / "paradigmatic.yaml", HANDS / "shadow_right.yaml")
    little = {j.slave_joint: j for j in next(f for f in fit.fits if f.role == "little").joints}
    assert little["LFJ5"].source is None and little["LFJ5"].scale == 0.0
    assert little["LFJ5"].offset_rad == 0.0  # home: LFJ5's range starts at 0
    assert [little[n].source for n in ("LFJ4", "LFJ3", "LFJ2", "LFJ1")] == [
        "little_1", "little_2", "little_3", "little_4",
    ]  # fmt: skip
    ring = {j.slave_joint: j for j in next(f for f in fit.fits if f.role == "ring").joints}
    assert little["LFJ4"].scale == ring["RFJ4"].scale


def test_a_missing_settings_file_is_one_line_and_nothing_is_written(tmp_path):
    out = tmp_path / "pair.yaml"
    missing = tmp_path / "absent.yaml"
    proc = _hhm(
        "pair", "init", str(HANDS / "paradigmatic.yaml"), str(TEST_HANDS / "coupled_hand.yaml"),
        "-o", str(out), "--settings", str(missing), cache=tmp_path / "cache",
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr == f"hhm: error: {missing}: cannot read: No such file or directory\n"
    assert not out.exists()
