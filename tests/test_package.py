"""The Python package as a user installs it: a wheel built from the
checkout, installed into a folder of its own outside the checkout, imports
and runs from another folder (its dependencies from this environment), and
carries its data (the wiring generated from the Rust system table, the
campaign specs). Also: no Python file of the project patches `sys.path`, and
tests/ holds only tests and their fixtures."""

import ast
import os
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import pytest

from conftest import ROOT

#: What tests/ may hold besides test_*.py: the shared fixtures, the
#: independent oracles of the paper's numbers and of FMI call sequences, the
#: stored regression baselines, and the Rust test crate.
#: What the package is built from: pyproject.toml and the files it names.
PACKAGE_SOURCES = ["pyproject.toml", "README.md", "LICENSE-MIT", "LICENSE-APACHE", "python", "campaigns"]

FIXTURES = {"conftest.py", "paper.py", "call_sequences.py", "baselines", "Cargo.toml", "src"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(site folder, wheel) of the package installed from a wheel of the checkout."""
    tmp = tmp_path_factory.mktemp("package")
    # built from a copy of what pyproject.toml names (the build writes into its source folder)
    source = tmp / "source"
    source.mkdir()
    for name in PACKAGE_SOURCES:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy
        copy(ROOT / name, source / name, **({"ignore": shutil.ignore_patterns("*.egg-info", "__pycache__")}
                                           if (ROOT / name).is_dir() else {}))
    wheels = tmp / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(wheels),
                    str(source)], check=True, cwd=tmp, capture_output=True)
    (wheel,) = wheels.glob("tracked_vehicle_fmus-*.whl")
    site = tmp / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site),
                    str(wheel)], check=True, cwd=tmp, capture_output=True)
    return site, wheel


def run_outside(site, *command):
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(command, cwd=site.parent, env=env, capture_output=True, text=True, timeout=120)


def test_the_installed_package_imports_from_outside_the_checkout(installed):
    site, _ = installed
    out = run_outside(site, sys.executable, "-c",
                      "import tracked_fmus, tracked_fmus.campaign, tracked_fmus.cosim, tracked_fmus.scenarios as S\n"
                      "print(tracked_fmus.__file__)\n"
                      "print(tracked_fmus.campaign_spec('main_job'))\n"
                      "print(len(S.connections('TrackedVehicleSystem')))")
    assert out.returncode == 0, out.stderr
    module, spec, links = out.stdout.split()
    assert pathlib.Path(module).is_relative_to(site) and pathlib.Path(spec).is_relative_to(site)
    assert int(links) == 10 + 1 + 6 + 1 + 4 + 1  # sensors, GPS fixes, state, terrain, commands, state age


def test_the_console_command_answers_help_for_every_subcommand(installed):
    site, _ = installed
    command = site / "bin" / "tracked-fmus"
    out = run_outside(site, str(command), "--help")
    assert out.returncode == 0, out.stderr
    subcommands = ["main", "run", "scenarios", "campaign", "campaign-bench", "study", "baselines", "bench",
                   "reference-results"]
    listed = re.search(r"\{([a-z,-]+)\}", out.stdout.replace("\n", ""))
    assert listed is None or set(listed.group(1).split(",")) == set(subcommands), out.stdout
    for sub in subcommands:
        assert re.search(rf"^    {sub}(?: |$)", out.stdout, flags=re.M), (sub, out.stdout)
        help_ = run_outside(site, str(command), sub, "--help")
        assert help_.returncode == 0 and "usage:" in help_.stdout, (sub, help_.stderr)


def test_the_wheel_carries_the_wiring_and_the_campaign_specs(installed):
    _, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "tracked_fmus/wiring.json" in names
    specs = {p.name for p in (ROOT / "campaigns").glob("*.toml")}
    assert specs and {f"tracked_fmus/campaigns/{s}" for s in specs} <= names


def test_no_python_file_patches_sys_path():
    files = [p for folder in ("python", "tests", "examples") for p in (ROOT / folder).rglob("*.py")]
    patched = [str(p.relative_to(ROOT)) for p in files if re.search(r"sys\.path\.(insert|append)", p.read_text())]
    assert not patched


def test_tests_holds_only_tests_and_their_fixtures():
    others = sorted(p.name for p in (ROOT / "tests").iterdir()
                    if p.name not in FIXTURES and not re.fullmatch(r"test_\w+\.py", p.name)
                    and p.name not in ("__pycache__", ".pytest_cache"))
    assert not others


def imports_of(package: pathlib.Path) -> dict:
    """{module: {modules of the package it imports}}, at module level or in a
    function alike (an import of a name from a module counts as one of that
    module; of the module's own ancestor packages not at all: importing a
    submodule imports them first anyway)."""
    root = package.parent
    modules = {}
    for path in package.rglob("*.py"):
        name = ".".join(path.relative_to(root).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    edges = {m: set() for m in modules}
    for module, path in modules.items():
        here = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                parts = here.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else node.module
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            edges[module] |= {t for t in targets if t in modules and t != module and not module.startswith(t + ".")}
    return edges


def test_no_import_cycle_between_the_packages_modules():
    edges = imports_of(ROOT / "python" / "tracked_fmus")
    done, active = set(), []

    def visit(module):
        if module in active:
            raise AssertionError("import cycle: " + " -> ".join(active[active.index(module):] + [module]))
        if module in done:
            return
        active.append(module)
        for imported in sorted(edges[module]):
            visit(imported)
        active.pop()
        done.add(module)

    assert len(edges) > 20
    for module in sorted(edges):
        visit(module)


@pytest.mark.parametrize("command, names, every", [
    (["main"], "jobs", "campaign"), (["study"], "studies", "terrain")])
def test_a_job_list_defaults_to_every_job_and_refuses_an_unknown_name(command, names, every, capsys):
    from tracked_fmus.cli import parser

    assert getattr(parser().parse_args(command), names) == []  # filled in with every name when run
    assert getattr(parser().parse_args(command + [every]), names) == [every]
    with pytest.raises(SystemExit) as refused:
        parser().parse_args(command + ["no_such_job"])
    assert refused.value.code == 2 and "'no_such_job'" in capsys.readouterr().err


def test_the_main_job_runs_a_job_through_the_command(fmus, tmp_path):
    out = subprocess.run([sys.executable, "-m", "tracked_fmus", "main", "--fmus", str(fmus), "--out", str(tmp_path),
                          "--no-reference-results", "--workers", "1", "plant_open_loop"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "plant_open_loop.csv").is_file() and (tmp_path / "metrics.json").is_file()
