// Opens the preview pages `intomo fit --html` writes in headless Chromium,
// from file://, and checks them through the page's scripting API
// (docs/preview.md) against the CSV the same run wrote.
//
// usage: node preview_test.mjs --build-dir DIR PAGE.html:TRAJ.csv[:INPUT.wav] [...]
//
// For each page:
//   - no console error and no uncaught exception;
//   - no request leaves the file: every request is the page's own file:// URL
//     or a data: or blob: URL (anything else is blocked and fails the page);
//   - window.intomo appears, with duration = the CSV's last time_s;
//   - the voice decodes (the audio element's metadata) and lasts the
//     motion's span of the input;
//   - the 3-D view is not blank: a screenshot of its canvas at mid-motion
//     (DIR/preview/NAME-mid.png) has a pixel variance above --min-variance;
//   - after `await intomo.seek(t)` at keys across the clip, handPosition() is
//     the CSV's x,y,z within --tol-mm (1 mm) and audioTime() the CSV's
//     audio_time_s within --tol-audio-ms (20 ms), and the plot's playhead
//     moves forward with t;
//   - a click on the plot seeks: audioTime() then matches the clicked time;
//   - Play at 0.5x plays the voice at half its rate and moves the playhead;
//     Pause stops it;
//   - given the input (a 16-bit PCM mono WAV), the embedded voice decoded by
//     the browser (Web Audio) is the input from the report's active_start_s:
//     the best-matching lag is within --tol-lag-ms (1 ms);
//   - the title is the input's file name, and the summary names the joints
//     the clip drives;
//   - at 800x600 and at 1600x900: the 3-D view and the plot are both inside
//     the window, the view is as wide as the window allows; at every key the
//     hand, and every point of the path, the start and the target, are drawn
//     inside the view (intomo.project); the figure and the reach fill most of
//     the view (the clip's meshes and the path, posed at mid-motion and
//     projected, span over 75 % of its width or height);
//   - the keys: Space plays and pauses (also with the Play button focused),
//     ArrowRight and ArrowLeft step one key of the clip, Home and End go to
//     0 and the end;
//   - given --links PAGE (a page whose links name other pages), the links
//     are drawn and lead to those pages.
// Screenshots: DIR/preview/NAME-WxH.png at 800x600, 1280x800 and 1600x900.
// It prints one PASS or FAIL line per check and "preview: N passed, N failed".
// Exit status: 0 all pass, 1 some check fails, 2 usage or setup problem.
import { mkdir, readFile } from 'node:fs/promises';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { DEFAULT_CHROMIUM, openBrowser, runMain } from './browser.mjs';
import { readMotionCsv } from './motion_csv.mjs';

const OVERALL_TIMEOUT_MS = 230000;
const USAGE = 'usage: node preview_test.mjs [--build-dir DIR] [--chromium PATH] [--tol-mm MM] '
  + '[--tol-audio-ms MS] [--keys N] [--min-variance V] [--min-fill F] [--links PAGE.html] '
  + 'PAGE.html:TRAJ.csv[:INPUT.wav] [...]';
const SIZES = [[800, 600], [1600, 900]];
const SHOT_SIZES = [[800, 600], [1280, 800], [1600, 900]];

function parseArgs(argv) {
  const opt = { buildDir: '.', chromium: DEFAULT_CHROMIUM, tolMm: 1, tolAudioMs: 20, keys: 12,
    minVariance: 20, tolLagMs: 1, minFill: 0.75, pairs: [], links: [] };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const value = () => { if (i + 1 >= argv.length) throw new Error(`${a} needs a value`); return argv[++i]; };
    switch (a) {
      case '--build-dir': opt.buildDir = value(); break;
      case '--chromium': opt.chromium = value(); break;
      case '--tol-mm': opt.tolMm = Number(value()); break;
      case '--tol-audio-ms': opt.tolAudioMs = Number(value()); break;
      case '--keys': opt.keys = Number(value()); break;
      case '--min-variance': opt.minVariance = Number(value()); break;
      case '--tol-lag-ms': opt.tolLagMs = Number(value()); break;
      case '--min-fill': opt.minFill = Number(value()); break;
      case '--links': opt.links.push(value()); break;
      default: {
        const m = /^(.+\.html):(.+\.csv)(?::(.+\.wav))?$/.exec(a);
        if (!m) throw new Error(`${a}: expected PAGE.html:TRAJ.csv[:INPUT.wav]`);
        opt.pairs.push({ html: m[1], csv: m[2], wav: m[3] });
      }
    }
  }
  if (!opt.pairs.length && !opt.links.length) throw new Error('no PAGE.html:TRAJ.csv given');
  return opt;
}

// The samples of a 16-bit PCM mono WAV, and its rate.
function readWav(bytes) {
  let offset = 12, rate = 0, channels = 0, bits = 0;
  while (offset + 8 <= bytes.length) {
    const id = bytes.toString('ascii', offset, offset + 4), n = bytes.readUInt32LE(offset + 4);
    if (id === 'fmt ') {
      channels = bytes.readUInt16LE(offset + 10);
      rate = bytes.readUInt32LE(offset + 12);
      bits = bytes.readUInt16LE(offset + 22);
    } else if (id === 'data') {
      if (channels !== 1 || bits !== 16) return null;
      const pcm = bytes.subarray(offset + 8, offset + 8 + n);
      return { rate, samples: Array.from({ length: pcm.length >> 1 }, (_, i) => pcm.readInt16LE(2 * i) / 32768) };
    }
    offset += 8 + n + (n & 1);
  }
  return null;
}

class Tally {
  constructor() { this.passed = 0; this.failed = 0; }
  check(ok, name, what, detail) {
    if (ok) this.passed++; else this.failed++;
    console.log(`${ok ? 'PASS' : 'FAIL'} ${name}: ${what}${detail ? ` (${detail})` : ''}`);
  }
}

// Mean and variance of the luminance of a PNG, measured in the page (the
// screenshot goes in as a data: URL).
async function pngVariance(page, png) {
  return page.evaluate(async (b64) => {
    const image = new Image();
    image.src = `data:image/png;base64,${b64}`;
    await image.decode();
    const c = document.createElement('canvas');
    c.width = image.width;
    c.height = image.height;
    const g = c.getContext('2d');
    g.drawImage(image, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let sum = 0, sum2 = 0;
    const n = d.length / 4;
    for (let i = 0; i < d.length; i += 4) {
      const y = 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];
      sum += y;
      sum2 += y * y;
    }
    const mean = sum / n;
    return { width: c.width, height: c.height, mean, variance: sum2 / n - mean * mean };
  }, png.toString('base64'));
}

// The extent of the figure and the reach as drawn in the 3-D view, found
// apart from the page's own framing: the clip loaded again (with the page's
// three.js), posed at motion time t, every mesh's vertices (at most 3000 of
// each) and the path's keys projected through the page's camera
// (intomo.project), clipped to the canvas. Fractions of its width and height.
async function drawnExtent(page, t) {
  return page.evaluate(async (t) => {
    const THREE = window.INTOMO_THREE;
    const d = JSON.parse(document.getElementById('intomo-data').textContent);
    const bytes = Uint8Array.from(atob(d.clip_glb_base64), (c) => c.charCodeAt(0));
    const gltf = await new THREE.GLTFLoader().parseAsync(bytes.buffer, '');
    const clip = gltf.animations.find((a) => a.name === d.animation) || gltf.animations[gltf.animations.length - 1];
    const mixer = new THREE.AnimationMixer(gltf.scene);
    const action = mixer.clipAction(clip);
    action.play();
    action.time = t;
    mixer.update(0);
    gltf.scene.updateMatrixWorld(true);
    const rect = document.getElementById('canvas').getBoundingClientRect();
    let minX = Infinity, maxX = -Infinity, minY = Infinity, maxY = -Infinity;
    const add = (p) => {
      const q = window.intomo.project(p);
      if (!q.inFront) return;
      const x = Math.min(Math.max(q.x, rect.left), rect.right), y = Math.min(Math.max(q.y, rect.top), rect.bottom);
      minX = Math.min(minX, x); maxX = Math.max(maxX, x); minY = Math.min(minY, y); maxY = Math.max(maxY, y);
    };
    gltf.scene.traverse((o) => {
      const position = o.isMesh && o.geometry && o.geometry.getAttribute('position');
      if (!position) return;
      const stride = Math.max(1, Math.ceil(position.count / 3000));
      for (let i = 0; i < position.count; i += stride) {
        const v = o.getVertexPosition(i, new THREE.Vector3()).applyMatrix4(o.matrixWorld);
        add([v.x, v.y, v.z]);
      }
    });
    const rows = d.csv.trim().split('\n').slice(1).map((l) => l.split(',').map(Number));
    for (const r of rows) add([r[2], r[3], r[4]]);
    return minX > maxX ? { width: 0, height: 0 }
      : { width: (maxX - minX) / rect.width, height: (maxY - minY) / rect.height };
  }, t);
}

// Waits for two frames of the page.
const frames = (page) => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));

// At one window size: the layout, the framing at every key, the drawn extent.
async function checkSize(page, name, rows, picks, [w, h], opt, tally) {
  await page.setViewportSize({ width: w, height: h });
  await frames(page);
  const layout = await page.evaluate(() => {
    const box = (id) => document.getElementById(id).getBoundingClientRect().toJSON();
    return { view: box('view'), plot: box('plot'), width: innerWidth, height: innerHeight };
  });
  const inside = (r) => r.left >= 0 && r.top >= 0 && r.right <= layout.width + 0.5 && r.bottom <= layout.height + 0.5;
  const fmt = (r) => `${Math.round(r.left)},${Math.round(r.top)} ${Math.round(r.width)}x${Math.round(r.height)}`;
  tally.check(inside(layout.view) && inside(layout.plot) && layout.view.width >= 0.9 * w && layout.view.height >= 0.4 * h,
    name, `${w}x${h}: the 3-D view and the plot are both in the window, the view ${w}-wide and at least 40 % of its height`,
    `view ${fmt(layout.view)}, plot ${fmt(layout.plot)}`);
  // Every key: the hand, the whole path, the start and the target drawn in
  // the view, in front of the camera.
  const points = rows.map((r) => [r.x, r.y, r.z]);
  let worst = null, outside = 0;
  for (const i of picks) {
    const got = await page.evaluate(async ({ t, points }) => {
      await window.intomo.seek(t);
      const d = JSON.parse(document.getElementById('intomo-data').textContent);
      const all = [window.intomo.handPosition(), d.start_m, d.target_m, ...points];
      const r = document.getElementById('canvas').getBoundingClientRect();
      return { rect: r.toJSON(), at: all.map((p) => window.intomo.project(p)) };
    }, { t: rows[i].time_s, points });
    for (const [k, q] of got.at.entries()) {
      const margin = Math.max(q.x - got.rect.right, got.rect.left - q.x, q.y - got.rect.bottom, got.rect.top - q.y);
      if (margin > 0 || !q.inFront) {
        outside++;
        if (!worst || margin > worst.margin) worst = { margin, t: rows[i].time_s, what: ['the hand', 'the start', 'the target'][k] || `path key ${k - 3}` };
      }
    }
  }
  tally.check(outside === 0, name, `${w}x${h}: at ${picks.length} keys the hand, the path, the start and the target are inside the view`,
    worst ? `${outside} outside; worst ${worst.what} at t = ${worst.t}, ${worst.margin.toFixed(1)} px out` : '');
  const mid = rows[rows.length - 1].time_s / 2;
  await page.evaluate((t) => window.intomo.seek(t), mid);
  const extent = await drawnExtent(page, mid);
  tally.check(Math.max(extent.width, extent.height) >= opt.minFill, name,
    `${w}x${h}: the figure and the reach fill the view`,
    `drawn over ${(100 * extent.width).toFixed(0)} % of its width and ${(100 * extent.height).toFixed(0)} % of its height; need ${(100 * opt.minFill).toFixed(0)} % of one`);
}

// Space, the arrows, Home and End.
async function checkKeys(page, name, rows, tally) {
  const state = () => page.evaluate(() => ({ t: window.intomo.time(), playing: window.intomo.playing() }));
  await page.evaluate(() => window.intomo.seek(0));
  await page.locator('body').click({ position: { x: 2, y: 2 } }); // the keys go to the page
  await page.keyboard.press('Space');
  await page.waitForTimeout(500);
  const on = await state();
  await page.keyboard.press('Space');
  await frames(page);
  const off = await state();
  await page.waitForTimeout(200);
  const still = await state();
  tally.check(on.playing && on.t > 0.05 && !off.playing && Math.abs(still.t - off.t) < 1e-9, name,
    'Space plays, Space again pauses', `after Space: playing ${on.playing} at ${on.t.toFixed(3)} s; after the second: playing ${off.playing}, ${off.t.toFixed(3)} then ${still.t.toFixed(3)} s`);
  // With the Play button focused (clicked), Space still toggles once.
  await page.evaluate(() => window.intomo.seek(0));
  await page.click('#play');
  await page.waitForTimeout(200);
  await page.keyboard.press('Space');
  await frames(page);
  const focused = await state();
  tally.check(!focused.playing, name, 'Space pauses once with the Play button focused', `playing ${focused.playing}`);
  // The arrows step one key.
  const i = Math.floor(rows.length / 3);
  await page.evaluate((t) => window.intomo.seek(t), rows[i].time_s);
  await page.keyboard.press('ArrowRight');
  await frames(page);
  const right = await state();
  await page.keyboard.press('ArrowLeft');
  await page.keyboard.press('ArrowLeft');
  await frames(page);
  const left = await state();
  tally.check(Math.abs(right.t - rows[i + 1].time_s) < 1e-9 && Math.abs(left.t - rows[i - 1].time_s) < 1e-9 && !right.playing,
    name, 'ArrowRight steps one key forward, ArrowLeft one back',
    `from ${rows[i].time_s}: right ${right.t}, want ${rows[i + 1].time_s}; then left twice ${left.t}, want ${rows[i - 1].time_s}`);
  await page.keyboard.press('End');
  await frames(page);
  const end = await state();
  await page.keyboard.press('Home');
  await frames(page);
  const home = await state();
  const T = rows[rows.length - 1].time_s;
  tally.check(Math.abs(end.t - T) < 1e-9 && home.t === 0, name, 'End goes to the end, Home to 0',
    `End ${end.t} (want ${T}), Home ${home.t}`);
}

async function checkPage(context, pair, opt, tally) {
  const name = path.basename(pair.html, '.html');
  const { rows } = readMotionCsv(await readFile(pair.csv, 'utf8'), pair.csv);
  const pageUrl = pathToFileURL(path.resolve(pair.html)).href;
  const page = await context.newPage();
  const consoleErrors = [], stray = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`uncaught: ${e.message}`));
  page.on('request', (r) => {
    const u = r.url();
    if (!(u === pageUrl || u.startsWith('data:') || u.startsWith('blob:'))) stray.push(u);
  });
  try {
    await page.setViewportSize({ width: 800, height: 600 });
    await page.goto(pageUrl);
    const state = await page.waitForFunction(
      () => (window.intomo ? 'ready' : document.querySelector('#status.error') ? 'error' : null),
      null, { timeout: 60000 }).then((h) => h.jsonValue(), (e) => `timeout: ${e.message}`);
    const status = await page.$eval('#status', (e) => e.textContent).catch(() => '');
    tally.check(state === 'ready', name, 'window.intomo is ready', state === 'ready' ? '' : `${state}; ${status}`);
    if (state !== 'ready') return;

    const T = rows[rows.length - 1].time_s;
    const page_info = await page.evaluate(() => ({ title: document.title, summary: document.getElementById('summary').textContent }));
    if (pair.wav) {
      tally.check(page_info.title === path.basename(pair.wav), name, 'the title is the input\'s file name',
        `"${page_info.title}", want "${path.basename(pair.wav)}"`);
    }
    tally.check(/ · drives [^ ]/.test(page_info.summary), name, 'the summary names the joints the clip drives', page_info.summary);
    const duration = await page.evaluate(() => window.intomo.duration);
    tally.check(Math.abs(duration - T) < 1e-6, name, 'intomo.duration is the CSV\'s last time_s',
      `${duration} vs ${T}`);

    // The voice decodes, and its length is the motion's span of the input.
    const voice = await page.evaluate(() => {
      const a = document.getElementById('voice');
      const d = JSON.parse(document.getElementById('intomo-data').textContent);
      return { readyState: a.readyState, error: a.error ? a.error.message || String(a.error.code) : '',
        duration: a.duration, want: d.audio.duration_s, mime: d.audio.mime };
    });
    tally.check(voice.readyState >= 1 && !voice.error && Math.abs(voice.duration - voice.want) <= opt.tolAudioMs / 1000,
      name, 'the voice decodes and spans the motion',
      `${voice.mime}, readyState ${voice.readyState}${voice.error ? `, error ${voice.error}` : ''}, `
      + `${Number(voice.duration).toFixed(4)} s vs ${voice.want.toFixed(4)} s`);

    // Keys across the clip: the first, the last and evenly between.
    const picks = new Set([0, rows.length - 1]);
    for (let k = 1; k < opt.keys - 1; k++) picks.add(Math.round((k * (rows.length - 1)) / (opt.keys - 1)));
    let worstMm = 0, worstAudioMs = 0, worstRow = null, playheadForward = true, lastX = -Infinity;
    for (const i of [...picks].sort((a, b) => a - b)) {
      const r = rows[i];
      const got = await page.evaluate(async (t) => {
        await window.intomo.seek(t);
        return { hand: window.intomo.handPosition(), audio: window.intomo.audioTime(),
          playhead: Number(document.getElementById('playhead').getAttribute('x1')) };
      }, r.time_s);
      const mm = 1000 * Math.hypot(got.hand[0] - r.x, got.hand[1] - r.y, got.hand[2] - r.z);
      const audioMs = 1000 * Math.abs(got.audio - r.audio_time_s);
      if (mm > worstMm || audioMs > worstAudioMs) worstRow = { t: r.time_s, got, want: [r.x, r.y, r.z, r.audio_time_s] };
      worstMm = Math.max(worstMm, mm);
      worstAudioMs = Math.max(worstAudioMs, audioMs);
      if (!(got.playhead > lastX || i === 0)) playheadForward = false;
      lastX = got.playhead;
    }
    const detail = worstRow ? ` (at t = ${worstRow.t}: hand ${worstRow.got.hand.map((v) => v.toFixed(5)).join(',')}, `
      + `audio ${worstRow.got.audio.toFixed(4)} s; CSV ${worstRow.want.map((v) => v.toFixed(5)).join(',')})` : '';
    tally.check(worstMm <= opt.tolMm, name, `handPosition() after seek at ${picks.size} keys is the CSV's x,y,z`,
      `worst ${worstMm.toFixed(4)} mm, tol ${opt.tolMm} mm${worstMm <= opt.tolMm ? '' : detail}`);
    tally.check(worstAudioMs <= opt.tolAudioMs, name, 'audioTime() after seek is the CSV\'s audio_time_s',
      `worst ${worstAudioMs.toFixed(3)} ms, tol ${opt.tolAudioMs} ms${worstAudioMs <= opt.tolAudioMs ? '' : detail}`);
    tally.check(playheadForward, name, 'the plot\'s playhead moves forward with the motion');

    // A click on the plot at 40 % of the motion seeks there.
    const clicked = await page.evaluate(async () => {
      const plot = document.getElementById('plot');
      const box = plot.getBoundingClientRect();
      const scale = box.width / plot.viewBox.baseVal.width;
      const left = 58, right = 14, width = plot.viewBox.baseVal.width;
      const x = box.left + scale * (left + 0.4 * (width - left - right));
      plot.dispatchEvent(new MouseEvent('click', { clientX: x, clientY: box.top + box.height / 2, bubbles: true }));
      await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
      return window.intomo.audioTime();
    });
    const want = rows[0].audio_time_s + 0.4 * (rows[rows.length - 1].audio_time_s - rows[0].audio_time_s);
    tally.check(Math.abs(clicked - want) < 0.01 + opt.tolAudioMs / 1000, name,
      'a click on the plot at 40 % seeks there', `audio ${clicked.toFixed(3)} s, want ${want.toFixed(3)} s`);

    // The voice is the input from active_start_s: decoded by the browser, the
    // lag at which it best matches the input is 0.
    if (pair.wav) {
      const input = readWav(await readFile(pair.wav));
      const lag = input && await page.evaluate(async ({ x, rate }) => {
        const d = JSON.parse(document.getElementById('intomo-data').textContent);
        const bytes = Uint8Array.from(atob(d.audio.base64), (c) => c.charCodeAt(0));
        const y = (await new OfflineAudioContext(1, 1, rate).decodeAudioData(bytes.buffer)).getChannelData(0);
        const start = Math.round(d.audio.start_s * rate), reach = Math.round(0.03 * rate);
        let best = -Infinity, bestLag = 0;
        for (let lag = -reach; lag <= reach; lag++) {
          let sum = 0;
          for (let i = 0; i < y.length; i += 2) {
            const j = start + i + lag;
            if (j >= 0 && j < x.length) sum += y[i] * x[j];
          }
          if (sum > best) { best = sum; bestLag = lag; }
        }
        return (1000 * bestLag) / rate;
      }, { x: input.samples, rate: input.rate });
      tally.check(input && Math.abs(lag) <= opt.tolLagMs, name,
        'the embedded voice is the input from active_start_s', input ? `lag ${lag.toFixed(2)} ms` : `${pair.wav}: not a 16-bit mono WAV`);
    }

    // Play at half speed: the audio plays at half its rate, both it and the
    // playhead move on, and pause stops them.
    const played = await page.evaluate(async () => {
      await window.intomo.seek(0);
      const speedSelect = document.getElementById('speed');
      speedSelect.value = '0.5';
      speedSelect.dispatchEvent(new Event('change'));
      const a = document.getElementById('voice'), head = document.getElementById('playhead');
      const x0 = Number(head.getAttribute('x1')), t0 = window.intomo.audioTime();
      document.getElementById('play').click();
      await new Promise((r) => setTimeout(r, 700));
      const result = { rate: a.playbackRate, paused: a.paused, advanced_s: window.intomo.audioTime() - t0,
        moved: Number(head.getAttribute('x1')) - x0 };
      document.getElementById('play').click();
      await new Promise((r) => requestAnimationFrame(r));
      result.pausedAfter = a.paused;
      return result;
    });
    const audioPerMotion = rows.length > 1
      ? (rows[rows.length - 1].audio_time_s - rows[0].audio_time_s) / (rows[rows.length - 1].time_s - rows[0].time_s) : 1;
    tally.check(Math.abs(played.rate - 0.5 * audioPerMotion) < 1e-9 && !played.paused && played.advanced_s > 0.05
      && played.moved > 0 && played.pausedAfter, name, 'play at 0.5x plays the voice and moves the playhead; pause stops',
      `playbackRate ${played.rate}, playing ${!played.paused}, audio +${played.advanced_s.toFixed(3)} s, `
      + `playhead +${played.moved.toFixed(1)}, paused after ${played.pausedAfter}`);

    // The keys, then the layout and the framing at two window sizes.
    await checkKeys(page, name, rows, tally);
    for (const size of SIZES) await checkSize(page, name, rows, [...picks].sort((a, b) => a - b), size, opt, tally);
    const shotDir0 = path.join(opt.buildDir, 'preview');
    await mkdir(shotDir0, { recursive: true });
    for (const [w, h] of SHOT_SIZES) {
      await page.setViewportSize({ width: w, height: h });
      await page.evaluate((t) => window.intomo.seek(t), T / 2);
      await page.screenshot({ path: path.join(shotDir0, `${name}-${w}x${h}.png`) });
    }
    await page.setViewportSize({ width: 800, height: 600 });

    // The 3-D view at mid-motion is not blank.
    await page.evaluate((t) => window.intomo.seek(t), T / 2);
    const shotDir = path.join(opt.buildDir, 'preview');
    await mkdir(shotDir, { recursive: true });
    const shotPath = path.join(shotDir, `${name}-mid.png`);
    const png = await page.locator('#view').screenshot({ path: shotPath });
    const v = await pngVariance(page, png);
    tally.check(v.variance > opt.minVariance, name, 'the 3-D view at mid-motion is not blank',
      `luminance variance ${v.variance.toFixed(1)} over ${v.width}x${v.height}, need > ${opt.minVariance}; ${shotPath}`);
    const pagePng = path.join(shotDir, `${name}-page.png`);
    await page.screenshot({ path: pagePng, fullPage: true });

    tally.check(consoleErrors.length === 0, name, 'no console errors', consoleErrors.join(' | '));
    tally.check(stray.length === 0, name, 'no request leaves the file (only file://, data:, blob:)',
      stray.length ? stray.join(', ') : '');
  } finally {
    await page.close();
  }
}

// A page whose links name other pages draws them, and they lead there.
async function checkLinks(context, file, tally) {
  const name = path.basename(file, '.html');
  const page = await context.newPage();
  try {
    await page.goto(pathToFileURL(path.resolve(file)).href);
    await page.waitForFunction(() => window.intomo, null, { timeout: 60000 });
    const links = await page.evaluate(() => {
      const l = JSON.parse(document.getElementById('intomo-links').textContent);
      const anchors = [...document.querySelectorAll('#takes a')].map((a) => ({ text: a.textContent, href: a.href }));
      return { l, anchors, nav: document.getElementById('takes').textContent };
    });
    const dir = path.dirname(path.resolve(file));
    const want = [links.l.previous, links.l.next].filter(Boolean)
      .map((l) => pathToFileURL(path.join(dir, l.page)).href);
    tally.check(links.anchors.length === want.length && links.anchors.every((a, k) => a.href === want[k])
      && links.nav.includes(`take ${links.l.take}`), name, 'the page links to the takes before and after it',
      `${links.nav}: ${links.anchors.map((a) => a.href).join(', ')}`);
    if (links.anchors.length) {
      const last = links.anchors[links.anchors.length - 1];
      await page.click(`#takes a >> nth=${links.anchors.length - 1}`);
      await page.waitForURL(last.href, { timeout: 30000 });
      tally.check(page.url() === last.href, name, `"${last.text}" opens that take's page`, page.url());
    }
  } finally {
    await page.close();
  }
}

async function main() {
  let opt;
  try {
    opt = parseArgs(process.argv.slice(2));
  } catch (err) {
    console.error(`preview: ${err.message}\n${USAGE}`);
    return 2;
  }
  const tally = new Tally();
  const blocked = [];
  // Nothing goes out: any network request is refused (and fails its page
  // through the request check above).
  const browser = await openBrowser({
    chromium: opt.chromium,
    allow: (u) => u.startsWith('file:') || u.startsWith('data:') || u.startsWith('blob:'),
    onBlocked: (u) => blocked.push(u),
  });
  try {
    for (const pair of opt.pairs) await checkPage(browser.context, pair, opt, tally);
    for (const file of opt.links) await checkLinks(browser.context, file, tally);
  } finally {
    await browser.close();
  }
  if (blocked.length) console.log(`NOTE blocked: ${blocked.join(', ')}`);
  console.log(`preview: ${tally.passed} passed, ${tally.failed} failed`);
  return tally.failed ? 1 : 0;
}

runMain('preview', main, OVERALL_TIMEOUT_MS);
