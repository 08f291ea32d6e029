"""Build a :class:`~kinema.scene.Scene` from an .X file (what ``kinema.load`` calls for .X).

What becomes what:

- ``Frame`` -> a frame (depth-first, file order; unnamed frames get the name ``""``), its local
  matrix from its ``FrameTransformMatrix`` (identity without one);
- ``Mesh`` inside a frame (inline or by reference) -> a :class:`Mesh` on that frame; a top-level
  mesh nobody references -> a mesh on no frame. Polygons are kept as stored (``Mesh.triangles``
  fan-triangulates, keeping each face's material id); ``MeshNormals`` with their own face
  indices, ``MeshTextureCoords``, ``MeshVertexColors``, ``VertexDuplicationIndices``,
  ``MeshMaterialList`` with inline and referenced ``Material`` s, ``TextureFilename`` (also
  spelled ``TextureFileName``) resolved relative to the file, case-insensitively when the exact
  name is missing; ``DeclData``/``FVFData`` normals and uvs where the mesh has none of its own,
  DeclData tangents/binormals and every further texture coordinate set (``Mesh.uv_sets``);
- ``XSkinMeshHeader`` + ``SkinWeights`` -> :class:`Skin`;
- ``AnimationSet``/``Animation``/``AnimationKey`` (types 0-4; 3 and 4 are matrices),
  ``AnimationOptions``, ``AnimTicksPerSecond`` -> :class:`AnimationSet` s;
- ``MorphAnimationSet`` (the book's template, with or without MeshConv's ``Loop``) ->
  ``scene.morph_sets``, its key meshes folded into morph targets of a base (:mod:`.morph_x`);
- other data objects of non-standard templates -> ``scene.extras[template_name]`` (XObjects);
  warnings (restriction violations, animations whose frame is missing, missing textures ...)
  -> ``scene.extras["warnings"]``.
"""

from __future__ import annotations

import copy
import os
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import XFileError
from ..io.x import TemplateRegistry, XFile, XObject, XReference, read
from ..io.x.templates import standard_names
from ..io.x.values import Ragged, StructArray
from ..math import quat
from .animation import KEY_TYPES, Animation, AnimationSet, KeyTrack
from .frames import FrameHierarchy
from .mesh import Material, Mesh, Skin
from .scene import Scene

__all__ = ["load_x", "scene_from_xfile"]

_STANDARD = {n.lower() for n in standard_names()}


def load_x(
    path: str | PathLike[str],
    *,
    rotation_keys: str = "conjugate",
    ticks_per_second: float | None = None,
    skip_unknown: bool = True,
    strict: bool = False,
    templates: TemplateRegistry | None = None,
) -> Scene:
    """Load an .X file as a scene.

    ``rotation_keys``: ``"conjugate"`` (default; D3DX tools' reading of ``w, x, y, z`` keys) or
    ``"book"`` (the book's CD code, unconjugated) -- see :func:`kinema.math.quat.from_x_rotation_key`.
    ``ticks_per_second``: used when the file has no ``AnimTicksPerSecond`` (default ``None``:
    left unset; players then use :data:`kinema.timing.DEFAULT_TICKS_PER_SECOND`).
    ``skip_unknown``/``strict``/``templates``: passed to :func:`kinema.io.x.read`; unlike
    ``read``, loading a scene skips data objects of undeclared templates by default (a warning
    in ``scene.extras["warnings"]``): a scene needs frames, meshes and animations, and files
    written for programs that register their own templates (the SDK's StateManager scene.x)
    should still load. Pass ``skip_unknown=False`` to make them errors.
    """
    if rotation_keys not in ("conjugate", "book"):
        raise XFileError(f"unknown rotation_keys {rotation_keys!r}", expected="'conjugate' or 'book'")
    xf = read(path, templates=templates, skip_unknown=skip_unknown, strict=strict)
    return scene_from_xfile(xf, rotation_keys=rotation_keys, ticks_per_second=ticks_per_second)


def _matrix(obj: XObject) -> np.ndarray:
    m = obj.values.get("frameMatrix", {})
    arr = m.get("matrix") if isinstance(m, dict) else None
    if arr is None:
        return np.eye(4)
    return np.asarray(arr, dtype=np.float64).reshape(4, 4)


def _target(c: Any) -> XObject | None:
    return c.target if isinstance(c, XReference) else c


def _is(obj: XObject | None, name: str) -> bool:
    return obj is not None and obj.template.name.lower() == name


class _Builder:
    def __init__(self, xf: XFile, rotation_keys: str, ticks_per_second: float | None) -> None:
        self.xf = xf
        self.rotation_keys = rotation_keys
        self.default_tps = ticks_per_second
        self.base = xf.path.parent if xf.path is not None else Path.cwd()
        self.warnings: list[str] = list(xf.warnings)
        self.names: list[str] = []
        self.parents: list[int] = []
        self.locals: list[np.ndarray] = []
        self.meshes: list[Mesh] = []
        self.mesh_cache: dict[int, Mesh] = {}
        self.referenced_meshes: set[int] = set()
        self.extras: dict[str, list[Any]] = {}
        self.sets: list[AnimationSet] = []
        self.tps: float | None = None
        self._dir_cache: dict[Path, dict[str, str]] = {}
        self._texture_cache: dict[str, Path | None] = {}

    def warn(self, msg: str, obj: XObject | XReference | None = None) -> None:
        if obj is not None:
            msg = str(self.xf.error(msg, obj))
        self.warnings.append(msg)

    # ----- hierarchy ------------------------------------------------------------------------
    def build(self) -> Scene:
        # meshes referenced from frames are instanced there, not at top level
        stack = [o for o in self.xf.objects if _is(o, "frame")]
        while stack:
            fr = stack.pop()
            for c in fr.children:
                if isinstance(c, XReference):
                    if c.target is not None and _is(c.target, "mesh"):
                        self.referenced_meshes.add(id(c.target))
                elif _is(c, "frame"):
                    stack.append(c)
        for obj in self.xf.objects:
            self.top_level(obj)
        frames = FrameHierarchy(self.names, np.asarray(self.parents, np.int32), np.asarray(self.locals).reshape(-1, 4, 4) if self.locals else np.zeros((0, 4, 4)))
        tps = self.tps if self.tps is not None else self.default_tps
        for s in self.sets:
            s.ticks_per_second = tps
        self.check_targets(frames)
        # morph (book ch. 9): MorphAnimationSet objects -> scene.morph_sets, key meshes -> targets (scene/morph_x.py)
        morph_objs = self.extras.pop("MorphAnimationSet", [])
        morph_sets = []
        if morph_objs:
            from .morph_x import morph_sets_from_x

            self.meshes, morph_sets = morph_sets_from_x(self.meshes, morph_objs, self.xf, self.warn)
        if self.warnings:
            self.extras["warnings"] = self.warnings
        xf = self.xf
        return Scene(
            frames=frames,
            meshes=self.meshes,
            animation_sets=self.sets,
            ticks_per_second=tps,
            source=xf.path,
            format=xf.format,
            float_size=xf.float_size,
            templates=list(xf.declared_templates),
            extras=self.extras,
            name=xf.path.stem if xf.path is not None else "",
            morph_sets=morph_sets,
        )

    def top_level(self, obj: XObject) -> None:
        name = obj.template.name.lower()
        if name == "frame":
            self.frame(obj, -1)
        elif name == "mesh":
            if id(obj) not in self.referenced_meshes:
                self.meshes.append(self.mesh(obj, None))
        elif name == "animationset":
            self.sets.append(self.animation_set(obj))
        elif name == "animticksPerSecond".lower():
            self.tps = float(obj.values.get("AnimTicksPerSecond", 0)) or None
        elif name == "animation":
            self.warn("top-level Animation outside any AnimationSet ignored", obj)
        elif name in ("header", "material"):
            pass
        else:
            self.extras.setdefault(obj.template.name, []).append(obj)
            self.nested_extras(obj)

    def nested_extras(self, obj: XObject) -> None:
        for c in obj.children:
            if isinstance(c, XObject):
                if c.template.name.lower() not in _STANDARD:
                    self.extras.setdefault(c.template.name, []).append(c)
                self.nested_extras(c)

    def frame(self, obj: XObject, parent: int) -> None:
        idx = len(self.names)
        self.names.append(obj.name or "")
        self.parents.append(parent)
        local = None
        for c in obj.children:
            if isinstance(c, XObject) and _is(c, "frametransformmatrix"):
                if local is None:
                    local = _matrix(c)
                else:
                    self.warn(f"frame {obj.name!r} has more than one FrameTransformMatrix; the first is used", c)
        self.locals.append(local if local is not None else np.eye(4))
        for c in obj.children:
            tgt = _target(c)
            if tgt is None:
                continue
            tn = tgt.template.name.lower()
            if isinstance(c, XReference):
                if tn == "mesh":
                    self.meshes.append(self.mesh(tgt, idx))
                continue  # frame references inside frames are not re-instanced (D3DX)
            if tn == "frame":
                self.frame(c, idx)
            elif tn == "mesh":
                self.meshes.append(self.mesh(c, idx))
            elif tn not in _STANDARD:
                self.extras.setdefault(c.template.name, []).append(c)
                self.nested_extras(c)

    # ----- meshes ------------------------------------------------------------------------------
    def mesh(self, obj: XObject, frame: int | None) -> Mesh:
        cached = self.mesh_cache.get(id(obj))
        if cached is not None:
            m = copy.copy(cached)
            m.frame = frame
            return m
        m = self.convert_mesh(obj, frame)
        self.mesh_cache[id(obj)] = m
        return m

    def convert_mesh(self, obj: XObject, frame: int | None) -> Mesh:
        xf = self.xf
        label = f"Mesh {obj.name!r}" if obj.name else "Mesh"
        verts = obj.values.get("vertices")
        positions = _numeric(verts, 3)
        nv = len(positions)
        faces = obj.values.get("faces")
        sizes, flat = _faces(faces)
        if len(flat) and int(flat.max()) >= nv:
            bad = int(np.argmax(flat >= nv))
            raise xf.error(f"{label}: face vertex index {int(flat[bad])} out of range", obj, expected=f"indices below {nv} (the vertex count)")
        nf = len(sizes)
        normals = normal_idx = uvs = colors = None
        face_materials = None
        materials: list[Material] = []
        skin_names: list[str] = []
        skin_offsets: list[np.ndarray] = []
        sv: list[np.ndarray] = []
        sb: list[np.ndarray] = []
        sw: list[np.ndarray] = []
        header = None
        dup = None
        n_orig = None
        decl_normals = decl_uvs = decl_colors = None
        decl_extra: dict = {}  # issue #10: tangents, binormals, uv sets 1.. of DeclData/FVFData
        more_uvs: list[np.ndarray] = []
        for c in obj.children:
            tgt = _target(c)
            if tgt is None:
                continue
            tn = tgt.template.name.lower()
            if tn == "meshnormals":
                nrm = _numeric(tgt.values.get("normals"), 3)
                nsizes, nflat = _faces(tgt.values.get("faceNormals"))
                if len(nsizes) != nf or not np.array_equal(nsizes, sizes):
                    if len(nsizes) == 0 and len(nrm) == nv:
                        nflat = flat.copy()
                    else:
                        self.warn(f"{label}: MeshNormals faces do not match the mesh's faces ({len(nsizes)} vs {nf}); normals ignored", tgt)
                        continue
                if len(nflat) and int(nflat.max()) >= len(nrm):
                    raise xf.error(f"{label}: normal index out of range", tgt, expected=f"indices below {len(nrm)}")
                normals, normal_idx = nrm, nflat.astype(np.int32)
            elif tn == "meshtexturecoords":
                uv = _numeric(tgt.values.get("textureCoords"), 2)
                if len(uv) != nv:
                    raise xf.error(f"{label}: {len(uv)} texture coordinates for {nv} vertices", tgt, expected=f"{nv}")
                if uvs is None:
                    uvs = uv
                else:  # a second (third...) MeshTextureCoords: the next texture coordinate set
                    more_uvs.append(uv)
            elif tn == "meshvertexcolors":
                vc = tgt.values.get("vertexColors")
                col = np.ones((nv, 4))
                if vc is not None and len(vc):
                    idx = np.asarray(vc["index"] if isinstance(vc, StructArray) else [d["index"] for d in vc], dtype=np.int64)
                    rgba = vc["indexColor"].numeric(np.float64) if isinstance(vc, StructArray) else np.array([[d["indexColor"][k] for k in ("red", "green", "blue", "alpha")] for d in vc])
                    if len(idx) and (idx.min() < 0 or idx.max() >= nv):
                        raise xf.error(f"{label}: vertex colour index out of range", tgt, expected=f"indices below {nv}")
                    col[idx] = rgba
                colors = col
            elif tn == "meshmateriallist":
                face_materials, materials = self.material_list(tgt, nf, label)
            elif tn == "xskinmeshheader":
                header = tgt
            elif tn == "skinweights":
                v = np.asarray(tgt.values.get("vertexIndices", np.zeros(0)), dtype=np.int64)
                w = np.asarray(tgt.values.get("weights", np.zeros(0)), dtype=np.float64)
                if len(v) and int(v.max()) >= nv:
                    raise xf.error(
                        f"{label}: SkinWeights {tgt.values.get('transformNodeName')!r} vertex index {int(v.max())} out of range", tgt,
                        expected=f"indices below {nv}",
                    )
                b = len(skin_names)
                skin_names.append(str(tgt.values.get("transformNodeName", "")))
                skin_offsets.append(_matrix_member(tgt.values.get("matrixOffset")))
                sv.append(v)
                sw.append(w)
                sb.append(np.full(len(v), b, np.int64))
            elif tn == "vertexduplicationindices":
                d = np.asarray(tgt.values.get("indices", np.zeros(0)), dtype=np.int64)
                n_orig = int(tgt.values.get("nOriginalVertices", 0))
                if len(d) == nv and (len(d) == 0 or int(d.max()) < nv):
                    dup = d.astype(np.int32)
                else:
                    self.warn(f"{label}: VertexDuplicationIndices do not match the vertices; ignored", tgt)
            elif tn == "decldata":
                decl_normals, decl_uvs, decl_colors = self.decl_data(tgt, nv, label, decl_extra)
            elif tn == "fvfdata":
                decl_normals, decl_uvs, decl_colors = self.fvf_data(tgt, nv, label, decl_extra)
        if normals is None and decl_normals is not None:
            normals, normal_idx = decl_normals, flat.astype(np.int32)
        if uvs is None and decl_uvs is not None:
            uvs = decl_uvs
        if colors is None and decl_colors is not None:
            colors = decl_colors
        skin = None
        if skin_names:
            skin = Skin(
                skin_names, np.stack(skin_offsets), np.concatenate(sv), np.concatenate(sb), np.concatenate(sw),
                max_weights_per_vertex=int(header.values.get("nMaxSkinWeightsPerVertex", 0)) if header is not None else None,
                max_weights_per_face=int(header.values.get("nMaxSkinWeightsPerFace", 0)) if header is not None else None,
            )
            if header is not None and int(header.values.get("nBones", len(skin_names))) != len(skin_names):
                self.warn(f"{label}: XSkinMeshHeader says {header.values.get('nBones')} bones, {len(skin_names)} SkinWeights found", header)
        extra_sets = decl_extra.get("uv_sets", {})
        uv_sets = more_uvs or [extra_sets[k] for k in sorted(extra_sets)]
        try:
            return Mesh(
                obj.name or "", positions, sizes, flat, face_materials, materials, frame, normals, normal_idx,
                uvs, colors, skin, dup, n_orig,
                tangents=decl_extra.get("tangents"), binormals=decl_extra.get("binormals"), uv_sets=uv_sets,
            )
        except XFileError:
            raise
        except Exception as e:  # InputError from the data model: locate it in the file
            raise xf.error(f"{label}: {getattr(e, 'message', e)}", obj) from None

    def material_list(self, obj: XObject, nf: int, label: str) -> tuple[np.ndarray, list[Material]]:
        nmat = int(obj.values.get("nMaterials", 0))
        idx = np.asarray(obj.values.get("faceIndexes", np.zeros(0)), dtype=np.int64)
        if len(idx) != nf:
            if len(idx) == 1 or (len(idx) == 0 and nmat <= 1):
                idx = np.full(nf, idx[0] if len(idx) else 0, dtype=np.int64)
            elif 0 < len(idx) < nf:
                self.warn(f"{label}: MeshMaterialList has {len(idx)} face indexes for {nf} faces; the last is repeated", obj)
                idx = np.concatenate([idx, np.full(nf - len(idx), idx[-1])])
            else:
                raise self.xf.error(f"{label}: MeshMaterialList has {len(idx)} face indexes for {nf} faces", obj, expected=f"{nf} (or 1)")
        mats = [self.material(_target(c), label) for c in obj.children if _is(_target(c), "material")]
        if len(mats) < nmat:
            needed = int(idx.max()) + 1 if len(idx) else 0
            pad = min(nmat, max(needed, len(mats))) - len(mats)
            self.warn(f"{label}: MeshMaterialList declares {nmat} materials but holds {len(mats)}" + (f"; {pad} white ones added" if pad > 0 else ""), obj)
            mats += [Material(name=f"missing{i}") for i in range(max(pad, 0))]
        nmats = max(len(mats), 1)
        if len(idx) and (idx.min() < 0 or idx.max() >= nmats):
            raise self.xf.error(f"{label}: face material index {int(idx.max())} out of range", obj, expected=f"indices below {nmats}")
        return idx.astype(np.int32), mats

    def material(self, obj: XObject, label: str) -> Material:
        v = obj.values
        fc = v.get("faceColor", {})
        sc = v.get("specularColor", {})
        ec = v.get("emissiveColor", {})
        texture = None
        path = None
        for c in obj.children:
            t = _target(c)
            if t is not None and t.template.name.lower() == "texturefilename":
                texture = str(t.values.get("filename", ""))
                if texture:
                    path = self.find_texture(texture)
                    if path is None:
                        self.warn(f"{label}: texture {texture!r} not found next to the file", t)
                break
        return Material(
            name=obj.name or "",
            diffuse=[fc.get(k, 1.0) for k in ("red", "green", "blue", "alpha")],
            power=float(v.get("power", 0.0)),
            specular=[sc.get(k, 0.0) for k in ("red", "green", "blue")],
            emissive=[ec.get(k, 0.0) for k in ("red", "green", "blue")],
            texture=texture or None,
            texture_path=path,
        )

    def find_texture(self, name: str) -> Path | None:
        """Resolve a texture name relative to the .X file (exact, then case-insensitive, then by base name)."""
        if name not in self._texture_cache:  # meshes of one file share their few textures
            self._texture_cache[name] = self._find_texture(name)
        return self._texture_cache[name]

    def _find_texture(self, name: str) -> Path | None:
        norm = name.replace("\\\\", "\\").replace("\\", "/")
        rel = Path(norm)
        candidates = [rel] if not rel.is_absolute() and not (len(norm) > 1 and norm[1] == ":") else []
        candidates.append(Path(rel.name))
        for cand in candidates:
            p = self.base / cand
            if _is_file(p):
                return p
            found = self._nocase(cand)
            if found is not None:
                return found
        return None

    def _nocase(self, rel: Path) -> Path | None:
        cur = self.base
        for part in rel.parts:
            if part in ("", "."):
                continue
            if part == "..":
                cur = cur.parent
                continue
            listing = self._dir_cache.get(cur)
            if listing is None:
                try:
                    listing = {e.lower(): e for e in os.listdir(cur)}
                except OSError:
                    return None
                self._dir_cache[cur] = listing
            real = listing.get(part.lower())
            if real is None:
                return None
            cur = cur / real
        return cur if _is_file(cur) else None

    def decl_data(self, obj: XObject, nv: int, label: str, extra: dict | None = None) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """Normals, uv set 0 and colours of a DeclData; ``extra`` receives ``tangents``,
        ``binormals`` and ``uv_sets`` ``{usage index: (V, 2)}`` for the sets after 0."""
        extra = {} if extra is None else extra
        elems = obj.values.get("Elements")
        data = np.asarray(obj.values.get("data", np.zeros(0)), dtype=np.uint32)
        if elems is None or nv == 0:
            return None, None, None
        rows = list(elems)
        sizes = {0: 4, 1: 8, 2: 12, 3: 16, 4: 4, 5: 4, 6: 4, 7: 8, 8: 4, 9: 4, 10: 8, 11: 4, 12: 8, 13: 4, 14: 4, 15: 4, 16: 8}
        offs = []
        stride = 0
        for r in rows:
            size = sizes.get(int(r["Type"]))
            if size is None:
                self.warn(f"{label}: DeclData element type {r['Type']} unknown; DeclData ignored", obj)
                return None, None, None
            offs.append(stride)
            stride += size
        if stride == 0 or len(data) * 4 != stride * nv:
            self.warn(f"{label}: DeclData holds {len(data) * 4} bytes, expected {stride} x {nv} vertices; ignored", obj)
            return None, None, None
        raw = data.view(np.uint8).reshape(nv, stride)
        normals = uvs = colors = None
        for r, off in zip(rows, offs):
            typ, usage, ui = int(r["Type"]), int(r["Usage"]), int(r["UsageIndex"])
            if usage == 3 and typ == 2 and normals is None:  # NORMAL, FLOAT3
                normals = raw[:, off : off + 12].copy().view("<f4").astype(np.float64)
            elif usage == 5 and typ == 1 and ui == 0 and uvs is None:  # TEXCOORD0, FLOAT2
                uvs = raw[:, off : off + 8].copy().view("<f4").astype(np.float64)
            elif usage == 10 and typ == 4 and ui == 0 and colors is None:  # COLOR0, D3DCOLOR (BGRA bytes)
                b = raw[:, off : off + 4].astype(np.float64) / 255.0
                colors = b[:, [2, 1, 0, 3]]
            elif usage == 5 and typ == 1 and ui > 0:  # TEXCOORDn, FLOAT2 (issue #10)
                extra.setdefault("uv_sets", {}).setdefault(ui, raw[:, off : off + 8].copy().view("<f4").astype(np.float64))
            elif usage in (6, 7) and typ == 2 and ui == 0:  # TANGENT, BINORMAL: FLOAT3 (issue #10)
                extra.setdefault("tangents" if usage == 6 else "binormals", raw[:, off : off + 12].copy().view("<f4").astype(np.float64))
        return normals, uvs, colors

    def fvf_data(self, obj: XObject, nv: int, label: str, extra: dict | None = None) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """Normals, texture set 0 and the diffuse colour of an FVFData; ``extra["uv_sets"]``
        receives the two-component texture sets after the first."""
        extra = {} if extra is None else extra
        fvf = int(obj.values.get("dwFVF", 0))
        data = np.asarray(obj.values.get("data", np.zeros(0)), dtype=np.uint32)
        if nv == 0:
            return None, None, None
        layout: list[tuple[str, int]] = []
        if fvf & 0x010:
            layout.append(("normal", 3))
        if fvf & 0x020:
            layout.append(("psize", 1))
        if fvf & 0x040:
            layout.append(("diffuse", 1))
        if fvf & 0x080:
            layout.append(("specular", 1))
        ntex = (fvf >> 8) & 0xF
        for i in range(ntex):
            code = (fvf >> (16 + 2 * i)) & 3
            layout.append((f"tex{i}", {0: 2, 1: 3, 2: 4, 3: 1}[code]))
        stride = sum(n for _, n in layout)
        if stride == 0 or len(data) != stride * nv:
            self.warn(f"{label}: FVFData holds {len(data)} DWORDs, expected {stride} x {nv}; ignored", obj)
            return None, None, None
        rows = data.reshape(nv, stride)
        normals = uvs = colors = None
        off = 0
        for what, n in layout:
            block = rows[:, off : off + n]
            if what == "normal":
                normals = block.copy().view("<f4").astype(np.float64)
            elif what == "tex0" and n == 2:
                uvs = block.copy().view("<f4").astype(np.float64)
            elif what.startswith("tex") and n == 2:  # texture sets 1.. (issue #10)
                extra.setdefault("uv_sets", {})[int(what[3:])] = block.copy().view("<f4").astype(np.float64)
            elif what == "diffuse":
                b = block.copy().view(np.uint8).reshape(nv, 4).astype(np.float64) / 255.0
                colors = b[:, [2, 1, 0, 3]]
            off += n
        return normals, uvs, colors

    # ----- animation -------------------------------------------------------------------------------
    def animation_set(self, obj: XObject) -> AnimationSet:
        anims = []
        for c in obj.children:
            tgt = _target(c)
            if _is(tgt, "animation"):
                anims.append(self.animation(tgt))
        return AnimationSet(obj.name, anims, None)

    def animation(self, obj: XObject) -> Animation:
        target: str | None = None
        tracks: dict[str, KeyTrack] = {}
        open_closed = position_quality = None
        for c in obj.children:
            if isinstance(c, XReference):
                if c.target is not None and _is(c.target, "frame"):
                    target = c.target.name
                elif target is None:
                    target = c.name
                continue
            tn = c.template.name.lower()
            if tn == "animationkey":
                kind, track = self.key(c)
                if kind in tracks:
                    self.warn(f"Animation {obj.name or ''!r}: a second {kind} AnimationKey replaces the first (book behaviour)", c)
                tracks[kind] = track
            elif tn == "animationoptions":
                open_closed = int(c.values.get("openclosed", 0))
                position_quality = int(c.values.get("positionquality", 0))
            elif tn == "frame" and target is None:
                target = c.name
        return Animation(target, name=obj.name, open_closed=open_closed, position_quality=position_quality, **tracks)

    def key(self, obj: XObject) -> tuple[str, KeyTrack]:
        key_type = int(obj.values.get("keyType", -1))
        if key_type not in KEY_TYPES:
            raise self.xf.error(f"AnimationKey: unknown key type {key_type}", obj, expected="0 (rotation), 1 (scale), 2 (position), 3 or 4 (matrix)")
        kind, width = KEY_TYPES[key_type]
        keys = obj.values.get("keys")
        n = len(keys) if keys is not None else 0
        if n == 0:
            return kind, KeyTrack(np.zeros(0), np.zeros((0, 4, 4)) if kind == "matrix" else np.zeros((0, width)))
        if isinstance(keys, StructArray):
            times = np.asarray(keys["time"], dtype=np.float64)
            vals = keys["tfkeys"]["values"]
            assert isinstance(vals, Ragged)
            offs = vals.offsets
            if int(offs[-1]) != n * width or (n > 1 and (offs[1:] - offs[:-1] != width).any()):
                counts = vals.counts
                bad = int(np.argmax(counts != width))
                raise self.xf.error(
                    f"AnimationKey (type {key_type}, {kind}): key {bad} has {int(counts[bad])} values", obj,
                    expected=f"{width} values per {kind} key",
                )
            values = np.asarray(vals.flat, dtype=np.float64).reshape(n, width)
        else:
            times = np.array([k["time"] for k in keys], dtype=np.float64)
            rows = [np.asarray(k["tfkeys"]["values"], dtype=np.float64) for k in keys]
            if any(len(r) != width for r in rows):
                raise self.xf.error(f"AnimationKey (type {key_type}): wrong value count", obj, expected=f"{width} values per key")
            values = np.stack(rows)
        if kind == "rotation":
            values = quat.from_x_rotation_key(values, self.rotation_keys)
        elif kind == "matrix":
            values = values.reshape(n, 4, 4)
        return kind, KeyTrack(times, values)

    def check_targets(self, frames: FrameHierarchy) -> None:
        for s in self.sets:
            for a in s.animations:
                if a.target is None:
                    self.warnings.append(f"animation set {s.name!r}: an Animation{' ' + repr(a.name) if a.name else ''} names no frame; it animates nothing")
                elif frames.find(a.target) is None:
                    self.warnings.append(f"animation set {s.name!r}: no frame {a.target!r} for its Animation; it animates nothing")


def _is_file(p: Path) -> bool:
    try:
        return p.is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte ...
        return False


def _numeric(v: Any, width: int) -> np.ndarray:
    if v is None:
        return np.zeros((0, width))
    if isinstance(v, StructArray):
        return v.numeric(np.float64).reshape(-1, width)
    if isinstance(v, list):
        if not v:
            return np.zeros((0, width))
        return np.array([[x for x in _flatten_dict(d)] for d in v], dtype=np.float64).reshape(-1, width)
    return np.asarray(v, dtype=np.float64).reshape(-1, width)


def _flatten_dict(d: Any) -> list[float]:
    if isinstance(d, dict):
        out: list[float] = []
        for x in d.values():
            out += _flatten_dict(x)
        return out
    if isinstance(d, np.ndarray):
        return d.reshape(-1).tolist()
    return [d]


def _faces(v: Any) -> tuple[np.ndarray, np.ndarray]:
    if v is None or len(v) == 0:
        return np.zeros(0, np.int32), np.zeros(0, np.int64)
    if isinstance(v, StructArray):
        col = v["faceVertexIndices"]
        if isinstance(col, Ragged):  # the reader's uint32 indices as they are (Mesh makes them int32 once)
            return col.counts.astype(np.int32), col.flat if col.flat.dtype.kind in "ui" else np.asarray(col.flat, dtype=np.int64)
    rows = [np.asarray(d["faceVertexIndices"], dtype=np.int64).reshape(-1) for d in v]
    return np.array([len(r) for r in rows], np.int32), (np.concatenate(rows) if rows else np.zeros(0, np.int64))


def _matrix_member(v: Any) -> np.ndarray:
    if isinstance(v, dict) and "matrix" in v:
        return np.asarray(v["matrix"], dtype=np.float64).reshape(4, 4)
    return np.eye(4)


#: templates the builder reads members of; a file may redefine them only compatibly
_CONSUMED = {
    n.lower()
    for n in (
        "Frame FrameTransformMatrix Matrix4x4 Mesh Vector MeshFace MeshNormals MeshTextureCoords Coords2d MeshVertexColors "
        "IndexedColor ColorRGBA ColorRGB MeshMaterialList Material TextureFilename XSkinMeshHeader SkinWeights "
        "VertexDuplicationIndices DeclData VertexElement FVFData AnimationSet Animation AnimationKey TimedFloatKeys "
        "FloatKeys AnimationOptions AnimTicksPerSecond"
    ).split()
}


def _check_templates(xf: XFile) -> None:
    """A file may redefine standard templates (the book's Header does), but not the layout of one the builder reads."""
    from ..io.x.templates import PRIMITIVES, TYPE_ALIASES, TemplateRegistry as _TR

    std = _TR.standard()
    for name in xf.templates.names():
        if name.lower() not in _CONSUMED:
            continue
        mine, ref = xf.templates.exact(name), std.by_name_nocase(name)
        if mine is None or ref is None or mine is ref:
            continue

        def cat(m: Any) -> Any:
            # Wine's d3dxof accepts `indexColor` for IndexedColor (issue #10): the same layout.
            return PRIMITIVES[m.type][1] if m.primitive else TYPE_ALIASES.get(m.type, m.type).lower()

        same = len(mine.members) == len(ref.members) and all(
            a.name == b.name and a.dims == b.dims and cat(a) == cat(b) for a, b in zip(mine.members, ref.members)
        )
        if not same:
            raise xf.error(
                f"the file redefines the standard template {name} with different members",
                expected="; ".join(m.declaration() for m in ref.members) or "no members",
                found="; ".join(m.declaration() for m in mine.members) or "no members",
            )


def scene_from_xfile(xf: XFile, *, rotation_keys: str = "conjugate", ticks_per_second: float | None = None) -> Scene:
    """The scene an already parsed :class:`XFile` describes (see the module docstring)."""
    from ..errors import InputError

    _check_templates(xf)
    try:
        return _Builder(xf, rotation_keys, ticks_per_second).build()
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as e:  # data of an unexpected shape
        raise xf.error(f"cannot build a scene from this file ({type(e).__name__}: {e})") from e
