"""Summary statistics shared by both scenarios' reports (ground floor: no imports).

Mean ± sd (sample standard deviation) for tables of episodes; mean ± se for
hide-and-seek's time to catch (the paper's convention).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def mean_sd(values: Sequence[float]) -> dict[str, float]:
    """Mean and sample standard deviation (0 for fewer than two values)."""
    n = len(values)
    if n == 0:
        return {"mean": 0.0, "sd": 0.0, "n": 0}
    mean = math.fsum(values) / n
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return {"mean": mean, "sd": sd, "n": n}


def mean_se(values: Sequence[float]) -> dict[str, float]:
    """Mean and standard error of the mean."""
    ms = mean_sd(values)
    n = ms["n"]
    return {"mean": ms["mean"], "se": ms["sd"] / math.sqrt(n) if n > 1 else 0.0, "n": n}
