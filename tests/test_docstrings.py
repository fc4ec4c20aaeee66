"""Module docstrings are the command lines' ``--help``: their example commands keep their line breaks.

In a plain (not raw) string a backslash at the end of a line joins it to the next, so a shell
continuation in an example (``... \\`` then ``--flag``) would print as one line with the flags run
into it. Read from the source, every module whose docstring has such a line must be a raw string.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(p for package in ("rc_agents", "rc_envs") for p in (ROOT / package).rglob("*.py"))


def _docstring_source(path: Path) -> str:
    """The source text of the module's docstring literal ("" without one)."""
    source = path.read_text(encoding="utf-8")
    first = next(iter(ast.parse(source).body), None)
    if isinstance(first, ast.Expr) and isinstance(getattr(first.value, "value", None), str):
        return ast.get_source_segment(source, first) or ""
    return ""


def _continued_lines(literal: str) -> int:
    return sum(line.endswith("\\") for line in literal.splitlines())


CONTINUED = [p for p in MODULES if _continued_lines(_docstring_source(p))]


def test_the_scan_finds_the_examples_with_continuations():
    found = {p.relative_to(ROOT).as_posix() for p in CONTINUED}
    assert {"rc_agents/rc_td3.py", "rc_agents/experiments/windows.py"} <= found


@pytest.mark.parametrize("path", CONTINUED, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_a_docstring_keeps_its_line_continuations(path):
    literal = _docstring_source(path)
    joined = _continued_lines(literal) - ast.literal_eval(literal).count("\\\n")
    assert joined == 0, f'{path.name}: make the docstring raw (r"""): {joined} lines joined'
