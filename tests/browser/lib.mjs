// Shared by the browser tests: playwright-core from server/web/node_modules (npm ci, .ci/install-deps),
// Debian's chromium, and the daemon's API through Node's fetch.
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '../../server/web/package.json'));
export const { chromium } = require('playwright-core');

export const SKIP = 77;

// Chromium headless with WebGL in software (SwiftShader): CI machines have no GPU. Without a display,
// headless chromium paces requestAnimationFrame at 1-2 per second here; `unpaced` adds the two flags that
// lift that, so that playback runs as on a screen (the frame-rate figure needs it; the tests do not).
export async function launch({ unpaced = false } = {}) {
  const executablePath = process.env.CHROMIUM || '/usr/bin/chromium';
  const args = ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'];
  if (unpaced) args.push('--disable-gpu-vsync', '--disable-frame-rate-limit');
  try {
    return await chromium.launch({
      executablePath,
      headless: true,
      args,
    });
  } catch (e) {
    console.log(`SKIP: chromium cannot start (${executablePath}): ${String(e.message).split('\n')[0]}`);
    process.exit(SKIP);
  }
}

// The daemon's address and token from the dashboard URL it logs at start-up (http://HOST:PORT/#token=T,
// the token in the fragment; none with --token-file or --no-token), else from $TENSEGRITY_TOKEN.
export function fromDashboardUrl(url) {
  const parsed = new URL(url);
  const token = new URLSearchParams(parsed.hash.slice(1)).get('token') || process.env.TENSEGRITY_TOKEN || '';
  return { base: parsed.origin, token };
}

// Opens the dashboard in `page` logged in as a user does: through the URL with the token's fragment.
export async function login(page, base, token) {
  await page.goto(token ? `${base}/#token=${encodeURIComponent(token)}` : `${base}/`);
}

// The API for the tests' own calls, with the bearer token (default: $TENSEGRITY_TOKEN).
export function api(base, token = process.env.TENSEGRITY_TOKEN || '') {
  async function call(method, p, body) {
    const headers = body ? { 'Content-Type': 'application/json' } : {};
    if (token) headers.Authorization = `Bearer ${token}`;
    const res = await fetch(base + p, { method, headers, body: body ? JSON.stringify(body) : undefined });
    const text = await res.text();
    let json = null;
    try { json = JSON.parse(text); } catch { /* not JSON */ }
    if (!res.ok) throw new Error(`${method} ${p}: ${res.status} ${text.slice(0, 300)}`);
    return json;
  }
  return { get: (p) => call('GET', p), post: (p, b) => call('POST', p, b) };
}

export async function waitFor(what, fn, timeoutMs = 60000, everyMs = 200) {
  const start = Date.now();
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() - start > timeoutMs) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

// Statistics of a canvas's pixels, read in the page: {mean, spread, hash} over a 64x64 sample.
export async function canvasStats(page, selector) {
  return page.evaluate((sel) => {
    const src = document.querySelector(sel);
    const c = document.createElement('canvas');
    c.width = 64;
    c.height = 64;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0, 64, 64);
    const d = ctx.getImageData(0, 0, 64, 64).data;
    let sum = 0;
    let sum2 = 0;
    let hash = 0;
    for (let i = 0; i < d.length; i += 4) {
      const v = (d[i] + d[i + 1] + d[i + 2]) / 3;
      sum += v;
      sum2 += v * v;
      hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
    }
    const n = d.length / 4;
    const mean = sum / n;
    return { mean, spread: Math.sqrt(Math.max(0, sum2 / n - mean * mean)), hash, pixels: Array.from(d) };
  }, selector);
}

export function pixelDifference(a, b) {
  let changed = 0;
  for (let i = 0; i < a.pixels.length; i += 4) {
    if (Math.abs(a.pixels[i] - b.pixels[i]) + Math.abs(a.pixels[i + 1] - b.pixels[i + 1]) + Math.abs(a.pixels[i + 2] - b.pixels[i + 2]) > 24) changed += 1;
  }
  return changed;
}
