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
#    stashes the others (Reach among them) on muted NLA tracks. Nothing else:
#    a joint the clip does not key stays where Blender leaves it (for a file
#    with animations of its own, in the pose of its first one), so the hand is
#    on the CSV only when the clip keys every joint above it (issue 20). On a
#    miss the check names the joints above the hand that the clip does not
#    key and that are off their glTF node pose ("why: ...").
#
# Prints one line per check and the worst distance; exit status 1 on any miss
# (more than 1 mm at any key; 0.1 % of the character's height where the
# report's units are not metres), 0 when all pass or the check is skipped (a
# character without a hand joint).
import csv
import json
import math
import os
import sys

import numpy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "scripts"))
# The numpy workaround, then bpy (scripts/blender_gltf.py).
from blender_gltf import (  # noqa: E402
    NUMPY_BOOL_NEEDED, UNITS_PER_METRE, gltf_json, go_to_time, import_at_rate, make_active)

import bpy  # noqa: E402

TOLERANCE_M = 1e-3


def fail(msg):
    print("blender_check: FAIL: " + msg)
    sys.exit(1)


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
    # 1 mm; where the units are not metres, 0.1 % of the character's height.
    if units == "m":
        tolerance = TOLERANCE_M
    else:
        height = (character or {}).get("height_m") or (character or {}).get("height")
        if not height:
            fail("%s: units %r and no height in the report" % (name, units))
        tolerance = 1e-3 * height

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
        result = import_at_rate(clip, fps, **options)
        if result != {"FINISHED"}:
            fail("%s: import_scene.gltf returned %s" % (name, result))
        scene.frame_start = 0
        scene.frame_end = math.ceil(frame_end - 1e-6)

        # What a user does, and nothing else: the clip's animation made the
        # active action of each object that has it (Dope Sheet > Action
        # Editor), after Blender has shown the imported scene at frame 0.
        scene.frame_set(0)

        def note(o, had, wanted):
            print("%s:   %s: the importer made %r active; %r set instead"
                  % (name, o.name, had.name, wanted.name if wanted else None))
        if make_active(scene, anim_name, note) == 0:
            fail("%s: no object carries an NLA track %r" % (name, anim_name))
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

    # The glTF rest (node) world positions, in Blender's axes: where a joint
    # the clip does not key must stay when the clip plays alone.
    nodes = doc.get("nodes", [])
    parent_of = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []):
            parent_of[c] = i

    def local_matrix(n):
        from mathutils import Matrix, Quaternion, Vector
        if "matrix" in n:
            m = n["matrix"]
            return Matrix([[m[c * 4 + r] for c in range(4)] for r in range(4)])
        t = n.get("translation", [0, 0, 0])
        x, y, z, w = n.get("rotation", [0, 0, 0, 1])
        sc = n.get("scale", [1, 1, 1])
        return Matrix.LocRotScale(Vector(t), Quaternion((w, x, y, z)), Vector(sc))

    def gltf_rest_world(i):
        m = local_matrix(nodes[i])
        p = parent_of.get(i)
        while p is not None:
            m = local_matrix(nodes[p]) @ m
            p = parent_of.get(p)
        t = m.translation
        return blender_axes(t[0], t[1], t[2])

    def unkeyed_ancestors(scene, node):
        """The hand's ancestor bones the active action does not key, each
        with its distance from the glTF node pose now."""
        out = []
        for o in scene.objects:
            if o.type != "ARMATURE" or node not in o.pose.bones:
                continue
            act = o.animation_data.action if o.animation_data else None
            keyed = set()
            if act:
                for fc in act.fcurves:
                    if fc.data_path.startswith('pose.bones["'):
                        keyed.add(fc.data_path.split('"')[1])
            b = o.pose.bones[node].parent
            names = [n.get("name") for n in nodes]
            while b is not None:
                if b.name not in keyed and b.name in names:
                    want = gltf_rest_world(names.index(b.name))
                    got = tuple(o.matrix_world @ b.head)
                    out.append((b.name, dist(got, want)))
                b = b.parent
        return out

    def measure(scene, label, node):
        where, what = locator(scene, node)
        worst, worst_key, misses = 0.0, 0, 0
        for i, t in enumerate(times):
            go_to_time(scene, t)
            d = dist(where(), blender_axes(*hand_gltf[i]))
            if d > worst:
                worst, worst_key = d, i
            if d > tolerance:
                misses += 1
        last = times[-1] * fps
        ok = misses == 0
        if not ok:
            # Why: the joints above the hand the clip leaves to Blender.
            go_to_time(scene, times[worst_key])
            moved = [(b, d) for b, d in unkeyed_ancestors(scene, node) if d > tolerance]
            if moved:
                print("%s:   why: at key %d, joints above the hand that %r does not key are off their glTF "
                      "node pose: %s (the pose of another animation of the file)"
                      % (name, worst_key, anim_name, ", ".join("%s %.3g mm" % (b, d / UNITS_PER_METRE[units] * 1e3)
                                                             for b, d in moved)))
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
