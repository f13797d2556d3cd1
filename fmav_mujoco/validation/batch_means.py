"""Batch means: the standard error of a mean over a correlated sequence (here, the ensemble's ladder).

The hover ensemble's members are a ladder of rotation phases, and neighbouring members share
long-lived features of the wake, so the i.i.d. standard error of a mean over them can be too small.
Cut the sequence into consecutive blocks, average each block, and take the error of the grand mean
from the spread of the block means: close to the i.i.d. error when neighbours are independent,
larger when they correlate over a block's length or less (Flyvbjerg & Petersen 1989, J. Chem. Phys.
91, 461). Used on each pair's linearised contribution to an estimate (delta method), so that the
same block error applies to a ratio of means (:mod:`.hover_wake_ensemble`) and to a vector of
changes (:mod:`.mean_force_change`).
"""

from __future__ import annotations

import math

import numpy as np


def batch_standard_error(values: np.ndarray, block: int) -> np.ndarray | float:
    """Standard error of the mean of ``values`` along axis 0 by batch means over ``block``
    consecutive rows (a shorter last block dropped). ``values``: shape (n,) or (n, d), in the
    sequence's order, any units (the error has the same). Returns a float for 1-D input, else an
    array of d errors; nan (or an array of nan) below 2 blocks.

    Raises:
        ValueError: for a block that is not an integer >= 1, input of more than 2 dimensions, or
            values that are not finite.
    """
    if not (isinstance(block, (int, np.integer)) and not isinstance(block, bool) and block >= 1):
        raise ValueError(f"block {block!r} must be an integer >= 1 (rows)")
    x = np.asarray(values, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"values must be 1-D or 2-D (rows along the sequence), got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("values must be finite")
    n_b = x.shape[0] // block
    if n_b < 2:
        return math.nan if x.ndim == 1 else np.full(x.shape[1], math.nan)
    means = x[:n_b * block].reshape(n_b, block, *x.shape[1:]).mean(axis=1)
    se = means.std(axis=0, ddof=1) / math.sqrt(n_b)
    return float(se) if x.ndim == 1 else se
