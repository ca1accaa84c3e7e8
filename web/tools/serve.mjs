#!/usr/bin/env node
// A tiny static file server on 127.0.0.1 (tests, and `npm run serve -- DIR [PORT]`).

import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.json': 'application/json; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.png': 'image/png',
  '.jpg': 'image/jpeg',
  '.glb': 'model/gltf-binary',
  '.gltf': 'model/gltf+json',
  '.ktx2': 'image/ktx2',
  '.txt': 'text/plain; charset=utf-8',
};

/**
 * Serves `dir` (or several folders, the first that has a path wins);
 * resolves to { server, url, requests } once listening.
 */
export function serve(dir, port = 0) {
  const roots = (Array.isArray(dir) ? dir : [dir]).map((d) => resolve(d));
  const requests = [];
  const server = createServer(async (req, res) => {
    const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    const entry = { method: req.method, path, status: 0 };
    requests.push(entry);
    for (const root of roots) {
      const file = normalize(join(root, path.endsWith('/') ? `${path}index.html` : path));
      if (file !== root && !file.startsWith(root + sep)) {
        entry.status = 403;
        res.writeHead(403).end('forbidden');
        return;
      }
      try {
        if (!(await stat(file)).isFile()) continue;
      } catch {
        continue;
      }
      const body = await readFile(file);
      entry.status = 200;
      // `no-cache`, not `no-store`: the files are never cached stale either
      // way (no validators are sent, so every revalidation is a full 200),
      // but Chromium reports a `no-store` response that a page reads through
      // `response.body.getReader()` (three's FileLoader does) and that
      // arrives in more than one chunk as a failed request (net::ERR_ABORTED)
      // although the page read it to the end — microsoft/playwright#42742.
      // The tests count every failed request as a problem, so that false
      // report failed them at random.
      res.writeHead(200, { 'content-type': TYPES[extname(file).toLowerCase()] ?? 'application/octet-stream', 'cache-control': 'no-cache' });
      res.end(body);
      return;
    }
    entry.status = 404;
    res.writeHead(404, { 'content-type': 'text/plain' }).end('not found');
  });
  return new Promise((ok, fail) => {
    server.once('error', fail);
    server.listen(port, '127.0.0.1', () => ok({ server, url: `http://127.0.0.1:${server.address().port}/`, requests }));
  });
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const dir = [process.argv[2] ?? '.', 'dist/viewer'];
  const { url } = await serve(dir, Number(process.argv[3] ?? 8080));
  console.log(`serving ${dir.join(' + ')} at ${url}`);
}
