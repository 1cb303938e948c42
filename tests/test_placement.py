"""The strict "placed" criterion on the real simulation: a box held low in its quarter is not placed (robosuite's own
check passes it), the same box released and settled is; release waits for the fingers; Eq. 21 on the episode's last
step counts."""

from __future__ import annotations

from typing import Any, Mapping, Optional

import mujoco
import numpy as np
import pytest


def _held_low_in_quarter(obj: str, seed: int):
    """A pick_place env whose scripted reach and grasp hold `obj`, carried by the scripted place to P_place and then
    held, fingers closed, with the grasp point lowered until the body origin lies inside robosuite's bin bounds
    (below bin2's base + 0.10 m); returns (env, the last step's info, whether the episode ended)."""
    import envs
    from envs.scripted import pd_action
    from options.builtin import GraspOption, PlaceOption, ReachOption
    from options.base import Reason
    from options.policies import ScriptedPlace, ScriptedReach
    from options.runner import run_option

    env = envs.make("pick_place", seed=seed, object=obj)
    env.reset(seed=seed)
    for opt in (ReachOption(ScriptedReach()), GraspOption(), PlaceOption(ScriptedPlace())):
        r = run_option(env, opt)
        assert r.reason == Reason.SUCCESS, f"{obj} seed {seed}: scripted {opt.name} ended {r.reason}"
    base = env.unwrapped
    rs = base.robosuite
    # lower the hand until the body origin is 2 cm inside robosuite's height band, fingers closed
    body_z = base.data.xpos[base._obj_body][2]
    drop = max(0.0, body_z - (float(rs.bin2_pos[2]) + 0.1 - 0.005))
    target = base.p_place - np.array([0.0, 0.0, drop])
    info: Mapping[str, Any] = base.last_info
    ended = False
    for _ in range(30):
        a = pd_action(base.model, base.data, base.refs, target, base.torque_scale, None, gripper=0.5)
        _, _, term, trunc, info = env.step(a)
        ended = term or trunc
        if ended:
            break
    return env, info, ended


@pytest.mark.parametrize("obj,seed", [("cereal", 3), ("milk", 4)])
def test_a_held_box_low_in_its_quarter_is_not_placed_and_released_it_is(obj, seed):
    from options.base import Reason
    from options.builtin import ReleaseOption
    from options.runner import run_option

    env, info, ended = _held_low_in_quarter(obj, seed)
    base = env.unwrapped
    rs = base.robosuite
    rs._check_success()
    # robosuite's own check passes the box in the hand (the loophole), the strict criterion does not
    assert rs.objects_in_bins[base.target_bin] == 1 and info["object_placed_robosuite"]
    assert base.object_held() and info["fingers_on_object"]
    assert not info["object_placed"] and not base.object_placed()
    assert not ended, "the episode ended with the box in the hand"
    assert "fingers_on_object" in base.placement().why_not()

    r = run_option(env, ReleaseOption())
    assert r.reason == Reason.SUCCESS, r
    assert base.object_placed() and r.info["object_placed"] and r.terminated  # pick_place ends on the strict criterion
    # independent of the criterion's code: MuJoCo's contact list has no gripper geom on the object, the fingers
    # are open and the box is still
    gripper = {base.model.geom(n).id for n in rs.robots[0].gripper["right"].contact_geoms}
    box = {base.model.geom(n).id for n in rs.objects[base.target_bin].contact_geoms}
    for i in range(base.data.ncon):
        pair = {int(g) for g in base.data.contact[i].geom}
        assert not (pair & gripper and pair & box)
    q = base.data.qpos[base._gripper_qpos_idx]
    assert q[0] - q[1] > 0.07
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(base.model, base.data, mujoco.mjtObj.mjOBJ_BODY, base._obj_body, vel, 0)
    assert np.linalg.norm(vel[3:]) < 0.05
    rs._check_success()
    assert rs.objects_in_bins[base.target_bin] == 1  # robosuite agrees once the box is out of the hand
    env.close()


def test_release_does_not_succeed_while_a_finger_touches_the_object():
    """Release's termination reads the strict criterion: with the fingers kept on the box it runs to its budget."""
    from options.base import Reason
    from options.builtin import ReleaseOption
    from options.runner import run_option

    env, info, ended = _held_low_in_quarter("cereal", 3)
    assert info["object_placed_robosuite"] and not ended

    class Clench(ReleaseOption):
        """The release's termination and budget, but the gripper kept closing (a policy that will not let go)."""

        def act(self, obs: np.ndarray) -> np.ndarray:
            a = np.zeros(8, dtype=np.float32)
            a[-1] = 1.0
            return a

    touching = []
    r = run_option(env, Clench(budget=15), on_step=lambda i, a, o, rew, inf: touching.append(inf["fingers_on_object"]))
    assert r.reason == Reason.FAILED and r.steps == 15 and all(touching)
    assert not r.info["object_placed"] and not r.terminated
    env.close()


class _Eq21OnLastStep:
    """A fake env whose episode terminates on step 3, the same step the hand reaches P_place (Eq. 21)."""

    def __init__(self) -> None:
        from envs.layout import OBS_DIM, OBS_LAYOUT

        self.L, self.n = OBS_LAYOUT, OBS_DIM
        self.t = 0
        self.unwrapped = self

    def _obs(self) -> np.ndarray:
        o = np.zeros(self.n, dtype=np.float32)
        o[self.L["p_place"]] = (0.1, 0.2, 0.95)
        o[self.L["s_ee"].start:self.L["s_ee"].start + 3] = (0.1, 0.2, 0.95 + (0.1 if self.t < 3 else 0.0))
        o[self.L["s_pick"].start:self.L["s_pick"].start + 3] = o[self.L["s_ee"].start:self.L["s_ee"].start + 3]
        return o

    def step(self, action):
        self.t += 1
        info = {"object_in_hand": True, "object_held": True, "place_eq21": self.t >= 3}
        return self._obs(), 0.0, self.t >= 3, False, info


def test_eq21_on_the_step_the_episode_ends_counts_as_met():
    from options.base import Reason
    from options.builtin import PlaceOption
    from options.registry import flags_of
    from options.runner import run_option

    class Still:
        def __call__(self, obs: np.ndarray) -> np.ndarray:
            return np.zeros(8, dtype=np.float32)

    env = _Eq21OnLastStep()
    r = run_option(env, PlaceOption(Still()), env._obs(), {"object_held": True, "object_in_hand": True})
    assert r.steps == 3 and r.terminated and r.reason == Reason.SUCCESS
    assert {f.name: bool(f.rule(r)) for f in flags_of("place")}["place_eq21"]


def test_an_object_teleported_into_its_quarter_settles_into_placed_and_a_moving_one_is_not(pick_can):
    """The rest test: the same pose, still and then given 0.3 m/s, with the hand far away at home."""
    env = pick_can
    env.reset(seed=5)
    base = env.unwrapped
    rs = base.robosuite
    jnt = base.model.joint(rs.objects[base.target_bin].joints[0])
    qa, va = jnt.qposadr[0], jnt.dofadr[0]
    c = rs.target_bin_placements[base.target_bin]
    base.data.qpos[qa:qa + 3] = (c[0], c[1], float(rs.bin2_pos[2]) + 0.06)
    base.data.qpos[qa + 3:qa + 7] = (1, 0, 0, 0)
    base.data.qvel[va:va + 6] = 0
    mujoco.mj_forward(base.model, base.data)
    for _ in range(30):  # settle on the floor, fingers opening at home
        base.advance(np.r_[np.zeros(7), -1.0])
    mujoco.mj_forward(base.model, base.data)
    assert base.object_placed(), base.placement()
    base.data.qvel[va:va + 3] = (0.3, 0.0, 0.0)
    mujoco.mj_forward(base.model, base.data)
    p = base.placement()
    assert not base.object_placed() and not p.at_rest and p.why_not() == ["moving"]
