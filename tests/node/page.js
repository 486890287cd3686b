// The browser tests' one page set-up, in the page (page.html loads the test's
// page_NAME.js, which imports this): the renderer, a loaded file in a lit
// scene, an animation played once (play.js), a camera that frames what is
// drawn, and a frame rendered with the pixels that differ from the background
// counted. The test's Node side (browser.mjs) waits for window.intomoReady.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

export { THREE };
export { playOnce, poseAt } from './play.js';

const params = new URLSearchParams(location.search);
export const WIDTH = Number(params.get('w') || 640);
export const HEIGHT = Number(params.get('h') || 480);
// The background colour the blank-frame checks compare against.
export const BACKGROUND = [0x20, 0x28, 0x30];

const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(WIDTH, HEIGHT);
renderer.setClearColor(new THREE.Color().setRGB(
  BACKGROUND[0] / 255, BACKGROUND[1] / 255, BACKGROUND[2] / 255, THREE.SRGBColorSpace), 1);
document.body.appendChild(renderer.domElement);

// The glTF file at url (three.js GLTFLoader) in a lit scene of its own.
export async function loadLit(url) {
  const gltf = await new GLTFLoader().loadAsync(url);
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.5));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  sun.position.set(1, 2, 3);
  scene.add(sun);
  return { gltf, scene };
}

// A camera in direction `view` (from the subject toward the camera) that
// frames all of object; and object's box.
export function frameCamera(object, view) {
  const box = new THREE.Box3().setFromObject(object, true);
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  const radius = Math.max(sphere.radius, 0.05);
  const camera = new THREE.PerspectiveCamera(40, WIDTH / HEIGHT, radius / 100, radius * 100);
  const fit = radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.1;
  camera.position.copy(sphere.center).addScaledVector(new THREE.Vector3(...view).normalize(), fit);
  camera.lookAt(sphere.center);
  camera.updateMatrixWorld(true);
  return { camera, box: { min: box.min.toArray(), max: box.max.toArray() } };
}

function readPixels() {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  return { w, h, px };
}

// Renders scene through camera. The background is read back from a cleared
// frame first (so the count does not depend on colour management), then every
// pixel of the rendered frame that differs from it by more than a few levels
// counts.
export function renderCounting(scene, camera) {
  renderer.setRenderTarget(null);
  renderer.clear(true, true, true);
  const cleared = readPixels();
  const bg = [cleared.px[0], cleared.px[1], cleared.px[2]];
  renderer.render(scene, camera);
  const { w, h, px } = readPixels();
  let differing = 0;
  for (let i = 0; i < px.length; i += 4) {
    const d = Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]);
    if (d > 6) differing++;
  }
  return { width: w, height: h, pixels: w * h, differing, background: bg,
    expectedBackground: BACKGROUND };
}

function webgl() {
  const gl = renderer.getContext();
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  return {
    version: gl.getParameter(gl.VERSION),
    renderer: ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER),
  };
}

// Gives the test api (and webgl()) as window.intomo; the page is ready.
export function ready(api) {
  window.intomo = { ...api, webgl };
  window.intomoReady = true;
}
