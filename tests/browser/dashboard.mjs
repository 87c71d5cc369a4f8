// The dashboard in a real browser against a live daemon (tests/e2e/browser_test.sh starts it):
//   node dashboard.mjs DASHBOARD_URL ARTIFACTS_DIR
// DASHBOARD_URL is the one the daemon logs, with its default token in the fragment (…/#token=T). Opens it
// (the page keeps the token and takes it out of the address bar; without it a page asks for one), submits a job through the form and sees it in the list, sees its curve gain points while it
// runs, pauses it from its page, replays its best policy (the canvas draws a non-blank image that
// changes between two frames), sees a validation error beside a bad field, and sees one band per arm on
// an experiment's page. Screenshots go to ARTIFACTS_DIR.
import fs from 'node:fs';
import path from 'node:path';
import { launch, api, fromDashboardUrl, waitFor, canvasStats, pixelDifference } from './lib.mjs';

const [dashboardUrl, artifacts] = process.argv.slice(2);
if (!dashboardUrl || !artifacts) { console.error('usage: dashboard.mjs DASHBOARD_URL ARTIFACTS_DIR'); process.exit(2); }
const { base, token } = fromDashboardUrl(dashboardUrl);
fs.mkdirSync(artifacts, { recursive: true });
const daemon = api(base, token);
const checks = [];
function pass(what) { checks.push(what); console.log(`ok ${checks.length} - ${what}`); }

const browser = await launch();
const page = await browser.newPage({ viewport: { width: 1280, height: 860 } });
page.setDefaultTimeout(90000);  // a loaded CI machine draws slowly (screenshots wait for a frame)
const consoleErrors = [];
page.on('pageerror', (e) => consoleErrors.push(String(e)));
// The 422 of the validation step is logged by the browser as a failed resource: expected.
page.on('console', (m) => { if (m.type() === 'error' && !/status of 422/.test(m.text())) consoleErrors.push(m.text()); });
const shot = (name) => page.screenshot({ path: path.join(artifacts, `${name}.png`) });

try {
  // An experiment runs in the background meanwhile: 3 arms x 2 runs of a tiny job.
  const experiment = await daemon.post('/v1/experiments', {
    name: 'browser test', runs: 2, vary: { 'algorithm.population': [4, 6, 8] },
    base: { algorithm: { name: 'centralized', survivors: 2 }, budget: { generations: 4 }, episode: { settle_s: 0.1, duration_s: 0.5 }, seed: '9007199254740993' },
  });  // 2^53 + 1, given as its digits: past what a JavaScript number holds (the runs table shows it exactly)

  // 1. The start page through the logged URL: the token is taken from the fragment (which no request
  // carries), kept for the tab and removed from the address bar and the history; the jobs list, live.
  if (!token) throw new Error(`the dashboard URL carries no token: ${dashboardUrl}`);
  const requested = [];
  page.on('request', (r) => requested.push(r.url()));
  const entriesBefore = await page.evaluate(() => history.length);  // the new tab's about:blank
  await page.goto(dashboardUrl);
  await page.waitForSelector('#jobs');
  await page.waitForSelector('#live.on', { timeout: 10000 });
  if (page.url() !== `${base}/`) throw new Error(`the address bar still shows ${page.url()}`);
  const kept = await page.evaluate(() => ({ stored: sessionStorage.getItem('tensegrityd.token'), field: document.getElementById('token').value, entries: history.length }));
  if (kept.stored !== token || kept.field !== token) throw new Error(`the token was not kept: ${JSON.stringify(kept)}`);
  if (kept.entries !== entriesBefore + 1) throw new Error(`the history grew by ${kept.entries - entriesBefore} entries (the URL with the token stayed)`);
  const leaked = requested.filter((u) => u.includes(token) && !u.startsWith(`${base}/v1/events?access_token=`));
  if (leaked.length) throw new Error(`requests carried the token in their URL: ${leaked.join(', ')}`);
  pass('the logged URL (…/#token=…) logs in: the token is kept, gone from the address bar and history, the jobs list is live');

  // 1b. The same page without the fragment, in a fresh tab: it asks for the token and lists nothing.
  const stranger = await browser.newContext();
  const strangerPage = await stranger.newPage();
  await strangerPage.goto(`${base}/`);
  await strangerPage.waitForSelector('#page-error');
  const asked = await strangerPage.textContent('#page-error');
  if (!/token/.test(asked)) throw new Error(`the page without a token says: ${asked}`);
  await stranger.close();
  pass('without the token a fresh tab lists nothing and asks for it');

  // 1c. The link pasted into a tab already showing the dashboard (only the fragment changes).
  const pasted = await browser.newContext();
  const pastedPage = await pasted.newPage();
  await pastedPage.goto(`${base}/#/jobs`);
  await pastedPage.waitForSelector('#page-error');
  await pastedPage.goto(dashboardUrl);
  await pastedPage.waitForSelector('#jobs');
  if (pastedPage.url() !== `${base}/`) throw new Error(`after pasting, the address bar shows ${pastedPage.url()}`);
  await pasted.close();
  pass('the link pasted into an open dashboard tab logs in too');

  // 2. Submit through the form; the job page opens.
  await page.goto(`${base}/#/submit`);
  await page.waitForSelector('#submit-form');
  await page.selectOption('#algorithm', 'centralized');
  const fill = async (name, value) => page.fill(`#submit-form [name="${name}"]`, String(value));
  await fill('name', 'from the browser');
  await fill('algorithm.population', 6);
  await fill('algorithm.survivors', 2);
  await fill('budget.generations', 20000);  // runs until paused
  await fill('episode.settle_s', 0.1);
  await fill('episode.duration_s', 0.5);
  // The estimate follows the edits: centralized evaluates its 6 members in generation 1 and its 2
  // mutated copies in each of the 19,999 others (a deterministic objective: nothing re-evaluated), plus
  // the 10 test seeds; every episode is (0.1 + 0.5) s / 1 ms = 600 steps.
  const episodes = 6 + 19999 * 2 + 10;
  await page.waitForSelector(`#estimate[data-episodes="${episodes}"]`, { timeout: 30000 });
  const estimate = await page.evaluate(() => ({ ...document.getElementById('estimate').dataset, text: document.getElementById('estimate').textContent }));
  const core = Number(estimate.coreSeconds), wall = Number(estimate.wallSeconds), slots = Number(estimate.slots);
  // Plausible: physics steps are episodes x 600; a step costs between 0.1 us and 1 ms of a core; the
  // wall time is at least the core time spread over the slots, and at most all of it on one.
  const perStep = core / Number(estimate.physicsSteps);
  if (Number(estimate.physicsSteps) !== episodes * 600) throw new Error(`physics steps: ${JSON.stringify(estimate)}`);
  if (!(perStep > 1e-7 && perStep < 1e-3)) throw new Error(`core time per step ${perStep} s: ${JSON.stringify(estimate)}`);
  if (!(wall >= core / slots * 0.99 && wall <= core * 1.01)) throw new Error(`wall time ${wall} s for ${core} core-s on ${slots} slots`);
  if (!/core-hours/.test(estimate.text) || !/on \d+ evaluation slot/.test(estimate.text)) throw new Error(`estimate text: ${estimate.text}`);
  await page.locator('#estimate').scrollIntoViewIfNeeded();
  await shot('submit-estimate');
  pass(`the form shows the dry run's estimate as the spec is edited: ${episodes} episodes, ${core.toFixed(1)} core-s, ${wall.toFixed(1)} s wall on ${slots} slots`);
  await page.click('#submit');
  await page.waitForURL(/#\/jobs\/\d+$/);
  const jobId = page.url().match(/#\/jobs\/(\d+)$/)[1];
  pass(`the form submitted job ${jobId}`);

  // 3. Its curve gains points while it runs.
  const points = async () => Number((await page.textContent('#curve-points')).match(/\d+/)?.[0] || 0);
  const first = await waitFor('a first generation on the curve', async () => { const n = await points(); return n >= 2 && n; });
  const later = await waitFor('more generations on the curve', async () => { const n = await points(); return n > first && n; });
  await page.waitForSelector('#curve canvas');
  await shot('job-running');
  pass(`the curve grew from ${first} to ${later} generations while the job ran`);

  // 4. Pause it from its page.
  await page.waitForSelector('#pause:not([disabled])');
  await page.click('#pause');
  await page.waitForFunction(() => document.querySelector('#job-state')?.textContent === 'paused', null, { timeout: 20000 });
  const paused = await daemon.get(`/v1/jobs/${jobId}`);
  if (paused.state !== 'paused') throw new Error(`state after pause: ${paused.state}`);
  pass('the pause button paused the job (the API agrees)');
  // Its event log, from the store: the creation first (oldest at the bottom), the pause on top.
  await page.waitForFunction(() => /-> paused/.test(document.querySelector('#job-events li')?.textContent || ''), null, { timeout: 20000 });
  const logged = await page.$$eval('#job-events li', (items) => items.map((li) => li.textContent));
  const stored = (await daemon.get(`/v1/jobs/${jobId}/events`)).events.map((e) => e.message);
  if (!logged[logged.length - 1].includes('created as queued') || logged.length !== stored.length) {
    throw new Error(`event log on the page: ${JSON.stringify(logged)}; stored: ${JSON.stringify(stored)}`);
  }
  pass(`the job page lists the job's ${logged.length} stored events, the pause on top`);

  // 5. The list shows it, and a job's condition as its spec has it (a job paused before it ran), in the
  // words the Condition schema declares (x-summary).
  const conditioned = await daemon.post('/v1/jobs', { name: 'conditions', algorithm: { name: 'random' },
    condition: { noise: 0.1, broken_cables: [3], start_jitter_m: 0.05, obstacles: { density_per_100m2: 2 } }, budget: { generations: 1000 }, episode: { settle_s: 0.1, duration_s: 0.5 } });
  await daemon.post(`/v1/jobs/${conditioned.id}/pause`, {});
  const sloped = await daemon.post('/v1/jobs', { name: 'slope', algorithm: { name: 'random' },
    condition: { slope_deg: 10, slope_direction_rad: 1.5, max_speed_m_s: 4 }, budget: { generations: 1000 }, episode: { settle_s: 0.1, duration_s: 0.5 } });
  await daemon.post(`/v1/jobs/${sloped.id}/pause`, {});
  await page.goto(`${base}/#/jobs`);
  const conditionCell = await page.textContent(`#jobs tr[data-job="${conditioned.id}"]`);
  if (!conditionCell.includes('noise 0.1, broken 3, jitter 0.05 m, obstacles 2/100 m²')) throw new Error(`condition in the list: ${conditionCell}`);
  // A field declared as not shown (max_speed_m_s) is not.
  const slopeCell = await page.textContent(`#jobs tr[data-job="${sloped.id}"] td:nth-child(5)`);
  if (slopeCell !== 'slope 10° toward 1.5 rad') throw new Error(`slope condition in the list: ${slopeCell}`);
  await page.waitForSelector(`#jobs tr[data-job="${jobId}"]`);
  const rowText = await page.textContent(`#jobs tr[data-job="${jobId}"]`);
  if (!rowText.includes('from the browser') || !rowText.includes('centralized') || !rowText.includes('paused')) throw new Error(`row: ${rowText}`);
  await shot('jobs');
  pass('the job appears in the list with its name, algorithm and state, and a condition reads as its spec has it');

  // 6. A validation error beside its field.
  await page.goto(`${base}/#/submit`);
  await page.waitForSelector('#submit-form');
  await page.selectOption('#algorithm', 'centralized');
  await fill('episode.duration_s', -1);
  await page.click('#submit');
  const err = await page.waitForSelector('.field[data-field="episode.duration_s"].invalid .field-error');
  const message = await err.textContent();
  if (!message.trim()) throw new Error('empty field error');
  await shot('validation');
  pass(`the 422 is shown beside episode.duration_s: "${message.trim()}"`);

  // 7. The replay of its best policy draws, and frames differ.
  const best = await daemon.get(`/v1/jobs/${jobId}/best`);
  await page.goto(`${base}/#/policies/${best.id}`);
  await page.waitForFunction(() => window.__replay, null, { timeout: 60000 });
  await page.waitForSelector('#view-a canvas');
  await page.evaluate(() => window.__replay.seek(0));
  const a = await canvasStats(page, '#view-a canvas');
  await page.evaluate(() => window.__replay.seek(window.__replay.duration * 0.9));
  const b = await canvasStats(page, '#view-a canvas');
  if (a.spread < 5) throw new Error(`the replay canvas is blank (spread ${a.spread.toFixed(2)})`);
  const changed = pixelDifference(a, b);
  if (changed < 10) throw new Error(`two frames differ in only ${changed} of 4096 sampled pixels`);
  await page.evaluate(() => window.__replay.seek(window.__replay.duration * 0.5));
  await shot('replay');
  pass(`the replay draws (pixel spread ${a.spread.toFixed(1)}) and ${changed} of 4096 sampled pixels change between two frames`);

  // The cables stay drawn after the robot has rolled far from its start: at the end of a 30-s replay of
  // the hand-coded gait (tests/fixtures) the renderer drew every cable and payload cable besides the path
  // (three.js culls by the bounding sphere a geometry had at its first frame unless told not to).
  const gait = JSON.parse(fs.readFileSync(new URL('../fixtures/handcoded_policy.json', import.meta.url)));
  const rolling = await daemon.post('/v1/policies', { cables: gait.cables });
  await page.goto(`${base}/#/policies/${rolling.id}?fps=10&episode=${encodeURIComponent(JSON.stringify({ settle_s: 1, duration_s: 30 }))}`);
  await page.waitForFunction(() => window.__replay && window.__replay.duration > 29, null, { timeout: 120000 });
  const drawn = await page.evaluate(() => {
    const player = window.__replay;
    const r = player.replays[0];
    const c = r.centroids;
    const [dx, dy] = [c[0][0] - c[c.length - 1][0], c[0][1] - c[c.length - 1][1]];
    // The camera between the robot and its start, looking at the robot: the start is behind it.
    r.azimuth = Math.atan2(dy, dx);
    r.range = 15;
    // Which cable objects the renderer drew in the last frame (three.js calls onAfterRender for each).
    const cables = [];
    r.scene.traverse((o) => { if (o.isLineSegments && (o.geometry === r.cableGeometry || o.geometry === r.payloadCableGeometry)) cables.push(o); });
    const rendered = new Set();
    for (const o of cables) o.onAfterRender = () => rendered.add(o);
    player.seek(player.duration);
    return { objects: cables.length, rendered: rendered.size, travelled: Math.hypot(dx, dy) };
  });
  if (drawn.objects !== 2 || drawn.rendered !== 2) throw new Error(`at the end of the replay (robot ${drawn.travelled.toFixed(1)} m from its start) the renderer drew ${drawn.rendered} of the ${drawn.objects} cable objects`);
  pass(`after rolling ${drawn.travelled.toFixed(1)} m the replay still draws the cables and the payload's cables`);

  // The replay shows the sensors: the rod ends the frame's reading has touching are drawn green, and the
  // readout names the reading's base face.
  const sensed = await page.evaluate(() => {
    const r = window.__replay.replays[0];
    const f = r.frames[Math.floor(r.lastIndex)];
    const green = r.nodes.filter((m) => m.material.color.getHexString() === '16a34a').length;
    return { contacts: f.sensors.contacts.length, green, text: r.readout.textContent, face: f.sensors.base_face };
  });
  if (sensed.contacts === 0 || sensed.green !== sensed.contacts || !sensed.text.includes(`base face ${sensed.face}`)) {
    throw new Error(`the replay shows ${sensed.green} touching ends for a reading of ${sensed.contacts}, readout "${sensed.text}"`);
  }
  pass(`the replay shows the sensed contacts (${sensed.green} ends green) and "${sensed.text}"`);
  // The replay of an episode on terrain draws the terrain's surface: a mesh whose vertices lie on the
  // height function of the trajectory's waves (docs/model.md, "Terrain"), drawn by the renderer, and
  // pixels of the terrain's colour that go when the mesh is hidden.
  const onTerrain = await daemon.post('/v1/policies', { cables: gait.cables, condition: { terrain: { amplitude_m: 0.3, layout_seed: 4, extent_m: 60 } } });
  await page.goto(`${base}/#/policies/${onTerrain.id}?fps=10&episode=${encodeURIComponent(JSON.stringify({ settle_s: 1, duration_s: 3 }))}`);
  await page.waitForFunction(() => window.__replay && window.__replay.replays[0].t.terrain, null, { timeout: 120000 });
  await page.waitForSelector('#view-a canvas');
  const brownish = (stats) => {
    let n = 0;
    for (let i = 0; i < stats.pixels.length; i += 4) {
      const [r, g, b] = [stats.pixels[i], stats.pixels[i + 1], stats.pixels[i + 2]];
      if (r > g + 12 && g > b + 20 && r - b > 50) n += 1;
    }
    return n;
  };
  const surface = await page.evaluate(() => {
    const player = window.__replay;
    const r = player.replays[0];
    const t = r.t.terrain;
    const mesh = r.scene.getObjectByName('terrain');
    if (!mesh) return { mesh: false };
    const p = mesh.geometry.getAttribute('position');
    let worst = 0;
    for (let v = 0; v < p.count; v += 7) {
      const [x, y, z] = [p.getX(v), p.getY(v), p.getZ(v)];
      let sum = 0;
      for (const w of t.waves) sum += Math.cos(w.k_rad_per_m[0] * x + w.k_rad_per_m[1] * y + w.phase_rad);
      worst = Math.max(worst, Math.abs(z - t.peak_m * sum));
    }
    let rendered = false;
    mesh.onAfterRender = () => { rendered = true; };
    r.elevation = 0.8;
    player.seek(player.duration * 0.5);
    return { mesh: true, vertices: p.count, worst, rendered, peak: t.peak_m };
  });
  if (!surface.mesh) throw new Error('the replay of a trajectory on terrain has no terrain mesh');
  // Float32 vertices: a coordinate of 60 m is rounded by 4e-6 m, the height by 1e-7 m.
  if (!(surface.vertices > 100 && surface.worst < 1e-4 && surface.rendered)) throw new Error(`terrain mesh: ${JSON.stringify(surface)}`);
  const withTerrain = brownish(await canvasStats(page, '#view-a canvas'));
  await page.evaluate(() => { const player = window.__replay; player.replays[0].scene.getObjectByName('terrain').visible = false; player.seek(player.duration * 0.5); });
  const withoutTerrain = brownish(await canvasStats(page, '#view-a canvas'));
  await page.evaluate(() => { const player = window.__replay; player.replays[0].scene.getObjectByName('terrain').visible = true; player.seek(player.duration * 0.5); });
  await shot('replay-terrain');
  if (withTerrain - withoutTerrain < 400) throw new Error(`the terrain covers only ${withTerrain - withoutTerrain} of 4096 sampled pixels (${withTerrain} with it, ${withoutTerrain} without)`);
  pass(`the replay on terrain draws its surface (${surface.vertices} vertices on the height function within ${surface.worst.toExponential(1)} m, ${withTerrain - withoutTerrain} of 4096 sampled pixels of its colour)`);

  // 8. A sweep of that policy: its evaluation job's page lists each level's distance as the API has it,
  // and the policy's page plots distance against the swept field.
  const sweep = await daemon.post(`/v1/policies/${best.id}/evaluate`, { count: 2, episode: { settle_s: 0.1, duration_s: 0.5 }, sweep: { noise: [0, 0.1] } });
  await waitFor('the sweep to complete', async () => (await daemon.get(`/v1/jobs/${sweep.id}`)).state === 'completed', 120000, 300);
  const swept = await daemon.get(`/v1/jobs/${sweep.id}`);
  await page.goto(`${base}/#/jobs/${sweep.id}`);
  await page.waitForSelector('#evaluation tr[data-level="1"]');
  for (const level of swept.levels) {
    const cells = await page.$$eval(`#evaluation tr[data-level="${level.level}"] td`, (tds) => tds.map((td) => td.textContent));
    const mean = Number(cells[3]);
    const froude = Number(cells[6]);  // the Froude number beside the distance, to the page's 3 digits
    if (cells[1] !== `noise = ${level.value}` || cells[2] !== '2' || !(Math.abs(mean - level.distance_m.mean) <= 0.0051 * Math.max(1, Math.abs(mean))) ||
        !(Math.abs(froude - level.froude_number_mean) <= 0.0006)) {
      throw new Error(`evaluation level ${level.level} on the page: ${JSON.stringify(cells)}; API: ${JSON.stringify(level.distance_m)}`);
    }
  }
  await page.goto(`${base}/#/policies/${best.id}`);
  await page.waitForSelector('#sweeps .sweep[data-field="noise"] canvas');
  pass(`the sweep's job page lists both levels' distances and Froude numbers as the API has them, and the policy page plots distance vs noise`);

  // 8b. A completed job's page shows its best's held-out test (mean ± the CI's half width) beside the
  // training fitness, as the API has it.
  const tested = await daemon.post('/v1/jobs', { name: 'tested', algorithm: { name: 'random', samples: 2 }, budget: { generations: 1 },
    episode: { settle_s: 0.1, duration_s: 0.5 }, test: { seeds: 3 } });
  await waitFor('the tested job to complete', async () => (await daemon.get(`/v1/jobs/${tested.id}`)).state === 'completed', 120000, 300);
  const testedJob = await daemon.get(`/v1/jobs/${tested.id}`);
  await page.goto(`${base}/#/jobs/${tested.id}`);
  await page.waitForSelector('#job-test[data-mean]');
  const shownTest = await page.$eval('#job-test', (el) => ({ text: el.textContent, mean: Number(el.dataset.mean), seeds: Number(el.dataset.seeds), froude: Number(el.dataset.froude), title: el.title }));
  const apiTest = testedJob.best_test;
  const half = (apiTest.ci95_m[1] - apiTest.ci95_m[0]) / 2;
  const shownHalf = Number((shownTest.text.match(/ ± ([0-9.e+-]+) m/) || [])[1]);
  if (shownTest.mean !== apiTest.mean_m || shownTest.seeds !== 3 || !(Math.abs(shownHalf - half) <= 0.0051 * Math.max(1, half)) ||
      shownTest.froude !== apiTest.froude_number_mean || !shownTest.text.includes('Froude') ||
      !shownTest.title.includes('3 held-out seeds')) {
    throw new Error(`the held-out test on the job page: ${JSON.stringify(shownTest)}; API: ${JSON.stringify(apiTest)}`);
  }
  pass(`the job page shows the best's held-out test ${shownTest.text} as the API has it (mean ${apiTest.mean_m.toFixed(3)} m on 3 seeds)`);

  // 8c. A job's page says which controller it evolves and what its fitness measures: the default
  // sinusoid on the distance rolled above, a feedback policy steering toward one of 4 headings here.
  const plain = await page.$eval('#job-summary', (el) => el.textContent);
  if (!/controller sinusoid · task distance rolled/.test(plain) || !/best distance/.test(plain)) throw new Error(`the tested job's summary: ${plain}`);
  const steering = await daemon.post('/v1/jobs', { name: 'steering', algorithm: { name: 'random', samples: 2 }, budget: { generations: 1 },
    policy: { kind: 'feedback' }, objective: { task: { kind: 'heading', heading_rad: Math.PI / 2, goal_headings: 4 } },
    episode: { settle_s: 0.1, duration_s: 0.5 }, test: { seeds: 0 } });
  await page.goto(`${base}/#/jobs/${steering.id}`);
  await page.waitForFunction(() => document.querySelector('#job-task')?.textContent.includes('heading'), null, { timeout: 20000 });
  const said = await page.$eval('#job-summary', (el) => ({ controller: el.querySelector('#job-controller').textContent, task: el.querySelector('#job-task').textContent, text: el.textContent }));
  if (said.controller !== 'feedback' || said.task !== 'displacement along 90°, one of 4 headings' || !/best fitness/.test(said.text)) {
    throw new Error(`the steering job's summary: ${JSON.stringify(said)}`);
  }
  pass(`a job's page names its controller and task: "${said.controller}", "${said.task}"`);

  // 8d. A page that loads late does not draw over the one asked for after it: the jobs list, its reply
  // held back 1.5 s, then at once a job's page; the job's page stays.
  const slowList = /\/v1\/jobs\?limit=200$/;
  await page.route(slowList, async (r) => { await new Promise((done) => setTimeout(done, 1500)); await r.continue().catch(() => {}); });
  await page.goto(`${base}/#/jobs`);
  await page.goto(`${base}/#/jobs/${steering.id}`);
  await page.waitForSelector('#job-task');
  await page.waitForTimeout(2500);
  const overdrawn = !(await page.$('#job-task')) || (await page.$('#jobs')) !== null;
  await page.unroute(slowList);
  if (overdrawn) throw new Error('the jobs list, loaded late, drew over the job page asked for after it');
  pass('a page that loads late (the jobs list, held back 1.5 s) does not draw over the page asked for after it');

  // 9. The experiment page: one band per arm; one comparison row per pair of arms, with the raw and
  // the Holm-adjusted p-values as the API has them, and the reason there is no signed-rank test.
  await waitFor('the experiment to complete', async () => (await daemon.get(`/v1/experiments/${experiment.id}`)).state === 'completed', 120000, 500);
  const finished = await daemon.get(`/v1/experiments/${experiment.id}`);
  await page.goto(`${base}/#/experiments/${experiment.id}`);
  await page.waitForSelector('#arms-chart canvas');
  const bands = await page.getAttribute('#arms-chart', 'data-bands');
  const arms = await page.getAttribute('#arms-chart', 'data-arms');
  if (arms !== '3' || bands !== arms) throw new Error(`arms ${arms}, bands ${bands}`);
  const table = await page.$$eval('#comparisons tbody tr', (trs) => trs.map((tr) => Object.fromEntries(
    [...tr.querySelectorAll('td[data-key]')].map((td) => [td.dataset.key, td.textContent]))));
  const comparisons = finished.summary.comparisons;
  if (table.length !== 3 || comparisons.length !== 3) throw new Error(`comparisons: ${table.length} rows on the page, ${comparisons.length} in the API`);
  const shown = (p) => (p === null ? '–' : p < 1e-4 ? p.toExponential(1) : p.toFixed(4));
  let adjusted = 0;
  for (const [i, c] of comparisons.entries()) {
    const row = table[i];
    for (const key of ['p_value', 'p_value_holm', 'mann_whitney_p', 'mann_whitney_p_holm']) {
      if (row[key] !== shown(c[key])) throw new Error(`comparison ${c.a} vs ${c.b}: ${key} ${row[key]} on the page, ${c[key]} in the API`);
    }
    if (c.wilcoxon_absent !== 'algorithm_differs' || row.wilcoxon_p !== 'algorithm differs') {
      throw new Error(`comparison ${c.a} vs ${c.b}: the signed-rank cell reads ${row.wilcoxon_p} (API: ${c.wilcoxon_absent})`);
    }
    if (c.p_value !== null && c.p_value_holm > c.p_value) adjusted++;
  }
  if (finished.summary.holm_family_sizes.welch === 3 && adjusted === 0) throw new Error('three Welch tests, none adjusted upwards');
  // The held-out test statistics come first, as the API has them: a row per arm with its test mean, a
  // row per pair with its raw and Holm-adjusted p, and each run's test mean in the runs table.
  const test = finished.summary.test;
  if (!test || test.tested_runs !== 6) throw new Error(`summary.test: ${JSON.stringify(test)}`);
  const order = await page.$$eval('#test-arm-stats, #arm-stats', (tables) => tables.map((t) => t.id));
  if (order.join() !== 'test-arm-stats,arm-stats') throw new Error(`the statistics tables come in the order ${order}`);
  const testMeans = await page.$$eval('#test-arm-stats td[data-key="final_mean_m"]', (tds) => tds.map((td) => td.textContent));
  // A number as the page shows it (three significant digits) against the API's value.
  const same = (text, v) => (v === null || v === undefined ? text === '–' : Math.abs(Number(text.replaceAll(',', '')) - v) <= 0.005 * Math.abs(v) + 1e-12);
  if (testMeans.length !== 3 || !test.arms.every((a, i) => same(testMeans[i], a.final_mean_m))) {
    throw new Error(`test means ${testMeans} on the page, ${test.arms.map((a) => a.final_mean_m)} in the API`);
  }
  const testTable = await page.$$eval('#test-comparisons tbody tr', (trs) => trs.map((tr) => Object.fromEntries(
    [...tr.querySelectorAll('td[data-key]')].map((td) => [td.dataset.key, td.textContent]))));
  if (testTable.length !== test.comparisons.length || testTable.length !== 3) throw new Error(`test comparisons: ${testTable.length} on the page, ${test.comparisons.length} in the API`);
  for (const [i, c] of test.comparisons.entries()) {
    for (const key of ['p_value', 'p_value_holm', 'mann_whitney_p', 'mann_whitney_p_holm']) {
      if (testTable[i][key] !== shown(c[key])) throw new Error(`test comparison ${c.a} vs ${c.b}: ${key} ${testTable[i][key]} on the page, ${c[key]} in the API`);
    }
  }
  const runTests = await page.$$eval('td[data-key="test_mean_m"]', (tds) => tds.map((td) => td.textContent));
  if (runTests.length !== finished.jobs.length || !finished.jobs.every((j, i) => j.test_mean_m !== null && same(runTests[i], j.test_mean_m))) {
    throw new Error(`runs' test means ${runTests} on the page, ${finished.jobs.map((j) => j.test_mean_m)} in the API`);
  }
  // The runs' seeds, 2^53 + 1 + run, exactly (the page reads them with ?seeds=string; as numbers they
  // would show 9007199254740992 and 9007199254740994).
  const seeds = await page.$$eval('td[data-key="seed"]', (tds) => tds.map((td) => td.textContent));
  const wanted = finished.jobs.map((j) => String(9007199254740993n + BigInt(j.run)));
  if (seeds.join() !== wanted.join()) throw new Error(`runs' seeds ${seeds} on the page, not ${wanted}`);
  await shot('experiment');
  pass(`the experiment page shows ${bands} bands for ${arms} arms, the held-out test statistics first (${testTable.length} test comparisons, each run's test mean) and the ${table.length} training comparisons, with their raw and Holm-adjusted p-values, and why there is no signed-rank test`);

  if (consoleErrors.length) throw new Error(`errors in the page: ${consoleErrors.join(' | ')}`);
  await daemon.post(`/v1/jobs/${jobId}/cancel`).catch(() => {});
  console.log(`${checks.length} passed, 0 failed`);
} catch (e) {
  await shot('failure').catch(() => {});
  console.error(`FAIL: ${e.message}`);
  if (consoleErrors.length) console.error(`page errors: ${consoleErrors.join(' | ')}`);
  console.log(`${checks.length} passed, 1 failed`);
  process.exitCode = 1;
} finally {
  await browser.close();
}
