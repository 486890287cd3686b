# Checks the Blender add-on (blender/intomo_blender) headless in Blender 3.4:
# installs the zip `make blender-addon` packs, enables it, and on each test
# character (imported into Blender and made active) runs
# bpy.ops.intomo.voice_reach; then compares the hand bone, played in Blender,
# with intomo's own CSV for the same character (exported from Blender, as a
# user's would be) and the same target, and checks every refusal.
#
# usage: BLENDER_USER_SCRIPTS=DIR BLENDER_USER_CONFIG=DIR \
#        blender -b --factory-startup --python-exit-code 1 \
#          --python tests/blender_addon_check.py -- ZIP INTOMO SOURCE_DIR WORK_DIR
#
# The BLENDER_USER_* variables keep the installed add-on out of the user's own
# Blender configuration. Prints one line per check ("ok ..." / "FAIL ...")
# and "blender_addon: N checks, M failed"; exit status 1 when any fails.
#
# What a character goes through (what a user does):
#  - Debian's Blender 3.4.1 glTF importer calls np.bool (gone from numpy
#    1.24): `numpy.bool = bool` first, only when numpy lacks it;
#  - import it with the bundled glTF importer (default options). A skinned
#    file gives an armature; an unskinned one (both VRMs) gives one Empty per
#    joint, which this script turns into an armature the way a rigging user
#    (or the VRM add-on) would have it: a bone per joint, its head on the
#    joint, its axes the joint's, the joint's meshes parented to its bone;
#  - make the armature the active object and run the operator.
# The reference is intomo itself: the armature exported here with Blender's
# glTF exporter (its default options, the selection only, no animation),
# `intomo fit VOICE --character EXPORTED.glb [--target T]` with what the
# add-on gave intomo (T a target object's location in glTF coordinates; no
# --target where the add-on used intomo's default), and the CSV's hand at
# every key against the hand bone's head in Blender (glTF (x, y, z) is
# Blender (x, -z, y)); then every bone the clip decides against Blender's
# importer playing the reference's clip.
import csv
import json
import math
import os
import subprocess
import sys
import wave

sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "scripts"))
# The numpy workaround, then bpy (scripts/blender_gltf.py).
from blender_gltf import UNITS_PER_METRE, gltf_json, go_to_time, import_at_rate, make_active  # noqa: E402

import bpy  # noqa: E402
from mathutils import Matrix, Vector  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if len(argv) != 4:
    print("usage: blender -b --python blender_addon_check.py -- ZIP INTOMO SOURCE_DIR WORK_DIR")
    sys.exit(2)
ZIP, INTOMO, SOURCE, WORK = (os.path.abspath(a) for a in argv)
VOICE = os.path.join(SOURCE, "samples", "three-accents.wav")
CHARACTERS = os.path.join(SOURCE, "tests", "data", "characters")
MIN_FRAMES = 20

checks = {"n": 0, "failed": 0}


def check(ok, what):
    checks["n"] += 1
    if not ok:
        checks["failed"] += 1
    print("blender_addon: %s %s" % ("ok  " if ok else "FAIL", what))
    sys.stdout.flush()
    return ok


def to_gltf(v):
    return (v[0], v[2], -v[1])


def to_blender(v):
    return Vector((v[0], -v[2], v[1]))


# --- the scene's state, for "unchanged" ----------------------------------------------------

def snapshot():
    """Everything a failed fit must leave as it was."""
    scene = bpy.context.scene
    vl = bpy.context.view_layer
    state = {
        "objects": sorted((o.name, o.type, tuple(round(c, 6) for row in o.matrix_world for c in row))
                          for o in scene.objects),
        "selected": sorted(o.name for o in vl.objects if o.select_get()),
        "active": vl.objects.active.name if vl.objects.active else None,
        "frame": (scene.frame_start, scene.frame_end, scene.frame_current,
                  scene.render.fps, scene.render.fps_base),
        "sequencer": None if scene.sequence_editor is None else sorted(
            (s.name, s.frame_start, s.channel, s.mute) for s in scene.sequence_editor.sequences_all),
        "counts": {k: len(getattr(bpy.data, k)) for k in (
            "objects", "meshes", "armatures", "materials", "images", "actions", "sounds",
            "collections", "textures", "cameras", "lights")},
        "actions": sorted(a.name for a in bpy.data.actions),
        "poses": {},
        "playing": {},
    }
    for o in scene.objects:
        if o.type == "ARMATURE":
            state["poses"][o.name] = [
                (b.name, tuple(round(c, 7) for row in b.matrix_basis for c in row))
                for b in o.pose.bones]
            ad = o.animation_data
            state["playing"][o.name] = ad.action.name if ad and ad.action else None
    return state


def differences(a, b):
    return [k for k in a if a[k] != b[k]]


# --- characters ----------------------------------------------------------------------------

def fresh():
    """An empty file (no Cube, Camera, Light to clash with a character's
    names); the preferences, and so the add-on, stay."""
    bpy.ops.wm.read_homefile(use_empty=True)
    set_intomo_preference(INTOMO)


def import_character(path):
    """Imports the file, turns joint Empties into an armature if there is no
    armature, makes the armature active; returns it."""
    fresh()
    result = bpy.ops.import_scene.gltf(filepath=path)
    if result != {"FINISHED"}:
        raise RuntimeError("import_scene.gltf returned %s" % result)
    scene = bpy.context.scene
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    arm = arms[0] if arms else empties_to_armature(scene)
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    arm.select_set(True)
    bpy.context.view_layer.objects.active = arm
    return arm


def empties_to_armature(scene):
    """An armature in place of an unskinned character's joint Empties."""
    empties = [o for o in scene.objects if o.type == "EMPTY"]
    names = {o.name for o in empties}

    def depth(o):
        d = 0
        while o.parent is not None:
            o, d = o.parent, d + 1
        return d

    empties.sort(key=depth)
    pts = [o.matrix_world.translation for o in empties]
    height = max(max(p[k] for p in pts) - min(p[k] for p in pts) for k in range(3)) or 1.0
    data = bpy.data.armatures.new("Armature")
    arm = bpy.data.objects.new("Armature", data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    for o in empties:
        eb = data.edit_bones.new(o.name)
        kids = [c for c in o.children if c.name in names]
        head = o.matrix_world.translation
        length = (kids[0].matrix_world.translation - head).length if kids else 0.0
        if length < 1e-4 * height:
            length = 0.05 * height
        eb.head = (0.0, 0.0, 0.0)
        eb.tail = (0.0, length, 0.0)
        loc, rot, _ = o.matrix_world.decompose()
        eb.matrix = Matrix.Translation(loc) @ rot.to_matrix().to_4x4()
        if o.parent is not None and o.parent.name in names:
            eb.parent = data.edit_bones[o.parent.name]
    bpy.ops.object.mode_set(mode="OBJECT")
    for o in list(scene.objects):
        if o.type == "MESH" and o.parent is not None and o.parent.name in names:
            world = o.matrix_world.copy()
            bone = o.parent.name
            o.parent = arm
            o.parent_type = "BONE"
            o.parent_bone = bone
            o.matrix_world = world
    for o in empties:
        bpy.data.objects.remove(o)
    return arm


def user_pose(arm):
    """A pose of the user's own on every bone (each turned a little), which
    the bones the clip does not decide keep."""
    for k, pb in enumerate(arm.pose.bones):
        turn = Matrix.Rotation(0.2, 4, (math.sin(k), math.cos(k), 0.5)).to_quaternion()
        if pb.rotation_mode == "QUATERNION":
            pb.rotation_quaternion = turn
        elif pb.rotation_mode == "AXIS_ANGLE":
            axis, angle = turn.to_axis_angle()
            pb.rotation_axis_angle = (angle, axis[0], axis[1], axis[2])
        else:
            pb.rotation_euler = turn.to_euler(pb.rotation_mode)
    bpy.context.view_layer.update()


def fbx_like(arm):
    """Turns the armature object by 90 degrees about X and scales it by 0.01,
    and moves its bones the other way (their lengths in centimetres), so that
    every bone and mesh stays where it was in the world."""
    x = Matrix.Rotation(math.pi / 2, 4, "X") @ Matrix.Scale(0.01, 4)
    meshes = {o: o.matrix_world.copy() for o in arm.children_recursive}
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    x_inv = x.inverted()
    for eb in arm.data.edit_bones:
        head, tail = x_inv @ eb.head, x_inv @ eb.tail
        z = x_inv.to_3x3() @ eb.z_axis
        eb.head, eb.tail = head, tail
        eb.align_roll(z)
    bpy.ops.object.mode_set(mode="OBJECT")
    arm.matrix_world = arm.matrix_world @ x
    bpy.context.view_layer.update()
    for o, m in meshes.items():
        o.matrix_world = m
    bpy.context.view_layer.update()


def set_intomo_preference(path):
    prefs = bpy.context.preferences.addons["intomo_blender"].preferences
    prefs.intomo_path = path


# --- intomo's own answer ----------------------------------------------------------------------

def reference(arm, target, side="right", tag="ref", bones=None, fps=0):
    """Exports the armature (Blender's exporter, default options, the
    selection only) and runs intomo on it with the target the add-on gave
    it: a Blender point, or None for intomo's default (no --target, as the
    add-on runs it: the default's Empty is only float32-close to it, and a
    fit need not be continuous in its target); returns (rows, report)."""
    vl = bpy.context.view_layer
    keep_sel = [o for o in vl.objects if o.select_get()]
    keep_active = vl.objects.active
    for o in vl.objects:
        o.select_set(False)
    arm.select_set(True)
    for o in arm.children_recursive:
        if o.type == "MESH":
            o.select_set(True)
    for o in vl.objects:
        if o.type == "MESH" and any(m.type == "ARMATURE" and m.object == arm for m in o.modifiers):
            o.select_set(True)
    vl.objects.active = arm
    exported = os.path.join(WORK, tag + ".glb")
    bpy.ops.export_scene.gltf(filepath=exported, export_format="GLB", use_selection=True,
                              export_animations=False)
    for o in vl.objects:
        o.select_set(o in keep_sel)
    vl.objects.active = keep_active
    out = os.path.join(WORK, tag)
    cmd = [INTOMO, "fit", VOICE, "--character", exported, "-o", out + ".out.glb", "--csv",
           out + ".csv", "--report", out + ".json", "--arm", side, "-q"]
    if target is not None:
        cmd += ["--target", ",".join(repr(c) for c in to_gltf(target))]
    if bones:
        cmd += ["--arm-bones", ",".join(bones)]
    if fps:
        cmd += ["--fps", str(fps)]
    subprocess.run(cmd, check=True)
    with open(out + ".csv", newline="") as f:
        rows = list(csv.DictReader(f))
    with open(out + ".json") as f:
        report = json.load(f)
    return rows, report


def tolerance_of(report, arm):
    """1 mm in metres; 0.1 % of the height where the units are not metres."""
    units = report["character"].get("units", "m")
    if units == "m":
        return 1e-3
    height = report["character"].get("height_m", 0.0) * UNITS_PER_METRE.get(units, 1.0)
    return 1e-3 * height


def follow(label, arm, rows, report, target):
    """The hand bone against the CSV at every key; the end at the target."""
    scene = bpy.context.scene
    hand = report["character"]["arm"]["hand"]
    tol = tolerance_of(report, arm)
    pb = arm.pose.bones.get(hand)
    if not check(pb is not None, "%s: the hand bone %r is a bone of %r" % (label, hand, arm.name)):
        return
    worst, frames, moved = 0.0, 0, 0.0
    start = None
    for r in rows:
        go_to_time(scene, float(r["time_s"]))
        p = arm.matrix_world @ pb.head
        if start is None:
            start = p.copy()
        moved = max(moved, (p - start).length)
        worst = max(worst, (p - to_blender((float(r["x"]), float(r["y"]), float(r["z"])))).length)
        frames += 1
    check(frames >= MIN_FRAMES and worst <= tol,
          "%s: hand bone %r follows intomo's CSV at %d frames (at least %d), worst %.4g "
          "(tolerance %.4g, in %s)" % (label, hand, frames, MIN_FRAMES, worst, tol,
                                       report["character"].get("units")))
    check(moved > 20 * tol, "%s: the hand moves (%.4g from where it starts)" % (label, moved))
    end = (arm.matrix_world @ pb.head - Vector(target)).length
    check(end <= tol, "%s: the hand ends at the target (%.4g away)" % (label, end))


def voice_reach(**kw):
    """Runs the operator; returns (result, error message or None)."""
    try:
        return bpy.ops.intomo.voice_reach(**kw), None
    except RuntimeError as e:
        return None, str(e)


def fit_and_follow(label, arm, target_name="", side="RIGHT", extra_objects=1, bones=None, fps=0):
    """One fit through the add-on and its comparison with intomo's own."""
    scene = bpy.context.scene
    before = snapshot()
    old_action = arm.animation_data.action if arm.animation_data else None
    strips_before = set(s.name for s in scene.sequence_editor.sequences_all) \
        if scene.sequence_editor else set()
    kw = dict(zip(("upper_arm", "forearm", "hand"), bones)) if bones else {}
    if fps:
        kw["fps"] = fps
    result, error = voice_reach(filepath=VOICE, arm=side, target=target_name, **kw)
    if not check(result == {"FINISHED"}, "%s: voice_reach finishes (%s)" % (label, error or result)):
        return None
    after = snapshot()
    new_actions = sorted(set(after["actions"]) - set(before["actions"]))
    action = arm.animation_data.action if arm.animation_data else None
    check(len(new_actions) == 1 and action is not None and action.name == new_actions[0]
          and len(bpy.data.actions) == before["counts"]["actions"] + 1,
          "%s: one new action %s, on %r" % (label, new_actions, arm.name))
    new_objects = sorted(set(n for n, _, _ in after["objects"]) - set(n for n, _, _ in before["objects"]))
    if target_name:
        check(new_objects == [], "%s: no new object (the target %r is the user's)"
              % (label, target_name))
        target_obj = scene.objects[target_name]
    else:
        ok = len(new_objects) == extra_objects
        if extra_objects:
            ok = ok and scene.objects[new_objects[0]].type == "EMPTY"
        check(ok, "%s: new objects %s (only the target's Empty)" % (label, new_objects))
        target_obj = scene.objects[new_objects[0]] if new_objects else scene.intomo.target
    for kind in ("meshes", "armatures", "materials", "images", "textures", "cameras", "lights"):
        check(after["counts"][kind] == before["counts"][kind],
              "%s: bpy.data.%s unchanged (%d)" % (label, kind, after["counts"][kind]))
    if old_action is not None and old_action != action:
        check(old_action.name in bpy.data.actions and (old_action.users > 0),
              "%s: the action it played before (%r) is kept" % (label, old_action.name))
    check(action.use_fake_user, "%s: the take %r keeps a fake user" % (label, action.name))

    target = target_obj.matrix_world.translation.copy()
    # The reference gets what the add-on gave intomo: the user's object's
    # location, or no target at all (intomo's default, which the add-on then
    # marks with the Empty).
    rows, report = reference(arm, target if target_name else None, side.lower(),
                             tag=label.replace(" ", "_"), bones=bones, fps=fps)
    if not target_name:
        default = to_blender(report["options"]["target_m"])
        off = (default - target).length
        check(off <= 1e-6 * max(1.0, default.length),
              "%s: the Empty %r stands at intomo's default target %s (%.3g away)"
              % (label, target_obj.name, tuple(round(c, 4) for c in default), off))
    if bones:
        got = [report["character"]["arm"][k] for k in ("upper", "forearm", "hand")]
        check(got == list(bones), "%s: intomo took the arm bones given (%s)" % (label, got))
    fps = report["options"]["fps"]
    last = float(rows[-1]["time_s"]) * fps
    check(scene.render.fps == fps and scene.render.fps_base == 1.0 and scene.frame_start == 0
          and scene.frame_end == math.ceil(last - 1e-6),
          "%s: scene at %g fps, frames %d..%d (the clip: %d fps, last key at frame %.4g)"
          % (label, scene.render.fps / scene.render.fps_base, scene.frame_start, scene.frame_end,
             fps, last))
    strips = [s for s in scene.sequence_editor.sequences_all if s.name not in strips_before] \
        if scene.sequence_editor else []
    want = -float(rows[0]["audio_time_s"]) * fps + float(rows[0]["time_s"]) * fps
    if check(len(strips) == 1 and strips[0].type == "SOUND",
             "%s: one new sound strip (%s)" % (label, [s.name for s in strips])):
        s = strips[0]
        check(abs(s.frame_start - want) <= 1.0 and not s.mute,
              "%s: the strip starts at frame %g, the voice's motion start says %.4g "
              "(audio_time_s %s at motion time 0)" % (label, s.frame_start, want,
                                                     rows[0]["audio_time_s"]))
        check(os.path.samefile(bpy.path.abspath(s.sound.filepath), VOICE),
              "%s: the strip plays the voice (%s)" % (label, s.sound.filepath))
    follow(label, arm, rows, report, target)
    # The bones the clip decides: every bone whose joint intomo's clip
    # animates (with --pose body, every joint: the posed ones keyed at every
    # key, the rest held by two), all below them, the chain above them, and
    # the reaching arm's. The action keys each of them; the rest of the body
    # (a joint the clip leaves alone) keeps the user's pose.
    clip = os.path.join(WORK, label.replace(" ", "_") + ".out.glb")
    animation = report["character"].get("animation") or "Reach"
    animated = animated_node_names(clip, animation)
    chain = [report["character"]["arm"][k] for k in ("upper", "forearm", "hand")]
    decided = {}
    for name in [b for b in chain] + [b.name for b in arm.pose.bones if b.name in animated]:
        pb = arm.pose.bones[name]
        for b in [pb] + list(pb.children_recursive) + list(pb.parent_recursive):
            decided[b.name] = b
    decided = list(decided.values())
    of_path = {pb.path_from_id(): pb.name for pb in arm.pose.bones}
    keyed = {of_path.get(fc.data_path.rsplit(".", 1)[0]) for fc in action.fcurves}
    unkeyed = sorted(b.name for b in decided if b.name not in keyed)
    check(animated and not unkeyed,
          "%s: the action keys all %d bones the clip decides (its animation moves %d of the "
          "%d joints)%s" % (label, len(decided), len(animated), len(arm.pose.bones),
                            ", not %s" % unkeyed[:5] if unkeyed else ""))
    frames = list(range(scene.frame_start, scene.frame_end))
    ours = world_matrices(scene, {b.name: (lambda pb=b: arm.matrix_world @ pb.matrix)
                                  for b in decided}, frames)
    return Fit(action, ours, frames, clip, fps, animation)


def animated_node_names(path, animation):
    """The names of the nodes that animation `animation` of the glTF file at
    path moves (any channel)."""
    doc = gltf_json(path)
    nodes = doc.get("nodes") or []
    names = set()
    for a in doc.get("animations") or []:
        if a.get("name") == animation:
            for ch in a.get("channels") or []:
                node = (ch.get("target") or {}).get("node")
                if node is not None and node < len(nodes):
                    names.add(nodes[node].get("name"))
    return names


class Fit:
    """One fit's action, its bones' world matrices at each frame, and
    intomo's own clip for the same character and target."""

    def __init__(self, action, ours, frames, clip, fps, animation):
        self.action, self.ours, self.frames = action, ours, frames
        self.clip, self.fps, self.animation = clip, fps, animation


# --- a clip that keys every joint ------------------------------------------------------------

def world_matrices(scene, getters, frames):
    """{name: [world matrix at each frame]} for getters {name: () -> Matrix}."""
    out = {n: [] for n in getters}
    for f in frames:
        scene.frame_set(f)
        for n, get in getters.items():
            out[n].append(get().copy())
    return out


def import_clip_playing(path, fps, animation):
    """Imports a clip as blender_check.py does (the rate and frame start set
    first, the clip's animation made active, the nodes at their rest)."""
    fresh()
    scene = bpy.context.scene
    import_at_rate(path, fps)
    rest_objects = {o.name: o.matrix_basis.copy() for o in scene.objects}
    rest_bones = {(o.name, b.name): b.matrix_basis.copy()
                  for o in scene.objects if o.type == "ARMATURE" for b in o.pose.bones}
    make_active(scene, animation)
    for o in scene.objects:
        o.matrix_basis = rest_objects[o.name]
        if o.type == "ARMATURE":
            for b in o.pose.bones:
                b.matrix_basis = rest_bones[(o.name, b.name)]
    return scene


def whole_body(label, path):
    """The operator on a clip that keys every joint (tests/whole_body_intomo.py
    stands in for intomo): every bone keyed, and every bone's head and turn
    at every frame as Blender's own glTF importer plays the same clip."""
    arm = import_character(path)
    copy = os.path.join(WORK, label + ".whole-body.glb")
    os.environ["INTOMO_REAL"] = INTOMO
    os.environ["INTOMO_CLIP_COPY"] = copy
    set_intomo_preference(os.path.join(SOURCE, "tests", "whole_body_intomo.py"))
    try:
        result, error = voice_reach(filepath=VOICE)
    finally:
        set_intomo_preference(INTOMO)
    if not check(result == {"FINISHED"}, "%s: voice_reach finishes (%s)" % (label, error or result)):
        return
    scene = bpy.context.scene
    action = arm.animation_data.action
    of_path = {pb.path_from_id(): pb.name for pb in arm.pose.bones}
    keyed = {of_path.get(fc.data_path.rsplit(".", 1)[0]) for fc in action.fcurves}
    bones = [b.name for b in arm.pose.bones]
    check(set(bones) <= keyed, "%s: every one of the %d bones is keyed (%d keyed)"
          % (label, len(bones), len(keyed)))
    frames = list(range(scene.frame_start, scene.frame_end))
    ours = world_matrices(scene, {b: (lambda pb=arm.pose.bones[b]: arm.matrix_world @ pb.matrix)
                                  for b in bones}, frames)
    as_importer_plays(label, Fit(action, ours, frames, copy, scene.render.fps, "Reach"))


def as_importer_plays(label, fit):
    """The bones of fit.ours against Blender's glTF importer playing fit.clip:
    each bone's head on its joint's origin, and each bone turned as its
    joint turns (the world rotation since frame 0), at every frame. This
    empties the scene (the clip is imported into a fresh one)."""
    scene = import_clip_playing(fit.clip, fit.fps, fit.animation)
    bones = sorted(fit.ours)
    getters = {}
    for b in bones:
        owner = [o for o in scene.objects if o.type == "ARMATURE" and b in o.pose.bones]
        if owner:
            getters[b] = (lambda o=owner[0], pb=owner[0].pose.bones[b]: o.matrix_world @ pb.matrix)
        elif b in scene.objects:
            getters[b] = (lambda o=scene.objects[b]: o.matrix_world)
    check(len(getters) == len(bones), "%s: Blender's importer gives all %d joints (%d)"
          % (label, len(bones), len(getters)))
    frames = fit.frames
    theirs = world_matrices(scene, getters, frames)
    worst_head, worst_turn, where, where_turn = 0.0, 0.0, None, None
    for b in getters:
        r0, s0 = fit.ours[b][0].to_3x3().normalized(), theirs[b][0].to_3x3().normalized()
        for k in range(len(frames)):
            head = (fit.ours[b][k].to_translation() - theirs[b][k].to_translation()).length
            a = fit.ours[b][k].to_3x3().normalized() @ r0.inverted()
            c = theirs[b][k].to_3x3().normalized() @ s0.inverted()
            turn = max(abs(a[i][j] - c[i][j]) for i in range(3) for j in range(3))
            if head > worst_head:
                worst_head, where = head, (b, frames[k])
            if turn > worst_turn:
                worst_turn, where_turn = turn, (b, frames[k])
    # 1 mm, or 0.1 % of the body's size where it is not metre-sized (units
    # other than metres); turns: the rotation matrices' entries within 1e-4
    size = max(abs(c) for m in theirs.values() for c in m[0].to_translation())
    tol = 1e-3 if size < 10.0 else 1e-3 * size
    turn_tol = 1e-4
    check(len(frames) >= MIN_FRAMES and worst_head <= tol and worst_turn <= turn_tol,
          "%s: all %d bones at %d frames as Blender's importer plays intomo's clip: heads "
          "within %.3g (tolerance %.3g; worst at %s), turns within %.3g (tolerance %.3g; "
          "worst at %s)" % (label, len(getters), len(frames), worst_head, tol, where,
                            worst_turn, turn_tol, where_turn))


# --- the panel ------------------------------------------------------------------------------

class FakeLayout:
    """Records what a panel's draw() puts in its layout (headless Blender
    draws no interface)."""

    def __init__(self, log):
        self.log = log

    def _sub(self, *args, **kw):
        return FakeLayout(self.log)

    row = column = box = split = _sub

    def label(self, text="", **kw):
        self.log.append(("label", text))

    def prop(self, data, name, **kw):
        self.log.append(("prop", name, hasattr(data, name)))

    def prop_search(self, data, name, search_data, search_name, **kw):
        self.log.append(("prop_search", name, hasattr(data, name),
                         hasattr(search_data, search_name)))

    def operator(self, idname, **kw):
        class Props:
            pass
        props = Props()
        self.log.append(("operator", idname, props))
        return props


def draw_panel():
    log = []

    class Fake:
        layout = FakeLayout(log)

    bpy.types.VIEW3D_PT_intomo.draw(Fake(), bpy.context)
    return log


def panel_checks(label, fitted):
    log = draw_panel()
    props = {e[1] for e in log if e[0] in ("prop", "prop_search") and e[2]}
    bad = [e[1] for e in log if e[0] in ("prop", "prop_search") and not e[2]]
    check(not bad and {"voice", "arm", "upper_arm", "forearm", "hand", "target",
                       "action_name"} <= props,
          "%s: the panel draws voice, arm, the arm bones, target and action (%s%s)"
          % (label, sorted(props), ", missing %s" % bad if bad else ""))
    searches = [e for e in log if e[0] == "prop_search"]
    check(len(searches) == 3 and all(e[3] for e in searches),
          "%s: the arm bones are chosen from the armature's bone list" % label)
    ops = [e for e in log if e[0] == "operator"]
    fit = [e[2] for e in ops if e[1] == "intomo.voice_reach"]
    s = bpy.context.scene.intomo
    check(len(fit) == 1 and fit[0].filepath == s.voice and fit[0].arm == s.arm
          and fit[0].target == (s.target.name if s.target else ""),
          "%s: the Fit button carries the panel's voice, arm and target" % label)
    labels = " | ".join(e[1] for e in log if e[0] == "label")
    again = any(e[1] == "intomo.fit_again" for e in ops)
    if fitted:
        check(again and "R\u00b2 %.3f" % s.last_r_squared in labels
              and "Segments %d" % s.last_segments in labels and "Via-points" in labels,
              "%s: after the fit the panel shows %r and Fit Again" % (label, labels))
    else:
        check(not again, "%s: before a fit, no result and no Fit Again (%r)" % (label, labels))


def preferences_checks():
    prefs = bpy.context.preferences.addons["intomo_blender"].preferences
    log = []
    prefs.__class__.draw(type("Fake", (), {"layout": FakeLayout(log), "intomo_path":
                                           prefs.intomo_path})(), bpy.context)
    labels = [e[1] for e in log if e[0] == "label"]
    check(any(INTOMO in l and "preferences" in l for l in labels),
          "the preferences say which intomo runs (%s)" % labels)


# --- refusals ------------------------------------------------------------------------------

def refusal(label, expect, **kw):
    """The operator refuses with a report containing `expect`, and the
    scene is as it was."""
    before = snapshot()
    result, error = voice_reach(**kw)
    after = snapshot()
    check(result is None and error is not None and expect in error and "Traceback" not in error,
          "%s: refused with %r" % (label, (error or str(result)).strip()))
    changed = differences(before, after)
    check(not changed, "%s: the scene is as it was%s" % (label, (" (changed: %s)" % changed)
                                                          if changed else ""))


def write_wav(path, samples, rate=22050):
    w = wave.open(path, "wb")
    w.setnchannels(1)
    w.setsampwidth(2)
    w.setframerate(rate)
    w.writeframes(b"".join(int(max(-32767, min(32767, s))).to_bytes(2, "little", signed=True)
                           for s in samples))
    w.close()


def refusals():
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    scene = bpy.context.scene

    # poll(): no active armature.
    mesh = next(o for o in scene.objects if o.type == "MESH")
    bpy.context.view_layer.objects.active = mesh
    check(not bpy.ops.intomo.voice_reach.poll(), "poll() refuses with a mesh active")
    before = snapshot()
    result, error = voice_reach(filepath=VOICE)
    check(result is None and error is not None and "poll" in error,
          "a call with a mesh active is refused by poll() (%r)" % (error or result))
    check(not differences(before, snapshot()), "poll refusal: the scene is as it was")
    bpy.context.view_layer.objects.active = None
    check(not bpy.ops.intomo.voice_reach.poll(), "poll() refuses with nothing active")
    bpy.context.view_layer.objects.active = arm
    check(bpy.ops.intomo.voice_reach.poll(), "poll() accepts the armature active")

    text = os.path.join(WORK, "not-audio.wav")
    with open(text, "w") as f:
        f.write("this is not a sound\n")
    refusal("a file that is not audio", "not a sound file", filepath=text)
    silence = os.path.join(WORK, "silence.wav")
    write_wav(silence, [0] * 22050)
    refusal("a voice without voice (silence)", "no voiced sound", filepath=silence)
    noise = os.path.join(WORK, "noise.wav")
    seed = 12345
    samples = []
    for _ in range(22050):
        seed = (1103515245 * seed + 12345) % (1 << 31)
        samples.append((seed / (1 << 31) - 0.5) * 6000)
    write_wav(noise, samples)
    refusal("a voice without voice (noise)", "no voiced sound", filepath=noise)
    refusal("a voice file that does not exist", "cannot open",
            filepath=os.path.join(WORK, "missing.wav"))
    refusal("no voice file", "no voice file", filepath="")
    refusal("a target not in the scene", "no object of that name", filepath=VOICE,
            target="No Such Cup")
    refusal("arm bones not in the armature", "has no bone", filepath=VOICE,
            upper_arm="no_such_bone", forearm="arm_joint_R_2")

    # intomo missing: the preference empty, no INTOMO, PATH without intomo.
    path, env = os.environ.get("PATH", ""), os.environ.pop("INTOMO", None)
    set_intomo_preference("")
    os.environ["PATH"] = os.path.join(WORK, "empty-path")
    os.makedirs(os.environ["PATH"], exist_ok=True)
    refusal("intomo missing (no preference, no INTOMO, not on PATH)", "intomo not found",
            filepath=VOICE)
    set_intomo_preference(os.path.join(WORK, "no-such-intomo"))
    refusal("intomo missing (the preference names no program)", "intomo not found",
            filepath=VOICE)
    set_intomo_preference("")
    os.environ["INTOMO"] = os.path.join(WORK, "no-such-intomo")
    refusal("intomo missing (INTOMO names no program)", "intomo not found", filepath=VOICE)
    # An intomo that exits 0 and writes nothing: still a report, no traceback.
    fake = os.path.join(WORK, "fake-intomo")
    with open(fake, "w") as f:
        f.write("#!/bin/sh\nexit 0\n")
    os.chmod(fake, 0o755)
    os.environ["INTOMO"] = fake
    refusal("an intomo that writes nothing", "cannot be read", filepath=VOICE)
    os.environ["PATH"] = path
    if env is None:
        os.environ.pop("INTOMO", None)
    else:
        os.environ["INTOMO"] = env
    set_intomo_preference(INTOMO)

    # A failure after the action is made (here: a forced one) undoes it all.
    ops = sys.modules["intomo_blender.operators"]
    real = ops.transfer.frames_end

    def broken(frames):
        raise RuntimeError("forced failure")

    ops.transfer.frames_end = broken
    try:
        refusal("a failure while the scene is changed (forced)", "forced failure",
                filepath=VOICE)
    finally:
        ops.transfer.frames_end = real

    # An exporter that writes the current pose instead of the rest (as
    # export_current_frame does): the transfer notices the joints are off
    # the bones' rest heads and refuses rather than key a wrong motion.
    real_options = ops.transfer.exporter_options

    def posed(path):
        options = real_options(path)
        options["export_current_frame"] = True
        return options

    ops.transfer.exporter_options = posed
    user_pose(arm)
    try:
        refusal("an exporter that writes the pose, not the rest (forced)",
                "did not write the rest pose", filepath=VOICE)
    finally:
        ops.transfer.exporter_options = real_options

    # no arm found: an armature of one bone.
    fresh()
    bpy.ops.object.armature_add()
    refusal("an armature with no arm", "no right arm found", filepath=VOICE)
    refusal("an armature with no arm, left", "no left arm found", filepath=VOICE, arm="LEFT")
    # Edit mode: poll refuses.
    bpy.ops.object.mode_set(mode="EDIT")
    check(not bpy.ops.intomo.voice_reach.poll(), "poll() refuses in Edit Mode")
    bpy.ops.object.mode_set(mode="OBJECT")


# --- the runs --------------------------------------------------------------------------------

def installed():
    result = bpy.ops.preferences.addon_install(filepath=ZIP)
    check(result == {"FINISHED"}, "addon_install(%s): %s" % (os.path.basename(ZIP), result))
    result = bpy.ops.preferences.addon_enable(module="intomo_blender")
    check(result == {"FINISHED"}, "addon_enable(module='intomo_blender'): %s" % result)
    import addon_utils
    enabled, loaded = addon_utils.check("intomo_blender")
    check(enabled and loaded, "the add-on is enabled and loaded")
    module = sys.modules.get("intomo_blender")
    check(module is not None and os.path.realpath(module.__file__).startswith(
        os.path.realpath(bpy.utils.user_resource("SCRIPTS"))),
          "it runs from the installed copy (%s)" % (module.__file__ if module else None))
    check(hasattr(bpy.types, "VIEW3D_PT_intomo") and bpy.types.VIEW3D_PT_intomo.bl_category == "intomo"
          and bpy.types.VIEW3D_PT_intomo.bl_region_type == "UI",
          "the panel is in the 3-D view's sidebar, tab 'intomo'")
    return module is not None


def main():
    os.makedirs(WORK, exist_ok=True)
    if not installed():
        print("blender_addon: %d checks, %d failed" % (checks["n"], checks["failed"]))
        sys.exit(1)

    set_intomo_preference(INTOMO)
    preferences_checks()
    files = sorted(f for f in os.listdir(CHARACTERS) if f.endswith((".glb", ".gltf", ".vrm")))
    check(len(files) >= 4, "test characters: %s" % files)
    for name in files:
        label = os.path.splitext(name)[0]
        arm = import_character(os.path.join(CHARACTERS, name))
        user_pose(arm)
        bpy.context.scene.intomo.voice = VOICE
        panel_checks(label, fitted=False)
        first_fit = fit_and_follow(label, arm)
        if first_fit is None:
            continue
        first = first_fit.action
        # Fit Again: the same settings, the target now the Empty the first
        # fit added (the panel's); a second take, the first one kept.
        s = bpy.context.scene.intomo
        check(s.has_result and s.target is not None and s.last_r_squared > 0.5
              and s.last_segments >= 1,
              "%s: the panel shows the fit (R\u00b2 %.3f, %d segments, via-points %s), target %s"
              % (label, s.last_r_squared, s.last_segments, s.last_via_points,
                 s.target.name if s.target else None))
        panel_checks(label, fitted=True)
        before = snapshot()
        result = bpy.ops.intomo.fit_again()
        after = snapshot()
        second = arm.animation_data.action
        check(result == {"FINISHED"} and second != first and first.name in bpy.data.actions
              and second.name.startswith(first.name.split(".")[0] + ".")
              and len(after["actions"]) == len(before["actions"]) + 1
              and after["counts"]["objects"] == before["counts"]["objects"],
              "%s: Fit Again adds take %r, keeps %r, adds no object" % (
                  label, second.name, first.name))
        strips = {s.name: s for s in bpy.context.scene.sequence_editor.sequences_all}
        check(strips.get(first.name) is not None and strips[first.name].mute
              and strips.get(second.name) is not None and not strips[second.name].mute,
              "%s: the first take's voice is muted, the second's plays" % label)
        as_importer_plays(label + ", the bones the clip decides", first_fit)

    # A target the user placed, beside the default one, on the Z-up-rooted figure.
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    scene = bpy.context.scene
    cup = bpy.data.objects.new("Cup", None)
    scene.collection.objects.link(cup)
    cup.location = (-0.25, -0.2, 0.95)
    bpy.context.view_layer.update()
    fit = fit_and_follow("RiggedFigure, target object 'Cup'", arm, target_name="Cup")
    if fit is not None:
        as_importer_plays("RiggedFigure, target object 'Cup', the bones the clip decides", fit)

    # The arm's bones named (the panel's bone lists): Mage's hand.r, not the
    # wrist.r intomo would take.
    arm = import_character(os.path.join(CHARACTERS, "Mage.glb"))
    fit = fit_and_follow("Mage, arm bones upperarm.r, lowerarm.r, hand.r", arm,
                         bones=("upperarm.r", "lowerarm.r", "hand.r"))
    if fit is not None:
        as_importer_plays("Mage, arm bones named, the bones the clip decides", fit)

    # The left arm, keyed at 24 a second.
    arm = import_character(os.path.join(CHARACTERS, "debug_robot.vrm"))
    user_pose(arm)
    fit = fit_and_follow("debug_robot, left arm, 24 fps", arm, side="LEFT", fps=24)
    if fit is not None:
        as_importer_plays("debug_robot, left arm, the bones the clip decides", fit)

    # A scaled armature (centimetres: the Z-up root scaled by 100), in Pose Mode,
    # bones in Euler rotation mode, Mixamo names with a colon.
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    root = arm.parent
    root.scale = (100.0, 100.0, 100.0)
    for b in arm.pose.bones:
        b.rotation_mode = "XYZ"
    names = {"arm_joint_R_1": "mixamorig:RightArm", "arm_joint_R_2": "mixamorig:RightForeArm",
             "arm_joint_R_3": "mixamorig:RightHand"}
    for old, new in names.items():
        arm.data.bones[old].name = new
    bpy.context.view_layer.update()
    bpy.ops.object.mode_set(mode="POSE")
    fit = fit_and_follow("RiggedFigure x100, Euler bones, mixamorig names, Pose Mode", arm)
    if fit is not None:
        paths = {fc.data_path for fc in fit.action.fcurves}
        check(any("rotation_euler" in p for p in paths)
              and not any("rotation_quaternion" in p for p in paths),
              "Euler bones are keyed in Euler (%d fcurves)" % len(paths))
        bpy.ops.object.mode_set(mode="OBJECT")
        as_importer_plays("RiggedFigure x100, the bones the clip decides", fit)

    # As an FBX import (Mixamo's) gives it: the armature object turned 90
    # degrees about X and scaled by 0.01, its bones in centimetres; and bones
    # that do not inherit their parent's rotation or scale.
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    fbx_like(arm)
    check(abs(arm.matrix_world.to_scale()[0] - 0.01) < 1e-6
          and arm.data.bones["arm_joint_R_3"].head_local.length > 10.0,
          "FBX-like armature: object scale %.3g, hand bone %.4g units from its origin"
          % (arm.matrix_world.to_scale()[0], arm.data.bones["arm_joint_R_3"].head_local.length))
    arm.data.bones["arm_joint_R_2"].use_inherit_rotation = False
    arm.data.bones["arm_joint_R_3"].inherit_scale = "NONE"
    arm.data.bones["arm_joint_R_1"].use_local_location = False
    bpy.context.view_layer.update()
    user_pose(arm)
    fit = fit_and_follow("RiggedFigure as an FBX import, bones not inheriting rotation or scale", arm)
    if fit is not None:
        as_importer_plays("RiggedFigure as an FBX import, the bones the clip decides", fit)

    # An armature in NLA tweak mode: refused, nothing changed.
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    ad = arm.animation_data
    ad.action = None
    track = ad.nla_tracks[0]
    track.strips[0].select = True
    ad.nla_tracks.active = track
    ad.use_tweak_mode = True
    if check(ad.use_tweak_mode, "an armature put in NLA tweak mode"):
        refusal("an armature in NLA tweak mode", "tweak mode", filepath=VOICE)
    ad.use_tweak_mode = False

    # A hidden armature: refused with a reason, nothing changed.
    arm = import_character(os.path.join(CHARACTERS, "RiggedFigure.glb"))
    arm.hide_set(True)
    refusal("a hidden armature", "cannot be selected", filepath=VOICE)
    arm.hide_set(False)

    # The program from INTOMO, then from PATH (no preference).
    for how in ("INTOMO", "PATH"):
        arm = import_character(os.path.join(CHARACTERS, "EmissionMigration_v0.106.0.vrm"))
        set_intomo_preference("")
        path, env = os.environ.get("PATH", ""), os.environ.pop("INTOMO", None)
        if how == "INTOMO":
            os.environ["INTOMO"] = INTOMO
        else:
            bindir = os.path.join(WORK, "bin")
            os.makedirs(bindir, exist_ok=True)
            link = os.path.join(bindir, "intomo")
            if not os.path.exists(link):
                os.symlink(INTOMO, link)
            os.environ["PATH"] = bindir + os.pathsep + path
        result, error = voice_reach(filepath=VOICE)
        check(result == {"FINISHED"}, "intomo found from %s (%s)" % (how, error or result))
        os.environ["PATH"] = path
        if env is not None:
            os.environ["INTOMO"] = env
        else:
            os.environ.pop("INTOMO", None)

    for name in files:
        whole_body(os.path.splitext(name)[0] + ", every joint keyed",
                   os.path.join(CHARACTERS, name))

    refusals()
    print("blender_addon: %d checks, %d failed" % (checks["n"], checks["failed"]))
    sys.exit(1 if checks["failed"] else 0)


try:
    main()
except SystemExit:
    raise
except BaseException:
    import traceback
    traceback.print_exc()
    print("blender_addon: FAIL: the check itself stopped (above)")
    sys.exit(1)
