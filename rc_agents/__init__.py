"""rc_agents: RC-TD3 and RC-SAC, off-policy agents with the two-phase reward curriculum.

    python -m rc_agents.rc_td3 --env-id rc_envs/walker-run-v0
    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0 --curriculum off

See ``docs/agents.md``. Agents use environments only through ``rc_envs.RewardSpec`` and the info
schema (``info["reward_terms"]``).

Two wings. The modules here are the agents' wing: the agents (rc_td3, rc_sac), what they share
(nets, buffer, curriculum), the run plumbing (session, config, envs, evaluation, runlog,
checkpoint) and the SB3 adapter (sb3). ``rc_agents.experiments`` is the experiment tooling (sweeps,
the report, scores, publish, the demo): it runs the agents as commands and reads their run folders,
and nothing in the agents' wing imports it (tests/test_layout.py checks the import graph).
"""

import importlib.metadata

# pyproject.toml is the one place the version is written; a source tree that was never installed
# has no metadata to read it from.
try:
    __version__ = importlib.metadata.version("reward-curriculum")
except importlib.metadata.PackageNotFoundError:
    __version__ = "0+unknown"
