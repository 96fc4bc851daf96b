"""Monte Carlo campaigns of the closed loop on dask.distributed.

A campaign runs one scenario of `scenarios` many times: run i with noise
seed `seed + i` and parameters drawn for it from the spec (see `spec`), on
an embedded `LocalCluster` or on an existing dask cluster (`runner`), one
dask task per run (`execute`), keeping every finished run as it finishes so
that an interrupted campaign resumes (`storage`), and reports the
distribution of the metrics (`report`): `runs.parquet`, `summary.md` and
plots in the output folder.

    scripts/campaign.sh campaigns/tramming_terrain.toml [--workers N] [--scheduler ADDRESS] [--out DIR]
    scripts/campaign.sh SPEC --scheduler tls://HOST:8786 --tls-ca-file CA --tls-cert CERT --tls-key KEY

or from Python:

    from tracked_fmus.campaign import run_campaign
    result = run_campaign("campaigns/tramming_terrain.toml", out="results/campaigns/x", workers=2)
    result.frame  # runs.parquet as a pandas DataFrame

    # on a TLS scheduler's workers (`security`: its client's certificates)
    security = client_security("tls://head:8786", "ca.pem", "client.pem", "client.key")
    result = run_campaign(spec, scheduler="tls://head:8786", security=security)

A cluster the client cannot use (no answer, a certificate missing or
refused, workers without this package) raises `ClusterError`, a
`SpecError`, with a one-line message.

The package's `__init__` imports nothing heavy: the workers import
`campaign.execute` only.
"""

__all__ = ["SpecError", "ClusterError", "MismatchError", "run_campaign", "client_security", "load", "parse"]


def __getattr__(name):
    if name in ("SpecError", "load", "parse"):
        from . import spec

        return getattr(spec, name)
    if name in ("ClusterError", "client_security"):
        from . import security

        return getattr(security, name)
    if name == "MismatchError":
        from .storage import MismatchError

        return MismatchError
    if name == "run_campaign":
        from .runner import run_campaign

        return run_campaign
    raise AttributeError(name)
