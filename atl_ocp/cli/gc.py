"""``atl gc``: the adhesion energy G_c from a loop's critical overlap (SI units)."""

from __future__ import annotations

import argparse
import json
import math

from .classify import TableProgress, add_table_arguments
from .common import MODULUS, SI_LENGTH, add_mesh_arguments, bounded_float, bounded_int, mesh_from_args

#: Largest --mc (Monte Carlo samples; each is an interpolation in the gamma_c table).
MAX_MC = 1_000_000

#: The line that says which criterion is energy-consistent (printed by ``atl gc``).
ENERGY_CONSISTENT = ("energy-consistent: criterion energy (the energy release rate along the peeling path, for the "
                     "loop and the racquet); the paper's jump counts the inner layer's energy density only")

#: Keys that ``atl gc --json`` always prints first.
JSON_KEYS = ("K", "gamma_c", "G_c", "G_c_std", "criterion")

_LEN = "[%g, %g] m" % SI_LENGTH
_INPUTS = (
    ("length", "length", f"strip length inside the loop L (m), in {_LEN}", bounded_float(*SI_LENGTH, unit="m")),
    ("thickness", "thickness", f"strip thickness t (m), in {_LEN}", bounded_float(*SI_LENGTH, unit="m")),
    ("width", "width", f"strip width w (m), in {_LEN}, optional: G_c (J/m^2) does not depend on it; with it also "
                       f"G_c w (J/m, per unit length of the front)", bounded_float(*SI_LENGTH, unit="m")),
    ("youngs", "youngs_modulus", "Young's modulus E (Pa), in [%g, %g] Pa" % MODULUS,
     bounded_float(*MODULUS, unit="Pa")),
    ("poisson", "poisson_ratio", "Poisson ratio nu in (-1, 0.5]", bounded_float(-1.0, 0.5, lo_open=True)),
    ("min-overlap", "min_overlap", f"critical overlap Delta_min (m), on the limiting curve, in {_LEN}",
     bounded_float(*SI_LENGTH, unit="m")),
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl gc`` (G_c from measurements) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("gc", help="adhesion energy G_c from measurements",
                       description="G_c = gamma_c(Delta_min/L, t/L) D / L^2 in J/m^2 with D = E t^3/(12(1-nu^2)) "
                                   "(and, with --width, G_c w in J/m), all in SI units, with first-order (and "
                                   "optionally Monte Carlo) errors, under both criteria.")
    for flag, _, text, kind in _INPUTS:
        p.add_argument(f"--{flag}", type=kind, required=flag != "width", help=text)
    for flag, _, _, _ in _INPUTS:
        hi = 1.0 if flag == "poisson" else (MODULUS[1] if flag == "youngs" else SI_LENGTH[1])
        p.add_argument(f"--{flag}-std", type=bounded_float(0.0, hi), default=0.0,
                       help=f"standard error of --{flag}, in [0, {hi:g}] (default 0)")
    p.add_argument("--mc", type=_mc_samples, default=0, metavar="N",
                   help=f"Monte Carlo samples: 0 (none, default) or 100 to {MAX_MC}")
    p.add_argument("--seed", type=bounded_int(0, 2**32 - 1), default=0, help="Monte Carlo seed, 0 to 2^32-1 (default 0)")
    p.add_argument("--racquet-width", type=bounded_float(*SI_LENGTH, unit="m"), default=None, metavar="W",
                   help=f"also give G_c of a racquet of this width (m, between the outer surfaces), in {_LEN}: "
                        f"W = c(t/ell) ell, ell = sqrt(K/G_c), c solved with --criterion (as `atl racquet`), "
                        f"beside W = 1.25 ell")
    p.add_argument("--racquet-width-std", type=bounded_float(0.0, SI_LENGTH[1]), default=0.0, metavar="S",
                   help="standard error of --racquet-width (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_table_arguments(p)
    add_mesh_arguments(p)
    p.set_defaults(func=run)


def _mc_samples(text: str) -> int:
    n = bounded_int(0, MAX_MC)(text)
    if 0 < n < 100:
        raise argparse.ArgumentTypeError(f"must be 0 (no Monte Carlo) or at least 100 (at most {MAX_MC}), got {text}")
    return n


def run(args: argparse.Namespace) -> int:
    """Run ``atl gc``: print G_c with its errors (and that of a racquet), as text or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).

    Raises
    ------
    ValueError
        If an input is out of range.
    SolveError
        If a solve fails.
    """
    from atl_ocp.statespace.adhesion import adhesion_energy, racquet_measurement

    from atl_ocp.statespace.admissibility import admissibility_warning

    if args.width is None and args.width_std:
        raise ValueError("--width-std needs --width")

    kw = {name: getattr(args, flag.replace("-", "_")) for flag, name, _, _ in _INPUTS}
    std = {f"{name}_std": getattr(args, flag.replace("-", "_") + "_std") for flag, name, _, _ in _INPUTS}
    # the Monte Carlo's gamma_c table is loaded (or built, with progress on stderr) by
    # adhesion_energy only after the inputs and the samples have been checked
    r = adhesion_energy(criterion=args.criterion, mc_samples=args.mc, seed=args.seed, cache_dir=args.cache_dir,
                        mesh=mesh_from_args(args), progress=TableProgress(), **kw, **std)
    if not (r.D > 0 and r.G_c > 0 and all(map(math.isfinite, (r.D, r.G_c)))):
        raise ValueError(f"the inputs give D = {r.D:g} N m and G_c = {r.G_c:g} J/m^2, outside what a float "
                         f"resolves: check the units of --thickness and --youngs")
    warning = admissibility_warning(r.delta, r.tau, mesh=mesh_from_args(args, auto=True))
    rq = None
    if args.racquet_width is not None:  # the same strip under the same criterion: G_c per unit area like the loop's
        rq = racquet_measurement(args.racquet_width, args.thickness, args.youngs, args.poisson, args.width,
                                 width_std=args.racquet_width_std, thickness_std=args.thickness_std,
                                 youngs_modulus_std=args.youngs_std, poisson_ratio_std=args.poisson_std,
                                 strip_width_std=args.width_std, criterion=args.criterion)
    if args.json:
        out = r.to_json()
        out["physical"] = not warning
        out["warning"] = warning
        out["energy_consistent"] = "energy"
        if rq is not None:
            out["racquet"] = rq.to_json()
        print(json.dumps(out))
        return 0
    wtext = "" if args.width is None else f"w = {args.width:g} m   "
    print(f"loop  L = {args.length:g} m   t = {args.thickness:g} m   {wtext}"
          f"E = {args.youngs:g} Pa   nu = {args.poisson:g}   Delta_min = {args.min_overlap:g} m")
    print(f"  D        = {r.D:.6g} N m (E t^3/(12(1-nu^2)), per unit width)"
          + ("" if args.width is None else f";  K = D w = {r.K:.6g} +- {r.K_std:.2g} N m^2"))
    print(f"  delta    = {r.delta:.6g}   tau = {r.tau:.6g}")
    print(f"  gamma_c  = {r.gamma_c:.10g}   (criterion {r.criterion}; dgamma/ddelta = {r.dgamma_ddelta:.6g}, "
          f"dgamma/dtau = {r.dgamma_dtau:.6g})")
    print(f"  G_c      = {r.G_c:.6g} +- {r.G_c_std:.2g} J/m^2 (first order; criterion {r.criterion})")
    if args.width is not None:
        print(f"  G_c w    = {r.G_c_per_length:.6g} +- {r.G_c_per_length_std:.2g} J/m (per unit length of the front)")
    print(f"  G_c      = {r.G_c_other:.6g} J/m^2 under the other criterion ({r.criterion_other}; "
          f"gamma_c = {r.gamma_c_other:.10g})")
    print(f"  {ENERGY_CONSISTENT}")
    if r.mc_samples:
        print(f"  Monte Carlo ({r.mc_samples} samples, {r.mc_rejected} rejected): mean {r.G_c_mean_mc:.6g}, "
              f"std {r.G_c_std_mc:.2g} J/m^2")
    if rq is not None:
        print(f"  racquet  : W = {rq.width_W:g} m gives G_c = {rq.G_c:.6g} +- {rq.G_c_std:.2g} J/m^2 "
              f"(factor {rq.factor:.6g} at t/ell = {rq.t_over_ell:.4g}, criterion {rq.criterion}); "
              f"{rq.criterion_other}: {rq.G_c_other:.6g} J/m^2; fixed 1.25: "
              f"{rq.G_c_fixed_factor:.6g} J/m^2 ({100 * rq.relative_difference:+.2f} %)")
    if warning:
        print(f"  WARNING  : this G_c is not from an admissible loop: {warning}")
    return 0
