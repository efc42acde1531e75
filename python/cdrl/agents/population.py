"""What makes K agents trained in one process independent: their seeds, their random
generators and their replay buffers.

* **Seeds.** A member's base seed ``s`` (what ``--seeds 0-9`` lists) is expanded by
  ``numpy.random.SeedSequence(s)`` into the seed of its envs and the seed of its torch
  generator, so adjacent base seeds share no stream (``SeedSequence`` hashes its entropy; plain
  ``s`` and ``s + 1`` would give correlated PCG states).
* **Generators.** Every random draw of member k (warm-up splits, exploration noise, ε-greedy,
  replay indices, slot relabelling) comes from member k's own ``torch.Generator``, drawn in the
  same order whatever the other members do. Changing one member's seed therefore changes
  nothing for the others.
* **Replay.** One preallocated ``(K, capacity, ...)`` tensor per field; each member has its own
  write position and size, and a batch holds ``batch_size`` transitions of each member.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import torch

T = TypeVar("T")


@dataclass(frozen=True)
class MemberSeeds:
    """The seeds one base seed expands to (all derived by ``SeedSequence``)."""

    base: int
    """The seed the user named."""
    env: int
    """Base seed of the member's envs (env j draws from stream ``(env, j)``)."""
    init: int
    """Seed of torch's global generator while the member's networks are initialised."""
    torch: int
    """Seed of the member's own torch generator (every draw of its training loop)."""


def member_seeds(base: int) -> MemberSeeds:
    """Expands a non-negative base seed (see the module docs)."""
    if not isinstance(base, (int, np.integer)) or isinstance(base, bool) or base < 0:
        raise ValueError(f"a seed must be a non-negative integer, got {base!r}")
    env, init, gen = np.random.SeedSequence(int(base)).generate_state(3, np.uint64).tolist()
    # Halved: torch's manual_seed wants a value below 2**63.
    return MemberSeeds(int(base), int(env), int(init) >> 1, int(gen) >> 1)


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"3"`` or ``"0,2,5-7"`` → the listed non-negative seeds, in order, no repeats."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            first, last = (int(lo), int(hi)) if sep else (int(part), int(part))
        except ValueError:
            raise ValueError(f"seeds must look like 0-9 or 0,2,5-7, got {text!r}") from None
        if first < 0 or last < first:
            raise ValueError(f"bad seed range {part!r} in {text!r}: need 0 <= first <= last")
        seeds.extend(s for s in range(first, last + 1) if s not in seeds)
    return seeds


class MemberGenerators:
    """One ``torch.Generator`` per member, of ``device`` (``agents.device``: on a GPU, CUDA's,
    whose streams are not the CPU's); every method returns a ``(K, *shape)`` draw on that
    device whose slice k comes from member k's generator alone."""

    def __init__(self, members: Sequence[MemberSeeds], device: str | torch.device = "cpu") -> None:
        self.device = torch.device(device)
        self.generators = [torch.Generator(self.device).manual_seed(m.torch) for m in members]

    def __len__(self) -> int:
        return len(self.generators)

    def uniform(self, *shape: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        return torch.stack([torch.rand(shape, generator=g, dtype=dtype, device=self.device) for g in self.generators])

    def normal(self, *shape: int) -> torch.Tensor:
        return torch.stack([torch.randn(shape, generator=g, device=self.device) for g in self.generators])

    def exponential(self, *shape: int) -> torch.Tensor:
        return torch.stack([torch.empty(shape, device=self.device).exponential_(generator=g) for g in self.generators])

    def permutations(self, count: int, n: int) -> torch.Tensor:
        """``(K, count, n)`` independent uniform permutations of ``range(n)``."""
        return torch.argsort(self.uniform(count, n), dim=-1)

    def get_state(self, k: int) -> torch.Tensor:
        return self.generators[k].get_state()

    def set_state(self, k: int, state: torch.Tensor) -> None:
        """Restores member ``k``'s generator; ``ValueError`` for the state of another device's
        generator (a run resumes on the device type it was trained on)."""
        if state.numel() != self.generators[k].get_state().numel():
            raise ValueError(
                f"this checkpoint's random generator is not a {self.device.type} one: "
                "resume the run with the --device it was trained on"
            )
        self.generators[k].set_state(state)


class PopulationReplay:
    """K uniform replay ring buffers in one set of tensors.

    ``fields`` maps a name to its per-transition shape and dtype. :meth:`add` takes, per field,
    a ``(K, C, ...)`` tensor and a ``(K, C)`` mask of the entries to keep (members may keep
    different counts); :meth:`sample` draws ``batch_size`` stored transitions per member. The
    tensors, and those given, live on ``device``.
    """

    def __init__(
        self,
        members: int,
        capacity: int,
        fields: dict[str, tuple[tuple[int, ...], torch.dtype]],
        device: str | torch.device = "cpu",
    ) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        self.members, self.capacity = int(members), int(capacity)
        at = torch.device(device)
        # Each member's buffer has one row more than its capacity, row `capacity`, where the
        # entries not kept are written: never sampled, it lets every step write all its entries
        # with one index_copy_ per field instead of selecting the kept ones by a boolean mask (a
        # mask costs three indexing ops per field, and on a GPU a wait for the device to count).
        self._storage = {
            name: torch.zeros((members, capacity + 1, *shape), dtype=dtype, device=at) for name, (shape, dtype) in fields.items()
        }
        self.data = {name: t[:, :capacity] for name, t in self._storage.items()}
        """Each field's stored transitions, ``(K, capacity, ...)`` views of the buffers."""
        self.position = torch.zeros(members, dtype=torch.long, device=at)
        self.size = torch.zeros(members, dtype=torch.long, device=at)
        self._rows = torch.arange(members, device=at)
        self._offsets = self._rows[:, None] * (self.capacity + 1)
        self._filled = False

    def add(self, keep: torch.Tensor, **values: torch.Tensor) -> None:
        """Appends the entries where ``keep`` (``(K, C)`` bool) is true, in order, per member."""
        count = keep.sum(dim=1)
        offset = torch.cumsum(keep, dim=1) - 1
        slot = torch.where(keep, (self.position[:, None] + offset) % self.capacity, self.capacity)
        flat = (slot + self._offsets).view(-1)
        for name, v in values.items():
            buffer = self._storage[name]
            row = buffer.shape[2:]
            buffer.view(-1, *row).index_copy_(0, flat, v.reshape(-1, *row).to(buffer.dtype))
        self.position = (self.position + count) % self.capacity
        self.size = torch.clamp(self.size + count, max=self.capacity)

    def sample(self, uniform: torch.Tensor, empty_ok: bool = False) -> dict[str, torch.Tensor]:
        """The stored transitions at ``floor(uniform · size)`` (``uniform``: ``(K, B)`` float64
        draws on [0, 1) from the members' generators), as ``(K, B, ...)`` tensors. A member with
        nothing stored is an error, or with ``empty_ok`` gets its buffer's first (zero) rows, for
        a caller that masks that member out."""
        if not empty_ok and self.any_empty():
            raise ValueError("cannot sample from an empty replay buffer")
        size = self.size[:, None]
        idx = torch.minimum((uniform * size).long(), (size - 1).clamp(min=0))
        # Member k's row i is row k·(capacity + 1) + i of the flattened buffer: one index_select
        # per field is the same gather as ``d[rows, idx]`` at half the dispatch cost.
        flat = (idx + self._offsets).view(-1)
        out = {}
        for name, d in self._storage.items():
            row = d.shape[2:]
            out[name] = d.view(-1, *row).index_select(0, flat).view(*idx.shape, *row)
        return out

    def any_empty(self) -> bool:
        """Whether some member has stored nothing yet. A buffer never empties, so once every
        member holds a transition the sizes are not read again (on a GPU, each read waits for
        the device)."""
        if not self._filled:
            self._filled = not bool((self.size == 0).any())
        return not self._filled

    def __len__(self) -> int:
        return int(self.size.min())


def build_members(members: Sequence[MemberSeeds], make: Callable[[], T]) -> list[T]:
    """``make()`` once per member under torch's global seed ``member.init`` (layers initialise
    from the global generator), restoring the global generator's state afterwards."""
    saved = torch.get_rng_state()
    try:
        out = []
        for m in members:
            torch.manual_seed(m.init)
            out.append(make())
        return out
    finally:
        torch.set_rng_state(saved)
