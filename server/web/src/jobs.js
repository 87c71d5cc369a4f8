// The jobs list and a job's page: state, progress and best distance updating live; the learning curve
// growing while the job runs; its spec, events and the pause / resume / cancel / extend buttons.
import { get, post, onJobEvent } from './api.js';
import { h, fmt, duration, stateBadge, jobFraction, progressBar, conditionText, attempt, toast } from './util.js';
import { learningCurve, setRows } from './plots.js';

function algorithmName(job) {
  return job.kind === 'evaluate' ? 'evaluation' : (job.spec?.algorithm?.name || '–');
}

// Whether a job's fitness is the distance rolled (objective.task absent or of kind distance).
const isDistance = (task) => (task?.kind ?? 'distance') === 'distance';

// What a job's fitness measures (objective.task, docs/evaluation.md "Tasks"), in a few words.
export function taskText(task) {
  const degrees = (rad) => `${+(rad * 180 / Math.PI).toFixed(1)}°`;
  if (isDistance(task)) return 'distance rolled';
  let text = task.kind === 'target'
    ? `progress to a target ${fmt(task.target_distance_m ?? 20)} m away at ${degrees(task.heading_rad ?? 0)}`
    : `displacement along ${degrees(task.heading_rad ?? 0)}`;
  if ((task.goal_headings ?? 1) > 1) text += `, one of ${task.goal_headings} headings`;
  if (task.heading_jitter_rad) text += ` ± ${degrees(task.heading_jitter_rad)}`;
  return text;
}

function jobRow(job) {
  const p = job.progress || {};
  return h('tr', { 'data-job': job.id },
    h('td', {}, h('a', { href: `#/jobs/${job.id}` }, job.id)),
    h('td', {}, job.name || ''),
    h('td', {}, stateBadge(job.state)),
    h('td', {}, algorithmName(job)),
    h('td', {}, conditionText(job.spec?.condition)),
    h('td', {}, progressBar(jobFraction(job)), ' ', h('span', { class: 'muted' }, `gen ${p.generation ?? 0} · ${fmt(p.evaluations ?? 0)} ev`)),
    h('td', { class: 'num best' }, fmt(p.best_fitness_m)),
    h('td', { class: 'muted' }, (job.updated_at || '').replace('T', ' ').slice(0, 19)));
}

export async function jobsPage(main, signal) {
  main.replaceChildren(h('h1', {}, 'Jobs'), h('p', { class: 'muted' }, 'Loading…'));
  const tbody = h('tbody', { id: 'jobs-body' });
  const table = h('table', { id: 'jobs' },
    h('thead', {}, h('tr', {}, ['id', 'name', 'state', 'algorithm', 'condition', 'progress', 'best [m]', 'updated'].map((t) => h('th', { class: t === 'best [m]' ? 'num' : '' }, t)))),
    tbody);
  const empty = h('p', { class: 'muted' }, 'No jobs yet: ', h('a', { href: '#/submit' }, 'submit one'), '.');
  async function load() {
    const list = await get('/v1/jobs?limit=200');
    tbody.replaceChildren(...list.jobs.map(jobRow));
    empty.hidden = list.jobs.length > 0;
  }
  await load();
  main.replaceChildren(h('div', { class: 'actions' }, h('h1', {}, 'Jobs'), h('a', { href: '#/submit' }, h('button', { class: 'primary' }, 'New job'))), table, empty);
  let reloading = null;
  const off = onJobEvent((kind, job) => {
    if (kind === 'resync') { reloading ??= load().finally(() => { reloading = null; }); return; }
    const row = tbody.querySelector(`tr[data-job="${job.id}"]`);
    if (job.state === 'deleted') { row?.remove(); return; }
    const fresh = jobRow(job);
    if (row) row.replaceWith(fresh); else { tbody.prepend(fresh); empty.hidden = true; }
  });
  signal.addEventListener('abort', off);
}

// Every history row after generation `after`, page after page (the daemon pages at 10,000 rows).
async function historyAfter(id, after) {
  let rows = [];
  for (;;) {
    const page = await get(`/v1/jobs/${id}/history?after=${after}`);
    rows = rows.concat(page.history);
    if (page.next_after === null || page.next_after === undefined) return rows;
    after = page.next_after;
  }
}

export async function jobPage(main, signal, id) {
  let job = await get(`/v1/jobs/${id}`);
  let rows = job.kind === 'evaluate' ? [] : await historyAfter(id, -1);
  let x = 'generation';
  const title = h('h1', {}, `Job ${job.id} `, h('span', { id: 'job-state' }, stateBadge(job.state)), ' ', h('span', { class: 'muted' }, job.name || ''));
  const summary = h('div', { class: 'card', id: 'job-summary' });
  const chartEl = h('div', { id: 'curve' });
  const points = h('span', { id: 'curve-points', class: 'muted' });
  const eventsEl = h('ul', { class: 'events', id: 'job-events' });
  const extendInput = h('input', { type: 'number', min: 1, value: 10, style: 'width:5rem', 'aria-label': 'generations to add' });
  const buttons = {
    pause: h('button', { id: 'pause', onclick: () => act('pause') }, 'Pause'),
    resume: h('button', { id: 'resume', onclick: () => act('resume') }, 'Resume'),
    cancel: h('button', { id: 'cancel', onclick: () => confirm(`Cancel job ${id}?`) && act('cancel') }, 'Cancel'),
    extend: h('button', { id: 'extend', onclick: () => act('extend', { generations: Number(extendInput.value) }) }, 'Extend by'),
  };
  const bestLink = h('span', { id: 'best-link' });
  let shownBest = null;  // the best distance whose policy the link shows
  let shownState = null;  // the state at the last look at the best (its test comes as the job completes)
  // The best's held-out test beside its training fitness: mean ± the 95 % CI's half width.
  const testEl = h('span', { id: 'job-test' }, '–');
  function showTest(test) {
    if (!test) { testEl.textContent = '–'; testEl.title = 'not tested yet (the test runs as the job completes)'; return; }
    const [low, high] = test.ci95_m ?? [null, null];
    const half = low === null || high === null ? null : (high - low) / 2;
    const motion = test.froude_number_mean === undefined ? ''
      : ` (Froude ${fmt(test.froude_number_mean, 3)}, ${fmt(test.rotation_rate_rpm_mean)} rpm)`;
    testEl.textContent = `${fmt(test.mean_m)}${half === null ? '' : ' ± ' + fmt(half)} m${motion}`;
    testEl.title = `95 % CI [${fmt(low)}, ${fmt(high)}] m on ${test.seeds} held-out seeds, start jitter ${test.perturbation?.start_jitter_m} m`;
    testEl.dataset.mean = String(test.mean_m);
    if (test.froude_number_mean !== undefined) testEl.dataset.froude = String(test.froude_number_mean);
    testEl.dataset.seeds = String(test.seeds);
  }

  // The job's event log (GET /v1/jobs/{id}/events), newest on top; fetched again after each state change.
  let lastEvent = 0;
  let loadingEvents = null;
  function logEvent(at, kind, text) {
    eventsEl.prepend(h('li', { 'data-kind': kind }, h('span', { class: 'muted' }, at, ' '), text));
  }
  async function loadEvents() {
    for (;;) {
      const page = await get(`/v1/jobs/${id}/events?after=${lastEvent}&limit=1000`);
      for (const e of page.events) logEvent(new Date(e.at).toLocaleString(), e.kind, e.message);
      if (page.events.length) lastEvent = page.events[page.events.length - 1].id;
      if (page.next_after === null) return;
    }
  }
  let eventsWanted = false;  // asked again while a load runs: load once more after it
  function refreshEvents() {
    eventsWanted = true;
    loadingEvents ??= (async () => { while (eventsWanted) { eventsWanted = false; await loadEvents(); } })()
      .catch(() => {}).finally(() => { loadingEvents = null; });
  }
  async function act(verb, body) {
    const updated = await attempt(() => post(`/v1/jobs/${id}/${verb}`, body));
    if (updated) { show(updated); refreshEvents(); }
  }
  function show(j) {
    job = j;
    const p = j.progress || {};
    const budget = j.spec?.budget || {};
    document.getElementById('job-state')?.replaceChildren(stateBadge(j.state));
    summary.replaceChildren(
      h('div', {}, h('b', {}, 'algorithm '), algorithmName(j), ' · ', h('b', {}, 'controller '),
        h('span', { id: 'job-controller' }, j.spec?.policy?.kind ?? 'sinusoid'), ' · ', h('b', {}, 'task '),
        h('span', { id: 'job-task' }, taskText(j.spec?.objective?.task)), ' · ', h('b', {}, 'condition '), conditionText(j.spec?.condition)),
      h('div', {}, progressBar(jobFraction(j)), ` generation ${p.generation ?? 0}${budget.generations ? ' / ' + budget.generations : ''}`,
        ` · evaluations ${fmt(p.evaluations ?? 0)}${budget.evaluations ? ' / ' + fmt(budget.evaluations) : ''}`,
        p.eta_s ? ` · ETA ${duration(p.eta_s)}` : ''),
      h('div', {}, h('b', {}, isDistance(j.spec?.objective?.task) ? 'best distance ' : 'best fitness '),
        h('span', { id: 'job-best' }, `${fmt(p.best_fitness_m)} m`),
        ...(j.kind !== 'evaluate' ? [' · ', h('b', { title: 'the best on seeds training never used' }, 'held-out test '), testEl] : []),
        ' ', bestLink),
      ...(j.error ? [h('div', { class: 'error' }, j.error)] : []));
    const s = j.state;
    buttons.pause.disabled = !['queued', 'running', 'interrupted'].includes(s);
    buttons.resume.disabled = !['paused', 'interrupted'].includes(s);
    buttons.cancel.disabled = ['completed', 'failed', 'cancelled'].includes(s);
    buttons.extend.disabled = j.kind === 'evaluate' || ['failed', 'cancelled'].includes(s);
    if ('best_test' in j) showTest(j.best_test);
    if (p.best_fitness_m !== null && p.best_fitness_m !== undefined && j.kind !== 'evaluate' &&
        (p.best_fitness_m !== shownBest || j.state !== shownState)) {
      shownBest = p.best_fitness_m;
      shownState = j.state;
      get(`/v1/jobs/${id}/best`).then((best) => {
        bestLink.replaceChildren(h('a', { href: `#/policies/${best.id}`, id: 'best-policy' }, `policy ${best.id} (replay)`));
        showTest(best.test);
      }).catch(() => {});
    }
  }

  let plot = null;
  function drawCurve() {
    points.textContent = `${rows.length} generations`;
    if (!plot) plot = learningCurve(chartEl, rows, x); else setRows(plot, rows, x);
  }
  const xSelect = h('select', { id: 'curve-x', onchange: () => { x = xSelect.value; plot?.destroy(); plot = null; drawCurve(); } },
    h('option', { value: 'generation' }, 'against generations'), h('option', { value: 'evaluations' }, 'against evaluations'));

  const parts = [title, summary,
    h('div', { class: 'card actions' }, buttons.pause, buttons.resume, buttons.cancel, buttons.extend, extendInput, 'generations')];
  if (job.kind !== 'evaluate') {
    parts.push(h('div', { class: 'card' }, h('div', { class: 'actions' }, h('h2', {}, 'Learning curve'), xSelect, points), chartEl));
  } else {
    parts.push(evaluationCard(job));
  }
  parts.push(h('div', { class: 'grid2' },
    h('div', { class: 'card' }, h('h2', {}, 'Spec'), h('pre', { id: 'job-spec' }, JSON.stringify(job.spec, null, 2))),
    h('div', { class: 'card' }, h('h2', {}, 'Events'), eventsEl)));
  main.replaceChildren(...parts);
  show(job);
  refreshEvents();
  if (job.kind !== 'evaluate') drawCurve();

  let fetching = null;
  async function more() {
    const last = rows.length ? rows[rows.length - 1].generation : -1;
    const fresh = await historyAfter(id, last);
    if (fresh.length) { rows = rows.concat(fresh); drawCurve(); }
  }
  const off = onJobEvent((kind, j) => {
    if (kind === 'resync') {
      get(`/v1/jobs/${id}`).then(show).catch(() => {});
      refreshEvents();
      if (job.kind !== 'evaluate') fetching ??= more().finally(() => { fetching = null; });
      return;
    }
    if (j.id !== job.id) return;
    if (j.state === 'deleted') { logEvent(new Date().toLocaleString(), 'deleted', 'deleted'); return; }
    if (kind === 'job') refreshEvents();
    show(j);
    if (kind === 'generation' && job.kind !== 'evaluate') fetching ??= more().finally(() => { fetching = null; });
    if (j.kind === 'evaluate' && j.state === 'completed') get(`/v1/jobs/${id}`).then((full) => main.querySelector('#evaluation')?.replaceWith(evaluationCard(full)));
  });
  signal.addEventListener('abort', () => { off(); plot?.destroy(); });
}

// An evaluation job's results: per level (one for a plain evaluation, one per swept value), what it
// ran under and the distance over its seeds (the API's `levels[].distance_m` summary).
function evaluationCard(job) {
  const levels = job.levels || [];
  const header = ['level', 'condition', 'seeds', 'mean [m]', 'sd [m]', '95 % CI [m]', 'Froude', 'rotation [rpm]', 'rotation [rad]', 'airborne'];
  return h('div', { class: 'card', id: 'evaluation' }, h('h2', {}, 'Evaluation'),
    job.spec?.policy_id ? h('p', {}, 'policy ', h('a', { href: `#/policies/${job.spec.policy_id}` }, job.spec.policy_id)) : null,
    levels.length
      ? h('table', {}, h('thead', {}, h('tr', {}, header.map((t) => h('th', {}, t)))),
        h('tbody', {}, levels.map((l) => {
          const d = l.distance_m || {};
          return h('tr', { 'data-level': l.level },
            h('td', {}, l.level),
            h('td', {}, l.field ? `${l.field} = ${JSON.stringify(l.value)}` : conditionText(l.condition)),
            h('td', { class: 'num' }, d.n ?? 0),
            h('td', { class: 'num' }, fmt(d.mean)),
            h('td', { class: 'num' }, fmt(d.sd)),
            h('td', { class: 'num' }, d.n ? `${fmt(d.ci95_low)} – ${fmt(d.ci95_high)}` : '–'),
            h('td', { class: 'num', 'data-froude': '' }, fmt(l.froude_number_mean, 3)),
            h('td', { class: 'num' }, fmt(l.rotation_rate_rpm_mean)),
            h('td', { class: 'num' }, fmt(l.rotation_rad_mean)),
            h('td', { class: 'num' }, fmt(l.airborne_fraction_mean, 2)));
        })))
      : h('p', { class: 'muted' }, 'No results yet.'));
}

export { toast };
