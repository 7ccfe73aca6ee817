"""`mechsyn init`: a commented starter spec."""

from __future__ import annotations

from pathlib import Path

import typer

from mechsyn.cli.common import fail, say
from mechsyn.vocabulary import Mechanism as Kind


def init(
    kind: Kind = typer.Argument(..., help="The mechanism: spring-3rpr, 3rrr or linkage."),
    path: Path = typer.Argument(..., dir_okay=False, help="The spec file to write (NAME.yaml; its name becomes "
                                "the spec's name)."),
    force: bool = typer.Option(False, "--force", help="Replace the file if it exists."),
) -> None:  # fmt: skip
    """Write a commented starter spec of KIND to PATH (SI units, angles in rad), ready for `mechsyn validate`."""
    import re
    from importlib.resources import files

    from mechsyn.report.output import OutputError, write_files

    if path.exists() and not force:
        raise fail(f"{path}: exists; choose a new name, or add --force to replace it")
    name = re.sub(r"[^\w.-]+", "-", path.stem).strip("-") or "design"
    text = (files("mechsyn.schema") / "templates" / f"{kind.value}.yaml").read_text(encoding="utf-8")
    text = text.replace("name: NAME", f"name: {name}").replace("NAME.yaml", path.name)
    try:
        write_files([(path, text)])
    except OutputError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(f"cannot write {path}: {exc.strerror or exc}") from None
    say("", "", f"wrote {path} (a {kind.value} spec: edit it, then `mechsyn validate {path}`)")
