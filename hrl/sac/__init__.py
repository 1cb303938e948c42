"""Soft actor-critic (paper Sec. 3.2, 4.2): config, networks, replay buffer and agent for the option reachers."""

from hrl.sac.agent import NonFiniteLossError, SACAgent
from hrl.sac.buffer import ReplayBatch, ReplayBuffer
from hrl.sac.config import SACConfig
from hrl.sac.networks import LOG_STD_MAX, LOG_STD_MIN, Actor, EnsembleQ, RunningMeanStd, polyak_update

__all__ = [
    "LOG_STD_MAX",
    "LOG_STD_MIN",
    "Actor",
    "EnsembleQ",
    "NonFiniteLossError",
    "ReplayBatch",
    "ReplayBuffer",
    "RunningMeanStd",
    "SACAgent",
    "SACConfig",
    "polyak_update",
]
