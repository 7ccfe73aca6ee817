"""Run code from another mechsyn checkout (a baseline) in a child process, for the benchmarks' comparisons."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def checkout_command(tree: Path, code: str) -> tuple[list[str], dict[str, str]]:
    """(argv, environment) of a Python child that runs `code` with the package of checkout `tree` first on its
    path. An editable install's import hook would find this checkout's package first: the child drops it."""
    pkg = tree / "src" if (tree / "src" / "mechsyn").is_dir() else tree
    boot = (
        "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
        "if not type(f).__module__.startswith('_editable')]; " + code
    )
    return [sys.executable, "-c", boot], {**os.environ, "PYTHONPATH": str(pkg)}
