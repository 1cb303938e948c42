"""Record where an option starts in a real pipeline, as a start pool for training and evaluating it there.

The fixed manager runs the task's episodes (the shipped options by default); each start of OPTION is kept: the
MuJoCo state, the selected object, the gripper's integrated command and the Eq. 9 observation. Then:

    hrl record-starts reach --task sort --episodes 100 --seed 3000000000 --out logs/pools/sort_reach.npz
    hrl train-option reach --task sort_reach --start-pool logs/pools/sort_reach.npz --init-from CKPT
    hrl eval-option reach --task sort_reach --start-pool POOL --checkpoint PATH

Keep the pools a training starts from and the pools an evaluation starts from on different seeds (`hrl.seeds`).
"""

from __future__ import annotations

import argparse
import json

NAME = "record-starts"
HELP = "record where an option starts in the fixed pipeline's episodes, as a start pool (--start-pool)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("option", help="the option whose starts are kept: reach or place (or any the task's fixed manager "
                                  "runs)")
    p.add_argument("--task", default="sort", help="the task whose fixed pipeline runs (default sort: all four objects)")
    p.add_argument("--episodes", type=int, default=100, help="episodes to run (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--out", required=True, metavar="FILE", help="the pool file to write (.npz, atomically)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="run the episodes in N processes; the same pool as 1 (default: one per core)")
    p.add_argument("--scripted", action="store_true", help="the scripted controllers instead of the shipped policies")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH", help="reach policy (default: the shipped one)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH", help="place policy (default: the shipped one)")
    p.add_argument("--reach-recovery-checkpoint", default=None, metavar="PATH|none",
                   help="reach policy away from home (default: the shipped one; none: the reach policy)")


def main(args: argparse.Namespace) -> int:
    from envs.objects import OBJECTS
    from hrl import api
    from hrl.parallel import default_workers

    pool = api.record_starts(args.task, args.option, args.episodes, args.seed, scripted=args.scripted,
                             reach_checkpoint=args.reach_checkpoint, place_checkpoint=args.place_checkpoint,
                             reach_recovery_checkpoint=args.reach_recovery_checkpoint,
                             workers=args.workers or default_workers())
    pool.save(args.out)
    counts = {k: v["n"] for k, v in pool.statistics().items()}
    names = dict(enumerate(OBJECTS))  # robosuite's index order
    print(f"wrote {args.out}: {len(pool)} starts of {args.option} from {args.episodes} episodes of {args.task} "
          f"(first seed {args.seed}; all placed in {pool.meta['placed']:.0%})")
    print("per object: " + json.dumps({names.get(k, k): n for k, n in counts.items()}))
    return 0
