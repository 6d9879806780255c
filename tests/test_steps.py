"""The reference curves take the same steps as before the path-following engine.

``tests/data/reference_steps.json`` was written by ``scripts/record_steps.py``
on main before the stepping loops became one (:mod:`atl_ocp.ocp.engine`): for
each reference curve, every corrector call in order (compiled Newton, IPOPT,
the arclength corrector), its parameter values, whether it converged and its
iterations. The engine must try the same values with the same correctors.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent.parent / "scripts"))
from record_steps import record  # noqa: E402

from atl_ocp import trace_limit_curve  # noqa: E402

REF = json.loads((Path(__file__).parent / "data" / "reference_steps.json").read_text())


def same(a, b) -> bool:
    if a[0] != b[0] or a[2:4] != b[2:4] or len(a[1]) != len(b[1]):
        return False
    if any(abs(x - y) > 1e-12 * max(1.0, abs(y)) for x, y in zip(a[1], b[1])):
        return False
    if len(a) > 4 and (a[4] is None) != (b[4] is None):
        return False
    return len(a) <= 4 or a[4] is None or abs(a[4] - b[4]) <= 1e-12 * max(1.0, abs(b[4]))


@pytest.mark.parametrize("rec", REF, ids=lambda r: f"t{r['tau']}-{r['criterion']}")
def test_same_steps(rec):
    events: list = []
    undo = record(events)
    try:
        c = trace_limit_curve(rec["tau"], delta_min=rec["delta_min"], delta_max=rec["delta_max"],
                              points=rec["points"], criterion=rec["criterion"])
    finally:
        undo()
    assert list(c.corrector) == rec["corrector"]
    assert len(events) == len(rec["events"]), (len(events), len(rec["events"]))
    for i, (got, want) in enumerate(zip(events, rec["events"])):
        assert same(got, want), (i, got, want)
