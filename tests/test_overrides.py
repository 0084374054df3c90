"""Env overrides are a set: `make()` (and so `--env` and resume) applies them in one defined order
and checks the result as a whole, so no outcome depends on the order they arrive in (the binding
receives them as a hash map, whose order changes from one call to the next)."""

import itertools

import pytest
import skillblender as sb
from hypothesis import given, settings
from hypothesis import strategies as st


def outcome(name, overrides):
    try:
        env = sb.make(name, 1, seed=0, threads=1, **overrides)
    except ValueError as e:
        return str(e)
    return ("ok", env.max_episode_length)


def test_a_contradicting_range_is_refused_every_time():
    for _ in range(20):
        with pytest.raises(ValueError, match="goal_period_s"):
            sb.make("h1_walking", 1, threads=1, goal_period_s=3, goal_period_max_s=2)


PAIRS = {
    "goal_period_s": st.sampled_from([1.0, 2.0, 3.0]),
    "goal_period_max_s": st.sampled_from([1.5, 2.5, 4.0]),
    "vx_min": st.sampled_from([-1.0, 0.2, 0.8]),
    "vx_max": st.sampled_from([0.0, 0.5, 1.5]),
    "episode_s": st.sampled_from([5.0, 12.0]),
    "reward_scale.tracking_lin_vel": st.sampled_from([0.0, 2.0]),
}


@settings(max_examples=25, deadline=None)
@given(st.fixed_dictionaries({}, optional=PAIRS))
def test_every_order_of_an_override_set_gives_the_same_outcome(overrides):
    outcomes = {
        repr(outcome("h1_walking", dict(order)))
        for order in itertools.islice(itertools.permutations(overrides.items()), 6)
        for _ in range(2)
    }
    assert len(outcomes) == 1, outcomes
