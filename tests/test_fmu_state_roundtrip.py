"""FMU states of the three units in the closed loop, checked on values
(issue 21 item 4).

The loop plant -> estimator -> controller -> plant with noisy sensors (the
tramming circle and the waypoint path of `scenarios.py`) runs to a split
point, mid-run or one step after a GPS fix; there every unit's state is
taken (`fmi2GetFMUstate`, or serialized with `fmi2SerializeFMUstate` and
freed), the loop continues, every unit is restored (`fmi2SetFMUstate`, or
`fmi2DeSerializeFMUstate` then set) and the loop continues again from the
split point. Both continuations must be bit-identical, every recorded output
and local of every unit at every communication point (the raw float64 bits
compared, so that -0 and 0 are told apart), to the continuation of the same
loop run without any FMU-state call, under both masters.

That a restore which drops one field of a unit's memory makes such a
continuation differ is shown field by field on the engines themselves:
fmu-controller/tests/restore_memory.rs (integral, derivative filter,
previous sample, track-speed filter, pace of the reference, learnt friction,
the evaluation acting over the coming step) and
fmu-estimator/tests/restore_memory.rs (filter mean and covariance, last
strapdown solution, consistency monitor, GPS fix counts, last GPS sample
used); both also move every single field of the engine's serialized form
and show that each one changes the continuation, apart from the listed
fields that carry nothing.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from tracked_fmus import scenarios as S
from conftest import DIST
from tracked_fmus.cosim import MASTERS

#: The loops with all three units and noisy sensors (GPS at 10 Hz).
SCENARIOS = ["D_estimated_tramming_noisy", "D_estimated_waypoints_noisy"]
#: Where the states are taken: mid-run (between GPS fixes), and one step
#: after the fix of t = 2.1 s (the estimator has just used it).
SPLITS = {"mid-run": 1.537, "just after a GPS fix": 2.101}
#: Length of each continuation, s: six GPS fixes.
CONTINUE = 0.6


def recorded(fmu) -> list[str]:
    """Every output and local of a unit (Real, Integer, Boolean)."""
    return [v.name for v in fmu.description.modelVariables
            if v.causality in ("output", "local") and v.type in ("Real", "Integer", "Boolean")]


def split_run(scenario: str, master: str, split: float, at_split=None):
    """The loop run to `split`, then on for CONTINUE s: the continuation's
    record. `at_split(system)`, if given, runs at the split point and returns
    a function that, called after the continuation, restores the units and
    resets the times; the loop then continues again and the second
    continuation is returned too."""
    system, _ = S.build(DIST, S.SCENARIOS[scenario], master=master)
    try:
        system.initialize()
        record = {name: recorded(fmu) for name, fmu in system.fmus.items()}
        h = S.SCENARIOS[scenario].h
        system.run(split, h, record)
        t_split = system.time
        restore = at_split(system) if at_split is not None else None
        first = system.run(t_split + CONTINUE, h, record)
        assert system.failure is None, system.failure
        runs = [first]
        if restore is not None:
            restore()
            system.time = t_split
            for fmu in system.fmus.values():
                fmu.time = t_split
            runs.append(system.run(t_split + CONTINUE, h, record))
            assert system.failure is None, system.failure
        for name, fmu in system.fmus.items():
            assert fmu.errors() == [], (name, fmu.errors())
        return runs
    finally:
        system.free()


@functools.lru_cache(maxsize=None)
def uninterrupted(scenario: str, master: str, split: float):
    """The continuation without any FMU-state call (same communication points)."""
    return split_run(scenario, master, split)[0]


def in_memory(system):
    """fmi2GetFMUstate of every unit; the restore sets and frees them."""
    states = {name: fmu.slave.getFMUstate() for name, fmu in system.fmus.items()}

    def restore():
        for name, fmu in system.fmus.items():
            fmu.slave.setFMUstate(states[name])
            fmu.slave.freeFMUstate(states[name])
    return restore


def serialized(system):
    """Every unit's state serialized and freed at once; the restore
    deserializes, sets and frees it."""
    data = {}
    for name, fmu in system.fmus.items():
        state = fmu.slave.getFMUstate()
        data[name] = bytes(fmu.slave.serializeFMUstate(state))
        fmu.slave.freeFMUstate(state)

    def restore():
        for name, fmu in system.fmus.items():
            state = fmu.slave.deSerializeFMUstate(data[name])
            fmu.slave.setFMUstate(state)
            fmu.slave.freeFMUstate(state)
    return restore


def differing(a: dict, b: dict) -> list[str]:
    """The columns of two records whose raw float64 bits differ anywhere."""
    assert a.keys() == b.keys()
    bits = lambda x: np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)  # noqa: E731
    return [k for k in a if not np.array_equal(bits(a[k]), bits(b[k]))]


@pytest.mark.parametrize("method", [in_memory, serialized], ids=["fmi2GetFMUstate", "fmi2SerializeFMUstate"])
@pytest.mark.parametrize("split", list(SPLITS.values()), ids=list(SPLITS))
@pytest.mark.parametrize("master", MASTERS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_restored_continuation_is_bit_identical_to_the_uninterrupted_run(fmus, scenario, master, split, method):
    reference = uninterrupted(scenario, master, split)
    first, again = split_run(scenario, master, split, method)
    assert len(reference["time"]) == round(CONTINUE / S.SCENARIOS[scenario].h) + 1
    assert differing(first, reference) == [], "taking the states changed the run"
    assert differing(again, reference) == [], "the restored continuation differs"
    # the continuation is not trivially the same: the loop moves, and a GPS fix is in it
    assert np.ptp(reference["plant.x"]) > 0.1
    assert np.ptp(reference["estimator.gps_fixes_used"]) >= 5


def test_a_restore_from_another_run_is_caught(fmus):
    """The comparison is not blind: a continuation in which the plant is
    restored from the same point of a run with another noise seed differs in
    every unit."""
    scenario, split = SCENARIOS[0], SPLITS["just after a GPS fix"]
    reference = uninterrupted(scenario, "ordered", split)

    def other_seed(system):
        restore = in_memory(system)

        def restore_with_another_seed():
            restore()
            plant = system.fmus["plant"]
            # the seed is fixed once initialised: take the plant of a run with another seed
            other, _ = S.build(DIST, S.SCENARIOS[scenario], plant_overrides={"seed": 2})
            try:
                other.initialize()
                other.run(split, S.SCENARIOS[scenario].h, {})
                state = other.fmus["plant"].slave.getFMUstate()
                data = bytes(other.fmus["plant"].slave.serializeFMUstate(state))
                other.fmus["plant"].slave.freeFMUstate(state)
            finally:
                other.free()
            state = plant.slave.deSerializeFMUstate(data)
            plant.slave.setFMUstate(state)
            plant.slave.freeFMUstate(state)
        return restore_with_another_seed

    first, again = split_run(scenario, "ordered", split, other_seed)
    assert differing(first, reference) == []
    changed = differing(again, reference)
    for unit in ("plant", "estimator", "controller"):
        assert any(c.startswith(unit + ".") for c in changed), (unit, changed)
