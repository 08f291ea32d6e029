"""The book's demos (and kinema's own), GL-free: each builds a :class:`~kinema.scene.Snapshot` per moment.

A demo is a :class:`Demo` subclass registered with :func:`register`; modules in this package are
imported on first use of the registry, so adding a demo is adding a file. The renderer shows a
demo in a window or writes it to video; :func:`run_headless` steps it without any GL and records
its per-frame poses (model-space frame matrices).

Book data (the CD's ``ChapNN/Data``) is found through ``KINEMA_BOOK_DATA``; demos fall back to
the built-in assets when it is unset or the files are missing.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, ClassVar, Iterator

import numpy as np

from ..errors import InputError
from ..scene import Snapshot

__all__ = ["Demo", "register", "registry", "get", "book_data_dir", "book_file", "run_headless", "DemoFrames"]


class Demo:
    """Base class. Subclasses set the class attributes and implement :meth:`snapshot`.

    ``keys`` maps key names (``"1"``, ``"space"``, ``"r"``) to a help text; :meth:`on_key` gets
    them. ``duration`` is the default length of a headless video in seconds.
    """

    name: ClassVar[str] = ""
    title: ClassVar[str] = ""
    chapter: ClassVar[int] = 0
    description: ClassVar[str] = ""
    duration: ClassVar[float] = 6.0
    keys: ClassVar[dict[str, str]] = {}
    audio_loop: ClassVar[bool] = False  # repeat audio_track() for the whole run (window and video)

    def __init__(self, data_dir: Path | None = None) -> None:
        self.data_dir = data_dir if data_dir is not None else book_data_dir()
        self.source = "built-in assets"

    def snapshot(self, t: float) -> Snapshot:
        """What to draw at time ``t`` seconds after the demo started."""
        raise NotImplementedError

    def poses(self, t: float) -> dict[str, np.ndarray]:
        """Numbers recorded by the headless runner at ``t`` (default: nothing beyond the snapshot)."""
        return {}

    def on_key(self, key: str) -> None:
        """React to a key press (names as in ``keys``)."""

    def audio_track(self) -> Path | None:
        """A sound file the demo plays from t = 0 (window: its position drives the clock; video:
        muxed into the output), or ``None`` for a silent demo."""
        return None

    def help_line(self) -> str:
        keys = "  ".join(f"[{k}] {v}" for k, v in self.keys.items())
        return f"{self.title}  ({self.source})" + (f"   {keys}" if keys else "")


_REGISTRY: dict[str, type[Demo]] = {}
_LOADED = False


def register(cls: type[Demo]) -> type[Demo]:
    """Class decorator: make a demo available as ``kinema demo NAME``."""
    if not cls.name:
        raise ValueError(f"demo class {cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def registry() -> dict[str, type[Demo]]:
    global _LOADED
    if not _LOADED:
        for m in pkgutil.iter_modules(__path__):
            if not m.name.startswith("_"):
                importlib.import_module(f"{__name__}.{m.name}")
        _LOADED = True
    return dict(sorted(_REGISTRY.items(), key=lambda kv: (kv[1].chapter, kv[0])))


def get(name: str) -> type[Demo]:
    demos = registry()
    key = name.lower()
    if key not in demos:
        raise InputError(f"no demo called {name!r}", expected="one of " + ", ".join(demos) + " (see 'kinema demo --list')")
    return demos[key]


def book_data_dir() -> Path | None:
    """The book CD root (folder holding ``Chap02`` ...) from ``KINEMA_BOOK_DATA``, if it exists."""
    value = os.environ.get("KINEMA_BOOK_DATA")
    if not value:
        return None
    p = Path(value)
    return p if p.is_dir() else None


def book_file(data_dir: Path | None, chapter: int, name: str) -> Path | None:
    """``<data_dir>/ChapNN/Data/<name>`` if present (case-insensitive on the file name)."""
    if data_dir is None:
        return None
    folder = data_dir / f"Chap{chapter:02d}" / "Data"
    p = folder / name
    if p.is_file():
        return p
    if folder.is_dir():
        for q in folder.iterdir():
            if q.name.lower() == name.lower() and q.is_file():
                return q
        # glTF (#17): a CD converted with `kinema batch convert` (tiny.x -> tiny.glb) serves too
        if Path(name).suffix.lower() == ".x":
            stems = {Path(name).stem.lower() + ext for ext in (".glb", ".gltf")}
            for q in sorted(folder.iterdir()):
                if q.name.lower() in stems and q.is_file():
                    return q
    return None


@dataclass
class DemoFrames:
    """What :func:`run_headless` recorded: times and, per key, one array per frame stacked."""

    times: np.ndarray
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def save(self, path: str | os.PathLike[str], *, force: bool = False) -> None:
        """Write an ``.npz`` (through :func:`kinema.outputs.atomic_output`: never half-written)."""
        from ..outputs import atomic_output

        with atomic_output(path, force=force) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, times=self.times, **self.data)


def run_headless(
    demo: Demo, duration: float, fps: float, *, keys_at: dict[float, str] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> DemoFrames:
    """Step ``demo`` at ``fps`` for ``duration`` seconds without rendering; record :meth:`Demo.poses`."""
    n = max(1, int(round(duration * fps)))
    times = np.arange(n) / fps
    pending = sorted((keys_at or {}).items())
    records: dict[str, list[np.ndarray]] = {}
    for i, t in enumerate(times):
        while pending and pending[0][0] <= t:
            demo.on_key(pending.pop(0)[1])
        demo.snapshot(float(t))
        for k, v in demo.poses(float(t)).items():
            records.setdefault(k, []).append(np.asarray(v))
        if progress:
            progress(i + 1, n)
    return DemoFrames(times, {k: np.stack(v) for k, v in records.items()})


def iter_names() -> Iterator[str]:
    yield from registry()
