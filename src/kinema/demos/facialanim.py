"""The book's FacialAnim (ch. 11): a lip-synced soccer report -- ``faces.x`` talking on ``body.x``.

As the CD demo (spec ch08-11 §3 item 4): the ten meshes of ``faces.x`` become one base (``neutral``)
with nine morph targets; ``speech1..5`` play in turn (their ``.x`` where the CD has one, else the
``.lwv`` converted as ConvLWV does, through ``Phoneme.ipa``), each phoneme's viseme cross-fading
into the next (``GetAnimData``), the blink on its 3301 ms triangle; face world =
YawPitchRoll(0.191017, -0.1, 0) * T(-0.062, 4.65, 0.656), camera (-4, 2, -17) -> (-4, 3, 0),
light along +Z, ``Backdrop.bmp`` behind. The five clips' sound is one track (:meth:`audio_track`);
the animation time *is* the sound position, so the window's audio clock and an MP4's muxed audio
line up with the mouth.

Keys: ``c`` cycles the schedule (book cross-fade / smoothstep / co-articulated), ``s`` eases a smile
in or out, ``h`` toggles small head motion, ``l`` toggles a 50 ms lip lead, ``m`` switches between
the GPU morph (default, as the CD's vertex-shader demo) and the CPU one (:mod:`kinema.morph.blend`).
Without the CD data: the built-in head (:mod:`kinema.assets.head`) says "hello and welcome" on a
hand-timed track over a synthesised voice-like buzz.
"""

from __future__ import annotations

import hashlib
import os
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..face import ExpressionLayer, Expression, FaceRig, HeadMotion, PhonemeTrack, face_mesh, yaw_pitch_roll
from ..face.tables import ARPABET_TO_CODE
from ..io.phonemes import PhonemeSequence
from ..math import mat4
from ..outputs import cache_folder
from ..scene import Camera, Drawable, Material, Mesh, Snapshot
from . import Demo, book_file, register

__all__ = ["FacialAnim", "Clip", "builtin_clip", "concat_wavs"]

FACE_WORLD_YPR = (0.191017, -0.1, 0.0)
FACE_WORLD_T = (-0.062, 4.65, 0.656)
SCHEDULES = ("book", "smooth", "coarticulated")


@dataclass
class Clip:
    """One speech clip: its phoneme track, its samples and where it starts in the demo's time line."""

    name: str
    track: PhonemeTrack
    samples: np.ndarray  # int16 mono
    rate: int
    start: float = 0.0

    @property
    def duration(self) -> float:
        return len(self.samples) / self.rate


def _read_wav(path: Path) -> tuple[np.ndarray, int]:
    with wave.open(str(path), "rb") as w:
        if w.getsampwidth() != 2:
            raise ValueError(f"{path}: {8 * w.getsampwidth()}-bit audio, expected 16-bit PCM")
        data = np.frombuffer(w.readframes(w.getnframes()), "<i2")
        if w.getnchannels() > 1:
            data = data.reshape(-1, w.getnchannels()).mean(axis=1).astype(np.int16)
        return data.astype(np.int16), w.getframerate()


def concat_wavs(clips: list[Clip], folder: Path | None = None) -> Path:
    """The clips' samples back to back in one mono 16-bit .wav in a cache folder (never the data's).

    The name carries a hash of the samples, so a cached file is reused only when it is the same.
    Clips at another rate than the first are resampled to it (their length in seconds is kept).
    """
    from ..face.lipsync import resample

    rate = clips[0].rate
    parts = [c.samples if c.rate == rate else np.clip(np.round(resample(c.samples, c.rate, rate)), -32768, 32767) for c in clips]
    data = np.concatenate(parts).astype("<i2").tobytes()
    key = hashlib.sha1(data).hexdigest()[:16]
    base = folder or cache_folder("facialanim")
    out = base / f"soccer-report-{key}.wav"
    if not out.exists():
        tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
        with wave.open(str(tmp), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate)
            w.writeframes(data)
        os.replace(tmp, out)
    return out


# "hello and welcome" in ARPAbet with hand-set times (ms): the built-in clip.
_BUILTIN = [("SIL", 0, 300), ("HH", 300, 360), ("AH", 360, 430), ("L", 430, 500), ("OW", 500, 680),
            ("AE", 680, 800), ("N", 800, 860), ("D", 860, 900), ("W", 900, 980), ("EH", 980, 1100),
            ("L", 1100, 1160), ("K", 1160, 1220), ("AH", 1220, 1300), ("M", 1300, 1420), ("SIL", 1420, 2000)]


def builtin_clip(rate: int = 22050) -> Clip:
    """The fallback clip: a hand-timed "hello and welcome" and a buzz shaped like it (vowels loud,
    consonants soft, silence silent) so the sound follows the mouth."""
    codes = [ARPABET_TO_CODE[p][0] for p, _, _ in _BUILTIN]
    seq = PhonemeSequence(codes, [s for _, s, _ in _BUILTIN], [e for _, _, e in _BUILTIN], name="builtin")
    n = int(rate * _BUILTIN[-1][2] / 1000)
    t = np.arange(n) / rate
    env = np.zeros(n)
    vowels = {"AH", "OW", "AE", "EH"}
    for p, s, e in _BUILTIN:
        if p == "SIL":
            continue
        a, b = int(s * rate / 1000), int(e * rate / 1000)
        env[a:b] = 0.8 if p in vowels else 0.25
    env = np.convolve(env, np.ones(200) / 200, mode="same")
    f0 = 120 + 15 * np.sin(2 * np.pi * 1.3 * t)
    phase = 2 * np.pi * np.cumsum(f0) / rate
    buzz = sum(np.sin(k * phase) / k for k in range(1, 12))
    samples = (env * buzz * 9000).clip(-32767, 32767).astype(np.int16)
    return Clip("builtin", PhonemeTrack(seq), samples, rate)


def _backdrop(image: np.ndarray, camera: Camera, distance: float = 60.0) -> Mesh:
    """A quad facing the camera at ``distance``, filling a 16:9 view at the camera's field of view."""
    fwd = camera.target - camera.eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(camera.up, fwd)
    right /= np.linalg.norm(right)
    up = np.cross(fwd, right)
    c = camera.eye + fwd * distance
    hh = distance * np.tan(camera.fov_y / 2) * 1.05
    hw = hh * 16 / 9
    p = np.array([c - right * hw + up * hh, c + right * hw + up * hh, c + right * hw - up * hh, c - right * hw - up * hh])
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
    normals = np.tile(-fwd, (4, 1))
    rgba = np.concatenate([image[..., :3], np.full(image.shape[:2] + (1,), 255, np.uint8)], axis=2)
    mat = Material("Backdrop", (1, 1, 1, 1), emissive=(0.0, 0.0, 0.0), texture="Backdrop.bmp", image=rgba)
    return Mesh("backdrop", p, [4], [0, 1, 2, 3], None, [mat], normals=normals, uvs=uvs)


@register
class FacialAnim(Demo):
    name = "facialanim"
    title = "FacialAnim (ch. 11): a lip-synced soccer report"
    chapter = 11
    description = "faces.x on body.x says speech1-5 in turn: visemes cross-fade per phoneme, blinks, sound in sync."
    duration = 35.6  # speech1-5 once (35.5 s of sound on the CD)
    audio_loop = True  # the clips cycle, speech5 -> speech1, as on the CD
    keys = {"c": "schedule", "s": "smile", "h": "head motion", "l": "50 ms lip lead", "m": "CPU/GPU morph"}

    def __init__(self, data_dir: Path | None = None) -> None:
        super().__init__(data_dir)
        self.schedule = "book"
        self.gpu_morph = True  # the CD demo morphs in its vertex shader (MorphBlend.vsh)
        self.head_motion = False
        self.lead_ms = 0.0
        self._smile_on = False
        self.expressions = ExpressionLayer()
        self._t = 0.0
        self.camera = Camera(eye=np.array([-4.0, 2.0, -17.0]), target=np.array([-4.0, 3.0, 0.0]))
        faces = book_file(self.data_dir, 11, "faces.x")
        self.body: list[Mesh] = []
        self.backdrop: Mesh | None = None
        if faces is not None and self._load_book(faces):
            self.source = "Chap11/Data (faces.x, body.x, speech1-5)"
        else:
            from ..assets.head import head

            self.face = head()
            self.clips = [builtin_clip()]
            self.face_ypr = (0.25, -0.05, 0.0)
            self.face_world = yaw_pitch_roll(*self.face_ypr) @ mat4.translation([-4.0, 3.0, 0.0])
            self.camera = Camera(eye=np.array([-4.0, 3.2, -5.5]), target=np.array([-4.0, 3.0, 0.0]))
            self.source = "built-in head and clip"
        t = 0.0
        for c in self.clips:
            c.start = t
            t += c.duration
        self.total = t
        self.head = HeadMotion(base=self.face_ypr)
        self.rigs = [self._rig(c) for c in self.clips]
        self._audio: Path | None = None

    def _load_book(self, faces: Path) -> bool:
        from .. import load
        from ..io.lwv import lwv_to_sequence, read_ipa, read_lwv
        from ..io.phonemes import read_sequence

        scene = load(faces)
        names = {m.name for m in scene.meshes}
        if "neutral" not in names:
            return False
        self.face = face_mesh(scene.meshes, "neutral")
        self.face_ypr = FACE_WORLD_YPR
        self.face_world = yaw_pitch_roll(*FACE_WORLD_YPR) @ mat4.translation(FACE_WORLD_T)
        body = book_file(self.data_dir, 11, "body.x")
        if body is not None:
            self.body = load(body).meshes
        ipa = book_file(self.data_dir, 11, "Phoneme.ipa")
        table = read_ipa(ipa) if ipa is not None else None
        self.clips = []
        for k in range(1, 6):
            wav = book_file(self.data_dir, 11, f"speech{k}.wav")
            if wav is None:
                continue
            x = book_file(self.data_dir, 11, f"speech{k}.x")
            lwv = book_file(self.data_dir, 11, f"speech{k}.lwv")
            if x is not None:
                seq = read_sequence(x)
            elif lwv is not None and table is not None:
                seq = lwv_to_sequence(read_lwv(lwv), table)
            else:
                continue
            samples, rate = _read_wav(wav)
            self.clips.append(Clip(f"speech{k}", PhonemeTrack(seq, rule="book"), samples, rate))
        if not self.clips:
            return False
        back = book_file(self.data_dir, 11, "Backdrop.bmp")
        if back is not None:
            from PIL import Image

            with Image.open(back) as im:
                self.backdrop = _backdrop(np.asarray(im.convert("RGB")), self.camera)
        return True

    def _rig(self, clip: Clip) -> FaceRig:
        return FaceRig(self.face.morph_names, clip.track, schedule=self.schedule, lead_ms=self.lead_ms, expressions=self.expressions)

    # -- time line ------------------------------------------------------------------------------
    def clip_at(self, t: float) -> tuple[int, float]:
        """Which clip plays at demo time ``t`` (the cycle repeats) and the sound position in it (ms,
        truncated as the book's ``(DWORD)(sec * 1000)``)."""
        tt = t % self.total if self.total > 0 else 0.0
        starts = np.array([c.start for c in self.clips])
        k = int(np.searchsorted(starts, tt, side="right") - 1)
        return k, float(np.floor((tt - self.clips[k].start) * 1000.0 + 1e-6))

    def weights(self, t: float) -> np.ndarray:
        """The ``(T,)`` morph weights at demo time ``t`` (phoneme time = sound position % m_Length;
        the blink runs on the demo clock)."""
        k, ms = self.clip_at(t)
        return self.rigs[k].weights([ms], idle_ms=[t * 1000.0])[0]

    def audio_track(self) -> Path | None:
        if self._audio is None:
            self._audio = concat_wavs(self.clips)
        return self._audio

    # -- drawing --------------------------------------------------------------------------------
    def _posed_face(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """CPU morph (:mod:`kinema.morph.blend`): base + sum of w_k * delta_k, normals renormalised."""
        from ..morph.blend import blend_normals, blend_positions

        m = self.face
        assert m.morph_deltas is not None
        p = blend_positions(m.positions, m.morph_deltas, w)
        n = None
        if m.morph_normal_deltas is not None and m.normals is not None:
            n = blend_normals(m.normals, m.morph_normal_deltas, w)
        return p, n

    def face_matrix(self, t: float) -> np.ndarray:
        if not self.head_motion:
            return self.face_world
        rot = self.head.matrix(t * 1000.0)
        return rot @ mat4.translation(mat4.get_translation(self.face_world))

    def snapshot(self, t: float) -> Snapshot:
        self._t = t
        w = self.weights(t)
        if self.gpu_morph:  # the renderer adds the weighted deltas in the vertex shader
            draw = [Drawable(self.face, self.face_matrix(t), morph_weights=w)]
        else:
            p, n = self._posed_face(w)
            draw = [Drawable(self.face, self.face_matrix(t), positions=p, normals=n, morph_weights=w)]
        draw += [Drawable(b) for b in self.body]
        if self.backdrop is not None:
            draw.append(Drawable(self.backdrop))
        k, ms = self.clip_at(t)
        text = f"{self.clips[k].name}  {ms / 1000:5.2f} s   schedule {self.schedule}   {'GPU' if self.gpu_morph else 'CPU'} morph" + (f"   lead {self.lead_ms:.0f} ms" if self.lead_ms else "")
        return Snapshot(draw, self.camera, background=(0.0, 0.0, 64 / 255), light_direction=np.array([0.0, 0.0, 1.0]),
                        ambient=(0.35, 0.35, 0.35), text=text)

    def poses(self, t: float) -> dict[str, np.ndarray]:
        k, ms = self.clip_at(t)
        return {"morph_weights": self.weights(t), "clip": np.array(k), "sound_ms": np.array(ms)}

    def on_key(self, key: str) -> None:
        if key == "c":
            self.schedule = SCHEDULES[(SCHEDULES.index(self.schedule) + 1) % len(SCHEDULES)]
        elif key == "h":
            self.head_motion = not self.head_motion
        elif key == "l":
            self.lead_ms = 0.0 if self.lead_ms else 50.0
        elif key == "m":
            self.gpu_morph = not self.gpu_morph
            return
        elif key == "s":
            now = self._t * 1000.0
            if "smile" in self.face.morph_names:
                self._smile_on = not self._smile_on
                a, b = (0.0, 1.0) if self._smile_on else (1.0, 0.0)
                self.expressions.expressions = [Expression("smile", np.array([now, now + 400.0]), np.array([a, b]))]
        else:
            return
        self.rigs = [self._rig(c) for c in self.clips]
