"""kinema's data model: frames, meshes, materials, skins, animation sets -- NumPy arrays throughout.

Loaders (``kinema.load``, the MS3D importer, the built-in assets) fill a :class:`Scene`;
runtimes (``kinema.anim``, ``kinema.physics``) read it; the renderer draws :class:`Snapshot`s.
"""

from .animation import KEY_TYPES, Animation, AnimationSet, KeyTrack
from .frames import FrameHierarchy, depth_levels, local_to_model
from .mesh import Material, Mesh, RenderArrays, Skin, SkinReport, mesh_vertex_normals, triangulate, vertex_normals
from .morph import MorphAnimationSet, with_targets
from .scene import Scene
from .view import Camera, Drawable, ParticleBatch, Snapshot, Sprite

__all__ = [
    "Animation",
    "AnimationSet",
    "Camera",
    "Drawable",
    "FrameHierarchy",
    "KEY_TYPES",
    "KeyTrack",
    "Material",
    "Mesh",
    "MorphAnimationSet",
    "ParticleBatch",
    "RenderArrays",
    "Scene",
    "Skin",
    "SkinReport",
    "Snapshot",
    "Sprite",
    "depth_levels",
    "local_to_model",
    "mesh_vertex_normals",
    "triangulate",
    "vertex_normals",
    "with_targets",
]
