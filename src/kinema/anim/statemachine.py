"""Animation state machines, evaluated for many characters at once.

A :class:`MachineDef` is the description (in code, or a small JSON/TOML file through
:meth:`MachineDef.from_dict`): parameters with defaults, states (each plays a set or a
:class:`~kinema.anim.blendspace.BlendSpace` driven by parameters), transitions (from a state or
``"*"``, on a condition such as ``"speed > 2.5"`` or on an event, with a cross-fade or a frozen fade
of a given duration, optionally only after an exit phase), and layers (another machine on top,
with a bone mask, overriding or additive).

:class:`Machines` runs ``N`` characters of one definition: every character's state, previous
state, fade progress and clocks are arrays; :meth:`Machines.update` advances the clocks and
takes the first matching transition of every character; :meth:`Machines.pose` evaluates each
state once for the characters that need it and blends (normalised) by fade weight.

.. code-block:: toml

    parameters = { speed = 0.0 }
    [[states]]
    name = "idle"
    clip = "idle"
    [[states]]
    name = "move"
    blend = { parameter = "speed", motions = [["walk_forward", 1.2], ["run", 3.6]] }
    [[transitions]]
    from = "idle"
    to = "move"
    when = "speed > 0.1"
    fade = 0.3
"""

from __future__ import annotations

import json
import operator
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .animator import Pose, SceneAnimator
from .blending import Layer, blend_additive, blend_normalized
from .blendspace import BlendSpace, Motion

__all__ = ["Condition", "StateDef", "TransitionDef", "LayerDef", "MachineDef", "Machines"]

F64 = NDArray[np.float64]
_OPS: dict[str, Callable[[Any, Any], Any]] = {
    ">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le, "==": operator.eq, "!=": operator.ne,
}
_COND = re.compile(r"^\s*([A-Za-z_]\w*)\s*(>=|<=|==|!=|>|<)\s*(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*$")


@dataclass(frozen=True)
class Condition:
    """``parameter OP value``; several joined with ``and`` in :meth:`parse`."""

    parameter: str
    op: str
    value: float

    @classmethod
    def parse(cls, text: str) -> list["Condition"]:
        out = []
        for part in re.split(r"\band\b", text):
            m = _COND.match(part)
            if not m:
                raise InputError(f"cannot read the condition {part.strip()!r}", expected="PARAMETER OP NUMBER, e.g. 'speed > 2.5'")
            out.append(cls(m.group(1), m.group(2), float(m.group(3))))
        return out

    def test(self, params: Mapping[str, F64]) -> NDArray[np.bool_]:
        return _OPS[self.op](params[self.parameter], self.value)


@dataclass
class StateDef:
    """A state: plays ``clip`` (a set name) or ``blend`` (a blend space on ``parameter``s), at ``speed``."""

    name: str
    clip: str | None = None
    blend: BlendSpace | None = None
    parameters: tuple[str, ...] = ()
    speed: float = 1.0
    loop: bool = True


@dataclass
class TransitionDef:
    """From ``source`` (a state name, or ``"*"``) to ``target`` when every condition holds, or when
    ``event`` fires; ``fade`` seconds, ``mode`` ``"crossfade"`` (both clocks run) or ``"frozen"``
    (the old state holds its last pose); ``exit_phase`` (0..1) waits for the source's clock."""

    source: str
    target: str
    conditions: list[Condition] = field(default_factory=list)
    event: str | None = None
    fade: float = 0.25
    mode: str = "crossfade"
    exit_phase: float | None = None


@dataclass
class LayerDef:
    """A machine layered over the base: ``mask`` (per-joint weights) and ``weight``; ``additive``
    adds its difference from the rest pose instead of overriding."""

    machine: "MachineDef"
    mask: F64 | None = None
    weight: float = 1.0
    additive: bool = False


@dataclass
class MachineDef:
    parameters: dict[str, float]
    states: list[StateDef]
    transitions: list[TransitionDef]
    initial: str | None = None
    layers: list[LayerDef] = field(default_factory=list)

    def __post_init__(self) -> None:
        names = [s.name for s in self.states]
        if not names:
            raise InputError("a state machine needs at least one state")
        if len(set(names)) != len(names):
            raise InputError(f"state names repeat: {names}")
        self.index = {n: i for i, n in enumerate(names)}
        for t in self.transitions:
            for n in (t.source, t.target):
                if n != "*" and n not in self.index:
                    raise InputError(f"transition names an unknown state {n!r}", expected=", ".join(names))
            if t.mode not in ("crossfade", "frozen"):
                raise InputError(f"unknown transition mode {t.mode!r}", expected="crossfade or frozen")
            for c in t.conditions:
                if c.parameter not in self.parameters:
                    raise InputError(f"condition on an unknown parameter {c.parameter!r}", expected=", ".join(self.parameters))
        if self.initial is None:
            self.initial = names[0]

    # ------------------------------------------------------------------------------------ files
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], animator: SceneAnimator) -> "MachineDef":
        """Build from plain data (what :meth:`load` reads from JSON or TOML); see the module docstring."""
        params = {str(k): float(v) for k, v in dict(d.get("parameters", {})).items()}
        states = []
        for s in d.get("states", []):
            if "blend" in s:
                b = s["blend"]
                pnames = b["parameter"] if isinstance(b["parameter"], list) else [b["parameter"]]
                motions = []
                for m in b["motions"]:
                    pos = m[1] if len(pnames) == 1 else tuple(m[1])
                    markers = m[2] if len(m) > 2 else None
                    motions.append(Motion(m[0], pos, markers))
                bs = BlendSpace(animator, motions, root_motion=bool(b.get("root_motion", False)))
                states.append(StateDef(s["name"], blend=bs, parameters=tuple(pnames), speed=float(s.get("speed", 1.0))))
            else:
                states.append(StateDef(s["name"], clip=s.get("clip", s["name"]), speed=float(s.get("speed", 1.0)), loop=bool(s.get("loop", True))))
        trans = []
        for t in d.get("transitions", []):
            when = t.get("when")
            trans.append(TransitionDef(t["from"], t["to"], Condition.parse(when) if when else [], t.get("event"),
                                       float(t.get("fade", 0.25)), t.get("mode", "crossfade"), t.get("exit_phase")))
        layers = []
        for lay in d.get("layers", []):
            sub = cls.from_dict({"parameters": d.get("parameters", {}), **lay}, animator)
            mask = animator.skeleton.mask(lay["mask"]) if "mask" in lay else None
            layers.append(LayerDef(sub, mask, float(lay.get("weight", 1.0)), bool(lay.get("additive", False))))
        return cls(params, states, trans, d.get("initial"), layers)

    @classmethod
    def load(cls, path: str | Path, animator: SceneAnimator) -> "MachineDef":
        """Read a ``.json`` or ``.toml`` description."""
        p = Path(path)
        try:
            text = p.read_text()
            data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read the state machine ({e})", path=p) from e
        try:
            return cls.from_dict(data, animator)
        except KeyError as e:
            raise InputError(f"state machine description lacks {e}", path=p) from e


class Machines:
    """``n`` characters running one :class:`MachineDef` (all state as arrays)."""

    def __init__(self, definition: MachineDef, animator: SceneAnimator, n: int) -> None:
        self.d = definition
        self.animator = animator
        self.n = n
        self.params: dict[str, F64] = {k: np.full(n, v) for k, v in definition.parameters.items()}
        first = definition.index[definition.initial or definition.states[0].name]
        self.current = np.full(n, first, dtype=np.int64)
        self.previous = np.full(n, -1, dtype=np.int64)
        self.fade = np.zeros(n)  # fade length of the running transition (0: none)
        self.fade_t = np.zeros(n)
        self.frozen = np.zeros(n, dtype=bool)
        self.clock = np.zeros(n)  # current state's phase (blend spaces) or seconds (clips)
        self.prev_clock = np.zeros(n)
        self._events: dict[str, NDArray[np.bool_]] = {}
        self.layers = [(lay, Machines(lay.machine, animator, n)) for lay in definition.layers]

    # ------------------------------------------------------------------------------- driving
    def set(self, name: str, value: ArrayLike) -> None:
        if name not in self.params:
            raise KeyError(f"no parameter {name!r} (the machine has {', '.join(self.params)})")
        self.params[name] = np.broadcast_to(np.asarray(value, dtype=np.float64), (self.n,)).copy()
        for _, m in self.layers:
            if name in m.params:
                m.set(name, value)

    def fire(self, event: str, who: ArrayLike | None = None) -> None:
        """Fire ``event`` for all characters, or those where the boolean mask ``who`` is true."""
        mask = np.ones(self.n, dtype=bool) if who is None else np.asarray(who, dtype=bool)
        self._events[event] = self._events.get(event, np.zeros(self.n, dtype=bool)) | mask
        for _, m in self.layers:
            m.fire(event, who)

    def weight(self) -> F64:
        """Weight of the current state (1 outside transitions)."""
        return np.where(self.fade > 0, np.clip(self.fade_t / np.where(self.fade > 0, self.fade, 1.0), 0.0, 1.0), 1.0)

    def _state_phase(self, state: int, clock: F64) -> F64:
        s = self.d.states[state]
        if s.blend is not None:
            return clock % 1.0
        clip = self.animator.clip(s.clip)
        dur = clip.duration if clip is not None and clip.duration > 0 else 1.0
        return (clock / dur) % 1.0 if s.loop else np.clip(clock / dur, 0.0, 1.0)

    def _advance(self, state_idx: F64, clock: F64, dt: float, sel: NDArray[np.bool_]) -> F64:
        out = clock.copy()
        for k, s in enumerate(self.d.states):
            m = sel & (state_idx == k)
            if not np.any(m):
                continue
            if s.blend is not None:
                p = self._blend_params(s, m)
                out[m] = s.blend.advance(clock[m], p, dt * s.speed)
            else:
                out[m] = clock[m] + dt * s.speed
        return out

    def _blend_params(self, s: StateDef, m: NDArray[np.bool_]) -> F64:
        vals = [self.params[p][m] for p in s.parameters]
        return vals[0] if len(vals) == 1 else np.stack(vals, axis=-1)

    def update(self, dt: float) -> None:
        """Advance the clocks by ``dt`` seconds, finish fades, then take transitions."""
        everyone = np.ones(self.n, dtype=bool)
        self.clock = self._advance(self.current, self.clock, dt, everyone)
        fading = self.previous >= 0
        self.prev_clock = np.where(fading & ~self.frozen, self._advance(self.previous, self.prev_clock, dt, fading & ~self.frozen), self.prev_clock)
        self.fade_t = np.where(fading, self.fade_t + dt, self.fade_t)
        done = fading & (self.fade_t >= self.fade)
        self.previous[done] = -1
        self.fade[done] = 0.0
        taken = np.zeros(self.n, dtype=bool)
        for t in self.d.transitions:
            tgt = self.d.index[t.target]
            ok = ~taken & (self.current != tgt)
            if t.source != "*":
                ok &= self.current == self.d.index[t.source]
            for c in t.conditions:
                ok &= c.test(self.params)
            if t.event is not None:
                ok &= self._events.get(t.event, np.zeros(self.n, dtype=bool))
            if t.exit_phase is not None and np.any(ok):
                ph = np.zeros(self.n)
                for k in np.unique(self.current[ok]):
                    m = ok & (self.current == k)
                    ph[m] = self._state_phase(int(k), self.clock[m])
                ok &= ph >= t.exit_phase
            if not np.any(ok):
                continue
            self.previous[ok] = self.current[ok]
            self.prev_clock[ok] = self.clock[ok]
            self.current[ok] = tgt
            self.clock[ok] = 0.0
            self.fade[ok] = t.fade
            self.fade_t[ok] = 0.0
            self.frozen[ok] = t.mode == "frozen"
            if t.fade <= 0:
                self.previous[ok] = -1
            taken |= ok
        self._events.clear()
        for _, m in self.layers:
            m.update(dt)

    # ------------------------------------------------------------------------------ evaluation
    def _state_local(self, k: int, clock: F64, m: NDArray[np.bool_]) -> F64:
        s = self.d.states[k]
        an = self.animator
        if s.blend is not None:
            p = self._blend_params(s, m)
            layers, _ = s.blend.layers(clock, p)
            local, _ = blend_normalized(an.skeleton.rest, layers)
            return np.broadcast_to(local, clock.shape + an.skeleton.rest.shape)
        return an.evaluate(clock, s.clip, loop=s.loop).local

    def locals(self) -> F64:
        """The blended local pose of every character ``(n, F, 4, 4)`` (layers applied)."""
        an = self.animator
        rest = an.skeleton.rest
        w_cur = self.weight()
        layers: list[Layer] = []
        all_joints = np.arange(len(rest))
        for which, clock, weight in ((self.current, self.clock, w_cur), (self.previous, self.prev_clock, 1.0 - w_cur)):
            for k in np.unique(which[which >= 0]):
                m = which == k
                local = np.broadcast_to(rest, (self.n,) + rest.shape).copy()
                local[m] = self._state_local(int(k), clock[m], m)
                layers.append(Layer(all_joints, local, np.where(m, weight, 0.0)))
        base, _ = blend_normalized(rest, layers)
        base = np.broadcast_to(base, (self.n,) + rest.shape).copy()
        for lay, mach in self.layers:
            top = mach.locals()
            if lay.additive:
                base = blend_additive(base, [Layer(all_joints, top, lay.weight, lay.mask)], rest)
            else:
                mask = np.ones(len(rest)) if lay.mask is None else lay.mask
                over = Layer(all_joints, top, lay.weight, mask)
                under = Layer(all_joints, base, 1.0, 1.0 - np.clip(mask * lay.weight, 0.0, 1.0))
                base, _ = blend_normalized(rest, [under, over])
        return base

    def pose(self, root: ArrayLike | None = None) -> Pose:
        return self.animator.pose(self.locals(), root)

    def state_names(self) -> list[str]:
        return [self.d.states[i].name for i in self.current]
