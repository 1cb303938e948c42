"""Scratch: Eq. 20 of an ensemble of reach snapshots (mean of their deterministic actions), 1,000 validation episodes."""
import sys, json, os
os.environ["OMP_NUM_THREADS"] = "1"
import numpy as np
from multiprocessing import get_context

def run(args):
    paths, lo, hi, mode = args
    import torch; torch.set_num_threads(1)
    from hrl.train import checkpoint as ckpt
    from hrl.train.config import TrainConfig
    from hrl.train.evaluate import eval_episode, EVAL_SEED_OFFSET
    from hrl.train.sac_trainer import make_option_env
    pols = [ckpt.load_policy(p, "reach") for p in paths]
    if mode == "mean":
        pol = lambda o: np.mean([p(o) for p in pols], axis=0)
    else:
        pol = lambda o: np.median([p(o) for p in pols], axis=0)
    env = make_option_env(TrainConfig(option="reach", seed=0))
    out = []
    for i in range(lo, hi):
        out.append(eval_episode(env, "reach", pol, EVAL_SEED_OFFSET + 0 + i)[:3])
    return out

if __name__ == "__main__":
    paths = sys.argv[3:]
    n = int(sys.argv[1]); mode = sys.argv[2]
    with get_context("spawn").Pool(2) as pool:
        res = pool.map(run, [(paths, 0, n // 2, mode), (paths, n // 2, n, mode)])
    rows = [r for part in res for r in part]
    succ = np.mean([r[1] for r in rows])
    per = {o: float(np.mean([r[1] for r in rows if r[0] == o])) for o in sorted({r[0] for r in rows})}
    print(json.dumps({"success": float(succ), "per_object": per, "n": len(rows), "paths": [os.path.basename(p) for p in paths]}))
