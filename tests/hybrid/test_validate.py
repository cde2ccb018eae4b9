"""Tests of the hybrid time domain validator ``check_hybrid_arc``: one broken arc per rule."""

import dataclasses

import numpy as np
import pytest

from dqhybrid.hybrid import (
    HybridArc,
    HybridArcError,
    HybridSystem,
    Priority,
    TerminationCause,
    check_hybrid_arc,
    simulate,
)
from dqhybrid.hybrid.validate import RULES

G = 9.81
E = 0.5

BALL = HybridSystem(
    flow_map=lambda t, j, x: np.array([x[1], -G]),
    jump_map=lambda t, j, x: np.array([x[0], -E * x[1]]),
    flow_set=lambda t, j, x: x[0],
    jump_set=lambda t, j, x: min(-x[0], -x[1]),
    state_size=2,
)

# x' = 1 in C = {x <= 2}, x+ = 0 in D = {x >= 1}: C and D overlap on [1, 2].
TIMER = HybridSystem(
    flow_map=lambda t, j, x: np.array([1.0]),
    jump_map=lambda t, j, x: np.array([0.0]),
    flow_set=lambda t, j, x: 2.0 - x[0],
    jump_set=lambda t, j, x: x[0] - 1.0,
    state_size=1,
)


@pytest.fixture(scope="module")
def ball_arc():
    arc = simulate(BALL, [1.0, 0.0], (0.0, 2.0), (0, 4), max_step=0.05, rtol=1e-12)
    assert arc.n_jumps >= 3
    check_hybrid_arc(arc, BALL)
    return arc


def broken(arc, t=None, j=None, x=None):
    """A copy of ``arc`` with one of its arrays replaced."""
    return dataclasses.replace(
        arc,
        t=arc.t if t is None else t,
        j=arc.j if j is None else j,
        x=arc.x if x is None else x,
    )


def first_flow_step(arc):
    """Index k of a flow step k -> k+1 in the middle of the first flow."""
    start, stop = arc.flow_intervals[0]
    assert stop - start >= 4
    return start + (stop - start) // 2


def test_valid_arcs_pass_and_return_none(ball_arc):
    assert check_hybrid_arc(ball_arc, BALL) is None
    for priority in Priority:
        rng = np.random.default_rng(3) if priority is Priority.RANDOM else None
        arc = simulate(TIMER, [0.0], (0.0, 5.0), (0, 20), priority=priority, rng=rng)
        assert arc.n_jumps >= 2
        assert check_hybrid_arc(arc, TIMER) is None


def test_error_is_a_value_error_with_rule_and_index(ball_arc):
    k = first_flow_step(ball_arc)
    t = ball_arc.t.copy()
    t[k + 1] = t[k] - 1.0
    with pytest.raises(ValueError, match="t-nondecreasing") as info:
        check_hybrid_arc(broken(ball_arc, t=t), BALL)
    assert isinstance(info.value, HybridArcError)
    assert info.value.rule == "t-nondecreasing" and info.value.index == k
    assert info.value.rule in RULES


def test_rule_state_size(ball_arc):
    x = np.concatenate([ball_arc.x, np.zeros((len(ball_arc), 1))], axis=1)
    with pytest.raises(HybridArcError, match="rule 'state-size'.*3 columns"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL)


def test_rule_finite(ball_arc):
    x = ball_arc.x.copy()
    x[5, 1] = np.nan
    with pytest.raises(HybridArcError, match="rule 'finite' at sample 5"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL)


def test_rule_t_nondecreasing(ball_arc):
    k = first_flow_step(ball_arc)
    t = ball_arc.t.copy()
    t[k + 1] = t[k] - 1e-3
    with pytest.raises(HybridArcError, match=f"rule 't-nondecreasing' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, t=t), BALL)


def test_rule_j_nondecreasing(ball_arc):
    j = ball_arc.j.copy()
    j[-1] = j[-2] - 1
    with pytest.raises(HybridArcError, match=f"rule 'j-nondecreasing' at sample {len(j) - 2}"):
        check_hybrid_arc(broken(ball_arc, j=j), BALL)


def test_rule_one_advances_both(ball_arc):
    # A flow step that also increments j.
    k = first_flow_step(ball_arc)
    j = ball_arc.j.copy()
    j[k + 1 :] += 1
    with pytest.raises(HybridArcError, match=f"rule 'one-advances' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, j=j), BALL)


def test_rule_one_advances_neither(ball_arc):
    k = first_flow_step(ball_arc)
    t = ball_arc.t.copy()
    t[k + 1] = t[k]
    with pytest.raises(HybridArcError, match=f"rule 'one-advances' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, t=t), BALL)


def test_rule_one_advances_j_by_two(ball_arc):
    k = int(ball_arc.jump_indices[0])
    j = ball_arc.j.copy()
    j[k + 1 :] += 1
    with pytest.raises(HybridArcError, match=f"rule 'one-advances' at sample {k}.*j by 1"):
        check_hybrid_arc(broken(ball_arc, j=j), BALL)


def test_rule_flow_in_c(ball_arc):
    k = first_flow_step(ball_arc)
    x = ball_arc.x.copy()
    x[k, 0] = -0.1  # below the ground during a flow
    with pytest.raises(HybridArcError, match=f"rule 'flow-in-C' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL)


def test_rule_jump_from_d(ball_arc):
    # Move the pre-jump sample (and its image) up in the air, out of D.
    k = int(ball_arc.jump_indices[0])
    x = ball_arc.x.copy()
    x[k, 0] = 0.3
    x[k + 1, 0] = 0.3
    with pytest.raises(HybridArcError, match=f"rule 'jump-from-D' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL)


def test_rule_jump_lands_at_g(ball_arc):
    k = int(ball_arc.jump_indices[1])
    x = ball_arc.x.copy()
    x[k + 1, 1] *= 1.001
    with pytest.raises(HybridArcError, match=f"rule 'jump-lands-at-G' at sample {k}"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL)


def test_jump_image_within_atol_passes(ball_arc):
    k = int(ball_arc.jump_indices[1])
    x = ball_arc.x.copy()
    x[k + 1, 1] += 1e-10
    check_hybrid_arc(broken(ball_arc, x=x), BALL)
    with pytest.raises(HybridArcError, match="jump-lands-at-G"):
        check_hybrid_arc(broken(ball_arc, x=x), BALL, atol=1e-11)


def test_rule_priority_jump():
    # Flow priority flows on through C ∩ D; under the jump rule that is a violation.
    arc = simulate(TIMER, [0.0], (0.0, 5.0), (0, 20), priority=Priority.FLOW, max_step=0.1)
    check_hybrid_arc(arc, TIMER)
    with pytest.raises(HybridArcError, match="rule 'priority'.*Priority.JUMP"):
        check_hybrid_arc(arc, TIMER, priority=Priority.JUMP)
    # The same break when the arc itself claims jump priority.
    relabelled = dataclasses.replace(arc, priority=Priority.JUMP)
    with pytest.raises(HybridArcError, match="rule 'priority'"):
        check_hybrid_arc(relabelled, TIMER)


def test_rule_priority_flow():
    # Jump priority jumps at x = 1, strictly inside C = {x <= 2}.
    arc = simulate(TIMER, [0.0], (0.0, 5.0), (0, 20), priority=Priority.JUMP)
    check_hybrid_arc(arc, TIMER)
    with pytest.raises(HybridArcError, match="rule 'priority'.*Priority.FLOW"):
        check_hybrid_arc(arc, TIMER, priority=Priority.FLOW)
    # Random priority accepts both.
    check_hybrid_arc(arc, TIMER, priority=Priority.RANDOM)


def test_boundary_points_pass_either_priority():
    # Jumping at x = 2 (the boundary of C) is allowed under both rules.
    arc = HybridArc(
        t=[0.0, 2.0, 2.0],
        j=[0, 0, 1],
        x=[[0.0], [2.0], [0.0]],
        termination=TerminationCause.T_END,
        priority=Priority.FLOW,
    )
    check_hybrid_arc(arc, TIMER)
    check_hybrid_arc(arc, TIMER, priority=Priority.JUMP)


def test_single_point_arc_passes():
    arc = simulate(BALL, [-1.0, 1.0], (0.0, 1.0), (0, 3))
    assert arc.termination is TerminationCause.TRIVIAL
    check_hybrid_arc(arc, BALL)


def test_argument_errors(ball_arc):
    with pytest.raises(TypeError, match="Expected arc to be a HybridArc"):
        check_hybrid_arc(ball_arc.x, BALL)
    with pytest.raises(TypeError, match="Expected system to be a HybridSystem"):
        check_hybrid_arc(ball_arc, None)
    with pytest.raises(ValueError, match="Expected atol to be a real number >= 0"):
        check_hybrid_arc(ball_arc, BALL, atol=-1.0)
    with pytest.raises(TypeError, match="Expected priority to be a Priority or None"):
        check_hybrid_arc(ball_arc, BALL, priority="jump")
