"""Campaign process handling (issue 10): Ctrl-C ends with one line and exit 130, SIGTERM and the
parent's death end the workers (no orphans, no lingering resource tracker), a worker killed with
SIGKILL costs only its own run. Each test runs a campaign in a subprocess of its own session and
checks, through /proc, that nothing of that session is left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from usv_salvage.campaign import read_parts

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _stat(pid: int) -> tuple[int, int] | None:
    """(ppid, session) of a process, None if it is gone (or a zombie)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    if fields[0] == "Z":
        return None
    return int(fields[1]), int(fields[3])


def session_processes(sid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            st = _stat(int(entry.name))
            if st is not None and st[1] == sid:
                out.append(int(entry.name))
    return out


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def workers_of(pid: int) -> list[int]:
    return [p for p in session_processes(pid) if p != pid and _stat(p) and _stat(p)[0] == pid
            and "resource_tracker" not in cmdline(p)]


def _sigint_default() -> None:
    """In the child before exec: SIGINT at its default, as in a terminal. A test suite started in
    the background of a shell without job control (`cmd &`, as some CI runners do) inherits an
    ignored SIGINT, and Python then leaves it ignored: the Ctrl-C test could not be a test."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(tmp_path: Path, n_runs: int = 40, workers: int = 2, delay_s: float = 0.2):
    out = tmp_path / "camp"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "campaign_helpers.py"), str(out), str(n_runs), str(workers),
         str(delay_s)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, env=env, preexec_fn=_sigint_default)
    return proc, out


def wait_for_rows(proc, out: Path, n: int, timeout_s: float = 90.0) -> None:
    t0 = time.monotonic()
    while len(read_parts(out)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout_s, "the campaign did not start"
        time.sleep(0.05)


def assert_session_gone(sid: int, timeout_s: float = 10.0) -> None:
    t0 = time.monotonic()
    while True:
        left = session_processes(sid)
        if not left:
            return
        if time.monotonic() - t0 > timeout_s:
            info = {p: cmdline(p) for p in left}
            for p in left:
                os.kill(p, signal.SIGKILL)
            raise AssertionError(f"processes left {timeout_s} s after the end: {info}")
        time.sleep(0.1)


def test_ctrl_c_saves_the_runs_and_ends_with_one_line(tmp_path):
    # 200 runs of 0.2 s: the signal always lands mid-campaign, however late the first rows show
    # (with 40 the whole campaign could end before the signal on a loaded CI machine).
    proc, out = start(tmp_path, n_runs=200)
    wait_for_rows(proc, out, 4)
    assert len(workers_of(proc.pid)) == 2
    os.killpg(proc.pid, signal.SIGINT)          # what a terminal sends: to every process
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
    saved = len(read_parts(out))
    assert lines == [f"usv-salvage: {saved} runs saved; run the same command to resume"]
    assert 4 <= saved < 200
    assert not list((out / "parts").glob("*.tmp"))
    assert_session_gone(proc.pid)


def test_sigterm_ends_the_workers(tmp_path):
    proc, out = start(tmp_path)
    wait_for_rows(proc, out, 2)
    os.kill(proc.pid, signal.SIGTERM)           # only the parent, as a service manager does
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "runs saved; run the same command to resume" in err and "Traceback" not in err
    assert_session_gone(proc.pid)


def test_the_parents_death_ends_the_workers_and_the_resource_tracker(tmp_path):
    proc, out = start(tmp_path)
    wait_for_rows(proc, out, 2)
    assert len(workers_of(proc.pid)) == 2
    os.kill(proc.pid, signal.SIGKILL)           # a time-out kills the parent: no cleanup at all
    proc.communicate(timeout=30)
    assert_session_gone(proc.pid)


def test_a_killed_worker_costs_only_its_own_run(tmp_path):
    proc, out = start(tmp_path, n_runs=30)
    wait_for_rows(proc, out, 3)
    victim = workers_of(proc.pid)[0]
    os.kill(victim, signal.SIGKILL)
    stdout, err = proc.communicate(timeout=90)
    rows = read_parts(out)
    lost = 30 - len(rows)
    assert lost <= 1, err                        # the run it was on, nothing else
    if lost:
        assert proc.returncode == 1, err
        assert "1 runs lost to workers that died" in err and "SIGKILL" in err
        assert "29 runs saved" in err and "Traceback" not in err
    else:                                        # killed between two runs
        assert proc.returncode == 0, err
    assert_session_gone(proc.pid)
    # The same campaign again runs what was lost (in-process here: the pool was tested above).
    again, out2 = start(tmp_path, n_runs=30, workers=0)
    again.communicate(timeout=90)
    assert again.returncode == 0 and sorted(read_parts(out2)) == list(range(30))
