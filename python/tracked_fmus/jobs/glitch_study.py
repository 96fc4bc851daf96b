"""One communication step of absurd feedback, over many seeds and both
masters: at t = 3 s the controller's fed-back state is replaced for one step
by zeros (`zero`) or its position moved 10 m (`jump`), and the vehicle's
deviation from the undisturbed run (the same seed and master) is measured
from 0.5 s after the glitch on: median, 95th percentile and worst over the
seeds, against the goal of 5 cm (tests/test_glitch.py runs one seed with the
ordered master of each cell). The loops with perfect feedback and exact
sensors are deterministic, so one run per master is exact; the estimated loop
with noisy sensors runs SEEDS noise seeds (seed 1000 + i). Markdown table;
the section of docs/results.md comes from it.

    tracked-fmus study glitch [--fmus dist] [--seeds 20]
"""

from __future__ import annotations

import copy
import pathlib

import numpy as np

from tracked_fmus import scenarios as S

GLITCH_AT = 3.0
#: How long after the glitch the deviation is measured from, s, and the goal there, m.
FORGOTTEN_AFTER = 0.5
GOAL_M = 0.05
LOOPS = [("paper's turn, perfect feedback", "B_engineered_real_plant"),
         ("tramming circle, perfect feedback", "C_tramming_circle"),
         ("paper's turn, estimator, noisy sensors", "D_estimated_paper_noisy")]
KINDS = {"zero": "every state input 0", "jump": "position 10 m off"}
MASTERS = ("ordered", "jacobi")
SEEDS = 20
FIRST_SEED = 1000


def glitch(kind: str):
    """The `before_step` hook that makes the glitch `kind` at GLITCH_AT."""
    def hook(system):
        if abs(system.time - GLITCH_AT) < 1e-9:
            controller = system.fmus["controller"]
            if kind == "zero":
                controller.set(**{name: 0.0 for name in S.STATE})
            else:
                controller.set(x=controller.get("x") + 10.0)
    return hook


def deviation(data, base) -> tuple[float, float]:
    """(largest deviation of the vehicle's position from the undisturbed run
    at all, and from FORGOTTEN_AFTER after the glitch on), m; inf if the run
    failed."""
    if data["failure"] is not None or len(data["time"]) != len(base["time"]):
        return float("inf"), float("inf")
    d = np.hypot(data["plant.x"] - base["plant.x"], data["plant.y"] - base["plant.y"])
    after = data["time"] >= GLITCH_AT + FORGOTTEN_AFTER - 1e-9
    return float(d.max()), float(d[after].max())


def seeded(name: str, k: int):
    scenario = copy.deepcopy(S.SCENARIOS[name])
    if scenario.sensors:
        scenario.sensors["seed"] = FIRST_SEED + k
    return scenario


def study(fmus: pathlib.Path, seeds: int = SEEDS, masters=MASTERS, progress=print):
    """[(loop label, kind, master, [(peak, after) per seed])]."""
    rows = []
    for label, name in LOOPS:
        runs = seeds if S.SCENARIOS[name].sensors else 1
        for master in masters:
            cells = {kind: [] for kind in KINDS}
            for k in range(runs):
                base = S.simulate(fmus, seeded(name, k), master=master)
                for kind in KINDS:
                    data = S.simulate(fmus, seeded(name, k), before_step=glitch(kind), master=master)
                    cells[kind].append(deviation(data, base))
            rows += [(label, kind, master, cells[kind]) for kind in KINDS]
            progress(f"  {label}, {master}: {runs} run(s) done")
    return rows


def table(rows) -> str:
    seeds = max(len(cells) for *_, cells in rows)
    lines = [f"At t = {GLITCH_AT:g} s the controller's fed-back state is replaced for one 1 ms step (every state "
             "input 0, or the position 10 m off); deviation of the vehicle from the undisturbed run of the same seed "
             f"and master. Perfect feedback, exact sensors: deterministic, one run; the estimated loop: noise seeds "
             f"{FIRST_SEED} to {FIRST_SEED + seeds - 1} (acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s), "
             f"median / p95 / worst. Passed: within {100 * GOAL_M:g} cm from {FORGOTTEN_AFTER:g} s after the glitch "
             "(tracked_fmus.jobs.glitch_study).", "",
             "| loop | glitch | master | runs | deviation max [cm] median / p95 / worst | "
             f"from {FORGOTTEN_AFTER:g} s after [cm] median / p95 / worst | passed |",
             "|---|---|---|---|---|---|---|"]
    for label, kind, master, cells in rows:
        a = np.array(cells) * 100.0
        stats = [f"{np.median(a[:, j]):.2f} / {np.percentile(a[:, j], 95):.2f} / {a[:, j].max():.2f}" for j in (0, 1)]
        passed = int(np.sum(a[:, 1] < 100.0 * GOAL_M))
        lines.append(f"| {label} | {KINDS[kind]} | {master} | {len(cells)} | {stats[0]} | {stats[1]} | "
                     f"{passed} / {len(cells)} |")
    return "\n".join(lines)
