"""One place that decides how hot kernels are compiled.

Every numeric kernel in the package is written once, in the subset of Python that Numba compiles,
and decorated with :func:`njit`. The same function object serves interpreted use too: Numba keeps
the original as ``kernel.py_func`` and honours ``NUMBA_DISABLE_JIT=1`` for a fully interpreted
run, so there is never a second hand-kept copy of the dynamics, controller or guidance.
"""

from __future__ import annotations

import numba

# cache=True writes the compiled machine code next to the sources so a second process (a CLI
# call, a worker of a Monte Carlo pool) does not pay compilation again.
njit = numba.njit(cache=True, nogil=True)
