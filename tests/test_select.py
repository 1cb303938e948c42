"""Choosing the shipped policy among a run's snapshots on validation episodes (`hrl.train.select`)."""

import json

import numpy as np
import pytest
import torch

from hrl import api
from hrl.cli import main as hrl_main
from hrl.errors import UserError
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig
from hrl.train.select import choose, select_policy

TINY = {"sac": {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1},
        "train": {"checkpoint_every": 100, "log_every": 50}}


def test_choose_takes_the_highest_score_and_the_later_step_on_a_tie():
    assert choose({100: 0.5, 200: 0.9, 300: 0.9}) == 300
    assert choose({100: 0.95, 200: 0.9, 300: 0.2}) == 100
    with pytest.raises(ValueError):
        choose({})


def test_select_from_needs_snapshots_up_to_it():
    with pytest.raises(UserError, match="snapshot_every"):
        TrainConfig(steps=1000, checkpoint_every=100, select_from=500)
    with pytest.raises(UserError, match="select_from <= steps"):
        TrainConfig(steps=400, checkpoint_every=100, snapshot_every=100, select_from=500)
    with pytest.raises(UserError, match="select_episodes"):
        TrainConfig(steps=400, checkpoint_every=100, snapshot_every=100, select_from=200, select_episodes=0)


def test_a_run_ships_the_snapshot_chosen_on_validation_episodes(tmp_path):
    """A real tiny reach run with snapshots at 200, 300, 400 chooses among 300 and 400. Each recorded score is what an
    independent `hrl eval-option` of that snapshot gives on the same seeds, policy.pt acts as the chosen snapshot, and
    no policy.pt exists before the choice (a stage that finds policy.pt is finished)."""
    cfg_file = tmp_path / "tiny.json"
    cfg_file.write_text(json.dumps(TINY))
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "400", "--run-dir", str(run),
                     "--config", str(cfg_file), "--snapshot-every", "100", "--select-from", "300",
                     "--select-episodes", "2"]) == 0
    rec = json.loads((run / "selection.json").read_text())
    assert sorted(rec["scores"]) == ["300", "400"] and rec["settings"]["episodes"] == 2
    for step, score in rec["scores"].items():
        snap = run / "snapshots" / f"policy_{int(step):09d}.pt"
        alone = api.evaluate_option("reach", str(snap), 2, rec["settings"]["seed"])
        assert alone["success_rate"] == score
    chosen = run / "snapshots" / f"policy_{rec['chosen_step']:09d}.pt"
    assert rec["chosen_score"] == max(rec["scores"].values())
    obs = np.random.default_rng(1).normal(size=(5, 52)).astype(np.float32)
    a, b = ckpt.load_policy(chosen, "reach"), ckpt.load_policy(run / "policy.pt", "reach")
    np.testing.assert_array_equal(np.stack([a(o) for o in obs]), np.stack([b(o) for o in obs]))
    cfg = json.loads((run / "config.json").read_text())["train"]
    assert cfg["select_from"] == 300 and cfg["select_seed"] == 70_000


def test_a_killed_selection_resumes_with_the_scores_it_has(tmp_path):
    """Scores already in selection.json (same settings) are not computed again; other settings start afresh."""
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    state = {"kind": "policy", "agent": {"config": {}, "dims": (52, 8), "actor": {"w": torch.zeros(1)},
                                         "obs_rms": {"mean": torch.zeros(52), "var": torch.ones(52)}},
             "obs_layout": ckpt.layout_record(), "train_config": {"option": "reach"}, "step": 0, "source": "x"}
    for step in (100, 200, 300):
        ckpt.save(run / "snapshots" / f"policy_{step:09d}.pt", dict(state, step=step))
    cfg = TrainConfig(steps=300, checkpoint_every=100, snapshot_every=100, select_from=100, select_episodes=5)
    settings = {"option": "reach", "select_from": 100, "episodes": 5, "seed": cfg.select_seed}
    (run / "selection.json").write_text(json.dumps({"settings": settings, "scores": {"100": 0.7, "200": 0.9}}))
    asked = []

    def scorer(option, path, episodes, seed, c, workers):
        asked.append(path.name)
        return 0.8

    rec = select_policy(run, cfg, scorer=scorer)
    assert asked == ["policy_000000300.pt"] and rec["chosen_step"] == 200
    assert ckpt.load(run / "policy.pt")["step"] == 200
    other = TrainConfig(steps=300, checkpoint_every=100, snapshot_every=100, select_from=100, select_episodes=6)
    asked.clear()
    rec = select_policy(run, other, scorer=scorer)
    assert len(asked) == 3 and rec["chosen_step"] == 300  # all tie at 0.8: the later step
