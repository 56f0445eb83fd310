"""Which hand the keypoints are of: a left hand fitted to a right master is named, not fitted.

Why: a left hand is the mirror image of a right one, and no rotation turns one into the other,
so the palm's rigid fit of a left hand onto a right master does not fail: it lays the left
palm back to front, and every finger is then fitted bending backwards, at its limits, without
a word (the webcam recording mirrored was mapped so).

The test is the hand's chirality: in the palm's own frame (:func:`palm_axes`: z toward the
finger bases, x the palm normal of a right hand), a right hand's fingers bend toward +x. The
score of a frame is the mean, over the fingers but the thumb, of the palm normal's component
of the unit vector from the finger's base to its tip: its median is +0.30 to +0.63 over the
frames of each shared recording of the master's side, the same with the sign changed for the
other side. A single frame is not enough where the fingers are straight or bent back (down to
-0.39 on the glove recording of a right hand), so the rule looks at a stream:

- the mean score of the first :data:`WINDOW` frames below ``-MEAN_SCORE``;
- or any one frame below ``-FRAME_SCORE``, beyond every frame of the right side recorded;

and the message says which side the keypoints look like and how to say so. Both numbers
were chosen on the glove and the Leap pinch-57fps recordings; on the Quest (left), handy.js
(both sides) and webcam recordings every frame of the right side is fitted and the other side
is refused (docs/keypoints.md).
"""

from __future__ import annotations

import numpy as np

from hhm_cli.errors import InputDataError

WINDOW = 10
"""Frames whose mean score decides a stream's side."""
MEAN_SCORE = 0.15
"""Half the median of the Leap pinch-57fps recording (0.30), the lower of the two chosen on."""
FRAME_SCORE = 0.45
"""One frame beyond this is of the other side (the glove's lowest frame of its side: -0.39)."""


def palm_axes(palm: np.ndarray) -> np.ndarray | None:
    """(3, 3) columns x, y, z of a palm's own frame from its points (the wrist, the thumb's
    first keypoint, then the other fingers' bases): z from the wrist toward the mean of the
    other fingers' bases, x the palm normal ((first base - wrist) x (last base - wrist),
    toward the palm of a right hand), y = z x x. None with fewer than two fingers besides the
    thumb."""
    wrist, bases = palm[0], palm[2:]
    if len(bases) < 2:
        return None
    z = bases.mean(axis=0) - wrist
    z /= np.sqrt(z @ z)
    n = _cross(bases[0] - wrist, bases[-1] - wrist)
    x = n - (n @ z) * z
    x /= np.sqrt(x @ x)
    return np.column_stack([x, _cross(z, x), z])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product of two 3-vectors (numpy's general one costs 60 us a call, and this
    runs every frame)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def chirality_score(normal: np.ndarray, bases: np.ndarray, tips: np.ndarray) -> float:
    """The mean over fingers of ``normal . unit(tip - base)`` (module docstring)."""
    d = tips - bases
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return float((d @ normal).mean())


class SideCheck:
    """The stream rule of the module docstring, for keypoints said to be of ``side``."""

    def __init__(self, side: str) -> None:
        self.side = side
        self._scores: list[float] = []

    def reset(self) -> None:
        self._scores = []

    def check(self, score: float, frame: int) -> None:
        """Raise naming the other side where the rule says the keypoints are of it."""
        if score < -FRAME_SCORE:
            self._fail(frame, f"this frame's score {score:+.2f}")
        if len(self._scores) < WINDOW:
            self._scores.append(score)
            if len(self._scores) == WINDOW and np.mean(self._scores) < -MEAN_SCORE:
                self._fail(
                    frame,
                    f"the mean score of the first {WINDOW} frames {np.mean(self._scores):+.2f}",
                )

    def _fail(self, frame: int, why: str) -> None:
        other = "left" if self.side == "right" else "right"
        raise InputDataError(
            f"frame {frame}: these keypoints are of a {other} hand, not a {self.side} one: "
            f"its fingers bend toward the back of the palm ({why}); say --hand {other} "
            "(valid: right, left)"
        )
