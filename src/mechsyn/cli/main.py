"""The `mechsyn` program's entry point: runs the Typer application."""

from __future__ import annotations


def main() -> None:
    from mechsyn.cli.app import main as run

    run()
