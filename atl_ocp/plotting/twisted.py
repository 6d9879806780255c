"""Figures of the twisted loop: gamma_c(delta) curves and the strip drawn as a 3-D ribbon. Matplotlib only here."""

from __future__ import annotations


import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.plotting.labels import DELTA, GAMMA, TAU, legend_outside, log_axis  # noqa: E402
from atl_ocp.ocp.transcription import transcribe  # noqa: E402
from atl_ocp.physics import rod  # noqa: E402
from atl_ocp.problems import twisted as decl  # noqa: E402

__all__ = ["plot_twisted_panels", "plot_twisted_curves", "plot_ribbon", "ribbon_surface"]

REGION_COLOUR = {"A": "tab:red", "B": "0.6", "C": "tab:blue"}


def plot_twisted_curves(curves: dict, planar: tuple, path: str, criterion: str = "paper") -> None:
    """gamma_c(delta) on a log scale: one curve per label of ``curves`` (lists of TwistedSolution), and the planar one.

    Parameters
    ----------
    curves : dict of str to list of TwistedSolution
        Label and solutions along delta.
    planar : tuple of (deltas, gammas)
        The planar loop's curve for comparison.
    path : str
        Output PNG, written atomically.
    criterion : {"paper", "energy"}
        Which gamma.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.semilogy(planar[0], planar[1], "k-", lw=2, label="planar loop (n = 0)")
    for label, sols in curves.items():
        ax.semilogy([s.delta for s in sols], [s.gamma(criterion) for s in sols], "-", label=label)
    log_axis(ax, "y")
    ax.set_xlabel(DELTA)
    ax.set_ylabel(f"{GAMMA}  ({criterion} criterion)")
    tau = next((s.tau for sols in curves.values() for s in sols), 0.0)
    ax.set_title(f"twisted loop, {TAU} = {tau:g}")
    legend_outside(ax, fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=130, bbox_inches="tight"))
    finally:
        plt.close(fig)


def plot_twisted_panels(panels: dict, path: str, criteria: tuple = ("paper",)) -> None:
    """gamma_c(delta) (log scale), one column per thickness and one row per criterion, as the planar state space.

    Parameters
    ----------
    panels : dict of float to dict
        Per ``tau``: ``curves`` (label -> list of TwistedSolution, n = 1),
        ``planar`` (criterion -> (deltas, gammas) of the planar loop at that
        tau; a bare tuple is the paper criterion's), ``folds`` (list of
        (delta, TwistedSolution)) and ``stability`` (label -> list of
        (delta, TwistedSolution, smallest eigenvalue)); a non-positive
        eigenvalue is drawn as an open circle, NaN (no verdict) as an open
        grey square.
    path : str
        Output PNG, written atomically.
    criteria : tuple of str
        The rows: ``"paper"`` and/or ``"energy"``.
    """
    def gamma(sol, criterion):
        return sol.gamma_paper if criterion == "paper" else sol.gamma_energy  # NaN exactly at a fold: not drawn

    fig, axes = plt.subplots(len(criteria), len(panels), figsize=(4.2 * len(panels), 4.0 * len(criteria)),
                             sharey="row", squeeze=False)
    for row, criterion in enumerate(criteria):
        for ax, (tau, pan) in zip(axes[row], panels.items()):
            planar = pan["planar"] if isinstance(pan["planar"], dict) else {"paper": pan["planar"]}
            if criterion in planar:
                ax.semilogy(planar[criterion][0], planar[criterion][1], "k-", lw=2, label="planar loop (n = 0)")
            for label, sols in pan["curves"].items():
                ax.semilogy([s.delta for s in sols], [gamma(s, criterion) for s in sols], "-",
                            label=f"Moebius, {label}")
            for k, (d, s) in enumerate(pan["folds"]):
                ax.semilogy([d], [gamma(s, criterion)], "kx", ms=8, mew=2, label="fold" if k == 0 else None)
            rows = [r for rs in pan["stability"].values() for r in rs]
            stable = [(d, gamma(s, criterion)) for d, s, ev in rows if ev > 0]
            bad = [(d, gamma(s, criterion)) for d, s, ev in rows if ev <= 0]
            unknown = [(d, gamma(s, criterion)) for d, s, ev in rows if ev != ev]
            if stable:
                ax.semilogy(*zip(*stable), ".", color="0.3", ms=5, label="stable (reduced Hessian > 0)")
            if bad:
                ax.semilogy(*zip(*bad), "o", mfc="none", mec="r", ms=8, label="unstable (reduced Hessian)")
            if unknown:
                ax.semilogy(*zip(*unknown), "s", mfc="none", mec="0.5", ms=7, label="stability not decided")
            log_axis(ax, "y")
            ax.set_xlabel(DELTA)
            ax.set_title(f"{TAU} = {tau:g}, {criterion} criterion")
            ax.grid(True, which="both", alpha=0.3)
        axes[row][0].set_ylabel(GAMMA)
        # one legend per row, outside the last panel (no legend covers a curve); every panel's kinds listed once
        handles: dict = {}
        for ax in axes[row]:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(lab, h)
        axes[row][-1].legend(handles.values(), handles.keys(), loc="upper left", bbox_to_anchor=(1.02, 1.0),
                             borderaxespad=0.0, fontsize=7)
    fig.tight_layout()
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=130, bbox_inches="tight"))
    finally:
        plt.close(fig)


def ribbon_surface(sol, width: float = 0.04, samples: int = 120) -> dict:
    """Edges of the strip as a ribbon of ``width`` along d2 for each region: ``{name: (centre, half-width vector)}``.

    At zero thickness C lies on A (same centreline; its frame is A's turned by n pi). With thickness
    ``tau > 0`` C's centreline is ``r_A - tau d1_A`` and its width direction A's d2 tilted in the face
    plane by ``phi = atan(tau chi)``: ``cos(phi) d2_A + sin(phi) d3_A`` (the frame
    ``R_A E1(phi) E3(n pi)`` of :mod:`atl_ocp.problems.twisted_thick`).
    """
    xi = np.linspace(0.0, 1.0, samples)
    if sol.tau > 0.0:
        from atl_ocp.problems import twisted_thick

        tr = transcribe(twisted_thick.thick_declaration(sol.half_twists), sol.mesh)
    else:
        tr = transcribe(decl.twisted_declaration(sol.half_twists), sol.mesh)
    out = {}
    for name in ("A", "B"):
        z, _ = tr.phases[name].interpolate(sol.w, xi)
        d2 = np.array([rod.rotation(q)[1] for q in z[:, 3:7]])
        out[name] = (z[:, :3], 0.5 * width * d2)
    if sol.tau > 0.0:
        z, _ = tr.phases["A"].interpolate(sol.w, xi)
        frames = np.array([rod.rotation(q) for q in z[:, 3:7]])  # rows d1, d2, d3
        phi = np.arctan(sol.tau * z[:, 13])  # chi, the scaled tilt
        d2c = np.cos(phi)[:, None] * frames[:, 1] + np.sin(phi)[:, None] * frames[:, 2]
        out["C"] = (z[:, :3] - sol.tau * frames[:, 0], 0.5 * width * d2c)
    else:
        out["C"] = out["A"]
    return out


def plot_ribbon(sol, path: str, width: float = 0.04) -> None:
    """The strip drawn as a ribbon coloured by region (A red, B grey, C blue; at tau = 0 C lies on A), from two views."""
    parts = ribbon_surface(sol, width)
    fig = plt.figure(figsize=(10, 4.8))
    for k, (elev, azim) in enumerate(((25, -60), (85, -90))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        names = ("B", "A", "C") if sol.tau > 0.0 else ("B", "A")
        for name in names:
            r, e = parts[name]
            X = np.stack([r[:, 0] - e[:, 0], r[:, 0] + e[:, 0]])
            Y = np.stack([r[:, 1] - e[:, 1], r[:, 1] + e[:, 1]])
            Z = np.stack([r[:, 2] - e[:, 2], r[:, 2] + e[:, 2]])
            label = {"A": "A" if sol.tau > 0.0 else "A (and C on it)", "B": "B", "C": "C"}[name]
            ax.plot_surface(X, Y, Z, color=REGION_COLOUR[name], shade=True, linewidth=0, label=label)
        ax.view_init(elev=elev, azim=azim)
        lim = 0.2
        ax.set_xlim(-0.05, 2 * lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(-lim, lim)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"view elev={elev}, azim={azim}", fontsize=9)
    fig.suptitle(f"twisted loop n = {sol.half_twists}, delta = {sol.delta:g}, beta = {sol.beta:g}, c = {sol.c:g}, "
                 f"tau = {sol.tau:g} (ribbon width {width:g} drawn for visibility)", fontsize=9)
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=130))
    finally:
        plt.close(fig)
