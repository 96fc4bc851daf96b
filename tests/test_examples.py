"""Every script in examples/ runs from a folder of its own (the current
folder elsewhere, as a user would run it), finds the packaged FMUs by itself,
writes nothing (neither there nor into the checkout), and ends by printing
the figures it demonstrates, one a line:

    figure: <what> = <value> [<unit>]

Each figure is checked against the goal it demonstrates (a physical bound or
the project's tracking and estimation goals), never against its measured
value; the examples that stand for a scenario of `tracked_fmus.scenarios`
must also print that scenario's figures, computed here through the package."""

import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import DIST, ROOT
from tracked_fmus import scenarios as S

EXAMPLES = ROOT / "examples"
FIGURE = re.compile(r"^figure: (?P<what>.+?) = (?P<value>[-+]?\d+(?:\.\d*)?) ?(?P<unit>\S*)$")

# Table 1 and the input of plant_alone.py: the sprockets at 16 rad/s, +-1 rad/s from t = 4 s to 10 s.
R, B = 0.5, 1.1
TRACK_SPEED = R * 16.0  # m/s
NO_SLIP_HEADING = R * 2.0 * (10.0 - 4.0) / B  # rad, the tracks' speed difference alone

#: {example: {(what, unit): (goal, check)}}: every figure each example prints.
GOALS = {
    "plant_alone": {
        ("forward speed after 10 s", "m/s"): (
            "within 1 % of the track speed r omega = 8 m/s, not above it (traction takes slip)",
            lambda v: 0.99 * TRACK_SPEED <= v <= TRACK_SPEED),
        ("heading after 10 s", "rad"): (
            "turned left (theta grows), by 90-100 % of the no-slip r (omega_l - omega_r) t / b = 5.45 rad",
            lambda v: 0.9 * NO_SLIP_HEADING < v <= NO_SLIP_HEADING),
    },
    "own_circle": {
        ("distance to the circle after 10 s", "cm"): ("the tracking goal: within 2 cm once caught up",
                                                      lambda v: 0.0 <= v < 2.0),
    },
    "waypoints": {
        ("largest distance to the reference point", "cm"): ("tramming's goal: 2 cm", lambda v: 0.0 <= v < 2.0),
        ("distance to the last waypoint at the end", "mm"): ("stops on the last waypoint within 2 cm",
                                                             lambda v: 0.0 <= v < 20.0),
        ("speed at the end", "m/s"): ("at rest", lambda v: abs(v) < 0.01),
    },
    "three_unit_loop": {
        ("estimated position error RMS after 2 s", "cm"): ("the estimator's goal: 2 cm", lambda v: 0.0 <= v < 2.0),
        ("estimator health at most", ""): ("below 1: the readings agree with the filter's model",
                                           lambda v: 0.0 <= v < 1.0),
        ("distance to the path after 5 s", "cm"): ("the paper's turn: 5 cm", lambda v: 0.0 <= v < 5.0),
    },
    "heavier_softer": {
        ("distance to the path after 5 s, Table 1 plant", "cm"): ("the paper's turn: 5 cm",
                                                                  lambda v: 0.0 <= v < 5.0),
        ("distance to the path after 5 s, heavier softer plant", "cm"): (
            "the paper's turn, on a plant 20 % off the controller's model: 5 cm", lambda v: 0.0 <= v < 5.0),
    },
    "unknown_ground": {
        ("mu_t_est error at 6 s", "%"): ("the ground learnt within 3 % by 6 s", lambda v: abs(v) < 3.0),
        ("distance to the path after 8 s", "cm"): (
            "the paper's turn on untold ground below mu_t 0.72 (the example's 0.70): 10 cm", lambda v: 0.0 <= v < 10.0),
    },
}


def checkout_files() -> dict:
    """Every file of the checkout with its size and time, but git's, the
    venv's, cargo's build folder (other builds may run beside the tests) and
    Python's caches."""
    files = {}
    for folder, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if not (folder == str(ROOT) and d in (".git", ".venv", "target"))
                   and d not in ("__pycache__", ".pytest_cache")]
        for name in names:
            path = pathlib.Path(folder, name)
            stat = path.lstat()
            files[str(path.relative_to(ROOT))] = (stat.st_size, stat.st_mtime_ns)
    return files


def run_example(script: pathlib.Path, folder: pathlib.Path, *args, env=None):
    """Runs `script` with the current folder `folder/cwd` (created empty),
    fmpy's temporary files under `folder/tmp`, no bytecode written, and
    TRACKED_FMUS_DIST unset unless `env` sets it. Returns the completed
    process and what changed in the current folder and in the checkout."""
    cwd, tmp = folder / "cwd", folder / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    environment = {k: v for k, v in os.environ.items() if k != "TRACKED_FMUS_DIST"}
    environment.update(TMPDIR=str(tmp), PYTHONDONTWRITEBYTECODE="1", **(env or {}))
    before = checkout_files()
    out = subprocess.run([sys.executable, str(script), *map(str, args)], cwd=cwd, env=environment,
                         capture_output=True, text=True, timeout=120)
    after = checkout_files()
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    return out, sorted(p.name for p in cwd.iterdir()), changed


def figures(stdout: str) -> dict:
    """{(what, unit): value} of the `figure:` lines, which must end the output."""
    lines = stdout.strip().splitlines()
    n = len(lines)
    while n > 0 and FIGURE.match(lines[n - 1]):
        n -= 1
    assert n < len(lines), f"the last line is not a figure:\n{stdout}"
    assert not any(FIGURE.match(line) for line in lines[:n]), f"the figures do not end the output:\n{stdout}"
    found = {(m["what"], m["unit"]): float(m["value"]) for m in map(FIGURE.match, lines[n:])}
    assert len(found) == len(lines) - n, f"a figure printed twice:\n{stdout}"
    return found


#: Without FMU_DIST the examples find dist/ beside examples/ by themselves.
FMUS_ARGS = () if DIST.resolve() == (ROOT / "dist").resolve() else ("--fmus", DIST)


@pytest.fixture(scope="module")
def printed(fmus, tmp_path_factory):
    """Each example run once: {name: (process, files left in its folder, files changed in the checkout)}."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = run_example(EXAMPLES / f"{name}.py", tmp_path_factory.mktemp(name), *FMUS_ARGS)
        return cache[name]

    return get


def test_every_example_is_checked():
    assert sorted(p.stem for p in EXAMPLES.glob("*.py")) == sorted(GOALS)


@pytest.mark.parametrize("name", sorted(GOALS))
def test_example_runs_from_elsewhere_and_meets_its_goal(printed, name):
    out, left, changed = printed(name)
    assert out.returncode == 0, out.stderr
    assert left == [], f"{name} wrote into the folder it was run from: {left}"
    assert changed == [], f"{name} wrote into the checkout: {changed}"
    got = figures(out.stdout)
    assert set(got) == set(GOALS[name]), out.stdout
    for key, value in got.items():
        goal, check = GOALS[name][key]
        assert check(value), f"{name}: {key[0]} = {value} {key[1]}; goal: {goal}\n{out.stdout}"


def mu_t_est_error_at_6s(scenario, data, metrics):
    k = np.searchsorted(data["time"], 6.0 - 1e-9)
    return 100.0 * (data["estimator.mu_t_est"][k] / scenario.plant["mu_t"] - 1.0)


#: {example: (the scenario it stands for, {figure: the figure from the scenario's run and metrics})}
SAME_AS_SCENARIO = {
    "three_unit_loop": ("D_estimated_paper_noisy", {
        ("estimated position error RMS after 2 s", "cm"): lambda sc, d, m: 100.0 * m["est_position_rms_m"],
        ("estimator health at most", ""): lambda sc, d, m: m["est_health_max"],
        ("distance to the path after 5 s", "cm"): lambda sc, d, m: 100.0 * m["distance_max_m"],
    }),
    "unknown_ground": ("E_unknown_ground_paper", {
        ("mu_t_est error at 6 s", "%"): mu_t_est_error_at_6s,
        ("distance to the path after 8 s", "cm"): lambda sc, d, m: 100.0 * m["distance_max_m"],
    }),
    "heavier_softer": ("B_engineered_real_plant", {
        ("distance to the path after 5 s, Table 1 plant", "cm"): lambda sc, d, m: 100.0 * m["distance_max_m"],
    }),
}


@pytest.mark.parametrize("name", sorted(SAME_AS_SCENARIO))
def test_example_is_the_scenario_it_stands_for(printed, fmus, name):
    # Wired and parameterised as the package's scenario (the loop the README quotes among them),
    # the example prints the scenario's figures (to the 2 decimals it prints).
    scenario_name, expected = SAME_AS_SCENARIO[name]
    scenario = S.SCENARIOS[scenario_name]
    data = S.simulate(fmus, scenario)
    metrics = S.metrics(scenario, data)
    out, _, _ = printed(name)
    assert out.returncode == 0, out.stderr
    got = figures(out.stdout)
    for figure, of_scenario in expected.items():
        assert got[figure] == pytest.approx(of_scenario(scenario, data, metrics), abs=0.006), \
            f"{name}: {figure[0]} = {got[figure]}, {scenario_name}: {of_scenario(scenario, data, metrics)}"


def test_a_copied_loop_runs_with_another_start_and_TRACKED_FMUS_DIST(fmus, tmp_path):
    # three_unit_loop.py copied away from the checkout (no dist/ beside it: the FMUs come from
    # $TRACKED_FMUS_DIST) and started turned and moving: the estimator is told the same start.
    source = (EXAMPLES / "three_unit_loop.py").read_text()
    at_rest = 'start = {"theta0": 0.0, "v0": 0.0, "omega0": 0.0}'
    assert source.count(at_rest) == 1
    copy = tmp_path / "copied" / "loop.py"
    copy.parent.mkdir()
    copy.write_text(source.replace(at_rest, 'start = {"theta0": 0.5, "v0": 2.0, "omega0": 0.2}'))
    out, left, changed = run_example(copy, tmp_path, env={"TRACKED_FMUS_DIST": str(fmus)})
    assert out.returncode == 0, out.stderr
    assert left == [] and changed == []
    got = figures(out.stdout)
    assert got[("estimated position error RMS after 2 s", "cm")] < 2.0, out.stdout
    assert got[("estimator health at most", "")] < 1.0, out.stdout


def test_fmus_given_override_the_environment(fmus, tmp_path):
    copy = tmp_path / "own_circle.py"
    shutil.copy(EXAMPLES / "own_circle.py", copy)
    empty = tmp_path / "empty"
    empty.mkdir()
    out, _, _ = run_example(copy, tmp_path, "--fmus", fmus, env={"TRACKED_FMUS_DIST": str(empty)})
    assert out.returncode == 0, out.stderr
    assert ("distance to the circle after 10 s", "cm") in figures(out.stdout)


def test_without_fmus_an_example_says_how_to_name_them(tmp_path):
    copy = tmp_path / "waypoints.py"
    shutil.copy(EXAMPLES / "waypoints.py", copy)
    out, _, _ = run_example(copy, tmp_path)
    assert out.returncode != 0
    assert "--fmus" in out.stderr and "TRACKED_FMUS_DIST" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr, out.stderr


def test_the_loop_the_readme_quotes_is_marked_and_short():
    # The README quotes three_unit_loop.py between these two lines, as is.
    lines = (EXAMPLES / "three_unit_loop.py").read_text().splitlines()
    begin = lines.index("# --- the loop (the README quotes this block) ---")
    end = lines.index("# --- end of the loop ---")
    assert 0 < end - begin - 1 <= 20
    assert "from tracked_fmus.cosim import Fmu, System" in lines[:begin]
    block = "\n".join(lines[begin + 1:end])
    assert block in (ROOT / "README.md").read_text(), "the README's loop is not three_unit_loop.py's block"


def test_the_readmes_loop_runs_from_a_folder_with_dist_and_prints_what_the_readme_says(tmp_path):
    readme = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(import pathlib\n.*?)```", readme, re.S).group(1)
    printed = re.search(r"It prints `([^`]+)`", readme).group(1)
    (tmp_path / "dist").symlink_to(DIST.resolve())
    (tmp_path / "loop.py").write_text(code)
    out = subprocess.run([sys.executable, "loop.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == printed
