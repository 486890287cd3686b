// The character test's page (character_test.mjs; page.html?page=character):
// it loads glTF/VRM files with three.js GLTFLoader and reports, by glTF node
// index, what three.js computes: rest world positions, and world positions and
// matrices while one named animation plays once; it renders a pose for the
// screenshot. The test does the comparisons.
import { THREE, loadLit, playOnce, poseAt, frameCamera, renderCounting, ready } from './page.js';

const loaded = [];  // { gltf, scene, byIndex: Object3D[], player }

async function load(url) {
  const { gltf, scene } = await loadLit(url);
  const count = (gltf.parser.json.nodes || []).length;
  const byIndex = new Array(count).fill(null);
  gltf.scene.traverse((o) => {
    const a = gltf.parser.associations.get(o);
    if (a && Number.isInteger(a.nodes) && !byIndex[a.nodes]) byIndex[a.nodes] = o;
  });
  scene.updateMatrixWorld(true);
  const skeletons = new Set();
  let skinnedMeshes = 0;
  gltf.scene.traverse((o) => { if (o.isSkinnedMesh) { skinnedMeshes++; skeletons.add(o.skeleton); } });
  loaded.push({ gltf, scene, byIndex, player: null });
  return {
    handle: loaded.length - 1,
    animations: gltf.animations.map((a) => ({ name: a.name, duration: a.duration,
      tracks: a.tracks.map((t) => ({ name: t.name, times: t.times.length,
        linear: t.getInterpolation() === THREE.InterpolateLinear })) })),
    nodes: count,
    found: byIndex.filter(Boolean).length,
    skinnedMeshes,
    skeletons: skeletons.size,
  };
}

function positions(h) {
  const v = new THREE.Vector3();
  return loaded[h].byIndex.map((o) => (o ? o.getWorldPosition(v).toArray() : null));
}

function play(h, name) {
  const s = loaded[h];
  const clip = s.gltf.animations.find((a) => a.name === name);
  if (!clip) throw new Error(`no animation named ${name}`);
  s.player = playOnce(s.gltf.scene, clip);
  return clip.duration;
}

// At each time: world positions of every node, and world matrices of `matrices`.
function sample(h, times, matrices) {
  const s = loaded[h];
  return times.map((t) => {
    poseAt(s.player, s.scene, t);
    const world = {};
    for (const i of matrices) world[i] = s.byIndex[i].matrixWorld.toArray();
    return { t, positions: positions(h), world };
  });
}

// Renders the pose at t seen from direction view (unit vector from the
// subject), framing the whole character; returns where the point `mark`
// (world) falls in the frame and the share of pixels that differ from the
// background.
function render(h, t, view, mark) {
  const s = loaded[h];
  poseAt(s.player, s.scene, t);
  const { camera } = frameCamera(s.gltf.scene, view);
  const r = renderCounting(s.scene, camera);
  const p = new THREE.Vector3(...mark).project(camera);
  return { ink: r.differing / r.pixels, mark: [p.x, p.y, p.z] };
}

// The world matrix of node i as loaded (no animation played on this file).
function restMatrix(h, i) {
  return loaded[h].byIndex[i].matrixWorld.toArray();
}

ready({ load, positions, play, sample, render, restMatrix });
