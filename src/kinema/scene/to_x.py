"""Write a :class:`~kinema.scene.Scene` as an .X file (what ``kinema convert`` does).

The scene becomes standard .X objects: nested ``Frame`` s with their ``FrameTransformMatrix``;
each ``Mesh`` inside its frame (or at the top level) with ``MeshNormals``, ``MeshTextureCoords``,
``MeshVertexColors``, ``VertexDuplicationIndices``, ``MeshMaterialList`` (``Material`` +
``TextureFilename``), ``XSkinMeshHeader`` and one ``SkinWeights`` per bone; ``AnimTicksPerSecond``;
``AnimationSet`` s of ``Animation`` s with a ``{ frame }`` reference and one ``AnimationKey`` per
track (0 rotation written back with :func:`kinema.math.quat.to_x_rotation_key`, 1 scale,
2 position, 4 matrix). Data objects kept in ``scene.extras`` (custom templates) are written too.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
import numpy as np

from ..errors import XFileError
from ..io.x import TemplateRegistry, XObject, XReference, write
from ..io.x.values import Ragged, StructArray
from ..math import quat
from .animation import Animation, AnimationSet, KeyTrack
from .mesh import Material, Mesh
from .scene import Scene

__all__ = ["save_x", "scene_to_objects"]


class _Objects:
    def __init__(self, registry: TemplateRegistry, rotation_keys: str) -> None:
        self.reg = registry
        self.rotation_keys = rotation_keys

    def obj(self, template: str, name: str | None = None, values: dict | None = None, children: list | None = None) -> XObject:
        return XObject(self.reg[template], name or None, values or {}, children or [])

    def faces(self, template: str, sizes: np.ndarray, flat: np.ndarray) -> StructArray:
        sizes = np.asarray(sizes, dtype=np.int64)
        offsets = np.zeros(len(sizes) + 1, np.int64)
        np.cumsum(sizes, out=offsets[1:])
        return StructArray(self.reg[template], {"nFaceVertexIndices": sizes, "faceVertexIndices": Ragged(offsets, np.asarray(flat, dtype=np.int64))}, len(sizes))

    def frame_matrix(self, m: np.ndarray) -> XObject:
        return self.obj("FrameTransformMatrix", values={"frameMatrix": {"matrix": np.asarray(m, dtype=np.float64).reshape(16)}})

    def material(self, mat: Material) -> XObject:
        d, s, e = mat.diffuse, mat.specular, mat.emissive
        children = []
        if mat.texture:
            children.append(self.obj("TextureFilename", values={"filename": mat.texture}))
        return self.obj(
            "Material", mat.name or None,
            {
                "faceColor": dict(zip(("red", "green", "blue", "alpha"), map(float, d))),
                "power": float(mat.power),
                "specularColor": dict(zip(("red", "green", "blue"), map(float, s))),
                "emissiveColor": dict(zip(("red", "green", "blue"), map(float, e))),
            },
            children,
        )

    def mesh(self, m: Mesh) -> XObject:
        nv, nf = m.n_vertices, m.n_faces
        children: list = []
        if m.normals is not None:
            children.append(self.obj("MeshNormals", values={
                "nNormals": len(m.normals), "normals": np.asarray(m.normals, dtype=np.float64),
                "nFaceNormals": nf, "faceNormals": self.faces("MeshFace", m.face_sizes, m.face_normal_indices),
            }))
        if m.uvs is not None:
            children.append(self.obj("MeshTextureCoords", values={"nTextureCoords": nv, "textureCoords": np.asarray(m.uvs, dtype=np.float64)}))
        if m.colors is not None:
            colors = StructArray(self.reg["IndexedColor"], {
                "index": np.arange(nv, dtype=np.int64),
                "indexColor": StructArray(self.reg["ColorRGBA"], {k: m.colors[:, i] for i, k in enumerate(("red", "green", "blue", "alpha"))}, nv),
            }, nv)
            children.append(self.obj("MeshVertexColors", values={"nVertexColors": nv, "vertexColors": colors}))
        if m.duplication_indices is not None:
            children.append(self.obj("VertexDuplicationIndices", values={
                "nIndices": len(m.duplication_indices),
                "nOriginalVertices": int(m.n_original_vertices if m.n_original_vertices is not None else nv),
                "indices": np.asarray(m.duplication_indices, dtype=np.int64),
            }))
        if m.materials:
            fm = m.face_materials if m.face_materials is not None else np.zeros(nf, np.int32)
            children.append(self.obj("MeshMaterialList", values={
                "nMaterials": len(m.materials), "nFaceIndexes": nf, "faceIndexes": np.asarray(fm, dtype=np.int64),
            }, children=[self.material(mt) for mt in m.materials]))
        if m.skin is not None and m.skin.n_bones:
            sk = m.skin
            per_vertex = np.bincount(sk.vertex, minlength=nv) if len(sk.vertex) else np.zeros(nv, np.int64)
            per_face = 0
            if nf and len(sk.vertex):
                # distinct bones touching each face
                corner_face = np.repeat(np.arange(nf), m.face_sizes)
                vb = {}
                for v, b in zip(sk.vertex.tolist(), sk.bone.tolist()):
                    vb.setdefault(v, set()).add(b)
                bones_of_face: dict[int, set] = {}
                for f, v in zip(corner_face.tolist(), m.face_indices.tolist()):
                    s = vb.get(v)
                    if s:
                        bones_of_face.setdefault(f, set()).update(s)
                per_face = max((len(s) for s in bones_of_face.values()), default=0)
            children.append(self.obj("XSkinMeshHeader", values={
                "nMaxSkinWeightsPerVertex": int(per_vertex.max(initial=0)),
                "nMaxSkinWeightsPerFace": int(per_face), "nBones": sk.n_bones,
            }))
            for b, name in enumerate(sk.bone_names):
                v, w = sk.bone_vertices(b)
                children.append(self.obj("SkinWeights", values={
                    "transformNodeName": name, "nWeights": len(v),
                    "vertexIndices": np.asarray(v, dtype=np.int64), "weights": np.asarray(w, dtype=np.float64),
                    "matrixOffset": {"matrix": sk.offsets[b].reshape(16)},
                }))
        return self.obj("Mesh", m.name or None, {
            "nVertices": nv, "vertices": np.asarray(m.positions, dtype=np.float64),
            "nFaces": nf, "faces": self.faces("MeshFace", m.face_sizes, m.face_indices),
        }, children)

    def key(self, key_type: int, track: KeyTrack) -> XObject:
        times = np.asarray(track.times, dtype=np.float64)
        if len(times) and (np.any(times < 0) or np.any(times != np.round(times))):
            raise XFileError("cannot write animation keys at fractional or negative ticks (.X key times are DWORD ticks)")
        vals = np.asarray(track.values, dtype=np.float64)
        if key_type == 0:
            vals = quat.to_x_rotation_key(vals, self.rotation_keys)
        vals = vals.reshape(len(times), -1)
        width = vals.shape[1]
        n = len(times)
        keys = StructArray(self.reg["TimedFloatKeys"], {
            "time": times.astype(np.int64),
            "tfkeys": StructArray(self.reg["FloatKeys"], {"nValues": np.full(n, width, np.int64), "values": vals}, n),
        }, n)
        return self.obj("AnimationKey", values={"keyType": key_type, "nKeys": n, "keys": keys})

    def animation(self, a: Animation) -> XObject:
        children: list = []
        if a.target:
            children.append(XReference(a.target))
        for kt, attr in ((1, "scale"), (0, "rotation"), (2, "position"), (4, "matrix")):
            tr = getattr(a, attr)
            if tr is not None and len(tr):
                children.append(self.key(kt, tr))
        if a.open_closed is not None or a.position_quality is not None:
            children.append(self.obj("AnimationOptions", values={"openclosed": int(a.open_closed or 0), "positionquality": int(a.position_quality or 0)}))
        return self.obj("Animation", a.name, {}, children)

    def animation_set(self, s: AnimationSet) -> XObject:
        return self.obj("AnimationSet", s.name, {}, [self.animation(a) for a in s.animations])


def scene_to_objects(scene: Scene, *, rotation_keys: str = "conjugate", templates: TemplateRegistry | None = None) -> list[XObject]:
    """The top-level .X objects describing ``scene``."""
    reg = templates if templates is not None else TemplateRegistry.standard()
    b = _Objects(reg, rotation_keys)
    out: list[XObject] = []
    tps = scene.ticks_per_second or next((s.ticks_per_second for s in scene.animation_sets if s.ticks_per_second), None)
    if tps:
        if float(tps) != int(tps):
            raise XFileError(f"cannot write {tps} ticks per second (AnimTicksPerSecond is a DWORD)")
        out.append(b.obj("AnimTicksPerSecond", values={"AnimTicksPerSecond": int(tps)}))
    f = scene.frames
    frame_objs: list[XObject] = []
    for i, (name, parent) in enumerate(zip(f.names, f.parents.tolist())):
        fo = b.obj("Frame", name or None, {}, [b.frame_matrix(f.local[i])])
        frame_objs.append(fo)
        if parent < 0:
            out.append(fo)
        else:
            frame_objs[parent].children.append(fo)
    # meshes after each frame's child frames would reorder; put them right after the matrix
    for m in scene.meshes:
        mo = b.mesh(m)
        if m.frame is None:
            out.append(mo)
        else:
            fo = frame_objs[m.frame]
            pos = 1 + sum(1 for c in fo.children[1:] if isinstance(c, XObject) and c.template.name == "Mesh")
            fo.children.insert(pos, mo)
    for s in scene.animation_sets:
        out.append(b.animation_set(s))
    if scene.morph_sets or any(m.n_morph_targets for m in scene.meshes):  # morph targets + MorphAnimationSets (scene/morph_x.py)
        from .morph_x import morph_objects

        target_meshes, morph_sets = morph_objects(scene, b.mesh, reg)
        out += target_meshes + morph_sets
    for key, items in scene.extras.items():
        if key == "warnings":
            continue
        for it in items:
            if isinstance(it, XObject):
                out.append(it)
    return out


def save_x(
    scene: Scene,
    path: "str | PathLike[str] | None",
    format: str = "txt",
    float_size: int = 32,
    *,
    rotation_keys: str = "conjugate",
) -> bytes | None:
    """Write ``scene`` as an .X file (``format`` txt/bin/tzip/bzip, 32/64-bit floats).

    Returns the bytes when ``path`` is ``None``. ``rotation_keys`` is the convention the
    rotation keys are written in (the inverse of the one ``load_x`` reads with).
    """
    objs = scene_to_objects(scene, rotation_keys=rotation_keys)
    reg = TemplateRegistry.standard()
    for o in objs:
        _register_templates(o, reg)
    return write(objs, None if path is None else Path(path), format=format, float_size=float_size, templates=reg)


def _register_templates(o: XObject, reg: TemplateRegistry) -> None:
    if reg.exact(o.template.name) is not o.template:
        reg.add(o.template)
    for c in o.children:
        if isinstance(c, XObject):
            _register_templates(c, reg)
