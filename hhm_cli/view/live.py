"""The viewer's live source: a running ``hhm serve``'s master and slave streams over Zenoh.

The slave drawn is the one the service published (what the robot was sent), not a second
mapping. The transition weights k are not on the wire, so they come from this process's own
mapper run on the same master frames (same artifact, as a stream: the same k the service
computed, since k depends on the master frame alone). A message that cannot be decoded is
counted and skipped; the viewer keeps drawing.

A frame is drawn once, when both its master and the service's slave for it (the same
sequence number) have arrived, in either order: drawing on each of the two messages drew a
frame twice, the first time with the previous frame's slave.
"""

from __future__ import annotations

import threading

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.io.codecs import DecodeError, arrange, decode, encoding_of
from hhm_cli.io.session import ServiceKeys
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.view.viewer import Shown

WAITING_FRAMES = 64
"""Frames kept per stream while their counterpart is due (a fraction of a second at 100 Hz)."""


class LiveSource:
    """Keeps the latest master and slave frames of one service."""

    def __init__(self, session, keys: ServiceKeys, info: dict, mapper: HybridMapper) -> None:
        self.mapper = mapper
        self.master_names = tuple(info["master_joint_names"])
        if self.master_names != mapper.master_joint_names:
            raise InputDataError(
                f"the service on {keys.info} maps master joints {', '.join(self.master_names)}; "
                f"the viewer's pair has {', '.join(mapper.master_joint_names)} (use its artifact)"
            )
        self.slave_names = tuple(info["slave_joint_names"])
        actuated = tuple(info.get("slave_actuated_joint_names", self.slave_names))
        self._pick = [self.slave_names.index(n) for n in mapper.slave_joint_names if n in actuated]
        self._covers = len(self._pick) == len(mapper.slave_joint_names)
        """Whether the service's slave carries every joint the viewer draws; if not, the
        viewer draws its own mapping of each master frame."""
        self._lock = threading.Lock()
        self._master: np.ndarray | None = None
        self._slave: np.ndarray | None = None
        self._fresh = False
        self._waiting: dict[str, dict[int, np.ndarray]] = {"master": {}, "slave": {}}
        """Frames whose counterpart has not arrived yet, by sequence number."""
        self.received = {"master": 0, "slave": 0, "undecodable": 0}
        self._subs = [
            session.declare_subscriber(keys.master, self._on_master),
            session.declare_subscriber(keys.slave, self._on_slave),
        ]

    def _decode(self, sample, names: tuple[str, ...]) -> tuple[int, np.ndarray] | None:
        try:
            form = encoding_of(str(sample.encoding))
            message = decode(bytes(sample.payload.to_bytes()), form)
            return message.seq, arrange(message, names)
        except (DecodeError, InputDataError):
            with self._lock:
                self.received["undecodable"] += 1
            return None

    def _arrived(self, stream: str, seq: int, q: np.ndarray) -> None:
        """Count ``q`` and pair it with the other stream's frame of the same ``seq``."""
        other = "slave" if stream == "master" else "master"
        with self._lock:
            self.received[stream] += 1
            match = self._waiting[other].pop(seq, None)
            if match is None:
                waiting = self._waiting[stream]
                waiting[seq] = q
                if len(waiting) > WAITING_FRAMES:  # its counterpart never came
                    waiting.pop(next(iter(waiting)))
                return
            self._master, self._slave = (q, match) if stream == "master" else (match, q)
            self._fresh = True

    def _on_master(self, sample) -> None:
        got = self._decode(sample, self.master_names)
        if got is None:
            return
        if self._covers:
            self._arrived("master", *got)
            return
        with self._lock:
            self.received["master"] += 1
            self._master, self._slave, self._fresh = got[1], None, True

    def _on_slave(self, sample) -> None:
        got = self._decode(sample, self.slave_names)
        if got is not None and self._covers:
            self._arrived("slave", got[0], got[1][self._pick])

    def latest(self) -> Shown | None:
        """The newest frames, if anything arrived since the last call."""
        with self._lock:
            if not self._fresh or self._master is None:
                return None
            q_master, q_slave, self._fresh = self._master.copy(), self._slave, False
        result = self.mapper.map(q_master)
        k = np.array([result.k[p] for p in self.mapper.pair_fingers])
        return Shown(q_master, result.q_slave if q_slave is None else q_slave.copy(), k, "live")

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
