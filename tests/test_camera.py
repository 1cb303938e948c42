"""Camera images in the MCAP (H.264 CompressedVideo) and as MP4, from a real simulated episode, decoded by
PyAV and protobuf independently of the writer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hrl.cli import main as hrl_main

av = pytest.importorskip("av")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("cam")
    argv = ["run", "--episodes", "1", "--scripted", "--object", "can", "--seed", "2", "--log-mcap", str(out / "mcap"),
            "--camera", "agentview", "--video", str(out / "video"), "--camera-size", "160x120", "--fps", "5"]
    assert hrl_main(argv) == 0
    return out


def _decoder(schema):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:  # google/protobuf/timestamp.proto comes first in Foxglove's sets
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name)).FromString


def _camera_messages(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        msgs = [(s, c, m) for s, c, m in reader.iter_messages(topics=["/camera/agentview"])]
    with open(path, "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    return msgs, meta


def test_mcap_camera_decodes_to_frames_of_the_requested_size(recorded):
    path = next((recorded / "mcap" / "fixed").glob("*.mcap"))
    msgs, meta = _camera_messages(path)
    steps = int(meta["episode"]["logged_steps"])
    every = 20 // 5  # 20 Hz control, 5 frames per second
    assert len(msgs) == steps // every + 1  # step 0 and every 4th step after
    schema, channel, _ = msgs[0]
    assert schema.name == "foxglove.CompressedVideo" and channel.message_encoding == "protobuf"
    decode = _decoder(schema)
    codec = av.CodecContext.create("h264", "r")
    frames, times = [], []
    for _, _, m in msgs:
        v = decode(m.data)
        assert v.format == "h264" and v.frame_id == "agentview"
        got = codec.decode(av.Packet(v.data))  # one message decodes to exactly one frame, no lookahead
        assert len(got) == 1
        frames.append(got[0].to_ndarray(format="rgb24"))
        times.append(m.log_time)
    assert all(f.shape == (120, 160, 3) for f in frames)
    assert min(float(f.std()) for f in frames) > 10  # not blank: a rendered scene
    assert float(np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean()) > 1  # the arm moved
    assert times == sorted(times) and np.all(np.diff(times) == every * 50_000_000)
    # a keyframe (IDR with its SPS, NAL type 7 after the start code) every second of sim time, so Foxglove can seek
    sps = [i for i, (_, _, m) in enumerate(msgs) if b"\x00\x00\x00\x01\x67" in decode(m.data).data[:64]]
    assert sps[0] == 0 and all(b - a <= 5 for a, b in zip(sps, sps[1:] + [len(msgs)]))


def test_mp4_has_one_frame_per_camera_step_and_the_outcome_in_its_name(recorded):
    videos = list((recorded / "video" / "fixed").glob("*.mp4"))
    mcap = next((recorded / "mcap" / "fixed").glob("*.mcap"))
    _, meta = _camera_messages(mcap)
    placed = json.loads(meta["episode"]["outcome.object_placed"])
    assert len(videos) == 1
    if placed:
        assert videos[0].name == "episode_0000_placed.mp4"
    else:
        assert videos[0].name.startswith("episode_0000_failed_")
    with av.open(str(videos[0])) as box:
        frames = [f.to_ndarray(format="rgb24") for f in box.decode(video=0)]
    steps = int(meta["episode"]["logged_steps"])
    assert len(frames) == steps // 4 + 1
    assert frames[0].shape == (120, 160, 3)
    assert not list((recorded / "video" / "fixed").glob("*.part"))


def test_camera_errors_are_one_line(capsys, tmp_path):
    assert hrl_main(["run", "--episodes", "1", "--scripted", "--camera", "frontview"]) == 2
    assert "use it with --log-mcap DIR, --video DIR or --dataset DIR" in capsys.readouterr().err
    assert hrl_main(["run", "--episodes", "1", "--scripted", "--video", str(tmp_path), "--camera", "nosuch"]) == 2
    assert "unknown camera 'nosuch'; the scene has frontview, birdview, agentview" in capsys.readouterr().err
    assert hrl_main(["run", "--episodes", "1", "--scripted", "--video", str(tmp_path), "--camera-size", "161x120"]) == 2
    assert "must be even" in capsys.readouterr().err
