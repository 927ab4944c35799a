"""The CLI end to end in a temporary folder."""

from __future__ import annotations

import json
import subprocess
import sys

from usv_salvage.cli import main


def test_scenarios_lists_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "controller-1ms" in out and "controller-0ms" in out


def test_run_json_writes_files(tmp_path, capsys):
    assert main(["run", "controller-1ms", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip())
    assert summary["heading_error_max_rad"] < 0.15
    assert abs(summary["speed_final_mps"] - 1.0) < 0.05
    for name in ("summary.json", "timeseries.csv", "timeseries.parquet", "figure.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_bad_input_gives_clear_error_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nkind = "controller"\nduration_s = 0\n')
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "duration_s" in err and "> 0" in err


def test_console_script_reproduce_subset(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "usv_salvage.cli", "reproduce", "--only", "controller",
         "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    report = (tmp_path / "report.md").read_text()
    assert "controller-1ms.png" in report and "| claim |" in report
    assert (tmp_path / "controller-1ms.png").exists()


def test_heldout_bad_input_names_the_field(tmp_path, capsys):
    assert main(["heldout", "--paths", "0", "--out", str(tmp_path)]) == 2
    assert "--paths" in capsys.readouterr().err
    assert main(["heldout", "--laws", "lso", "--out", str(tmp_path)]) == 2
    assert "lso" in capsys.readouterr().err
