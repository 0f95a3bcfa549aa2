# SPDX-License-Identifier: Apache-2.0
"""Tests of the world's clock pacing (sim/pacing.py), without ROS."""

from baxter_dressing.sim.pacing import ClockPacer
import pytest


def pacer(**overrides):
    """Return a pacer at factor 5, ticks of at most 0.05 s, lead 0.08 s, patience 0.5 s."""
    settings = {'real_time_factor': 5.0, 'max_step': 0.05, 'lead': 0.08, 'patience': 0.5}
    settings.update(overrides)
    return ClockPacer(**settings)


def test_alone_the_world_advances_as_the_wall_asks_times_the_factor():
    clock = pacer()
    assert clock.advance(0.0, 0.004, wall=1.0) == pytest.approx(0.02)
    assert clock.advance(0.02, 0.1, wall=1.1) == pytest.approx(0.05)  # max_step
    assert clock.waited == 0.0


def test_a_node_within_the_lead_lets_the_whole_tick_through():
    clock = pacer()
    clock.heard('vision', 0.95, wall=10.0)
    assert clock.advance(1.0, 0.01, wall=10.0) == pytest.approx(0.03)  # to 1.03 <= 1.03


def test_a_node_behind_lets_only_the_part_that_keeps_the_lead():
    clock = pacer()
    clock.heard('vision', 0.94, wall=10.0)
    clock.heard('executive', 1.0, wall=10.0)
    assert clock.advance(1.0, 0.01, wall=10.0) == pytest.approx(0.02)  # to 0.94 + 0.08
    assert clock.waited == pytest.approx(0.01 * (1.0 - 0.02 / 0.05))  # the share held back
    assert set(clock.waited_for) == {'vision'}


def test_the_world_never_runs_further_ahead_than_the_lead():
    clock = pacer()
    clock.heard('vision', 0.0, wall=0.0)
    world = 0.0
    for tick in range(1, 40):
        world += clock.advance(world, 0.01, wall=tick * 0.01)
        assert world - 0.0 <= 0.08 + 1e-12
    assert world == pytest.approx(0.08)


def test_a_node_at_the_bound_holds_the_world_then_it_catches_up():
    clock = pacer()
    clock.heard('vision', 1.0, wall=10.0)
    assert clock.advance(1.08, 0.01, wall=10.01) == 0.0
    assert clock.waited == pytest.approx(0.01)
    assert clock.waited_for == {'vision': pytest.approx(0.01)}
    clock.heard('vision', 1.08, wall=10.02)
    assert clock.advance(1.08, 0.01, wall=10.02) == pytest.approx(0.05)


def test_a_node_heard_but_stuck_is_stepped_past_once_patience_runs_out():
    clock = pacer()
    world, steps = 1.08, []
    for tick in range(1, 121):
        wall = 10.0 + tick * 0.01
        clock.heard('hung', 1.0, wall=wall)  # still talking, its clock stuck
        step = clock.advance(world, 0.01, wall=wall)
        world += step
        steps.append(step)
    moved = [index for index, step in enumerate(steps) if step > 0.0]
    # One tick's step after each 0.5 s of waiting, never more.
    assert len(moved) == 2
    assert moved[1] - moved[0] == pytest.approx(51, abs=1)
    assert all(steps[index] == pytest.approx(0.05) for index in moved)


def test_a_silent_node_is_not_waited_for():
    clock = pacer()
    clock.heard('vision', 0.0, wall=10.0)
    assert clock.advance(5.0, 0.01, wall=10.4) == 0.0  # heard 0.4 s ago: waited for
    assert clock.advance(5.0, 0.01, wall=10.51) == pytest.approx(0.05)  # 0.51 s: dead
    assert clock.live_clocks(10.51) == {}
    assert clock.peers == {}  # forgotten, not kept


def test_a_flood_of_names_is_forgotten_once_silent():
    clock = pacer()
    for index in range(10000):
        clock.heard(f'node_{index}', 100.0, wall=10.0)
    assert clock.advance(100.0, 0.01, wall=10.1) == pytest.approx(0.05)
    clock.advance(100.05, 0.01, wall=11.0)
    assert clock.peers == {}


def test_a_clock_heard_out_of_order_does_not_go_back():
    clock = pacer()
    clock.heard('vision', 2.0, wall=10.0)
    clock.heard('vision', 1.5, wall=10.01)
    assert clock.live_clocks(10.01) == {'vision': 2.0}


def test_no_wall_time_no_advance_and_nothing_counted():
    clock = pacer()
    clock.heard('vision', 0.0, wall=10.0)
    assert clock.advance(1.0, 0.0, wall=10.0) == 0.0
    assert clock.waited == 0.0 and clock.blocked_since is None


def test_waited_for_each_ranks_the_nodes():
    clock = pacer()
    clock.heard('vision', 0.0, wall=10.0)
    clock.heard('executive', 0.01, wall=10.0)
    clock.advance(0.09, 0.01, wall=10.0)
    clock.heard('vision', 0.02, wall=10.01)
    clock.advance(0.09, 0.01, wall=10.01)
    assert clock.waited_for_each().startswith('vision 0.0 s, executive 0.0 s')
    assert pacer().waited_for_each() == 'none'


@pytest.mark.parametrize('bad', [
    {'real_time_factor': 0.0}, {'max_step': -1.0}, {'lead': 0.0}, {'patience': -0.1}])
def test_settings_out_of_range_are_refused(bad):
    with pytest.raises(ValueError):
        pacer(**bad)


def test_a_late_tick_carries_what_its_step_could_not_hold_to_the_next():
    clock = pacer()
    assert clock.advance(0.0, 0.016, wall=1.0) == pytest.approx(0.05)  # asked 0.08
    assert clock.advance(0.05, 0.004, wall=1.004) == pytest.approx(0.05)  # 0.02 + 0.03
    assert clock.advance(0.10, 0.004, wall=1.008) == pytest.approx(0.02)
    assert clock.waited == 0.0


def test_a_long_stall_carries_at_most_one_step():
    clock = pacer()
    assert clock.advance(0.0, 1.0, wall=1.0) == pytest.approx(0.05)
    assert clock.owed == pytest.approx(0.05)
    assert clock.advance(0.05, 0.002, wall=1.002) == pytest.approx(0.05)  # 0.01 + 0.05
    assert clock.advance(0.10, 0.002, wall=1.004) == pytest.approx(0.02)  # 0.01 + 0.01


def test_time_spent_waiting_for_a_node_is_made_up_by_one_step_at_most_within_the_lead():
    """Held back, the world goes on when the node catches up: one step more, never past it."""
    clock = pacer()
    clock.heard('vision', 1.0, wall=10.0)
    assert clock.advance(1.08, 0.03, wall=10.03) == 0.0
    assert clock.owed == pytest.approx(0.05)  # 0.15 asked: at most a step is carried
    clock.heard('vision', 1.08, wall=10.031)  # caught up: arm_sim ticks again at once
    assert clock.advance(1.08, 0.001, wall=10.031) == pytest.approx(0.05)
    assert clock.advance(1.13, 0.01, wall=10.041) == pytest.approx(0.03)  # the lead: 1.16
    assert clock.advance(1.16, 0.01, wall=10.051) == pytest.approx(0.0)  # vision at 1.08
