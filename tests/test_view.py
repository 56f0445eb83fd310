"""`hhm view`: the scene's geometry against other algorithms, the playback clock by hand,
the viewer in a real headless browser (Debian's chromium, installed by .ci/run), and its bad
input as one line with exit code 2."""

from __future__ import annotations

import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import HANDS, REFERENCE_MOTION
from scipy.spatial.transform import Rotation

from hhm_cli.errors import InputDataError, ViewerError
from hhm_cli.view.playback import KeepUp, Playback
from hhm_cli.view.scene import hand_home, quat_from_matrix, quat_z_to, side_by_side

ROOT = Path(__file__).resolve().parent.parent
PINCH_ROW = 500
"""A thumb-ring pinch of the authors' motion (k_ring = 1 there)."""


def _wxyz_to_rotation(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.column_stack([q[:, 1:], q[:, :1]]))  # scipy: x, y, z, w


def test_quaternions_match_scipy_including_half_turns():
    rng = np.random.default_rng(7)
    rots = Rotation.random(500, random_state=rng).as_matrix()
    axes = rng.normal(size=(50, 3))
    half = Rotation.from_rotvec(np.pi * axes / np.linalg.norm(axes, axis=1, keepdims=True))
    rots = np.concatenate([rots, half.as_matrix(), np.eye(3)[None]])
    q = quat_from_matrix(rots)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    # the same rotation as scipy's own conversion (q and -q are one rotation)
    assert np.allclose(_wxyz_to_rotation(q).as_matrix(), rots, atol=1e-12)


def test_cylinder_turn_takes_z_onto_each_direction():
    rng = np.random.default_rng(8)
    d = np.vstack([rng.normal(size=(200, 3)), [[0, 0, 1], [0, 0, -1], [1e-12, 0, -1]]])
    z = _wxyz_to_rotation(quat_z_to(d)).apply([0.0, 0.0, 1.0])
    assert np.allclose(z, d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-9)


@pytest.fixture(scope="module")
def seed_hands(seed_pair):
    from hhm_cli.model.kinematics import build_hand

    return build_hand(seed_pair.master), build_hand(seed_pair.slave)


def test_capsules_join_the_joints_and_end_at_the_tips(seed_hands):
    """Each finger's capsules end where the batch FK (a different code path from the
    Pinocchio FK the figure uses) puts its tip, and the links keep their lengths."""
    rng = np.random.default_rng(9)
    for hand, figure in zip(seed_hands, side_by_side(*seed_hands)):
        home_len = None
        for _ in range(5):
            q = rng.uniform(hand.lower_rad, hand.upper_rad)
            caps = figure.capsules(q)
            z = _wxyz_to_rotation(caps.link_wxyzs).apply([0.0, 0.0, 1.0])
            ends = caps.link_positions_m + 0.5 * caps.link_scales[:, 2:] * z
            tips = figure.tip_positions(q)[0]
            # the last link of every finger ends at that finger's tip
            last = np.cumsum([len(p) - 1 for p in figure.points(q)]) - 1
            assert np.allclose(ends[last], tips, atol=1e-9)
            assert np.allclose(caps.link_scales[:, :2], figure.radius_m)
            if home_len is None:
                home_len = caps.link_scales[:, 2].copy()
            assert np.allclose(caps.link_scales[:, 2], home_len, atol=1e-9)  # rigid links


def test_hands_stand_upright_side_by_side(seed_hands):
    master_fig, slave_fig = side_by_side(*seed_hands)
    boxes = []
    for fig in (master_fig, slave_fig):
        assert np.isclose(np.linalg.det(fig.rotation), 1.0)
        pts = fig.points(hand_home(fig.hand))
        for role, p in zip(fig.roles, pts):
            if role != "thumb":
                assert p[-1, 2] > p[0, 2]  # fingers point up
        allp = np.vstack(pts)
        boxes.append((allp[:, 0].min() - fig.radius_m, allp[:, 0].max() + fig.radius_m))
    assert boxes[0][1] < boxes[1][0]  # master left of the slave, apart


def test_playback_clock_by_hand():
    pb = Playback(frames=10, rate_hz=2.0)
    assert pb.row(5.0) == 0  # paused
    pb.play(1.0)
    assert pb.row(1.0) == 0 and pb.row(2.0) == 2 and pb.row(3.49) == 4
    pb.set_speed(2.0, 2.0)  # at row 2, now 4 rows a second
    assert pb.row(3.0) == 6
    assert pb.row(4.0) == 0  # 10 -> wraps
    pb.pause(3.0)
    assert pb.row(100.0) == 6
    pb.seek(42, 100.0)
    assert pb.row(200.0) == 9  # clamped to the last row
    once = Playback(frames=3, rate_hz=1.0, loop=False)
    once.play(0.0)
    assert once.row(10.0) == 2 and once.finished(3.0) and not once.finished(2.9)
    keep = KeepUp(fps=10.0, start_s=0.0)
    assert keep.due(0.0) == 1 and keep.due(0.95) == 10
    assert keep.next_tick_s(0.25) == pytest.approx(0.3)
    keep.shown = 8
    assert keep.summary(1.0) == "8 frames shown of 10 due at 10 fps (80.0 %)"


def test_keypoint_recording_draws_the_observed_points_in_the_hand_frame(seed_mapper, tmp_path):
    """Keypoints under a random rigid motion come back, in the hand frame, where the master
    FK put them before the motion."""
    from test_keypoints import keypoints_of

    from hhm_cli.fitting.layouts import LAYOUTS
    from hhm_cli.view.recording import load_recording

    master = seed_mapper.master
    layout = LAYOUTS["mediapipe"]
    q = np.clip(
        np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)[::100],
        master.lower_rad,
        master.upper_rad,
    )
    rot = Rotation.random(random_state=3).as_matrix()
    shift = np.array([0.3, -0.2, 0.5])
    clean = np.array([keypoints_of(master, qi, layout) for qi in q])
    moved = clean @ rot.T + shift
    src = tmp_path / "kp.csv"
    rows = [",".join(layout.columns())] + [",".join(f"{v:.12f}" for v in f.ravel()) for f in moved]
    src.write_text("\n".join(rows) + "\n")
    rec = load_recording(src, seed_mapper)
    assert rec.frames == len(q)
    used = [layout.names.index(n) for n in layout.names if n != layout.wrist]
    assert np.abs(rec.keypoints_in_hand_m[:, used] - clean[:, used]).max() < 1e-6


def test_a_csv_of_another_hand_is_refused(seed_mapper, tmp_path):
    from hhm_cli.view.recording import load_recording

    bad = tmp_path / "allegro.csv"
    bad.write_text("joint_0.0,joint_1.0\n0,0\n")
    with pytest.raises(InputDataError, match=r"allegro\.csv"):
        load_recording(bad, seed_mapper)


def test_a_port_in_use_is_refused():
    from hhm_cli.view.viewer import check_port

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match=f"127.0.0.1:{port}.*--port"):
            check_port("127.0.0.1", port)


def _hhm(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hhm_cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_bad_input_is_one_line_and_exit_2(seed_build, tmp_path):
    art = str(seed_build.path)
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b,c\n1,2,3\n")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = str(s.getsockname()[1])
        cases = [
            (["view", "--artifact", str(tmp_path / "none.h5"), "--port", "0"], "none.h5"),
            (["view", str(wrong), "--artifact", art, "--port", "0"], "wrong.csv"),
            (["view", str(REFERENCE_MOTION), "--artifact", art, "--port", taken], taken),
            (["view", str(REFERENCE_MOTION), "--artifact", art, "--frame", "801"], "0-800"),
            (["view", "--artifact", art, "--size", "12"], "WIDTHxHEIGHT"),
        ]
        for args, named in cases:
            out = _hhm(*args)
            assert out.returncode == 2, (args, out.stderr)
            lines = [ln for ln in out.stderr.splitlines() if ln.startswith("hhm: error")]
            assert len(lines) == 1 and named in lines[0], (args, out.stderr)
            assert "Traceback" not in out.stderr


def _browser() -> str:
    from hhm_cli.view.browser import BROWSERS

    for name in BROWSERS:
        if shutil.which(name):
            return shutil.which(name)
    pytest.fail("no headless Chromium on PATH: .ci/run installs Debian's chromium")


def _regions(image: np.ndarray) -> dict[str, float]:
    """Share of warm (skin: the master) and cool (metal: the slave) pixels in the left and
    right halves. Shading scales a colour but keeps which channel leads, so red above blue
    tells the master's capsules from the slave's under any light."""
    rgb = image[..., :3].astype(float)
    half = rgb.shape[1] // 2
    warm = rgb[..., 0] - rgb[..., 2] > 30
    cool = rgb[..., 2] - rgb[..., 0] > 30
    return {
        "warm_left": float(warm[:, :half].mean()),
        "warm_right": float(warm[:, half:].mean()),
        "cool_left": float(cool[:, :half].mean()),
        "cool_right": float(cool[:, half:].mean()),
    }


def test_viewer_in_a_real_browser(seed_build, tmp_path):
    """The viewer on a free port, its page loaded by headless Chromium: a screenshot that is
    not blank, master hand on the left, slave on the right; and the scene's node count."""
    import imageio.v3 as iio

    browser = _browser()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hhm_cli",
            "view",
            str(REFERENCE_MOTION),
            "--artifact",
            str(seed_build.path),
            "--port",
            "0",
            "--frame",
            str(PINCH_ROW),
        ],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
    )
    try:
        line = ""
        deadline = time.monotonic() + 240
        while "hhm view: http" not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "viewer exited"
        match = re.search(r"(http://127\.0\.0\.1:(\d+)) \((\d+) scene nodes\)", line)
        assert match, line
        url, nodes = match.group(1), int(match.group(3))
        pairs = len(seed_build.artifact.pairs)
        # per pair and hand: H, H_s, {G}; per hand: links, joints, tip frames, trails, label,
        # and a palm plate where the finger bases span one (no meshes: both are DH hands)
        assert 6 * pairs + 2 * 5 <= nodes <= 6 * pairs + 2 * 6, nodes
        shot = tmp_path / "page.png"
        subprocess.run(
            [
                browser,
                "--headless=new",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                f"--user-data-dir={tmp_path / 'profile'}",
                "--window-size=1280,720",
                "--virtual-time-budget=10000",
                f"--screenshot={shot}",
                url,
            ],
            capture_output=True,
            timeout=120,
            check=True,
        )
        image = iio.imread(shot)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    assert image.shape[0] == 720 and image.shape[1] == 1280
    assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 200  # not blank
    drawn = image[..., :3].astype(int).sum(axis=-1) < 3 * 245
    assert drawn[:, :640].mean() > 0.01 and drawn[:, 640:].mean() > 0.01  # both hands


def test_screenshot_draws_the_master_left_and_the_slave_right(seed_build, tmp_path):
    """`--screenshot` renders through the browser without a window, on any free port (here
    with the default port taken). With only the hands drawn, skin-coloured pixels are on the
    left and metal-coloured ones on the right, and the two hands span most of the view's
    height and width."""
    import imageio.v3 as iio

    _browser()
    out = tmp_path / "shot.png"
    hide = [
        a for layer in ("hulls", "scaled", "frames", "tips", "trails") for a in ("--hide", layer)
    ]
    import socket

    taken = socket.socket()  # the default port in use: a screenshot needs no fixed port
    try:
        taken.bind(("127.0.0.1", 8080))
        taken.listen()
    except OSError:
        pass  # something else holds it already, which is the case under test as well
    res = _hhm(
        "view",
        str(REFERENCE_MOTION),
        "--artifact",
        str(seed_build.path),
        "--screenshot",
        str(out),
        "--frame",
        str(PINCH_ROW),
        "--size",
        "960x540",
        *hide,
    )
    taken.close()
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(out)  # stdout carries the path only
    image = iio.imread(out)
    assert image.shape[:2] == (540, 960)
    share = _regions(image)
    assert share["warm_left"] > 0.002 and share["cool_right"] > 0.002, share
    drawn = np.abs(image[..., :3].astype(int) - 255).sum(axis=2) > 60  # not the background
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    spans = ((rows[-1] - rows[0]) / image.shape[0], (cols[-1] - cols[0]) / image.shape[1])
    assert min(spans) > 0.55, spans  # the hands fill the view (the old framing: about 0.46)
    assert share["warm_left"] > 20 * share["warm_right"], share
    assert share["cool_right"] > 20 * share["cool_left"], share
    # no temporary file or browser profile left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shot.png"]
    bad = _hhm("view", "--artifact", str(seed_build.path), "--hide", "hands", "--port", "0")
    assert bad.returncode == 2 and "(layers: links, meshes, hulls, scaled" in bad.stderr


def test_playing_once_reports_frames_shown_against_due(seed_build):
    """`--once` plays the whole recording and prints what it showed of what was due (no
    bound on the share: that is this machine's speed, recorded in docs/benchmarks.md)."""
    res = _hhm(
        "view",
        str(REFERENCE_MOTION),
        "--artifact",
        str(seed_build.path),
        "--port",
        "0",
        "--once",
        "--rate",
        "400",
        "--fps",
        "50",
    )
    assert res.returncode == 0, res.stderr
    m = re.search(r"(\d+) frames shown of (\d+) due at 50 fps", res.stderr)
    assert m, res.stderr
    shown, due = int(m.group(1)), int(m.group(2))
    # 801 rows at 400 rows/s: 2.0 s, so about 100 ticks at 50 fps
    assert 0 < shown <= due and 90 <= due <= 200


def test_live_view_follows_a_running_service(seed_build):
    """Connected to `hhm serve`, the viewer draws the service's slave output: frames sent
    by `hhm send` reach it, a bad message is counted and skipped."""
    import zenoh

    from hhm_cli.io.codecs import JointMessage, encode
    from hhm_cli.io.service import MappingService
    from hhm_cli.io.session import ServiceKeys, open_session, zenoh_config
    from hhm_cli.mapping.mapper import HybridMapper
    from hhm_cli.view.live import LiveSource

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    mapper = HybridMapper.from_files(seed_build.path)
    service = MappingService(mapper, str(seed_build.path), name="viewtest", listen=[endpoint])
    service.start()
    session = open_session(zenoh_config(connect=[endpoint]))
    live = None
    try:
        keys = ServiceKeys.for_name("viewtest")
        info = service.info()
        live = LiveSource(session, keys, info, HybridMapper.from_files(seed_build.path))
        q = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)[PINCH_ROW]
        pub = session.declare_publisher(
            keys.master, encoding=zenoh.Encoding("application/octet-stream")
        )
        deadline = time.monotonic() + 5
        while not pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.02)
        pub.put(b"not a frame")
        shown = None
        for seq in range(20):
            pub.put(
                encode(JointMessage(seq, time.time_ns(), q, mapper.master_joint_names), "binary")
            )
            time.sleep(0.05)
            shown = live.latest() or shown
        time.sleep(0.3)
        shown = live.latest() or shown
        assert shown is not None
        assert live.received["undecodable"] >= 1
        assert live.received["slave"] >= 1
        expected = HybridMapper.from_files(seed_build.path).map(q)
        assert np.abs(shown.q_master - q).max() == 0.0
        assert np.abs(shown.q_slave - expected.q_slave).max() < 1e-6
        ring = mapper.pair_fingers.index("ring")
        assert shown.k[ring] == pytest.approx(expected.k["ring"])
        pub.undeclare()
    finally:
        if live is not None:
            live.close()
        session.close()
        service.stop()


def test_live_view_draws_each_frame_once_with_its_own_slave(seed_build):
    """A frame is drawn when its master and the service's slave for it (same seq) have both
    arrived, in either order, and only then: drawing on each message drew every frame twice,
    the first time beside the previous frame's slave (61 frames shown of 60 sent, once)."""
    from types import SimpleNamespace

    from hhm_cli.io.codecs import ZENOH_ENCODING, JointMessage, encode
    from hhm_cli.io.session import ServiceKeys
    from hhm_cli.mapping.mapper import HybridMapper
    from hhm_cli.view.live import LiveSource

    mapper = HybridMapper.from_files(seed_build.path)
    session = SimpleNamespace(declare_subscriber=lambda key, handler: SimpleNamespace())
    info = {
        "master_joint_names": list(mapper.master_joint_names),
        "slave_joint_names": list(mapper.slave_joint_names),
    }
    live = LiveSource(session, ServiceKeys.for_name("t"), info, mapper)

    def sample(seq: int, q: np.ndarray, names) -> SimpleNamespace:
        payload = encode(JointMessage(seq, 0, q, tuple(names)), "binary")
        return SimpleNamespace(
            encoding=ZENOH_ENCODING["binary"],
            payload=SimpleNamespace(to_bytes=lambda: payload),
        )

    motion = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)
    masters = motion[[100, 300, 500]]
    slaves = [mapper.map(q).q_slave + 0.01 * i for i, q in enumerate(masters)]  # told apart
    live._on_master(sample(0, masters[0], mapper.master_joint_names))
    assert live.latest() is None  # its slave is not here yet
    live._on_slave(sample(0, slaves[0], mapper.slave_joint_names))
    shown = live.latest()
    assert np.array_equal(shown.q_master, masters[0]) and np.array_equal(shown.q_slave, slaves[0])
    assert live.latest() is None  # drawn once
    live._on_slave(sample(1, slaves[1], mapper.slave_joint_names))  # the slave first
    assert live.latest() is None
    live._on_master(sample(2, masters[2], mapper.master_joint_names))  # 1's master is late
    assert live.latest() is None
    live._on_master(sample(1, masters[1], mapper.master_joint_names))
    shown = live.latest()
    assert np.array_equal(shown.q_master, masters[1]) and np.array_equal(shown.q_slave, slaves[1])
    live._on_slave(sample(2, slaves[2], mapper.slave_joint_names))
    shown = live.latest()
    assert np.array_equal(shown.q_master, masters[2]) and np.array_equal(shown.q_slave, slaves[2])
    assert live.received == {"master": 3, "slave": 3, "undecodable": 0}


def test_view_runs_as_a_library_and_stops_on_request(seed_build):
    """The command is a library call: it serves, draws, and returns when told to stop."""
    from hhm_cli.view.launch import ViewOptions, view

    stop = threading.Event()
    lines: list[str] = []
    timer = threading.Timer(3.0, stop.set)
    timer.start()
    report = view(ViewOptions(artifact=seed_build.path, port=0), lines.append, stop)
    timer.cancel()
    assert lines and lines[0].startswith("hhm view: http://127.0.0.1:")
    assert report.keep_up is None  # nothing played: no share to report
    assert report.scene_nodes >= 16


def test_model_meshes_sit_where_pinocchio_places_them():
    """Allegro's visual meshes, posed through the finger chains, are where Pinocchio's own
    geometry placement of the full model puts them (a different path: the whole model, not
    the reduced chains)."""
    import pinocchio as pin

    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand, load_model_file
    from hhm_cli.view.meshes import _geometry_model, hand_meshes, mesh_poses

    hand = build_hand(load_hand(HANDS / "allegro_right.yaml"))
    found = hand_meshes(hand)
    assert found.note is None and len(found.meshes) > 10
    assert {m.role for m in found.meshes} >= {None, "thumb", "index"}
    path = hand.hand.fingers[0].chain.model_path
    full = load_model_file(path)
    geoms = _geometry_model(full, path)
    rng = np.random.default_rng(11)
    q = rng.uniform(hand.lower_rad, hand.upper_rad)
    q_full = pin.neutral(full)
    for chain in hand.fingers:
        qm = chain.expand(q[hand.slices[chain.role]])
        for i in range(1, chain.model.njoints):
            jid = full.getJointId(chain.model.names[i])
            q_full[full.joints[jid].idx_q] = qm[i - 1]
    data, gdata = full.createData(), geoms.createData()
    pin.forwardKinematics(full, data, q_full)
    pin.updateGeometryPlacements(full, data, geoms, gdata)
    world = {o.name: gdata.oMg[k].homogeneous for k, o in enumerate(geoms.geometryObjects)}
    ours = mesh_poses(hand, found.meshes, q)
    world_in_hand = hand.fingers[0].transform_model_in_hand
    for mesh, pose in zip(found.meshes, ours):
        assert np.allclose(pose, world_in_hand @ world[mesh.name], atol=1e-9), mesh.name


def test_a_model_without_its_mesh_files_is_drawn_with_capsules():
    from conftest import SHADOW_HAND

    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand
    from hhm_cli.view.meshes import hand_meshes

    found = hand_meshes(build_hand(load_hand(SHADOW_HAND)))
    assert found.meshes == ()  # the repository keeps the Shadow's URDF, not its mesh files
    assert found.note is not None and "shadow_hand_right.urdf" in found.note
    assert "could not be found" in found.note


def test_controls_seek_pause_and_pose(seed_build, seed_mapper):
    """The panel's requests as the browser would leave them: a seek pauses on that row and
    sets the joint sliders to it (without that counting as a pose edit); a slider edit maps
    the slider pose, which is the frame's pose moved by the edit, clamped into the limits."""
    from hhm_cli.mapping.mapper import HybridMapper
    from hhm_cli.view.recording import load_recording
    from hhm_cli.view.viewer import HandViewer

    mapper = HybridMapper.from_files(seed_build.path)
    rec = load_recording(REFERENCE_MOTION, mapper)
    viewer = HandViewer(mapper, port=0, recording=rec)
    try:
        viewer.playback.play(0.0)
        viewer._request("seek", PINCH_ROW)
        assert viewer._apply_requests(1.0) is None  # a seek draws through the clock
        assert not viewer.playback.playing and viewer.playback.row(9.0) == PINCH_ROW
        sliders = np.radians([s.value for s in viewer.joint_sliders])
        # the authors' row bends thumb_2 past its limit: a slider stops at the limit
        inside = np.clip(rec.q_master[PINCH_ROW], mapper.master.lower_rad, mapper.master.upper_rad)
        assert np.abs(sliders - inside).max() < np.radians(0.5)  # the slider's step
        assert viewer._take_requests() == {}  # setting the sliders asked for nothing
        viewer.joint_sliders[0].value = viewer.joint_sliders[0].max + 10.0
        viewer._request("pose", True)
        shown = viewer._apply_requests(2.0)
        q = np.radians([s.value for s in viewer.joint_sliders])
        q = np.clip(q, mapper.master.lower_rad, mapper.master.upper_rad)
        assert np.allclose(shown.q_master, q)
        fresh = HybridMapper.from_files(seed_build.path).map(q)
        assert np.abs(shown.q_slave - fresh.q_slave).max() < 1e-6
    finally:
        viewer.stop()


def test_view_connects_to_a_running_service(seed_build):
    """`hhm view --connect EP --name N` as a library call: it asks the service for its
    artifact, uses that file, draws the frames the service maps, and reports what it drew."""
    from hhm_cli.io.clients import send_rows
    from hhm_cli.io.service import MappingService
    from hhm_cli.io.session import open_session, zenoh_config
    from hhm_cli.mapping.mapper import HybridMapper
    from hhm_cli.view.launch import ViewOptions, view

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    mapper = HybridMapper.from_files(seed_build.path)
    service = MappingService(mapper, str(seed_build.path), name="v", listen=[endpoint])
    service.start()
    stop = threading.Event()
    lines: list[str] = []
    result: dict = {}

    def run() -> None:
        opts = ViewOptions(connect=(endpoint,), name="v", port=0, fps=30.0)
        result["report"] = view(opts, lines.append, stop)

    viewer = threading.Thread(target=run)
    viewer.start()
    session = open_session(zenoh_config(connect=[endpoint]))
    try:
        deadline = time.monotonic() + 120
        while not any(ln.startswith("hhm view: http") for ln in lines):
            assert viewer.is_alive() and time.monotonic() < deadline, lines
            time.sleep(0.1)
        q = np.loadtxt(REFERENCE_MOTION, delimiter=",", skiprows=1)[:60]
        keys = service.keys
        send_rows(session, keys, mapper.master_joint_names, q, 30.0)
        time.sleep(0.5)
    finally:
        stop.set()
        viewer.join(timeout=30)
        session.close()
        service.stop()
    assert not any("note" in ln for ln in lines), lines  # the service's own artifact
    report = result["report"]
    m = re.match(r"(\d+) frames shown of (\d+) due", report.keep_up)
    assert m and 0 < int(m.group(1)) <= 60, report.keep_up


@pytest.mark.parametrize("hand_file", ["g1_dex3_right.yaml", "ability_right.yaml"])
def test_a_whole_robot_model_draws_only_its_hand(hand_file):
    """The G1 and the Ability come inside whole-robot models (a humanoid; a two-armed
    robot). Only the hand is drawn: every mesh drawn lies within 30 cm of the hand frame's
    origin at home, while the model itself has geometry farther away."""
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand, load_model_file
    from hhm_cli.view.meshes import _geometry_model, hand_meshes, mesh_points_at_home

    hand = build_hand(load_hand(HANDS / hand_file))
    found = hand_meshes(hand)
    assert found.meshes
    pts = mesh_points_at_home(hand, found.meshes)
    assert np.linalg.norm(pts, axis=1).max() < 0.3
    path = hand.hand.fingers[0].chain.model_path
    full = load_model_file(path)
    assert len(_geometry_model(full, path).geometryObjects) > len(found.meshes)


def test_view_option_errors_before_anything_loads(tmp_path, monkeypatch):
    """Options that cannot work are refused before a build, a server or a browser starts:
    a CSV with --connect, --once without a CSV, a port out of range, a non-positive rate,
    and --screenshot with no Chromium on PATH (the Debian package named)."""
    import hhm_cli.view.browser as browser
    from hhm_cli.view.launch import ViewOptions, view
    from hhm_cli.view.viewer import HandViewer

    csv = tmp_path / "m.csv"
    for opts, needle in (
        (ViewOptions(file=csv, connect=("tcp/127.0.0.1:1",)), "not both"),
        (ViewOptions(once=True), "--once"),
        (ViewOptions(port=70000), "65535"),
    ):
        with pytest.raises(InputDataError, match=needle):
            view(opts, lambda _l: None, threading.Event())
    with pytest.raises(ViewerError, match="positive"):
        HandViewer(None, port=0, fps=0.0)  # refused before the mapper is looked at
    import hhm_cli.io.batch as batch

    def no_load(*_a, **_k):
        raise AssertionError("the mapper was loaded before the options were checked")

    monkeypatch.setattr(batch, "load_mapper", no_load)
    monkeypatch.setattr(browser.shutil, "which", lambda _name: None)
    with pytest.raises(ViewerError, match="apt-get install chromium"):
        view(ViewOptions(screenshot=tmp_path / "s.png"), lambda _l: None, threading.Event())
    assert not (tmp_path / "s.png").exists()


def test_a_browser_that_dies_is_one_line(monkeypatch):
    """A browser that exits before it connects is named in one ViewerError (the render does
    not wait out its timeout), and its profile folder is removed."""
    import hhm_cli.view.browser as browser

    class Server:
        def get_host(self):
            return "127.0.0.1"

        def get_port(self):
            return 9

        def get_clients(self):
            return {}

    profiles = []
    real_mkdtemp = browser.tempfile.mkdtemp

    def mkdtemp(**kw):
        profiles.append(real_mkdtemp(**kw))
        return profiles[-1]

    false = shutil.which("false")  # exits at once, as a browser that cannot start does
    monkeypatch.setattr(browser.shutil, "which", lambda _name: false)
    monkeypatch.setattr(browser.tempfile, "mkdtemp", mkdtemp)
    # the exit was noticed: a timeout would say "did not connect to the viewer in 60 s"
    with pytest.raises(ViewerError, match="exited before it connected"):
        browser.render(Server(), 64, 64, timeout_s=60.0)
    assert profiles and not Path(profiles[0]).exists()
