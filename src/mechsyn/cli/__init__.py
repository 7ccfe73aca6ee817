"""Typer command-line interface: a thin layer over the library (no maths here)."""
