"""glTF export and import on hand-built scenes: coordinates, morph targets and weight animations,
skins with more than 4 influences, materials, textures, and the untrusted-texture rule."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from PIL import Image

import kinema
from kinema import conventions as cv
from kinema.anim import SceneAnimator
from kinema.errors import InputError
from kinema.math import mat4, quat
from kinema.scene import Material
from kinema.scene.to_gltf import pbr_material, save_gltf
from tests.gltf import gltf_eval
from tests.gltf.corpus import validate
from tests.gltf.scenes import morph_scene, quad_mesh, skin_scene, textured_scene


def _errors(path: Path) -> list:
    rep = validate([path])[str(path)]
    return [m for m in rep["messages"] if m["severity"] == 0]


# -- conventions ------------------------------------------------------------------------------

def test_quaternion_map_matches_the_matrix_map():
    rng = np.random.default_rng(1)
    q = quat.normalize(rng.normal(size=(50, 4)))
    a = cv.matrix_to_rh_columns(mat4.rotation_quaternion(q))  # S · Mᵀ · S, column vectors
    qr = cv.quaternion_to_rh(q)
    for k in range(50):
        np.testing.assert_allclose(gltf_eval.quat_matrix(*qr[k]), a[k, :3, :3], atol=1e-12)
    np.testing.assert_allclose(cv.quaternion_from_rh(qr), q)


def test_trs_map_composes_to_the_matrix_map():
    s, q, t = np.array([1.0, 2.0, 0.5]), quat.from_axis_angle([1, 2, 3], 0.7), np.array([4.0, -5.0, 6.0])
    m = mat4.compose(s, q, t)  # kinema row-vector S·R·T
    gs, gq, gt = cv.trs_to_rh(s, q, t)
    np.testing.assert_allclose(gltf_eval.trs(gt, gq, gs), cv.matrix_to_rh_columns(m), atol=1e-12)


def test_winding_keeps_front_faces_in_front():
    # D3D: a triangle is front when clockwise seen by a viewer looking along +z (from -z), i.e.
    # its normal cross(b-a, c-a) points at -z (towards the viewer). In glTF (right-handed,
    # counter-clockwise fronts) the front normal cross(b-a, c-a) must point at the same viewer,
    # who now sits at +z after the mirror.
    p = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0]], float)  # clockwise from -z
    n_lh = np.cross(p[1] - p[0], p[2] - p[0])
    assert n_lh[2] < 0
    q = cv.points_to_rh(p)[cv.triangles_to_rh(np.array([[0, 1, 2]]))[0]]
    n_rh = np.cross(q[1] - q[0], q[2] - q[0])
    assert n_rh[2] > 0  # towards +z, where the mirrored viewer is


# -- materials --------------------------------------------------------------------------------

def test_pbr_mapping_numbers():
    m = pbr_material(Material("a", diffuse=[0.5, 0.25, 1.0, 0.5], power=30.0, specular=[1, 1, 1], emissive=[0.1, 2.0, 0.0]))
    assert m["baseColorFactor"] == [0.5, 0.25, 1.0, 0.5] and m["alphaMode"] == "BLEND"
    assert m["roughnessFactor"] == pytest.approx(0.5)  # (2 / 32) ** 0.25
    assert m["emissiveFactor"] == [0.1, 1.0, 0.0] and m["metallicFactor"] == 0.0
    assert pbr_material(Material("b", power=30.0, specular=[0, 0, 0]))["roughnessFactor"] == 1.0
    assert pbr_material(Material("c", power=0.0, specular=[1, 1, 1]))["roughnessFactor"] == 1.0
    assert pbr_material(Material("d"))["alphaMode"] == "OPAQUE"


def test_materials_round_trip(tmp_path):
    mats = [Material("shiny", diffuse=[0.5, 0.25, 1.0, 0.5], power=30.0, specular=[0.2, 0.4, 0.6], emissive=[0.1, 0.2, 0.3]),
            Material("matte", diffuse=[1, 1, 1, 1], power=0.0, specular=[0.5, 0.5, 0.5])]
    m = quad_mesh(materials=mats, face_materials=[0, 1])
    from kinema.scene import FrameHierarchy, Scene

    out = tmp_path / "m.glb"
    save_gltf(Scene(FrameHierarchy(["f"], [-1], np.eye(4)[None]), [m], []), out)
    assert _errors(out) == []
    g = pygltflib.GLTF2().load(str(out))
    assert g.extensionsUsed == ["KHR_materials_specular"] and g.materials[0].alphaMode == "BLEND"
    back = {mat.name: mat for mat in kinema.load(out).meshes[0].materials}
    a, b = back["shiny"], back["matte"]
    np.testing.assert_allclose(a.diffuse, [0.5, 0.25, 1.0, 0.5]) and np.testing.assert_allclose(a.emissive, [0.1, 0.2, 0.3])
    assert a.power == pytest.approx(30.0, rel=1e-6)
    np.testing.assert_allclose(a.specular, [0.2, 0.4, 0.6])
    assert b.power == 0.0 and np.all(b.specular == 0)  # no highlight: roughness 1


# -- morph targets ----------------------------------------------------------------------------

def test_morph_targets_and_weight_animation(tmp_path):
    out = tmp_path / "m.glb"
    save_gltf(morph_scene(), out)
    assert _errors(out) == []
    g = pygltflib.GLTF2().load(str(out))
    gm = g.meshes[0]
    assert len(gm.primitives[0].targets) == 2 and gm.extras["targetNames"] == ["bulge", "lift"] and gm.weights == [0.0, 0.0]
    ch = [c for c in g.animations[0].channels if c.target.path == "weights"]
    assert len(ch) == 1 and g.nodes[ch[0].target.node].mesh == 0
    # at 1 s (tick 10 at 10 ticks/s) the weights are (1, 0.25): corner (1, 1, 0) + 1 · (0, 0, 0.5)
    # + 0.25 · (0, 1, 0) = (1, 1.25, 0.5) left-handed, on a frame translated by (1, 2, 3):
    # (2, 3.25, 3.5) left-handed = (2, 3.25, -3.5) in glTF.
    v = gltf_eval.mesh_vertices(g, ch[0].target.node, 0, 1.0)
    corner = np.argmin(np.linalg.norm(v - [2.0, 3.25, -3.5], axis=1))
    np.testing.assert_allclose(v[corner], [2.0, 3.25, -3.5], atol=1e-6)
    # the weights halfway between keys 1 and 2 (1.5 s): (0.75, 0.625)
    np.testing.assert_allclose(gltf_eval.sample(g, g.animations[0], ch[0], 1.5), [0.75, 0.625], atol=1e-6)
    back = kinema.load(out)
    m = back.meshes[0]
    assert m.morph_names == ["bulge", "lift"]
    src = morph_scene().meshes[0]
    ra = src.render_arrays()
    np.testing.assert_allclose(m.morph_deltas, src.morph_deltas[:, ra.source], atol=1e-7)
    mw = back.animation_sets[0].morph[0]
    assert mw.mesh == m.name
    np.testing.assert_allclose(mw.weights.values, [[0.0, 0.0], [1.0, 0.25], [0.5, 1.0]])
    np.testing.assert_allclose(mw.weights.times, [0.0, 10.0, 20.0], atol=1e-5)


# -- skins ------------------------------------------------------------------------------------

def test_skin_with_six_influences_matches_an_independent_evaluator(tmp_path):
    scene = skin_scene(6)
    out = tmp_path / "s.glb"
    doc = save_gltf(scene, out)
    assert _errors(out) == []
    g = pygltflib.GLTF2().load(str(out))
    prim = g.meshes[0].primitives[0]
    assert prim.attributes.JOINTS_1 is not None and prim.attributes.WEIGHTS_1 is not None and getattr(prim.attributes, "JOINTS_2", None) is None
    w = np.concatenate([gltf_eval.accessor(g, prim.attributes.WEIGHTS_0), gltf_eval.accessor(g, prim.attributes.WEIGHTS_1)], axis=1)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-7)
    # 6 bones + the mesh frame's joint for the unweighted vertex; the mesh frame b0 is a bone
    # too (offset ≠ I: it sits at x = 0.5), so the unweighted vertex gets a child joint of b0
    # with an identity inverse bind matrix
    assert len(g.skins[0].joints) == 7
    assert [n.name for n in g.nodes if n.name == "root"] == []  # one common root already (b0): no extra root
    anim = SceneAnimator(scene, dtype=np.float64, warn=False)
    mesh_node = next(i for i, n in enumerate(g.nodes) if n.mesh is not None)
    ra = scene.meshes[0].render_arrays()
    for tick in (0.0, 50.0, 100.0, 75.0):
        mine = anim.posed_vertices(anim.evaluate_ticks(tick, "bend", loop="clamp"))[ra.source]
        theirs = gltf_eval.mesh_vertices(g, mesh_node, 0, tick / 100.0)
        np.testing.assert_allclose(theirs, cv.points_to_rh(mine), atol=1e-5)
    assert not doc.warnings


def test_skin_roundtrip_through_kinema(tmp_path):
    from tests.gltf.poses import compare

    scene = skin_scene(6)
    out = tmp_path / "s.gltf"
    doc = save_gltf(scene, out)
    assert (tmp_path / "s.bin").is_file()
    r = compare(scene, kinema.load(out), doc.node_names, mesh_nodes=doc.mesh_nodes)
    assert r["matrix"] < 1e-6 and r["vertex"] < 1e-6 and r["times"] == 3


# -- textures and the untrusted-input rule ------------------------------------------------------

def _bmp(path: Path, color=(255, 0, 0)) -> Path:
    Image.new("RGB", (4, 2), color).save(path, format="BMP")
    return path


def test_bmp_texture_embedded_as_png(tmp_path):
    tex = _bmp(tmp_path / "skin.bmp")
    out = tmp_path / "t.glb"
    doc = save_gltf(textured_scene("skin.bmp", tex), out, texture_roots=[tmp_path])
    assert _errors(out) == [] and not doc.warnings
    g = pygltflib.GLTF2().load(str(out))
    img = g.images[0]
    assert img.mimeType == "image/png" and img.bufferView is not None
    back = kinema.load(out)
    im = back.meshes[0].materials[0].image
    assert im.shape == (2, 4, 4) and tuple(im[0, 0]) == (255, 0, 0, 255)


def test_gltf_side_files_are_named_after_the_output(tmp_path):
    tex = _bmp(tmp_path / "evil name; rm -rf.bmp")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "model.gltf"
    save_gltf(textured_scene("evil name; rm -rf.bmp", tex), out, texture_roots=[tmp_path])
    assert sorted(p.name for p in out_dir.iterdir()) == ["model.bin", "model.gltf", "model_0.png"]
    assert _errors(out) == []
    with pytest.raises(InputError, match="--force"):
        save_gltf(textured_scene("evil name; rm -rf.bmp", tex), out, texture_roots=[tmp_path])
    back = kinema.load(out)
    assert back.meshes[0].materials[0].texture_path.name == "model_0.png"


def _model_naming(tmp_path: Path, texture: str) -> Path:
    d = tmp_path / "a" / "b"
    d.mkdir(parents=True)
    x = d / "m.x"
    x.write_text(
        "xof 0303txt 0032\nMesh quad {4; 0;0;0;, 0;1;0;, 1;1;0;, 1;0;0;; 2; 3;0,1,2;, 3;0,2,3;;\n"
        " MeshTextureCoords { 4; 0;1;, 0;0;, 1;0;, 1;1;; }\n"
        f' MeshMaterialList {{ 1; 2; 0, 0; Material {{ 1;1;1;1;; 0; 0;0;0;; 0;0;0;; TextureFilename {{ "{texture}"; }} }} }}\n}}\n'
    )
    return x


@pytest.mark.parametrize("how", ["dotdot", "absolute"])
def test_texture_outside_the_input_folder_is_never_read(tmp_path, capsys, how):
    from kinema.cli import main

    secret = tmp_path / "secret.png"
    Image.new("RGB", (3, 3), (1, 2, 3)).save(secret)
    name = "../../secret.png" if how == "dotdot" else str(secret)
    x = _model_naming(tmp_path, name)
    out = tmp_path / "out.glb"
    opened: list[str] = []

    def hook(event, args):
        if event == "open" and args and isinstance(args[0], (str, bytes, Path)) and "secret" in str(args[0]):
            opened.append(str(args[0]))

    sys.addaudithook(hook)
    rc = main(["convert", str(x), str(out)])
    err = capsys.readouterr().err
    assert rc == 0 and out.is_file()
    assert "--texture-dir" in err and "secret.png" in err
    assert opened == []  # the file was never opened
    g = pygltflib.GLTF2().load(str(out))
    assert g.images == [] and b"\x01\x02\x03" not in out.read_bytes()
    assert _errors(out) == []
    # named with --texture-dir, the same texture is allowed (and now read)
    rc = main(["convert", str(x), str(out), "--force", "--texture-dir", str(tmp_path)])
    assert rc == 0 and len(pygltflib.GLTF2().load(str(out)).images) == 1 and opened


def test_symlink_out_of_the_folder_is_refused(tmp_path):
    secret = _bmp(tmp_path / "secret.bmp")
    d = tmp_path / "models"
    d.mkdir()
    (d / "skin.bmp").symlink_to(secret)
    doc = save_gltf(textured_scene("skin.bmp", d / "skin.bmp"), tmp_path / "o.glb", texture_roots=[d])
    assert any("--texture-dir" in w for w in doc.warnings)
    assert pygltflib.GLTF2().load(str(tmp_path / "o.glb")).images == []


# -- import errors ----------------------------------------------------------------------------

def test_bad_gltf_is_one_line_error(tmp_path, capsys):
    from kinema.cli import main

    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00\x10\x00\x00\x00garbage")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.glb" in err
    js = tmp_path / "bad.gltf"
    js.write_text('{"asset": {"version": "2.0"}, "nodes": [{"children": [5]}]}')
    assert main(["info", str(js)]) == 2
    assert "nodes[0].children[0]: index 5 does not exist" in capsys.readouterr().err


def test_mesh_without_triangles_and_empty_scene(tmp_path):
    from kinema.scene import FrameHierarchy, Scene

    s = Scene(FrameHierarchy.empty(), [quad_mesh(frame=None)], [])
    s.meshes.append(type(s.meshes[0])("points", np.zeros((2, 3)), [], []))
    out = tmp_path / "p.glb"
    doc = save_gltf(s, out)
    assert any("no triangles" in w for w in doc.warnings) and _errors(out) == []
    empty = tmp_path / "e.glb"
    save_gltf(Scene(), empty)
    assert _errors(empty) == []
    assert len(kinema.load(empty).meshes) == 0


@pytest.mark.gl
@pytest.mark.shared
def test_rendered_glb_looks_like_the_source(tmp_path, capsys):
    """tiny.x and its .glb (texture converted DDS -> PNG and embedded), drawn at 1 s of its set."""
    from kinema.cli import main
    from tests.conftest import shared_path

    src = shared_path("corpus", "x", "dxsdk", "Media", "Tiny", "tiny.x")
    glb = tmp_path / "tiny.glb"
    assert main(["convert", str(src), str(glb)]) == 0
    for f, png in ((src, tmp_path / "x.png"), (glb, tmp_path / "g.png")):
        assert main(["render", str(f), "-o", str(png), "--size", "160x120", "--time", "1", "--samples", "0"]) == 0
    a = np.asarray(Image.open(tmp_path / "x.png").convert("RGB"), dtype=float)
    b = np.asarray(Image.open(tmp_path / "g.png").convert("RGB"), dtype=float)
    drawn = np.abs(a - [0, 0, 64]).sum(axis=2) > 30
    assert drawn.mean() > 0.03  # the character is there
    assert np.abs(a - b).mean() < 1.0 and (np.abs(a - b).max(axis=2) > 40).mean() < 0.005


def test_gltf_image_uri_escaping_the_folder_is_refused(tmp_path):
    """A .gltf whose image URI climbs out of its folder converts without that image."""
    import json

    secret = _bmp(tmp_path / "secret.bmp", (9, 9, 9))
    d = tmp_path / "in"
    d.mkdir()
    tex = _bmp(d / "skin.bmp")
    src = d / "m.gltf"
    save_gltf(textured_scene("skin.bmp", tex), src, texture_roots=[d])
    doc = json.loads(src.read_text())
    Image.open(secret).save(tmp_path / "secret.png")
    doc["images"][0]["uri"] = "../secret.png"
    src.write_text(json.dumps(doc))
    scene = kinema.load(src)
    assert scene.meshes[0].materials[0].texture == "../secret.png"  # viewing may still show it
    out = tmp_path / "o.glb"
    res = save_gltf(scene, out, texture_roots=[d])
    assert any("--texture-dir" in w and "../secret.png" in w for w in res.warnings)
    assert pygltflib.GLTF2().load(str(out)).images == []


@pytest.mark.assimp
@pytest.mark.shared
def test_reads_assimps_glb_of_tiny(tmp_path):
    """Another writer's glTF: assimp's own .glb export of tiny.x. Its rest pose (skinned) has the
    bounds of the source; its animation keys are NaN (an assimp bug the validator reports by the
    thousand), and kinema skips those channels with a warning instead of playing NaN."""
    import subprocess

    from tests.conftest import need_assimp, shared_path

    exe = need_assimp()
    src = shared_path("corpus", "x", "dxsdk", "Media", "Tiny", "tiny.x")
    glb = tmp_path / "assimp_tiny.glb"
    subprocess.run([exe, "export", str(src), str(glb), "-fglb2"], check=True, capture_output=True, timeout=120)
    back = kinema.load(glb)
    a = SceneAnimator(kinema.load(src), dtype=np.float64, warn=False)
    b = SceneAnimator(back, dtype=np.float64, warn=False)
    (la, ha), (lb, hb) = a.bounds(), b.bounds()
    np.testing.assert_allclose(lb, la, atol=1e-3 * np.abs(la).max())
    np.testing.assert_allclose(hb, ha, atol=1e-3 * np.abs(ha).max())
    assert any("non-finite key times" in w for w in back.extras["warnings"])
    assert all(np.all(np.isfinite(t.times)) for s in back.animation_sets for an in s.animations for t in an.tracks().values())


@pytest.mark.shared
def test_info_and_pose_take_the_glb(tmp_path, capsys):
    import json

    from kinema.cli import main
    from tests.conftest import shared_path

    src = shared_path("corpus", "x", "assimp", "models", "anim_test.x")
    glb = tmp_path / "a.glb"
    assert main(["convert", str(src), str(glb)]) == 0
    capsys.readouterr()
    assert main(["info", str(glb)]) == 0
    assert "pCylinder1" in capsys.readouterr().out
    poses = []
    for f in (src, glb):
        assert main(["pose", str(f), "--time", "0.35", "--json", "--loop", "clamp"]) == 0
        poses.append(json.loads(capsys.readouterr().out)["frames"])
    shared = set(poses[0]) & set(poses[1])
    assert len(shared) >= 4
    for name in shared:
        np.testing.assert_allclose(poses[1][name], poses[0][name], atol=1e-4)


@pytest.mark.shared
def test_glb_back_to_x_keeps_whole_ticks_and_poses(tmp_path):
    """.x → .glb → .x: key times come back as the whole ticks .X needs (float32 seconds are a few
    ulps off), and the second .x poses like the first."""
    from kinema.scene.to_x import save_x
    from tests.conftest import shared_path
    from tests.gltf.poses import compare

    src = kinema.load(shared_path("corpus", "x", "assimp", "models", "anim_test.x"))
    save_gltf(src, tmp_path / "a.glb")
    back = kinema.load(tmp_path / "a.glb")
    ticks = np.concatenate([t.times for s in back.animation_sets for a in s.animations for t in a.tracks().values()])
    assert np.array_equal(ticks, np.round(ticks))
    save_x(back, tmp_path / "b.x")
    again = kinema.load(tmp_path / "b.x")
    r = compare(src, again, list(src.frames.names))
    assert r["matrix"] < 1e-4 and r["vertex"] < 1e-4 and r["sets"] == 1


@pytest.mark.shared
def test_tiny_as_gltf_with_its_texture_beside_it(tmp_path):
    from tests.conftest import shared_path

    src = shared_path("corpus", "x", "dxsdk", "Media", "Tiny", "tiny.x")
    out = tmp_path / "tiny.gltf"
    doc = save_gltf(kinema.load(src), out, texture_roots=[src.parent])
    assert not doc.warnings and _errors(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.bin", "tiny.gltf", "tiny_0.png"]
    png = np.asarray(Image.open(tmp_path / "tiny_0.png"))
    assert np.array_equal(png, np.asarray(Image.open(src.parent / "Tiny_skin.dds")))  # DDS -> PNG, pixel for pixel


def _md2(skin: str) -> bytes:
    """A one-triangle, two-frame MD2 naming ``skin`` (layout: header, skins, st, tris, frames)."""
    import struct

    skins = skin.encode().ljust(64, b"\0")
    st = struct.pack("<6h", 0, 0, 64, 0, 0, 32)
    tris = struct.pack("<6H", 0, 1, 2, 0, 1, 2)
    frames = b"".join(struct.pack("<6f", 0.1, 0.1, 0.1, 0, 0, 0) + n.ljust(16, b"\0") + bytes([10, 0, 0, 0, 0, 10, 0, 0, 0, 0, 10 + f, 0])
                      for f, n in enumerate((b"run1", b"run2")))
    ofs_skins = 68
    ofs_st = ofs_skins + len(skins)
    ofs_tris = ofs_st + len(st)
    ofs_frames = ofs_tris + len(tris)
    end = ofs_frames + len(frames)
    head = struct.pack("<17i", 0x32504449, 8, 64, 32, 40 + 12, 1, 3, 3, 1, 0, 2, ofs_skins, ofs_st, ofs_tris, ofs_frames, end, end)
    return head + skins + st + tris + frames


def test_md2_skin_path_outside_the_folder_is_never_read(tmp_path, capsys):
    from kinema.cli import main

    Image.new("RGB", (4, 4), (7, 7, 7)).save(tmp_path / "secret.png")
    d = tmp_path / "a" / "b"
    d.mkdir(parents=True)
    (d / "m.md2").write_bytes(_md2("../../secret.png"))
    out = tmp_path / "m.glb"
    assert main(["convert", str(d / "m.md2"), str(out)]) == 0
    assert "--texture-dir" in capsys.readouterr().err
    g = pygltflib.GLTF2().load(str(out))
    assert g.images == [] and _errors(out) == []
    assert len(g.animations) == 1  # the run1/run2 frames: one morph set


def test_key_framed_morph_set_round_trip(tmp_path):
    """A book-style morph set (key k shows one target, lerp between keys) becomes one-hot weights;
    glTF's weight lerp halfway between keys 1 and 2 is (0.5, 0.5): half of each target."""
    from kinema.morph.animator import MorphAnimator
    from kinema.scene import MorphAnimationSet

    scene = morph_scene()
    scene.animation_sets = []
    scene.morph_sets = [MorphAnimationSet("wave", 0, [0, 1000, 2000], [-1, 0, 1], key_names=["quad", "bulge", "lift"])]
    out = tmp_path / "w.glb"
    save_gltf(scene, out)
    assert _errors(out) == []
    g = pygltflib.GLTF2().load(str(out))
    an = g.animations[0]
    assert an.name == "wave" and [c.target.path for c in an.channels] == ["weights"]
    np.testing.assert_allclose(gltf_eval.sample(g, an, an.channels[0], 1.5), [0.5, 0.5], atol=1e-7)
    np.testing.assert_allclose(gltf_eval.sample(g, an, an.channels[0], 0.5), [0.5, 0.0], atol=1e-7)
    back = kinema.load(out)
    assert [(m.name, m.mesh, m.targets.tolist()) for m in back.morph_sets] == [("wave", 0, [-1, 0, 1])]
    np.testing.assert_allclose(back.morph_sets[0].times, [0, 1000, 2000])
    for t in (0.25, 0.5, 1.5, 2.0):
        np.testing.assert_allclose(MorphAnimator(back).weights(t, "wave", loop="clamp")[0], MorphAnimator(scene).weights(t, "wave", loop="clamp")[0], atol=1e-6)


def test_foreign_gltf_features(tmp_path):
    """A hand-written glTF (not kinema's): data-URI buffer, node matrix, sparse accessor, unnamed
    nodes, a cubic-spline channel, a POINTS primitive; every number is chosen here."""
    import base64
    import json

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4")
    idx = np.array([0, 1, 2], "<u2")
    sp_i = np.array([2], "<u2")
    sp_v = np.array([[0, 2, 0]], "<f4")  # sparse: vertex 2 moves to (0, 2, 0)
    times = np.array([0.0, 1.0], "<f4")
    cubic = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [5, 0, 0], [0, 0, 0]], "<f4")  # in, value, out per key
    blob = pos.tobytes() + idx.tobytes() + b"\0\0" + sp_i.tobytes() + b"\0\0" + sp_v.tobytes() + times.tobytes() + cubic.tobytes()
    o = np.cumsum([0, 36, 8, 4, 12, 8])
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1], "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 10, 0, 0, 1]}, {"mesh": 0, "translation": [0, 0, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}, {"attributes": {"POSITION": 0}, "mode": 0}]}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": int(o[0]), "byteLength": 36}, {"buffer": 0, "byteOffset": int(o[1]), "byteLength": 6},
                        {"buffer": 0, "byteOffset": int(o[2]), "byteLength": 2}, {"buffer": 0, "byteOffset": int(o[3]), "byteLength": 12},
                        {"buffer": 0, "byteOffset": int(o[4]), "byteLength": 8}, {"buffer": 0, "byteOffset": int(o[5]), "byteLength": 72}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 2, 0],
             "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5123}, "values": {"bufferView": 3}}},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {"bufferView": 4, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]},
            {"bufferView": 5, "componentType": 5126, "count": 6, "type": "VEC3"},
        ],
        "animations": [{"samplers": [{"input": 2, "output": 3, "interpolation": "CUBICSPLINE"}],
                        "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]}],
    }
    f = tmp_path / "f.gltf"
    f.write_text(json.dumps(doc))
    s = kinema.load(f)
    assert s.frames.names == ["node0", "node1"] and s.format == "gltf"
    m = s.meshes[0]
    assert m.n_triangles == 1 and any("mode 0" in w for w in s.extras["warnings"])
    world = s.rest_model()[m.frame]
    # vertex 2 = (0, 2, 0) (sparse) + node1 (0, 0, 1) + node0 x 10, in kinema's left-handed axes: z negated
    got = mat4.transform_points(m.positions, world)
    np.testing.assert_allclose(got[[0, 1, 2]].min(axis=0), [10, 0, -1], atol=1e-6)
    assert any(np.allclose(v, [10, 2, -1]) for v in got)
    tr = s.animation_sets[0].animations[0].position
    np.testing.assert_allclose(tr.values, [[0, 0, 0], [5, 0, 0]])  # the cubic spline's key values, played linearly
    assert any("cubic-spline" in w for w in s.extras["warnings"])


def test_primitives_sharing_vertices_out_of_order(tmp_path):
    """Primitives A (vertices P), B (vertices Q), C (P again, no indices: its 3 vertices in order):
    C draws P's 3 vertices, not as many as Q has."""
    from kinema.io.gltf import BufferBuilder

    g = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"))
    buf = BufferBuilder(g)
    p = buf.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), bounds=True)
    q = buf.accessor(np.array([[5, 0, 0], [6, 0, 0], [5, 1, 0], [9, 9, 9]], np.float32), bounds=True)
    i3 = buf.accessor(np.array([0, 1, 2], np.uint16))
    prims = [pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=a), indices=i, material=k) for k, (a, i) in enumerate(((p, i3), (q, i3), (p, None)))]
    g.meshes = [pygltflib.Mesh(primitives=prims)]
    g.materials = [pygltflib.Material(name=f"m{k}") for k in range(3)]
    g.nodes = [pygltflib.Node(mesh=0)]
    g.scenes = [pygltflib.Scene(nodes=[0])]
    g.set_binary_blob(buf.finish())
    g.save_binary(str(tmp_path / "s.glb"))
    m = kinema.load(tmp_path / "s.glb").meshes[0]
    assert m.n_vertices == 7
    tri = m.triangles[m.triangle_materials == 2][0]
    assert set(tri.tolist()) == {0, 1, 2}  # P's vertices
    tri_b = m.triangles[m.triangle_materials == 1][0]
    assert set(tri_b.tolist()) == {3, 4, 5}


@pytest.mark.gl
@pytest.mark.shared
def test_demo_runs_on_a_cd_converted_to_glb(tmp_path, capsys):
    """`kinema demo skeletalanimblend --data DIR` where DIR holds Chap06/Data/tiny.glb (no tiny.x):
    the demo loads the glTF and draws what it draws from the .x (below its caption, which names the file)."""
    import shutil

    from kinema.cli import main
    from tests.conftest import shared_path

    cd = shared_path("book", "cd")
    data = tmp_path / "cd" / "Chap06" / "Data"
    data.mkdir(parents=True)
    assert main(["convert", str(cd / "Chap06" / "Data" / "tiny.x"), str(data / "tiny.glb")]) == 0
    shutil.copy(cd / "Chap06" / "Data" / "Guide.bmp", data)
    pics = []
    for root, name in ((tmp_path / "cd", "g.png"), (cd, "x.png")):
        assert main(["demo", "skeletalanimblend", "--headless", "--data", str(root), "-o", str(tmp_path / name), "--time", "1",
                     "--size", "240x180", "--samples", "0"]) == 0
        pics.append(np.asarray(Image.open(tmp_path / name).convert("RGB"), dtype=float))
    assert "Chap06/Data/tiny.glb" in capsys.readouterr().out
    assert np.abs(pics[0][120:] - pics[1][120:]).mean() < 0.5


# -- found by the format fuzz (tests/fuzz/formats.py): a hand-written one-triangle document, each
# case one edit of it; before the fix each raised TypeError/ValueError/IndexError/AttributeError
# from pygltflib's unchecked values, or loaded NaN positions / an out-of-range morph target


def _tri_doc(positions=((0, 0, 0), (1, 0, 0), (0, 1, 0)), anim=None) -> dict:
    import base64
    import struct

    blob = struct.pack("<9f", *np.ravel(positions)) + struct.pack("<3H", 0, 1, 2) + b"\0\0" + struct.pack("<2f", 0.0, 1.0)
    blob += struct.pack("<8f", 0, 0, 0, 1, 0, 0, 0, 1)
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6},
                        {"buffer": 0, "byteOffset": 44, "byteLength": 8}, {"buffer": 0, "byteOffset": 52, "byteLength": 32}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
                      {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR"},
                      {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC4"}],
    }
    if anim is not None:
        doc["animations"] = [{"samplers": [{"input": 2, "output": 3}], "channels": [{"sampler": 0, "target": {"node": 0, "path": anim}}]}]
    return doc


def _write(tmp_path, doc, name="t.gltf"):
    import json

    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_tri_doc_loads(tmp_path):
    sc = kinema.load(_write(tmp_path, _tri_doc(anim="rotation")))
    assert sc.meshes[0].n_vertices == 3 and len(sc.animation_sets) == 1


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["accessors"][0].update(count=None), r"accessors\[0\].count is malformed \(expected an integer >= 0, found None\)"),
    (lambda d: d["bufferViews"][0].update(buffer=None), r"bufferViews\[0\].buffer is malformed \(expected an index 0..0, found None\)"),
    (lambda d: d["bufferViews"][1].update(byteLength=None), r"bufferViews\[1\].byteLength is malformed"),
    (lambda d: d["accessors"][0].update(bufferView=9), r"accessors\[0\].bufferView: index 9 does not exist"),
    (lambda d: d["accessors"][0].update(type="VEC2"), r"POSITION \(accessor 0\) is VEC2 \(expected VEC3\)"),
    (lambda d: d["accessors"][1].update(componentType=5126, count=1), r"indices \(accessor 1\) has float components"),
    (lambda d: d["nodes"][0].update(rotation=[0, 0, 0]), r"nodes\[0\].rotation is malformed \(expected 4 finite numbers"),
    (lambda d: d["meshes"][0]["primitives"][0].update(targets=[[1]]), r"targets\[0\] is malformed"),
    (lambda d: d["accessors"][0].update(bufferView=None, count=2**53), r"accessors\[0\].count is malformed \(expected at most"),
    (lambda d: d["accessors"][0].update(sparse={"count": 1, "indices": {"bufferView": 1, "componentType": 5123, "byteOffset": 100},
                                                "values": {"bufferView": 0}}), r"sparse elements do not fit"),
])
def test_malformed_document_is_one_format_error(tmp_path, edit, message):
    doc = _tri_doc()
    edit(doc)
    p = _write(tmp_path, doc)
    with pytest.raises(InputError, match=message) as ei:
        kinema.load(p)
    assert ei.value.path == p


def test_non_finite_positions_are_an_error_not_a_nan_mesh(tmp_path):
    p = _write(tmp_path, _tri_doc(positions=((0, 0, 0), (np.nan, 0, 0), (0, 1, 0))))
    with pytest.raises(InputError, match=r"POSITION \(accessor 0\) holds non-finite values") as ei:
        kinema.load(p)
    assert ei.value.path == p


def test_animation_output_of_the_wrong_width_names_the_file(tmp_path):
    doc = _tri_doc(anim="rotation")
    doc["accessors"][3].update(type="VEC3", count=2)
    p = _write(tmp_path, doc)
    with pytest.raises(InputError, match="output has 3 components for a rotation channel") as ei:
        kinema.load(p)
    assert ei.value.path == p


def test_weights_channel_on_a_mesh_without_targets_is_skipped(tmp_path):
    doc = _tri_doc(anim="weights")
    doc["accessors"][3].update(type="SCALAR", count=2)
    sc = kinema.load(_write(tmp_path, doc))
    assert sc.morph_sets == [] and any("no morph targets" in w for w in sc.extras["warnings"])


def test_empty_animation_output_loads(tmp_path):
    doc = _tri_doc(anim="translation")
    doc["accessors"][2].update(count=0)
    doc["accessors"][3].update(type="VEC3", count=0)
    kinema.load(_write(tmp_path, doc))


def test_glb_container_version_is_checked(tmp_path):
    p = tmp_path / "v3.glb"
    p.write_bytes(b"glTF\x03\x00\x00\x00\x14\x00\x00\x00\x00\x00\x00\x00JSON")
    with pytest.raises(InputError, match="GLB container version 3") as ei:
        kinema.load(p)
    assert ei.value.offset == 4
