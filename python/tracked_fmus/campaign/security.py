"""The campaign client's side of a cluster's security: TLS certificates for
a `tls://` scheduler, and one clear refusal (`ClusterError`) instead of a
traceback when the client cannot use the cluster.

A dask scheduler on plain TCP runs whatever a client that reaches its port
sends, on every worker: a `tcp://` cluster is for a trusted network or the
loopback interface only. A `tls://` scheduler started with a certificate
authority (`dask scheduler --tls-ca-file CA --tls-cert CERT --tls-key KEY`)
talks only to clients and workers whose certificates that authority signed,
and they check its certificate in turn (mutual TLS; docs/campaigns.md shows
how to make the authority and the certificates with openssl).

The client's certificates come from `client_security` (the command line's
`--tls-ca-file`, `--tls-cert`, `--tls-key`), else from dask's configuration
(`distributed.comm.tls.ca-file`, `distributed.comm.tls.client.cert`,
`distributed.comm.tls.client.key`).
"""

from __future__ import annotations

import ipaddress
import json
import os
import pathlib
import ssl

from .spec import SpecError

#: The Security fields the client uses: (its command-line option, its key in dask's configuration).
FIELDS = {
    "tls_ca_file": ("--tls-ca-file", "distributed.comm.tls.ca-file"),
    "tls_client_cert": ("--tls-cert", "distributed.comm.tls.client.cert"),
    "tls_client_key": ("--tls-key", "distributed.comm.tls.client.key"),
}

NEEDS = ("the client needs the cluster's CA certificate, its own certificate and its key: --tls-ca-file, --tls-cert "
         "and --tls-key (or distributed.comm.tls.ca-file, distributed.comm.tls.client.cert and "
         "distributed.comm.tls.client.key in dask's configuration)")


class ClusterError(SpecError):
    """A cluster the campaign cannot use, found before any run starts: a
    scheduler that does not answer, a TLS certificate that is missing or
    refused (by either side), workers that lack this package's version or
    that never join. The message starts with the scheduler's address."""


def scheme(address: str) -> str:
    return address.split("://", 1)[0] if "://" in address else "tcp"


def scheduler_address(scheduler: str) -> str:
    """The address of `scheduler`: an address as given, or the one in a
    scheduler file (`dask scheduler --scheduler-file FILE`)."""
    if not os.path.isfile(scheduler):
        return scheduler
    try:
        with open(scheduler) as f:
            return json.load(f)["address"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ClusterError(f"{scheduler}: not a dask scheduler file ({type(e).__name__}: {e})") from None


def is_loopback(address: str) -> bool:
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def client_security(scheduler: str, tls_ca_file: str | None = None, tls_cert: str | None = None,
                    tls_key: str | None = None):
    """The `distributed.security.Security` of the campaign's client for the
    scheduler at `scheduler` (an address or a scheduler file), checked
    (`check_security`): for a `tls://` scheduler, encryption required and
    the certificate files given here, each one that is not given taken from
    dask's configuration; None (dask's defaults) for a plain `tcp://` one.
    Raises `ClusterError` for certificates given for a plain scheduler, and
    for missing or unusable ones."""
    address = scheduler_address(scheduler)
    given = {field: value for field, value in zip(FIELDS, (tls_ca_file, tls_cert, tls_key)) if value is not None}
    if scheme(address) != "tls":
        if given:
            options = ", ".join(FIELDS[f][0] for f in given)
            raise ClusterError(f"{address}: {options} are for a tls:// scheduler, and this address is not one "
                               f"(a TLS scheduler's address starts with tls://)")
        return None
    from distributed.security import Security

    security = Security(require_encryption=True, **{f: os.fspath(v) for f, v in given.items()})
    check_security(address, security)
    return security


def check_security(address: str, security) -> None:
    """Refuses (`ClusterError`), before any connection, a security object
    the client cannot use with `address`: a `tls://` address without a CA
    certificate or a client certificate, a certificate file that is missing
    or does not load (a key that is not the certificate's, a key encrypted
    with a passphrase), or encryption required towards a plain address."""
    if scheme(address) != "tls":
        if security is not None and security.require_encryption:
            raise ClusterError(f"{address}: the client requires encryption (TLS certificates are given) and this "
                               "address is plain TCP: give the scheduler's tls:// address")
        return
    if security is None:
        raise ClusterError(f"{address} is a TLS scheduler: {NEEDS}; none is given")
    for field, (option, key) in FIELDS.items():
        value = getattr(security, field)
        if value and "\n" not in value and not os.path.isfile(value):  # ("\n": the PEM text itself)
            raise ClusterError(f"{address}: {option} {value}: no such file ({key} in dask's configuration "
                               "if not given on the command line)")
    missing = [FIELDS[f][0] for f in ("tls_ca_file", "tls_client_cert") if not getattr(security, f)]
    if missing:
        given = any(getattr(security, f) for f in FIELDS)
        raise ClusterError(f"{address} is a TLS scheduler: {NEEDS}; "
                           + (f"missing: {', '.join(missing)}" if given else "none is given"))
    key = security.tls_client_key or security.tls_client_cert
    try:
        text = key if "\n" in key else pathlib.Path(key).read_text(errors="replace")
    except OSError as e:
        raise ClusterError(f"{address}: {key}: {e.strerror}") from None
    if "ENCRYPTED" in text:
        label = "the client's key" if "\n" in key else f"the key {key}"
        raise ClusterError(f"{address}: {label} is encrypted with a passphrase, which dask cannot ask for: "
                           "use a key without one (openssl -nodes), readable only by its owner")
    try:
        security.get_connection_args("client")
    except (ssl.SSLError, OSError, ValueError) as e:
        hint = ": --tls-key is not the key of --tls-cert" if "KEY_VALUES_MISMATCH" in str(e) else ""
        raise ClusterError(f"{address}: the client's certificates do not load ({_reason(e)}){hint}") from None


def _chain(error: BaseException):
    seen = []
    while error is not None and not any(error is s for s in seen):
        seen.append(error)
        error = error.__cause__ or error.__context__
    return seen


def _reason(error: BaseException) -> str:
    text = str(error) or type(error).__name__
    return " ".join(text.split())


def refusal(address: str, error: BaseException, security, timeout: float) -> ClusterError:
    """The one-line `ClusterError` for a client that could not connect to
    `address` (`error`, raised by `distributed.Client`)."""
    from distributed.comm.core import CommClosedError

    chain = _chain(error)
    verify = next((e for e in chain if isinstance(e, ssl.SSLCertVerificationError)), None)
    if verify is not None:
        ca = security.tls_ca_file if security is not None and "\n" not in (security.tls_ca_file or "") else "given"
        return ClusterError(f"{address}: the scheduler's certificate is not signed by the CA of --tls-ca-file ({ca}): "
                            f"{verify.verify_message or _reason(verify)}")
    plain = next((e for e in chain if isinstance(e, ssl.SSLError) and "WRONG_VERSION_NUMBER" in str(e)), None)
    if plain is not None:
        return ClusterError(f"{address}: the scheduler does not speak TLS ({_reason(plain)}): a plain tcp:// "
                            "scheduler, which anyone who reaches it can use to run code on its workers")
    timed_out = isinstance(error, OSError) and str(error).startswith("Timed out trying to connect")
    closed = next((e for e in chain if isinstance(e, CommClosedError)), None)
    if closed is not None and not timed_out:
        last = _reason(chain[-1])
        if scheme(address) == "tls":
            return ClusterError(f"{address}: the scheduler closed the connection during the TLS handshake: it does "
                                f"not accept the client's certificate (is --tls-cert signed by the scheduler's CA?) "
                                f"({last})")
        return ClusterError(f"{address}: the scheduler closed the connection ({last}), as a TLS scheduler does to a "
                            f"plain tcp:// client: connect to tls://{address.split('://', 1)[-1]} with the "
                            "cluster's certificates (--tls-ca-file, --tls-cert, --tls-key)")
    if timed_out:
        causes = [e for e in chain[1:] if str(e) and type(e).__name__ not in ("TimeoutError", "CancelledError")]
        return ClusterError(f"{address}: no dask scheduler answered within {timeout:g} s"
                            + (f" ({_reason(causes[-1])})" if causes else ""))
    return ClusterError(f"{address}: cannot connect ({type(error).__name__}: {_reason(error)})")
