"""`hrl run` and `hrl demo` on the real env with the scripted options; CLI errors."""

import json

import pytest

from hrl.cli import main as hrl_main


def test_run_fixed_scripted_writes_the_documented_json(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert hrl_main(["run", "--manager", "fixed", "--scripted", "--episodes", "2", "--seed", "4",
                     "--object", "can", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert {"manager", "episodes", "seed", "rates", "per_object", "mean_steps", "mean_switches", "wall_s"} <= set(res)
    assert res["manager"] == "fixed" and res["episodes"] == 2 and res["seed"] == 4
    assert set(res["rates"]) == {"reach_eq20", "reach_scripted", "grasp", "place_eq21", "place_scripted",
                                  "object_placed", "robosuite_placed", "dropped"}
    assert set(res["per_object"]) == {"can"}
    assert set(res["end_states"]) == {"placed", "upright", "toppled", "floor", "moving"}
    assert sum(res["end_states"].values()) == 1.0 and res["end_states"]["placed"] == res["rates"]["object_placed"]
    assert res["mean_switches"] >= 1 and res["mean_steps"] > 0
    assert len(res["failures"]) == round(2 * (1 - res["rates"]["object_placed"]))
    text = capsys.readouterr().out
    assert "placed" in text and "can" in text


def test_bad_manager_and_missing_checkpoints_are_clear_errors(capsys):
    assert hrl_main(["run", "--manager", "genius", "--episodes", "1"]) == 2
    assert "choose one of" in capsys.readouterr().err
    assert hrl_main(["run", "--episodes", "1", "--seed", "-5"]) == 2  # was a ValueError traceback
    assert "--seed must be >= 0" in capsys.readouterr().err


def test_help_lists_the_subcommands(capsys):
    import pytest

    with pytest.raises(SystemExit):
        hrl_main(["--help"])
    text = capsys.readouterr().out
    for cmd in ("demo", "run", "train-option", "eval-option", "bench"):
        assert cmd in text


def test_run_and_eval_log_one_mcap_per_episode(tmp_path):
    from hrl.mcaplog import read_report

    assert hrl_main(["run", "--scripted", "--episodes", "2", "--object", "can", "--log-mcap", str(tmp_path / "r")]) == 0
    files = sorted((tmp_path / "r" / "fixed").glob("ep_*.mcap"))
    assert [f.name for f in files] == ["ep_000000.mcap", "ep_000001.mcap"]
    rep = read_report(files[1])
    assert rep.complete and [t[0] for t in rep.timeline()][:2] == ["reach", "grasp"]
    assert hrl_main(["eval-option", "reach", "--checkpoint", "scripted", "--episodes", "1", "--object", "can",
                     "--log-mcap", str(tmp_path / "e")]) == 0
    rep = read_report(tmp_path / "e" / "ep_000000.mcap")
    assert rep.complete and rep.timeline()[0][0] == "reach" and rep.timeline()[0][3] == "success"


def test_bench_train_rejects_an_unknown_variant(capsys):
    assert hrl_main(["bench", "train", "--variants", "recipe,warp"]) == 2
    err = capsys.readouterr().err
    assert "unknown training variants ['warp']" in err and "utd025" in err


def test_bench_manager_collects_the_same_episodes_in_workers(tmp_path):
    """One PPO iteration of the pick_place manager recipe in this process and in 2 workers: the same training
    episodes (their logged low-level steps), both timed."""
    out = tmp_path / "manager.json"
    assert hrl_main(["bench", "manager", "--steps", "1", "--workers", "2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    steps = res["finished_episode_steps"]
    assert steps["in_process"] == steps["workers_2"] > 0
    assert all(v > 0 for v in res["wall_s"].values()) and res["robosuite_steps_per_s"] > 0


def test_run_json_lists_the_unplaced_episodes_with_their_options():
    from hrl.episode import EpisodeResult
    from hrl.metrics import summarize
    from options.base import Reason
    from options.runner import OptionResult

    def opt(name, reason):
        return OptionResult(name, reason, 3, 0.0, None, {}, reason == Reason.SUCCESS, False)

    ok = EpisodeResult(seed=7, object="can", target_bin=3, options=[opt("reach", Reason.SUCCESS)],
                       object_placed=True, end_state="placed")
    bad = EpisodeResult(seed=8, object="milk", target_bin=0, end_state="toppled", steps=9,
                        options=[opt("reach", Reason.SUCCESS), opt("grasp", Reason.SUCCESS),
                                 opt("place", Reason.FAILED)], robosuite_placed=True, fingers_on_object=True,
                        unplaced_because=["fingers_on_object"])
    res = summarize("fixed", 7, [ok, bad], 1.0)
    assert res["failures"] == [{"seed": 8, "object": "milk", "end_state": "toppled", "steps": 9,
                                "options": ["reach:success:3", "grasp:success:3", "place:failed:3"],
                                "fingers_on_object": True, "unplaced_because": ["fingers_on_object"],
                                "robosuite_placed": True}]
    assert res["rates"]["object_placed"] == 0.5 and res["rates"]["robosuite_placed"] == 0.5


def test_bench_update_counts_the_reach_recipes_update(tmp_path):
    """One update of the reach recipe, by hand: the actor (52-256-256-16) runs on s', s and the demonstrations, the
    twin critics (60-256-256-1) on (s', a'), (s, a) and (s, a_pi); backward, the critic loss through (s, a) (weights and
    inputs, but no input gradient at the first layer), the actor loss through (s, a_pi) (inputs only) and the actor on
    s and on the demonstrations. Per row 7 A + 12 C - 2 (60 + 52) 256 multiply-adds, A = 82,944 and C = 81,152 per
    pass of a network (twin: 2 C), 2 FLOPs each, 256 rows: 766,509,056 FLOPs."""
    out = tmp_path / "update.json"
    assert hrl_main(["bench", "update", "--steps", "2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    a, c = 52 * 256 + 256 * 256 + 256 * 16, 60 * 256 + 256 * 256 + 256
    assert (a, c) == (82_944, 81_152)
    assert res["update_gflop"] * 1e9 == pytest.approx(2 * 256 * (7 * a + 12 * c - 2 * (60 + 52) * 256))
    assert set(res["per_threads"]) == {"1", "2", "1 bfloat16", "2 bfloat16"}
    assert all(r["update_ms"] > 0 and r["update_vs_gemm"] > 0 for r in res["per_threads"].values())
