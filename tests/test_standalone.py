"""What the project ships stands alone: no file of the repository and no
packaged FMU points at notes kept outside it (the model's departures from
the printed paper are in docs/model.md, in the project's own words)."""

import pathlib
import subprocess
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUTSIDE = ["MODEL_NOTES", "INTERFACE.md", "../shared", "shared/"]


def tracked_text_files():
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    for name in names:
        path = ROOT / name
        if path.suffix in {".rs", ".py", ".md", ".html", ".toml", ".sh", ".txt", ".xml"} or path.name in {"run"}:
            yield name, path.read_text(errors="replace")


def test_no_repository_file_points_outside_the_project():
    hits = [(name, word) for name, text in tracked_text_files() for word in OUTSIDE if word in text
            and name != "tests/test_standalone.py"]
    assert hits == []


@pytest.mark.parametrize("model", ["TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator"])
def test_no_packaged_document_points_outside_the_project(plant_fmu, model):
    with zipfile.ZipFile(plant_fmu.parent / f"{model}.fmu") as z:
        for name in z.namelist():
            if name.endswith((".html", ".xml", ".txt", ".md")):
                text = z.read(name).decode(errors="replace")
                assert [w for w in OUTSIDE if w in text] == [], name
