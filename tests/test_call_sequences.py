"""Random FMI call sequences over the C ABI of each packaged FMU against a
shadow of the standard's state machine (tests/call_sequences.py), in a
subprocess so that a crash is a failed test and not a dead test run. Fixed
seeds here; scripts/fuzz.sh runs a longer campaign."""

import json
import os
import subprocess
import sys

import pytest

import call_sequences as C

SEEDS, CALLS = "0-39", 400


@pytest.fixture(scope="module")
def summaries(plant_fmu):
    here = os.path.dirname(os.path.abspath(__file__))
    run = subprocess.run([sys.executable, os.path.join(here, "call_sequences.py"), "--fmus", str(plant_fmu.parent),
                          "--seeds", SEEDS, "--calls", str(CALLS)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"the call sequences crashed the process ({run.returncode}): {run.stderr[-2000:]}"
    return {s["fmu"].removesuffix(".fmu"): s for s in map(json.loads, run.stdout.splitlines())}


@pytest.mark.parametrize("model", C.MODELS)
def test_random_call_sequences_keep_the_state_machine_statuses_and_values(summaries, model):
    s = summaries[model]
    assert s["sequences"] == 40 and s["calls"] == 40 * CALLS
    assert s["violations"] == [], "\n".join(s["violations"][:20])
    # The sequences reach every state and step for real (coverage, not luck).
    assert set(s["states"]) >= {"Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated"}, s
    assert s["steps"] > 100 and s["statuses"].get(str(C.OK), 0) > 1000, s


def test_the_shadow_catches_a_wrong_status(plant_fmu):
    # The same checks against a table that forbids fmi2GetReal in initialization mode, which the
    # standard allows: every such call that succeeds is reported.
    allowed = C.ALLOWED["get"]
    C.ALLOWED["get"] = allowed - {"InitializationMode"}
    try:
        s = C.fuzz(plant_fmu, range(3), 300)
    finally:
        C.ALLOWED["get"] = allowed
    assert any("not allowed in InitializationMode" in v for v in s["violations"]), s["violations"][:3]
