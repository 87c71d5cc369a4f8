// Figures of the dashboard (docs/dashboard.md), printed, never asserted:
//   node replay_fps.mjs DASHBOARD_URL [SECONDS]   (the URL the daemon logs, with its token)
// 1. The served assets: every file the page loads (/ and what it references, modules followed through
//    their imports), raw and as sent with Accept-Encoding: gzip.
// 2. How fast the replay plays a 65-s trajectory (settle 5 s + 60 s of control, 30 frames per second)
//    in headless chromium: frames drawn per second of wall time at 1x over SECONDS (default 10) of play.
// It runs a 2-generation job on the daemon to get a policy.
import http from 'node:http';
import { launch, api, fromDashboardUrl, login, waitFor } from './lib.mjs';

const [dashboardUrl, secondsArg] = process.argv.slice(2);
if (!dashboardUrl) { console.error('usage: replay_fps.mjs DASHBOARD_URL [SECONDS]'); process.exit(2); }
const { base, token } = fromDashboardUrl(dashboardUrl);
const seconds = Number(secondsArg || 10);
const daemon = api(base, token);

function fetchRaw(p, gzip) {
  return new Promise((resolve, reject) => {
    http.get(base + p, { headers: { 'Accept-Encoding': gzip ? 'gzip' : 'identity' } }, (res) => {
      let n = 0;
      const chunks = [];
      res.on('data', (d) => { n += d.length; chunks.push(d); });
      res.on('end', () => resolve({ bytes: n, text: gzip ? '' : Buffer.concat(chunks).toString('utf8'), encoding: res.headers['content-encoding'] || 'identity' }));
    }).on('error', reject);
  });
}

// 1. Assets.
const index = await fetchRaw('/', false);
const imports = JSON.parse(index.text.match(/<script type="importmap">([\s\S]*?)<\/script>/)[1]).imports;
const queue = ['/', ...[...index.text.matchAll(/(?:href|src)="(\/assets\/[^"]+)"/g)].map((m) => m[1])];
const seen = new Set();
let raw = 0;
let gzipped = 0;
const rows = [];
while (queue.length) {
  const p = queue.shift();
  if (seen.has(p)) continue;
  seen.add(p);
  const plain = await fetchRaw(p, false);
  const packed = await fetchRaw(p, true);
  raw += plain.bytes;
  gzipped += packed.bytes;
  rows.push(`${p} ${plain.bytes} ${packed.bytes} (${packed.encoding})`);
  if (p.endsWith('.js')) {
    for (const m of plain.text.matchAll(/(?:import|export)\s[^'"]*?from\s*['"]([^'"]+)['"]/g)) {
      const spec = m[1];
      const resolved = imports[spec] || (spec.startsWith('./') ? p.replace(/[^/]+$/, '') + spec.slice(2) : null);
      if (resolved) queue.push(resolved);
    }
  }
}
for (const r of rows) console.log(`asset ${r}`);
console.log(`assets: ${seen.size} files, ${raw} bytes, ${gzipped} bytes with gzip`);

// 2. The replay's frame rate.
const job = await daemon.post('/v1/jobs', { name: 'fps', algorithm: { name: 'centralized', population: 4, survivors: 2 },
  budget: { generations: 2 }, episode: { settle_s: 0.1, duration_s: 0.5 }, seed: 2 });
await waitFor('the job', async () => (await daemon.get(`/v1/jobs/${job.id}`)).state === 'completed', 120000, 300);
const best = await daemon.get(`/v1/jobs/${job.id}/best`);
const episode = JSON.stringify({ settle_s: 5, duration_s: 60 });
const browser = await launch({ unpaced: true });
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 860 } });
  await login(page, base, token);
  const t0 = Date.now();
  await page.goto(`${base}/#/policies/${best.id}?fps=30&episode=${encodeURIComponent(episode)}`);
  await page.waitForFunction(() => window.__replay, null, { timeout: 300000 });
  const loaded = (Date.now() - t0) / 1000;
  const info = await page.evaluate(() => ({ frames: window.__replay.replays[0].frames.length, duration: window.__replay.duration }));
  const result = await page.evaluate(async (s) => {
    const p = window.__replay;
    p.seek(0);
    const before = p.drawn;
    const start = performance.now();
    p.play();
    await new Promise((r) => setTimeout(r, s * 1000));
    p.pause();
    const wall = (performance.now() - start) / 1000;
    const drawn = p.drawn - before;
    // The renderer's own rate: frames drawn back to back for 3 s, stepping through the trajectory.
    const t1 = performance.now();
    let n = 0;
    while (performance.now() - t1 < 3000) { p.seek((n * 0.5) % p.duration); n += 1; }
    return { drawn, wall, played: p.time, backToBack: n / ((performance.now() - t1) / 1000) };
  }, seconds);
  console.log(`replay: ${info.frames} frames, ${info.duration.toFixed(1)} s of trajectory, loaded (simulated and parsed) in ${loaded.toFixed(1)} s`);
  console.log(`replay_fps: ${(result.drawn / result.wall).toFixed(1)} frames/s while playing at 1x for ${result.wall.toFixed(1)} s of wall time; ${result.backToBack.toFixed(1)} frames/s drawn back to back (1280x860 viewport, headless chromium ${browser.version()}, WebGL in software)`);
} finally {
  await browser.close();
}
