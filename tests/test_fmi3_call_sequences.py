"""Random FMI 3.0 call sequences over the C ABI of each FMI 3.0 archive against the shadow of
the state machine (tests/call_sequences.py, `Sequence3`), in a subprocess so that a crash is a
failed test and not a dead test run. Fixed seeds; `python tests/call_sequences.py --fmus
dist/fmi3 --seeds 0-199 --calls 2000` is the longer campaign."""

import json
import os
import subprocess
import sys

import pytest

import call_sequences as C
from conftest import DIST

SEEDS, CALLS = "0-39", 400


@pytest.fixture(scope="module")
def summaries():
    folder = DIST / "fmi3"
    for model in C.MODELS:
        if not (folder / f"{model}.fmu").exists():
            pytest.fail(f"{folder / model}.fmu is missing: run scripts/build.sh first (scripts/test.sh does)")
    here = os.path.dirname(os.path.abspath(__file__))
    run = subprocess.run([sys.executable, os.path.join(here, "call_sequences.py"), "--fmus", str(folder),
                          "--seeds", SEEDS, "--calls", str(CALLS)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"the call sequences crashed the process ({run.returncode}): {run.stderr[-2000:]}"
    return {s["fmu"].removesuffix(".fmu"): s for s in map(json.loads, run.stdout.splitlines())}


@pytest.mark.parametrize("model", C.MODELS)
def test_random_fmi3_call_sequences_keep_the_state_machine_statuses_and_values(summaries, model):
    s = summaries[model]
    assert s["sequences"] == 40 and s["calls"] == 40 * CALLS
    assert s["violations"] == [], "\n".join(s["violations"][:20])
    # every state reached (StepComplete is 3.0's StepMode, StepFailed its StepDiscarded), real steps
    assert set(s["states"]) >= {"Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated"}, s
    assert s["steps"] > 100 and s["statuses"].get(str(C.OK), 0) > 1000, s


def test_the_shadow_catches_a_wrong_status_on_fmi3():
    # Against a table that forbids gets in initialization mode, which the standard allows: every
    # such call that succeeds is reported, so the 3.0 sequences do check the statuses.
    allowed = C.ALLOWED["get"]
    C.ALLOWED["get"] = allowed - {"InitializationMode"}
    try:
        s = C.fuzz(DIST / "fmi3" / "TrackedVehiclePlant.fmu", range(3), 300)
    finally:
        C.ALLOWED["get"] = allowed
    assert any("not allowed in InitializationMode" in v for v in s["violations"]), s["violations"][:3]


def test_random_model_exchange_sequences_of_the_3_0_plant():
    from test_call_sequences import check_me_summary, me_summary

    check_me_summary(me_summary(DIST / "fmi3"))


def test_the_me_shadow_catches_a_wrong_status_on_fmi3():
    allowed = C.ALLOWED_ME["set_states"]
    C.ALLOWED_ME["set_states"] = allowed - {"ContinuousTimeMode"}
    try:
        s = C.fuzz(DIST / "fmi3" / "TrackedVehiclePlant.fmu", range(3), 300, me=True)
    finally:
        C.ALLOWED_ME["set_states"] = allowed
    assert any("not allowed in ContinuousTimeMode" in v for v in s["violations"]), s["violations"][:3]
