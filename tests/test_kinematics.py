"""Finger kinematics: FK check values (docs/KINEMATICS.md), batch FK == Pinocchio, URDF chains."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import HANDS, SHADOW_HAND, SHADOW_URDF

from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.kinematics import build_hand, home_frame_axes, resolve_hand_joints

MM = 1e-3
TOL_CHECK = 0.01 * MM  # docs/KINEMATICS.md check values are to 0.01 mm


def _kin(path):
    return build_hand(resolve_hand_joints(load_hand(path)))


@pytest.mark.parametrize(
    ("role", "q_deg", "tip_mm"),
    [
        ("index", [0, 0, 0, 0], (0, 24, 155)),
        ("middle", [0, 0, 0, 0], (0, 8, 165)),
        ("ring", [0, 0, 0, 0], (0, -8, 155)),
        ("little", [0, 0, 0, 0], (0, -24, 135)),
        ("thumb", [-90, 0, 0, 0], (0, 122, 25)),
    ],
)
def test_master_fk_check_values(role, q_deg, tip_mm):
    """docs/KINEMATICS.md check values of the paradigmatic hand, both FK paths, to 0.01 mm."""
    chain = _kin(HANDS / "paradigmatic.yaml").finger(role)
    q = np.radians(q_deg)
    np.testing.assert_allclose(chain.tip_pose(q)[1], np.array(tip_mm) * MM, atol=TOL_CHECK)
    batch = chain.tip_positions(q[None])[0]
    np.testing.assert_allclose(batch, np.array(tip_mm) * MM, atol=TOL_CHECK)


@pytest.mark.parametrize(
    ("role", "tip_mm"),
    [
        ("thumb", (51.27, 125.79, 61.12)),
        ("index", (-5.90, 88.22, 231.45)),
        ("middle", (-7.59, 24.91, 255.05)),
        ("ring", (-0.25, -20.86, 246.07)),
        ("little", (10.93, -60.50, 222.00)),
    ],
)
def test_slave_fk_check_values(role, tip_mm):
    """docs/KINEMATICS.md check values of the UBHand at q = 0 (given to 0.01 mm, so 0.005 + eps)."""
    chain = _kin(HANDS / "ubhand.yaml").finger(role)
    q = np.zeros(4)
    np.testing.assert_allclose(chain.tip_pose(q)[1], np.array(tip_mm) * MM, atol=TOL_CHECK)
    batch = chain.tip_positions(q[None])[0]
    np.testing.assert_allclose(batch, np.array(tip_mm) * MM, atol=TOL_CHECK)


def test_dh_hand_computed_two_joint_value():
    """Hand-computed FK of the master index at q2 = 90 deg: the proximal link points along
    +x (palm normal), the rest follows it: tip = base + (37 + 30 + 15) mm along x."""
    chain = _kin(HANDS / "paradigmatic.yaml").finger("index")
    tip = chain.tip_positions(np.radians([[0, 90, 0, 0]]))[0]
    np.testing.assert_allclose(tip, np.array([82.0, 24.0, 73.0]) * MM, atol=1e-12)


SHIPPED = [
    HANDS / "paradigmatic.yaml",
    HANDS / "ubhand.yaml",
    HANDS / "allegro_right.yaml",
    SHADOW_HAND,
]


@pytest.mark.parametrize("hand_file", SHIPPED, ids=lambda p: p.stem)
def test_batch_fk_equals_pinocchio(hand_file):
    """Vectorised FK == Pinocchio FK on 10,000 random in-limit configurations, 1e-9 m;
    batch orientation and Jacobian == Pinocchio's on a subset."""
    rng = np.random.default_rng(7)
    for chain in _kin(hand_file).fingers:
        q = rng.uniform(chain.lower_rad, chain.upper_rad, size=(10_000, chain.n_joints))
        batch = chain.tip_positions(q)
        reference = np.array([chain.tip_pose(qi)[1] for qi in q])
        assert np.abs(batch - reference).max() < 1e-9, chain.role
        jac = chain.tip_jacobians(q[:200])
        for i in range(200):
            rot, pos = chain.tip_pose(q[i])
            j6 = chain.tip_jacobian(q[i])
            np.testing.assert_allclose(jac.rotation[i], rot, atol=1e-12)
            np.testing.assert_allclose(jac.position_m[i], pos, atol=1e-12)
            np.testing.assert_allclose(jac.linear[i], j6[:3], atol=1e-12)
            np.testing.assert_allclose(jac.angular[i], j6[3:], atol=1e-12)


def test_shadow_finger_tip_equals_full_model_placement():
    """A URDF-cut Shadow finger's tip == Pinocchio's full-model frame placement (in the palm
    frame), with the other joints at zero."""
    kin = _kin(SHADOW_HAND)
    full = pin.buildModelFromUrdf(str(kin.hand.fingers[0].chain.model_path))
    data = full.createData()
    rng = np.random.default_rng(3)
    tips = dict(thumb="thtip", index="fftip", middle="mftip", ring="rftip", little="lftip")
    assert len(kin.joint_names) == 22  # 24 minus the two locked wrist joints
    assert kin.finger("thumb").n_joints == 5 and kin.finger("little").n_joints == 5
    for role, frame in tips.items():
        chain = kin.finger(role)
        for _ in range(50):
            qc = rng.uniform(chain.lower_rad, chain.upper_rad)
            q = pin.neutral(full)
            for name, value in zip(chain.joint_names, qc):
                q[full.joints[full.getJointId(name)].idx_q] = value
            pin.framesForwardKinematics(full, data, q)
            palm = data.oMf[full.getFrameId("palm")]
            expected = (palm.inverse() * data.oMf[full.getFrameId(frame)]).translation
            np.testing.assert_allclose(chain.tip_positions(qc[None])[0], expected, atol=1e-12)
            np.testing.assert_allclose(chain.tip_pose(qc)[1], expected, atol=1e-12)


def test_limits_come_from_the_model_and_can_be_narrowed(write_yaml):
    """Model limits are read from the URDF; a hand file may narrow them."""
    urdf = str(SHADOW_URDF)
    doc = {
        "name": "shadow_ff",
        "length_unit": "m",
        "fingers": [
            {"role": "thumb", "model": {"file": urdf, "base_frame": "palm", "tip_frame": "thtip"}},
            {
                "role": "index",
                "model": {
                    "file": urdf,
                    "base_frame": "palm",
                    "tip_frame": "fftip",
                    "limits": {"FFJ3": [0.0, 1.0]},
                },
            },
        ],
    }
    kin = _kin(write_yaml("h.yaml", doc))
    index = kin.finger("index")
    assert index.joint_names == ("FFJ4", "FFJ3", "FFJ2", "FFJ1")
    assert index.lower_rad[1] == 0.0 and index.upper_rad[1] == 1.0
    assert index.upper_rad[2] == pytest.approx(1.57079632679)


def test_derived_g_axes_are_right_handed_and_point_to_the_palm():
    """{G} axes from kinematics: orthonormal, right-handed, x toward the palm side, z along
    the finger (sec. II-C, Fig. 1)."""
    for hand_file in SHIPPED:
        for chain in _kin(hand_file).fingers:
            axes = home_frame_axes(chain)
            np.testing.assert_allclose(axes.T @ axes, np.eye(3), atol=1e-12)
            assert np.linalg.det(axes) == pytest.approx(1.0)
    master = _kin(HANDS / "paradigmatic.yaml").finger("index")
    np.testing.assert_allclose(home_frame_axes(master), np.eye(3), atol=1e-12)


def test_mjcf_chain_loads_with_limits_and_fk():
    """A finger inside an MJCF model: joints and limits from the model, FK hand-checked
    (index: hinges about y at z = 0.08 and 0.13 m, tip 0.04 m further)."""
    kin = _kin(SHADOW_HAND.parent / "two_finger_mjcf.yaml")
    assert kin.joint_names == ("th_j1", "th_j2", "if_j1", "if_j2")
    index = kin.finger("index")
    np.testing.assert_allclose(index.lower_rad, [0.0, 0.0])
    np.testing.assert_allclose(index.upper_rad, [1.5, 1.5])
    tips = index.tip_positions(np.array([[0.0, 0.0], [np.pi / 2, 0.0], [np.pi / 2, np.pi / 2]]))
    np.testing.assert_allclose(tips[0], [0.0, 0.0, 0.17], atol=1e-12)
    np.testing.assert_allclose(tips[1], [0.09, 0.0, 0.08], atol=1e-12)
    np.testing.assert_allclose(tips[2], [0.05, 0.0, 0.04], atol=1e-12)
    for q in np.random.default_rng(0).uniform(index.lower_rad, index.upper_rad, (20, 2)):
        np.testing.assert_allclose(
            index.tip_positions(q[None])[0], index.tip_pose(q)[1], atol=1e-12
        )
