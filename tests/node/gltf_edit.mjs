// Small helpers to read, edit and re-pack GLB files (glTF JSON chunk + BIN
// chunk) and to do the 4x4 matrix arithmetic that skins need. Used by
// make_character_variants.mjs and character_test.mjs.
//
// Matrices are column-major arrays of 16 numbers, as glTF stores them.

import { readFileSync, writeFileSync } from 'node:fs';

const GLB_MAGIC = 0x46546c67;
const CHUNK_JSON = 0x4e4f534a;
const CHUNK_BIN = 0x004e4942;

// {json, bin} of a GLB file's bytes (bin: Buffer or null).
export function parseGlb(bytes, file = 'GLB') {
  const b = Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (b.length < 20 || b.readUInt32LE(0) !== GLB_MAGIC) throw new Error(`${file}: not a GLB file`);
  if (b.readUInt32LE(4) !== 2) throw new Error(`${file}: GLB version ${b.readUInt32LE(4)}, not 2`);
  let at = 12;
  let json = null, bin = null;
  while (at + 8 <= b.length) {
    const length = b.readUInt32LE(at), type = b.readUInt32LE(at + 4);
    const body = b.subarray(at + 8, at + 8 + length);
    if (type === CHUNK_JSON && json === null) json = JSON.parse(body.toString('utf8'));
    else if (type === CHUNK_BIN && bin === null) bin = Buffer.from(body);
    at += 8 + length;
  }
  if (!json) throw new Error(`${file}: no JSON chunk`);
  return { json, bin };
}

export function readGlb(file) {
  return parseGlb(readFileSync(file), file);
}

// The glTF JSON of a .glb/.vrm (its first chunk) or a .gltf file.
export function readGltfJson(file) {
  const bytes = readFileSync(file);
  if (bytes.length >= 4 && bytes.readUInt32LE(0) === GLB_MAGIC) return parseGlb(bytes, file).json;
  return JSON.parse(bytes.toString('utf8'));
}

function pad(buf, byte) {
  const extra = (4 - (buf.length % 4)) % 4;
  return extra ? Buffer.concat([buf, Buffer.alloc(extra, byte)]) : buf;
}

// GLB bytes of {json, bin}; buffers[0].byteLength follows the BIN chunk.
export function packGlb({ json, bin }) {
  if (bin && json.buffers && json.buffers[0]) json.buffers[0].byteLength = bin.length;
  const jsonChunk = pad(Buffer.from(JSON.stringify(json), 'utf8'), 0x20);
  const parts = [];
  const header = Buffer.alloc(12);
  const binChunk = bin ? pad(bin, 0) : null;
  const total = 12 + 8 + jsonChunk.length + (binChunk ? 8 + binChunk.length : 0);
  header.writeUInt32LE(GLB_MAGIC, 0);
  header.writeUInt32LE(2, 4);
  header.writeUInt32LE(total, 8);
  parts.push(header);
  const jh = Buffer.alloc(8);
  jh.writeUInt32LE(jsonChunk.length, 0);
  jh.writeUInt32LE(CHUNK_JSON, 4);
  parts.push(jh, jsonChunk);
  if (binChunk) {
    const bh = Buffer.alloc(8);
    bh.writeUInt32LE(binChunk.length, 0);
    bh.writeUInt32LE(CHUNK_BIN, 4);
    parts.push(bh, binChunk);
  }
  return Buffer.concat(parts);
}

export function writeGlb(file, doc) {
  writeFileSync(file, packGlb(doc));
}

// Appends float32 data to the BIN chunk as a new bufferView + accessor and
// returns the accessor's index. type: 'MAT4', 'VEC3', 'SCALAR', ...
export function appendFloatAccessor(doc, values, type) {
  const SIZE = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT4: 16 }[type];
  const f = Float32Array.from(values);
  const count = f.length / SIZE;
  if (!Number.isInteger(count)) throw new Error(`appendFloatAccessor: ${f.length} values for ${type}`);
  const data = Buffer.from(f.buffer);
  const offset = doc.bin ? pad(doc.bin, 0).length : 0;
  doc.bin = Buffer.concat([doc.bin ? pad(doc.bin, 0) : Buffer.alloc(0), data]);
  const json = doc.json;
  json.bufferViews = json.bufferViews || [];
  json.bufferViews.push({ buffer: 0, byteOffset: offset, byteLength: data.length });
  json.accessors = json.accessors || [];
  const accessor = { bufferView: json.bufferViews.length - 1, componentType: 5126, count, type };
  if (type !== 'MAT4') {
    const min = new Array(SIZE).fill(Infinity), max = new Array(SIZE).fill(-Infinity);
    for (let i = 0; i < f.length; i++) {
      min[i % SIZE] = Math.min(min[i % SIZE], f[i]);
      max[i % SIZE] = Math.max(max[i % SIZE], f[i]);
    }
    accessor.min = min;
    accessor.max = max;
  }
  json.accessors.push(accessor);
  packGlb(doc); // keeps buffers[0].byteLength in step
  return json.accessors.length - 1;
}

// Float values of a float accessor (no sparse), as a plain array.
export function readFloatAccessor(doc, index) {
  const json = doc.json;
  const a = json.accessors[index];
  if (a.componentType !== 5126 || a.sparse) throw new Error(`accessor ${index}: not plain float`);
  const SIZE = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT4: 16 }[a.type];
  const bv = json.bufferViews[a.bufferView];
  const stride = bv.byteStride || SIZE * 4;
  const base = (bv.byteOffset || 0) + (a.byteOffset || 0);
  const out = [];
  for (let i = 0; i < a.count; i++) {
    for (let k = 0; k < SIZE; k++) out.push(doc.bin.readFloatLE(base + i * stride + 4 * k));
  }
  return out;
}

// ---------------------------------------------------------------- matrices

export function mat4Identity() {
  return [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}

export function mat4Mul(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
  }
  return o;
}

export function mat4Invert(m) {
  // Gauss-Jordan on a row-major copy.
  const a = [];
  for (let r = 0; r < 4; r++) {
    a.push([m[r], m[4 + r], m[8 + r], m[12 + r], r === 0 ? 1 : 0, r === 1 ? 1 : 0, r === 2 ? 1 : 0, r === 3 ? 1 : 0]);
  }
  for (let c = 0; c < 4; c++) {
    let p = c;
    for (let r = c + 1; r < 4; r++) if (Math.abs(a[r][c]) > Math.abs(a[p][c])) p = r;
    if (Math.abs(a[p][c]) < 1e-300) throw new Error('singular matrix');
    [a[c], a[p]] = [a[p], a[c]];
    const d = a[c][c];
    for (let k = 0; k < 8; k++) a[c][k] /= d;
    for (let r = 0; r < 4; r++) {
      if (r === c) continue;
      const f = a[r][c];
      if (f !== 0) for (let k = 0; k < 8; k++) a[r][k] -= f * a[c][k];
    }
  }
  const o = new Array(16);
  for (let r = 0; r < 4; r++) for (let c = 0; c < 4; c++) o[c * 4 + r] = a[r][4 + c];
  return o;
}

export function mat4FromTRS(t = [0, 0, 0], q = [0, 0, 0, 1], s = [1, 1, 1]) {
  const [x, y, z, w] = q;
  const xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;
  const wx = w * x, wy = w * y, wz = w * z;
  return [
    (1 - 2 * (yy + zz)) * s[0], 2 * (xy + wz) * s[0], 2 * (xz - wy) * s[0], 0,
    2 * (xy - wz) * s[1], (1 - 2 * (xx + zz)) * s[1], 2 * (yz + wx) * s[1], 0,
    2 * (xz + wy) * s[2], 2 * (yz - wx) * s[2], (1 - 2 * (xx + yy)) * s[2], 0,
    t[0], t[1], t[2], 1,
  ];
}

export function nodeLocalMatrix(node) {
  if (Array.isArray(node.matrix)) return node.matrix.slice();
  return mat4FromTRS(node.translation, node.rotation, node.scale);
}

export function transformPoint(m, p) {
  return [0, 1, 2].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
}

// parent index of every node (-1 for roots).
export function parentsOf(json) {
  const parent = new Array(json.nodes.length).fill(-1);
  json.nodes.forEach((n, i) => (n.children || []).forEach((c) => { parent[c] = i; }));
  return parent;
}

// Rest world matrices of all nodes.
export function worldMatrices(json) {
  const parent = parentsOf(json);
  const world = new Array(json.nodes.length).fill(null);
  const get = (i) => {
    if (world[i]) return world[i];
    const local = nodeLocalMatrix(json.nodes[i]);
    world[i] = parent[i] < 0 ? local : mat4Mul(get(parent[i]), local);
    return world[i];
  };
  json.nodes.forEach((_, i) => get(i));
  return world;
}

// q = a b (x y z w).
export function quatMul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}

export function quatAxisAngle(axis, angle) {
  const n = Math.hypot(...axis);
  const s = Math.sin(angle / 2) / n;
  return [axis[0] * s, axis[1] * s, axis[2] * s, Math.cos(angle / 2)];
}

// The rotation of a (rotation x uniform scale) matrix as a quaternion.
export function quatFromMatrix(m) {
  const sx = Math.hypot(m[0], m[1], m[2]), sy = Math.hypot(m[4], m[5], m[6]), sz = Math.hypot(m[8], m[9], m[10]);
  const r = (row, col) => m[col * 4 + row] / [sx, sy, sz][col];
  const tr = r(0, 0) + r(1, 1) + r(2, 2);
  let q;
  if (tr > 0) {
    const s = 2 * Math.sqrt(tr + 1);
    q = [(r(2, 1) - r(1, 2)) / s, (r(0, 2) - r(2, 0)) / s, (r(1, 0) - r(0, 1)) / s, 0.25 * s];
  } else if (r(0, 0) > r(1, 1) && r(0, 0) > r(2, 2)) {
    const s = 2 * Math.sqrt(1 + r(0, 0) - r(1, 1) - r(2, 2));
    q = [0.25 * s, (r(0, 1) + r(1, 0)) / s, (r(0, 2) + r(2, 0)) / s, (r(2, 1) - r(1, 2)) / s];
  } else if (r(1, 1) > r(2, 2)) {
    const s = 2 * Math.sqrt(1 + r(1, 1) - r(0, 0) - r(2, 2));
    q = [(r(0, 1) + r(1, 0)) / s, 0.25 * s, (r(1, 2) + r(2, 1)) / s, (r(0, 2) - r(2, 0)) / s];
  } else {
    const s = 2 * Math.sqrt(1 + r(2, 2) - r(0, 0) - r(1, 1));
    q = [(r(0, 2) + r(2, 0)) / s, (r(1, 2) + r(2, 1)) / s, 0.25 * s, (r(1, 0) - r(0, 1)) / s];
  }
  const n = Math.hypot(...q);
  return q.map((x) => x / n);
}
