"""The morphing demos (ch. 8-10): drivers (spec §4.34), CD data and fallbacks, CPU vs GPU drawables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinema.demos import get
from kinema.demos.morphblend import channel_weights
from kinema.demos.morphing import dolphin_scalar, water_scalar
from kinema.morph import blend_positions
from conftest import BOOK_CD, shared_path

NAMES = ["morph", "morphvs", "morphanim", "morphblend", "morphblendvs"]


def test_spec_driver_numbers() -> None:
    # §4.34
    w = [channel_weights(t)[0] for t in (125, 250, 375)]
    assert w == pytest.approx([0.5, 1.0, 0.5])
    assert dolphin_scalar(250) == pytest.approx(1.0) and dolphin_scalar(375) == pytest.approx(0.5)
    assert water_scalar(0) == pytest.approx(0.5) and water_scalar(1571) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_fallback_without_cd(tmp_path: Path, name: str) -> None:
    demo = get(name)(tmp_path)  # an empty folder: no book data
    assert demo.source == "built-in assets"
    snap = demo.snapshot(1.3)
    assert snap.drawables
    assert any(d.mesh.n_morph_targets for d in snap.drawables)


def _morphed(d) -> np.ndarray:  # noqa: ANN001
    """A drawable's vertices: its CPU positions, or the base plus its weighted deltas."""
    if d.positions is not None:
        return np.asarray(d.positions, dtype=np.float64)
    return blend_positions(d.mesh.positions, d.mesh.morph_deltas, d.morph_weights).astype(np.float64)


@pytest.mark.shared
@pytest.mark.parametrize("cpu, gpu", [("morph", "morphvs"), ("morphblend", "morphblendvs")])
def test_cd_cpu_and_vs_demos_agree(cpu: str, gpu: str) -> None:
    shared_path("book", "cd", "Chap08")
    a, b = get(cpu)(BOOK_CD), get(gpu)(BOOK_CD)
    assert a.source.startswith("Chap") and b.source == a.source
    for t in (0.25, 1.3, 3.7):
        sa, sb = a.snapshot(t), b.snapshot(t)
        ma = [d for d in sa.drawables if d.mesh.n_morph_targets]
        mb = [d for d in sb.drawables if d.mesh.n_morph_targets]
        assert ma and len(ma) == len(mb)
        for da, db in zip(ma, mb):
            assert da.positions is not None and db.positions is None and db.morph_weights is not None
            np.testing.assert_allclose(_morphed(da), _morphed(db), atol=1e-3)
            np.testing.assert_array_equal(da.world, db.world)


@pytest.mark.shared
def test_morphanim_plays_dance_with_music() -> None:
    shared_path("book", "cd", "Chap09")
    demo = get("morphanim")(BOOK_CD)
    assert demo.source == "Chap09/Data"
    assert demo.audio_track() is not None and demo.audio_track().name == "dance.wav"
    # t = 1.25 s: Figure3 -> Figure4 at 0.5 (targets 1 and 2 of Figure1)
    np.testing.assert_allclose(demo.weights(1.25), [0.0, 0.5, 0.5], atol=1e-6)
    # looping: 3.001 s wraps to 0 (book period length + 1)
    np.testing.assert_allclose(demo.weights(3.001), [0.0, 0.0, 0.0], atol=1e-6)
    snap = demo.snapshot(1.25)
    assert "Figure3 -> Figure4" in snap.text


@pytest.mark.shared
def test_morphblend_keys_toggle_channels() -> None:
    shared_path("book", "cd", "Chap10")
    demo = get("morphblend")(BOOK_CD)
    assert demo.mesh.n_morph_targets == 4
    w = demo.weights(0.125)
    assert w[0] == pytest.approx(0.5)
    demo.on_key("1")
    demo.on_key("3")
    assert demo.weights(0.125)[0] == 0.0 and demo.weights(0.125)[2] == 0.0 and demo.weights(0.125)[1] == pytest.approx(w[1])
    demo.on_key("space")
    np.testing.assert_array_equal(demo.weights(0.125), w)
    assert get("morph")(BOOK_CD).audio_track().name.lower() == "ocean.wav"


@pytest.mark.gl
@pytest.mark.shared
@pytest.mark.parametrize("name", NAMES)
def test_demo_frames_render(name: str) -> None:
    # one small picture per demo on the CD data: the morphing mesh is drawn (not just the background)
    from kinema.render.context import gl_available
    from kinema.render.renderer import Renderer

    ok, why = gl_available()
    if not ok:
        pytest.skip(why)
    shared_path("book", "cd", "Chap08")
    demo = get(name)(BOOK_CD)
    r = Renderer((96, 72))
    snap = demo.snapshot(1.3)
    snap.text = ""
    snap.sprites = []
    img = r.render_image(snap).astype(int)
    bg = np.array([0, 0, 64])
    assert (np.abs(img - bg).sum(axis=2) > 30).mean() > 0.05
    assert r.stats.draw_calls >= 1
    r.release()
