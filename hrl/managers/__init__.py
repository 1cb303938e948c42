"""Managers that choose which option runs next."""

from hrl.managers.base import Manager
from hrl.managers.fixed import FixedManager
from hrl.managers.retry import RetryManager

__all__ = ["FixedManager", "Manager", "RetryManager"]
