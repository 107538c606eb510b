"""Chunked, resumable campaign runner on any :class:`concurrent.futures.Executor`.

A campaign is a pure function ``task(chunk) -> dict of arrays`` applied to the
rows of an initial-condition table (a dict of equal-length 1-D arrays).  The
table is cut into chunks; each chunk runs on an executor (default: a process
pool over all cores) and is saved as ``<out>/chunk_<i>.npz`` the moment it
finishes, so an interrupted campaign resumes from the chunks already on disk.
``<out>/manifest.json`` records what the chunks were computed with; resuming
with different settings is refused instead of silently mixing results.

Any standard executor works, e.g. a Dask cluster's
``distributed.Client(...).get_executor()``.  Scheduling is the executor's job.
"""
from __future__ import annotations

import hashlib
import json
import numbers
import os
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Callable

import numpy as np

MANIFEST = "manifest.json"


def split(table: dict, chunk_size: int) -> list[dict]:
    """Cut a table of equal-length 1-D arrays into consecutive row chunks."""
    if not isinstance(table, dict) or not table:
        raise ValueError("table must be a dict holding at least one column")
    n = _rows(table)
    chunk_size = _positive_int("chunk_size", chunk_size)
    edges = range(0, n, chunk_size)
    return [{k: np.asarray(v)[i:i + chunk_size] for k, v in table.items()} for i in edges]


def _positive_int(name: str, value, hi: int = 2**31) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or not 1 <= value <= hi:
        raise ValueError(f"{name} must be an integer in [1, {hi}], got {value!r}")
    return int(value)


def _rows(table: dict) -> int:
    sizes = {k: np.asarray(v).shape[0] if np.ndim(v) == 1 else -1 for k, v in table.items()}
    if len(set(sizes.values())) != 1 or -1 in sizes.values():
        raise ValueError(f"table columns must be 1-D arrays of one length, got sizes {sizes}")
    return next(iter(sizes.values()))


def run_chunked(task: Callable[[dict], dict], table: dict, *, chunk_size: int = 256,
                out_dir: str | os.PathLike | None = None, config: dict | None = None,
                executor: Executor | None = None, workers: int | None = None,
                resume: bool = True, desc: str = "campaign", progress: Callable | None = None,
                stats: dict | None = None) -> dict:
    """Run ``task`` over ``table`` in chunks; return the concatenated result columns.

    ``task`` must be picklable (a module-level function or a ``functools.partial``
    of one) for process or distributed executors.  ``executor``: any
    ``concurrent.futures.Executor`` (not shut down here); if None, a
    ``ProcessPoolExecutor(workers)`` is created (``workers=None`` = all cores),
    and ``workers=1`` runs in this process.  ``out_dir``: where chunks are saved
    (None = keep in memory only).  ``resume=False`` discards saved chunks.  ``stats``
    (a dict) receives ``loaded`` and ``computed`` chunk counts.  ``progress``: a bar
    factory ``progress(total=, initial=, desc=)`` returning an object with ``update(n)``
    and ``close()`` (``mdslip_core.cli.progress.bar`` draws tqdm bars); None = silent.

    Valid inputs (ValueError outside): ``table`` a non-empty dict of equal-length 1-D
    arrays (0 rows: the task runs once on the empty table); ``chunk_size`` an integer in
    [1, 2^31]; ``workers`` None or an integer in [1, 4096].
    """
    chunks = split(table, chunk_size)
    if _rows(table) == 0:  # no chunk: run the task once on the empty table for its columns
        return {k: np.asarray(v) for k, v in task(dict(table)).items()}
    if workers is not None:
        workers = _positive_int("workers", workers, 4096)
    config = {"config": config or {}, "chunk_size": int(chunk_size), "rows": _rows(table),
              "table": _table_digest(table)}
    out = _prepare(out_dir, config, resume) if out_dir is not None else None
    results: dict[int, dict] = {}
    if out is not None:
        results.update(_load_saved(out, len(chunks)))
    todo = [i for i in range(len(chunks)) if i not in results]
    if stats is not None:
        stats.update(loaded=len(results), computed=len(todo))
    bar = progress(total=len(chunks), initial=len(results), desc=desc) if progress else None
    try:
        for i, res in _execute(task, chunks, todo, executor, workers):
            res = {k: np.asarray(v) for k, v in res.items()}
            if out is not None:
                _save_chunk(out, i, res)
            results[i] = res
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return concat([results[i] for i in range(len(chunks))])


def _execute(task, chunks, todo, executor, workers):
    """Yield (chunk index, result) as chunks finish."""
    if not todo:
        return
    if executor is None and workers is not None and int(workers) < 1:
        raise ValueError(f"workers must be >= 1 (or None for all cores), got {workers!r}")
    if executor is None and workers == 1:
        for i in todo:
            yield i, task(chunks[i])
        return
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_one_engine_thread) if own \
        else executor
    try:
        futures = {pool.submit(task, chunks[i]): i for i in todo}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)


def _one_engine_thread():
    """Pool workers run the compiled engine on one thread each: the pool already spreads
    chunks over the cores (and balances them dynamically, which a static prange split of
    a chunk's very unequal hoppers would not)."""
    from mdslip_core.engine import api

    api.SERIAL = True


def concat(parts: list[dict]) -> dict:
    """Concatenate chunk results column by column (in chunk order)."""
    if not parts:
        return {}
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _table_digest(table: dict) -> str:
    h = hashlib.sha256()
    for k in sorted(table):
        h.update(k.encode())
        h.update(np.ascontiguousarray(table[k]).tobytes())
    return h.hexdigest()[:16]


def _prepare(out_dir, config: dict, resume: bool) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / MANIFEST
    if manifest.exists() and resume:
        saved = json.loads(manifest.read_text())
        if saved != json.loads(json.dumps(config, sort_keys=True, default=str)):
            raise ValueError(f"{out} holds chunks of a different campaign configuration; "
                             "use another output directory or resume=False (--no-resume)")
    else:
        for old in out.glob("chunk_*.npz"):
            old.unlink()
        manifest.write_text(json.dumps(config, sort_keys=True, default=str, indent=1))
    return out


def _chunk_path(out: Path, i: int) -> Path:
    return out / f"chunk_{i:05d}.npz"


def _save_chunk(out: Path, i: int, res: dict) -> None:
    tmp = out / f".chunk_{i:05d}.tmp.npz"
    np.savez(tmp, **res)
    os.replace(tmp, _chunk_path(out, i))  # atomic: a chunk on disk is always complete


def _load_saved(out: Path, n: int) -> dict:
    saved = {}
    for i in range(n):
        p = _chunk_path(out, i)
        if p.exists():
            with np.load(p) as data:
                saved[i] = {k: data[k] for k in data.files}
    return saved

