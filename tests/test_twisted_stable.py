"""The stable twisted loop looked for beside an unstable answer (the discrete rod's descent, re-converged)."""

import json

from atl_ocp.cli import main


def test_the_stable_state_beside_the_issues_unstable_n2_loop(capsys):
    """``atl solve --half-twists 2 --beta 10 --delta 0.2``: unstable (71.716); beside it a stable link-1 state.

    The issue's independent minimiser found 66.773 (gamma_energy 59.22): the collocation, re-converged
    from the discrete rod's descended shape, must land there (not back on the unstable state) and be
    labelled stable by the discrete rod started on its own frames.
    """
    rc = main(["solve", "--half-twists", "2", "--beta", "10", "--delta", "0.2", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["stable"] is False
    st = d["stable_state"]
    assert st is not None and st["stable"] is True and st["smallest_eigenvalue"] > 0
    assert st["energy"] < 0.95 * d["energy"] and abs(st["energy"] - 66.773) < 5e-3
    assert abs(st["gamma_energy"] - 59.22) < 5e-3 and abs(st["link"] - 1.0) < 1e-6
    assert st["residual"] < 1e-4 and st["s1"] == d["s1"]


def test_a_stable_answer_has_no_state_beside_it(capsys):
    rc = main(["solve", "--half-twists", "1", "--beta", "100", "--delta", "0.2", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["stable"] is True and d["stable_state"] is None
