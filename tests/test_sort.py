"""The multi-object tasks: success is robosuite's own check; object-parameterized choices; PPO over (option, object)."""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, Mapping, Optional

import gymnasium as gym
import numpy as np
import pytest

from options.base import Option, Reason


def _put(env, name: str, xyz) -> None:
    """Teleport object `name` (its free joint) to `xyz`, upright, at rest."""
    rs = env.robosuite
    obj = rs.objects[env.object_index(name)]
    rs.sim.data.set_joint_qpos(obj.joints[0], np.concatenate([xyz, [1.0, 0.0, 0.0, 0.0]]))
    rs.sim.data.set_joint_qvel(obj.joints[0], np.zeros(6))


def _quarter_centre(env, name: str) -> np.ndarray:
    """Centre of `name`'s quarter of the right bin, from the bin's pose and size (hand-computed, not robosuite's table):
    milk x-low y-low, bread x-high y-low, cereal x-low y-high, can x-high y-high; at the height the object rests at
    now in the left bin (both bins' floors are at the same height)."""
    rs = env.robosuite
    i = env.object_index(name)
    x0, y0, _ = rs.bin2_pos
    qx, qy = rs.bin_size[0] / 4, rs.bin_size[1] / 4
    assert abs(rs.bin1_pos[2] - rs.bin2_pos[2]) < 1e-9
    return np.array([x0 + (qx if i in (1, 3) else -qx), y0 + (qy if i in (2, 3) else -qy), env.object_pose(name)[2]])


@pytest.fixture(scope="module")
def sort_env():
    import envs

    env = envs.make("sort", seed=0)
    env.reset(seed=0)
    yield env
    env.close()


def test_sort_success_agrees_with_robosuites_check_all_placed_and_one_missing(sort_env):
    """Objects put still in hand-computed quarters with the hand at home: the strict criterion and robosuite's own
    `_check_success` agree (they differ only for an object held, touched or moving: tests/test_placement.py)."""
    import mujoco

    env = sort_env
    env.reset(seed=1)
    for _ in range(20):  # settle: robosuite drops the objects from just above their resting height
        env.step(np.zeros(8))
    assert not env.all_placed() and not env.robosuite._check_success()
    for o in env.objects:
        _put(env, o, _quarter_centre(env, o))
    mujoco.mj_forward(env.model, env.data)  # the hand stays at home, far from every object
    assert env.robosuite._check_success() and env.all_placed() and env.robosuite_success()
    assert env.placed_objects() == {o: True for o in env.objects}
    obs, _, term, _, info = env.step(np.zeros(8))
    assert info["all_placed"] and term  # the task terminates on it
    _put(env, "can", _quarter_centre(env, "milk"))  # the can in the milk's quarter
    mujoco.mj_forward(env.model, env.data)
    assert not env.robosuite._check_success() and not env.all_placed() and not env.robosuite_success()
    assert env.placed_objects() == {"milk": True, "bread": True, "cereal": True, "can": False}


def test_two_object_variant_clears_the_others_and_checks_only_its_objects():
    import mujoco

    import envs

    env = envs.make("sort_can_bread", seed=0)
    env.reset(seed=2)
    for _ in range(20):
        env.step(np.zeros(8))
    rs = env.robosuite
    for o in ("milk", "cereal"):  # out of the scene, as robosuite's single-object modes leave the others
        assert env.object_pose(o)[2] > 5.0 or env.object_pose(o)[0] > 5.0
    for o in env.objects:
        _put(env, o, _quarter_centre(env, o))
    mujoco.mj_forward(env.model, env.data)
    assert env.all_placed() and not rs._check_success()  # robosuite's own all-four check needs all four
    rs._check_success()
    assert list(rs.objects_in_bins) == [0, 1, 0, 1]  # robosuite's per-object flags: bread and can
    env.close()


def test_select_shows_the_chosen_objects_slots_in_eq9(sort_env):
    from envs.layout import OBS_LAYOUT, P_PICK

    env = sort_env
    env.reset(seed=3)
    for o in env.objects:
        env.select(o)
        obs = env.last_obs
        pose = env.object_pose(o)
        rs = env.robosuite
        # P_pick is the object's grasp point: within its body's extent of its centre
        assert np.linalg.norm(obs[P_PICK][:2] - pose[:2]) < 0.06
        centre = rs.target_bin_placements[env.object_index(o)][:2]
        assert np.allclose(obs[OBS_LAYOUT["p_place"]][:2], centre, atol=rs.bin_size[0] / 4)
    with pytest.raises(Exception, match="not in the sort task"):
        env.select("apple")


def test_choices_are_option_object_pairs_and_masks_follow_the_state(sort_env):
    from hrl.episode import available, choices
    from hrl.stack import build_options
    from options.registry import build_options as by_name

    env = sort_env
    obs, info = env.reset(seed=4)
    options = build_options() + by_name(["home"])
    keys = choices(env, options)
    assert keys == ["reach@milk", "reach@bread", "reach@cereal", "reach@can", "grasp", "place@milk",
                    "place@bread", "place@cereal", "place@can", "release", "home"]
    can = available(env, {o.name: o for o in options}, keys, obs, info)
    assert all(can[f"reach@{o}"] for o in env.objects)  # nothing held, nothing placed
    assert not any(can[f"place@{o}"] for o in env.objects) and not can["release"]
    assert env.object_name == "milk"  # the selection is left as it was


def test_home_puts_the_gripper_back_where_reset_leaves_it(sort_env):
    """After a release the fingers are wide open; the trained reach starts, in training, from the half-open gripper
    of a reset (read here from MuJoCo right after one). Home brings it back: the base swung away with the gripper
    opened, then home, and the finger width is the reset's to 4 mm, with robosuite's integrated command back at 0."""
    from options.registry import build_options as by_name
    from options.runner import run_option

    env = sort_env
    env.reset(seed=6)
    idx = env._gripper_qpos_idx
    reset_width = float(env.data.qpos[idx[0]] - env.data.qpos[idx[1]])
    away = np.zeros(8, dtype=np.float32)
    away[0], away[7] = 0.6, -1.0  # the base turns, the gripper opens
    for _ in range(25):
        obs, _, _, _, info = env.step(away)
    assert env.data.qpos[idx[0]] - env.data.qpos[idx[1]] > reset_width + 0.02  # open wider than at reset
    home = by_name(["home"])[0]
    assert home.can_start(obs, info)
    r = run_option(env, home, obs, info)
    assert r.reason is Reason.SUCCESS
    assert abs(float(env.data.qpos[idx[0]] - env.data.qpos[idx[1]]) - reset_width) < 0.004
    assert abs(float(np.ravel(env.robosuite.robots[0].gripper["right"].current_action)[0])) < 0.1


def test_home_brings_joint_6_back_across_pi(sort_env):
    """Joint 6 homes at pi - 0.2 rad (robosuite's Panda `init_qpos`) and may turn to 3.75. From far below home its
    PD swings it past pi, where the observation's cos/sin read it 2 pi lower (home timed out
    54 times in 46 of 50 validation sorts). Turned down to 1.3 rad by its own torque, home must still end within its
    tolerance of robosuite's home angles (read from MuJoCo's qpos), not against the joint's upper limit."""
    from options.home import TOLERANCE
    from options.registry import build_options as by_name
    from options.runner import run_option

    env = sort_env
    obs, info = env.reset(seed=6)
    j6 = env.refs.qpos_idx[5]
    q_home = np.asarray(env.robosuite.robots[0].init_qpos)
    turn = np.zeros(8, dtype=np.float32)
    turn[5] = -1.0
    while env.data.qpos[j6] > 1.3:
        obs, _, _, _, info = env.step(turn)
    home = by_name(["home"])[0]
    assert home.can_start(obs, info)
    highest = [0.0]
    r = run_option(env, home, obs, info, on_step=lambda *_: highest.__setitem__(0, max(highest[0], env.data.qpos[j6])))
    assert highest[0] > np.pi  # the case under test: joint 6 went past pi on its way home
    assert r.reason is Reason.SUCCESS
    assert np.abs(env.data.qpos[env.refs.qpos_idx] - q_home).max() < TOLERANCE


# ------------------------------------------------------------------ PPO over (option, object) on a fake env
class FakeSortEnv(gym.Env):
    """Two objects, a and b; each episode one of them (random, shown in the observation) lies on the other, so
    the other can only be picked once it is gone. Picking the covered one first knocks both over: the
    episode fails. `pick` on an object places it in one step (if it is free).
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    class _Spec:
        multi_object = True

    task = _Spec()
    objects = ("a", "b")

    def __init__(self) -> None:
        self.object_name = "a"
        self.top = "a"
        self.placed = {"a": False, "b": False}
        self.knocked = False
        self.t = 0

    def _info(self) -> dict[str, Any]:
        return {"object": self.object_name, "target_bin": 0, "object_held": False,
                "object_placed": self.placed[self.object_name], "objects_placed": dict(self.placed),
                "all_placed": all(self.placed.values()), "knocked": self.knocked, "multi_object": True}

    def _obs(self) -> np.ndarray:
        return np.array([self.top == "a", self.top == "b"], dtype=np.float32)

    def select(self, name: str) -> None:
        self.object_name = name
        self.last_obs, self.last_info = self._obs(), self._info()

    def manager_observation(self, last: Optional[int], reason: Any, k: int) -> np.ndarray:
        return np.concatenate([self._obs(), [self.placed["a"], self.placed["b"]]]).astype(np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        rng = np.random.default_rng(seed)
        self.top = "a" if rng.random() < 0.5 else "b"
        self.placed = {"a": False, "b": False}
        self.knocked, self.t, self.object_name = False, 0, "a"
        self.last_obs, self.last_info = self._obs(), self._info()
        return self.last_obs, self.last_info

    def step(self, action):
        self.t += 1
        o = self.object_name
        if o == self.top or self.placed[self.top]:
            self.placed[o] = True
        else:
            self.knocked = True
        info = self._info()
        terminated = info["all_placed"] or self.knocked
        self.last_obs, self.last_info = self._obs(), info
        return self.last_obs, 0.0, terminated, (not terminated and self.t >= 10), info

    def placed_objects(self) -> dict[str, bool]:
        return dict(self.placed)

    def all_placed(self) -> bool:
        return all(self.placed.values())

    def object_state(self) -> str:
        return "placed" if self.placed[self.object_name] else ("toppled" if self.knocked else "upright")

    def object_placed(self) -> bool:
        return self.placed[self.object_name]


class FakePick(Option):
    name = "fake_pick"
    budget = 3

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        return not info["object_placed"]

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        return Reason.SUCCESS if info["object_placed"] else Reason.FAILED


class FakeWait(Option):
    name = "fake_wait"
    budget = 1

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(1, dtype=np.float32)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        return Reason.SUCCESS


@pytest.fixture
def fake_pick_registered():
    from options.registry import OptionSpec, register_option, unregister_option

    register_option(OptionSpec("fake_pick", lambda p: FakePick(), object_parameterized=True), replace=True)
    yield
    unregister_option("fake_pick")


def _success(manager, episodes: int = 60, seed: int = 10_000) -> float:
    from hrl.episode import run_episode

    env = FakeSortEnv()
    return float(np.mean([run_episode(env, manager, [FakePick(), FakeWait()], seed=seed + s, max_decisions=4).object_placed
                          for s in range(episodes)]))


def test_ppo_over_option_object_pairs_learns_an_order_no_fixed_order_can(fake_pick_registered, tmp_path):
    """The covering object must go first, and which one covers changes per episode: any fixed order places both
    about half the time; PPO (rsl-rl) over the masked (option, object) choices learns to read the layout."""
    from hrl.managers.fixed import FixedOrderManager
    from hrl.managers.learned import LearnedManager
    from hrl.train.manager_ppo import TrainManagerConfig, train_manager

    fixed_ab = _success(FixedOrderManager(("a", "b"), ("fake_pick",), passes=1))
    fixed_ba = _success(FixedOrderManager(("b", "a"), ("fake_pick",), passes=1))
    assert 0.3 < fixed_ab < 0.7 and 0.3 < fixed_ba < 0.7 and abs(fixed_ab + fixed_ba - 1) < 1e-9
    cfg = TrainManagerConfig(iterations=40, num_envs=4, num_steps_per_env=8, seed=0, run_dir=str(tmp_path / "m"),
                             hidden_dims=(32,), learning_rate=3e-3, progress=False)
    res = train_manager(cfg, make_copy=lambda i: (FakeSortEnv(), [FakePick(), FakeWait()]))
    m = LearnedManager(res.checkpoint)
    assert m.option_names == ["fake_pick@a", "fake_pick@b", "fake_wait"]
    assert _success(m) >= 0.95


def test_pick_place_option_runs_its_parts_and_puts_one_object_in_its_bin(sort_env):
    from hrl.defaults import SHIPPED, task_options
    from options.runner import run_option

    env = sort_env
    (pp,) = task_options(env.task, SHIPPED["reach"], SHIPPED["place"], SHIPPED["reach_recovery"], learned=True)
    assert pp.name == "pick_place" and [p.name for p in pp.parts] == ["home", "reach", "grasp", "place", "release"]
    env.reset(seed=5)
    env.select("bread")
    r = run_option(env, pp, env.last_obs, env.last_info)
    # robosuite's own check, not the option's word for it
    rs = env.robosuite
    rs._check_success()
    assert r.reason is Reason.SUCCESS and rs.objects_in_bins[env.object_index("bread")] == 1
    assert [t[0] for t in pp.trace] == ["reach", "grasp", "place", "release"]  # home skipped: it starts at home
    env.select("bread")
    assert not pp.can_start(env.last_obs, env.last_info)  # it is in its bin now


def test_hrl_run_sort_prints_per_object_rates(tmp_path, capsys):
    import json

    from hrl.cli import main

    out = tmp_path / "r.json"
    assert main(["run", "--task", "sort_can_bread", "--episodes", "1", "--seed", "5", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["task"] == "sort_can_bread" and set(d["objects"]) == {"can", "bread"}
    assert "per object (multi-object task)" in capsys.readouterr().out
    assert main(["run", "--task", "sort", "--object", "can", "--episodes", "1"]) == 2


def test_fixed_order_manager_moves_on_after_a_failure_and_comes_back_once():
    from hrl.managers.fixed import FixedOrderManager
    from options.runner import OptionResult

    def res(label: str, why: Reason) -> OptionResult:
        opt, _, obj = label.partition(":")
        return OptionResult(opt, why, 5, 0.0, np.zeros(52, np.float32), {}, object=obj or None)

    m = FixedOrderManager(("a", "b"), ("home", "reach", "grasp", "place", "release"), passes=2)
    ok, fail = Reason.SUCCESS, Reason.FAILED
    every = {c: True for c in ("reach@a", "reach@b", "grasp", "place@a", "place@b", "release", "home")}
    at_home = dict(every, home=False)
    h: list = []
    info = {"objects_placed": {"a": False, "b": False}}
    assert m.choose(None, info, at_home, h) == "reach@a"  # home skipped: it cannot start at home
    h.append(res("reach@a", ok))
    assert m.choose(None, info, every, h) == "grasp"
    h.append(res("grasp", ok))
    assert m.choose(None, info, every, h) == "place@a"
    h.append(res("place@a", Reason.TIMEOUT))  # still holding a: release first, then on to b
    assert m.choose(None, dict(info, any_held=True), every, h) == "release"
    h.append(res("release", fail))
    assert m.choose(None, info, every, h) == "home"  # b's turn starts with home
    h.append(res("home", Reason.TIMEOUT))  # home is optional: b's sequence goes on
    assert m.choose(None, info, every, h) == "reach@b"
    for label in ("reach@b", "grasp", "place@b", "release"):
        h.append(res(label, ok))
        nxt = m.choose(None, {"objects_placed": {"a": False, "b": label == "release"}}, every, h)
    assert nxt == "home"  # second pass: back to a, the one not in its bin
    h.append(res("home", ok))
    assert m.choose(None, {"objects_placed": {"a": False, "b": True}}, every, h) == "reach@a"
    h.append(res("reach@a", fail))
    assert m.choose(None, {"objects_placed": {"a": False, "b": True}}, every, h) is None  # two passes done


def test_the_shipped_sort_manager_chooses_among_pick_place_pairs():
    from hrl.defaults import shipped_manager
    from hrl.managers.learned import LearnedManager

    path = shipped_manager("sort")
    assert path is not None and path.name == "sort_manager.pt"
    m = LearnedManager(path)
    # the shipped manager stores the older "pick_place:milk" form: read as today's
    assert m.option_names == ["pick_place@milk", "pick_place@bread", "pick_place@cereal", "pick_place@can"]
    assert m.meta["observation"] == "multi" and m.meta["task"] == "sort"


@pytest.mark.parametrize("task,objects", [("sort_can_bread", ("can", "bread")), ("sort_cereal_milk", ("cereal", "milk"))])
def test_each_two_object_task_ships_a_learned_manager_over_its_own_objects(task, objects):
    """`hrl run --task T --manager learned` without a checkpoint runs the pair's own manager: one pick_place per
    object of the task, in the task's object order, trained on that task."""
    from envs.tasks import get_task
    from hrl.defaults import shipped_manager
    from hrl.managers.learned import LearnedManager

    path = shipped_manager(task)
    assert path is not None and path.name == f"{task}_manager.pt"
    m = LearnedManager(path)
    assert get_task(task).objects == objects
    assert m.option_names == [f"pick_place@{o}" for o in objects]
    assert m.meta["observation"] == "multi" and m.meta["task"] == task


def test_multi_object_end_states_add_up_to_one():
    """Each object of a multi-object episode has its own end state; the summary's end states are fractions of
    (episode, object) pairs, counted by hand here: 8 pairs, 5 placed, 2 toppled, 1 upright."""
    from hrl.episode import EpisodeResult
    from hrl.metrics import summarize

    a = EpisodeResult(seed=1, object="can+bread", target_bin=-1, objects_placed={"can": True, "bread": False},
                      end_states={"can": "placed", "bread": "toppled"})
    b = EpisodeResult(seed=2, object="can+bread", target_bin=-1, objects_placed={"can": True, "bread": True},
                      end_states={"can": "placed", "bread": "placed"})
    c = EpisodeResult(seed=3, object="can+bread", target_bin=-1, objects_placed={"can": False, "bread": True},
                      end_states={"can": "upright", "bread": "placed"})
    d = EpisodeResult(seed=4, object="can+bread", target_bin=-1, objects_placed={"can": False, "bread": True},
                      end_states={"can": "toppled", "bread": "placed"})
    s = summarize("fixed", 1, [a, b, c, d], 1.0)
    assert s["end_states"] == {"placed": 5 / 8, "upright": 1 / 8, "toppled": 2 / 8, "floor": 0.0, "moving": 0.0}
    assert sum(s["end_states"].values()) == pytest.approx(1.0)


def test_a_compound_option_s_parts_report_their_flags():
    """A pick_place run whose reach met Eq. 20 (finished by its scripted part) and whose place timed out sets
    reach_eq20, reach_scripted and grasp, not place_eq21, and its parts show in the option sequence: built from the trace the option keeps, through the real runner."""
    from hrl.episode import EpisodeResult, _tally
    from options.base import Option, Reason
    from options.runner import run_option

    class Traced(Option):
        name, budget = "pick_place", 5

        def can_start(self, obs, info):
            return True

        def start(self, env):
            self.trace = []

        def act(self, obs):
            return np.zeros(8, dtype=np.float32)

        def termination(self, obs, info):
            self.trace = [("home", "success", 1), ("reach", "success", 2), ("grasp", "success", 1),
                          ("place", "timeout", 1)]
            self.trace_scripted = [False, True, False, False]  # the reach finished by its scripted part
            return Reason.FAILED

    class OneStep:
        last_obs, last_info = np.zeros(52, dtype=np.float32), {}

        @property
        def unwrapped(self):
            return self

        def step(self, a):
            return np.zeros(52, dtype=np.float32), 0.0, False, False, {}

    r = run_option(OneStep(), Traced(), OneStep.last_obs, {})
    assert [p.option for p in r.parts] == ["home", "reach", "grasp", "place"] and r.parts[3].reason is Reason.TIMEOUT
    res = EpisodeResult(seed=0, object="can", target_bin=3, options=[r])
    _tally(res, r)
    assert res.flags["reach_eq20"] and res.flags["grasp"] and not res.flags["place_eq21"]
    assert res.flags["reach_scripted"] and [p.scripted_finish for p in r.parts] == [False, True, False, False]
    assert res.option_sequence() == ["pick_place:failed:1 [home:success:1 reach:success:2 grasp:success:1 place:timeout:1]"]


def test_the_compound_options_parts_are_in_the_mcap_timeline(sort_env, tmp_path):
    """pick_place's parts, as the runner reports them live, are /hrl/option part events; read back with the MCAP
    reader they give the same spans as the option's own trace (the outcome's part_timeline), inside their option's
    span, and every step message names the part that acted."""
    import json

    from mcap.reader import make_reader

    from hrl.defaults import task_options
    from hrl.episode import run_episode
    from hrl.managers.fixed import FixedOrderManager
    from hrl.mcaplog import EpisodeLogger, episode_outcome, read_report

    env = sort_env
    options = task_options(env.task, None, None, None, learned=True)  # scripted parts
    path = tmp_path / "ep.mcap"
    with EpisodeLogger(path, env, {"seed": 5}) as log:
        res = run_episode(env, FixedOrderManager(("cereal", "milk"), ("pick_place",), passes=1), options, seed=5,
                          on_step=log.on_step, on_option=log.on_option, on_part=log.on_part)
        log.close(episode_outcome(res))
    rep = read_report(path)
    parts = res.part_timeline()
    assert [p[0] for p in parts][:4] == ["pick_place@cereal/reach", "pick_place@cereal/grasp",
                                          "pick_place@cereal/place", "pick_place@cereal/release"]
    assert rep.part_timeline() == parts == [tuple(p) for p in rep.episode()["outcome.part_timeline"]]
    assert rep.timeline() == res.timeline()
    for name, first, last, _ in rep.timeline():
        inside = [p for p in parts if p[0].startswith(name + "/")]
        assert inside and inside[0][1] == first and inside[-1][2] == last
        assert all(a[2] + 1 == b[1] for a, b in zip(inside, inside[1:]))  # back to back
    with open(path, "rb") as f:
        steps = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/hrl/step"]
    for name, first, last, _ in parts:
        assert {s["part"] for s in steps if first <= s["step"] <= last} == {name.rsplit("/", 1)[1]}



@contextlib.contextmanager
def _task_changed(env, **changes):
    """`env.task` with `changes` (dataclass fields) while the block runs, then the task it had."""
    task = env.task
    env.task = dataclasses.replace(task, **changes)
    try:
        yield
    finally:
        env.task = task


def _tilt(env, name: str) -> float:
    """Object `name`'s tilt from upright (degrees), from MuJoCo's body orientation."""
    rs = env.robosuite
    zz = env.data.xmat[rs.obj_body_id[rs.objects[env.object_index(name)].name]].reshape(3, 3)[2, 2]
    return float(np.degrees(np.arccos(np.clip(zz, -1.0, 1.0))))


def _carry_cereal(env, carry: bool) -> tuple[bool, float]:
    """Validation seed 1002: the milk stands between the cereal and the right bin. The scripted reach and grasp take
    the cereal, then the shipped place runs with or without the carry over the others. Returns (Eq. 21 met, the
    milk's tilt at the end in degrees, from MuJoCo's body orientation). (A contact test would miss the blow: the
    contact list is read once per control step, after 25 physics steps.)"""
    from envs.start_states import scripted_reach_grasp
    from hrl.defaults import SHIPPED
    from hrl.train.checkpoint import load_policy
    from options.builtin import PlaceOption
    from options.runner import run_option

    env.reset(seed=1002)
    env.select("cereal")
    assert scripted_reach_grasp(env)
    place = PlaceOption(policy=load_policy(SHIPPED["place"], "place"))
    with _task_changed(env, **({} if carry else {"carry_clearance": None})):
        env.select("cereal")
        r = run_option(env, place, env.last_obs, env.last_info)
    return bool(r.info["place_eq21"]), _tilt(env, "milk")


def test_place_carries_the_held_box_over_the_others(sort_env):
    """sort's place carries the cereal over the milk (`Task.carry_clearance`): Eq. 21 met and the milk still upright;
    the trained place alone, carrying as it learnt in the one-object scene, knocks the milk over."""
    from envs.tasks.pick_place import SORT_CARRY_CLEARANCE

    assert sort_env.task.carry_clearance == SORT_CARRY_CLEARANCE
    eq21, tilt = _carry_cereal(sort_env, carry=True)
    assert eq21 and tilt < 5.0
    _, tilt = _carry_cereal(sort_env, carry=False)
    assert tilt > 45.0


def _reach_cereal(env, wide_turn) -> tuple[bool, float, bool]:
    """Validation seed 1069: the cereal's grasp yaw is a quarter turn (87 degrees) from the hand's at home. The shipped
    reach runs from home towards it, with `wide_turn` as the task's. Returns (Eq. 20 met, the cereal's tilt at the end
    in degrees from MuJoCo's body orientation, whether the scripted reach ran)."""
    from hrl.defaults import SHIPPED
    from hrl.train.checkpoint import load_policy
    from options.builtin import ReachOption
    from options.policies import WideTurn
    from options.runner import run_option

    env.reset(seed=1069)
    reach = ReachOption(policy=load_policy(SHIPPED["reach"], "reach"))
    with _task_changed(env, wide_turn=wide_turn, descent_guard=None):  # the wide turn alone
        env.select("cereal")
        r = run_option(env, reach, env.last_obs, env.last_info)
    ran = reach.runs()
    return bool(r.info["reach_eq20"]), _tilt(env, "cereal"), isinstance(ran, WideTurn) and ran.active is ran.scripted


def test_reach_runs_scripted_where_the_cereal_needs_a_quarter_turn(sort_env):
    """sort's reach (`Task.wide_turn`): towards a cereal box a quarter turn from the hand, the scripted reach meets
    Eq. 20 with the box upright; the trained reach alone comes down on it with the fingers across and pushes it over."""
    from envs.tasks.pick_place import SORT_WIDE_TURN

    assert sort_env.task.wide_turn == SORT_WIDE_TURN
    eq20, tilt, scripted = _reach_cereal(sort_env, SORT_WIDE_TURN)
    assert scripted and eq20 and tilt < 5.0
    _, tilt, scripted = _reach_cereal(sort_env, None)
    assert not scripted and tilt > 45.0


def test_wide_turn_leaves_the_wall_set_grasp_yaws_to_the_policy(sort_env):
    """The milk, bread and can take a wall-set grasp yaw (on seed 1004 the milk's is a quarter turn from home), which
    the policy reaches in training: `WideTurn.wide` is false for them even at a quarter turn, true for the cereal."""
    from envs.tasks.pick_place import SORT_WIDE_TURN
    from options.policies import WideTurn, turn_to_grasp

    wide = WideTurn(policy=lambda obs: obs, min_turn=SORT_WIDE_TURN)
    sort_env.reset(seed=1004)
    sort_env.select("milk")
    assert abs(abs(np.degrees(turn_to_grasp(sort_env))) - 90.0) < 2.0 and not wide.wide(sort_env)
    sort_env.select("cereal")
    assert abs(np.degrees(turn_to_grasp(sort_env))) > 60.0 and wide.wide(sort_env)


def _reach_milk_1081(env, guard: bool) -> tuple[bool, float, bool]:
    """Validation seed 1081, the first reach from home, towards the milk among the other three: the shipped reach with
    or without the task's descent guard. Returns (Eq. 20 met, the milk's tilt at the end in degrees from MuJoCo's body
    orientation, whether the scripted reach took over)."""
    from hrl.defaults import SHIPPED
    from hrl.train.checkpoint import load_policy
    from options.builtin import ReachOption
    from options.runner import run_option

    env.reset(seed=1081)
    reach = ReachOption(policy=load_policy(SHIPPED["reach"], "reach"))
    with _task_changed(env, **({} if guard else {"descent_guard": None})):
        env.select("milk")
        r = run_option(env, reach, env.last_obs, env.last_info)
    return bool(r.info["reach_eq20"]), _tilt(env, "milk"), bool(getattr(reach.runs(), "handed", False))


def test_descent_guard_finishes_a_reach_that_comes_down_off_the_milk(sort_env):
    """sort's reach (`Task.descent_guard`): on validation seed 1081 the trained reach comes down beside the milk carton
    and pushes it over (more than 45 degrees); guarded, the scripted reach takes over and meets Eq. 20 with the carton
    upright."""
    from envs.tasks.pick_place import SORT_DESCENT_GUARD

    assert sort_env.task.descent_guard == SORT_DESCENT_GUARD
    eq20, tilt, handed = _reach_milk_1081(sort_env, guard=True)
    assert handed and eq20 and tilt < 5.0
    eq20, tilt, handed = _reach_milk_1081(sort_env, guard=False)
    assert not handed and not eq20 and tilt > 45.0


def test_descent_guard_hands_over_only_near_p_pick_and_off_it():
    """`DescentGuard.off_course` on hand poses set by hand: P_pick at the origin, grasp yaw 0, limits 6 cm, 1.5 cm and
    20 degrees."""
    import math
    from types import SimpleNamespace

    from envs.tasks import DescentLimits
    from options.policies import DescentGuard

    def env(x: float, y: float, z: float, yaw_deg: float) -> SimpleNamespace:
        c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
        xmat = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # the closing axis (local x) at yaw_deg
        return SimpleNamespace(data=SimpleNamespace(site_xpos=np.array([[x, y, z]]), site_xmat=xmat.reshape(1, 9)),
                               refs=SimpleNamespace(site_id=0), p_pick=lambda: np.zeros(3),
                               directed_grasp_yaw=lambda: 0.0)

    guard = DescentGuard(policy=lambda obs: obs, limits=DescentLimits(0.06, 0.015, math.radians(20.0)))
    assert guard.off_course(env(0.012, 0.012, 0.05, 0.0))  # 1.7 cm off, 5 cm above
    assert not guard.off_course(env(0.010, 0.010, 0.05, 0.0))  # 1.41 cm off
    assert not guard.off_course(env(0.05, 0.0, 0.07, 0.0))  # far off, but 7 cm above
    assert guard.off_course(env(0.0, 0.0, 0.03, 25.0))  # centred, 25 degrees off the grasp yaw
    assert not guard.off_course(env(0.0, 0.0, 0.03, -15.0))
