// Experiments: the list, and one experiment's arms overlaid with standard-error bands, the statistics
// (on held-out test fitness first, then on training fitness) with raw and Holm-adjusted p-values, the
// runs with their test means and the CSV downloads.
import { get, download, onJobEvent } from './api.js';
import { h, fmt, pval, stateBadge, progressBar, attempt } from './util.js';
import { armCurves, palette } from './plots.js';

export async function experimentsPage(main) {
  const list = await get('/v1/experiments?limit=200');
  main.replaceChildren(h('h1', {}, 'Experiments'),
    list.experiments.length ? h('table', { id: 'experiments' },
      h('thead', {}, h('tr', {}, ['id', 'name', 'state', 'arms', 'runs', 'progress'].map((t) => h('th', {}, t)))),
      h('tbody', {}, list.experiments.map((e) => h('tr', {},
        h('td', {}, h('a', { href: `#/experiments/${e.id}` }, e.id)), h('td', {}, e.name || ''), h('td', {}, stateBadge(e.state)),
        h('td', {}, (e.arms || []).map((a) => a.name).join(' · ')), h('td', {}, e.runs),
        h('td', {}, progressBar(e.progress?.fraction || 0), ` ${e.progress?.completed ?? 0} / ${e.progress?.jobs ?? 0} jobs`)))))
      : h('p', { class: 'muted' }, 'No experiments yet (POST /v1/experiments, or `tensegrity experiment`).'));
}

export async function experimentPage(main, signal, id) {
  let x = 'generations';
  const chartEl = h('div', { id: 'arms-chart' });
  let plot = null;
  const xSelect = h('select', { id: 'arms-x', onchange: () => { x = xSelect.value; render(last); } },
    h('option', { value: 'generations' }, 'against generations'), h('option', { value: 'evaluations' }, 'against evaluations'));
  const header = h('div', { class: 'card' });
  const stats = h('div', { class: 'card' });
  const runs = h('div', { class: 'card' });
  main.replaceChildren(header, h('div', { class: 'card' }, h('div', { class: 'actions' }, h('h2', {}, 'Learning curves by arm'), xSelect), chartEl), stats, runs);
  let last = null;

  function render(e) {
    last = e;
    const s = e.summary || { arms: [], comparisons: [] };
    header.replaceChildren(h('h1', {}, `Experiment ${e.id} `, stateBadge(e.state), ' ', h('span', { class: 'muted' }, e.name || '')),
      h('div', {}, progressBar(e.progress?.fraction || 0), ` ${e.progress?.completed ?? 0} of ${e.progress?.jobs ?? 0} jobs completed · ${s.completed_runs ?? 0} runs in the statistics`),
      h('div', { class: 'actions' }, 'CSV: ',
        h('button', { id: 'csv-curves', onclick: () => attempt(() => download(`/v1/experiments/${e.id}?format=csv&table=curves`, `experiment-${e.id}-curves.csv`)) }, 'curves'),
        h('button', { id: 'csv-runs', onclick: () => attempt(() => download(`/v1/experiments/${e.id}?format=csv&table=runs`, `experiment-${e.id}-runs.csv`)) }, 'runs'),
        h('button', { id: 'csv-test-comparisons', onclick: () => attempt(() => download(`/v1/experiments/${e.id}?format=csv&table=test_comparisons`, `experiment-${e.id}-test-comparisons.csv`)) }, 'test comparisons'),
        h('button', { id: 'csv-comparisons', onclick: () => attempt(() => download(`/v1/experiments/${e.id}?format=csv&table=comparisons`, `experiment-${e.id}-comparisons.csv`)) }, 'training comparisons')));
    plot?.destroy();
    plot = armCurves(chartEl, s.arms, x);
    chartEl.dataset.bands = String(plot.bandCount);
    chartEl.dataset.arms = String(s.arms.length);
    const t = s.test || { arms: [], comparisons: [], tested_runs: 0, holm_family_sizes: {} };
    stats.replaceChildren(
      ...statisticsTables('test-', t, 'Held-out test fitness per arm',
        `each run's best on its job's held-out seeds (${t.tested_runs ?? 0} tested runs); the arms are compared on these first`),
      ...statisticsTables('', s, 'Training fitness per arm', "each run's reported best, the best of many draws"));
    runs.replaceChildren(h('h2', {}, 'Runs'), h('table', {}, h('thead', {}, h('tr', {}, ['job', 'arm', 'run', 'seed', 'state', 'generation', 'best [m]', 'test [m]', 'test Froude'].map((t) => h('th', {}, t)))),
      h('tbody', {}, (e.jobs || []).map((j) => h('tr', {}, h('td', {}, h('a', { href: `#/jobs/${j.job_id}` }, j.job_id)), h('td', {}, j.arm), h('td', {}, j.run),
        h('td', { 'data-key': 'seed' }, j.seed), h('td', {}, stateBadge(j.state)), h('td', {}, j.generation), h('td', { class: 'num' }, fmt(j.best_fitness_m)),
        h('td', { class: 'num', 'data-key': 'test_mean_m' }, fmt(j.test_mean_m)),
        h('td', { class: 'num', 'data-key': 'test_froude_number' }, fmt(j.test_froude_number, 3)))))));
  }
  // Seeds as strings: a run's seed may lie past 2^53, which a JavaScript number rounds.
  const path = `/v1/experiments/${id}?seeds=string`;
  render(await get(path));
  // Live: reload (at most every 2 s) when one of its jobs changes.
  let pending = null;
  const off = onJobEvent((kind, job) => {
    if (kind !== 'resync' && !(last?.jobs || []).some((j) => String(j.job_id) === String(job.id))) return;
    pending ??= setTimeout(() => { pending = null; get(path).then(render).catch(() => {}); }, 2000);
  });
  signal.addEventListener('abort', () => { off(); clearTimeout(pending); plot?.destroy(); });
}

// A p-value, or (muted) why the test is absent: "identical_runs", "algorithm_differs", ...
const pOr = (p, absent) => (p === null && absent ? h('span', { class: 'muted absent' }, absent.replaceAll('_', ' ')) : pval(p));

// One measure's statistics (the summary's, or its held-out test block's: the same shape): a row per arm
// and a row per pair of arms, in tables with ids `${prefix}arm-stats` and `${prefix}comparisons`.
function statisticsTables(prefix, summary, title, about) {
  const sizes = summary.holm_family_sizes || {};
  return [h('h2', {}, title), h('p', { class: 'muted' }, about),
    h('table', { id: `${prefix}arm-stats` }, h('thead', {}, h('tr', {}, ['arm', 'completed', 'n_eff', 'mean [m]', 'sd', 'se', '95 % CI', 'median', 'q1 – q3'].map((t) => h('th', {}, t)))),
      h('tbody', {}, (summary.arms || []).map((a, i) => h('tr', {},
        h('td', {}, h('i', { class: 'legend-swatch', style: `background:${palette[i % palette.length]}` }), a.arm),
        h('td', {}, `${a.completed} / ${a.runs}`),
        h('td', { class: 'num', title: a.n_eff < a.completed ? 'its completed runs are identical: one observation, not tested' : '' }, a.n_eff < a.completed ? h('b', {}, `${a.n_eff} (identical runs)`) : a.n_eff),
        h('td', { class: 'num', 'data-key': 'final_mean_m' }, fmt(a.final_mean_m)), h('td', { class: 'num' }, fmt(a.final_sd_m)),
        h('td', { class: 'num' }, fmt(a.final_se_m)), h('td', {}, a.ci95_m ? `[${fmt(a.ci95_m[0])}, ${fmt(a.ci95_m[1])}]` : '–'),
        h('td', { class: 'num' }, fmt(a.final_median_m)), h('td', {}, `${fmt(a.final_q1_m)} – ${fmt(a.final_q3_m)}`))))),
    h('h3', {}, `Comparisons (two-sided; Holm: adjusted over each test's family of pairs, sizes Welch ${sizes.welch ?? 0}, Mann-Whitney ${sizes.mann_whitney ?? 0}, Wilcoxon ${sizes.wilcoxon ?? 0}; Wilcoxon signed-rank only for real pairs, runs with the same algorithm, objective and seed)`),
    h('table', { id: `${prefix}comparisons` }, h('thead', {}, h('tr', {}, ['a', 'b', 'n', 'mean a − b [m]', 'd', 't', 'df', 'p (Welch)', 'Holm', 'U', 'A12', 'p (MW)', 'Holm', 'pairs', 'p (Wilcoxon)', 'Holm', 'runs for 80 % power'].map((t) => h('th', {}, t)))),
      h('tbody', {}, (summary.comparisons || []).map((c) => h('tr', {},
        h('td', {}, c.a), h('td', {}, c.b), h('td', {}, `${c.n_a} / ${c.n_b}`), h('td', { class: 'num' }, fmt(c.mean_difference_m)),
        h('td', { class: 'num' }, fmt(c.effect_size)), h('td', { class: 'num' }, fmt(c.t)), h('td', { class: 'num' }, fmt(c.df)),
        h('td', { class: 'num', 'data-key': 'p_value' }, pOr(c.p_value, c.welch_absent)),
        h('td', { class: 'num', 'data-key': 'p_value_holm' }, h('b', {}, pval(c.p_value_holm))),
        h('td', { class: 'num' }, fmt(c.mann_whitney_u)), h('td', { class: 'num' }, fmt(c.a12)),
        h('td', { class: 'num', 'data-key': 'mann_whitney_p' }, pOr(c.mann_whitney_p, c.mann_whitney_absent)),
        h('td', { class: 'num', 'data-key': 'mann_whitney_p_holm' }, pval(c.mann_whitney_p_holm)),
        h('td', { class: 'num' }, c.pairs),
        h('td', { class: 'num', 'data-key': 'wilcoxon_p' }, pOr(c.wilcoxon_p, c.wilcoxon_absent)),
        h('td', { class: 'num', 'data-key': 'wilcoxon_p_holm' }, pval(c.wilcoxon_p_holm)),
        h('td', { class: 'num', 'data-key': 'runs_for_80_power' }, c.runs_for_80_power ?? pOr(null, c.runs_for_80_power_absent))))))];
}
