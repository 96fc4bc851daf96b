"""A campaign's specification: TOML in, a validated `Spec` out, and the
parameters of every run drawn from it.

    scenario = "D_estimated_tramming_noisy"   # a scenario of tracked_fmus.scenarios
    runs = 200                                 # runs 0 .. runs - 1
    seed = 1000                                # run i uses noise seed seed + i
    t_end = 20.0                               # optional: shorter (or longer) runs
    master = "ordered"                         # optional: or "jacobi"

    [plant]                                    # the truth, drawn per run
    mu_t = { uniform = [0.72, 0.88] }
    m = { normal = [3700.0, 185.0] }

    [controller]                               # optional, fixed or drawn
    v_ref = 1.0

    [estimator]                                # optional, where the scenario has one

    [criteria]                                 # optional: metric = max allowed
    path_max_m = 0.05

    [[change]]                                 # optional, any number: a tunable
    parameter = "plant.mu_l"                   # parameter changed during the run
    time = { uniform = [8.0, 12.0] }           # s, fixed or drawn, in [0, t_end]
    value = { uniform = [0.3, 0.4] }           # fixed or drawn, in its declared range

    [[wander]]                                 # optional, any number: a tunable
    parameter = "plant.mu_t"                   # Real parameter on a random walk
    rate_std = 0.001                           # 1/sqrt(s), fixed or drawn, >= 0
    period = 0.1                               # optional: s between its steps

A value is fixed (a number, a boolean, a string, as the parameter's type
asks) or a distribution: `uniform = [low, high]`, `normal = [mean, std]`,
`loguniform = [low, high]` (0 < low) for Real parameters, `choice = [v, ...]`
for any type. The sections set parameters of one FMU only: a drawn plant
parameter makes the truth differ from the controller's and the estimator's
models, which keep their own values.

A `[[change]]` sets a tunable parameter (variability "tunable" in the model
description: the plant's terrain) at the first communication point t >=
`time` of the run (`scenarios.Scenario.changes`, `cosim.System.run`). Its
time and value are drawn like parameters, under the keys `change<k>.time`
and `change<k>.<unit>.<name>` (k = 1, 2, ... in the spec's order), which
are also their columns in runs.parquet.

A `[[wander]]` puts a tunable Real parameter on a random walk
(`scenarios.wander`): at every time it is the value the run gives it (drawn
or fixed in its section, else the scenario's or the FMU's start, and its
`[[change]]`s from their time on) plus a walk of standard deviation
`rate_std` over one second that takes a step every `period` s (default
`scenarios.WANDER_PERIOD_S`). `rate_std` is drawn like a parameter, under
the key `wander<k>.<unit>.<name>.rate_std`; the period is a fixed number,
its key `wander<k>.period`; the walk's steps come from their own generator,
`numpy.random.default_rng([seed, i, id("wander<k>.walk")])`. Every value the
walk takes in every run must lie in the parameter's declared range.

Everything is checked before any run starts, and a `SpecError` names the key
at fault: an unknown scenario, section or top-level key, a name that is not a
parameter of that FMU (an input, an output, a misspelling), a value of the
wrong type or outside the range the model description declares (a
distribution's bounds, and every value a normal distribution draws for the
campaign's runs), a malformed distribution, an unknown metric or a bad limit
in [criteria], a change of a parameter that is not tunable or at a time
outside [0, t_end], a wander of a parameter that is not tunable and Real, a
negative rate, a period that is not in (0, t_end], a walk that leaves the
parameter's range.

Draws are reproducible whatever executes them: the value of parameter `key`
in run `i` comes from its own generator, `numpy.random.default_rng([seed, i,
id(key)])` with `id` a hash of the key's name, so it depends on neither the
number of workers, nor the order of the runs, nor the other keys of the spec.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import pathlib
import tomllib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from fmpy import read_model_description

from . import metrics as M

#: The FMU of each section.
UNITS = {"plant": "TrackedVehiclePlant.fmu", "controller": "TrackedVehicleController.fmu",
         "estimator": "TrackedVehicleEstimator.fmu"}
TOP_KEYS = ["scenario", "runs", "seed", "t_end", "master", "plant", "controller", "estimator", "criteria", "change",
            "wander"]
#: The keys of one [[change]].
CHANGE_KEYS = ("parameter", "time", "value")
#: The keys of one [[wander]] (`period` optional).
WANDER_KEYS = ("parameter", "rate_std", "period")
MASTERS = ("ordered", "jacobi")
#: Parameters the campaign sets itself.
OWNED = {"plant.seed": "the campaign sets the noise seed (run i: seed + i); set the top-level `seed` instead"}
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
INT32_MAX = 2**31 - 1


class SpecError(ValueError):
    """A campaign specification that cannot be run; the message starts with
    the key at fault."""


# -- the FMUs' parameters ---------------------------------------------------


@dataclass(frozen=True)
class Variable:
    """A variable of a model description, as far as a campaign needs it."""

    name: str
    type: str
    causality: str
    variability: str
    min: float | int | None
    max: float | int | None
    #: the start value (None where the model description gives none)
    start: float | int | None = None


def _bound(value, type_):
    if value is None or value == "":
        return None
    return int(value) if type_ == "Integer" else float(value)


@lru_cache(maxsize=16)
def _read(path: str, mtime: float) -> dict[str, Variable]:
    md = read_model_description(path)
    return {v.name: _variable(v) for v in md.modelVariables}


def _variable(v) -> Variable:
    """An Enumeration is set as the Integer of its items' values (FMI 2.0: fmi2SetInteger), its
    range that of the item values."""
    if v.type == "Enumeration":
        values = [int(item.value) for item in v.declaredType.items]
        return Variable(v.name, "Integer", v.causality, v.variability, min(values), max(values))
    start = _bound(v.start, v.type) if v.type in ("Real", "Integer") else None
    return Variable(v.name, v.type, v.causality, v.variability, _bound(v.min, v.type), _bound(v.max, v.type), start)


def variables(fmus: pathlib.Path, unit: str) -> dict[str, Variable]:
    """The variables of a section's FMU in the folder `fmus`, by name."""
    path = pathlib.Path(fmus) / UNITS[unit]
    if not path.exists():
        raise SpecError(f"{unit}: {path.name} is not in {fmus} (build the FMUs first: scripts/build.sh)")
    return _read(str(path.resolve()), path.stat().st_mtime)


# -- distributions ---------------------------------------------------------


def _key_id(key: str) -> int:
    """A stable 64-bit number for a parameter's key (its generator's stream)."""
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")


@dataclass(frozen=True)
class Fixed:
    value: object

    def draw(self, rng):
        return self.value

    def to_json(self):
        return {"fixed": self.value}

    def __str__(self):
        return _fmt(self.value)


@dataclass(frozen=True)
class Uniform:
    low: float
    high: float

    def draw(self, rng):
        return float(rng.uniform(self.low, self.high))

    def to_json(self):
        return {"uniform": [self.low, self.high]}

    def __str__(self):
        return f"uniform [{_fmt(self.low)}, {_fmt(self.high)}]"


@dataclass(frozen=True)
class LogUniform:
    low: float
    high: float

    def draw(self, rng):
        return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))

    def to_json(self):
        return {"loguniform": [self.low, self.high]}

    def __str__(self):
        return f"loguniform [{_fmt(self.low)}, {_fmt(self.high)}]"


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float

    def draw(self, rng):
        return float(rng.normal(self.mean, self.std))

    def to_json(self):
        return {"normal": [self.mean, self.std]}

    def __str__(self):
        return f"normal (mean {_fmt(self.mean)}, std {_fmt(self.std)})"


@dataclass(frozen=True)
class Choice:
    values: tuple

    def draw(self, rng):
        return self.values[int(rng.integers(len(self.values)))]

    def to_json(self):
        return {"choice": list(self.values)}

    def __str__(self):
        return "choice of " + ", ".join(_fmt(v) for v in self.values)


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@dataclass(frozen=True)
class Parameter:
    """One parameter the spec sets: `unit.name` and its distribution."""

    unit: str
    name: str
    type: str
    dist: Fixed | Uniform | LogUniform | Normal | Choice

    @property
    def key(self) -> str:
        return f"{self.unit}.{self.name}"

    @property
    def drawn(self) -> bool:
        return not isinstance(self.dist, Fixed)


@dataclass(frozen=True)
class Change:
    """One [[change]]: the tunable parameter `unit.name` set during each run,
    at the time and to the value its two `Parameter`s draw (their `unit` is
    `change<k>`, so their keys are `change<k>.time` and
    `change<k>.<unit>.<name>`)."""

    unit: str
    name: str
    time: Parameter
    value: Parameter


@dataclass(frozen=True)
class Wander:
    """One [[wander]]: the tunable Real parameter `unit.name` on a random
    walk during each run (`scenarios.wander`), from `start` (the FMU's start
    value) unless the run or the scenario sets it, with the rate and the
    period its two `Parameter`s give (unit `wander<k>`, keys
    `wander<k>.<unit>.<name>.rate_std` and `wander<k>.period`)."""

    unit: str
    name: str
    start: float | None
    #: the parameter's declared range (None: unbounded), which the walk must keep within
    bounds: tuple
    rate_std: Parameter
    period: Parameter

    @property
    def walk_key(self) -> str:
        """The key of the generator of the walk's steps."""
        return f"{self.rate_std.unit}.walk"


# -- the spec ----------------------------------------------------------------


@dataclass
class Spec:
    """A validated campaign."""

    scenario: str
    runs: int
    seed: int
    t_end: float | None
    master: str
    parameters: list[Parameter]
    #: {metric: max allowed}
    criteria: dict[str, float]
    #: True where [criteria] was not given (the scenario's goals)
    default_criteria: bool
    has_estimator: bool
    #: the TOML text (empty for a spec given as a dict)
    text: str = ""
    #: where it was read from, for messages
    source: str = "spec"
    #: the [[change]] tables (their time and value are among `parameters`)
    changes: list[Change] = dataclasses.field(default_factory=list)
    #: the [[wander]] tables (their rate and period are among `parameters`)
    wanders: list[Wander] = dataclasses.field(default_factory=list)

    @property
    def metric_names(self) -> list[str]:
        return [m.name for m in M.metrics_for(self.has_estimator)]

    def noise_seed(self, run: int) -> int:
        return self.seed + run

    def draw(self, run: int) -> dict:
        """Run `run`'s value of every parameter the spec sets, by key, in
        the spec's order."""
        return {p.key: p.dist.draw(np.random.default_rng([self.seed, run, _key_id(p.key)])) if p.drawn else p.dist.value
                for p in self.parameters}

    def draw_all(self, runs=None) -> list[dict]:
        """Every run's values (runs 0 .. runs-1), each checked against the
        declared range of its parameter: a value outside it refuses the
        campaign before any run starts."""
        runs = self.runs if runs is None else runs
        table = {p.key: p for p in self.parameters}
        bounds = {p.key: self._bounds.get(p.key, (None, None)) for p in self.parameters if p.drawn}
        out = []
        for i in range(runs):
            values = self.draw(i)
            for key, (lo, hi) in bounds.items():
                v = values[key]
                if (lo is not None and v < lo) or (hi is not None and v > hi):
                    raise SpecError(f"{key}: run {i} draws {v:.6g}, outside the declared range {_range(lo, hi)} "
                                    f"of the parameter ({table[key].dist}); narrow the distribution")
            if self.wanders:
                self._check_walks(i, values)
            out.append(values)
        return out

    def _check_walks(self, run: int, values: dict):
        """Refuses the campaign where run `run`'s walks leave their parameters' declared ranges."""
        changes = self.run_scenario(values, run).changes
        for w in self.wanders:
            lo, hi = w.bounds
            walk = [c[3] for c in changes if c[1:3] == (w.unit, w.name)]
            low, high = min(walk, default=math.inf), max(walk, default=-math.inf)
            if (lo is not None and low < lo) or (hi is not None and high > hi):
                raise SpecError(f"{w.rate_std.key}: run {run}'s walk of {w.unit}.{w.name} reaches "
                                f"[{_fmt(low)}, {_fmt(high)}], outside the declared range {_range(lo, hi)} of the "
                                "parameter; lower the rate")

    def run_scenario(self, values: dict, run: int):
        """The scenario of run `run` from its values by key: the campaign's
        (`scenario_object`) with the run's [[change]]s and [[wander]]s as its
        `changes` (the section values are set apart, `overrides`)."""
        from tracked_fmus import scenarios as S

        scenario = self.scenario_object()
        if not self.changes and not self.wanders:
            return scenario
        scenario = dataclasses.replace(scenario, changes=list(scenario.changes) + self.scheduled(values))
        for w in self.wanders:
            start = values.get(f"{w.unit}.{w.name}", getattr(scenario, w.unit).get(w.name, w.start))
            rng = np.random.default_rng([self.seed, run, _key_id(w.walk_key)])
            scenario = S.wander(scenario, w.unit, w.name, values[w.rate_std.key], rng, values[w.period.key], start)
        return scenario

    def overrides(self, values: dict) -> dict[str, dict]:
        """{unit: {name: value}} from a run's values by key."""
        out: dict[str, dict] = {unit: {} for unit in UNITS}
        for p in self.parameters:
            if p.unit in UNITS:  # not the time or value of a change
                out[p.unit][p.name] = values[p.key]
        return out

    def scheduled(self, values: dict) -> list[tuple]:
        """The run's changes from its values by key: [(time, unit, name,
        value)], as `scenarios.Scenario.changes` takes them."""
        return [(values[c.time.key], c.unit, c.name, values[c.value.key]) for c in self.changes]

    def scenario_object(self):
        """The `scenarios.Scenario` the runs use (with `t_end` applied)."""
        from tracked_fmus import scenarios as S

        scenario = S.SCENARIOS[self.scenario]
        return dataclasses.replace(scenario, t_end=self.t_end) if self.t_end is not None else scenario

    def identity(self) -> dict:
        """What makes two specs the same campaign (the runs' values): all but
        `runs` (a campaign can be extended) and [criteria] (which only
        decides `passed`, recomputed from the stored metrics)."""
        definition = dataclasses.asdict(self.scenario_object())
        if not definition.get("changes"):
            # a scenario without changes is the campaign it was before scenarios could have them
            definition.pop("changes", None)
        return {"scenario": self.scenario, "scenario_definition": definition,
                "seed": self.seed, "master": self.master,
                "parameters": [{"key": p.key, **p.dist.to_json()} for p in self.parameters]}

    # bounds of each drawn parameter's variable, filled by `parse`
    _bounds: dict = dataclasses.field(default_factory=dict, repr=False)


def _range(lo, hi) -> str:
    return f"[{'-inf' if lo is None else _fmt(lo)}, {'inf' if hi is None else _fmt(hi)}]"


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_value(key: str, var: Variable, value, what: str = "") -> object:
    """A fixed value (or one of a choice) of the variable's type and range,
    converted to that type."""
    where = f" ({what})" if what else ""
    if var.type == "Real":
        if not _is_number(value):
            raise SpecError(f"{key}: {value!r}{where} is not a number (the parameter is Real)")
        value = float(value)
        if not math.isfinite(value):
            raise SpecError(f"{key}: {value}{where} is not finite")
    elif var.type == "Integer":
        if not isinstance(value, int) or isinstance(value, bool):
            raise SpecError(f"{key}: {value!r}{where} is not an integer (the parameter is Integer)")
    elif var.type == "Boolean":
        if not isinstance(value, bool):
            raise SpecError(f"{key}: {value!r}{where} is not true or false (the parameter is Boolean)")
        return value
    else:
        if not isinstance(value, str):
            raise SpecError(f"{key}: {value!r}{where} is not a string (the parameter is {var.type})")
        return value
    if (var.min is not None and value < var.min) or (var.max is not None and value > var.max):
        raise SpecError(f"{key}: {_fmt(value)}{where} is outside the declared range {_range(var.min, var.max)} "
                        f"of the parameter")
    return value


def _pair(key: str, kind: str, args, first: str, second: str) -> tuple[float, float]:
    if not isinstance(args, list) or len(args) != 2 or not all(_is_number(a) for a in args):
        raise SpecError(f"{key}: malformed distribution: {kind} takes [{first}, {second}], two numbers, got {args!r}")
    a, b = (float(x) for x in args)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SpecError(f"{key}: malformed distribution: {kind} [{a}, {b}] is not finite")
    return a, b


def _distribution(key: str, var: Variable, value):
    """The distribution (or fixed value) of one spec entry, checked."""
    if isinstance(value, dict):
        kinds = list(value)
        if len(kinds) != 1 or kinds[0] not in DISTRIBUTIONS:
            raise SpecError(f"{key}: malformed distribution {value!r}: expected one of uniform = [low, high], "
                            "normal = [mean, std], loguniform = [low, high], choice = [value, ...], or a fixed value")
        kind, args = kinds[0], value[kinds[0]]
        if kind == "choice":
            if not isinstance(args, list) or not args:
                raise SpecError(f"{key}: malformed distribution: choice takes a non-empty list of values, got {args!r}")
            return Choice(tuple(_check_value(key, var, v, "in choice") for v in args))
        if var.type != "Real":
            raise SpecError(f"{key}: {kind} draws real numbers but the parameter is {var.type}: "
                            "use a fixed value or choice = [...]")
        if kind == "normal":
            mean, std = _pair(key, kind, args, "mean", "std")
            if std < 0:
                raise SpecError(f"{key}: malformed distribution: normal std {std} is negative")
            return Normal(mean, std)
        low, high = _pair(key, kind, args, "low", "high")
        if low > high:
            raise SpecError(f"{key}: malformed distribution: {kind} low {low} is above high {high}")
        if kind == "loguniform" and low <= 0:
            raise SpecError(f"{key}: malformed distribution: loguniform needs 0 < low, got {low}")
        _check_value(key, var, low, f"{kind} low")
        _check_value(key, var, high, f"{kind} high")
        return Uniform(low, high) if kind == "uniform" else LogUniform(low, high)
    if isinstance(value, list):
        raise SpecError(f"{key}: a list is not a value: write choice = {value!r} to draw one of them")
    return Fixed(_check_value(key, var, value))


def _parameters(unit: str, table, fmus: pathlib.Path) -> list[Parameter]:
    if not isinstance(table, dict):
        raise SpecError(f"{unit}: expected a table [{unit}] of parameter = value, got {table!r}")
    known = variables(fmus, unit)
    out = []
    for name, value in table.items():
        key = f"{unit}.{name}"
        if key in OWNED:
            raise SpecError(f"{key}: {OWNED[key]}")
        var = known.get(name)
        if var is None:
            close = difflib.get_close_matches(name, [v.name for v in known.values() if v.causality == "parameter"], 3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise SpecError(f"{key}: {UNITS[unit]} has no parameter {name!r}{hint}")
        if var.causality != "parameter" or var.variability not in ("fixed", "tunable"):
            raise SpecError(f"{key}: is {'an' if var.causality[0] in 'aeiou' else 'a'} {var.causality} of "
                            f"{UNITS[unit]}, not a parameter: only parameters can be set")
        out.append(Parameter(unit, name, var.type, _distribution(key, var, value)))
    return out


def _tables(kind: str, tables, keys: tuple, required: tuple):
    """`(where, table)` of each [[kind]] table, `where` = "<kind><k>" (k = 1, 2, ...), each
    checked to hold only `keys` and every one of `required`."""
    has = ", ".join(keys) + ("" if required == keys else f" ({', '.join(k for k in keys if k not in required)} "
                                                         "optional)")
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise SpecError(f"{kind}: expected [[{kind}]] tables of {has}, got {tables!r}")
    for k, table in enumerate(tables, 1):
        where = f"{kind}{k}"
        for key in table:
            if key not in keys:
                raise SpecError(f"{where}.{key}: unknown key (a [[{kind}]] has: {has})")
        for key in required:
            if key not in table:
                raise SpecError(f"{where}.{key}: required (a [[{kind}]] has: {has})")
        yield where, table


def _changes(tables, fmus: pathlib.Path, has_estimator: bool, t_end: float) -> list[Change]:
    """The [[change]] tables, checked: each names a tunable parameter of a
    unit of the loop, with a time in [0, t_end] and a value in the
    parameter's declared range, fixed or drawn."""
    out = []
    for where, table in _tables("change", tables, CHANGE_KEYS, CHANGE_KEYS):
        target = table["parameter"]
        unit, name, var = _tunable(f"{where}.parameter", target, fmus, has_estimator)
        clock = Variable("time", "Real", "parameter", "fixed", 0.0, t_end)
        time = Parameter(where, "time", "Real", _distribution(f"{where}.time", clock, table["time"]))
        value = Parameter(where, target, var.type, _distribution(f"{where}.{target}", var, table["value"]))
        out.append(Change(unit, name, time, value))
    return out


def _wanders(tables, fmus: pathlib.Path, has_estimator: bool, t_end: float) -> list[Wander]:
    """The [[wander]] tables, checked: each names a tunable Real parameter
    of a unit of the loop, with a rate >= 0, fixed or drawn, and a fixed
    period in (0, t_end]."""
    from tracked_fmus.scenarios import WANDER_PERIOD_S

    out = []
    for where, table in _tables("wander", tables, WANDER_KEYS, ("parameter", "rate_std")):
        unit, name, var = _tunable(f"{where}.parameter", table["parameter"], fmus, has_estimator)
        if var.type != "Real":
            raise SpecError(f"{where}.parameter: {unit}.{name} is {var.type}: only a Real parameter can wander")
        rate = Variable("rate_std", "Real", "parameter", "fixed", 0.0, None)
        rate_std = Parameter(where, f"{unit}.{name}.rate_std", "Real",
                             _distribution(f"{where}.{unit}.{name}.rate_std", rate, table["rate_std"]))
        period = table.get("period", WANDER_PERIOD_S)
        if not _is_number(period) or not (0.0 < period <= t_end):
            raise SpecError(f"{where}.period: a fixed number of seconds in (0, t_end = {_fmt(t_end)}], "
                            f"got {period!r}")
        period = Parameter(where, "period", "Real", Fixed(float(period)))
        out.append(Wander(unit, name, var.start, (var.min, var.max), rate_std, period))
    return out


def _tunable(where: str, target, fmus: pathlib.Path, has_estimator: bool) -> tuple[str, str, Variable]:
    """`(unit, name, variable)` of the tunable parameter "<unit>.<name>" that a [[change]] or a
    [[wander]] names at `where`, checked."""
    unit, _, name = target.partition(".") if isinstance(target, str) else ("", "", "")
    if unit not in UNITS or not name:
        raise SpecError(f"{where}: expected \"<unit>.<name>\" with unit one of {', '.join(UNITS)}, got {target!r}")
    if unit == "estimator" and not has_estimator:
        raise SpecError(f"{where}: the scenario has no estimator in the loop")
    known = variables(fmus, unit)
    var = known.get(name)
    if var is None:
        raise SpecError(f"{where}: {UNITS[unit]} has no parameter {name!r}")
    if var.causality != "parameter" or var.variability != "tunable":
        what = f"a {var.variability} parameter" if var.causality == "parameter" else f"a {var.causality}"
        tunable = sorted(v.name for v in known.values() if v.causality == "parameter" and v.variability == "tunable")
        raise SpecError(f"{where}: {target} is {what} of {UNITS[unit]}, not a tunable parameter: only "
                        f"those can change during a run ({', '.join(tunable) or 'it has none'})")
    return unit, name, var


def parse(spec: str | dict, fmus: pathlib.Path, source: str = "spec") -> Spec:
    """A validated `Spec` from TOML text or an already parsed dict, against
    the model descriptions of the FMUs in `fmus`. Raises `SpecError`."""
    from tracked_fmus import scenarios as S

    text = spec if isinstance(spec, str) else ""
    if isinstance(spec, str):
        try:
            spec = tomllib.loads(spec)
        except tomllib.TOMLDecodeError as e:
            raise SpecError(f"{source}: not valid TOML: {e}") from None
    for key in spec:
        if key not in TOP_KEYS:
            raise SpecError(f"{key}: unknown key (a spec has: {', '.join(TOP_KEYS)})")
    name = spec.get("scenario")
    if not isinstance(name, str):
        raise SpecError(f"scenario: required, the name of a scenario (one of: {', '.join(S.SCENARIOS)})")
    if name not in S.SCENARIOS:
        close = difflib.get_close_matches(name, list(S.SCENARIOS), 1)
        raise SpecError(f"scenario: unknown scenario {name!r}"
                        + (f" (did you mean {close[0]}?)" if close else f" (known: {', '.join(S.SCENARIOS)})"))
    scenario = S.SCENARIOS[name]
    has_estimator = scenario.estimator is not None
    runs = spec.get("runs")
    if not isinstance(runs, int) or isinstance(runs, bool) or runs < 1:
        raise SpecError(f"runs: required, a whole number of runs >= 1, got {runs!r}")
    seed = spec.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SpecError(f"seed: a whole number >= 0, got {seed!r}")
    seed_max = variables(fmus, "plant")["seed"].max if "seed" in variables(fmus, "plant") else None
    if seed + runs - 1 > (INT32_MAX if seed_max is None else min(seed_max, INT32_MAX)):
        raise SpecError(f"seed: the last run's noise seed {seed + runs - 1} is beyond the plant's seed range")
    t_end = spec.get("t_end")
    if t_end is not None:
        if not _is_number(t_end) or not math.isfinite(t_end):
            raise SpecError(f"t_end: a number of seconds, got {t_end!r}")
        t_end = float(t_end)
        if t_end <= scenario.t_metrics:
            raise SpecError(f"t_end: {t_end} s leaves nothing to measure: the scenario's metrics start at "
                            f"t_metrics = {scenario.t_metrics} s")
    master = spec.get("master", "ordered")
    if master not in MASTERS:
        raise SpecError(f"master: {master!r}, expected one of {', '.join(MASTERS)}")
    parameters = []
    for unit in UNITS:
        if unit not in spec:
            continue
        if unit == "estimator" and not has_estimator:
            raise SpecError(f"estimator: the scenario {name} has no estimator in the loop")
        parameters += _parameters(unit, spec[unit], fmus)
    t_run = scenario.t_end if t_end is None else t_end
    changes = _changes(spec["change"], fmus, has_estimator, t_run) if "change" in spec else []
    for c in changes:
        parameters += [c.time, c.value]
    wanders = _wanders(spec["wander"], fmus, has_estimator, t_run) if "wander" in spec else []
    for w in wanders:
        parameters += [w.rate_std, w.period]
    names = {m.name for m in M.metrics_for(has_estimator)}
    if "criteria" in spec:
        table = spec["criteria"]
        if not isinstance(table, dict):
            raise SpecError(f"criteria: expected a table [criteria] of metric = max allowed, got {table!r}")
        criteria = {}
        for metric, limit in table.items():
            key = f"criteria.{metric}"
            if metric not in names:
                everything = {m.name for m in M.METRICS}
                why = " (the scenario has no estimator)" if metric in everything else ""
                raise SpecError(f"{key}: unknown metric{why}; known: {', '.join(sorted(names))}")
            if not _is_number(limit) or not math.isfinite(limit) or limit < 0:
                raise SpecError(f"{key}: the largest value allowed, a finite number >= 0, got {limit!r}")
            criteria[metric] = float(limit)
        default = False
    else:
        criteria, default = M.default_criteria(has_estimator), True
    result = Spec(name, runs, seed, t_end, master, parameters, criteria, default, has_estimator, text, source,
                  changes, wanders)
    for p in parameters:
        if p.unit in UNITS:
            var = variables(fmus, p.unit)[p.name]
            result._bounds[p.key] = (var.min, var.max)
    for c in changes:
        var = variables(fmus, c.unit)[c.name]
        result._bounds[c.time.key] = (0.0, t_run)
        result._bounds[c.value.key] = (var.min, var.max)
    for w in wanders:
        result._bounds[w.rate_std.key] = (0.0, None)
    return result


def load(path: pathlib.Path, fmus: pathlib.Path) -> Spec:
    """`parse` of a TOML file."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SpecError(f"{path}: cannot be read: {e.strerror}") from None
    return parse(text, fmus, source=str(path))
