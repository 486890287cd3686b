// Plays intomo's clips in three.js GLTFLoader inside headless Chromium and
// checks the motion a viewer shows against the trajectory CSV the CLI wrote.
//
// usage: node viewer_test.mjs --build-dir DIR [--require-rig] [options]
//                             CLIP.glb:TRAJ.csv ...
//
// For each CLIP (a .glb, or a .gltf with its .bin beside it) and its TRAJ.csv
// (columns time_s,audio_time_s,x,y,z,... one row per animation key) it checks:
//   - the clip loads, has the animation "Reach" and LINEAR tracks that move
//     the hand: the built-in figure's hand joint RightHand (rotations of
//     its arm), or with --rig none the node Hand (its position);
//   - Reach's duration equals the CSV's last time_s (--duration-tol, 1e-4 s);
//   - the hand's world position at t = 0 is the CSV's first row (the start), at
//     t = T its last row (the target), and at --interior (10) evenly spaced
//     interior times the CSV linearly interpolated there, and at each CSV
//     row's time_s that row (--tol-mm, 1 mm);
//   - the arm, when the figure's joints RightArm, RightForeArm, RightHand
//     exist (skipped when none does; a failure when only some do, or when
//     none does under --require-rig): the chain RightArm > RightForeArm >
//     RightHand, rotation tracks on RightArm and RightForeArm, constant bone
//     lengths, and the elbow's interior angle (between the forearm joint's
//     bones to the shoulder and to the hand; 180 deg is a straight arm)
//     within [--elbow-min-deg 30, --elbow-max-deg 180];
//   - a frame rendered at mid-motion is not blank: more than --min-ink
//     (0.5 %) of its pixels differ from the background. The screenshot goes
//     to DIR/viewer/NAME-mid.png (NAME-gltf-mid.png for a .gltf clip).
// It prints one line per check (PASS, FAIL or SKIP) and finally
// "viewer: N passed, N failed, N skipped".
//
// Exit status: 0 all checks pass, 1 some check fails, 2 usage or setup
// problem (chromium, playwright-core or three missing, a file unreadable).
//
// The page (page.html?page=viewer: page_viewer.js) and three.js are served
// from 127.0.0.1 and the browser is kept off every other address
// (browser.mjs).

import { access, mkdir, readFile, constants } from 'node:fs/promises';
import path from 'node:path';
import process from 'node:process';
import {
  DEFAULT_CHROMIUM, SetupError, fileUrl, openBrowser, openPage, runMain, servePages,
} from './browser.mjs';
import { readMotionCsv } from './motion_csv.mjs';

const USAGE = 'usage: node viewer_test.mjs --build-dir DIR [--require-rig] [--chromium PATH]\n'
  + '  [--tol-mm MM] [--duration-tol S] [--interior N] [--elbow-min-deg D] [--elbow-max-deg D]\n'
  + '  [--min-ink FRACTION] CLIP.glb:TRAJ.csv ...';
const RIG = ['RightArm', 'RightForeArm', 'RightHand'];
const WIDTH = 640;
const HEIGHT = 480;
const OVERALL_TIMEOUT_MS = 120000;

function parseArgs(argv) {
  const opt = {
    buildDir: null, requireRig: false, chromium: DEFAULT_CHROMIUM,
    tolMm: 1, durationTol: 1e-4, interior: 10, elbowMinDeg: 30, elbowMaxDeg: 180,
    minInk: 0.005, clips: [],
  };
  const num = (name, v) => {
    const x = Number(v);
    if (v === undefined || !Number.isFinite(x)) throw new SetupError(`${name} needs a number`);
    return x;
  };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    switch (a) {
      case '--build-dir': opt.buildDir = argv[++i]; break;
      case '--require-rig': opt.requireRig = true; break;
      case '--chromium': opt.chromium = argv[++i]; break;
      case '--tol-mm': opt.tolMm = num(a, argv[++i]); break;
      case '--duration-tol': opt.durationTol = num(a, argv[++i]); break;
      case '--interior': opt.interior = num(a, argv[++i]); break;
      case '--elbow-min-deg': opt.elbowMinDeg = num(a, argv[++i]); break;
      case '--elbow-max-deg': opt.elbowMaxDeg = num(a, argv[++i]); break;
      case '--min-ink': opt.minInk = num(a, argv[++i]); break;
      case '-h': case '--help': console.log(USAGE); process.exit(0); break;
      default: {
        if (a.startsWith('-')) throw new SetupError(`unknown option ${a}`);
        const k = a.lastIndexOf(':');
        if (k <= 0 || k === a.length - 1) throw new SetupError(`${a}: expected CLIP:TRAJ.csv`);
        const clip = path.resolve(a.slice(0, k));
        const csv = path.resolve(a.slice(k + 1));
        const ext = path.extname(clip).toLowerCase();
        if (ext !== '.glb' && ext !== '.gltf') throw new SetupError(`${clip}: not a .glb or .gltf`);
        opt.clips.push({ clip, csv, ext });
      }
    }
  }
  if (!opt.buildDir) throw new SetupError('--build-dir DIR is required');
  if (!opt.chromium) throw new SetupError('--chromium needs a PATH');
  if (opt.clips.length === 0) throw new SetupError('no CLIP:TRAJ.csv given');
  if (!Number.isInteger(opt.interior) || opt.interior < 1) {
    throw new SetupError('--interior needs a positive integer');
  }
  return opt;
}

// ---------------------------------------------------------------- the CSV

// Rows of TRAJ.csv ({t, p: [x, y, z]}, motion_csv.mjs), from time 0; throws
// Error with the reason.
function parseTrajectory(text, file) {
  const { rows } = readMotionCsv(text, file);
  if (rows[0].t !== 0) throw new Error(`${file}: first time_s is ${rows[0].t}, not 0`);
  return rows;
}

// The CSV trajectory linearly interpolated at t (clamped to its ends).
function interpolate(rows, t) {
  if (t <= rows[0].t) return rows[0].p;
  const last = rows[rows.length - 1];
  if (t >= last.t) return last.p;
  let lo = 0, hi = rows.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (rows[mid].t <= t) lo = mid; else hi = mid;
  }
  const a = rows[lo], b = rows[hi];
  const u = (t - a.t) / (b.t - a.t);
  return a.p.map((x, k) => x + u * (b.p[k] - x));
}

const sub = (a, b) => a.map((x, k) => x - b[k]);
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const dist = (a, b) => norm(sub(a, b));
const fmtP = (p) => `(${p.map((x) => x.toFixed(4)).join(', ')})`;
const mm = (m) => `${(m * 1000).toFixed(4)} mm`;

// Interior angle at the elbow, degrees: 180 for a straight arm.
function elbowAngleDeg(s, e, w) {
  const u = sub(s, e), f = sub(w, e);
  const nu = norm(u), nf = norm(f);
  if (nu === 0 || nf === 0) return NaN;
  const c = Math.min(1, Math.max(-1, (u[0] * f[0] + u[1] * f[1] + u[2] * f[2]) / (nu * nf)));
  return (Math.acos(c) * 180) / Math.PI;
}

// ---------------------------------------------------------------- checks

class Tally {
  constructor() { this.passed = 0; this.failed = 0; this.skipped = 0; }
  pass(name, check, detail) { this.passed++; console.log(`PASS ${name}: ${check}${detail ? ` (${detail})` : ''}`); }
  fail(name, check, detail) { this.failed++; console.log(`FAIL ${name}: ${check}${detail ? `: ${detail}` : ''}`); }
  skip(name, check, detail) { this.skipped++; console.log(`SKIP ${name}: ${check}${detail ? ` (${detail})` : ''}`); }
  check(ok, name, check, detail) { (ok ? this.pass : this.fail).call(this, name, check, detail); return ok; }
}

function clipName(c) {
  const base = path.basename(c.clip, path.extname(c.clip));
  return c.ext === '.gltf' ? `${base}-gltf` : base;
}

async function checkClip(page, origin, url, c, opt, tally, stats) {
  const name = path.basename(c.clip);
  const tol = opt.tolMm / 1000;
  let rows;
  try {
    rows = parseTrajectory(await readFile(c.csv, 'utf8'), c.csv);
  } catch (err) {
    tally.fail(name, 'trajectory CSV', err.message);
    return;
  }
  const T = rows[rows.length - 1].t;

  const pageErrors = [];
  const onError = (e) => pageErrors.push(String(e));
  const onConsole = (m) => { if (m.type() === 'error') pageErrors.push(m.text()); };
  page.on('pageerror', onError);
  page.on('console', onConsole);
  try {
    await openPage(page, origin, 'viewer', WIDTH, HEIGHT);
    let info;
    try {
      info = await page.evaluate((u) => window.intomo.load(u), url);
    } catch (err) {
      tally.fail(name, 'GLTFLoader loads the clip',
        `${err.message.split('\n')[0]}${pageErrors.length ? `; page: ${pageErrors.join('; ')}` : ''}`);
      return;
    }
    tally.pass(name, 'GLTFLoader loads the clip', `${info.nodes.length} nodes`);

    if (!tally.check(info.animations.includes('Reach'), name, 'animation "Reach" exists',
      `animations: [${info.animations.join(', ')}]`)) return;
    // The hand: the figure's hand joint, moved by its arm's rotations, or the
    // Hand node of a clip without a body, moved by its position.
    const HAND = info.nodes.includes('RightHand') ? 'RightHand' : 'Hand';
    const moving = HAND === 'Hand' ? ['Hand.position'] : ['RightArm.quaternion', 'RightForeArm.quaternion'];
    const handTracks = moving.map((n) => info.tracks.find((tr) => tr.name === n));
    if (!tally.check(handTracks.every((tr) => tr && tr.interpolation === 'LINEAR'), name,
      `Reach has LINEAR tracks on ${moving.join(' and ')}`,
      `tracks: [${info.tracks.map((tr) => `${tr.name} ${tr.interpolation}`).slice(0, 12).join(', ')}, ...]`)) return;
    if (handTracks[0].times !== rows.length) {
      // Not a failure in itself (the comparison below is what matters) but worth seeing.
      console.log(`NOTE ${name}: ${handTracks[0].times} keys on ${moving[0]}, ${rows.length} CSV rows`);
    }
    const dErr = Math.abs(info.duration - T);
    tally.check(dErr <= opt.durationTol, name, 'Reach duration equals the CSV\'s last time_s',
      `${info.duration.toFixed(6)} s vs ${T.toFixed(6)} s, |diff| ${dErr.toExponential(2)} s, tol ${opt.durationTol} s`);

    // Sample times: 0, T, and opt.interior evenly spaced interior times.
    const interior = [];
    for (let i = 1; i <= opt.interior; i++) interior.push((T * i) / (opt.interior + 1));
    // Then every CSV row's time: the keys are the rows, so a single wrong row shows.
    // The end is sampled where the animation ends as played (clamped), which the
    // duration check above ties to T.
    const times = [0, info.duration, ...interior, ...rows.map((r) => r.t)];
    const nFixed = 2 + interior.length;
    const present = RIG.filter((n) => info.nodes.includes(n));
    const names = [HAND, ...present.filter((n) => n !== HAND)];
    const raw = await page.evaluate(([ts, ns]) => window.intomo.sample(ts, ns), [times, names]);
    const samples = raw.map((s) => ({ ...s, Hand: s[HAND] }));
    if (!tally.check(samples.every((s) => s.Hand), name, `node "${HAND}" exists`)) return;

    const e0 = dist(samples[0].Hand, rows[0].p);
    tally.check(e0 <= tol, name, 'Hand at t=0 is the start (CSV first row)',
      `${fmtP(samples[0].Hand)} vs ${fmtP(rows[0].p)}, error ${mm(e0)}`);
    const eT = dist(samples[1].Hand, rows[rows.length - 1].p);
    tally.check(eT <= tol, name, 'Hand at the end of Reach is the target (CSV last row)',
      `${fmtP(samples[1].Hand)} vs ${fmtP(rows[rows.length - 1].p)}, error ${mm(eT)}`);
    let worst = { e: -1, t: 0 };
    for (const s of samples.slice(2, nFixed)) {
      const e = dist(s.Hand, interpolate(rows, s.t));
      if (e > worst.e) worst = { e, t: s.t };
    }
    tally.check(worst.e <= tol, name,
      `Hand follows the CSV at ${interior.length} interior times`,
      `max error ${mm(worst.e)} at t=${worst.t.toFixed(4)} s, tol ${opt.tolMm} mm`);
    let worstKey = { e: -1, t: 0, row: 0 };
    samples.slice(nFixed).forEach((s, i) => {
      const e = dist(s.Hand, rows[i].p);
      if (e > worstKey.e) worstKey = { e, t: s.t, row: i };
    });
    tally.check(worstKey.e <= tol, name, `Hand at the time of each of the ${rows.length} CSV rows is that row`,
      `max error ${mm(worstKey.e)} at t=${worstKey.t.toFixed(4)} s (data row ${worstKey.row + 1}: `
      + `${fmtP(samples[nFixed + worstKey.row].Hand)} vs ${fmtP(rows[worstKey.row].p)}), tol ${opt.tolMm} mm`);
    stats.maxHandErr = Math.max(stats.maxHandErr, e0, eT, worst.e, worstKey.e);

    checkRig(name, info, present, samples, opt, tally, stats);

    // A frame at mid-motion: screenshot, and not blank.
    const shotDir = path.join(opt.buildDir, 'viewer');
    await mkdir(shotDir, { recursive: true });
    const shot = path.join(shotDir, `${clipName(c)}-mid.png`);
    const r = await page.evaluate((t) => window.intomo.render(t), T / 2);
    await page.screenshot({ path: shot, clip: { x: 0, y: 0, width: WIDTH, height: HEIGHT } });
    const ink = r.differing / r.pixels;
    const bgOk = r.background.every((x, k) => Math.abs(x - r.expectedBackground[k]) <= 2);
    tally.check(bgOk && ink > opt.minInk && ink < 0.95, name,
      'mid-motion frame is not blank',
      `${(ink * 100).toFixed(2)} % of ${r.width}x${r.height} pixels differ from the background `
      + `rgb(${r.background.join(',')})${bgOk ? '' : ` (expected rgb(${r.expectedBackground.join(',')}))`}`
      + `, need > ${(opt.minInk * 100).toFixed(2)} %; ${shot}`);
    stats.minInk = Math.min(stats.minInk, ink);
    if (pageErrors.length) console.log(`NOTE ${name}: page errors: ${pageErrors.join('; ')}`);
  } finally {
    page.off('pageerror', onError);
    page.off('console', onConsole);
  }
}

function checkRig(name, info, present, samples, opt, tally, stats) {
  const tol = opt.tolMm / 1000;
  if (present.length === 0) {
    if (opt.requireRig) tally.fail(name, 'arm', 'no node RightArm, RightForeArm or RightHand (--require-rig)');
    else tally.skip(name, 'arm', 'no node RightArm, RightForeArm or RightHand');
    return;
  }
  if (!tally.check(present.length === RIG.length, name, 'arm joints RightArm, RightForeArm, RightHand exist',
    `found ${present.join(', ')}`)) return;
  const anc = info.ancestry;
  tally.check(anc.RightForeArm.includes('RightArm') && anc.RightHand.includes('RightForeArm'), name,
    'arm chain RightArm > RightForeArm > RightHand',
    `${[...anc.RightHand, 'RightHand'].join(' > ')}`);
  const rot = info.tracks.filter((tr) => tr.name.endsWith('.quaternion')).map((tr) => tr.name);
  tally.check(rot.includes('RightArm.quaternion') && rot.includes('RightForeArm.quaternion'), name,
    'Reach rotates RightArm and RightForeArm', `rotation tracks: [${rot.join(', ')}]`);

  const ang = { min: Infinity, max: -Infinity, tMin: 0, tMax: 0, degenerate: false };
  const up = [], fore = [];
  for (const s of samples) {
    const a = elbowAngleDeg(s.RightArm, s.RightForeArm, s.RightHand);
    if (Number.isNaN(a)) ang.degenerate = true;
    if (a < ang.min) { ang.min = a; ang.tMin = s.t; }
    if (a > ang.max) { ang.max = a; ang.tMax = s.t; }
    up.push(dist(s.RightArm, s.RightForeArm));
    fore.push(dist(s.RightForeArm, s.RightHand));
  }
  const spread = (a) => Math.max(...a) - Math.min(...a);
  tally.check(spread(up) <= tol && spread(fore) <= tol && Math.min(...up) > 0 && Math.min(...fore) > 0,
    name, 'bone lengths constant',
    `upper arm ${Math.min(...up).toFixed(4)}..${Math.max(...up).toFixed(4)} m, `
    + `forearm ${Math.min(...fore).toFixed(4)}..${Math.max(...fore).toFixed(4)} m`);
  // A little slack at the top so a straight arm (180 deg) survives float error.
  const ok = !ang.degenerate && ang.min >= opt.elbowMinDeg && ang.max <= opt.elbowMaxDeg + 1e-3;
  tally.check(ok, name, `elbow interior angle within [${opt.elbowMinDeg}, ${opt.elbowMaxDeg}] deg`,
    `min ${ang.min.toFixed(2)} deg at t=${ang.tMin.toFixed(4)} s, max ${ang.max.toFixed(2)} deg at t=${ang.tMax.toFixed(4)} s`
    + (ang.degenerate ? '; a bone of zero length at some time' : ''));
}

// ---------------------------------------------------------------- main

async function main() {
  let opt;
  try {
    opt = parseArgs(process.argv.slice(2));
  } catch (err) {
    if (err instanceof SetupError) {
      console.error(`viewer: ${err.message}\n${USAGE}`);
      return 2;
    }
    throw err;
  }

  for (const c of opt.clips) {
    for (const f of [c.clip, c.csv]) {
      try { await access(f, constants.R_OK); } catch { throw new SetupError(`${f}: no such readable file`); }
    }
  }
  // Each clip's folder (a .gltf's .bin beside it).
  const files = opt.clips.map((c) => c.clip);
  const srv = await servePages(files);
  const tally = new Tally();
  const stats = { maxHandErr: 0, minInk: Infinity };
  const started = Date.now();
  let browser = null;
  try {
    // Nothing leaves 127.0.0.1: any request for another origin is refused.
    browser = await openBrowser({
      chromium: opt.chromium, viewport: { width: WIDTH, height: HEIGHT },
      allow: (u) => u.startsWith(`${srv.origin}/`), onBlocked: (u) => console.log(`NOTE blocked request to ${u}`),
    });
    const { page } = browser;
    const gl = await openPage(page, srv.origin, 'viewer', WIDTH, HEIGHT)
      .then(() => page.evaluate(() => window.intomo.webgl()), (err) => {
        throw new SetupError(`the viewer page does not start (WebGL through SwiftShader?): `
          + `${err.message.split('\n')[0]}`);
      });
    console.log(`viewer: ${browser.context.browser()?.version() ?? 'chromium'}, ${gl.version}, ${gl.renderer}`);

    for (let i = 0; i < opt.clips.length; i++) {
      try {
        await checkClip(page, srv.origin, fileUrl(files, i), opt.clips[i], opt, tally, stats);
      } catch (err) {
        tally.fail(path.basename(opt.clips[i].clip), 'viewer run', err.message.split('\n')[0]);
      }
    }
  } finally {
    if (browser) await browser.close();
    srv.close();
  }
  if (srv.log.length && tally.failed) console.log(`NOTE server: ${srv.log.join('; ')}`);
  console.log(`viewer: max Hand error ${mm(stats.maxHandErr)}`
    + (Number.isFinite(stats.minInk) ? `, least ink ${(stats.minInk * 100).toFixed(2)} %` : '')
    + `, ${((Date.now() - started) / 1000).toFixed(1)} s in the browser`);
  console.log(`viewer: ${tally.passed} passed, ${tally.failed} failed, ${tally.skipped} skipped`);
  return tally.failed ? 1 : 0;
}

runMain('viewer', main, OVERALL_TIMEOUT_MS);
