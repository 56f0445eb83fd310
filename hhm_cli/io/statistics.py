"""What the live service counts and measures: its counters (frames, rejects by kind, drops)
and its rate meter, reported by ``info`` and ``status``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hhm_cli.io.codecs import (
    REJECT_KINDS,
)

RATE_INTERVAL_S = 0.5


@dataclass
class Counters:
    """What the service has seen; reported in status and info."""

    received: int = 0
    mapped: int = 0
    dropped_stale: int = 0
    dropped_off_cpu: int = 0
    """Of ``dropped_stale``, the frames during whose wait the worker thread was on a CPU for
    less than half the time: the OS (or another thread holding the interpreter) kept it from
    running, not the mapping load."""
    sequence_gaps: int = 0
    stream_restarts: int = 0
    """Frames whose seq (or stamp) fell far behind, or came after STALE: a new stream."""
    rejected: dict[str, int] = field(default_factory=lambda: {k: 0 for k in REJECT_KINDS})
    mapping_failed: int = 0
    """Frames that decoded but whose mapping or publishing raised."""
    internal_errors: int = 0
    """Exceptions in the service's own callbacks and threads (bugs), each logged."""

    def as_dict(self) -> dict:
        return {
            "received": self.received,
            "mapped": self.mapped,
            "dropped_stale": self.dropped_stale,
            "dropped_off_cpu": self.dropped_off_cpu,
            "sequence_gaps": self.sequence_gaps,
            "stream_restarts": self.stream_restarts,
            "rejected": dict(self.rejected),
            "mapping_failed": self.mapping_failed,
            "internal_errors": self.internal_errors,
        }


class RateMeter:
    """Input and output rates from the counters, over the interval since the last reading
    at least RATE_INTERVAL_S before (the status thread reads once a second).

    Why not a window of arrival times: counting a 1 kHz second of them in Python held the
    interpreter for 0.3 ms a second, and the worker waits for the interpreter."""

    def __init__(self) -> None:
        self._last: tuple[float, int, int] | None = None
        self._rates = (0, 0)

    def rates(self, now: float, received: int, mapped: int) -> tuple[int, int]:
        if self._last is None:
            self._last = (now, received, mapped)
        elif now - self._last[0] >= RATE_INTERVAL_S:
            t, r, m = self._last
            span = now - t
            self._rates = (round((received - r) / span), round((mapped - m) / span))
            self._last = (now, received, mapped)
        return self._rates
