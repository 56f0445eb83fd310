"""The paper's evaluation (sec. III, Figs. 6-7) on a shortened tips-to-tips motion."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from hhm_cli.cli import app
from hhm_cli.evaluation.baselines import HandAlignment
from hhm_cli.evaluation.baselines.cartesian import CartesianMapping
from hhm_cli.evaluation.baselines.virtual_object import VirtualObjectMapping, _sphere
from hhm_cli.evaluation.compare import run_comparison, run_poses, write_report
from hhm_cli.evaluation.motion import tips_to_tips

runner = CliRunner()


@pytest.fixture(scope="module")
def comparison(seed_mapper):
    motion = tips_to_tips(1201)  # 150 frames per approach: the shortened Fig. 7 motion
    return run_comparison(seed_mapper, motion.q, motion.pair)


def test_hybrid_shape_error_is_zero_outside_every_scaled_hull(comparison):
    """Outside every H_s (all k = 0) the hybrid output is the joint map: shape error 0."""
    far = (comparison.hybrid.k == 0).all(axis=1)
    assert far.sum() > 450  # 495 of 1201 with the seed pair's s = 2.2
    assert (comparison.shape_rad["hybrid"][far] == 0.0).all()


def test_hybrid_beats_joint_mapping_inside_and_reaches_contact(comparison):
    """Inside the pair's hull, the hybrid's thumb-finger distance error is below the joint
    mapping's in every sub-motion, and (near) zero at contact."""
    labels = np.array(comparison.submotion)
    for finger in ("index", "middle", "ring", "little"):
        sel = (labels == finger) & comparison.inside
        assert sel.sum() > 20, finger
        hybrid = np.median(comparison.distance_mm["hybrid"][sel])
        joint = np.median(comparison.distance_mm["joint"][sel])
        assert hybrid < joint, (finger, hybrid, joint)
        assert comparison.distance_mm["hybrid"][sel].min() < 1.0, finger


def test_cartesian_shape_error_outside_is_higher_than_hybrid(comparison):
    outside = ~comparison.inside
    assert np.median(comparison.shape_rad["cartesian"][outside]) > 0.5
    assert np.median(comparison.shape_rad["hybrid"][outside]) == 0.0


def test_summary_rows_cover_every_submotion_method_and_region(comparison, tmp_path):
    rows = comparison.rows
    assert {(r.submotion, r.region) for r in rows} == {
        (f, reg) for f in ("index", "middle", "ring", "little") for reg in ("inside", "outside")
    }
    assert {r.method for r in rows} == {"joint", "cartesian", "virtual_object", "hybrid"}
    report = write_report(comparison, tmp_path, "test")
    names = {f.name for f in report.files}
    assert names == {"summary.csv", "summary.md", "fig6_tips_and_gains.png", "fig7_errors.png"}
    with (tmp_path / "summary.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(rows) == 32
    hybrid_out = [r for r in table if r["method"] == "hybrid" and r["region"] == "outside"]
    assert all(float(r["shape_median_rad"]) == 0.0 for r in hybrid_out)
    for png in ("fig6_tips_and_gains.png", "fig7_errors.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


def test_hand_alignment_maps_master_middle_home_tip_to_slave_home_tip(seed_mapper):
    """The baselines' hand frames are anchored on the middle finger: its home tip maps onto
    the slave middle finger's home tip, so the Cartesian baseline keeps it at home."""
    align = HandAlignment.from_hands(seed_mapper.pair, seed_mapper.master, seed_mapper.slave)
    m, s = seed_mapper.master.finger("middle"), seed_mapper.slave.finger("middle")
    np.testing.assert_allclose(
        align.point(m.tip_positions(np.zeros((1, 4)))),
        s.tip_positions(np.zeros((1, 4))),
        atol=1e-12,
    )
    q_home = np.zeros((1, 20))
    q_home[0, 0] = -np.pi / 2
    out = CartesianMapping(
        seed_mapper.pair, seed_mapper.master, seed_mapper.slave, seed_mapper.joint_map
    ).map_batch(q_home)
    np.testing.assert_allclose(out[0, 8:12], 0.0, atol=1e-6)


def test_virtual_object_sphere_and_radius_scale(seed_mapper):
    tips = np.array([[[1.0, 0, 0]], [[-1.0, 0, 0]], [[0, 1.0, 0]], [[0, -1.0, 0]]])
    centre, radius = _sphere(tips)
    np.testing.assert_allclose(centre[0], 0.0, atol=1e-15)
    assert radius[0] == pytest.approx(1.0)
    vo = VirtualObjectMapping(
        seed_mapper.pair, seed_mapper.master, seed_mapper.slave, seed_mapper.joint_map
    )
    assert 0.5 < vo.radius_scale < 3.0


def test_poses_table_and_figures(seed_mapper, tmp_path):
    rows, files = run_poses(seed_mapper, tmp_path)
    poses = {r.pose for r in rows}
    assert poses == {
        "index_pointing",
        "ok",
        "v_victory",
        "thumbs_up",
        "large_ball",
        "large_cylinder",
        "pencil",
        "thin_cylinder",
    }
    ok_hybrid = next(r for r in rows if r.pose == "ok" and r.method == "hybrid")
    ok_joint = next(r for r in rows if r.pose == "ok" and r.method == "joint")
    assert ok_hybrid.pinch_finger == "index" and ok_hybrid.distance_mm < 1.0
    assert ok_joint.distance_mm > 10.0
    assert len([f for f in files if f.suffix == ".png"]) == 8


def test_cli_compare_on_a_motion_file(seed_build, tmp_path):
    from hhm_cli.io.csvio import write_joint_csv

    motion = tips_to_tips(241)
    path = write_joint_csv(tmp_path / "m.csv", motion.joint_names, motion.q)
    out = tmp_path / "report"
    result = runner.invoke(
        app, ["compare", "--motion", str(path), "--artifact", str(seed_build.path), "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert (out / "summary.md").read_text().startswith("# paradigmatic_ubhand: m.csv")
