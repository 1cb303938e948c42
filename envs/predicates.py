"""The termination predicates of the two reaching options: Eq. 20 (reach) and Eq. 21 (place)."""

from __future__ import annotations

import numpy as np

#: Eq. 20 thresholds on the per-axis squared error (m^2).
REACH_TOL_SQ: tuple[float, float, float] = (0.00015, 0.00015, 0.0002)
#: Eq. 21 threshold on the squared distance (m^2).
PLACE_TOL_SQ: float = 0.00085


def reach_done(p_ee: np.ndarray, p_pick: np.ndarray) -> bool:
    """Eq. 20: (x_ee - x_pick)^2 < 0.00015, (y_ee - y_pick)^2 < 0.00015 and (z_ee - z_pick)^2 < 0.0002 (m^2)."""
    d2 = (np.asarray(p_ee, dtype=np.float64) - np.asarray(p_pick, dtype=np.float64)) ** 2
    return bool(d2[0] < REACH_TOL_SQ[0] and d2[1] < REACH_TOL_SQ[1] and d2[2] < REACH_TOL_SQ[2])


def place_done(p_ee: np.ndarray, p_place: np.ndarray) -> bool:
    """Eq. 21: squared distance between P_ee and P_place below 0.00085 m^2."""
    d = np.asarray(p_ee, dtype=np.float64) - np.asarray(p_place, dtype=np.float64)
    return bool(d @ d < PLACE_TOL_SQ)
