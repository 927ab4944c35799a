"""What a tuning study is: the manoeuvre, the objective's settings, the search space, the start.

All of it is read from a TOML file the user can copy and edit (the packaged default is
`usv_salvage/data/tuning.toml`, which documents every field). Each part is a frozen, validated
dataclass: a bad value fails here with the field's name, never later as a NaN in a study.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.errors import ParameterError, read_toml_file
from usv_salvage.params import (
    GAIN_NAMES,
    PAPER_SIM,
    ControllerGains,
    Vessel,
    check_finite,
    check_positive,
    check_range,
)
from usv_salvage.scenarios.fields import Section

SCALES = ("log", "linear")
INTEGRAL_FROM = ("start", "reach")
TARGET_TRANSFORMS = ("log", "none")


@dataclass(frozen=True)
class Manoeuvre:
    """The tuning manoeuvre: from rest, at t = 0 the desired speed steps from 0 to
    `speed_step_mps` and the desired heading from `initial_heading_rad` to
    `initial_heading_rad + heading_step_rad`; simulated for `duration_cap_s`."""

    speed_step_mps: float = 1.0
    heading_step_rad: float = 0.5
    initial_heading_rad: float = 0.0
    duration_cap_s: float = 100.0
    dt_control_s: float = 0.1
    plant_substep_s: float = 0.02

    def __post_init__(self) -> None:
        where = "tuning.manoeuvre"
        for name in ("speed_step_mps", "heading_step_rad"):
            value = check_finite(where, name, getattr(self, name))
            if value == 0.0:  # the rise time is a fraction of the step: a zero step has none
                raise ParameterError(name, value, "a non-zero step", where)
        check_range(where, "heading_step_rad", self.heading_step_rad, -math.pi, math.pi)
        check_finite(where, "initial_heading_rad", self.initial_heading_rad)
        check_positive(where, "duration_cap_s", self.duration_cap_s)
        check_positive(where, "dt_control_s", self.dt_control_s)
        check_positive(where, "plant_substep_s", self.plant_substep_s)
        if self.plant_substep_s > self.dt_control_s:
            raise ParameterError("plant_substep_s", self.plant_substep_s,
                                 f"<= dt_control_s = {self.dt_control_s}", where)
        if self.duration_cap_s < 10.0 * self.dt_control_s:
            raise ParameterError("duration_cap_s", self.duration_cap_s,
                                 f">= 10 control periods ({10.0 * self.dt_control_s} s)", where)


@dataclass(frozen=True)
class ObjectiveSettings:
    """Weights and definitions of J_c (eq. 24); see `tuning.objective` for the formula.

    w1 multiplies the integral of |u~| (m), w2 the integral of |psi~| (rad s), w3 and w4 the rise
    times (s). With w1 = 1 / speed step and w2 = 1 / heading step every term is in seconds.
    """

    w1_s_per_m: float = 1.0
    w2_per_rad: float = 2.0
    w3: float = 1.0
    w4: float = 1.0
    rise_fractions: tuple[float, float] = (0.1, 0.9)
    reach_band_fraction: float = 0.02
    settle_window_s: float = 5.0
    integral_from: str = "start"
    hold_window_s: float = 10.0
    hold_band_fraction: float = 0.1
    penalty: float = 1000.0

    def __post_init__(self) -> None:
        where = "tuning.objective"
        for name in ("w1_s_per_m", "w2_per_rad", "w3", "w4"):
            value = check_finite(where, name, getattr(self, name))
            if value < 0.0:
                raise ParameterError(name, value, "a weight >= 0", where)
        if len(self.rise_fractions) != 2:
            raise ParameterError("rise_fractions", self.rise_fractions, "two fractions [low, high]", where)
        lo = check_range(where, "rise_fractions[0]", self.rise_fractions[0], 0.0, 1.0)
        hi = check_range(where, "rise_fractions[1]", self.rise_fractions[1], 0.0, 1.0)
        if not lo < hi:
            raise ParameterError("rise_fractions", self.rise_fractions, "low < high", where)
        object.__setattr__(self, "rise_fractions", (lo, hi))
        band = check_finite(where, "reach_band_fraction", self.reach_band_fraction)
        if not 0.0 < band < 1.0:
            raise ParameterError("reach_band_fraction", band, "a fraction in (0, 1)", where)
        check_positive(where, "settle_window_s", self.settle_window_s)
        check_positive(where, "hold_window_s", self.hold_window_s)
        hold = check_finite(where, "hold_band_fraction", self.hold_band_fraction)
        if not 0.0 < hold < 1.0:
            raise ParameterError("hold_band_fraction", hold, "a fraction in (0, 1)", where)
        if self.integral_from not in INTEGRAL_FROM:
            raise ParameterError("integral_from", self.integral_from, f"one of {list(INTEGRAL_FROM)}", where)
        check_positive(where, "penalty", self.penalty)


@dataclass(frozen=True)
class GainSpace:
    """Bounds of the six gains (eq. 25 order) and how each is mapped onto the unit cube.

    The optimiser works in the unit cube [0, 1]^6: "log" maps u to lo (hi / lo)^u (gains spanning
    decades, which the isotropic kernel of eq. 27 then treats evenly), "linear" to lo + (hi - lo) u.
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    scale: tuple[str, ...]

    def __post_init__(self) -> None:
        where = "tuning.bounds"
        for values, what in ((self.lower, "lower"), (self.upper, "upper"), (self.scale, "scale")):
            if len(values) != len(GAIN_NAMES):
                raise ParameterError(what, values, f"{len(GAIN_NAMES)} entries in {GAIN_NAMES} order", where)
        for name, lo, hi, sc in zip(GAIN_NAMES, self.lower, self.upper, self.scale, strict=True):
            check_bound(name, lo, hi, sc, where)
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))

    @classmethod
    def from_mapping(cls, bounds: Mapping[str, Any], scale: Mapping[str, str] | str = "log",
                     where: str = "tuning.bounds") -> GainSpace:
        """`bounds` = {gain name: [lower, upper]}; `scale` = one scale for all or a name -> scale map."""
        unknown = sorted(set(bounds) - set(GAIN_NAMES))
        if unknown:
            raise ParameterError(unknown[0], bounds[unknown[0]], f"one of {list(GAIN_NAMES)}", where)
        lower, upper, scales = [], [], []
        for name in GAIN_NAMES:
            if name not in bounds:
                raise ParameterError(name, None, "[lower, upper] (every gain needs bounds)", where)
            pair = bounds[name]
            if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise ParameterError(name, pair, "a pair [lower, upper]", where)
            sc = scale if isinstance(scale, str) else scale.get(name, "log")
            check_bound(name, pair[0], pair[1], sc, where)
            lower.append(float(pair[0]))
            upper.append(float(pair[1]))
            scales.append(sc)
        return cls(tuple(lower), tuple(upper), tuple(scales))

    @property
    def dim(self) -> int:
        return len(GAIN_NAMES)

    def to_gains_array(self, unit: Any) -> np.ndarray:
        """Gains (eq. 25 order) of a point of the unit cube; clipped so rounding never leaves the bounds."""
        u = np.clip(np.asarray(unit, dtype=float).reshape(self.dim), 0.0, 1.0)
        lo = np.array(self.lower)
        hi = np.array(self.upper)
        out = np.empty(self.dim)
        for i, sc in enumerate(self.scale):
            if sc == "log":
                out[i] = math.exp(math.log(lo[i]) + u[i] * (math.log(hi[i]) - math.log(lo[i])))
            else:
                out[i] = lo[i] + u[i] * (hi[i] - lo[i])
        # Ten significant digits: the gains file then reads 50.0, not 49.99999999999997 (exp/log
        # round-off); the rounded gains are what gets evaluated and recorded.
        out = np.array([float(f"{v:.10g}") for v in out])
        return np.clip(out, lo, hi)

    def to_gains(self, unit: Any) -> ControllerGains:
        return ControllerGains.from_array(self.to_gains_array(unit))

    def to_unit(self, gains: ControllerGains) -> np.ndarray:
        """The unit-cube point of `gains`; a gain outside its bounds is an error."""
        values = gains.as_array()
        u = np.empty(self.dim)
        for i, (name, lo, hi, sc) in enumerate(zip(GAIN_NAMES, self.lower, self.upper, self.scale,
                                                   strict=True)):
            v = float(values[i])
            if not lo <= v <= hi:
                raise ParameterError(name, v, f"a gain within its bounds [{lo}, {hi}]", "tuning.start")
            u[i] = (math.log(v / lo) / math.log(hi / lo)) if sc == "log" else (v - lo) / (hi - lo)
        return np.clip(u, 0.0, 1.0)

    def contains(self, gains: ControllerGains) -> bool:
        values = gains.as_array()
        return bool(np.all(values >= np.array(self.lower)) and np.all(values <= np.array(self.upper)))


def check_bound(name: str, lo: Any, hi: Any, scale: str, where: str = "tuning.bounds") -> None:
    """One gain's bounds: finite, >= 0 (gains of eqs. 21-22 are non-negative), lower < upper,
    lower > 0 on a log scale."""
    for value, side in ((lo, "lower"), (hi, "upper")):
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
            raise ParameterError(name, value, f"a number as the {side} bound", where)
        if not math.isfinite(float(value)):
            raise ParameterError(name, [lo, hi], f"a finite {side} bound", where)
        if float(value) < 0.0:
            raise ParameterError(name, [lo, hi], f"a {side} bound >= 0 (gains are non-negative)", where)
    if not float(lo) < float(hi):
        raise ParameterError(name, [lo, hi], "lower bound < upper bound", where)
    if scale not in SCALES:
        raise ParameterError(name, scale, f"a scale in {list(SCALES)}", f"{where} (scale)")
    if scale == "log" and float(lo) <= 0.0:
        raise ParameterError(name, [lo, hi], "a lower bound > 0 on a log scale (or scale = \"linear\")",
                             where)


@dataclass(frozen=True)
class OptimizerSettings:
    """Bayesian optimiser: GP with ConstantKernel * RBF (eq. 27), Expected Improvement (eqs. 28-29)."""

    evaluations: int = 60
    init_points: int = 5
    xi: float = 0.01
    patience: int = 25
    tol_rel: float = 1e-3
    length_scale: float = 0.3
    length_scale_bounds: tuple[float, float] = (0.1, 10.0)
    signal_variance_bounds: tuple[float, float] = (1e-3, 1e3)
    gp_alpha: float = 1e-6
    gp_restarts: int = 3
    acq_random_points: int = 5000
    acq_starts: int = 3
    target_transform: str = "log"
    seed: int = 0

    def __post_init__(self) -> None:
        where = "tuning.optimizer"
        for name, minimum in (("evaluations", 1), ("init_points", 0), ("patience", 1), ("gp_restarts", 0),
                              ("acq_random_points", 1), ("acq_starts", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
                raise ParameterError(name, value, f"a whole number >= {minimum}", where)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ParameterError("seed", self.seed, "a whole number >= 0", where)
        check_finite(where, "xi", self.xi)
        if self.xi < 0.0:
            raise ParameterError("xi", self.xi, "a number >= 0", where)
        check_finite(where, "tol_rel", self.tol_rel)
        if self.tol_rel < 0.0:
            raise ParameterError("tol_rel", self.tol_rel, "a number >= 0", where)
        check_positive(where, "length_scale", self.length_scale)
        check_positive(where, "gp_alpha", self.gp_alpha)
        for name in ("length_scale_bounds", "signal_variance_bounds"):
            pair = getattr(self, name)
            if (len(pair) != 2 or not all(isinstance(v, int | float) and math.isfinite(v) and v > 0
                                          for v in pair) or not pair[0] < pair[1]):
                raise ParameterError(name, pair, "[lower, upper] with 0 < lower < upper", where)
        if not self.length_scale_bounds[0] <= self.length_scale <= self.length_scale_bounds[1]:
            raise ParameterError("length_scale", self.length_scale, "within length_scale_bounds", where)
        if self.target_transform not in TARGET_TRANSFORMS:
            raise ParameterError("target_transform", self.target_transform,
                                 f"one of {list(TARGET_TRANSFORMS)}", where)


@dataclass(frozen=True)
class BoatRelative:
    """A study written in the boat's units ([boat_relative], see `tuning.scaling`): the speed step
    as a fraction of top speed, the duration cap in the boat's time constants, bounds and start
    in units of the boat's gain scales; w1 / w2 = 1 / step unless the file gives them."""

    space: GainSpace
    start: ControllerGains
    speed_step_fraction: float = 0.3
    duration_time_constants: float = 10.0
    derive_w1: bool = True
    derive_w2: bool = True

    def __post_init__(self) -> None:
        where = "tuning.boat_relative"
        frac = check_finite(where, "speed_step_fraction", self.speed_step_fraction)
        if not 0.0 < frac <= 1.0:
            raise ParameterError("speed_step_fraction", frac, "a fraction of the top speed in (0, 1]", where)
        check_positive(where, "duration_time_constants", self.duration_time_constants)
        self.space.to_unit(self.start)


@dataclass(frozen=True)
class TuningConfig:
    """A whole tuning study; `source` says where it was read from.

    `plant`: what the manoeuvre drives (any `sim.Plant`, e.g. a user's own simulator); None = the
    vessel model itself. The controller is always built for `vessel`. `relative` / `scales`: a
    boat-relative study and the scales it was resolved with for this vessel (`for_vessel`)."""

    vessel: Vessel = PAPER_SIM
    manoeuvre: Manoeuvre = field(default_factory=Manoeuvre)
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    space: GainSpace = field(default_factory=lambda: default_config().space)
    start: ControllerGains = field(default_factory=lambda: default_config().start)
    optimizer: OptimizerSettings = field(default_factory=OptimizerSettings)
    source: str = "<python>"
    plant: Any = None
    relative: BoatRelative | None = None
    scales: Any = None

    def __post_init__(self) -> None:
        for name in ("settle_window_s", "hold_window_s"):
            window = getattr(self.objective, name)
            if self.manoeuvre.duration_cap_s <= window:
                raise ParameterError("duration_cap_s", self.manoeuvre.duration_cap_s,
                                     f"> objective.{name} = {window}", "tuning.manoeuvre")
        self.space.to_unit(self.start)  # the starting gains must lie inside the bounds

    def replace(self, **changes: Any) -> TuningConfig:
        import dataclasses

        return dataclasses.replace(self, **changes)

    def with_optimizer(self, **changes: Any) -> TuningConfig:
        import dataclasses

        return self.replace(optimizer=dataclasses.replace(self.optimizer, **changes))

    def for_vessel(self, vessel: Vessel, plant: Any = None) -> TuningConfig:
        """The same study for another vessel (and plant): a boat-relative study is resolved
        again for it; an absolute one keeps its numbers."""
        if plant is not None:
            from usv_salvage.sim import check_plant

            check_plant(plant)
        if self.relative is None:
            return self.replace(vessel=vessel, plant=plant)
        return resolve_boat_relative(self.relative, vessel, self.manoeuvre, self.objective,
                                     self.optimizer, self.source, plant)


def resolve_boat_relative(rel: BoatRelative, vessel: Vessel, manoeuvre: Manoeuvre,
                          objective: ObjectiveSettings, optimizer: OptimizerSettings, source: str,
                          plant: Any = None) -> TuningConfig:
    """The absolute study of `rel` for `vessel` (see `tuning.scaling`)."""
    import dataclasses

    from usv_salvage.tuning.scaling import from_boat_units, gain_scales

    sc = gain_scales(vessel, rel.speed_step_fraction, manoeuvre.heading_step_rad)
    cap = (rel.duration_time_constants * sc.time_constant_s + objective.settle_window_s
           + objective.hold_window_s)
    cap = max(cap, 10.0 * manoeuvre.dt_control_s)
    man = dataclasses.replace(manoeuvre, speed_step_mps=float(f"{sc.speed_step_mps:.6g}"),
                              duration_cap_s=float(f"{cap:.4g}"))
    obj = objective
    if rel.derive_w1:
        obj = dataclasses.replace(obj, w1_s_per_m=1.0 / man.speed_step_mps)
    if rel.derive_w2:
        obj = dataclasses.replace(obj, w2_per_rad=1.0 / abs(man.heading_step_rad))
    lower = from_boat_units(np.array(rel.space.lower), sc)
    upper = from_boat_units(np.array(rel.space.upper), sc)
    space = GainSpace(tuple(float(f"{v:.6g}") for v in lower), tuple(float(f"{v:.6g}") for v in upper),
                      rel.space.scale)
    start_abs = np.clip(from_boat_units(rel.start.as_array(), sc), space.lower, space.upper)
    start = ControllerGains.from_array(np.array([float(f"{v:.6g}") for v in start_abs]))
    start = ControllerGains.from_array(np.clip(start.as_array(), space.lower, space.upper))
    return TuningConfig(vessel=vessel, manoeuvre=man, objective=obj, space=space, start=start,
                        optimizer=optimizer, source=source, plant=plant, relative=rel, scales=sc)


DEFAULT_TUNING_FILE = "tuning.toml"
BOAT_TUNING_FILE = "tuning-boat.toml"


def default_config_path() -> Path:
    return Path(str(resources.files("usv_salvage") / "data" / DEFAULT_TUNING_FILE))


def boat_config_path() -> Path:
    """The packaged boat-relative study (what `tune --boat` and `onboard` use by default)."""
    return Path(str(resources.files("usv_salvage") / "data" / BOAT_TUNING_FILE))


_DEFAULT: TuningConfig | None = None


def default_config() -> TuningConfig:
    """The packaged study (data/tuning.toml), read once."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_tuning_config(default_config_path())
    return _DEFAULT


def load_tuning_config(path: str | Path | None = None) -> TuningConfig:
    """Read a tuning file (default: the packaged data/tuning.toml)."""
    path = default_config_path() if path is None else Path(path)
    return parse_tuning_config(read_toml_file(path), str(path))


def parse_tuning_config(data: Mapping[str, Any], source: str) -> TuningConfig:
    from usv_salvage.scenarios.base import read_vessel  # one reader of [vessel] for every file

    root = Section(data, source)
    root.raw("description", "")
    vessel = read_vessel(root.section("vessel", {}))

    relative = "boat_relative" in data
    sec = root.section("manoeuvre", {})
    man_fields = Manoeuvre.__dataclass_fields__
    if relative:
        for key in ("speed_step_mps", "duration_cap_s"):
            if sec.has(key):
                raise sec.error(key, "not used by a [boat_relative] study (it derives the speed step "
                                "and the duration from the boat: speed_step_fraction, "
                                "duration_time_constants)")
    manoeuvre = Manoeuvre(**{k: sec.number(k, man_fields[k].default) for k in man_fields})
    sec.finish()
    obj_given = data.get("objective", {}) if isinstance(data.get("objective", {}), Mapping) else {}

    sec = root.section("objective", {})
    d = ObjectiveSettings()
    objective = ObjectiveSettings(
        w1_s_per_m=sec.number("w1_s_per_m", d.w1_s_per_m),
        w2_per_rad=sec.number("w2_per_rad", d.w2_per_rad),
        w3=sec.number("w3", d.w3),
        w4=sec.number("w4", d.w4),
        rise_fractions=sec.vector("rise_fractions", 2, d.rise_fractions),
        reach_band_fraction=sec.number("reach_band_fraction", d.reach_band_fraction),
        settle_window_s=sec.number("settle_window_s", d.settle_window_s),
        integral_from=sec.string("integral_from", d.integral_from, choices=INTEGRAL_FROM),
        hold_window_s=sec.number("hold_window_s", d.hold_window_s),
        hold_band_fraction=sec.number("hold_band_fraction", d.hold_band_fraction),
        penalty=sec.number("penalty", d.penalty),
    )
    sec.finish()

    # Bounds are read raw and validated by GainSpace, so a bad bound is a ParameterError that
    # names the gain whatever the TOML value was (nan, negative, reversed).
    bounds_sec = root.section("bounds")
    bounds = {k: bounds_sec.raw(k) for k in bounds_sec.data if k != "scale"}
    scale_raw = bounds_sec.raw("scale", "log")
    bounds_sec.finish()
    if not isinstance(scale_raw, str | Mapping):
        raise ParameterError("scale", scale_raw, 'a scale name or a table {k_vp = "log", ...}', source)
    space = GainSpace.from_mapping(bounds, dict(scale_raw) if isinstance(scale_raw, Mapping) else scale_raw,
                                   where=f"{source}: bounds")

    sec = root.section("start")
    start = ControllerGains(**{k: sec.number(k) for k in GAIN_NAMES})
    sec.finish()

    rel = None
    if relative:
        sec = root.section("boat_relative")
        rel = BoatRelative(space=space, start=start,
                           speed_step_fraction=sec.number("speed_step_fraction", 0.3, positive=True),
                           duration_time_constants=sec.number("duration_time_constants", 10.0,
                                                              positive=True),
                           derive_w1="w1_s_per_m" not in obj_given,
                           derive_w2="w2_per_rad" not in obj_given)
        sec.finish()

    sec = root.section("optimizer", {})
    d2 = OptimizerSettings()
    optimizer = OptimizerSettings(
        evaluations=sec.integer("evaluations", d2.evaluations, min_value=1),
        init_points=sec.integer("init_points", d2.init_points, min_value=0),
        xi=sec.number("xi", d2.xi, min_value=0.0),
        patience=sec.integer("patience", d2.patience, min_value=1),
        tol_rel=sec.number("tol_rel", d2.tol_rel, min_value=0.0),
        length_scale=sec.number("length_scale", d2.length_scale, positive=True),
        length_scale_bounds=sec.vector("length_scale_bounds", 2, d2.length_scale_bounds),
        signal_variance_bounds=sec.vector("signal_variance_bounds", 2, d2.signal_variance_bounds),
        gp_alpha=sec.number("gp_alpha", d2.gp_alpha, positive=True),
        gp_restarts=sec.integer("gp_restarts", d2.gp_restarts, min_value=0),
        acq_random_points=sec.integer("acq_random_points", d2.acq_random_points, min_value=1),
        acq_starts=sec.integer("acq_starts", d2.acq_starts, min_value=0),
        target_transform=sec.string("target_transform", d2.target_transform, choices=TARGET_TRANSFORMS),
        seed=sec.integer("seed", d2.seed, min_value=0),
    )
    sec.finish()
    root.finish()
    if rel is not None:
        return resolve_boat_relative(rel, vessel, manoeuvre, objective, optimizer, source)
    return TuningConfig(vessel=vessel, manoeuvre=manoeuvre, objective=objective, space=space,
                        start=start, optimizer=optimizer, source=source)
