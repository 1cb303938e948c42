"""P_place per object (`envs.place_goal`), checked by another route than the one that computes it: MuJoCo's own
collision detection with the object put at its grasp pose at P_place; the bin read from robosuite's model against
the numbers in its XML; the scripted place on the real simulation; the place option holding the gripper closed."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from envs import place_goal as pg
from envs.objects import GRASP, OBJECTS


@pytest.fixture(scope="module")
def place_env():
    import envs

    env = envs.make("place", seed=0, object="milk")
    yield env.unwrapped
    env.close()


def _bin_contacts(env, obj: str, yaw: float, margin: float) -> set[str]:
    """Names of bin2's geoms that MuJoCo's collision pipeline finds within `margin` (m) of `obj` put upright at
    yaw `yaw` (rad) with its grasp point at its P_place. Works on a copy of the model and data."""
    model, data = env.model, mujoco.MjData(env.model)
    mujoco.mj_copyData(data, model, env.data)
    i = OBJECTS.index(obj)
    rs = env.robosuite
    body = rs.obj_body_id[rs.objects[i].name]
    qa = model.jnt_qposadr[model.body_jntadr[body]]
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
    saved = model.geom_margin[geoms].copy()
    try:
        model.geom_margin[geoms] = margin
        data.qpos[qa:qa + 3] = env.p_places[i] - np.asarray(GRASP[obj].offset)
        data.qpos[qa + 3:qa + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(model, data)
        bin2 = model.body("bin2").id
        out = set()
        for c in data.contact[:data.ncon]:
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            other = g2 if g1 in geoms else g1 if g2 in geoms else None
            if other is not None and model.geom_bodyid[other] == bin2:
                out.add("floor" if model.geom_size[other][0] > 0.1 and model.geom_size[other][1] > 0.1 else "wall")
        return out
    finally:
        model.geom_margin[geoms] = saved


@pytest.mark.parametrize("obj", OBJECTS)
def test_held_object_at_p_place_clears_the_bin_by_the_margins(place_env, obj):
    """MuJoCo's collision detection, not the vertex scan: with the object's margin just under WALL_CLEARANCE, no
    bin geom (floor, walls, dividers) is within it at any yaw; the tall objects, whose height is set by the floor
    rule, come within FLOOR_CLEARANCE + 2 mm of the floor (the clearance is the margin, not more)."""
    for yaw in np.radians([0.0, 30.0, 45.0, 90.0, 135.0]):
        assert _bin_contacts(place_env, obj, yaw, pg.WALL_CLEARANCE - 0.001) == set(), f"{obj} at yaw {yaw:.2f}"
    if obj in ("milk", "cereal"):
        assert "floor" in _bin_contacts(place_env, obj, 0.0, pg.FLOOR_CLEARANCE + 0.002)


def test_bin_quarters_are_read_from_robosuite_s_boxes(place_env):
    """robosuite's bin2: base box at z 0.80 (half-height 0.02), walls and dividers 1 cm half-thick, 0.05 half-high,
    at x = -0.1, 0.1, 0.3 and y = 0.03, 0.28, 0.53 (its XML)."""
    m, d, rs = place_env.model, place_env.data, place_env.robosuite
    q = [pg.bin_quarter(m, d, m.body("bin2").id, rs.target_bin_placements[i][:2]) for i in range(4)]
    np.testing.assert_allclose(q[0].lo, [-0.09, 0.04], atol=1e-9)
    np.testing.assert_allclose(q[0].hi, [0.09, 0.27], atol=1e-9)
    np.testing.assert_allclose(q[3].lo, [0.11, 0.29], atol=1e-9)
    np.testing.assert_allclose(q[3].hi, [0.29, 0.52], atol=1e-9)
    assert q[2].floor_top == pytest.approx(0.82) and q[2].wall_top == pytest.approx(0.90)


def test_release_point_by_hand():
    """Hand-computed: a quarter 0.56 m from the base keeps its centre; the floor or the hand sets the height;
    the can's quarter (centre 0.863 m away) is pulled toward the base until its footprint meets the x divider."""
    base = (-0.5, -0.1)
    near = pg.Quarter(lo=np.array([-0.09, 0.04]), hi=np.array([0.09, 0.27]), floor_top=0.82, wall_top=0.90)
    tall, short = pg.HeldShape(hang=0.13, radius=0.05), pg.HeldShape(hang=0.02, radius=0.03)
    np.testing.assert_allclose(pg.release_point(tall, near, base, 0.009), [0.0, 0.155, 0.82 + 0.13 + 0.02])
    np.testing.assert_allclose(pg.release_point(short, near, base, 0.009), [0.0, 0.155, 0.90 + 0.009 + 0.01])
    far = pg.Quarter(lo=np.array([0.11, 0.29]), hi=np.array([0.29, 0.52]), floor_top=0.82, wall_top=0.90)
    p = pg.release_point(pg.HeldShape(hang=0.04, radius=0.025), far, base, 0.009)
    assert p[0] == pytest.approx(0.11 + 0.025 + 0.01)  # the footprint rule stops the pull
    centre = np.array([0.2, 0.405])
    u = (centre - base) / np.linalg.norm(centre - base)
    np.testing.assert_allclose((p[:2] - base) / np.linalg.norm(p[:2] - base), u, atol=1e-9)  # along the line
    assert np.linalg.norm(p[:2] - base) > pg.MAX_REACH_XY
    with pytest.raises(ValueError, match="does not fit"):
        pg.release_point(pg.HeldShape(hang=0.02, radius=0.09), near, base, 0.009)


@pytest.mark.parametrize("obj", OBJECTS)
def test_scripted_place_meets_eq21_without_touching_the_bin(obj):
    """Feasibility, on the real simulation: the scripted place meets Eq. 21 (two seeds per object), and neither the
    gripper nor the held object touches the bin's walls or dividers on the way (MuJoCo's contact list)."""
    import envs
    from options import ScriptedPlace

    env = envs.make("place", seed=3, object=obj).unwrapped
    bin2 = env.model.body("bin2").id
    walls = {g for g in range(env.model.ngeom) if env.model.geom_bodyid[g] == bin2
             and not (env.model.geom_size[g][0] > 0.1 and env.model.geom_size[g][1] > 0.1)}
    for seed in (11, 12):
        obs, _ = env.reset(seed=seed)
        policy = ScriptedPlace()
        policy.bind(env)
        for _ in range(300):
            obs, _, term, trunc, info = env.step(policy(obs))
            hits = [c for c in env.data.contact[:env.data.ncon] if int(c.geom[0]) in walls or int(c.geom[1]) in walls]
            assert not hits, f"{obj} seed {seed}: the hand or the object touches the bin's walls"
            if term or trunc:
                break
        assert term and info["place_eq21"] and info["object_in_hand"], f"{obj} seed {seed}: no Eq. 21"
    env.close()


def test_place_holds_the_gripper_closed_whatever_the_policy_says():
    """The place task fixes the gripper action at the grasp's +0.5: a policy that asks to open (-1) for 40 steps
    keeps the object in the hand. The place option does the same inside the pipeline."""
    import envs
    from envs.tasks import HOLD_GRIPPER
    from options.builtin import PlaceOption

    env = envs.make("place", seed=5, object="can").unwrapped
    env.reset(seed=5)
    a = np.zeros(8, dtype=np.float32)
    a[7] = -1.0
    for _ in range(40):
        _, _, term, trunc, info = env.step(a)
    assert info["object_held"] and info["object_in_hand"]
    env.close()
    opt = PlaceOption(policy=lambda obs: -np.ones(8, dtype=np.float32))
    assert opt.act(np.zeros(52, dtype=np.float32))[7] == pytest.approx(HOLD_GRIPPER)
