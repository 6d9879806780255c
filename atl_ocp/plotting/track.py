"""Figure of a tracked opening loop (``atl track``): the measured path over the predicted one (paper Fig. 5)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.plotting.labels import DELTA, GAMMA  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.batch import Track

__all__ = ["plot_track"]


def plot_track(tr: Track, gamma0: float, tau0: float, path: str, limiting: tuple | None = None) -> None:
    """Write the figure: (a) the state space, (b) delta against the peeled length, (c) the overhang per frame.

    Parameters
    ----------
    tr : Track
        The fitted frames.
    gamma0 : float
        Imposed adhesion strength of the first frame, G_c L0^2/D.
    tau0 : float
        Thickness of the first frame, t/L0.
    path : str
        Output figure file (written atomically).
    limiting : (ndarray, ndarray), optional
        ``(delta, gamma_c)`` of the limiting curve along the path (at each
        point's own thickness), drawn in panel (a).
    """
    from atl_ocp.statespace.paths import opening_path

    ok = np.isfinite(tr.delta)
    first = int(np.flatnonzero(ok)[0])
    pred = opening_path(float(tr.delta[first]), float(gamma0), float(tau0))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax = axes[0]
    ax.plot(pred.delta, pred.gamma, "-", color="tab:blue", lw=1.5, label="opening path from the first frame")
    if limiting is not None:
        ax.plot(limiting[0], limiting[1], "--", color="tab:red", lw=1.2, label=r"limiting curve $\gamma_c$ along the path")
    gam = gamma0 * (1.0 - tr.x) ** 2
    ax.plot(tr.delta[ok], gam[ok], "o", color="k", ms=3.5, label="measured frames")
    ax.set_xlabel(DELTA)
    ax.set_ylabel(GAMMA)
    ax.set_xlim(0, max(0.5, float(np.nanmax(tr.delta)) * 1.1))
    ax.legend(fontsize=8)
    ax.set_title(r"state space ($\gamma$ of each frame: $\gamma_0 (1 - x)^2$)", fontsize=9)
    ax = axes[1]
    xs = np.linspace(0, float(np.nanmax(tr.x[ok])) if ok.any() else 0.0, 200)
    d1 = float(tr.delta[first])
    ax.plot(xs, (d1 - xs) / (1 - xs), "-", color="tab:blue", label=r"$(\delta_1 - x)/(1 - x)$")
    rows = tr.rows
    err = np.array([r["delta_std"] if r["delta_std"] is not None else np.nan for r in rows], float)
    ax.errorbar(tr.x[ok], tr.delta[ok], yerr=err[ok], fmt="o", color="k", ms=3.5, label="measured")
    ax.set_xlabel(r"peeled length $x = 1 - L/L_1$")
    ax.set_ylabel(DELTA)
    ax.legend(fontsize=8)
    ax = axes[2]
    frames = np.arange(len(rows))
    ax.plot(frames[ok], tr.overhang[ok], "o-", color="tab:purple", ms=3.5, label=r"overhang $/L$")
    ax.plot(frames[ok], tr.delta[ok], "s-", color="k", ms=3, label=DELTA)
    ax.set_xlabel("frame")
    ax.legend(fontsize=8)
    fig.suptitle(f"{ok.sum()} of {len(rows)} frames fitted; largest " + r"$|\delta - \delta_{path}|$"
                 + f" = {tr.path_error:.4f}",
                 fontsize=9)
    fig.tight_layout()
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=110))
    finally:
        plt.close(fig)
