"""The published results regenerate: the report over docs/results/runs writes exactly the committed
tables, and docs/results/README.md quotes them as they are."""

from __future__ import annotations

from pathlib import Path

from rc_agents import report

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


def test_published_runs_have_config_summary_and_metrics_only():
    runs = sorted(p.parent for p in (RESULTS / "runs").glob("*/summary.json"))
    assert runs, "docs/results/runs holds no published run"
    for run in runs:
        assert sorted(p.name for p in run.iterdir()) == [
            "config.json", "metrics.jsonl.gz", "summary.json",
        ], run  # fmt: skip


def test_committed_tables_regenerate_byte_for_byte(tmp_path):
    report.main(report.ReportArgs(runs=str(RESULTS / "runs"), out=str(tmp_path), figures=False))
    committed = sorted(p.name for p in (RESULTS / "tables").glob("*.md"))
    assert committed == sorted(p.name for p in (tmp_path / "tables").glob("*.md"))
    for name in committed:
        fresh = (tmp_path / "tables" / name).read_bytes()
        assert fresh == (RESULTS / "tables" / name).read_bytes(), name


def test_readme_quotes_the_committed_tables():
    readme = (RESULTS / "README.md").read_text(encoding="utf-8")
    for path in sorted((RESULTS / "tables").glob("*.md")):
        body = path.read_text(encoding="utf-8").split("\n", 2)[2]  # without the "# Title" line
        assert body.strip() in readme, f"README.md does not quote {path.name} as generated"
    for figure in sorted((RESULTS / "figures").glob("*.png")):
        assert f"figures/{figure.name}" in readme, f"README.md does not show {figure.name}"
