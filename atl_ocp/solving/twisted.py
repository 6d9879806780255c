"""Solving the twisted (Moebius) loop: :func:`solve_twisted` chooses the zero-thickness or the thick problem.

``tau = 0``: :mod:`atl_ocp.solving.twisted_thin` (:mod:`atl_ocp.problems.twisted`);
``tau > 0``: :mod:`atl_ocp.solving.twisted_thick` (:mod:`atl_ocp.problems.twisted_thick`).
The result type, its errors and the curves in delta are theirs, imported here.
"""

from __future__ import annotations

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.solving.twisted_thick import solve_twisted_thick
from atl_ocp.solving.twisted_thin import (  # noqa: F401  (the public names of the twisted loop)
    DEFAULT_MESH,
    MAX_HALF_TWISTS,
    MAX_TAU,
    TwistedSolution,
    TwistedSolveError,
    build_solution,
    check_twisted_inputs,
    solve_twisted_thin,
    twisted_curve,
)

__all__ = ["TwistedSolution", "TwistedSolveError", "solve_twisted", "twisted_curve", "build_solution",
           "DEFAULT_MESH", "MAX_HALF_TWISTS"]


def solve_twisted(delta: float, tau: float = 0.0, half_twists: int = 1, beta: float = 100.0, c: float = 1.0,
                  mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                  writhe_points: int = 1200) -> TwistedSolution:
    """Solve the equilibrium of the twisted loop.

    Parameters
    ----------
    delta : float
        Overlap in [0, 1/2) (zero: a closed ring without overlap).
    tau : float
        Thickness in [0, :data:`MAX_TAU`]; ``tau > 0`` is solved by
        :func:`~atl_ocp.solving.twisted_thick.solve_twisted_thick` (its optimality system).
    half_twists : int
        Half-twists ``n`` before the ends are stuck (0 planar, 1 Moebius).
    beta, c : float
        In-plane bending and torsional stiffness relative to K; for a strip
        ``beta = (w/t)^2 (1 - nu^2)``, ``c = 2 (1 - nu)``
        (:func:`~atl_ocp.physics.rod.default_beta`, :func:`~atl_ocp.physics.rod.default_c`).
    mesh : Mesh, optional
        Discretisation (:data:`DEFAULT_MESH`).
    tolerance : Tolerance, optional
        Certification tolerances (``constraints`` and ``residual`` are used).
    writhe_points : int
        For ``tau > 0``: vertices of the coarser of the two polygons of the
        offset ribbon whose twist and exact polygon writhe are extrapolated.
        Not used at ``tau = 0``, where the writhe is the panel quadrature of
        the collocation centreline (the rule of :func:`atl_ocp.physics.rod.writhe_gauss`, by
        :func:`atl_ocp.physics.panel_writhe.writhe_piecewise_polynomial`).

    Returns
    -------
    TwistedSolution

    Raises
    ------
    ValueError
        On bad input.
    TwistedSolveError
        If a step of the path fails (the status says which).
    """
    delta, tau, beta, c = float(delta), float(tau), float(beta), float(c)
    check_twisted_inputs(delta, tau, half_twists, beta, c)
    if tau > 0.0:
        return solve_twisted_thick(delta, tau, half_twists, beta, c, mesh=mesh, tolerance=tolerance,
                                   writhe_points=writhe_points)
    return solve_twisted_thin(delta, tau, half_twists, beta, c, mesh=mesh, tolerance=tolerance,
                              writhe_points=writhe_points)
