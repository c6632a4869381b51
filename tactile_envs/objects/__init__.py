"""Object library: procedural shapes, mugs, mesh loading and ground truth (physics-free).

Every object is a :class:`ShapeObject` in the resting frame (x, y centred on the bounding box,
bottom at z = 0, +z up, metres) with a watertight mesh, reference surface points and normals, a
vectorised signed distance (negative inside, Eq. 3.1), exact ray intersection, its bounds, region
of interest and six extreme points (the thesis's initial touches)::

    from tactile_envs.objects import make_object
    duck = make_object("duck")                 # the default object of the main job
    mug = make_object("mug_donald_duck")       # Table 4.5 dimensions, handle towards +x
    bunny = make_object("path/to/bunny.obj", size=0.15, up_axis="y")
    blob = make_object("suite:123")            # one object of the procedural suite (cached)
    cup = family_mug(42)                       # a mug family member (profile x handle x size)
    own = load_mug_mesh("my_mug.stl")          # a user's mug: body, dims, handle from the shape
"""

from tactile_envs.objects.builtin import (
    BUILTIN_DEFAULT_SIZES,
    BUILTIN_NAMES,
    duck_field,
    teapot_field,
)
from tactile_envs.objects.grasp_mugs import grasp_mug, mug_key, mug_label
from tactile_envs.objects.mesh_io import (
    MESH_SUFFIXES,
    MeshFileNotFoundError,
    MeshLoadError,
    load_mesh_object,
)
from tactile_envs.objects.mug_families import FamilyMugObject, family_mug
from tactile_envs.objects.mug_mesh import MeshMugObject, NotAMugError, load_mug_mesh
from tactile_envs.objects.mugs import (
    MUG_DIMENSIONS_CM,
    NOVEL_MUGS,
    TRAINING_MUGS,
    MugObject,
    make_mug,
    mug_name,
)
from tactile_envs.objects.registry import DEFAULT_OBJECT, clear_cache, list_objects, make_object
from tactile_envs.objects.shape import RayHit, ShapeObject
from tactile_envs.objects.suite import FAMILIES, SPLITS, suite_ids, suite_object

__all__ = [
    "BUILTIN_DEFAULT_SIZES",
    "FAMILIES",
    "SPLITS",
    "BUILTIN_NAMES",
    "DEFAULT_OBJECT",
    "MESH_SUFFIXES",
    "grasp_mug",
    "mug_key",
    "mug_label",
    "MUG_DIMENSIONS_CM",
    "NOVEL_MUGS",
    "TRAINING_MUGS",
    "FamilyMugObject",
    "MeshFileNotFoundError",
    "MeshLoadError",
    "MeshMugObject",
    "MugObject",
    "NotAMugError",
    "RayHit",
    "ShapeObject",
    "clear_cache",
    "duck_field",
    "family_mug",
    "list_objects",
    "load_mesh_object",
    "load_mug_mesh",
    "make_mug",
    "make_object",
    "mug_name",
    "suite_ids",
    "suite_object",
    "teapot_field",
]
