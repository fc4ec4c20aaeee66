"""The published results regenerate: the report over each results folder's runs/ writes exactly the
committed tables, and the folder's README.md quotes them as they are and shows every figure."""

from __future__ import annotations

from pathlib import Path

import pytest

from rc_agents import report

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
FOLDERS = {
    "reproduction": (RESULTS, {}),
    "highway": (RESULTS / "highway", {"window": 10_000}),
}
"""results folder -> (path, the report flags it is drawn with; the Makefile's `results` target)."""


@pytest.fixture(params=sorted(FOLDERS))
def folder(request) -> tuple[Path, dict]:
    return FOLDERS[request.param]


def test_published_runs_have_config_summary_and_metrics_only(folder):
    root, _ = folder
    runs = sorted(p.parent for p in (root / "runs").glob("*/summary.json"))
    assert runs, f"{root / 'runs'} holds no published run"
    for run in runs:
        assert sorted(p.name for p in run.iterdir()) == [
            "config.json", "metrics.jsonl.gz", "summary.json",
        ], run  # fmt: skip


def test_committed_tables_regenerate_byte_for_byte(folder, tmp_path):
    root, flags = folder
    args = report.ReportArgs(runs=str(root / "runs"), out=str(tmp_path), figures=False, **flags)
    report.main(args)
    committed = sorted(p.name for p in (root / "tables").glob("*.md"))
    assert committed == sorted(p.name for p in (tmp_path / "tables").glob("*.md"))
    for name in committed:
        fresh = (tmp_path / "tables" / name).read_bytes()
        assert fresh == (root / "tables" / name).read_bytes(), name


def test_readme_quotes_the_committed_tables(folder):
    root, _ = folder
    readme = (root / "README.md").read_text(encoding="utf-8")
    for path in sorted((root / "tables").glob("*.md")):
        body = path.read_text(encoding="utf-8").split("\n", 2)[2]  # without the "# Title" line
        assert body.strip() in readme, f"{root}/README.md does not quote {path.name} as generated"
    for figure in sorted((root / "figures").glob("*.png")):
        assert f"figures/{figure.name}" in readme, f"{root}/README.md does not show {figure.name}"
