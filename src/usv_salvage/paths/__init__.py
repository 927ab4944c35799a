"""Paths for path-following guidance: one compiled table per path, one small Python interface.

Guidance code passes ``path.table`` to the Numba kernels (:func:`path_eval`,
:func:`path_project`, :func:`path_length`); everything else uses the :class:`Path` methods,
which call the same kernels.
"""

from usv_salvage.paths.base import (
    DEFAULT_PROJECTION_WINDOW_M,
    Path,
    PathSamples,
    Projection,
)
from usv_salvage.paths.cubic import PAPER_WAYPOINTS, CubicPath
from usv_salvage.paths.dubins import WORDS as DUBINS_WORDS
from usv_salvage.paths.dubins import DubinsPath, StraightArcPath
from usv_salvage.paths.kernels import (
    KIND_ARC,
    KIND_CUBIC,
    KIND_LINE,
    N_COLS,
    path_eval,
    path_eval_many,
    path_follow,
    path_length,
    path_project,
    second_derivative_kernel,
)
from usv_salvage.paths.lines import LinePath, PolylinePath
from usv_salvage.paths.segmentation import (
    DEFAULT_SEGMENTATION_R_MAX_RADPS,
    DEFAULT_SEGMENTATION_THRESHOLD,
    is_curved,
    is_curved_kernel,
    segment_path,
    segmentation_factor,
    segmentation_factor_kernel,
)
from usv_salvage.paths.spec import path_from_spec

__all__ = [
    "DEFAULT_PROJECTION_WINDOW_M",
    "DEFAULT_SEGMENTATION_R_MAX_RADPS",
    "DEFAULT_SEGMENTATION_THRESHOLD",
    "DUBINS_WORDS",
    "KIND_ARC",
    "KIND_CUBIC",
    "KIND_LINE",
    "N_COLS",
    "PAPER_WAYPOINTS",
    "CubicPath",
    "DubinsPath",
    "LinePath",
    "Path",
    "PathSamples",
    "PolylinePath",
    "Projection",
    "StraightArcPath",
    "is_curved",
    "is_curved_kernel",
    "path_eval",
    "path_eval_many",
    "path_follow",
    "path_from_spec",
    "path_length",
    "path_project",
    "second_derivative_kernel",
    "segment_path",
    "segmentation_factor",
    "segmentation_factor_kernel",
]
