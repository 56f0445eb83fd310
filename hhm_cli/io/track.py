"""Keypoints from a video or a camera: MediaPipe Hands, as a keypoint CSV (``hhm track``).

Why MediaPipe Hands (the optional extra ``hhm[track]``, ``mediapipe==0.10.14``): its hand
models ship inside the wheel, so nothing is fetched at run time; it runs on a CPU at camera
rate; and its *world* landmarks are metric 3-D points (metres, about the hand's centre), which
the fit needs (:mod:`hhm_cli.fitting.fit` takes any rigid placement of the hand).

Handedness: MediaPipe labels a hand as if the image were mirrored (a selfie view). A frame
from a video file or a camera as it comes is not, so its label is the other side: a right
hand is labelled "Left". The rule here: the side is the opposite of MediaPipe's label, unless
``mirrored`` says the frames are already flipped. Of several hands in a frame, the one of the
side asked for is kept; a frame without it is lost (counted, and not written: the time of the
next written row is its own ``time_s``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from hhm_cli.errors import HhmError, InputDataError
from hhm_cli.native import native_stderr

SIDES = ("right", "left")
MIN_DETECTION = 0.5
"""MediaPipe's own default detection and tracking confidences."""


class TrackerMissingError(HhmError):
    """The optional tracker is not installed."""


@dataclass(frozen=True)
class TrackReport:
    """What a tracking run saw."""

    frames: int
    """Frames read from the source."""
    written: int
    """Frames with a hand of the side asked for (one CSV row each)."""
    other_side: int
    """Frames with a hand, but only of the other side."""

    @property
    def lost(self) -> int:
        return self.frames - self.written

    def summary(self) -> str:
        text = f"hhm track: {self.frames} frames, a hand in {self.written}, {self.lost} lost"
        if self.other_side:
            text += f" ({self.other_side} with only a hand of the other side: --hand?)"
        return text


def _mediapipe():
    import os

    os.environ.setdefault("GLOG_minloglevel", "2")  # MediaPipe's own C++ log lines
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    try:
        import mediapipe as mp
    except ImportError:
        raise TrackerMissingError(
            "hhm track needs MediaPipe Hands: pip install 'hhm[track]' (mediapipe 0.10.14)"
        ) from None
    return mp


def side_of(label: str, mirrored: bool) -> str:
    """The side of a hand MediaPipe labels ``label`` ("Left" or "Right"), in frames that are
    ``mirrored`` (a selfie view) or not (a video or a camera as it comes)."""
    side = label.strip().lower()
    if side not in SIDES:
        raise InputDataError(f"MediaPipe handedness '{label}' is not Left or Right")
    return side if mirrored else SIDES[1 - SIDES.index(side)]


def open_source(source: str | int):
    """An OpenCV capture of a video file (a path) or a camera (its index); one line if it
    cannot be opened."""
    import cv2

    what = f"camera {source}" if isinstance(source, int) else f"{source}"
    if isinstance(source, str) and not Path(source).is_file():
        raise InputDataError(f"{what}: file not found")
    native: list[str] = []
    with native_stderr(native):  # the decoder's own complaint goes into the one line
        capture = cv2.VideoCapture(source)
    if not capture.isOpened():
        reason = next((line.split("] ", 1)[-1] for line in native if line.strip()), "")
        raise InputDataError(
            f"{what}: cannot be opened as a video" + (f" ({reason})" if reason else "")
        )
    return capture


def track(
    source: str | int,
    sink: TextIO,
    hand: str = "right",
    mirrored: bool = False,
    max_frames: int | None = None,
    progress: Callable[[int, int | None], None] | None = None,
) -> TrackReport:
    """Write a keypoint CSV (MediaPipe layout, metres, a ``time_s`` column) of the ``hand``
    seen in a video file or a camera, one row per frame with that hand, flushed as it goes
    (so ``hhm track … | hhm map - --input keypoints`` maps live)."""
    if hand not in SIDES:
        raise InputDataError(f"unknown hand side '{hand}' (valid: {', '.join(SIDES)})")
    mp = _mediapipe()
    import cv2

    from hhm_cli.fitting.layouts import LAYOUTS

    capture = open_source(source)
    total = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if isinstance(source, str) else 0
    fps = capture.get(cv2.CAP_PROP_FPS)
    period = 1.0 / fps if fps and math.isfinite(fps) and fps > 0 else 1.0 / 30.0
    sink.write(",".join(["time_s", *LAYOUTS["mediapipe"].columns()]) + "\n")
    sink.flush()
    frames = written = other = 0
    native: list[str] = []
    # MediaPipe's runtime writes its start-up lines (its delegate, its logging) to fd 2 from
    # its own threads, and protobuf warns on every frame: both are kept off the terminal.
    with native_stderr(native), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        hands = mp.solutions.hands.Hands(
            static_image_mode=False,
            max_num_hands=2,
            model_complexity=1,
            min_detection_confidence=MIN_DETECTION,
            min_tracking_confidence=MIN_DETECTION,
        )
        try:
            while max_frames is None or frames < max_frames:
                ok, image = capture.read()
                if not ok:
                    break
                result = hands.process(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
                frames += 1
                chosen, seen = _hand_of_side(result, hand, mirrored)
                if chosen is None:
                    other += seen
                else:
                    cells = [f"{(frames - 1) * period:.6f}"]
                    for p in chosen.landmark:
                        cells += [f"{p.x:.6g}", f"{p.y:.6g}", f"{p.z:.6g}"]
                    sink.write(",".join(cells) + "\n")
                    sink.flush()
                    written += 1
                if progress is not None:
                    progress(frames, total or None)
        finally:
            hands.close()
            capture.release()
    return TrackReport(frames, written, other)


def _hand_of_side(result, hand: str, mirrored: bool):
    """The world landmarks of the first hand of side ``hand`` in a MediaPipe result, and
    whether any hand was seen."""
    found = result.multi_hand_world_landmarks or []
    labels = result.multi_handedness or []
    for landmarks, label in zip(found, labels):
        if side_of(label.classification[0].label, mirrored) == hand:
            return landmarks, bool(found)
    return None, bool(found)
