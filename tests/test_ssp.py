"""The SSP archives the packaging writes beside the FMUs (TrackedVehicleLoop.ssp,
TrackedVehicleSystem.ssp): their layout and schema; their connections and
parameter sets against the driver's scenarios, so that the two cannot drift;
and the archives run by other importers, OSP libcosim and fmpy's SSP
simulator, the plant's position compared with the driver's at t = 2, 5, 10 s.

Measured (the figures the comments quote) with the FMUs of this repository:
libcosim against the driver's ordered and Jacobi masters 4e-12 m at most (the
loop and the system alike: all three propagate the connections at
initialisation as far as the chain plant -> estimator -> controller reaches);
fmpy's simulate_ssp, which initialises each FMU alone with its inputs at 0,
2e-4 m at 2 s for the loop and for the system (see
FMPY_AGREES_AT)."""

import dataclasses
import pathlib
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.ssd import Parameter, ParameterSet, validate_tree
from lxml import etree

from tracked_fmus import cosim
from tracked_fmus import scenarios as S

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}

ARCHIVES = ["TrackedVehicleLoop", "TrackedVehicleSystem"]

#: Each SSD of each archive and the driver's scenario it stands for.
VARIANTS = S.SSP_VARIANTS

MODELS = {"plant": "TrackedVehiclePlant", "estimator": "TrackedVehicleEstimator",
          "controller": "TrackedVehicleController"}

TIMES = (2.0, 5.0, 10.0)


# -- reading the archives ------------------------------------------------------

@pytest.fixture(scope="module")
def dist(plant_fmu, controller_fmu):
    return plant_fmu.parent


def archive(dist, name) -> pathlib.Path:
    path = dist / f"{name}.ssp"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build.sh first")
    return path


def xml(ssp, member):
    with zipfile.ZipFile(ssp) as zf:
        return etree.fromstring(zf.read(member))


def ssd_names(ssp):
    with zipfile.ZipFile(ssp) as zf:
        return [n for n in zf.namelist() if n.endswith(".ssd")]


def connections(ssd):
    return [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            for c in ssd.findall("ssd:System/ssd:Connections/ssd:Connection", NS)]


def components(ssd):
    return ssd.findall("ssd:System/ssd:Elements/ssd:Component", NS)


def typed(value_element):
    kind = value_element.tag.split("}")[1]
    text = value_element.get("value")
    return {"Real": float, "Integer": int}[kind](text), kind


def bound(ssp, ssd):
    """{instance: {parameter: (value, SSP type)}} of the SSVs the SSD binds."""
    result = {}
    for c in components(ssd):
        values = {}
        for binding in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            ssv = xml(ssp, binding.get("source"))
            for p in ssv.findall("ssv:Parameters/ssv:Parameter", NS):
                values[p.get("name")] = typed(p[0])
        result[c.get("name")] = values
    return result


# -- what the driver does ------------------------------------------------------

def driver_setup(dist, scenario):
    """The driver's connections and the parameters each instance is given,
    recorded from `scenarios.build` itself."""
    given = {}
    original = cosim.Fmu.setup

    def recording(fmu, *args, **parameters):
        given[fmu.slave.instanceName] = dict(parameters)
        return original(fmu, *args, **parameters)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cosim.Fmu, "setup", recording)
        system, _ = S.build(dist, scenario)
    try:
        return [(c.source, c.output, c.target, c.input) for c in system.connections], given
    finally:
        system.free()


@pytest.fixture(scope="module")
def driver_runs(dist):
    """Plant positions [(x, y) at TIMES] of a scenario run by the driver."""
    cache = {}

    def positions(scenario, master="ordered", times=TIMES):
        key = (scenario.name, scenario.h, repr(scenario.sensors), master, times)
        if key not in cache:
            run = dataclasses.replace(scenario, t_end=max(times))
            data = S.simulate(dist, run, master=master)
            idx = [int(round(t / run.h)) for t in times]
            assert np.allclose(data["time"][idx], times)
            cache[key] = np.column_stack([data["plant.x"][idx], data["plant.y"][idx]])
        return cache[key]

    return positions


# -- layout, schema, and the declaration against the driver ------------------

@pytest.mark.parametrize("name", ARCHIVES)
def test_archive_holds_the_ssds_their_parameter_sets_and_the_fmus_built_beside_it(dist, name):
    ssp = archive(dist, name)
    with zipfile.ZipFile(ssp) as zf:
        names = zf.namelist()
        assert names[0] == "SystemStructure.ssd"
        assert sorted(ssd_names(ssp)) == sorted(ssd for archive_name, ssd in VARIANTS if archive_name == name)
        instances = [c.get("name") for c in components(xml(ssp, "SystemStructure.ssd"))]
        expected = {"TrackedVehicleLoop": ["plant", "controller"],
                    "TrackedVehicleSystem": ["plant", "estimator", "controller"]}[name]
        assert instances == expected
        for instance in instances:
            member = f"resources/{MODELS[instance]}.fmu"
            assert zf.read(member) == (dist / f"{MODELS[instance]}.fmu").read_bytes(), member
        referenced = {b.get("source") for ssd in ssd_names(ssp)
                      for b in xml(ssp, ssd).iter("{%s}ParameterBinding" % NS["ssd"])}
        ssvs = {n for n in names if n.endswith(".ssv")}
        assert referenced == ssvs, "every SSV is bound by one SSD and every binding resolves"
        assert len(names) == len(ssd_names(ssp)) + len(ssvs) + len(instances)


@pytest.mark.parametrize("name", ARCHIVES)
def test_every_ssd_and_ssv_follows_the_ssp_1_0_schema(dist, name):
    ssp = archive(dist, name)
    with zipfile.ZipFile(ssp) as zf:
        members = zf.namelist()
    for member in members:
        if member.endswith(".ssd"):
            validate_tree(xml(ssp, member), "SystemStructureDescription.xsd")
        elif member.endswith(".ssv"):
            validate_tree(xml(ssp, member), "SystemStructureParameterValues.xsd")


@pytest.mark.parametrize("name", ARCHIVES)
def test_connections_are_the_drivers_in_its_order(dist, name):
    ssp = archive(dist, name)
    expected, _ = driver_setup(dist, VARIANTS[(name, "SystemStructure.ssd")])
    for ssd in ssd_names(ssp):
        assert connections(xml(ssp, ssd)) == expected, ssd
    commands = [c for c in expected if c[0] == "controller"]
    assert commands == [("controller", c, "plant", c) for c in S.COMMANDS]  # the forces too
    if name == "TrackedVehicleLoop":
        assert expected[:len(S.STATE)] == [("plant", s, "controller", s) for s in S.STATE]
    else:
        assert [c for c in expected if c[2] == "estimator"] == [("plant", s, "estimator", s)
                                                                for s in S.SENSORS + S.GPS_FIXES]
        assert [c for c in expected if c[2] == "controller"] == [("estimator", s, "controller", s)
                                                                 for s in S.STATE + S.TERRAIN + S.STATE_AGE]


@pytest.mark.parametrize("name,ssd", list(VARIANTS))
def test_parameter_sets_are_the_drivers_scenarios(dist, name, ssd):
    scenario = VARIANTS[(name, ssd)]
    ssp = archive(dist, name)
    root = xml(ssp, ssd)
    _, given = driver_setup(dist, scenario)
    values = {instance: {k: v for k, (v, _) in p.items()} for instance, p in bound(ssp, root).items()}
    assert values == given
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (0.0, scenario.t_end)
    algorithm = experiment.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(algorithm.get("baseStepSize")) == scenario.h


@pytest.mark.parametrize("name", ARCHIVES)
def test_connectors_and_parameters_exist_in_the_fmus_with_their_kind_and_type(dist, name):
    ssp = archive(dist, name)
    for ssd in ssd_names(ssp):
        root = xml(ssp, ssd)
        parameters = bound(ssp, root)
        for c in components(root):
            md = read_model_description(dist / f"{MODELS[c.get('name')]}.fmu")
            assert c.get("source") == f"resources/{md.coSimulation.modelIdentifier}.fmu"
            variables = {v.name: v for v in md.modelVariables}
            for connector in c.findall("ssd:Connectors/ssd:Connector", NS):
                v = variables[connector.get("name")]
                assert connector.get("kind") == v.causality, connector.get("name")
                assert connector[0].tag == "{%s}%s" % (NS["ssc"], v.type), connector.get("name")
            for p, (_, kind) in parameters[c.get("name")].items():
                v = variables[p]
                assert (v.causality, v.type) == ("parameter", kind), p
                assert v.variability != "constant" and v.initial in (None, "exact", "approx"), p


@pytest.mark.parametrize("name", ARCHIVES)
def test_every_ssd_carries_the_omsimulator_master(dist, name):
    ssp = archive(dist, name)
    for ssd in ssd_names(ssp):
        master = xml(ssp, ssd).find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']"
                                    "/oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", NS)
        assert master is not None, ssd
        assert (master.get("description"), float(master.get("stepSize"))) == ("oms-ma", 1e-3), ssd


# -- other importers -----------------------------------------------------------

def libcosim_positions(ssd_path, times=TIMES, step=1e-3):
    """Plant positions [(x, y) at `times`] from OSP libcosim, which loads an
    .ssp (its SystemStructure.ssd) or an .ssd of an extracted archive, with
    the step fixed at `step` s (1 ms, the systems' own)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(step * 1e9))
    execution = CosimExecution.from_ssp_file(str(ssd_path), step_size=step_ns)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    plant = execution.slave_index_from_instance_name("plant")
    vrs = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    rows, steps = [], 0
    for t in times:
        target = int(round(t * 1e9 / step_ns))
        assert execution.step(target - steps), f"libcosim stopped before t = {t}: {execution.status()}"
        steps = target
        rows.append(observer.last_real_values(plant, [vrs["x"], vrs["y"]]))
    return np.array(rows)


def distance(a, b):
    return np.hypot(*(a - b).T)


@pytest.mark.parametrize("name", ARCHIVES)
def test_libcosim_runs_the_default_as_the_drivers_masters_do(dist, driver_runs, name):
    scenario = VARIANTS[(name, "SystemStructure.ssd")]
    libcosim = libcosim_positions(archive(dist, name))
    ordered, jacobi = driver_runs(scenario, "ordered"), driver_runs(scenario, "jacobi")
    print(f"\n{name} at t = {TIMES} s: |libcosim - ordered| = {distance(libcosim, ordered)} m, "
          f"|libcosim - jacobi| = {distance(libcosim, jacobi)} m, |ordered - jacobi| = {distance(ordered, jacobi)} m")
    for other in (ordered, jacobi):
        assert np.all(distance(libcosim, other) < 0.01)
    # Same initialisation (libcosim propagates once per FMU in initialization
    # mode, reaching as far as the ordered pass): agreement to rounding.
    # Measured: 4e-12 m against either master.
    assert np.all(distance(libcosim, ordered) < 1e-6)


@pytest.mark.parametrize("h", [1e-2, 2e-2])
def test_libcosim_runs_the_noisy_system_at_a_coarse_step_as_the_driver_does(dist, driver_runs, tmp_path, h):
    """libcosim (a Jacobi master) at 10 and 20 ms on the noisy variant: the estimator's state_age
    wired to the controller by the archive, as by the driver, so the runs agree to rounding."""
    with zipfile.ZipFile(archive(dist, "TrackedVehicleSystem")) as zf:
        zf.extractall(tmp_path)
    scenario = dataclasses.replace(VARIANTS[("TrackedVehicleSystem", "noisy.ssd")], h=h)
    libcosim = libcosim_positions(tmp_path / "noisy.ssd", step=h)
    for master in ("ordered", "jacobi"):
        driver = driver_runs(scenario, master)
        print(f"\nnoisy.ssd at {h} s, t = {TIMES} s: |libcosim - {master}| = {distance(libcosim, driver)} m")
        # measured: 5e-10 m at most (libcosim's steps from integer nanoseconds differ in the last bits)
        assert np.all(distance(libcosim, driver) < 1e-6)


@pytest.mark.parametrize("name,ssd", [v for v in VARIANTS if v[1] != "SystemStructure.ssd"])
def test_libcosim_loads_each_variant_with_its_parameter_set(dist, driver_runs, tmp_path, name, ssd):
    with zipfile.ZipFile(archive(dist, name)) as zf:
        zf.extractall(tmp_path)
    scenario = VARIANTS[(name, ssd)]
    libcosim = libcosim_positions(tmp_path / ssd, times=(2.0,))
    driver = driver_runs(scenario, "ordered", times=(2.0,))
    print(f"\n{name}/{ssd} at t = 2 s: |libcosim - driver| = {distance(libcosim, driver)} m")
    assert np.all(distance(libcosim, driver) < 1e-6)  # measured: 5e-13 m at most


def fmpy_parameter_set(ssp):
    """The default SSD's bindings as one set of hierarchical names
    (`plant.x0`): fmpy's simulate_ssp applies only the set it is given."""
    parameters = ParameterSet(name="default")
    for instance, values in bound(ssp, xml(ssp, "SystemStructure.ssd")).items():
        for name, (value, kind) in values.items():
            p = Parameter(name=f"{instance}.{name}")
            p.type, p.value = kind, value
            parameters.parameters.append(p)
    return parameters


#: Where fmpy's simulate_ssp must agree with the driver to 1 cm: everywhere.
#: It initialises every FMU on its own, connectors at 0, and propagates
#: nothing before the first step: the controller's first command answers a
#: state of zeros, and the estimator's first GPS fix reads (0, 0), 2.2 m from
#: the plant; the next fix, 100 sigma off, re-acquires the position (before
#: that rule the system's run was 1.2 m off at 2 s).
FMPY_AGREES_AT = {"TrackedVehicleLoop": TIMES, "TrackedVehicleSystem": TIMES}


@pytest.mark.parametrize("name", ARCHIVES)
def test_fmpy_simulate_ssp_runs_each_archive_close_to_the_driver(dist, driver_runs, name):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = archive(dist, name)
    scenario = VARIANTS[(name, "SystemStructure.ssd")]
    result = simulate_ssp(str(ssp), stop_time=max(TIMES), step_size=scenario.h, parameter_set=fmpy_parameter_set(ssp))
    # A row holds the connectors after the step from its time: the state at
    # `time + h`.
    idx = [int(np.argmin(np.abs(result["time"] + scenario.h - t))) for t in TIMES]
    fmpy_xy = np.column_stack([result["plant.x"][idx], result["plant.y"][idx]])
    off = distance(fmpy_xy, driver_runs(scenario, "ordered"))
    print(f"\n{name} at t = {TIMES} s: |fmpy simulate_ssp - driver| = {off} m")
    # Measured, the loop: 2.0e-4 m at 2 s, 6e-7 m at 10 s (the first step's
    # commands and state feedback are zero); the system: 2.0e-4 m, 6.8e-6 m, 6.0e-7 m.
    for t, d in zip(TIMES, off):
        if t in FMPY_AGREES_AT[name]:
            assert d < 0.01, f"t = {t} s"
