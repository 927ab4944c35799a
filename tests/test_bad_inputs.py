"""Every malformed input of issue 10 through the CLI: exit code 2, one line naming the file and
the field (or the option), no traceback (an uncaught exception would fail the test), no hang
(runs that cannot finish are refused before they start). Plus a property test over scenario
fields: a value is either accepted and runs, or refused with a ScenarioError naming the field."""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from usv_salvage.cli import main
from usv_salvage.errors import ScenarioError
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.scenarios.base import builtin_dir

BUILTIN = builtin_dir()
RANGES = (Path(__file__).resolve().parents[1] / "src" / "usv_salvage" / "data" / "montecarlo.toml")


def text_of(name: str) -> str:
    return (BUILTIN / f"{name}.toml").read_text()


def edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def set_field(text: str, key: str, value: str) -> str:
    """Set `key = value` on its existing line."""
    new, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


def assert_named(code: int, err: str, *parts: str) -> None:
    """Exit 2, no traceback, one error line (argparse prints its usage before it) naming it all."""
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(lines) == 1, err
    for part in parts:
        assert part in lines[0], (part, err)


# --- files that are not UTF-8 text -----------------------------------------------------------

BAD_FILES = {
    "binary": bytes(range(256)) * 4,
    "utf16": "name = \"x\"\nkind = \"controller\"\n".encode("utf-16"),
    "latin1": "name = \"café\"\nkind = \"controller\"\nduration_s = 5.0\n".encode("latin-1"),
}


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
@pytest.mark.parametrize("role", ["scenario", "gains", "ranges"])
def test_binary_utf16_latin1_files_are_named(tmp_path, capsys, kind, role):
    path = tmp_path / f"{kind}.toml"
    path.write_bytes(BAD_FILES[kind])
    out = str(tmp_path / "out")
    argv = {"scenario": ["run", str(path), "--out", out, "--no-plot"],
            "gains": ["run", "target-stationary", "--gains", str(path), "--out", out, "--no-plot"],
            "ranges": ["montecarlo", "--runs", "2", "--ranges", str(path), "--out", out,
                       "--workers", "0"]}[role]
    code, err = run_cli(capsys, *argv)
    assert_named(code, err, str(path), "'<file>'")
    assert {"binary": "binary", "utf16": "UTF-16", "latin1": "not UTF-8"}[kind] in err


def test_a_device_or_a_directory_is_not_read(tmp_path, capsys):
    for path in ("/dev/zero", str(tmp_path)):
        code, err = run_cli(capsys, "run", path, "--out", str(tmp_path / "o"))
        assert_named(code, err, path, "not a regular file")


# --- scenario fields --------------------------------------------------------------------------

TS = text_of("target-stationary")
C1 = text_of("controller-1ms")
PD = text_of("path-dubins")

SCENARIO_CASES = [
    # (id, text, field named, a word of what was expected)
    ("duration 1e12", set_field(TS, "duration_s", "1e12"), "duration_s", "the limit is"),
    ("duration 1e6", set_field(TS, "duration_s", "1e6"), "duration_s", "GB of results"),
    ("duration 1e-9", set_field(TS, "duration_s", "1e-9"), "duration_s", "at least one control period"),
    ("dt 50 / duration 5", set_field(set_field(TS, "duration_s", "5.0"), "dt_control_s", "50"),
     "dt_control_s", "control period"),
    ("dt 10", set_field(TS, "dt_control_s", "10"), "dt_control_s", "[0.001, 1] s"),
    ("dt above salvage.max_dt_s", edit(set_field(TS, "dt_control_s", "0.5"), "workspace_radius_m = 6.25",
                                       "workspace_radius_m = 6.25\nmax_dt_s = 0.2\nnominal_dt_s = 0.1"),
     "dt_control_s", "salvage.max_dt_s"),
    ("substep 1e-7", TS.replace("dt_control_s = 0.1", "dt_control_s = 0.1\nplant_substep_s = 1e-7"),
     "plant_substep_s", "RK4 sub-steps"),
    ("current 100", TS + "\n[current]\nspeed_mps = 100\n", "current.speed_mps", "top speed"),
    ("psi 1e300", set_field(TS, "psi_rad", "1e300"), "initial_state.psi_rad", "|psi_rad| <="),
    ("u 1e6", edit(TS, "psi_rad = 0.0", "psi_rad = 0.0\nu_mps = 1e6"), "initial_state.u_mps", "top speed"),
    ("target on the USV", edit(edit(TS, "x_m = 41.0", "x_m = 0.0"), "y_m = 43.0", "y_m = 0.0"),
     "target.x_m", "inside the hull"),
    ("workspace 1e9", set_field(TS, "workspace_radius_m", "1e9"), "salvage.workspace_radius_m",
     "hull length"),
    ("unknown salvage key", edit(TS, "workspace_radius_m = 6.25", "workspace_radius_m = 6.25\nworkspce = 3"),
     "salvage.workspce", "workspace_radius_m"),
    ("follow speed 0", PD + "\n[follow]\nspeed_mps = 0\n" if "[follow]" not in PD
     else set_field(PD, "speed_mps", "0"), "follow.speed_mps", "> 0"),
    ("metrics past the end", set_field(C1, "metrics_after_s", "1e5"), "command.metrics_after_s",
     "would be empty"),
]


def table_cases(table):
    """Parametrize over a table of (id, text, field named, a word of what was expected)."""
    return pytest.mark.parametrize(("text", "field", "expected"), [c[1:] for c in table],
                                   ids=[c[0] for c in table])


@table_cases(SCENARIO_CASES)
def test_bad_scenario_fields_exit_2_naming_file_and_field(tmp_path, capsys, text, field, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = run_cli(capsys, "run", str(path), "--out", str(tmp_path / "o"), "--no-plot")
    assert_named(code, err, str(path), f"'{field}'", expected)


def test_the_unknown_salvage_key_lists_the_real_keys(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(edit(TS, "workspace_radius_m = 6.25", "workspace_radius_m = 6.25\nworkspce = 3"))
    _, err = run_cli(capsys, "run", str(path), "--out", str(tmp_path / "o"))
    assert "known here: []" not in err and "'lost_timeout_s'" in err and "did you mean" in err


# --- options ------------------------------------------------------------------------------------

@pytest.mark.parametrize(("argv", "option"), [
    (["run", "target-stationary", "--seed", "-5"], "--seed"),
    (["run", "path-dubins", "--guidance", "bogus"], "--guidance"),
    (["run", "controller-1ms", "--guidance", "plos"], "--guidance"),
    (["montecarlo", "--runs", "0"], "--runs"),
    (["montecarlo", "--seed", "-1"], "--seed"),
    (["montecarlo", "--workers", "-2"], "--workers"),
    (["montecarlo", "--replay", "-1"], "--replay"),
    (["tune", "--evaluations", "0"], "--evaluations"),
    (["compare", "path-dubins", "--duration", "nan"], "--duration"),
    (["reproduce", "--workers", "0"], "--workers"),
])
def test_bad_options_are_blamed_on_the_option(tmp_path, capsys, argv, option):
    code, err = run_cli(capsys, *argv, "--out", str(tmp_path / "o"))
    assert_named(code, err, option)
    assert "guidance.law" not in err


def test_an_output_folder_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, err = run_cli(capsys, "run", "controller-0ms", "--out", str(blocker / "sub"), "--no-plot")
    assert_named(code, err, str(blocker))


# --- ranges files ---------------------------------------------------------------------------------

RANGE_TEXT = RANGES.read_text()
RANGE_CASES = [
    ("negative distance", set_field(RANGE_TEXT, "target_distance_m", "[-50.0, -10.0]"),
     "inputs.target_distance_m", "low end"),
    ("distance zero", set_field(RANGE_TEXT, "target_distance_m", "[0.0, 100.0]"),
     "inputs.target_distance_m", "inside the hull"),
    ("probability above 1", set_field(RANGE_TEXT, "dropout_probability", "[0.5, 1.5]"),
     "inputs.dropout_probability", "high end"),
    ("low above high", set_field(RANGE_TEXT, "range_std_m", "[0.5, 0.1]"), "inputs.range_std_m",
     "low <= high"),
    ("current 100", set_field(RANGE_TEXT, "current_speed_mps", "100.0"), "inputs.current_speed_mps",
     "top speed"),
    ("duration too long", edit(RANGE_TEXT, "# duration_s = 300.0", "duration_s = 1e9"),
     "campaign.duration_s", "the limit is"),
    ("no such scenario", set_field(RANGE_TEXT, "scenario", '"nope"'), "campaign.scenario", "built-in"),
    ("unknown input", edit(RANGE_TEXT, "\n[inputs]\n", "\n[inputs]\nwind_mps = 3.0\n"), "inputs.wind_mps",
     "not an input"),
]


@table_cases(RANGE_CASES)
def test_bad_ranges_are_blamed_on_the_ranges_file(tmp_path, capsys, text, field, expected):
    path = tmp_path / "ranges.toml"
    path.write_text(text)
    code, err = run_cli(capsys, "montecarlo", "--runs", "2", "--ranges", str(path), "--out",
                        str(tmp_path / "mc"), "--workers", "0")
    assert_named(code, err, str(path), f"'{field}'", expected)
    assert "montecarlo:" not in err.split(str(path))[0]   # not blamed on "montecarlo"
    assert not (tmp_path / "mc" / "parts").exists()        # refused before any run


def test_a_bad_base_scenario_of_a_ranges_file_names_both(tmp_path, capsys):
    scen = tmp_path / "ws.toml"
    scen.write_text(set_field(text_of("mission"), "workspace_radius_m", "1e9"))
    path = tmp_path / "ranges.toml"
    path.write_text(set_field(RANGE_TEXT, "scenario", f'"{scen}"'))
    code, err = run_cli(capsys, "montecarlo", "--runs", "2", "--ranges", str(path), "--out",
                        str(tmp_path / "mc"), "--workers", "0")
    assert_named(code, err, str(path), "'campaign.scenario'", "salvage.workspace_radius_m")


# --- property: scenario fields ----------------------------------------------------------------

_values = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, -1e300, 1e12, -1.0, 0.1, 1.0, 10.0, 1e6]),
    st.integers(-10**6, 10**6),
    st.booleans(), st.text(alphabet="abz 09._-", max_size=5), st.lists(st.floats(-10, 10), max_size=3),
)
_FIELDS = [
    ("target-stationary", "duration_s"), ("target-stationary", "dt_control_s"),
    ("target-stationary", "[initial_state] x_m"), ("target-stationary", "[initial_state] psi_rad"),
    ("target-stationary", "[initial_state] u_mps"), ("target-stationary", "[initial_state] r_radps"),
    ("target-stationary", "[target] x_m"), ("target-stationary", "[target] vx_mps"),
    ("target-stationary", "[salvage] workspace_radius_m"), ("target-stationary", "[sensor] range_std_m"),
    ("target-stationary", "[sensor] dropout_probability"), ("target-stationary", "[current] speed_mps"),
    ("target-stationary", "[salvage] max_dt_s"), ("target-stationary", "[salvage] lost_timeout_s"),
    ("controller-1ms", "[command] metrics_after_s"), ("controller-1ms", "plant_substep_s"),
    ("path-dubins", "[follow] speed_mps"), ("path-dubins", "[initial_state] v_mps"),
]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else "inf")
    return str(v)


def _with_field(name: str, field: str, value) -> str:
    text = text_of(name)
    data = tomllib.loads(text)
    if field.startswith("["):
        section, key = field[1:].split("] ")
        data.setdefault(section, {})[key] = value
    else:
        data[field] = value
    if name != "controller-1ms":          # keep the runs short: a property test, not a campaign
        data.setdefault("duration_s", 1.0)
    return _dump(data)


def _dump(data: dict, prefix: str = "") -> str:
    plain = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    tables = [_dump(v, f"{prefix}{k}.") for k, v in data.items() if isinstance(v, dict)]
    head = [f"[{prefix[:-1]}]"] if prefix else []
    return "\n".join(head + plain) + "\n" + "".join("\n" + t for t in tables)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(case=st.sampled_from(_FIELDS), value=_values)
def test_a_scenario_field_is_accepted_and_runs_or_refused_naming_it(tmp_path, case, value):
    name, field = case
    path = tmp_path / "p.toml"
    path.write_text(_with_field(name, field, value))
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        assert str(path) in str(exc) and exc.field
        key = field.split("] ")[-1]
        assert key in str(exc) or exc.field in ("duration_s", "dt_control_s", "plant_substep_s",
                                                "target.x_m"), str(exc)
        return
    import dataclasses

    short = dataclasses.replace(sc, duration_s=min(sc.duration_s, 2.0))
    if sc.kind == "controller":
        short = short.with_value("command", "metrics_after_s", 0.0)
    try:
        run = run_scenario(short)
    except ScenarioError as exc:      # a run the model cannot integrate: refused, named
        assert str(path) in str(exc)
        return
    for value in run.summary.values():
        if isinstance(value, float):
            assert math.isfinite(value)


@pytest.mark.parametrize("name", ["target-stationary", "mission", "controller-1ms", "path-dubins"])
@pytest.mark.parametrize("periods", [1, 2])
def test_a_run_of_one_or_two_periods_summarises(tmp_path, capsys, name, periods):
    """Issue 10: duration_s = 1e-9, or dt_control_s = 50 with duration_s = 5, raised IndexError
    in target_summary; the shortest runs now either are refused (above) or summarise."""
    text = set_field(text_of(name), "duration_s", str(0.1 * periods))
    if name == "controller-1ms":
        text = set_field(text, "metrics_after_s", "0.0")
    path = tmp_path / "short.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "o"), "--json", "--no-plot"])
    out = capsys.readouterr().out
    assert code == 0
    summary = json.loads(out)
    assert summary.get("duration_s", 0.1 * periods) == pytest.approx(0.1 * periods)
    assert len((tmp_path / "o" / "timeseries.csv").read_text().splitlines()) == 1 + periods
