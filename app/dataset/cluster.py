"""Shards as Ray tasks (``--ray ADDRESS``).

What is shipped to a task: the spec document and a bundle of the files it names (rigged faces, unit
files), put into Ray's object store once; each task builds its face (the built-in head is generated on the
worker from Mien's own code and cached there), renders one shard and returns its files as bytes, which
the driver writes atomically as they arrive — so the cluster needs no shared file system. A task whose
worker dies is retried by Ray (``max_retries``), so a lost machine costs its shards only.

Ray is an optional dependency (``pip install 'mien[dataset]'``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from facecore.errors import MienError

MAX_RETRIES = 3
_RENDERER: dict[str, Any] = {}


def _render_task(doc: dict[str, Any], spec_path: str, files: dict[str, bytes],
                 shard: int) -> tuple[int, dict[str, bytes], int]:
    """Ray task body: one renderer per worker process and spec (the GL context and faces are reused)."""
    import json

    from .shard import ShardRenderer

    key = json.dumps(doc, sort_keys=True, default=str)
    r = _RENDERER.get(key)
    if r is None:
        _RENDERER.clear()
        r = _RENDERER[key] = ShardRenderer(doc, spec_path, files)
    res = r.render(shard)
    return res.shard, res.files, res.rows


def connect(address: str) -> Any:
    """``ray`` connected to ``address`` ('local' starts a Ray on this machine; or 'auto', 'ray://host:port'),
    or the instance this process already started (tests start one with ``ray.init(num_cpus=2)``)."""
    try:
        import ray
    except ImportError:
        raise MienError("--ray needs Ray: pip install 'mien[dataset]' (or pip install ray)") from None
    if not ray.is_initialized():
        try:
            if address == "local":
                ray.init(include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
        except Exception as e:  # ConnectionError, ValueError, RuntimeError... from a bad address
            raise MienError(f"--ray {address}: cannot connect ({e.__class__.__name__}: {e})") from None
    return ray


def render_ray(address: str, doc: dict[str, Any], spec_path: str, files: dict[str, bytes], out: Path,
               shards: list[int], on_done: Any) -> dict[str, int]:
    """Render ``shards`` as Ray tasks; write each result as it arrives; ``on_done(shard, rows)``."""
    from .store import write_shard

    ray = connect(address)
    task = ray.remote(max_retries=MAX_RETRIES, num_cpus=1)(_render_task)
    doc_ref, files_ref = ray.put(doc), ray.put(files)
    pending = {task.remote(doc_ref, spec_path, files_ref, k): k for k in shards}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            k = pending.pop(ref)
            try:
                shard, data, rows = ray.get(ref)
            except Exception as e:  # the task failed for good (after Ray's retries)
                for other in pending:
                    ray.cancel(other)
                raise MienError(f"shard {k}: {e.__class__.__name__}: {str(e).splitlines()[0] if str(e) else ''}") \
                    from None
            write_shard(out, shard, data)
            on_done(shard, rows)
    return {"deaths": 0}
