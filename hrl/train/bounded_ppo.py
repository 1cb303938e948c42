"""rsl-rl's PPO with the adaptive learning rate kept inside bounds that can shrink over the run.

rsl-rl's adaptive schedule (`rsl_rl.algorithms.PPO.update`) looks at the KL divergence between the rollout policy
and the current one before every mini-batch step: above 2 x `desired_kl` it divides the rate by 1.5, below half of
it multiplies by 1.5, always within [1e-5, 1e-2]. With the sort managers' few decisions per iteration (16, in
mini-batches of 4) and a nearly greedy policy, the KL of a mini-batch is often tiny, so the rate climbed 1.5x per
mini-batch to the 1e-2 cap within one iteration; the next surprising advantage then moved the logits far enough to
change the greedy order, and the validation rate dropped 20-30 points (docs/SORT.md, TensorBoard
`Loss/learning_rate` of those runs: 1e-4 to 1e-2 from one iteration to the next).

`BoundedPPO` keeps the same schedule and everything else of rsl-rl's PPO, and only clamps the rate it sets to
[`min_learning_rate`, `max_learning_rate`]. `annealed_max_rate` gives a ceiling that falls linearly over the run, so
that late iterations move the policy less and training ends on a policy that has stopped changing.
"""

from __future__ import annotations

from typing import Any

from rsl_rl.algorithms import PPO

#: rsl-rl's own bounds on the adaptive rate (`PPO.update`).
RSL_RL_MIN_LR: float = 1e-5
RSL_RL_MAX_LR: float = 1e-2


class BoundedPPO(PPO):
    """rsl-rl's PPO whose learning rate never leaves [min_learning_rate, max_learning_rate].

    Args:
        *args, **kwargs: rsl-rl's `PPO` arguments.
        max_learning_rate: ceiling on the rate (the adaptive schedule's raises stop here); may be lowered between
            iterations (`set_max_learning_rate`).
        min_learning_rate: floor on the rate.
    """

    def __init__(self, *args: Any, max_learning_rate: float = RSL_RL_MAX_LR,
                 min_learning_rate: float = RSL_RL_MIN_LR, **kwargs: Any) -> None:
        if not 0 < min_learning_rate <= max_learning_rate:
            raise ValueError(f"need 0 < min_learning_rate <= max_learning_rate, got {min_learning_rate} and "
                             f"{max_learning_rate}")
        self.min_learning_rate = float(min_learning_rate)
        self.max_learning_rate = float(max_learning_rate)
        super().__init__(*args, **kwargs)

    @property
    def learning_rate(self) -> float:
        """The rate of the next optimiser step; rsl-rl's schedule reads and writes it here."""
        return self._learning_rate

    @learning_rate.setter
    def learning_rate(self, value: float) -> None:
        self._learning_rate = min(max(float(value), self.min_learning_rate), self.max_learning_rate)

    def set_max_learning_rate(self, value: float) -> None:
        """Move the ceiling (clamped to at least the floor) and bring the rate, and the optimiser's, under it."""
        self.max_learning_rate = max(float(value), self.min_learning_rate)
        self.learning_rate = self._learning_rate
        for group in self.optimizer.param_groups:
            group["lr"] = self._learning_rate


def annealed_max_rate(iteration: int, start: float, end: float, iterations: int) -> float:
    """The ceiling on the rate at `iteration` (0-based): `start` falling linearly to `end` at `iterations`, then
    `end`; `iterations` <= 0 keeps `start` throughout."""
    if iterations <= 0:
        return start
    frac = min(max(iteration, 0) / iterations, 1.0)
    return start + (end - start) * frac
