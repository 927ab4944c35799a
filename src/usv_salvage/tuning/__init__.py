"""Bayesian tuning of the heading and speed controller (section 3.3.2 of the paper).

    config = load_tuning_config()            # or a user's copy of data/tuning.toml
    result = tune(config, evaluations=60, seed=0)
    write_study(result, "out/tune")          # gains.toml, history.csv, summary.json
"""

from usv_salvage.tuning.config import (
    GainSpace,
    Manoeuvre,
    ObjectiveSettings,
    OptimizerSettings,
    TuningConfig,
    default_config,
    default_config_path,
    load_tuning_config,
    parse_tuning_config,
)
from usv_salvage.tuning.objective import (
    ObjectiveBreakdown,
    evaluate_gains,
    objective_from_trace,
    objective_of_result,
    simulate_manoeuvre,
)
from usv_salvage.tuning.output import write_gains_file, write_history_csv, write_study
from usv_salvage.tuning.study import Evaluation, TuningResult, tune

__all__ = [
    "Evaluation",
    "GainSpace",
    "Manoeuvre",
    "ObjectiveBreakdown",
    "ObjectiveSettings",
    "OptimizerSettings",
    "TuningConfig",
    "TuningResult",
    "default_config",
    "default_config_path",
    "evaluate_gains",
    "load_tuning_config",
    "objective_from_trace",
    "objective_of_result",
    "parse_tuning_config",
    "simulate_manoeuvre",
    "tune",
    "write_gains_file",
    "write_history_csv",
    "write_study",
]
