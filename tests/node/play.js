// An animation played once and held at its end, and the pose at a time: the
// same in the browser tests' pages (page.js; "three" through page.html's
// import map) and in three.js under Node (hand_check.mjs, reach_body.mjs).
import * as THREE from 'three';

// Plays clip on root once (LoopOnce, held at its end): { mixer, action }.
export function playOnce(root, clip) {
  const mixer = new THREE.AnimationMixer(root);
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  return { mixer, action };
}

// The pose at t s of what playOnce plays, with scene's world matrices.
export function poseAt(player, scene, t) {
  player.action.time = t;
  player.mixer.update(0);
  scene.updateMatrixWorld(true);
}
