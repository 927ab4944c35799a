"""Files a study writes: the best gains (TOML that `scenarios.load_gains_file` reads), the
history of every evaluation (CSV) and the summary (JSON)."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from usv_salvage.params import GAIN_NAMES, ControllerGains
from usv_salvage.tuning.study import TuningResult


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # repr round-trips the float exactly
    return json.dumps(str(value))  # a TOML basic string is a JSON string for our purposes


def write_gains_file(path: str | Path, gains: ControllerGains, meta: Mapping[str, Any] | None = None,
                     comment: str = "") -> Path:
    """TOML with a [gains] table of k_vp..k_hd; `meta` goes to top-level keys (scalars only)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    for key, value in (meta or {}).items():
        lines.append(f"{key} = {_toml_value(value)}")
    lines += ["", "[gains]"]
    values = gains.as_array().tolist()
    lines += [f"{name} = {_toml_value(float(v))}" for name, v in zip(GAIN_NAMES, values, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_history_csv(path: str | Path, result: TuningResult) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = result.history_rows()
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return path


def write_study(result: TuningResult, out_dir: str | Path) -> dict[str, Path]:
    """gains.toml, history.csv and summary.json in out_dir; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    best = result.best
    meta = {
        "objective": "J_c (eq. 24) on the tuning manoeuvre",
        "j_c": best.j_c,
        "j_initial": result.j_initial,
        "j_table1": result.j_table1,
        "best_eval": best.index,
        "evaluations": len(result.evaluations),
        "seed": result.seed,
        "workers": result.workers,
        "config": result.config.source,
    }
    paths = {
        "gains": write_gains_file(out / "gains.toml", best.gains, meta,
                                  comment="Heading and speed controller gains tuned by `usv-salvage tune`\n"
                                          "(Bayesian optimisation, Liu et al. 2025 section 3.3.2).\n"
                                          "Use: usv-salvage run NAME --gains gains.toml, or\n"
                                          '[controller] gains_file = "gains.toml" in a scenario.'),
        "history": write_history_csv(out / "history.csv", result),
    }
    summary = result.summary()
    summary.update({k: str(v) for k, v in paths.items()})
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    paths["summary"] = out / "summary.json"
    return paths
