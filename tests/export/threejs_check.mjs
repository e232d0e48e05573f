// three.js GLTFLoader in Node: loads a file Stride wrote, plays its animation with an
// AnimationMixer at the times of EXPECTED.json and compares every joint's world position with
// engine's forward kinematics there (bound 1e-4 m). usage: node threejs_check.mjs FILE EXPECTED
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const modules = process.env.STRIDE_JS_MODULES || path.join(path.dirname(new URL(import.meta.url).pathname), '../js/node_modules');
const THREE = await import(pathToFileURL(path.join(modules, 'three/build/three.module.js')).href);
const { GLTFLoader } = await import(pathToFileURL(path.join(modules, 'three/examples/jsm/loaders/GLTFLoader.js')).href);

// Node has no ProgressEvent; three's FileLoader reports progress with one.
if (typeof globalThis.ProgressEvent === 'undefined') {
  globalThis.ProgressEvent = class ProgressEvent extends Event {
    constructor(type, init = {}) { super(type); Object.assign(this, init); }
  };
}

const [file, expectedFile] = process.argv.slice(2);
const expected = JSON.parse(await readFile(expectedFile, 'utf8'));
const bytes = await readFile(file);
const manager = new THREE.LoadingManager();
// External .bin files are handed over as data: URLs (Node's fetch has no file:// support).
const dir = path.dirname(file);
const external = {};
if (file.endsWith('.gltf')) {
  const json = JSON.parse(bytes.toString('utf8'));
  for (const b of json.buffers) {
    if (b.uri && !b.uri.startsWith('data:')) {
      external[b.uri] = 'data:application/octet-stream;base64,' + (await readFile(path.join(dir, b.uri))).toString('base64');
    }
  }
}
manager.setURLModifier((url) => external[url.replace(/^.*\//, '')] || url);
const loader = new GLTFLoader(manager);
const data = file.endsWith('.glb') ? bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength) : bytes.toString('utf8');
const gltf = await new Promise((resolve, reject) => loader.parse(data, '', resolve, reject));
if (gltf.animations.length !== 1) throw new Error(`expected 1 animation, found ${gltf.animations.length}`);
const clip = gltf.animations[0];
const mixer = new THREE.AnimationMixer(gltf.scene);
const action = mixer.clipAction(clip);
action.setLoop(THREE.LoopOnce, 1);
action.clampWhenFinished = true;  // t = duration is the last key, not the first again
action.play();
let skinned = 0;
gltf.scene.traverse((o) => { if (o.isSkinnedMesh) skinned += 1; });
if (skinned !== 1) throw new Error(`expected one skinned mesh, found ${skinned}`);
let worst = 0;
let worstWhere = '';
const v = new THREE.Vector3();
for (let k = 0; k < expected.times.length; ++k) {
  mixer.setTime(expected.times[k]);
  gltf.scene.updateMatrixWorld(true);
  for (const [name, positions] of Object.entries(expected.joints)) {
    // three.js strips the characters of its binding syntax from node names (thigh.L -> thighL).
    const node = gltf.scene.getObjectByName(name) ||
                 gltf.scene.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(name));
    if (!node) throw new Error(`joint ${name} missing`);
    node.getWorldPosition(v);
    const e = positions[k];
    const d = Math.hypot(v.x - e[0], v.y - e[1], v.z - e[2]);
    if (d > worst) { worst = d; worstWhere = `${name} at t=${expected.times[k].toFixed(3)} s`; }
  }
}
console.log(`${file}: ${clip.tracks.length} tracks, duration ${clip.duration.toFixed(3)} s, ` +
            `${expected.times.length} times x ${Object.keys(expected.joints).length} joints: ` +
            `max error ${worst.toExponential(2)} m (${worstWhere})`);
process.exit(worst <= 1e-4 ? 0 : 1);
