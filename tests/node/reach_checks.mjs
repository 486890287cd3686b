// The acceptance checks of issue 20 ("A reach that reads as a reach on any
// humanoid") on one clip, played in three.js (GLTFLoader + AnimationMixer in
// node) with its reach animation ALONE, at every key.
//
// usage: node reach_checks.mjs CLIP.glb|.gltf|.vrm [--csv CLIP.csv] [--report CLIP.json]
//          [--character BASE.glb] [--animation NAME] [--roles ROLE=NODE,...]
//          [--expect-roles ROLE=NODE,...] [--no-validator] [--json] [--label NAME]
//
//   --csv      the trajectory intomo wrote (--csv): the hand joint on it
//   --report   intomo's --report: the reaching arm (character.arm_nodes), up,
//              forward, the animation's name, the body's joints when present
//   --character the character the clip was made from (default: the report's
//              character.file): the validator may report only what it has
//   --roles    joints by VRM humanoid bone name (head=Head,leftUpperArm=...):
//              overrides the report and the checker's own finding
//   --expect-roles  fail when the checker's roles are not these (NAME|NAME: either)
//   --clearance surface (default): check 1 measures to the body's triangles and
//              vertices; vertices: to its vertices alone (the issue's words
//              read literally); inside the body fails either way
//   --issue-only  the eight checks and today's, without 2+ and 6+
//   --json     print the measurements as one JSON object instead of lines
//
// The eight checks (docs/reach-checks.md defines each measure):
//   1 clearance  the hand point and a fingertip >= 1.5 % of the height from the
//                body's posed surface (outside it), at every key after the first
//                5 % of the motion
//   2 elbow      at the end, the elbow's interior angle >= 110 deg
//   3 hand-aim   at the end, the hand's direction within 50 deg of the
//                horizontal shoulder-to-hand direction, <= 35 deg above horizontal
//   4 wrist      the angle between the forearm's and the hand's directions
//                <= 70 deg at every key
//   5 idle-arm   the other upper arm within 40 deg of straight down, every key
//   6 head       at the end, the head's forward within 30 deg of the cup
//   7 arm-start  standing: the reaching upper arm within 40 deg of straight
//                down at the first key (seated: not applicable)
//   8 smooth     no joint's rotation changes more than 15 deg between samples
//                at 60 per second
// and today's: hand-csv (the hand joint on the CSV within 0.2 % of the arm's
// length), bones (every joint keeps its distance to its parent, relative
// 1e-4), validator (no issue code the character has not).
//
// Prints one line per check: PASS|FAIL|SKIP, the check, the worst value and
// where (key index and time). Exit status: 0 all pass (SKIP included), 1 some
// check fails, 2 usage, input or setup problem.

import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';
import process from 'node:process';
import {
  DEG, add, angleDeg, cross, dist, dot, loadBody, mean, norm, posedSurface, quatAngleDeg, quatConj,
  quatRotate, scale, signedDistance, skinningSelfCheck, sub, subtreeOf, surfaceModel, findRoles, unit, posedVertices,
} from './reach_body.mjs';
import { quatMul } from './gltf_edit.mjs';
import { readMotionCsv } from './motion_csv.mjs';

export const LIMITS = {
  clearanceFraction: 0.015, clearanceAfter: 0.05, elbowMinDeg: 110, aimDeg: 50, aimAboveDeg: 35,
  wristDeg: 70, idleDownDeg: 40, headDeg: 30, startDownDeg: 40, turnDeg: 15, turnRate: 60,
  handCsvFraction: 0.002, boneRelative: 1e-4, standingThighDeg: 45,
  // Beyond the eight (from the issue's "What to build"; --issue-only leaves them out).
  elbowMaxDeg: 170, headTurnFraction: 0.5, headTurnFloorDeg: 10,
};

const USAGE = 'usage: node reach_checks.mjs CLIP [--csv CSV] [--report REPORT.json] [--character BASE] '
  + '[--animation NAME] [--roles ROLE=NODE,...] [--expect-roles ROLE=NODE,...] [--issue-only] [--clearance surface|vertices] [--no-validator] [--json] [--label NAME]';

class UsageError extends Error {}

function parseRoleList(s, what) {
  const out = {};
  for (const item of s.split(',').filter(Boolean)) {
    const k = item.indexOf('=');
    if (k <= 0) throw new UsageError(`${what}: "${item}" is not ROLE=NODE`);
    out[item.slice(0, k)] = item.slice(k + 1);
  }
  return out;
}

function parseArgs(argv) {
  const o = { validator: true, json: false, roles: {}, expect: null, extras: true, clearance: 'surface' };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const v = () => { if (argv[i + 1] === undefined) throw new UsageError(`${a} needs a value`); return argv[++i]; };
    switch (a) {
      case '--csv': o.csv = v(); break;
      case '--report': o.report = v(); break;
      case '--character': o.character = v(); break;
      case '--animation': o.animation = v(); break;
      case '--roles': o.roles = parseRoleList(v(), '--roles'); break;
      case '--expect-roles': o.expect = parseRoleList(v(), '--expect-roles'); break;
      case '--no-validator': o.validator = false; break;
      case '--issue-only': o.extras = false; break;
      case '--clearance': o.clearance = v(); if (!['surface', 'vertices'].includes(o.clearance)) throw new UsageError('--clearance surface|vertices'); break;
      case '--json': o.json = true; break;
      case '--label': o.label = v(); break;
      case '-h': case '--help': throw new UsageError('');
      default:
        if (a.startsWith('-')) throw new UsageError(`unknown option ${a}`);
        if (o.clip) throw new UsageError(`one clip only (${o.clip}, ${a})`);
        o.clip = a;
    }
  }
  if (!o.clip) throw new UsageError('no clip');
  return o;
}


async function validatorCodes(file) {
  const validator = await import('gltf-validator');
  const bytes = new Uint8Array(readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file), maxIssues: 0, writeTimestamp: false,
    externalResourceFunction: async (uri) => new Uint8Array(readFileSync(path.resolve(dir, decodeURIComponent(uri)))),
  });
  return report;
}

const fmt = (x, d = 1) => (Number.isFinite(x) ? x.toFixed(d) : String(x));
const fmtLen = (x) => (Number.isFinite(x) ? (Math.abs(x) >= 0.1 ? x.toFixed(3) : x.toPrecision(3)) : String(x));

// ---------------------------------------------------------------- the hand

// The reaching hand's point, direction and fingertip in the current pose.
export function handModel(body, found, surface) {
  const r = found.roles, S = found.side, json = body.json;
  const F = r[`${S}LowerArm`];
  const H = r[`${S}Hand`];
  const desc = {};
  let point;
  if (H !== undefined) {
    point = (P) => P[H];
    desc.point = `hand joint ${json.nodes[H].name}`;
  } else {
    // No hand joint: the middle of the forearm's child joints (palm joints,
    // or finger bases without the thumb's).
    const thumbs = new Set(((found.fingers || {})[S] || []).filter((c) => c.finger === 'thumb').map((c) => c.nodes[0]));
    let kids = (json.nodes[F].children || []).filter((c) => body.restPos[c] && json.nodes[c].mesh === undefined);
    if (kids.some((c) => !thumbs.has(c))) kids = kids.filter((c) => !thumbs.has(c));
    if (!kids.length) throw new Error(`the forearm ${json.nodes[F].name} has no child joint and the report names no hand: no hand point`);
    point = (P) => mean(kids.map((c) => P[c]));
    desc.point = `the middle of the forearm's ${kids.length} child joints (${kids.map((c) => json.nodes[c].name).join(', ')}; no hand joint)`;
  }
  const chains = (found.fingers || {})[S] || [];
  // Along a finger, the first joint at least a tenth of the forearm from the
  // hand point at rest (the base itself, unless the fingers start at the hand point).
  const foreLen = dist(point(body.restPos), body.restPos[F]);
  const along = (nodes) => nodes.find((n) => dist(body.restPos[n], point(body.restPos)) >= 0.1 * foreLen) ?? nodes[nodes.length - 1];
  let dirTarget = null, tip = null;
  if (chains.length) {
    const pick = ['middle', 'index', 'ring', 'little'].map((f) => chains.find((c) => c.finger === f)).find(Boolean);
    if (pick) {
      const base = along(pick.nodes);
      dirTarget = (P) => P[base];
      tip = { at: (P) => P[pick.nodes[pick.nodes.length - 1]], name: `fingertip joint ${json.nodes[pick.nodes[pick.nodes.length - 1]].name}` };
      desc.direction = `hand point to ${json.nodes[base].name} (${pick.finger} finger, by ${pick.how})`;
    } else {
      const bases = chains.filter((c) => c.finger !== 'thumb').map((c) => along(c.nodes));
      const use = bases.length ? bases : chains.map((c) => along(c.nodes));
      dirTarget = (P) => mean(use.map((b) => P[b]));
      const P0 = body.restPos;
      const p0 = point(P0);
      const far = chains.map((c) => c.nodes[c.nodes.length - 1]).reduce((b, n) => (dist(P0[n], p0) > dist(P0[b], p0) ? n : b));
      tip = { at: (P) => P[far], name: `fingertip joint ${json.nodes[far].name}` };
      desc.direction = `hand point to the mean of ${use.length} finger base joints (${use.map((b) => json.nodes[b].name).join(', ')}; by ${chains[0].how})`;
    }
  } else if (surface.parts.length && surface.parts.some((p) => p.handVertex.some((x) => x))) {
    // No finger joints: the hand's vertices (largest weight on the hand or
    // below it). The direction goes to their centroid; the tip is the one
    // farthest from the hand point at rest.
    const p0 = point(body.restPos);
    let far = null, fd = -1, count = 0;
    for (const part of surface.parts) {
      const v = posedVertices(part);
      for (let i = 0; i < part.count; i++) {
        if (!part.handVertex[i]) continue;
        count++;
        const d = dist([v[3 * i], v[3 * i + 1], v[3 * i + 2]], p0);
        if (d > fd) { fd = d; far = { part, i }; }
      }
    }
    const centroid = () => {
      let s = [0, 0, 0], n = 0;
      for (const part of surface.parts) {
        if (!part.handVertex.some((x) => x)) continue;
        const v = posedVertices(part);
        for (let i = 0; i < part.count; i++) if (part.handVertex[i]) { s = add(s, [v[3 * i], v[3 * i + 1], v[3 * i + 2]]); n++; }
      }
      return scale(s, 1 / n);
    };
    dirTarget = () => centroid();
    tip = { at: () => { const v = posedVertices(far.part); return [v[3 * far.i], v[3 * far.i + 1], v[3 * far.i + 2]]; }, name: `the hand's mesh tip (vertex ${far.i} of ${far.part.name}, ${fmtLen(fd)} from the hand point at rest)` };
    desc.direction = `hand point to the centroid of the ${count} hand vertices (no finger joints)`;
  } else {
    desc.direction = 'the forearm\'s (no finger joints and no hand mesh)';
  }
  // A direction needs its two points apart: at rest, at least a tenth of the forearm.
  if (dirTarget) {
    const P0 = body.restPos;
    const gap = dist(dirTarget(P0), point(P0)), fore = dist(point(P0), P0[F]);
    if (!(gap >= 0.1 * fore)) {
      desc.undefinedDirection = `${desc.direction} is undefined: the two points ${fmtLen(gap)} apart at rest (less than a tenth of the forearm, ${fmtLen(fore)})`;
      desc.direction = 'undefined';
      dirTarget = null;
    }
  }
  return { point, dirTarget, tip, desc };
}

// ---------------------------------------------------------------- checks

export async function runChecks(opt) {
  const out = { clip: opt.clip, label: opt.label || path.basename(opt.clip), checks: [], notes: [] };
  const check = (id, name, pass, value, limit, where, detail) => {
    out.checks.push({ id, name, status: pass === null ? 'SKIP' : (pass ? 'PASS' : 'FAIL'), value, limit, where: where || null, detail: detail || '' });
  };
  const report = opt.report ? JSON.parse(readFileSync(opt.report, 'utf8')) : null;
  const character = report && report.character;
  const body = await loadBody(opt.clip);
  const found = findRoles(body, { report, overrides: opt.roles });
  body.upVector = found.up;
  const json = body.json;
  const r = found.roles, S = found.side, O = found.other;
  const nm = (i) => (i === undefined || i === null || i < 0 ? '-' : json.nodes[i].name);
  out.roles = Object.fromEntries(Object.entries(r).map(([k, v]) => [k, { node: v, name: nm(v), by: found.sources[k] }]));
  out.side = S;
  out.up = found.up;
  out.forward = found.forward;
  for (const w of found.warnings) out.notes.push(w);

  if (opt.expect) {
    // NAME|NAME: either will do.
    const bad = Object.entries(opt.expect).filter(([k, v]) => !v.split('|').includes(nm(r[k])));
    check('roles', 'the checker finds the expected joints', bad.length === 0, bad.length, 0, null,
      bad.length ? bad.map(([k, v]) => `${k}: found ${nm(r[k])}, expected ${v}`).join('; ') : `${Object.keys(opt.expect).length} roles`);
  }
  const U = r[`${S}UpperArm`], F = r[`${S}LowerArm`];
  if (U === undefined || F === undefined) throw new Error('no reaching arm: give --report (character.arm_nodes) or --roles');

  // ---- rest: height, surface
  const P0 = body.restPos;
  const up = found.up;
  const bodyJoints = new Set();
  for (const root of [r.hips, r.head, U, r[`${O}UpperArm`]]) if (root !== undefined) for (const i of subtreeOf(json, root)) if (P0[i]) bodyJoints.add(i);
  if (!bodyJoints.size) for (let i = 0; i < P0.length; i++) if (P0[i]) bodyJoints.add(i);
  let hMin = Infinity, hMax = -Infinity;
  for (const i of bodyJoints) { const y = dot(P0[i], up); hMin = Math.min(hMin, y); hMax = Math.max(hMax, y); }
  // The surface's rest points count toward the height only for what they
  // are: skinned vertices, or meshes under the body's joints.
  const pre = surfaceModel(body, found, 1);
  if (pre.kind !== 'capsules') {
    for (const part of pre.parts) {
      const v = posedVertices(part);
      for (let i = 0; i < part.count; i++) { const y = v[3 * i] * up[0] + v[3 * i + 1] * up[1] + v[3 * i + 2] * up[2]; hMin = Math.min(hMin, y); hMax = Math.max(hMax, y); }
    }
  }
  const height = hMax - hMin;
  if (!(height > 0)) throw new Error('the body has no height (all its points at one level)');
  out.height = height;
  const surface = surfaceModel(body, found, height);
  out.surface = surface.kind;
  if (surface.kind === 'capsules') out.surfaceDetail = `${surface.capsules.length} capsules (radii ${[...new Set(surface.capsules.map((c) => c.kind))].join(', ')})`;
  else {
    const nv = surface.parts.reduce((s, p) => s + p.count, 0), na = surface.parts.reduce((s, p) => s + p.armVertex.reduce((x, y) => x + y, 0), 0);
    out.surfaceDetail = `${surface.parts.length} meshes, ${nv} vertices (${na} of the reaching arm, left out), ${surface.parts.reduce((s, p) => s + p.tris.length / 3, 0)} body triangles`;
    const selfCheck = skinningSelfCheck(surface);
    if (selfCheck > 1e-5 * height) throw new Error(`the checker's skinning differs from three.js's applyBoneTransform by ${selfCheck}`);
  }
  const hand = handModel(body, found, surface);
  out.hand = hand.desc;
  out.hand.tip = hand.tip ? hand.tip.name : null;

  // The cup: the report's (cup_m or target), else the CSV's last point.
  const csv = opt.csv ? readMotionCsv(readFileSync(opt.csv, 'utf8'), opt.csv).rows : null;
  let cup = null, cupFrom = null;
  const fromReport = [['character.cup_m', character && character.cup_m], ['cup_m', report && report.cup_m],
    ['scene.cup_m', report && report.scene && report.scene.cup_m], ['options.target_m', report && report.options && report.options.target_m]];
  for (const [k, v] of fromReport) if (!cup && Array.isArray(v) && v.length === 3 && v.every(Number.isFinite)) { cup = v; cupFrom = `report ${k}`; }
  if (!cup && csv) { cup = csv[csv.length - 1].p; cupFrom = 'the CSV\'s last point'; }

  // ---- the animation
  const names = body.animations();
  const anim = opt.animation || (character && character.animation) || (names.includes('Reach') ? 'Reach' : names[names.length - 1]);
  const T = body.play(anim);
  out.animation = anim;
  out.duration = T;
  out.otherAnimations = names.length - 1;
  out.keys = body.keyTimes.length;
  if (!cup) { body.pose(T); cup = hand.point(body.positions()); cupFrom = 'the hand point at the end'; }
  out.cup = cup;
  out.cupFrom = cupFrom;

  // Sample times: the keys, and a 60 Hz grid (check 8) with the end.
  const grid = [];
  for (let k = 0; k / LIMITS.turnRate < T - 1e-9; k++) grid.push(k / LIMITS.turnRate);
  grid.push(T);
  const keys = body.keyTimes.filter((t) => t <= T + 1e-9);
  const down = scale(up, -1);
  const Ou = r[`${O}UpperArm`], Of = r[`${O}LowerArm`];
  const head = r.head;
  const where = (t) => {
    const k = keys.findIndex((x) => Math.abs(x - t) < 1e-6);
    return { key: k, time: t };
  };
  const at = (w) => (w ? `${w.key >= 0 ? `key ${w.key}` : 'sample'} (${w.time.toFixed(3)} s)` : '');
  out.at = at;

  const worst = {
    clear: { v: Infinity }, clearVertices: Infinity, wrist: { v: -Infinity }, idle: { v: -Infinity },
  };
  const handDir = (P) => (hand.dirTarget ? sub(hand.dirTarget(P), hand.point(P)) : sub(hand.point(P), P[F]));
  for (const t of keys) {
    body.pose(t);
    const P = body.positions();
    const hp = hand.point(P);
    // 4: the wrist.
    if (hand.dirTarget) {
      const a = angleDeg(sub(hp, P[F]), handDir(P));
      if (a > worst.wrist.v) worst.wrist = { v: a, w: where(t) };
    }
    // 5: the idle upper arm.
    if (Ou !== undefined && Of !== undefined) {
      const a = angleDeg(sub(P[Of], P[Ou]), down);
      if (a > worst.idle.v) worst.idle = { v: a, w: where(t) };
    }
    // 1: clearance.
    if (t >= LIMITS.clearanceAfter * T - 1e-9) {
      const posed = posedSurface(body, surface);
      const pts = [['hand point', hp]];
      if (hand.tip) pts.push(['fingertip', hand.tip.at(P)]);
      for (const [label, p] of pts) {
        const s = signedDistance(posed, p);
        const d = opt.clearance === 'vertices' ? (s.inside ? -s.dv : s.dv) : s.d;
        if (d < worst.clear.v) worst.clear = { v: d, w: where(t), label, part: s.part, inside: s.inside, dv: s.dv };
        if (s.dv < worst.clearVertices) worst.clearVertices = s.dv;
      }
    }
  }
  const minClear = LIMITS.clearanceFraction * height;
  check(1, 'clearance', worst.clear.v >= minClear, worst.clear.v / height * 100, LIMITS.clearanceFraction * 100, worst.clear.w,
    `${worst.clear.label || 'hand'} ${worst.clear.inside ? 'INSIDE the body, ' : ''}${fmtLen(worst.clear.v)} from ${worst.clear.part || 'the body'}'s ${opt.clearance === 'vertices' ? 'vertices' : 'surface'} `
    + `(${fmt(worst.clear.v / height * 100, 2)} % of the height ${fmtLen(height)}; at least ${fmtLen(minClear)}), after the first ${LIMITS.clearanceAfter * 100} %`
    + `${surface.kind !== 'capsules' ? `; to the nearest body vertex alone at least ${fmt(worst.clearVertices / height * 100, 2)} %` : ''}`);

  // ---- the end pose
  body.pose(T);
  const PE = body.positions();
  const QE = body.worldQuats();
  const hpE = hand.point(PE);
  const elbow = angleDeg(sub(PE[U], PE[F]), sub(hpE, PE[F]));
  check(2, 'elbow', elbow >= LIMITS.elbowMinDeg, elbow, LIMITS.elbowMinDeg, where(T),
    `interior angle at ${nm(F)} ${fmt(elbow)} deg (at least ${LIMITS.elbowMinDeg})`);
  if (opt.extras) {
    check('2+', 'elbow-not-locked', elbow <= LIMITS.elbowMaxDeg, elbow, LIMITS.elbowMaxDeg, where(T),
      `beyond the eight: interior angle at ${nm(F)} ${fmt(elbow)} deg (at most ${LIMITS.elbowMaxDeg}: "gently bent", not locked straight)`);
  }
  if (hand.dirTarget) {
    const h = unit(handDir(PE));
    const sh = sub(hpE, PE[U]);
    const horiz = unit(sub(sh, scale(up, dot(sh, up))));
    const off = angleDeg(h, horiz);
    const above = Math.asin(Math.max(-1, Math.min(1, dot(h, up)))) * DEG;
    check(3, 'hand-aim', off <= LIMITS.aimDeg && above <= LIMITS.aimAboveDeg, off, LIMITS.aimDeg, where(T),
      `the hand's direction ${fmt(off)} deg from the horizontal shoulder-to-hand direction (at most ${LIMITS.aimDeg}), `
      + `${fmt(above)} deg above horizontal (at most ${LIMITS.aimAboveDeg})`);
    check(4, 'wrist', worst.wrist.v <= LIMITS.wristDeg, worst.wrist.v, LIMITS.wristDeg, worst.wrist.w,
      `forearm against hand ${fmt(worst.wrist.v)} deg at worst (at most ${LIMITS.wristDeg})`);
  } else if (hand.desc.undefinedDirection) {
    check(3, 'hand-aim', false, NaN, LIMITS.aimDeg, null, hand.desc.undefinedDirection);
    check(4, 'wrist', false, NaN, LIMITS.wristDeg, null, hand.desc.undefinedDirection);
  } else {
    check(3, 'hand-aim', false, NaN, LIMITS.aimDeg, null, 'no hand direction: no finger joints and no hand mesh');
    check(4, 'wrist', null, NaN, LIMITS.wristDeg, null, 'no hand direction apart from the forearm\'s: nothing to measure');
  }
  if (Ou !== undefined && Of !== undefined) {
    check(5, 'idle-arm', worst.idle.v <= LIMITS.idleDownDeg, worst.idle.v, LIMITS.idleDownDeg, worst.idle.w,
      `${nm(Ou)} ${fmt(worst.idle.v)} deg from straight down at worst (at most ${LIMITS.idleDownDeg})`);
  } else {
    check(5, 'idle-arm', false, NaN, LIMITS.idleDownDeg, null, `no ${O} arm found (upper arm ${nm(Ou)}, forearm ${nm(Of)})`);
  }
  if (head !== undefined) {
    const q = quatMul(QE[head], quatConj(body.restQuat[head]));
    const fwd = quatRotate(q, found.forward);
    const toCup = sub(cup, PE[head]);
    const a = angleDeg(fwd, toCup);
    // Yaw and pitch apart, for the reader.
    const horiz = (v) => unit(sub(v, scale(up, dot(v, up))));
    const yaw = angleDeg(horiz(fwd), horiz(toCup));
    const pitch = (v) => Math.asin(Math.max(-1, Math.min(1, dot(unit(v), up)))) * DEG;
    check(6, 'head', a <= LIMITS.headDeg, a, LIMITS.headDeg, where(T),
      `${nm(head)}'s forward ${fmt(a)} deg from the cup (at most ${LIMITS.headDeg}; yaw apart ${fmt(yaw)}, pitch ${fmt(pitch(fwd))} vs ${fmt(pitch(toCup))} deg; cup from ${cupFrom})`);
    if (opt.extras) {
      // The rest pose's angle: the body's forward from the rest head to the cup.
      const a0 = angleDeg(found.forward, sub(cup, P0[head]));
      const allowed = Math.max(LIMITS.headTurnFloorDeg, LIMITS.headTurnFraction * a0);
      check('6+', 'head-turns', a <= allowed, a, allowed, where(T),
        `beyond the eight: the head turns toward the cup: ${fmt(a)} deg at the end against ${fmt(a0)} deg at rest (at most ${fmt(allowed)}: `
        + `${LIMITS.headTurnFraction * 100} % of the rest angle, or ${LIMITS.headTurnFloorDeg} deg)`);
    }
  } else {
    check(6, 'head', false, NaN, LIMITS.headDeg, null, 'no head joint found');
  }

  // ---- the first key: standing or seated
  body.pose(0);
  const PS = body.positions();
  const thighs = ['left', 'right'].filter((s) => r[`${s}UpperLeg`] !== undefined && r[`${s}LowerLeg`] !== undefined)
    .map((s) => angleDeg(sub(PS[r[`${s}LowerLeg`]], PS[r[`${s}UpperLeg`]]), down));
  // Standing or seated: the report's stance when it gives one, else the
  // thighs at the first key (standing: within 45 deg of straight down).
  const legsStand = thighs.length ? thighs.reduce((a, b) => a + b, 0) / thighs.length <= LIMITS.standingThighDeg : null;
  const stance = character && (character.stance === 'standing' || character.stance === 'seated') ? character.stance : null;
  const standing = stance ? stance === 'standing' : (legsStand === null ? true : legsStand);
  const legsSay = thighs.length ? `thighs ${thighs.map((x) => fmt(x)).join(', ')} deg from straight down at the first key` : 'no legs found';
  out.posture = `${standing ? 'standing' : 'seated'} (${stance ? `report stance ${stance}; ` : ''}${legsSay}${!stance && legsStand === null ? ': assumed standing' : ''})`;
  if (stance && legsStand !== null && legsStand !== (stance === 'standing')) out.notes.push(`the report says ${stance} but the legs at the first key look ${legsStand ? 'standing' : 'seated'}`);
  const start = angleDeg(sub(PS[F], PS[U]), down);
  if (standing) {
    check(7, 'arm-start', start <= LIMITS.startDownDeg, start, LIMITS.startDownDeg, where(0),
      `${nm(U)} ${fmt(start)} deg from straight down at the first key (at most ${LIMITS.startDownDeg}); ${out.posture}`);
  } else {
    check(7, 'arm-start', null, start, LIMITS.startDownDeg, where(0), `seated: not applicable (${nm(U)} ${fmt(start)} deg from straight down; ${out.posture})`);
  }

  // ---- 8: turns between samples at 60 per second
  let turn = { v: 0 };
  let prev = null;
  const animated = [...body.animated];
  for (const t of grid) {
    body.pose(t);
    const L = body.localQuats();
    if (prev) {
      for (const i of animated) {
        if (!L[i]) continue;
        const a = quatAngleDeg(prev.L[i], L[i]);
        if (a > turn.v) turn = { v: a, node: i, w: { key: -1, time: t }, from: prev.t };
      }
    }
    prev = { t, L };
  }
  check(8, 'smooth', turn.v <= LIMITS.turnDeg, turn.v, LIMITS.turnDeg, turn.w,
    turn.node !== undefined ? `${nm(turn.node)} turns ${fmt(turn.v, 2)} deg between ${turn.from.toFixed(3)} and ${turn.w.time.toFixed(3)} s (at most ${LIMITS.turnDeg}; ${animated.length} animated nodes, ${grid.length} samples)`
      : `nothing turns (${animated.length} animated nodes)`);

  // ---- today's checks
  const armL = (character && character.upper_arm_m && character.forearm_m) ? character.upper_arm_m + character.forearm_m
    : dist(P0[U], P0[F]) + dist(P0[F], hand.point(P0));
  if (csv) {
    // The report's hand joint, else the report's wrist_m carried by the forearm.
    const an = (character && character.arm_nodes) || {};
    let handAt, label;
    if (Number.isInteger(an.hand)) { handAt = (P) => P[an.hand]; label = `hand joint ${nm(an.hand)}`; } else if (character && Array.isArray(character.wrist_m)) {
      body.restPose();
      const m0 = body.byIndex[F].matrixWorld.clone().invert();
      const local = new (await import('three')).Vector3(...character.wrist_m).applyMatrix4(m0);
      handAt = () => body.byIndex[F].localToWorld(local.clone()).toArray();
      label = 'the report\'s wrist_m carried by the forearm';
    } else { handAt = (P) => hand.point(P); label = hand.desc.point; }
    body.play(anim);
    let e = { v: 0 };
    for (const [k, row] of csv.entries()) {
      body.pose(row.t);
      const d = dist(handAt(body.positions()), row.p);
      if (d > e.v) e = { v: d, w: { key: k, time: row.t } };
    }
    check('hand-csv', 'hand on the CSV', e.v <= LIMITS.handCsvFraction * armL, e.v, LIMITS.handCsvFraction * armL, e.w,
      `${label}: ${fmtLen(e.v)} from the CSV at worst over ${csv.length} rows (at most ${fmtLen(LIMITS.handCsvFraction * armL)}, ${LIMITS.handCsvFraction * 100} % of the arm ${fmtLen(armL)})`);
  } else {
    check('hand-csv', 'hand on the CSV', null, NaN, NaN, null, 'no --csv');
  }
  {
    // Every body joint keeps its distance to its parent (the hips' own link excepted: a body may lean or sit).
    const links = [...bodyJoints].filter((i) => body.parent[i] >= 0 && bodyJoints.has(body.parent[i]) && i !== r.hips && json.nodes[i].mesh === undefined);
    let s = { v: 0 };
    for (const t of keys) {
      body.pose(t);
      const P = body.positions();
      for (const i of links) {
        const L0 = dist(P0[i], P0[body.parent[i]]);
        const d = L0 > 1e-6 * height ? Math.abs(dist(P[i], P[body.parent[i]]) / L0 - 1) : dist(P[i], P[body.parent[i]]) / height;
        if (d > s.v) s = { v: d, node: i, w: where(t) };
      }
    }
    check('bones', 'bones unstretched', s.v <= LIMITS.boneRelative, s.v, LIMITS.boneRelative, s.w,
      `${links.length} joint-to-parent links; worst ${s.node !== undefined ? `${nm(body.parent[s.node])} to ${nm(s.node)}` : '-'} off by ${s.v.toExponential(2)} (relative; at most ${LIMITS.boneRelative})`);
  }
  if (opt.validator) {
    const base = opt.character || (character && character.file ? [character.file, path.resolve(path.dirname(opt.report), character.file)].find((f) => existsSync(f)) : null);
    const vr = await validatorCodes(opt.clip);
    const codes = new Set(vr.issues.messages.map((m) => m.code));
    let extra;
    if (base && existsSync(base)) {
      const br = await validatorCodes(base);
      const had = new Set(br.issues.messages.map((m) => m.code));
      extra = [...codes].filter((c) => !had.has(c));
    } else {
      // No character to compare with: errors fail, warnings are listed.
      extra = vr.issues.messages.filter((m) => m.severity === 0).map((m) => m.code);
    }
    extra = [...new Set(extra)];
    check('validator', 'Khronos validator', extra.length === 0, extra.length, 0, null,
      `${vr.issues.numErrors} errors, ${vr.issues.numWarnings} warnings${base ? `; codes ${path.basename(base)} has not: ${extra.join(', ') || 'none'}` : `; no character to compare with: errors ${extra.join(', ') || 'none'}, warnings ${[...new Set(vr.issues.messages.filter((m) => m.severity === 1).map((m) => m.code))].join(', ') || 'none'}`}`);
  }
  return out;
}

function print(out) {
  const lines = [];
  lines.push(`reach_checks: ${out.label}: animation "${out.animation}" alone (${out.keys} keys, ${out.duration.toFixed(3)} s; ${out.otherAnimations} other animations in the file)`);
  lines.push(`  body: height ${fmtLen(out.height)} (rest, feet to the top of the head), ${out.posture}; surface: ${out.surface}, ${out.surfaceDetail}`);
  lines.push(`  hand: ${out.hand.point}; direction ${out.hand.direction}; tip ${out.hand.tip || 'none'}`);
  lines.push(`  cup: ${out.cup.map(fmtLen).join(', ')} (${out.cupFrom}); up ${out.up.map((x) => fmt(x, 3)).join(', ')}, forward ${out.forward.map((x) => fmt(x, 3)).join(', ')}, reaching arm ${out.side}`);
  lines.push(`  roles: ${Object.entries(out.roles).map(([k, v]) => `${k}=${v.name}`).join(', ')}`);
  for (const n of out.notes) lines.push(`  note: ${n}`);
  for (const c of out.checks) {
    lines.push(`${c.status} ${c.id} ${c.name}: ${c.detail}${c.where ? `; at ${out.at(c.where)}` : ''}`);
  }
  const failed = out.checks.filter((c) => c.status === 'FAIL');
  lines.push(`reach_checks: ${out.label}: ${failed.length ? `FAIL (${failed.map((c) => c.id).join(', ')})` : 'PASS'}`);
  return lines.join('\n');
}

async function main() {
  let opt;
  try { opt = parseArgs(process.argv.slice(2)); } catch (err) {
    if (err instanceof UsageError) { console.error(`${err.message ? `reach_checks: ${err.message}\n` : ''}${USAGE}`); return 2; }
    throw err;
  }
  let out;
  try { out = await runChecks(opt); } catch (err) {
    // One line, naming the input once.
    const msg = String(err.message).split('\n')[0].replace(/\s+/g, ' ');
    console.error(`reach_checks: ${msg.includes(opt.clip) ? msg : `${opt.clip}: ${msg}`}`);
    if (process.env.REACH_CHECKS_DEBUG) console.error(err.stack);
    return 2;
  }
  if (opt.json) {
    const o = { ...out };
    delete o.at;
    console.log(JSON.stringify(o, (k, v) => (typeof v === 'number' && !Number.isFinite(v) ? null : v), 2));
  } else {
    console.log(print(out));
  }
  return out.checks.some((c) => c.status === 'FAIL') ? 1 : 0;
}

if (import.meta.url === `file://${process.argv[1]}` || process.argv[1] && import.meta.url.endsWith(path.basename(process.argv[1]))) {
  main().then((code) => { process.exitCode = code; }, (err) => { console.error(`reach_checks: ${err.stack || err}`); process.exitCode = 2; });
}
