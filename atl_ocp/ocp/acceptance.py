"""The one acceptance test of the layer: a vector is a solution when its certificate and its declaration say so."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["Acceptance", "accept"]


@dataclass(frozen=True)
class Acceptance:
    """The verdict of :meth:`Transcription.accept` on one vector.

    Attributes
    ----------
    ok : bool
        Whether the vector is accepted as a solution.
    residual : float
        ``max(fine-grid ODE residual, max |g|)`` (the certificate).
    violation : float
        ``max |g|``.
    worst : str
        The ODE (``"phase, state"``) of the largest fine-grid residual.
    reason : str
        Why it is refused (empty when accepted).
    """

    ok: bool
    residual: float
    violation: float
    worst: str
    reason: str


def accept(tr, w: np.ndarray, p: Sequence[float], tol, certificate: tuple | None = None,
           scale: float = 1.0) -> Acceptance:
    """The one acceptance test of a solution: certificate within ``tol`` and the declaration's check.

    Accepted when the fine-grid ODE residual and ``max |g|`` are at most
    ``tol.residual``, ``max |g|`` at most ``scale * tol.constraints``, and
    :meth:`~atl_ocp.ocp.transcription.Transcription.admissible` passes. Every solve and every continuation step of
    the layer accepts a point through this test.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    w : ndarray, shape (n,)
        Decision vector.
    p : sequence of float
        Parameter values.
    tol : Tolerance
        The tolerances.
    certificate : (ndarray, float), optional
        ``(ode, violation)`` of exactly this ``w`` and ``p`` if already
        evaluated (a compiled Newton step returns it); evaluated here otherwise.
    scale : float, optional
        The size of the solution the violation is measured against (1:
        absolute). Where the unknowns reach O(10^3), the conditions'
        round-off is that much larger than 1e-16.

    Returns
    -------
    Acceptance
    """
    ode, viol = tr.certify(w, *p) if certificate is None else certificate
    i = int(np.argmax(ode))
    res = max(float(ode[i]), viol)
    worst = tr.state_names()[i]
    bad = tr.admissible(w, *p)
    if not (res <= tol.residual and viol <= scale * tol.constraints) or bad:
        return Acceptance(False, res, viol, worst, bad or f"certificate {res:.3g} above tolerance (worst {worst}, "
                          f"max|g| {viol:.3g})")
    return Acceptance(True, res, viol, worst, "")
