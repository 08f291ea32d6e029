"""Read glTF 2.0 (``.glb``, ``.gltf``) into a :class:`~kinema.scene.Scene` (``kinema.load``).

The inverse of :mod:`kinema.scene.to_gltf`, for any glTF, through the one right-handed →
left-handed row-vector map of :mod:`kinema.conventions`:

* nodes of the default scene → frames in depth-first order (unnamed nodes are ``node<i>``; names
  are made unique, since kinema binds bones and tracks by name);
* each node's mesh → one :class:`Mesh` on that frame; primitives become material subsets
  (``TRIANGLES`` only -- other modes are skipped with a warning); primitives sharing their
  attribute accessors share vertices; ``JOINTS_n``/``WEIGHTS_n`` + the node's skin → :class:`Skin`
  (inverse bind matrices → offset matrices); morph targets → ``morph_deltas``/``morph_normal_deltas``
  (names from ``extras.targetNames``);
* metallic-roughness → D3D material, inverting :func:`kinema.scene.to_gltf.pbr_material`
  (``power = 2 / roughness⁴ - 2``; specular colour from ``KHR_materials_specular``, else white,
  black when roughness is 1);
  embedded images are decoded into ``Material.image``, external ones become ``texture_path``
  (read later by whoever shows them; converters check them against their texture roots);
* animations → animation sets: times × ticks-per-second (``extras.ticksPerSecond``, written by
  kinema, else :data:`kinema.timing.DEFAULT_TICKS_PER_SECOND`); a node with only some channels
  gets its rest value for the others as one key (a kinema track replaces the whole matrix);
  ``weights`` channels that show one target (or none) at every key → key-framed morph sets
  (:class:`~kinema.scene.morph.MorphAnimationSet`, played by :mod:`kinema.morph`), other weight
  channels → :class:`~kinema.scene.animation.MorphWeights` of their set (kept, not played).
"""

from __future__ import annotations

import io
from os import PathLike
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pygltflib
from numpy.typing import NDArray

from .. import conventions as cv
from ..errors import FormatError, naming
from ..io.gltf import load_document, read_accessor
from ..math import mat4
from ..timing import DEFAULT_TICKS_PER_SECOND
from .animation import Animation, AnimationSet, KeyTrack, MorphWeights
from .frames import FrameHierarchy
from .mesh import Material, Mesh, Skin
from .morph import BASE, MorphAnimationSet
from .scene import Scene

__all__ = ["load_gltf"]


def _node_local(node: pygltflib.Node) -> NDArray[np.float64]:
    if node.matrix is not None and len(node.matrix) == 16 and not np.allclose(node.matrix, np.eye(4).reshape(16)):
        a = np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T  # column-major
        return cv.matrix_from_rh_columns(a)
    s, q, t = _rest_trs(node)
    return mat4.compose(s, q, t)


def _rest_trs(node: pygltflib.Node) -> tuple[NDArray, NDArray, NDArray]:
    """The node's rest scale, rotation and translation in kinema's convention."""
    s = np.asarray(node.scale if node.scale is not None else (1.0, 1.0, 1.0), dtype=np.float64)
    q = np.asarray(node.rotation if node.rotation is not None else (0.0, 0.0, 0.0, 1.0), dtype=np.float64)
    t = np.asarray(node.translation if node.translation is not None else (0.0, 0.0, 0.0), dtype=np.float64)
    if node.matrix is not None and len(node.matrix) == 16 and not np.allclose(node.matrix, np.eye(4).reshape(16)):
        return mat4.decompose(cv.matrix_from_rh_columns(np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T))
    return s, cv.quaternion_from_rh(q), cv.points_from_rh(t)


def _unique(names: list[str]) -> list[str]:
    seen: set[str] = set()
    out = []
    for n in names:
        name, k = n, 1
        while name in seen:
            name, k = f"{n}.{k}", k + 1
        seen.add(name)
        out.append(name)
    return out


def _material(g: pygltflib.GLTF2, blobs: list[bytes], index: int | None, base: Path, warnings: list[str]) -> Material:
    if index is None or not 0 <= index < len(g.materials):
        return Material.default()
    gm = g.materials[index]
    pbr = gm.pbrMetallicRoughness or pygltflib.PbrMetallicRoughness()
    rough = float(pbr.roughnessFactor if pbr.roughnessFactor is not None else 1.0)
    if rough >= 1.0 or rough <= 0.0:
        power, spec = 0.0, np.zeros(3)
    else:
        ext = (gm.extensions or {}).get("KHR_materials_specular") or {}
        power, spec = 2.0 / rough ** 4 - 2.0, np.asarray(ext.get("specularColorFactor", (1.0, 1.0, 1.0)), dtype=np.float64)
    mat = Material(name=gm.name or f"material{index}", diffuse=list(pbr.baseColorFactor or (1, 1, 1, 1)), power=power, specular=spec,
                   emissive=list(gm.emissiveFactor or (0, 0, 0)))
    tex = pbr.baseColorTexture
    if tex is not None and 0 <= tex.index < len(g.textures):
        src = g.textures[tex.index].source
        if src is not None and 0 <= src < len(g.images):
            img = g.images[src]
            if img.uri and not img.uri.startswith("data:"):
                mat.texture = unquote(img.uri)
                mat.texture_path = base / mat.texture
                if not mat.texture_path.is_file():
                    warnings.append(f"material {mat.name!r}: image {img.uri!r} not found")
                    mat.texture_path = None
            else:
                mat.texture = img.name or f"image{src}"
                try:
                    from PIL import Image

                    from ..io.gltf import image_bytes

                    data, why = image_bytes(g, blobs, src, base)
                    if data is None:
                        warnings.append(f"material {mat.name!r}: {why}")
                    else:
                        with Image.open(io.BytesIO(data)) as im:
                            mat.image = np.asarray(im.convert("RGBA"))
                except (OSError, ValueError, SyntaxError, FormatError) as e:
                    warnings.append(f"material {mat.name!r}: image {src} could not be decoded ({e})")
    return mat


def load_gltf(path: str | PathLike[str]) -> Scene:
    """Load a glTF 2.0 file (binary or JSON) as a kinema scene."""
    path = Path(path)
    with naming(path):  # (a mesh, track or sampler check names no file)
        return _load_gltf(path)


def _load_gltf(path: Path) -> Scene:
    g, blobs = load_document(path)
    warnings: list[str] = []

    def acc(i: int, what: str = "", types: tuple[str, ...] | None = None, count: int | None = None, ints: bool = False,
            finite: bool = True) -> NDArray:
        """Accessor ``i`` read for ``what``: of one of ``types``, ``count`` elements, integer
        components if ``ints``, finite values if ``finite`` (else a FormatError saying which)."""
        a = g.accessors[i]
        label = f"{what or 'accessor'} (accessor {i})"
        if types is not None and a.type not in types:
            raise FormatError(f"{label} is {a.type}", path=path, expected=" or ".join(types))
        if ints and a.componentType == pygltflib.FLOAT:
            raise FormatError(f"{label} has float components", path=path, expected="integer components (5121, 5123 or 5125)")
        if count is not None and a.count != count:
            raise FormatError(f"{label} has {a.count} elements", path=path, expected=f"{count} (the POSITION count)")
        out = read_accessor(g, blobs, i, path)
        if finite and out.dtype.kind == "f" and not np.all(np.isfinite(out)):
            raise FormatError(f"{label} holds non-finite values", path=path, expected="finite numbers")
        return out

    nn = len(g.nodes)  # (every index below was checked by load_document: io.gltf.validate_document)
    # depth-first order from the scene's roots
    if g.scenes:
        sc = g.scenes[g.scene if g.scene is not None and 0 <= g.scene < len(g.scenes) else 0]
        roots = list(sc.nodes or [])
    else:
        child = {c for n in g.nodes for c in (n.children or [])}
        roots = [i for i in range(nn) if i not in child]
    order: list[int] = []
    parent_of: list[int] = []
    frame_of: dict[int, int] = {}
    stack = [(r, -1) for r in reversed(roots)]
    while stack:
        i, p = stack.pop()
        if i in frame_of:
            raise FormatError(f"node {i} is reached twice (the node graph is not a tree)", path=path)
        frame_of[i] = len(order)
        order.append(i)
        parent_of.append(p)
        for c in reversed(g.nodes[i].children or []):
            stack.append((c, frame_of[i]))
    names = _unique([g.nodes[i].name or f"node{i}" for i in order])
    frames = FrameHierarchy(names, np.array(parent_of, dtype=np.int32), np.array([_node_local(g.nodes[i]) for i in order]).reshape(-1, 4, 4))
    meshes: list[Mesh] = []
    mesh_of_node: dict[int, int] = {}
    mesh_names: list[str] = []
    for i in order:
        node = g.nodes[i]
        if node.mesh is None:
            continue
        m = _mesh(g, acc, node, i, frame_of, names, blobs, path, warnings)
        if m is not None:
            mesh_of_node[i] = len(meshes)
            meshes.append(m)
            mesh_names.append(m.name)
    for m, n in zip(meshes, _unique(mesh_names)):
        m.name = n
    sets: list[AnimationSet] = []
    morph_sets: list[MorphAnimationSet] = []
    for k, a in enumerate(g.animations):
        aset = _animation(g, acc, a, k, frame_of, names, mesh_of_node, meshes, warnings)
        # weight tracks that show one target (or the base) at each key are key-framed morph sets,
        # which kinema plays; others stay free weight tracks of their set
        for mw in list(aset.morph):
            ms = _as_morph_set(aset.name or f"animation{k}", mw, meshes, aset.ticks_per_second or DEFAULT_TICKS_PER_SECOND)
            if ms is not None:
                morph_sets.append(ms)
                aset.morph.remove(mw)
        if aset.animations or aset.morph:
            sets.append(aset)
    tps = next((s.ticks_per_second for s in sets if s.ticks_per_second), None)
    with open(path, "rb") as fh:
        binary = fh.read(4) == b"glTF"
    scene = Scene(frames=frames, meshes=meshes, animation_sets=sets, ticks_per_second=tps, source=path,
                  format="glb" if binary else "gltf", name=path.stem, morph_sets=morph_sets)
    scene.extras["warnings"] = warnings
    return scene


def _mesh(g, acc, node, node_index: int, frame_of: dict[int, int], names: list[str], blobs, path: Path, warnings: list[str]) -> Mesh | None:  # type: ignore[no-untyped-def]
    frame = frame_of[node_index]
    gm = g.meshes[node.mesh]
    label = f"mesh {gm.name or node.mesh!r}"
    pos_parts, nrm_parts, uv_parts, col_parts, jw_parts, tgt_parts, tri_parts, mat_ids = [], [], [], [], [], [], [], []
    materials: list[Material] = []
    mat_index: dict[int | None, int] = {}
    shared: dict[tuple, tuple[int, int]] = {}  # attribute accessor set -> (vertex offset, count)
    nv = 0
    for pi, prim in enumerate(gm.primitives):
        mode = 4 if prim.mode is None else prim.mode
        if mode != 4:
            warnings.append(f"{label} primitive {pi}: mode {mode} is not TRIANGLES; skipped")
            continue
        a = prim.attributes
        if a.POSITION is None:
            warnings.append(f"{label} primitive {pi}: no POSITION; skipped")
            continue
        key = tuple(sorted((k, v) for k, v in vars(a).items() if v is not None)) + (tuple(tuple(sorted(vars(t).items())) if not isinstance(t, dict) else tuple(sorted(t.items())) for t in (prim.targets or [])),)
        if key in shared:
            base, count = shared[key]
        else:
            p = acc(a.POSITION, f"{label} primitive {pi} POSITION", ("VEC3",)).astype(np.float64).reshape(-1, 3)
            count = len(p)
            where = f"{label} primitive {pi}"
            base = nv
            shared[key] = (base, count)
            pos_parts.append(cv.points_from_rh(p))
            nrm_parts.append(None if a.NORMAL is None else cv.points_from_rh(acc(a.NORMAL, f"{where} NORMAL", ("VEC3",), count).reshape(-1, 3)))
            uv_parts.append(None if a.TEXCOORD_0 is None else acc(a.TEXCOORD_0, f"{where} TEXCOORD_0", ("VEC2",), count).astype(np.float64).reshape(-1, 2))
            if a.COLOR_0 is not None:
                c = acc(a.COLOR_0, f"{where} COLOR_0", ("VEC3", "VEC4"), count).astype(np.float64)
                c = np.concatenate([c, np.ones((len(c), 1))], axis=1) if c.shape[1] == 3 else c
                col_parts.append(c)
            else:
                col_parts.append(None)
            j_sets = []
            s = 0
            while getattr(a, f"JOINTS_{s}", None) is not None and getattr(a, f"WEIGHTS_{s}", None) is not None:
                j_sets.append((acc(getattr(a, f"JOINTS_{s}"), f"{where} JOINTS_{s}", ("VEC4",), count, ints=True).astype(np.int64),
                               acc(getattr(a, f"WEIGHTS_{s}"), f"{where} WEIGHTS_{s}", ("VEC4",), count).astype(np.float64)))
                s += 1
            jw_parts.append(j_sets)
            tg = []
            for t in prim.targets or []:
                td = t if isinstance(t, dict) else vars(t)
                dp = (cv.points_from_rh(acc(td["POSITION"], f"{where} morph target POSITION", ("VEC3",), count).reshape(-1, 3))
                      if td.get("POSITION") is not None else np.zeros((count, 3)))
                dn = cv.points_from_rh(acc(td["NORMAL"], f"{where} morph target NORMAL", ("VEC3",), count).reshape(-1, 3)) if td.get("NORMAL") is not None else None
                tg.append((dp, dn))
            tgt_parts.append(tg)
            nv += count
        idx = acc(prim.indices, f"{label} primitive {pi} indices", ("SCALAR",), ints=True).astype(np.int64).reshape(-1) if prim.indices is not None else np.arange(count)
        if len(idx) % 3:
            raise FormatError(f"{label} primitive {pi}: {len(idx)} indices is not a multiple of 3", path=path)
        if len(idx) and (idx.min() < 0 or idx.max() >= count):
            raise FormatError(f"{label} primitive {pi}: index out of range 0..{count - 1}", path=path)
        tri_parts.append(cv.triangles_to_rh(idx.reshape(-1, 3)) + base)
        if prim.material not in mat_index:
            mat_index[prim.material] = len(materials)
            materials.append(_material(g, blobs, prim.material, path.parent, warnings))
        mat_ids.append(np.full(len(idx) // 3, mat_index[prim.material], np.int32))
    if not pos_parts:
        return None

    def cat(parts, width, fill):  # type: ignore[no-untyped-def]
        if all(p is None for p in parts):
            return None
        return np.concatenate([p if p is not None else np.full((len(q), width), fill) for p, q in zip(parts, pos_parts)])

    positions = np.concatenate(pos_parts)
    tris = np.concatenate(tri_parts) if tri_parts else np.zeros((0, 3), np.int64)
    mesh = Mesh(
        name=gm.name or names[frame], positions=positions, face_sizes=np.full(len(tris), 3, np.int32), face_indices=tris.reshape(-1),
        face_materials=np.concatenate(mat_ids) if mat_ids else None, materials=materials, frame=frame,
        normals=cat(nrm_parts, 3, 0.0), uvs=cat(uv_parts, 2, 0.0), colors=cat(col_parts, 4, 1.0),
    )
    nt = max((len(t) for t in tgt_parts), default=0)
    if nt:
        d = np.zeros((nt, nv, 3), np.float32)
        dn = np.zeros((nt, nv, 3), np.float32)
        has_n = False
        off = 0
        for part, tg in zip(pos_parts, tgt_parts):
            for k, (dp, dnn) in enumerate(tg):
                d[k, off:off + len(part)] = dp
                if dnn is not None:
                    dn[k, off:off + len(part)] = dnn
                    has_n = True
            off += len(part)
        mesh.morph_deltas = d
        mesh.morph_normal_deltas = dn if has_n else None
        names_t = (gm.extras or {}).get("targetNames") if isinstance(gm.extras, dict) else None
        mesh.morph_names = [str(x) for x in names_t][:nt] if isinstance(names_t, list) else [f"target{k}" for k in range(nt)]
    if node.skin is not None:
        sk = g.skins[node.skin]
        ibm = (acc(sk.inverseBindMatrices, f"skin {node.skin} inverseBindMatrices", ("MAT4",), len(sk.joints))
               if sk.inverseBindMatrices is not None else np.broadcast_to(np.eye(4), (len(sk.joints), 4, 4)))
        offsets = cv.matrix_from_rh_columns(np.asarray(ibm, dtype=np.float64))
        vs, bs, ws = [], [], []
        off = 0
        for part, sets in zip(pos_parts, jw_parts):
            for jj, ww in sets:
                sel = ww > 0
                v = np.broadcast_to(np.arange(len(part))[:, None] + off, ww.shape)[sel]
                b = jj[sel]
                if len(b) and (b.min() < 0 or b.max() >= len(sk.joints)):
                    raise FormatError(f"{label}: joint index out of range 0..{len(sk.joints) - 1}", path=path)
                vs.append(v)
                bs.append(b)
                ws.append(ww[sel])
            off += len(part)
        # bones named after their joints' frames (unique names), so kinema binds them by name
        bone_names = [names[frame_of[j]] if j in frame_of else (g.nodes[j].name or f"node{j}") for j in sk.joints]
        if vs:
            mesh.skin = Skin(bone_names, offsets, np.concatenate(vs), np.concatenate(bs), np.concatenate(ws))
        else:
            mesh.skin = Skin(bone_names, offsets, [], [], [])
    return mesh


def _snap_ticks(times: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ticks computed from float32 seconds land a few ulps off the whole ticks a .X file (or
    kinema's exporter) had: when every key is that close to a whole tick, snap them all."""
    r = np.round(times)
    tol = 1e-4 + 4 * np.finfo(np.float32).eps * np.abs(times)
    return r if np.all(np.abs(times - r) <= tol) else times


def _as_morph_set(name: str, mw: MorphWeights, meshes: list[Mesh], tps: float) -> MorphAnimationSet | None:
    w = np.asarray(mw.weights.values, dtype=np.float64)
    if w.ndim != 2 or not len(w):
        return None
    ones = np.isclose(w, 1.0, atol=1e-6)
    zeros = np.abs(w) <= 1e-6
    if not np.all(ones | zeros) or np.any(ones.sum(axis=1) > 1):
        return None
    mesh = next(i for i, m in enumerate(meshes) if m.name == mw.mesh)
    targets = np.where(ones.any(axis=1), ones.argmax(axis=1), BASE)
    names = [meshes[mesh].morph_names[t] if t >= 0 and t < len(meshes[mesh].morph_names) else meshes[mesh].name for t in targets]
    return MorphAnimationSet(name, mesh, mw.weights.times, targets, key_names=names, ticks_per_second=tps)


def _animation(g, acc, a, k: int, frame_of: dict[int, int], names: list[str], mesh_of_node: dict[int, int], meshes: list[Mesh], warnings: list[str]) -> AnimationSet:  # type: ignore[no-untyped-def]
    extras = a.extras if isinstance(a.extras, dict) else {}
    tps = float(extras.get("ticksPerSecond") or DEFAULT_TICKS_PER_SECOND)
    label = f"animation {a.name or k!r}"
    per_node: dict[int, dict[str, KeyTrack]] = {}
    morph: list[MorphWeights] = []
    for c in a.channels:
        if c.target is None or c.target.node is None or c.target.node not in frame_of:
            continue
        smp = a.samplers[c.sampler]
        times = acc(smp.input, f"{label} sampler {c.sampler} input", ("SCALAR",), finite=False).astype(np.float64).reshape(-1)
        vals = acc(smp.output, f"{label} sampler {c.sampler} output", finite=False).astype(np.float64)
        vals = vals.reshape(len(vals), int(np.prod(vals.shape[1:]))) if vals.ndim > 1 else vals.reshape(-1, 1)
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(vals))):
            warnings.append(f"{label}: channel {c.target.path!r} of node {c.target.node} has non-finite key times or values; skipped")
            continue
        if len(times) > 1 and np.any(np.diff(times) <= 0):
            warnings.append(f"{label}: channel {c.target.path!r} of node {c.target.node}: key times do not increase; skipped")
            continue
        interp = smp.interpolation or "LINEAR"
        per_key = 3 if interp == "CUBICSPLINE" else 1
        if c.target.path == "weights":
            nt = meshes[mesh_of_node[c.target.node]].n_morph_targets if c.target.node in mesh_of_node else None
            if nt == 0:
                warnings.append(f"{label}: weights channel of node {c.target.node}, whose mesh has no morph targets; skipped")
                continue
            if nt is not None and vals.size != len(times) * per_key * nt:
                raise FormatError(f"{label}: sampler {c.sampler} has {vals.size} weights for {len(times)} keys of {nt} morph targets")
        elif len(vals) != len(times) * per_key:
            raise FormatError(f"{label}: sampler {c.sampler} has {len(times)} times and {len(vals)} values",
                              expected=f"{len(times) * per_key}" + (" (3 per key: CUBICSPLINE)" if per_key == 3 else ""))
        width = {"translation": 3, "scale": 3, "rotation": 4}.get(c.target.path)
        if width is not None and vals.shape[1] != width:
            raise FormatError(f"{label}: sampler {c.sampler} output has {vals.shape[1]} components for a {c.target.path} channel", expected=str(width))
        if interp == "CUBICSPLINE":
            vals = vals.reshape(len(times), 3, -1)[:, 1]
            warnings.append(f"{label}: cubic-spline keys played linearly")
        elif interp == "STEP":
            warnings.append(f"{label}: step keys played linearly")
        ticks = _snap_ticks(times * tps)
        path = c.target.path
        if path == "weights":
            node = c.target.node
            if node in mesh_of_node:
                nt = meshes[mesh_of_node[node]].n_morph_targets or 1
                morph.append(MorphWeights(meshes[mesh_of_node[node]].name, KeyTrack(ticks, vals.reshape(len(times), nt))))
            continue
        if len(vals) != len(times):
            raise FormatError(f"{label}: sampler {c.sampler} has {len(times)} times and {len(vals)} values")
        if path == "translation":
            per_node.setdefault(c.target.node, {})["position"] = KeyTrack(ticks, cv.points_from_rh(vals))
        elif path == "rotation":
            per_node.setdefault(c.target.node, {})["rotation"] = KeyTrack(ticks, cv.quaternion_from_rh(vals))
        elif path == "scale":
            per_node.setdefault(c.target.node, {})["scale"] = KeyTrack(ticks, vals)
    anims = []
    for node, tracks in per_node.items():
        s, q, t = _rest_trs(g.nodes[node])
        for ch, rest in (("scale", s), ("rotation", q), ("position", t)):
            if ch not in tracks:
                tracks[ch] = KeyTrack([0.0], np.asarray(rest, dtype=np.float64)[None])
        anims.append(Animation(target=names[frame_of[node]], **tracks))
    return AnimationSet(a.name or f"animation{k}", anims, tps, morph=morph)
