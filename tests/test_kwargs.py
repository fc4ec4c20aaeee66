"""rc_envs.kwargs: the ``--env-kwargs KEY=VALUE`` pairs that the agents and the robot's probe share."""

import pytest

from rc_envs.kwargs import parse_env_kwargs


def test_values_are_json_where_they_parse_and_strings_elsewhere():
    pairs = ["time_limit=200", "base_terms=gpv", 'map_kinds=["rooms"]', "scale=0.5", "flag=true"]
    assert parse_env_kwargs(pairs) == {
        "time_limit": 200, "base_terms": "gpv", "map_kinds": ["rooms"], "scale": 0.5, "flag": True,
    }  # fmt: skip
    assert parse_env_kwargs([]) == {}


@pytest.mark.parametrize(
    "pairs, match",
    [(["map_size"], "KEY=VALUE"), (["=3"], "KEY=VALUE"), (["a-b=1"], "KEY=VALUE"),
     (["n=1", "n=2"], "'n' twice")],
)  # fmt: skip
def test_malformed_pairs_are_refused(pairs, match):
    with pytest.raises(ValueError, match=match):
        parse_env_kwargs(pairs)
