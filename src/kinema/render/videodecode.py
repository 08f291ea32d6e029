"""Video files decoded on a worker thread (PyAV: any codec FFmpeg reads), frame by index or time.

:class:`VideoDecoder` opens ``path``, reads its size, rate and length, and starts one thread that
decodes ahead of the frame asked for into a small buffer (``ahead`` frames, RGBA, top row first:
the D3D ``v = 0`` row, so no DIB flip is needed). Asking for a frame further ahead skips frames
without converting them; asking for one behind, or far ahead, seeks. Looping files wrap from the
last frame to frame 0 without a stall (frames after the wrap are decoded ahead too).

``frame_for(t)`` is the frame ``⌊t·fps⌋`` (modulo the length when looping). ``get(k, wait=True)``
blocks until frame ``k`` is decoded (offline rendering: exact frames); ``wait=False`` returns at
once with the nearest frame decoded so far at or before ``k`` (a window: never stalls the GL
thread; frames are dropped or repeated to stay with the clock). A file that cannot be opened is an
:class:`InputError`; damage found while decoding (a truncated file) sets :attr:`error` to a clear
message and the last good frame stays.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["VideoInfo", "VideoFrame", "VideoDecoder", "VIDEO_TEXTURE_SUFFIXES", "is_video_file"]

VIDEO_TEXTURE_SUFFIXES = (".avi", ".mp4", ".m4v", ".mkv", ".mov", ".webm", ".mpg", ".mpeg", ".ogv", ".wmv", ".flv")
SKIP_LIMIT_SECONDS = 2.0  # further ahead than this: seek instead of decoding through


def is_video_file(path: str | os.PathLike[str] | None) -> bool:
    return path is not None and Path(path).suffix.lower() in VIDEO_TEXTURE_SUFFIXES


@dataclass(frozen=True)
class VideoInfo:
    width: int
    height: int
    fps: float
    frames: int          # frame count (from the container, or measured at the first end of file)
    duration: float      # frames / fps


@dataclass(frozen=True)
class VideoFrame:
    """``image`` is ``(H, W, 4)`` RGBA (A = 255), top row first, or with ``format == "yuv420p"``
    the three planes packed ``(1.5 H, W)`` (a decoder made with ``yuv=True``; the GL side converts)."""

    index: int
    image: NDArray[np.uint8]
    format: str = "rgba"
    colorspace: int = 2      # FFmpeg's AVColorSpace (1 = BT.709; 2 = unspecified, read as BT.601)
    full_range: bool = False


class VideoDecoder:
    """One file, one decoding thread; see the module docstring."""

    def __init__(self, path: str | os.PathLike[str], *, loop: bool = True, ahead: int = 4, threads: int = 0,
                 yuv: bool = False) -> None:
        import av

        self.path = Path(path)
        self.loop = bool(loop)
        self.threads = int(threads)
        self.yuv = bool(yuv)  # hand yuv420p frames over as planes (no RGB conversion on the CPU)
        self.ahead = max(2, int(ahead))
        if not self.path.is_file():
            raise InputError("video file not found", path=self.path)
        try:  # metadata that is not UTF-8 (a damaged header) is shown with replacement characters
            self._container = av.open(str(self.path), metadata_errors="replace")
        except (av.FFmpegError, OSError) as e:
            raise InputError(f"cannot open video ({e})", path=self.path, expected="a video file FFmpeg reads") from None
        if not self._container.streams.video:
            self._container.close()
            raise InputError("file has no video stream", path=self.path)
        st = self._container.streams.video[0]
        if st.codec_context is None:  # FFmpeg found a stream but has no decoder for its codec
            self._container.close()
            raise InputError("the video stream's codec cannot be decoded", path=self.path, expected="a video file FFmpeg decodes")
        st.thread_type = "AUTO"
        if threads:  # FFmpeg's own decoding threads (0: its automatic choice)
            st.codec_context.thread_count = int(threads)
        self._stream = st
        rate = st.average_rate or st.guessed_rate or st.base_rate
        fps = float(rate) if rate else 25.0
        self._tb = float(st.time_base) if st.time_base else 1.0 / fps
        self._start = float(st.start_time * st.time_base) if st.start_time is not None and st.time_base else 0.0
        n = int(st.frames or 0)
        self.declared_frames = n  # the container's own count (0: none; then estimated from the duration)
        if n <= 0 and st.duration is not None and st.time_base:
            n = int(round(float(st.duration * st.time_base) * fps))
        if n <= 0 and self._container.duration:
            n = int(round(self._container.duration / 1e6 * fps))
        cc = st.codec_context
        self.info = VideoInfo(int(cc.width), int(cc.height), fps, max(n, 1), max(n, 1) / fps)
        self.error: str | None = None
        self.decoded = 0     # frames converted to RGBA (shown or buffered)
        self.skipped = 0     # frames decoded but never converted (dropped to catch up)
        self.seeks = 0
        self.late = 0        # waits for an exact frame that timed out
        self._cond = threading.Condition()
        self._buffer: dict[int, VideoFrame] = {}
        self._want = 0
        self._furthest = -1  # highest frame index decoded so far
        self._last: VideoFrame | None = None
        self._closed = False
        self._done = False   # no more frames will come (an error)
        self._eof = False    # a file without looping has been decoded to its end
        self._thread = threading.Thread(target=self._run, name=f"video:{self.path.name}", daemon=True)
        self._thread.start()
        if self.get(0, wait=True) is None:  # nothing decodes at all: say so now, not as a black texture
            self.close()
            raise InputError(f"cannot decode video ({self.error or 'no frame within 10 s'})", path=self.path)

    # -- asking for frames ----------------------------------------------------------------
    @property
    def frames(self) -> int:
        return self.info.frames

    def frame_for(self, t: float) -> int:
        """Index of the frame shown at ``t`` seconds: ``⌊t·fps⌋`` (wrapped when looping, else clamped)."""
        k = int(math.floor(max(0.0, t) * self.info.fps + 1e-6))
        return k % self.frames if self.loop else min(k, self.frames - 1)

    def get(self, index: int, *, wait: bool = False, timeout: float = 10.0) -> VideoFrame | None:
        """Frame ``index`` (see the module docstring for ``wait``); ``None`` before the first frame."""
        index = int(index) % self.frames if self.loop else max(0, min(int(index), self.frames - 1))
        with self._cond:
            if self._want != index:
                self._want = index
                self._cond.notify_all()
            if wait:
                ok = self._cond.wait_for(lambda: index in self._buffer or self._done or self._closed
                                         or (self._eof and index >= self.frames - 1), timeout=timeout)
                if not ok:
                    self.late += 1  # offline rendering got a nearby frame instead (see AnimatedTextures)
            fr = self._buffer.get(index) or self._nearest(index)
            if fr is not None:
                self._last = fr
            return fr

    def _nearest(self, index: int) -> VideoFrame | None:
        best, dist = self._last, None
        if best is not None:
            dist = self._behind(index, best.index)
        for k, fr in self._buffer.items():
            d = self._behind(index, k)
            if d is not None and (dist is None or d < dist):
                best, dist = fr, d
        return best

    def _behind(self, index: int, k: int) -> int | None:
        """How many frames ``k`` is before ``index`` (in loop order), or None when it is after."""
        d = index - k
        if self.loop:
            d %= self.frames
            return d if d < self.frames // 2 or self.frames < 4 else None
        return d if d >= 0 else None

    # -- the worker -----------------------------------------------------------------------
    def _window(self, want: int) -> set[int]:
        if self.loop:
            return {(want + i) % self.frames for i in range(self.ahead)}
        return {k for k in range(want, min(want + self.ahead, self.frames))}

    def _run(self) -> None:
        import av

        it = self._container.decode(self._stream)
        cursor = 0  # index of the next frame the decoder will give
        skip_limit = max(self.ahead, int(SKIP_LIMIT_SECONDS * self.info.fps))
        # the frame the last seek was for (decode through to it, however far), how far before it it aimed
        seek_for, back = None, 0
        prev = None  # (index, frame) of the frame decoded last, in stream order
        try:
            while True:
                with self._cond:
                    while True:
                        if self._closed:
                            return
                        want = self._want
                        window = self._window(want)
                        keep = window | ({self._last.index} if self._last is not None else set())
                        for k in [k for k in self._buffer if k not in keep]:
                            del self._buffer[k]
                        if want not in self._buffer and not (self._eof and want >= cursor):
                            break
                        if not self._eof and cursor in window and cursor not in self._buffer:
                            break
                        self._cond.wait()
                # Catch up by decoding through, or seek?
                if want not in self._buffer:
                    ahead = (want - cursor) % self.frames if self.loop else want - cursor
                    if not (0 <= ahead <= skip_limit) and seek_for != want:
                        it, cursor = self._seek(want), -1
                        seek_for, back = want, 0
                        prev = None
                        self._eof = False
                try:
                    frame = next(it)
                except StopIteration:
                    if self._at_end(cursor):
                        return
                    if self.loop:
                        it, cursor = self._seek(0), 0
                        seek_for, prev = None, None
                    continue
                k = self._index(frame, cursor)
                if cursor < 0 and seek_for is not None and k > seek_for and back < seek_for:
                    # landed after the frame (some demuxers seek to the next key frame): aim earlier
                    back = min(seek_for, max(2 * back, int(self.info.fps)))
                    it = self._seek(seek_for - back)
                    prev = None
                    continue
                passed = cursor <= want < k and want not in self._buffer  # the stream has no frame `want`
                cursor = k + 1
                if k >= (seek_for if seek_for is not None else k + 1):
                    seek_for = None  # arrived
                self._furthest = max(self._furthest, k)
                if (frame.width, frame.height) != (self.info.width, self.info.height):
                    # a texture is made once at the stream's size: a frame of another size is damage
                    self._fail(f"{self.path}: frame {k} is {frame.width}x{frame.height}, the video is "
                               f"{self.info.width}x{self.info.height}; showing the last good frame")
                    return
                if passed:
                    # a gap in the timestamps (or a first frame after 0): the frame before it stays on
                    # screen, and before the first frame the first one shows
                    stand_in = prev if prev is not None and prev[0] < want else (want, frame)
                    fr = self._convert(stand_in[1], want)
                    with self._cond:
                        self._buffer[want] = fr
                        self.decoded += 1
                        self._cond.notify_all()
                prev = (k, frame)
                if k in window or k == want:
                    fr = self._convert(frame, k)
                    with self._cond:
                        self._buffer[k] = fr
                        self.decoded += 1
                        self._cond.notify_all()
                else:
                    self.skipped += 1
        except av.FFmpegError as e:
            self._fail(f"{self.path}: cannot decode video after frame {cursor - 1} ({e}); showing the last good frame")
        finally:
            self._container.close()

    def _convert(self, frame, k: int) -> VideoFrame:
        name = frame.format.name
        if self.yuv and name in ("yuv420p", "yuvj420p") and frame.width % 2 == 0 and frame.height % 2 == 0:
            full = name == "yuvj420p" or int(frame.color_range or 0) == 2
            return VideoFrame(k, frame.to_ndarray(), "yuv420p", int(frame.colorspace or 2), full)
        # RGBA: llvmpipe uploads it ~15x faster than RGB; swscale slices over as many threads as decoding
        return VideoFrame(k, frame.to_ndarray(format="rgba", threads=self.threads))

    def _index(self, frame, cursor: int) -> int:
        t = frame.time
        if t is None:
            return max(cursor, 0)
        return int(round((t - self._start) * self.info.fps))

    def _seek(self, index: int):
        st = self._stream
        target = self._start + index / self.info.fps
        self._container.seek(int(target / self._tb), stream=st, backward=True, any_frame=False)
        self.seeks += 1
        return self._container.decode(st)

    def _at_end(self, cursor: int) -> bool:
        """End of file: true when decoding stops for good (nothing decodes, or the file holds fewer
        frames than its container says: truncated); else the count is corrected to what was found."""
        n_declared = self.declared_frames
        if self._furthest < 0:
            self._fail(f"{self.path}: no frame could be decoded (damaged file?)")
            return True
        if n_declared and (cursor <= 0 or cursor < n_declared - 1):
            self._fail(f"{self.path}: video ends after frame {self._furthest} of {n_declared} (truncated or damaged "
                       "file); showing the last good frame")
            return True
        end = max(cursor, self._furthest + 1)  # (a seek past the end of an estimated length: cursor < 0)
        if end != self.frames:  # the estimate (or the container's count) was off: trust what was decoded
            with self._cond:
                self.info = VideoInfo(self.info.width, self.info.height, self.info.fps, end, end / self.info.fps)
        if not self.loop:  # stay: a seek back may come
            with self._cond:
                self._eof = True
                self._cond.notify_all()
        return False

    def _fail(self, message: str) -> None:
        with self._cond:
            self.error = message
            self._done = True
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout=5.0)

    def __enter__(self) -> "VideoDecoder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
