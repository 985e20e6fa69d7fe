"""A dataset on disk: shards written atomically, verified for ``--resume``, merged into one table.

Layout of OUT/::

    shards/000003/00000096.png ...   a shard's images
    shards/000003/labels.parquet     its rows
    shards/000003/manifest.json      every file's size and sha256, written last
    labels.parquet                   all rows, by image number (written when every shard is there)
    dataset.yaml                     the spec, Mien's version, the row count, the table's checksum

A shard is rendered into ``shards/.tmp-000003-<pid>/`` and renamed into place in one step, so a shard
folder either is complete or does not exist; a crash leaves at most a ``.tmp-*`` folder, which the next
run removes. A shard counts as done when its manifest matches its files.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

from facecore.dataset import Spec
from facecore.errors import MienError
from facecore.yamlio import atomic_write_bytes, atomic_write_text, dump_yaml

INFO_SCHEMA = "mien/dataset-info@1"


def shard_dir(out: Path, shard: int) -> Path:
    return out / "shards" / f"{shard:06d}"


def write_shard(out: Path, shard: int, files: dict[str, bytes]) -> None:
    """Write a shard's files and manifest into a temporary folder, then rename it into place."""
    final = shard_dir(out, shard)
    tmp = out / "shards" / f".tmp-{shard:06d}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    manifest = {}
    for name, data in sorted(files.items()):
        (tmp / name).write_bytes(data)
        manifest[name] = {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    with open(tmp / "manifest.json", "w") as f:
        json.dump(manifest, f, indent=0, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    if final.exists():  # a stale, unverified shard being redone
        shutil.rmtree(final)
    os.replace(tmp, final)


def verify_shard(out: Path, shard: int, rows: int, deep: bool = False) -> bool:
    """Whether the shard is complete: its manifest lists ``rows`` images and a table, and every file has
    the recorded size (and, with ``deep``, the recorded sha256)."""
    d = shard_dir(out, shard)
    try:
        manifest = json.loads((d / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    if "labels.parquet" not in manifest or sum(n.endswith(".png") for n in manifest) != rows:
        return False
    for name, meta in manifest.items():
        p = d / name
        try:
            if p.stat().st_size != meta["bytes"]:
                return False
            if deep and hashlib.sha256(p.read_bytes()).hexdigest() != meta["sha256"]:
                return False
        except (OSError, KeyError, TypeError):
            return False
    return True


def prepare(out: Path, spec: Spec, resume: bool) -> None:
    """Make OUT/ ready: new (or empty), or, with ``resume``, a dataset of the same spec (its temporary
    folders removed). Anything else is an error that leaves OUT/ alone."""
    marker = out / "spec.json"
    doc = json.dumps(spec.doc, sort_keys=True, default=str)
    if out.exists() and not out.is_dir():
        raise MienError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not resume:
            raise MienError(f"{out}: the folder is not empty; give --resume to finish a dataset there, or "
                            f"another folder")
        if not marker.is_file() or marker.read_text() != doc:
            raise MienError(f"{out}: --resume: the folder holds another dataset (its spec.json differs "
                            f"from {spec.path})")
    (out / "shards").mkdir(parents=True, exist_ok=True)
    for tmp in (out / "shards").glob(".tmp-*"):
        shutil.rmtree(tmp, ignore_errors=True)
    if not marker.is_file():
        atomic_write_text(marker, doc)


def table_checksum(table: Any) -> str:
    """sha256 of the table's content (its Arrow IPC stream): the same rows give the same sum whatever
    wrote the Parquet file."""
    import pyarrow as pa  # type: ignore[import-untyped]

    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as w:
        w.write_table(table)
    return hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest()


def merge(out: Path, spec: Spec) -> tuple[int, str]:
    """Concatenate the shards' tables into OUT/labels.parquet and write OUT/dataset.yaml; (rows, checksum)."""
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq  # type: ignore[import-untyped]

    from facecore import __version__

    tables = [pq.read_table(shard_dir(out, k) / "labels.parquet") for k in range(spec.n_shards)]
    table = pa.concat_tables(tables).combine_chunks()
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(out / "labels.parquet", buf.getvalue())
    digest = table_checksum(table)
    info = {"schema": INFO_SCHEMA, "mien_version": __version__, "rows": table.num_rows,
            "shards": spec.n_shards, "table": "labels.parquet", "table_sha256": digest,
            "columns": table.schema.names, "spec": spec.doc}
    atomic_write_text(out / "dataset.yaml", dump_yaml(info))
    return table.num_rows, digest
