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
from tracked_fmus.cosim import fmu as F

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
    routed = len(F._by_id)
    try:
        s = C.fuzz(plant_fmu, range(3), 300)
    finally:
        C.ALLOWED["get"] = allowed
    assert any("not allowed in InitializationMode" in v for v in s["violations"]), s["violations"][:3]
    assert len(F._by_id) == routed, "every sequence's instance leaves the logger routing when freed"


def me_summary(folder):
    """The Model Exchange sequences of the plant in `folder` (2.0 or 3.0), in a subprocess."""
    here = os.path.dirname(os.path.abspath(__file__))
    run = subprocess.run([sys.executable, os.path.join(here, "call_sequences.py"), "--fmus", str(folder), "--me",
                          "--seeds", SEEDS, "--calls", str(CALLS)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"the ME call sequences crashed the process ({run.returncode}): {run.stderr[-2000:]}"
    (summary,) = map(json.loads, run.stdout.splitlines())
    return summary


def check_me_summary(s):
    """What the Model Exchange sequences of either version must show."""
    assert s["interface"] == "ModelExchange" and s["sequences"] == 40 and s["calls"] == 40 * CALLS
    assert s["violations"] == [], "\n".join(s["violations"][:20])
    # every state of the ME machine reached, and the checks of the continuous states made often
    assert set(s["states"]) >= {"Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "Terminated"}
    assert s["me_checks"]["set_states"] > 100 and s["me_checks"]["read_back"] > 10, s["me_checks"]
    assert s["me_checks"]["derivatives"] > 300 and s["statuses"].get(str(C.OK), 0) > 1000, s


def test_random_model_exchange_sequences_of_the_plant(plant_fmu):
    check_me_summary(me_summary(plant_fmu.parent))


def test_the_me_shadow_catches_a_wrong_status(plant_fmu):
    # A table that forbids the derivatives in Event Mode, which the standard allows: reported.
    allowed = C.ALLOWED_ME["continuous"]
    C.ALLOWED_ME["continuous"] = allowed - {"EventMode"}
    try:
        s = C.fuzz(plant_fmu, range(3), 300, me=True)
    finally:
        C.ALLOWED_ME["continuous"] = allowed
    assert any("not allowed in EventMode" in v for v in s["violations"]), s["violations"][:3]
