// Shared test helpers: the msenv binary, map fixtures, PNG and EXR I/O.

import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { deflateSync, inflateSync, crc32 } from 'node:zlib';

export const WEB = join(dirname(fileURLToPath(import.meta.url)), '..');
export const REPO = join(WEB, '..');

/** The msenv binary from MSENV_BIN; throws (failing the test file) when unset or missing. */
export function msenvBin() {
  const bin = process.env.MSENV_BIN;
  if (!bin) throw new Error('MSENV_BIN is not set: point it at a built msenv binary (e.g. target/release/msenv); the fixtures are made with it');
  if (!existsSync(bin) || !statSync(bin).isFile()) throw new Error(`MSENV_BIN=${bin} does not exist`);
  return bin;
}

export function msenv(args, opts = {}) {
  return execFileSync(msenvBin(), args, { encoding: 'utf8', env: { ...process.env, MSENV_NO_PROGRESS: '1' }, stdio: ['ignore', 'pipe', 'pipe'], ...opts });
}

const temps = [];
process.on('exit', () => {
  if (process.env.MSENV_KEEP_TEMP) return;
  for (const d of temps) rmSync(d, { recursive: true, force: true });
});

/** A fresh temporary folder, removed when the process exits (unless MSENV_KEEP_TEMP is set). */
export function tempDir(tag) {
  const d = mkdtempSync(join(tmpdir(), `msenv-three-${tag}-`));
  temps.push(d);
  return d;
}

export const FORMATS = ['rgba16f', 'rgba32f', 'rgb9e5', 'b10g11r11'];

/**
 * Bakes every format × layout msenv writes (small sizes) from the embedded
 * default panorama into `dir`. Returns [{ layout, format, path }].
 */
export function bakeFixtures(dir, { cubeSize = 16, levels = 5, volumeSize = 16 } = {}) {
  const out = [];
  for (const format of FORMATS) {
    for (const layout of ['cube', 'volume']) {
      const path = join(dir, `${layout}-${format}.ktx2`);
      const size = layout === 'cube' ? ['--size', String(cubeSize), '--levels', String(levels)] : ['--size', String(volumeSize)];
      msenv(['bake', '--layout', layout, ...size, '--format', format, '--quality', 'draft', '-o', path]);
      out.push({ layout, format, path });
    }
  }
  return out;
}

// ---- PNG (8-bit, non-interlaced; grey, RGB, grey+alpha, RGBA) ----

export function decodePng(buf) {
  const sig = [137, 80, 78, 71, 13, 10, 26, 10];
  if (sig.some((b, i) => buf[i] !== b)) throw new Error('not a PNG');
  let p = 8;
  let width = 0;
  let height = 0;
  let ct = 0;
  const idat = [];
  while (p < buf.length) {
    const len = buf.readUInt32BE(p);
    const type = buf.toString('latin1', p + 4, p + 8);
    const data = buf.subarray(p + 8, p + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error('only 8-bit non-interlaced PNGs');
      ct = data[9];
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    p += 12 + len;
  }
  const ch = { 0: 1, 2: 3, 4: 2, 6: 4 }[ct];
  if (!ch) throw new Error(`PNG colour type ${ct} not handled`);
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * ch;
  const px = Buffer.alloc(stride * height);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = px.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? px.subarray((y - 1) * stride, y * stride) : Buffer.alloc(stride);
    for (let x = 0; x < stride; x++) {
      const a = x >= ch ? row[x - ch] : 0;
      const b = up[x];
      const c = x >= ch ? up[x - ch] : 0;
      let v = src[x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const pp = a + b - c;
        const pa = Math.abs(pp - a);
        const pb = Math.abs(pp - b);
        const pc = Math.abs(pp - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      row[x] = v & 255;
    }
  }
  // → RGBA
  const rgba = Buffer.alloc(width * height * 4);
  for (let i = 0; i < width * height; i++) {
    const s = px.subarray(i * ch, i * ch + ch);
    const [r, g, b, a] = ch === 1 ? [s[0], s[0], s[0], 255] : ch === 2 ? [s[0], s[0], s[0], s[1]] : ch === 3 ? [s[0], s[1], s[2], 255] : s;
    rgba[4 * i] = r;
    rgba[4 * i + 1] = g;
    rgba[4 * i + 2] = b;
    rgba[4 * i + 3] = a;
  }
  return { width, height, rgba };
}

export function encodePng(width, height, rgba) {
  const raw = Buffer.alloc((width * 4 + 1) * height);
  for (let y = 0; y < height; y++) Buffer.from(rgba.buffer, rgba.byteOffset + y * width * 4, width * 4).copy(raw, y * (width * 4 + 1) + 1);
  const chunk = (type, data) => {
    const b = Buffer.alloc(12 + data.length);
    b.writeUInt32BE(data.length, 0);
    b.write(type, 4, 'latin1');
    data.copy(b, 8);
    b.writeUInt32BE(crc32(b.subarray(4, 8 + data.length)), 8 + data.length);
    return b;
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(width, 0);
  ihdr.writeUInt32BE(height, 4);
  ihdr[8] = 8;
  ihdr[9] = 6;
  return Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]), chunk('IHDR', ihdr), chunk('IDAT', deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}

// ---- OpenEXR: scanline images, NONE / ZIPS / ZIP compression, HALF or FLOAT channels ----

function halfToFloat(h) {
  const s = h & 0x8000 ? -1 : 1;
  const e = (h >> 10) & 0x1f;
  const m = h & 0x3ff;
  if (e === 0) return s * m * 2 ** -24;
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * 2 ** (e - 15);
}

/** Reads the first channel set; returns { width, height, channels: { name: Float32Array } }. */
export function readExr(path) {
  const b = readFileSync(path);
  if (b.readUInt32LE(0) !== 20000630) throw new Error(`${path}: not an OpenEXR file`);
  let p = 8;
  const attrs = {};
  for (;;) {
    const nameEnd = b.indexOf(0, p);
    const name = b.toString('latin1', p, nameEnd);
    p = nameEnd + 1;
    if (!name) break;
    const typeEnd = b.indexOf(0, p);
    const type = b.toString('latin1', p, typeEnd);
    p = typeEnd + 1;
    const size = b.readUInt32LE(p);
    p += 4;
    attrs[name] = { type, data: b.subarray(p, p + size) };
    p += size;
  }
  const chl = [];
  const cd = attrs.channels.data;
  for (let q = 0; cd[q] !== 0; ) {
    const e = cd.indexOf(0, q);
    const name = cd.toString('latin1', q, e);
    chl.push({ name, type: cd.readInt32LE(e + 1) });
    q = e + 1 + 16;
  }
  const dw = attrs.dataWindow.data;
  const [x0, y0, x1, y1] = [dw.readInt32LE(0), dw.readInt32LE(4), dw.readInt32LE(8), dw.readInt32LE(12)];
  const width = x1 - x0 + 1;
  const height = y1 - y0 + 1;
  const comp = attrs.compression.data[0];
  const linesPer = { 0: 1, 2: 1, 3: 16 }[comp];
  if (!linesPer) throw new Error(`${path}: EXR compression ${comp} not handled by the test reader`);
  const nChunks = Math.ceil(height / linesPer);
  const channels = Object.fromEntries(chl.map((c) => [c.name, new Float32Array(width * height)]));
  const bytesPer = (t) => (t === 1 ? 2 : 4);
  for (let k = 0; k < nChunks; k++) {
    const off = Number(b.readBigUInt64LE(p + 8 * k));
    const y = b.readInt32LE(off) - y0;
    const size = b.readInt32LE(off + 4);
    let data = b.subarray(off + 8, off + 8 + size);
    const lines = Math.min(linesPer, height - y);
    const expect = lines * width * chl.reduce((a, c) => a + bytesPer(c.type), 0);
    if (comp !== 0 && size < expect) {
      const raw = inflateSync(data);
      // undo the predictor, then the byte interleave
      for (let i = 1; i < raw.length; i++) raw[i] = (raw[i - 1] + raw[i] - 128) & 255;
      const out = Buffer.alloc(raw.length);
      const half = (raw.length + 1) >> 1;
      for (let i = 0; i < raw.length; i++) out[i] = i % 2 === 0 ? raw[i >> 1] : raw[half + (i >> 1)];
      data = out;
    }
    let q = 0;
    for (let l = 0; l < lines; l++) {
      for (const c of chl) {
        const dst = channels[c.name];
        for (let x = 0; x < width; x++) {
          dst[(y + l) * width + x] = c.type === 1 ? halfToFloat(data.readUInt16LE(q)) : data.readFloatLE(q);
          q += bytesPer(c.type);
        }
      }
    }
  }
  return { width, height, channels };
}

/** Mean, p99, p99.9 and max of |a − b| per channel (RGB) over pixels where mask[i]. */
export function diffStats(a, b, mask) {
  const per = [[], [], []];
  for (let i = 0; i < mask.length; i++) {
    if (!mask[i]) continue;
    for (let c = 0; c < 3; c++) per[c].push(Math.abs(a[4 * i + c] - b[4 * i + c]));
  }
  return per.map((d) => {
    const s = Int32Array.from(d).sort();
    const q = (f) => (s.length ? s[Math.min(s.length - 1, Math.floor(f * s.length))] : 0);
    return { mean: s.reduce((x, y) => x + y, 0) / Math.max(1, s.length), p99: q(0.99), p999: q(0.999), max: s.length ? s[s.length - 1] : 0, n: s.length };
  });
}
