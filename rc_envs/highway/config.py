"""highway-env's configuration for one env: its defaults, ours, then the ``config`` kwarg.

The merged dict is passed to the highway-env constructor, which applies it before its first
reset, so a ``config`` takes effect at once (unlike ``configure()``, which waits for the next
reset: highway-env #132). Keys that would silently do nothing here, or break the env's contract,
raise ``ValueError`` instead.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

# Keys that only shape highway-env's scalar reward, which these envs never use.
REWARD_KEYS = frozenset(
    {
        "action_reward",
        "collision_reward",
        "high_speed_reward",
        "lane_centering_cost",
        "lane_centering_reward",
        "lane_change_reward",
        "normalize_reward",
        "reward_speed_range",
        "right_lane_reward",
    }
)
# Keys the env owns, with what to do instead.
RESERVED = {
    "controlled_vehicles": "the env drives exactly one vehicle",
    "duration": "set the episode length in steps with the time_limit kwarg",
    "offroad_terminal": "leaving the road always ends the episode",
    "terminate_off_road": "leaving the road always ends the episode",
}
NESTED = ("action", "observation")


def merge_config(
    sim_defaults: Mapping[str, Any], defaults: Mapping[str, Any], config: Mapping[str, Any] | None
) -> dict[str, Any]:
    """``sim_defaults`` updated by ``defaults``, then by the user's ``config``.

    ``action`` and ``observation`` dicts are merged key by key, unless they name another
    ``type`` (then they replace the dict). Raises ``ValueError`` for a ``config`` that is no
    mapping, a key highway-env does not know, a key of highway-env's reward (``REWARD_KEYS``), a
    key the env owns (``RESERVED``), or an action type other than ``ContinuousAction``.
    """
    if config is None:
        config = {}
    if not isinstance(config, Mapping):
        raise ValueError(f"config must be a mapping of highway-env settings, got {config!r}")
    for key, value in config.items():
        if key not in sim_defaults:
            raise ValueError(f"config key {key!r} is not a highway-env setting of this env")
        if key in REWARD_KEYS:
            raise ValueError(
                f"config key {key!r} only shapes highway-env's scalar reward, which this env "
                "ignores: its terms and weights are fixed (weigh the constraints with w_c)"
            )
        if key in RESERVED:
            raise ValueError(f"config key {key!r} cannot be set: {RESERVED[key]}")
        if key in NESTED and not isinstance(value, Mapping):
            raise ValueError(f"config[{key!r}] must be a mapping, got {value!r}")
    merged = copy.deepcopy(dict(sim_defaults))
    for layer in (defaults, config):
        for key, value in copy.deepcopy(dict(layer)).items():
            if key in NESTED and value.get("type", merged[key]["type"]) == merged[key]["type"]:
                merged[key] = {**merged[key], **value}
            else:
                merged[key] = value
    if merged["action"]["type"] != "ContinuousAction":
        raise ValueError(
            f"config['action']['type'] must be 'ContinuousAction', got {merged['action']['type']!r}"
        )
    return merged
