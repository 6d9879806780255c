"""``atl racquet``: the adhesion energy G_c from a racquet's width, with the thickness-corrected factor (SI units)."""

from __future__ import annotations

import argparse
import json

from .common import finite_float

#: Keys that ``atl racquet --json`` always prints first.
JSON_KEYS = ("G_c", "G_c_std", "G_c_fixed_factor", "factor", "ell_ea")

_INPUTS = (
    ("width", "width_W", "racquet width W (m), as measured (see --width-measured)"),
    ("thickness", "thickness", "strip thickness t (m)"),
    ("youngs", "youngs_modulus", "Young's modulus E (Pa)"),
    ("poisson", "poisson_ratio", "Poisson ratio nu in (-1, 0.5]"),
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl racquet`` to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("racquet", help="adhesion energy G_c from a racquet's width",
                       description="G_c = D/ell^2 in J/m^2 with ell the root of W = c(t/ell) ell: c the racquet's "
                                   "width factor solved at the thickness (D = E t^3/(12(1-nu^2))), under the energy "
                                   "release (default) with the paper's jump criterion and the fixed W = 1.25 ell "
                                   "beside it. With --strip-width also G_c w in J/m (per unit length of the front).")
    for flag, _, text in _INPUTS:
        p.add_argument(f"--{flag}", type=finite_float, required=True, help=text)
    p.add_argument("--strip-width", type=finite_float, default=None,
                   help="strip width w (m): also G_c w in J/m (G_c in J/m^2 does not depend on it)")
    for flag in ("width", "thickness", "youngs", "poisson", "strip-width"):
        p.add_argument(f"--{flag}-std", type=finite_float, default=0.0, help=f"standard error of --{flag} (default 0)")
    p.add_argument("--criterion", choices=("energy", "paper"), default="energy",
                   help="adhesion criterion at the front: energy (the energy release rate of both arms, "
                        "energy-consistent; default) or paper (the jump condition); the other is shown beside it")
    p.add_argument("--width-measured", choices=("outer", "centreline"), default="outer",
                   help="W between the outer surfaces (a ruler on a photograph, default) or the centrelines")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw the racquet (to scale, in mm) to this file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``atl racquet``: print G_c with its error, the fixed-factor value and the factor, as text or JSON.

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
        If an input is out of range or the plot path is bad.
    RacquetSolveError
        If a racquet is not solved.
    """
    from atl_ocp.io import check_output_path
    from atl_ocp.statespace.racquet import racquet_measurement

    if args.plot is not None:
        check_output_path(args.plot, figure=True)  # before the work, so a bad name costs nothing
    if args.strip_width is None and args.strip_width_std:
        raise ValueError("--strip-width-std needs --strip-width")
    r = racquet_measurement(args.width, args.thickness, args.youngs, args.poisson, args.strip_width,
                            width_std=args.width_std, thickness_std=args.thickness_std,
                            youngs_modulus_std=args.youngs_std, poisson_ratio_std=args.poisson_std,
                            strip_width_std=args.strip_width_std, criterion=args.criterion,
                            width_measured=args.width_measured)
    if args.plot:
        from atl_ocp.plotting.racquet import plot_racquets
        from atl_ocp.solving.racquet import solve_racquet

        sol = solve_racquet(r.t_over_ell, r.criterion)
        plot_racquets([sol], args.plot, scale=1e3 * r.ell_ea, unit="mm",
                      labels=[f"W = {1e3 * args.width:g} mm ({r.width_measured}), t = {1e3 * args.thickness:g} mm: "
                              f"c = {r.factor:.6f}, ell = {1e3 * r.ell_ea:.4g} mm"])
    units = "J/m^2"
    if args.json:
        out = r.to_json()
        if args.plot:
            out["plot"] = args.plot
        print(json.dumps(out))
        return 0
    print(f"racquet  W = {args.width:g} m ({r.width_measured})   t = {args.thickness:g} m   E = {args.youngs:g} Pa   "
          f"nu = {args.poisson:g}" + (f"   w = {args.strip_width:g} m" if args.strip_width is not None else ""))
    print(f"  D        = {r.D:.6g} N m (E t^3/(12(1-nu^2)), per unit width)"
          + ("" if args.strip_width is None else f";  K = D w = {r.K:.6g} N m^2"))
    print(f"  t/ell    = {r.t_over_ell:.6g}   factor c = W/ell = {r.factor:.10g} ({r.width_measured}; centreline "
          f"{r.factor_centreline:.10g}; criterion {r.criterion})")
    print(f"  ell_ea   = {r.ell_ea:.6g} m")
    print(f"  G_c      = {r.G_c:.6g} +- {r.G_c_std:.2g} {units} (first order; criterion {r.criterion})")
    if args.strip_width is not None:
        print(f"  G_c w    = {r.G_c_per_length:.6g} +- {r.G_c_per_length_std:.2g} J/m (per unit length of the front)")
    other = (f"{r.G_c_other:.6g} {units} (factor {r.factor_other:.10g})" if r.G_c_other == r.G_c_other
             else "no racquet of this W/t")
    print(f"  {r.criterion_other:8} : G_c = {other}")
    from .gc import ENERGY_CONSISTENT

    print(f"  {ENERGY_CONSISTENT}")
    print(f"  fixed 1.25: G_c = {r.G_c_fixed_factor:.6g} +- {r.G_c_fixed_factor_std:.2g} {units}; "
          f"difference {r.difference:+.4g} {units} ({100 * r.relative_difference:+.2f} %)")
    if args.plot:
        print(f"  figure   : {args.plot}")
    return 0
