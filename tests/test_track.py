"""`hhm track`: MediaPipe Hands on a real webcam video kept in the repository
(tests/data/recordings/webcam_video, MIT), into the keypoint path."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import DATA

from hhm_cli.fitting.layouts import LAYOUTS

VIDEO = DATA / "recordings" / "webcam_video" / "human_hand_video.mp4"
FRAMES = 45
"""The first 1.5 s of the video (tracking runs at about 15 frames/s on this machine)."""

pytest.importorskip("mediapipe", reason="hhm[track] is in the test extras")


def _track(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "hhm_cli", "track", str(VIDEO), "--frames", str(FRAMES), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_track_writes_the_right_hand_of_the_video_in_metres():
    """The video shows a right hand (MediaPipe labels it "Left": its labels assume a mirrored
    selfie view): every frame has it, the CSV is the MediaPipe layout in metres (the thumb's
    and index's segments a person's: 2-6 cm), and the closing line is one line on stderr."""
    res = _track()
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    header = lines[0].split(",")
    assert header[0] == "time_s" and header[1:] == list(LAYOUTS["mediapipe"].columns())
    rows = np.array([[float(c) for c in line.split(",")] for line in lines[1:]])
    assert len(rows) == FRAMES
    pts = rows[:, 1:].reshape(FRAMES, 21, 3)
    segment = np.linalg.norm(pts[:, 6] - pts[:, 5], axis=1)  # index MCP to PIP
    assert 0.02 < np.median(segment) < 0.06
    assert np.all(np.diff(rows[:, 0]) > 0)
    assert f"{FRAMES} frames, a hand in {FRAMES}, 0 lost" in res.stderr
    assert "XNNPACK" not in res.stderr and "absl" not in res.stderr  # the runtime's own lines


def test_track_of_the_other_side_loses_every_frame_and_says_so():
    res = _track("--hand", "left")
    assert res.returncode == 0, res.stderr
    assert len(res.stdout.splitlines()) == 1
    assert f"a hand in 0, {FRAMES} lost ({FRAMES} with only a hand of the other side" in res.stderr


def test_track_pipes_into_map(seed_build, tmp_path):
    """`hhm track VIDEO | hhm map - --input keypoints -o out.csv` in one pipeline."""
    out = tmp_path / "slave.csv"
    track = subprocess.Popen(
        [sys.executable, "-m", "hhm_cli", "track", str(VIDEO), "--frames", str(FRAMES)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
    )
    mapped = subprocess.run(
        [
            sys.executable,
            "-m",
            "hhm_cli",
            "map",
            "-",
            "--input",
            "keypoints",
            "--artifact",
            str(seed_build.path),
            "-o",
            str(out),
        ],
        stdin=track.stdout,
        capture_output=True,
        text=True,
        timeout=300,
    )
    track.stdout.close()
    assert track.wait(timeout=300) == 0
    assert mapped.returncode == 0, mapped.stderr
    q = np.loadtxt(out, delimiter=",", skiprows=1)
    assert q.shape[0] == FRAMES and np.isfinite(q).all()


def test_bad_sources_are_one_line(tmp_path):
    from hhm_cli.io.track import side_of

    assert side_of("Left", mirrored=False) == "right"
    assert side_of("Left", mirrored=True) == "left"
    not_video = tmp_path / "x.mp4"
    not_video.write_text("not a video")
    for args, words in (
        ([str(tmp_path / "none.mp4")], "file not found"),
        ([str(not_video)], "cannot be opened as a video"),
        ([], "give a video file or --camera N"),
        ([str(VIDEO), "--hand", "both"], "right, left"),
    ):
        res = subprocess.run(
            [sys.executable, "-m", "hhm_cli", "track", *args], capture_output=True, text=True
        )
        assert res.returncode == 2 and words in res.stderr, res.stderr
        assert res.stderr.count("\n") == 1, res.stderr
