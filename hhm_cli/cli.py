"""The ``hhm`` command line: a thin typer layer over the library.

Every command parses its options, calls one library function and prints the result. Any
:class:`~hhm_cli.errors.HhmError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, TypeVar

import typer

from hhm_cli import __version__
from hhm_cli.errors import HhmError

app = typer.Typer(
    name="hhm",
    help="Hybrid joint-Cartesian hand mapping (Meattini et al., RA-L 2021).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
hand_app = typer.Typer(help="Inspect hand description files.", no_args_is_help=True)
app.add_typer(hand_app, name="hand")
pair_app = typer.Typer(help="Inspect master-slave pair files.", no_args_is_help=True)
app.add_typer(pair_app, name="pair")

T = TypeVar("T")


def _run(fn: Callable[[], T]) -> T:
    """Call ``fn``; turn a user mistake into one line on stderr and exit 2."""
    try:
        return fn()
    except HhmError as exc:
        typer.echo(f"hhm: error: {exc}", err=True)
        raise typer.Exit(2) from None


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hhm {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Hybrid joint-Cartesian hand mapping."""


@app.command("hands")
def hands_cmd() -> None:
    """List the shipped hand and pair files."""
    from hhm_cli.describe import list_shipped

    for item in list_shipped():
        typer.echo(f"{item.kind:5s}  {item.path}")


@hand_app.command("show")
def hand_show(
    file: Annotated[Path, typer.Argument(help="A hand description file (YAML).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Fingers, joints, limits, tips at home and the derived {G} axes of a hand."""
    from hhm_cli.describe import summarise_hand

    summary = _run(lambda: summarise_hand(file))
    if as_json:
        typer.echo(json.dumps(summary.as_dict(), indent=2))
        return
    typer.echo(f"hand {summary.name}  ({summary.path}, lengths in the file: {summary.length_unit})")
    for f in summary.fingers:
        tip = ", ".join(f"{1000 * v:8.2f}" for v in f.tip_at_home_m)
        typer.echo(f"\n{f.role}  [{f.source}]  tip at home: ({tip}) mm")
        for j in f.joints:
            typer.echo(
                f"  {j.name:14s} [{math.degrees(j.lower_rad):8.2f}, "
                f"{math.degrees(j.upper_rad):8.2f}] deg"
            )
        typer.echo(f"  {{G}} axes in the hand frame ({f.planes_from}):")
        for label, axis in zip("xyz", f.g_axes_in_hand):
            typer.echo(f"    {label}: ({', '.join(f'{v:+.4f}' for v in axis)})")


@pair_app.command("show")
def pair_show(
    file: Annotated[Path, typer.Argument(help="A pair file (YAML).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Both hands, the finger correspondence and the joint map (eq. 24) of a pair."""
    from hhm_cli.describe import summarise_pair

    summary = _run(lambda: summarise_pair(file))
    if as_json:
        typer.echo(json.dumps(summary.as_dict(), indent=2))
        return
    typer.echo(f"pair {summary.name}: master {summary.master} -> slave {summary.slave}")
    for s_role, m_role in summary.finger_map.items():
        typer.echo(f"  slave {s_role:7s} follows master {m_role}")
    typer.echo("joint map (eq. 24): slave = scale * master + offset")
    for e in summary.joint_map:
        src = e.source or "(held)"
        typer.echo(
            f"  {e.slave_joint:14s} = {e.scale:+.3f} * {src:12s} "
            f"{math.degrees(e.offset_rad):+8.2f} deg"
        )
    typer.echo(f"build: {summary.build}")


def main() -> None:
    """Console-script entry point."""
    app(prog_name="hhm")


if __name__ == "__main__":
    main()
    sys.exit(0)
