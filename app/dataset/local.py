"""Shards on local worker processes, each with its own headless GL context.

Why not ``multiprocessing.Pool`` / ``ProcessPoolExecutor``: when one of their workers dies the whole pool
is broken and every shard in flight is lost. Here the parent owns N plain processes (spawned: a GL context
does not survive a fork), hands each one shard at a time over a pipe and watches the processes themselves;
a worker that dies loses only the shard it had, which goes back in the queue (up to :data:`MAX_TRIES`
times), and a fresh worker takes its place. Workers write their shards themselves (atomically, see
:mod:`.store`) and report the row count.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from collections import deque
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from facecore.errors import MienError

MAX_TRIES = 3


def _worker(conn: Connection, doc: dict[str, Any], spec_path: str, files: dict[str, bytes], out: str) -> None:
    from .shard import ShardRenderer
    from .store import write_shard

    renderer = ShardRenderer(doc, spec_path, files)
    try:
        while True:
            shard = conn.recv()
            if shard is None:
                return
            try:
                res = renderer.render(int(shard))
                write_shard(Path(out), res.shard, res.files)
                conn.send(("done", res.shard, res.rows))
            except Exception as e:  # a real error (not a crash): report it, the parent stops the run
                conn.send(("error", int(shard), f"{e.__class__.__name__}: {e}" if not isinstance(e, MienError)
                           else str(e)))
    finally:
        renderer.close()


def render_in_process(doc: dict[str, Any], spec_path: str, files: dict[str, bytes], out: Path,
                      shards: list[int], on_done: Any) -> None:
    """Every shard in this process, one after another (``--workers 1``'s baseline in the benchmark)."""
    from .shard import ShardRenderer
    from .store import write_shard

    renderer = ShardRenderer(doc, spec_path, files)
    try:
        for k in shards:
            res = renderer.render(k)
            write_shard(out, res.shard, res.files)
            on_done(res.shard, res.rows)
    finally:
        renderer.close()


def render_local(doc: dict[str, Any], spec_path: str, files: dict[str, bytes], out: Path, shards: list[int],
                 workers: int, on_done: Any) -> dict[str, int]:
    """Render ``shards`` on ``workers`` processes; ``on_done(shard, rows)`` as each lands. Returns how many
    workers died (``{"deaths": n}``) — each death cost only its shard, which was redone."""
    ctx = mp.get_context("spawn")
    queue = deque(shards)
    tries = {k: 0 for k in shards}
    procs: dict[Connection, tuple[Any, int | None]] = {}  # parent end -> (process, shard it has)
    deaths = 0

    def start() -> None:
        parent, child = ctx.Pipe()
        p = ctx.Process(target=_worker, args=(child, doc, spec_path, files, str(out)), daemon=True)
        p.start()
        child.close()
        procs[parent] = (p, None)

    def give(conn: Connection) -> None:
        p, _ = procs[conn]
        if queue:
            k = queue.popleft()
            tries[k] += 1
            conn.send(k)
            procs[conn] = (p, k)
        else:
            conn.send(None)
            procs[conn] = (p, None)

    for _ in range(max(1, min(workers, len(shards)))):
        start()
    for conn in list(procs):
        give(conn)
    try:
        while any(k is not None for _, k in procs.values()):
            ready = wait(list(procs) + [p.sentinel for p, _ in procs.values()])
            for conn in [c for c in list(procs) if c in ready or procs[c][0].sentinel in ready]:
                p, k = procs[conn]
                msg = None
                if conn.poll():
                    try:
                        msg = conn.recv()
                    except (EOFError, OSError):
                        msg = None
                if msg is not None and msg[0] == "done":
                    on_done(msg[1], msg[2])
                    give(conn)
                    continue
                if msg is not None and msg[0] == "error":
                    raise MienError(f"shard {msg[1]}: {msg[2]}")
                if p.is_alive():
                    continue
                # the worker died with a shard in hand: that shard goes back, a new worker takes over
                del procs[conn]
                conn.close()
                if k is not None:
                    deaths += 1
                    if tries[k] >= MAX_TRIES:
                        raise MienError(f"shard {k}: its worker died {tries[k]} times (exit code {p.exitcode})")
                    queue.appendleft(k)
                    start()
                    give(list(procs)[-1])
    finally:
        for conn in procs:
            with contextlib.suppress(OSError, ValueError):  # a worker that is gone already
                conn.send(None)
        for p, _ in procs.values():
            p.join(timeout=10)
            if p.is_alive():
                p.kill()
    return {"deaths": deaths}
