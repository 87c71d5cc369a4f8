// uPlot charts: learning curves, experiment arms with standard-error bands, time series with a cursor.
import uPlot from 'uplot';

export const palette = ['#2f6fdb', '#d9480f', '#2b8a3e', '#ae3ec9', '#e8590c', '#0c8599', '#c2255c', '#5c940d', '#364fc7', '#868e96'];

function width(el) { return Math.max(320, el.clientWidth || 600); }

// A chart in `el` that resizes with it; returns the uPlot.
export function chart(el, opts, data) {
  el.replaceChildren();
  const plot = new uPlot({ width: width(el), height: opts.height || 300, ...opts }, data, el);
  const ro = new ResizeObserver(() => plot.setSize({ width: width(el), height: opts.height || 300 }));
  ro.observe(el);
  plot.hooks.destroy = [() => ro.disconnect()];
  return plot;
}

// A job's learning curve: best-so-far, this generation's best, mean, median, and the spread (best to
// worst) as a band, against `x` ("generation" or "evaluations").
export function learningCurve(el, rows, x) {
  const xs = rows.map((r) => r[x]);
  const data = [xs,
    rows.map((r) => r.best_so_far_m), rows.map((r) => r.best_m), rows.map((r) => r.mean_m),
    rows.map((r) => r.median_m), rows.map((r) => r.worst_m)];
  return chart(el, {
    title: 'learning curve',
    scales: { x: { time: false } },
    axes: [{ label: x === 'generation' ? 'generation' : 'evaluations' }, { label: 'distance [m]' }],
    series: [{ label: x },
      { label: 'best so far', stroke: palette[0], width: 2 },
      { label: 'generation best', stroke: palette[2] },
      { label: 'mean', stroke: palette[1] },
      { label: 'median', stroke: palette[3], dash: [4, 3] },
      { label: 'worst', stroke: '#adb5bd' }],
    bands: [{ series: [2, 5], fill: 'rgba(47,111,219,0.10)' }],
  }, data);
}

// Updates a learning curve with more rows (all of them).
export function setRows(plot, rows, x) {
  plot.setData([rows.map((r) => r[x]), rows.map((r) => r.best_so_far_m), rows.map((r) => r.best_m),
    rows.map((r) => r.mean_m), rows.map((r) => r.median_m), rows.map((r) => r.worst_m)]);
}

// Experiment arms: per arm the mean curve and mean ± SE as a band (aligned on a shared x).
export function armCurves(el, arms, x) {
  const key = x === 'evaluations' ? 'evaluations' : 'generation';
  const curveKey = x === 'evaluations' ? 'evaluations' : 'generations';
  const tables = arms.map((a) => {
    const c = a.curve?.[curveKey] || [];
    return [c.map((p) => p[key]), c.map((p) => p.mean_m), c.map((p) => p.mean_m + (p.se_m || 0)), c.map((p) => p.mean_m - (p.se_m || 0))];
  });
  const data = tables.length ? uPlot.join(tables) : [[]];
  const series = [{ label: key }];
  const bands = [];
  arms.forEach((a, i) => {
    const color = palette[i % palette.length];
    const at = 1 + i * 3;
    series.push({ label: a.arm, stroke: color, width: 2, spanGaps: true },
      { label: `${a.arm} +SE`, stroke: color, width: 0.5, alpha: 0.4, spanGaps: true, show: true },
      { label: `${a.arm} −SE`, stroke: color, width: 0.5, alpha: 0.4, spanGaps: true });
    bands.push({ series: [at + 1, at + 2], fill: hexAlpha(color, 0.18) });
  });
  const plot = chart(el, {
    title: 'mean best-so-far ± standard error',
    scales: { x: { time: false } },
    axes: [{ label: key }, { label: 'distance [m]' }],
    series, bands, height: 340,
  }, data);
  plot.bandCount = bands.length;
  return plot;
}

function hexAlpha(hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${n >> 16},${(n >> 8) & 255},${n & 255},${a})`;
}

// A time series chart with a vertical line at time `t` moved by plot.setTime(t): an element over the
// plot, so that moving it redraws nothing (the replay moves it every frame).
export function timeSeries(el, title, xs, ys, labels, yLabel, height = 220) {
  const series = [{ label: 't [s]' }, ...ys.map((_, i) => ({ label: labels[i], stroke: palette[i % palette.length], width: 1 }))];
  const plot = chart(el, {
    title, height,
    scales: { x: { time: false } },
    axes: [{ label: 't [s]' }, { label: yLabel }],
    legend: { show: ys.length <= 4 },
    series,
  }, [xs, ...ys]);
  const line = document.createElement('div');
  line.className = 'time-cursor';
  plot.over.append(line);
  plot.setTime = (t) => { line.style.transform = `translateX(${plot.valToPos(t, 'x')}px)`; };
  return plot;
}

// Points (x, mean ± sd) as a line with a band: the robustness sweeps.
export function sweepPlot(el, title, xLabel, xs, means, sds) {
  return chart(el, {
    title, height: 240,
    scales: { x: { time: false } },
    axes: [{ label: xLabel }, { label: 'distance [m]' }],
    series: [{ label: xLabel },
      { label: 'mean', stroke: palette[0], width: 2, points: { show: true, size: 7 } },
      { label: '+sd', stroke: palette[0], width: 0.5 },
      { label: '−sd', stroke: palette[0], width: 0.5 }],
    bands: [{ series: [2, 3], fill: 'rgba(47,111,219,0.15)' }],
  }, [xs, means, means.map((m, i) => m + (sds[i] || 0)), means.map((m, i) => m - (sds[i] || 0))]);
}
