"""The `mechsyn` command: registers the commands; each lives in its own module."""

from __future__ import annotations

from typing import Optional

import typer
from typer.core import TyperArgument

from mechsyn.cli import balance, branches, common, dof, dynamics, equilibria, export, schema, sweep, switch, synthesize, validate


# Typer 0.29 writes an argument as "{SPEC}..." with its Python type ("<list[str]>") in the help;
# our arguments carry metavars that say more, so show those alone.
def _argument_usage(self) -> str:
    name = self.display_name_raw
    return name if self.metavar is not None or self.nargs == 1 else f"{name}..."


TyperArgument._usage_display_name = _argument_usage
TyperArgument.display_type_rich = lambda self, ctx: None

app = typer.Typer(
    name="mechsyn",
    help="Design and synthesis of planar parallel mechanisms. SI units throughout; angles in radians.\n\n"
    "Exit codes: 0 success, 1 a requested --check failed, 2 bad input or usage.",
    invoke_without_command=True,
    pretty_exceptions_enable=False,
    add_completion=True,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from mechsyn import __version__

        typer.echo(f"mechsyn {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    ctx: typer.Context,
    version: Optional[bool] = typer.Option(None, "--version", "-V", callback=_version, is_eager=True,
                                           help="Print mechsyn's version and exit."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress: neither the bar on a terminal nor the "
                               "progress lines a log gets every few seconds (messages and warnings stay)."),
) -> None:
    """Design and synthesis of planar parallel mechanisms. SI units throughout; angles in radians.

    Exit codes: 0 success, 1 a requested --check failed, 2 bad input or usage."""
    import warnings

    # numerical RuntimeWarnings (overflow in an intermediate...) are not messages for the user: every
    # result is checked for finiteness instead (mechsyn.report.jsonify.plain)
    warnings.simplefilter("ignore", RuntimeWarning)
    common.RUNNING.reset()
    common.RUNNING.command = ctx.invoked_subcommand
    common.RUNNING.quiet = quiet
    ctx.call_on_close(common.flush_json)
    if ctx.invoked_subcommand is None:  # bare `mechsyn`: the help, exit 0
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


app.command("validate")(validate.validate)
app.command("schema")(schema.schema)
app.command("dof")(dof.dof)
app.command("equilibria")(equilibria.equilibria)
app.command("balance")(balance.balance)
app.command("simulate")(dynamics.simulate)
app.command("control")(dynamics.control)
app.command("branches")(branches.branches)
app.command("switch")(switch.switch)
app.command("synthesize")(synthesize.synthesize)
app.command("export")(export.export)
app.command("check-mujoco")(export.check_mujoco)
app.command("sweep")(sweep.sweep)
app.command("sweep-report")(sweep.sweep_report)


def main() -> None:
    app()
