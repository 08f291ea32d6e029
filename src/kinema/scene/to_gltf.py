"""Write a :class:`~kinema.scene.Scene` as glTF 2.0 (``.glb`` or ``.gltf`` + ``.bin`` + images).

What goes where (``docs/gltf.md`` has the full table and every validator message):

* **Frames → nodes**, in the scene's depth-first order, one node per frame (names made unique:
  glTF tools look joints up by node, kinema by name). A single identity root ``"root"`` is added
  only when a skin's joints would otherwise lie under different roots (glTF requires one).
* **Meshes → meshes**, one primitive per material subset, all primitives of a mesh sharing one
  set of vertex attributes (D3DX-style split vertices, :meth:`Mesh.render_arrays`): ``POSITION``,
  ``NORMAL``, ``TEXCOORD_0``, ``COLOR_0``, ``JOINTS_n``/``WEIGHTS_n`` and morph targets.
  A static mesh sits on its frame's node (further meshes of that frame on child nodes); a
  skinned mesh on a root node of its own (glTF, like D3DX, ignores a skinned mesh's node).
* **Materials**: D3D diffuse/specular/power/emissive → PBR metallic-roughness, see
  :func:`pbr_material`. Textures are embedded (``.glb``) or written beside the ``.gltf`` as
  ``<output stem>_<n>.png|jpg``; BMP, DDS, TGA (anything but PNG/JPEG) are converted to PNG.
  Only files inside the *texture roots* are read (:mod:`kinema.io.resources`).
* **Skins**: joints = the bones' frames (first frame of that name, as D3DX), inverse bind matrices
  = the offset matrices, weights summed per joint, normalised, 4 per ``JOINTS_n`` set. Vertices no
  bone weights follow the mesh's frame (kinema's rule) through an extra joint on that frame with
  an identity inverse bind matrix; bones with no frame get a static joint under the root.
* **Animations**: one per animation set; every animated node gets all three channels (a .X track
  *replaces* the frame's matrix, so a missing channel is the identity, written as one key);
  matrix keys are decomposed into scale/rotation/translation (a shearing key cannot be: it is
  written as its nearest S·R·T with a warning). Times are ticks / ticks-per-second. Morph sets
  (:class:`~kinema.scene.morph.MorphAnimationSet`: .X MorphAnimationSets, MD2 frame runs) become
  animations of one ``weights`` channel, one-hot at each key; free weight tracks
  (:class:`~kinema.scene.animation.MorphWeights`) become ``weights`` channels of their set.
* Coordinates: the one left-handed row-vector → right-handed map of :mod:`kinema.conventions`.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
import pygltflib
from numpy.typing import NDArray

from .. import conventions as cv
from ..errors import InputError
from ..io.dds import decode_uncompressed
from ..io.gltf import BufferBuilder
from ..io.resources import find_texture
from ..math import mat4
from ..outputs import atomic_output, check_writable
from ..timing import DEFAULT_TICKS_PER_SECOND
from .animation import Animation, MorphWeights
from .mesh import Material, Mesh, vertex_normals
from .morph import MorphAnimationSet
from .scene import Scene

__all__ = ["GltfDocument", "scene_to_gltf", "save_gltf", "pbr_material", "output_files"]

F32 = np.float32


@dataclass
class GltfDocument:
    """A built glTF: the pygltflib document, its binary buffer, the images written beside a
    ``.gltf`` (name, bytes), the warnings, and the node index of every scene frame."""

    gltf: pygltflib.GLTF2
    blob: bytes
    images: list[tuple[str, bytes]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    frame_nodes: list[int] = field(default_factory=list)
    node_names: list[str] = field(default_factory=list)
    #: frames whose matrix sheared: their node holds the nearest S·R·T (descendants stay exact)
    sheared: list[int] = field(default_factory=list)
    #: scene mesh index → the node holding it (meshes without triangles are absent)
    mesh_nodes: dict[int, int] = field(default_factory=dict)


def pbr_material(mat: Material) -> dict:
    """D3DMATERIAL9 → glTF metallic-roughness (fields of :class:`pygltflib.Material`).

    * ``baseColorFactor`` = diffuse RGBA (clamped to [0, 1]); the texture, when there is one,
      multiplies it (D3D's default ``MODULATE`` stage does the same);
    * ``metallicFactor`` = 0: D3D's fixed-function model is a dielectric with a coloured
      highlight; metals need the specular colour to tint reflections, which PBR expresses only
      through metalness and the base colour, so no guess is made;
    * ``roughnessFactor`` = ``(2 / (power + 2)) ** 0.25`` -- the Blinn-Phong exponent ↔ GGX
      ``α = √(2 / (n + 2))`` correspondence (Walter et al. 2007) with glTF's ``roughness = √α``;
      1 when the specular colour is black or the power 0 (no highlight);
    * ``emissiveFactor`` = emissive RGB (clamped); ``alphaMode`` ``BLEND`` when diffuse alpha < 1
      (the book draws such subsets blended), else ``OPAQUE``; single-sided (D3D culls back faces);
    * the specular colour, when there is a highlight, as ``KHR_materials_specular``'s
      ``specularColorFactor`` (clamped; an optional extension: viewers without it ignore it).
    """
    spec = float(np.max(mat.specular)) if len(mat.specular) else 0.0
    power = max(float(mat.power), 0.0)
    rough = 1.0 if spec <= 0.0 or power <= 0.0 else float((2.0 / (power + 2.0)) ** 0.25)
    diffuse = np.clip(np.nan_to_num(mat.diffuse, nan=1.0), 0.0, 1.0)
    return {
        "name": mat.name or None,
        "baseColorFactor": [float(x) for x in diffuse],
        "metallicFactor": 0.0,
        "roughnessFactor": rough,
        "emissiveFactor": [float(x) for x in np.clip(np.nan_to_num(mat.emissive), 0.0, 1.0)],
        "alphaMode": "BLEND" if diffuse[3] < 1.0 else "OPAQUE",
        "specularColor": None if rough >= 1.0 else [float(x) for x in np.clip(np.nan_to_num(mat.specular), 0.0, 1.0)],
    }


def _unique_names(names: list[str], fallback: str) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for i, n in enumerate(names):
        base = n or f"{fallback}{i}"
        name = base
        while name in seen:
            seen[base] += 1
            name = f"{base}.{seen[base]}"
        seen[name] = 0
        out.append(name)
    return out


def _finite(a: NDArray, what: str, warnings: list[str], fill: float = 0.0) -> NDArray:
    bad = ~np.isfinite(a)
    if np.any(bad):
        warnings.append(f"{what}: {int(bad.any(axis=-1).sum()) if a.ndim > 1 else int(bad.sum())} non-finite values written as {fill:g}")
        a = np.where(bad, fill, a)
    return a


def _compose_many(s: NDArray, q: NDArray, t: NDArray) -> NDArray:
    """``mat4.compose`` for ``(K, ·)`` arrays of scales, quaternions and translations."""
    return mat4.scaling(s) @ mat4.rotation_quaternion(q) @ mat4.translation(t)


def _encode_texture(path: Path) -> tuple[bytes, str]:
    """The file's bytes when it is a PNG or JPEG, else a PNG encoding of it (Pillow)."""
    from PIL import Image

    data = path.read_bytes()
    fast = decode_uncompressed(data)
    if fast is not None:
        return _encode_array(fast), "image/png"
    with Image.open(io.BytesIO(data)) as im:
        if im.format in ("PNG", "JPEG"):
            return data, "image/png" if im.format == "PNG" else "image/jpeg"
        im.load()
        if im.mode not in ("RGB", "RGBA", "L", "LA"):
            im = im.convert("RGBA" if "A" in im.getbands() or im.mode == "P" else "RGB")
        buf = io.BytesIO()
        im.save(buf, format="PNG")
        return buf.getvalue(), "image/png"


def _encode_array(image: NDArray[np.uint8]) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG")
    return buf.getvalue()


class _Builder:
    def __init__(self, scene: Scene, *, texture_roots: list[Path] | None, embed: bool, stem: str) -> None:
        self.scene = scene
        self.g = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="kinema"))
        self.buf = BufferBuilder(self.g)
        self.roots = texture_roots
        self.embed = embed
        self.stem = stem
        self.warnings: list[str] = []
        self.side_images: list[tuple[str, bytes]] = []
        self._image_of: dict[object, int | None] = {}
        self.mesh_node: dict[int, int] = {}
        self.root_node: int | None = None
        self.sheared: list[int] = []
        self.skinned_roots: list[int] = []
        self._changed = False
        self.extra_parent: dict[int, int] = {}  # parent of each node added beyond the frames

    # -- nodes ---------------------------------------------------------------------------------
    def nodes(self) -> None:
        fr = self.scene.frames
        self.names = _unique_names(list(fr.names), "frame")
        self.residual: list[NDArray | None] = [None] * len(fr)
        # every frame's S·R·T at once (a frame whose matrix a shearing parent changes is redone alone)
        self._trs = self._decompose_keys(np.asarray(fr.local, dtype=np.float64), "frames", warn=False) if len(fr) else None
        for i in range(len(fr)):
            node = pygltflib.Node(name=self.names[i])
            m = np.asarray(fr.local[i], dtype=np.float64)
            p = int(fr.parents[i])
            label = f"frame {self.names[i]!r}"
            if p >= 0 and self.residual[p] is not None:
                if self._animated(i):
                    self.warnings.append(f"{label}: animated under a shearing frame; its world matrix misses the parent's shear")
                else:
                    m = m @ self.residual[p]
                    self._changed = True
            n = self._set_transform(node, m, label, animated=self._animated(i), index=i)
            self._changed = False
            if n is not None and not self._animated(i):
                # glTF nodes hold only S·R·T: M = R · N, and the residual R moves into the
                # frame's children and static meshes, so everything below keeps its world place
                self.residual[i] = m @ np.linalg.inv(n)
            self.g.nodes.append(node)
        for i, p in enumerate(fr.parents):
            if p >= 0:
                self.g.nodes[p].children.append(i)
        self.top = [int(i) for i in fr.roots()]

    def _animated(self, frame: int) -> bool:
        return frame in self.animated_frames

    def _set_transform(self, node: pygltflib.Node, m: NDArray, label: str, animated: bool, index: int | None = None) -> NDArray | None:
        """Write ``m`` as the node's S·R·T; returns that S·R·T when it differs from ``m`` (shear).
        ``index``: the frame whose batched decomposition (``self._trs``) ``m`` is, unless changed."""
        m = np.asarray(m, dtype=np.float64)
        if not np.all(np.isfinite(m)):
            self.warnings.append(f"{label}: non-finite matrix written as the identity")
            return None
        if np.array_equal(m, np.eye(4)):
            return None
        if index is not None and not self._changed and self._trs is not None and np.all(np.linalg.norm(m[:3, :3], axis=1) > 0):
            trs = (self._trs[0][index], self._trs[1][index], self._trs[2][index])
        else:
            trs = self._decompose(m, label)
        if trs is None:
            self.warnings.append(f"{label}: matrix cannot be split into scale/rotation/translation; written as the identity")
            return None
        n = mat4.compose(*trs)
        err = float(np.abs(n - m).max())
        sheared = err > 1e-6 * max(1.0, float(np.abs(m).max()))
        if sheared:
            # a glTF node matrix must decompose too: shear cannot be kept on the node itself
            self.warnings.append(f"{label}: matrix shears or projects ({err:.3g} off a scale-rotate-translate); the node holds its nearest S·R·T"
                                 + ("" if animated else ", its children and meshes the rest"))
            self.sheared.append(int(len(self.g.nodes)))
        s, q, t = cv.trs_to_rh(*trs)
        if np.abs(s - 1.0).max() > 1e-7:
            node.scale = [float(x) for x in s]
        if np.abs(q - (0.0, 0.0, 0.0, 1.0)).max() > 1e-8:
            node.rotation = [float(x) for x in q]
        if np.any(t != 0.0):
            node.translation = [float(x) for x in t]
        return n if sheared else None

    def _decompose(self, m: NDArray, label: str) -> tuple[NDArray, NDArray, NDArray] | None:
        try:
            s, q, t = mat4.decompose(m)
        except ValueError:
            rows = np.linalg.norm(m[:3, :3], axis=1)
            fixed = m.copy()
            for k in np.flatnonzero(rows == 0.0):
                fixed[k, k] = 1e-6  # glTF rotations must be unit quaternions: a degenerate axis gets a tiny scale
            self.warnings.append(f"{label}: zero scale written as 1e-6")
            try:
                s, q, t = mat4.decompose(fixed)
            except ValueError:
                return None
        q = q / np.linalg.norm(q)
        return s, q, t

    def _decompose_keys(self, mats: NDArray, label: str, warn: bool = True) -> tuple[NDArray, NDArray, NDArray]:
        """Batched :meth:`_decompose` of ``(K, 4, 4)`` keys (non-finite keys become the identity)."""
        mats = np.where(np.all(np.isfinite(mats), axis=(1, 2))[:, None, None], mats, np.eye(4))
        rows = np.linalg.norm(mats[:, :3, :3], axis=2)
        if np.any(rows == 0.0):
            mats = mats.copy()
            k, r = np.nonzero(rows == 0.0)
            mats[k, r, r] = 1e-6
            if warn:
                self.warnings.append(f"{label}: {len(set(k.tolist()))} keys with a zero scale written with scale 1e-6")
        s, q, t = mat4.decompose(mats)
        return s, q / np.linalg.norm(q, axis=1, keepdims=True), t

    def ensure_root(self) -> int:
        """The identity root everything hangs under (added on first need)."""
        if self.root_node is None:
            self.g.nodes.append(pygltflib.Node(name=self._new_name("root"), children=list(self.top)))
            self.root_node = len(self.g.nodes) - 1
            self.top = [self.root_node]
        return self.root_node

    def _root_of(self, node: int) -> int:
        fr = self.scene.frames
        while node in self.extra_parent:
            node = self.extra_parent[node]
        while node < len(fr) and fr.parents[node] >= 0:
            node = int(fr.parents[node])
        return node

    def _new_name(self, base: str) -> str:
        return _unique_names(self.names + [n.name for n in self.g.nodes[len(self.names):]] + [base], "node")[-1]

    def _add_node(self, name: str, parent: int | None) -> int:
        self.g.nodes.append(pygltflib.Node(name=name))
        k = len(self.g.nodes) - 1
        if parent is None:
            self.top.append(k)
        else:
            self.g.nodes[parent].children.append(k)
            self.extra_parent[k] = parent
        return k

    # -- materials and textures ----------------------------------------------------------------
    def image(self, mat: Material, label: str) -> int | None:
        key: object
        path: Path | None = None
        if mat.image is not None:
            key = id(mat.image)
        elif mat.texture or mat.texture_path is not None:
            if self.roots is None:
                path = mat.texture_path
                why = None if path is not None else f"texture {mat.texture!r} not found"
            else:
                path, why = find_texture(mat.texture or str(mat.texture_path), mat.texture_path, self.roots)
            if path is None:
                self.warnings.append(f"{label}: {why}; material written without it")
                return None
            key = str(path)
        else:
            return None
        if key in self._image_of:
            return self._image_of[key]
        try:
            if mat.image is not None:
                data, mime = _encode_array(mat.image), "image/png"
            else:
                assert path is not None
                data, mime = _encode_texture(path)
        except (OSError, ValueError, SyntaxError) as e:  # Pillow's errors for unreadable images
            self.warnings.append(f"{label}: texture {mat.texture!r} could not be read ({e}); material written without it")
            self._image_of[key] = None
            return None
        n = len(self.g.images)
        if self.embed:
            self.g.images.append(pygltflib.Image(bufferView=self.buf.view(data), mimeType=mime, name=Path(mat.texture or f"image{n}").stem or None))
        else:
            fname = f"{self.stem}_{n}.{'png' if mime == 'image/png' else 'jpg'}"
            self.side_images.append((fname, data))
            self.g.images.append(pygltflib.Image(uri=fname))
        if not self.g.samplers:
            self.g.samplers.append(pygltflib.Sampler(magFilter=pygltflib.LINEAR, minFilter=pygltflib.LINEAR_MIPMAP_LINEAR,
                                                     wrapS=pygltflib.REPEAT, wrapT=pygltflib.REPEAT))
        self.g.textures.append(pygltflib.Texture(source=n, sampler=0))
        idx = len(self.g.textures) - 1
        self._image_of[key] = idx
        return idx

    def material(self, mat: Material, label: str, has_uvs: bool) -> int:
        fields = pbr_material(mat)
        tex = self.image(mat, label) if has_uvs else None
        if not has_uvs and (mat.texture or mat.image is not None):
            self.warnings.append(f"{label}: textured material on a mesh without texture coordinates; written without the texture")
        pbr = pygltflib.PbrMetallicRoughness(baseColorFactor=fields["baseColorFactor"], metallicFactor=0.0,
                                            roughnessFactor=fields["roughnessFactor"],
                                            baseColorTexture=None if tex is None else pygltflib.TextureInfo(index=tex))
        ext = {}
        if fields["specularColor"] is not None:
            ext["KHR_materials_specular"] = {"specularColorFactor": fields["specularColor"]}
            if "KHR_materials_specular" not in self.g.extensionsUsed:
                self.g.extensionsUsed.append("KHR_materials_specular")
        self.g.materials.append(pygltflib.Material(name=fields["name"], pbrMetallicRoughness=pbr, emissiveFactor=fields["emissiveFactor"],
                                                   alphaMode=fields["alphaMode"], doubleSided=False, extensions=ext))
        return len(self.g.materials) - 1

    # -- meshes --------------------------------------------------------------------------------
    def meshes(self) -> None:
        for mi, mesh in enumerate(self.scene.meshes):
            label = f"mesh {mesh.name or mi!r}"
            if mesh.n_triangles == 0:
                self.warnings.append(f"{label}: no triangles; not written")
                continue
            gm = self.mesh(mesh, mi, label)
            self.g.meshes.append(gm)
            k = len(self.g.meshes) - 1
            f = mesh.frame
            name = self._new_name(mesh.name or f"mesh{mi}")
            if mesh.is_skinned:
                # skinned meshes ignore their node's transform (glTF and D3DX alike): a root node
                # of their own keeps the validator quiet and their frame free to animate
                self.g.nodes.append(pygltflib.Node(name=name))
                node = len(self.g.nodes) - 1
                self.skinned_roots.append(node)
            elif f is not None and self.g.nodes[f].mesh is None:
                node = f
            else:
                node = self._add_node(name, f)
            self.g.nodes[node].mesh = k
            self.mesh_node[mi] = node
            if mesh.is_skinned:
                self.g.nodes[node].skin = self.skin(mesh, mi, label)
            if mesh.n_morph_targets:
                gm.weights = [0.0] * mesh.n_morph_targets

    def mesh(self, mesh: Mesh, mi: int, label: str) -> pygltflib.Mesh:
        ra = mesh.render_arrays()
        w = self.warnings
        res = self.residual[mesh.frame] if mesh.frame is not None and not mesh.is_skinned else None
        if res is not None:  # the shear its frame's node could not hold
            ra.positions = mat4.transform_points(ra.positions, res)
            ra.normals = mat4.transform_normals(ra.normals, res)
        pos = _finite(cv.points_to_rh(ra.positions), f"{label} positions", w).astype(F32)
        nrm = _finite(cv.points_to_rh(ra.normals), f"{label} normals", w)
        ln = np.linalg.norm(nrm, axis=1)
        bad = np.abs(ln - 1.0) > 1e-3
        if np.any(bad):  # glTF normals must be unit: use the smooth normal of the faces, else +Y
            smooth = cv.points_to_rh(vertex_normals(ra.positions, ra.triangles))
            nrm = np.where(bad[:, None], smooth, nrm)
            still = np.abs(np.linalg.norm(nrm, axis=1) - 1.0) > 1e-3
            nrm[still] = (0.0, 1.0, 0.0)
            w.append(f"{label}: {int(bad.sum())} zero-length normals replaced by face normals ({int(still.sum())} by +Y)")
        attrs = pygltflib.Attributes(POSITION=self.buf.accessor(pos, target=pygltflib.ARRAY_BUFFER, bounds=True),
                                     NORMAL=self.buf.accessor(nrm.astype(F32), target=pygltflib.ARRAY_BUFFER))
        if ra.uvs is not None:
            attrs.TEXCOORD_0 = self.buf.accessor(_finite(ra.uvs, f"{label} texture coordinates", w).astype(F32), target=pygltflib.ARRAY_BUFFER)
        if ra.colors is not None:
            attrs.COLOR_0 = self.buf.accessor(np.clip(_finite(ra.colors, f"{label} colours", w, 1.0), 0.0, 1.0).astype(F32), target=pygltflib.ARRAY_BUFFER)
        if mesh.is_skinned:
            joints, weights = self.influences(mesh, ra.source, mi, label)
            for s in range(joints.shape[1] // 4):
                setattr(attrs, f"JOINTS_{s}", self.buf.accessor(joints[:, 4 * s:4 * s + 4], target=pygltflib.ARRAY_BUFFER))
                setattr(attrs, f"WEIGHTS_{s}", self.buf.accessor(weights[:, 4 * s:4 * s + 4], target=pygltflib.ARRAY_BUFFER))
        targets = []
        if mesh.n_morph_targets:
            assert mesh.morph_deltas is not None
            for t in range(mesh.n_morph_targets):
                dpos = mesh.morph_deltas[t][ra.source] if res is None else mesh.morph_deltas[t][ra.source] @ res[:3, :3]
                tgt = {"POSITION": self.buf.accessor(_finite(cv.points_to_rh(dpos), f"{label} morph target {t}", w).astype(F32),
                                                     target=pygltflib.ARRAY_BUFFER, bounds=True)}
                if mesh.morph_normal_deltas is not None:
                    tgt["NORMAL"] = self.buf.accessor(_finite(cv.points_to_rh(mesh.morph_normal_deltas[t][ra.source]), f"{label} morph normals {t}", w).astype(F32),
                                                      target=pygltflib.ARRAY_BUFFER)
                targets.append(pygltflib.Attributes(**tgt))
        tris = cv.triangles_to_rh(ra.triangles)
        itype = np.uint16 if len(pos) < 65535 else np.uint32
        mats = mesh.material_list()
        prims = []
        gmat: dict[int, int] = {}
        for m in np.unique(ra.material):
            sel = tris[ra.material == m]
            if int(m) not in gmat:
                gmat[int(m)] = self.material(mats[int(m)], f"{label} material {int(m)}", ra.uvs is not None)
            prims.append(pygltflib.Primitive(attributes=attrs, indices=self.buf.accessor(sel.reshape(-1).astype(itype), target=pygltflib.ELEMENT_ARRAY_BUFFER),
                                             material=gmat[int(m)], mode=pygltflib.TRIANGLES, targets=targets or None))
        extras = {"targetNames": list(mesh.morph_names)} if mesh.morph_names else {}
        return pygltflib.Mesh(name=mesh.name or None, primitives=prims, extras=extras)

    def influences(self, mesh: Mesh, source: NDArray[np.int32], mi: int, label: str) -> tuple[NDArray, NDArray]:
        """Per render vertex ``(V, 4k)`` joint slots and weights of mesh ``mi``'s skin."""
        skin = mesh.skin
        assert skin is not None
        fr = self.scene.frames
        # joints: the bones' frames (duplicates merged), then the mesh-frame joint, then frameless bones
        joints: list[int] = []
        ibm: list[NDArray] = []
        slot_of_bone = np.zeros(skin.n_bones, np.int64)
        rest = fr.model() if len(fr) else np.zeros((0, 4, 4))
        offsets = np.array(skin.offsets, dtype=np.float64)
        missing = []
        for b, name in enumerate(skin.bone_names):
            off = offsets[b]
            j = fr.find(name)
            if not np.all(np.isfinite(off)) or np.all(off == 0.0):
                off = np.linalg.inv(rest[j]) if j is not None else np.eye(4)
            if j is None:
                missing.append(name)
                j = self._add_node(self._new_name(name or "bone"), self.ensure_root())
            if j in joints:
                k = joints.index(j)
                if not np.allclose(ibm[k], off, atol=1e-6):
                    self.warnings.append(f"{label}: bones {name!r} share a frame with different offset matrices; the first is used")
                slot_of_bone[b] = k
                continue
            slot_of_bone[b] = len(joints)
            joints.append(j)
            ibm.append(off)
        if missing:
            self.warnings.append(f"{label}: bones without a frame ({', '.join(map(repr, missing[:5]))}) get static joints")
        nv = mesh.n_vertices
        v = skin.vertex.astype(np.int64)
        jslot = slot_of_bone[skin.bone]
        wt = np.nan_to_num(skin.weight.astype(np.float64))
        neg = wt < 0
        if np.any(neg):
            self.warnings.append(f"{label}: {int(neg.sum())} negative skin weights written as 0")
            wt = np.where(neg, 0.0, wt)
        key = v * (len(joints) + 1) + jslot
        uk, inv = np.unique(key, return_inverse=True)
        wsum = np.bincount(inv, weights=wt)
        uv, uj = uk // (len(joints) + 1), uk % (len(joints) + 1)
        keep = wsum > 0
        uv, uj, wsum = uv[keep], uj[keep], wsum[keep]
        total = np.bincount(uv, weights=wsum, minlength=nv)
        unweighted = total <= 0
        if np.any(unweighted):
            if mesh.frame is not None:
                j = mesh.frame
            else:
                j = self.ensure_root()
            if j in joints:
                k = joints.index(j)
                if not np.allclose(ibm[k], np.eye(4), atol=1e-9):
                    # that frame is also a bone with its own offset: give the mesh frame a child joint
                    j = self._add_node(self._new_name(f"{mesh.name or 'mesh'}_unweighted"), j)
                    k = len(joints)
                    joints.append(j)
                    ibm.append(np.eye(4))
            else:
                k = len(joints)
                joints.append(j)
                ibm.append(np.eye(4))
            vv = np.flatnonzero(unweighted)
            uv = np.concatenate([uv, vv])
            uj = np.concatenate([uj, np.full(len(vv), k)])
            wsum = np.concatenate([wsum, np.ones(len(vv))])
            total[vv] = 1.0
        order = np.lexsort((-wsum, uv))
        uv, uj, wsum = uv[order], uj[order], wsum[order]
        counts = np.bincount(uv, minlength=nv)
        kmax = int(counts.max(initial=1))
        K = 4 * ((kmax + 3) // 4)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        slot = np.arange(len(uv)) - starts[uv]
        jt = np.zeros((nv, K), np.int64)
        wv = np.zeros((nv, K), np.float64)
        jt[uv, slot] = uj
        wv[uv, slot] = wsum
        wv /= wv.sum(axis=1, keepdims=True)
        self._skin_joints[mi] = (joints, ibm)
        jdt = np.uint8 if len(joints) <= 256 else np.uint16
        wv32 = wv.astype(F32)
        # float32 rounding must not break the sum-to-one rule: put the residue on the largest weight
        wv32[:, 0] += (1.0 - wv32.astype(np.float64).sum(axis=1)).astype(F32)
        return jt[source].astype(jdt), wv32[source]

    def skin(self, mesh: Mesh, mi: int, label: str) -> int:
        joints, ibm = self._skin_joints[mi]
        roots = {self._root_of(j) for j in joints}
        if len(roots) > 1 and self.root_node is None:
            self.ensure_root()
        mats = cv.matrix_to_rh_columns(np.array(ibm))
        if np.abs(mats[:, 3, :3]).max(initial=0.0) > 1e-6:
            self.warnings.append(f"{label}: offset matrices are not affine; their projective row is dropped")
        mats[:, 3, :] = (0.0, 0.0, 0.0, 1.0)  # glTF inverse bind matrices must be affine exactly
        acc = self.buf.accessor(mats.astype(F32))
        self.g.skins.append(pygltflib.Skin(name=mesh.name or None, joints=[int(j) for j in joints], inverseBindMatrices=acc))
        return len(self.g.skins) - 1

    # -- animations ----------------------------------------------------------------------------
    def plan_animations(self) -> None:
        self.animated_frames: set[int] = set()
        for s in self.scene.animation_sets:
            for a in s.animations:
                j = self.scene.frames.find(a.target)
                if j is not None and a.has_keys:
                    self.animated_frames.add(j)

    def _times(self, ticks: NDArray, tps: float) -> tuple[NDArray, NDArray]:
        """Seconds as float32, strictly increasing; returns (times, index of the key kept for each)."""
        sec = (np.asarray(ticks, dtype=np.float64) / tps).astype(F32)
        # of keys at one time the sampler uses the last (kinema.anim: k1 = last key with T <= t)
        keep = np.append(sec[1:] > sec[:-1], True)
        return sec[keep], np.flatnonzero(keep)

    def _sampler(self, anim: pygltflib.Animation, times: NDArray, values: NDArray) -> int:
        inp = self.buf.accessor(times.astype(F32), bounds=True)
        out = self.buf.accessor(np.asarray(values, dtype=F32))
        anim.samplers.append(pygltflib.AnimationSampler(input=inp, output=out, interpolation="LINEAR"))
        return len(anim.samplers) - 1

    def animations(self) -> None:
        default_tps = self.scene.ticks_per_second or DEFAULT_TICKS_PER_SECOND
        for si, aset in enumerate(self.scene.animation_sets):
            tps = float(aset.ticks_per_second or default_tps)
            anim = pygltflib.Animation(name=aset.name or f"set{si}")
            label = f"animation set {aset.name!r}"
            by_node: dict[int, Animation] = {}
            for a in aset.animations:
                j = self.scene.frames.find(a.target)
                if j is None:
                    self.warnings.append(f"{label}: animation of {a.target!r} has no frame of that name; not written")
                    continue
                if not a.has_keys:
                    continue
                if j in by_node:
                    self.warnings.append(f"{label}: two animations of frame {a.target!r}; the last is written (kinema plays the last)")
                by_node[j] = a
            self.buf.begin_group()
            for j, a in by_node.items():
                self.channels(anim, j, a, tps, f"{label}, frame {a.target!r}")
            for mw in aset.morph:
                self.weight_channel(anim, mw, tps, label)
            self.buf.end_group()
            if anim.channels:
                anim.extras = {"ticksPerSecond": tps}
                self.g.animations.append(anim)
            else:
                self.warnings.append(f"{label}: no animated frame; not written")
        for ms in self.scene.morph_sets:
            self.morph_set(ms)

    def morph_set(self, ms: MorphAnimationSet) -> None:
        """A key-framed morph set (key k shows target ``targets[k]``; kinema.morph lerps between
        consecutive keys) as a ``weights`` channel: one-hot weights at every key, which glTF's
        linear interpolation turns into the same lerp between the two targets."""
        label = f"morph set {ms.name!r}"
        if ms.mesh not in self.mesh_node or not ms.n_keys:
            self.warnings.append(f"{label}: {'no keys' if not ms.n_keys else 'its mesh was not written'}; not written")
            return
        n = self.scene.meshes[ms.mesh].n_morph_targets
        tps = float(ms.ticks_per_second)
        times, kept = self._times(ms.times, tps)
        w = np.zeros((len(kept), n))
        tg = ms.targets[kept]
        ok = (tg >= 0) & (tg < n)
        w[np.flatnonzero(ok), tg[ok]] = 1.0
        anim = pygltflib.Animation(name=ms.name or None, extras={"ticksPerSecond": tps, "kinemaMorphSet": True})
        k = self._sampler(anim, times, w.reshape(-1))
        anim.channels.append(pygltflib.AnimationChannel(sampler=k, target=pygltflib.AnimationChannelTarget(node=self.mesh_node[ms.mesh], path="weights")))
        self.g.animations.append(anim)

    def channels(self, anim: pygltflib.Animation, node: int, a: Animation, tps: float, label: str) -> None:
        if a.matrix is not None and len(a.matrix):
            if any(t is not None and len(t) for t in (a.scale, a.rotation, a.position)):
                self.warnings.append(f"{label}: matrix keys together with scale/rotation/position keys; only the matrix keys are written")
            times, kept = self._times(a.matrix.times, tps)
            mats = np.asarray(a.matrix.values, dtype=np.float64).reshape(-1, 4, 4)[kept]
            s, q, t = self._decompose_keys(mats, label)
            worst = float(np.abs(_compose_many(s, q, t) - mats).max(initial=0.0))
            if worst > 1e-5 * max(1.0, float(np.abs(mats).max(initial=0.0))):
                self.warnings.append(f"{label}: matrix keys shear (up to {worst:.3g} off a scale-rotate-translate); written as their nearest S·R·T")
            tracks = {"scale": (times, s), "rotation": (times, q), "translation": (times, t)}
        else:
            tracks = {}
            for src, dst, ident in (("scale", "scale", np.ones(3)), ("rotation", "rotation", np.array([0.0, 0, 0, 1])), ("position", "translation", np.zeros(3))):
                tr = getattr(a, src)
                if tr is None or not len(tr):
                    tracks[dst] = (np.zeros(1, F32), ident[None])
                    continue
                times, kept = self._times(tr.times, tps)
                vals = np.asarray(tr.values, dtype=np.float64).reshape(len(tr), -1)[kept]
                tracks[dst] = (times, vals)
        s_t, s_v = tracks["scale"]
        r_t, r_v = tracks["rotation"]
        t_t, t_v = tracks["translation"]
        n = np.linalg.norm(r_v, axis=1)
        if np.any(np.abs(n - 1.0) > 1e-4):
            self.warnings.append(f"{label}: {int((np.abs(n - 1.0) > 1e-4).sum())} rotation keys are not unit quaternions; written normalised")
        r_v = np.where((n > 0)[:, None], r_v / np.where(n > 0, n, 1.0)[:, None], np.array([0.0, 0, 0, 1]))
        for path, times, vals in (("scale", s_t, s_v), ("rotation", r_t, cv.quaternion_to_rh(r_v)), ("translation", t_t, cv.points_to_rh(t_v))):
            vals = _finite(np.asarray(vals, dtype=np.float64), f"{label} {path} keys", self.warnings)
            k = self._sampler(anim, times, vals)
            anim.channels.append(pygltflib.AnimationChannel(sampler=k, target=pygltflib.AnimationChannelTarget(node=node, path=path)))

    def weight_channel(self, anim: pygltflib.Animation, mw: MorphWeights, tps: float, label: str) -> None:
        mesh_index = next((i for i, m in enumerate(self.scene.meshes) if m.name == mw.mesh), None)
        if mesh_index is None or mesh_index not in self.mesh_node:
            self.warnings.append(f"{label}: morph weights of mesh {mw.mesh!r} (no such mesh written); not written")
            return
        mesh = self.scene.meshes[mesh_index]
        tr = mw.weights
        vals = np.asarray(tr.values, dtype=np.float64).reshape(len(tr), -1)
        if vals.shape[1] != mesh.n_morph_targets:
            self.warnings.append(f"{label}: morph weights of {mw.mesh!r} have {vals.shape[1]} values per key for {mesh.n_morph_targets} targets; not written")
            return
        times, kept = self._times(tr.times, tps)
        k = self._sampler(anim, times, vals[kept].reshape(-1))
        anim.channels.append(pygltflib.AnimationChannel(sampler=k, target=pygltflib.AnimationChannelTarget(node=self.mesh_node[mesh_index], path="weights")))

    def build(self) -> GltfDocument:
        self._skin_joints: dict[int, tuple[list[int], list[NDArray]]] = {}
        self.plan_animations()
        self.nodes()
        self.meshes()
        self.animations()
        self.g.scenes = [pygltflib.Scene(name=self.scene.name or None, nodes=list(self.top) + self.skinned_roots or None)]
        self.g.scene = 0
        if not self.buf.size and self.embed:
            # pygltflib always writes a GLB BIN chunk; an empty one is invalid, so a scene without
            # data (only templates, or nothing) gets a 4-byte view (UNUSED_OBJECT infos)
            self.buf.view(b"\0\0\0\0")
        blob = self.buf.finish() if self.buf.size else b""
        if not blob:
            self.g.buffers = []
        return GltfDocument(self.g, blob, self.side_images, self.warnings, list(range(len(self.scene.frames))), [n.name for n in self.g.nodes], self.sheared, dict(self.mesh_node))


def scene_to_gltf(scene: Scene, *, texture_roots: list[Path] | None = None, embed: bool = True, stem: str = "model") -> GltfDocument:
    """Build the glTF of ``scene`` in memory.

    ``texture_roots``: the folders texture files may be read from (``None``: wherever the scene's
    loader found them -- for trusted, in-process use). ``embed``: images in the binary buffer
    (``.glb``) or as side files named ``<stem>_<n>.png`` (``.gltf``).
    """
    return _Builder(scene, texture_roots=texture_roots, embed=embed, stem=stem).build()


def output_files(path: str | PathLike[str]) -> list[Path]:
    """The files :func:`save_gltf` writes for ``path`` before any image (``.gltf`` adds ``.bin``)."""
    p = Path(path)
    return [p] if p.suffix.lower() == ".glb" else [p, p.with_suffix(".bin")]


def save_gltf(scene: Scene, path: str | PathLike[str], *, force: bool = False, texture_roots: list[Path] | None = None) -> GltfDocument:
    """Write ``scene`` to ``path`` (``.glb``: one file; ``.gltf``: JSON + ``.bin`` + images beside it).

    Every file goes through :func:`kinema.outputs.atomic_output`; none is replaced without
    ``force`` (all names are checked before the first is written). Names of side files come from
    ``path``'s stem, never from names inside the scene.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".glb", ".gltf"):
        raise InputError("a glTF output must end in .glb or .gltf", path=path)
    doc = scene_to_gltf(scene, texture_roots=texture_roots, embed=suffix == ".glb", stem=path.stem)
    g = doc.gltf
    if suffix == ".glb":
        if doc.blob:
            g.set_binary_blob(doc.blob)
        with atomic_output(path, force=force) as tmp:
            g.save_binary(str(tmp))
        return doc
    sides = ([path.with_suffix(".bin")] if doc.blob else []) + [path.with_name(n) for n, _ in doc.images]
    for p in [path] + sides:
        check_writable(p, force=force)
    if doc.blob:
        g.buffers[0].uri = path.with_suffix(".bin").name
        with atomic_output(path.with_suffix(".bin"), force=force) as tmp:
            tmp.write_bytes(doc.blob)
    for name, data in doc.images:
        with atomic_output(path.with_name(name), force=force) as tmp:
            tmp.write_bytes(data)
    with atomic_output(path, force=force) as tmp:
        g.save_json(str(tmp))
    return doc

