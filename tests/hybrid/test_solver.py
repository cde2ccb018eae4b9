"""Tests of the continuous-time hybrid solver ``dqhybrid.hybrid.simulate``.

Every arc a test produces goes through ``check_hybrid_arc``.
"""

import math

import numpy as np
import pandas as pd
import pytest

from dqhybrid import algebra as A
from dqhybrid.algebra._validation import unit_violation
from dqhybrid.hybrid import (
    HybridArc,
    HybridSystem,
    Priority,
    TerminationCause,
    check_hybrid_arc,
    simulate,
)

G = 9.81


def bouncing_ball(e):
    """HyEQ's bouncing ball: x = [height, velocity], C = {h >= 0}, D = {h <= 0, v <= 0}."""
    return HybridSystem(
        flow_map=lambda t, j, x: np.array([x[1], -G]),
        jump_map=lambda t, j, x: np.array([x[0], -e * x[1]]),
        flow_set=lambda t, j, x: x[0],
        jump_set=lambda t, j, x: min(-x[0], -x[1]),
        state_size=2,
        name="bouncing ball",
    )


def ball_reference(h0, e, n_impacts):
    """Analytic impact times and pre/post-impact velocities of a ball dropped at rest."""
    v1 = math.sqrt(2 * G * h0)
    times = [v1 / G]
    for k in range(1, n_impacts):
        times.append(times[-1] + 2 * e**k * v1 / G)
    pre = np.array([-(e**k) * v1 for k in range(n_impacts)])
    return np.array(times), pre, -e * pre


def checked(arc, system, **kw):
    check_hybrid_arc(arc, system, **kw)
    return arc


def timer_system(c_upper, d_lower):
    """x' = 1 in C = {x <= c_upper}; x+ = 0 in D = {x >= d_lower}. C and D overlap."""
    return HybridSystem(
        flow_map=lambda t, j, x: np.array([1.0]),
        jump_map=lambda t, j, x: np.array([0.0]),
        flow_set=lambda t, j, x: c_upper - x[0],
        jump_set=lambda t, j, x: x[0] - d_lower,
        state_size=1,
        name="timer",
    )


# --- bouncing ball against its closed form --------------------------------------------


@pytest.mark.parametrize("priority", [Priority.JUMP, Priority.FLOW])
def test_bouncing_ball_matches_analytic_impacts(priority):
    h0, e, n = 10.0, 0.8, 12
    ball = bouncing_ball(e)
    arc = checked(
        simulate(ball, [h0, 0.0], (0.0, 100.0), (0, n), priority=priority, rtol=1e-12, atol=1e-12),
        ball,
    )
    assert arc.termination is TerminationCause.J_END
    assert arc.n_jumps == n
    times, pre, post = ball_reference(h0, e, n)
    k = arc.jump_indices
    np.testing.assert_array_equal(arc.t[k], arc.t[k + 1])
    assert np.max(np.abs(arc.t[k] - times)) <= 1e-9
    assert np.max(np.abs(arc.x[k, 1] - pre)) <= 1e-9
    assert np.max(np.abs(arc.x[k + 1, 1] - post)) <= 1e-9
    assert np.max(np.abs(arc.x[k, 0])) <= 1e-9


def test_bouncing_ball_flow_samples_follow_the_parabola():
    h0, e = 2.0, 0.7
    ball = bouncing_ball(e)
    arc = checked(simulate(ball, [h0, 0.0], (0.0, 3.0), (0, 50), rtol=1e-12, atol=1e-12, max_step=0.05), ball)
    assert arc.termination is TerminationCause.T_END
    assert arc.t[-1] == 3.0
    times, _, post = ball_reference(h0, e, arc.n_jumps)
    starts = np.concatenate([[0.0], times])
    v_starts = np.concatenate([[0.0], post])
    h_starts = np.concatenate([[h0], np.zeros(arc.n_jumps)])
    for jj, (a, b) in enumerate(arc.flow_intervals):
        tau = arc.t[a:b] - starts[jj]
        height = h_starts[jj] + v_starts[jj] * tau - 0.5 * G * tau**2
        assert np.max(np.abs(arc.x[a:b, 0] - height)) <= 1e-9
        assert np.max(np.diff(arc.t[a:b]), initial=0.0) <= 0.05 + 1e-15


def test_ball_on_the_ground_moving_up_flows_and_moving_down_jumps():
    ball = bouncing_ball(0.5)
    up = checked(simulate(ball, [0.0, 3.0], (0.0, 0.1), (0, 5)), ball)
    assert up.n_jumps == 0 and up.termination is TerminationCause.T_END
    down = checked(simulate(ball, [0.0, -3.0], (0.0, 0.1), (0, 5)), ball)
    assert down.jump_indices[0] == 0
    np.testing.assert_allclose(down.x[1], [0.0, 1.5])
    assert down.n_jumps == 1


def test_zeno_guard_stops_the_ball_at_its_accumulation_time():
    h0, e = 10.0, 0.8
    ball = bouncing_ball(e)
    arc = checked(
        simulate(
            ball,
            [h0, 0.0],
            (0.0, 100.0),
            (0, 100_000),
            rtol=1e-12,
            atol=1e-12,
            zeno_max_jumps=20,
            zeno_min_interval=1e-6,
        ),
        ball,
    )
    assert arc.termination is TerminationCause.ZENO
    v1 = math.sqrt(2 * G * h0)
    t_zeno = v1 / G + 2 * e * v1 / (G * (1 - e))
    assert t_zeno - 1e-5 < arc.t[-1] <= t_zeno + 1e-12
    assert "Zeno" in arc.message


def test_zeno_guard_on_an_always_jumping_system():
    always = HybridSystem(
        flow_map=lambda t, j, x: np.zeros(1),
        jump_map=lambda t, j, x: x + 1.0,
        flow_set=lambda t, j, x: -1.0,
        jump_set=lambda t, j, x: 1.0,
        state_size=1,
    )
    arc = checked(simulate(always, [0.0], (0.0, 1.0), (0, 10**6), zeno_max_jumps=7), always)
    assert arc.termination is TerminationCause.ZENO
    assert arc.n_jumps == 7 and np.all(arc.t == 0.0)
    np.testing.assert_array_equal(arc.x[:, 0], np.arange(8.0))
    unguarded = checked(simulate(always, [0.0], (0.0, 1.0), (0, 30), zeno_max_jumps=None), always)
    assert unguarded.termination is TerminationCause.J_END and unguarded.n_jumps == 30


# --- termination causes --------------------------------------------------------------


def test_trivial_solution_outside_c_and_d():
    ball = bouncing_ball(0.5)
    arc = checked(simulate(ball, [-1.0, 1.0], (0.0, 1.0), (0, 5)), ball)
    assert arc.termination is TerminationCause.TRIVIAL
    assert len(arc) == 1 and arc.n_jumps == 0
    np.testing.assert_array_equal(arc.final_state, [-1.0, 1.0])


def test_trivial_when_the_flow_leaves_c_at_once():
    # On the boundary of C = {x <= 1}, flowing out, and not in D.
    system = timer_system(1.0, 5.0)
    arc = checked(simulate(system, [1.0], (0.0, 1.0), (0, 5)), system)
    assert arc.termination is TerminationCause.TRIVIAL and len(arc) == 1


def test_left_domain_where_the_flow_exits_c():
    system = timer_system(1.0, 5.0)
    arc = checked(simulate(system, [0.25], (0.0, 10.0), (0, 5), rtol=1e-12), system)
    assert arc.termination is TerminationCause.LEFT_DOMAIN
    assert abs(arc.t[-1] - 0.75) <= 1e-9 and abs(arc.x[-1, 0] - 1.0) <= 1e-9
    assert "neither C nor D" in arc.message


def test_j_span_end_stops_even_where_flow_is_possible():
    system = timer_system(2.0, 1.0)
    arc = checked(simulate(system, [0.0], (0.0, 100.0), (3, 6), rtol=1e-12), system)
    assert arc.termination is TerminationCause.J_END
    assert arc.j[0] == 3 and arc.j[-1] == 6 and arc.n_jumps == 3
    np.testing.assert_allclose(arc.t[arc.jump_indices], [1.0, 2.0, 3.0], atol=1e-9)
    assert arc.t[-1] == arc.t[arc.jump_indices[-1]]


def test_t_span_end_is_hit_exactly():
    system = timer_system(2.0, 1.0)
    arc = checked(simulate(system, [0.0], (0.0, 2.5), (0, 100)), system)
    assert arc.termination is TerminationCause.T_END and arc.t[-1] == 2.5 and arc.n_jumps == 2


def test_zero_length_spans():
    system = timer_system(2.0, 1.0)
    arc = checked(simulate(system, [0.0], (1.0, 1.0), (0, 5)), system)
    assert arc.termination is TerminationCause.T_END and len(arc) == 1
    arc = checked(simulate(system, [0.0], (0.0, 1.0), (2, 2)), system)
    assert arc.termination is TerminationCause.J_END and len(arc) == 1


def test_nan_from_the_flow_map_terminates_nonfinite():
    system = HybridSystem(
        flow_map=lambda t, j, x: np.array([np.nan]) if t > 0.5 else np.array([1.0]),
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: 1.0,
        jump_set=lambda t, j, x: -1.0,
        state_size=1,
    )
    arc = checked(simulate(system, [0.0], (0.0, 2.0), (0, 1)), system)
    assert arc.termination is TerminationCause.NONFINITE
    assert np.all(np.isfinite(arc.x)) and 0.4 < arc.t[-1] <= 0.5
    assert "NaN" in arc.message


def test_nan_from_the_jump_map_terminates_before_the_jump():
    system = HybridSystem(
        flow_map=lambda t, j, x: np.array([1.0]),
        jump_map=lambda t, j, x: np.array([np.inf]),
        flow_set=lambda t, j, x: 1.0 - x[0],
        jump_set=lambda t, j, x: x[0] - 1.0,
        state_size=1,
    )
    arc = checked(simulate(system, [0.0], (0.0, 5.0), (0, 3), rtol=1e-12), system)
    assert arc.termination is TerminationCause.NONFINITE and arc.n_jumps == 0
    assert abs(arc.t[-1] - 1.0) <= 1e-9


def test_nan_margin_during_a_flow_terminates_nonfinite():
    system = HybridSystem(
        flow_map=lambda t, j, x: np.array([1.0]),
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: np.nan if x[0] > 1.0 else 1.0,
        jump_set=lambda t, j, x: -1.0,
        state_size=1,
    )
    arc = checked(simulate(system, [0.0], (0.0, 5.0), (0, 3), max_step=0.1), system)
    assert arc.termination is TerminationCause.NONFINITE
    assert arc.x[-1, 0] <= 1.0 and arc.t[-1] > 0.8


def test_solver_failure_at_a_finite_escape_time():
    system = HybridSystem(
        flow_map=lambda t, j, x: x**2,
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: 1.0,
        jump_set=lambda t, j, x: -1.0,
        state_size=1,
    )
    arc = checked(simulate(system, [1.0], (0.0, 2.0), (0, 1)), system)
    assert arc.termination is TerminationCause.SOLVER_FAILED
    assert abs(arc.t[-1] - 1.0) < 1e-6 and "step size" in arc.message


def test_max_points_truncates_the_arc():
    system = timer_system(2.0, 1.0)
    arc = checked(simulate(system, [0.0], (0.0, 100.0), (0, 1000), max_points=25), system)
    assert arc.termination is TerminationCause.MAX_POINTS and len(arc) == 25


# --- priority in C ∩ D ---------------------------------------------------------------


def test_jump_and_flow_priority_give_different_arcs():
    # C = {x <= 2} and D = {x >= 1} overlap on [1, 2].
    system = timer_system(2.0, 1.0)
    jump = checked(simulate(system, [0.0], (0.0, 6.5), (0, 100), priority=Priority.JUMP, rtol=1e-12), system)
    flow = checked(simulate(system, [0.0], (0.0, 6.5), (0, 100), priority=Priority.FLOW, rtol=1e-12), system)
    np.testing.assert_allclose(jump.t[jump.jump_indices], [1, 2, 3, 4, 5, 6], atol=1e-9)
    np.testing.assert_allclose(flow.t[flow.jump_indices], [2, 4, 6], atol=1e-9)
    assert jump.priority is Priority.JUMP and flow.priority is Priority.FLOW


def test_flow_priority_flows_through_d_from_its_interior():
    system = timer_system(2.0, 1.0)
    arc = checked(simulate(system, [1.5], (0.0, 0.25), (0, 5), priority=Priority.FLOW), system)
    assert arc.n_jumps == 0
    arc = checked(simulate(system, [1.5], (0.0, 0.25), (0, 5), priority=Priority.JUMP), system)
    assert arc.jump_indices.tolist() == [0]


def test_random_priority_is_reproducible_with_a_seeded_generator():
    system = timer_system(2.0, 1.0)

    def run(seed):
        return checked(
            simulate(
                system,
                [0.0],
                (0.0, 30.0),
                (0, 100),
                priority=Priority.RANDOM,
                rng=np.random.default_rng(seed),
                rtol=1e-12,
            ),
            system,
        )

    a, b = run(7), run(7)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.x, b.x)
    jump_values = {round(float(v), 6) for v in a.x[a.jump_indices, 0]}
    assert jump_values == {1.0, 2.0}  # both choices occur
    patterns = {tuple(np.round(run(s).t[run(s).jump_indices], 6)) for s in range(4)}
    assert len(patterns) > 1


# --- manifold projection -------------------------------------------------------------


def test_projection_keeps_a_dual_quaternion_flow_on_the_manifold():
    twist = np.array([0.0, 0.3, -0.2, 0.5, 0.0, 0.1, 0.4, -0.3])
    x0 = A.normalize(np.array([0.3, 0.7, 0.1, -0.2, 0.5, 0.1, 0.2, 0.3]))

    def system(project):
        return HybridSystem(
            flow_map=lambda t, j, x: 0.5 * A.mul(x, twist),
            jump_map=lambda t, j, x: x,
            flow_set=lambda t, j, x: 1.0,
            jump_set=lambda t, j, x: -1.0,
            state_size=8,
            project=project,
        )

    projected, raw = system(A.normalize), system(None)
    arc = checked(simulate(projected, x0, (0.0, 20.0), (0, 1), rtol=1e-6), projected)
    drifting = checked(simulate(raw, x0, (0.0, 20.0), (0, 1), rtol=1e-6), raw)
    exact = A.mul(x0, A.exp(0.5 * twist * arc.t[:, None]))
    assert np.max(unit_violation(arc.x)) <= 1e-14
    assert np.max(unit_violation(drifting.x)) > 1e-9
    assert np.max(np.abs(arc.x - exact)) <= 1e-5


# --- the arc object ------------------------------------------------------------------


def test_arc_is_frozen_read_only_and_sliceable():
    ball = bouncing_ball(0.5)
    arc = checked(simulate(ball, [1.0, 0.0], (0.0, 2.0), (0, 3), max_step=0.1), ball)
    assert isinstance(arc, HybridArc)
    with pytest.raises(ValueError, match="read-only"):
        arc.x[0, 0] = 5.0
    with pytest.raises(AttributeError):
        arc.t = np.zeros(3)
    assert arc.j.dtype == np.int64 and arc.x.shape == (len(arc), 2)
    assert [a for a, _ in arc.flow_intervals] == [0, *(arc.jump_indices + 1).tolist()]
    assert arc.flow_intervals[-1][1] == len(arc)
    first = arc.at_j(1)
    assert np.all(first.j == 1) and first.n_jumps == 0
    window = arc.slice_t(0.2, 0.9)
    assert window.t.min() >= 0.2 and window.t.max() <= 0.9
    assert window.n_jumps == 1  # the first impact at 0.4515 s
    check_hybrid_arc(first, ball)
    check_hybrid_arc(window, ball)
    assert arc.final_time == (float(arc.t[-1]), int(arc.j[-1]))
    frame = arc.to_pandas(state_names=["height", "velocity"])
    assert isinstance(frame, pd.DataFrame)
    assert list(frame.columns) == ["t", "j", "height", "velocity"]
    assert len(frame) == len(arc) and frame["j"].dtype == np.int64
    assert list(arc.to_pandas().columns) == ["t", "j", "x0", "x1"]


def test_arc_slicing_errors():
    ball = bouncing_ball(0.5)
    arc = simulate(ball, [1.0, 0.0], (0.0, 1.0), (0, 3))
    with pytest.raises(ValueError, match="Expected j to be a jump count"):
        arc.at_j(9)
    with pytest.raises(ValueError, match="t_start <= t_stop"):
        arc.slice_t(1.0, 0.5)
    with pytest.raises(ValueError, match="contain samples"):
        arc.slice_t(5.0, 6.0)
    with pytest.raises(ValueError, match="state_names to have 2 entries"):
        arc.to_pandas(state_names=["a"])


def test_arc_constructor_validates_shapes():
    with pytest.raises(ValueError, match=r"Expected j to have shape \(2,\)"):
        HybridArc(t=[0.0, 1.0], j=[0], x=[[0.0], [1.0]], termination=TerminationCause.T_END)
    with pytest.raises(ValueError, match=r"Expected x to have shape \(2, n\)"):
        HybridArc(t=[0.0, 1.0], j=[0, 0], x=[0.0, 1.0], termination=TerminationCause.T_END)
    with pytest.raises(ValueError, match="Expected j to hold integers"):
        HybridArc(t=[0.0, 1.0], j=[0, 0.5], x=[[0.0], [1.0]], termination=TerminationCause.T_END)
    with pytest.raises(ValueError, match="Expected termination to be a TerminationCause"):
        HybridArc(t=[0.0], j=[0], x=[[0.0]], termination="t_end")


# --- input validation ----------------------------------------------------------------


def test_hybrid_system_validates_its_callbacks():
    f = lambda t, j, x: x  # noqa: E731
    with pytest.raises(TypeError, match="Expected flow_set to be a callable"):
        HybridSystem(f, f, 1.0, f, 1)
    with pytest.raises(TypeError, match="Expected project to be None or a callable"):
        HybridSystem(f, f, f, f, 1, project=3)
    with pytest.raises(ValueError, match="Expected state_size to be a positive int"):
        HybridSystem(f, f, f, f, 0)
    with pytest.raises(ValueError, match="Expected state_size to be a positive int"):
        HybridSystem(f, f, f, f, 2.0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"x0": [1.0]}, ValueError, r"Expected x0 to have shape \(2,\)"),
        ({"x0": [1.0, np.nan]}, ValueError, "Expected x0 to contain only finite"),
        ({"t_span": (1.0, 0.0)}, ValueError, "Expected t_span"),
        ({"t_span": (0.0, np.inf)}, ValueError, "Expected t_span"),
        ({"j_span": (0, 1.5)}, TypeError, r"Expected j_span\[1\] to be an int"),
        ({"j_span": (3, 1)}, ValueError, "j_end >= j0"),
        ({"priority": 1}, TypeError, "Expected priority to be a dqhybrid.hybrid.Priority"),
        ({"priority": Priority.RANDOM}, ValueError, "Expected rng"),
        ({"rng": np.random.RandomState(0)}, TypeError, "Expected rng to be a numpy.random.Generator"),
        ({"rtol": 0.0}, ValueError, "Expected rtol to be > 0"),
        ({"max_step": -1.0}, ValueError, "Expected max_step to be > 0"),
        ({"method": "Euler"}, ValueError, "Expected method to be one of"),
        ({"zeno_max_jumps": 0}, ValueError, "Expected zeno_max_jumps"),
        ({"max_points": 0}, ValueError, "Expected max_points"),
        ({"set_atol": -1.0}, ValueError, "Expected set_atol to be > 0"),
    ],
)
def test_simulate_validates_arguments(kwargs, error, match):
    args = {"x0": [1.0, 0.0], "t_span": (0.0, 1.0), "j_span": (0, 2)}
    args.update(kwargs)
    x0, t_span, j_span = args.pop("x0"), args.pop("t_span"), args.pop("j_span")
    with pytest.raises(error, match=match):
        simulate(bouncing_ball(0.5), x0, t_span, j_span, **args)


def test_simulate_rejects_a_non_system_and_bad_callback_outputs():
    with pytest.raises(TypeError, match="Expected system to be a HybridSystem"):
        simulate(lambda t, j, x: x, [0.0], (0.0, 1.0), (0, 1))
    wrong = HybridSystem(
        flow_map=lambda t, j, x: np.zeros(3),
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: 1.0,
        jump_set=lambda t, j, x: -1.0,
        state_size=2,
    )
    with pytest.raises(ValueError, match=r"Expected flow_map to return an array with shape \(2,\)"):
        simulate(wrong, [0.0, 0.0], (0.0, 1.0), (0, 1))
    vector_margin = HybridSystem(
        flow_map=lambda t, j, x: x,
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: x,
        jump_set=lambda t, j, x: -1.0,
        state_size=2,
    )
    with pytest.raises(ValueError, match="Expected flow_set to return a single real number"):
        simulate(vector_margin, [0.0, 0.0], (0.0, 1.0), (0, 1))


def test_other_solve_ivp_methods_work():
    ball = bouncing_ball(0.8)
    arc = checked(simulate(ball, [10.0, 0.0], (0.0, 20.0), (0, 3), method="RK45", rtol=1e-10, atol=1e-12), ball)
    times, _, _ = ball_reference(10.0, 0.8, 3)
    assert np.max(np.abs(arc.t[arc.jump_indices] - times)) <= 1e-7


def test_nan_from_the_first_evaluation_ends_at_once_instead_of_hanging():
    # solve_ivp given NaN at its first evaluation shrinks its step for ever; run in a subprocess so that a
    # regression fails (timeout) instead of hanging the suite
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from dqhybrid.hybrid import HybridSystem, simulate\n"
        "s = HybridSystem(flow_map=lambda t, j, x: np.array([np.nan]), jump_map=lambda t, j, x: x,\n"
        "                 flow_set=lambda t, j, x: 1.0, jump_set=lambda t, j, x: -1.0, state_size=1)\n"
        "arc = simulate(s, [0.5], (0.0, 10.0), (0, 1))\n"
        "print(arc.termination.name, arc.t[-1], bool(np.all(np.isfinite(arc.x))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.split() == ["NONFINITE", "0.0", "True"]


def test_a_state_dependent_nan_ends_the_arc_next_to_where_it_starts():
    system = HybridSystem(
        flow_map=lambda t, j, x: np.array([np.nan]) if x[0] > 1.0 else np.array([1.0]),
        jump_map=lambda t, j, x: x,
        flow_set=lambda t, j, x: 1.0,
        jump_set=lambda t, j, x: -1.0,
        state_size=1,
    )
    arc = checked(simulate(system, [0.5], (0.0, 10.0), (0, 1)), system)
    assert arc.termination is TerminationCause.NONFINITE and "NaN" in arc.message
    assert np.all(np.isfinite(arc.x)) and 0.49 < arc.t[-1] <= 0.5 and arc.x[-1, 0] <= 1.0
