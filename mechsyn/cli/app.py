"""The `mechsyn` command: registers the commands; each lives in its own module."""

from __future__ import annotations

import typer

from mechsyn.cli import balance, dof, dynamics, equilibria, schema, validate

app = typer.Typer(
    name="mechsyn",
    help="Design and synthesis of planar parallel mechanisms. SI units throughout; angles in radians.\n\n"
    "Exit codes: 0 success, 1 a requested --check failed, 2 bad input or usage.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,
)
app.command("validate")(validate.validate)
app.command("schema")(schema.schema)
app.command("dof")(dof.dof)
app.command("equilibria")(equilibria.equilibria)
app.command("balance")(balance.balance)
app.command("simulate")(dynamics.simulate)
app.command("control")(dynamics.control)


def main() -> None:
    app()
