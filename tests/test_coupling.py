"""Coupled joints (URDF mimic, MJCF joint equality): forward kinematics, Jacobians, ranges,
mapping output and bad models, each against an expectation computed another way."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hhm_cli.model.hand_file import load_hand
from hhm_cli.model.ik import pose_jacobian
from hhm_cli.model.kinematics import build_hand

HANDS = Path(__file__).parent / "hands"
URDF = HANDS / "coupled_hand.urdf"


@pytest.fixture(scope="module")
def urdf_hand():
    return build_hand(load_hand(HANDS / "coupled_hand.yaml"))


@pytest.fixture(scope="module")
def mjcf_hand():
    return build_hand(load_hand(HANDS / "coupled_planar.yaml"))


def _random(chain, n, seed=1):
    return np.random.default_rng(seed).uniform(
        chain.lower_rad, chain.upper_rad, (n, chain.n_joints)
    )


def test_driver_ranges_shrink_to_keep_followers_in_limits(urdf_hand, mjcf_hand):
    """Hand-computed from the model files: thumb_distal = 0.9 thumb_flex + 0.1 >= 0 gives
    thumb_flex >= -1/9; index_dip = 0.7 index_mcp + 0.05 <= 1 gives index_mcp <= 0.95/0.7;
    MJCF i2 = 0.1 + 0.5 i1 <= 0.6 gives i1 <= 1."""
    thumb, index = urdf_hand.finger("thumb"), urdf_hand.finger("index")
    assert thumb.joint_names == ("thumb_rot", "thumb_flex")
    assert index.joint_names == ("index_abd", "index_mcp")
    np.testing.assert_allclose(thumb.lower_rad, [-0.2, -0.1 / 0.9], atol=1e-15)
    np.testing.assert_allclose(thumb.upper_rad, [1.6, 1.2], atol=1e-15)
    np.testing.assert_allclose(index.upper_rad, [0.3, 0.95 / 0.7], atol=1e-15)
    planar = mjcf_hand.finger("index")
    assert planar.joint_names == ("i1",)
    np.testing.assert_allclose([planar.lower_rad[0], planar.upper_rad[0]], [0.0, 1.0], atol=1e-15)
    assert urdf_hand.model_joint_names == (
        "thumb_rot", "thumb_flex", "thumb_distal", "index_abd", "index_mcp", "index_pip",
        "index_dip",
    )  # fmt: skip


def test_followers_stay_within_their_own_limits(urdf_hand):
    """Over the whole (shrunk) driver box, corners included, every follower is in range."""
    lo = np.array([-0.2, -0.1 / 0.9, -0.3, 0.0])
    hi = np.array([1.6, 1.2, 0.3, 0.95 / 0.7])
    corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(4, -1).T
    q = np.vstack([corners, np.random.default_rng(0).uniform(lo, hi, (500, 4))])
    full = urdf_hand.expand(q)
    model_lo = np.array([-0.2, -0.3, 0.0, -0.3, 0.0, 0.0, 0.0])
    model_hi = np.array([1.6, 1.2, 1.3, 0.3, 1.6, 1.5, 1.0])
    assert (full >= model_lo - 1e-12).all() and (full <= model_hi + 1e-12).all()


def test_urdf_fk_matches_pinocchios_own_mimic_joints(urdf_hand, tmp_path):
    """Pinocchio's mimic support (which cannot chain mimics) on the same hand with the chain
    index_dip -> index_pip -> index_mcp composed by hand: dip = 0.7 mcp + 0.05."""
    text = URDF.read_text().replace(
        '<mimic joint="index_pip" multiplier="0.7" offset="0.05"/>',
        '<mimic joint="index_mcp" multiplier="0.7" offset="0.05"/>',
    )
    flat = tmp_path / "flat.urdf"
    flat.write_text(text)
    model = pin.buildModelFromUrdf(str(flat), mimic=True)
    data = model.createData()
    for role, frame in (("thumb", "thumb_tip"), ("index", "index_tip")):
        chain = urdf_hand.finger(role)
        fid = model.getFrameId(frame)
        for q in _random(chain, 50):
            q_pin = pin.neutral(model)
            for name, value in zip(chain.joint_names, q):
                q_pin[model.joints[model.getJointId(name)].idx_q] = value
            pin.framesForwardKinematics(model, data, q_pin)
            _, pos = chain.tip_pose(q)
            np.testing.assert_allclose(pos, data.oMf[fid].translation, atol=1e-12)
            np.testing.assert_allclose(chain.tip_positions(q[None])[0], pos, atol=1e-12)


def test_mjcf_fk_matches_the_planar_formula(mjcf_hand):
    """Planar two-link finger about +y, hand-computed: tip = base + L1 (sin a, 0, cos a) +
    L2 (sin(a + b), 0, cos(a + b)) with b = 0.1 + 0.5 a."""
    chain = mjcf_hand.finger("index")
    a = np.linspace(0.0, 1.0, 11)
    b = 0.1 + 0.5 * a
    expected = np.column_stack(
        [
            0.04 * np.sin(a) + 0.03 * np.sin(a + b),
            np.full_like(a, 0.02),
            0.08 + 0.04 * np.cos(a) + 0.03 * np.cos(a + b),
        ]
    )
    np.testing.assert_allclose(chain.tip_positions(a[:, None]), expected, atol=1e-12)
    np.testing.assert_allclose(chain.tip_poses(a[:, None]).position_m, expected, atol=1e-12)


@pytest.mark.parametrize("role", ["thumb", "index"])
def test_jacobians_are_the_chain_rule(urdf_hand, role):
    """Pinocchio's, the numpy batch and the compiled kernel's Jacobian w.r.t. the drivers,
    against central differences of the tip position and of the tip rotation."""
    chain = urdf_hand.finger(role)
    h = 1e-6
    for q in _random(chain, 10, seed=3):
        q = np.clip(q, chain.lower_rad + 2 * h, chain.upper_rad - 2 * h)
        numeric = np.empty((6, chain.n_joints))
        for j in range(chain.n_joints):
            dq = np.zeros(chain.n_joints)
            dq[j] = h
            r_p, p_p = chain.tip_pose(q + dq)
            r_m, p_m = chain.tip_pose(q - dq)
            numeric[:3, j] = (p_p - p_m) / (2 * h)
            w = (r_p - r_m) / (2 * h) @ chain.tip_pose(q)[0].T  # skew(omega)
            numeric[3:, j] = [w[2, 1], w[0, 2], w[1, 0]]
        batch = chain.tip_jacobians(q[None])
        for jac in (
            chain.tip_jacobian(q),
            np.vstack([batch.linear[0], batch.angular[0]]),
            pose_jacobian(chain, q)[2],
        ):
            np.testing.assert_allclose(jac, numeric, atol=1e-7)


# ------------------------------------------------------------------------------ bad models


def _hhm(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        input=stdin,
    )


def _hand_show(hand_yaml: Path) -> subprocess.CompletedProcess:
    return _hhm("hand", "show", str(hand_yaml))


def _one_line_exit_2(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)


def _variant(tmp_path: Path, urdf_text: str, finger_extra: str = "") -> Path:
    (tmp_path / "hand.urdf").write_text(urdf_text)
    hand = (HANDS / "coupled_hand.yaml").read_text().replace("coupled_hand.urdf", "hand.urdf")
    hand = hand.replace("tip_frame: index_tip}", f"tip_frame: index_tip{finger_extra}}}")
    path = tmp_path / "hand.yaml"
    path.write_text(hand)
    return path


def test_a_mimic_of_a_missing_joint_is_one_line_and_the_hand_file_can_name_the_driver(tmp_path):
    text = URDF.read_text().replace('mimic joint="index_mcp"', 'mimic joint="mcp"')
    _one_line_exit_2(_hand_show(_variant(tmp_path, text)), "index_pip", "'mcp'", "couplings")
    fixed = _variant(tmp_path, text, ", couplings: {index_pip: {joint: index_mcp}}")
    proc = _hand_show(fixed)
    assert proc.returncode == 0, proc.stderr
    assert "index_pip      = +1 * index_mcp" in proc.stdout


def test_a_hand_file_coupling_of_an_unknown_joint_is_one_line(tmp_path):
    path = _variant(tmp_path, URDF.read_text(), ", couplings: {index_nail: {joint: index_mcp}}")
    _one_line_exit_2(_hand_show(path), "couplings.index_nail", "not a joint")
    path = _variant(tmp_path, URDF.read_text(), ", couplings: {index_pip: {joint: index_mpc}}")
    _one_line_exit_2(_hand_show(path), "couplings.index_pip.joint", "'index_mpc'")


def test_a_coupling_loop_is_one_line(tmp_path):
    text = URDF.read_text().replace(
        '<axis xyz="0 1 0"/>\n    <limit lower="0" upper="1.6"',
        '<axis xyz="0 1 0"/>\n    <mimic joint="index_dip"/>\n    <limit lower="0" upper="1.6"',
    )
    assert text != URDF.read_text()
    _one_line_exit_2(_hand_show(_variant(tmp_path, text)), "loop", "index_mcp -> index_dip")


def test_a_tip_link_not_in_the_model_is_one_line(tmp_path):
    path = _variant(tmp_path, URDF.read_text())
    path.write_text(path.read_text().replace("tip_frame: index_tip", "tip_frame: index_nail"))
    _one_line_exit_2(_hand_show(path), "index_nail", "tip_frame")


def test_a_numeric_joint_name_asks_for_quotes(tmp_path):
    path = _variant(tmp_path, URDF.read_text(), ", couplings: {index_pip: {joint: 12}}")
    _one_line_exit_2(_hand_show(path), "couplings.index_pip.joint", "quote")


def test_limits_that_leave_a_driver_no_range_are_one_line(tmp_path):
    text = URDF.read_text().replace(
        '<mimic joint="index_pip" multiplier="0.7" offset="0.05"/>',
        '<mimic joint="index_pip" multiplier="0.7" offset="1.5"/>',
    )
    _one_line_exit_2(_hand_show(_variant(tmp_path, text)), "index_mcp", "within its limits")


def test_a_nonlinear_mjcf_equality_is_one_line(tmp_path):
    text = (HANDS / "coupled_planar.xml").read_text().replace("0.1 0.5 0 0 0", "0.1 0.5 0.2 0 0")
    (tmp_path / "planar.xml").write_text(text)
    hand = (HANDS / "coupled_planar.yaml").read_text().replace("coupled_planar.xml", "planar.xml")
    (tmp_path / "hand.yaml").write_text(hand)
    _one_line_exit_2(_hand_show(tmp_path / "hand.yaml"), "polycoef", "not linear")


# ------------------------------------------------------------------------------ mapping output

MOTION = Path(__file__).parent / "data" / "tips_to_tips_master.csv"
PAIR = HANDS / "paradigmatic_coupled.yaml"


@pytest.fixture(scope="module")
def coupled_artifact(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupled") / "coupled.h5"
    proc = _hhm("build", str(PAIR), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def _map(artifact: Path, *extra: str, stdin: str | None = None) -> np.ndarray:
    source = "-" if stdin is not None else str(MOTION)
    args = ["map", source, "--artifact", str(artifact), "--pair", str(PAIR), *extra]
    proc = _hhm(*args, stdin=stdin)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    return lines[0].split(","), np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def test_mapped_output_carries_every_joint_and_keeps_the_couplings(coupled_artifact):
    header, q = _map(coupled_artifact)
    assert header == [
        "thumb_rot", "thumb_flex", "thumb_distal", "index_abd", "index_mcp", "index_pip",
        "index_dip",
    ]  # fmt: skip
    assert len(q) == 801 and np.isfinite(q).all()
    col = {n: i for i, n in enumerate(header)}
    # the relations as the URDF states them, not as hhm composes them
    np.testing.assert_allclose(
        q[:, col["thumb_distal"]], 0.9 * q[:, col["thumb_flex"]] + 0.1, atol=1e-9
    )
    np.testing.assert_allclose(q[:, col["index_pip"]], q[:, col["index_mcp"]], atol=1e-9)
    np.testing.assert_allclose(
        q[:, col["index_dip"]], 0.7 * q[:, col["index_pip"]] + 0.05, atol=1e-9
    )
    model_lo = np.array([-0.2, -0.3, 0.0, -0.3, 0.0, 0.0, 0.0])
    model_hi = np.array([1.6, 1.2, 1.3, 0.3, 1.6, 1.5, 1.0])
    assert (q >= model_lo - 1e-12).all() and (q <= model_hi + 1e-12).all()
    header_a, q_a = _map(coupled_artifact, "--actuated-only")
    assert header_a == ["thumb_rot", "thumb_flex", "index_abd", "index_mcp"]
    np.testing.assert_allclose(q_a, q[:, [0, 1, 3, 4]], atol=0)


def test_stream_and_batch_agree_on_a_coupled_slave(coupled_artifact):
    _, batch = _map(coupled_artifact)
    _, stream = _map(coupled_artifact, stdin=MOTION.read_text())
    np.testing.assert_allclose(stream, batch, atol=1e-6)


# ------------------------------------------------------------------------------ contact sets


def test_closest_approach_equals_brute_force_and_reports_a_pair_that_cannot_meet(
    mjcf_hand, tmp_path
):
    """The planar hand's fingers move in planes 20 mm apart: they cannot meet. The exact test's
    minimum is checked against a brute-force search over dense joint grids."""
    from scipy.spatial import cKDTree

    from hhm_cli.build.closest_approach import closest_approach

    thumb, index = mjcf_hand.finger("thumb"), mjcf_hand.finger("index")
    found = closest_approach(thumb, index, within_m=2e-3)
    grid_t = np.stack(
        np.meshgrid(
            *(np.linspace(lo, hi, 500) for lo, hi in zip(thumb.lower_rad, thumb.upper_rad))
        ),
        -1,
    ).reshape(-1, 2)
    grid_i = np.linspace(index.lower_rad[0], index.upper_rad[0], 5000)[:, None]
    brute, _ = cKDTree(index.tip_positions(grid_i)).query(thumb.tip_positions(grid_t))
    assert found.distance_m >= 0.020
    assert found.distance_m <= brute.min() + 1e-9
    assert brute.min() - found.distance_m < 5e-5  # the grids' resolution
    assert len(found.contact_points_m) == 0
    pair = tmp_path / "planar.yaml"
    pair.write_text(
        f"name: planar\nmaster: {HANDS.parent.parent / 'hands' / 'paradigmatic.yaml'}\n"
        f"slave: {HANDS / 'coupled_planar.yaml'}\nfingers: {{thumb: thumb, index: index}}\n"
        "joint_map: {t1: {source: thumb_2}, t2: {source: thumb_3}, i1: {source: index_2}}\n"
        "build: {granularity_mm: 2.0}\n"
    )
    proc = _hhm("build", str(pair), "-o", str(tmp_path / "a.h5"))
    assert proc.returncode == 2, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1 and "Traceback" not in proc.stderr
    assert f"no closer than {found.distance_m * 1e3:.3f} mm" in errors[0]
    assert not (tmp_path / "a.h5").exists()


def test_contact_sets_that_voxels_miss_are_found_by_the_exact_test(coupled_artifact, tmp_path):
    """With a 50 mm tip step the sampled workspaces share no voxel at all; the exact test and
    the refinement it seeds must recover the contact hulls of the dense (3 mm) sampling."""
    from hhm_cli.build.artifact import read_artifact

    sparse_pair = tmp_path / "sparse.yaml"
    text = PAIR.read_text().replace("../../hands/", f"{HANDS.parent.parent / 'hands'}/")
    text = text.replace("coupled_hand.yaml", str(HANDS / "coupled_hand.yaml"))
    sparse_pair.write_text(
        text.replace("granularity_mm: 2.0", "granularity_mm: 2.0\n  tip_step_mm: 50")
    )
    out = tmp_path / "sparse.h5"
    proc = _hhm("build", str(sparse_pair), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    sparse, dense = read_artifact(out), read_artifact(coupled_artifact)
    assert any("share 0 voxels" in n for n in sparse.notes), sparse.notes
    for side in ("master", "slave"):
        v_sparse = getattr(sparse.pairs[0], side).hull.volume_m3
        v_dense = getattr(dense.pairs[0], side).hull.volume_m3
        assert abs(v_sparse / v_dense - 1) < 0.02, (side, v_sparse, v_dense)


def test_generated_pinches_use_only_the_fingers_the_slave_pairs(coupled_artifact):
    """The coupled hand has a thumb and an index: every generated pinch must be an index
    pinch with a finite gap (a little-finger pinch had no slave finger and gave NaN)."""
    from hhm_cli.evaluation.pinches import evaluate_pinches
    from hhm_cli.mapping.mapper import HybridMapper

    mapper = HybridMapper.from_files(coupled_artifact, PAIR)
    outcomes = evaluate_pinches(mapper, [0, 1, 2, 3], frames=101)
    assert [o.finger for o in outcomes] == ["index"] * 4
    assert all(np.isfinite(o.gap_mm) for o in outcomes)


@pytest.mark.parametrize("actuated_only", [False, True])
def test_the_service_publishes_every_joint_or_the_drivers(coupled_artifact, actuated_only):
    """hhm serve on the coupled slave: the published names and values are the batch output's,
    followers included (or, with actuated_only, the drivers alone)."""
    import socket
    import threading

    import zenoh

    from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, decode, encode
    from hhm_cli.io.csvio import read_joint_csv
    from hhm_cli.io.service import MappingService
    from hhm_cli.io.session import open_session, zenoh_config
    from hhm_cli.mapping.mapper import HybridMapper

    mapper = HybridMapper.from_files(coupled_artifact, PAIR)
    q = read_joint_csv(MOTION, mapper.master_joint_names)[::40]  # 21 frames, some in a hull
    expected = mapper.output_joints(mapper.map_batch(q).q_slave, actuated_only)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    svc = MappingService(
        mapper,
        str(coupled_artifact),
        name="c",
        listen=[endpoint],
        output_encoding="json",  # carries the names
        actuated_only=actuated_only,
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    got: list[JointMessage] = []
    done = threading.Event()

    def on_sample(sample):
        got.append(decode(bytes(sample.payload.to_bytes()), "json"))
        if len(got) == len(q):
            done.set()

    try:
        client.declare_subscriber(svc.keys.slave, on_sample)
        time.sleep(0.5)
        for seq, row in enumerate(q):
            message = JointMessage(seq, seq, row, mapper.master_joint_names)
            client.put(
                svc.keys.master,
                encode(message, "binary"),
                encoding=zenoh.Encoding(ZENOH_ENCODING["binary"]),
            )
            time.sleep(0.01)
        assert done.wait(timeout=30), f"received {len(got)} of {len(q)}"
    finally:
        client.close()
        svc.stop()
    names = mapper.output_joint_names(actuated_only)
    assert len(names) == (4 if actuated_only else 7)
    assert all(m.names == names for m in got)
    assert svc.info()["slave_joint_names"] == list(names)
    np.testing.assert_allclose(np.array([m.position for m in got]), expected, atol=1e-6)
