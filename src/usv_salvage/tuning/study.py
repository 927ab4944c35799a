"""Bayesian optimisation of the six controller gains (section 3.3.2, eqs. 25-29).

The optimiser is the `bayesian-optimization` package (its GP is scikit-learn's
GaussianProcessRegressor); nothing of the GP is written here. What this module sets:
- Search space: the unit cube [0, 1]^6, mapped to gains by `GainSpace` (log scale by default), so
  the isotropic kernel's single length scale l_k (eq. 27) means the same on every gain.
- Surrogate: zero-mean GP with kernel sigma_f^2 exp(-|theta - theta'|^2 / (2 l_k^2)) =
  ConstantKernel * RBF (eq. 27), sigma_f^2 and l_k fitted by marginal likelihood within the
  configured bounds. The GP is fitted on standardised targets (normalize_y), so its zero prior mean
  (eq. 26) sits at the sample mean of what it has seen.
- Target: bayes_opt maximises, so it is given -ln J_c (target_transform = "log", default) or -J_c.
  The log is monotone (same minimiser) and keeps the penalised runs (J_c > 1000) from flattening
  the differences between good runs (J_c ~ 10-50) once standardised.
- Acquisition: Expected Improvement (eqs. 28-29) with margin xi; with workers > 1, a batch of
  `workers` points per round from the constant liar around EI.
- Order: the start point, `init_points` random points, then EI suggestions. A suggestion that
  repeats an evaluated point is replaced by a random point (bayes_opt refuses duplicates).
- Stop: `evaluations` reached, or no improvement of J_best by more than tol_rel * J_best in
  `patience` evaluations after the random phase.
- Determinism: one seed drives bayes_opt's random state; results of a batch are registered in
  suggestion order, never completion order, so a study depends on (config, seed, workers) only.
  The GP's linear algebra runs on one BLAS thread (faster at these sizes, and core-count free).
- Processes: `workers` > 1 starts a local process pool with the "spawn" method, so a script that
  calls `tune(..., workers=2)` needs the usual `if __name__ == "__main__":` guard.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

import numpy as np
from bayes_opt import BayesianOptimization, acquisition
from sklearn.gaussian_process.kernels import RBF, ConstantKernel
from threadpoolctl import threadpool_limits  # a dependency of scikit-learn, hence of bayes_opt

from usv_salvage.errors import ParameterError
from usv_salvage.params import GAIN_NAMES, TABLE1_GAINS, ControllerGains
from usv_salvage.tuning.config import TuningConfig
from usv_salvage.tuning.objective import ObjectiveBreakdown, evaluate_gains

ProgressFn = Callable[[int, int, float], None]  # (evaluations done, maximum, best J_c so far)

_UNIT_KEYS = tuple(f"u_{name}" for name in GAIN_NAMES)  # names of the unit-cube coordinates


@dataclass(frozen=True)
class Evaluation:
    """One evaluated point: where it came from, its gains and its J_c breakdown."""

    index: int
    round: int
    source: str  # "start", "random", "ei" (or "random-dedup" when an EI repeat was replaced)
    unit: tuple[float, ...]
    gains: ControllerGains
    objective: ObjectiveBreakdown

    @property
    def j_c(self) -> float:
        return self.objective.j_c


@dataclass
class TuningResult:
    """Everything a study produced: every evaluation in order, the best, and the reference J_c's."""

    config: TuningConfig
    seed: int
    workers: int
    evaluations: list[Evaluation]
    table1: ObjectiveBreakdown
    stopped_reason: str
    wall_s: float
    gp_kernel: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Evaluation:
        return min(self.evaluations, key=lambda e: (e.j_c, e.index))

    @property
    def initial(self) -> Evaluation:
        return self.evaluations[0]

    @property
    def j_best(self) -> float:
        return self.best.j_c

    @property
    def j_initial(self) -> float:
        return self.initial.j_c

    @property
    def j_table1(self) -> float:
        return self.table1.j_c

    def best_so_far(self) -> np.ndarray:
        return np.minimum.accumulate(np.array([e.j_c for e in self.evaluations]))

    def history_rows(self) -> list[dict[str, Any]]:
        rows = []
        best = self.best_so_far()
        for e, b in zip(self.evaluations, best, strict=True):
            row: dict[str, Any] = {"eval": e.index, "round": e.round, "source": e.source}
            row.update(zip(GAIN_NAMES, e.gains.as_array().tolist(), strict=True))
            o = e.objective
            row.update({
                "j_c": o.j_c,
                "speed_error_integral_m": o.speed_error_integral_m,
                "heading_error_integral_rad_s": o.heading_error_integral_rad_s,
                "rise_time_speed_s": o.rise_time_speed_s,
                "rise_time_heading_s": o.rise_time_heading_s,
                "t_reach_s": o.t_reach_s,
                "penalised": o.penalised,
                "penalty_reason": o.penalty_reason,
                "j_best_so_far": float(b),
            })
            rows.append(row)
        return rows

    def gains_at_bounds(self, margin: float = 0.01) -> dict[str, str]:
        """Best gains within `margin` of an end of their search range (unit-cube distance):
        {name: "lower" | "upper"}. A gain at a bound means the optimum may lie beyond it."""
        unit = np.asarray(self.best.unit)
        out = {}
        for name, u in zip(GAIN_NAMES, unit, strict=True):
            if u <= margin:
                out[name] = "lower"
            elif u >= 1.0 - margin:
                out[name] = "upper"
        return out

    def summary(self) -> dict[str, Any]:
        best = self.best
        extra: dict[str, Any] = {}
        if self.config.scales is not None:
            extra["boat_scales"] = self.config.scales.to_dict()
            extra["manoeuvre"] = {"speed_step_mps": self.config.manoeuvre.speed_step_mps,
                                  "heading_step_rad": self.config.manoeuvre.heading_step_rad,
                                  "duration_cap_s": self.config.manoeuvre.duration_cap_s}
        if self.config.plant is not None:
            extra["plant"] = type(self.config.plant).__name__
        return {
            "j_initial": self.j_initial,
            "j_table1": self.j_table1,
            "j_best": self.j_best,
            "improvement_vs_initial": 1.0 - self.j_best / self.j_initial,
            "evaluations": len(self.evaluations),
            "max_evaluations": self.config.optimizer.evaluations,
            "best_eval": best.index,
            "best_gains": dict(zip(GAIN_NAMES, best.gains.as_array().tolist(), strict=True)),
            "best_objective": best.objective.to_dict(),
            "initial_gains": dict(zip(GAIN_NAMES, self.initial.gains.as_array().tolist(), strict=True)),
            "table1_objective": self.table1.to_dict(),
            "penalised_evaluations": sum(e.objective.penalised for e in self.evaluations),
            "seed": self.seed,
            "workers": self.workers,
            "stopped_reason": self.stopped_reason,
            "wall_s": self.wall_s,
            "gp_kernel": self.gp_kernel,
            "config": self.config.source,
            "gains_at_bounds": self.gains_at_bounds(),
            **extra,
        }


def _evaluate_point(config: TuningConfig, unit: Sequence[float]) -> ObjectiveBreakdown:
    """Module-level so a process pool can pickle it."""
    return evaluate_gains(config, config.space.to_gains(unit))


def _target(j_c: float, transform: str) -> float:
    # J_c >= 0 always; the floor only guards the log against an exact zero.
    return -math.log(max(j_c, 1e-12)) if transform == "log" else -j_c


def _make_optimizer(config: TuningConfig, seed: int, batch: int) -> BayesianOptimization:
    opt = config.optimizer

    class ExpectedImprovement(acquisition.ExpectedImprovement):
        """bayes_opt's EI with the effort of its inner maximisation set from the config: random
        candidates, then L-BFGS-B from the best few (bayes_opt's defaults, 10000 and 10, cost
        about 1.3 s per suggestion here, mostly finite-difference gradients of the GP)."""

        def suggest(self, gp, target_space, n_random=10_000, n_smart=10, fit_gp=True, random_state=None):
            return super().suggest(gp, target_space, n_random=opt.acq_random_points,
                                   n_smart=opt.acq_starts, fit_gp=fit_gp, random_state=random_state)

    ei = ExpectedImprovement(xi=opt.xi)
    acq = acquisition.ConstantLiar(ei) if batch > 1 else ei
    bo = BayesianOptimization(
        f=None, pbounds={k: (0.0, 1.0) for k in _UNIT_KEYS}, acquisition_function=acq,
        random_state=seed, verbose=0, allow_duplicate_points=False,
    )
    kernel = ConstantKernel(1.0, constant_value_bounds=tuple(opt.signal_variance_bounds)) * RBF(
        length_scale=opt.length_scale, length_scale_bounds=tuple(opt.length_scale_bounds))
    bo.set_gp_params(kernel=kernel, alpha=opt.gp_alpha, normalize_y=True,
                     n_restarts_optimizer=opt.gp_restarts)
    return bo


def _random_point(bo) -> np.ndarray:
    sample = bo.random_sample(1)[0]  # drawn from the optimiser's own seeded random state
    return np.array([float(sample[k]) for k in _UNIT_KEYS])


def _is_known(bo, x: np.ndarray, others: list[np.ndarray]) -> bool:
    return (x in bo.space) or any(np.allclose(x, o, rtol=0.0, atol=1e-9) for o in others)


def tune(config: TuningConfig, *, evaluations: int | None = None, seed: int | None = None,
         workers: int = 1, executor: Executor | None = None,
         progress: ProgressFn | None = None) -> TuningResult:
    """Run a Bayesian tuning study. `evaluations` / `seed` override the config's; `workers` > 1
    evaluates `workers` points per round on `executor` (default: a local process pool)."""
    n_max = config.optimizer.evaluations if evaluations is None else evaluations
    seed = config.optimizer.seed if seed is None else seed
    if isinstance(n_max, bool) or not isinstance(n_max, int) or n_max < 1:
        raise ParameterError("evaluations", n_max, "a whole number >= 1", "tune")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("seed", seed, "a whole number >= 0", "tune")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "a whole number >= 1", "tune")
    opt = config.optimizer
    t0 = time.perf_counter()

    own_pool = None
    if workers > 1 and executor is None:
        # spawn: the workers import the package afresh (no forked BLAS/Numba threads); Numba's
        # on-disk cache spares them the compilation.
        own_pool = executor = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))

    def run_batch(units: list[np.ndarray]) -> list[ObjectiveBreakdown]:
        if executor is None:
            return [_evaluate_point(config, u) for u in units]
        # map() yields in submission order whatever the completion order: determinism.
        return list(executor.map(_evaluate_point, [config] * len(units), units))

    # (The BLAS libraries are loaded by the imports above, so the limit reaches them.)
    # One BLAS thread for the GP: its matrices are at most a few hundred wide, where threads only
    # cost (measured: 40 evaluations in 7.7 s instead of 26.6 s on a loaded 2-core machine), and
    # the linear algebra then does not depend on the machine's core count.
    blas = threadpool_limits(limits=1)
    try:
        table1 = evaluate_gains(config, TABLE1_GAINS)
        bo = _make_optimizer(config, seed, workers)
        queue: list[tuple[np.ndarray, str]] = [(config.space.to_unit(config.start), "start")]
        queue += [(_random_point(bo), "random") for _ in range(min(opt.init_points, n_max - 1))]
        n_random_phase = len(queue)
        done: list[Evaluation] = []
        best = math.inf  # best J_c that counted as an improvement (for the convergence stop)
        j_best = math.inf
        last_improvement = 0
        stopped = "max_evaluations"
        rnd = 0
        while len(done) < n_max:
            size = min(workers, n_max - len(done))
            batch: list[tuple[np.ndarray, str]] = []
            while queue and len(batch) < size:
                batch.append(queue.pop(0))
            while len(batch) < size:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # sklearn's convergence chatter on the GP fit
                    suggestion = bo.suggest()
                x = np.array([float(suggestion[k]) for k in _UNIT_KEYS])
                source = "ei"
                if _is_known(bo, x, [b[0] for b in batch]):
                    x = _random_point(bo)
                    source = "random-dedup"
                batch.append((x, source))
            results = run_batch([b[0] for b in batch])
            for (x, source), res in zip(batch, results, strict=True):
                gains = config.space.to_gains(x)
                ev = Evaluation(len(done), rnd, source, tuple(float(v) for v in x), gains, res)
                done.append(ev)
                if not _is_known(bo, x, []):
                    bo.register(params=dict(zip(_UNIT_KEYS, x.tolist(), strict=True)),
                                target=_target(res.j_c, opt.target_transform))
                j_best = min(j_best, res.j_c)
                if not math.isfinite(best) or res.j_c < best - opt.tol_rel * abs(best):
                    best = res.j_c
                    last_improvement = len(done)
                if progress is not None:
                    progress(len(done), n_max, j_best)
            rnd += 1
            if (len(done) >= n_random_phase and len(done) < n_max
                    and len(done) - last_improvement >= opt.patience):
                stopped = (f"converged: no improvement > {opt.tol_rel:g} x J_best in "
                           f"{opt.patience} evaluations")
                break
    finally:
        blas.restore_original_limits()
        if own_pool is not None:
            own_pool.shutdown()
    gp = getattr(bo, "_gp", None)  # bayes_opt keeps its regressor private; read for the report only
    kernel = getattr(gp, "kernel_", getattr(gp, "kernel", ""))
    return TuningResult(config=config, seed=seed, workers=workers, evaluations=done, table1=table1,
                        stopped_reason=stopped, wall_s=time.perf_counter() - t0, gp_kernel=str(kernel))
