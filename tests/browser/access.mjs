// The dashboard against a daemon with a token and an allowed origin (tests/e2e/browser_test.sh starts it
// with --token-file and --allow-origin http://localhost:ALLOWED):
//   node access.mjs URL TOKEN ALLOWED_PORT FOREIGN_PORT
// The page loads without the token and asks for it; the token entered in the header's field opens the
// API and the live stream (?access_token=) and survives a reload (sessionStorage). Two local TCP
// forwards stand in for `ssh -L` tunnels: through the allowed one the pause button works; through the
// other (an origin the daemon does not know) the daemon refuses the POST and the page says so.
import net from 'node:net';
import { launch, api, waitFor } from './lib.mjs';

const [base, token, allowedPort, foreignPort] = process.argv.slice(2);
if (!base || !token || !allowedPort || !foreignPort) {
  console.error('usage: access.mjs URL TOKEN ALLOWED_PORT FOREIGN_PORT');
  process.exit(2);
}
const daemon = api(base, token);
const target = new URL(base);
const checks = [];
function pass(what) { checks.push(what); console.log(`ok ${checks.length} - ${what}`); }

// A TCP forward from localhost:port to the daemon, as `ssh -L port:127.0.0.1:daemon` would be.
function forward(port) {
  const server = net.createServer((client) => {
    const upstream = net.connect(Number(target.port), target.hostname);
    client.pipe(upstream).pipe(client);
    client.on('error', () => upstream.destroy());
    upstream.on('error', () => client.destroy());
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(Number(port), '127.0.0.1', () => resolve(server));
  });
}

const forwards = [await forward(allowedPort), await forward(foreignPort)];
const browser = await launch();
try {
  // A job that runs until it is paused.
  const job = await daemon.post('/v1/jobs', { name: 'behind a token', algorithm: { name: 'centralized', population: 4, survivors: 2 },
    budget: { generations: 100000 }, episode: { settle_s: 0.1, duration_s: 0.5 }, seed: 5 });
  await waitFor('the job to run', async () => (await daemon.get(`/v1/jobs/${job.id}`)).state === 'running');

  // 1. Without a token the page loads and asks for one.
  const context = await browser.newContext({ viewport: { width: 1280, height: 860 } });
  const page = await context.newPage();
  page.setDefaultTimeout(60000);
  await page.goto(`${base}/`);
  const asked = await page.textContent('#page-error');
  if (!/token/.test(asked)) throw new Error(`the page without a token says: ${asked}`);
  if (await page.$(`#jobs tr[data-job="${job.id}"]`)) throw new Error('jobs are listed without a token');
  pass('without a token the page loads, lists nothing and asks for the token');

  // 2. A wrong token is not enough; the right one opens the list and the live stream.
  await page.fill('#token', 'not-the-token');
  await page.click('#login button[type="submit"]');
  await page.waitForFunction(() => /token/.test(document.querySelector('#page-error')?.textContent || ''));
  await page.fill('#token', token);
  await page.click('#login button[type="submit"]');
  await page.waitForSelector(`#jobs tr[data-job="${job.id}"]`);
  await page.waitForSelector('#live.on', { timeout: 15000 });
  pass('a wrong token still gets the question; the right one lists the jobs, and the stream is live');

  // 3. The token stays for the tab: a reload needs no second entry.
  await page.reload();
  await page.waitForSelector(`#jobs tr[data-job="${job.id}"]`);
  pass('after a reload the token is still in the session');
  await context.close();

  // Through a tunnel on `port`: a fresh tab, the token entered, the job's page, the pause clicked.
  async function pauseThrough(port) {
    const tab = await browser.newContext({ viewport: { width: 1280, height: 860 } });
    const tunnelled = await tab.newPage();
    tunnelled.setDefaultTimeout(60000);
    await tunnelled.goto(`http://localhost:${port}/`);
    await tunnelled.fill('#token', token);
    await tunnelled.click('#login button[type="submit"]');
    await tunnelled.goto(`http://localhost:${port}/#/jobs/${job.id}`);
    await tunnelled.waitForSelector('#pause:not([disabled])');
    await tunnelled.click('#pause');
    return { tab, tunnelled };
  }

  // 4. Through a tunnel whose origin the daemon does not know: the pause is refused (403), and says why.
  const foreign = await pauseThrough(foreignPort);
  await foreign.tunnelled.waitForFunction(() => !document.getElementById('toast').hidden);
  const refusal = await foreign.tunnelled.textContent('#toast');
  if (!/origin/i.test(refusal)) throw new Error(`the refused pause says: ${refusal}`);
  if ((await daemon.get(`/v1/jobs/${job.id}`)).state !== 'running') throw new Error('a foreign origin paused the job');
  pass(`through an origin the daemon does not know, the pause is refused: "${refusal.trim()}"`);
  await foreign.tab.close();

  // 5. Through the tunnel given with --allow-origin, the same button pauses the job.
  const allowed = await pauseThrough(allowedPort);
  await allowed.tunnelled.waitForFunction(() => document.querySelector('#job-state')?.textContent === 'paused', null, { timeout: 20000 });
  if ((await daemon.get(`/v1/jobs/${job.id}`)).state !== 'paused') throw new Error('the allowed origin did not pause the job');
  pass('through the --allow-origin tunnel the pause button pauses the job');
  await allowed.tab.close();
  await daemon.post(`/v1/jobs/${job.id}/cancel`, {});
  console.log(`${checks.length} passed, 0 failed`);
} catch (e) {
  console.log(`not ok - ${e.stack || e}`);
  process.exitCode = 1;
} finally {
  await browser.close();
  for (const f of forwards) f.close();
}
