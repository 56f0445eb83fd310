"""Hand-tracking keypoints to master joints (issue 13, the fit): each test checks the fit
against the joints the keypoints were made from, by a forward kinematics other than the one
the fit uses (numpy's recursion, not Pinocchio's)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HANDS
from scipy.spatial.transform import Rotation

from hhm_cli.errors import InputDataError
from hhm_cli.fitting.fit import FitOptions, KeypointFitter
from hhm_cli.fitting.layouts import LAYOUTS, ROLES, detect_layout


@pytest.fixture(scope="module")
def master():
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    return build_hand(load_hand(HANDS / "paradigmatic.yaml"))


def _origins(chain, q):
    """Distinct joint origins then the tip, by the batch FK's numpy recursion."""
    from hhm_cli.model import kinematics as k

    steps, _ = chain._aligned_steps
    cols = [steps[0, :, j][None] for j in range(3)]
    pos = steps[0, :, 3][None]
    qq = chain.expand(np.asarray(q, dtype=float)[None])
    origins = []
    for i in range(chain.n_model_joints):
        if i > 0:
            cols, pos = k._compose(cols, pos, steps[i])
        origins.append(pos[0].copy())
        c, s = np.cos(qq[:, i])[:, None], np.sin(qq[:, i])[:, None]
        cols = [c * cols[0] + s * cols[1], c * cols[1] - s * cols[0], cols[2]]
    keep = [origins[0]]
    for p in origins[1:]:
        if np.linalg.norm(p - keep[-1]) > 1e-9:
            keep.append(p)
    keep.append(chain.tip_positions(np.asarray(q, dtype=float)[None])[0])
    return keep


def keypoints_of(master, q, layout):
    """(P, 3) keypoints of the master at q in the layout's order (wrist at the hand origin;
    points the master has no joint for, such as OpenXR's palm and metacarpals, at the
    origin: the fit does not read them)."""
    pts = {layout.wrist: np.zeros(3)}
    for role in ROLES:
        points = _origins(master.finger(role), q[master.slices[role]])
        for name, p in zip(layout.fingers[role][-len(points) :], points):
            pts[name] = p
    return np.array([pts.get(n, np.zeros(3)) for n in layout.names])


@pytest.fixture(scope="module")
def motion(master):
    from hhm_cli.evaluation.motion import tips_to_tips

    # the authors' motion, clipped into the master limits (the fit respects them)
    return np.clip(tips_to_tips(801).q, master.lower_rad, master.upper_rad)[::16]


@pytest.mark.parametrize("layout_name", ["mediapipe", "openxr"])
def test_fit_gives_back_the_joints_under_any_rigid_motion(master, motion, layout_name):
    """Keypoints from the FK of known joints, each frame moved by a random rigid transform:
    the fit returns those joints (issue: within 1e-4 rad) and a near-zero residual."""
    layout = LAYOUTS[layout_name]
    fitter = KeypointFitter(master, layout)
    rng = np.random.default_rng(21)
    worst = 0.0
    for q in motion:
        rot, t = Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 0.5, 3)
        result = fitter.fit(keypoints_of(master, q, layout) @ rot.T + t)
        worst = max(worst, np.abs(result.q - q).max())
        assert max(result.residual_m.values()) < 1e-6
        np.testing.assert_allclose(result.transform_hand_in_input[:3, :3], rot, atol=1e-9)
    assert worst < 1e-4


def test_fit_is_the_same_whatever_the_rigid_motion(master, motion):
    """Two rigid motions of one frame, fitted from the same start: the same joints."""
    layout = LAYOUTS["mediapipe"]
    q = motion[10]
    kp = keypoints_of(master, q, layout)
    rng = np.random.default_rng(4)
    answers = []
    for _ in range(2):
        rot, t = Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 2.0, 3)
        answers.append(KeypointFitter(master, layout).fit(kp @ rot.T + t).q)
    np.testing.assert_allclose(answers[0], answers[1], atol=1e-9)


def test_units_in_millimetres(master, motion):
    layout = LAYOUTS["openxr"]
    kp_mm = keypoints_of(master, motion[3], layout) * 1e3
    q = KeypointFitter(master, layout, unit_m=1e-3).fit(kp_mm).q
    assert np.abs(q - motion[3]).max() < 1e-4


def test_layout_is_read_from_the_header_and_named_when_incomplete():
    cols = list(LAYOUTS["mediapipe"].columns())
    assert detect_layout(["t", *cols], "f.csv").name == "mediapipe"
    assert detect_layout(list(LAYOUTS["openxr"].columns()), "f.csv").name == "openxr"
    with pytest.raises(InputDataError, match=r"f\.csv: .*closest is mediapipe.*pinky_tip_z"):
        detect_layout(cols[:-1], "f.csv")


def test_bad_frames_are_named(master, motion):
    layout = LAYOUTS["mediapipe"]
    fitter = KeypointFitter(master, layout)
    kp = keypoints_of(master, motion[0], layout)
    missing = kp.copy()
    missing[layout.names.index("ring_finger_dip")] = np.nan
    with pytest.raises(InputDataError, match=r"frame 7: keypoint 'ring_finger_dip'"):
        fitter.fit(missing, frame=7)
    with pytest.raises(InputDataError, match=r"frame 2: .*times the master's size.*units"):
        fitter.fit(kp * 1000.0, frame=2)
    flat = kp.copy()
    palm = [layout.wrist] + [layout.fingers[r][0] for r in ROLES]
    for i, name in enumerate(palm):
        flat[layout.names.index(name)] = [0.0, 0.0, 0.02 * i]
    with pytest.raises(InputDataError, match=r"frame 0: .*collinear"):
        fitter.fit(flat)


def test_hhm_fit_writes_the_joints_and_refuses_bad_files(master, motion, tmp_path):
    """`hhm fit` end to end: a MediaPipe CSV in millimetres in, the master joint CSV out; a
    missing keypoint or a wrong header is one line and exit code 2."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    layout = LAYOUTS["mediapipe"]
    frames = np.array([keypoints_of(master, q, layout) for q in motion[:6]]) * 1e3
    src = tmp_path / "kp.csv"
    lines = [",".join(layout.columns())]
    lines += [",".join(f"{v:.9f}" for v in f.reshape(-1)) for f in frames]
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "q.csv"
    result = CliRunner().invoke(app, ["fit", str(src), "--units", "mm", "-o", str(out)])
    assert result.exit_code == 0, result.output
    header = out.read_text().splitlines()[0].split(",")
    assert tuple(header) == master.joint_names
    q = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.abs(q - motion[:6]).max() < 1e-4

    piped = CliRunner().invoke(app, ["fit", "-", "--units", "mm"], input="\n".join(lines) + "\n")
    assert piped.exit_code == 0, piped.output
    assert piped.stdout.splitlines()[0] == ",".join(master.joint_names)

    fields = lines[3].split(",")  # frame 2
    fields[5] = ""  # thumb_cmc_z
    bad = [*lines[:3], ",".join(fields), *lines[4:]]
    src.write_text("\n".join(bad) + "\n")
    result = CliRunner().invoke(app, ["fit", str(src), "--units", "mm"])
    assert result.exit_code == 2
    assert "frame 2: keypoint 'thumb_cmc'" in result.output and "Traceback" not in result.output
    src.write_text("wrist_x,wrist_y\n0,0\n")
    result = CliRunner().invoke(app, ["fit", str(src)])
    assert result.exit_code == 2 and "not a keypoint CSV" in result.output
    fields = lines[2].split(",")
    fields[7] = "abc"
    src.write_text("\n".join([lines[0], lines[1], ",".join(fields)]) + "\n")
    result = CliRunner().invoke(app, ["fit", str(src)])
    assert result.exit_code == 2 and "line 3: column 'thumb_mcp_y' is 'abc'" in result.output
    src.write_text("\n".join([lines[0], lines[1] + ",7"]) + "\n")
    result = CliRunner().invoke(app, ["fit", str(src)])
    assert result.exit_code == 2 and "line 2: 64 fields, the header has 63" in result.output
    src.write_text("\n".join(lines[:2]) + "\n")
    result = CliRunner().invoke(app, ["fit", str(src), "--units", "km"])
    assert result.exit_code == 2 and "unknown unit 'km' (valid: m, mm)" in result.output


def test_hhm_map_takes_keypoints(master, motion, tmp_path, seed_build):
    """`hhm map --input keypoints` equals `hhm map` of the joints the keypoints were made from
    (issue: within 1e-4 rad), on the seed pair's artifact."""
    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.io.csvio import write_joint_csv

    layout = LAYOUTS["openxr"]
    rng = np.random.default_rng(8)
    rot, t = Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 0.3, 3)
    frames = np.array([keypoints_of(master, q, layout) @ rot.T + t for q in motion])
    src = tmp_path / "kp.csv"
    lines = [",".join(layout.columns())]
    lines += [",".join(f"{v:.12f}" for v in f.reshape(-1)) for f in frames]
    src.write_text("\n".join(lines) + "\n")
    joints = tmp_path / "q.csv"
    write_joint_csv(joints, master.joint_names, motion)
    runner, art = CliRunner(), str(seed_build.path)
    by_kp = runner.invoke(app, ["map", str(src), "--input", "keypoints", "--artifact", art])
    by_q = runner.invoke(app, ["map", str(joints), "--artifact", art])
    assert by_kp.exit_code == 0 and by_q.exit_code == 0, by_kp.output + by_q.output
    a = np.loadtxt(by_kp.stdout.splitlines()[1:], delimiter=",")
    b = np.loadtxt(by_q.stdout.splitlines()[1:], delimiter=",")
    assert np.abs(a - b).max() < 1e-4
    bad = runner.invoke(app, ["map", str(src), "--input", "pixels", "--artifact", art])
    assert bad.exit_code == 2 and "valid: joints, keypoints" in bad.output


def _kp_csv(path, layout, frames):
    rows = [",".join(layout.columns())]
    rows += [",".join("" if not np.isfinite(v) else f"{v:.9f}" for v in f.ravel()) for f in frames]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(("smooth", "side"), [(False, "right"), (True, "right"), (False, "left")])
def test_serve_maps_keypoints_and_rejects_a_bad_frame(
    master, motion, seed_build, tmp_path, smooth, side
):
    """`hhm serve --input keypoints`: keypoints (millimetres, moved rigidly) sent with `hhm
    send` come out as the stream fit-then-map of the same frames; a frame with a lost keypoint
    is rejected and counted, and the frames after it are mapped; a wrong-length message and a
    joint message are rejected by kind. With smoothing, the service's time steps are the
    messages' stamps (the reference fit here is given the stamps the outputs carry back). A
    service told its operator's hand is a left one (`--hand left`) maps the mirror image of
    the motion's keypoints as the right hand's own."""
    import json
    import socket
    import threading
    import time

    import zenoh
    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.fitting.tracking import Smoothing
    from hhm_cli.io.codecs import decode
    from hhm_cli.io.keypoint_codecs import KEYPOINT_ZENOH_ENCODING
    from hhm_cli.io.service import MappingService
    from hhm_cli.io.session import open_session, zenoh_config
    from hhm_cli.mapping.mapper import HybridMapper

    layout = LAYOUTS["openxr"]
    rot = Rotation.random(random_state=21).as_matrix()
    clean = np.array([keypoints_of(master, q, layout) for q in motion]) @ rot.T + [0.1, 0.2, 0.3]
    frames = clean * 1e3
    if side == "left":
        frames[..., 0] *= -1.0  # the mirror image: a left hand's keypoints
    fit_options = FitOptions(side=side)
    bad_row = 10
    frames[bad_row, 7] = np.nan  # the tracker lost one keypoint in this frame
    src = _kp_csv(tmp_path / "kp.csv", layout, frames)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    mapper = HybridMapper.from_files(seed_build.path)
    svc = MappingService(
        mapper,
        str(seed_build.path),
        name="kp",
        listen=[endpoint],
        log=lambda _t: None,
        input_kind="keypoints",
        keypoint_units="mm",
        max_lag_s=1.0,  # what is checked is the mapping; a busy CI machine may stall a frame
        smoothing=Smoothing(0.002) if smooth else None,
        fit_options=fit_options,
    )
    svc.start()
    client = open_session(zenoh_config(connect=[endpoint]))
    got = []
    done = threading.Event()
    good = len(frames) - 1

    def on_sample(sample):
        got.append(decode(bytes(sample.payload.to_bytes()), "binary"))
        if len(got) >= good:
            done.set()

    try:
        client.declare_subscriber(svc.keys.slave, on_sample)
        deadline = time.monotonic() + 5.0  # the service's output reaches this subscriber
        while not svc._publisher.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.02)
        out = CliRunner().invoke(
            app,
            [
                "send",
                str(src),
                "--units",
                "mm",
                "--rate",
                "100",
                "--name",
                "kp",
                "--connect",
                endpoint,
            ],
        )
        assert out.exit_code == 0, out.output
        assert done.wait(timeout=30), f"received {len(got)} of {good}"
        enc = zenoh.Encoding(KEYPOINT_ZENOH_ENCODING["json"])
        client.put(
            svc.keys.keypoints,
            json.dumps({"seq": 999, "stamp_ns": 1, "keypoints": [[0, 0, 0]] * 5}).encode(),
            encoding=enc,
        )
        client.put(svc.keys.keypoints, b"\x00" * 40, encoding=zenoh.Encoding("application/cdr"))
        time.sleep(0.5)
        status = svc.status()
    finally:
        client.close()
        svc.stop()
    assert status["rejected"].get("bad-keypoints") == 1
    assert status["rejected"].get("wrong-length") == 1
    assert status["rejected"].get("unknown-encoding") == 1
    assert [m.seq for m in got] == [i for i in range(len(frames)) if i != bad_row]
    # the same frames fitted and mapped as a stream, here
    ref = HybridMapper.from_files(seed_build.path)
    fitter = KeypointFitter(  # as the service builds it: with the pair's contact regions
        master,
        layout,
        1e-3,
        Smoothing(0.002) if smooth else None,
        fit_options,
        ref.master_contact_regions(),
    )
    expected = []
    from hhm_cli.io.keypoint_csv import read_keypoint_csv

    stamps = iter(m.stamp_ns * 1e-9 for m in got)
    for i, f in enumerate(read_keypoint_csv(src).points):  # what `send` read
        if i != bad_row:
            expected.append(ref.map(fitter.fit(f, time_s=next(stamps)).q).q_slave)
    assert np.abs(np.array([m.position for m in got]) - np.array(expected)).max() < 1e-9
    if smooth:  # the stamps were the time steps: the same frames evenly spaced fit otherwise
        even = KeypointFitter(
            master,
            layout,
            1e-3,
            Smoothing(0.002, rate_hz=1.0),
            FitOptions(),
            ref.master_contact_regions(),
        )
        frames_sent = [f for i, f in enumerate(read_keypoint_csv(src).points) if i != bad_row]
        other = np.array([ref.map(even.fit(f).q).q_slave for f in frames_sent])
        assert np.abs(other - np.array(expected)).max() > 1e-3
        return
    # and the fit gave the motion back: the output is the joint mapping of those joints
    assert (
        np.abs(np.array(expected) - ref.map_batch(np.delete(motion, bad_row, 0)).q_slave).max()
        < 1e-3
    )


def test_send_refuses_keypoints_to_a_joint_service(master, motion, seed_build, tmp_path):
    import socket

    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.io.service import MappingService

    layout = LAYOUTS["mediapipe"]
    src = _kp_csv(tmp_path / "kp.csv", layout, [keypoints_of(master, motion[0], layout)])
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    from hhm_cli.mapping.mapper import HybridMapper

    svc = MappingService(
        HybridMapper.from_files(seed_build.path),
        str(seed_build.path),
        name="j",
        listen=[endpoint],
        log=lambda _t: None,
    )
    svc.start()
    try:
        out = CliRunner().invoke(app, ["send", str(src), "--name", "j", "--connect", endpoint])
    finally:
        svc.stop()
    assert out.exit_code == 2 and "--input keypoints" in out.output


@pytest.mark.parametrize("scale", [0.8, 1.25])
def test_calibrate_measures_the_operator_and_the_fit_gives_the_joints_back(
    master, motion, scale, tmp_path
):
    """An operator whose hand is the master's scaled by `scale` (the palm uniformly, each
    segment by its own factor around it): `hhm calibrate` recovers the scaled hand file's
    numbers, and fitting with the operator's file gives back the joints within 1e-4 rad under
    a random rigid motion. (A palm scaled unevenly has no one right orientation: the palm
    frame is then the convention's best fit to the master's palm, as in the fit itself.)"""
    import copy

    import yaml
    from typer.testing import CliRunner

    from hhm_cli.cli import app
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    rng = np.random.default_rng(int(scale * 100))
    doc = yaml.safe_load((HANDS / "paradigmatic.yaml").read_text())
    operator = copy.deepcopy(doc)
    for finger in operator["fingers"]:
        base = finger["dh"]["base"]
        base["translation"] = [v * scale for v in base["translation"]]
        for row in finger["dh"]["joints"]:
            g = scale * rng.uniform(0.9, 1.1)
            row[1], row[2] = row[1] * g, row[2] * g
    truth = tmp_path / "truth.yaml"
    truth.write_text(yaml.safe_dump(operator))
    op_hand = build_hand(load_hand(truth))
    layout = LAYOUTS["mediapipe"]
    rot = Rotation.random(random_state=5).as_matrix()
    frames = np.array([keypoints_of(op_hand, q, layout) for q in motion]) @ rot.T + [0.2, 0, 0.1]
    rows = [",".join(layout.columns())]
    rows += [",".join(f"{v:.9f}" for v in f.ravel()) for f in frames * 1e3]
    src = tmp_path / "kp.csv"
    src.write_text("\n".join(rows) + "\n")
    out = tmp_path / "operator.yaml"
    res = CliRunner().invoke(
        app,
        [
            "calibrate",
            str(src),
            "--master",
            str(HANDS / "paradigmatic.yaml"),
            "--units",
            "mm",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    got = yaml.safe_load(out.read_text())
    for f_got, f_true in zip(got["fingers"], operator["fingers"]):
        assert np.allclose(
            f_got["dh"]["base"]["translation"], f_true["dh"]["base"]["translation"], atol=1e-3
        )
        assert np.allclose(
            np.array(f_got["dh"]["joints"]), np.array(f_true["dh"]["joints"]), atol=1e-3
        )
    fitted = build_hand(load_hand(out))
    fitter = KeypointFitter(fitted, layout)
    q = np.array([fitter.fit(f).q for f in frames])
    assert np.abs(q - motion).max() < 1e-4
    # the master's own file does not fit the operator's positions that well: the calibration
    # mattered (the default fit lays the model's own lengths along the operator's bones, so
    # its residual would not show it)
    plain = KeypointFitter(master, layout, options=FitOptions.exact())
    residual = max(max(plain.fit(f).residual_m.values()) for f in frames)
    assert residual > 1e-3


def test_calibrate_refuses_a_model_file_master(tmp_path, master, motion):
    from typer.testing import CliRunner

    from hhm_cli.cli import app

    layout = LAYOUTS["mediapipe"]
    src = _kp_csv(tmp_path / "kp.csv", layout, [keypoints_of(master, motion[0], layout)])
    res = CliRunner().invoke(
        app,
        [
            "calibrate",
            str(src),
            "--master",
            str(HANDS / "allegro_right.yaml"),
            "-o",
            str(tmp_path / "o.yaml"),
        ],
    )
    assert res.exit_code == 2 and "DH" in res.output and not (tmp_path / "o.yaml").exists()


def test_map_keypoints_streams_row_by_row_and_skips_a_lost_keypoint(
    master, motion, seed_build, tmp_path
):
    """`hhm map --input keypoints -` answers each row before the next is written; with
    --skip-bad-rows a frame with a lost keypoint is reported with its line, counted, and the
    frames after it are mapped (the fit warm-starts from the last good frame); --with-gains
    adds each finger's fit residual. Without --skip-bad-rows that frame stops the run, exit 2."""
    import subprocess
    import sys

    from hhm_cli.mapping.mapper import HybridMapper

    layout = LAYOUTS["mediapipe"]
    frames = np.array([keypoints_of(master, q, layout) for q in motion[:8]])
    frames[3, 5] = np.nan  # a lost keypoint in the 4th data row (line 5)
    lines = [",".join(layout.columns())]
    lines += [
        ",".join("" if not np.isfinite(v) else f"{v:.12f}" for v in f.ravel()) for f in frames
    ]
    cmd = [
        sys.executable,
        "-m",
        "hhm_cli",
        "map",
        "-",
        "--input",
        "keypoints",
        "--artifact",
        str(seed_build.path),
        "--skip-bad-rows",
        "--with-gains",
    ]
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    import threading

    watchdog = threading.Timer(180, proc.kill)  # a buffered output would hang the reads
    watchdog.start()
    proc.stdin.write(lines[0] + "\n" + lines[1] + "\n")
    proc.stdin.flush()
    header = proc.stdout.readline().strip().split(",")
    first = proc.stdout.readline()  # arrives while the rest of the input is still unwritten
    assert first.count(",") == len(header) - 1
    for line in lines[2:]:
        proc.stdin.write(line + "\n")
    proc.stdin.close()
    rest = proc.stdout.read().splitlines()
    err = proc.stderr.read()
    watchdog.cancel()
    assert proc.wait(timeout=60) == 0, err
    assert "line 5" in err and "skipped 1 bad rows" in err
    rows = [first.strip(), *rest]
    assert len(rows) == 7
    res_cols = [header.index(f"fit_residual_{r}_m") for r in ROLES]
    out = np.array(
        [
            [float(c) if c not in ("none",) and not c.isalpha() else np.nan for c in r.split(",")]
            for r in rows
        ]
    )
    assert np.nanmax(out[:, res_cols]) < 1e-6  # clean keypoints fit exactly
    ref = HybridMapper.from_files(seed_build.path)
    good = np.delete(motion[:8], 3, axis=0)
    names = ref.output_joint_names()
    cols = [header.index(n) for n in names]
    expected = np.array([ref.output_joints(ref.map(q).q_slave) for q in good])
    assert np.abs(out[:, cols] - expected).max() < 1e-4
    strict = subprocess.run(
        cmd[:-2], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60
    )
    assert strict.returncode == 2
    assert "<stdin>: line 5" in strict.stderr and "keypoint" in strict.stderr


def test_a_master_says_which_tracked_finger_drives_each_of_its_fingers(tmp_path, motion):
    """A three-finger master whose 'middle' is driven by the tracker's ring finger
    (`tracked_as: ring`): its joints come back from the ring keypoints, while the tracker's
    own middle keypoints, thrown far away, are not read. A bad or doubled `tracked_as` is one
    line naming the key and the valid choices."""
    import copy

    import yaml

    from hhm_cli.errors import HandFileError
    from hhm_cli.model.hand_file import load_hand
    from hhm_cli.model.kinematics import build_hand

    doc = yaml.safe_load((HANDS / "paradigmatic.yaml").read_text())
    doc["fingers"] = [f for f in doc["fingers"] if f["role"] in ("thumb", "index", "middle")]
    doc["fingers"][2]["tracked_as"] = "ring"
    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump(doc))
    hand = build_hand(load_hand(path))
    layout = LAYOUTS["mediapipe"]
    full = build_hand(load_hand(HANDS / "paradigmatic.yaml"))
    cols = [full.joint_names.index(n) for n in hand.joint_names]
    q = motion[:, cols]
    frames = []
    for qi in q:
        pts = {layout.wrist: np.zeros(3)}
        for role, tracked in (("thumb", "thumb"), ("index", "index"), ("middle", "ring")):
            points = _origins(hand.finger(role), qi[hand.slices[role]])
            for name, p in zip(layout.fingers[tracked][-len(points) :], points):
                pts[name] = p
        far = {n: np.full(3, 5.0) for n in layout.fingers["middle"]}
        frames.append([pts.get(n, far.get(n, np.zeros(3))) for n in layout.names])
    fitter = KeypointFitter(hand, layout)
    assert fitter.roles == ("thumb", "index", "middle")
    got = np.array([fitter.fit(np.array(f)).q for f in frames])
    assert np.abs(got - q).max() < 1e-4
    for value, needle in (("pinky", "tracked_as"), ("index", "drives two fingers")):
        bad = copy.deepcopy(doc)
        bad["fingers"][2]["tracked_as"] = value
        path.write_text(yaml.safe_dump(bad))
        with pytest.raises(HandFileError, match=needle):
            load_hand(path)


@pytest.mark.parametrize("seed", [11, 12])
def test_a_30hz_stream_with_dropped_and_lost_frames_recovers(master, seed_mapper, seed):
    """Keypoints of the authors' motion as a 30 Hz stream (every other frame), with 5 % of
    frames never sent and 5 % missing a keypoint (random, per seed; nothing was tuned on
    them): every frame that is mapped equals the uninterrupted stream's output for that frame
    within 1e-6 rad, so no output jumps beyond what the motion between the frames explains."""
    import io

    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.batch import KeypointMapOptions, map_keypoint_stream

    q = np.clip(tips_to_tips(801).q, master.lower_rad, master.upper_rad)[::2]
    layout = LAYOUTS["mediapipe"]
    frames = np.array([keypoints_of(master, x, layout) for x in q])
    rng = np.random.default_rng(seed)
    drop = rng.random(len(q)) < 0.05
    lost = ~drop & (rng.random(len(q)) < 0.05)
    drop[0] = lost[0] = False

    def stream(rows, lost_rows):
        text = [",".join(layout.columns())]
        for i in rows:
            f = frames[i].copy()
            if i in lost_rows:
                f[rng.integers(len(f))] = np.nan
            text.append(",".join("" if not np.isfinite(v) else f"{v:.12f}" for v in f.ravel()))
        out = io.StringIO()
        report = map_keypoint_stream(
            seed_mapper,
            io.StringIO("\n".join(text) + "\n"),
            out,
            options=KeypointMapOptions(skip_bad_rows=True),
        )
        rows_out = out.getvalue().splitlines()[1:]
        return np.array([[float(c) for c in r.split(",")] for r in rows_out]), report

    full, _ = stream(range(len(q)), set())
    sent = [i for i in range(len(q)) if not drop[i]]
    got, report = stream(sent, set(np.flatnonzero(lost)))
    assert len(report.skipped) == lost.sum() > 0 and drop.sum() > 0
    mapped = [i for i in sent if not lost[i]]
    assert np.abs(got - full[mapped]).max() < 1e-6


def test_keypoints_past_the_limits_are_counted_as_joint_input_is(master, seed_mapper):
    """The authors' motion bends thumb_2 and little_3 past the master's limits. Its keypoints,
    fitted within the model's limits (the exact fit), are counted frame for frame and joint
    for joint as the joint input beyond the limits is (compared against the joint path's own
    count); the motion clipped into the limits gives no count at all (no false excursions at
    a limit)."""
    import io

    from hhm_cli.evaluation.motion import tips_to_tips
    from hhm_cli.io.batch import KeypointMapOptions, map_joints, map_keypoint_stream

    q = tips_to_tips(801).q
    layout = LAYOUTS["mediapipe"]

    def keypoint_report(motion_q):
        frames = [keypoints_of(master, x, layout) for x in motion_q]
        rows = [",".join(layout.columns())]
        rows += [",".join(f"{v:.12f}" for v in f.ravel()) for f in frames]
        exact = KeypointMapOptions(fit=FitOptions.exact())  # within the model's limits
        return map_keypoint_stream(
            seed_mapper, io.StringIO("\n".join(rows) + "\n"), io.StringIO(), options=exact
        )

    joints = map_joints(seed_mapper, q, io.StringIO(), False, False, ())
    fitted = keypoint_report(q)
    assert joints.frames_out_of_limits == 32
    assert fitted.frames_out_of_limits == joints.frames_out_of_limits
    assert fitted.out_of_limits_by_joint == joints.out_of_limits_by_joint
    assert "held at a limit" in fitted.summary()
    clipped = keypoint_report(np.clip(q, master.lower_rad, master.upper_rad))
    assert clipped.frames_out_of_limits == 0


def test_keypoint_messages_round_trip_and_name_what_is_wrong():
    """Binary and JSON keypoint messages give back the frame; JSON with names in any order is
    put back in the layout's order; a NaN (lost keypoint) survives as NaN; a wrong size, an
    unknown layout, names of no layout and a count of no layout are each rejected by kind."""
    import json

    from hhm_cli.io.codecs import DecodeError
    from hhm_cli.io.keypoint_codecs import KeypointMessage, decode_keypoints, encode_keypoints

    layout = LAYOUTS["openxr"]
    pts = np.random.default_rng(4).normal(size=(len(layout.names), 3))
    pts[3] = np.nan
    msg = KeypointMessage(7, 123, layout, pts)
    for form in ("binary", "json"):
        back = decode_keypoints(encode_keypoints(msg, form), form)
        assert (back.seq, back.stamp_ns, back.layout.name) == (7, 123, "openxr")
        assert np.array_equal(np.isnan(back.points), np.isnan(pts))
        assert np.allclose(back.points[~np.isnan(pts)], pts[~np.isnan(pts)])
    order = np.random.default_rng(5).permutation(len(layout.names))
    doc = {
        "seq": 1,
        "stamp_ns": 2,
        "names": [layout.names[i] for i in order],
        "keypoints": [[None if np.isnan(v) else float(v) for v in pts[i]] for i in order],
    }
    back = decode_keypoints(json.dumps(doc).encode(), "json")
    ok = ~np.isnan(pts)
    assert np.allclose(back.points[ok], pts[ok])
    binary = encode_keypoints(msg, "binary")
    bad = [
        (binary[:-8], "binary", "undecodable"),
        (json.dumps({**doc, "names": None, "layout": "leap"}).encode(), "json", "undecodable"),
        (json.dumps({**doc, "names": ["a"] * len(order)}).encode(), "json", "wrong-names"),
        (
            json.dumps({"seq": 1, "stamp_ns": 2, "keypoints": [[0, 0, 0]] * 7}).encode(),
            "json",
            "wrong-length",
        ),
    ]
    for payload, form, kind in bad:
        with pytest.raises(DecodeError) as err:
            decode_keypoints(payload, form)
        assert err.value.kind == kind
