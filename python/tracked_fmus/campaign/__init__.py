"""Monte Carlo campaigns of the closed loop on dask.distributed.

A campaign runs one scenario of `scenarios` many times: run i with noise
seed `seed + i` and parameters drawn for it from the spec (see `spec`), on
an embedded `LocalCluster` or on an existing dask cluster (`runner`), one
dask task per run (`execute`), keeping every finished run as it finishes so
that an interrupted campaign resumes (`storage`), and reports the
distribution of the metrics (`report`): `runs.parquet`, `summary.md` and
plots in the output folder.

    scripts/campaign.sh campaigns/tramming_terrain.toml [--workers N] [--scheduler ADDRESS] [--out DIR]

or from Python:

    from tracked_fmus.campaign import run_campaign
    result = run_campaign("campaigns/tramming_terrain.toml", out="results/campaigns/x", workers=2)
    result.frame  # runs.parquet as a pandas DataFrame

The package's `__init__` imports nothing heavy: the workers import
`campaign.execute` only.
"""

__all__ = ["SpecError", "MismatchError", "run_campaign", "load", "parse"]


def __getattr__(name):
    if name in ("SpecError", "load", "parse"):
        from . import spec

        return getattr(spec, name)
    if name == "MismatchError":
        from .storage import MismatchError

        return MismatchError
    if name == "run_campaign":
        from .runner import run_campaign

        return run_campaign
    raise AttributeError(name)
