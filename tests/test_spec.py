"""RewardSpec: grouping rules, weight vectors, and term dict -> vector/matrix conversion."""

import math
from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rc_envs.spec import RewardSpec


def robot_like_spec(w_c: float = 0.1) -> RewardSpec:
    return RewardSpec(
        terms=("goal", "progress", "velocity", "action", "path"),
        base={"goal": 1.0, "progress": 0.25},
        constraint={"velocity": 1.0, "action": 1.0, "path": 1.0},
        w_c=w_c,
        report_w_c=0.1,
    )


def test_weight_vectors_follow_term_order():
    spec = robot_like_spec(w_c=0.5)
    np.testing.assert_array_equal(spec.base_weights(), [1.0, 0.25, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(spec.constraint_weights(), [0.0, 0.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(spec.weights(), [1.0, 0.25, 0.5, 0.5, 0.5])
    np.testing.assert_array_equal(spec.weights(0.0), spec.base_weights())
    np.testing.assert_array_equal(spec.weights(spec.report_w_c), [1.0, 0.25, 0.1, 0.1, 0.1])


def test_repr_names_every_field():
    spec = RewardSpec(("task", "action"), {"task": 1}, {"action": 1}, w_c=0.5, report_w_c=1.0)
    assert repr(spec) == (
        "RewardSpec(terms=('task', 'action'), base={'task': 1.0}, constraint={'action': 1.0}, "
        "w_c=0.5, report_w_c=1.0)"
    )


def test_family_is_a_field_kept_by_every_copy():
    spec = RewardSpec(("task", "action"), {"task": 1}, {"action": 1}, family="dmc")
    assert spec.family == "dmc" and robot_like_spec().family is None
    assert repr(spec).endswith("report_w_c=1.0, family='dmc')")
    assert spec.with_w_c(0.5).family == "dmc"
    assert spec.with_base_terms(["action"]).family == "dmc"
    assert replace(spec, w_c=2.0).family == "dmc"
    assert spec == RewardSpec(("task", "action"), {"task": 1}, {"action": 1}, family="dmc")
    assert spec != replace(spec, family="robot") and spec != replace(spec, family=None)
    with pytest.raises(FrozenInstanceError):
        spec.family = "robot"


@pytest.mark.parametrize("family", ["", 3])
def test_family_must_be_a_non_empty_str_or_none(family):
    with pytest.raises(ValueError, match="family"):
        RewardSpec(("a",), {"a": 1}, {}, family=family)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"terms": ("a", "a"), "base": {"a": 1}, "constraint": {}}, "unique"),
        ({"terms": (), "base": {}, "constraint": {}}, "non-empty"),
        ({"terms": ("a", "b"), "base": {"a": 1, "b": 1}, "constraint": {"b": 1}}, "both"),
        ({"terms": ("a", "b"), "base": {"a": 1}, "constraint": {}}, "ungrouped \\['b'\\]"),
        ({"terms": ("a",), "base": {"a": 1}, "constraint": {"z": 1}}, "unknown \\['z'\\]"),
        ({"terms": ("a",), "base": {"a": math.nan}, "constraint": {}}, "finite"),
        ({"terms": ("a",), "base": {"a": 1}, "constraint": {}, "w_c": -0.1}, "-0.1"),
        ({"terms": ("a",), "base": {"a": 1}, "constraint": {}, "w_c": math.inf}, "inf"),
        ({"terms": ("a",), "base": {"a": 1}, "constraint": {}, "report_w_c": math.nan}, "nan"),
    ],
)
def test_invalid_specs_raise_naming_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        RewardSpec(**kwargs)


def test_weights_rejects_negative_w_c():
    with pytest.raises(ValueError, match="-1"):
        robot_like_spec().weights(-1.0)


@pytest.mark.parametrize("w_c", [0.0, 0.37, 1.0, 2.5])
def test_with_base_terms_keeps_full_reward_and_grows_base(w_c):
    spec = robot_like_spec(w_c=w_c)
    moved = spec.with_base_terms(["velocity", "goal"])
    assert moved.base_constraints == ("velocity",)
    assert moved.base == spec.base and moved.constraint == spec.constraint
    np.testing.assert_array_equal(moved.weights(), spec.weights())
    np.testing.assert_array_equal(moved.weights(0.1), spec.weights(0.1))
    np.testing.assert_array_equal(moved.base_weights(), [1.0, 0.25, w_c, 0.0, 0.0])
    # r_b stays a sub-sum of r: every base weight is the term's weight in r (or zero).
    base, full = moved.base_weights(), moved.weights()
    assert np.all((base == 0.0) | (base == full))
    assert "base_constraints=('velocity',)" in repr(moved)
    with pytest.raises(ValueError, match="speed"):
        spec.with_base_terms(["speed"])
    with pytest.raises(ValueError, match="goal"):
        RewardSpec(("goal", "path"), {"goal": 1}, {"path": 1}, base_constraints=("goal",))


def test_term_matrix_accepts_step_and_vector_env_infos():
    spec = robot_like_spec()
    step = {"goal": 0.0, "progress": 0.5, "velocity": -1.0, "action": 1.0, "path": 0.25}
    np.testing.assert_array_equal(spec.term_matrix(step), [[0.0, 0.5, -1.0, 1.0, 0.25]])
    np.testing.assert_array_equal(spec.term_vector(step), [0.0, 0.5, -1.0, 1.0, 0.25])
    vec = {name: np.array([value, 2 * value]) for name, value in step.items()}
    matrix = spec.term_matrix(vec)
    assert matrix.shape == (2, 5)
    np.testing.assert_array_equal(matrix[1], 2 * matrix[0])
    with pytest.raises(KeyError, match="path"):
        spec.term_matrix({k: v for k, v in step.items() if k != "path"})


finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(terms=st.lists(finite, min_size=5, max_size=5), w_c=st.floats(0, 10))
def test_full_reward_is_base_plus_weighted_constraint(terms, w_c):
    spec = robot_like_spec(w_c)
    x = np.array(terms)
    r_b = x @ spec.base_weights()
    r_c = x @ spec.constraint_weights()
    assert x @ spec.weights() == pytest.approx(r_b + w_c * r_c, rel=1e-12, abs=1e-9)


def test_a_once_term_that_an_episode_may_never_pay_widens_the_range_to_zero():
    bonus = RewardSpec(terms=("task", "bonus"), base={"task": 1.0, "bonus": 1.0}, constraint={},
                       bounds={"task": (0.0, 1.0), "bonus": (5.0, 10.0, True)})  # fmt: skip
    assert bonus.value_range(bonus.base_weights(), 0.9) == pytest.approx((0.0, 20.0))
    fine = RewardSpec(terms=("task", "fine"), base={"task": 1.0, "fine": 2.0}, constraint={},
                      bounds={"task": (0.0, 1.0), "fine": (-10.0, -5.0, True)})  # fmt: skip
    assert fine.value_range(fine.base_weights(), 0.9) == pytest.approx((-20.0, 10.0))
