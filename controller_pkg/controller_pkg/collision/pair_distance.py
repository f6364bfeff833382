"""Result of one distance query between two bodies."""

from dataclasses import dataclass

import numpy as np

from controller_pkg.fast_init import fast_init


@fast_init
@dataclass(frozen=True)
class PairDistance:
    """Result of one distance query.

    Attributes:
        distance: signed distance in [m] (negative when penetrating).
        p1: witness point on body 1 in the world frame, shape (3,).
        p2: witness point on body 2 in the world frame, shape (3,).
        normal: unit vector from body 1 to body 2, shape (3,).
    """

    distance: float
    p1: np.ndarray
    p2: np.ndarray
    normal: np.ndarray
