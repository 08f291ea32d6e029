"""Video texture throughput at 640x360: frames decoded (PyAV worker thread) and uploaded to a GL
texture per second, against the ffmpeg CLI decoding the same file to ``-f null`` in the same run.

The file: 300 frames of ``testsrc2`` at 640x360, H.264 (x264 ``medium``, yuv420p), made with the
ffmpeg CLI into a temporary folder. kinema: ``kinema.render.animtex.VideoTexture.update(t,
wait=True)`` for every frame in order (exact frames, as offline rendering asks), then
``ctx.finish()``; the decoder converts to RGBA and the GL thread uploads each frame into the
back texture (double buffering). ffmpeg: ``ffmpeg -i FILE -f null -`` (decode only, no colour
conversion, no upload), timed by its own ``-benchmark`` ``rtime`` (process start-up left out). Both with the same decoder threads: one (``-threads 1`` / ``thread_count
= 1``: the figures a single core gives, the machine being shared) and FFmpeg's automatic choice.
CPU time per frame (all threads; ffmpeg's ``utime + stime``) is reported too: on a shared
machine it moves much less than wall time. A third figure is PyAV decoding alone (same library and threads, no conversion, no upload).
Repetitions alternate between the sides; each figure is the best repetition.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from .common import Result

NAME = "video_texture"
SIZE = (640, 360)
FRAMES = 300


def make_file(folder: Path, frames: int) -> Path:
    path = folder / "testsrc2_640x360.mp4"
    subprocess.run(["ffmpeg", "-v", "error", "-y", "-f", "lavfi", "-i", f"testsrc2=size={SIZE[0]}x{SIZE[1]}:rate=30",
                    "-frames:v", str(frames), "-c:v", "libx264", "-preset", "medium", "-pix_fmt", "yuv420p", str(path)], check=True)
    return path


def ffmpeg_fps(path: Path, frames: int, threads: int) -> tuple[float, float]:
    """ffmpeg's own ``-benchmark`` figures: frames per second of real time (its process start-up
    not counted) and CPU milliseconds (user + system) per frame."""
    r = subprocess.run(["ffmpeg", "-hide_banner", "-nostats", "-benchmark", "-threads", str(threads), "-i", str(path),
                        "-f", "null", "-"], check=True, capture_output=True, text=True)
    m = re.search(r"utime=([0-9.]+)s stime=([0-9.]+)s rtime=([0-9.]+)s", r.stderr)
    if m is None:
        raise RuntimeError(f"no -benchmark line from ffmpeg: {r.stderr[-300:]}")
    u, st, rt = (float(x) for x in m.groups())
    return frames / rt, (u + st) / frames * 1e3


def pyav_fps(path: Path, frames: int, threads: int) -> float:
    """PyAV decoding alone (no conversion, no upload, one thread): what kinema's pipeline adds to."""
    import av

    t0 = time.perf_counter()
    with av.open(str(path)) as c:
        st = c.streams.video[0]
        st.thread_type = "AUTO"
        if threads:
            st.codec_context.thread_count = threads
        n = sum(1 for _ in c.decode(st))
    assert n == frames
    return frames / (time.perf_counter() - t0)


def kinema_fps(ctx, path: Path, frames: int, threads: int) -> tuple[float, float]:
    """Frames per second and CPU milliseconds per frame (every thread of this process: decoder,
    GL thread, llvmpipe's)."""
    from kinema.render.animtex import VideoTexture

    c0 = time.process_time()
    t0 = time.perf_counter()
    vt = VideoTexture(ctx, path, loop=False, threads=threads)
    fps = vt.decoder.info.fps
    for k in range(frames):
        vt.update((k + 0.5) / fps, wait=True)
    ctx.finish()
    el = time.perf_counter() - t0
    cpu = time.process_time() - c0
    assert vt.uploads == frames, f"uploaded {vt.uploads} of {frames} frames"
    vt.release()
    return frames / el, cpu / frames * 1e3


def run(quick: bool = False) -> list[Result]:
    from kinema.render.context import headless_context

    if shutil.which("ffmpeg") is None:
        raise RuntimeError("needs the ffmpeg CLI")
    reps = 2 if quick else 5
    frames = 120 if quick else FRAMES
    ctx = headless_context()
    out = []
    with tempfile.TemporaryDirectory() as d:
        path = make_file(Path(d), frames)
        kinema_fps(ctx, path, min(frames, 30), 1)  # warm-up: imports, shader-free GL setup
        for threads, label in ((1, "1 thread"), (0, "auto threads")):
            ks, fs, ps, kc, fc = [], [], [], [], []
            for _ in range(reps):
                k_fps, k_cpu = kinema_fps(ctx, path, frames, threads)
                f_fps, f_cpu = ffmpeg_fps(path, frames, threads)
                ks.append(k_fps), kc.append(k_cpu), fs.append(f_fps), fc.append(f_cpu)
                ps.append(pyav_fps(path, frames, threads))
            name = "video_texture_640x360" + ("" if threads == 1 else "_auto_threads")
            out.append(Result(name, max(ks), "frames/s", peer=f"ffmpeg -f null ({label})", peer_value=max(fs),
                              notes=f"decode + RGBA + GL upload, {frames} frames H.264; goal >= 0.7 x ffmpeg and >= 120 fps"))
            out.append(Result(name + "_cpu", min(kc), "CPU ms/frame", peer=f"ffmpeg -f null ({label})", peer_value=min(fc),
                              higher_is_better=False, notes="CPU time, all threads: steadier than wall time on a shared machine"))
            out.append(Result(name + "_vs_pyav_decode", max(ks), "frames/s", peer=f"PyAV decode only ({label})",
                              peer_value=max(ps), notes="what RGBA conversion, the worker thread and the upload cost"))
    return out
