"""Design-space sweeps: many variants of one spec, analysed on Dask (`engine` is the only module that
imports Dask; `parts` the only one that imports pyarrow)."""
