"""The CLI on morph data: info --json, pose --vertices, render of a morph set."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import kinema
from kinema.cli import main
from conftest import shared_path


@pytest.mark.shared
def test_info_json_morph_fields(capsys) -> None:
    src = shared_path("corpus", "md2", "irrlicht", "gun.md2")
    assert main(["info", "--json", str(src)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["meshes"][0]["morph_targets"] == 49  # 50 frames: the base and 49 targets
    morph = {s["name"]: s["morph_keys"] for s in info["animation_sets"] if "morph_keys" in s}
    # manifest: active(4), pow(2), idle(40), putway(4); each with the closing key
    assert morph == {"active": 5, "pow": 3, "idle": 41, "putway": 5}
    # the rest of the schema is unchanged
    assert set(info["meshes"][0]) >= {"name", "frame", "vertices", "faces", "triangles", "materials", "bones", "normals", "uvs"}


@pytest.mark.shared
def test_pose_vertices_mid_frame(tmp_path: Path, capsys) -> None:
    # idle frames 2 and 3 (file frames 6 and 7) at t = 0.15 s: the average of the two frames
    src = shared_path("corpus", "md2", "irrlicht", "gun.md2")
    out = tmp_path / "v.npy"
    assert main(["pose", str(src), "--set", "idle", "--time", "0.15", "--vertices", str(out)]) == 0
    assert "'idle02' -> 'idle03', s = 0.5" in capsys.readouterr().out
    got = np.load(out)
    from kinema.io.md2 import read_md2
    from kinema.scene.from_md2 import md2_axes

    md2 = read_md2(src)
    f6, f7 = md2.frame_names.index("idle02"), md2.frame_names.index("idle03")
    mesh = kinema.load(src).meshes[0]
    # the scene's vertices are (vertex, st) pairs: corner k of triangle j is file vertex tri_vertices[j, k]
    src_v = np.zeros(mesh.n_vertices, np.int64)
    src_v[mesh.face_indices] = md2.tri_vertices.reshape(-1)
    ref = md2_axes((md2.positions[f6].astype(np.float64) + md2.positions[f7]) / 2)[src_v]
    np.testing.assert_allclose(got, ref, atol=1e-4)


@pytest.mark.shared
def test_pose_unknown_set_lists_morph_sets(capsys) -> None:
    src = shared_path("corpus", "md2", "irrlicht", "gun.md2")
    assert main(["pose", str(src), "--set", "nope", "--time", "0"]) != 0
    assert "'idle'" in capsys.readouterr().err


@pytest.mark.gl
@pytest.mark.shared
def test_render_plays_morph_set(tmp_path: Path) -> None:
    from PIL import Image

    src = shared_path("book", "cd", "Chap09", "Data", "dummy.x")
    imgs = []
    for t in ("0", "1.25"):
        out = tmp_path / f"d{t}.png"
        assert main(["render", str(src), "-o", str(out), "--time", t, "--size", "160x120", "--samples", "0",
                     "--camera", "eye=1100,600,-1200 target=0,400,0"]) == 0
        imgs.append(np.asarray(Image.open(out)).astype(int))
    assert imgs[0].std() > 5 and np.abs(imgs[0] - imgs[1]).mean() > 0.5  # the dancer moved
