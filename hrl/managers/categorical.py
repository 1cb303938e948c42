"""A categorical distribution over K options for rsl-rl's PPO, and an MLP model that masks options that cannot start.

rsl-rl 5.5.1 ships Gaussian and Beta distributions only; its `MLPModel` resolves `distribution_cfg["class_name"]`
with `rsl_rl.utils.resolve_callable`, so this module plugs in by name:

    actor = {
        "class_name": "hrl.managers.categorical:MaskedMLPModel",
        "hidden_dims": [32, 32],
        "distribution_cfg": {"class_name": "hrl.managers.categorical:CategoricalDistribution", "num_options": K},
    }

Action format: the option index as a float tensor of shape (N, 1). rsl-rl's `RolloutStorage` keeps actions as
float32 `(num_steps, num_envs, num_actions)` and the option-level env says `num_actions = 1`, so the model's
`output_dim` (= `num_actions`) is 1 while the MLP outputs K logits (`input_dim`). Indices are exact in float32.

Masking: `MaskedMLPModel` reads a bool `(N, K)` tensor under the observation key `mask` (True = the option can start)
and sets the logits of masked options to `MASKED_LOGIT` before the distribution sees them, in sampling, in the PPO
update (the mask is stored with the observations, so the update recomputes the same masked distribution) and in the
greedy output. Without that key it is a plain MLP policy over K logits.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.modules import HiddenState
from rsl_rl.modules.distribution import Distribution
from rsl_rl.utils import unpad_trajectories

#: Logit given to a masked option. exp(-1e9) underflows to exactly 0 in float32, so its probability is 0, while
#: p * log p stays 0 * -1e9 = 0: with -inf the entropy and its gradient would be NaN (0 * -inf).
MASKED_LOGIT: float = -1e9

#: Observation key of the (N, K) bool mask of options that can start.
MASK_KEY: str = "mask"


def apply_mask(logits: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """`logits` (..., K) with the entries where `mask` (..., K) is False set to `MASKED_LOGIT`.

    A row with no True entry is left unmasked (a choice must still be made; the env then fails that option).
    """
    mask = mask.bool()
    keep = mask | ~mask.any(dim=-1, keepdim=True)
    return logits.masked_fill(~keep, MASKED_LOGIT)


class CategoricalDistribution(Distribution):
    """Categorical distribution over `num_options` options, parameterised by the MLP's K logits.

    Samples, greedy outputs and `log_prob` inputs are option indices as float, shape (..., 1). `params` is the
    normalised log-probabilities (..., K), which is what PPO stores for its KL estimate.
    """

    def __init__(self, output_dim: int, num_options: int, init_logit_gain: float = 0.01) -> None:
        """Args:
        output_dim: the env's `num_actions`; must be 1 (one option index per env).
        num_options: K, the number of logits the MLP outputs.
        init_logit_gain: orthogonal-init gain of the last layer: a small gain starts PPO near the uniform policy.
        """
        if output_dim != 1:
            raise ValueError(f"a categorical over options takes num_actions == 1 (the option index), got {output_dim}")
        if num_options < 2:
            raise ValueError(f"num_options must be at least 2, got {num_options}")
        super().__init__(output_dim)
        self.num_options = num_options
        self.init_logit_gain = init_logit_gain
        self._log_probs: torch.Tensor | None = None  # (..., K), normalised

    def update(self, mlp_output: torch.Tensor) -> None:
        """Set the distribution from the (possibly masked) logits (..., K)."""
        self._log_probs = torch.log_softmax(mlp_output, dim=-1)

    def sample(self) -> torch.Tensor:
        """An option index per row, float (..., 1)."""
        probs = self._log_probs.exp()  # type: ignore[union-attr]
        flat = probs.reshape(-1, self.num_options)
        idx = torch.multinomial(flat, 1).reshape(*probs.shape[:-1], 1)
        return idx.to(probs.dtype)

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        """The most likely option, float (..., 1)."""
        return mlp_output.argmax(dim=-1, keepdim=True).to(mlp_output.dtype)

    def as_deterministic_output_module(self) -> nn.Module:
        return _ArgmaxOutput()

    @property
    def input_dim(self) -> int:
        """The MLP outputs one logit per option."""
        return self.num_options

    @property
    def probs(self) -> torch.Tensor:
        """Probabilities (..., K)."""
        return self._log_probs.exp()  # type: ignore[union-attr]

    @property
    def mean(self) -> torch.Tensor:
        """Expected option index (..., 1); for logging only."""
        k = torch.arange(self.num_options, dtype=self.probs.dtype, device=self.probs.device)
        return (self.probs * k).sum(dim=-1, keepdim=True)

    @property
    def std(self) -> torch.Tensor:
        """Standard deviation of the option index (..., 1); rsl-rl logs it as `Policy/mean_std`."""
        p = self.probs
        k = torch.arange(self.num_options, dtype=p.dtype, device=p.device)
        m = (p * k).sum(dim=-1, keepdim=True)
        var = (p * (k - m) ** 2).sum(dim=-1, keepdim=True)
        return var.clamp_min(0.0).sqrt()

    @property
    def entropy(self) -> torch.Tensor:
        """Entropy (...,). Masked options contribute 0 (their p is exactly 0)."""
        lp = self._log_probs
        return -(lp.exp() * lp).sum(dim=-1)  # type: ignore[union-attr]

    @property
    def params(self) -> tuple[torch.Tensor, ...]:
        return (self._log_probs,)  # type: ignore[return-value]

    def log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        """log p(option) for float indices (..., 1) -> (...,)."""
        idx = outputs.round().long().clamp(0, self.num_options - 1)
        return self._log_probs.gather(-1, idx).squeeze(-1)  # type: ignore[union-attr]

    def kl_divergence(self, old_params: tuple[torch.Tensor, ...], new_params: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """KL(old || new) = sum_k p_old (log p_old - log p_new), (...,)."""
        (old,), (new,) = old_params, new_params
        return (old.exp() * (old - new)).sum(dim=-1)

    def init_mlp_weights(self, mlp: nn.Module) -> None:
        """Small last layer: logits near 0, so PPO starts from an almost uniform choice of options."""
        last = mlp[-1]  # type: ignore[index]
        nn.init.orthogonal_(last.weight, gain=self.init_logit_gain)
        nn.init.zeros_(last.bias)


class MaskedMLPModel(MLPModel):
    """rsl-rl's `MLPModel` whose logits are masked by the observation group `mask_key` when it is present.

    The mask is not an input of the MLP (the actor's `obs_groups` name the inputs); it only removes options.
    """

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 mask_key: str = MASK_KEY, **kwargs) -> None:
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        self.mask_key = mask_key

    def logits(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None) -> torch.Tensor:
        """The masked logits (N, K) for `obs`."""
        obs = unpad_trajectories(obs, masks) if masks is not None and not self.is_recurrent else obs
        out = self.mlp(self.get_latent(obs, masks, hidden_state))
        if self.mask_key in obs.keys():
            out = apply_mask(out, obs[self.mask_key])
        return out

    def forward(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None,
                stochastic_output: bool = False) -> torch.Tensor:
        out = self.logits(obs, masks, hidden_state)
        if self.distribution is None:
            return out
        if stochastic_output:
            self.distribution.update(out)
            return self.distribution.sample()
        return self.distribution.deterministic_output(out)


class _ArgmaxOutput(nn.Module):
    """Exportable greedy head: logits (..., K) -> option index, float (..., 1)."""

    def forward(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return mlp_output.argmax(dim=-1, keepdim=True).to(mlp_output.dtype)
