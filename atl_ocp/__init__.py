"""atl_ocp: mechanics of adhesive tape loops by multi-phase direct collocation."""

from .collocation import Mesh
from .solve import LoopSolution, RegionFields, SolveError, Tolerance, check_inputs, max_overlap, solve_loop
from .continuation import ContinuationError, LimitCurve, trace_limit_curve, trace_limit_curves
from .experiments import read_experiments

__version__ = "0.1.0"

__all__ = [
    "Mesh",
    "LoopSolution",
    "RegionFields",
    "SolveError",
    "Tolerance",
    "check_inputs",
    "max_overlap",
    "solve_loop",
    "ContinuationError",
    "LimitCurve",
    "trace_limit_curve",
    "trace_limit_curves",
    "read_experiments",
    "__version__",
]
