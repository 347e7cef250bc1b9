// `/jobs/ID/view`: a WebGL2 walk-through of the job's baked scene. The scene's glTF with its
// lightmaps applied exactly as the tracer's diffuse term (docs/tracer.md): outgoing radiance
// L = Kd · H + Ke (Ke on front faces), H bilinear from the lightmap page at TEXCOORD_1, shown
// through image.png's clip operator sRGB_OETF(clamp(L · 2^exposure, 0, 1)). Opens at the job's
// camera. While the job bakes, each finished pass's lightmaps replace the previous ones
// (live/passes/N/); once it succeeded, the final lightmaps (the job's outputs).
// window.radViewer tells tests and scripts what is shown: {status, pass, final, errors}.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { EXRLoader } from 'three/addons/loaders/EXRLoader.js';
import { api, esc, num, stateName } from './common.js';

const id = decodeURIComponent(location.pathname.split('/')[2] || '');
const files = `/api/v1/jobs/${encodeURIComponent(id)}/files/`;
const shown = (window.radViewer = { status: 'loading', pass: 0, final: false, errors: [], frames: 0 });
window.addEventListener('error', (e) => shown.errors.push(String(e.message)));
window.addEventListener('unhandledrejection', (e) => shown.errors.push(String(e.reason?.message || e.reason)));

const canvas = document.getElementById('canvas');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.outputColorSpace = THREE.LinearSRGBColorSpace;  // the shader writes sRGB itself
renderer.setPixelRatio(window.devicePixelRatio || 1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0, 0, 0);
const camera = new THREE.PerspectiveCamera(39.3, 1, 1, 1000);
const exposure = { value: 1 };

const vertexShader = `
in vec3 position; in vec2 uv; in vec2 uv1;
uniform mat4 modelViewMatrix, projectionMatrix;
out vec2 vUv; out vec2 vUv1;
void main() { vUv = uv; vUv1 = uv1; gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); }`;
const fragmentShader = `
precision highp float;
uniform vec3 kd, ke; uniform bool hasKdMap; uniform sampler2D kdMap, lightmap; uniform float exposure;
uniform float alphaFactor, alphaCutoff;  // alpha masks (cutoff < 0: opaque), as the baker's
in vec2 vUv; in vec2 vUv1; out vec4 outColor;
vec3 srgb(vec3 c) { return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c)); }
void main() {
  vec4 tex = hasKdMap ? texture(kdMap, vUv) : vec4(1.0);
  if (alphaCutoff >= 0.0 && alphaFactor * tex.a < alphaCutoff) discard;
  vec3 albedo = kd * tex.rgb;
  // Lightmap rows are stored top row first; the EXR decoder puts the bottom row at t = 0.
  vec3 H = texture(lightmap, vec2(vUv1.x, 1.0 - vUv1.y)).rgb;
  vec3 L = albedo * H + (gl_FrontFacing ? ke : vec3(0.0));
  outColor = vec4(srgb(clamp(L * exposure, 0.0, 1.0)), 1.0);
}`;

const black = new THREE.DataTexture(new Uint8Array([0, 0, 0, 255]), 1, 1);
black.needsUpdate = true;
const pageMaterials = [];  // [{material, page}]
let lightmapNames = [];    // glTF extras.lightmaps: "lightmaps/page_000.exr", ...

function lightmapMaterial(src, page) {
  const ke = src.emissive ? src.emissive.clone().multiplyScalar(src.emissiveIntensity ?? 1) : new THREE.Color(0, 0, 0);
  // Double-sided materials come as mirrored copies (docs/materials.md): front faces only, so
  // the two coplanar sides do not fight; every other surface shows its back (black) as well.
  const copies = !!src.userData?.double_sided_copies;
  const m = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3, vertexShader, fragmentShader, side: copies ? THREE.FrontSide : THREE.DoubleSide,
    uniforms: {
      kd: { value: src.color ? src.color.clone() : new THREE.Color(1, 1, 1) }, ke: { value: ke },
      hasKdMap: { value: !!src.map }, kdMap: { value: src.map || black }, lightmap: { value: black }, exposure,
      alphaFactor: { value: src.opacity ?? 1 }, alphaCutoff: { value: src.alphaTest > 0 ? src.alphaTest : -1 },
    },
  });
  pageMaterials.push({ material: m, page });
  return m;
}

function hud() {
  const label = shown.status === 'error' ? 'error' : shown.final ? `final lightmaps (${shown.pass} passes)` : shown.pass ? `pass ${shown.pass} (baking)` : 'waiting for the first pass';
  document.getElementById('pass').textContent = label;
  document.getElementById('errors').textContent = shown.errors.join('\n');
}

// Resolves once every page of `dir` (a files/ prefix) is on the GPU.
async function loadLightmaps(dir, pass, final) {
  const loader = new EXRLoader().setDataType(THREE.HalfFloatType);
  const textures = await Promise.all(lightmapNames.map((n) => loader.loadAsync(`${files}${dir}${n}`)));
  for (const t of textures) {
    t.minFilter = THREE.LinearFilter; t.magFilter = THREE.LinearFilter; t.generateMipmaps = false;
    t.wrapS = t.wrapT = THREE.ClampToEdgeWrapping; t.needsUpdate = true;
  }
  for (const { material, page } of pageMaterials) {
    const old = material.uniforms.lightmap.value;
    material.uniforms.lightmap.value = textures[page] || black;
    if (old !== black && !textures.includes(old)) old.dispose();
  }
  Object.assign(shown, { pass, final, status: 'ready' });
  hud();
}

async function settingsOf(job) {
  try {
    const r = await fetch(`${files}live/settings.json`);
    if (r.ok) return r.json();
  } catch (e) { /* none */ }
  if (stateName(job.state) === 'succeeded') return (await (await fetch(`${files}report.json`)).json()).settings;
  return null;
}

function placeCamera(settings, bounds) {
  const c = settings?.camera;
  const size = bounds.getSize(new THREE.Vector3()).length() || 1;
  camera.near = size * 1e-3; camera.far = size * 20;
  if (c) {
    camera.fov = c.vertical_fov_deg; camera.up.fromArray(c.up).normalize();
    camera.position.fromArray(c.position); camera.lookAt(new THREE.Vector3().fromArray(c.look_at));
  } else {
    camera.position.copy(bounds.getCenter(new THREE.Vector3())).add(new THREE.Vector3(0, 0, -size));
    camera.lookAt(bounds.getCenter(new THREE.Vector3()));
  }
  camera.updateProjectionMatrix();
  walk.speed = size * 0.25;
}

// First-person controls: WASD (Q/E down/up, Shift faster), drag to look (mouse or touch).
const walk = { keys: new Set(), speed: 1, drag: null };
window.addEventListener('keydown', (e) => walk.keys.add(e.key.toLowerCase()));
window.addEventListener('keyup', (e) => walk.keys.delete(e.key.toLowerCase()));
window.addEventListener('blur', () => walk.keys.clear());
canvas.addEventListener('pointerdown', (e) => { walk.drag = { x: e.clientX, y: e.clientY }; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener('pointerup', () => { walk.drag = null; });
canvas.addEventListener('pointermove', (e) => {
  if (!walk.drag) return;
  const k = (camera.fov * Math.PI) / 180 / canvas.clientHeight;
  camera.rotateOnWorldAxis(camera.up, -(e.clientX - walk.drag.x) * k);
  camera.rotateX(-(e.clientY - walk.drag.y) * k);
  walk.drag = { x: e.clientX, y: e.clientY };
});
function move(dt) {
  const v = new THREE.Vector3();
  const fwd = camera.getWorldDirection(new THREE.Vector3());
  const right = new THREE.Vector3().crossVectors(fwd, camera.up).normalize();
  if (walk.keys.has('w')) v.add(fwd);
  if (walk.keys.has('s')) v.sub(fwd);
  if (walk.keys.has('d')) v.add(right);
  if (walk.keys.has('a')) v.sub(right);
  if (walk.keys.has('e')) v.add(camera.up);
  if (walk.keys.has('q')) v.sub(camera.up);
  if (v.lengthSq() > 0) camera.position.addScaledVector(v.normalize(), walk.speed * dt * (walk.keys.has('shift') ? 4 : 1));
}

function resize() {
  renderer.setSize(window.innerWidth, window.innerHeight, false);
  camera.aspect = window.innerWidth / Math.max(1, window.innerHeight);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
let last = performance.now();
function frame(now) {
  move(Math.min(0.1, (now - last) / 1000));
  last = now;
  renderer.render(scene, camera);
  shown.frames++;
  requestAnimationFrame(frame);
}
// The canvas as PNG (a data: URL) after rendering one frame (tests, screenshots).
shown.snapshot = () => { renderer.render(scene, camera); return canvas.toDataURL('image/png'); };
// The mean of the displayed 8-bit values over the canvas, 0..255 (tests: the scene brightens).
shown.mean = () => {
  renderer.render(scene, camera);
  const c = document.createElement('canvas');
  c.width = canvas.width; c.height = canvas.height;
  const g = c.getContext('2d');
  g.drawImage(canvas, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let sum = 0;
  for (let i = 0; i < d.length; i += 4) sum += d[i] + d[i + 1] + d[i + 2];
  return sum / (3 * c.width * c.height);
};

document.getElementById('exposure').addEventListener('input', (e) => {
  exposure.value = 2 ** Number(e.target.value);
  document.getElementById('ev').textContent = `${Number(e.target.value).toFixed(1)} EV`;
});

async function main() {
  document.getElementById('back').href = `/jobs/${encodeURIComponent(id)}`;
  let job = await api(`jobs/${encodeURIComponent(id)}`);
  document.getElementById('title').textContent = `${job.id} — ${job.scene || ''}`;
  // Wait (over the job's events) until there is something to show: a pass or the outputs.
  let queue = Promise.resolve();
  let loaded = false;
  const ready = new Promise((resolve) => {
    const events = new EventSource(`/api/v1/jobs/${encodeURIComponent(id)}/events`);
    events.onmessage = (m) => {
      job = JSON.parse(m.data);
      const st = stateName(job.state);
      const lp = num(job.progress?.lightmap_pass);
      if (st === 'succeeded' || lp > 0) resolve();
      if (!loaded) return;
      if (st === 'succeeded' && !shown.final)
        queue = queue.then(() => loadLightmaps('', num(job.progress?.passes_done) || shown.pass, true));
      else if (!shown.final && lp > shown.pass) queue = queue.then(() => (shown.final ? null : loadLightmaps(`live/passes/${lp}/`, lp, false)));
      if (st === 'failed' || st === 'cancelled') { shown.errors.push(`job ${st}: ${job.error || ''}`); hud(); }
    };
    events.addEventListener('end', () => events.close());
  });
  hud();
  await ready;
  const succeeded = stateName(job.state) === 'succeeded';
  const base = succeeded ? '' : 'live/';
  const settings = await settingsOf(job);
  const gltf = await new GLTFLoader().loadAsync(`${files}${base}scene.gltf`);
  lightmapNames = gltf.parser.json.extras?.lightmaps || [];
  const prims = gltf.parser.json.meshes.map((m) => m.primitives);
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const a = gltf.parser.associations.get(o) || {};
    const prim = prims[a.meshes]?.[a.primitives ?? 0];
    o.material = lightmapMaterial(o.material, num(prim?.extras?.lightmap_page));
  });
  scene.add(gltf.scene);
  placeCamera(settings, new THREE.Box3().setFromObject(gltf.scene));
  resize();
  loaded = true;
  if (succeeded) await loadLightmaps('', num(job.progress?.passes_done), true);
  else await loadLightmaps(`live/passes/${num(job.progress?.lightmap_pass)}/`, num(job.progress?.lightmap_pass), false);
  // The job may have ended while the scene loaded (its last event then came before `loaded`).
  if (stateName(job.state) === 'succeeded' && !shown.final)
    queue = queue.then(() => loadLightmaps('', num(job.progress?.passes_done) || shown.pass, true));
  requestAnimationFrame(frame);
}

main().catch((e) => { shown.status = 'error'; shown.errors.push(e.message); hud(); });
