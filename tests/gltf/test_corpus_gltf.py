"""Every loadable corpus and CD model exported to .glb: Khronos-valid, read back by assimp with the
expected counts, and re-imported by kinema posing within 1e-4 (relative to the model's size) of
the source at every key time of every animation set."""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

import kinema
from tests.conftest import need_assimp
from tests.gltf.corpus import REPO, export_all, model_files, validate
from tests.gltf.poses import compare

pytestmark = pytest.mark.shared

FILES = model_files()
IDS = [str(p).split("shared/", 1)[-1] for p in FILES]


def _documented_codes() -> set[str]:
    text = (REPO / "docs" / "gltf.md").read_text()
    return set(re.findall(r"^\|\s*`([A-Z0-9_]+)`", text, re.M))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    if not FILES:
        pytest.skip("needs ../shared (corpus and book CD)")
    items = export_all(tmp_path_factory.mktemp("glb"))
    return {str(e.source): e for e in items}


@pytest.fixture(scope="module")
def reports(exported):
    outs = [e.output for e in exported.values() if e.output is not None]
    return validate(outs)


def _get(exported, path):
    """The export of ``path``, or ``None`` for a file kinema rejects (a negative corpus file, or a
    model whose loader has not landed): then the rejection must be a located InputError."""
    e = exported[str(path)]
    if e.output is None:
        assert e.load_error and str(path) in e.load_error, e.load_error
        return None
    return e


def test_the_corpus_is_there_and_mostly_loadable(exported):
    loadable = [e for e in exported.values() if e.output is not None]
    assert len(loadable) >= 90, len(loadable)
    # formats: .X in its encodings and MilkShape at least
    assert {e.scene.format for e in loadable} >= {"txt", "bin", "bzip", "tzip"}
    assert any(p.suffix.lower() == ".ms3d" for p in (e.source for e in loadable))


@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_validator_finds_no_errors(exported, reports, path):
    e = _get(exported, path)
    if e is None:
        return
    rep = reports[str(e.output)]
    errors = [(m["code"], m["pointer"], m["message"]) for m in rep["messages"] if m["severity"] == 0]
    assert rep["errors"] == 0, errors[:5]
    undocumented = {m["code"] for m in rep["messages"] if m["severity"] in (1, 2)} - _documented_codes()
    assert not undocumented, f"validator warnings/infos missing from docs/gltf.md: {undocumented}"


def _assimp_counts(exe: str, f, must: bool = True) -> dict[str, int] | None:
    r = subprocess.run([exe, "info", str(f), "--raw"], capture_output=True, text=True, timeout=120)  # raw: no mesh joining
    if not must and (r.returncode != 0 or "Nodes:" not in r.stdout):
        return None
    assert r.returncode == 0, r.stderr[-500:]
    return {k: int(re.search(rf"^{k}:\s+(\d+)", r.stdout, re.M).group(1)) for k in ("Nodes", "Meshes", "Bones", "Animations")}


def _expected_counts(scene, doc) -> dict[str, int]:
    """What assimp should see, from the *source* scene: a node per frame plus the nodes the
    exporter documents (extra meshes of a frame, frameless meshes, frameless bones, one root);
    a mesh per used material of every mesh with triangles (assimp splits primitives); per such
    mesh every joint of its skin (assimp gives each primitive the whole skin); a set per
    animation set with a key on a frame, and one per morph set with keys. Assimp adds its own root when the scene has several."""
    g = doc.gltf
    nodes = len(g.nodes) + (1 if len(g.scenes[0].nodes or []) != 1 else 0)
    assert len(g.nodes) >= len(scene.frames)
    meshes = bones = 0
    for m in scene.meshes:
        if not m.n_triangles:
            continue
        subsets = len(np.unique(m.triangle_materials))
        meshes += subsets
        if m.is_skinned:
            n_bone_frames = len({scene.frames.find(b) if scene.frames.find(b) is not None else ("missing", b) for b in m.skin.bone_names})
            idx, w, _ = m.skin.packed(m.n_vertices)
            extra = int((w.sum(axis=1) <= 0).any())
            bones += subsets * (n_bone_frames + extra)
    sets = sum(1 for s in scene.animation_sets if any(a.has_keys and scene.frames.find(a.target) is not None for a in s.animations))
    sets += sum(1 for ms in scene.morph_sets if ms.n_keys and scene.meshes[ms.mesh].n_triangles)  # one animation per morph set
    return {"Nodes": nodes, "Meshes": meshes, "Bones": bones, "Animations": sets}


@pytest.mark.assimp
@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_assimp_reads_the_glb_with_the_same_counts(exported, path):
    exe = need_assimp()
    e = _get(exported, path)
    if e is None:
        return
    got = _assimp_counts(exe, e.output)
    assert got == _expected_counts(e.scene, e.doc)
    # and, independently of kinema, against assimp's own reading of the .X source: the same
    # material subsets and animation sets (not for files whose morph-target meshes kinema folds
    # into their base mesh; node and bone counts differ by each assimp importer's conventions)
    if e.scene.format in ("txt", "bin", "tzip", "bzip") and not e.scene.morph_sets:
        ref = _assimp_counts(exe, e.source, must=False)
        if ref is not None:
            assert (got["Meshes"], got["Animations"]) == (ref["Meshes"], ref["Animations"]), (got, ref)


@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_reimport_poses_like_the_source(exported, path):
    e = _get(exported, path)
    if e is None:
        return
    back = kinema.load(e.output)
    r = compare(e.scene, back, e.doc.node_names, sheared=e.doc.sheared, mesh_nodes=e.doc.mesh_nodes)
    tol = 1e-4 * max(1.0, r["scale"])
    assert r["matrix"] <= tol and r["vertex"] <= tol and r["morph"] <= tol, r
    assert r["sets"] == sum(1 for s in e.scene.animation_sets if any(a.has_keys for a in s.animations)) + sum(
        1 for ms in e.scene.morph_sets if ms.mesh in e.doc.mesh_nodes)
