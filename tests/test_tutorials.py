"""Run every tutorial in docs/tutorials/ like a notebook and check the index and README link them.

Convention of the tutorials (docs/tutorials/README.md):

- a ```python block runs; a tutorial's blocks run in order in one namespace, in a fresh working
  directory;
- a ```python file=NAME block is written to NAME in that directory (a module the tutorial then
  imports or a command runs) and does not run itself;
- every other block (```bash, ```console, ```text, ...) is shown only.

``python tests/test_tutorials.py docs/tutorials/01-environments.md`` runs one tutorial in the
current directory, as the test does in a temporary one; with ``--update-outputs`` it also replaces
the ```text block that follows a python block by what that block printed.
"""

from __future__ import annotations

import contextlib
import io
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
# Tutorials that train agents: seconds to a minute each on a busy 2-core machine (make test-slow).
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


def run_tutorial(path: Path, update_outputs: bool = False) -> None:
    """Run ``path``'s python blocks in order in one namespace, in the current directory."""
    text = path.read_text(encoding="utf-8")
    namespace: dict = {"__name__": "__main__"}
    outputs: dict[int, str] = {}  # first line of a python block -> what it printed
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
    if update_outputs:
        path.write_text(with_outputs(text, outputs), encoding="utf-8")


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
        timeout=900,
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
