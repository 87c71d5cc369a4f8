// Policies: the list, and a policy's page with the 3-D replay of its trajectory (alone or beside the
// same policy under another condition), the rest lengths and distance over time, export (WebM, PNG) and
// the robustness sweeps of its evaluation jobs.
import { get, post } from './api.js';
import { h, fmt, conditionText, attempt, toast } from './util.js';
import { Replay, Player, distances } from './replay.js';
import { timeSeries, sweepPlot } from './plots.js';

export async function policiesPage(main) {
  const list = await get('/v1/policies?sort=-fitness&limit=200');
  main.replaceChildren(h('h1', {}, 'Policies'),
    list.policies.length ? h('table', { id: 'policies' },
      h('thead', {}, h('tr', {}, ['id', 'distance [m]', 'job', 'generation', 'condition', 'created'].map((t) => h('th', {}, t)))),
      h('tbody', {}, list.policies.map((p) => h('tr', {},
        h('td', {}, h('a', { href: `#/policies/${p.id}` }, p.id)),
        h('td', { class: 'num' }, fmt(p.fitness_m)),
        h('td', {}, p.job_id ? h('a', { href: `#/jobs/${p.job_id}` }, p.job_id) : '–'),
        h('td', {}, p.generation ?? '–'),
        h('td', {}, conditionText(p.condition)),
        h('td', { class: 'muted' }, (p.created_at || '').replace('T', ' ').slice(0, 19))))))
      : h('p', { class: 'muted' }, 'No policies yet: a job stores its best.'));
}

// The second replay's choices: the trajectory route's condition shorthands.
const CONDITIONS = [['', 'none (single replay)'], ['noise:0.1', 'noise 0.1'], ['noise:0.3', 'noise 0.3'],
  ['broken:0', 'broken cable 0'], ['broken:5', 'broken cable 5'], ['obstacles', 'obstacles'], ['terrain', 'terrain']];

function trajectoryPath(id, fps, condition, episode) {
  const q = new URLSearchParams({ fps: String(fps) });
  if (condition) q.set('condition', condition);
  if (episode) q.set('episode', episode);
  return `/v1/policies/${id}/trajectory?${q}`;
}

export async function policyPage(main, signal, id, query) {
  const policy = await get(`/v1/policies/${id}`);
  const fps = Number(query.get('fps') || 30);
  const second = query.get('compare') || '';
  const episode = query.get('episode') || '';  // an episode as JSON (default: the policy's own)
  const status = h('span', { class: 'muted', id: 'replay-status' }, 'simulating the episode…');
  const views = h('div', { class: `replay${second ? ' side' : ''}`, id: 'replay' });
  const compare = h('select', { id: 'compare', onchange: () => { location.hash = `#/policies/${id}?${new URLSearchParams({ fps, compare: compare.value, ...(episode ? { episode } : {}) })}`; } },
    CONDITIONS.map(([v, t]) => h('option', { value: v, selected: v === second }, t)));
  const head = h('div', { class: 'card' },
    h('h1', {}, `Policy ${policy.id} `, h('span', { class: 'muted' }, `${fmt(policy.fitness_m)} m`)),
    h('div', {}, 'job ', policy.job_id ? h('a', { href: `#/jobs/${policy.job_id}` }, policy.job_id) : '–',
      ' · generation ', policy.generation ?? '–', ' · trained under ', conditionText(policy.condition)),
    h('div', { class: 'actions' }, 'beside it, the same policy under ', compare, status));
  const controlsEl = h('div', { class: 'card controls' });
  const restEl = h('div', { id: 'rest-lengths' });
  const distEl = h('div', { id: 'distance' });
  const sweepsEl = h('div', { class: 'card', id: 'sweeps' }, h('h2', {}, 'Robustness'), h('p', { class: 'muted' }, 'Loading the evaluation jobs of this policy…'));
  main.replaceChildren(head, views, controlsEl, h('div', { class: 'grid2' }, h('div', { class: 'card' }, restEl), h('div', { class: 'card' }, distEl)), sweepsEl);
  loadSweeps(sweepsEl, policy).catch((e) => sweepsEl.append(h('p', { class: 'error' }, e.message)));

  const [a, b] = await Promise.all([get(trajectoryPath(id, fps, '', episode)), second ? get(trajectoryPath(id, fps, second, episode)) : null]);
  if (signal.aborted) return;
  status.textContent = `${a.frames.length} frames at ${a.fps} fps`;
  const va = h('div', { class: 'viewport', id: 'view-a' });
  const vb = b ? h('div', { class: 'viewport', id: 'view-b' }) : null;
  views.replaceChildren(va, ...(vb ? [vb] : []));
  const replays = [new Replay(va, a, b ? `${conditionText(policy.condition)} (the policy's own)` : null)];
  if (b) replays.push(new Replay(vb, b, second));

  // Plots: the 24 rest lengths and the distance, with the replay's time as a cursor.
  const ts = a.frames.map((f) => f.t_s);
  const rest = Array.from({ length: a.frames[0].rest_lengths_m.length }, (_, j) => a.frames.map((f) => f.rest_lengths_m[j]));
  const restPlot = timeSeries(restEl, 'rest lengths of the 24 cables', ts, rest, rest.map((_, j) => `cable ${j}`), 'rest length [m]');
  const dist = [distances(a)];
  const distLabels = ['distance'];
  if (b) { dist.push(distances(b).slice(0, ts.length)); distLabels.push(`distance (${second})`); }
  const distPlot = timeSeries(distEl, 'distance of the centroid from its start', ts, dist, distLabels, 'distance [m]');

  const scrub = h('input', { type: 'range', min: 0, max: 1000, value: 0, id: 'scrub', 'aria-label': 'time' });
  const clock = h('span', { id: 'clock', class: 'muted' });
  let player = null;  // the constructor draws the first frame, calling back before it returns
  player = new Player(replays, (t) => {
    clock.textContent = `${t.toFixed(2)} s / ${(player?.t0 + player?.duration || 0).toFixed(2)} s`;
    if (player) scrub.value = String(Math.round((player.time / Math.max(1e-9, player.duration)) * 1000));
    restPlot.setTime(t);
    distPlot.setTime(t);
  });
  window.__replay = player;  // for the browser tests and the frame-rate measurement
  const playBtn = h('button', { id: 'play', class: 'primary', onclick: () => (player.playing ? player.pause() : player.play()) }, 'Play');
  player.onEnd = () => { playBtn.textContent = 'Play'; };
  const setPlaying = () => { playBtn.textContent = player.playing ? 'Pause' : 'Play'; };
  playBtn.addEventListener('click', setPlaying);
  scrub.addEventListener('input', () => { player.pause(); setPlaying(); player.seek((Number(scrub.value) / 1000) * player.duration); });
  const speed = h('select', { id: 'speed', onchange: () => { player.speed = Number(speed.value); } },
    [0.25, 0.5, 1, 2, 4, 8].map((s) => h('option', { value: s, selected: s === 1 }, `${s}×`)));
  const webm = h('button', { id: 'export-webm', onclick: () => exportWebm(player, replays, webm) }, 'Export WebM');
  const png = h('button', { id: 'export-png', onclick: () => exportPng(replays, player) }, 'PNG frame');
  controlsEl.replaceChildren(playBtn, scrub, clock, 'speed', speed, webm, png,
    h('span', { class: 'muted' }, h('i', { class: 'legend-swatch', style: 'background:#3b82f6' }), 'low ',
      h('i', { class: 'legend-swatch', style: 'background:#ef4444' }), 'high tension ',
      h('i', { class: 'legend-swatch', style: 'background:#9ca3af' }), 'slack · drag to turn, wheel to zoom'));
  player.render();
  signal.addEventListener('abort', () => { player.dispose(); restPlot.destroy(); distPlot.destroy(); if (window.__replay === player) delete window.__replay; });
}

// Records one play-through (from the start, at the chosen speed) of the replays as WebM.
function exportWebm(player, replays, button) {
  if (typeof MediaRecorder === 'undefined') { toast('This browser cannot record video; use PNG frames.'); return; }
  const canvas = replays[0].canvas;
  const stream = canvas.captureStream(30);
  const type = ['video/webm;codecs=vp9', 'video/webm;codecs=vp8', 'video/webm'].find((t) => MediaRecorder.isTypeSupported(t));
  const recorder = new MediaRecorder(stream, type ? { mimeType: type } : undefined);
  const chunks = [];
  recorder.ondataavailable = (e) => e.data.size && chunks.push(e.data);
  recorder.onstop = () => {
    const url = URL.createObjectURL(new Blob(chunks, { type: 'video/webm' }));
    Object.assign(document.createElement('a'), { href: url, download: 'replay.webm' }).click();
    setTimeout(() => URL.revokeObjectURL(url), 30000);
    button.disabled = false;
    button.textContent = 'Export WebM';
  };
  button.disabled = true;
  button.textContent = 'Recording…';
  const end = player.onEnd;
  player.onEnd = () => { end?.(); recorder.stop(); player.onEnd = end; };
  recorder.start(250);
  player.seek(0);
  player.play();
}

function exportPng(replays, player) {
  replays.forEach((r, i) => {
    player.render();
    const a = Object.assign(document.createElement('a'), { href: r.canvas.toDataURL('image/png'), download: `replay-${i}-${player.time.toFixed(2)}s.png` });
    a.click();
  });
}

// The policy's evaluation jobs with sweeps: distance against each swept field (noise, start jitter, ...).
async function loadSweeps(el, policy) {
  const jobs = (await get('/v1/jobs?limit=1000')).jobs.filter((j) => j.kind === 'evaluate' && String(j.spec?.policy_id) === String(policy.id));
  const swept = jobs.filter((j) => (j.spec?.levels || []).some((l) => l.field));
  const body = [h('h2', {}, 'Robustness')];
  const evaluate = h('button', { id: 'run-sweep', onclick: async () => {
    const job = await attempt(() => post(`/v1/policies/${policy.id}/evaluate`, { count: 3, sweep: { noise: [0, 0.05, 0.1, 0.2], start_jitter_m: [0, 0.05, 0.1] } }));
    if (job) location.hash = `#/jobs/${job.id}`;
  } }, 'Run a sweep (noise, start jitter; 3 seeds)');
  if (!swept.length) {
    el.replaceChildren(...body, h('p', { class: 'muted' }, 'No sweep of this policy yet. '), evaluate);
    return;
  }
  el.replaceChildren(...body, evaluate);
  const byField = new Map();
  for (const j of swept) {
    if (j.state !== 'completed') continue;
    const full = await get(`/v1/jobs/${j.id}`);
    for (const l of full.levels || []) {
      if (!l.field || typeof l.value !== 'number') continue;
      if (!byField.has(l.field)) byField.set(l.field, []);
      byField.get(l.field).push({ x: l.value, mean: l.distance_m?.mean, sd: l.distance_m?.sd, job: j.id });
    }
  }
  const grid = h('div', { class: 'grid2' });
  for (const [field, points] of byField) {
    points.sort((p, q) => p.x - q.x);
    const div = h('div', { class: 'sweep', 'data-field': field });
    grid.append(div);
    requestAnimationFrame(() => sweepPlot(div, `distance vs ${field}`, field, points.map((p) => p.x), points.map((p) => p.mean), points.map((p) => p.sd)));
  }
  el.append(grid, h('p', { class: 'muted' }, `from evaluation jobs ${swept.map((j) => j.id).join(', ')}`));
}
