"""A campaign: a base scenario, distributions over its fields, a seed, and what counts as a
successful run.

    campaign = Campaign(
        name="mass_error",
        scenario=replace(PAPER_EXAMPLE, duration=10.0),
        vary={"controller_mass_scale": Grid((0.8, 1.0, 1.2)),
              "initial_task_error[0]": Uniform(-0.1, 0.1)},
        samples=4, seed=1)
    len(campaign)            # 12 runs: 3 grid points x 4 random draws
    campaign.Scenario(5)     # run 5's scenario, drawn alone (the same as in the campaign)

Runs are numbered ``0 .. len - 1``: run ``i`` is grid point ``i // samples`` (the grids' values
crossed in the order of ``vary``, the last grid varying fastest) and random draw ``i % samples``
there; its random fields are drawn, in the order of ``vary``, from a Drake ``RandomGenerator``
seeded with :func:`~mm_drake.campaigns.distributions.RunSeed` ``(seed, i)``.

A campaign file (TOML or YAML) has the fields ``name``, ``seed``, ``samples``, ``scenario`` (a
table of scenario fields, or the name of a scenario file relative to the campaign file),
``vary`` (field path -> distribution), ``criteria``, ``budget`` and ``metrics``::

    name = "paper_mass_gain"
    seed = 2024
    samples = 40

    [scenario]
    robot = "pioneer"
    duration = 20.0
    q0 = [0.9, -0.4, 1.45, 0.25, -0.25]
    initial_task_error = [0.0, 0.0, 0.0]

    [vary]
    controller_mass_scale = {grid = [0.7, 0.85, 1.0, 1.15, 1.3]}
    natural_frequency = {grid = {low = 1.0, high = 6.0, num = 5}}
    "initial_task_error[0]" = {uniform = [-0.2, 0.2]}

    [criteria]
    position_tolerance = 0.01      # m
    angle_tolerance = 0.01         # rad
    settle_by = 10.0               # s: within tolerance from then on

    [budget]
    max_derivative_evaluations = 500000

Every error of a campaign file names the file and the field (``scenario.duration``,
``vary.q0[3]``, ``criteria.tau_limit``): an unknown field, a value of the wrong type, an empty
distribution, a value out of range.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from mm_drake.campaigns.distributions import (
    DistributionFromData,
    Grid,
    ParseFieldPath,
    RunSeed,
    SetField,
)
from mm_drake.files import (
    NONE_TEXT,
    AsNumber,
    DataFile,
    IsNumber,
    JsonText,
    UnknownField,
    WriteDataFile,
    WrongField,
)
from mm_drake.scenarios.scenario import (
    Scenario,
    ScenarioFromDict,
)
from mm_drake.validation import CheckedKeywords

__all__ = ["Budget", "CAMPAIGN_FIELDS", "Campaign", "Criteria", "EXTRA_METRICS",
           "LoadCampaign", "MAX_RUNS", "RunTask"]

#: The most runs a campaign may have (grid points x samples). Runs are made one at a time as
#: they are sent to the workers and the results stream to a file, so memory does not grow with
#: this number; the limit keeps a typo (``samples = 4000000000``) from starting a campaign that
#: no machine finishes (10⁹ runs of ~1 s are 30 years of one core, 11 days of 1000 cores).
MAX_RUNS = 10**9

#: Metrics a campaign may add to every run's record (``metrics = [...]``): name -> what.
EXTRA_METRICS = {
    "model_error_bound": "the bound on the posture error from the perturbed error dynamics "
                         "r̃̈ + s K_d r̃̇ + s K_p r̃ = (1 - s) d(t) of a controller whose masses and "
                         "inertias are s times the plant's (mm_drake.campaigns.metrics)",
}


def _Count(name, value, minimum, owner):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{owner}: {name} must be a whole number >= {minimum}; got {value!r}")
    return value


def _OptionalPositive(name, value, unit, owner, integer=False):
    if value is None:
        return None
    if integer:
        return _Count(name, value, 1, owner)
    if isinstance(value, bool) or not IsNumber(value) or not (
            math.isfinite(float(AsNumber(value))) and float(AsNumber(value)) > 0.0):
        raise ValueError(f"{owner}: {name} must be a number > 0 ({unit}) or {NONE_TEXT!r}; got "
                         f"{value!r}")
    return float(AsNumber(value))


@CheckedKeywords
@dataclass(frozen=True)
class Criteria:
    """What a successful run is. A run succeeds when it ends without failure and:

    - its posture error is within tolerance from ``settle_by`` [s] to the end (None: at the
      final sample): the position coordinates' (m) Euclidean norm <= ``position_tolerance``
      [m] and the angular coordinates' (rad) norm <= ``angle_tolerance`` [rad];
    - ``tau_limit`` (None, a number or one per actuator, in the actuators' SI units): every
      |τ_i| stays at or below it;
    - ``min_manipulability`` (None or a number): √det(B Bᵀ) stays at or above it;
    - ``min_joint_limit_margin`` [m or rad] (None or a number): every joint with limits in the
      robot's URDF stays at least this far inside them.
    """

    position_tolerance: float = 0.01
    angle_tolerance: float = 0.01
    settle_by: float | None = None
    tau_limit: object = None
    min_manipulability: float | None = None
    min_joint_limit_margin: float | None = None

    def __post_init__(self):
        owner = "criteria"
        for name in ("position_tolerance", "angle_tolerance"):
            object.__setattr__(self, name, _OptionalPositive(name, getattr(self, name), "m or "
                                                             "rad", owner))
            if getattr(self, name) is None:
                raise ValueError(f"{owner}: {name} must be a number > 0")
        object.__setattr__(self, "settle_by", _OptionalNonNegative(
            "settle_by", self.settle_by, "s", owner))
        object.__setattr__(self, "min_manipulability", _OptionalNonNegative(
            "min_manipulability", self.min_manipulability, "", owner))
        margin = self.min_joint_limit_margin
        if margin is not None:
            if isinstance(margin, bool) or not IsNumber(margin) or not math.isfinite(
                    float(AsNumber(margin))):
                raise ValueError(f"{owner}: min_joint_limit_margin must be a number (m or rad) "
                                 f"or {NONE_TEXT!r}; got {margin!r}")
            object.__setattr__(self, "min_joint_limit_margin", float(AsNumber(margin)))
        limit = self.tau_limit
        if limit is not None:
            values = limit if isinstance(limit, (list, tuple)) else [limit]
            if not values or not all(IsNumber(v) and not isinstance(v, bool)
                                     and float(AsNumber(v)) > 0.0 for v in values):
                raise ValueError(f"{owner}: tau_limit must be a number > 0, an array of numbers "
                                 f"> 0 (one per actuator) or {NONE_TEXT!r}; got {limit!r}")
            values = tuple(float(AsNumber(v)) for v in values)
            object.__setattr__(self, "tau_limit", values if isinstance(limit, (list, tuple))
                               else values[0])


def _OptionalNonNegative(name, value, unit, owner):
    if value is None:
        return None
    if isinstance(value, bool) or not IsNumber(value) or not (
            math.isfinite(float(AsNumber(value))) and float(AsNumber(value)) >= 0.0):
        unit = f" ({unit})" if unit else ""
        raise ValueError(f"{owner}: {name} must be a number >= 0{unit} or {NONE_TEXT!r}; got "
                         f"{value!r}")
    return float(AsNumber(value))


#: Default budget of derivative evaluations per run: that of ``mm-drake simulate`` (about 75
#: times what the 20 s Figure 2 run needs).
DEFAULT_MAX_DERIVATIVE_EVALUATIONS = 500_000


@CheckedKeywords
@dataclass(frozen=True)
class Budget:
    """What one run may use before it is stopped and recorded as failed (kind ``"budget"``):
    ``max_derivative_evaluations`` (None: no limit; deterministic, the default
    :data:`DEFAULT_MAX_DERIVATIVE_EVALUATIONS`) and ``max_wall_time`` [s] (None, the
    default: no limit; a wall-clock budget depends on the machine and its load, so a run near it
    may pass on one executor and fail on another)."""

    max_derivative_evaluations: int | None = DEFAULT_MAX_DERIVATIVE_EVALUATIONS
    max_wall_time: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "max_derivative_evaluations", _OptionalPositive(
            "max_derivative_evaluations", self.max_derivative_evaluations, "", "budget",
            integer=True))
        object.__setattr__(self, "max_wall_time", _OptionalPositive(
            "max_wall_time", self.max_wall_time, "s", "budget"))


@CheckedKeywords
@dataclass(frozen=True)
class RunTask:
    """One run of a campaign, as sent to a worker: plain data (it pickles)."""

    index: int
    seed: int
    parameters: dict
    scenario: Scenario
    criteria: Criteria
    budget: Budget
    metrics: tuple = ()


@CheckedKeywords
@dataclass(frozen=True)
class Campaign:
    """A scenario and distributions over its fields (see the module docstring).

    Fields: ``name``, ``scenario`` (the base :class:`~mm_drake.scenarios.scenario.Scenario`),
    ``vary`` (field path -> distribution, in order), ``samples`` (random draws per grid point,
    >= 1), ``seed`` (>= 0), ``criteria`` (:class:`Criteria`), ``budget`` (:class:`Budget`),
    ``metrics`` (names from :data:`EXTRA_METRICS`).
    """

    name: str = "campaign"
    scenario: Scenario = field(default_factory=Scenario)
    vary: dict = field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    criteria: Criteria = field(default_factory=Criteria)
    budget: Budget = field(default_factory=Budget)
    metrics: tuple = ()

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"campaign: name must be a non-empty string; got {self.name!r}")
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f"campaign: scenario must be a Scenario; got "
                             f"{type(self.scenario).__name__}")
        _Count("samples", self.samples, 1, "campaign")
        _Count("seed", self.seed, 0, "campaign")
        if not isinstance(self.vary, dict):
            raise ValueError(f"campaign: vary must be a mapping of field path -> distribution; "
                             f"got {self.vary!r}")
        vary = {}
        for path, distribution in self.vary.items():
            try:
                ParseFieldPath(path)
                vary[path] = DistributionFromData(distribution)
            except ValueError as err:
                raise ValueError(f"campaign: vary {path!r}: {err}") from None
        object.__setattr__(self, "vary", vary)
        sizes = self._GridSizes()
        runs = self.samples * math.prod(sizes)
        if runs > MAX_RUNS:
            grid = " x ".join(str(n) for n in sizes)
            raise ValueError(
                f"campaign: {runs:.3g} runs (samples {self.samples}"
                f"{f' x grid points {grid}' if sizes else ''}) is more than MAX_RUNS = "
                f"{MAX_RUNS:.0e}; lower samples or the grids' sizes, or split the study into "
                "several campaigns")
        metrics = tuple(self.metrics)
        for name in metrics:
            if name not in EXTRA_METRICS:
                raise ValueError(f"campaign: unknown metric {name!r}; the extra metrics are "
                                 f"{list(EXTRA_METRICS)}")
        object.__setattr__(self, "metrics", metrics)
        if self.scenario.log_period is None:
            raise ValueError("campaign: the scenario's log_period must be a number: a run's "
                             "metrics (peaks, settling time) are computed from its logged "
                             "samples")
        if self.criteria.settle_by is not None and self.criteria.settle_by > (
                self.scenario.duration):
            raise ValueError(f"campaign: criteria settle_by = {self.criteria.settle_by:g} s is "
                             f"after the end of the run (duration {self.scenario.duration:g} s)")
        # Every varied path must lead somewhere in the base scenario, with a value of the
        # distribution's kind: build the first grid point's scenario with examples.
        for path, distribution in self.vary.items():
            try:
                Scenario(**SetField(self.scenario.AsDict(), path, distribution.Example()))
            except ValueError as err:
                raise ValueError(f"campaign: vary {path!r}: {err}") from None

    # ---- the runs -------------------------------------------------------------------------
    def GridPaths(self) -> list:
        return [path for path, d in self.vary.items() if isinstance(d, Grid)]

    def GridPoints(self) -> list:
        """The grid points: dicts path -> value, the last grid varying fastest (a list of
        every point: see :meth:`GridPoint` for one)."""
        grids = [(path, d.values) for path, d in self.vary.items() if isinstance(d, Grid)]
        return [dict(zip([p for p, _ in grids], point))
                for point in itertools.product(*[values for _, values in grids])]

    def GridPoint(self, point: int) -> dict:
        """Grid point number ``point`` (path -> value; the order of :meth:`GridPoints`, the
        last grid varying fastest), computed alone."""
        grids = [(path, d.values) for path, d in self.vary.items() if isinstance(d, Grid)]
        values = {}
        for path, grid_values in reversed(grids):
            point, k = divmod(point, len(grid_values))
            values[path] = grid_values[k]
        return {path: values[path] for path, _ in grids}

    def _GridSizes(self) -> list:
        return [len(d.values) for d in self.vary.values() if isinstance(d, Grid)]

    def __len__(self) -> int:
        return self.samples * math.prod(self._GridSizes())

    def Parameters(self, index: int) -> dict:
        """The varied fields' values of run ``index`` (path -> value, in the order of
        ``vary``)."""
        from pydrake.common import RandomGenerator

        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(self):
            raise ValueError(f"campaign {self.name!r}: run index must be in [0, {len(self)}); "
                             f"got {index!r}")
        grid_point = self.GridPoint(index // self.samples)
        generator = RandomGenerator(RunSeed(self.seed, index))
        values = {}
        for path, distribution in self.vary.items():
            if isinstance(distribution, Grid):
                values[path] = grid_point[path]
            else:
                values[path] = distribution.Sample(generator)
        return values

    def Scenario(self, index: int, parameters: dict | None = None) -> Scenario:
        """Run ``index``'s scenario (the base with the varied fields set).

        Raises:
            ValueError: the drawn values make an invalid scenario (e.g. a negative mass scale
                from a normal distribution); a campaign records such a run as failed.
        """
        parameters = self.Parameters(index) if parameters is None else parameters
        data = self.scenario.AsDict()
        for path, value in parameters.items():
            data = SetField(data, path, value)
        return Scenario(**data)

    def Task(self, index: int) -> RunTask:
        """What a worker needs for run ``index``. The scenario is built by the worker (from
        the base and the parameters), so that an invalid draw is a recorded failure."""
        return RunTask(index=index, seed=RunSeed(self.seed, index),
                       parameters=self.Parameters(index), scenario=self.scenario,
                       criteria=self.criteria, budget=self.budget, metrics=self.metrics)

    # ---- as data --------------------------------------------------------------------------
    def AsData(self) -> dict:
        """The campaign as plain data (what a campaign file holds)."""
        return {
            "name": self.name, "seed": self.seed, "samples": self.samples,
            "scenario": self.scenario.AsDict(),
            "vary": {path: d.AsData() for path, d in self.vary.items()},
            "criteria": {f.name: getattr(self.criteria, f.name) for f in fields(Criteria)},
            "budget": {f.name: getattr(self.budget, f.name) for f in fields(Budget)},
            "metrics": list(self.metrics),
        }

    def Fingerprint(self) -> str:
        """SHA-256 of the campaign's canonical JSON: two campaigns with the same fingerprint
        make the same runs (a results folder is resumed only by its own campaign)."""
        text = JsonText(self.AsData(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def Save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the campaign as a TOML or YAML file (by the ending); :func:`LoadCampaign`
        reads back an equal campaign."""
        return WriteDataFile(path, self.AsData(), "campaign file",
                             header=f"campaign {self.name!r}: {len(self)} runs")

    def Replace(self, **changes) -> Campaign:
        """A copy with fields replaced (``dataclasses.replace``; an unknown field is an
        :class:`~mm_drake.validation.UnknownArgumentError` listing the fields)."""
        return replace(self, **changes)


# ---- campaign files ------------------------------------------------------------------------

#: The fields of a campaign file and what each holds.
CAMPAIGN_FIELDS = {
    "name": "a string",
    "seed": "a whole number >= 0",
    "samples": "a whole number >= 1 (random draws per grid point)",
    "scenario": "a table of scenario fields, or a scenario file's name",
    "vary": "a table: field path -> distribution",
    "criteria": "a table: " + ", ".join(f.name for f in fields(Criteria)),
    "budget": "a table: " + ", ".join(f.name for f in fields(Budget)),
    "metrics": "an array of names: " + ", ".join(EXTRA_METRICS),
}


def _Table(where, name, value):
    if not isinstance(value, dict):
        raise WrongField(where, name, CAMPAIGN_FIELDS[name], value)
    return value


def _NoneText(value):
    return None if isinstance(value, str) and value.strip().lower() == NONE_TEXT else value


def CampaignFromDict(data: dict, where: str = "campaign",
                     folder: str | os.PathLike[str] | None = None) -> Campaign:
    """The campaign a mapping read from a file describes (see the module docstring); ``where``
    prefixes every message, ``folder`` is where relative file names are looked for."""
    for name in data:
        if name not in CAMPAIGN_FIELDS:
            raise UnknownField(where, name, CAMPAIGN_FIELDS)
    kwargs = {}
    if "name" in data:
        if not isinstance(data["name"], str) or not data["name"].strip():
            raise ValueError(f"{where}: field 'name' must be a non-empty string; got "
                             f"{data['name']!r}")
        kwargs["name"] = data["name"]
    for name in ("seed", "samples"):
        if name in data:
            value = data[name]
            minimum = 0 if name == "seed" else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise WrongField(where, name, CAMPAIGN_FIELDS[name], value)
            kwargs[name] = value
    scenario = data.get("scenario", {})
    if isinstance(scenario, str):
        from mm_drake.scenarios.scenario import LoadScenario

        path = Path(scenario).expanduser()
        if folder is not None and not path.is_absolute():
            path = Path(folder) / path
        try:
            kwargs["scenario"] = LoadScenario(path)
        except ValueError as err:
            raise ValueError(f"{where}: field 'scenario': {err}") from None
    else:
        if not isinstance(scenario, dict):
            raise WrongField(where, "scenario", CAMPAIGN_FIELDS["scenario"], scenario)
        try:
            kwargs["scenario"] = ScenarioFromDict(scenario, where="", folder=folder)
        except ValueError as err:
            raise _Scoped(where, "scenario", err) from None
    vary = {}
    for path, value in _Table(where, "vary", data.get("vary", {})).items():
        try:
            ParseFieldPath(path)
            vary[path] = DistributionFromData(value)
        except ValueError as err:
            raise ValueError(f"{where}: field 'vary.{path}': {err}") from None
    kwargs["vary"] = vary
    for name, cls in (("criteria", Criteria), ("budget", Budget)):
        table = _Table(where, name, data.get(name, {}))
        known = [f.name for f in fields(cls)]
        for key in table:
            if key not in known:
                raise UnknownField(where, key, known, prefix=f"{name}.")
        try:
            kwargs[name] = cls(**{k: _NoneText(v) for k, v in table.items()})
        except ValueError as err:
            raise ValueError(f"{where}: field '{name}.{_FirstWord(err, name)}': "
                             f"{err}") from None
    if "metrics" in data:
        metrics = data["metrics"]
        if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
            raise ValueError(f"{where}: field 'metrics' must be {CAMPAIGN_FIELDS['metrics']}; "
                             f"got {metrics!r}")
        for m in metrics:
            if m not in EXTRA_METRICS:
                raise ValueError(f"{where}: field 'metrics': unknown metric {m!r}; known: "
                                 f"{list(EXTRA_METRICS)}")
        kwargs["metrics"] = tuple(metrics)
    try:
        return Campaign(**kwargs)
    except ValueError as err:
        message = str(err)
        for path in vary:
            if f"vary {path!r}" in message:
                raise ValueError(f"{where}: field 'vary.{path}': "
                                 f"{message.split(': ', 2)[-1]}") from None
        raise ValueError(f"{where}: {message}") from None


def _FirstWord(err, owner) -> str:
    """The field an error of ``owner`` ("criteria: settle_by must ...") names."""
    text = str(err)
    prefix = f"{owner}: "
    if text.startswith(prefix):
        return text[len(prefix):].split(" ", 1)[0]
    return "?"


def _Scoped(where, table, err) -> ValueError:
    """A scenario error ("": field 'duration' must ...) as the campaign's ('scenario.duration')."""
    text = str(err)
    if text.startswith(": "):
        text = text[2:]
    for quote in ("'", '"'):
        marker = f"field {quote}"
        if text.startswith(marker) or f"unknown {marker}" in text:
            text = text.replace(marker, f"field {quote}{table}.", 1)
            break
    else:
        text = f"field {table!r}: {text}"
    return ValueError(f"{where}: {text}")


def LoadCampaign(path: str | os.PathLike[str]) -> Campaign:
    """The campaign of a TOML or YAML campaign file (see the module docstring).

    Raises:
        ValueError: naming the file and the field that is wrong.
    """
    file = DataFile.Read(path, "campaign file")
    return CampaignFromDict(file.data, where=file.where, folder=file.folder)
