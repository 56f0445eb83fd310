"""Bad hand and pair files: one clear line naming file and key, exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml
from conftest import HANDS, SHADOW_URDF
from typer.testing import CliRunner

from hhm_cli.cli import app
from hhm_cli.errors import HandFileError
from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.pair_file import load_pair

runner = CliRunner()


def _show_fails(path, *fragments: str, command: str = "hand") -> str:
    result = runner.invoke(app, [command, "show", str(path)])
    assert result.exit_code == 2, result.output
    err = result.stderr.strip()
    assert "\n" not in err, err
    assert "Traceback" not in result.output
    assert err.startswith("hhm: error: ")
    for fragment in fragments:
        assert fragment in err, err
    return err


def test_missing_key(write_yaml, paradigmatic_doc):
    del paradigmatic_doc["length_unit"]
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, str(path), "length_unit", "missing key")


def test_unknown_key(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][1]["colour"] = "red"
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, "fingers[1].colour", "unknown key", "valid keys: role, dh, model, planes")


def test_wrong_row_length(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][2]["dh"]["joints"][1] = [0, 40, 0, 85]
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, "fingers[2].dh.joints[1]", "5 entries", "got 4")


def test_lower_limit_above_upper(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][1]["dh"]["joints"][0] = [90, 0, 0, 15, -15]
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, "fingers[1].dh.joints[0]", "lower limit 15 is above upper limit -15")


def test_rotation_not_orthonormal(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][0]["dh"]["base"]["rotation"] = [[0, 0, 1], [0, -1, 0], [1, 0, 0.5]]
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, "fingers[0].dh.base.rotation", "not orthonormal")


def test_unknown_finger_role(write_yaml, paradigmatic_doc):
    paradigmatic_doc["fingers"][4]["role"] = "pinkie"
    path = write_yaml("h.yaml", paradigmatic_doc)
    _show_fails(path, "fingers[4].role", "'pinkie'", "thumb, index, middle, ring, little")


def test_file_not_found(tmp_path):
    _show_fails(tmp_path / "absent.yaml", "absent.yaml", "file not found")


def test_tip_frame_not_in_urdf(write_yaml):
    urdf = str(SHADOW_URDF)
    doc = {
        "name": "bad",
        "length_unit": "m",
        "fingers": [{"role": "thumb", "model": {"file": urdf, "tip_frame": "thumb_tip"}}],
    }
    path = write_yaml("h.yaml", doc)
    err = _show_fails(path, "fingers[0].model.tip_frame", "'thumb_tip' not in")
    assert "thtip" in err and "fftip" in err  # lists the frames it has


def test_joint_map_names_missing_joint(tmp_path):
    doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    doc["master"] = str(HANDS / "paradigmatic.yaml")
    doc["slave"] = str(HANDS / "ubhand.yaml")
    doc["joint_map"]["thumb_2"]["source"] = "thumb_9"
    path = tmp_path / "pair.yaml"
    path.write_text(yaml.safe_dump(doc))
    _show_fails(path, "joint_map.thumb_2.source", "'thumb_9' is not a master joint", command="pair")
    doc["joint_map"]["thumb_2"]["source"] = "thumb_1"
    doc["joint_map"]["thumb_7"] = {"source": "thumb_1"}
    path.write_text(yaml.safe_dump(doc))
    _show_fails(path, "joint_map.thumb_7", "not a slave joint", command="pair")


def test_unmappable_joint_counts_need_explicit_entries(tmp_path):
    """Shadow's 5-joint thumb cannot map by order from a 4-joint master thumb."""
    doc = {
        "name": "p",
        "master": str(HANDS / "paradigmatic.yaml"),
        "slave": str(HANDS.parent / "tests" / "hands" / "shadow.yaml"),
    }
    path = tmp_path / "pair.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(HandFileError, match=r"joint_map\.THJ5: missing key"):
        load_pair(path)


def test_errors_are_hhm_errors_from_python(write_yaml, paradigmatic_doc):
    """The library raises HandFileError (with file and key) for Python users too."""
    paradigmatic_doc["length_unit"] = "inch"
    path = write_yaml("h.yaml", paradigmatic_doc)
    with pytest.raises(HandFileError) as info:
        load_hand(path)
    assert info.value.key == "length_unit" and "m, cm, mm" in info.value.problem


def test_real_process_exit_code(tmp_path):
    """The installed entry point exits 2 with one stderr line (not only under CliRunner)."""
    proc = subprocess.run(
        [sys.executable, "-m", "hhm_cli", "hand", "show", str(tmp_path / "x.yaml")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "file not found" in proc.stderr


def test_shipped_files_all_load():
    """Every shipped hand and pair file loads; `hhm hands` lists them."""
    result = runner.invoke(app, ["hands"])
    assert result.exit_code == 0
    shipped = ("paradigmatic.yaml", "ubhand.yaml", "allegro_right.yaml", "paradigmatic_ubhand.yaml")
    for name in shipped:
        assert name in result.output
    pairs = sorted(HANDS.glob("paradigmatic_*.yaml"))
    assert len(pairs) == 7  # the seed, Allegro (right, left), Ability (two), G1 Dex3, Shadow
    for path in pairs:
        spec = load_pair(path)
        assert len(spec.joint_map) == sum(len(f.joints) for f in spec.slave.fingers), path.name


def test_hand_show_json_reports_tips_and_axes():
    import json

    result = runner.invoke(app, ["hand", "show", str(HANDS / "paradigmatic.yaml"), "--json"])
    assert result.exit_code == 0
    doc = json.loads(result.output)
    index = next(f for f in doc["fingers"] if f["role"] == "index")
    assert index["tip_at_home_m"] == pytest.approx([0.0, 0.024, 0.155])
    assert index["g_axes_in_hand"][0] == pytest.approx([1.0, 0.0, 0.0])
    assert [j["name"] for j in index["joints"]] == ["index_1", "index_2", "index_3", "index_4"]


def test_bad_mapping_section_values(tmp_path):
    """mapping.pull_into_slave_hull must be a boolean, mapping.transition one of its choices,
    and an unknown mapping key is refused, each named with its key."""
    doc = yaml.safe_load((HANDS / "paradigmatic_ubhand.yaml").read_text())
    doc["master"] = str(HANDS / "paradigmatic.yaml")
    doc["slave"] = str(HANDS / "ubhand.yaml")
    path = tmp_path / "pair.yaml"
    for key, value, fragment in (
        ("pull_into_slave_hull", "yes", "expected true or false"),
        ("transition", "linear", "not one of: radial, rbf"),
        ("blend", "joint", "blend"),
    ):
        bad = {**doc, "mapping": {**doc["mapping"], key: value}}
        path.write_text(yaml.safe_dump(bad))
        _show_fails(path, fragment, command="pair")


def test_hands_names_a_damaged_file_as_damaged(tmp_path, monkeypatch):
    """`hhm hands` lists each file by its keys; a file that is no YAML, or neither a hand
    nor a pair file, is listed as damaged with the reason (it was listed as a hand)."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.model import hand_file

    (tmp_path / "a_hand.yaml").write_text("name: h\nfingers: []\n")
    (tmp_path / "b_pair.yaml").write_text("name: p\nmaster: a.yaml\nslave: b.yaml\n")
    (tmp_path / "c_broken.yaml").write_text("name: [unclosed\n")
    (tmp_path / "d_other.yaml").write_text("just: a mapping\n")
    monkeypatch.setattr(hand_file, "HANDS_DIR", tmp_path)
    lines = CliRunner().invoke(app, ["hands"]).output.splitlines()
    kinds = [line.split()[0] for line in lines]
    assert kinds == ["hand", "pair", "damaged", "damaged"]
    assert "not YAML" in lines[2] and "neither a hand file" in lines[3]


def test_shipped_hands_are_named_from_any_folder(tmp_path):
    """A pair file anywhere may name a shipped hand (`master: paradigmatic`); it loads as the
    shipped pair does, a misspelt name lists the shipped ones, and `hhm pair init` writes
    shipped hands by name (a pair written outside hands/ used to hold
    ../../<checkout>/hands/..., broken once the checkout moved)."""
    import yaml

    from hhm_cli.errors import HandFileError
    from hhm_cli.model.pair_file import load_pair
    from hhm_cli.model.pair_init import PairFit, write_pair

    shipped = HANDS / "paradigmatic_ubhand.yaml"
    doc = yaml.safe_load(shipped.read_text())
    doc.update(master="paradigmatic", slave="ubhand")
    elsewhere = tmp_path / "deep" / "pair.yaml"
    elsewhere.parent.mkdir()
    elsewhere.write_text(yaml.safe_dump(doc))
    mine, theirs = load_pair(elsewhere), load_pair(shipped)
    assert mine.master.path == theirs.master.path == HANDS / "paradigmatic.yaml"
    assert mine.slave.path == HANDS / "ubhand.yaml"
    assert mine.joint_map == theirs.joint_map
    doc["master"] = "paradigmatc"
    elsewhere.write_text(yaml.safe_dump(doc))
    with pytest.raises(
        HandFileError, match=r"master: 'paradigmatc' is not a shipped hand \(valid: .*paradigmatic"
    ):
        load_pair(elsewhere)
    own = tmp_path / "my_hand.yaml"
    own.write_text((HANDS / "ubhand.yaml").read_text())
    written = write_pair(
        PairFit(HANDS / "paradigmatic.yaml", own, {}, ()), tmp_path / "sub" / "p.yaml"
    )
    lines = written.read_text().splitlines()
    assert "master: paradigmatic" in lines and "slave: ../my_hand.yaml" in lines


def test_master_option_takes_a_shipped_name_or_a_path():
    named = CliRunner().invoke(
        app,
        ["motion", "random", "--master", "paradigmatic", "--keys", "2", "--frames-per-key", "3"],
    )
    assert named.exit_code == 0, named.output
    bad = CliRunner().invoke(app, ["motion", "random", "--master", "nonesuch", "--keys", "2"])
    assert bad.exit_code == 2 and "'nonesuch' is not a shipped hand (valid:" in bad.output
