"""Run functions and a driver for the campaign process tests (importable by spawned workers)."""

from __future__ import annotations

import json
import os
import sys
import time

from usv_salvage.campaign import Ranges

RANGES = Ranges(inputs={"a": (0.0, 1.0)}, scenario="none", source="test-ranges")


class Sleepy:
    """A run that takes `delay_s` of wall time (a stand-in for a simulation)."""

    input_keys = ("a",)
    outcome_keys = ("captured",)
    success_key = "captured"

    def __init__(self, delay_s: float = 0.2) -> None:
        self.delay_s = float(delay_s)

    def config(self) -> dict:
        return {"delay_s": self.delay_s}

    def __call__(self, sample: dict, seed: int) -> dict:
        time.sleep(self.delay_s)
        return {"captured": sample["a"] > 0.5}


def drive(out_dir: str, n_runs: int, workers: int, delay_s: float) -> int:
    """A campaign run exactly as the CLI runs one (cli.run_guarded), printing nothing else."""
    from usv_salvage.campaign import run_campaign
    from usv_salvage.cli import run_guarded

    def campaign() -> int:
        result = run_campaign(n_runs, seed=0, out_dir=out_dir, ranges=RANGES, run_fn=Sleepy(delay_s),
                              workers=workers, chunk_size=1, progress=False)
        sys.stdout.write(json.dumps({"runs": result.summary["runs"]}) + "\n")
        return 0

    return run_guarded(campaign)


if __name__ == "__main__":
    sys.stdout.write(json.dumps({"pid": os.getpid()}) + "\n")
    sys.stdout.flush()
    sys.exit(drive(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])))
