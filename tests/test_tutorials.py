"""Run every tutorial in docs/tutorials/ like a notebook and check the index and README link them.

Convention of the tutorials (docs/tutorials/README.md):

- a ```python block runs; a tutorial's blocks run in order in one namespace, in a fresh working
  directory;
- a ```python file=NAME block is written to NAME in that directory (a module the tutorial then
  imports or a command runs) and does not run itself;
- a ```text block right after a python block is that block's documented output: the test compares
  it with what the block printed: text exactly (runs of spaces aside), integers exactly and
  decimals within one unit of their last printed digit, or every number within the relative
  tolerance the fence gives, ```text rtol=0.2 (training runs differ a little between CPUs and
  library versions); ```text unordered compares the lines in any order (a parallel sweep's),
  ```text unchecked not at all (timings);
- every other block (```bash, ```console, ...) is shown only.

``python tests/test_tutorials.py docs/tutorials/01-environments.md`` runs one tutorial in the
current directory, as the test does in a temporary one; with ``--update-outputs`` it also replaces
the ```text block that follows a python block by what that block printed.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIALS = ROOT / "docs" / "tutorials"
INDEX = TUTORIALS / "README.md"
# Tutorials that train agents (make test-slow): a minute each on a busy 2-core machine, tutorial 02
# several (its Pendulum trains RC-TD3 for 20k steps until the default rule fires).
SLOW = {"02-your-own-reward.md", "03-training-and-reading-a-run.md", "04-sb3.md", "05-sweeps.md"}

FENCE = re.compile(r"^```(\S*)(.*)$")


def blocks(text: str) -> list[tuple[str, str, int, str]]:
    """``(language, info, first line number, code)`` of every fenced block of a Markdown text."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, i = i + 1, i + 1
        while i < len(lines) and lines[i].rstrip() != "```":
            i += 1
        if i == len(lines):
            raise ValueError(f"unclosed code block at line {start}")
        out.append(
            (m.group(1), m.group(2).strip(), start + 1, "".join(s + "\n" for s in lines[start:i]))
        )
        i += 1
    return out


class _Tee(io.StringIO):
    def write(self, text: str) -> int:
        sys.__stdout__.write(text)
        return super().write(text)


NUMBER = re.compile(
    r"([-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?|(?<![\w])[-+]?(?:nan|inf)(?![\w]))"
)
OUTPUT_OPTIONS = ("rtol", "unordered", "unchecked")


def output_options(info: str) -> dict[str, float | bool]:
    """The options of a ```text fence: ``rtol=<float>``, ``unordered``, ``unchecked``."""
    options: dict[str, float | bool] = {"rtol": 0.0, "unordered": False, "unchecked": False}
    for word in info.split():
        key, _, value = word.partition("=")
        if key not in OUTPUT_OPTIONS or (key == "rtol") != bool(value):
            raise ValueError(f"unknown ```text option {word!r} (known: {OUTPUT_OPTIONS})")
        options[key] = float(value) if value else True
    return options


def same_number(printed: str, documented: str, rtol: float) -> bool:
    """Within ``rtol`` of the documented number, plus one unit of its last digit if it has decimals
    (with ``rtol`` 0: integers exactly, decimals as printed)."""
    x, y = float(printed), float(documented)
    if x == y:
        return True
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    if re.fullmatch(r"[-+]?\d+", documented):
        return abs(x - y) <= rtol * abs(y)
    mantissa, _, exponent = documented.lower().partition("e")
    digits = len(mantissa.partition(".")[2])
    unit = 10.0 ** (int(exponent or 0) - digits)
    return abs(x - y) <= rtol * abs(y) + unit * (1 + 1e-9)


def output_mismatch(printed: str, documented: str, info: str = "") -> str | None:
    """Why ``printed`` does not match the ``documented`` output under ``info``'s options (None if
    it does): the same text, runs of whitespace aside, the same integers, and decimals within
    ``rtol`` plus one unit of their last printed digit."""
    options = output_options(info)
    if options["unchecked"]:
        return None
    lines = [printed.strip().splitlines(), documented.strip().splitlines()]
    if options["unordered"]:
        lines = [sorted(ls) for ls in lines]
    if len(lines[0]) != len(lines[1]):
        return f"{len(lines[0])} lines printed, {len(lines[1])} documented"
    for got, want in zip(*lines, strict=True):
        a, b = NUMBER.split(" ".join(got.split())), NUMBER.split(" ".join(want.split()))
        same = len(a) == len(b) and a[::2] == b[::2]
        numbers = zip(a[1::2], b[1::2], strict=False)
        if not (same and all(same_number(x, y, options["rtol"]) for x, y in numbers)):
            return f"printed    {got!r}\ndocumented {want!r} (rtol {options['rtol']})"
    return None


def run_tutorial(path: Path, update_outputs: bool = False) -> None:
    """Run ``path``'s python blocks in order in one namespace, in the current directory, and
    compare what each printed with the documented output after it (``output_mismatch``)."""
    text = path.read_text(encoding="utf-8")
    namespace: dict = {"__name__": "__main__"}
    outputs: dict[int, str] = {}  # first line of a python block -> what it printed
    documented = documented_outputs(text)
    mismatches = []
    for lang, info, line, code in blocks(text):
        if lang != "python":
            continue
        if info.startswith("file="):
            Path(info.removeprefix("file=")).write_text(code, encoding="utf-8")
            continue
        if info:
            raise ValueError(f"{path}:{line}: unknown code block option {info!r}")
        # Padding keeps the Markdown line numbers, so a traceback points into the tutorial.
        compiled = compile("\n" * (line - 1) + code, str(path), "exec")
        with contextlib.redirect_stdout(_Tee()) as out:
            exec(compiled, namespace)
        outputs[line] = out.getvalue()
        if line in documented:
            why = output_mismatch(outputs[line], *documented[line])
            if why:
                mismatches.append(f"{path.name}: the block at line {line}:\n{why}")
    if update_outputs:
        path.write_text(with_outputs(text, outputs), encoding="utf-8")
    elif mismatches:
        raise AssertionError("documented outputs differ:\n" + "\n".join(mismatches))


def documented_outputs(text: str) -> dict[int, tuple[str, str]]:
    """First line of each python block -> (the ```text block right after it, its fence options)."""
    lines, found, out = text.splitlines(), blocks(text), {}
    for (lang, info, line, code), nxt in zip(found, found[1:], strict=False):
        if lang != "python" or info or nxt[0] != "text":
            continue
        end = line - 1 + code.count("\n")  # index of the closing fence of the python block
        if all(not s.strip() for s in lines[end + 1 : nxt[2] - 2]):
            out[line] = (nxt[3], nxt[1])
    return out


def with_outputs(text: str, outputs: dict[int, str]) -> str:
    """``text`` with the ```text block right after each python block replaced by its output."""
    lines = text.splitlines(keepends=True)
    found = blocks(text)
    edits = []  # (first, last) line index of a text block's body, new body
    for (lang, _, line, code), nxt in zip(found, found[1:], strict=False):
        if lang != "python" or not outputs.get(line) or nxt[0] != "text":
            continue
        end = line - 1 + code.count("\n")  # index of the closing fence of the python block
        between = lines[end + 1 : nxt[2] - 2]
        if all(not s.strip() for s in between):
            edits.append((nxt[2] - 1, nxt[2] - 1 + nxt[3].count("\n"), outputs[line]))
    for first, last, body in reversed(edits):
        lines[first:last] = [body if body.endswith("\n") else body + "\n"]
    return "".join(lines)


def tutorials() -> list[Path]:
    return sorted(p for p in TUTORIALS.glob("*.md") if p != INDEX)


def test_tutorials_exist():
    names = {p.name for p in tutorials()}
    assert len(names) >= 5 and names >= SLOW, names


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if p.name in SLOW else [])
        for p in tutorials()
    ],
)
def test_tutorial_runs(path: Path, tmp_path: Path):
    env = {
        **os.environ,
        "MUJOCO_GL": "egl",
        "PYOPENGL_PLATFORM": "egl",
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
    }
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=2400,
    )
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, (
        f"{path.name} failed after {elapsed:.0f} s:\n{proc.stdout[-2000:]}\n{proc.stderr[-6000:]}"
    )
    if path.name not in SLOW:
        assert elapsed < 60, f"{path.name} took {elapsed:.0f} s: mark it slow"


def test_blocks_parse():
    text = "a\n```python\nx = 1\n```\n```python file=m.py\ny = 2\n```\n```bash\nls\n```\n"
    assert blocks(text) == [
        ("python", "", 3, "x = 1\n"),
        ("python", "file=m.py", 6, "y = 2\n"),
        ("bash", "", 9, "ls\n"),
    ]


def test_with_outputs():
    text = (
        "```python\nprint(1)\n```\n\n```text\nold\n```\n```python\npass\n```\n```text\nkept\n```\n"
    )
    assert with_outputs(text, {2: "1\n", 8: ""}) == text.replace("old", "1")
    empty = "```python\nprint(2)\n```\n```text\n```\nafter\n"
    assert with_outputs(empty, {2: "2\n"}) == empty.replace("text\n", "text\n2\n")


def test_output_mismatch():
    assert output_mismatch("a  1.0\n", "a 1.0000001") is None
    assert "rtol" in output_mismatch("a 1.0", "a 1.2")
    assert output_mismatch("a 1.0 b", "a 1.1 b") is None  # one unit of the last digit
    assert output_mismatch("a 1.00 b", "a 1.25 b", "rtol=0.2") is None
    assert output_mismatch("a 1.00 b", "a 1.25 b", "rtol=0.1") is not None
    assert output_mismatch("21 scalars", "23 scalars") is not None  # integers exactly ...
    assert output_mismatch("21 scalars", "23 scalars", "rtol=0.1") is None  # ... unless rtol
    assert output_mismatch("4.9e-06", "5.0e-06") is None
    assert output_mismatch("4.8e-06", "5.0e-06") is not None
    assert output_mismatch("a 1.0 c", "a 1.0 b") is not None  # text must match
    assert output_mismatch("x\ny", "y\nx") is not None
    assert output_mismatch("x\ny", "y\nx", "unordered") is None
    assert output_mismatch("infos inf", "infos inf") is None
    assert output_mismatch("nan 2", "nan 2") is None and output_mismatch("1", "1\n2") is not None
    assert output_mismatch("took 3 s", "took 9 s", "unchecked") is None
    with pytest.raises(ValueError, match="unknown"):
        output_options("rtol")
    text = "```python\nprint(1)\n```\n\n```text rtol=0.1\n1\n```\n```python\nx = 2\n```\n"
    assert documented_outputs(text) == {2: ("1\n", "rtol=0.1")}


def test_every_tutorial_has_python_and_known_options():
    for path in tutorials():
        found = [(lang, info) for lang, info, _, _ in blocks(path.read_text(encoding="utf-8"))]
        assert ("python", "") in found, f"{path.name} has no python block to run"
        bad = [info for lang, info in found if lang == "python" and info and "file=" not in info]
        assert not bad, f"{path.name}: unknown python block options {bad}"


def test_index_links_every_tutorial():
    text = INDEX.read_text(encoding="utf-8")
    for path in tutorials():
        assert f"]({path.name})" in text, f"docs/tutorials/README.md does not link {path.name}"


def test_relative_links_resolve():
    for path in [INDEX, *tutorials()]:
        for target in re.findall(r"\]\(([^)#\s]+)[^)]*\)", path.read_text(encoding="utf-8")):
            if not target.startswith(("http://", "https://")):
                assert (path.parent / target).exists(), f"{path.name} links a missing {target}"


def test_readme_links_the_tutorials():
    assert "](docs/tutorials/README.md)" in (ROOT / "README.md").read_text(encoding="utf-8")


if __name__ == "__main__":
    sys.path[0] = os.getcwd()  # as in a notebook: modules written here are importable
    update = "--update-outputs" in sys.argv[1:]
    for arg in sys.argv[1:]:
        if arg != "--update-outputs":
            run_tutorial(Path(arg).resolve(), update_outputs=update)
