"""Identification: the trial plan, the log reader's errors, recovery of a general-model boat's
parameters from its noisy log, and refusal of a log that lacks a manoeuvre."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.boat import read_vessel_mapping
from usv_salvage.cli import main
from usv_salvage.errors import DataError, IdentificationError
from usv_salvage.identify import (
    FIT_PARAMETERS,
    LOG_COLUMNS,
    identify,
    read_trial_log,
    trial_log_from_columns,
    trial_plan,
)
from usv_salvage.model import drive_commanded
from usv_salvage.vessels import SMALL_BOAT

# A general-model boat with every term present: cross terms, a disturbance, lag (t_p = 0: the
# identification fixes it, see identify.fit).
TRUTH = SMALL_BOAT.replace(name="truth", disturbance_x_n=3.0, disturbance_n_nm=0.5, y_r_kgmps=20.0,
                           n_v_kgmps=-5.0, x_uu_kgpm=5.0, prop_lag_s=0.2, y_uv_kgpm=40.0, n_uv_kg=-10.0,
                           n_ur_kgm=8.0)
NOISE = {"x_m": 0.02, "y_m": 0.02, "heading_rad": 0.005, "u_mps": 0.02, "v_mps": 0.02, "r_radps": 0.005,
         "n_left_rps": 0.05, "n_right_rps": 0.05}
# Parameters that carry most of the motion, recovered within 3 %; all, including the cross terms
# and the correlated split of sway damping into Y_v, Y_uv |u| and Y_vv |v|, within 4 standard
# errors (measured: docs/decisions.md, "Identification recovers the general model").
MAIN = ("m_v_kg", "m_r_kgm2", "x_u_kgps", "n_r_kgm2ps", "n_rr_kgm2", "k_ahead_ns2", "k_astern_ns2",
        "disturbance_x_n")


def general_log(vessel, commands, seed=0):
    """The log of `vessel` (the package's general model) driven by `commands` at 10 Hz, noisy;
    returns (log columns, noise-free states)."""
    k = len(commands)
    states = np.empty((k + 1, 6))
    applied = np.empty((k, 2))
    drive_commanded(vessel.as_array(), np.zeros(6), 0.0, 0.0, np.ascontiguousarray(commands), 0.1, 5, 0.0,
                    0.0, states, applied)
    rng = np.random.default_rng(seed)
    cols = {"time_s": np.arange(k) * 0.1}
    for j, c in enumerate(("x_m", "y_m", "heading_rad", "u_mps", "v_mps", "r_radps")):
        cols[c] = states[:k, j] + NOISE[c] * rng.standard_normal(k)
    for j, c in enumerate(("n_left_rps", "n_right_rps")):
        cols[c] = applied[:, j] + NOISE[c] * rng.standard_normal(k)
    cols["n_left_cmd_rps"] = commands[:, 0]
    cols["n_right_cmd_rps"] = commands[:, 1]
    return cols, states[:k]


@pytest.fixture(scope="module")
def plan():
    return trial_plan(TRUTH.n_max_rps)


@pytest.fixture(scope="module")
def fitted(plan):
    cols, clean = general_log(TRUTH, plan.commands)
    log = trial_log_from_columns(cols, "general-model log")
    result = identify(log, length_m=TRUTH.length_m, beam_m=TRUTH.beam_m, n_max_rps=TRUTH.n_max_rps,
                      surge_mass_kg=TRUTH.m_u_kg, prop_half_spacing_m=TRUTH.prop_half_spacing_m)
    return result, clean


# --- trial plan --------------------------------------------------------------------------------

def test_plan_is_10hz_within_limits_and_starts_and_ends_at_rest(plan):
    assert np.allclose(np.diff(plan.time_s), 0.1)
    assert np.max(np.abs(plan.commands)) <= TRUTH.n_max_rps + 1e-12
    assert np.all(plan.commands[0] == 0.0) and np.all(plan.commands[-1] == 0.0)
    assert 240.0 <= plan.duration_s <= 480.0                      # a few minutes
    kinds = {s.manoeuvre for s in plan.segments}
    assert {"acceleration", "stop", "reverse", "turn-in-place", "turning-circle", "zig-zag"} <= kinds
    val = [s for s in plan.segments if s.part == "validation"]
    assert {"acceleration", "zig-zag", "turn-in-place", "reverse"} <= {s.manoeuvre for s in val}
    assert 1.0 - plan.validation_start_s / plan.duration_s >= 0.3  # the held-out 30 % is validation


def test_plan_is_deterministic_and_writes_its_files(tmp_path, plan):
    again = trial_plan(TRUTH.n_max_rps)
    assert np.array_equal(again.commands, plan.commands)
    csv_path, table = plan.write(tmp_path / "plan.csv")
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "time_s,n_left_rps,n_right_rps" and len(lines) == len(plan.time_s) + 1
    assert "manoeuvre" in table.read_text().splitlines()[0]


def test_plan_rejects_bad_limits():
    from usv_salvage.errors import ParameterError

    for bad in (0.0, -3.0, math.nan, 1e5):
        with pytest.raises(ParameterError, match="n_max_rps"):
            trial_plan(bad)


# --- log reader --------------------------------------------------------------------------------

def _write_log(tmp_path, rows, header=LOG_COLUMNS, name="log.csv"):
    path = tmp_path / name
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def _rows(n=700, dt=0.1):
    return [[round(k * dt, 3), 0, 0, 0, 1.0, 0, 0, 5, 5] for k in range(n)]


@pytest.mark.parametrize(("edit", "column", "row", "text"), [
    (lambda r: r[4].__setitem__(4, "abc"), "u_mps", 5, "not a number"),
    (lambda r: r[7].__setitem__(6, "nan"), "r_radps", 8, "finite"),
    (lambda r: r[10].__setitem__(0, r[9][0]), "time_s", 11, "strictly increasing"),
    (lambda r: [row.__setitem__(0, row[0] + 5.0) for row in r[300:]], "time_s", 301, "gap"),
])
def test_bad_log_values_name_file_column_and_row(tmp_path, edit, column, row, text):
    rows = _rows()
    edit(rows)
    path = _write_log(tmp_path, rows)
    with pytest.raises(DataError) as info:
        read_trial_log(path)
    msg = str(info.value)
    assert str(path) in msg and f"'{column}'" in msg and f"row {row} " in msg and text in msg


def test_bad_log_files_say_what_is_wrong(tmp_path):
    with pytest.raises(DataError, match="file not found"):
        read_trial_log(tmp_path / "none.csv")
    path = _write_log(tmp_path, _rows(), header=LOG_COLUMNS[:-1])
    with pytest.raises(DataError, match="n_right_rps"):
        read_trial_log(path)
    with pytest.raises(DataError, match="5 Hz"):
        read_trial_log(_write_log(tmp_path, _rows(n=300, dt=0.5), name="slow.csv"))
    with pytest.raises(DataError, match="60 s"):
        read_trial_log(_write_log(tmp_path, _rows(n=100), name="short.csv"))
    one_cmd = [r + [1.0] for r in _rows()]
    with pytest.raises(DataError, match="n_right_cmd_rps"):
        read_trial_log(_write_log(tmp_path, one_cmd, header=(*LOG_COLUMNS, "n_left_cmd_rps"), name="cmd.csv"))


def test_log_reader_unwraps_the_heading_and_ignores_extra_columns(tmp_path):
    rows = _rows()
    for k, r in enumerate(rows):
        r[3] = math.remainder(0.05 * k, 2.0 * math.pi)
        r.append(42)
    log = read_trial_log(_write_log(tmp_path, rows, header=(*LOG_COLUMNS, "battery_v")))
    assert np.allclose(np.diff(log.heading_rad), 0.05) and not log.has_commands


# --- identification -----------------------------------------------------------------------------

def test_identification_recovers_the_general_model(fitted):
    result, _clean = fitted
    for name in FIT_PARAMETERS:
        p = result.parameters[name]
        true = getattr(TRUTH, name)
        assert p.identified, name
        assert abs(p.value - true) <= 4.0 * p.std_error + 1e-9 * abs(true), (name, p.value, true, p.std_error)
        if name in MAIN:
            assert abs(p.value - true) <= 0.03 * abs(true), (name, p.value, true)
    assert abs(result.vessel.prop_lag_s - TRUTH.prop_lag_s) <= 0.02
    assert abs(result.vessel.ndot_max_rps2 / TRUTH.ndot_max_rps2 - 1.0) <= 0.05


def test_held_out_free_run_follows_the_true_motion(fitted):
    result, clean = fitted
    v = result.validation
    k0 = int(round(v.start_s / 0.1))
    truth = clean[k0:k0 + len(v.time_s), 3:6]
    for j, key in enumerate(("u_mps", "v_mps", "r_radps")):
        err = np.sqrt(np.mean((v.simulated[:, j] - truth[:, j]) ** 2)) / np.ptp(truth[:, j])
        assert err <= 0.02, (key, err)
        assert v.nrmse[key] <= 0.1
    assert result.validation.start_s >= 0.69 * (len(clean) * 0.1)


def _without_astern(plan):
    """The plan with no propeller astern except in the spins: reverse and stop parts stopped,
    the random parts' astern levels set to zero."""
    cmd = plan.commands.copy()
    for s in plan.segments:
        part = slice(int(round(s.start_s / 0.1)), int(round(s.end_s / 0.1)))
        if s.manoeuvre in ("reverse", "stop"):
            cmd[part] = 0.0
        elif s.manoeuvre in ("mixed", "slow"):
            cmd[part] = np.maximum(cmd[part], 0.0)
    return cmd


def test_a_log_without_reverse_is_refused_naming_the_manoeuvre(plan):
    cols, _ = general_log(TRUTH, _without_astern(plan), seed=1)
    log = trial_log_from_columns(cols, "no-reverse log")
    with pytest.raises(IdentificationError) as info:
        identify(log, length_m=2.0, beam_m=1.08, n_max_rps=TRUTH.n_max_rps)
    assert info.value.unidentified == {"k_astern_ns2": "reverse", "n_uv_kg": "reverse"}
    assert "'reverse'" in str(info.value) and "k_astern_ns2" in str(info.value)
    # Values set by hand instead: the rest is identified.
    result = identify(log, length_m=2.0, beam_m=1.08, n_max_rps=TRUTH.n_max_rps,
                      fixed={"k_astern_ns2": 0.25, "n_uv_kg": 0.0})
    assert result.vessel.k_astern_ns2 == 0.25 and "k_astern_ns2" not in result.parameters
    assert all(p.identified for p in result.parameters.values())


def test_a_log_without_turns_names_every_missing_manoeuvre(plan):
    cmd = plan.commands.copy()
    cmd[:, 1] = cmd[:, 0] = np.maximum(cmd[:, 0], 0.0)   # straight ahead only
    cols, _ = general_log(TRUTH, cmd, seed=2)
    with pytest.raises(IdentificationError) as info:
        identify(trial_log_from_columns(cols, "straight"), length_m=2.0, beam_m=1.08)
    missing = set(info.value.unidentified.values())
    assert {"reverse", "turn-in-place", "turning-circle", "zig-zag"} <= missing


def test_standard_errors_above_the_threshold_are_refused(plan):
    cols, _ = general_log(TRUTH, plan.commands, seed=3)
    log = trial_log_from_columns(cols, "strict")
    with pytest.raises(IdentificationError, match="standard errors too large"):
        identify(log, length_m=2.0, beam_m=1.08, surge_mass_kg=TRUTH.m_u_kg, max_relative_se=1e-4)


def test_identify_cli_writes_a_vessel_file_and_refuses_bad_input(tmp_path, plan, capsys):
    cols, _ = general_log(TRUTH, plan.commands, seed=4)
    path = trial_log_from_columns(cols, "x").write_csv(tmp_path / "trial.csv")
    out = tmp_path / "vessel.toml"
    assert main(["identify", str(path), "--length-m", "2", "--beam-m", "1.08", "--out", str(out),
                 "--no-plot"]) == 0
    import tomllib

    data = tomllib.loads(out.read_text())
    vessel = read_vessel_mapping(data["vessel"])
    assert vessel.kind == "general" and data["identification"]["validation_nrmse"]["max"] < 0.15
    bad = tmp_path / "bad.csv"
    bad.write_text(path.read_text().replace("\n3,", "\nthree,", 1))
    capsys.readouterr()
    assert main(["identify", str(bad), "--length-m", "2", "--beam-m", "1.08", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "'time_s'" in err and "row 31" in err
