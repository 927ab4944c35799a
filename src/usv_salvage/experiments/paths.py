"""Section 4.2.2: path following under LOS, ILOS, AECLOS (reconstruction), ALOS and PLOS on the
interpolated path (Fig. 14, Table 3) and the Dubins path (Fig. 15, Table 4)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from usv_salvage.errors import ScenarioError
from usv_salvage.experiments import Claim, Experiment, ExperimentOutcome, paper_scenario
from usv_salvage.guidance import LAW_LABELS, LAW_NAMES, PAPER_LAW_NAMES, check_law_name
from usv_salvage.scenarios import Scenario, ScenarioRun, run_scenario
from usv_salvage.scenarios.base import KIND_HANDLERS

# Tables 3 and 4 of the paper: mean, standard deviation, RMSE of the cross-track error (m).
PAPER_TABLES: dict[str, dict[str, Any]] = {
    "path-interpolated": {
        "table": "Table 3", "figure": "Fig. 14",
        "laws": {"los": (8.144, 21.844, 22.114), "ilos": (10.858, 18.462, 18.747),
                 "aeclos": (8.012, 16.705, 16.094), "plos": (6.602, 17.703, 13.212)},
    },
    "path-dubins": {
        "table": "Table 4", "figure": "Fig. 15",
        "laws": {"los": (1.837, 1.701, 3.092), "ilos": (0.972, 1.020, 2.154),
                 "aeclos": (0.519, 0.730, 1.782), "plos": (0.218, 0.190, 1.504)},
    },
}
STAT_KEYS = ("cte_mean_m", "cte_std_m", "cte_rmse_m", "cte_max_m")


def parse_laws(text: str | None) -> tuple[str, ...]:
    if not text:
        return LAW_NAMES
    laws = tuple(s.strip() for s in text.split(",") if s.strip())
    for law in laws:
        check_law_name(law, "--laws")
    return laws


def compare_laws(scenario: Scenario, laws: Sequence[str] = LAW_NAMES,
                 progress: Callable[[int, int], None] | None = None) -> dict[str, ScenarioRun]:
    """Run `scenario` once per guidance law (everything else unchanged)."""
    if scenario.kind != "path":
        raise ScenarioError(scenario.source, "kind",
                            f"compare needs a scenario of kind 'path', got {scenario.kind!r}")
    runs: dict[str, ScenarioRun] = {}
    n_steps = int(round(scenario.duration_s / scenario.dt_control_s))
    for i, law in enumerate(laws):
        sc = scenario.with_value("guidance", "law", check_law_name(law))
        KIND_HANDLERS[sc.kind].validate(sc)
        cb = None if progress is None else (lambda d, t, i=i: progress(i * n_steps + d, len(laws) * n_steps))
        runs[law] = run_scenario(sc, progress=cb)
    return runs


def reductions(values: dict[str, tuple[float, ...]], of: str = "plos") -> dict[str, tuple[float, ...]]:
    """Per baseline: % by which `of` is below it, for each statistic ((b - p) / b * 100)."""
    ref = values[of]
    return {law: tuple(100.0 * (b - p) / b if b != 0 else float("nan") for b, p in zip(v, ref, strict=False))
            for law, v in values.items() if law != of}


def comparison_table_md(name: str, runs: dict[str, ScenarioRun]) -> str:
    paper = PAPER_TABLES.get(name, {}).get("laws", {})
    lines = ["| law | mean abs(y_e) (m) | std (m) | RMSE (m) | max (m) | paper mean / std / RMSE (m) |",
             "|---|---|---|---|---|---|"]
    for law, run in runs.items():
        s = run.summary
        pv = paper.get(law)
        ptxt = " / ".join(f"{v:.3f}" for v in pv) if pv else "not in the paper"
        lines.append(f"| {LAW_LABELS.get(law, law)} | {s['cte_mean_m']:.3f} | {s['cte_std_m']:.3f} | "
                     f"{s['cte_rmse_m']:.3f} | {s['cte_max_m']:.3f} | {ptxt} |")
    return "\n".join(lines)


def reductions_table_md(name: str, runs: dict[str, ScenarioRun]) -> str:
    paper = PAPER_TABLES.get(name, {}).get("laws", {})
    ours = {law: tuple(run.summary[k] for k in STAT_KEYS[:3]) for law, run in runs.items()}
    if "plos" not in ours:
        return ""
    ours_red = reductions(ours)
    paper_red = reductions(paper) if "plos" in paper else {}
    lines = ["| PLOS vs | mean: ours / paper | std: ours / paper | RMSE: ours / paper |", "|---|---|---|---|"]
    for law, red in ours_red.items():
        pr = paper_red.get(law)
        cells = [f"{o:+.1f}% / {p:+.1f}%" if pr else f"{o:+.1f}% / -" for o, p in
                 zip(red, pr if pr else red, strict=True)]
        lines.append(f"| {LAW_LABELS.get(law, law)} | {' | '.join(cells)} |")
    return "(positive = PLOS lower)\n\n" + "\n".join(lines)


def _run_one(name: str, out_dir: Path, outcome: ExperimentOutcome) -> dict[str, ScenarioRun]:
    from usv_salvage.plots.common import save
    from usv_salvage.plots.paths import plot_path_comparison

    info = PAPER_TABLES[name]
    runs = compare_laws(paper_scenario(name), PAPER_LAW_NAMES)
    fig = plot_path_comparison({k: r.result for k, r in runs.items()}, paper_figure=info["figure"])
    outcome.figures.append(save(fig, out_dir / f"{name}.png"))
    outcome.summaries[name] = {law: r.summary for law, r in runs.items()}
    outcome.tables_md.append(f"**{name}** ({info['table']}): cross-track statistics over the run "
                             "(t = 0 until the closest point reaches the path end)\n\n"
                             + comparison_table_md(name, runs))
    outcome.tables_md.append(f"**{name}**: reduction achieved by PLOS\n\n" + reductions_table_md(name, runs))
    return runs


def run_path_experiments(out_dir: Path) -> ExperimentOutcome:
    outcome = ExperimentOutcome("Path following: LOS, ILOS, AECLOS, ALOS, PLOS (section 4.2.2, "
                                "Figs. 14-15, Tables 3-4)")
    for name in ("path-interpolated", "path-dubins"):
        runs = _run_one(name, out_dir, outcome)
        rmse = {law: r.summary["cte_rmse_m"] for law, r in runs.items()}
        best = min(rmse, key=rmse.get)  # type: ignore[arg-type]
        info = PAPER_TABLES[name]
        ranking = ", ".join(f"{LAW_LABELS[k]} {v:.2f}" for k, v in sorted(rmse.items(), key=lambda kv: kv[1]))
        outcome.claims.append(Claim(
            f"{info['table']}: PLOS has the lowest cross-track RMSE on {name} (all five laws)",
            f"PLOS {info['laws']['plos'][2]:.3f} m lowest of LOS/ILOS/AECLOS/PLOS",
            f"RMSE (m): {ranking}", best == "plos"))
        if name == "path-dubins":
            outcome.claims.append(Claim(
                "Table 4: PLOS RMSE on the Dubins path <= 1.504 m", "1.504 m",
                f"{rmse['plos']:.3f} m", rmse["plos"] <= 1.504))
    outcome.claims += magnitude_claims(outcome)
    outcome.notes += [
        "AECLOS is a **reconstruction**: the paper cites it without equations and no public source was "
        "found (ALOS with a barrier-Lyapunov error constraint and an error-dependent lookahead; "
        "guidance/laws.py, AeclosParams). ALOS (Fossen 2023) is an extra baseline, not in the paper.",
        "Every law's free parameters come from one procedure with the same budget on training paths "
        "that are not these two (`python -m usv_salvage.guidance.fairness`; values and procedure in "
        "src/usv_salvage/data/guidance_defaults.toml).",
        "Statistics (guidance/metrics.py): mean and population std of |y_e|, RMSE of y_e, max |y_e|, "
        "from t = 0 (initial approach included) until the closest point first reaches the path end. "
        "The Dubins geometry is this project's choice (the paper gives none): see "
        "scenarios/builtin/path-dubins.toml.",
        "Why our errors are larger than the paper's: with the printed vessel model and the Table 1 "
        "gains, LOS with Delta = 13 m is unstable at 3-5 m/s (the sway time constant m_v / Y_v ~ 29 s "
        "makes the course lag the heading), so every law whose core is LOS with Delta = 13 m settles "
        "into a limit cycle on the interpolated path (which starts 65 m off the path and has a straight "
        "stretch where PLOS is LOS); PLOS's prediction damps it on curved stretches only. On the "
        "Dubins path the USV starts on the path and the arc is curved throughout, where PLOS works. "
        "Sensitivity: `python -m usv_salvage.guidance.fairness --lookahead free --out free.toml` "
        "tunes Delta too (same budget for every law); `usv-salvage compare NAME --defaults free.toml` "
        "compares with those values.",
    ]
    return outcome


def straight_line_growth(speed_mps: float = 5.0, offset_m: float = 0.5, duration_s: float = 300.0
                         ) -> tuple[float, float]:
    """LOS (Delta = 13 m) on a straight line from a small offset, vessel already at speed:
    (max |y_e| over the last 100 s, offset). Growth means the closed loop is unstable."""
    import numpy as np

    from usv_salvage.guidance import make_guidance
    from usv_salvage.guidance.closed_loop import run_closed_loop
    from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
    from usv_salvage.paths import LinePath
    from usv_salvage.types import VesselState

    line = LinePath((0.0, 0.0), (speed_mps * duration_s + 500.0, 0.0))
    run = run_closed_loop(make_guidance("los", PAPER_SIM, TABLE1_GAINS, lookahead_m=13.0), line, PAPER_SIM,
                          TABLE1_GAINS, VesselState(0.0, offset_m, 0.0, speed_mps), duration_s, speed_mps)
    return float(np.abs(run.cross_track_m[-1000:]).max()), offset_m


def magnitude_claims(outcome: ExperimentOutcome) -> list[Claim]:
    """The size of the errors, not only their ranking, and the reason they differ."""
    s = outcome.summaries
    grown, offset = straight_line_growth()
    return [
        Claim("Table 3: the interpolated path is followed with errors of the paper's size "
              "(PLOS RMSE 13.2 m, within a factor 1.5)", "13.212 m",
              f"{s['path-interpolated']['plos']['cte_rmse_m']:.3f} m",
              s["path-interpolated"]["plos"]["cte_rmse_m"] <= 1.5 * 13.212),
        Claim("Table 4: LOS follows the Dubins path with errors of the paper's size "
              "(RMSE 3.09 m, within a factor 1.5)", "3.092 m",
              f"{s['path-dubins']['los']['cte_rmse_m']:.3f} m",
              s["path-dubins"]["los"]["cte_rmse_m"] <= 1.5 * 3.092),
        Claim("Implicit in Tables 3-4: LOS with Delta = 13 m (Table 1) converges on a straight line at "
              "5 m/s with Table 1 gains", "converges (small errors)",
              f"from {offset} m the error grows to {grown:.1f} m within 300 s (limit cycle)",
              grown < offset),
    ]


EXPERIMENTS = [Experiment("paths", "Path following (Tables 3-4)", run_path_experiments, cost=3.5)]
