"""Identification trials through MAVLink: the plan, its player, and a lockstep run on the emulator
that writes the identification log (checked against the emulator's ground truth)."""

from __future__ import annotations

import csv

import pytest

from onwater_emulator import HOLD, LockstepWorld
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.onwater import Companion, CompanionSettings, load_companion_boat, replay_log
from usv_salvage.onwater.trial import LOG_COLUMNS, TrialPlan, trial_controller_factory
from usv_salvage.types import VesselState

BOAT = load_companion_boat("paper-sim")
N_MAX = BOAT.vessel.n_max_rps


def plan_rows():
    """Still, ahead, a turn, astern, still (10 Hz rows)."""
    rows = []
    for k in range(400):
        t = 0.1 * k
        if t < 3:
            n = (0.0, 0.0)
        elif t < 15:
            n = (10.0, 10.0)
        elif t < 25:
            n = (12.0, 4.0)
        elif t < 33:
            n = (-8.0, -8.0)
        else:
            n = (0.0, 0.0)
        rows.append([round(t, 1), *n])
    return rows


def write_plan(path, rows, header="time_s,n_left_rps,n_right_rps"):
    path.write_text(header + "\n" + "".join(f"{t},{a},{b}\n" for t, a, b in rows))
    return path


def test_plan_is_read_and_held_between_rows(tmp_path):
    plan = TrialPlan.from_csv(write_plan(tmp_path / "p.csv", plan_rows()))
    assert plan.duration_s == pytest.approx(40.0)
    assert plan.command_at(0.0) == (0.0, 0.0)
    assert plan.command_at(3.05) == (10.0, 10.0) and plan.command_at(14.99) == (10.0, 10.0)
    assert plan.command_at(40.0) is None and plan.command_at(-0.1) is None
    plan.check_limits(N_MAX)
    with pytest.raises(ParameterError, match="row 31.n_left_rps"):
        plan.check_limits(9.0)


@pytest.mark.parametrize(
    "text,field",
    [
        ("time_s,n_left_rps\n0,1\n", "n_right_rps"),
        ("time_s,n_left_rps,n_right_rps\n0,1,1\n0.1,x,1\n", "line 3.n_left_rps"),
        ("time_s,n_left_rps,n_right_rps\n0,1,1\n0.1,nan,1\n", "line 3.n_left_rps"),
        ("time_s,n_left_rps,n_right_rps\n0,1,1\n0,1,1\n", "data row 2.time_s"),
        ("time_s,n_left_rps,n_right_rps\n0,1,1\n", "time_s"),
    ],
)
def test_a_bad_plan_is_an_error_naming_the_line_and_column(tmp_path, text, field):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        TrialPlan.from_csv(p)
    assert exc.value.field == field and str(p) in str(exc.value)


def test_the_player_keeps_its_clock_across_a_rebuild():
    plan = TrialPlan.from_rows(plan_rows())
    make = trial_controller_factory(plan)
    a = make()
    assert a.update(100.0, VesselState()).propellers.n_left_rps == 0.0
    b = make()  # rebuilt after a failsafe: continues at plan time 5 s, not from 0
    out = b.update(105.0, VesselState())
    assert out.phase == "trial" and out.propellers.n_left_rps == 10.0
    assert out.diagnostics["trial_time_s"] == pytest.approx(5.0)
    assert b.update(141.0, VesselState()).phase == "trial_done"


def test_cli_trial_arguments_are_checked(tmp_path, capsys):
    from usv_salvage.cli import main

    plan = write_plan(tmp_path / "p.csv", plan_rows())
    bad_ap = tmp_path / "esc.toml"
    bad_ap.write_text("[autopilot]\npwm_range_us = 0\n")
    base = ["mavlink", "--connect", "udpout:127.0.0.1:9", "--boat", "paper-sim"]
    cases = [
        (["--trial", str(plan)], "log-csv"),
        (["--trial", str(plan), "--log-csv", str(tmp_path / "l.csv"), "--output", "guided"], "output"),
        (["--log-csv", str(tmp_path / "l.csv"), "--target", "udp:127.0.0.1:0"], "log-csv"),
        ([], "target"),
        (["--trial", str(plan), "--log-csv", str(tmp_path / "l.csv"), "--n-max-rps", "15"], "n-max-rps"),
        (["--trial", str(plan), "--log-csv", str(tmp_path / "l.csv"), "--autopilot", str(bad_ap)],
         "autopilot.pwm_range_us"),
        (["--trial", str(tmp_path / "missing.csv"), "--log-csv", str(tmp_path / "l.csv")], "missing.csv"),
    ]
    for extra, word in cases:
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert word in err and err.startswith("usv-salvage: error:"), (extra, err)


class Trial:
    def __init__(self, tmp_path, rows=None, boat=BOAT, **emulator_kw):
        self.world = LockstepWorld(BOAT.vessel, None, initial=VesselState(), autopilot=boat.autopilot,
                                   **emulator_kw)
        self.emu = self.world.emu
        self.plan = TrialPlan.from_rows(rows or plan_rows())
        self.csv = tmp_path / "trial.csv"
        self.mcap = tmp_path / "trial.mcap"
        self.cycles = []
        settings = CompanionSettings(output="thrust", arm=True)
        self.comp = Companion(self.world.companion_port, boat, None, settings,
                              log_path=self.mcap, clock=self.world.clock, trial=self.plan,
                              trial_log_path=self.csv, on_cycle=lambda i, o: self.cycles.append((i, o)))

    def run(self, duration_s=120.0):
        self.summary = self.comp.run(duration_s)
        with open(self.csv, newline="") as f:
            reader = csv.reader(f)
            self.header = next(reader)
            self.rows = [[float(v) for v in r] for r in reader]
        return self.summary

    def start(self):
        return next(i.t_s for i, o in self.cycles if o.control is not None)


def truth_at(emu, t_s):
    h = min(emu.history, key=lambda e: abs(e.t_s - t_s))
    return h


def test_trial_on_the_emulator_writes_the_identification_log(tmp_path):
    tr = Trial(tmp_path)
    s = tr.run()
    assert tr.comp.stop_reason == "trial complete"
    assert tr.header == list(LOG_COLUMNS)
    start = tr.start()
    assert s.trial_rows == len(tr.rows) and 390 <= len(tr.rows) <= 402  # one per navigation sample
    assert s.trial_rows_predicted <= 2  # SERVO_OUTPUT_RAW was there (all but the first rows)
    times = [r[0] for r in tr.rows]
    assert times[0] >= 0.0 and all(b > a for a, b in zip(times, times[1:], strict=False))
    worst = {"pos": 0.0, "psi": 0.0, "vel": 0.0, "r": 0.0}
    # the rows are stamped with the autopilot's clock mapped onto the companion's (TimeSync: the
    # least-delayed message defines the offset, here one emulator step)
    offset = tr.comp.nav.sync.offset_s
    assert 0.0 <= offset <= 0.05 + 1e-9
    for t, x, y, psi, u, v, r, _nl, _nr, cl, cr in tr.rows:
        h = truth_at(tr.emu, start + t - offset)
        assert abs(h.t_s - (start + t - offset)) < 1e-6  # the navigation sample's own time
        st = h.state
        worst["pos"] = max(worst["pos"], abs(x - st.x_m), abs(y - st.y_m))
        worst["psi"] = max(worst["psi"], abs(psi - st.psi_rad))
        worst["vel"] = max(worst["vel"], abs(u - st.u_mps), abs(v - st.v_mps))
        worst["r"] = max(worst["r"], abs(r - st.r_radps))
        # commanded: the plan at the period this row was written in (within one period of its stamp)
        planned = [tr.plan.command_at(t + d / 100) or (0.0, 0.0) for d in range(0, 11)]
        assert (cl, cr) in planned, t
    # GLOBAL_POSITION_INT's 1e-7 deg and ATTITUDE's float32 are the resolution
    assert worst["pos"] < 0.02 and worst["vel"] < 0.01 and worst["r"] < 1e-4
    assert worst["psi"] < 1e-4  # continuous heading (the turn goes past +-pi)
    assert max(r[3] for r in tr.rows) - min(r[3] for r in tr.rows) > 2 * 3.1416
    # applied = the servo outputs mapped back (quantised to the RC control values: 1 % throttle)
    close = [abs(nl - cl) <= 0.2 and abs(nr - cr) <= 0.2 for _t, *_s, nl, nr, cl, cr in tr.rows]
    assert sum(close) >= 0.97 * len(close)
    report, _ = replay_log(tr.mcap)
    assert report.identical, report.first_mismatch
    assert report.phases.get("trial", 0) >= 390


def test_the_applied_speeds_show_the_autopilots_slew(tmp_path):
    """With MOT_SLEWRATE left at ArduPilot's 100 %/s the servos lag the commands; the log's
    applied speeds are the servos', so the lag is in the data, and the companion warns."""
    tr = Trial(tmp_path, slew_pct_per_s=100.0, params={"MOT_SLEWRATE": 100.0})
    s = tr.run()
    assert "MOT_SLEWRATE" in s.parameter_mismatches
    after_step = [r for r in tr.rows if 3.15 <= r[0] <= 3.5]  # 0 -> 10 r/s (67 %) at 3 s
    assert after_step and all(r[7] < 0.7 * r[9] for r in after_step)
    later = [r for r in tr.rows if 5.0 <= r[0] <= 14.0]
    assert all(abs(r[7] - r[9]) <= 0.2 for r in later)


def test_failsafe_during_a_trial_commands_neutral_and_the_plan_goes_on(tmp_path):
    tr = Trial(tmp_path)
    tr.emu.at(12.0, "silence", 3.0, 0.0)
    tr.run()
    start = tr.start()
    fs = [i.t_s - start for i, o in tr.cycles if o.reason.startswith("no autopilot heartbeat for")]
    assert fs
    rows_in_fs = [r for r in tr.rows if fs[0] + 0.1 <= r[0] <= fs[-1] - 0.1]
    assert rows_in_fs and all(r[9] == 0.0 and r[10] == 0.0 for r in rows_in_fs)
    after = [r for r in tr.rows if fs[-1] + 0.3 <= r[0] <= 24.5]
    assert after and all((r[9], r[10]) == (12.0, 4.0) for r in after if r[0] > 15.2)
    assert tr.comp.stop_reason == "trial complete"


def test_operator_takeover_ends_the_trial(tmp_path):
    tr = Trial(tmp_path)
    tr.emu.at(20.0, "operator_set_mode", HOLD)
    s = tr.run()
    assert tr.comp.stop_reason == "trial ended: mode changed to HOLD"
    released = [o.command.kind for _i, o in tr.cycles if o.state == "released"]
    assert released[:1] == ["rc_release"]
    assert any("sent rc_release" in e for _t, e in s.events)
    assert not tr.emu._rc and tr.emu.mode == HOLD
    assert tr.rows and tr.rows[-1][0] < 20.0


def test_a_stalled_period_loses_no_row(tmp_path):
    """The log has a row for every position sample the autopilot streamed, also those a period
    that ran 1.5 s late read in one burst (the log does not depend on the loop's timing)."""
    tr = Trial(tmp_path)
    clock = tr.world.clock

    def on_cycle(i, o):
        tr.cycles.append((i, o))
        if len(tr.cycles) == 150:
            clock.spend(1.5)  # simulated work: the emulator goes on streaming meanwhile

    tr.comp.on_cycle = on_cycle
    s = tr.run()
    assert s.missed_deadlines == 1
    stall = tr.cycles[149][0].t_s - tr.start()  # plan time of the slow period
    t = [r[0] for r in tr.rows if stall - 1.0 <= r[0] <= stall + 3.0]
    gaps = [b - a for a, b in zip(t, t[1:], strict=False)]
    assert len(t) >= 39 and max(gaps) < 0.1 + 1e-6


def test_a_trial_before_the_boat_has_a_model(tmp_path):
    """No boat.toml yet: the trial needs only n_max and the ESC calibration (--n-max-rps,
    --autopilot FILE); the log replays and draws."""
    from usv_salvage.onwater.boat import read_autopilot_file, trial_boat

    esc = tmp_path / "esc.toml"
    esc.write_text("[autopilot]\nn_rps = [-15, 0, 15]\npwm_us = [1100, 1500, 1900]\n")
    boat = trial_boat(N_MAX, read_autopilot_file(esc))
    tr = Trial(tmp_path, boat=boat)
    s = tr.run()
    assert tr.comp.stop_reason == "trial complete" and s.trial_rows >= 390
    steady = [r for r in tr.rows if 5.0 <= r[0] <= 14.5]
    assert all(abs(r[7] - 10.0) <= 0.2 for r in steady)  # 10 r/s through the table: servo 1767 us
    from usv_salvage.cli import main

    assert main(["replay", str(tr.mcap), "--out", str(tmp_path / "replay"), "--no-plot"]) == 0
    with pytest.raises(ParameterError, match="n_max_rps"):
        trial_boat(0.0)
    with pytest.raises(ParameterError, match="boat model"):
        Companion(tr.world.companion_port, boat, None, CompanionSettings(output="thrust"))
