"""The app ``kinema view`` plays in the window: one scene, its animation sets, blending by keys.

Keys: ``tab`` next set; ``1``-``9`` add/remove set *i* to/from the blend (two or more sets on
blend with normalised weights); ``[`` / ``]`` lower/raise the weight of the set toggled last;
``0`` back to a single set; ``g`` CPU/GPU skinning.
"""

from __future__ import annotations

import numpy as np

from ..scene import Scene, Snapshot
from .camera import OrbitCamera
from .player import ScenePlayer

__all__ = ["SceneApp"]


class SceneApp:
    def __init__(self, scene: Scene, *, set_name: str | None = None, skinning: str = "cpu", aspect: float = 4 / 3,
                 title: str = "", lines: bool = True, camera=None) -> None:
        self.player = ScenePlayer(scene, skinning=skinning)
        self.title = title or scene.name or (scene.source.name if scene.source else "scene")
        names = self.player.set_names
        self.sets = names
        self.current = names.index(self.player.check_set(set_name)) if set_name is not None and names else 0
        self.blend: dict[str, float] = {}
        self.selected: str | None = None
        self.lines = lines
        self.background: tuple[float, float, float] = (0.0, 0.0, 0.25)  # the book's RGB(0, 0, 64)
        length = max(self.player.length_seconds(names[self.current] if names else None), 1e-3) if names else 0.0
        times = np.linspace(0.0, length, 9)[:-1] if length else [0.0]
        lo, hi = self.player.posed_bounds(times, names[self.current] if names else None)
        self.bounds = (lo, hi)
        self.camera = camera if camera is not None else OrbitCamera.framing(lo, hi, aspect).camera()
        self.keys = {"tab": "next set", "0": "single set", "[": "weight -", "]": "weight +", "g": "cpu/gpu skinning"}
        for i, n in enumerate(names[:9]):
            self.keys[str(i + 1)] = f"blend {n or '(unnamed)'}"

    def weights(self) -> dict[str, float] | None:
        return dict(self.blend) if len(self.blend) >= 2 else None

    def set_name(self) -> str | None:
        if len(self.blend) == 1:
            return next(iter(self.blend))
        return self.sets[self.current] if self.sets else None

    def snapshot(self, t: float) -> Snapshot:
        return self.player.snapshot(t, self.camera, set_name=self.set_name(), weights=self.weights(), lines=self.lines,
                                    background=self.background)

    def on_key(self, key: str) -> None:
        if key == "tab" and self.sets:
            self.current = (self.current + 1) % len(self.sets)
            self.blend.clear()
        elif key == "0":
            self.blend.clear()
        elif key == "g":
            self.player.skinning = "gpu" if self.player.skinning == "cpu" else "cpu"
        elif key in ("[", "]") and self.selected in self.blend:
            w = self.blend[self.selected] + (0.1 if key == "]" else -0.1)
            self.blend[self.selected] = float(np.clip(round(w, 2), 0.0, 1.0))
        elif key.isdigit() and 1 <= int(key) <= min(9, len(self.sets)):
            name = self.sets[int(key) - 1]
            if name in self.blend:
                del self.blend[name]
                self.selected = next(reversed(self.blend), None) if self.blend else None
            else:
                self.blend[name] = 1.0
                self.selected = name

    def help_line(self) -> str:
        if not self.sets:
            anim = "no animation"
        elif len(self.blend) >= 2:
            total = sum(self.blend.values()) or 1.0
            anim = "blend " + " + ".join(f"{n or '(unnamed)'} {w / total:.2f}" for n, w in self.blend.items())
        else:
            anim = f"set {self.set_name() or '(unnamed)'!s} ({self.sets.index(self.set_name()) + 1}/{len(self.sets)})"
        if not self.player.animated and self.sets:
            anim += " (rest pose: kinema.anim not installed)"
        keys = "[tab] set  [1-9] blend  [ ] weight  [0] single  [g] skinning"
        return f"{self.title}: {anim}, {self.player.skinning.upper()} skinning   {keys}"
