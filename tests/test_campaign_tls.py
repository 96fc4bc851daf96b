"""A campaign on a TLS cluster: `dask scheduler` and `dask worker` started on
the loopback interface with certificates of a certificate authority made
here with the openssl command, the client given its certificates on the
command line (or as a `Security` in Python, or through dask's
configuration).

They assert that the runs on the TLS cluster are the local cluster's, value
for value, and that a client the cluster cannot trust, or that cannot trust
the cluster, is refused with one line (`campaign: refused: ...`, exit status
2; `ClusterError` in Python), at once and before any run: no certificate, a
missing file, a client certificate of another CA, a CA that did not sign
the scheduler's certificate, a plain tcp:// client at the TLS scheduler."""

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from tracked_fmus.campaign import runner, storage
from tracked_fmus.campaign.__main__ import main as campaign_main
from tracked_fmus.campaign.security import ClusterError, client_security
from tracked_fmus.campaign.spec import SpecError

OPENSSL = shutil.which("openssl")
pytestmark = pytest.mark.skipif(OPENSSL is None, reason="the openssl command is not installed: these tests make "
                                                        "their certificate authority with it")

#: 4 runs of 6 s (~0.25 s each), one drawn parameter (few plots to draw).
SPEC = """
scenario = "C_tramming_circle"
runs = 4
seed = 2000
t_end = 6.0

[plant]
mu_t = { uniform = [0.72, 0.88] }
"""

#: A certificate authority and its certificates: CA:TRUE for the authority;
#: for the scheduler, the workers and the clients, which all both listen and
#: connect, serverAuth and clientAuth.
OPENSSL_CNF = """
[req]
distinguished_name = dn
prompt = no
[dn]
CN = tracked-fmus test
[ca]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign
subjectKeyIdentifier = hash
[leaf]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyEncipherment
extendedKeyUsage = serverAuth, clientAuth
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
"""

EC = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]


def openssl(folder: pathlib.Path, *args: str):
    subprocess.run([OPENSSL, *args], cwd=folder, check=True, capture_output=True, timeout=30)


def authority(folder: pathlib.Path, name: str):
    openssl(folder, "req", "-x509", "-new", *EC, "-days", "2", "-subj", f"/CN={name}", "-config", "openssl.cnf",
            "-extensions", "ca", "-keyout", f"{name}.key", "-out", f"{name}.pem")


def certificate(folder: pathlib.Path, name: str, ca: str):
    openssl(folder, "req", "-new", *EC, "-subj", f"/CN={name}", "-config", "openssl.cnf", "-keyout", f"{name}.key",
            "-out", f"{name}.csr")
    openssl(folder, "x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
            "-CAcreateserial", "-days", "2", "-extfile", "openssl.cnf", "-extensions", "leaf", "-out", f"{name}.pem")


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> pathlib.Path:
    """The cluster's CA (`ca`) with the certificates of its scheduler, its
    workers and a client; another CA (`rogue`) with a client of its own."""
    folder = tmp_path_factory.mktemp("pki")
    (folder / "openssl.cnf").write_text(OPENSSL_CNF)
    authority(folder, "ca")
    for name in ("scheduler", "worker", "client"):
        certificate(folder, name, "ca")
    authority(folder, "rogue")
    certificate(folder, "rogue-client", "rogue")
    return folder


def tls_options(pki: pathlib.Path, role: str, ca: str = "ca") -> list[str]:
    return ["--tls-ca-file", str(pki / f"{ca}.pem"), "--tls-cert", str(pki / f"{role}.pem"),
            "--tls-key", str(pki / f"{role}.key")]


def clean_env() -> dict:
    """This environment without PYTHONPATH and without dask configuration
    of TLS in environment variables."""
    return {k: v for k, v in os.environ.items()
            if k != "PYTHONPATH" and not k.startswith("DASK_DISTRIBUTED__COMM__")}


@pytest.fixture(scope="module")
def tls_cluster(pki, tmp_path_factory):
    """A TLS `dask scheduler` and a `dask worker` of 2 processes, on the
    loopback interface, from a folder without the project's code. Yields
    the scheduler's address once it listens (the worker may still be
    starting: the campaign waits for one)."""
    folder = tmp_path_factory.mktemp("tls-cluster")
    dask = pathlib.Path(sys.executable).parent / "dask"
    scheduler_file = folder / "scheduler.json"
    log = (folder / "scheduler.log").open("w")
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--protocol", "tls", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(scheduler_file),
                               *tls_options(pki, "scheduler")], cwd=folder, env=clean_env(),
                              stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and procs[0].poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
        if not scheduler_file.exists():
            pytest.fail("the TLS scheduler did not start: " + (folder / "scheduler.log").read_text()[-2000:])
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tls://127.0.0.1:")
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard", *tls_options(pki, "worker")], cwd=folder, env=clean_env(),
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        yield address
    finally:
        for p in reversed(procs):  # each in a session of its own: the worker's nanny and processes too
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=20)
        log.close()


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> pathlib.Path:
    path = tmp_path_factory.mktemp("spec") / "tls.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def reference(fmus, spec_file, tls_cluster, tmp_path_factory) -> pathlib.Path:
    """runs.parquet of the campaign on a local cluster of 2 workers (made
    while the TLS cluster's worker starts)."""
    out = tmp_path_factory.mktemp("reference")
    runner.run_campaign(spec_file, out, fmus, workers=2, dashboard=None, progress=False, log=lambda *a: None)
    return out / "runs.parquet"


def same_table(a: pathlib.Path, b: pathlib.Path) -> bool:
    """As in test_campaign.py: the same values (NaN equal to NaN), schema and campaign metadata."""
    ta, tb = pq.read_table(a), pq.read_table(b)
    return ta.schema.equals(tb.schema, check_metadata=True) and ta.to_pandas().equals(tb.to_pandas())


def test_a_campaign_on_a_tls_cluster_gives_the_local_values(tls_cluster, reference, pki, fmus, spec_file, tmp_path,
                                                            capsys):
    out = tmp_path / "out"
    status = campaign_main([str(spec_file), "--scheduler", tls_cluster, *tls_options(pki, "client"), "--out", str(out),
                            "--fmus", str(fmus), "--no-progress", "--dashboard", "none"])
    printed = capsys.readouterr()
    assert status == 0, printed.err
    assert f"dask: scheduler {tls_cluster}" in printed.out and "4 / 4 passed" in printed.out
    assert same_table(out / "runs.parquet", reference)
    workers = {r["worker"] for r in storage.CampaignDir(out).records().values()}
    assert workers and all(w.startswith("tls://127.0.0.1:") for w in workers), workers


def test_the_python_api_takes_a_security_object_or_dasks_configuration(tls_cluster, pki, tmp_path):
    import dask

    explicit = client_security(tls_cluster, pki / "ca.pem", pki / "client.pem", pki / "client.key")
    assert explicit.require_encryption and explicit.tls_client_cert == str(pki / "client.pem")
    with runner.connect(scheduler=tls_cluster, security=explicit, log=lambda *a: None) as (client, description):
        assert description == f"scheduler {tls_cluster}"
        runner.check_workers(client)  # the workers have this package, through TLS
    config = {"distributed.comm.tls.ca-file": str(pki / "ca.pem"),
              "distributed.comm.tls.client.cert": str(pki / "client.pem"),
              "distributed.comm.tls.client.key": str(pki / "client.key")}
    with dask.config.set(config):
        # security=None: a tls:// scheduler's certificates from dask's configuration
        with runner.connect(scheduler=tls_cluster, log=lambda *a: None) as (client, description):
            assert description == f"scheduler {tls_cluster}"
        # a client certificate of another CA overrides the configuration's, and is refused by the scheduler
        rogue = client_security(tls_cluster, tls_cert=pki / "rogue-client.pem", tls_key=pki / "rogue-client.key")
        with pytest.raises(ClusterError, match="does not accept the client's certificate"):
            with runner.connect(scheduler=tls_cluster, security=rogue, log=lambda *a: None):
                pass
    assert issubclass(ClusterError, SpecError)
    with pytest.raises(ClusterError, match=r"is a TLS scheduler: .*none is given"):
        client_security(tls_cluster)
    with pytest.raises(ClusterError, match=r"--tls-ca-file .*: no such file"):
        client_security(tls_cluster, pki / "no-such-ca.pem", pki / "client.pem", pki / "client.key")
    with pytest.raises(ClusterError, match="--tls-key is not the key of --tls-cert"):
        client_security(tls_cluster, pki / "ca.pem", pki / "client.pem", pki / "worker.key")
    with pytest.raises(ClusterError, match="are for a tls:// scheduler"):
        client_security(tls_cluster.replace("tls://", "tcp://"), pki / "ca.pem", pki / "client.pem",
                        pki / "client.key")
    with pytest.raises(ClusterError, match="security: is for the client of a scheduler"):
        runner.run_campaign(SPEC, tmp_path / "out", security=explicit, log=lambda *a: None)


def test_a_client_the_cluster_refuses_gets_one_line_and_no_run(tls_cluster, pki, fmus, spec_file, tmp_path):
    # The command line as a subprocess, all cases at once; each must end
    # with one line on stderr, status 2, at once (a TLS refusal is not
    # retried until the connect timeout), and no run in its folder.
    plain = tls_cluster.replace("tls://", "tcp://")
    cases = {
        "no certificate": (["--scheduler", tls_cluster], "is a TLS scheduler: the client needs"),
        "a missing file": (["--scheduler", tls_cluster, "--tls-ca-file", str(pki / "ca.pem"), "--tls-cert",
                            str(pki / "no-such.pem"), "--tls-key", str(pki / "client.key")],
                           f"--tls-cert {pki / 'no-such.pem'}: no such file"),
        "a client certificate of another CA": (["--scheduler", tls_cluster, *tls_options(pki, "rogue-client")],
                                               "the scheduler closed the connection during the TLS handshake: "
                                               "it does not accept the client's certificate"),
        "a CA that did not sign the scheduler's certificate": (
            ["--scheduler", tls_cluster, *tls_options(pki, "rogue-client", ca="rogue")],
            "the scheduler's certificate is not signed by the CA of --tls-ca-file"),
        "plain tcp:// at the TLS scheduler": (["--scheduler", plain],
                                              "as a TLS scheduler does to a plain tcp:// client"),
    }
    started = {}
    for name, (options, _) in cases.items():
        out = tmp_path / name.replace(" ", "_").replace("/", "")
        started[name] = (out, time.monotonic(), subprocess.Popen(
            [sys.executable, "-m", "tracked_fmus", "campaign", str(spec_file), "--out", str(out), "--fmus", str(fmus),
             "--no-progress", "--dashboard", "none", *options], cwd=tmp_path, env=clean_env(),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True))
    try:
        for name, (out, t0, proc) in started.items():
            stdout, stderr = proc.communicate(timeout=60)
            elapsed = time.monotonic() - t0
            lines = stderr.splitlines()
            print(f"{name}: {elapsed:.1f} s: {stderr.strip()}")
            assert proc.returncode == 2, (name, stdout, stderr)
            assert len(lines) == 1 and lines[0].startswith("campaign: refused: "), (name, stderr)
            assert "Traceback" not in stderr and cases[name][1] in lines[0], (name, lines[0])
            assert elapsed < 25, f"{name}: refused after {elapsed:.1f} s"
            assert not storage.CampaignDir(out).records(), name
    finally:
        for _, _, proc in started.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=20)
