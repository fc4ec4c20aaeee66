"""The published results regenerate: the report over each results folder's runs/ writes exactly the
committed tables and report.md, the folder's README.md quotes them as they are and shows every figure,
and every per-window table it shows is what its quoted command prints."""

from __future__ import annotations

import dataclasses
import itertools
import re
import shlex
import subprocess
from pathlib import Path

import pytest
import tyro

from rc_agents.experiments import report, windows

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


def makefile_report_commands() -> dict[str, report.ReportArgs]:
    """The ``rc_agents.experiments.report`` commands of the Makefile's ``results`` target, by results folder
    (relative to docs/results): the one place that says how each folder is drawn."""
    lines = (ROOT / "Makefile").read_text(encoding="utf-8").split("\n")
    recipe = lines[lines.index("results: venv") + 1 :]
    recipe = recipe[: next(i for i, line in enumerate(recipe) if not line.startswith("\t"))]
    commands = {}
    for line in recipe:
        argv = shlex.split(line.split("-m rc_agents.experiments.report", 1)[1])
        args = tyro.cli(report.ReportArgs, args=argv)
        commands[str(Path(args.out).relative_to("docs/results"))] = args
    return commands


FOLDERS = makefile_report_commands()


def test_the_results_target_draws_every_results_folder():
    readmes = {str(p.parent.relative_to(RESULTS)) for p in RESULTS.glob("**/README.md")}
    assert sorted(FOLDERS) == sorted(readmes)


@pytest.fixture(params=sorted(FOLDERS))
def folder(request) -> tuple[Path, report.ReportArgs]:
    return RESULTS / request.param, FOLDERS[request.param]


def test_published_runs_have_config_summary_and_metrics_only(folder):
    root, _ = folder
    runs = sorted(p.parent for p in (root / "runs").glob("*/summary.json"))
    assert runs, f"{root / 'runs'} holds no published run"
    for run in runs:
        assert sorted(p.name for p in run.iterdir()) == [
            "config.json", "metrics.jsonl.gz", "summary.json",
        ], run  # fmt: skip


def test_committed_tables_regenerate_byte_for_byte(folder, tmp_path):
    root, command = folder
    args = dataclasses.replace(
        command, runs=str(ROOT / command.runs), out=str(tmp_path), figures=False, quote_in=None
    )
    report.main(args)
    committed = sorted(p.name for p in (root / "tables").glob("*.md"))
    assert committed == sorted(p.name for p in (tmp_path / "tables").glob("*.md"))
    for name in committed:
        fresh = (tmp_path / "tables" / name).read_bytes()
        assert fresh == (root / "tables" / name).read_bytes(), name
    # report.md too, byte for byte up to its figures section (figures are not drawn here), which
    # must show exactly the committed figures.
    text, _, figures = (root / "report.md").read_text(encoding="utf-8").partition("\n## Figures\n")
    assert (tmp_path / "report.md").read_text(encoding="utf-8") == text
    shown = re.findall(r"\]\(figures/([^)]+)\)", figures)
    assert sorted(shown) == sorted(p.name for p in (root / "figures").glob("*.png"))


def test_readme_quotes_the_committed_tables(folder):
    root, _ = folder
    readme = (root / "README.md").read_text(encoding="utf-8")
    for path in sorted((root / "tables").glob("*.md")):
        body = path.read_text(encoding="utf-8").split("\n", 2)[2]  # without the "# Title" line
        assert body.strip() in readme, f"{root}/README.md does not quote {path.name} as generated"
    for figure in sorted((root / "figures").glob("*.png")):
        assert f"figures/{figure.name}" in readme, f"{root}/README.md does not show {figure.name}"


WINDOWS_COMMAND = re.compile(r"`python -m\s+rc_agents\.experiments\.windows\s(.*?)`", re.S)
WINDOW_COLUMN = re.compile(r"^(−?[\d.]+–[\d.]+k|last [\d.]+k)$")


def _row(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def window_commands(readme: Path) -> list[tuple[list[str], list[str]]]:
    """Each ``rc_agents.experiments.windows`` command the page quotes, as the shell expands its
    arguments from the repository root, with the table that follows its paragraph (none where the
    paragraph is followed by something else: a command offered to the reader)."""
    text = readme.read_text(encoding="utf-8")
    found = []
    for match in WINDOWS_COMMAND.finditer(text):
        words = " ".join(match.group(1).split())
        expand = subprocess.run(
            ["bash", "-c", f"printf '%s\\0' {words}"], cwd=ROOT, capture_output=True, check=True
        )
        argv = expand.stdout.decode().split("\0")[:-1]
        after = text[match.end() :].split("\n\n", 1)[1].split("\n")  # past the paragraph's end
        table = list(itertools.takewhile(lambda line: line.startswith("|"), after))
        found.append((argv, table))
    return found


@pytest.mark.parametrize("readme", sorted(RESULTS.glob("**/README.md")), ids=str)
def test_every_window_table_is_its_commands_output(readme):
    """Each per-window table is what its quoted command prints: every row's window cells (the
    label cells may be worded for the page) are a row of the command's table."""
    for argv, table in window_commands(readme):
        printed = windows.window_table(tyro.cli(windows.WindowsArgs, args=argv)).split("\n")
        if not table:
            continue
        width = sum(bool(WINDOW_COLUMN.match(cell)) for cell in _row(table[0]))
        assert width > 0, f"the table after `windows {' '.join(argv)}` has no window columns"
        rows = [_row(line)[-width:] for line in printed if line.startswith("|")][2:]
        for line in table[2:]:
            assert _row(line)[-width:] in rows, f"`windows {' '.join(argv)}` does not print {line}"
