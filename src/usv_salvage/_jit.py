"""One place that decides how hot kernels are compiled, and where their machine code is cached.

Every numeric kernel in the package is written once, in the subset of Python that Numba compiles,
and decorated with :func:`njit`. The same function object serves interpreted use too: Numba keeps
the original as ``kernel.py_func`` and honours ``NUMBA_DISABLE_JIT=1`` for a fully interpreted
run, so there is never a second hand-kept copy of the dynamics, controller or guidance.

Cache location (decided once, at import, before any kernel is decorated; `CACHE` says what was
chosen and why):
1. ``NUMBA_CACHE_DIR`` if it is set and writable (Numba's own rule);
2. otherwise next to the sources (``__pycache__`` of the package), Numba's default, so a second
   process (a CLI call, a Monte Carlo worker) does not pay compilation again;
3. if the install is read-only (a boat's computer, a system-wide install), a per-user directory:
   ``$XDG_CACHE_HOME/usv-salvage/numba`` (default ``~/.cache/usv-salvage/numba``), else
   ``<tmp>/usv-salvage-numba-<uid>``; it is set as Numba's cache directory for this process;
4. if nothing is writable, the kernels compile without a cache (every process compiles) and a
   warning says so.
Without a usable cache a cold start compiles every kernel, which `SalvageController` does in its
construction (figures: docs/decisions.md, "Cold-start latency").

Every dispatcher made here is listed in `DISPATCHERS`, so tests can check that nothing compiles
after start-up (`compiled_signatures`).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba

PACKAGE_DIR = Path(__file__).resolve().parent


def writable_dir(path: str | os.PathLike) -> bool:
    """The directory exists (or can be created) and a file can be written in it."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def user_cache_candidates(env: Mapping[str, str]) -> list[Path]:
    """Per-user fallback locations, in order of preference."""
    out: list[Path] = []
    xdg = env.get("XDG_CACHE_HOME")
    home = env.get("HOME")
    if xdg:
        out.append(Path(xdg) / "usv-salvage" / "numba")
    elif home:
        out.append(Path(home) / ".cache" / "usv-salvage" / "numba")
    uid = os.getuid() if hasattr(os, "getuid") else env.get("USERNAME", "user")
    out.append(Path(env.get("TMPDIR") or tempfile.gettempdir()) / f"usv-salvage-numba-{uid}")
    return out


@dataclass(frozen=True)
class CacheChoice:
    enabled: bool
    directory: str | None       # None: Numba's own choice (NUMBA_CACHE_DIR or next to the sources)
    reason: str


def choose_cache(env: Mapping[str, str], package_dir: Path = PACKAGE_DIR,
                 writable: Callable[[Any], bool] = writable_dir) -> CacheChoice:
    """Where the kernels' cache goes (see the module docstring); pure given `writable`."""
    user_dir = env.get("NUMBA_CACHE_DIR")
    if user_dir and writable(user_dir):
        return CacheChoice(True, None, f"NUMBA_CACHE_DIR={user_dir}")
    if writable(package_dir / "__pycache__"):
        return CacheChoice(True, None, f"next to the sources ({package_dir / '__pycache__'})")
    for candidate in user_cache_candidates(env):
        if writable(candidate):
            return CacheChoice(True, str(candidate), f"per-user fallback ({candidate}): the install "
                               f"({package_dir}) is not writable")
    return CacheChoice(False, None, "no writable cache location: kernels compile in every process")


def _apply(choice: CacheChoice) -> None:
    if choice.directory is not None:
        # Numba's UserProvidedCacheLocator reads config.CACHE_DIR when a kernel is decorated.
        numba.config.CACHE_DIR = choice.directory
    if not choice.enabled:
        warnings.warn(f"usv_salvage: {choice.reason}", RuntimeWarning, stacklevel=3)


CACHE = choose_cache(os.environ)
_apply(CACHE)

JIT_OPTIONS: dict[str, Any] = {"cache": CACHE.enabled, "nogil": True}
DISPATCHERS: list[Any] = []


def njit(*args: Any, **options: Any) -> Any:
    """`numba.njit` with the package's options (cache as decided above, nogil): `@njit`,
    `@njit(signature)` or `@njit(parallel=True)`. The dispatcher is recorded in DISPATCHERS."""
    opts = {**JIT_OPTIONS, **options}
    if len(args) == 1 and callable(args[0]) and not options and not isinstance(args[0], str):
        disp = numba.njit(**opts)(args[0])
        DISPATCHERS.append(disp)
        return disp

    def decorate(func: Callable) -> Any:
        disp = numba.njit(*args, **opts)(func)
        DISPATCHERS.append(disp)
        return disp

    return decorate


def compiled_signatures() -> dict[str, int]:
    """How many signatures each kernel has compiled (or loaded from the cache) so far."""
    out = {}
    for disp in DISPATCHERS:
        sigs = getattr(disp, "signatures", None)
        if sigs is None:   # NUMBA_DISABLE_JIT: a plain function
            continue
        out[f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"] = len(sigs)
    return out
