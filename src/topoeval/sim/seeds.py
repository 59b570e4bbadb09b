"""Independent random streams drawn from one seed, so adding noise to one part of a run never
shifts the random numbers of another."""

from __future__ import annotations

import numpy as np

STREAM_ODOMETRY = 1
STREAM_SENSOR = 2


def rng_stream(seed: int, which: int) -> np.random.Generator:
    """The generator of stream `which` (STREAM_ODOMETRY, STREAM_SENSOR) of `seed`."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(which,)))
