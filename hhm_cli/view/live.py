"""The viewer's live source: a running ``hhm serve``'s master and slave streams over Zenoh.

The slave drawn is the one the service published (what the robot was sent), not a second
mapping. The transition weights k are not on the wire, so they come from this process's own
mapper run on the same master frames (same artifact, as a stream: the same k the service
computed, since k depends on the master frame alone). A message that cannot be decoded is
counted and skipped; the viewer keeps drawing.
"""

from __future__ import annotations

import threading

import numpy as np

from hhm_cli.errors import InputDataError
from hhm_cli.io.codecs import DecodeError, arrange, decode, encoding_of
from hhm_cli.io.transport import ServiceKeys
from hhm_cli.mapping.mapper import HybridMapper
from hhm_cli.view.viewer import Shown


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
        self._lock = threading.Lock()
        self._master: np.ndarray | None = None
        self._slave: np.ndarray | None = None
        self._fresh = False
        self.received = {"master": 0, "slave": 0, "undecodable": 0}
        self._subs = [
            session.declare_subscriber(keys.master, self._on_master),
            session.declare_subscriber(keys.slave, self._on_slave),
        ]

    def _decode(self, sample, names: tuple[str, ...]) -> np.ndarray | None:
        try:
            form = encoding_of(str(sample.encoding))
            message = decode(bytes(sample.payload.to_bytes()), form)
            return arrange(message, names)
        except (DecodeError, InputDataError):
            with self._lock:
                self.received["undecodable"] += 1
            return None

    def _on_master(self, sample) -> None:
        q = self._decode(sample, self.master_names)
        if q is not None:
            with self._lock:
                self._master, self._fresh = q, True
                self.received["master"] += 1

    def _on_slave(self, sample) -> None:
        q = self._decode(sample, self.slave_names)
        if q is not None and len(self._pick) == len(self.mapper.slave_joint_names):
            with self._lock:
                self._slave = q[self._pick]
                self._fresh = True
                self.received["slave"] += 1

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
