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
    VesselParams,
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
class TuningConfig:
    """A whole tuning study; `source` says where it was read from."""

    vessel: VesselParams = PAPER_SIM
    manoeuvre: Manoeuvre = field(default_factory=Manoeuvre)
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    space: GainSpace = field(default_factory=lambda: default_config().space)
    start: ControllerGains = field(default_factory=lambda: default_config().start)
    optimizer: OptimizerSettings = field(default_factory=OptimizerSettings)
    source: str = "<python>"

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


DEFAULT_TUNING_FILE = "tuning.toml"


def default_config_path() -> Path:
    return Path(str(resources.files("usv_salvage") / "data" / DEFAULT_TUNING_FILE))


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

    sec = root.section("manoeuvre", {})
    man_fields = Manoeuvre.__dataclass_fields__
    manoeuvre = Manoeuvre(**{k: sec.number(k, man_fields[k].default) for k in man_fields})
    sec.finish()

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
    return TuningConfig(vessel=vessel, manoeuvre=manoeuvre, objective=objective, space=space,
                        start=start, optimizer=optimizer, source=source)
