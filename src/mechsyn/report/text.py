"""User text shown on a terminal: control characters (ANSI escapes, bells, C1 codes) removed.

Kept free of rich so the CLI can use it without importing rich; JSON always keeps the text exact."""

from __future__ import annotations

from typing import Any

_CONTROL = {c: None for c in range(32) if c != 9} | {127: None} | {c: None for c in range(0x80, 0xA0)}
_CONTROL_KEEP_NEWLINES = {c: v for c, v in _CONTROL.items() if c != 10}


def clean(text: Any, newlines: bool = False) -> str:
    """`text` as a string without control characters (tabs kept; newlines too when `newlines`)."""
    return str(text).translate(_CONTROL_KEEP_NEWLINES if newlines else _CONTROL)
