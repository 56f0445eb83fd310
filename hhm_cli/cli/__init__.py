"""The ``hhm`` command line: a thin typer layer over the library, one module per command
group (:mod:`hhm_cli.cli.common` holds what they share).

Every command parses its options, calls the library and prints the result. Any
:class:`~hhm_cli.errors.HhmError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import importlib
import sys

from hhm_cli.cli.common import StageProgress, app  # noqa: F401 (the app; its progress lines)

COMMAND_GROUPS = ("hands", "build", "mapping", "motion", "serve", "view")
"""The command modules: each registers its commands on the app when imported, in this
order (the order of ``hhm --help``)."""
for _group in COMMAND_GROUPS:
    importlib.import_module(f"hhm_cli.cli.{_group}")


def main() -> None:
    """Console-script entry point.

    ``SIGTERM`` and ``SIGHUP`` unwind like Ctrl-C (temporary files removed); a reader that
    goes away (``hhm map f.csv | head``) ends the command quietly, as for any Unix filter.
    """
    from hhm_cli.atomic import exit_on_signals

    exit_on_signals()
    try:
        app(prog_name="hhm")
    except BrokenPipeError:
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        sys.exit(141)
