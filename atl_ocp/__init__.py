"""atl_ocp: mechanics of adhesive tape loops by multi-phase direct collocation."""

from .collocation import Mesh
from .solve import LoopSolution, RegionFields, SolveError, Tolerance, check_inputs, max_overlap, solve_loop
from .continuation import ContinuationError, LimitCurve, trace_limit_curve, trace_limit_curves
from .experiments import read_experiments
from .energy import EnergySolution, minimise_energy
from .energy_release import gamma_energy
from .crosscheck import CrossCheck, cross_check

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
    "EnergySolution",
    "minimise_energy",
    "gamma_energy",
    "CrossCheck",
    "cross_check",
    "__version__",
]
