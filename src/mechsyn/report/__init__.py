"""Rendering of plain-data results: JSON, rich tables, Markdown, matplotlib figures, output folders."""
