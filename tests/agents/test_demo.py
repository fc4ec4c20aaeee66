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
        write_run(committed, f"ramp{seed}", seed=seed, switched_at=60_000, transition="ramp",
                  ramp_steps=100_000)  # fmt: skip
    args = demo.DemoArgs(
        total_timesteps=2000, runs_dir=str(tmp_path / "runs"), results_dir=str(committed),
        copy_png_to=str(tmp_path / "demo.png"),
    )  # fmt: skip
    curves = demo.committed_curves(committed, args.committed_env)
    # every line is labelled by its variant: the ramp is not a second "RC-TD3"
    assert [(label, seeds) for label, _, seeds in curves] == [
        ("RC-TD3 (curriculum, auto switch)", 2),
        ("RC-TD3, ramp 100k", 2),
        ("TD3 (full reward from the start)", 2),
    ]
    dirs = demo.main(args)
    assert set(dirs) == {"auto", "off"}
    assert all((d / "summary.json").exists() for d in dirs.values())
    out = capsys.readouterr().out
    assert "TD3    RC-TD3" in out and "term action" in out
    # the closing table opens with why RC-TD3 is below TD3: it is still in phase 0
    assert out.index("RC-TD3 is still in phase 0") < out.index("TD3    RC-TD3")
    png = tmp_path / "demo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
