"""DIR/report.md and its figures for an `onboard` result (the plotting layer: it only reads the
result and the files the pipeline wrote)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from usv_salvage.params import GAIN_NAMES


def _fmt(value: Any, digits: int = 4) -> str:
    if isinstance(value, float):
        if math.isinf(value) or math.isnan(value):
            return str(value)
        return f"{value:.{digits}g}"
    return str(value)


def write_onboard_report(result: Any) -> dict[str, Path]:
    """Figures (identification.png, tuning/convergence.png, verify/histograms.png) and report.md."""
    from usv_salvage.plots.common import save
    from usv_salvage.plots.identify import plot_identification
    from usv_salvage.plots.tuning import plot_convergence

    out: Path = result.out_dir
    paths: dict[str, Path] = {}
    ident = result.identification
    paths["identification"] = save(plot_identification(ident, result.log), out / "identification.png")
    if result.tuning is not None:
        paths["convergence"] = save(plot_convergence(result.tuning), out / "tuning" / "convergence.png")
    if result.verify is not None and (out / "verify" / "runs.parquet").exists():
        import pandas as pd

        from usv_salvage.plots.campaign import save_campaign_histograms

        table = pd.read_parquet(out / "verify" / "runs.parquet")
        paths["histograms"] = save_campaign_histograms(table, out / "verify" / "histograms.png",
                                                       {"runs": result.verify["runs"]})
    lines = [f"# Boat '{result.boat.name}': identified, tuned and verified by `usv-salvage onboard`", ""]
    lines += [f"Trial log: `{ident.stats.get('source', '')}`. Configuration: `{out / 'boat.toml'}` "
              f"(`SalvageController.from_boat(\"{out}\")`, `usv-salvage run mission --boat {out}`, "
              f"`usv-salvage montecarlo --boat {out}`).", ""]
    v = ident.validation
    lines += ["## Identification", "",
              "General 3-DOF model fitted by multiple-shooting least squares "
              f"(`usv_salvage.identify`); the last part of the log from t = {v.start_s:.1f} s was held "
              "out and simulated free from its first logged state with the logged propeller speeds.", "",
              "| channel | held-out NRMSE | fitted-part NRMSE | noise std |", "|---|---|---|---|"]
    for key in ("u_mps", "v_mps", "r_radps"):
        lines.append(f"| {key} | {v.nrmse[key]:.3f} | {ident.fit_nrmse[key]:.3f} "
                     f"| {ident.noise_std[key]:.3g} |")
    lines += ["", "![identification](identification.png)", "",
              "| parameter | value | standard error | relative | determined by |", "|---|---|---|---|---|"]
    for name, p in ident.parameters.items():
        lines.append(f"| {name} | {_fmt(p.value)} | {_fmt(p.std_error, 2)} | {p.relative_se:.3f} "
                     f"| {p.manoeuvre} |")
    sc = ident.scale
    act = ident.actuator
    lines += ["", f"Scale: surge mass m_u = {_fmt(sc['surge_mass_kg'])} kg ({sc['surge_mass_source']}); "
              f"lever arm d0 = {_fmt(sc['prop_half_spacing_m'])} m ({sc['prop_half_spacing_source']}); "
              f"thrust deduction {sc['thrust_deduction']}. Motion does not depend on this scale.",
              f"Actuator: rate limit {_fmt(act['ndot_max_rps2'])} r/s^2, lag {_fmt(act['prop_lag_s'])} s "
              f"({act['source']}).", ""]
    c = result.capabilities
    lines += ["## Capabilities (calm water, identified model)", "", "| | |", "|---|---|",
              f"| top speed ahead / astern | {c.top_speed_mps:.3g} / {c.top_speed_astern_mps:.3g} m/s |",
              f"| cruise (0.8 x top) | {c.cruise_speed_mps:.3g} m/s at {c.cruise_propeller_rps:.3g} r/s |",
              f"| stopping distance / time from cruise | {c.stopping_distance_m:.3g} m / "
              f"{c.stopping_time_s:.3g} s |",
              f"| spin rate in place | {c.spin_rate_radps:.3g} rad/s |",
              f"| smallest turning radius at cruise | {c.min_turn_radius_m:.3g} m |", ""]
    if result.tuning is not None:
        t = result.tuning
        at = t.gains_at_bounds()
        lines += ["## Gains", "", "Boat-relative tuning study (`data/tuning-boat.toml`): J_c "
                  f"{t.j_initial:.3g} "
                  f"at the start (Table 1 carried over by the boat's scales), {t.j_best:.3g} after "
                  f"{len(t.evaluations)} evaluations (seed {t.seed}).", "",
                  "| gain | " + " | ".join(GAIN_NAMES) + " |", "|---|" + "---|" * len(GAIN_NAMES),
                  "| tuned | " + " | ".join(_fmt(x) for x in t.best.gains.as_array()) + " |", ""]
        if at:
            lines += ["At a bound of the study (the optimum may lie beyond): "
                      + ", ".join(f"{k} ({s})" for k, s in at.items()) + ".", ""]
        lines += ["![convergence](tuning/convergence.png)", ""]
    if result.verify is not None:
        vf = result.verify
        lo, hi = vf["success_rate_ci95"]
        lines += ["## Verification", "", f"{vf['runs']} randomised missions ({vf['scenario']} scenario) "
                  "on the "
                  "identified model with perception noise, drop-outs, outliers and current "
                  "(ranges: `verify/ranges.toml`).", "",
                  f"- captured: {vf['captured']} of {vf['runs']} ({vf['success_rate']:.1%}, 95 % CI "
                  f"{lo:.1%}-{hi:.1%}); failed runs {vf['failed_runs']}",
                  f"- hull contacts: {vf.get('hull_contacts', 'not reported')}"
                  + (f" ({vf['hull_contacts_source']})" if "hull_contacts_source" in vf else ""),
                  f"- not captured by cause: {vf['failures_by_cause'] or 'none'}", ""]
        if "histograms" in paths:
            lines += ["![verification](verify/histograms.png)", ""]
    lines += ["## Wall time", "", ", ".join(f"{k} {v:.1f} s" for k, v in result.wall_s.items()), ""]
    paths["report"] = out / "report.md"
    paths["report"].write_text("\n".join(lines))
    return paths
