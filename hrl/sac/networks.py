"""SAC networks: tanh-Gaussian actor, twin critics as one batched ensemble, polyak update, obs normalizer."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
import torch
from einops import rearrange
from torch import nn
from torch.nn import functional as F

#: Bounds of the actor's log standard deviation (nats), as in CleanRL/SB3.
LOG_STD_MIN: float = -5.0
LOG_STD_MAX: float = 2.0


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """Linear-ReLU stack: in_dim -> hidden... -> out_dim (no output activation)."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Tanh-squashed Gaussian policy pi_phi(a|s); actions lie in (-1, 1)^act_dim (Eq. 11)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.act_dim = act_dim
        # One output layer gives mean and raw log_std side by side: one GEMM instead of two.
        self.net = mlp(obs_dim, hidden, 2 * act_dim)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """obs (B, obs_dim) -> mean (B, act_dim), log_std (B, act_dim) in [LOG_STD_MIN, LOG_STD_MAX]."""
        # float(): under a bfloat16 autocast (`SACConfig.update_dtype`) the products are bfloat16, the rest float32
        mean, raw = self.net(obs).float().chunk(2, dim=-1)  # (B, 2a) -> (B, a), (B, a)
        # Soft clamp (CleanRL): a hard clamp would zero the gradient outside the bounds.
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(raw) + 1.0)
        return mean, log_std

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """The mode-like action tanh(mean), (B, act_dim)."""
        return torch.tanh(self(obs)[0])

    def sample(
        self, obs: torch.Tensor, generator: Optional[torch.Generator] = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterized sample a = tanh(mean + std * eps) (Eq. 7) and its log-density.

        Draws eps ~ N(0, I) of shape (B, act_dim) from generator. Returns action (B, act_dim) and
        log pi(a|s) (B,) in nats, including the tanh change of variables:
        log pi(a|s) = sum_i [log N(u_i; mean_i, std_i) - log(1 - tanh(u_i)^2)].
        """
        u, eps, log_std = self._draw(obs, generator)
        gauss = -0.5 * eps.pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)  # (u - mean) / std == eps
        # log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)): exact and stable, no epsilon (SAC paper App. C).
        log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
        return torch.tanh(u), (gauss - log_det).sum(-1)

    def sample_action(self, obs: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        """`sample`'s action alone (B, act_dim), from the same eps draw, without the log-density (acting)."""
        return torch.tanh(self._draw(obs, generator)[0])

    def _draw(self, obs: torch.Tensor, generator: Optional[torch.Generator]) -> tuple[torch.Tensor, ...]:
        """Pre-squash sample u = mean + std * eps, with eps ~ N(0, I) and log_std; each (B, act_dim)."""
        mean, log_std = self(obs)
        eps = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
        return mean + log_std.exp() * eps, eps, log_std


class EnsembleQ(nn.Module):
    """n critics Q_theta_k(s, a) evaluated as one batched network (n = 2 gives the twin Qs of Eq. 4/5).

    Weights are stacked per layer, (n, in, out); the first layer is one GEMM over the shared input and
    the others are batched matmuls, which is faster than n separate nn.Sequential critics.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], n: int = 2, layer_norm: bool = False) -> None:
        super().__init__()
        self.n = n
        #: LayerNorm (no affine) on every hidden pre-activation. It bounds how far the critic can
        #: extrapolate to actions the data lacks; without it, SAC trained on scripted demonstrations
        #: here drifted to Q = +60 with all rewards <= 1 (the RLPD finding, Ball et al. 2023).
        self.layer_norm = layer_norm
        dims = [obs_dim + act_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for d_in, d_out in zip(dims[:-1], dims[1:]):
            bound = 1.0 / math.sqrt(d_in)  # nn.Linear's default init, per member
            self.weights.append(nn.Parameter(torch.empty(n, d_in, d_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, d_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, act: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
        """obs (B, obs_dim), act (B, act_dim) -> Q values (n, B).

        detach_params=True gives Q values differentiable in act only: the actor loss (Eq. 7) can then
        share one backward pass with the critic loss without sending its gradient into theta.
        """
        ws = [w.detach() if detach_params else w for w in self.weights]
        bs = [b.detach() if detach_params else b for b in self.biases]
        x = torch.cat([obs, act], dim=-1)
        h = x @ rearrange(ws[0], "n i o -> i (n o)")
        h = rearrange(h, "b (n o) -> n b o", n=self.n) + bs[0]
        for w, b in zip(ws[1:], bs[1:]):
            if self.layer_norm:
                h = F.layer_norm(h, h.shape[-1:])
            h = torch.baddbmm(b, torch.relu(h), w)
        return rearrange(h, "n b 1 -> n b").float()  # float32 Q values under a bfloat16 autocast too


@torch.no_grad()
def polyak_update(online: nn.Module, target: nn.Module, tau: float) -> None:
    """Eq. 19: theta_bar <- tau * theta + (1 - tau) * theta_bar, for every parameter, in place."""
    tgt = list(target.parameters())
    src = list(online.parameters())
    torch._foreach_mul_(tgt, 1.0 - tau)
    torch._foreach_add_(tgt, torch._foreach_mul(src, tau))


class RunningMeanStd(nn.Module):
    """Running mean/variance of observations (Chan et al. parallel update), kept in float64 buffers."""

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8) -> None:
        super().__init__()
        self.clip, self.eps = clip, eps
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(dim, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor | np.ndarray) -> None:
        """Fold a batch x (N, dim) into the statistics.

        The arithmetic runs in NumPy, on views of the buffers on the CPU (copied back elsewhere): the
        trainer calls this once per env step with one row, where a dozen small torch ops cost ~0.4 ms
        and NumPy ~0.03 ms.
        """
        xs = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
        xs = xs.astype(np.float64, copy=False).reshape(-1, self.mean.numel())
        n = float(xs.shape[0])
        if n == 0:
            return
        bufs = (self.mean, self.var, self.count)
        on_cpu = self.mean.device.type == "cpu"
        mean, var, count = (b.cpu().numpy() for b in bufs)  # views of the buffers on the CPU
        b_mean, b_var = xs.mean(0), xs.var(0)
        total = float(count) + n
        delta = b_mean - mean
        m2 = var * float(count) + b_var * n + delta**2 * float(count) * n / total
        mean += delta * n / total
        var[...] = m2 / total
        count[...] = total
        if not on_cpu:
            for b, v in zip(bufs, (mean, var, count)):
                b.copy_(torch.from_numpy(v))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(x - mean) / sqrt(var + eps), clipped to [-clip, clip]; same shape and dtype as x."""
        std = torch.sqrt(self.var + self.eps).to(x.dtype)
        return torch.clamp((x - self.mean.to(x.dtype)) / std, -self.clip, self.clip)
