"""Release checks of the packaged FMUs (issue "Release-grade FMUs").

- Licences: every .fmu carries the project's licences and a third-party notice
  that lists every crate its binary is built from, with each crate's licence
  text (or a line saying the crate ships none). The dependency set is computed
  here independently of the packaging tool, from `cargo metadata` (and checked
  against `cargo tree`).
- Portability: the linux64 binaries need no glibc symbol version newer than
  2.17 (read from the ELF's version-needs section, in pure Python), and they
  compute what a native build (linked against this machine's glibc) computes.
- Merge: `package-fmus merge` joins the binaries of FMUs packaged on several
  hosts, and refuses different models or clashing platform folders.
"""

import dataclasses
import json
import os
import re
import shutil
import struct
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from tracked_fmus import scenarios as S
from conftest import DIST, ROOT, fmu_path

#: model identifier -> the crate that builds it
FMUS = {
    "TrackedVehiclePlant": "fmu-plant",
    "TrackedVehicleController": "fmu-controller",
    "TrackedVehicleEstimator": "fmu-estimator",
}
TARGET = "x86_64-unknown-linux-gnu"
NOTICE = "documentation/licenses/THIRD-PARTY-NOTICES.md"
GLIBC_MAX = (2, 17)


def cargo(*args, capture=True):
    return subprocess.run(["cargo", *args], cwd=ROOT, check=True, text=True,
                          stdout=subprocess.PIPE if capture else None).stdout


@pytest.fixture(scope="module")
def metadata():
    return json.loads(cargo("metadata", "--format-version", "1", "--locked", "--filter-platform", TARGET))


def runtime_dependencies(metadata, crate):
    """{(name, version)} of the third-party crates linked into `crate`'s
    binary: reached through normal dependencies, not through a procedural
    macro (which runs in the compiler), outside the workspace. `cargo
    metadata`'s resolve graph also has edges to optional dependencies that
    only a weak feature (`dep?/feature`) names: those are not built."""
    packages = {p["id"]: p for p in metadata["packages"]}
    members = set(metadata["workspace_members"])
    nodes = {n["id"]: n for n in metadata["resolve"]["nodes"]}
    (root,) = [i for i in members if packages[i]["name"] == crate]

    def proc_macro(i):
        return any("proc-macro" in t["kind"] for t in packages[i]["targets"])

    def built(node, dep):
        package = packages[node["id"]]
        target = packages[dep["pkg"]]["name"]
        enabled = set(node["features"])
        for d in package["dependencies"]:
            if d["name"] != target or d["kind"] is not None:
                continue
            key = d.get("rename") or d["name"]
            if not d["optional"] or key in enabled or any(
                    f"dep:{key}" in package["features"].get(f, []) for f in enabled):
                return True
        return False

    seen, todo = {root}, [root]
    while todo:
        node = nodes[todo.pop()]
        for dep in node["deps"]:
            normal = any(k["kind"] is None for k in dep["dep_kinds"])
            if normal and not proc_macro(dep["pkg"]) and built(node, dep) and dep["pkg"] not in seen:
                seen.add(dep["pkg"])
                todo.append(dep["pkg"])
    return {(packages[i]["name"], packages[i]["version"]) for i in seen - members}


def cargo_tree_dependencies(crate):
    """The same set as `cargo tree` sees it (normal edges, no procedural macros)."""
    out = cargo("tree", "--locked", "-p", crate, "-e", "normal,no-proc-macro", "--prefix", "none",
                "--target", TARGET)
    found = set()
    for line in out.splitlines():
        m = re.fullmatch(r"(\S+) v(\S+)( \((?!\*\)).*)?( \(\*\))?", line.strip())
        assert m, line
        if m.group(3) is None:  # the workspace's crates show their path
            found.add((m.group(1), m.group(2)))
    return found


def read(fmu, name):
    with zipfile.ZipFile(fmu) as z:
        return z.read(name)


def platform_section(notice, platform="linux64"):
    m = re.search(rf"^## binaries/{platform} .*?(?=^## |\Z)", notice, re.S | re.M)
    assert m, f"no binaries/{platform} section"
    return m.group(0)


def listed_crates(section):
    """{(name, version)} of the section's table of linked crates."""
    rows = re.findall(r"^\| ([^|\s]+) \| ([^|\s]+) \|", section, re.M)
    return {r for r in rows if r != ("crate", "version")}


def crate_paragraphs(section):
    """{(name, version): text} of the section's paragraphs, one per crate."""
    parts = re.split(r"^### ", section, flags=re.M)[1:]
    out = {}
    for part in parts:
        head, _, body = part.partition("\n")
        if head.startswith("Build time only"):
            continue
        name, version = head.split()
        out[(name, version)] = body
    return out


@pytest.mark.parametrize("model", FMUS)
def test_every_fmu_carries_the_project_licences(model):
    fmu = fmu_path(model)
    for name in ["LICENSE-MIT", "LICENSE-APACHE"]:
        assert read(fmu, f"documentation/licenses/{name}") == (ROOT / name).read_bytes(), name
    assert read(fmu, NOTICE).decode().startswith(f"# Third-party notices: {model}.fmu")


@pytest.mark.parametrize("model", FMUS)
def test_the_notice_lists_every_crate_linked_into_the_binary(model, metadata):
    crate = FMUS[model]
    expected = runtime_dependencies(metadata, crate)
    # The walk is not trivial and agrees with cargo's own view of the tree.
    assert {"nalgebra", "serde", "libc", "sha2"} <= {name for name, _ in expected}
    assert expected == cargo_tree_dependencies(crate)
    section = platform_section(read(fmu_path(model), NOTICE).decode())
    listed = listed_crates(section)
    assert listed == expected, f"missing {expected - listed}, extra {listed - expected}"
    assert set(crate_paragraphs(section)) == expected
    # Procedural macros are named as build-time only, never among the linked crates.
    assert not {n for n, _ in listed} & {"serde_derive", "thiserror-impl", "proc-macro2", "syn"}
    build_time = section.split("### Build time only, not in the binary", 1)[1]
    assert "serde_derive" in build_time


@pytest.mark.parametrize("model", FMUS)
def test_every_listed_crate_has_its_licence_text_or_says_it_has_none(model, metadata):
    section = platform_section(read(fmu_path(model), NOTICE).decode())
    packages = {(p["name"], p["version"]): p for p in metadata["packages"]}
    for key, body in crate_paragraphs(section).items():
        assert f"- licence: {packages[key]['license']}" in body, key
        texts = re.findall(r"^#### (\S+)\n\n(`{3,})text\n(.*?)\n\2$", body, re.S | re.M)
        if texts:
            assert all(text.strip() for _, _, text in texts), key
            assert any(len(text) > 200 for _, _, text in texts), f"{key}: no licence text, only {texts}"
            # the text is the crate's own file
            folder = os.path.dirname(packages[key]["manifest_path"])
            name, _, text = texts[0]
            with open(os.path.join(folder, name), encoding="utf-8", errors="replace") as f:
                assert f.read().rstrip() == text.rstrip(), (key, name)
        else:
            assert "No licence file shipped" in body, key


# --- portable binaries -------------------------------------------------------

SHT_GNU_VERNEED = 0x6FFFFFFE


def needed_versions(elf: bytes) -> set[str]:
    """The symbol versions an ELF64 little-endian dynamic library needs
    (`.gnu.version_r`), e.g. {"GLIBC_2.2.5", "GLIBC_2.14"}."""
    assert elf[:4] == b"\x7fELF" and elf[4] == 2 and elf[5] == 1, "not an ELF64 little-endian file"
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", elf, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    found = set()
    for _, sh_type, _, _, offset, _, link, count, _, _ in sections:
        if sh_type != SHT_GNU_VERNEED:
            continue
        strings = sections[link][4]
        for _ in range(count):
            _, aux_count, _, aux, next_need = struct.unpack_from("<HHIII", elf, offset)
            a = offset + aux
            for _ in range(aux_count):
                _, _, _, name, next_aux = struct.unpack_from("<IHHII", elf, a)
                end = elf.index(b"\0", strings + name)
                found.add(elf[strings + name:end].decode())
                a += next_aux
            offset += next_need
    return found


def glibc_max(elf: bytes) -> tuple[int, ...]:
    versions = [tuple(int(p) for p in v[len("GLIBC_"):].split("."))
                for v in needed_versions(elf) if re.fullmatch(r"GLIBC_[0-9.]+", v)]
    assert versions, "the library needs no GLIBC version at all: not parsed?"
    return max(versions)


@pytest.mark.parametrize("model", FMUS)
def test_the_linux64_binary_needs_glibc_2_17_at_most(model, tmp_path):
    elf = read(fmu_path(model), f"binaries/linux64/{model}.so")
    found = glibc_max(elf)
    assert found <= GLIBC_MAX, f"{model}.so needs GLIBC_{'.'.join(map(str, found))}"
    if shutil.which("objdump"):  # the parser agrees with binutils where they are installed
        so = tmp_path / f"{model}.so"
        so.write_bytes(elf)
        dump = subprocess.run(["objdump", "-T", str(so)], check=True, text=True, capture_output=True).stdout
        by_objdump = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+[0-9])", dump)}
        assert max(by_objdump) == found


@pytest.fixture(scope="module")
def native(metadata, tmp_path_factory):
    """The FMUs built natively (this machine's glibc) and packaged into a
    folder of their own; and the packaging tool. Built with the tests'
    profile `ci` (scripts/test.sh's `cargo test` has built everything it
    needs): the release optimisation without link-time optimisation, which
    changes no number (Rust does not reassociate or contract floating-point
    arithmetic), only the build's time."""
    cargo("build", "--profile", "ci", "--locked", "-q", *[a for c in FMUS.values() for a in ("-p", c)],
          "-p", "packaging", capture=False)
    release = os.path.join(metadata["target_directory"], "ci")
    tool = os.path.join(release, "package-fmus")
    out = tmp_path_factory.mktemp("native")
    subprocess.run([tool, "--lib-dir", release, "--out", str(out), *FMUS.values()], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL)
    return out, tool


def test_the_portable_build_computes_what_the_native_build_computes(native):
    native_dir, _ = native
    for model in FMUS:
        print(model, "GLIBC max: portable", glibc_max(read(fmu_path(model), f"binaries/linux64/{model}.so")),
              "native", glibc_max(read(native_dir / f"{model}.fmu", f"binaries/linux64/{model}.so")))
    # The three-unit loop with noisy sensors: plant, estimator, controller.
    scenario = dataclasses.replace(S.SCENARIOS["D_estimated_paper_noisy"], t_end=2.0)
    portable = S.simulate(DIST, scenario)
    reference = S.simulate(native_dir, scenario)
    assert portable["failure"] is None and reference["failure"] is None
    assert portable.keys() == reference.keys()
    worst = 0.0
    for key, a in portable.items():
        if key == "failure":
            continue
        a, b = np.asarray(a, dtype=float), np.asarray(reference[key], dtype=float)
        assert a.shape == b.shape, key
        scale = max(float(np.max(np.abs(b), initial=0.0)), 1e-300)  # relative to the signal's size
        worst = max(worst, float(np.max(np.abs(a - b), initial=0.0)) / scale)
    print("largest relative difference portable/native:", worst)
    # bit-identical: the two builds differ only in which symbol version of
    # glibc's libm functions they bind, on one machine the same functions
    assert worst == 0.0


# --- merge ---------------------------------------------------------------------

def rewrite(src, dst, edit):
    """Copies the zip `src` to `dst`, passing each (name, bytes) through `edit`
    (which returns a new pair, or None to drop the entry)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            kept = edit(info.filename, zin.read(info))
            if kept is not None:
                zout.writestr(kept[0], kept[1])
    return dst


def as_win64(model):
    def edit(name, data):
        if name == f"binaries/linux64/{model}.so":
            return f"binaries/win64/{model}.dll", b"MZ not a real DLL"
        if name == NOTICE:
            notice = data.decode().replace("## binaries/linux64 (target x86_64-unknown-linux-gnu)",
                                           "## binaries/win64 (target x86_64-pc-windows-msvc)")
            return name, notice.replace("compiled into `binaries/linux64/`", "compiled into `binaries/win64/`").encode()
        return name, data
    return edit


def merge(tool, out, *inputs):
    return subprocess.run([tool, "merge", "--out", str(out), *map(str, inputs)], cwd=ROOT, text=True,
                          capture_output=True)


def test_merge_joins_the_binaries_of_several_hosts(native, tmp_path):
    _, tool = native
    model = "TrackedVehiclePlant"
    linux = fmu_path(model)
    windows = rewrite(linux, tmp_path / "windows.fmu", as_win64(model))
    merged = tmp_path / f"{model}.fmu"
    run = merge(tool, merged, linux, windows)
    assert run.returncode == 0, run.stderr
    with zipfile.ZipFile(merged) as z:
        names = set(z.namelist())
        assert {f"binaries/linux64/{model}.so", f"binaries/win64/{model}.dll"} <= names
        assert z.read(f"binaries/linux64/{model}.so") == read(linux, f"binaries/linux64/{model}.so")
        assert z.read("modelDescription.xml") == read(linux, "modelDescription.xml")
        assert z.read("documentation/licenses/LICENSE-MIT") == (ROOT / "LICENSE-MIT").read_bytes()
        notice = z.read(NOTICE).decode()
    assert listed_crates(platform_section(notice, "linux64")) == listed_crates(platform_section(notice, "win64"))
    assert notice.count("# Third-party notices") == 1
    # fmpy still loads the linux64 binary of the merged FMU and gets the same run.
    assert read_model_description(str(merged)).guid == read_model_description(str(linux)).guid
    inputs = {"omega_l_cmd": 16.88, "omega_r_cmd": 15.12}
    a = simulate_fmu(str(merged), stop_time=0.5, step_size=1e-3, start_values=inputs, output=["x", "y", "theta"])
    b = simulate_fmu(str(linux), stop_time=0.5, step_size=1e-3, start_values=inputs, output=["x", "y", "theta"])
    assert a[-1]["x"] > 0.1
    for name in ["x", "y", "theta"]:
        assert np.array_equal(a[name], b[name])


def test_merge_refuses_different_models_and_clashing_platforms(native, tmp_path):
    _, tool = native
    model = "TrackedVehiclePlant"
    linux = fmu_path(model)
    guid = read_model_description(str(linux)).guid
    other_guid = "{00000000-0000-0000-0000-000000000000}"

    def other_model(name, data):
        if name == "modelDescription.xml":
            return name, data.replace(guid.encode(), other_guid.encode())
        return as_win64(model)(name, data)

    other = rewrite(linux, tmp_path / "other.fmu", other_model)
    run = merge(tool, tmp_path / "a.fmu", linux, other)
    assert run.returncode != 0 and guid in run.stderr and other_guid in run.stderr, run.stderr

    def clash(name, data):
        return (name, data + b"\0") if name.startswith("binaries/linux64/") else (name, data)

    clashing = rewrite(linux, tmp_path / "clash.fmu", clash)
    run = merge(tool, tmp_path / "b.fmu", linux, clashing)
    assert run.returncode != 0 and "binaries/linux64" in run.stderr and "different content" in run.stderr, run.stderr
    assert not (tmp_path / "a.fmu").exists() and not (tmp_path / "b.fmu").exists()
    # The same folder twice with the same content is taken once.
    same = rewrite(linux, tmp_path / "same.fmu", lambda n, d: (n, d))
    run = merge(tool, tmp_path / "c.fmu", linux, same)
    assert run.returncode == 0, run.stderr
    with zipfile.ZipFile(tmp_path / "c.fmu") as z:
        assert sorted(n for n in z.namelist() if n.startswith("binaries/")) == [f"binaries/linux64/{model}.so"]
