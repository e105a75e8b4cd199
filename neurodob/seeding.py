"""One way to turn a seed into random streams: ``numpy.random.SeedSequence``; None means 0."""
from __future__ import annotations

import numpy as np


def seed_sequence(seed: "int | np.random.SeedSequence | None") -> np.random.SeedSequence:
    """One integer (or an existing sequence, or None = 0) -> :class:`numpy.random.SeedSequence`.

    None maps to 0, never to fresh OS entropy: the same call always gives the same numbers."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(0 if seed is None else int(seed))
