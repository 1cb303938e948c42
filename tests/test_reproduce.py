"""`hrl reproduce` with tiny budgets on the real simulation: every stage runs, the JSON, RESULTS.md and the
figures are written from it, a second call skips finished stages, and an interrupted training resumes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrl.cli import main as hrl_main
from hrl.reproduce.report import render
from hrl.seeds import is_test_seed, table_seed
from hrl.train import checkpoint as ckpt

SAC = {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1}
TINY = {
    "episodes_reach": 3, "episodes_fixed": 2, "episodes_learned": 1, "manager_iterations": 1, "manager_envs": 1,
    "manager_steps_per_env": 4, "eval_envs": 2,
    "manager_eval_every": 1, "manager_eval_episodes": 1,
    "overrides": {
        "reach": {"train": {"steps": 300, "demo_steps": 60, "checkpoint_every": 100, "log_every": 50}, "sac": SAC},
        # an untrained reach cannot give place its start states: the scripted reacher does here
        "place": {"train": {"steps": 200, "demo_steps": 40, "checkpoint_every": 100, "log_every": 50,
                            "reach_checkpoint": None}, "sac": SAC},
        "recovery": {"train": {"steps": 100, "demo_steps": 20, "checkpoint_every": 100, "log_every": 50,
                               "place_checkpoint": None}, "sac": SAC},
    },
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce")
    budget = d / "tiny.json"
    budget.write_text(json.dumps(TINY))
    argv = ["reproduce", "--trials", "1", "--out", str(d / "out"), "--budget", str(budget),
            "--results", str(d / "docs" / "RESULTS.md"), "--keep", str(d / "kept")]
    assert hrl_main(argv) == 0
    return d, argv


def test_every_stage_leaves_its_artifact(run):
    d, _ = run
    t = d / "out" / "trial0"
    for p in (t / "reach" / "policy.pt", t / "table1_reach.json", t / "place" / "policy.pt", t / "table2_fixed.json",
              d / "out" / "shared" / "reach_recovery" / "policy.pt", t / "manager" / "manager.pt",
              t / "learned_nominal.json", t / "learned_drop03.json"):
        assert p.is_file(), p
    t1 = json.loads((t / "table1_reach.json").read_text())
    assert t1["episodes"] == 3 and all(is_test_seed(f["seed"]) for f in t1["failures"])
    t2 = json.loads((t / "table2_fixed.json").read_text())
    assert t2["episodes"] == 2 and t2["seed"] == table_seed(0, "table2_fixed")
    assert ckpt.load(t / "place" / "policy.pt")["train_config"]["recipe"] == "default"
    best = json.loads((t / "manager" / "best.json").read_text())  # the trial's manager: its best on validation seeds
    assert best["iteration"] == 0 and best["episodes"] == 1 and not is_test_seed(best["first_seed"])
    assert (t / "manager" / "manager.pt").read_bytes() == (t / "manager" / "best.pt").read_bytes()
    stages = json.loads((t / "stages.json").read_text())
    assert set(stages) == {"reach", "table1_reach", "table1_reach_option", "place", "table2_fixed", "manager",
                           "learned_nominal", "learned_drop03"}
    # the reach option on Table 1's own episodes: the same seeds, the scripted finishes counted
    t1o = json.loads((t / "table1_reach_option.json").read_text())
    assert t1o["seed"] == t1["seed"] and t1o["guards_of"] == "pick_place" and 0.0 <= t1o["scripted_finish_rate"] <= 1.0
    assert stages["reach"]["env_steps"] == 300 and stages["reach"]["wall_s"] > 0


def test_results_json_report_and_figures(run):
    d, _ = run
    res = json.loads((d / "out" / "results.json").read_text())
    t0 = res["trials"]["0"]
    assert t0["table1_reach"]["episodes"] == 3 and t0["table2_fixed"]["episodes"] == 2
    assert len(t0["curves"]["reach"]) >= 1 and "success bonus 1" in t0["recipes"]["reach"]["beyond_paper"]
    md = (d / "docs" / "RESULTS.md").read_text()
    assert "## Table 1" in md and "## Table 2" in md and "94.2%" in md  # the paper's trial 1 beside ours
    for fig in ("fig7_reach.png", "fig8_place.png"):
        png = d / "docs" / "figures" / fig
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"figures/{fig}" in md
    # the committed JSON alone regenerates the same page
    again = d / "again" / "RESULTS.md"
    assert hrl_main(["reproduce", "--report-only", "--from-json", str(d / "out" / "results.json"),
                     "--results", str(again)]) == 0
    assert again.read_text() == md and (again.parent / "figures" / "fig7_reach.png").is_file()


def test_report_follows_the_json(run):
    d, _ = run
    res = json.loads((d / "out" / "results.json").read_text())
    before = render(res)
    res["trials"]["0"]["table1_reach"]["success_rate"] = 0.987
    after = render(res)
    assert after != before and "| 0 | 3 | 98.7% |" in after and "| 0 | 3 | 98.7% |" not in before


def test_second_call_skips_and_an_interrupted_training_resumes(run, capsys):
    d, argv = run
    out = d / "out" / "trial0"
    keep = {p: p.stat().st_mtime_ns for p in (out / "table1_reach.json", out / "reach" / "policy.pt")}
    capsys.readouterr()
    assert hrl_main(argv) == 0
    assert "9 of 9 stages done, 0 to run" in capsys.readouterr().err
    # a place run killed after its checkpoint at step 100: no export, no later checkpoint, no table
    place = out / "place"
    for p in (place / "policy.pt", place / "curve.json", place / "ckpt_000000200.pt", out / "table2_fixed.json"):
        p.unlink()
    assert ckpt.newest(place).name == "ckpt_000000100.pt"
    assert hrl_main(argv[:-1] + ["none"]) == 0  # this machine's OUT alone (the kept copies would fill it)
    err = capsys.readouterr().err
    assert "7 of 9 stages done, 2 to run" in err and "resumed from ckpt_000000100.pt at step 100" in err
    assert ckpt.load(place / "policy.pt")["step"] == 200 and (out / "table2_fixed.json").is_file()
    stages = json.loads((out / "stages.json").read_text())  # a resumed training's calls add up, a table's re-run replaces
    assert stages["place"]["calls"] == 2 and stages["table2_fixed"]["calls"] == 1
    assert all(p.stat().st_mtime_ns == t for p, t in keep.items())  # finished stages untouched


def test_a_new_machine_continues_from_the_kept_artifacts(run, capsys):
    """The kept folder (committed) holds each finished stage's small files; with OUT deleted and one kept table
    removed, the same command restores the rest and runs only that stage."""
    import shutil

    d, argv = run
    kept = d / "kept"
    t = kept / "trial0"
    for p in (t / "reach" / "policy.pt", t / "reach" / "config.json", t / "reach" / "episodes.json",
              t / "place" / "policy.pt", t / "table1_reach.json", t / "table1_reach_option.json",
              t / "table2_fixed.json", t / "stages.json",
              t / "manager" / "best.json",
              kept / "shared" / "reach_recovery" / "policy.pt", t / "manager" / "manager.pt",
              kept / "results.json"):
        assert p.is_file(), p
    assert not list(kept.rglob("ckpt_*.pt")) and not list(kept.rglob("events.out.tfevents.*"))
    policy = t / "place" / "policy.pt"
    mtime = policy.stat().st_mtime_ns
    shutil.rmtree(d / "out")
    (t / "table2_fixed.json").unlink()
    capsys.readouterr()
    assert hrl_main(argv) == 0
    err = capsys.readouterr().err
    assert "files of finished stages restored" in err and "8 of 9 stages done, 1 to run" in err
    assert "table2_fixed" in err and "train reach" not in err
    assert (t / "table2_fixed.json").is_file() and policy.stat().st_mtime_ns == mtime
    res = json.loads((d / "out" / "results.json").read_text())
    assert len(res["trials"]["0"]["curves"]["reach"]) >= 1  # Figure 7 from the kept episodes.json
