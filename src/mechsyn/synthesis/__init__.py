"""Synthesis: designs that meet goals (stable states where the designer wants them)."""
