"""Allow ``python -m hhm_cli``."""

from hhm_cli.cli import main

main()
