"""The free-boundary problem layer.

A problem declares itself (:class:`FreeBoundaryProblem`: phases, unknown
scalars, parameters, named conditions, a guess, an admissibility check);
from the declaration alone the layer builds, once per mesh and cached
(:func:`transcribe`), the collocation NLP and IPOPT, the reduced Newton
system, the compiled certified Newton steps and the fine-grid certificate,
and follows it in any parameter with one path-following engine
(:func:`follow`, :mod:`atl_ocp.ocp.engine`: natural or pseudo-arclength,
folds passed and located), which also continues a fold in two parameters
(:mod:`atl_ocp.ocp.folds`).
The layer never names a problem: the problems are declarations on it
(:mod:`atl_ocp.problems`).
"""

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.declaration import FreeBoundaryProblem, Named, Phase
from atl_ocp.ocp.tolerance import Tolerance

__all__ = ["Mesh", "FreeBoundaryProblem", "Named", "Phase", "Tolerance", "transcribe", "Transcription",
           "Solved", "follow", "Branch", "FollowError", "ContinuationOptions", "fold_curve",
           "NotSolvedError"]

_LAZY = {"transcribe": "transcription", "Transcription": "transcription", "Solved": "solve",
         "follow": "engine", "Branch": "engine", "FollowError": "engine", "ContinuationOptions": "engine",
         "fold_curve": "folds", "NotSolvedError": "errors"}


def __getattr__(name):  # casadi is imported with the transcription, not with the declarations
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"atl_ocp.ocp.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'atl_ocp.ocp' has no attribute {name!r}")
