"""``make demo`` end to end on a tiny budget: both live runs, the side-by-side table, the figure
with the committed runs beside them."""

from __future__ import annotations

from rc_agents.experiments import demo
from tests.agents.test_report import write_run


def test_demo_runs_both_agents_and_draws_the_committed_runs(tmp_path, capsys):
    committed = tmp_path / "committed"
    for seed in (1, 2):
        for mode in ("auto", "off"):
            write_run(committed, f"{mode}{seed}", curriculum=mode, seed=seed,
                      switched_at=60_000 if mode == "auto" else None)  # fmt: skip
    args = demo.DemoArgs(
        total_timesteps=2000, runs_dir=str(tmp_path / "runs"), results_dir=str(committed),
        copy_png_to=str(tmp_path / "demo.png"),
    )  # fmt: skip
    curves = demo.committed_curves(committed, args.committed_env)
    assert [(label.split()[0], seeds) for label, _, seeds in curves] == [("RC-TD3", 2), ("TD3", 2)]
    dirs = demo.main(args)
    assert set(dirs) == {"auto", "off"}
    assert all((d / "summary.json").exists() for d in dirs.values())
    out = capsys.readouterr().out
    assert "TD3    RC-TD3" in out and "term action" in out and "phase 0" in out
    png = tmp_path / "demo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
