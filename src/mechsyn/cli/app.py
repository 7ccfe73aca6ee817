"""The `mechsyn` command: registers the commands; each lives in its own module."""

from __future__ import annotations

from typing import Optional

import typer
from typer.core import TyperArgument

from mechsyn.cli import balance, branches, common, dof, dynamics, equilibria, export, init, schema, sweep, switch
from mechsyn.cli import synthesize, tolerance, validate


# Typer 0.29 writes an argument as "{SPEC}..." with its Python type ("<list[str]>") in the help;
# our arguments carry metavars that say more, so show those alone.
def _argument_usage(self) -> str:
    name = self.display_name_raw
    return name if self.metavar is not None or self.nargs == 1 else f"{name}..."


# a patch of typer's help rendering, on purpose: mypy flags assigning to a method
TyperArgument._usage_display_name = _argument_usage  # type: ignore[method-assign]
TyperArgument.display_type_rich = lambda self, ctx: None  # type: ignore[method-assign]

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
    angles: str = typer.Option("rad", "--angles", metavar="rad|deg", help="Angles in tables and in poses given on "
                               "the command line (--from/--to/--pose/--stable X,Y,PHI): rad or deg. JSON, "
                               "result.json, reports and the Python API are always in radians."),
) -> None:  # fmt: skip
    """Design and synthesis of planar parallel mechanisms. SI units throughout; angles in radians.

    Exit codes: 0 success, 1 a requested --check failed, 2 bad input or usage."""
    import warnings

    # numerical RuntimeWarnings (overflow in an intermediate...) are not messages for the user: every
    # result is checked for finiteness instead (mechsyn.report.jsonify.plain)
    warnings.simplefilter("ignore", RuntimeWarning)
    common.RUNNING.reset()
    common.RUNNING.command = ctx.invoked_subcommand
    common.RUNNING.quiet = quiet
    from mechsyn.report.numbers import set_angle_unit

    if angles not in ("rad", "deg"):
        raise common.fail(f"--angles {angles}: rad or deg")
    set_angle_unit(angles)
    ctx.call_on_close(common.flush_json)
    if ctx.invoked_subcommand is None:  # bare `mechsyn`: the help, exit 0
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


app.command("init")(init.init)
app.command("validate")(common.with_format(validate.validate))
app.command("schema")(common.with_format(schema.schema))
app.command("dof")(common.with_format(dof.dof))
app.command("equilibria")(common.with_format(equilibria.equilibria))
app.command("balance")(common.with_format(balance.balance))
app.command("simulate")(common.with_format(dynamics.simulate))
app.command("control")(common.with_format(dynamics.control))
app.command("branches")(common.with_format(branches.branches))
app.command("switch")(common.with_format(switch.switch))
app.command("synthesize")(common.with_format(synthesize.synthesize))
app.command("export")(common.with_format(export.export))
app.command("check-mujoco")(common.with_format(export.check_mujoco))
app.command("sweep")(common.with_format(sweep.sweep))
app.command("sweep-report")(common.with_format(sweep.sweep_report))
app.command("tolerance")(common.with_format(tolerance.tolerance))


def main() -> None:
    app()
