// Headless Chromium (Debian's, through playwright-core) with WebGL2 on
// SwiftShader, and a page wrapper that records every console error, page
// error, failed request and HTTP error, so a test can fail on any of them.

import { chromium } from 'playwright-core';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const CHROMIUM = process.env.CHROMIUM_BIN ?? '/usr/bin/chromium';

export const CHROMIUM_ARGS = [
  '--headless',
  '--no-sandbox',
  '--disable-gpu',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader',
  '--force-color-profile=srgb',
];

export async function launch() {
  if (!existsSync(CHROMIUM)) throw new Error(`${CHROMIUM} not found: apt-get install chromium (or set CHROMIUM_BIN)`);
  const profile = mkdtempSync(join(tmpdir(), 'msenv-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: [...CHROMIUM_ARGS, `--user-data-dir=${profile}`].filter((a) => !a.startsWith('--user-data-dir')),
    viewport: { width: 800, height: 600 },
    deviceScaleFactor: 1,
  });
  return {
    context,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** Opens a page that records problems; `problems()` lists them. */
export async function openPage(context, url, { allow = [] } = {}) {
  const page = await context.newPage();
  const problems = [];
  const allowed = (t) => allow.some((re) => re.test(t));
  page.on('console', (m) => {
    if (m.type() === 'error' && !allowed(m.text())) problems.push(`console error: ${m.text()}`);
  });
  page.on('pageerror', (e) => {
    if (!allowed(e.message)) problems.push(`page error: ${e.message}`);
  });
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => {
    if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  await page.goto(url);
  return { page, problems };
}

export async function waitReady(page, timeout = 60_000) {
  await page.waitForFunction(() => window.__msenvReady === true || document.getElementById('error')?.textContent, null, { timeout });
  const err = await page.evaluate(() => document.getElementById('error')?.textContent ?? '');
  if (err) throw new Error(`viewer error: ${err}`);
}

/** The viewer's current frame: { width, height, rgba: Buffer (top row first) }. */
export async function pixels(page) {
  const p = await page.evaluate(() => window.__msenv.pixels());
  return { width: p.width, height: p.height, rgba: Buffer.from(p.rgba, 'base64') };
}

export function meanAbsDiff(a, b) {
  let s = 0;
  for (let i = 0; i < a.length; i++) if (i % 4 !== 3) s += Math.abs(a[i] - b[i]);
  return s / ((a.length / 4) * 3);
}
