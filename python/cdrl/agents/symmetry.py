"""The radar does not care which track slot holds a track: relabelling the N track slots by the
same permutation in a transition's observation, action and next observation gives another
transition the env could have produced (slot indices only say where a new track goes, which
does not enter the costs, the reward or λ). Training on randomly relabelled minibatches teaches
every slot of the network what slot 0, which holds the first track of every episode, would
otherwise learn alone.
"""

from __future__ import annotations

import torch


def permute_slot_blocks(x: torch.Tensor, perm: torch.Tensor, starts: tuple[int, ...]) -> torch.Tensor:
    """A copy of ``x`` (``(..., d)``) whose ``n``-wide blocks at column ``starts`` are reordered
    by ``perm`` (``(..., n)``): new column ``k`` of a block is old column ``perm[..., k]``."""
    out = x.clone()
    n = perm.shape[-1]
    for s in starts:
        out[..., s : s + n] = torch.gather(x[..., s : s + n], -1, perm)
    return out


def relabel_slots(perm: torch.Tensor, *blocks: tuple[torch.Tensor, tuple[int, ...]]) -> tuple[torch.Tensor, ...]:
    """One relabelling per transition (``perm``: ``(..., n)``, e.g. from
    :meth:`~cdrl.agents.population.MemberGenerators.permutations`), applied alike to every ``(tensor, starts)`` given
    (a transition's observation, action and next observation must move together)."""
    return tuple(permute_slot_blocks(x, perm, starts) for x, starts in blocks)
