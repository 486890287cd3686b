// Poses the test characters and their variants with `intomo fit --character`
// and checks the result with the Khronos glTF-Validator and in three.js
// (GLTFLoader inside headless Chromium).
//
// usage: node character_test.mjs --intomo PATH --voice VOICE.wav --manifest variants.json
//                                --work DIR --build-dir DIR [--chromium PATH]
//
// For every entry of the manifest (make_character_variants.mjs) it runs
//   intomo fit VOICE --character FILE -o DIR/NAME.glb --csv NAME.csv --report NAME.json ARGS...
// and, once each, with a .gltf output (RiggedFigure) and a .vrm output
// (debug_robot, EmissionMigration). Then, for each clip:
//   - the report's arm (side, upper, forearm, hand names) is the manifest's,
//     and its arm_nodes name those nodes in the clip;
//   - validator: no issue code in the clip that the character has not;
//   - the clip's JSON: the character's nodes (names, count), skins (joints)
//     and animations (names) are all still there, plus one new animation,
//     named as the report says, all LINEAR: rotations keyed at every CSV
//     row on the joints it poses (the upper arm and forearm among them), and
//     every other joint of each skin held at its rest (rotation, translation
//     and scale, two keys);
//   - three.js: the clip at rest is the character at rest (every node's world
//     position); playing the new animation, at every CSV time_s the hand joint
//     (report arm_nodes.hand; with no hand joint, report wrist_m carried by the
//     forearm) is within --hand-tol (0.2 %) of the arm's length of the CSV's
//     x,y,z, the bones upper arm->forearm and forearm->hand keep their rest
//     lengths (relative 1e-4), no node outside the posed joints' subtrees moves
//     (1e-6 of the arm's length), and the elbow never rises above the
//     shoulder-hand line by more than 5 % of the arm's length along the
//     report's up; three.js finds the same animations and skins as the JSON.
//   - one screenshot per base character mid-reach, into BUILD_DIR/character/,
//     with the hand inside the frame and enough of it drawn.
// It prints PASS/FAIL per check and per clip, and finally
// "character: N passed, M failed" (clips).
//
// Exit status: 0 all pass, 1 some check fails, 2 usage or setup problem.

import { spawnSync } from 'node:child_process';
import { mkdir } from 'node:fs/promises';
import { readFileSync, existsSync } from 'node:fs';
import path from 'node:path';
import process from 'node:process';
import * as validator from 'gltf-validator';
import {
  DEFAULT_CHROMIUM, SetupError, fileUrl, openBrowser, openPage, runMain, servePages,
} from './browser.mjs';
import { readGltfJson, mat4Invert, transformPoint } from './gltf_edit.mjs';
import { readMotionCsv } from './motion_csv.mjs';

const WIDTH = 800;
const HEIGHT = 600;
const OVERALL_TIMEOUT_MS = 280000;
const USAGE = 'usage: node character_test.mjs --intomo PATH --voice VOICE.wav --manifest variants.json '
  + '--work DIR --build-dir DIR [--chromium PATH] [--hand-tol FRACTION] [--only NAME]';

function parseArgs(argv) {
  const o = { chromium: DEFAULT_CHROMIUM, handTol: 0.002, lengthTol: 1e-4, stillTol: 1e-6, elbowTol: 0.05, only: null };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const v = () => { if (argv[i + 1] === undefined) throw new SetupError(`${a} needs a value`); return argv[++i]; };
    switch (a) {
      case '--intomo': o.intomo = path.resolve(v()); break;
      case '--voice': o.voice = path.resolve(v()); break;
      case '--manifest': o.manifest = path.resolve(v()); break;
      case '--work': o.work = path.resolve(v()); break;
      case '--build-dir': o.buildDir = path.resolve(v()); break;
      case '--chromium': o.chromium = v(); break;
      case '--hand-tol': o.handTol = Number(v()); break;
      case '--only': o.only = v(); break;
      default: throw new SetupError(`unknown argument ${a}`);
    }
  }
  for (const k of ['intomo', 'voice', 'manifest', 'work', 'buildDir']) if (!o[k]) throw new SetupError(`--${k} is required`);
  return o;
}

// ---------------------------------------------------------------- helpers

const sub = (a, b) => a.map((x, k) => x - b[k]);
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const dist = (a, b) => norm(sub(a, b));
const fmt = (x) => (Math.abs(x) < 1e-3 && x !== 0 ? x.toExponential(2) : x.toFixed(4));

// The CSV's rows ({t, p}, motion_csv.mjs), its header intomo's.
function parseCsv(text, file) {
  const { columns, rows } = readMotionCsv(text, file);
  const want = ['time_s', 'audio_time_s', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'speed', 'target_speed'];
  if (columns.join(',') !== want.join(',')) throw new Error(`${file}: header "${columns.join(',')}", not ${want.join(',')}`);
  return rows;
}

async function issueCodes(file) {
  const bytes = new Uint8Array(readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file), maxIssues: 0, writeTimestamp: false,
    externalResourceFunction: async (uri) => new Uint8Array(readFileSync(path.resolve(dir, decodeURIComponent(uri)))),
  });
  return { codes: new Set(report.issues.messages.map((m) => m.code)), report };
}

class Tally {
  constructor() { this.passed = 0; this.failed = 0; this.casesPassed = 0; this.casesFailed = 0; this.caseFailed = false; }
  begin() { this.caseFailed = false; }
  end(name) {
    if (this.caseFailed) { this.casesFailed++; console.log(`FAIL ${name}`); } else { this.casesPassed++; console.log(`ok   ${name}`); }
  }
  check(ok, name, what, detail) {
    if (ok) this.passed++; else { this.failed++; this.caseFailed = true; }
    console.log(`${ok ? 'PASS' : 'FAIL'} ${name}: ${what}${detail ? (ok ? ` (${detail})` : `: ${detail}`) : ''}`);
    return ok;
  }
}

// ---------------------------------------------------------------- the cases

// The clips to write: each manifest entry to .glb, plus the extra formats.
function casesOf(manifest, dir, work) {
  const cases = [];
  for (const v of manifest) {
    const file = path.join(dir, v.file);
    cases.push({ ...v, character: file, clip: path.join(work, `${v.name}.glb`) });
    if (v.name === 'RiggedFigure') cases.push({ ...v, name: `${v.name}-gltf`, character: file, clip: path.join(work, 'gltf', `${v.name}.gltf`) });
    if (v.name === 'debug_robot' || v.name === 'EmissionMigration') {
      cases.push({ ...v, name: `${v.name}-vrm`, character: file, clip: path.join(work, `${v.name}-out.vrm`), screenshot: true });
    }
    if (v.name === 'RiggedFigure') cases[cases.length - 2].screenshot = true;
  }
  return cases;
}

function fit(opt, c) {
  const stem = c.clip.replace(/\.[^.]+$/, '');
  c.csv = `${stem}.csv`;
  c.report = `${stem}.json`;
  const args = ['fit', opt.voice, '--character', c.character, '-o', c.clip, '--csv', c.csv, '--report', c.report, ...c.args];
  const r = spawnSync(opt.intomo, args, { encoding: 'utf8', timeout: 60000 });
  return { status: r.status, out: `${r.stdout || ''}${r.stderr || ''}`.trim(), cmd: `intomo ${args.join(' ')}` };
}

// The checks that need only files: the report, the validator, the JSON.
async function fileChecks(c, t, baseCodes) {
  const name = c.name;
  const report = JSON.parse(readFileSync(c.report, 'utf8')).character;
  c.ch = report;
  const a = report.arm || {};
  t.check(a.side === c.side && a.upper === c.expected.upper && a.forearm === c.expected.forearm && a.hand === c.expected.hand,
    name, 'the arm found is the expected one',
    `found ${a.side} ${a.upper}, ${a.forearm}, ${a.hand} by ${report.found_by}; expected ${c.side} ${c.expected.upper}, ${c.expected.forearm}, ${c.expected.hand}`);

  const { codes, report: vr } = await issueCodes(c.clip);
  if (!baseCodes.has(c.character)) baseCodes.set(c.character, (await issueCodes(c.character)).codes);
  const extra = [...codes].filter((x) => !baseCodes.get(c.character).has(x));
  t.check(extra.length === 0, name, 'validator: no issue the character has not',
    extra.length ? extra.map((x) => `${x} ${vr.issues.messages.find((m) => m.code === x).pointer || ''}`).join('; ')
      : `${vr.issues.numErrors} errors, ${vr.issues.numWarnings} warnings, ${vr.issues.numInfos} infos`);

  const before = readGltfJson(c.character), after = readGltfJson(c.clip);
  const an = report.arm_nodes || {};
  const nodeName = (i) => (Number.isInteger(i) && after.nodes[i] ? after.nodes[i].name : null);
  t.check(nodeName(an.upper) === a.upper && nodeName(an.forearm) === a.forearm && (an.hand === null ? a.hand === null : nodeName(an.hand) === a.hand),
    name, 'arm_nodes name the arm\'s joints', `${an.upper}, ${an.forearm}, ${an.hand}`);
  const names = (j) => (j.nodes || []).map((n) => n.name);
  t.check(JSON.stringify(names(before)) === JSON.stringify(names(after)), name, 'the nodes are the character\'s',
    `${after.nodes.length} nodes`);
  const skinKey = (j) => JSON.stringify((j.skins || []).map((s) => s.joints.map((k) => j.nodes[k].name)));
  t.check(skinKey(before) === skinKey(after), name, 'the skins and their joints are the character\'s',
    `${(after.skins || []).length} skins`);
  const animBefore = (before.animations || []).map((x) => x.name), animAfter = (after.animations || []).map((x) => x.name);
  const kept = animBefore.every((n) => animAfter.filter((m) => m === n).length === animBefore.filter((m) => m === n).length);
  const fresh = !animBefore.includes(report.animation) && animAfter.filter((n) => n === report.animation).length === 1;
  t.check(kept && fresh && animAfter.length === animBefore.length + 1, name,
    'the character\'s animations kept, plus one of the name reported',
    `before [${animBefore.join(', ')}], after [${animAfter.join(', ')}], reported ${report.animation}`);
  const rows = parseCsv(readFileSync(c.csv, 'utf8'), c.csv);
  c.rows = rows;
  const anim = (after.animations || []).find((x) => x.name === report.animation);
  if (anim) {
    const keysOf = (ch) => after.accessors[anim.samplers[ch.sampler].input].count;
    const linear = anim.samplers.every((s) => (s.interpolation || 'LINEAR') === 'LINEAR');
    const perKey = anim.channels.filter((ch) => keysOf(ch) === rows.length);
    const held = anim.channels.filter((ch) => keysOf(ch) === 2);
    const posed = new Set(perKey.map((ch) => ch.target.node));
    const keyed = new Set(anim.channels.map((ch) => `${ch.target.node}.${ch.target.path}`));
    const joints = new Set((after.skins || []).flatMap((sk) => sk.joints));
    const everyJoint = [...joints].every((j) => ['rotation', 'translation', 'scale'].every((p) => keyed.has(`${j}.${p}`)));
    const armOnly = (c.args || []).includes('arm') && (c.args || []).includes('--pose');
    const armKeyed = posed.has(an.upper) && posed.has(an.forearm) && perKey.every((ch) => ch.target.path === 'rotation');
    c.posed = [...posed];
    t.check(linear && armKeyed && perKey.length + held.length === anim.channels.length &&
      (armOnly ? anim.channels.length === 2 : everyJoint), name,
      armOnly ? 'the new animation (--pose arm): LINEAR rotations of the upper arm and forearm only, a key per CSV row'
        : 'the new animation: LINEAR, the posed joints\' rotations at every CSV row, every skin joint keyed',
      `${perKey.length} channels keyed per row (${rows.length}), ${held.length} held; nodes posed ${[...posed].join(', ')}`);
  }
  c.before = before;
  return report;
}

// The nodes in the subtree of node `root` (root included).
function subtree(json, root) {
  const out = new Set([root]);
  const visit = (i) => { for (const k of json.nodes[i].children || []) { out.add(k); visit(k); } };
  visit(root);
  return out;
}

async function viewerChecks(page, origin, files, index, c, t, opt) {
  const name = c.name;
  const ch = c.ch;
  const L = ch.upper_arm_m + ch.forearm_m;
  const an = ch.arm_nodes;
  await openPage(page, origin, 'character', WIDTH, HEIGHT);
  const charInfo = await page.evaluate((u) => window.intomo.load(u), fileUrl(files, 2 * index));
  const clipInfo = await page.evaluate((u) => window.intomo.load(u), fileUrl(files, 2 * index + 1));
  const rest = await page.evaluate((h) => window.intomo.positions(h), charInfo.handle);
  const clipRest = await page.evaluate((h) => window.intomo.positions(h), clipInfo.handle);

  // three.js names an unnamed animation animation_INDEX.
  const jsonAnims = (c.before.animations || []).map((a, i) => a.name || `animation_${i}`);
  const threeChar = charInfo.animations.map((a) => a.name);
  const threeClip = clipInfo.animations.map((a) => a.name);
  t.check(JSON.stringify(threeChar) === JSON.stringify(jsonAnims) && JSON.stringify(threeClip) === JSON.stringify([...jsonAnims, ch.animation])
    && clipInfo.skinnedMeshes === charInfo.skinnedMeshes && clipInfo.skeletons === charInfo.skeletons,
  name, 'three.js: the character\'s animations and skins, and the new animation',
  `animations [${threeClip.join(', ')}], ${clipInfo.skinnedMeshes} skinned meshes, ${clipInfo.skeletons} skeletons (character ${charInfo.skinnedMeshes}, ${charInfo.skeletons})`);

  let restErr = 0;
  const missing = [];
  rest.forEach((p, i) => {
    if (!p && !clipRest[i]) return; // in no scene (an orphan node): three.js does not load it
    if (!p || !clipRest[i]) { missing.push(i); return; }
    restErr = Math.max(restErr, dist(p, clipRest[i]));
  });
  t.check(missing.length === 0 && restErr <= opt.stillTol * L, name, 'three.js: the clip at rest is the character at rest',
    missing.length ? `nodes not in three.js's scene: ${missing.join(', ')}` : `max ${fmt(restErr)} m`);

  const duration = await page.evaluate(([h, n]) => window.intomo.play(h, n), [clipInfo.handle, ch.animation]);
  const rows = c.rows;
  const last = rows[rows.length - 1].t;
  t.check(Math.abs(duration - last) <= 1e-4, name, 'the animation lasts as long as the CSV', `${duration} s, CSV ${last} s`);

  const matrices = [an.upper, an.forearm];
  const samples = await page.evaluate(([h, ts, m]) => window.intomo.sample(h, ts, m),
    [clipInfo.handle, rows.map((r) => r.t), matrices]);

  // The hand point: the hand joint, or (no hand joint) the report's rest
  // wrist carried by the forearm.
  let handAt;
  let handNote = 'the hand joint';
  if (an.hand !== null && an.hand !== undefined) {
    handAt = (s) => s.positions[an.hand];
  } else {
    const shoulder = rest[an.upper], elbow = rest[an.forearm];
    const rule = elbow.map((x, k) => x + 0.85 * (x - shoulder[k]));
    const kids = (c.before.nodes[an.forearm].children || []);
    const expectedRest = kids.length === 1 ? rest[kids[0]] : rule;
    t.check(dist(expectedRest, ch.wrist_m) <= 1e-6 * L, name, 'no hand joint: the report\'s wrist is the forearm-carried point',
      `wrist_m ${ch.wrist_m.map(fmt).join(', ')}, expected ${expectedRest.map(fmt).join(', ')}`);
    // The rest point in the forearm's frame (the character's rest matrix).
    const restMatrix = await page.evaluate(([h, i]) => window.intomo.restMatrix(h, i), [charInfo.handle, an.forearm]);
    const local = transformPoint(mat4Invert(restMatrix), ch.wrist_m);
    handAt = (s) => transformPoint(s.world[an.forearm], local);
    handNote = 'the forearm-carried hand point';
  }

  let handErr = 0, tHand = 0;
  let upDev = 0, foreDev = 0;
  let still = 0, stillNode = -1;
  let elbowUp = -Infinity, tElbow = 0;
  const moving = new Set((c.posed || [an.upper]).flatMap((p) => [...subtree(c.before, p)]));
  const restUpper = dist(rest[an.upper], rest[an.forearm]);
  const restFore = dist(rest[an.forearm], an.hand !== null ? rest[an.hand] : ch.wrist_m);
  const up = ch.up;
  samples.forEach((s, k) => {
    const S = s.positions[an.upper], E = s.positions[an.forearm], H = handAt(s);
    const e = dist(H, rows[k].p);
    if (e > handErr) { handErr = e; tHand = s.t; }
    upDev = Math.max(upDev, Math.abs(dist(S, E) / restUpper - 1));
    foreDev = Math.max(foreDev, Math.abs(dist(E, H) / restFore - 1));
    s.positions.forEach((p, i) => {
      if (moving.has(i) || !p) return;
      const d = dist(p, rest[i]);
      if (d > still) { still = d; stillNode = i; }
    });
    const line = sub(H, S);
    const n = norm(line);
    const along = n > 0 ? dot(sub(E, S), line) / (n * n) : 0;
    const foot = S.map((x, q) => x + along * line[q]);
    const h = dot(sub(E, foot), up);
    if (h > elbowUp) { elbowUp = h; tElbow = s.t; }
  });
  t.check(handErr <= opt.handTol * L, name, `three.js: ${handNote} on the CSV path at every key (${rows.length})`,
    `max ${fmt(handErr)} m at t=${tHand.toFixed(3)} s; allowed ${fmt(opt.handTol * L)} m (${opt.handTol * 100} % of ${fmt(L)} m)`);
  t.check(upDev <= opt.lengthTol && foreDev <= opt.lengthTol, name, 'three.js: bone lengths unchanged',
    `upper arm ${fmt(restUpper)} m off by ${upDev.toExponential(2)}, forearm ${fmt(restFore)} m off by ${foreDev.toExponential(2)} (relative)`);
  t.check(still <= opt.stillTol * L, name, 'three.js: nothing outside the upper arm\'s subtree moves',
    still > 0 ? `node ${stillNode} (${c.before.nodes[stillNode].name}) moves ${fmt(still)} m` : `${rest.length - moving.size} nodes still`);
  t.check(elbowUp <= opt.elbowTol * L, name, 'three.js: the elbow never above the shoulder-hand line',
    `at most ${fmt(elbowUp)} m above it (t=${tElbow.toFixed(3)} s); allowed ${fmt(opt.elbowTol * L)} m`);

  if (c.screenshot) {
    const mid = rows[Math.floor(rows.length / 2)];
    const outward = [ch.forward[1] * ch.up[2] - ch.forward[2] * ch.up[1], ch.forward[2] * ch.up[0] - ch.forward[0] * ch.up[2],
      ch.forward[0] * ch.up[1] - ch.forward[1] * ch.up[0]].map((x) => (ch.arm.side === 'left' ? -x : x));
    const view = [0, 1, 2].map((q) => 0.4 * ch.forward[q] + outward[q] + 0.25 * ch.up[q]);
    const r = await page.evaluate(([h, tt, v, m]) => window.intomo.render(h, tt, v, m), [clipInfo.handle, mid.t, view, mid.p]);
    const dir = path.join(opt.buildDir, 'character');
    await mkdir(dir, { recursive: true });
    const png = path.join(dir, `${c.name}-mid.png`);
    await page.screenshot({ path: png });
    const inFrame = Math.abs(r.mark[0]) < 0.95 && Math.abs(r.mark[1]) < 0.95 && r.mark[2] < 1;
    t.check(inFrame && r.ink > 0.02, name, 'screenshot mid-reach: the hand in the frame, the character drawn',
      `${png}; hand at (${r.mark[0].toFixed(2)}, ${r.mark[1].toFixed(2)}) in [-1, 1], ${(r.ink * 100).toFixed(1)} % of the pixels drawn`);
  }
}

// ---------------------------------------------------------------- main

async function main() {
  let opt;
  try { opt = parseArgs(process.argv.slice(2)); } catch (err) {
    if (err instanceof SetupError) { console.error(`character: ${err.message}\n${USAGE}`); return 2; }
    throw err;
  }
  const manifest = JSON.parse(readFileSync(opt.manifest, 'utf8'));
  await mkdir(path.join(opt.work, 'gltf'), { recursive: true });
  let cases = casesOf(manifest, path.dirname(opt.manifest), opt.work);
  if (opt.only) cases = cases.filter((c) => c.name === opt.only);
  const t = new Tally();
  const baseCodes = new Map();
  const ready = [];
  for (const c of cases) {
    const r = fit(opt, c);
    if (r.status !== 0 || !existsSync(c.clip) || !existsSync(c.csv) || !existsSync(c.report)) {
      t.begin();
      t.check(false, c.name, 'intomo fit writes the clip, CSV and report', `exit ${r.status}: ${r.cmd}\n  ${r.out.split('\n').join('\n  ')}`);
      t.end(c.name);
      continue;
    }
    ready.push(c);
  }

  const files = ready.flatMap((c) => [c.character, c.clip]);
  const srv = await servePages(files);
  let browser = null;
  try {
    browser = await openBrowser({
      chromium: opt.chromium, viewport: { width: WIDTH, height: HEIGHT },
      allow: (u) => u.startsWith(`${srv.origin}/`),
    });
    const { page } = browser;
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    for (let i = 0; i < ready.length; i++) {
      const c = ready[i];
      t.begin();
      try {
        await fileChecks(c, t, baseCodes);
        await viewerChecks(page, srv.origin, files, i, c, t, opt);
      } catch (err) {
        t.check(false, c.name, 'checks ran', `${err.message.split('\n')[0]}${errors.length ? `; page: ${errors.join('; ')}` : ''}`);
      }
      errors.length = 0;
      t.end(c.name);
    }
  } finally {
    if (browser) await browser.close();
    srv.close();
  }
  console.log(`character: ${t.passed + t.failed} checks, ${t.failed} failed`);
  console.log(`character: ${t.casesPassed} passed, ${t.casesFailed} failed`);
  return t.casesFailed ? 1 : 0;
}

runMain('character', main, OVERALL_TIMEOUT_MS);
