"""Identification of a boat from a trial log: the trial plan, the log reader, the grey-box fit.

    plan = trial_plan(n_max_rps=20.0); plan.write("plan.csv")       # what to run on the water
    log = read_trial_log("trial.csv")                                # what the boat recorded
    result = identify(log, length_m=2.0, beam_m=1.08, n_max_rps=20.0)
    write_vessel_file(result, "vessel.toml")                         # [vessel] + [identification]
"""

from usv_salvage.identify.fit import (
    FIT_PARAMETERS,
    MANOEUVRE_HELP,
    FittedParameter,
    IdentificationResult,
    Validation,
    coverage,
    identify,
    missing_manoeuvres,
    noise_std,
    nrmse,
)
from usv_salvage.identify.log import (
    COMMAND_COLUMNS,
    LOG_COLUMNS,
    TrialLog,
    read_trial_log,
    trial_log_from_columns,
)
from usv_salvage.identify.output import parse_fix, vessel_file_data, write_vessel_file
from usv_salvage.identify.trials import MANOEUVRES, TrialPlan, TrialSegment, trial_plan

__all__ = [
    "COMMAND_COLUMNS",
    "FIT_PARAMETERS",
    "LOG_COLUMNS",
    "MANOEUVRES",
    "MANOEUVRE_HELP",
    "FittedParameter",
    "IdentificationResult",
    "TrialLog",
    "TrialPlan",
    "TrialSegment",
    "Validation",
    "coverage",
    "identify",
    "missing_manoeuvres",
    "noise_std",
    "nrmse",
    "parse_fix",
    "read_trial_log",
    "trial_log_from_columns",
    "trial_plan",
    "vessel_file_data",
    "write_vessel_file",
]
