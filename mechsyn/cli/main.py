"""The `mechsyn` program's entry point: forks the figure renderer first when the command will draw figures
(`mechsyn.report.renderer`: matplotlib is then imported on the second core while the command starts and
computes), then runs the Typer application."""

from __future__ import annotations

import sys


def main() -> None:
    from mechsyn.report import renderer

    renderer.start(sys.argv[1:])
    from mechsyn.cli.app import main as run

    run()
