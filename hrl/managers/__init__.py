"""Managers that choose which option runs next."""

from hrl.managers.base import Manager
from hrl.managers.fixed import FixedManager

__all__ = ["FixedManager", "Manager"]
