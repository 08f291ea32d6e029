"""The real-time window (pyglet + moderngl): plays any *app* -- a demo or a scene viewer.

An app has ``snapshot(t) -> Snapshot``, ``keys`` (key name -> help text), ``on_key(name)`` and
``help_line()``; :class:`kinema.demos.Demo` is one. Keys the app declares go to the app; the
window keeps the rest:

``space``/``p`` play-pause, ``,`` / ``.`` slower/faster, ``k`` skeleton, ``b`` bounding boxes,
``w`` wireframe, ``n`` normals, ``l`` lighting, ``s`` specular, ``h`` every key / one help line, ``c`` back to the app's camera,
``F12`` screenshot, ``Esc`` quit. Mouse: left drag orbits, right (or shift+left) drag pans,
the wheel zooms.

An app with ``audio_track()`` (a :class:`~kinema.demos.Demo`) is heard: the sound plays
(``audio_loop`` repeats it) and the window's time *is* its position while it plays at speed 1
(:class:`kinema.audio.Timeline`; pause and other speeds pause it, speed 1 moves it back to the
picture's time); video textures show the frame for that time. Scripted runs stay silent.

The window renders into the offscreen framebuffer of a :class:`Renderer` sharing the window's
context and blits it to the screen. A *script* (``{frame: [key names]}``, a frame count, a
screenshot path) drives it without a user, at a fixed time step -- that is how tests run it
under Xvfb.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..errors import InputError
from ..scene import Snapshot
from .camera import OrbitCamera

__all__ = ["App", "Script", "run_window", "check_display", "key_name", "WINDOW_KEYS"]

WINDOW_KEYS = {
    "space": "play/pause", ",": "slower", ".": "faster", "k": "skeleton", "b": "bounds", "w": "wireframe",
    "n": "normals", "l": "lighting", "s": "specular", "h": "help", "c": "camera reset", "f12": "screenshot", "escape": "quit",
}

_NAMES = {
    "bracketleft": "[", "bracketright": "]", "comma": ",", "period": ".", "minus": "-", "equal": "=", "plus": "+",
    "slash": "/", "semicolon": ";", "apostrophe": "'", "grave": "`", "backslash": "\\", "return": "enter",
    "num_add": "+", "num_subtract": "-", "num_enter": "enter",
}


class App(Protocol):
    keys: dict[str, str]

    def snapshot(self, t: float) -> Snapshot: ...
    def on_key(self, key: str) -> Any: ...
    def help_line(self) -> str: ...


@dataclass
class Script:
    """Drive the window without a user: ``keys[frame]`` are pressed before that frame is drawn."""

    frames: int
    keys: dict[int, list[str]] = field(default_factory=dict)
    screenshot: Path | None = None
    dt: float = 1 / 30

    @classmethod
    def parse(cls, frames: int, keys: str | None, screenshot: Path | None) -> "Script":
        """``keys`` as ``"5:space,10:k,12:tab"`` (frame:key pairs)."""
        out: dict[int, list[str]] = {}
        for item in (keys or "").split(","):
            item = item.strip()
            if not item:
                continue
            f, _, k = item.partition(":")
            try:
                out.setdefault(int(f), []).append(k.strip().lower())
            except ValueError:
                raise InputError(f"bad scripted key {item!r}", expected="FRAME:KEY items, e.g. 5:space,10:k") from None
        if frames < 1:
            raise InputError(f"bad frame count {frames}", expected="at least 1")
        return cls(frames, out, screenshot)


def key_name(symbol: int) -> str:
    """pyglet key symbol -> kinema key name (``"1"``, ``"space"``, ``"k"``, ``"["``, ``"f12"``)."""
    from pyglet.window import key as K

    s = K.symbol_string(symbol).lower()
    if s.startswith("num_") and s[4:].isdigit():
        return s[4:]
    if s.startswith("_") and s[1:].isdigit():
        return s[1:]
    return _NAMES.get(s, s)


def _symbol(name: str) -> int:
    from pyglet.window import key as K

    rev = {v: k for k, v in _NAMES.items() if not k.startswith("num_")}
    n = rev.get(name, name)
    attr = f"_{n}" if n.isdigit() else n.upper()
    sym = getattr(K, attr, None)
    if sym is None:
        raise InputError(f"unknown key name {name!r}")
    return int(sym)


def check_display(headless_hint: str = "--headless -o OUT.mp4") -> str:
    """The X display to open, or an InputError saying how to render to a file instead."""
    disp = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if not disp:
        raise InputError("no display to open a window on (DISPLAY is not set)",
                         expected=f"a desktop session, or xvfb-run, or {headless_hint} to render to a file")
    return disp


class _Viewer:
    def __init__(self, app: App, size: tuple[int, int], title: str, *, samples: int, script: Script | None,
                 texture_dirs=(), skinning_toggle=None, anisotropy: float | None = None) -> None:
        import moderngl
        import pyglet

        # pyglet checks glGetError after its own calls and would raise for moderngl's state; kinema
        # checks its own. KINEMA_DEBUG keeps pyglet's checking on.
        pyglet.options["debug_gl"] = bool(os.environ.get("KINEMA_DEBUG"))
        from .renderer import Overlays, Renderer

        self.app = app
        self.script = script
        config = pyglet.gl.Config(major_version=3, minor_version=3, forward_compatible=True, double_buffer=True,
                                  depth_size=24)
        try:
            self.window = pyglet.window.Window(width=size[0], height=size[1], caption=title, resizable=True, config=config,
                                               vsync=script is None)
        except pyglet.window.NoSuchConfigException:
            self.window = pyglet.window.Window(width=size[0], height=size[1], caption=title, resizable=True)
        self.ctx = moderngl.create_context(require=330)
        fb = self.window.get_framebuffer_size()
        self.renderer = Renderer(tuple(fb), ctx=self.ctx, samples=samples, texture_dirs=texture_dirs, anisotropy=anisotropy)
        self.overlays = Overlays()
        # -- time: follows the app's audio_track() while it plays (kinema.audio.Timeline) --
        self.timeline = _timeline(app, script)
        self.show_help = True
        self.free_cam: OrbitCamera | None = None
        self.last_camera = None
        self.message = ""
        self.message_until = 0.0
        self.frames = 0
        self.screenshots: list[Path] = []
        w = self.window
        w.push_handlers(on_key_press=self.on_key_press, on_mouse_drag=self.on_mouse_drag,
                        on_mouse_scroll=self.on_mouse_scroll, on_resize=self.on_resize, on_close=self.on_close)
        self.closed = False

    # -- events -----------------------------------------------------------------------------
    def on_close(self) -> None:
        self.closed = True

    def on_resize(self, width: int, height: int) -> bool:
        fb = self.window.get_framebuffer_size()
        if fb[0] > 0 and fb[1] > 0:
            self.renderer.resize(tuple(fb))
        return True  # we set the viewport ourselves

    def on_key_press(self, symbol: int, modifiers: int) -> bool:
        self.press(key_name(symbol))
        return True

    def press(self, name: str) -> None:
        keys = getattr(self.app, "keys", {}) or {}
        if name in keys:
            self.app.on_key(name)
            self.flash(f"[{name}] {keys[name]}")
            return
        if name in ("space", "p"):
            self.timeline.toggle()
            self.flash("playing" if self.playing else "paused")
        elif name in (",", "-"):
            self.timeline.set_speed(max(self.speed / 2, 1 / 64))
            self.flash(f"speed x{self.speed:g}")
        elif name in (".", "+", "="):
            self.timeline.set_speed(min(self.speed * 2, 64.0))
            self.flash(f"speed x{self.speed:g}")
        elif name in ("k", "b", "w", "n"):
            attr = {"k": "skeleton", "b": "bounds", "w": "wireframe", "n": "normals"}[name]
            self.flash(f"{attr} {'on' if self.overlays.toggle(attr) else 'off'}")
        elif name == "l":
            self.renderer.lighting = not self.renderer.lighting
            self.flash(f"lighting {'on' if self.renderer.lighting else 'off'}")
        elif name == "s":
            self.renderer.specular = not self.renderer.specular
            self.flash(f"specular {'on' if self.renderer.specular else 'off'}")
        elif name == "h":
            self.show_help = not self.show_help  # one line <-> every key
        elif name == "c":
            self.free_cam = None
            self.flash("camera reset")
        elif name == "f12":
            p = self.save_screenshot(None)
            self.flash(f"saved {p}")
        elif name == "escape":
            self.closed = True

    def flash(self, text: str) -> None:
        self.message, self.message_until = text, time.perf_counter() + 2.0

    def _ensure_free_cam(self) -> OrbitCamera:
        if self.free_cam is None:
            cam = self.last_camera
            if cam is None:
                self.free_cam = OrbitCamera()
            else:
                d = np.asarray(cam.eye, float) - np.asarray(cam.target, float)
                dist = float(np.linalg.norm(d)) or 1.0
                d = d / dist
                pitch = math.asin(max(-1.0, min(1.0, d[1])))
                yaw = math.atan2(d[0], -d[2])
                self.free_cam = OrbitCamera(np.asarray(cam.target, float), dist, yaw, pitch, cam.fov_y, radius=dist / 3)
        return self.free_cam

    def on_mouse_drag(self, x: int, y: int, dx: int, dy: int, buttons: int, modifiers: int) -> bool:
        import pyglet

        cam = self._ensure_free_cam()
        h = max(self.window.height, 1)
        pan = buttons & (pyglet.window.mouse.RIGHT | pyglet.window.mouse.MIDDLE) or (modifiers & pyglet.window.key.MOD_SHIFT)
        if pan:
            cam.pan(-dx / h, -dy / h)
        else:
            cam.orbit(-dx / h * math.pi, -dy / h * math.pi)
        return True

    def on_mouse_scroll(self, x: int, y: int, scroll_x: float, scroll_y: float) -> bool:
        self._ensure_free_cam().zoom(0.9 ** scroll_y)
        return True

    # -- drawing ----------------------------------------------------------------------------
    def help_text(self) -> str:
        """One line: the app's help, time and speed; ``h`` shows every key instead."""
        status = f"t={self.t:.2f}s x{self.speed:g}" + ("" if self.playing else " PAUSED")
        if self.message and time.perf_counter() < self.message_until:
            status += f" | {self.message}"
        if self.show_help:
            return f"{self.app.help_line()}  |  {status}  [h] keys"
        own = "  ".join(f"[{k}] {v}" for k, v in WINDOW_KEYS.items())
        return f"{self.app.help_line()}\n{own}  mouse: drag orbit, right-drag pan, wheel zoom\n{status}"

    def draw(self) -> None:
        snap = self.app.snapshot(self.t)
        self.renderer.animated.at(self.t, sync=self.script is not None)  # video textures follow the clock
        self.last_camera = snap.camera
        if self.free_cam is not None:
            snap.camera = self.free_cam.camera()
        self.renderer.render(snap, self.overlays, extra_text=self.help_text(), wrap_text=not self.show_help)
        self.renderer.blit_to(self.ctx.screen)

    def _log_state(self) -> None:
        """Scripted runs with ``KINEMA_WINDOW_STATE=FILE``: one JSON line per drawn frame (time,
        play state, speed, overlays, lighting, the app's help line), so tests can check what
        each scripted key did (issue #10)."""
        path = os.environ.get("KINEMA_WINDOW_STATE")
        if self.script is None or not path:
            return
        import json

        ov = self.overlays
        state = {"frame": self.frames, "t": self.t, "playing": self.playing, "speed": self.speed,
                 "skeleton": ov.skeleton, "bounds": ov.bounds, "wireframe": ov.wireframe, "normals": ov.normals,
                 "lighting": self.renderer.lighting, "specular": self.renderer.specular, "help": self.app.help_line()}
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps(state) + "\n")

    def save_screenshot(self, path: Path | None) -> Path:
        from .video import write_image

        if path is None:
            n = len(self.screenshots) + 1
            path = Path(f"kinema-screenshot-{os.getpid()}-{n}.png")
        from ..outputs import atomic_output

        with atomic_output(path, force=True) as tmp:  # the scripted name is the test's; F12 names are new
            write_image(tmp, self.grab())
        self.screenshots.append(path)
        return path

    def grab(self) -> np.ndarray:
        """What the window shows: the X server's pixels when readable, else the picture blitted to it."""
        w, h = self.window.get_framebuffer_size()
        try:
            from PIL import ImageGrab

            x, y = self.window.get_location()
            img = ImageGrab.grab(bbox=(x, y, x + w, y + h), xdisplay=os.environ.get("DISPLAY"))
            arr = np.asarray(img.convert("RGB"))
            if arr.shape[:2] == (h, w) and arr.any():
                return arr.copy()
        except Exception:  # no XCB support, Wayland, ...: read the window's own framebuffer
            pass
        return self.renderer.read()  # the picture that was blitted to the window

    def run(self) -> int:
        import pyglet

        last = time.perf_counter()
        while not self.closed:
            if self.script is not None:
                for k in self.script.keys.get(self.frames, []):
                    self.window.dispatch_event("on_key_press", _symbol(k), 0)
                dt = self.script.dt
            else:
                now = time.perf_counter()
                dt, last = min(now - last, 0.25), now
            pyglet.clock.tick()
            self.window.dispatch_events()
            if self.closed:
                break
            self.timeline.tick(dt)
            self.window.switch_to()
            self.draw()
            self.window.flip()
            self._log_state()
            self.frames += 1
            if self.script is not None and self.frames >= self.script.frames:
                if self.script.screenshot is not None:
                    # Show the last frame again (the flip made it visible) and grab the screen.
                    self.draw()
                    self.window.flip()
                    self.save_screenshot(self.script.screenshot)
                break
            if self.script is None:
                spare = 1 / 60 - (time.perf_counter() - last)
                if spare > 0:
                    time.sleep(spare)
        self.timeline.close()
        self.renderer.release()
        self.window.close()
        return 0

    @property
    def t(self) -> float:
        return self.timeline.t

    @property
    def playing(self) -> bool:
        return self.timeline.playing

    @property
    def speed(self) -> float:
        return self.timeline.speed


def _timeline(app: Any, script: Script | None) -> Any:
    """The window's clock: the app's ``audio_track()`` played (device, else the null sink) and
    followed, or plain frame time. A script steps a fixed dt, so it plays no sound."""
    import sys

    from ..audio import Timeline, load_sound, play

    track = getattr(app, "audio_track", None)
    path = track() if (callable(track) and script is None) else None
    if path is None:
        return Timeline()
    try:
        return Timeline(play(load_sound(path), loop=bool(getattr(app, "audio_loop", False))))
    except InputError as e:  # the picture still plays, on frame time, silently
        print(f"warning: no sound: {e}", file=sys.stderr)
        return Timeline()


def run_window(app: App, size: tuple[int, int] = (800, 600), title: str = "kinema", *, samples: int = 4,
               script: Script | None = None, texture_dirs=(), shading: str = "vertex", lighting: bool = True,
               overlays=None, background_image=None, specular: bool | None = None,
               headless_hint: str = "--headless -o OUT.mp4", anisotropy: float | None = None) -> int:
    """Open the window and play ``app`` until the user quits (or the script ends)."""
    check_display(headless_hint)
    try:
        viewer = _Viewer(app, size, title, samples=samples, script=script, texture_dirs=texture_dirs, anisotropy=anisotropy)
        viewer.renderer.shading = shading
        viewer.renderer.lighting = lighting
        viewer.renderer.specular = bool(getattr(app, "specular", False)) if specular is None else specular
        if overlays is not None:
            viewer.overlays = overlays
        if background_image is not None:
            viewer.renderer.set_background_image(background_image)
    except InputError:
        raise
    except Exception as e:
        if type(e).__module__.split(".")[0] in ("pyglet", "moderngl", "glcontext", "_moderngl"):
            raise InputError(f"cannot open a window ({e})", expected=f"a display with OpenGL 3.3, or {headless_hint}") from None
        raise
    return viewer.run()
