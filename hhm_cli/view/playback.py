"""The viewer's clocks: which recorded row is due (play, pause, scrub, speed), and whether the
display keeps up (frames shown against frames due).

Both take the time as an argument, so they are tested without sleeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class Playback:
    """A position in a recording of ``frames`` rows recorded at ``rate_hz``, moving at
    ``speed`` times real time while playing, wrapping around when ``loop``."""

    def __init__(self, frames: int, rate_hz: float, loop: bool = True) -> None:
        if frames < 1:
            raise ValueError("a recording has at least one frame")
        self.frames = frames
        self.rate_hz = rate_hz
        self.loop = loop
        self.speed = 1.0
        self.playing = False
        self._origin_row = 0.0
        self._origin_s = 0.0

    def _row(self, now_s: float) -> float:
        if not self.playing:
            return self._origin_row
        return self._origin_row + (now_s - self._origin_s) * self.rate_hz * self.speed

    def row(self, now_s: float) -> int:
        """The row due at ``now_s``; at the end it wraps (``loop``) or stays on the last."""
        r = int(self._row(now_s) + 1e-9)
        if self.loop:
            return r % self.frames
        return min(max(r, 0), self.frames - 1)

    def finished(self, now_s: float) -> bool:
        """Past the last row without looping."""
        return not self.loop and self._row(now_s) >= self.frames

    def play(self, now_s: float) -> None:
        if not self.playing:
            self._origin_s = now_s
            self.playing = True

    def pause(self, now_s: float) -> None:
        if self.playing:
            self._origin_row = self._row(now_s)
            self.playing = False

    def seek(self, row: int, now_s: float) -> None:
        self._origin_row = float(min(max(row, 0), self.frames - 1))
        self._origin_s = now_s

    def set_speed(self, speed: float, now_s: float) -> None:
        self._origin_row = self._row(now_s)
        self._origin_s = now_s
        self.speed = float(speed)


@dataclass
class KeepUp:
    """Display ticks at ``fps``: due is every tick since the start, shown every one drawn."""

    fps: float
    start_s: float
    shown: int = 0
    draw_s: list[float] = field(default_factory=list)
    """How long each drawn frame took to compute and send (for benchmarks)."""
    end_s: float | None = None
    """When the loop stopped (None: still running); :meth:`summary` counts up to here."""

    def due(self, now_s: float) -> int:
        return int((now_s - self.start_s) * self.fps + 1e-9) + 1

    def next_tick_s(self, now_s: float) -> float:
        """The start of the next tick after ``now_s`` (missed ticks are skipped, not queued)."""
        return self.start_s + self.due(now_s) / self.fps

    def summary(self, now_s: float) -> str:
        if self.end_s is not None:
            now_s = min(now_s, self.end_s)
        due = max(self.due(now_s) - 1, self.shown)  # the tick in progress is not yet due
        share = 100.0 * self.shown / due if due else 100.0
        return f"{self.shown} frames shown of {due} due at {self.fps:g} fps ({share:.1f} %)"
