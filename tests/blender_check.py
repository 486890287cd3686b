# Imports a clip intomo wrote into Blender (the bundled glTF 2.0 importer) and
# checks the hand, key by key, against the trajectory CSV.
#
# usage: blender -b --factory-startup --python-exit-code 1 \
#          --python tests/blender_check.py -- CLIP.glb|CLIP.gltf CLIP.csv CLIP.json
#
# CLIP.json is the report `intomo fit --report` wrote with the clip. With a
# character (report.character), the hand is the joint report.character.arm.hand:
# the pose bone of that name when the importer made an armature (a skinned
# character: every skin joint becomes a bone, and the bone's head is the joint's
# origin whatever "Bone Dir" heuristic turned the bone), else the object of that
# name (an unskinned character: the importer makes every node an object). The
# armature case is imported once per "Bone Dir" heuristic and with and without
# "Guess Original Bind Pose", to show that none of them moves the head. Without
# a character the clip is intomo's seated figure: the Hand object (its translation
# channel) and the Wrist (the end of the Shoulder > Elbow > Wrist chain, posed
# by their rotation channels) are both checked.
#
# What a user must do, and this script does:
#  - Debian's Blender 3.4.1 importer calls np.bool, gone from numpy 1.24, on any
#    glTF with a mesh: `numpy.bool = bool` before importing;
#  - set the scene's frame rate to the clip's key rate BEFORE importing (the
#    importer turns key times into frames at the scene's rate at import time) and
#    the frame start to 0 (the importer puts its NLA strips at the frame start);
#  - after importing, set the frame range to the clip (0 to the last key);
#  - for a character that already had animations, make the clip's animation the
#    active action: the importer makes the file's first animation active and
#    stashes the others (Reach among them) on muted NLA tracks.
#
# Prints one line per check and the worst distance; exit status 1 on any miss
# (more than 1 mm, in the character's units, at any key), 0 when all pass or
# the check is skipped (a character without a hand joint).
import csv
import json
import math
import os
import struct
import sys

import numpy

# numpy 1.24 removed the alias; look in the module dict (getattr would warn).
NUMPY_BOOL_NEEDED = numpy.__dict__.get("bool") is not bool
if NUMPY_BOOL_NEEDED:
    numpy.bool = bool  # Blender 3.4.1's io_scene_gltf2 (gltf2_blender_mesh.py) uses np.bool

import bpy  # noqa: E402

TOLERANCE_M = 1e-3
UNITS_PER_METRE = {"m": 1.0, "cm": 100.0, "mm": 1000.0}


def fail(msg):
    print("blender_check: FAIL: " + msg)
    sys.exit(1)


def gltf_json(path):
    """The JSON of a .glb (its first chunk) or .gltf."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:
            fail(path + ": the first GLB chunk is not JSON")
        return json.loads(data[20:20 + length].decode("utf-8"))
    return json.loads(data.decode("utf-8"))


def blender_axes(x, y, z):
    """glTF (x, y, z), +Y up, to Blender (x, -z, y), +Z up."""
    return (x, -z, y)


def dist(a, b):
    return math.sqrt(sum((p - q) ** 2 for p, q in zip(a, b)))


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 3:
        fail("usage: blender -b --python blender_check.py -- CLIP.glb CLIP.csv CLIP.json")
    clip, csv_path, report_path = (os.path.abspath(a) for a in argv)
    name = os.path.basename(clip)

    with open(report_path) as f:
        report = json.load(f)
    character = report.get("character")
    anim_name = (character or {}).get("animation") or "Reach"

    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(csv_path + ": no rows")
    times = [float(r["time_s"]) for r in rows]
    hand_gltf = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]

    # The key rate and the frame range: a character clip carries them in the
    # animation's extras.intomo; the seated figure's clip does not (docs/clip.md
    # lists its extras), so the report's options.fps and the CSV's last key.
    doc = gltf_json(clip)
    anims = [a for a in doc.get("animations", []) if a.get("name") == anim_name]
    if len(anims) != 1:
        fail("%s: %d animations named %r" % (name, len(anims), anim_name))
    extras = (anims[0].get("extras") or {}).get("intomo")
    if extras and all(k in extras for k in ("fps", "frame_start", "frame_end")):
        fps, frame_start, frame_end = extras["fps"], extras["frame_start"], extras["frame_end"]
        print("%s: animation %r extras.intomo: fps %g, frame_start %g, frame_end %g"
              % (name, anim_name, fps, frame_start, frame_end))
    elif character is not None:
        fail("%s: a character clip without extras.intomo.fps/frame_start/frame_end on "
             "animation %r: %r" % (name, anim_name, anims[0].get("extras")))
    else:
        fps = (report.get("options") or {}).get("fps")
        if not fps:
            fail("%s: no extras.intomo on animation %r and no fps in the report" % (name, anim_name))
        frame_start, frame_end = 0, times[-1] * fps
        print("%s: animation %r has no extras.intomo.fps/frame_start/frame_end; "
              "the report's options.fps %g and the CSV's last key (frame %.6g) instead"
              % (name, anim_name, fps, frame_end))
    if int(fps) != fps:
        fail("%s: fps %g is not an integer (Blender's scene rate is fps / fps_base)" % (name, fps))
    fps = int(fps)
    if abs(frame_end - times[-1] * fps) > 1e-3 or frame_start != 0:
        fail("%s: frame range %g..%g does not match the CSV's keys 0..%g s at %d fps"
             % (name, frame_start, frame_end, times[-1], fps))
    for i, t in enumerate(times[:-1]):
        if abs(t * fps - i) > 1e-3:
            fail("%s: CSV key %d at %.6f s is not frame %d at %d fps" % (name, i, t, i, fps))

    units = (character or {}).get("units", "m")
    if units not in UNITS_PER_METRE:
        fail("%s: unknown units %r in the report" % (name, units))
    tolerance = TOLERANCE_M * UNITS_PER_METRE[units]

    print("%s: numpy %s: the np.bool workaround is %s" % (
        name, numpy.__version__, "needed (applied)" if NUMPY_BOOL_NEEDED else "not needed"))

    if character is not None:
        hand = (character.get("arm") or {}).get("hand")
        if not hand:
            print("%s: SKIP: the character has no hand joint (report.character.arm.hand is %r)"
                  % (name, hand))
            sys.exit(0)
        targets = [("hand joint " + hand, hand)]
    else:
        targets = [("Hand", "Hand"), ("Wrist", "Wrist")]

    def load(**options):
        """A fresh empty file, the scene set up, the clip imported and its
        animation made active. Returns the scene."""
        bpy.ops.wm.read_factory_settings(use_empty=True)  # no Cube/Camera/Light to clash with node names
        scene = bpy.context.scene
        scene.render.fps = fps
        scene.render.fps_base = 1.0
        scene.frame_start = 0
        scene.frame_set(0)
        result = bpy.ops.import_scene.gltf(filepath=clip, **options)
        if result != {"FINISHED"}:
            fail("%s: import_scene.gltf returned %s" % (name, result))
        scene.frame_start = 0
        scene.frame_end = math.ceil(frame_end - 1e-6)

        # The node rest values the importer set (glTF: a node the animation
        # does not target keeps its TRS), before any frame is evaluated.
        rest_objects = {o.name: o.matrix_basis.copy() for o in scene.objects}
        rest_bones = {(o.name, b.name): b.matrix_basis.copy()
                      for o in scene.objects if o.type == "ARMATURE" for b in o.pose.bones}
        activated = 0
        for o in scene.objects:
            ad = o.animation_data
            if not ad:
                continue
            wanted = None
            for track in ad.nla_tracks:
                if track.name == anim_name and track.strips:
                    wanted = track.strips[0].action
            if ad.action is not None and ad.action != wanted:
                print("%s:   %s: the importer made %r active; %r set instead"
                      % (name, o.name, ad.action.name, wanted.name if wanted else None))
            ad.action = wanted
            activated += wanted is not None
        if activated == 0:
            fail("%s: no object carries an NLA track %r" % (name, anim_name))
        for o in scene.objects:
            o.matrix_basis = rest_objects[o.name]
            if o.type == "ARMATURE":
                for b in o.pose.bones:
                    b.matrix_basis = rest_bones[(o.name, b.name)]
        return scene

    def locator(scene, node):
        """A function giving the node's world position in the current frame,
        and a description of what it reads."""
        arms = [o for o in scene.objects if o.type == "ARMATURE" and node in o.pose.bones]
        if len(arms) > 1:
            fail("%s: %d armatures have a bone %r" % (name, len(arms), node))
        if arms:
            arm = arms[0]
            bone = arm.pose.bones[node]
            return (lambda: tuple(arm.matrix_world @ bone.head),
                    "pose bone %r of armature %r (head)" % (node, arm.name))
        obj = scene.objects.get(node)
        if obj is None:
            fail("%s: no bone or object named %r after import" % (name, node))
        return (lambda: tuple(obj.matrix_world.translation),
                "%s object %r (world location)" % (obj.type.lower(), node))

    def measure(scene, label, node):
        where, what = locator(scene, node)
        worst, worst_key, misses = 0.0, 0, 0
        for i, t in enumerate(times):
            frame = t * fps
            whole = math.floor(frame + 1e-9)
            sub = frame - whole
            if sub < 1e-6:
                scene.frame_set(whole)
            else:
                scene.frame_set(whole, subframe=sub)
            d = dist(where(), blender_axes(*hand_gltf[i]))
            if d > worst:
                worst, worst_key = d, i
            if d > tolerance:
                misses += 1
        last = times[-1] * fps
        ok = misses == 0
        print("%s: %s %s: %s: %d keys (frames 0..%.6g), worst %.3g mm at key %d (%.4f s), "
              "%d over %.3g %s" % (name, "ok" if ok else "MISS", label, what, len(times), last,
                                   worst / UNITS_PER_METRE[units] * 1e3, worst_key,
                                   times[worst_key], misses, tolerance, units))
        return ok, worst

    armature_clip = False
    results = []
    scene = load()
    for label, node in targets:
        armature_clip |= any(o.type == "ARMATURE" and node in o.pose.bones for o in scene.objects)
        results.append(measure(scene, label, node))
    if armature_clip:
        # The importer's default is TEMPERANCE with the guessed bind pose;
        # the other heuristics turn the bones differently, never move a head.
        for heuristic in ("BLENDER", "TEMPERANCE", "FORTUNE"):
            for guess in (True, False):
                if (heuristic, guess) == ("TEMPERANCE", True):
                    continue
                scene = load(bone_heuristic=heuristic, guess_original_bind_pose=guess)
                for label, node in targets:
                    results.append(measure(
                        scene, "%s [Bone Dir %s, Guess Original Bind Pose %s]"
                        % (label, heuristic, "on" if guess else "off"), node))
    worst = max(w for _, w in results)
    passed = all(ok for ok, _ in results)
    print("%s: %s: worst hand distance %.3g mm over %d check(s)"
          % (name, "PASS" if passed else "FAIL", worst / UNITS_PER_METRE[units] * 1e3,
             len(results)))
    sys.exit(0 if passed else 1)


main()
