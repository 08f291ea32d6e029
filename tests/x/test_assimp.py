"""Agreement with the assimp CLI: frame names and parents, bone names, animation key counts.

For every corpus and CD file assimp reads, ``assimp export F out.assjson -fassjson`` is compared
with ``kinema.load(F)``. Assimp's importer reshapes a few things, reproduced here before
comparing (its XFileParser.cpp / XFileImporter.cpp):

- several root frames go under an added ``$dummy_root``; a file without frames gets ``$dummy_node``;
- a frame without meshes whose only child is an unnamed frame with meshes absorbs that child
  (``FilterHierarchy``; the child's own children are dropped with it);
- meshes are split per material and a bone appears only where it has a weight > 0;
- matrix keys come out as equally many position, rotation and scaling keys; empty animation sets
  are dropped; a channel of a node that exists gets one key for each type it lacks (ScenePreprocessor).

Coordinates are not compared here (assimp's export is right-handed); names, structure and counts are.
"""

import json
import subprocess

import numpy as np
import pytest

import kinema
from tests.conftest import need_assimp
from tests.x.test_corpus import VALID, _id


def _assimp_json(path, tmp_path, jiv: bool) -> dict | None:
    exe = need_assimp()
    out = tmp_path / "out.assjson"
    cmd = [exe, "export", str(path), str(out), "-fassjson"] + (["-jiv"] if jiv else [])
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != 0 or not out.exists():
        return None
    return json.loads(out.read_text())


def _assimp_nodes(root: dict) -> list[tuple[str, int]]:
    out: list[tuple[str, int]] = []

    def walk(n: dict, parent: int) -> None:
        i = len(out)
        out.append((n["name"], parent))
        for c in n.get("children", []):
            walk(c, i)

    walk(root, -1)
    return out


def _kinema_nodes(scene) -> list[tuple[str, int]]:
    f = scene.frames
    n = len(f)
    children: list[list[int]] = [[] for _ in range(n)]
    has_mesh = [False] * n
    for m in scene.meshes:
        if m.frame is not None:
            has_mesh[m.frame] = True
    for i, p in enumerate(f.parents.tolist()):
        if p >= 0:
            children[p].append(i)
    roots = [i for i, p in enumerate(f.parents.tolist()) if p < 0]

    def filt(i: int) -> None:  # assimp's FilterHierarchy
        if len(children[i]) == 1 and not has_mesh[i]:
            c = children[i][0]
            if f.names[c] == "" and has_mesh[c]:
                has_mesh[i] = True
                children[i] = []
        for c in children[i]:
            filt(c)

    for r in roots:
        filt(r)
    out: list[tuple[str, int]] = []

    def walk(i: int, parent: int) -> None:
        k = len(out)
        out.append((f.names[i], parent))
        for c in children[i]:
            walk(c, k)

    if not roots:
        return [("$dummy_node", -1)] if scene.meshes else []
    if len(roots) > 1:
        out.append(("$dummy_root", -1))
        for r in roots:
            walk(r, 0)
    else:
        walk(roots[0], -1)
    return out


def _kinema_bones(scene) -> set[str]:
    names: set[str] = set()
    for m in scene.meshes:
        if m.skin is None or m.n_faces == 0:
            continue
        nm = max(len(m.materials), 1)
        ok_faces = m.face_materials < nm
        used = np.zeros(m.n_vertices, bool)
        used[m.face_indices[np.repeat(ok_faces, m.face_sizes)]] = True
        for b, name in enumerate(m.skin.bone_names):
            v, w = m.skin.bone_vertices(b)
            if np.any((w > 0) & used[v]):
                names.add(name)
    return names


def _kinema_keys(scene, node_names: set[str]) -> list[list[tuple[str, int, int, int]]]:
    out = []
    for s in scene.animation_sets:
        if not s.animations:
            continue
        rows = []
        for a in s.animations:
            c = a.key_counts()
            if c["matrix"]:
                row = (a.target or "", c["matrix"], c["matrix"], c["matrix"])
            else:
                row = (a.target or "", c["position"], c["rotation"], c["scale"])
            if a.target in node_names:
                row = (row[0],) + tuple(max(k, 1) for k in row[1:])
            rows.append(row)
        out.append(rows)
    return out


def _assimp_keys(d: dict) -> list[list[tuple[str, int, int, int]]]:
    out = []
    for a in d.get("animations", []):
        out.append([(c["name"], len(c.get("positionkeys", [])), len(c.get("rotationkeys", [])), len(c.get("scalingkeys", []))) for c in a["channels"]])
    return out


#: Files assimp refuses ("no frames or meshes it understands"): the book's route file (only Route
#: and Path objects) and the speech files (only phoneme data). Asserted, not skipped: kinema
#: reads them and assimp must still refuse them, or the list is stale.
ASSIMP_REFUSES = {"book/cd/Chap02/Data/route.x", "book/cd/Chap11/Data/speech1.x", "book/cd/Chap11/Data/speech2.x"}


@pytest.mark.parametrize("path", VALID, ids=_id)
def test_agrees_with_assimp(path, tmp_path):
    need_assimp()
    scene = kinema.load(path)
    jiv = any(int(m.face_sizes.sum()) >= 65535 for m in scene.meshes)  # assimp's JSON export breaks bone weights beyond 16 bits
    d = _assimp_json(path, tmp_path, jiv)
    if _id(path) in ASSIMP_REFUSES:
        assert d is None, f"assimp now reads {_id(path)}: compare it (remove it from ASSIMP_REFUSES)"
        assert not scene.meshes and not scene.animation_sets
        return
    assert d is not None, "assimp cannot read this file"
    nodes = _kinema_nodes(scene)
    assert nodes == _assimp_nodes(d["rootnode"])
    assimp_bones = {b["name"] for m in d.get("meshes", []) for b in m.get("bones", [])}
    assert _kinema_bones(scene) == assimp_bones
    assert _kinema_keys(scene, {n for n, _ in nodes}) == _assimp_keys(d)
    for s, a in zip([s for s in scene.animation_sets if s.animations], d.get("animations", [])):
        assert (s.name or "") == a["name"]
        if s.ticks_per_second:
            assert a["tickspersecond"] == s.ticks_per_second


@pytest.mark.parametrize("fmt", ["txt", "bin", "bzip"])
@pytest.mark.parametrize("rel", ["book/cd/Chap06/Data/tiny.x", "corpus/x/assimp/models/Testwuson.X", "corpus/x/dxsdk/Media/misc/Cube.x"])
def test_assimp_reads_what_kinema_writes(rel, fmt, tmp_path):
    """Files written by kinema.io.x (save_x) are read by a third-party parser to the same structure."""
    from kinema.scene.to_x import save_x
    from tests.conftest import shared_path

    need_assimp()
    scene = kinema.load(shared_path(*rel.split("/")))
    out = tmp_path / f"out_{fmt}.x"
    save_x(scene, out, fmt)
    d = _assimp_json(out, tmp_path, jiv=False)
    assert d is not None, "assimp could not read kinema's output"
    back = kinema.load(out)
    nodes = _kinema_nodes(back)
    assert nodes == _assimp_nodes(d["rootnode"]) and nodes == _kinema_nodes(scene)
    assert _kinema_bones(back) == {b["name"] for m in d.get("meshes", []) for b in m.get("bones", [])}
    assert _kinema_keys(back, {n for n, _ in nodes}) == _assimp_keys(d) == _kinema_keys(scene, {n for n, _ in nodes})
