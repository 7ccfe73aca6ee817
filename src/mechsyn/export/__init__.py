"""Exports of mechsyn designs to other tools (MuJoCo MJCF)."""
