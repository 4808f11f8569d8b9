"""One execution layer for embarrassingly parallel work (Monte Carlo chunks, design variants).

Work is cut into *chunks*, each carrying a few hundred to a few thousand solves and its own
seed from ``np.random.SeedSequence(seed).spawn(n_chunks)``, so a result depends only on the
seed and the chunk size, never on the number of workers. Workers are local processes
(``fork``) that build their model once (``initializer``) and then run many chunks.
"""

from __future__ import annotations

import multiprocessing as mp_
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["run_chunks", "chunk_seeds", "default_workers"]

_STATE: dict[str, Any] = {}


def default_workers() -> int:
    """All local cores (at least 1)."""
    return max(
        1,
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1),
    )


def chunk_seeds(
    seed: int | None, n_samples: int, chunk: int
) -> list[tuple[np.random.SeedSequence, int]]:
    """Split ``n_samples`` into chunks of at most ``chunk`` with independent seeds."""
    if n_samples <= 0 or chunk <= 0:
        raise ValueError(f"n_samples = {n_samples} and chunk = {chunk} must be positive")
    sizes = [chunk] * (n_samples // chunk)
    if n_samples % chunk:
        sizes.append(n_samples % chunk)
    seqs = np.random.SeedSequence(seed).spawn(len(sizes))
    return list(zip(seqs, sizes, strict=True))


def _init(initializer: Callable[..., Any], initargs: tuple) -> None:
    _STATE["context"] = initializer(*initargs)


def _call(fn: Callable[..., Any], args: tuple) -> Any:
    return fn(_STATE["context"], *args)


def run_chunks(
    fn: Callable[..., Any],
    chunks: Sequence[tuple],
    *,
    initializer: Callable[..., Any],
    initargs: tuple = (),
    workers: int | None = None,
    progress: bool = False,
    desc: str = "",
) -> list[Any]:
    """Run ``fn(context, *chunk)`` for every chunk, in chunk order.

    Args:
        fn: Module-level function (picklable) taking the worker context and a chunk.
        chunks: Arguments of each call.
        initializer: Builds the per-worker context (e.g. the model) from ``initargs``.
        workers: 1 runs in this process; ``None`` uses every local core.
        progress: Show a tqdm progress bar over chunks.
    """
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers = {workers} must be at least 1")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(chunks), desc=desc, unit="chunk", leave=False)
    try:
        if workers == 1 or len(chunks) == 1:
            ctx = initializer(*initargs)
            out = []
            for c in chunks:
                out.append(fn(ctx, *c))
                if bar is not None:
                    bar.update()
            return out
        ctx_mp = mp_.get_context("fork")
        with ctx_mp.Pool(
            min(workers, len(chunks)), initializer=_init, initargs=(initializer, initargs)
        ) as pool:
            results = [pool.apply_async(_call, (fn, c)) for c in chunks]
            out = []
            for r in results:
                out.append(r.get())
                if bar is not None:
                    bar.update()
            return out
    finally:
        if bar is not None:
            bar.close()
