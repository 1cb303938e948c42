"""MCAP episode logs: a real scripted episode read back by mcap's own reader (protobuf decoded with
google.protobuf, not the Foxglove SDK), quaternion order, truncated files and `hrl inspect`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

import envs
from hrl.commands import inspect
from hrl.episode import run_episode
from hrl.managers import FixedManager
from hrl.mcaplog import EpisodeLogger, episode_outcome, episode_path, file_digest, part_path, quat_wxyz_to_xyzw
from hrl.mcaplog.geometry import body_frames, decimate_mesh, moving_bodies
from hrl.mcaplog.reader import read_report
from hrl.mcaplog.writer import flatten_metadata
from hrl.stack import build_options

SEED = 3
SCHEMAS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/robot/joint_states": "foxglove.JointStates",
    "/ee/pose": "foxglove.PoseInFrame",
    "/object/pose": "foxglove.PoseInFrame",
    "/goal/pose": "foxglove.PoseInFrame",
    "/log": "foxglove.Log",
    "/hrl/step": "hrl.Step",
    "/hrl/option": "hrl.OptionEvent",
}


def _args(path) -> argparse.Namespace:
    return argparse.Namespace(file=str(path))


@pytest.fixture(scope="module")
def env():
    e = envs.make("pick_place", seed=0)
    yield e
    e.close()


@pytest.fixture(scope="module")
def logged(env, tmp_path_factory):
    """One scripted episode logged to ep_000003.mcap: (path, EpisodeResult, what the hooks saw)."""
    out = tmp_path_factory.mktemp("mcap")
    path = episode_path(out, SEED)
    options = build_options()
    seen = {}
    with EpisodeLogger(path, env, {"seed": SEED, "manager": "fixed", "checkpoints": {"reach": "sha256:ab12"}}) as log:

        def on_step(step, action, obs, reward, info):
            log.on_step(step, action, obs, reward, info)
            if step == 1:
                seen["part_during"] = part_path(path).exists()
                seen["final_during"] = path.exists()

        res = run_episode(env, FixedManager(), options, seed=SEED, on_step=on_step, on_option=log.on_option)
        log.close(episode_outcome(res))
    d = env.unwrapped.data
    seen["last_xquat"] = d.xquat.copy()
    seen["last_xpos"] = d.xpos.copy()
    return path, res, seen


def _read_all(path: Path):
    """Every (schema, channel, message) through mcap's reader, CRCs checked."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        msgs = list(reader.iter_messages())
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return msgs, meta, summary


def _protobuf_decoder(schema):
    """A decoder for a Foxglove protobuf schema built from the FileDescriptorSet in the file."""
    pytest.importorskip("google.protobuf")  # installed with tensorboard
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    while pending:  # add each file after its dependencies
        added = [fd for fd in pending if all(_has_file(pool, dep) for dep in fd.dependency)]
        assert added, "unresolvable schema dependencies"
        for fd in added:
            pool.Add(fd)
            pending.remove(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name)).FromString


def _has_file(pool, name: str) -> bool:
    try:
        pool.FindFileByName(name)
        return True
    except KeyError:
        return False


# ---------------------------------------------------------------------------- pure functions
def test_quaternion_order_on_a_known_rotation():
    h = math.sqrt(0.5)
    q_mj = np.array([h, 0.0, 0.0, h])  # MuJoCo w, x, y, z: 90 degrees about z
    assert np.allclose(quat_wxyz_to_xyzw(q_mj), [0.0, 0.0, h, h])
    assert np.allclose(quat_wxyz_to_xyzw(np.stack([q_mj, [1, 0, 0, 0]])), [[0, 0, h, h], [0, 0, 0, 1]])
    # round trip: rotate x with the converted (x, y, z, w) quaternion by hand -> y, as MuJoCo does
    x, y, z, w = quat_wxyz_to_xyzw(q_mj)
    u, v = np.array([x, y, z]), np.array([1.0, 0.0, 0.0])
    rotated = v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))
    import mujoco

    ref = np.empty(3)
    mujoco.mju_rotVecQuat(ref, v, q_mj)
    assert np.allclose(rotated, [0.0, 1.0, 0.0]) and np.allclose(rotated, ref)


def test_decimation_keeps_a_cube_and_collapses_a_speck():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    v2, f2 = decimate_mesh(v, f, 0.5)
    assert len(f2) == 12 and len(v2) == 8
    v3, f3 = decimate_mesh(v * 1e-3, f, 0.01)  # a 1 mm cube in a 1 cm cell: nothing left
    assert len(f3) == 0 and len(v3) == 0


def test_flatten_metadata_dots_nested_keys_and_writes_json():
    flat = flatten_metadata({"seed": 3, "ok": True, "none": None, "name": "can", "ck": {"reach": "sha"}, "tl": [["reach", 1, 2]]})
    assert flat == {"seed": "3", "ok": "true", "none": "null", "name": "can", "ck.reach": "sha", "tl": '[["reach", 1, 2]]'}


def test_episode_path_names_the_file():
    assert episode_path("/x", 42) == Path("/x/ep_000042.mcap")
    assert part_path("/x/ep_000042.mcap") == Path("/x/ep_000042.mcap.part")


def test_file_digest_is_sha256_of_the_bytes(tmp_path):
    ck = tmp_path / "reach.pt"
    ck.write_bytes(b"abc")
    assert file_digest(ck) == "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert file_digest(None) == "scripted"


def test_layout_asset_is_a_foxglove_layout_over_our_topics():
    path = Path(__file__).resolve().parents[1] / "hrl" / "assets" / "foxglove_layout.json"
    layout = json.loads(path.read_text())
    text = json.dumps(layout)
    assert '"panelType": "ThreeDee"' in text and '"followTf": "world"' in text
    assert '"panelType": "StateTransitions"' in text and "/hrl/step.option" in text
    assert "/hrl/step.reward_terms.r_x" in text and "/hrl/step.dist_to_goal" in text


# ---------------------------------------------------------------------------- a real episode
def test_file_appears_only_when_closed(logged):
    path, _, seen = logged
    assert seen["part_during"] and not seen["final_during"]
    assert path.exists() and not part_path(path).exists()


def test_independent_reader_reads_every_message_with_foxglove_schemas(logged):
    path, res, _ = logged
    msgs, _, summary = _read_all(path)
    counts = {}
    for schema, channel, _ in msgs:
        assert schema.name == SCHEMAS[channel.topic], channel.topic
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert set(counts) == set(SCHEMAS)
    assert summary.statistics.message_count == len(msgs)
    assert counts["/hrl/step"] == res.steps
    for topic in ("/tf", "/robot/joint_states", "/ee/pose", "/object/pose", "/goal/pose"):
        assert counts[topic] == res.steps + 1  # step 0 (after reset) and every step
    assert 1 <= counts["/scene"] <= res.steps // 40 + 2
    assert counts["/hrl/option"] == 2 * len(res.options)
    times = [m.log_time for _, _, m in msgs]
    assert (max(times) - min(times)) == res.steps * 50_000_000  # sim time, 50 ms a step
    # ~1 MB per 300-step episode at most
    assert path.stat().st_size <= 1_000_000 * max(1.0, res.steps / 300)


def test_steps_options_and_outcome_in_the_file_match_run_episode(logged):
    path, res, _ = logged
    msgs, meta, _ = _read_all(path)
    steps = [json.loads(m.data) for _, c, m in msgs if c.topic == "/hrl/step"]
    assert [s["step"] for s in steps] == list(range(1, res.steps + 1))
    assert math.isclose(steps[-1]["return"], res.ret, rel_tol=1e-9, abs_tol=1e-9)
    assert len(steps[0]["action"]) == 8 and set(steps[0]["reward_terms"]) == {"r_x", "r_y", "r_z", "r_energy"}
    # independent timeline from /hrl/option: (option, first, last, reason) like EpisodeResult.timeline
    events = [json.loads(m.data) for _, c, m in msgs if c.topic == "/hrl/option"]
    timeline = []
    for start, end in zip(events[::2], events[1::2]):
        assert start["event"] == "start" and end["event"] == "end" and start["option_id"] == end["option_id"]
        first = start["step"] + 1 if end["steps"] else start["step"]
        timeline.append((end["option"], first, end["step"], end["reason"]))
    assert timeline == res.timeline()
    for s in steps:  # every step is labelled with the option running then
        name, first, last, _ = timeline[s["option_id"]]
        assert first <= s["step"] <= last and s["option"] == name
    ep = meta["episode"]
    assert ep["seed"] == str(SEED) and ep["manager"] == "fixed" and ep["checkpoints.reach"] == "sha256:ab12"
    assert ep["object"] == res.object and ep["target_bin"] == str(res.target_bin)
    assert json.loads(ep["outcome.steps"]) == res.steps
    assert json.loads(ep["outcome.object_placed"]) == res.object_placed
    assert json.loads(ep["outcome.timeline"]) == [list(t) for t in res.timeline()]
    for pkg in ("hrl", "robosuite", "mujoco", "torch"):
        assert ep[f"versions.{pkg}"]
    assert read_report(path).timeline() == res.timeline()


def test_transforms_are_unit_quaternions_in_foxglove_order(logged, env):
    path, res, seen = logged
    msgs, _, _ = _read_all(path)
    tf_msgs = [(s, m) for s, c, m in msgs if c.topic == "/tf"]
    decode = _protobuf_decoder(tf_msgs[0][0])
    frames = body_frames(env.unwrapped.model)
    first = decode(tf_msgs[0][1].data)
    assert {t.child_frame_id for t in first.transforms} == set(frames[1:])  # step 0: every body
    assert all(t.parent_frame_id == "world" for t in first.transforms)
    for _, m in tf_msgs:
        for t in decode(m.data).transforms:
            r = t.rotation
            assert abs(math.sqrt(r.x**2 + r.y**2 + r.z**2 + r.w**2) - 1.0) < 1e-5
    # the last /tf (every moving body) is the state the episode ended in, MuJoCo w,x,y,z -> x,y,z,w
    last = {t.child_frame_id: t for t in decode(tf_msgs[-1][1].data).transforms}
    for b in moving_bodies(env.unwrapped.model):
        t = last[frames[b]]
        w, x, y, z = seen["last_xquat"][b]
        assert np.allclose([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w], [x, y, z, w], atol=1e-5)
        assert np.allclose([t.translation.x, t.translation.y, t.translation.z], seen["last_xpos"][b], atol=1e-5)


def test_scene_is_frame_locked_primitives_on_body_frames(logged, env):
    path, _, _ = logged
    msgs, _, _ = _read_all(path)
    schema, first = next((s, m) for s, c, m in msgs if c.topic == "/scene")
    scene = _protobuf_decoder(schema)(first.data)
    m = env.unwrapped.model
    frames = set(body_frames(m))
    visual = [g for g in range(m.ngeom) if m.geom_group[g] == 1]
    assert all(e.frame_locked and e.frame_id in frames and e.id == e.frame_id for e in scene.entities)
    n_cubes = sum(len(e.cubes) for e in scene.entities)
    n_tris = sum(len(e.triangles) for e in scene.entities)
    assert n_cubes == sum(m.geom_type[g] in (0, 6) for g in visual)  # boxes and planes
    assert 0 < n_tris <= sum(m.geom_type[g] == 7 for g in visual)
    # a bin wall: cube size is twice MuJoCo's half-sizes, pose the geom's offset in its body
    g = next(g for g in visual if m.geom_type[g] == 6 and m.body(m.geom_bodyid[g]).name == "bin1")
    bin1 = next(e for e in scene.entities if e.frame_id == "bin1")
    sizes = [(c.size.x, c.size.y, c.size.z) for c in bin1.cubes]
    assert any(np.allclose(s, 2 * m.geom_size[g]) for s in sizes)
    for e in scene.entities:
        for tl in e.triangles:
            assert len(tl.indices) % 3 == 0 and max(tl.indices) < len(tl.points)


# ---------------------------------------------------------------------------- truncation and inspect
def test_inspect_prints_the_timeline_of_a_good_file(logged, capsys):
    path, res, _ = logged
    assert inspect.main(_args(path)) == 0
    out = capsys.readouterr().out
    assert "complete MCAP" in out and "foxglove.FrameTransforms" in out and f"seed: {SEED}" in out
    for name, first, last, reason in res.timeline():
        assert f"  {name:<8} steps {first:>4}-{last:<4} {reason}" in out


@pytest.mark.parametrize("frac", [0.6, 0.1, 0.97])
def test_a_file_cut_short_is_reported_as_truncated(logged, tmp_path, capsys, frac):
    path, res, _ = logged
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * frac)])
    rep = read_report(cut)
    assert rep.truncated and rep.stopped
    assert rep.steps <= res.steps
    for got, want in zip(rep.timeline(), res.timeline()):  # what survives agrees with the episode
        if got[3] != "cut off":
            assert got == want
    assert inspect.main(_args(cut)) == 1
    out = capsys.readouterr().out
    assert "TRUNCATED" in out and "Traceback" not in out
    if frac == 0.6:
        assert rep.messages > 0 and rep.options  # completed chunks come back


def test_inspect_refuses_a_missing_file_and_a_non_mcap_in_one_line(tmp_path, capsys):
    assert inspect.main(_args(tmp_path / "nope.mcap")) == 2
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap at all")
    assert inspect.main(_args(junk)) == 2
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    assert inspect.main(_args(empty)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("hrl inspect: error:") for line in err)


def test_an_exception_leaves_a_finished_part_file(env, tmp_path):
    path = episode_path(tmp_path, 7)
    options = build_options()

    def boom(step, action, obs, reward, info):
        log.on_step(step, action, obs, reward, info)
        if step == 30:
            raise RuntimeError("simulated crash")

    with pytest.raises(RuntimeError):
        with EpisodeLogger(path, env, {"seed": 7}) as log:
            run_episode(env, FixedManager(), options, seed=7, on_step=boom, on_option=log.on_option)
    assert not path.exists() and part_path(path).exists()
    rep = read_report(part_path(path))
    assert rep.complete and rep.steps == 30
    assert "simulated crash" in rep.episode()["outcome.aborted"]


def test_the_same_seed_gives_the_same_bytes(logged, env, tmp_path):
    path, _, _ = logged
    again = episode_path(tmp_path, SEED)
    _log_episode(env, again)
    assert again.read_bytes() == path.read_bytes()  # sim-time stamps, no wall clock in the file


def _log_episode(env, path, **kw):
    options = build_options()
    with EpisodeLogger(path, env, {"seed": SEED, "manager": "fixed", "checkpoints": {"reach": "sha256:ab12"}}, **kw) as log:
        res = run_episode(env, FixedManager(), options, seed=SEED, on_step=log.on_step, on_option=log.on_option)
        log.close(episode_outcome(res))
    return res


def test_numpy_encoded_messages_decode_like_the_sdks_typed_ones(logged, env, tmp_path):
    """/tf, joint states and poses are encoded by hrl (not the SDK's typed objects): every message
    must decode, field for field, to what the SDK's typed channels write for the same episode."""
    path, _, _ = logged
    typed = tmp_path / "typed.mcap"
    _log_episode(env, typed, typed=True)
    ours, _, _ = _read_all(path)
    theirs, _, _ = _read_all(typed)
    assert [c.topic for _, c, _ in ours] == [c.topic for _, c, _ in theirs]
    decoders = {}
    for (s1, c1, m1), (s2, c2, m2) in zip(ours, theirs):
        assert s1.name == s2.name and s1.data == s2.data and m1.log_time == m2.log_time
        if s1.encoding == "protobuf" and c1.topic != "/scene":
            if s1.name not in decoders:
                decoders[s1.name] = _protobuf_decoder(s1)
            assert decoders[s1.name](m1.data) == decoders[s1.name](m2.data), (c1.topic, m1.log_time)
        else:
            assert m1.data == m2.data, c1.topic


def test_the_batch_size_does_not_change_the_file(logged, env, tmp_path):
    path, _, _ = logged
    small = tmp_path / "small.mcap"
    _log_episode(env, small, batch=7)  # writes mid-option, every 7 steps
    assert small.read_bytes() == path.read_bytes()
