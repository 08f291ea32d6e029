"""Rigid-body physics for rag dolls (chapter 7): boxes, spheres, capsules, ball joints, contacts.

kinema keeps the book's capabilities -- rag dolls built from skinned characters, bodies falling
through spheres onto the ground -- and gets the physics right: correct inertia (the book's is 12×
too large), the correct world-inertia rotation ``R I⁻¹ Rᵀ`` (the book's is backwards), and an
XPBD solver (Müller et al. 2020) in which joints and contacts are solved together in every
substep, so limbs hold without the book's position snapping and never end up in the floor.
:mod:`kinema.physics.book` reproduces the book's solver for comparison.

>>> from kinema.physics import World, shapes
>>> w = World(dt=1/240, substeps=4)
>>> w.add_plane()                                    # the ground, y >= 0
0
>>> w.add_body(shapes.box((0.4, 0.2, 0.3)), (0, 1, 0))
0
>>> w.step(240)                                      # one second

Cloth and soft bodies (chapter 13) live beside them in :mod:`kinema.physics.cloth` (the book's
mass-spring model and an XPBD solver), :mod:`.xcloth` (the ClothMasses/ClothSprings templates)
and :mod:`.cloth_scene` (cloth from .X meshes, capes pinned to bones, bone capsules)::

    from kinema.physics import Cloth
    c = Cloth.grid(20, 20, (1.0, 1.0), plane="xy")   # hanging in the xy plane, edge + cross springs
    c.set_mass(0, 0.0); c.set_mass(20, 0.0)           # pin two corners
    c.colliders.add_sphere((0.5, -0.8, 0.1), 0.3)
    c.step(60)                                        # one second at 1/60 s, 8 substeps
"""

from . import shapes
from .bodies import Bodies
from .cloth import Cloth, ClothConfig, SoftBody
from .colliders import Colliders
from .joints import Joints
from .shapes import BOX, CAPSULE, SPHERE, Shape, box, capsule, sphere
from .world import MAX_DT, MAX_SUBSTEP, World, WorldConfig

__all__ = [
    "BOX", "CAPSULE", "SPHERE", "Bodies", "Cloth", "ClothConfig", "Colliders", "SoftBody", "Joints", "MAX_DT", "MAX_SUBSTEP", "Shape", "World",
    "WorldConfig", "box", "capsule", "shapes", "sphere",
]
