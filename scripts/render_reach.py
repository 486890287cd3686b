# Renders a reach clip in Blender (headless, Workbench engine) at 0, 30, 60
# and 100 % of the motion, and a 1x4 contact sheet of the four.
#
# usage: blender -b --factory-startup --python-exit-code 1 --python scripts/render_reach.py -- \
#          CLIP.glb OUT_PREFIX [--report FIT.json] [--animation NAME] [--title TEXT] [--size WxH]
#          [--yaw DEG] [--elevation DEG]
#
# Writes OUT_PREFIX-000.png, -030.png, -060.png, -100.png and OUT_PREFIX-sheet.png.
# scripts/render-reach drives it (it fits the test characters first).
#
# What it does, as a user would in Blender 3.4:
#  - numpy.bool = bool (Debian's Blender 3.4.1 importer needs it with numpy 1.24);
#  - the scene's frame rate set to the clip's key rate before importing
#    (the animation's extras.intomo.fps, else the report's options.fps, else 60), frame start 0;
#  - File > Import > glTF 2.0 with the default options;
#  - the reach made the active action of every object that has it (the
#    importer makes the file's first animation active): nothing else. A clip
#    that does not key a joint shows that joint where Blender leaves it.
# The camera: fixed relative to the body, from the front on the reaching
# side, a three-quarter view 45 deg off the body's forward (--yaw) and 6 deg
# above it (--elevation), at the nearest distance that frames the four poses' bounding box (the
# same camera for all four). Workbench, studio light, one neutral colour, a light
# grey background; the reach's end point (report options.target_m) is a small
# orange sphere. The percentage and the title are printed into each frame. A
# body without meshes (a bare skeleton) is drawn as sticks between its joints.
import json
import math
import os
import sys

import numpy

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
# The numpy workaround, then bpy (scripts/blender_gltf.py).
from blender_gltf import gltf_json, import_at_rate, make_active  # noqa: E402

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

PERCENTS = (0, 30, 60, 100)


def fail(msg):
    print("render_reach: " + msg)
    sys.exit(1)


def to_blender(v):
    """glTF (x, y, z), +Y up, to Blender (x, -z, y)."""
    return Vector((v[0], -v[2], v[1]))


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    opts = {"report": None, "animation": None, "title": None, "size": (400, 500), "elevation": 6.0, "yaw": 45.0}
    pos = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--report", "--animation", "--title", "--size", "--elevation", "--yaw"):
            if i + 1 >= len(argv):
                fail(a + " needs a value")
            v = argv[i + 1]
            if a == "--size":
                w, _, h = v.partition("x")
                try:
                    opts["size"] = (int(w), int(h))
                except ValueError:
                    fail("--size WxH, not " + v)
            elif a in ("--elevation", "--yaw"):
                try:
                    opts[a[2:]] = float(v)
                except ValueError:
                    fail(a + " DEGREES, not " + v)
            else:
                opts[a[2:]] = v
            i += 2
        else:
            pos.append(a)
            i += 1
    if len(pos) != 2:
        fail("usage: blender -b --python render_reach.py -- CLIP.glb OUT_PREFIX [--report FIT.json] "
             "[--animation NAME] [--title TEXT] [--size WxH] [--yaw DEG] [--elevation DEG]")
    opts["clip"], opts["out"] = os.path.abspath(pos[0]), os.path.abspath(pos[1])
    return opts


def world_box(scene, objs):
    lo = Vector((math.inf,) * 3)
    hi = Vector((-math.inf,) * 3)
    deps = bpy.context.evaluated_depsgraph_get()
    for o in objs:
        ev = o.evaluated_get(deps)
        try:
            mesh = ev.to_mesh()
        except RuntimeError:
            continue
        if mesh is None:
            continue
        mw = ev.matrix_world
        for v in mesh.vertices:
            p = mw @ v.co
            lo = Vector(map(min, lo, p))
            hi = Vector(map(max, hi, p))
        ev.to_mesh_clear()
    return lo, hi


def main():
    opts = parse_args()
    report = {}
    if opts["report"]:
        with open(opts["report"]) as f:
            report = json.load(f)
    character = report.get("character") or {}
    anim_name = opts["animation"] or character.get("animation") or "Reach"
    doc = gltf_json(opts["clip"])
    anims = [a for a in doc.get("animations", []) if a.get("name") == anim_name]
    if len(anims) != 1:
        fail("%s: %d animations named %r" % (opts["clip"], len(anims), anim_name))
    extras = (anims[0].get("extras") or {}).get("intomo") or anims[0].get("extras") or {}
    fps = extras.get("fps") or (report.get("options") or {}).get("fps") or 60
    fps = int(round(fps))
    # The motion's length: the animation's last key time.
    last = 0.0
    for s in anims[0]["samplers"]:
        acc = doc["accessors"][s["input"]]
        last = max(last, float((acc.get("max") or [0])[0]))
    frame_end = last * fps

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if import_at_rate(opts["clip"], fps) != {"FINISHED"}:
        fail("%s: import failed" % opts["clip"])
    scene.frame_start = 0
    scene.frame_end = max(1, math.ceil(frame_end - 1e-6))
    if make_active(scene, anim_name) == 0:
        fail("%s: no object plays %r after the import" % (opts["clip"], anim_name))

    # The body: the hierarchy that holds the reaching arm.
    arm_names = [n for n in ((character.get("arm") or {}).get(k) for k in ("upper", "forearm", "hand")) if n]
    if not arm_names and "Shoulder" in scene.objects:
        arm_names = ["Shoulder"]
    body_root = None
    for o in scene.objects:
        if o.name in arm_names or (o.type == "ARMATURE" and any(n in o.pose.bones for n in arm_names)):
            body_root = o
            while body_root.parent is not None:
                body_root = body_root.parent
            break

    def in_body(o):
        while o is not None:
            if o == body_root:
                return True
            o = o.parent
        return False

    meshes = [o for o in scene.objects if o.type == "MESH" and not o.name.startswith("intomo ")]
    # A bare skeleton (no mesh in the body's hierarchy): drawn as sticks
    # between its joints, rebuilt at each frame; the file's other meshes hidden.
    sticks = body_root is not None and not any(in_body(o) for o in meshes) and body_root.type != "ARMATURE"
    joints = []
    if sticks:
        for o in meshes:
            o.hide_render = True
        joints = [o for o in scene.objects if o.type == "EMPTY" and in_body(o)]
        meshes = []
    if not meshes and not sticks:
        fail("%s: nothing to draw (no mesh)" % opts["clip"])

    up = to_blender(character.get("up") or [0, 1, 0]).normalized()
    fwd = to_blender(character.get("forward") or [0, 0, 1])
    fwd = (fwd - up * fwd.dot(up)).normalized()
    left = up.cross(fwd)  # the character's left (facing fwd)
    side = (character.get("arm") or {}).get("side") or "right"
    out = -left if side == "right" else left

    # The frames and the box that holds the body in all of them.
    frames = [p / 100.0 * frame_end for p in PERCENTS]

    def goto(frame):
        whole = math.floor(frame + 1e-9)
        scene.frame_set(whole, subframe=frame - whole)

    def build_sticks(radius):
        """A mesh of cylinders from each joint to its parent joint, now."""
        import bmesh
        old = bpy.data.objects.get("render sticks")
        if old is not None:
            bpy.data.objects.remove(old, do_unlink=True)
        bm = bmesh.new()
        from mathutils import Matrix
        for o in joints:
            p = o.parent
            if p is None or p not in joints:
                continue
            a, b = p.matrix_world.translation, o.matrix_world.translation
            d = b - a
            if d.length < 1e-9:
                continue
            rot = d.to_track_quat("Z", "Y").to_matrix().to_4x4()
            m = Matrix.Translation((a + b) / 2) @ rot
            bmesh.ops.create_cone(bm, cap_ends=True, segments=10, radius1=radius, radius2=radius * 0.8,
                                  depth=d.length, matrix=m)
            bmesh.ops.create_uvsphere(bm, u_segments=10, v_segments=6, radius=radius * 1.3,
                                      matrix=Matrix.Translation(b))
        me = bpy.data.meshes.new("render sticks")
        bm.to_mesh(me)
        bm.free()
        ob = bpy.data.objects.new("render sticks", me)
        scene.collection.objects.link(ob)
        ob.color = (0.78, 0.78, 0.76, 1.0)
        return ob

    lo = Vector((math.inf,) * 3)
    hi = Vector((-math.inf,) * 3)
    for fr in frames:
        goto(fr)
        if sticks:
            pts = [o.matrix_world.translation for o in joints]
            a = Vector((min(p[k] for p in pts) for k in range(3)))
            b = Vector((max(p[k] for p in pts) for k in range(3)))
        else:
            a, b = world_box(scene, meshes)
        lo = Vector(map(min, lo, a))
        hi = Vector(map(max, hi, b))
    if not all(math.isfinite(x) for x in (*lo, *hi)):
        fail("%s: no vertices to frame" % opts["clip"])
    height = (hi - lo).dot(up) if (hi - lo).dot(up) > 0 else (hi - lo).length

    # The target marker.
    target = (report.get("options") or {}).get("target_m")
    if character.get("cup_m"):
        target = character["cup_m"]
    if target:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.012 * height, location=to_blender(target))
        marker = bpy.context.active_object
        marker.name = "render target"
        marker.color = (1.0, 0.45, 0.1, 1.0)

    # Camera: three-quarter front, on the reaching side, slightly above.
    centre = (lo + hi) / 2
    radius = (hi - lo).length / 2
    yaw = math.radians(opts["yaw"])
    pitch = math.radians(opts["elevation"])
    horiz = (fwd * math.cos(yaw) + out * math.sin(yaw)).normalized()
    view = (horiz * math.cos(pitch) + up * math.sin(pitch)).normalized()
    cam_data = bpy.data.cameras.new("render camera")
    cam_data.lens = 50
    cam_data.sensor_fit = "VERTICAL"
    w, h = opts["size"]
    fov = 2 * math.atan(cam_data.sensor_height / 2 / cam_data.lens)
    # The nearest distance at which the box's eight corners fit the frame
    # (86 % of it, the body a little above the middle: the caption is below).
    right = view.cross(up).normalized()
    cam_up = right.cross(view).normalized()
    ty = math.tan(fov / 2) * 0.86
    tx = ty * w / h
    aim = centre - cam_up * (0.05 * height)
    distance = 0.0
    for k in range(8):
        c = Vector((hi.x if k & 1 else lo.x, hi.y if k & 2 else lo.y, hi.z if k & 4 else lo.z)) - aim
        distance = max(distance, c.dot(view) + abs(c.dot(right)) / tx, c.dot(view) + abs(c.dot(cam_up)) / ty)
    distance = max(distance, radius * 0.5)
    centre = aim
    cam = bpy.data.objects.new("render camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = centre + view * distance
    cam.rotation_euler = (-view).to_track_quat("-Z", "Y").to_euler()
    cam_data.clip_start = distance / 100
    cam_data.clip_end = distance * 10
    scene.camera = cam

    # A caption in the frame: a text object in front of the camera.
    txt_data = bpy.data.curves.new("render caption", "FONT")
    txt = bpy.data.objects.new("render caption", txt_data)
    scene.collection.objects.link(txt)
    txt.parent = cam
    half_h = math.tan(fov / 2) * cam_data.clip_start * 5
    txt.location = (-half_h * w / h * 0.94, -half_h * 0.92, -cam_data.clip_start * 5)
    txt_data.size = half_h * 0.075
    txt.color = (0.1, 0.1, 0.12, 1.0)

    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "OBJECT"
    shading.show_cavity = True
    shading.show_shadows = True
    shading.shadow_intensity = 0.25
    shading.show_object_outline = True
    for o in meshes:
        o.color = (0.78, 0.78, 0.76, 1.0)
    scene.display.render_aa = "8"
    world = bpy.data.worlds.new("render world")
    scene.world = world
    world.color = (0.93, 0.93, 0.93)
    shading.background_type = "WORLD"
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 100
    scene.view_settings.view_transform = "Standard"

    title = opts["title"] or os.path.basename(opts["clip"])
    files = []
    for p, fr in zip(PERCENTS, frames):
        goto(fr)
        if sticks:
            build_sticks(0.012 * height)
        txt_data.body = "%s  %d %%  (%.2f s)" % (title, p, fr / fps)
        path = "%s-%03d.png" % (opts["out"], p)
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        files.append(path)
        print("render_reach: wrote %s (frame %.2f)" % (path, fr))

    # The contact sheet: the four side by side.
    imgs = [bpy.data.images.load(f) for f in files]
    arrays = []
    for im in imgs:
        a = numpy.array(im.pixels[:], dtype=numpy.float32).reshape(im.size[1], im.size[0], im.channels)
        arrays.append(a[:, :, :4] if a.shape[2] >= 4 else numpy.dstack([a, numpy.ones(a.shape[:2])]))
    gap = numpy.ones((h, 4, 4), dtype=numpy.float32)
    parts = []
    for k, a in enumerate(arrays):
        if k:
            parts.append(gap)
        parts.append(a)
    sheet = numpy.concatenate(parts, axis=1)
    out_img = bpy.data.images.new("sheet", sheet.shape[1], sheet.shape[0], alpha=False)
    out_img.pixels[:] = sheet.ravel()
    out_img.save_render("%s-sheet.png" % opts["out"], scene=scene)
    print("render_reach: wrote %s-sheet.png" % opts["out"])


main()
