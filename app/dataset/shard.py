"""Rendering one shard: its images (PNG bytes) and its rows of labels, in one process.

A process keeps one :class:`ShardRenderer` (its headless GL context, the faces and the units the spec
names), so a worker pays for those once and then only for frames. Everything a shard needs travels as
plain data (the spec document and a bundle of the files it names), so the same code runs in a local
worker and in a Ray task on another machine.
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facecore.controls import NAMES
from facecore.dataset import AU_NUMBERS, Item, Spec, draw, parse_spec, shard_items
from facecore.errors import MienError

F64 = NDArray[np.float64]

FAULT_ENV = "MIEN_DATASET_FAULT"


def file_refs(spec: Spec) -> list[str]:
    """The files a spec names (rigged faces, unit files), as written in the spec."""
    out = [f for f in spec.faces if f != "builtin"]
    for s in spec.sources:
        if s.kind == "unit":
            out += list(s.names)
    return out


def bundle(spec: Spec) -> dict[str, bytes]:
    """The bytes of every file the spec names, keyed as the spec names them (resolved against the spec's
    folder), so a worker elsewhere needs no shared file system. A missing file is one line naming it."""
    from facecore.yamlio import read_file_bytes

    base = Path(spec.path).parent
    out: dict[str, bytes] = {}
    for ref in file_refs(spec):
        p = Path(ref) if Path(ref).is_absolute() else base / ref
        if not p.is_file():
            raise MienError(f"{spec.path}: {ref}: no such file (relative paths are from the spec's folder)")
        out[ref] = read_file_bytes(p)
    return out


@dataclass
class ShardOutput:
    """A rendered shard: ``files`` name -> bytes (the PNGs and ``labels.parquet``), its row count."""

    shard: int
    files: dict[str, bytes]
    rows: int


class ShardRenderer:
    """Renders shards of one spec (see the module docstring)."""

    def __init__(self, doc: dict[str, Any], path: str, files: dict[str, bytes]) -> None:
        self.spec = parse_spec(doc, path)
        # The bundled files on disk (the loaders read paths); made only for a spec that names files, and
        # removed by close() or when the renderer is collected. (A worker killed outright, as Ray ends
        # its workers, leaves it: so a spec without files must make none; the tests' runs left dozens.)
        self._tmp = tempfile.TemporaryDirectory(prefix="mien-dataset-") if files else None
        self.files: dict[str, Path] = {}
        for ref, data in files.items():
            assert self._tmp is not None
            # one file per distinct content: two specs naming the same file share it
            p = Path(self._tmp.name) / hashlib.sha256(data).hexdigest()[:16] / Path(ref).name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
            self.files[ref] = p
        self._faces: dict[int, Any] = {}
        self._units: dict[tuple[str, str], Any] = {}
        self._fap: dict[int, Any] = {}
        self.fdps = self._fdp_union()

    # -- inputs --------------------------------------------------------------------------------------

    def face(self, k: int) -> Any:
        if k not in self._faces:
            import facecore as fc

            ref = self.spec.faces[k]
            self._faces[k] = fc.default_face() if ref == "builtin" else fc.load_face(self.files[ref])
        return self._faces[k]

    def _fdp_union(self) -> list[str]:
        from facecore.face import fdp_sort_key

        names: set[str] = set()
        for k in range(len(self.spec.faces)):
            names |= set(self.face(k).landmarks)
        return sorted(names, key=fdp_sort_key)

    def sample_unit(self, kind: str, name: str, u: float | None) -> tuple[F64, float]:
        from app.commands.compose import unit_arg
        from facecore.units import read_unit

        key = (kind, name)
        if key not in self._units:
            path = unit_arg(name) if kind == "preset" else self.files[name]
            if kind == "preset" and not Path(path).is_file():
                raise MienError(f"{self.spec.path}: states: preset {name!r} does not exist")
            self._units[key] = read_unit(path)[0]
        unit = self._units[key]
        t = float(unit.end) if u is None else float(unit.start + u * (unit.end - unit.start))
        return np.asarray(unit.sample(t), dtype=np.float64).reshape(-1), t

    def fap(self, k: int) -> Any:
        if k not in self._fap:
            from facecore.fap import FapMapping

            try:
                self._fap[k] = FapMapping(self.face(k))
            except MienError:
                self._fap[k] = None  # a face without the FAP units' points: FAP columns are NaN
        return self._fap[k]

    def close(self) -> None:
        """Remove the bundled files from disk (the faces and units already loaded stay usable)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # -- rendering -----------------------------------------------------------------------------------

    def camera(self, item: Item, face: Any) -> Any:
        from app.render.camera import Camera, framing_points

        yaw, pitch, fov, dist, region = item.camera
        w, h = self.spec.size
        cam = Camera.around(framing_points(face, region=region), yaw, pitch, w / h, fov_deg=fov)
        cam.distance *= dist
        return cam

    def render(self, shard: int) -> ShardOutput:
        """Render every image of ``shard`` and its label table (``labels.parquet``)."""
        from app.render.image import render_image
        from app.render.output import encode_png
        from facecore.deform import deform

        _fault(shard)
        spec = self.spec
        rows: list[dict[str, Any]] = []
        files: dict[str, bytes] = {}
        for i in shard_items(spec, shard):
            item = draw(spec, i, self.sample_unit)
            face = self.face(item.face)
            cam = self.camera(item, face)
            img = render_image(face, item.state, spec.size, camera=cam, supersample=spec.supersample,
                               key_light=item.light)
            name = f"{i:08d}.png"
            files[name] = encode_png(img)
            pos = deform(face, item.state)
            rows.append(self._row(item, face, cam, pos, f"shards/{shard:06d}/{name}", shard))
        files["labels.parquet"] = table_bytes(rows, self.fdps)
        return ShardOutput(shard, files, len(rows))

    def _row(self, item: Item, face: Any, cam: Any, pos: F64, file: str, shard: int) -> dict[str, Any]:
        row: dict[str, Any] = {"file": file, "index": item.index, "shard": shard,
                               "face": self.spec.faces[item.face], "source": item.source,
                               "mirrored": item.mirrored, "time": item.time}
        for n, v in zip(NAMES, item.state, strict=True):
            row[f"ctrl_{n}"] = float(v)
        for au, v in zip(AU_NUMBERS, item.au, strict=True):
            row[f"au_{au:02d}"] = float(v)
        fm = self.fap(item.face)
        faps = fm.encode(item.state[None])[0] if fm is not None else np.full(68, np.nan)
        for j, v in enumerate(faps):
            row[f"fap_{j + 1:02d}"] = float(v)
        pts: dict[str, F64] = {p: pos[face.landmarks[p]] for p in self.fdps if p in face.landmarks}
        xy = cam.project(np.array(list(pts.values())), self.spec.size) if pts else np.zeros((0, 2))
        xy_of: dict[str, F64] = dict(zip(pts, xy, strict=True))
        for p in self.fdps:
            p3 = pts.get(p, np.full(3, np.nan))
            p2 = xy_of.get(p, np.full(2, np.nan))
            row[f"fp2d_{p}_x"], row[f"fp2d_{p}_y"] = float(p2[0]), float(p2[1])
            row[f"fp3d_{p}_x"], row[f"fp3d_{p}_y"], row[f"fp3d_{p}_z"] = (float(x) for x in p3)
        for axis in ("yaw", "pitch", "roll"):
            row[f"head_{axis}"] = float(item.state[NAMES.index(f"head_{axis}")])
        eye = cam.eye()
        row.update({"cam_yaw": cam.yaw_deg, "cam_pitch": cam.pitch_deg, "cam_fov": cam.fov_deg,
                    "cam_distance": float(cam.distance), "cam_eye_x": float(eye[0]), "cam_eye_y": float(eye[1]),
                    "cam_eye_z": float(eye[2]), "cam_target_x": float(cam.target[0]),
                    "cam_target_y": float(cam.target[1]), "cam_target_z": float(cam.target[2]),
                    "light_yaw": item.light[0], "light_pitch": item.light[1], "light_intensity": item.light[2],
                    "width": self.spec.size[0], "height": self.spec.size[1]})
        return row


def columns(fdps: list[str]) -> list[tuple[str, str]]:
    """The label table's columns in order: (name, type) with type one of str, int, bool, float."""
    cols = [("file", "str"), ("index", "int"), ("shard", "int"), ("face", "str"), ("source", "str"),
            ("mirrored", "bool"), ("time", "float")]
    cols += [(f"ctrl_{n}", "float") for n in NAMES]
    cols += [(f"au_{n:02d}", "float") for n in AU_NUMBERS]
    cols += [(f"fap_{k:02d}", "float") for k in range(1, 69)]
    for k in fdps:
        cols += [(f"fp2d_{k}_x", "float"), (f"fp2d_{k}_y", "float")]
    for k in fdps:
        cols += [(f"fp3d_{k}_x", "float"), (f"fp3d_{k}_y", "float"), (f"fp3d_{k}_z", "float")]
    cols += [(f"head_{k}", "float") for k in ("yaw", "pitch", "roll")]
    cols += [(c, "float") for c in ("cam_yaw", "cam_pitch", "cam_fov", "cam_distance", "cam_eye_x", "cam_eye_y",
                                    "cam_eye_z", "cam_target_x", "cam_target_y", "cam_target_z", "light_yaw",
                                    "light_pitch", "light_intensity")]
    cols += [("width", "int"), ("height", "int")]
    return cols


def table_bytes(rows: list[dict[str, Any]], fdps: list[str]) -> bytes:
    """The rows as a Parquet file's bytes (columns in :func:`columns` order)."""
    import pyarrow as pa  # type: ignore[import-untyped]
    import pyarrow.parquet as pq  # type: ignore[import-untyped]

    types = {"str": pa.string(), "int": pa.int64(), "bool": pa.bool_(), "float": pa.float64()}
    cols = columns(fdps)
    fields = [pa.field(n, types[t]) for n, t in cols]
    order = sorted(rows, key=lambda r: int(r["index"]))
    arrays = [pa.array([r.get(n) for r in order], type=types[t]) for n, t in cols]
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def _fault(shard: int) -> None:
    """Test hook: ``MIEN_DATASET_FAULT=SHARD:MARKER`` makes the process rendering that shard die (as a
    killed worker does) the first time, creating MARKER so the retry goes through."""
    spec = os.environ.get(FAULT_ENV)
    if not spec:
        return
    k, _, marker = spec.partition(":")
    if k.strip() == str(shard) and marker and not os.path.exists(marker):
        Path(marker).write_text("died once\n")
        os._exit(17)
