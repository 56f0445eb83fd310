"""The pictures' colours, shared by the static figures and the live viewer (one palette, so a
pair has the same colour in a PNG and in the browser)."""

from __future__ import annotations

PAIR_COLOURS = {"index": "#ff7f0e", "middle": "#9467bd", "ring": "#8c564b", "little": "#e377c2"}
"""Pair colours: orange, purple, brown, pink (none of the axes' red, green, blue)."""
OTHER_PAIR = "#7f7f7f"
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")
"""x, y, z."""


def rgb(hex_colour: str) -> tuple[int, int, int]:
    """``'#rrggbb'`` -> (r, g, b) in 0..255."""
    h = hex_colour.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def pair_colour(finger: str) -> str:
    return PAIR_COLOURS.get(finger, OTHER_PAIR)
