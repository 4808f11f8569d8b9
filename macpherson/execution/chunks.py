"""Chunks of independent work: their seeds and their results in chunk order.

A run of :func:`macpherson.execution.parallel.run_chunks` splits its samples into chunks of a
fixed size, each with its own child of ``SeedSequence(seed)``: the results do not depend on
the number of workers or the executor (only on the chunk size).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["ChunkResults", "chunk_seeds"]


def chunk_seeds(
    seed: int | None, n_samples: int, chunk: int
) -> list[tuple[np.random.SeedSequence, int]]:
    """Split ``n_samples`` into chunks of at most ``chunk`` with independent seeds.

    Returns:
        ``(SeedSequence, size)`` per chunk: the children of ``SeedSequence(seed)``.
    """
    if n_samples <= 0 or chunk <= 0:
        raise ValueError(f"n_samples = {n_samples} and chunk = {chunk} must be positive")
    sizes = [chunk] * (n_samples // chunk)
    if n_samples % chunk:
        sizes.append(n_samples % chunk)
    seqs = np.random.SeedSequence(seed).spawn(len(sizes))
    return list(zip(seqs, sizes, strict=True))


class ChunkResults(list):
    """The results of :func:`run_chunks`: a list in chunk order, with the run's account.

    Attributes:
        indices: Chunk index of each item (``0..n_chunks-1`` for a complete run).
        n_chunks: Chunks asked for.
        interrupted: The run was interrupted (``on_interrupt="partial"``): the list holds the
            chunks completed by then, still in chunk order.
        executor: ``"serial"``, ``"processes"`` or ``"dask"``.
        workers: Workers used (processes, or Dask workers at the start of the run).
        resubmitted: Chunks submitted again after a worker was lost.
        restarts: Local process pools rebuilt after a worker died.
        start_method: How the local worker processes started (``"processes"`` only).
    """

    def __init__(
        self,
        items: Sequence[Any] = (),
        *,
        indices: Sequence[int] = (),
        n_chunks: int = 0,
        interrupted: bool = False,
        executor: str = "serial",
        workers: int = 1,
        resubmitted: int = 0,
        restarts: int = 0,
        start_method: str | None = None,
    ):
        super().__init__(items)
        self.indices = tuple(indices)
        self.n_chunks = n_chunks
        self.interrupted = interrupted
        self.executor = executor
        self.workers = workers
        self.resubmitted = resubmitted
        self.restarts = restarts
        self.start_method = start_method

    @property
    def complete(self) -> bool:
        """Every chunk is here."""
        return len(self) == self.n_chunks
