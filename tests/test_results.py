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


BOLD = re.compile(r"\*\*([^*]+?)\*\*")
FIGURE = re.compile(r"([−+-]?\d+(?:\.\d+)?)\s*±\s*(\d+(?:\.\d+)?)")
PAGES = [ROOT / "README.md", *sorted(RESULTS.glob("**/README.md"))]


def _number(text: str) -> float:
    return float(text.replace("−", "-"))


def bold_figures(page: Path) -> list[str]:
    """Every bold ``mean ± std`` of a page (a bold phrase may span lines), outside the table
    columns that hold the paper's values (which carry the paper's marks)."""
    prose, cells, header = [], [], None
    for line in page.read_text(encoding="utf-8").split("\n"):
        if not line.startswith("|"):
            prose.append(line)
            header = None
        elif header is None:
            header = _row(line)
        else:
            named = zip(header, _row(line), strict=False)
            cells += [c for name, c in named if not name.startswith("paper")]
    found = BOLD.findall("\n".join(prose)) + [b for c in cells for b in BOLD.findall(c)]
    return [b for b in found if FIGURE.search(b)]


def separated_sides() -> list[tuple[float, float]]:
    """(mean, std) of each side of every comparison that a claims table calls separated."""
    sides = []
    for table in RESULTS.glob("**/tables/claims.md"):
        for line in table.read_text(encoding="utf-8").split("\n"):
            cells = _row(line) if line.startswith("| ") else []
            if cells and cells[-1] == "separated":
                for text in (cells[4], cells[6]):
                    mean, std = FIGURE.search(text).groups()
                    sides.append((_number(mean), _number(std)))
    return sides


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_bold_figures_are_separated_in_the_claims_table(page):
    """A bold ``mean ± std`` in the pages is one side of a comparison that the claims table calls
    separated (at the figure's precision): bold never marks touching, overlapping or 2-seed bands."""
    sides = separated_sides()
    assert sides, "no claims table calls any comparison separated"
    for bold in bold_figures(page):
        mean, std = FIGURE.search(bold).groups()
        digits = len(mean.split(".")[1]) if "." in mean else 0
        tol = 0.5 * 10**-digits + 0.05 * 10 ** -min(digits, 1)
        assert any(
            abs(m - _number(mean)) <= tol and abs(s - _number(std)) <= tol for m, s in sides
        ), f"{page.name}: **{bold}** is bold, but no separated claim has a side {mean} ± {std}"
