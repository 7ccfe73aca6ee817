"""The named choices of the spec, the command line and the reports, each written once (the objectives, which carry
their costs' labels and units, live in `mechsyn.balance.objectives` and `mechsyn.synthesis.objectives`)."""

from __future__ import annotations

import enum

# what is printed: a table for people, one JSON document, CSV of the table, or a spec as YAML
Format = enum.StrEnum("Format", ["table", "json"])
TableFormat = enum.StrEnum("TableFormat", ["table", "json", "csv"])  # a result people also open in a spreadsheet
SynthesisFormat = enum.StrEnum("SynthesisFormat", ["table", "json", "yaml"])
ExportFormat = enum.StrEnum("ExportFormat", ["mjcf"])

# methods and designs
EquilibriaMethod = enum.StrEnum("EquilibriaMethod", ["newton", "sqp"])
BalanceMethod = enum.StrEnum("BalanceMethod", ["counterrotation", "trajectory"])
Design = enum.StrEnum("Design", ["original", "counterrotation", "trajectory"])  # a 3rrr as built: plain or balanced
Base = enum.StrEnum("Base", ["fixed", "free"])  # a 3rrr's base in MuJoCo: the world, or a free-floating body
Vary = enum.StrEnum("Vary", ["springs", "anchors", "all"])  # what `mechsyn synthesize` may change
SweepAnalysis = enum.StrEnum(
    "SweepAnalysis", ["equilibria", "counterrotation", "trajectory", "dof"]
)  # a sweep design's
Distribution = enum.StrEnum("Distribution", ["normal", "uniform"])  # of a tolerance analysis's scatter
Figures = enum.StrEnum("Figures", ["overview", "all"])  # what `equilibria --out` draws
Mechanism = enum.StrEnum("Mechanism", {"spring_3rpr": "spring-3rpr", "three_rrr": "3rrr", "linkage": "linkage"})
