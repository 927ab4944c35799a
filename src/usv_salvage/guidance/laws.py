"""The five path-following guidance laws as `GuidanceLaw` objects: typed parameters and a thin
wrapper around each law's compiled kernel (``guidance.kernels`` / ``guidance.plos_kernels``).

A law object owns three arrays that the kernel reads and writes:
``gparams`` (packed parameters, fixed), ``gstate`` (the law's memory; ``reset()`` restores it)
and ``ctx`` (what the loop around the law tells it: desired speed, expected propeller speeds,
controller state, assumed current; ``set_context``). ``kernel_args()`` hands them, with the
kernel, to a compiled closed loop.

Parameters with a paper value (lookahead 13 m, beta bounds 15 deg, t_step 0.1 s, the eq. 10
segmentation) have that value as default; the free parameters of every law (sigma, adaptation
gains, AECLOS bounds, the PLOS horizon) have no default here: `make_guidance` fills them from
the fairly tuned `data/guidance_defaults.toml` (see ``guidance.fairness``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from usv_salvage.controller import N_CONTROLLER_STATE
from usv_salvage.errors import ParameterError
from usv_salvage.guidance import adaptive_kernels as AK
from usv_salvage.guidance import kernels as K
from usv_salvage.guidance import plos_kernels as PK
from usv_salvage.guidance.base import GuidanceLaw, GuidanceOutput
from usv_salvage.params import (
    N_VESSEL_SLOTS,
    ControllerGains,
    VesselParams,
    _Validated,
    check_nonnegative,
    check_positive,
    check_range,
)
from usv_salvage.paths.base import DEFAULT_PROJECTION_WINDOW_M
from usv_salvage.paths.segmentation import DEFAULT_SEGMENTATION_R_MAX_RADPS, DEFAULT_SEGMENTATION_THRESHOLD
from usv_salvage.types import VesselState

PAPER_LOOKAHEAD_M = 13.0            # Table 1
PAPER_SPEED_MPS = 5.0               # Table 1, u_max (the default segmentation / prediction speed)
PAPER_BETA_MAX_RAD = math.radians(15.0)  # eq. 17
PAPER_TSTEP_S = 0.1                 # Table 1, prediction step


def _pos(**kw: Any) -> Any:
    return field(metadata={"check": check_positive}, **kw)


def _nonneg(**kw: Any) -> Any:
    return field(metadata={"check": check_nonnegative}, **kw)


def _int_at_least(lo: int) -> Callable[[str, str, Any], int]:
    def check(where: str, name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int | np.integer | float):
            raise ParameterError(name, value, f"a whole number >= {lo}", where)
        if float(value) != math.floor(float(value)) or value < lo:
            raise ParameterError(name, value, f"a whole number >= {lo}", where)
        return int(value)

    return check


def _choice(options: tuple[int, ...]) -> Callable[[str, str, Any], int]:
    def check(where: str, name: str, value: Any) -> int:
        if isinstance(value, bool) or value not in options:
            raise ParameterError(name, value, f"one of {list(options)}", where)
        return int(value)

    return check


def _boolean(where: str, name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(name, value, "true or false", where)
    return bool(value)


def _angle_bound(where: str, name: str, value: Any) -> float:
    return check_range(where, name, value, 1e-6, 0.5 * math.pi)


@dataclass(frozen=True, kw_only=True)
class CommonParams(_Validated):
    """Fields every law shares: the projection window and the eq. 10 segmentation."""

    _where: ClassVar[str] = "guidance"
    window_m: float = _pos(default=DEFAULT_PROJECTION_WINDOW_M)
    segmentation_r_max_radps: float = _pos(default=DEFAULT_SEGMENTATION_R_MAX_RADPS)
    segmentation_threshold: float = _pos(default=DEFAULT_SEGMENTATION_THRESHOLD)

    def header(self, n: int, lookahead_m: float) -> np.ndarray:
        gp = np.zeros(n)
        gp[K.GP_LOOKAHEAD] = lookahead_m
        gp[K.GP_WINDOW] = self.window_m
        gp[K.GP_R_MAX] = self.segmentation_r_max_radps
        gp[K.GP_SEG_THRESHOLD] = self.segmentation_threshold
        return gp

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def has_required_fields(cls) -> bool:
        """Some field has no default (the fair-tuning defaults file must give it)."""
        import dataclasses

        return any(f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
                   for f in fields(cls))


@dataclass(frozen=True, kw_only=True)
class LosParams(CommonParams):
    """LOS, eq. 11."""

    _where: ClassVar[str] = "guidance.los"
    lookahead_m: float = _pos(default=PAPER_LOOKAHEAD_M)

    def pack(self) -> np.ndarray:
        return self.header(K.N_GP_COMMON, self.lookahead_m)


@dataclass(frozen=True, kw_only=True)
class IlosParams(CommonParams):
    """ILOS (Borhaug et al. 2008). sigma_mps: integral gain (y_int has units of seconds)."""

    _where: ClassVar[str] = "guidance.ilos"
    lookahead_m: float = _pos(default=PAPER_LOOKAHEAD_M)
    sigma_mps: float = _nonneg()

    def pack(self) -> np.ndarray:
        gp = self.header(K.N_GP_ILOS, self.lookahead_m)
        gp[K.GP_ILOS_SIGMA] = self.sigma_mps
        return gp


@dataclass(frozen=True, kw_only=True)
class AlosParams(CommonParams):
    """ALOS (Fossen 2023). adaptation_gain_1pms: gamma of beta_hat' = gamma Delta y_e /
    sqrt(Delta^2 + y_e^2). beta_max_rad is a numerical guard on the estimate, not part of the
    law (1 rad: larger than any crab angle met in the reported runs)."""

    _where: ClassVar[str] = "guidance.alos"
    lookahead_m: float = _pos(default=PAPER_LOOKAHEAD_M)
    adaptation_gain_1pms: float = _nonneg()
    beta_max_rad: float = field(default=1.0, metadata={"check": _angle_bound})

    def pack(self) -> np.ndarray:
        gp = self.header(K.N_GP_ALOS, self.lookahead_m)
        gp[K.GP_ALOS_GAMMA] = self.adaptation_gain_1pms
        gp[K.GP_ALOS_BETA_MAX] = self.beta_max_rad
        return gp


@dataclass(frozen=True, kw_only=True)
class AeclosParams(CommonParams):
    """AECLOS -- a RECONSTRUCTION. The paper compares against "adaptive error constraint LOS"
    without giving its equations, and no public source for it was found. This is ALOS with a
    barrier-Lyapunov constraint |y_e| < k_b and an error-dependent lookahead
    (PAPER_NOTES, "Baselines"):

        Delta(y_e) = Delta_min + (Delta_max - Delta_min)(1 - min((y_e/k_b)^2, 1))
        beta_hat'  = gamma U Delta y_e / ((k_b^2 - e^2) sqrt(Delta^2 + y_e^2)),  |beta_hat| <= beta_max

    e is y_e clipped to +-barrier_margin * k_b, so a start outside the constraint (the paper's
    interpolated run starts ~100 m off the path) saturates the adaptation rate instead of
    dividing by zero or flipping its sign."""

    _where: ClassVar[str] = "guidance.aeclos"
    lookahead_min_m: float = _pos()
    lookahead_max_m: float = _pos()
    constraint_m: float = _pos()
    adaptation_gain_1pm: float = _nonneg()
    beta_max_rad: float = field(metadata={"check": _angle_bound})
    barrier_margin: float = field(default=0.95,
                                  metadata={"check": lambda w, n, v: check_range(w, n, v, 0.01, 0.999)})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lookahead_max_m < self.lookahead_min_m:
            raise ParameterError("lookahead_max_m", self.lookahead_max_m,
                                 f">= lookahead_min_m = {self.lookahead_min_m}", self._where)

    def pack(self) -> np.ndarray:
        gp = self.header(K.N_GP_AECLOS, self.lookahead_max_m)
        gp[K.GP_AEC_DMIN] = self.lookahead_min_m
        gp[K.GP_AEC_DMAX] = self.lookahead_max_m
        gp[K.GP_AEC_KB] = self.constraint_m
        gp[K.GP_AEC_GAMMA] = self.adaptation_gain_1pm
        gp[K.GP_AEC_BETA_MAX] = self.beta_max_rad
        gp[K.GP_AEC_RHO] = self.barrier_margin
        return gp


# Decided and measured (plos_kernels docstring, tests/test_plos.py): RK4 with 2 sub-steps per
# 0.1 s prediction step, the squared-error norm, a 1e-3 rad (0.06 deg) search tolerance.
DEFAULT_PLOS_SUBSTEPS = 2
DEFAULT_PLOS_NORM = 2
DEFAULT_PLOS_XTOL_RAD = 1e-3
DEFAULT_PLOS_MAX_EVALUATIONS = 30


@dataclass(frozen=True, kw_only=True)
class PlosParams(CommonParams):
    """PLOS (eqs. 10-17). horizon_steps = N_p; step_s = t_step; substeps = RK4 sub-steps of each
    prediction step; error_norm 1 (sum |y_e|) or 2 (sum y_e^2); xtol_rad / max_evaluations
    bound the beta search; exact_projection = windowed search at every prediction step instead
    of Newton tracking (same costs to ~1e-8, 2x slower on cubic paths).

    The choices of N_p, the norm and the prediction sub-steps, and what they were measured
    against, are in docs/decisions.md (Guidance: PLOS settings the paper leaves open).
    """

    _where: ClassVar[str] = "guidance.plos"
    lookahead_m: float = _pos(default=PAPER_LOOKAHEAD_M)
    beta_max_rad: float = field(default=PAPER_BETA_MAX_RAD, metadata={"check": _angle_bound})
    horizon_steps: int = field(metadata={"check": _int_at_least(1)})
    step_s: float = _pos(default=PAPER_TSTEP_S)
    substeps: int = field(default=DEFAULT_PLOS_SUBSTEPS, metadata={"check": _int_at_least(1)})
    error_norm: int = field(default=DEFAULT_PLOS_NORM, metadata={"check": _choice((1, 2))})
    xtol_rad: float = _pos(default=DEFAULT_PLOS_XTOL_RAD)
    max_evaluations: int = field(default=DEFAULT_PLOS_MAX_EVALUATIONS, metadata={"check": _int_at_least(2)})
    exact_projection: bool = field(default=False, metadata={"check": _boolean})

    @property
    def horizon_s(self) -> float:
        return self.horizon_steps * self.step_s

    def pack_with(self, vessel: VesselParams, gains: ControllerGains) -> np.ndarray:
        gp = self.header(K.N_GP_PLOS, self.lookahead_m)
        gp[K.GP_PLOS_BETA_MAX] = self.beta_max_rad
        gp[K.GP_PLOS_HORIZON] = self.horizon_steps
        gp[K.GP_PLOS_TSTEP] = self.step_s
        gp[K.GP_PLOS_NSUB] = self.substeps
        gp[K.GP_PLOS_NORM] = self.error_norm
        gp[K.GP_PLOS_XTOL] = self.xtol_rad
        gp[K.GP_PLOS_MAXEVAL] = self.max_evaluations
        gp[K.GP_PLOS_EXACT_PROJECTION] = 1.0 if self.exact_projection else 0.0
        gp[K.GP_PLOS_P0:K.GP_PLOS_P0 + N_VESSEL_SLOTS] = vessel.as_array()
        gp[K.GP_PLOS_G0:K.GP_PLOS_G0 + 6] = gains.as_array()
        return gp


@dataclass(frozen=True, kw_only=True)
class PlosAdaptiveParams(CommonParams):
    """plos-adaptive (``guidance.adaptive_kernels``). Its lookahead, horizon, drift bound, beta
    rate and water filter are not parameters: they are read off the vessel and controller at the
    desired speed (``guidance.design``). What is left: the prediction step and its RK4
    sub-steps (as PLOS), the horizon in units of the LOS core's slowest lateral time constant,
    and the finite-difference step of the Newton update on beta."""

    _where: ClassVar[str] = "guidance.plos-adaptive"
    step_s: float = _pos(default=PAPER_TSTEP_S)
    substeps: int = field(default=DEFAULT_PLOS_SUBSTEPS, metadata={"check": _int_at_least(1)})
    # The fair tuning's value (guidance.fairness, docs/guidance/fair_tuning.toml).
    horizon_fraction: float = field(
        default=0.198255, metadata={"check": lambda w, n, v: check_range(w, n, v, 0.01, 10.0)})
    newton_step_rad: float = field(
        default=1e-3, metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-6, 0.1)})

    def pack_with(self, vessel: Any, gains: ControllerGains, design: Any = None) -> np.ndarray:
        """gparams for this vessel and controller; `design` (guidance.design.AdaptiveDesign)
        defaults to the boat's, computed once and cached."""
        from usv_salvage.guidance.design import adaptive_design

        if design is None:
            design = adaptive_design(vessel, gains, self)
        n = design.speeds_mps.size
        gp = self.header(AK.gparams_length(n), float(design.at(PAPER_SPEED_MPS)["lookahead_m"]))
        gp[AK.GP_PA_TSTEP] = self.step_s
        gp[AK.GP_PA_NSUB] = self.substeps
        gp[AK.GP_PA_FD_STEP] = self.newton_step_rad
        gp[AK.GP_PA_HORIZON_SCALE] = self.horizon_fraction
        gp[AK.GP_PA_N_SPEEDS] = n
        gp[AK.GP_PA_P0:AK.GP_PA_P0 + N_VESSEL_SLOTS] = vessel.as_array()
        gp[AK.GP_PA_G0:AK.GP_PA_G0 + 6] = gains.as_array()
        for j, col in enumerate(design.columns()):
            gp[AK.GP_PA_TABLE0 + j * n:AK.GP_PA_TABLE0 + (j + 1) * n] = col
        return gp


def readonly_table(table: np.ndarray) -> np.ndarray:
    """The kernels take the table as a read-only C array (what paths.tables.assemble builds)."""
    t = np.ascontiguousarray(table, dtype=np.float64)
    if t.flags.writeable:
        t = t.view()
        t.flags.writeable = False
    return t


class KernelGuidanceLaw(GuidanceLaw):
    """A guidance law whose numeric core is one compiled kernel with explicit state arrays."""

    name: ClassVar[str] = ""
    kernel: ClassVar[Callable[..., tuple]]
    # gstate slots that carry the law's dynamics from one period to the next (integral terms,
    # estimates), with names: the states the closed-loop linearisation perturbs.
    memory_slots: ClassVar[tuple[int, ...]] = ()
    memory_names: ClassVar[tuple[str, ...]] = ()
    memory_parity: ClassVar[tuple[int, ...]] = ()  # +1 / -1 under the port-starboard mirror

    def __init__(self, params: CommonParams, gparams: np.ndarray) -> None:
        self.params = params
        self.gparams = np.ascontiguousarray(gparams, dtype=np.float64)
        self.gstate = K.initial_gstate()
        self.ctx = K.default_ctx(PAPER_SPEED_MPS)
        self._path: Any = None
        self._table: np.ndarray | None = None

    def reset(self) -> None:
        self.gstate[:] = K.initial_gstate()
        u_d = self.ctx[K.CTX_U_D]
        self.ctx[:] = K.default_ctx(u_d)
        self._path = None
        self._table = None

    def set_context(self, u_d_mps: float, n_left_rps: float = 0.0, n_right_rps: float = 0.0,
                    controller_state: np.ndarray | None = None,
                    current_xy_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        """What the loop around the law knows (see guidance.kernels: ctx)."""
        ctx = self.ctx
        ctx[K.CTX_U_D] = u_d_mps
        ctx[K.CTX_N_LEFT] = n_left_rps
        ctx[K.CTX_N_RIGHT] = n_right_rps
        ctx[K.CTX_CUR_X] = current_xy_mps[0]
        ctx[K.CTX_CUR_Y] = current_xy_mps[1]
        if controller_state is None:
            ctx[K.CTX_CS0:K.CTX_CS0 + N_CONTROLLER_STATE] = 0.0
        else:
            ctx[K.CTX_CS0:K.CTX_CS0 + N_CONTROLLER_STATE] = controller_state

    def kernel_args(self) -> tuple[Callable[..., tuple], np.ndarray, np.ndarray, np.ndarray]:
        """(kernel, gstate, gparams, ctx) for a compiled closed loop (arrays are shared)."""
        return type(self).kernel, self.gstate, self.gparams, self.ctx

    def _bind(self, path: Any) -> np.ndarray:
        if path is not self._path:
            self._path = path
            self._table = readonly_table(path.table)
            self.gstate[K.GS_HINT] = -1.0  # a new path: search it whole once
        return self._table  # type: ignore[return-value]

    def _diagnostics(self, beta: float) -> dict[str, float]:
        return {"beta_rad": float(beta), "lookahead_m": float(self.gstate[K.GS_LOOKAHEAD])}

    def update(self, path: Any, state: VesselState, dt_s: float) -> GuidanceOutput:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ParameterError("dt_s", dt_s, "a finite number > 0", f"guidance.{self.name}")
        table = self._bind(path)
        psi_d, ye, s, gam, kap, curved, beta = type(self).kernel(
            self.gstate, self.gparams, table, self.ctx, state.x_m, state.y_m, state.psi_rad,
            state.u_mps, state.v_mps, state.r_radps, float(dt_s),
        )
        length = path.length_m
        return GuidanceOutput(
            psi_d_rad=float(psi_d), cross_track_m=float(ye), s_m=float(s), tangent_rad=float(gam),
            curvature_1pm=float(kap), curved=bool(curved),
            at_end=bool(s >= length - 1e-9 * max(1.0, length)),
            diagnostics=self._diagnostics(beta),
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"


class LosLaw(KernelGuidanceLaw):
    name = "los"
    kernel = staticmethod(K.los_step)

    def __init__(self, params: LosParams) -> None:
        super().__init__(params, params.pack())


class IlosLaw(KernelGuidanceLaw):
    name = "ilos"
    kernel = staticmethod(K.ilos_step)
    memory_slots = (K.GS_AUX,)
    memory_names = ("ilos_integral_s",)
    memory_parity = (-1,)

    def __init__(self, params: IlosParams) -> None:
        super().__init__(params, params.pack())

    def _diagnostics(self, beta: float) -> dict[str, float]:
        d = super()._diagnostics(beta)
        d["integral_s"] = float(self.gstate[K.GS_AUX])
        return d


class AlosLaw(KernelGuidanceLaw):
    name = "alos"
    kernel = staticmethod(K.alos_step)
    memory_slots = (K.GS_BETA,)
    memory_names = ("beta_hat_rad",)
    memory_parity = (-1,)

    def __init__(self, params: AlosParams) -> None:
        super().__init__(params, params.pack())


class AeclosLaw(KernelGuidanceLaw):
    """AECLOS -- a reconstruction (see AeclosParams)."""

    name = "aeclos"
    kernel = staticmethod(K.aeclos_step)
    memory_slots = (K.GS_BETA,)
    memory_names = ("beta_hat_rad",)
    memory_parity = (-1,)
    reconstruction = True

    def __init__(self, params: AeclosParams) -> None:
        super().__init__(params, params.pack())


class PlosLaw(KernelGuidanceLaw):
    """PLOS: its prediction runs the controller and vessel model, so it needs both."""

    name = "plos"
    kernel = staticmethod(PK.plos_step)

    def __init__(self, params: PlosParams, vessel: VesselParams, gains: ControllerGains) -> None:
        self.vessel = vessel
        self.gains = gains
        super().__init__(params, params.pack_with(vessel, gains))

    def _diagnostics(self, beta: float) -> dict[str, float]:
        d = super()._diagnostics(beta)
        d["predicted_cost"] = float(self.gstate[K.GS_AUX])
        d["cost_evaluations"] = float(self.gstate[K.GS_AUX2])
        return d

    def cost_curve(self, path: Any, state: VesselState, betas_rad: np.ndarray) -> np.ndarray:
        """Predicted cost of each candidate beta from `state` with the current context and hint
        (does not change the law's state apart from scratch slots)."""
        table = self._bind(path)
        betas = np.ascontiguousarray(betas_rad, dtype=np.float64)
        out = np.empty_like(betas)
        PK.plos_cost_grid(self.gstate, self.gparams, table, self.ctx, state.x_m, state.y_m,
                          state.psi_rad, state.u_mps, state.v_mps, state.r_radps, betas, out)
        return out


class PlosAdaptiveLaw(KernelGuidanceLaw):
    """plos-adaptive: predictive LOS on every stretch, designed from the boat (see
    PlosAdaptiveParams); like PLOS it needs the vessel and the controller gains."""

    name = "plos-adaptive"
    kernel = staticmethod(AK.plos_adaptive_step)
    memory_slots = (K.GS_BETA, AK.GS_PA_CUR_X, AK.GS_PA_CUR_Y, AK.GS_PA_PREV_PSI, AK.GS_PA_PREV_U,
                    AK.GS_PA_PREV_V, AK.GS_PA_PREV_R)
    memory_names = ("beta_rad", "water_x_mps", "water_y_mps", "previous_psi_rad", "previous_u_mps",
                    "previous_v_mps", "previous_r_radps")
    memory_parity = (-1, 1, -1, -1, 1, -1, -1)

    def __init__(self, params: PlosAdaptiveParams, vessel: Any, gains: ControllerGains,
                 design: Any = None) -> None:
        from usv_salvage.guidance.design import adaptive_design

        self.vessel = vessel
        self.gains = gains
        self.design = design if design is not None else adaptive_design(vessel, gains, params)
        super().__init__(params, params.pack_with(vessel, gains, self.design))

    def _diagnostics(self, beta: float) -> dict[str, float]:
        d = super()._diagnostics(beta)
        d["predicted_cost"] = float(self.gstate[K.GS_AUX])
        d["cost_evaluations"] = float(self.gstate[K.GS_AUX2])
        d["horizon_steps"] = float(self.gstate[AK.GS_PA_HORIZON])
        d["beta_max_rad"] = float(self.gstate[AK.GS_PA_BETA_MAX])
        d["water_x_mps"] = float(self.gstate[AK.GS_PA_CUR_X])
        d["water_y_mps"] = float(self.gstate[AK.GS_PA_CUR_Y])
        return d


PARAM_CLASSES: dict[str, type[CommonParams]] = {
    "los": LosParams, "ilos": IlosParams, "aeclos": AeclosParams, "alos": AlosParams,
    "plos": PlosParams, "plos-adaptive": PlosAdaptiveParams,
}
LAW_CLASSES: dict[str, type[KernelGuidanceLaw]] = {
    "los": LosLaw, "ilos": IlosLaw, "aeclos": AeclosLaw, "alos": AlosLaw, "plos": PlosLaw,
    "plos-adaptive": PlosAdaptiveLaw,
}
# Laws whose prediction runs the vessel model and controller: built with (params, vessel, gains).
MODEL_LAWS = ("plos", "plos-adaptive")
