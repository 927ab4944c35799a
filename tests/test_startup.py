"""Start-up (issue 10): no kernel compiles (or is first loaded from the cache) inside `update`
after construction, for both salvage controllers (the predictive default on the "rescue"
mission, the paper's STT on "mission" and "target-moving"), and the Numba cache falls back to
a writable per-user location when the install is read-only."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from usv_salvage import _jit

# Run in a fresh interpreter: in the test process other tests have compiled everything already,
# which would make "nothing new compiled inside update" pass trivially.
_NO_COMPILE_IN_UPDATE = textwrap.dedent("""
    import json, math
    import numpy as np
    from usv_salvage import _jit
    from usv_salvage.model import actuate_propeller
    from usv_salvage.salvage.inputs import CheckedController
    from usv_salvage.scenarios import load_scenario
    from usv_salvage.scenarios.base import KIND_HANDLERS
    from usv_salvage.scenarios.kinds.target import build_controller

    inside = {}
    kinds = {}
    original = CheckedController.update      # both controllers' update
    measured = set()       # the controllers under test (not the warm-up's throwaway copies)

    def counted(self, *args, **kw):
        if id(self) not in measured:
            return original(self, *args, **kw)
        before = _jit.compiled_signatures()
        try:
            return original(self, *args, **kw)
        finally:
            after = _jit.compiled_signatures()
            for k, v in after.items():
                if v != before.get(k, 0):
                    inside[k] = inside.get(k, 0) + v - before.get(k, 0)

    CheckedController.update = counted
    calls = 0
    import dataclasses
    for name, law, seed, duration in (("rescue", None, 2, 400.0), ("mission", "plos", 1, 400.0),
                                      ("target-moving", "plos", 3, 150.0), ("mission", "los", 4, 250.0)):
        sc = load_scenario(name)
        if law is not None:
            sc = sc.with_value("guidance", "law", law)
        sc = dataclasses.replace(sc, duration_s=duration)
        sc = sc.with_value("sensor", "bearing_std_rad", 0.01).with_value("sensor", "range_std_m", 0.3)
        sc = sc.with_value("sensor", "dropout_probability", 0.1).with_value(
            "sensor", "outlier_probability", 0.03)
        ctrl = build_controller(sc)             # construction warms up
        measured.add(id(ctrl))
        kind = type(ctrl).__name__
        kinds[kind] = kinds.get(kind, 0) + int(round(duration / sc.dt_control_s))
        env = KIND_HANDLERS[sc.kind].environment(sc)
        rng = np.random.default_rng(seed)
        p, dt, x = sc.vessel.as_array(), sc.dt_control_s, sc.initial_state.as_array()
        nl = nr = 0.0
        for k in range(int(round(sc.duration_s / dt))):
            t = k * dt
            seen = env.observe_target(t, x[0], x[1], rng)
            b, r = seen if seen is not None else (None, None)
            if k % 97 == 13:      # an odd input now and then: float32, a rejection, a body frame
                out = ctrl.update(np.float32(t), type("N", (), dict(zip(
                    ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps"), map(np.float32, x))))(),
                    b, r)
            else:
                out = ctrl.update(t, type("N", (), dict(zip(
                    ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps"), x)))(), b, r, dt_s=dt)
            calls += 1
            nl = actuate_propeller(out.propellers.n_left_rps, nl, p, dt)
            nr = actuate_propeller(out.propellers.n_right_rps, nr, p, dt)
            x = sc.plant.advance(x, nl, nr, dt, env, p)
    print(json.dumps({"calls": calls, "compiled_inside_update": inside, "calls_by_controller": kinds}))
""")


def test_no_kernel_compiles_inside_update_after_construction():
    proc = subprocess.run([sys.executable, "-c", _NO_COMPILE_IN_UPDATE], capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["calls"] > 11_000
    assert res["calls_by_controller"]["PredictiveSalvageController"] >= 4_000
    assert res["calls_by_controller"]["SalvageController"] >= 7_000        # the paper's STT
    assert res["compiled_inside_update"] == {}


def test_every_kernel_is_registered():
    import usv_salvage.guidance.plos_kernels  # noqa: F401
    import usv_salvage.salvage  # noqa: F401

    names = set(_jit.compiled_signatures()) | {f"{d.py_func.__module__}.{d.py_func.__qualname__}"
                                               for d in _jit.DISPATCHERS if hasattr(d, "py_func")}
    assert any("plos_search" in n for n in names) and any("vessel_derivative" in n for n in names)


# --- the cache location -------------------------------------------------------------------------

def test_cache_next_to_the_sources_when_writable(tmp_path):
    choice = _jit.choose_cache({"HOME": str(tmp_path)}, package_dir=tmp_path / "pkg")
    assert choice.enabled and choice.directory is None and "next to the sources" in choice.reason


def test_cache_falls_back_to_a_per_user_directory_when_the_install_is_read_only(tmp_path):
    install = tmp_path / "site-packages" / "usv_salvage"
    home = tmp_path / "home"

    def writable(path) -> bool:             # a read-only install: nothing under site-packages
        return not str(path).startswith(str(tmp_path / "site-packages")) and _jit.writable_dir(path)

    choice = _jit.choose_cache({"HOME": str(home)}, package_dir=install, writable=writable)
    assert choice.enabled and choice.directory == str(home / ".cache" / "usv-salvage" / "numba")
    xdg = _jit.choose_cache({"HOME": str(home), "XDG_CACHE_HOME": str(tmp_path / "xdg")},
                            package_dir=install, writable=writable)
    assert xdg.directory == str(tmp_path / "xdg" / "usv-salvage" / "numba")
    # A read-only home too: a per-user directory under the temporary directory.
    only_tmp = _jit.choose_cache({"HOME": str(home), "TMPDIR": str(tmp_path / "tmp")},
                                 package_dir=install,
                                 writable=lambda p: str(p).startswith(str(tmp_path / "tmp"))
                                 and _jit.writable_dir(p))
    assert only_tmp.directory.startswith(str(tmp_path / "tmp"))
    assert "usv-salvage-numba-" in only_tmp.directory
    # Nothing writable at all: compile without a cache (and say so), never fail to import.
    none = _jit.choose_cache({"HOME": str(home)}, package_dir=install, writable=lambda p: False)
    assert not none.enabled and "no writable cache location" in none.reason
    # A NUMBA_CACHE_DIR that is not writable is skipped like the install.
    bad_env = _jit.choose_cache({"HOME": str(home), "NUMBA_CACHE_DIR": str(tmp_path / "site-packages" / "c")},
                                package_dir=install, writable=writable)
    assert bad_env.directory == str(home / ".cache" / "usv-salvage" / "numba")


_READ_ONLY_IMPORT = textwrap.dedent("""
    import errno, os, sys, tempfile, json
    ro = sys.argv[1]
    real_makedirs, real_tf = os.makedirs, tempfile.TemporaryFile

    def guard(path):
        if os.path.abspath(os.fspath(path)).startswith(ro):
            raise PermissionError(errno.EROFS, "Read-only file system", os.fspath(path))

    def makedirs(path, *a, **kw):
        guard(path)
        return real_makedirs(path, *a, **kw)

    def temporary_file(*a, dir=None, **kw):
        if dir is not None:
            guard(dir)
        return real_tf(*a, dir=dir, **kw)

    os.makedirs, tempfile.TemporaryFile = makedirs, temporary_file
    import usv_salvage, numba
    from usv_salvage import _jit
    from usv_salvage.angles import wrap_angle
    assert abs(wrap_angle(7.0) - (7.0 - 2 * 3.141592653589793)) < 1e-12
    print(json.dumps({"choice": _jit.CACHE.directory, "reason": _jit.CACHE.reason,
                      "numba_cache_dir": numba.config.CACHE_DIR}))
""")


def test_a_read_only_install_imports_and_caches_in_the_users_directory(tmp_path):
    """A read-only install simulated in a subprocess (the tests may run as root, for whom
    chmod does not make a directory read-only): writing under the package directory fails, as
    on a read-only file system, for this package's probe and for Numba's own."""
    import usv_salvage

    package = Path(usv_salvage.__file__).resolve().parent
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env["HOME"] = str(tmp_path / "home")
    proc = subprocess.run([sys.executable, "-c", _READ_ONLY_IMPORT, str(package)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    want = str(tmp_path / "home" / ".cache" / "usv-salvage" / "numba")
    assert res["choice"] == want and res["numba_cache_dir"] == want and "not writable" in res["reason"]
    assert any(Path(want).rglob("*.nbi")), "the kernel was not cached in the fallback directory"
