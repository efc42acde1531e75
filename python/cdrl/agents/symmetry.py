"""The radar does not care which slot holds a track: relabelling the N track slots by the same
permutation in a transition's observation, action and next observation gives another
transition the env could have produced (slot indices only say where a new track goes, which
does not enter the costs, the reward or λ). Training on randomly relabelled minibatches teaches
every slot of the network what slot 0, which holds the first track of every episode, would
otherwise learn alone.
"""

from __future__ import annotations

import numpy as np


def random_permutations(rng: np.random.Generator, count: int, n: int) -> np.ndarray:
    """``count`` independent uniform permutations of ``range(n)``, shape ``(count, n)``."""
    return np.argsort(rng.random((count, n)), axis=1)


def permute_slot_blocks(x: np.ndarray, perm: np.ndarray, starts: tuple[int, ...]) -> np.ndarray:
    """A copy of ``x`` (``(count, d)``) whose ``n``-wide blocks at column ``starts`` are
    reordered by ``perm`` (``(count, n)``): new column ``k`` of a block is old column ``perm[k]``."""
    out = x.copy()
    n = perm.shape[1]
    for s in starts:
        out[:, s : s + n] = np.take_along_axis(x[:, s : s + n], perm, axis=1)
    return out


def relabel_slots(rng: np.random.Generator, n: int, *blocks: tuple[np.ndarray, tuple[int, ...]]) -> tuple[np.ndarray, ...]:
    """One random relabelling per transition, applied alike to every ``(array, starts)`` given
    (a transition's observation, action and next observation must move together)."""
    perm = random_permutations(rng, len(blocks[0][0]), n)
    return tuple(permute_slot_blocks(x, perm, starts) for x, starts in blocks)
