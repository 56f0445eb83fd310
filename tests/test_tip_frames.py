"""Consistent tip frames (paper sec. III: frames "defined in the same way" on both hands): a
finger has the same tip frame however its file puts its link and tip frames, so a finger the
joint map copies gets an orientation target equal to its own orientation."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import HANDS
from scipy.spatial.transform import Rotation

from hhm_cli.build.frames import orientation_compensation, orientation_map

DEG = np.pi / 180


def _dh_as_urdf(hand_doc: dict, rng: np.random.Generator) -> str:
    """The DH hand as a URDF whose every link frame is turned by a random rotation Q_i and
    whose tip frames are turned by another: the same kinematics in other frame conventions.

    In DH, link i is F_i = F_(i-1) O_i Rz(q_i). With F'_i = F_i Q_i, a URDF joint has origin
    O'_i = Q_(i-1)^T O_i Q_i and axis Q_i^T z (rotation about it is Q_i^T Rz(q) Q_i)."""

    def tf(rot, trans):
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = rot, trans
        return out

    def origin(m):
        rpy = Rotation.from_matrix(m[:3, :3]).as_euler("xyz")
        xyz = " ".join(f"{v:.17g}" for v in m[:3, 3])
        return f'<origin xyz="{xyz}" rpy="{" ".join(f"{v:.17g}" for v in rpy)}"/>'

    links, joints = ['<link name="palm"/>'], []
    for finger in hand_doc["fingers"]:
        role, dh = finger["role"], finger["dh"]
        base = tf(
            np.array(dh["base"]["rotation"], float), np.array(dh["base"]["translation"]) / 1e3
        )
        rows = dh["joints"]
        q_prev = np.eye(3)
        parent, previous = "palm", base
        for i, (alpha, a, d, lo, hi) in enumerate(rows, start=1):
            q_i = Rotation.random(random_state=rng).as_matrix()
            o = tf(q_prev.T, np.zeros(3)) @ previous @ tf(q_i, np.zeros(3))
            axis = " ".join(f"{v:.17g}" for v in q_i.T @ np.array([0.0, 0.0, 1.0]))
            child = f"{role}_l{i}"
            links.append(f'<link name="{child}"/>')
            joints.append(
                f'<joint name="{role}_{i}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/>{origin(o)}<axis xyz="{axis}"/>'
                f'<limit lower="{lo * DEG:.17g}" upper="{hi * DEG:.17g}" effort="1" velocity="1"/>'
                "</joint>"
            )
            ca, sa = np.cos(alpha * DEG), np.sin(alpha * DEG)
            rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
            previous = tf(rx, np.array([a, 0.0, d]) / 1e3)  # Tz(d) Tx(a) Rx(alpha)
            parent, q_prev = child, q_i
        extra = Rotation.random(random_state=rng).as_matrix()
        o = tf(q_prev.T, np.zeros(3)) @ previous @ tf(extra, np.zeros(3))
        links.append(f'<link name="{role}_tip"/>')
        joints.append(
            f'<joint name="{role}_tip_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{role}_tip"/>{origin(o)}</joint>'
        )
    return '<robot name="same_hand">' + "".join(links + joints) + "</robot>"


@pytest.fixture(scope="module")
def two_conventions(tmp_path_factory):
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand, resolve_hand_joints

    folder = tmp_path_factory.mktemp("same_hand")
    doc = yaml.safe_load((HANDS / "paradigmatic.yaml").read_text())
    (folder / "same.urdf").write_text(_dh_as_urdf(doc, np.random.default_rng(5)))
    fingers = [
        {
            "role": f["role"],
            "model": {"file": "same.urdf", "base_frame": "palm", "tip_frame": f"{f['role']}_tip"},
        }
        for f in doc["fingers"]
    ]
    (folder / "same.yaml").write_text(
        yaml.safe_dump({"name": "same", "length_unit": "m", "fingers": fingers})
    )
    dh = build_hand(load_hand(HANDS / "paradigmatic.yaml"))
    urdf = build_hand(resolve_hand_joints(load_hand(folder / "same.yaml")))
    return dh, urdf, folder / "same.urdf"


def test_same_finger_same_tip_frame_in_other_conventions(two_conventions):
    """Positions agree (the URDF is the DH hand), and so do the tip rotations hhm uses, while
    the files' own tip frames differ (checked with a fresh Pinocchio model of the URDF)."""
    import pinocchio as pin

    dh, urdf, path = two_conventions
    raw = pin.buildModelFromUrdf(str(path))
    raw_data = raw.createData()
    rng = np.random.default_rng(6)
    for role in ("thumb", "index", "little"):
        a, b = dh.finger(role), urdf.finger(role)
        for q in rng.uniform(a.lower_rad, a.upper_rad, (20, a.n_joints)):
            ra, pa = a.tip_pose(q)
            rb, pb = b.tip_pose(q)
            np.testing.assert_allclose(pa, pb, atol=1e-12)
            np.testing.assert_allclose(ra, rb, atol=1e-9)
        full = np.zeros(raw.nq)
        for name, value in zip(b.joint_names, q):
            full[raw.joints[raw.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(raw, raw_data, full)
        file_rot = raw_data.oMf[raw.getFrameId(f"{role}_tip")].rotation
        assert np.abs(file_rot - rb).max() > 0.1  # the file's own tip frame is another one


def test_identical_finger_gets_its_own_orientation_as_target(two_conventions):
    """Master = the DH hand, slave = the same hand in URDF conventions, joints copied one to
    one: the orientation target C R_M (eqs. 18-19) equals the slave's own tip rotation."""
    dh, urdf, _ = two_conventions
    rng = np.random.default_rng(7)
    for role in dh.hand.roles:
        m, s = dh.finger(role), urdf.finger(role)
        home = np.clip(np.zeros(m.n_joints), m.lower_rad, m.upper_rad)
        c = orientation_map(m, s, orientation_compensation(m, s, home, home))
        qs = rng.uniform(m.lower_rad, m.upper_rad, (200, m.n_joints))
        rel = [(c @ m.tip_pose(q)[0]).T @ s.tip_pose(q)[0] for q in qs]
        worst = Rotation.from_matrix(np.array(rel)).magnitude().max()
        assert worst <= 1e-9, (role, worst)


def test_inspect_reports_the_orientation_mismatch_per_finger(seed_build, seed_mapper):
    """`hhm inspect` reports, per finger, how far the orientation input is from the joint
    map's own orientation; the numbers are recomputed here with SciPy's rotation distance."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.mapping.blend import orientation_targets
    from hhm_cli.mapping.mapper import orientation_mismatch

    result = CliRunner().invoke(app, ["inspect", str(seed_build.path)])
    assert result.exit_code == 0, result.output
    assert "orientation input vs the joint map's own tip orientation" in result.stdout
    mismatch = orientation_mismatch(seed_mapper, samples=300, seed=3)
    rng = np.random.default_rng(3)
    m = seed_mapper.master
    q_m = rng.uniform(m.lower_rad, m.upper_rad, (300, len(m.lower_rad)))
    q_s = seed_mapper.joint_map.apply_clamped(q_m)
    for fr in seed_mapper._fingers:
        target = orientation_targets(fr.master, fr.orientation, q_m[:, fr.master_cols])
        own = [fr.slave.tip_pose(q)[0] for q in q_s[:, fr.slave_cols]]
        angles = Rotation.from_matrix(np.transpose(target, (0, 2, 1)) @ np.array(own)).magnitude()
        assert mismatch.median_rad[fr.role] == pytest.approx(np.median(angles), abs=1e-7)
        assert f"  {fr.role:8s}" in result.stdout


def test_literal_switch_differs_only_inside_the_band(seed_build, seed_pair, reference_motion):
    """Eqs. (18)-(19) literally (mapping.orientation: switch) and the slerp agree where k is 0
    (no IK) and where k is 1 (slerp by 1 is the mapped rotation), and differ in between."""
    from dataclasses import replace

    from hhm_cli.mapping.mapper import HybridMapper

    def mapped(mode):
        mapping = replace(seed_pair.mapping, orientation=mode, orientation_weight=1e-2)
        return HybridMapper(seed_build.artifact, replace(seed_pair, mapping=mapping)).map_batch(
            reference_motion
        )

    slerp, switch = mapped("slerp"), mapped("switch")
    k = slerp.k.max(axis=1)
    diff = np.abs(slerp.q_slave - switch.q_slave).max(axis=1)
    assert (diff[k == 0] == 0).all()
    assert diff[k == 1].max() <= 1e-6
    band = (k > 0.05) & (k < 0.95)
    assert band.sum() > 20 and np.median(diff[band]) > 1e-3
