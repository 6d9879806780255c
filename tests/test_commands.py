"""Every ``atl`` command of the README and of the documentation runs as written, and prints the numbers shown.

Commands are taken from README.md (its bash fences and its table of commands), docs/*.rst (bash blocks;
``$ atl`` lines of text blocks; ``atl`` entries of list tables) and docs/*.md (``$ atl`` and ``atl`` lines of
code fences; a synopsis is written ``usage: atl ...`` and not run). The commands of one page run in the order
written, in one scratch directory holding the pages' example files under ``docs/``, so that a page may render
a photograph and then read it. Where a page shows a command's output, every number of it with five or more
significant digits must be printed by the command, to the digits shown (and at least 1e-9 relative; times and
other short numbers are not compared).

Commands that take more than a few seconds (fits of photographs, tracking, the fold curve, the twisted curve
with thickness, gamma_c tables) run in the slow test only.
"""

from __future__ import annotations

import re
import shlex
import shutil
import textwrap
from pathlib import Path

import pytest

from atl_ocp.cli import main

ROOT = Path(__file__).resolve().parents[1]

#: Commands (by a substring) that take long: run by the slow test only.
SLOW = ("--fit", "atl track", "--folds", "--half-twists 1 --beta 100 --tau 0.01", "--mc ", "atl paths",
        "atl classify", "atl check", "atl demo", "--jobs", "atl curve --tau 0 0.01 0.03", "--data", ".mp4",
        "--criterion paper energy", "atl gc --length 0.1 --thickness 0.0005", "--model ribbon --width 0 0.05 0.1",
        "--model ribbon --width 0.05 --delta")  # the Wunderlich solve with its stability label: about 70 s

_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+\.\d+(?:[eE][-+]?\d+)?|(?<![\w.])[-+]?\d+[eE][-+]?\d+")


def _atl(line: str) -> str | None:
    """``atl ...`` of a shell line (``.venv/bin/atl`` too), without a trailing comment; None if not one."""
    line = line.strip()
    if line.startswith("$ "):
        line = line[2:]
    try:
        words = shlex.split(line, comments=True)
    except ValueError:
        return None
    if not words or not (words[0] == "atl" or words[0].endswith("/atl")):
        return None
    return shlex.join(["atl"] + words[1:])


def _sessions(text: str) -> list[tuple[str, str]]:
    """(command, output shown after it) of a block of a shown session (``$ atl`` lines and what follows)."""
    out: list[tuple[str, str]] = []
    for line in text.replace("\\\n", " ").splitlines():
        if line.lstrip().startswith("$"):
            cmd = _atl(line)
            out.append((cmd, "") if cmd else ("", ""))
        elif out and out[-1][0]:
            out[-1] = (out[-1][0], out[-1][1] + line + "\n")
    return [(c, o) for c, o in out if c]


def page_commands(path: Path) -> list[tuple[str, str]]:
    """(command, expected output) of one page, in order."""
    text = path.read_text()
    found: list[tuple[int, str, str]] = []
    if path.suffix == ".md":
        for m in re.finditer(r"^```[ \t]*(\w*)[ \t]*\n(.*?)^```[ \t]*$", text, flags=re.M | re.S):
            if m.group(1) not in ("", "text", "bash", "console", "sh"):
                continue
            body = m.group(2)
            if "$ atl" in body:
                found += [(m.start(), c, o) for c, o in _sessions(body)]
            else:
                for line in body.replace("\\\n", " ").splitlines():
                    for part in line.split("&&"):
                        if (cmd := _atl(part)):
                            found.append((m.start(), cmd, ""))
        for m in re.finditer(r"^\|\s*`(atl [^`]*)`\s*\|", text, flags=re.M):  # tables of commands
            found.append((m.start(), _atl(m.group(1)), ""))
    else:
        for m in re.finditer(r"^(\s*)\.\. code-block:: (bash|text)\s*\n\n((?:\1   .*\n|\s*\n)+)", text, flags=re.M):
            body = textwrap.dedent(m.group(3))
            if m.group(2) == "text":
                found += [(m.start(), c, o) for c, o in _sessions(body)]
            else:
                for line in body.replace("\\\n", " ").splitlines():
                    if (cmd := _atl(line)):
                        found.append((m.start(), cmd, ""))
        for m in re.finditer(r"^\s*\* - ``(atl [^`]*)``\s*$", text, flags=re.M):
            found.append((m.start(), _atl(m.group(1)), ""))
    return [(c, o) for _, c, o in sorted(found, key=lambda x: x[0]) if c]


PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.rst")) + sorted((ROOT / "docs").glob("*.md"))
COMMANDS = {str(p.relative_to(ROOT)): page_commands(p) for p in PAGES}
COMMANDS = {k: v for k, v in COMMANDS.items() if v}


def test_commands_are_found():
    assert len(COMMANDS["README.md"]) >= 15
    assert sum(map(len, COMMANDS.values())) >= 40
    placeholder = re.compile(r"^(\.\.\.|[A-Z]{1,3}\d?|\[.*|.*\])$")  # W, L, D0, DEG, ..., [--json]
    bad = [c for cmds in COMMANDS.values() for c, _ in cmds if any(placeholder.match(w) for w in shlex.split(c))]
    assert not bad, f"placeholders in commands shown as runnable: {bad}"


def key_numbers(expected: str) -> list[str]:
    """Numbers of a shown output with five or more significant digits (not times: those are shorter)."""
    keep = []
    for line in expected.splitlines():
        if "..." in line or "time" in line:
            continue
        for tok in _NUMBER.findall(line):
            digits = re.sub(r"[eE].*$", "", tok).lstrip("+-").replace(".", "").lstrip("0")
            if len(digits) >= 5:
                keep.append(tok)
    return keep


#: Commands already run and checked in this session (a command shown on several pages runs once, unless it
#: writes a file that a later command of its page reads).
_RAN: set = set()


def _tolerance(token: str) -> float:
    """Half a unit of the last digit shown, but at least 1e-9 relative (full-precision JSON digits differ
    from run to run in the last few places: the solver's tolerance, not the model)."""
    mant = re.sub(r"[eE].*$", "", token)
    exp = int(token[len(mant) + 1:]) if len(token) > len(mant) else 0
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return max(0.5 * 10.0 ** (exp - decimals), 1e-9 * abs(float(token)))


def _run_page(source: str, tmp_path: Path, monkeypatch, capsys, slow: bool) -> None:
    (tmp_path / "docs").mkdir()
    for example in ("example_experiments.csv", "example_states.csv"):
        shutil.copy(ROOT / "docs" / example, tmp_path / "docs" / example)
    monkeypatch.chdir(tmp_path)
    for cmd, expected in COMMANDS[source]:
        if not slow and any(s in cmd for s in SLOW):
            continue
        if cmd in _RAN and not expected and not cmd.startswith("atl render"):
            continue
        code = main(shlex.split(cmd)[1:])
        out, err = capsys.readouterr()
        assert code == 0, f"{source}: `{cmd}` exited {code}: {err.strip()[-500:]}"
        printed = [float(t) for t in _NUMBER.findall(out)]
        missing = [n for n in key_numbers(expected) if not any(abs(v - float(n)) <= _tolerance(n) for v in printed)]
        assert not missing, f"{source}: `{cmd}` does not print {missing[:8]} (shown on the page); it printed:\n{out}"
        _RAN.add(cmd)


@pytest.mark.parametrize("source", sorted(COMMANDS))
def test_commands_run_as_written(source, tmp_path, monkeypatch, capsys):
    _run_page(source, tmp_path, monkeypatch, capsys, slow=False)


@pytest.mark.slow
@pytest.mark.parametrize("source", sorted(COMMANDS))
def test_every_command_runs_as_written(source, tmp_path, monkeypatch, capsys):
    _run_page(source, tmp_path, monkeypatch, capsys, slow=True)
