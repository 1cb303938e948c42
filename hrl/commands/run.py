"""Run pick-and-place episodes with a manager over the options and print success rates.

Reach success is Eq. 20, place success is Eq. 21, and `placed` is the strict criterion (`envs.placement`): the
object in its quarter of the right bin, out of the hand and at rest; `rs check` is robosuite's own check beside it.
"""

from __future__ import annotations

import argparse
import json

from hrl.api import CAMERA_FPS, CAMERA_SIZE, MANAGERS  # the managers --manager takes; the camera's defaults
from hrl.atomic import write_text_atomic

NAME = "run"
HELP = "run episodes with a manager (fixed, retry or learned) over the options; print and save success rates"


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
                        "frontview); with --dataset: its image at every control step. About 0.1 s a frame on a CPU")
    p.add_argument("--video", default=None, metavar="DIR",
                   help="write each episode as DIR/<manager>/episode_<i>_<outcome>.mp4, the running option drawn on "
                        "the frames")
    p.add_argument("--fps", type=float, default=CAMERA_FPS,
                   help="camera frames per second of simulated time (the control rate is 20 Hz; default "
                        f"{CAMERA_FPS:g})")
    p.add_argument("--camera-size", default="{}x{}".format(*CAMERA_SIZE), metavar="WxH",
                   help="camera image width x height in pixels, both even (default %(default)s)")
    p.add_argument("--perturb", action="append", default=None, metavar="KIND:P",
                   help="perturb each episode with probability P: drop:P (the object is dropped during place) or "
                        "miss:P (the reach stops short, so the grasp closes early); once per kind")
    p.add_argument("--dataset", default=None, metavar="DIR",
                   help="record every episode into DIR for imitation learning (DIR/dataset.hdf5, DIR/<manager>/ with several "
                        "managers; robomimic's layout: "
                        "states, actions, rewards, dones, Eq. 9 obs, option labels and spans; replayable in robosuite)")
    p.add_argument("--format", default="robomimic", help="with --dataset: the dataset format (robomimic)")
    p.add_argument("--dataset-only", default=None, choices=("placed",),
                   help="with --dataset: keep only the episodes placed by the strict criterion")
    p.add_argument("--append", action="store_true", help="with --dataset: add to the dataset already in DIR")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="run the episodes in N processes, one torch thread each (default: one per core; 1: in this "
                        "process). Each episode depends on its seed alone, so the results are the same for any N")


def main(args: argparse.Namespace) -> int:
    from envs.tasks import get_task
    from hrl import api
    from hrl.defaults import shown
    from hrl.errors import UserError
    from hrl.metrics import format_table
    from hrl.parallel import default_workers
    from hrl.perturb import parse_perturbs

    managers = [m.strip() for m in args.manager.split(",") if m.strip()]
    bad = [m for m in managers if m not in MANAGERS]
    if bad or not managers:
        raise UserError(f"unknown manager {','.join(bad) or args.manager!r}; choose one of {', '.join(MANAGERS)} "
                        "(or several, comma-separated, e.g. fixed,learned)")
    task = get_task(args.task)
    for m in managers:  # every check before the first episode runs
        api.check_run(task, m, args.episodes, args.seed, args.object, args.perturb or ())
    size = api.parse_size(args.camera_size)
    api.check_capture(args.camera, args.log_mcap, args.video, args.fps, args.dataset)
    if args.manager_checkpoint is not None and "learned" not in managers:
        raise UserError("--manager-checkpoint is only used with --manager learned")
    manager_ck = args.manager_checkpoint or (api.shipped_manager_checkpoint(task) if "learned" in managers else None)
    perturbations = parse_perturbs(args.perturb)  # a bad value is a ValueError that names the valid forms
    reach_ck, place_ck, recovery_ck = api.resolve_options(args.reach_checkpoint, args.place_checkpoint,
                                                          args.reach_recovery_checkpoint, args.scripted, task)
    print(f"options: reach={shown(reach_ck)}"
          + (f" (away from home: {shown(recovery_ck)})" if recovery_ck is not None else "")
          + f", place={shown(place_ck)}"
          + (f"; perturb: {', '.join(map(str, perturbations))}" if perturbations else ""))
    summaries = [api.run(task.name, name, args.episodes, args.seed, object=args.object, scripted=args.scripted,
                         reach_checkpoint=args.reach_checkpoint, place_checkpoint=args.place_checkpoint,
                         reach_recovery_checkpoint=args.reach_recovery_checkpoint,
                         manager_checkpoint=manager_ck if name == "learned" else None,
                         perturb=args.perturb or (), log_mcap=args.log_mcap, camera=args.camera, camera_size=size,
                         video=args.video, fps=args.fps, workers=default_workers() if args.workers is None else args.workers,
                         dataset=args.dataset and (args.dataset if len(managers) == 1 else f"{args.dataset}/{name}"),
                         dataset_format=args.format, dataset_only=args.dataset_only,
                         append=args.append)
                 for name in managers]
    print(format_table(summaries, task.success_text))
    if args.json:
        out = summaries[0] if len(summaries) == 1 else summaries
        write_text_atomic(args.json, json.dumps(out, indent=2))
        print(f"wrote {args.json}")
    return 0

