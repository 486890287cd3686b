// A character's clip played in three.js inside node (GLTFLoader +
// AnimationMixer, no browser), and what the reach checks need of it: the
// body's joints by role, its rest height, its posed surface (skinned
// vertices, else the meshes under its joints, else capsules around its
// bones) and the reaching hand's point, direction and tip.
//
// Used by reach_checks.mjs (the checks) and make_reach_clips.mjs (reference
// and deliberately bad clips that test the checks). docs/reach-checks.md
// says how each thing is found and measured.
//
// Vectors are plain [x, y, z] arrays in the scene's world frame (the file's
// units); node indices are glTF node indices.

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { parseGlb, packGlb, quatMul } from './gltf_edit.mjs';
import { playOnce, poseAt } from './play.js';

// ---------------------------------------------------------------- vectors

export const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
export const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const scale = (a, k) => [a[0] * k, a[1] * k, a[2] * k];
export const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const norm = (a) => Math.hypot(a[0], a[1], a[2]);
export const dist = (a, b) => norm(sub(a, b));
export const unit = (a) => { const n = norm(a); return n > 0 ? scale(a, 1 / n) : [0, 0, 0]; };
export const mean = (ps) => scale(ps.reduce((s, p) => add(s, p), [0, 0, 0]), 1 / ps.length);
export const DEG = 180 / Math.PI;
// Angle between two vectors, degrees (NaN when one is zero).
export function angleDeg(a, b) {
  const na = norm(a), nb = norm(b);
  if (!(na > 0 && nb > 0)) return NaN;
  const c = dot(a, b) / (na * nb);
  // atan2 form: accurate near 0 and 180 degrees.
  return Math.atan2(norm(cross(a, b)) / (na * nb), c) * DEG;
}
// Angle of the rotation between two unit quaternions [x, y, z, w], degrees.
export function quatAngleDeg(a, b) {
  const d = Math.abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
  return 2 * Math.acos(Math.min(1, d)) * DEG;
}
// Rotates vector v by unit quaternion q.
export function quatRotate(q, v) {
  const [x, y, z, w] = q;
  const t = scale(cross([x, y, z], v), 2);
  return add(add(v, scale(t, w)), cross([x, y, z], t));
}
export const quatConj = (q) => [-q[0], -q[1], -q[2], q[3]];

// ---------------------------------------------------------------- loading

// {json, bin} of a .glb/.vrm or a .gltf (its buffers, files or data: URIs,
// merged into one BIN in order).
export function readGltfDoc(file) {
  const bytes = readFileSync(file);
  if (bytes.length >= 4 && bytes.readUInt32LE(0) === 0x46546c67) return parseGlb(bytes, file);
  let json;
  try { json = JSON.parse(bytes.toString('utf8')); } catch (err) { throw new Error(`${file}: neither GLB nor glTF JSON`); }
  const parts = [];
  const offsets = [];
  let at = 0;
  for (const [i, b] of (json.buffers || []).entries()) {
    let data;
    if (!b.uri) throw new Error(`${file}: buffer ${i} has no uri`);
    const m = /^data:[^;,]*;base64,(.*)$/s.exec(b.uri);
    if (m) data = Buffer.from(m[1], 'base64');
    else data = readFileSync(path.resolve(path.dirname(file), decodeURIComponent(b.uri)));
    const padded = Buffer.concat([data, Buffer.alloc((4 - (data.length % 4)) % 4)]);
    offsets.push(at);
    parts.push(padded);
    at += padded.length;
  }
  for (const v of json.bufferViews || []) {
    v.byteOffset = (v.byteOffset || 0) + offsets[v.buffer];
    v.buffer = 0;
  }
  const bin = parts.length ? Buffer.concat(parts) : null;
  if (bin) json.buffers = [{ byteLength: bin.length }];
  return { json, bin };
}

// The document without what node's three.js cannot load and the checks do
// not need: images, textures, samplers and the materials' references to them.
function withoutTextures(doc) {
  const json = structuredClone(doc.json);
  delete json.images;
  delete json.textures;
  delete json.samplers;
  if (json.materials) json.materials = json.materials.map((m) => ({ name: m.name, doubleSided: m.doubleSided }));
  const keep = (list) => (list || []).filter((e) => !/texture|materials_/i.test(e));
  if (json.extensionsRequired) json.extensionsRequired = keep(json.extensionsRequired);
  if (json.extensionsUsed) json.extensionsUsed = keep(json.extensionsUsed);
  for (const bad of ['KHR_draco_mesh_compression', 'EXT_meshopt_compression']) {
    if ((json.extensionsRequired || []).includes(bad)) throw new Error(`compressed meshes (${bad}) are not supported by the checker`);
  }
  return { json, bin: doc.bin };
}

export function parentsOf(json) {
  const parent = new Array((json.nodes || []).length).fill(-1);
  (json.nodes || []).forEach((n, i) => (n.children || []).forEach((c) => { parent[c] = i; }));
  return parent;
}

export function subtreeOf(json, root) {
  const out = new Set();
  const visit = (i) => { out.add(i); for (const c of json.nodes[i].children || []) visit(c); };
  if (root >= 0) visit(root);
  return out;
}

function ancestorsOf(parent, i) {
  const out = [];
  for (let p = parent[i]; p >= 0; p = parent[p]) out.push(p);
  return out;
}

function lca(parent, a, b) {
  const up = new Set([a, ...ancestorsOf(parent, a)]);
  for (let p = b; p >= 0; p = parent[p]) if (up.has(p)) return p;
  return -1;
}

// Loads a clip (or a character) into three.js. Returns a Body.
export async function loadBody(file) {
  const doc = readGltfDoc(file);
  if (!doc.json.nodes || !doc.json.nodes.length) throw new Error(`${file}: no nodes`);
  const bytes = packGlb(withoutTextures(doc));
  const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  let gltf;
  try {
    gltf = await new GLTFLoader().parseAsync(ab, '');
  } catch (err) {
    throw new Error(`${file}: three.js GLTFLoader: ${err.message}`);
  }
  return new Body(file, doc, gltf);
}

// ---------------------------------------------------------------- the body

export class Body {
  constructor(file, doc, gltf) {
    this.file = file;
    this.doc = doc;
    this.json = doc.json;
    this.gltf = gltf;
    this.scene = new THREE.Scene();
    this.scene.add(gltf.scene);
    const n = this.json.nodes.length;
    this.byIndex = new Array(n).fill(null);
    gltf.scene.traverse((o) => {
      const a = gltf.parser.associations.get(o);
      if (a && Number.isInteger(a.nodes) && !this.byIndex[a.nodes]) this.byIndex[a.nodes] = o;
    });
    this.indexOf = new Map();
    this.byIndex.forEach((o, i) => { if (o) this.indexOf.set(o, i); });
    this.parent = parentsOf(this.json);
    this.scene.updateMatrixWorld(true);
    this.skinnedMeshes = [];
    gltf.scene.traverse((o) => { if (o.isSkinnedMesh) this.skinnedMeshes.push(o); });
    this.skinJoints = new Set((this.json.skins || []).flatMap((s) => s.joints));
    this.restPos = this.positions();
    this.restQuat = this.worldQuats();
    this.mixer = null;
    this.action = null;
    this.clip = null;
  }

  // World positions of all nodes in the current pose (null: not in the scene).
  positions() {
    const v = new THREE.Vector3();
    return this.byIndex.map((o) => (o ? o.getWorldPosition(v).toArray() : null));
  }

  worldQuats() {
    const q = new THREE.Quaternion();
    return this.byIndex.map((o) => (o ? o.getWorldQuaternion(q).toArray() : null));
  }

  localQuats() {
    return this.byIndex.map((o) => (o ? o.quaternion.toArray() : null));
  }

  animations() {
    return this.gltf.animations.map((a) => a.name);
  }

  // Plays the animation of that name alone, once, holding its last pose.
  play(name) {
    const clip = this.gltf.animations.find((a) => a.name === name);
    if (!clip) {
      const all = this.animations();
      const list = all.length > 8 ? `${all.slice(0, 8).join(', ')}, ... (${all.length} in all)` : (all.join(', ') || 'none');
      throw new Error(`${this.file}: no animation named "${name}" (three.js finds: ${list})`);
    }
    ({ mixer: this.mixer, action: this.action } = playOnce(this.gltf.scene, clip));
    this.clip = clip;
    const times = new Set();
    for (const t of clip.tracks) for (const x of t.times) times.add(x);
    this.keyTimes = [...times].sort((a, b) => a - b);
    // The nodes the animation drives.
    this.animated = new Set();
    const anim = (this.json.animations || []).find((a, i) => (a.name || `animation_${i}`) === name);
    if (anim) for (const c of anim.channels) if (Number.isInteger(c.target.node)) this.animated.add(c.target.node);
    return clip.duration;
  }

  pose(t) {
    poseAt(this, this.scene, t);
  }

  restPose() {
    if (this.action) { this.action.stop(); this.mixer.update(0); }
    // No action: the nodes as loaded. three.js keeps the values it last
    // wrote, so restore them from the file.
    this.byIndex.forEach((o, i) => {
      if (!o) return;
      const nd = this.json.nodes[i];
      if (nd.matrix) return;
      o.position.fromArray(nd.translation || [0, 0, 0]);
      o.quaternion.fromArray(nd.rotation || [0, 0, 0, 1]);
      o.scale.fromArray(nd.scale || [1, 1, 1]);
    });
    this.scene.updateMatrixWorld(true);
    if (this.action) this.action.play();
  }
}

// ---------------------------------------------------------------- names

const SIDE = { r: 'right', right: 'right', rt: 'right', l: 'left', left: 'left', lt: 'left' };
const PREFIX = /^(mixamorig\d*|character\d*|def|org|j|bip\d*|cc|base|b|rig|skeleton|armature)$/;
const HELPER = /ik|slot|socket|twist|roll|control|ctrl|pole|target|helper|attach|weapon|prop|nub|end|mch|dummy|null|marker|ref/;
const FINGER = ['thumb', 'index', 'middle', 'ring', 'pinky', 'little', 'finger'];
// Role words, as token sets (order-free); the VRM bone name without side.
const SIDED = [
  ['UpperArm', ['arm', 'upper arm', 'upperarm', 'uparm', 'up arm']],
  ['LowerArm', ['forearm', 'fore arm', 'lower arm', 'lowerarm', 'elbow', 'lowarm', 'low arm']],
  ['Hand', ['hand', 'wrist']],
  ['Shoulder', ['shoulder', 'clavicle', 'collar', 'collarbone', 'clav']],
  ['UpperLeg', ['upleg', 'up leg', 'upper leg', 'upperleg', 'thigh', 'hip']],
  ['LowerLeg', ['leg', 'lower leg', 'lowerleg', 'shin', 'calf', 'knee', 'lowleg']],
  ['Foot', ['foot', 'ankle']],
  ['Toes', ['toe', 'toes', 'toebase', 'toe base', 'ball']],
];
const UNSIDED = [
  ['hips', ['hips', 'pelvis', 'hip']],
  ['neck', ['neck']],
  ['head', ['head']],
];
const key = (tokens) => [...tokens].sort().join(' ');
const SIDED_KEYS = new Map(SIDED.flatMap(([role, ws]) => ws.map((w) => [key(w.split(' ')), role])));
const UNSIDED_KEYS = new Map(UNSIDED.flatMap(([role, ws]) => ws.map((w) => [key(w.split(' ')), role])));

// The words of a joint name: namespace and rig prefixes dropped, camelCase
// and separators split, lower case; digits kept apart.
export function nameTokens(name) {
  let s = String(name || '');
  s = s.slice(s.lastIndexOf(':') + 1);
  s = s.replace(/^mixamorig\d*_?/i, '');
  s = s.replace(/([a-z])([A-Z])/g, '$1 $2').replace(/([A-Z]+)([A-Z][a-z])/g, '$1 $2');
  s = s.replace(/([A-Za-z])(\d)/g, '$1 $2').replace(/(\d)([A-Za-z])/g, '$1 $2');
  const tokens = s.toLowerCase().split(/[^a-z0-9]+/).filter(Boolean);
  while (tokens.length > 1 && PREFIX.test(tokens[0])) tokens.shift();
  return tokens;
}

// {role, side, finger} a name reads as, or null.
export function roleOfName(name) {
  const tokens = nameTokens(name);
  let side = null;
  const words = [];
  for (const t of tokens) {
    if (SIDE[t] && side === null) side = SIDE[t];
    else if (!/^\d+$/.test(t)) words.push(t);
  }
  if (words.some((w) => HELPER.test(w) && !FINGER.includes(w))) return null;
  const finger = words.find((w) => FINGER.includes(w));
  if (finger) return side ? { role: 'Finger', side, finger: finger === 'pinky' ? 'little' : finger } : null;
  const k = key(words);
  if (side && SIDED_KEYS.has(k)) return { role: SIDED_KEYS.get(k), side };
  if (!side) {
    if (UNSIDED_KEYS.has(k)) return { role: UNSIDED_KEYS.get(k), side: null };
    if (words.length === 1 && (words[0] === 'spine' || words[0] === 'chest')) return { role: words[0], side: null };
  }
  return null;
}

// ---------------------------------------------------------------- roles

const VRM_FINGERS = ['Thumb', 'Index', 'Middle', 'Ring', 'Little'];

// VRM humanoid bones: {boneName: node}.
function vrmBones(json) {
  const out = {};
  const v1 = json.extensions && json.extensions.VRMC_vrm && json.extensions.VRMC_vrm.humanoid;
  if (v1 && v1.humanBones) for (const [b, v] of Object.entries(v1.humanBones)) if (v && Number.isInteger(v.node)) out[b] = v.node;
  const v0 = json.extensions && json.extensions.VRM && json.extensions.VRM.humanoid;
  if (v0 && Array.isArray(v0.humanBones)) for (const b of v0.humanBones) if (b && b.bone && Number.isInteger(b.node)) out[b.bone] = b.node;
  return out;
}

// Role maps a report may carry: report.character.<body|joints|roles|skeleton>
// as {roleName: node index | node name | {node, name}}; role names are VRM
// humanoid bone names (hips, head, leftUpperArm, ...), case-free.
function reportBones(json, character) {
  const out = {};
  if (!character) return out;
  const byName = new Map(json.nodes.map((n, i) => [n.name, i]));
  // intomo's own schema (docs/clip.md): body {hips, spine: [...], neck,
  // head, right|left: {clavicle, upper_arm, forearm, hand, ...}} by name.
  // Its finger and fingertip are not read: the checks find their own.
  const b = character.body;
  if (b && typeof b === 'object' && (b.right || b.left)) {
    const node = (v) => (typeof v === 'string' && byName.has(v) ? byName.get(v) : (Number.isInteger(v) ? v : null));
    const put = (role, v) => { const n = node(v); if (n !== null && n >= 0 && n < json.nodes.length) out[role] = n; };
    put('hips', b.hips); put('neck', b.neck); put('head', b.head);
    if (Array.isArray(b.spine) && b.spine.length) { put('spine', b.spine[0]); put('chest', b.spine[b.spine.length - 1]); }
    for (const side of ['left', 'right']) {
      const a = b[side];
      if (!a || typeof a !== 'object') continue;
      put(`${side}Shoulder`, a.clavicle); put(`${side}UpperArm`, a.upper_arm); put(`${side}LowerArm`, a.forearm); put(`${side}Hand`, a.hand);
    }
    return out;
  }
  for (const k of ['body', 'joints', 'roles', 'skeleton', 'body_nodes', 'bones', 'humanoid']) {
    const m = character[k];
    if (!m || typeof m !== 'object' || Array.isArray(m)) continue;
    for (const [role, v] of Object.entries(m)) {
      let node = null;
      if (Number.isInteger(v)) node = v;
      else if (typeof v === 'string' && byName.has(v)) node = byName.get(v);
      else if (v && typeof v === 'object') {
        if (Number.isInteger(v.node)) node = v.node;
        else if (typeof v.name === 'string' && byName.has(v.name)) node = byName.get(v.name);
      }
      if (node !== null && node >= 0 && node < json.nodes.length) out[role] = node;
    }
  }
  return out;
}

const CANON = new Map();
for (const s of ['left', 'right']) {
  for (const r of ['Shoulder', 'UpperArm', 'LowerArm', 'Hand', 'UpperLeg', 'LowerLeg', 'Foot', 'Toes']) CANON.set(`${s}${r}`.toLowerCase(), `${s}${r}`);
}
for (const r of ['hips', 'spine', 'chest', 'upperChest', 'neck', 'head']) CANON.set(r.toLowerCase(), r);
const canon = (role) => CANON.get(String(role).replace(/[^a-zA-Z]/g, '').toLowerCase()) || null;

// Finds the body's joints by role. opts: {report (the fit report), up,
// forward, overrides: {role: node name}}. Returns {roles: {role: node},
// sources: {role: how}, side, other, fingers: {tipOf, baseOf, ...}, up,
// forward, warnings}.
export function findRoles(body, opts = {}) {
  const json = body.json;
  const report = opts.report || null;
  const character = report && report.character;
  const parent = body.parent;
  const P = body.restPos;
  const roles = {};
  const sources = {};
  const warnings = [];
  const set = (role, node, how) => {
    if (node === null || node === undefined || node < 0) return;
    if (roles[role] === undefined) { roles[role] = node; sources[role] = how; }
  };
  const byName = new Map(json.nodes.map((n, i) => [n.name, i]));
  for (const [role, name] of Object.entries(opts.overrides || {})) {
    const c = canon(role);
    if (!c) throw new Error(`--roles: unknown role ${role}`);
    if (!byName.has(name)) throw new Error(`--roles: no node named ${name}`);
    set(c, byName.get(name), '--roles');
  }

  // The reaching arm: the report's.
  let side = (character && character.arm && character.arm.side) || opts.side || 'right';
  if (side !== 'left' && side !== 'right') side = 'right';
  const S = side === 'right' ? 'right' : 'left';
  const O = side === 'right' ? 'left' : 'right';
  if (character && character.arm_nodes) {
    const an = character.arm_nodes;
    set(`${S}UpperArm`, an.upper, 'report arm_nodes');
    set(`${S}LowerArm`, an.forearm, 'report arm_nodes');
    if (Number.isInteger(an.hand)) set(`${S}Hand`, an.hand, 'report arm_nodes');
  }
  for (const [role, node] of Object.entries(reportBones(json, character))) {
    const c = canon(role);
    if (c) set(c, node, 'report body');
  }
  const vrm = vrmBones(json);
  for (const [bone, node] of Object.entries(vrm)) { const c = canon(bone); if (c) set(c, node, 'VRM humanoid'); }

  // Names. Candidates: the skin's joints when there is a skin, else every
  // node; a node without a mesh beats one with (a mesh under a joint is
  // drawn, not posed), the one nearer the root beats a deeper one (wrist
  // above hand).
  const depth = (i) => ancestorsOf(parent, i).length;
  // Without a skin, a mesh node that hangs, childless, from a bare node is
  // that node's drawing (debug_robot's Hand.R box under hand.R), not a joint.
  const drawing = (i) => json.nodes[i].mesh !== undefined && !(json.nodes[i].children || []).length
    && parent[i] >= 0 && json.nodes[parent[i]].mesh === undefined;
  const candidates = json.nodes.map((_, i) => i).filter((i) => P[i] && (body.skinJoints.size ? body.skinJoints.has(i) : !drawing(i)));
  const byRole = new Map();
  for (const i of candidates) {
    const r = roleOfName(json.nodes[i].name);
    if (!r || r.role === 'Finger') continue;
    const role = r.side ? `${r.side}${r.role}` : r.role;
    if (!byRole.has(role)) byRole.set(role, []);
    byRole.get(role).push(i);
  }
  for (const [role, list] of byRole) {
    list.sort((a, b) => (json.nodes[a].mesh !== undefined) - (json.nodes[b].mesh !== undefined) || depth(a) - depth(b) || a - b);
    if (role === 'spine' || role === 'chest') continue;
    set(role, list[0], 'names');
  }

  // The built-in figure before issue 20 (no report.character; Shoulder >
  // Elbow > Wrist): its only arm.
  if (!character && roles[`${S}UpperArm`] === undefined && byName.has('Shoulder') && byName.has('Elbow') && byName.has('Wrist')) {
    set(`${S}UpperArm`, byName.get('Shoulder'), 'built-in figure names');
    set(`${S}LowerArm`, byName.get('Elbow'), 'built-in figure names');
    set(`${S}Hand`, byName.get('Wrist'), 'built-in figure names');
  }

  const up = unit((character && character.up) || opts.up || [0, 1, 0]);
  let forward = (character && character.forward) || opts.forward || null;
  if (!forward) forward = json.extensions && json.extensions.VRM ? [0, 0, -1] : [0, 0, 1];
  forward = unit(sub(forward, scale(up, dot(forward, up))));
  // The character's left: up x forward (facing +Z with +Y up, its left is +X).
  const leftward = cross(up, forward);
  const lateral = (p) => dot(p, leftward);

  const U = roles[`${S}UpperArm`], F = roles[`${S}LowerArm`];
  if (U === undefined || F === undefined) {
    return { roles, sources, side: S, other: O, up, forward, warnings: [...warnings, 'no reaching arm (upper arm, forearm) found'] };
  }
  // The reaching hand when the report names none: the forearm's only child
  // joint; with several, the one whose subtree holds fingers; else none
  // (the hand point is then the middle of the forearm's child joints).
  const jointKids = (i) => (json.nodes[i].children || []).filter((c) => P[c] && (!body.skinJoints.size || body.skinJoints.has(c)) && !isHelper(json, c));
  if (roles[`${S}Hand`] === undefined) {
    const kids = jointKids(F).filter((c) => json.nodes[c].mesh === undefined || !body.skinJoints.size);
    const boneKids = kids.filter((c) => json.nodes[c].mesh === undefined);
    if (boneKids.length === 1) set(`${S}Hand`, boneKids[0], 'the forearm\'s only child joint');
    else if (boneKids.length > 1) {
      const withFingers = boneKids.filter((c) => [...subtreeOf(json, c)].some((d) => d !== c && (roleOfName(json.nodes[d].name) || {}).role === 'Finger'));
      if (withFingers.length === 1) set(`${S}Hand`, withFingers[0], 'the forearm\'s child whose subtree holds the fingers');
    }
  }

  // The mirror of a rest point across the body's midplane (through the
  // upper arms' LCA, or the reaching shoulder's side).
  const mirror = (p, mid) => sub(p, scale(leftward, 2 * (lateral(p) - mid)));
  const L = dist(P[U], P[F]);
  const nearest = (p, exclude, within, filter = () => true) => {
    let best = -1, bd = within;
    candidates.forEach((i) => {
      if (exclude.has(i) || !filter(i)) return;
      const d = dist(P[i], p);
      if (d < bd) { bd = d; best = i; }
    });
    return best;
  };
  const reachSet = subtreeOf(json, U);
  // The other arm by mirror when names did not give it.
  let mid = null;
  const hipsGuess = roles.hips !== undefined ? roles.hips : -1;
  if (roles[`${O}UpperArm`] !== undefined) mid = (lateral(P[U]) + lateral(P[roles[`${O}UpperArm`]])) / 2;
  else if (hipsGuess >= 0) mid = lateral(P[hipsGuess]);
  else {
    // The ancestor of the upper arm nearest the midline: the body's axis.
    const anc = ancestorsOf(parent, U).filter((a) => P[a]);
    mid = anc.length ? lateral(P[anc.reduce((b, a) => (Math.abs(lateral(P[a]) - lateral(P[U])) > Math.abs(lateral(P[b]) - lateral(P[U])) ? a : b))]) : 0;
  }
  if (roles[`${O}UpperArm`] === undefined) {
    const u = nearest(mirror(P[U], mid), reachSet, 0.15 * L);
    if (u >= 0) {
      set(`${O}UpperArm`, u, 'mirror of the reaching arm');
    }
  }
  // The other arm's next joints: as deep below as the reaching arm's, the
  // bone as long (the rest rotations may differ), the mirror position breaking ties.
  const candSet = new Set(candidates);
  const likeChild = (from, refParent, refChild) => {
    const off = depth(refChild) - depth(refParent);
    const len = dist(P[refParent], P[refChild]);
    const pool = [...subtreeOf(json, from)].filter((i) => candSet.has(i) && depth(i) === depth(from) + off && !isHelper(json, i));
    if (!pool.length) return -1;
    const score = (i) => [Math.abs(dist(P[from], P[i]) - len) > 0.05 * len ? 1 : 0, dist(P[i], mirror(P[refChild], mid))];
    return pool.sort((x, y) => { const a = score(x), b = score(y); return a[0] - b[0] || a[1] - b[1]; })[0];
  };
  const Ou = roles[`${O}UpperArm`];
  if (Ou !== undefined) {
    if (roles[`${O}LowerArm`] === undefined) set(`${O}LowerArm`, likeChild(Ou, U, F), 'like the reaching arm\'s');
    const Hs = roles[`${S}Hand`];
    if (roles[`${O}Hand`] === undefined && Hs !== undefined && roles[`${O}LowerArm`] !== undefined) {
      set(`${O}Hand`, likeChild(roles[`${O}LowerArm`], F, Hs), 'like the reaching arm\'s');
    }
  }

  // The chest: where the two arms meet; the hips: the first ancestor of the
  // chest (or the chest) with two child chains that reach the feet.
  const Ou2 = roles[`${O}UpperArm`];
  const ys = candidates.map((i) => dot(P[i], up));
  const floor = Math.min(...ys), top = Math.max(...ys);
  const reachesLow = (i) => [...subtreeOf(json, i)].some((d) => P[d] && dot(P[d], up) < floor + 0.25 * (top - floor));
  let chest = Ou2 !== undefined ? lca(parent, U, Ou2) : parent[roles[`${S}Shoulder`] !== undefined ? roles[`${S}Shoulder`] : U];
  if (roles.chest === undefined && roles.upperChest === undefined && chest >= 0) set('chest', chest, 'where the arms meet');
  if (roles.hips === undefined && chest >= 0) {
    for (let a = chest; a >= 0; a = parent[a]) {
      const legs = (json.nodes[a].children || []).filter((c) => P[c] && !subtreeOf(json, c).has(chest) && reachesLow(c) && json.nodes[c].mesh === undefined && !isHelper(json, c));
      if (legs.length >= 2) { set('hips', a, 'the ancestor of the chest the legs hang from'); break; }
    }
  }
  const hips = roles.hips;
  // Legs: each side's chain from the hips down (the child of the hips whose
  // subtree goes lowest on that side), joint by joint.
  if (hips !== undefined) {
    const chestPath = chest >= 0 ? new Set([chest, ...ancestorsOf(parent, chest)]) : new Set();
    const legRoots = (json.nodes[hips].children || []).filter((c) => P[c] && !chestPath.has(c) && reachesLow(c) && json.nodes[c].mesh === undefined && !isHelper(json, c));
    for (const s of ['left', 'right']) {
      if (roles[`${s}UpperLeg`] !== undefined) continue;
      const sign = s === 'left' ? 1 : -1;
      const mine = legRoots.filter((c) => sign * (lateral(P[c]) - lateral(P[hips])) > 0);
      if (mine.length) {
        const thigh = mine.reduce((b, c) => (lowest(c) < lowest(b) ? c : b));
        set(`${s}UpperLeg`, thigh, 'the hips\' child chain down that side');
      }
    }
    for (const s of ['left', 'right']) {
      const thigh = roles[`${s}UpperLeg`];
      if (thigh === undefined) continue;
      const next = (i) => {
        const kids = (json.nodes[i].children || []).filter((c) => P[c] && json.nodes[c].mesh === undefined && !isHelper(json, c));
        return kids.length ? kids.reduce((b, c) => (lowest(c) < lowest(b) ? c : b)) : -1;
      };
      if (roles[`${s}LowerLeg`] === undefined) set(`${s}LowerLeg`, next(thigh), 'the next joint down the leg');
      if (roles[`${s}LowerLeg`] !== undefined && roles[`${s}Foot`] === undefined) set(`${s}Foot`, next(roles[`${s}LowerLeg`]), 'the next joint down the leg');
    }
  }
  function lowest(i) {
    let m = Infinity;
    for (const d of subtreeOf(json, i)) if (P[d]) m = Math.min(m, dot(P[d], up));
    return m;
  }
  // The head: the highest joint near the midline outside the arms (an end
  // joint at the top of the skull gives way to its parent).
  if (roles.head === undefined) {
    const Hh = (hips !== undefined ? hips : chest);
    const pool = candidates.filter((i) => !reachSet.has(i) && !(Ou2 !== undefined && subtreeOf(json, Ou2).has(i))
      && Math.abs(lateral(P[i]) - mid) < 0.5 * L && (Hh < 0 || subtreeOf(json, Hh).has(i)));
    if (pool.length) {
      let h = pool.reduce((b, i) => (dot(P[i], up) > dot(P[b], up) ? i : b));
      const hasKids = (json.nodes[h].children || []).some((c) => pool.includes(c));
      if (!hasKids && parent[h] >= 0 && pool.includes(parent[h]) && /end|top|nub|tip/i.test(json.nodes[h].name || '')) h = parent[h];
      set('head', h, 'the highest joint on the midline');
    }
  }
  if (roles.neck === undefined && roles.head !== undefined) {
    const p = parent[roles.head];
    if (p >= 0 && p !== chest && p !== roles.chest && p !== roles.upperChest && P[p] && dot(P[p], up) > dot(P[chest >= 0 ? chest : p], up) - 1e-9 && (Ou2 === undefined || p !== lca(parent, U, Ou2))) {
      set('neck', p, 'the head\'s parent above the chest');
    }
  }
  if (roles.chest === undefined && roles.upperChest !== undefined) { roles.chest = roles.upperChest; sources.chest = sources.upperChest; }

  // Fingers of each hand: names or VRM first; else chains of two or more
  // joints below the hand that are not helpers.
  const fingers = {};
  for (const s of ['left', 'right']) {
    const h = roles[`${s}Hand`];
    const base = h !== undefined ? h : (s === S ? F : undefined);
    if (base === undefined) continue;
    const below = [...subtreeOf(json, base)].filter((i) => i !== base);
    let chains = [];
    const named = below.filter((i) => { const r = roleOfName(json.nodes[i].name); return r && r.role === 'Finger'; });
    const vrmF = VRM_FINGERS.map((f) => ({ f: f.toLowerCase(), nodes: Object.entries(vrm).filter(([b]) => b.startsWith(`${s}${f}`)).map(([, n]) => n) })).filter((x) => x.nodes.length);
    if (vrmF.length && vrmF.every((x) => x.nodes.every((n) => below.includes(n)))) {
      chains = vrmF.map((x) => ({ finger: x.f, nodes: x.nodes.sort((a, b) => depth(a) - depth(b)), how: 'VRM humanoid' }));
    } else if (named.length) {
      const groups = new Map();
      for (const i of named) {
        const f = roleOfName(json.nodes[i].name).finger;
        if (!groups.has(f)) groups.set(f, []);
        groups.get(f).push(i);
      }
      chains = [...groups].map(([f, nodes]) => ({ finger: f, nodes: nodes.sort((a, b) => depth(a) - depth(b)), how: 'names' }));
    } else {
      // Unnamed: leaf chains of >= 2 non-helper bare joints.
      const ok = (i) => json.nodes[i].mesh === undefined && !isHelper(json, i) && (!body.skinJoints.size || body.skinJoints.has(i));
      const leaves = below.filter((i) => ok(i) && !(json.nodes[i].children || []).some(ok));
      for (const leaf of leaves) {
        const chain = [];
        for (let p = leaf; p >= 0 && p !== base && ok(p); p = parent[p]) chain.unshift(p);
        if (chain.length >= 2 && !chains.some((c) => c.nodes[0] === chain[0])) chains.push({ finger: null, nodes: chain, how: 'hierarchy' });
      }
    }
    chains = chains.filter((c) => c.nodes.length && c.nodes.every((n) => P[n]));
    if (chains.length) fingers[s] = chains;
  }
  return { roles, sources, side: S, other: O, up, forward, leftward, fingers, warnings };
}

function isHelper(json, i) {
  const words = nameTokens(json.nodes[i].name).filter((t) => !SIDE[t] && !/^\d+$/.test(t));
  return words.some((w) => HELPER.test(w) && !FINGER.includes(w));
}

// ---------------------------------------------------------------- surface

// The body's surface model. kind: 'skinned vertices' | 'meshes under
// joints' | 'capsules'. For a kind with vertices: parts [{name, mesh
// (Object3D), positions (Float32Array, local), tris (Uint32Array over body
// triangles), armVertex (Uint8Array), handVertex (Uint8Array)}].
export function surfaceModel(body, found, height) {
  const json = body.json;
  const S = found.side;
  const U = found.roles[`${S}UpperArm`];
  const arm = subtreeOf(json, U);
  const handRoot = found.roles[`${S}Hand`] !== undefined ? found.roles[`${S}Hand`] : null;
  const handSet = handRoot !== null ? subtreeOf(json, handRoot) : new Set([...subtreeOf(json, found.roles[`${S}LowerArm`])].filter((i) => i !== found.roles[`${S}LowerArm`]));
  const parts = [];
  if (body.skinnedMeshes.length) {
    for (const m of body.skinnedMeshes) {
      const g = m.geometry;
      const pos = g.attributes.position, si = g.attributes.skinIndex, sw = g.attributes.skinWeight;
      if (!pos || !si || !sw) continue;
      const n = pos.count;
      const armV = new Uint8Array(n), handV = new Uint8Array(n);
      const boneNode = m.skeleton.bones.map((b) => (body.indexOf.has(b) ? body.indexOf.get(b) : -1));
      for (let v = 0; v < n; v++) {
        let best = -1, bw = -1;
        for (let k = 0; k < si.itemSize; k++) {
          const w = sw.getComponent(v, k);
          if (w > bw) { bw = w; best = si.getComponent(v, k); }
        }
        const node = boneNode[best];
        armV[v] = arm.has(node) ? 1 : 0;
        handV[v] = handSet.has(node) ? 1 : 0;
      }
      parts.push({ name: m.name || json.nodes[body.indexOf.get(m)] || 'skinned mesh', mesh: m, skinned: true, count: n, armVertex: armV, handVertex: handV, tris: bodyTris(g, armV) });
    }
    return { kind: 'skinned vertices', parts, arm, handSet };
  }
  // Meshes whose node is in the hips' subtree (or the head's, the arms'),
  // by the nearest joint above them.
  const hips = found.roles.hips;
  const bodyRoots = [hips, found.roles.head, U, found.roles[`${found.other}UpperArm`]].filter((x) => x !== undefined);
  const inBody = new Set(bodyRoots.flatMap((r) => [...subtreeOf(json, r)]));
  // No hips (the built-in figure before issue 20: a torso box at the root):
  // every mesh but intomo's markers.
  if (hips === undefined) json.nodes.forEach((nd, i) => { if (!/^(intomo |Start$|Target$|Via\d+$|Path$|Hand$)/.test(nd.name || '')) inBody.add(i); });
  body.gltf.scene.traverse((o) => {
    if (!o.isMesh || o.isSkinnedMesh) return;
    let node = -1;
    for (let p = o; p && node < 0; p = p.parent) if (body.indexOf.has(p)) node = body.indexOf.get(p);
    if (node < 0 || !inBody.has(node)) return;
    const g = o.geometry;
    const n = g.attributes.position.count;
    const isArm = arm.has(node) ? 1 : 0, isHand = handSet.has(node) ? 1 : 0;
    const armV = new Uint8Array(n).fill(isArm), handV = new Uint8Array(n).fill(isHand);
    parts.push({ name: json.nodes[node].name, mesh: o, skinned: false, count: n, armVertex: armV, handVertex: handV, tris: bodyTris(g, armV) });
  });
  if (parts.some((p) => !p.armVertex[0])) return { kind: 'meshes under joints', parts, arm, handSet };
  return { kind: 'capsules', parts: [], capsules: capsuleModel(body, found, height, arm), arm, handSet };
}

function bodyTris(g, armV) {
  const idx = g.index ? g.index.array : null;
  const count = idx ? idx.length : g.attributes.position.count;
  const out = [];
  for (let t = 0; t + 2 < count; t += 3) {
    const a = idx ? idx[t] : t, b = idx ? idx[t + 1] : t + 1, c = idx ? idx[t + 2] : t + 2;
    if (!armV[a] && !armV[b] && !armV[c]) out.push(a, b, c);
  }
  return Uint32Array.from(out);
}

// Capsules (radius as a fraction of the height) around the bones that are
// not the reaching arm's: a segment from each body joint to each child joint.
export const CAPSULE_RADIUS = {
  torso: 0.07, pelvis: 0.07, neck: 0.03, head: 0.065, shoulder: 0.03,
  upperArm: 0.028, lowerArm: 0.022, hand: 0.018, thigh: 0.05, shin: 0.035, foot: 0.025, other: 0.02,
};
function capsuleModel(body, found, height, arm) {
  const json = body.json, r = found.roles, O = found.other;
  const kindOf = new Map();
  const put = (node, k) => { if (node !== undefined && !kindOf.has(node)) kindOf.set(node, k); };
  for (const s of ['left', 'right']) {
    put(r[`${s}Shoulder`], 'shoulder');
    put(r[`${s}UpperLeg`], 'thigh'); put(r[`${s}LowerLeg`], 'shin'); put(r[`${s}Foot`], 'foot'); put(r[`${s}Toes`], 'foot');
  }
  put(r[`${O}UpperArm`], 'upperArm'); put(r[`${O}LowerArm`], 'lowerArm'); put(r[`${O}Hand`], 'hand');
  put(r.neck, 'neck'); put(r.head, 'head'); put(r.hips, 'pelvis');
  // Spine joints between the hips and the neck/head.
  if (r.hips !== undefined) {
    const end = r.neck !== undefined ? r.neck : r.head;
    if (end !== undefined) for (let p = body.parent[end]; p >= 0 && p !== r.hips; p = body.parent[p]) put(p, 'torso');
  }
  const root = r.hips !== undefined ? r.hips : (r.chest !== undefined ? r.chest : -1);
  const caps = [];
  if (root < 0) return caps;
  const inherit = (i) => { for (let p = i; p >= 0; p = body.parent[p]) if (kindOf.has(p)) return kindOf.get(p); return 'other'; };
  for (const i of subtreeOf(json, root)) {
    if (arm.has(i) || !body.restPos[i]) continue;
    for (const c of json.nodes[i].children || []) {
      if (!body.restPos[c] || json.nodes[c].mesh !== undefined) continue;
      // The hips' own segments (to the thighs and up the spine) are the pelvis.
      let k = inherit(i);
      if (k === 'torso' && kindOf.get(c) === 'shoulder') k = 'shoulder';
      if (arm.has(c)) k = 'shoulder';
      caps.push({ a: i, b: c, radius: CAPSULE_RADIUS[k] * height, kind: k });
    }
  }
  // The head: a sphere above the head joint (along the rest up), carried by it.
  if (r.head !== undefined) caps.push({ a: r.head, b: null, top: 0.12 * height, radius: CAPSULE_RADIUS.head * height, kind: 'head' });
  return caps;
}

// Posed world vertex positions of a part (Float64Array, 3 per vertex).
const _m = new THREE.Matrix4(), _v = new THREE.Vector3();
export function posedVertices(part) {
  const m = part.mesh;
  const g = m.geometry;
  const pos = g.attributes.position;
  const n = pos.count;
  const out = new Float64Array(3 * n);
  if (!part.skinned) {
    for (let v = 0; v < n; v++) {
      _v.fromBufferAttribute(pos, v).applyMatrix4(m.matrixWorld);
      out[3 * v] = _v.x; out[3 * v + 1] = _v.y; out[3 * v + 2] = _v.z;
    }
    return out;
  }
  // The skinning: bindMatrixInverse * sum_i w_i (bone_i.matrixWorld * boneInverse_i) * bindMatrix * v, then the mesh's world.
  const sk = m.skeleton;
  const mats = sk.bones.map((b, k) => new THREE.Matrix4().multiplyMatrices(m.matrixWorld, m.bindMatrixInverse)
    .multiply(new THREE.Matrix4().multiplyMatrices(b.matrixWorld, sk.boneInverses[k])).multiply(m.bindMatrix).elements);
  const si = g.attributes.skinIndex, sw = g.attributes.skinWeight;
  const items = si.itemSize;
  for (let v = 0; v < n; v++) {
    const x = pos.getX(v), y = pos.getY(v), z = pos.getZ(v);
    let ox = 0, oy = 0, oz = 0;
    for (let k = 0; k < items; k++) {
      const w = sw.getComponent(v, k);
      if (w === 0) continue;
      const e = mats[si.getComponent(v, k)];
      ox += w * (e[0] * x + e[4] * y + e[8] * z + e[12]);
      oy += w * (e[1] * x + e[5] * y + e[9] * z + e[13]);
      oz += w * (e[2] * x + e[6] * y + e[10] * z + e[14]);
    }
    out[3 * v] = ox; out[3 * v + 1] = oy; out[3 * v + 2] = oz;
  }
  return out;
}

// The largest difference between posedVertices and three.js's own
// SkinnedMesh.applyBoneTransform over some vertices of each skinned part
// (a self-check of the skinning math).
export function skinningSelfCheck(surface) {
  let worst = 0;
  for (const part of surface.parts) {
    if (!part.skinned) continue;
    const mine = posedVertices(part);
    const step = Math.max(1, Math.floor(part.count / 50));
    for (let v = 0; v < part.count; v += step) {
      _v.fromBufferAttribute(part.mesh.geometry.attributes.position, v);
      part.mesh.applyBoneTransform(v, _v);
      _v.applyMatrix4(part.mesh.matrixWorld);
      worst = Math.max(worst, Math.hypot(_v.x - mine[3 * v], _v.y - mine[3 * v + 1], _v.z - mine[3 * v + 2]));
    }
  }
  return worst;
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5): squared distance.
function triDist2(p, a, b, c) {
  const ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return dot(ap, ap);
  const bp = sub(p, b);
  const d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return dot(bp, bp);
  const vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) { const v = d1 / (d1 - d3); const q = add(a, scale(ab, v)); return dist2(p, q); }
  const cp = sub(p, c);
  const d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return dot(cp, cp);
  const vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) { const w = d2 / (d2 - d6); const q = add(a, scale(ac, w)); return dist2(p, q); }
  const va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) { const w = (d4 - d3) / ((d4 - d3) + (d5 - d6)); const q = add(b, scale(sub(c, b), w)); return dist2(p, q); }
  const denom = 1 / (va + vb + vc);
  const v = vb * denom, w = vc * denom;
  return dist2(p, add(a, add(scale(ab, v), scale(ac, w))));
}
const dist2 = (a, b) => { const d = sub(a, b); return dot(d, d); };

// Solid angle of triangle abc seen from p, over 4 pi (Van Oosterom and
// Strackee 1983): summed over a closed surface it is 1 inside, 0 outside.
function windingOf(p, a, b, c) {
  const A = sub(a, p), B = sub(b, p), C = sub(c, p);
  const la = norm(A), lb = norm(B), lc = norm(C);
  const num = dot(A, cross(B, C));
  const den = la * lb * lc + dot(A, B) * lc + dot(B, C) * la + dot(C, A) * lb;
  return Math.atan2(num, den) / (2 * Math.PI);
}

// The posed surface, ready to query: for each part its world vertices.
export function posedSurface(body, surface) {
  if (surface.kind === 'capsules') {
    const P = body.positions(), Q = body.worldQuats();
    const caps = surface.capsules.map((c) => {
      if (c.b === null) {
        // The head sphere: the rest up carried by the head's rotation.
        const q = quatMul(Q[c.a], quatConj(body.restQuat[c.a]));
        const upNow = quatRotate(q, body.upVector || [0, 1, 0]);
        const centre = add(P[c.a], scale(upNow, c.top / 2));
        return { a: centre, b: centre, radius: c.radius, kind: c.kind, from: c.a };
      }
      return { a: P[c.a], b: P[c.b], radius: c.radius, kind: c.kind, from: c.a };
    });
    return { kind: 'capsules', caps };
  }
  return { kind: surface.kind, parts: surface.parts.map((p) => ({ part: p, v: posedVertices(p) })) };
}

// Signed distance from p to the posed body (negative inside), and what is
// nearest: {d, dv (to the nearest body vertex alone; capsules: d), inside, part}.
export function signedDistance(posed, p) {
  if (posed.kind === 'capsules') {
    let best = { d: Infinity, part: null, inside: false };
    for (const c of posed.caps) {
      const ab = sub(c.b, c.a);
      const L2 = dot(ab, ab);
      const t = L2 > 0 ? Math.max(0, Math.min(1, dot(sub(p, c.a), ab) / L2)) : 0;
      const d = dist(p, add(c.a, scale(ab, t))) - c.radius;
      if (d < best.d) best = { d, dv: d, part: `capsule ${c.kind}`, inside: d < 0 };
    }
    return best;
  }
  let best2 = Infinity, bestPart = null, inside = false, insidePart = null, vert2 = Infinity;
  for (const { part, v } of posed.parts) {
    // The body's vertices themselves (those whose largest weight is not on
    // the reaching arm), then its triangles (all three such vertices).
    for (let i = 0; i < part.count; i++) {
      if (part.armVertex[i]) continue;
      const dx = v[3 * i] - p[0], dy = v[3 * i + 1] - p[1], dz = v[3 * i + 2] - p[2];
      const d2 = dx * dx + dy * dy + dz * dz;
      if (d2 < vert2) vert2 = d2;
      if (d2 < best2) { best2 = d2; bestPart = part.name; }
    }
    const tris = part.tris;
    if (!tris.length) continue;
    let w = 0;
    const A = [0, 0, 0], B = [0, 0, 0], C = [0, 0, 0];
    for (let t = 0; t < tris.length; t += 3) {
      const a = 3 * tris[t], b = 3 * tris[t + 1], c = 3 * tris[t + 2];
      A[0] = v[a]; A[1] = v[a + 1]; A[2] = v[a + 2];
      B[0] = v[b]; B[1] = v[b + 1]; B[2] = v[b + 2];
      C[0] = v[c]; C[1] = v[c + 1]; C[2] = v[c + 2];
      const d2 = triDist2(p, A, B, C);
      if (d2 < best2) { best2 = d2; bestPart = part.name; }
      w += windingOf(p, A, B, C);
    }
    if (Math.abs(w) > 0.5 && !inside) { inside = true; insidePart = part.name; }
  }
  const d = Math.sqrt(best2), dv = Math.sqrt(vert2);
  return inside ? { d: -d, dv, inside: true, part: insidePart } : { d, dv, inside: false, part: bestPart };
}
