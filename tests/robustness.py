"""How the engineered controller copes with a plant that differs from its
model: mu_t, c, phi and m of the plant each +-20 % (the controller keeps the
nominal Table 1 values). Prints a Markdown table (and writes it with --out).

    python tests/robustness.py --fmus dist [--out results/robustness.md]
"""

from __future__ import annotations

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import scenarios as S  # noqa: E402

NOMINAL = {"mu_t": 0.8, "c": 70000.0, "phi": 0.67, "m": 3700.0}
SCENARIOS = ["B_engineered_real_plant", "C_tramming_circle"]


def variants():
    yield "nominal", {}
    for name, value in NOMINAL.items():
        for factor in (0.8, 1.2):
            change = {name: value * factor}
            if name == "m":  # a heavier or lighter vehicle of the same shape
                change["I"] = box_inertia(value * factor)
            yield f"{name} {'-' if factor < 1 else '+'}20 %", change


def box_inertia(m, l=5.0, b=1.1):
    return m * (l * l + b * b) / 12.0


def study(fmus: pathlib.Path):
    rows = []
    for label, change in variants():
        row = {"plant": label}
        for name in SCENARIOS:
            scenario = S.SCENARIOS[name]
            m = S.metrics(scenario, S.simulate(fmus, scenario, plant_overrides=change))
            row[name] = m
        rows.append(row)
    return rows


def table(rows) -> str:
    head = "| plant (controller nominal) | " + " | ".join(
        f"{n}: spin-out / distance max [cm] / course error max [deg]" for n in SCENARIOS) + " |"
    lines = [head, "|---|" + "---|" * len(SCENARIOS)]
    for r in rows:
        cells = []
        for n in SCENARIOS:
            m = r[n]
            if "failed_at_s" in m:
                cells.append(f"failed at {m['failed_at_s']:.2f} s")
            else:
                cells.append(f"{'yes' if m['spin_out'] else 'no'} / {100 * m['distance_max_m']:.2f} / {m['course_error_max_deg']:.2f}")
        lines.append(f"| {r['plant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    S.study_main(__doc__, study, table)
