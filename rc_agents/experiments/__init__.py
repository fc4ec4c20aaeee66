"""rc_agents.experiments: the experiment tooling, a wing of its own beside the agents.

    python -m rc_agents.experiments.sweep ...     # a grid of runs: local pool, Slurm array, Ray
    python -m rc_agents.experiments.report RUNS   # the paper's tables, figures and rliable aggregates
    python -m rc_agents.experiments.publish RUNS docs/results/runs
    python -m rc_agents.experiments.demo          # make demo: TD3 and RC-TD3 side by side

It starts the agents as commands (``python -m rc_agents.rc_td3 ...``) and reads the run folders
they write; from the agents' wing it imports only what reads or replays a run (``runlog``,
``curriculum``, the agents' defaults). Nothing in ``rc_agents/*.py`` imports it: a reader who forks
RC-TD3 never meets the report. Modules: ``grid`` (the grid's flags, points and the command of a
point), ``sweep`` (its command line), ``engines`` (submitit, Ray), ``grouping`` (runs loaded and
grouped into configurations), ``tables``, ``aggregate`` (rliable), ``figures``, ``report`` (the
report's command line), ``scores`` (normalised returns), ``paper_results``, ``switch_replay``,
``publish``, ``demo``.
"""
