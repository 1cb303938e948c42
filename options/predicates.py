"""Eq. 20 and Eq. 21 as the options' success predicates (defined once, in `envs.predicates`)."""

from envs.predicates import PLACE_TOL_SQ, REACH_TOL_SQ, place_done, reach_done

__all__ = ["PLACE_TOL_SQ", "REACH_TOL_SQ", "place_done", "reach_done"]
