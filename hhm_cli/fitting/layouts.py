"""Keypoint layouts: which named 3-D points a tracker gives, per finger from base to tip.

A keypoint CSV has the columns ``<name>_x, <name>_y, <name>_z`` for every name of one layout
(any column order; metres unless told otherwise); the layout is recognised from the header.

- **MediaPipe Hands** (21 landmarks): ``wrist`` and, per finger, four points (thumb: CMC, MCP,
  IP, tip; the others: MCP, PIP, DIP, tip).
- **OpenXR** ``XR_EXT_hand_tracking`` (26 joints): ``palm``, ``wrist`` and, per finger, the
  metacarpal, proximal, (intermediate,) distal and tip joints; the thumb has no intermediate.
- **WebXR** ``XRHand`` (25 joints, a browser headset's): OpenXR's without the palm, under
  WebXR's own names (``index-finger-phalanx-proximal`` as ``index_finger_phalanx_proximal``).
- **visionOS** ``HandSkeleton`` (Apple Vision Pro, 25 hand joints; the two forearm joints are
  not read): ``wrist``, the thumb's knuckle, intermediate base, intermediate tip and tip,
  and per finger its metacarpal, knuckle, intermediate base, intermediate tip and tip, under
  Apple's names in snake case (``indexFingerIntermediateBase`` as
  ``index_finger_intermediate_base``). Its order is WebXR's, joint for joint.
"""

from __future__ import annotations

from dataclasses import dataclass

from hhm_cli.errors import InputDataError

ROLES = ("thumb", "index", "middle", "ring", "little")


@dataclass(frozen=True)
class Layout:
    """One tracker's keypoints."""

    name: str
    wrist: str
    fingers: dict[str, tuple[str, ...]]
    """Per role, the keypoint names from the base of the finger to its tip."""
    extra: tuple[str, ...] = ()
    """Keypoints the layout has but the fit does not use (OpenXR's palm)."""

    @property
    def names(self) -> tuple[str, ...]:
        out = [self.wrist, *self.extra]
        for role in ROLES:
            out.extend(self.fingers[role])
        return tuple(out)

    def columns(self) -> tuple[str, ...]:
        return tuple(f"{n}_{a}" for n in self.names for a in "xyz")


def _mediapipe() -> Layout:
    fingers = {"thumb": ("thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip")}
    for role, stem in (
        ("index", "index_finger"),
        ("middle", "middle_finger"),
        ("ring", "ring_finger"),
        ("little", "pinky"),
    ):
        fingers[role] = tuple(f"{stem}_{p}" for p in ("mcp", "pip", "dip", "tip"))
    return Layout("mediapipe", "wrist", fingers)


def _openxr() -> Layout:
    fingers = {"thumb": tuple(f"thumb_{p}" for p in ("metacarpal", "proximal", "distal", "tip"))}
    for role in ROLES[1:]:
        parts = ("metacarpal", "proximal", "intermediate", "distal", "tip")
        fingers[role] = tuple(f"{role}_{p}" for p in parts)
    return Layout("openxr", "wrist", fingers, extra=("palm",))


def _webxr() -> Layout:
    """WebXR's ``XRHand`` joints (25: OpenXR's without the palm), its names with ``_`` for
    ``-``: ``thumb_phalanx_proximal``, ``index_finger_phalanx_distal``, ``pinky_finger_tip``."""
    fingers = {
        "thumb": tuple(
            f"thumb_{p}" for p in ("metacarpal", "phalanx_proximal", "phalanx_distal", "tip")
        )
    }
    parts = ("metacarpal", "phalanx_proximal", "phalanx_intermediate", "phalanx_distal", "tip")
    for role, stem in (
        ("index", "index_finger"),
        ("middle", "middle_finger"),
        ("ring", "ring_finger"),
        ("little", "pinky_finger"),
    ):
        fingers[role] = tuple(f"{stem}_{p}" for p in parts)
    return Layout("webxr", "wrist", fingers)


def _visionos() -> Layout:
    """visionOS ``HandSkeleton.JointName`` 0-24 (wrist to little-finger tip)."""
    fingers = {
        "thumb": tuple(
            f"thumb_{p}" for p in ("knuckle", "intermediate_base", "intermediate_tip", "tip")
        )
    }
    parts = ("metacarpal", "knuckle", "intermediate_base", "intermediate_tip", "tip")
    for role, stem in (
        ("index", "index_finger"),
        ("middle", "middle_finger"),
        ("ring", "ring_finger"),
        ("little", "little_finger"),
    ):
        fingers[role] = tuple(f"{stem}_{p}" for p in parts)
    return Layout("visionos", "wrist", fingers)


LAYOUTS: dict[str, Layout] = {
    lay.name: lay for lay in (_mediapipe(), _openxr(), _webxr(), _visionos())
}
LAYOUT_BY_COUNT: dict[int, Layout] = {}
"""The layout a bare count of keypoints names (a binary message, a PoseArray, a ``.npy`` of
positions): 25 is WebXR's, whose order is visionOS's too."""
for _layout in LAYOUTS.values():
    LAYOUT_BY_COUNT.setdefault(len(_layout.names), _layout)
UNITS = {"m": 1.0, "mm": 1e-3}


def detect_layout(header: list[str], source: str) -> Layout:
    """The layout whose columns the header has (extra columns, such as a time stamp, are
    allowed); raise naming the missing columns of the closest layout."""
    have = set(header)
    best, missing = None, None
    for layout in LAYOUTS.values():
        lack = [c for c in layout.columns() if c not in have]
        if not lack:
            return layout
        if missing is None or len(lack) < len(missing):
            best, missing = layout, lack
    assert best is not None and missing is not None
    shown = ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else "")
    raise InputDataError(
        f"{source}: not a keypoint CSV of a known layout (valid: {', '.join(LAYOUTS)}); "
        f"closest is {best.name}, which lacks {len(missing)} columns: {shown}"
    )
