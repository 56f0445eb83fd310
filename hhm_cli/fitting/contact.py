"""Contact is kept: where a person's thumb and finger tips are close, the fitted master's are
as close, whatever the two hands' proportions.

Why: a real person's hand is not the master model. Its segments are 20-40 % longer or
shorter, its thumb sits elsewhere on the palm, and a tracker adds its own offsets. A fit of
the model's bone directions to the person's (:mod:`hhm_cli.fitting.fit`, the default) keeps
the hand's shape, but not its fingertip distances: on the shared recordings the fitted
master's tips ended 10-40 mm apart where the person's touched, and the mapping, which
transfers the master's contacts to the slave (eqs. 22-23 inside the band), had no contact to
transfer. The paper's promise is about the contact; so it is the thumb-finger tip *vector*
that is copied near a contact, from the person, in metres.

The rule, per thumb-finger pair, after the fingers' fits: with ``d`` the person's tip
distance, the weight ``w(d)`` is 1 up to :attr:`ContactRule.full_m`, 0 from
:attr:`ContactRule.free_m` on, and a smoothstep between (continuous, with a continuous slope,
so an approach moves the joints smoothly). The master's tip vector is asked to be
``fitted + w (observed - fitted)``, and the close fingers and the thumb are refitted with
their tips first (:meth:`hhm_cli.fitting.fit.KeypointFitter._meet`): the mapping starts from
the master's tips (eqs. (22)-(23)). Far from a contact nothing changes: the hand's shape is
the person's. Only the output moves; the next frame starts from the plain fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhm_cli.build.hull import RadialTransition
from hhm_cli.errors import InputDataError


@dataclass(frozen=True)
class ContactRule:
    """Where the person's tip vector replaces the fitted one (metres, the person's scale)."""

    full_m: float = 0.03
    """At most this far apart, the master's tip vector is the person's."""
    free_m: float = 0.06
    """At least this far apart, the master's tips are as fitted."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.full_m) and np.isfinite(self.free_m)):
            raise InputDataError("contact distances must be finite numbers (metres)")
        if not 0.0 <= self.full_m < self.free_m:
            raise InputDataError(
                f"contact: full_m {self.full_m} must be at least 0 and below free_m "
                f"{self.free_m} (metres)"
            )

    def weight(self, distance_m: float) -> float:
        """1 up to ``full_m``, 0 from ``free_m`` on, a smoothstep between."""
        if distance_m <= self.full_m:
            return 1.0
        if distance_m >= self.free_m:
            return 0.0
        t = (self.free_m - distance_m) / (self.free_m - self.full_m)
        return t * t * (3.0 - 2.0 * t)


INSIDE = 0.98
"""Where a contact outside its region is moved: onto the ray from the region's centroid,
this fraction of the way to the boundary (for a region 60 mm across, about 1 mm inside)."""


@dataclass(frozen=True)
class ContactRegion:
    """The region where the master's thumb and one finger tip can touch: the pair's master
    hull H of eq. (7) (the build's contact set), read through its gauge about the centroid g
    (the radial transition's, :class:`~hhm_cli.build.hull.RadialTransition`: at most 1 inside
    H).

    Why the fit needs it: a person touches thumb and finger where the master model cannot
    (its proportions and its thumb are a model's). Fitted there, the master's tips come
    close but lie outside H, where k = 0 and the slave follows the joint map however close
    they are: on the shared recordings most of the approaches that failed were of this kind
    (docs/keypoints.md). Near a contact the fit therefore moves the contact into H (the
    person's tip vector kept): the master touches where it can, and the mapping transfers
    the touch."""

    gauge: RadialTransition
    """H's gauge about its centroid."""

    def shift_into(self, point_m: np.ndarray) -> np.ndarray:
        """(3,) the move that brings ``point_m`` to :data:`INSIDE` of the way from the
        centroid to the boundary along its ray, or zeros when it is that far inside."""
        sigma = float(self.gauge.gauge(point_m)[0])
        if sigma <= INSIDE:
            return np.zeros(3)
        return (point_m - self.gauge.centroid_m) * (INSIDE / sigma - 1.0)
