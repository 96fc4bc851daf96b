"""Every script in examples/ runs against the packaged FMUs and prints what
it promises (the figures are checked against the goals, not copied)."""

import re
import subprocess
import sys

import pytest

from conftest import DIST, ROOT


def run_example(name):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / f"{name}.py"), "--fmus", str(DIST)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def numbers(text):
    return [float(x) for x in re.findall(r"-?\d+\.\d+", text)]


@pytest.mark.parametrize("name, check", [
    # theta grows: the left sprocket runs faster from t = 4 s
    ("plant_alone", lambda n: n[2] > 0.5 and abs(n[3] - 8.0) < 0.1),
    # tracked within 2 cm after 10 s
    ("own_circle", lambda n: n[-1] < 2.0),
    # at rest on the last waypoint (15, 12)
    ("waypoints", lambda n: abs(n[0] - 15.0) < 0.05 and abs(n[1] - 12.0) < 0.05 and abs(n[2]) < 0.01),
    # position error RMS < 2 cm, health below its bound
    ("three_unit_loop", lambda n: n[0] < 2.0 and n[1] < 1.0),
    # a mismatched plant: still on the circle within 10 cm
    ("heavier_softer", lambda n: n[0] < 10.0),
    # ground the loop was not told: mu_t learnt within 3 % by 6 s, on the circle within 5 cm after 8 s
    ("unknown_ground", lambda n: abs(n[0] / n[2] - 1.0) < 0.03 and n[3] < 5.0),
])
def test_example_runs_and_meets_its_goal(plant_fmu, name, check):
    text = run_example(name)
    assert check(numbers(text)), text
