"""Safe to load, safe to repeat: crafted and damaged checkpoints are refused with one line, without running
anything; run folders are locked and never overwritten; config files are checked key by key."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from hrl.cli import main as hrl_main
from hrl.defaults import SHIPPED
from hrl.errors import CheckpointError, RunFolderError
from hrl.runlock import RunLock
from hrl.train import checkpoint as ckpt

ROOT = Path(__file__).resolve().parents[1]
TINY = {"sac": {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1},
        "train": {"checkpoint_every": 100, "log_every": 50}}


class _Evil:
    """Unpickling this calls os.system: the attack a shared checkpoint could carry."""

    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self):
        return os.system, (f"touch {self.target}",)


@pytest.fixture()
def evil(tmp_path):
    target = tmp_path / "pwned"
    path = tmp_path / "evil.pt"
    good = torch.load(SHIPPED["reach"], weights_only=True)
    good["agent"]["actor"] = _Evil(target)  # a real checkpoint with one poisoned entry
    torch.save(good, path)
    return path, target


def _one_line_error(capsys, code: int, command: str) -> str:
    """Asserts exit 2 and exactly one `hrl COMMAND: error:` line on stderr, no traceback; returns it."""
    err = capsys.readouterr().err.strip().splitlines()
    lines = [ln for ln in err if "error:" in ln or "Traceback" in ln]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith(f"hrl {command}: error: "), err
    assert not any("Traceback" in ln for ln in err), err
    return lines[0]


def test_the_crafted_file_would_run_code_when_unpickled_plainly(evil):
    path, target = evil
    torch.load(path, weights_only=False)  # the unsafe way: proves the fixture is a real attack
    assert target.exists()


@pytest.mark.parametrize("argv", [
    ["eval-option", "reach", "--checkpoint", "{evil}", "--episodes", "1"],
    ["eval-option", "place", "--checkpoint", "scripted", "--reach-checkpoint", "{evil}", "--episodes", "1"],
    ["run", "--manager", "fixed", "--reach-checkpoint", "{evil}", "--episodes", "1"],
    ["run", "--manager", "fixed", "--place-checkpoint", "{evil}", "--episodes", "1"],
    ["run", "--manager", "fixed", "--reach-recovery-checkpoint", "{evil}", "--episodes", "1"],
    ["run", "--manager", "learned", "--manager-checkpoint", "{evil}", "--episodes", "1"],
    ["train-option", "reach", "--recipe", "paper", "--init-from", "{evil}", "--steps", "60", "--run-dir", "{tmp}/r1"],
    ["train-option", "place", "--recipe", "paper", "--reach-checkpoint", "{evil}", "--steps", "60", "--run-dir", "{tmp}/r2"],
    ["train-manager", "--reach-checkpoint", "{evil}", "--iterations", "1", "--run-dir", "{tmp}/m"],
])
def test_crafted_checkpoint_is_refused_on_every_cli_path(argv, evil, tmp_path, capsys):
    path, target = evil
    args = [a.format(evil=path, tmp=tmp_path) for a in argv]
    if "--config" not in args and args[0] == "train-option":
        cfg = tmp_path / "tiny.json"
        cfg.write_text(json.dumps(TINY))
        args += ["--config", str(cfg)]
    line = _one_line_error(capsys, hrl_main(args), args[0])
    assert "refused to load" in line and str(path) in line
    assert not target.exists()


def test_crafted_training_checkpoint_is_refused_on_resume(evil, tmp_path, capsys):
    path, target = evil
    run = tmp_path / "run"
    run.mkdir()
    os.replace(path, run / "ckpt_000000100.pt")
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY))
    code = hrl_main(["train-option", "reach", "--recipe", "paper", "--resume", "--steps", "200", "--run-dir", str(run), "--config", str(cfg)])
    assert "refused to load" in _one_line_error(capsys, code, "train-option")
    assert not target.exists()


def _damaged(tmp_path: Path) -> dict[str, Path]:
    """Damaged copies of the shipped reach policy, by what is wrong with each."""
    src = SHIPPED["reach"].read_bytes()
    rng = np.random.default_rng(0)
    out: dict[str, Path] = {}

    def put(name: str, data: bytes | dict) -> None:
        p = tmp_path / f"{name}.pt"
        if isinstance(data, bytes):
            p.write_bytes(data)
        else:
            torch.save(data, p)
        out[name] = p

    for cut in sorted(rng.integers(1, len(src) - 1, size=8)):
        put(f"truncated_{cut}", src[:cut])
    put("random_bytes", rng.integers(0, 256, size=4096, dtype=np.uint8).tobytes())
    put("empty", b"")
    put("text", b'{"agent": 1}')

    def edited(fn) -> dict:
        s = torch.load(SHIPPED["reach"], weights_only=True)
        fn(s)
        return s

    put("a_list", [1, 2, 3])
    put("no_agent", edited(lambda s: s.pop("agent")))
    put("agent_not_dict", edited(lambda s: s.__setitem__("agent", "x")))
    put("no_actor", edited(lambda s: s["agent"].pop("actor")))
    put("actor_not_tensors", edited(lambda s: s["agent"].__setitem__("actor", {"w": [1.0, 2.0]})))
    put("dims_garbage", edited(lambda s: s["agent"].__setitem__("dims", "52x8")))
    put("wrong_dims", edited(lambda s: s["agent"].__setitem__("dims", (40, 8))))
    put("config_not_dict", edited(lambda s: s["agent"].__setitem__("config", 3)))
    put("config_bad_type", edited(lambda s: s["agent"]["config"].__setitem__("hidden", "big")))
    put("config_unknown_key", edited(lambda s: s["agent"]["config"].__setitem__("warp", 9)))

    def bad_shape(s):
        k = next(iter(s["agent"]["actor"]))
        s["agent"]["actor"][k] = torch.zeros(3, 3)

    put("weight_shape", edited(bad_shape))
    put("weight_missing", edited(lambda s: s["agent"]["actor"].pop(next(iter(s["agent"]["actor"])))))
    put("rms_shape", edited(lambda s: s["agent"]["obs_rms"].__setitem__("mean", torch.zeros(7))))
    put("other_layout", edited(lambda s: s["obs_layout"].__setitem__("s_ee", [0, 8])))
    out["other_option"] = SHIPPED["place"]  # a place checkpoint given for reach
    return out


def test_damaged_checkpoints_each_get_one_line(tmp_path, capsys):
    cases = _damaged(tmp_path)
    assert len(cases) >= 25
    for name, path in cases.items():
        code = hrl_main(["eval-option", "reach", "--checkpoint", str(path), "--episodes", "1"])
        line = _one_line_error(capsys, code, "eval-option")
        assert str(path) in line, (name, line)
        with pytest.raises(CheckpointError):
            ckpt.load_policy(path, "reach")
    assert "'place' option, not 'reach'" in str(_raises(lambda: ckpt.load_policy(SHIPPED["place"], "reach")))


def _raises(fn) -> BaseException:
    with pytest.raises(CheckpointError) as info:
        fn()
    return info.value


def test_damaged_manager_checkpoints_each_get_one_line(tmp_path, capsys):
    src = SHIPPED["manager"]
    good = torch.load(src, weights_only=True)

    def variant(name: str, fn) -> Path:
        s = torch.load(src, weights_only=True)
        fn(s)
        p = tmp_path / f"{name}.pt"
        torch.save(s, p)
        return p

    cases = [
        variant("no_meta", lambda s: s.pop("infos")),
        variant("meta_short", lambda s: s["infos"]["manager"].pop("obs_dim")),
        variant("no_weights", lambda s: s.pop("actor_state_dict")),
        variant("weight_shape", lambda s: s["actor_state_dict"].__setitem__(
            next(iter(s["actor_state_dict"])), torch.zeros(2, 2))),
        variant("other_options", lambda s: s["infos"]["manager"].__setitem__(
            "option_names", ["a", "b", "c", "d"])),
        SHIPPED["reach"],  # an option checkpoint given as a manager
    ]
    p = tmp_path / "trunc.pt"
    p.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    cases.append(p)
    assert good["infos"]["manager"]["option_names"] == ["reach", "grasp", "place", "release"]
    lines = {}
    for path in cases:
        code = hrl_main(["run", "--manager", "learned", "--manager-checkpoint", str(path), "--episodes", "1"])
        lines[path.stem] = line = _one_line_error(capsys, code, "run")
        assert "manager" in line, line
    # another option set: both sets are named
    assert "['a', 'b', 'c', 'd']" in lines["other_options"]
    assert "['reach', 'grasp', 'place', 'release']" in lines["other_options"]


def test_shipped_policies_act_as_before():
    """The shipped files load safely and act as recorded when they were shipped (trial 0 of `hrl reproduce` with the
    per-object P_place; `python tests/record_shipped_actions.py` re-records them on purpose). To float32 rounding:
    torch's CPU kernels differ in the last bits between processors (1.3e-6 at most on an AMD EPYC against the
    recording machine), while other weights move actions by orders of magnitude more."""
    data = np.load(ROOT / "tests" / "data" / "shipped_actions.npz")
    for name, option in (("reach", "reach"), ("place", "place"), ("reach_recovery", "reach")):
        policy = ckpt.load_policy(SHIPPED[name], option)
        got = np.stack([policy(o) for o in data[f"{name}_obs"]])
        np.testing.assert_allclose(got, data[f"{name}_act"], rtol=0, atol=1e-5)


def _tree_digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_finished_run_is_never_overwritten(tmp_path, capsys):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY))
    run = tmp_path / "run"
    argv = ["train-option", "reach", "--recipe", "paper", "--steps", "100", "--run-dir", str(run), "--config", str(cfg)]
    assert hrl_main(argv) == 0
    before = _tree_digest(run)
    assert "policy.pt" in before and ".lock" not in before  # the lock is released at the end
    line = _one_line_error(capsys, hrl_main(argv), "train-option")
    assert "--resume" in line and "--run-dir" in line
    assert _tree_digest(run) == before


def test_a_finished_manager_run_is_never_overwritten(tmp_path):
    run = tmp_path / "m"
    run.mkdir()
    (run / "model_3.pt").write_bytes(SHIPPED["manager"].read_bytes())
    before = _tree_digest(run)
    from hrl.train.manager_ppo import TrainManagerConfig, train_manager

    with pytest.raises(RunFolderError, match="--resume.*--run-dir"):
        train_manager(TrainManagerConfig(iterations=1, num_envs=1, num_steps_per_env=4, run_dir=str(run)))
    assert _tree_digest(run) == before


def _hrl(*args: str) -> list[str]:
    return [sys.executable, "-m", "hrl.cli", *args]


def test_second_process_refused_and_resume_after_kill_9(tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY))
    run = tmp_path / "run"
    first = subprocess.Popen(_hrl("train-option", "reach", "--recipe", "paper", "--steps", "1000000", "--run-dir", str(run),
                                  "--config", str(cfg)), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while ckpt.newest(run) is None:  # running, with at least one checkpoint
            assert first.poll() is None and time.time() < deadline
            time.sleep(0.2)
        owner = json.loads((run / ".lock").read_text())
        assert owner["pid"] == first.pid
        second = subprocess.run(_hrl("train-option", "reach", "--recipe", "paper", "--steps", "300", "--run-dir", str(run), "--config",
                                     str(cfg), "--resume"), cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2
        assert f"in use by process {first.pid}" in second.stderr and "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    assert (run / ".lock").exists()  # kill -9 left the lock behind
    last = int(ckpt.load(ckpt.newest(run))["step"])
    target = last + 150
    third = subprocess.run(_hrl("train-option", "reach", "--recipe", "paper", "--steps", str(target), "--run-dir", str(run), "--config",
                                str(cfg), "--resume"), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert third.returncode == 0, third.stderr[-2000:]
    assert f"resumed from ckpt_{last:09d}.pt" in third.stderr
    assert int(ckpt.load(ckpt.newest(run))["step"]) == target
    assert not (run / ".lock").exists()


def test_lock_of_another_live_host_or_process_is_kept(tmp_path):
    lock = tmp_path / ".lock"
    lock.write_text(json.dumps({"pid": 1, "host": "some-other-host"}))
    with pytest.raises(RunFolderError, match="in use by process 1 on some-other-host"):
        RunLock(tmp_path).acquire()
    lock.write_text(json.dumps({"pid": os.getppid(), "host": os.uname().nodename}))  # our parent: alive
    with pytest.raises(RunFolderError, match="in use"):
        RunLock(tmp_path).acquire()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock.write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    with RunLock(tmp_path) as held:
        assert held.took_over["pid"] == dead.pid
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    assert not lock.exists()


@pytest.mark.parametrize("content, expected", [
    ("not json at all", "is not valid JSON: Expecting value at line 1 column 1"),
    ('{"train": {"steps": 10,}}', "is not valid JSON"),
    ("[1, 2]", "expected a JSON object"),
    ('{"trian": {}}', "unknown top-level keys ['trian']"),
    ('{"train": {"stepz": 10}}', "unknown TrainConfig key(s) ['stepz']"),
    ('{"train": {"checkpoint_every": "many"}}', "TrainConfig key 'checkpoint_every' must be an integer, got \"many\""),
    ('{"train": {"checkpoint_every": 1.5}}', "TrainConfig key 'checkpoint_every' must be an integer, got 1.5"),
    ('{"train": {"save_buffer": 1}}', "key 'save_buffer' must be true or false, got 1"),
    ('{"train": {"object": 3}}', "key 'object' must be a string or null, got 3"),
    ('{"sac": {"hidden": 256}}', "SACConfig key 'hidden' must be a list of an integer, got 256"),
    ('{"sac": {"gamma": "0.9"}}', "SACConfig key 'gamma' must be a number"),
    ('{"sac": {"gamma": 1.5}}', "gamma must be in [0, 1)"),
    ('{"sac": 5}', "'sac' must be an object of settings"),
])
def test_bad_config_files_name_the_file_and_key(content, expected, tmp_path, capsys):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(content)
    run = tmp_path / "run"
    code = hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "10", "--run-dir", str(run), "--config", str(cfg)])
    line = _one_line_error(capsys, code, "train-option")
    assert str(cfg) in line and expected in line, line
    assert not run.exists()  # nothing was written


def test_missing_config_file(tmp_path, capsys):
    code = hrl_main(["train-option", "reach", "--recipe", "paper", "--config", str(tmp_path / "nope.json"), "--run-dir", str(tmp_path / "r")])
    assert "does not exist" in _one_line_error(capsys, code, "train-option")
