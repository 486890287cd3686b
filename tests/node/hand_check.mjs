// Plays a character clip in three.js (GLTFLoader in Node, no browser) and
// compares the hand joint's world position at every key with the CSV intomo
// wrote for it.
//
// usage: node hand_check.mjs CLIP.glb TRAJ.csv HAND_NODE [ANIMATION]
//
// Prints "CLIP: N keys, the hand at most D m from the CSV" and exits 1 when
// D is over 1 mm (0.001 in the clip's units) or a number is not finite, 2 on
// a usage or loading problem. ANIMATION defaults to Reach.

import { readFile } from 'node:fs/promises';
import process from 'node:process';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { readMotionCsv } from './motion_csv.mjs';
import { playOnce, poseAt } from './play.js';

const TOLERANCE = 1e-3;

async function main() {
  const [clipPath, csvPath, handName, animationName = 'Reach'] = process.argv.slice(2);
  if (!clipPath || !csvPath || !handName) {
    console.error('usage: node hand_check.mjs CLIP.glb TRAJ.csv HAND_NODE [ANIMATION]');
    return 2;
  }
  const bytes = await readFile(clipPath);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const gltf = await new GLTFLoader().parseAsync(buffer, '');
  const clip = THREE.AnimationClip.findByName(gltf.animations, animationName);
  if (!clip) {
    console.error(`${clipPath}: no animation ${animationName}`);
    return 2;
  }
  const hand = gltf.scene.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(handName));
  if (!hand) {
    console.error(`${clipPath}: no node ${handName}`);
    return 2;
  }
  const { rows } = readMotionCsv(await readFile(csvPath, 'utf8'), csvPath);
  const player = playOnce(gltf.scene, clip);
  let worst = 0;
  const at = new THREE.Vector3();
  for (const row of rows) {
    poseAt(player, gltf.scene, row.t);
    hand.getWorldPosition(at);
    const d = Math.hypot(at.x - row.x, at.y - row.y, at.z - row.z);
    worst = Number.isFinite(d) ? Math.max(worst, d) : Infinity;
  }
  console.log(`${clipPath}: ${rows.length} keys, the hand at most ${worst.toPrecision(3)} from the CSV`);
  return rows.length > 1 && worst <= TOLERANCE ? 0 : 1;
}

main().then((code) => process.exit(code), (e) => {
  console.error(`hand_check: ${e.message}`);
  process.exit(2);
});
