// The browser tests' one set-up, Node side (character_test.mjs,
// viewer_test.mjs, preview_test.mjs): headless Chromium through
// playwright-core, kept off every address but the test's own; the test page
// (page.html, with page.js and the test's page_NAME.js) and three.js served
// from 127.0.0.1; the exit status of the whole run.
//
//   servePages(files)        an HTTP server on 127.0.0.1 (an ephemeral port):
//                            /page.html, /page.js, /page_NAME.js, /play.js, three.js
//                            under /three/, and /file/I/NAME: the file NAME (a
//                            plain name) in the folder of files[I], as
//                            fileUrl(files, I) gives it. Resolves to
//                            { origin, log, close() }.
//   fileUrl(files, I, NAME)  the path of /file/I/NAME (NAME: files[I]'s own).
//   openBrowser(options)     Chromium (options.chromium) in a fresh profile;
//                            a request for which options.allow(url) is false
//                            is refused (and given to options.onBlocked).
//                            Resolves to { context, page, close() }.
//   openPage(page, origin, NAME, width, height)
//                            /page.html?page=NAME at width x height, ready.
//   runMain(NAME, main, timeoutMs)
//                            main() resolves to the exit status; a SetupError
//                            (printed "NAME: setup: ...") or a crash is 2, and
//                            so is running past timeoutMs.
// Setup problems (Chromium, playwright-core or three.js missing, Chromium or
// the server not starting) are thrown as SetupError.

import http from 'node:http';
import { access, mkdtemp, readFile, rm, constants } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import process from 'node:process';
import { fileURLToPath } from 'node:url';

export const HERE = path.dirname(fileURLToPath(import.meta.url));
export const THREE_DIR = path.join(HERE, 'node_modules', 'three');
export const DEFAULT_CHROMIUM = '/usr/bin/chromium';

export class SetupError extends Error {}

// WebGL through SwiftShader (no GPU needed), nothing fetched in the background.
const CHROMIUM_ARGS = [
  '--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  '--no-first-run', '--disable-gpu', '--autoplay-policy=no-user-gesture-required',
];

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.json': 'application/json',
  '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.vrm': 'model/gltf-binary',
  '.bin': 'application/octet-stream', '.png': 'image/png', '.jpg': 'image/jpeg',
  '.jpeg': 'image/jpeg',
};

async function needFile(file, what) {
  try { await access(file, constants.R_OK); } catch { throw new SetupError(`${what} is missing: ${file}`); }
}

export function fileUrl(files, index, name = path.basename(files[index])) {
  return `/file/${index}/${encodeURIComponent(name)}`;
}

// The file /file/I/NAME names, or null.
function servedFile(files, pathname) {
  const m = /^\/file\/(\d+)\/([^/\\]+)$/.exec(pathname);
  if (!m || Number(m[1]) >= files.length || m[2] === '.' || m[2] === '..') return null;
  return path.join(path.dirname(files[Number(m[1])]), m[2]);
}

export async function servePages(files) {
  await needFile(path.join(THREE_DIR, 'build', 'three.module.js'),
    'three.js (npm package "three"; "npm ci" in tests/node, or scripts/install-deps)');
  await needFile(path.join(THREE_DIR, 'examples', 'jsm', 'loaders', 'GLTFLoader.js'),
    'three.js\'s GLTFLoader');
  const log = [];
  const server = http.createServer(async (req, res) => {
    try {
      const p = decodeURIComponent(new URL(req.url, 'http://127.0.0.1').pathname);
      let file = null;
      if (p === '/page.html' || /^\/(page(_[a-z]+)?|play)\.js$/.test(p)) {
        file = path.join(HERE, p.slice(1));
      } else if (p.startsWith('/three/')) {
        const f = path.resolve(THREE_DIR, `.${p.slice('/three'.length)}`);
        if (f.startsWith(THREE_DIR + path.sep)) file = f;
      } else {
        file = servedFile(files, p);
      }
      if (!file) throw Object.assign(new Error('not served'), { code: 'ENOENT' });
      const body = await readFile(file);
      res.writeHead(200, {
        'Content-Type': TYPES[path.extname(file).toLowerCase()] || 'application/octet-stream',
        'Cache-Control': 'no-store',
      });
      res.end(body);
    } catch (err) {
      const status = err.code === 'ENOENT' ? 404 : 500;
      log.push(`${req.method} ${req.url}: ${status}`);
      res.writeHead(status, { 'Content-Type': 'text/plain' });
      res.end('not found\n');
    }
  });
  const origin = await new Promise((resolve, reject) => {
    server.once('error', (err) => reject(new SetupError(`cannot start the HTTP server on 127.0.0.1: ${err.message}`)));
    server.listen(0, '127.0.0.1', () => resolve(`http://127.0.0.1:${server.address().port}`));
  });
  return { origin, log, close: () => server.close() };
}

export async function openBrowser({ chromium, viewport = null, allow, onBlocked = () => {} }) {
  try { await access(chromium, constants.X_OK); } catch {
    throw new SetupError(`Chromium not found at ${chromium} (Debian package "chromium": apt-get install chromium, or scripts/install-deps)`);
  }
  let playwright;
  try { playwright = await import('playwright-core'); } catch (err) {
    throw new SetupError(`cannot load npm package "playwright-core" from ${HERE}/node_modules `
      + `("npm ci" in tests/node, or scripts/install-deps): ${err.message.split('\n')[0]}`);
  }
  const profile = await mkdtemp(path.join(os.tmpdir(), 'intomo-chromium-'));
  const removeProfile = () => rm(profile, { recursive: true, force: true }).catch(() => {});
  let context;
  try {
    // The fresh profile goes in as --user-data-dir through launchPersistentContext
    // (playwright refuses that flag in args).
    context = await playwright.chromium.launchPersistentContext(profile, {
      executablePath: chromium, headless: true, args: CHROMIUM_ARGS, timeout: 30000,
      ...(viewport ? { viewport, deviceScaleFactor: 1 } : {}),
    });
  } catch (err) {
    await removeProfile();
    throw new SetupError(`cannot launch Chromium (${chromium}): ${err.message.split('\n')[0]}`);
  }
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (allow(url)) return route.continue();
    onBlocked(url);
    return route.abort('blockedbyclient');
  });
  const page = context.pages()[0] || await context.newPage();
  page.setDefaultTimeout(30000);
  return {
    context, page,
    close: async () => { await context.close().catch(() => {}); await removeProfile(); },
  };
}

export async function openPage(page, origin, name, width, height) {
  await page.goto(`${origin}/page.html?page=${name}&w=${width}&h=${height}`);
  await page.waitForFunction(() => window.intomoReady === true);
}

export function runMain(name, main, timeoutMs) {
  const watchdog = setTimeout(() => {
    console.error(`${name}: gave up after ${timeoutMs / 1000} s`);
    process.exit(2);
  }, timeoutMs);
  watchdog.unref();
  main().then((code) => { process.exitCode = code; }, (err) => {
    console.error(err instanceof SetupError ? `${name}: setup: ${err.message}` : `${name}: ${err.stack || err}`);
    process.exitCode = 2;
  });
}
