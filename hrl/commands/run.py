"""Run pick-and-place episodes with a manager over the options and print success rates.

Reach success is Eq. 20, place success is Eq. 21, and `placed` is the strict criterion (`envs.placement`): the
object in its quarter of the right bin, out of the hand and at rest; `rs check` is robosuite's own check beside it.
"""

from __future__ import annotations

import argparse
import json
import time

from hrl.atomic import write_text_atomic

NAME = "run"
HELP = "run episodes with a manager (fixed, retry or learned) over the options; print and save success rates"
MANAGERS = ("fixed", "retry", "learned")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--manager", default="fixed",
                   help=f"which manager chooses the options: {', '.join(MANAGERS)}, or several comma-separated "
                        "(one table row each, same seeds)")
    p.add_argument("--task", default="pick_place",
                   help="the task (envs.tasks): pick_place (default; one object per episode), or sort (all four "
                        "objects into their bins), sort_can_bread, sort_cereal_milk")
    p.add_argument("--episodes", type=int, default=20, help="number of episodes (default 20)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed+i (default 0)")
    p.add_argument("--object", default=None, help="fix the object: milk, bread, cereal or can (default: random)")
    p.add_argument("--scripted", action="store_true",
                   help="use the scripted reach and place controllers instead of trained policies")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH",
                   help="reach policy (default: the shipped hrl/assets/reach.pt)")
    p.add_argument("--reach-recovery-checkpoint", default=None, metavar="PATH",
                   help="reach policy for a reach that starts away from home, e.g. after a drop (default: the "
                        "shipped hrl/assets/reach_recovery.pt unless --reach-checkpoint or --scripted is given; "
                        "'none': the reach policy for every reach)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH",
                   help="place policy (default: the shipped hrl/assets/place.pt)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the results as JSON to FILE")
    p.add_argument("--manager-checkpoint", default=None, metavar="PATH",
                   help="with --manager learned: a checkpoint of `hrl train-manager` (DIR/model_<iteration>.pt), "
                        "or its run folder for the newest one (default: the shipped hrl/assets/manager.pt)")
    p.add_argument("--log-mcap", default=None, metavar="DIR",
                   help="write each episode as a Foxglove MCAP file, DIR/<manager>/ep_000000.mcap (see `hrl inspect`)")
    p.add_argument("--camera", default=None, metavar="NAME",
                   help="with --log-mcap: add robosuite camera NAME (frontview, agentview, birdview, ...) to each file as "
                        "/camera/NAME (H.264 foxglove.CompressedVideo); with --video: the camera filmed (default "
                        "frontview). Rendering costs about 0.1 s a frame on a CPU")
    p.add_argument("--video", default=None, metavar="DIR",
                   help="write each episode as DIR/<manager>/episode_<i>_<outcome>.mp4, the running option drawn on "
                        "the frames")
    p.add_argument("--fps", type=float, default=10.0,
                   help="camera frames per second of simulated time (the control rate is 20 Hz; default 10)")
    p.add_argument("--camera-size", default="320x240", metavar="WxH",
                   help="camera image width x height in pixels, both even (default 320x240)")
    p.add_argument("--perturb", action="append", default=None, metavar="KIND:P",
                   help="perturb each episode with probability P: drop:P (the object is dropped during place) or "
                        "miss:P (the reach stops short, so the grasp closes early); once per kind")


def main(args: argparse.Namespace) -> int:
    from hrl.cli import UserError

    managers = [m.strip() for m in args.manager.split(",") if m.strip()]
    bad = [m for m in managers if m not in MANAGERS]
    if bad or not managers:
        raise UserError(f"unknown manager {','.join(bad) or args.manager!r}; choose one of {', '.join(MANAGERS)} "
                        "(or several, comma-separated, e.g. fixed,learned)")
    if args.episodes < 1:
        raise UserError("--episodes must be at least 1")
    if args.seed < 0:
        raise UserError(f"--seed must be >= 0 (numpy seeds robosuite's resets), got {args.seed}")
    from envs.tasks import get_task

    task = get_task(args.task)
    if task.multi_object and "retry" in managers:
        raise UserError(f"the retry manager is for single-object tasks; with --task {args.task} use fixed or learned")
    if task.multi_object and args.object is not None:
        raise UserError(f"--object fixes the object of a single-object task; {args.task} has {', '.join(task.objects)}")
    if task.multi_object and args.perturb:
        raise UserError("--perturb is for single-object tasks")
    if args.camera is not None and not (args.log_mcap or args.video):
        raise UserError("--camera adds a camera to the MCAP logs or the videos: use it with --log-mcap DIR or --video DIR")
    parse_size(args.camera_size)
    if args.fps <= 0 or args.fps > 20:
        raise UserError(f"--fps must be in (0, 20] (the control rate is 20 Hz), got {args.fps}")

    if "learned" in managers and args.manager_checkpoint is None:
        from hrl.defaults import shipped_manager

        shipped = shipped_manager(task.name)
        if shipped is None:
            raise UserError(f"--manager learned needs --manager-checkpoint PATH (a model_<iteration>.pt of "
                            f"`hrl train-manager --task {task.name}`, or its run folder); none is shipped for "
                            f"the {task.name} task in hrl/assets")
        args.manager_checkpoint = str(shipped)
    if args.manager_checkpoint is not None and "learned" not in managers:
        raise UserError("--manager-checkpoint is only used with --manager learned")
    from hrl.defaults import resolve_checkpoint
    from hrl.metrics import format_table
    from hrl.perturb import parse_perturbs

    perturbations = parse_perturbs(args.perturb)  # a bad value is a ValueError that names the valid forms
    reach_ck = resolve_checkpoint("reach", args.reach_checkpoint, args.scripted)
    place_ck = resolve_checkpoint("place", args.place_checkpoint, args.scripted)
    from hrl.defaults import resolve_recovery, shown

    recovery_ck = resolve_recovery(args.reach_recovery_checkpoint, args.reach_checkpoint, args.scripted)
    print(f"options: reach={shown(reach_ck)}"
          + (f" (away from home: {shown(recovery_ck)})" if recovery_ck is not None else "")
          + f", place={shown(place_ck)}"
          + (f"; perturb: {', '.join(map(str, perturbations))}" if perturbations else ""))
    summaries = [_run(name, args, reach_ck, place_ck, perturbations, recovery_ck) for name in managers]
    print(format_table(summaries))
    if args.json:
        out = summaries[0] if len(summaries) == 1 else summaries
        write_text_atomic(args.json, json.dumps(out, indent=2))
        print(f"wrote {args.json}")
    return 0


def _run(name: str, args: argparse.Namespace, reach_ck, place_ck, perturbations, recovery_ck=None) -> dict:
    """Episodes seed, seed+1, ... with manager `name`; the same seeds (and perturbation draws) for every manager."""
    import envs
    from hrl.episode import run_episode
    from hrl.managers import FixedManager, RetryManager
    from hrl.metrics import summarize
    from hrl.perturb import apply_perturbations
    from hrl.progress import progress

    from envs.tasks import get_task
    from hrl.defaults import task_options
    from hrl.episode import choices

    task = get_task(args.task)
    # a bad checkpoint fails before the env is built
    options = task_options(task, reach_ck, place_ck, recovery_ck, learned=name == "learned")
    env = envs.make(task.name, seed=args.seed, object=args.object)
    env, options = apply_perturbations(env, options, perturbations, seed=args.seed)
    if name == "learned":
        from hrl.managers.learned import LearnedManager

        manager = LearnedManager(args.manager_checkpoint, option_names=choices(env, options))
        max_decisions = manager.max_decisions  # the limit it was trained with
    elif task.multi_object:
        from hrl.managers.fixed import FixedOrderManager

        manager = FixedOrderManager(task.order or env.unwrapped.objects, task.options)
        max_decisions = 12 * len(task.objects)
    elif name == "retry":
        manager, max_decisions = RetryManager(), 10  # the learned manager's limit, for a like-for-like row
    else:
        manager, max_decisions = FixedManager(), 16
    from pathlib import Path

    from hrl.mcaplog import EpisodeLogger, episode_outcome, episode_path, file_digest
    from hrl.mcaplog.camera_feed import CameraFeed, EpisodeVideo, steps_per_frame

    checkpoints = {"reach": file_digest(reach_ck), "place": file_digest(place_ck)}
    if recovery_ck is not None:
        checkpoints["reach_recovery"] = file_digest(recovery_ck)
    if name == "learned":
        checkpoints["manager"] = file_digest(manager.checkpoint)
    results = []
    camera = _camera(args, env)
    freq = float(getattr(env.unwrapped.robosuite, "control_freq", 20))
    every = steps_per_frame(args.fps, freq)
    feed = CameraFeed(camera, every, freq) if camera is not None and args.log_mcap else None
    t0 = time.perf_counter()
    try:
        with progress(total=args.episodes, desc=f"run --manager {name}", unit="ep") as bar:
            for i in range(args.episodes):
                seed = args.seed + i
                video = (EpisodeVideo(Path(args.video) / name, i, env, camera, every, freq)
                         if args.video and camera is not None else None)
                hooks = Hooks([] if video is None else [video])
                try:
                    if args.log_mcap:
                        meta = {"seed": seed, "manager": name, "checkpoints": checkpoints,
                                "perturb": [str(p) for p in perturbations]}
                        with EpisodeLogger(episode_path(Path(args.log_mcap) / name, i), env, meta, camera=feed) as log:
                            hooks.sinks.insert(0, log)
                            res = run_episode(env, manager, options, seed=seed, max_decisions=max_decisions,
                                              on_step=hooks.on_step, on_option=hooks.on_option)
                            log.close(episode_outcome(res))
                    else:
                        res = run_episode(env, manager, options, seed=seed, max_decisions=max_decisions,
                                          on_step=hooks.on_step if hooks.sinks else None,
                                          on_option=hooks.on_option if hooks.sinks else None)
                except BaseException:
                    if video is not None:
                        video.abort()
                    raise
                if video is not None:
                    video.close("placed" if res.object_placed else f"failed_{res.end_state or 'unknown'}")
                results.append(res)
                bar.set_postfix(placed=f"{sum(r.object_placed for r in results) / len(results):.0%}")
                bar.update(1)
    finally:
        if camera is not None:
            camera.close()
    env.close()
    summary = summarize(name, args.seed, results, time.perf_counter() - t0)
    summary["perturb"] = [str(p) for p in perturbations]
    summary["task"] = task.name
    from hrl.defaults import shown

    summary["options"] = {"reach": shown(reach_ck), "place": shown(place_ck)}
    if recovery_ck is not None:
        summary["options"]["reach_recovery"] = shown(recovery_ck)
    return summary


def parse_size(text: str) -> tuple[int, int]:
    """"WxH" -> (width, height); UserError unless both are even integers >= 16."""
    from hrl.errors import UserError

    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--camera-size must be WIDTHxHEIGHT, e.g. 320x240, got {text!r}") from None
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise UserError(f"--camera-size {text}: width and height must be even and at least 16")
    return w, h


def _camera(args: argparse.Namespace, env) -> "object | None":
    """The run's camera (one renderer for every episode), or None without --camera/--video."""
    if not (args.video or (args.camera and args.log_mcap)):
        return None
    from hrl.camera import Camera

    w, h = parse_size(args.camera_size)
    return Camera(env.unwrapped.model, args.camera or "frontview", w, h)


class Hooks:
    """Fans run_episode's step and option hooks out to several sinks (the MCAP logger, the video)."""

    def __init__(self, sinks: list) -> None:
        self.sinks = sinks

    def on_step(self, *a) -> None:
        for s in self.sinks:
            s.on_step(*a)

    def on_option(self, *a) -> None:
        for s in self.sinks:
            s.on_option(*a)
