"""Scratch: the stall guard plus a tip trigger (the reached object tilted > X deg from vertical) on validation."""
import json, sys
import numpy as np
sys.path.insert(0, ".")
from envs.tasks.pick_place import PICK_PLACE_STALL_GUARD
from options.policies import StallGuard
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig
from hrl.train.evaluate import EvalSession, Tally
from hrl.parallel import map_jobs
import functools

class TipGuard(StallGuard):
    def __init__(self, policy, limits, tip_deg):
        super().__init__(policy, limits); self.cos = np.cos(np.radians(tip_deg))
    def tripped(self, obs):
        stalled = self.stalled(obs)
        u = self.env
        up = u.object_ups()[list(u.objects).index(u.object_name)]
        return stalled or up < self.cos

class Sess(EvalSession):
    def __init__(self, checkpoint, tip):
        super().__init__(TrainConfig(option="reach", seed=0), checkpoint)
        if tip > 0:
            self.policy = TipGuard(self.policy, PICK_PLACE_STALL_GUARD, tip)
        else:
            self.policy = StallGuard(self.policy, PICK_PLACE_STALL_GUARD)

if __name__ == "__main__":
    ckp, tip, n = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    rows = map_jobs(functools.partial(Sess, ckp, tip), n, 2)
    t = Tally("reach", guarded=True)
    for i, r in enumerate(rows): t.add(*r, seed=10**9 + i)
    res = t.result(0, 1.0)
    print(json.dumps({"ckpt": ckp, "tip": tip, "success": res["success_rate"], "knocked": res["knocked_over_rate"],
                      "scripted": res.get("scripted_finish_rate"), "failures": [f["seed"] - 10**9 for f in res["failures"]]}))
