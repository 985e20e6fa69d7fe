"""``mien track VIDEO|FOLDER -o UNIT.yaml``: performance capture, a face on video becomes a motion unit.

    mien track VIDEO|FOLDER -o UNIT.yaml [--face FACE.yaml] [--fps N] [--neutral auto|SECONDS]
               [--start S] [--end S] [--fov DEG] [--segment DIR]
    mien track --camera N [--seconds S] -o UNIT.yaml ...     (a live take from a webcam, then tracked)

MediaPipe Face Mesh follows the face through the frames (one worker process in the landmarks
environment, ``MIEN_LANDMARK_PYTHON``); per frame the head pose comes from a rigid fit of stable points,
the pose is taken out, each feature point's displacement from the performer's neutral is carried in FAP
units onto the rig's feature points and the teach solver finds the 39 controls (docs/track.md). Frames
without a face are bridged and counted. The unit records where it came from (``provenance.track``).
"""

from __future__ import annotations

import argparse
import math
import time

from app.commands._options import fps, number


def _neutral(text: str) -> float | None:
    if text.strip().lower() == "auto":
        return None
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 'auto' or a time in seconds") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"{text!r}: expected 'auto' or a time in seconds >= 0")
    return v


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("track", help="track a face in a video (or image folder) into a motion unit")
    p.add_argument("video", metavar="VIDEO|FOLDER", nargs="?", default=None,
                   help="a video file, or a folder of images in name order (or --camera)")
    p.add_argument("--camera", type=int, default=None, metavar="N",
                   help="record a take from camera N (0: the first webcam) and track it, instead of VIDEO")
    p.add_argument("--seconds", type=number(0.1, 600.0, what="seconds"), default=10.0, metavar="S",
                   help="with --camera: how long the take is (default 10)")
    p.add_argument("-o", "--output", required=True, metavar="UNIT.yaml", help="the unit file to write")
    p.add_argument("--face", metavar="FACE.yaml", help="the rigged face to solve on (default: the built-in head)")
    p.add_argument("--fps", type=fps(240.0), default=None,
                   help="frames per second to track (default: every frame of a video; 25 for a folder)")
    p.add_argument("--neutral", type=_neutral, default=None, metavar="auto|SECONDS",
                   help="the performer's neutral face: picked as the most relaxed stretch (auto, default) "
                        "or the 0.4 s from this time on")
    p.add_argument("--start", type=number(0.0, 1e6, what="seconds"), default=0.0, metavar="S",
                   help="track from this time (seconds, default 0)")
    p.add_argument("--end", type=number(0.0, 1e6, what="seconds"), default=None, metavar="S",
                   help="track up to this time (seconds, default the end)")
    p.add_argument("--fov", type=number(5.0, 150.0, what="degrees"), default=None, metavar="DEG",
                   help="the camera's vertical field of view, for the head angles (default 50, a webcam's)")
    p.add_argument("--segment", metavar="DIR", help="also split the unit where it comes to rest, into DIR")
    p.add_argument("--name", help="the unit's name (default: the video's file name)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.commands.compose import check_name
    from app.render.output import resolve_face
    from app.track.pipeline import DEFAULT_FOV_DEG, track
    from facecore.errors import MienError
    from facecore.units import save_unit
    from facecore.yamlio import check_output_folder, check_output_path

    if (args.video is None) == (args.camera is None):
        raise MienError("give a VIDEO (or an image FOLDER) or --camera N, not both" if args.video is not None
                        else "give a VIDEO (or an image FOLDER) to track, or --camera N to record one")
    if args.end is not None and not args.end > args.start:
        raise MienError(f"--end {args.end:g} must be after --start {args.start:g}")
    if args.camera is not None:
        from app.track.stream import camera_reason

        reason = camera_reason(args.camera)
        if reason is not None:  # before anything else is read or written
            raise MienError(reason)
    check_output_path(args.output)
    seg_dir = check_output_folder(args.segment) if args.segment else None
    check_name(args.name)
    face = resolve_face(args.face)
    t0 = time.perf_counter()
    if args.camera is not None:
        import tempfile

        from app.track.pipeline import track_camera

        print(f"camera {args.camera}: recording {args.seconds:g} s (start with a relaxed face, looking into the "
              f"lens)", flush=True)
        with tempfile.TemporaryDirectory(prefix="mien-camera-") as tmp:
            res = track_camera(args.camera, face, args.seconds, folder=tmp, neutral=args.neutral, name=args.name,
                               fov_deg=args.fov or DEFAULT_FOV_DEG)
    else:
        res = track(args.video, face, fps=args.fps, start=args.start, end=args.end, neutral=args.neutral,
                    name=args.name, fov_deg=args.fov or DEFAULT_FOV_DEG)
    wall = time.perf_counter() - t0
    u = res.unit
    n = len(res.times)
    parts = []
    if seg_dir is not None:
        import re

        from facecore.segment import segment
        from facecore.yamlio import OutputSet

        parts = segment(u, name=u.name)
        names = [re.sub(r"[^A-Za-z0-9_.-]+", "_", p.name)[:200] + ".yaml" for p in parts]
        for p in parts:
            p.provenance = {**(p.provenance or {}), "track": (u.provenance or {}).get("track")}
        with OutputSet(seg_dir, names) as files:
            for p, name in zip(parts, names, strict=True):
                save_unit(p, files.path(name))
    save_unit(u, args.output)
    a, b = res.neutral
    how = "auto" if args.neutral is None else "given"
    print(f"{args.output}: unit {u.name!r}, {n} frames at {res.unit.provenance['track']['fps']:g} fps "  # type: ignore[index]
          f"({u.start:g}..{u.end:.3f} s); face found in {n - res.bridged}, bridged {res.bridged}; "
          f"neutral {a:.2f}..{b:.2f} s ({how}); {n / max(wall, 1e-9):.1f} frames/s end to end")
    if seg_dir is not None:
        print(f"{len(parts)} segment(s) in {seg_dir}")
    return 0
