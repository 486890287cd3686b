# A clip imported into Blender 3.4 the way a user must, with its animation
# playing: what tests/blender_check.py, tests/blender_addon_check.py and
# scripts/render_reach.py share (each puts scripts/ on sys.path first).
#
# Importing this module applies the numpy workaround before bpy loads:
# Debian's Blender 3.4.1 glTF importer calls np.bool (gone from numpy 1.24) on
# any glTF with a mesh, so `numpy.bool = bool`, only when numpy lacks it
# (NUMPY_BOOL_NEEDED says whether it did).
import json
import math
import struct

import numpy

# numpy 1.24 removed the alias; look in the module dict (getattr would warn).
NUMPY_BOOL_NEEDED = numpy.__dict__.get("bool") is not bool
if NUMPY_BOOL_NEEDED:
    numpy.bool = bool  # Blender 3.4.1's io_scene_gltf2 (gltf2_blender_mesh.py) uses np.bool

import bpy  # noqa: E402

UNITS_PER_METRE = {"m": 1.0, "cm": 100.0, "mm": 1000.0}


def gltf_json(path):
    """The JSON of a .glb (its first chunk) or .gltf; ValueError when a GLB's
    first chunk is not JSON."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:
            raise ValueError(path + ": the first GLB chunk is not JSON")
        return json.loads(data[20:20 + length].decode("utf-8"))
    return json.loads(data.decode("utf-8"))


def import_at_rate(path, fps, **options):
    """Imports the glTF file at path into the current scene after setting the
    scene's frame rate to fps and its start to 0: the importer turns key times
    into frames at the rate it finds, and puts its NLA strips at the frame
    start. Returns the importer's result ({"FINISHED"} when it worked)."""
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    scene.frame_start = 0
    scene.frame_set(0)
    return bpy.ops.import_scene.gltf(filepath=path, **options)


def go_to_time(scene, time_s):
    """The scene at time_s at its frame rate: that frame, or between two
    frames the frame before and the subframe (0 to 1) after it."""
    frame = time_s * scene.render.fps / scene.render.fps_base
    whole = math.floor(frame + 1e-6)
    sub = frame - whole
    if sub < 1e-6:
        scene.frame_set(whole)
    else:
        scene.frame_set(whole, subframe=sub)


def make_active(scene, animation, note=None):
    """What a user does in the Action Editor: the importer makes a file's first
    animation active and stashes the others on muted NLA tracks, so each
    object's track named `animation` becomes its active action (an object
    with none gets no action, unless the importer's active one is a copy of
    `animation`, named "animation_..."). note(object, importer's action,
    action set) is called for each object whose importer-active action was
    another. Returns how many objects play `animation`."""
    playing = 0
    for o in scene.objects:
        ad = o.animation_data
        if not ad:
            continue
        wanted = None
        for track in ad.nla_tracks:
            if track.name == animation and track.strips:
                wanted = track.strips[0].action
        if note and ad.action is not None and ad.action != wanted:
            note(o, ad.action, wanted)
        if wanted is None and ad.action is not None and ad.action.name.startswith(animation + "_"):
            wanted = ad.action
        ad.action = wanted
        playing += wanted is not None
    return playing
