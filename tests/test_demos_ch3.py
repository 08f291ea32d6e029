"""Chapter-3 demos (ParseFrame, ParseMesh): their listings, GL-free."""

import numpy as np

from kinema import assets
from kinema.demos import get, run_headless
from kinema.demos.chapter3 import frame_listing, mesh_listing

from conftest import shared_path


def test_listings_of_the_builtin_character():
    s = assets.character()
    frames = frame_listing(s)
    assert frames[:3] == ["Character", "  Hips", "    Spine"]
    assert len(frames) == len(s.frames)
    assert mesh_listing(s) == ["CharacterMesh: Skinned mesh, 840 vertices, 714 faces, 21 bones"]


def test_demos_run_headless_and_scroll(monkeypatch):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)
    for name in ("parseframe", "parsemesh"):
        d = get(name)(None)
        rec = run_headless(d, 8.0, 2.0)
        assert d.source == "built-in character"
        first = rec.data["first_line"]
        if name == "parseframe":  # 22 lines, 16 visible: the listing scrolls
            assert first.max() > 0 and first.min() == 0
        else:
            assert np.all(first == 0)


def test_parsemesh_on_the_cd_tiny():
    p = shared_path("book", "cd", "Chap03", "Data", "tiny.x")
    d = get("parsemesh")(p.parents[2])
    # Chap03's tiny.x (not Chap04's): 4427 vertices and 6833 faces, as assimp also counts.
    assert d.lines == ["No Name: Skinned mesh, 4427 vertices, 6833 faces, 35 bones"]
    pf = get("parseframe")(p.parents[2])
    assert pf.lines[0] == "Scene_Root" and len(pf.lines) == 47
    assert pf.up_axis == 2  # exported Z-up
