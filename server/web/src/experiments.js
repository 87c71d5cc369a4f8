// Experiments: the list, and one experiment's arms overlaid with standard-error bands, the statistics
// table with p-values, the runs and the CSV downloads.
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
        h('button', { id: 'csv-comparisons', onclick: () => attempt(() => download(`/v1/experiments/${e.id}?format=csv&table=comparisons`, `experiment-${e.id}-comparisons.csv`)) }, 'comparisons')));
    plot?.destroy();
    plot = armCurves(chartEl, s.arms, x);
    chartEl.dataset.bands = String(plot.bandCount);
    chartEl.dataset.arms = String(s.arms.length);
    // A p-value, or (muted) why the test is absent: "identical_runs", "algorithm_differs", ...
    const pOr = (p, absent, bold = false) => (p === null && absent ? h('span', { class: 'muted absent' }, absent.replaceAll('_', ' ')) : bold ? h('b', {}, pval(p)) : pval(p));
    stats.replaceChildren(h('h2', {}, 'Final distance per arm'),
      h('table', { id: 'arm-stats' }, h('thead', {}, h('tr', {}, ['arm', 'completed', 'n_eff', 'mean [m]', 'sd', 'se', '95 % CI', 'median', 'q1 – q3'].map((t) => h('th', {}, t)))),
        h('tbody', {}, s.arms.map((a, i) => h('tr', {},
          h('td', {}, h('i', { class: 'legend-swatch', style: `background:${palette[i % palette.length]}` }), a.arm),
          h('td', {}, `${a.completed} / ${a.runs}`),
          h('td', { class: 'num', title: a.n_eff < a.completed ? 'its completed runs are identical: one observation, not tested' : '' }, a.n_eff < a.completed ? h('b', {}, `${a.n_eff} (identical runs)`) : a.n_eff),
          h('td', { class: 'num' }, fmt(a.final_mean_m)), h('td', { class: 'num' }, fmt(a.final_sd_m)),
          h('td', { class: 'num' }, fmt(a.final_se_m)), h('td', {}, a.ci95_m ? `[${fmt(a.ci95_m[0])}, ${fmt(a.ci95_m[1])}]` : '–'),
          h('td', { class: 'num' }, fmt(a.final_median_m)), h('td', {}, `${fmt(a.final_q1_m)} – ${fmt(a.final_q3_m)}`))))),
      h('h2', {}, 'Comparisons (two-sided; Holm: adjusted over all pairs of arms; Wilcoxon signed-rank only for real pairs, runs with the same algorithm and seed)'),
      h('table', { id: 'comparisons' }, h('thead', {}, h('tr', {}, ['a', 'b', 'n', 'mean a − b [m]', 'd', 't', 'df', 'p (Welch)', 'Holm', 'U', 'A12', 'p (MW)', 'Holm', 'pairs', 'p (Wilcoxon)', 'Holm', 'runs for 80 % power'].map((t) => h('th', {}, t)))),
        h('tbody', {}, s.comparisons.map((c) => h('tr', {},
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
          h('td', { class: 'num', 'data-key': 'runs_for_80_power' }, c.runs_for_80_power ?? pOr(null, c.runs_for_80_power_absent)))))));
    runs.replaceChildren(h('h2', {}, 'Runs'), h('table', {}, h('thead', {}, h('tr', {}, ['job', 'arm', 'run', 'seed', 'state', 'generation', 'best [m]'].map((t) => h('th', {}, t)))),
      h('tbody', {}, (e.jobs || []).map((j) => h('tr', {}, h('td', {}, h('a', { href: `#/jobs/${j.job_id}` }, j.job_id)), h('td', {}, j.arm), h('td', {}, j.run),
        h('td', {}, j.seed), h('td', {}, stateBadge(j.state)), h('td', {}, j.generation), h('td', { class: 'num' }, fmt(j.best_fitness_m)))))));
  }
  render(await get(`/v1/experiments/${id}`));
  // Live: reload (at most every 2 s) when one of its jobs changes.
  let pending = null;
  const off = onJobEvent((kind, job) => {
    if (kind !== 'resync' && !(last?.jobs || []).some((j) => String(j.job_id) === String(job.id))) return;
    pending ??= setTimeout(() => { pending = null; get(`/v1/experiments/${id}`).then(render).catch(() => {}); }, 2000);
  });
  signal.addEventListener('abort', () => { off(); clearTimeout(pending); plot?.destroy(); });
}
