"""rc_agents: RC-TD3 and RC-SAC, off-policy agents with the two-phase reward curriculum.

    python -m rc_agents.rc_td3 --env-id rc_envs/walker-run-v0
    python -m rc_agents.rc_sac --env-id rc_envs/finger-spin-v0 --curriculum off

See ``docs/agents.md``. Agents use environments only through ``rc_envs.RewardSpec`` and the info
schema (``info["reward_terms"]``).
"""

__version__ = "0.1.0"
