"""A campaign's folder: what it is a campaign of, the runs done so far (kept
as they finish), and `runs.parquet` made from them.

    DIR/campaign.json    the campaign's identity: scenario, seed, master, the
                         parameters and their distributions, the FMUs' digest
    DIR/spec.toml        the spec of the last invocation, as written
    DIR/parts/*.jsonl    one record per finished run, one file per invocation,
                         appended and flushed as each run finishes
    DIR/runs.parquet     one row per run, in run order (see `table`)

Resuming reads every part file and runs only the runs that have no record; a
line cut short by an interruption is ignored (that run runs again). A folder
that holds runs of another campaign is refused (`MismatchError`) unless the
caller asks to start over, which removes the previous campaign's files (and
only those).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import time

import pyarrow as pa
import pyarrow.parquet as pq

from .spec import Spec

FORMAT = 1
OWN_FILES = ["campaign.json", "spec.toml", "runs.parquet", "summary.md"]
OWN_FOLDERS = ["parts", "plots"]


class MismatchError(RuntimeError):
    """The output folder holds runs of another campaign."""


def _normal(value):
    """`value` as it reads back from JSON (tuples -> lists, ...)."""
    return json.loads(json.dumps(value))


def _differences(old: dict, new: dict) -> list[str]:
    keys = []
    for key in sorted(set(old) | set(new)):
        if key == "parameters":
            a = {p["key"]: p for p in old.get(key, [])}
            b = {p["key"]: p for p in new.get(key, [])}
            keys += [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
            if not keys and list(a) != list(b):
                keys.append("the order of the parameters")
        elif old.get(key) != new.get(key):
            keys.append(key)
    return keys


class CampaignDir:
    """The output folder of one campaign."""

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)
        self.parts = self.path / "parts"

    def check(self, identity: dict, start_over: bool = False) -> dict[int, dict]:
        """The records of the runs of `identity` already done ({run: record};
        none with `start_over`), writing nothing. Raises `MismatchError` if
        the folder holds another campaign's runs, unless `start_over`."""
        identity = _normal(identity)
        marker = self.path / "campaign.json"
        if start_over:
            return {}
        if marker.exists():
            old = json.loads(marker.read_text())
            if old.get("format") != FORMAT or old.get("identity") != identity:
                diff = _differences(old.get("identity", {}), identity) if old.get("format") == FORMAT else ["format"]
                raise MismatchError(
                    f"{self.path} holds runs of another campaign (it differs in: {', '.join(diff) or 'format'}): "
                    "rerun with --force to discard them and start over, or choose another --out")
        elif self.parts.exists() and any(self.parts.iterdir()):
            raise MismatchError(f"{self.path}/parts holds runs of an unknown campaign (no campaign.json): "
                                "rerun with --force to discard them, or choose another --out")
        return self.records()

    def claim(self, identity: dict, spec_text: str, start_over: bool = False):
        """Makes the folder `identity`'s, after `check`: removes another
        campaign's runs first with `start_over`, and writes campaign.json and
        the spec of this invocation."""
        if start_over:
            self.clear()
        self.parts.mkdir(parents=True, exist_ok=True)
        _write_atomic(self.path / "campaign.json",
                      json.dumps({"format": FORMAT, "identity": _normal(identity)}, indent=1) + "\n")
        if spec_text:
            _write_atomic(self.path / "spec.toml", spec_text)

    def prepare(self, identity: dict, spec_text: str, start_over: bool = False) -> dict[int, dict]:
        """`check`, then `claim`: makes the folder ready for `identity` and
        returns the records of the runs already done."""
        records = self.check(identity, start_over)
        self.claim(identity, spec_text, start_over)
        return records

    def clear(self):
        """Removes this package's files from the folder (nothing else)."""
        for name in OWN_FILES:
            (self.path / name).unlink(missing_ok=True)
        for name in OWN_FOLDERS:
            folder = self.path / name
            if folder.is_dir():
                for f in folder.iterdir():
                    if f.is_file():
                        f.unlink()
                if not any(folder.iterdir()):
                    folder.rmdir()

    def records(self) -> dict[int, dict]:
        """Every complete record in the part files, by run (the first one if
        a run was recorded twice)."""
        out: dict[int, dict] = {}
        if not self.parts.exists():
            return out
        for path in sorted(self.parts.glob("*.jsonl")):
            with path.open() as f:
                for line in f:
                    if not line.endswith("\n"):
                        break  # cut short by an interruption
                    try:
                        record = json.loads(line)
                    except json.JSONDecodeError:
                        continue
                    if isinstance(record, dict) and isinstance(record.get("run"), int):
                        out.setdefault(record["run"], record)
        return out

    def writer(self) -> "PartWriter":
        """A new part file for this invocation's records."""
        stamp = time.strftime("%Y%m%dT%H%M%S")
        return PartWriter(self.parts / f"{stamp}-{os.getpid()}.jsonl")

    def write_table(self, table: pa.Table) -> pathlib.Path:
        path = self.path / "runs.parquet"
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        tmp.replace(path)
        return path


class PartWriter:
    """Appends records to one part file, one JSON line each, flushed at once
    (so an interruption loses at most the run being written)."""

    def __init__(self, path: pathlib.Path):
        self.path = path
        self._file = None

    def write(self, record: dict):
        if self._file is None:
            self._file = self.path.open("a")
        self._file.write(json.dumps(record, allow_nan=True) + "\n")
        self._file.flush()

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _write_atomic(path: pathlib.Path, text: str):
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


ARROW_TYPES = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_(), "String": pa.string()}


def table(spec: Spec, records: dict[int, dict], identity: dict) -> pa.Table:
    """runs.parquet's table for runs 0 .. spec.runs - 1 (each must have a
    record): `run`, `seed`, every parameter the spec sets as `<unit>.<name>`,
    the scenario's metrics, `spin_out`, `failed_at_s`, `passed` (against the
    spec's criteria) and `failure` ("" or the message of the run's
    failure). The schema's metadata holds the campaign (identity, runs,
    criteria)."""
    from . import metrics as M

    rows = [records[i] for i in range(spec.runs)]
    columns: dict[str, pa.Array] = {
        "run": pa.array([r["run"] for r in rows], pa.int64()),
        "seed": pa.array([r["seed"] for r in rows], pa.int64()),
    }
    for p in spec.parameters:
        columns[p.key] = pa.array([r["params"][p.key] for r in rows], ARROW_TYPES.get(p.type, pa.string()))
    metric_names = spec.metric_names
    for name in metric_names + ["failed_at_s"]:
        columns[name] = pa.array([_float(r["metrics"].get(name)) for r in rows], pa.float64())
    columns["spin_out"] = pa.array([bool(r["metrics"].get("spin_out")) for r in rows], pa.bool_())
    flat = [{**r["metrics"], "failure": r["failure"]} for r in rows]
    columns["passed"] = pa.array([M.passed(f, spec.criteria) for f in flat], pa.bool_())
    columns["failure"] = pa.array([r["failure"] or "" for r in rows], pa.string())
    metadata = {"campaign": json.dumps({"identity": _normal(identity), "runs": spec.runs, "criteria": spec.criteria})}
    return pa.table(columns).replace_schema_metadata(metadata)


def _float(value) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
