"""``atl paths experiments.csv``: imposed states, predicted opening paths and final states.

The experiments file is CSV with a header row. Columns (SI units; the names
below, matched case-insensitively and with or without the unit, so ``L``,
``L (m)`` and ``L_m`` are the same column; see :func:`canonical_column`):

===================  ==========================================================
``L_m``              strip length inside the loop of the imposed state, L0 (m)
``t_m``              strip thickness t (m)
``Delta_initial_m``  imposed overlap Delta_initial (m)
``Delta_final_m``    observed final overlap (m): required for ``overhang``
                     (0 < Delta_final < Delta_initial); empty or equal to
                     Delta_initial for ``equilibrium``; empty for ``unravel``
``outcome``          observed outcome: ``equilibrium``, ``overhang`` or ``unravel``
===================  ==========================================================

Optional columns override the command-line material values row by row:
``w_m`` (width), ``E_Pa``, ``nu``, ``G_c_J_m2``; ``label`` is free text.
If your length was measured after the loop opened (the paper's L), the
imposed one is ``L0 = L + Delta_initial - Delta_final``.

The imposed state is ``delta0 = Delta_initial/L0``, ``gamma0 = G_c L0^2/K``,
``tau0 = t/L0``; the observed final state, after an overhang ``X =
Delta_initial - Delta_final``, is ``(Delta_final, G_c L^2/K, t/L)`` with
``L = L0 - X``. Blank lines and lines starting with ``#`` are skipped. Every bad row is
reported by its line number (one line in all). (:mod:`atl_ocp.statespace.experiments`
reads the non-dimensional Figure-4 format ``delta, gamma, outcome``; this
file is the dimensional one of Figure 5.)
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .classify import TableProgress, add_table_arguments
from .common import MODULUS, SI_LENGTH, add_mesh_arguments, bounded_float, mesh_from_args

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    from atl_ocp.statespace.gamma_table import GammaTable
    from atl_ocp.statespace.paths import Outcome

#: Required columns of the experiments CSV.
REQUIRED_COLUMNS = ("L_m", "t_m", "Delta_initial_m", "Delta_final_m", "outcome")
#: Optional per-row overrides of the material (column -> attribute).
OPTIONAL_COLUMNS = {"w_m": "width", "E_Pa": "youngs", "nu": "poisson", "G_c_J_m2": "gc"}
#: Observed outcomes accepted.
OUTCOMES = ("equilibrium", "overhang", "unravel")


@dataclass(frozen=True)
class Experiment:
    """One row of the experiments file, with its non-dimensional states.

    Attributes
    ----------
    line : int
        Line number in the file (the header is line 1).
    label : str
    L, t, Delta_initial, Delta_final : float
        SI inputs (``Delta_final`` is ``nan`` when not given).
    outcome : str
        Observed outcome.
    K, G_c : float
        Bending stiffness (N m^2) and adhesion energy (J/m^2) used.
    delta0, gamma0, tau0 : float
        Imposed state.
    delta_obs, gamma_obs, tau_obs, x_obs : float
        Observed final state and overhang (units of L0); ``nan`` unless ``overhang``.
    """

    line: int
    label: str
    L: float
    t: float
    Delta_initial: float
    Delta_final: float
    outcome: str
    K: float
    G_c: float
    delta0: float
    gamma0: float
    tau0: float
    delta_obs: float
    gamma_obs: float
    tau_obs: float
    x_obs: float


def _num(row: dict, col: str, *, positive: bool = True, allow_empty: bool = False) -> float:
    text = (row.get(col) or "").strip()
    if not text:
        if allow_empty:
            return math.nan
        raise ValueError(f"{col} is empty")
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{col} must be a number, got {text!r}") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{col} must be a positive finite number, got {text!r}")
    lo, hi = _BOUNDS.get(col, (-math.inf, math.inf))
    if not lo <= v <= hi:
        raise ValueError(f"{col} must be in [{lo:g}, {hi:g}], got {text!r}")
    return v


def _bounds() -> dict:
    from .common import MODULUS, SI_LENGTH

    b = {c: SI_LENGTH for c in ("L_m", "t_m", "Delta_initial_m", "Delta_final_m", "w_m")}
    b.update({"E_Pa": MODULUS, "G_c_J_m2": (1e-9, 1e6), "nu": (-1.0, 0.5)})
    return b


_BOUNDS = _bounds()


def parse_row(row: dict, line: int, material: dict) -> Experiment:
    """One CSV row to an :class:`Experiment`; ``ValueError`` says what is wrong.

    Parameters
    ----------
    row : dict
        Column name -> text of the row.
    line : int
        Its line number in the file.
    material : dict
        Default ``width``, ``youngs``, ``poisson`` and ``gc`` (``None`` when
        not given), overridden by the row's optional columns.

    Returns
    -------
    Experiment

    Raises
    ------
    ValueError
        If a value is missing, not a number or out of range, or the final
        overlap does not fit the outcome.
    """
    from atl_ocp.statespace.adhesion import bending_stiffness
    from atl_ocp.statespace.paths import check_imposed_state

    L = _num(row, "L_m")
    t = _num(row, "t_m")
    Di = _num(row, "Delta_initial_m")
    Df = _num(row, "Delta_final_m", allow_empty=True)
    outcome = (row.get("outcome") or "").strip().lower()
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome must be one of {', '.join(OUTCOMES)}, got {row.get('outcome')!r}")
    mat = dict(material)
    for col, key in OPTIONAL_COLUMNS.items():
        if (row.get(col) or "").strip():
            mat[key] = _num(row, col, positive=(col != "nu"))
    for key, flag in (("width", "--width"), ("youngs", "--youngs"), ("poisson", "--poisson"), ("gc", "--gc")):
        if mat.get(key) is None:
            raise ValueError(f"no {key} given: pass {flag} or a column {next(c for c, k in OPTIONAL_COLUMNS.items() if k == key)}")
    if not -1 < mat["poisson"] <= 0.5:
        raise ValueError(f"nu must be in (-1, 0.5], got {mat['poisson']!r}")
    if outcome == "overhang":
        if math.isnan(Df) or not 0 < Df < Di:
            raise ValueError(f"an overhang needs 0 < Delta_final_m < Delta_initial_m, got {row.get('Delta_final_m')!r}")
    elif outcome == "equilibrium":
        if not math.isnan(Df) and abs(Df - Di) > 1e-12 * Di:
            raise ValueError("an equilibrium keeps its overlap: Delta_final_m must be empty or equal to Delta_initial_m")
    elif not math.isnan(Df):
        raise ValueError("an unravelled loop has no final overlap: leave Delta_final_m empty")
    K = bending_stiffness(mat["youngs"], mat["width"], t, mat["poisson"])
    G = mat["gc"]
    delta0, gamma0, tau0 = check_imposed_state(Di / L, G * L**2 / K, t / L)
    nan = math.nan
    d_obs = g_obs = t_obs = x_obs = nan
    if outcome == "overhang":
        X = Di - Df
        Lf = L - X
        d_obs, g_obs, t_obs, x_obs = Df / Lf, G * Lf**2 / K, t / Lf, X / L
    return Experiment(line, (row.get("label") or "").strip(), L, t, Di, Df, outcome, K, G,
                      delta0, gamma0, tau0, d_obs, g_obs, t_obs, x_obs)


_ALIASES = {
    "l": "L_m", "l0": "L_m", "length": "L_m",
    "t": "t_m", "thickness": "t_m",
    "delta_initial": "Delta_initial_m", "deltainitial": "Delta_initial_m", "delta_0": "Delta_initial_m",
    "delta_final": "Delta_final_m", "deltafinal": "Delta_final_m",
    "outcome": "outcome", "label": "label",
    "w": "w_m", "width": "w_m", "e": "E_Pa", "e_pa": "E_Pa", "youngs": "E_Pa", "nu": "nu", "poisson": "nu",
    "g_c": "G_c_J_m2", "gc": "G_c_J_m2", "g_c_j_m2": "G_c_J_m2",
}


def canonical_column(name: str) -> str:
    """The canonical column name of a header cell.

    Names are matched case-insensitively, with or without a unit: ``L``,
    ``L_m``, ``L (m)`` and ``L [m]`` all name ``L_m``; ``Delta_initial`` and
    ``Delta_initial_m``  name ``Delta_initial_m``; ``E``, ``E_Pa``, ``E (Pa)`` name
    ``E_Pa``; ``G_c``, ``G_c (J/m^2)`` name ``G_c_J_m2``.

    Parameters
    ----------
    name : str
        A header cell.

    Returns
    -------
    str
        The canonical name, or the stripped cell when it is not recognised.
    """
    import re

    text = name.strip().lstrip("\ufeff")
    base = re.sub(r"\s*[\(\[][^\)\]]*[\)\]]\s*$", "", text)  # drop a unit in brackets
    key = base.strip().lower().replace(" ", "_").replace("-", "_")
    if key in _ALIASES:
        return _ALIASES[key]
    for suffix in ("_m", "_pa", "_j_m2"):
        if key.endswith(suffix) and key[: -len(suffix)] in _ALIASES:
            return _ALIASES[key[: -len(suffix)]]
    return text


def read_experiments(path: str, material: dict) -> list[Experiment]:
    """Read and check an experiments CSV.

    Parameters
    ----------
    path : str
        The CSV file.
    material : dict
        Default material values (see :func:`parse_row`).

    Returns
    -------
    list of Experiment
        One per data row, in file order.

    Raises
    ------
    ValueError
        One line naming every bad row by its line number (and missing columns).
    """
    try:
        with open(path, newline="") as fh:
            text = fh.read()
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text CSV file") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty file (a header row {','.join(REQUIRED_COLUMNS)} is required)")
    try:
        header = [canonical_column(h) for h in next(csv.reader([lines[0][1]]))]
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}")
        rows, bad = [], []
        for line, ln in lines[1:]:
            fields = next(csv.reader([ln]))
            if len(fields) > len(header):
                bad.append(f"line {line}: {len(fields)} fields but {len(header)} columns")
                continue
            row = dict(zip(header, fields))
            try:
                rows.append(parse_row(row, line, material))
            except ValueError as exc:
                bad.append(f"line {line}: {exc}")
    except csv.Error as exc:
        raise ValueError(f"{path}: malformed CSV ({exc})") from None
    if bad:
        raise ValueError(f"{path}: {len(bad)} bad row(s): " + "; ".join(bad))
    if not rows:
        raise ValueError(f"{path}: no data rows")
    return rows


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl paths`` (opening paths of experiments) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("paths", help="opening paths of experiments (paper Fig. 5)",
                       description="Predicted outcome, opening path and final state of each imposed state of an "
                                   "experiments CSV (columns L_m, t_m, Delta_initial_m, Delta_final_m, outcome; SI).")
    p.add_argument("experiments", help="experiments CSV file")
    p.add_argument("--plot", metavar="PNG", help="draw the state space, paths and states to this file")
    p.add_argument("--width", type=bounded_float(*SI_LENGTH, unit="m"), default=None,
                   help="strip width w (m) in [%g, %g], unless a column w_m" % SI_LENGTH)
    p.add_argument("--youngs", type=bounded_float(*MODULUS, unit="Pa"), default=None,
                   help="Young's modulus E (Pa) in [%g, %g], unless a column E_Pa" % MODULUS)
    p.add_argument("--poisson", type=bounded_float(-1.0, 0.5, lo_open=True), default=None,
                   help="Poisson ratio in (-1, 0.5], unless a column nu")
    p.add_argument("--gc", type=bounded_float(1e-9, 1e6, unit="J/m^2"), default=None,
                   help="adhesion energy G_c (J/m^2) in [1e-09, 1e+06], unless a column G_c_J_m2")
    p.add_argument("--json", action="store_true", help="print one JSON object per row")
    add_table_arguments(p)
    add_mesh_arguments(p)
    p.set_defaults(func=run)


def _warning(o, args) -> str:
    """Why the loop behind a predicted final state is not admissible ("" if it is, or there is none)."""
    if isinstance(o, str) or o.kind == "unravel" or o.delta is None:
        return ""
    from atl_ocp.analysis.contact import admissibility_warning

    x = o.overhang or 0.0
    return admissibility_warning(o.delta, o.tau, overhang=x / (1.0 - x) if x > 0 else 0.0,
                                 mesh=mesh_from_args(args, auto=True))


def predict(experiments: Sequence[Experiment], table: GammaTable) -> list[Outcome | str]:
    """Outcome (or the reason there is none) of each experiment.

    Parameters
    ----------
    experiments : sequence of Experiment
        The imposed states.
    table : GammaTable
        The gamma_c table (its criterion is used).

    Returns
    -------
    list of Outcome or str
        Per experiment, its :class:`~atl_ocp.statespace.paths.Outcome`, or the message
        of :class:`~atl_ocp.statespace.paths.PathOutOfRange` when the path leaves the table.
    """
    from atl_ocp.statespace.paths import PathOutOfRange, classify

    out = []
    for e in experiments:
        try:
            out.append(classify(e.delta0, e.gamma0, e.tau0, table.criterion, table=table))
        except PathOutOfRange as exc:
            out.append(str(exc))
    return out


def _fmt(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4f}"


def run(args: argparse.Namespace) -> int:
    """Run ``atl paths``: print observed and predicted outcomes of each experiment, optionally draw them.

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
        If the experiments file or a material value is bad, or ``--plot`` is not a
        figure file name.
    """
    from atl_ocp.statespace.gamma_table import load_table
    from atl_ocp.solving.loop.solve import Tolerance

    if args.plot is not None:
        from atl_ocp.io import check_output_path

        check_output_path(args.plot, figure=True)
    material = {"width": args.width, "youngs": args.youngs, "poisson": args.poisson, "gc": args.gc}
    for key in ("width", "youngs", "gc"):
        if material[key] is not None and material[key] <= 0:
            raise ValueError(f"--{key} must be positive, got {material[key]!r}")
    exps = read_experiments(args.experiments, material)
    table = load_table(args.criterion, mesh=mesh_from_args(args), tolerance=Tolerance(), cache_dir=args.cache_dir,
                       progress=TableProgress())
    outcomes = predict(exps, table)
    warnings = [_warning(o, args) for o in outcomes]
    agree = 0
    if not args.json:
        print(f"{'line':>4} {'delta0':>7} {'gamma0':>8} {'tau0':>7}  {'observed':<11} {'predicted':<11} "
              f"{'delta_obs':>9} {'delta_pred':>10} {'x_obs':>7} {'x_pred':>7}")
    for e, o, warn in zip(exps, outcomes, warnings):
        kind = o.kind if not isinstance(o, str) else "undecided"
        agree += kind == e.outcome
        if args.json:
            rec = {"line": e.line, "label": e.label, "delta0": e.delta0, "gamma0": e.gamma0, "tau0": e.tau0,
                   "observed": e.outcome, "predicted": kind,
                   "observed_final": None if e.outcome != "overhang" else
                   {"delta": e.delta_obs, "gamma": e.gamma_obs, "tau": e.tau_obs, "overhang": e.x_obs},
                   "prediction": o.to_json() if not isinstance(o, str) else {"reason": o},
                   "warning": warn}
            print(json.dumps(rec))
            continue
        d_pred = o.delta if not isinstance(o, str) else None
        x_pred = o.overhang if not isinstance(o, str) else None
        print(f"{e.line:>4} {e.delta0:7.4f} {e.gamma0:8.3f} {e.tau0:7.4f}  {e.outcome:<11} {kind:<11} "
              f"{_fmt(e.delta_obs):>9} {_fmt(d_pred):>10} {_fmt(e.x_obs):>7} {_fmt(x_pred):>7}")
    if not args.json:
        print(f"{len(exps)} experiments; predicted outcome = observed in {agree} (criterion {table.criterion}, "
              f"gamma_c table error bound {table.error_bound:.2g})")
        for e, o, w in zip(exps, outcomes, warnings):
            if isinstance(o, str):
                print(f"  line {e.line} undecided: {o}")
            elif w:
                print(f"  line {e.line} WARNING: {w}")
    if args.plot:
        from atl_ocp.plotting.paths import plot_paths

        plot_paths(exps, outcomes, table, args.plot)
        if not args.json:
            print(f"figure: {args.plot}")
    return 0
