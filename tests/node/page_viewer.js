// The viewer test's page (viewer_test.mjs; page.html?page=viewer): one clip
// loaded with three.js GLTFLoader, its animation "Reach" played once, and
// window.intomo for the test:
//   load(url)            -> what the clip holds (animation, tracks, node names)
//   sample(times, names) -> world positions of the named nodes at those times
//   render(t)            -> renders the pose at t, framed by the camera, and
//                           counts the pixels that differ from the background
// The test does the comparisons; the page only reports what three.js computes.
import { THREE, loadLit, playOnce, poseAt, frameCamera, renderCounting, ready } from './page.js';

// The character faces +Z and reaches forward: looked at from its right, in
// front and above.
const VIEW = [1, 0.45, 0.7];

let state = null;  // { gltf, scene, player, camera }

function describeTrack(track) {
  return {
    name: track.name,
    times: track.times.length,
    valueSize: track.getValueSize(),
    interpolation: track.getInterpolation() === THREE.InterpolateLinear ? 'LINEAR'
      : track.getInterpolation() === THREE.InterpolateDiscrete ? 'STEP'
      : track.getInterpolation() === THREE.InterpolateSmooth ? 'SMOOTH' : 'OTHER',
    firstTime: track.times.length ? track.times[0] : null,
    lastTime: track.times.length ? track.times[track.times.length - 1] : null,
  };
}

// The named ancestors of a node, root first (for hierarchy checks).
function ancestry(node) {
  const names = [];
  for (let o = node.parent; o; o = o.parent) if (o.name) names.unshift(o.name);
  return names;
}

function pose(t) {
  if (state.player) poseAt(state.player, state.scene, t);
}

async function load(url) {
  const { gltf, scene } = await loadLit(url);
  const clip = gltf.animations.find((a) => a.name === 'Reach') || null;
  const nodeNames = [];
  const parents = {};
  gltf.scene.traverse((o) => {
    if (o !== gltf.scene && o.name) {
      nodeNames.push(o.name);
      parents[o.name] = ancestry(o);
    }
  });
  state = { gltf, scene, player: clip ? playOnce(gltf.scene, clip) : null };
  if (clip) pose(clip.duration / 2);
  const framed = frameCamera(scene, VIEW);
  state.camera = framed.camera;
  return {
    animations: gltf.animations.map((a) => a.name),
    duration: clip ? clip.duration : null,
    tracks: clip ? clip.tracks.map(describeTrack) : [],
    nodes: nodeNames,
    ancestry: parents,
    box: framed.box,
  };
}

function sample(times, names) {
  const v = new THREE.Vector3();
  const nodes = names.map((n) => state.gltf.scene.getObjectByName(n) || null);
  return times.map((t) => {
    pose(t);
    const out = { t };
    names.forEach((n, i) => {
      out[n] = nodes[i] ? nodes[i].getWorldPosition(v).toArray() : null;
    });
    return out;
  });
}

// Renders the pose at t and counts the pixels that differ from the background.
function render(t) {
  pose(t);
  return renderCounting(state.scene, state.camera);
}

ready({ load, sample, render });
