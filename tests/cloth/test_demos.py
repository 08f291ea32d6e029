"""Chapter 13's demos, GL-free: capes follow their pins and stay out of the body; the chest bounces
and springs back; the drawables carry the simulated points; keys work; the sound track is timed."""

import math
import wave

import numpy as np
import pytest

from kinema.demos import get, run_headless
from kinema.demos.chapter13 import FRAME, SoftBodyDemo, cycle_state, cycle_track
from kinema.physics.cloth_scene import bone_capsules
from tests.conftest import shared_path


def _capsule_distance(p, caps):
    a, b, r = caps[:, :3], caps[:, 3:6], caps[:, 6]
    ab = b - a
    t = np.clip(np.einsum("pck,ck->pc", p[:, None] - a[None], ab) / np.maximum(np.sum(ab * ab, 1), 1e-12), 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None] - closest, axis=2) - r[None]


def test_walker_cape_follows_bones_and_stays_out_of_the_body(monkeypatch):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    d = get("cloth")(None)
    assert d.which == "walker" and d.source == "built-in character"
    rig = d.rig
    worst = np.inf
    for k in range(1, 121):
        t = k * FRAME
        d.snapshot(t)
        c = rig.cloth
        model = rig.pose_model(t)
        M = rig.placement(t)
        pins = rig.pins.pins(model @ M)
        assert np.allclose(c.x[c.pinned], pins[c.pinned], atol=1e-9)  # the collar is on the bones
        caps = bone_capsules(rig.template, rig.template.body_world(model, M))
        worst = min(worst, float(_capsule_distance(c.x[~c.pinned], caps).min()))
    assert np.all(np.isfinite(c.x))
    assert worst > -c.config.thickness  # never inside a bone capsule by more than the thickness
    # the cape is written to the mesh the renderer draws, both sides, normals rebuilt
    snap = d.snapshot(121 * FRAME)
    cape = snap.drawables[-1]
    n = c.n_points
    assert np.array_equal(cape.positions[:n], c.x) and np.array_equal(cape.positions[n:], c.x)
    assert np.allclose(cape.normals[:n], -cape.normals[n:]) and np.allclose(np.linalg.norm(cape.normals, axis=1), 1.0)


def test_cloth_keys(monkeypatch):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    d = get("cloth")(None)
    d.snapshot(0.5)
    v0 = np.abs(d.rig.cloth.v).max()
    d.on_key("h")
    assert np.abs(d.rig.cloth.v).max() > v0 + 1.0  # the gust
    d.on_key("w")
    assert d.rig.wind_on
    d.snapshot(1.0)
    d.on_key("r")
    assert np.allclose(d.rig.cloth.x[~d.rig.cloth.pinned].std(0), d.rig.cloth.x0[~d.rig.cloth.pinned].std(0))
    d.on_key("v")
    assert d.follow
    rec = run_headless(d, 1.5, 10.0)
    assert np.all(np.isfinite(rec.data["cloth"]))


@pytest.mark.shared
@pytest.mark.parametrize("solver", ["kinema", "book"])
def test_hero_cape_on_the_cd(solver):
    root = shared_path("book", "cd")
    d = get("cloth")(root, solver=solver)
    assert d.which == "hero" and "hero.X" in d.source
    c = d.rig.cloth
    assert c.n_points == 36 and c.pinned.sum() == 8
    for k in (1, 30, 90):
        d.snapshot(k * FRAME)
        M = d.rig.placement(k * FRAME)
        assert np.allclose(c.x[c.pinned], c.placed_original(M)[c.pinned], atol=1e-6)  # the collar follows M
        assert c.x[~c.pinned, 1].min() >= -1e-6  # free points never under the ground plane (the collar is: the hero flies at y = 1)
    assert np.all(np.isfinite(c.x))
    if solver == "book":  # the book's SetForces placed every point with M on the first frame only
        assert len(c.springs) == 85  # 50 faces' unique edges (cape.X has no ClothSprings)


def test_softbody_cycle_table():
    assert cycle_state(0.0) == (10.0, -1.57, True, 0.0)
    z, yaw, allp, g = cycle_state(1250.0)
    assert math.isclose(z, 5.0) and math.isclose(yaw, -1.57 + 250 * 0.00314) and allp and g == -0.1
    assert cycle_state(2000.0) == (0.0, 0.0, False, 0.0)
    z, yaw, allp, g = cycle_state(3500.0)
    assert math.isclose(z, 5.0) and math.isclose(yaw, -0.785) and allp


@pytest.mark.parametrize("solver", ["kinema", "book"])
def test_softbody_bounces_then_springs_back(monkeypatch, solver):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    d = SoftBodyDemo(None, solver=solver)
    assert d.source == "built-in character and chest"

    def off_target(t):
        d.snapshot(t)
        c = d.chest
        z, yaw, *_ = cycle_state(d._cycle - FRAME * 1000)
        M = d.body_transform(z, yaw) if solver == "kinema" else __import__("kinema.math.mat4", fromlist=["x"]).rotation_y(yaw)
        return float(np.sqrt(np.mean(np.sum((c.x - c.placed_original(M)) ** 2, axis=1))))

    still = off_target(0.9)   # standing: on its shape
    bounce = max(off_target(1.5 + k * FRAME) for k in range(2, 20))
    settled = off_target(2.95)
    assert bounce > 5 * max(still, 1e-3)
    assert settled < 0.35 * bounce
    assert np.all(np.isfinite(d.chest.x))
    d.on_key("h")
    assert np.abs(d.chest.v).max() > 0.5


@pytest.mark.shared
def test_softbody_on_chest_x_and_its_sound():
    root = shared_path("book", "cd")
    d = get("softbody")(root)
    assert "chest.x" in d.source
    assert d.chest.n_points == 292  # chest.x has no seam-split vertices to weld
    assert d.chest.pinned.any()
    rec = run_headless(d, 2.0, 20.0)
    assert np.all(np.isfinite(rec.data["chest"]))
    snap = d.snapshot(2.0)
    chest = snap.drawables[-1]
    assert chest.positions.shape == (292, 3)  # back on the file's vertices
    track = d.audio_track()
    with wave.open(str(track)) as w:
        rate, n = w.getframerate(), w.getnframes()
        a = np.frombuffer(w.readframes(n), "<i2")
    assert n == int(d.duration * rate)
    first = np.flatnonzero(np.abs(a) > 200)[0] / rate
    assert 1.0 <= first < 1.2  # "yah" at 1.0 s into the cycle
    assert np.abs(a[int(4.0 * rate):int(4.99 * rate)]).max() < 200  # silence until the next cycle's 1.0 s


def test_cycle_track_places_the_sounds(tmp_path):
    rate = 8000
    for name, f in (("a.wav", 440.0), ("b.wav", 880.0)):
        with wave.open(str(tmp_path / name), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate)
            w.writeframes((np.sin(2 * np.pi * f * np.arange(800) / rate) * 10000).astype("<i2").tobytes())
    path = cycle_track(tmp_path / "a.wav", tmp_path / "b.wav", 8.0)
    with wave.open(str(path)) as w:
        a = np.frombuffer(w.readframes(w.getnframes()), "<i2")
    loud = np.abs(a) > 100
    starts = np.flatnonzero(loud[1:] & ~loud[:-1]) + 1
    onsets = sorted({round(s / rate, 1) for s in starts})
    assert onsets[:1] == [1.0] and 1.5 in onsets and 5.0 in onsets and 5.5 in onsets
