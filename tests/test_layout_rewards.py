"""Pure functions: the Eq. 9 layout, the Eq. 12-18 reward terms, the Eq. 20/21 predicates."""

import numpy as np
import pytest

from envs import OBS_DIM, OBS_LAYOUT
from envs.objects import HAND_HALF_LENGTH, HAND_HALF_WIDTH, grasp_yaw, hand_extents, wall_clearance
from envs.rewards import PLACE_WEIGHTS, REACH_WEIGHTS, energy_forces, reward_terms, yaw_term
from options import place_done, reach_done


def test_layout_is_eq9_in_order_and_contiguous():
    names = list(OBS_LAYOUT)
    assert names == ["s_ee", "s_pick", "s_pick_rel", "p_place", "p_place_rel", "cos_q", "sin_q", "qdot", "gripper"]
    widths = [OBS_LAYOUT[n].stop - OBS_LAYOUT[n].start for n in names]
    assert widths == [7, 7, 7, 3, 3, 7, 7, 7, 4]
    stops = [OBS_LAYOUT[n].stop for n in names]
    assert [OBS_LAYOUT[n].start for n in names] == [0] + stops[:-1]
    assert OBS_DIM == 52 == stops[-1]
    with pytest.raises(TypeError):
        OBS_LAYOUT["x"] = slice(0, 1)  # read-only


def test_reward_terms_hand_computed():
    p_ee, goal = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, 0.0])
    forces = np.array([1.0, -2.0, 3.0, 0, 0, 0, 0, 4.0])
    t = reward_terms(p_ee, goal, forces, REACH_WEIGHTS)
    assert t["r_x"] == pytest.approx(-2 * 0.01)
    assert t["r_y"] == pytest.approx(-2 * 0.04)
    assert t["r_z"] == pytest.approx(-0.5 * 0.09)
    assert t["r_energy"] == pytest.approx(-0.00003 * 10.0)
    t = reward_terms(p_ee, goal, forces, PLACE_WEIGHTS)
    assert t["r_x"] + t["r_y"] + t["r_z"] == pytest.approx(-(0.01 + 0.04 + 0.09))


def test_yaw_term_is_zero_when_aligned_and_symmetric_under_a_half_turn():
    assert yaw_term(0.0, 0.1) == 0.0
    assert yaw_term(np.pi / 2, 0.1) == pytest.approx(-0.1)
    assert yaw_term(np.pi / 6, 0.1) == pytest.approx(-0.1 * 0.25)
    assert yaw_term(np.pi / 6 + np.pi, 0.1) == pytest.approx(yaw_term(np.pi / 6, 0.1))
    assert yaw_term(1.0, 0.0) == 0.0


def test_energy_forces_takes_seven_arm_and_mean_finger():
    f = np.array([1, -2, 3, -4, 5, -6, 7, 8, -10], dtype=float)
    out = energy_forces(f, np.arange(7), np.array([7, 8]))
    assert out.shape == (8,)
    np.testing.assert_allclose(out, [1, -2, 3, -4, 5, -6, 7, 9])


@pytest.mark.parametrize("axis,tol", [(0, 0.00015), (1, 0.00015), (2, 0.0002)])
def test_reach_done_at_thresholds(axis, tol):
    goal = np.zeros(3)
    inside, outside = np.zeros(3), np.zeros(3)
    inside[axis] = np.sqrt(tol) * 0.999
    outside[axis] = np.sqrt(tol) * 1.001
    assert reach_done(inside, goal)
    assert not reach_done(outside, goal)
    assert not reach_done(-outside, goal)


def test_reach_done_needs_every_axis():
    d = np.array([0.012, 0.012, 0.014])  # each inside
    assert reach_done(d, np.zeros(3))
    assert not reach_done(d + [0.0, 0.001, 0.0], np.zeros(3))


def test_place_done_at_threshold():
    r = np.sqrt(0.00085)
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    assert place_done(u * r * 0.999, np.zeros(3))
    assert not place_done(u * r * 1.001, np.zeros(3))


def test_grasp_yaw_turns_hand_parallel_to_nearest_wall():
    half = np.array([0.2, 0.25])
    # near a y wall (the wall runs along x): close along x
    assert grasp_yaw("can", 1.0, np.array([0.0, 0.22]), np.zeros(2), half) == 0.0
    # near an x wall: close along y
    assert grasp_yaw("can", 1.0, np.array([0.18, 0.0]), np.zeros(2), half) == pytest.approx(np.pi / 2)
    # the cereal box fixes it: its narrow side is the body's y axis
    assert grasp_yaw("cereal", 0.3, np.zeros(2), np.zeros(2), half) == pytest.approx(0.3 + np.pi / 2)


def test_grasp_yaw_turns_diagonal_in_a_corner_where_no_wall_parallel_yaw_fits():
    half = np.array([0.2, 0.25])
    np.testing.assert_allclose(hand_extents(0.0), [HAND_HALF_LENGTH, HAND_HALF_WIDTH])
    np.testing.assert_allclose(hand_extents(np.pi / 2), [HAND_HALF_WIDTH, HAND_HALF_LENGTH])
    corner = half - 0.085  # 8.5 cm from an x wall and a y wall: the 20 cm hand overlaps one at 0 or pi/2
    margin = np.full(2, 0.085)
    assert max(wall_clearance(0.0, margin), wall_clearance(np.pi / 2, margin)) < 0
    yaw = grasp_yaw("bread", 0.7, corner, np.zeros(2), half)
    assert yaw == pytest.approx(np.pi / 4)  # equal margins: the diagonal, which clears both
    assert wall_clearance(yaw, margin) > 0
    # unequal margins: the yaw balances the two clearances, better than either wall-parallel one
    margin = np.array([0.095, 0.089])
    yaw = grasp_yaw("can", 0.0, half - margin, np.zeros(2), half)
    assert 0 < yaw < np.pi / 2 and wall_clearance(yaw, margin) > max(wall_clearance(0.0, margin),
                                                                     wall_clearance(np.pi / 2, margin))
    # a fixed closing axis (cereal) is kept even there
    assert grasp_yaw("cereal", 0.3, corner, np.zeros(2), half) == pytest.approx(0.3 + np.pi / 2)


def test_abs_yaw_term_has_the_same_slope_at_every_error():
    assert yaw_term(0.0, 0.1, "abs") == 0.0
    assert yaw_term(np.pi / 2, 0.1, "abs") == pytest.approx(-0.1)
    # Linear: a 30-degree step costs the same near alignment and near a quarter turn (sin^2 does not).
    near0 = yaw_term(np.pi / 6, 0.1, "abs") - yaw_term(0.0, 0.1, "abs")
    near90 = yaw_term(np.pi / 2, 0.1, "abs") - yaw_term(np.pi / 3, 0.1, "abs")
    assert near0 == pytest.approx(near90)
    assert yaw_term(np.pi / 6 + np.pi, 0.1, "abs") == pytest.approx(yaw_term(-np.pi / 6, 0.1, "abs"))
    with pytest.raises(ValueError, match="unknown yaw shape"):
        yaw_term(0.1, 0.1, "cube")


def test_directed_yaw_term_is_linear_over_a_full_turn():
    assert yaw_term(0.0, 0.1, "directed") == 0.0
    assert yaw_term(np.pi / 2, 0.1, "directed") == pytest.approx(-0.1)
    # no half-turn symmetry: a hand 150 degrees off is pulled back, not on to the half turn
    assert yaw_term(np.radians(150), 0.1, "directed") == pytest.approx(-0.1 * 150 / 90)
    assert yaw_term(np.radians(150), 0.1, "abs") == pytest.approx(-0.1 * 30 / 90)
    assert yaw_term(np.radians(150) + 2 * np.pi, 0.1, "directed") == pytest.approx(yaw_term(np.radians(150), 0.1, "directed"))


def test_directed_yaw_fixes_one_goal_and_turns_clockwise_from_a_quarter_turn():
    from envs.objects import HOME_YAW, directed_yaw

    # a grasp yaw and its half turn give the same goal
    for g in (0.0, 0.4, np.pi / 2, 2.0, -1.2):
        assert directed_yaw(g) == pytest.approx(directed_yaw(g + np.pi))
        assert (directed_yaw(g) - g) / np.pi == pytest.approx(round((directed_yaw(g) - g) / np.pi))
    # a quarter turn from home (0 or pi are equally far): always 0, a clockwise turn
    assert directed_yaw(0.0) == pytest.approx(0.0)
    assert directed_yaw(np.pi) == pytest.approx(0.0)
    assert directed_yaw(HOME_YAW) == pytest.approx(HOME_YAW)


def test_full_turn_yaw_error_keeps_the_goal_past_a_quarter_turn():
    from envs.scripted import yaw_error

    def site(yaw: float) -> np.ndarray:  # gripper pointing down, closing axis at `yaw`
        x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        z = np.array([0.0, 0.0, -1.0])
        return np.stack([x, np.cross(z, x), z], axis=1)

    hand = np.radians(100)  # turned 10 degrees the wrong way from home, goal 0
    assert np.degrees(yaw_error(site(hand), 0.0)) == pytest.approx(80.0)  # half turn: goal flipped to 180
    assert np.degrees(yaw_error(site(hand), 0.0, full_turn=True)) == pytest.approx(-100.0)  # back to 0
    assert np.degrees(yaw_error(site(np.radians(30)), 0.0, full_turn=True)) == pytest.approx(-30.0)


def test_align_term_costs_only_a_turned_hand_low_over_the_object():
    from envs.rewards import ALIGN_TOL, ALIGN_XY, ALIGN_Z, align_term

    turned = 3 * ALIGN_TOL
    assert align_term(turned, 0.0, 0.02, 0.1) == pytest.approx(-0.1)  # low, over it, turned: full cost
    assert align_term(-turned, 0.0, -0.01, 0.1) == pytest.approx(-0.1)
    assert align_term(1.5 * ALIGN_TOL, 0.0, 0.02, 0.1) == pytest.approx(-0.05)  # half way up the ramp
    assert align_term(0.5 * ALIGN_TOL, 0.0, 0.02, 0.1) == 0.0  # aligned enough
    assert align_term(turned, 0.0, ALIGN_Z + 0.01, 0.1) == 0.0  # high above: free to turn
    assert align_term(turned, ALIGN_XY + 0.01, 0.0, 0.1) == 0.0  # beside it, not over it
