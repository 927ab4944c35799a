"""Monte Carlo campaigns: randomised runs on a process pool or a Dask cluster, resumable,
replayable run by run (see engine.py for the determinism and persistence rules)."""

from usv_salvage.campaign.engine import (
    CampaignError,
    CampaignIncomplete,
    CampaignInterrupted,
    CampaignResult,
    consolidate,
    execute_run,
    load_definition,
    read_parts,
    replay,
    rows_equal,
    run_campaign,
    run_chunk,
    run_inputs,
    run_seed,
)
from usv_salvage.campaign.ranges import Ranges, default_ranges_path, load_ranges
from usv_salvage.campaign.runners import ControllerRun, MissionRun, default_run_fn
from usv_salvage.campaign.summary import summarize, wilson_interval

__all__ = [
    "CampaignError",
    "CampaignIncomplete",
    "CampaignInterrupted",
    "CampaignResult",
    "ControllerRun",
    "MissionRun",
    "Ranges",
    "consolidate",
    "default_ranges_path",
    "default_run_fn",
    "execute_run",
    "load_definition",
    "load_ranges",
    "read_parts",
    "replay",
    "rows_equal",
    "run_campaign",
    "run_chunk",
    "run_inputs",
    "run_seed",
    "summarize",
    "wilson_interval",
]
