"""atl_ocp: mechanics of adhesive tape loops by multi-phase direct collocation."""

from .collocation import Mesh
from .solve import LoopSolution, RegionFields, SolveError, Tolerance, check_inputs, max_overlap, solve_loop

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
    "__version__",
]
