"""The published results regenerate: the report over each results folder's runs/ writes exactly the
committed tables and report.md, and the folder's README.md quotes them as they are and shows every figure."""

from __future__ import annotations

import dataclasses
import re
import shlex
from pathlib import Path

import pytest
import tyro

from rc_agents.experiments import report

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
