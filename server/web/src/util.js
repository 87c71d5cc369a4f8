// Small DOM and number helpers shared by the pages.
import { apiDocument } from './api.js';

// h('div', {class: 'x', onclick: fn}, child, ...): an element; strings become text nodes.
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

export function fmt(x, digits = 3) {
  if (x === null || x === undefined || Number.isNaN(x)) return '–';
  if (typeof x !== 'number') return String(x);
  if (Math.abs(x) >= 1000 || Number.isInteger(x)) return x.toLocaleString('en-US', { maximumFractionDigits: digits });
  if (Math.abs(x) >= 10 ** digits) return x.toFixed(0);  // toPrecision would give 1.9e+2
  return x.toPrecision(digits);
}

// A duration in seconds as people read it: "45 s", "3 min 10 s", "2 h 5 min".
export function duration(s) {
  if (s === null || s === undefined || !Number.isFinite(s)) return '–';
  const total = Math.round(s);
  if (total < 60) return `${total} s`;
  if (total < 3600) return `${Math.floor(total / 60)} min ${total % 60} s`;
  return `${Math.floor(total / 3600)} h ${Math.floor((total % 3600) / 60)} min`;
}

export function pval(p) {
  if (p === null || p === undefined) return '–';
  return p < 1e-4 ? p.toExponential(1) : p.toFixed(4);
}

export function stateBadge(state) { return h('span', { class: `state ${state}` }, state); }

// The fraction of its budget a job has spent: the daemon's progress.fraction.
export function jobFraction(job) { return job.progress?.fraction ?? 0; }

export function progressBar(fraction) {
  return h('span', { class: 'bar', title: `${Math.round(fraction * 100)} %` }, h('i', { style: `width:${(fraction * 100).toFixed(1)}%` }));
}

// The object form of the daemon's Condition schema (loadConditionSchema), from which conditionText writes.
let conditionSchema = null;

// The object form a schema describes, through its alternatives (a shorthand's oneOf, null); null if none.
function objectForm(schema) {
  if (!schema) return null;
  if (schema.properties) return schema;
  for (const alternative of schema.oneOf || []) {
    const object = objectForm(alternative);
    if (object) return object;
  }
  return null;
}

// Loads the Condition schema of /v1/openapi.json, once; the router awaits it before a page renders.
export async function loadConditionSchema() {
  conditionSchema ??= objectForm((await apiDocument()).components?.schemas?.Condition);
}

// Whether a field's value is set: present, not null, not an empty array and not its default.
function isSet(value, def) {
  if (value === undefined || value === null || (Array.isArray(value) && !value.length)) return false;
  return JSON.stringify(value) !== JSON.stringify(def);
}

function summaryValue(v) { return Array.isArray(v) ? v.join(',') : String(v); }

// A field's summary template filled in (base::Fields::Summary): "{}" is the field's value, "{key}" the key
// of the value when the field is an object, else the condition's field `key`; absent, its default.
function fillSummary(field, value, condition) {
  const own = objectForm(field);
  const [from, properties] = own ? [value, own.properties] : [condition, conditionSchema.properties];
  return field['x-summary'].replace(/\{([^{}]*)\}/g, (_, key) => {
    if (!key) return summaryValue(value);
    const v = (typeof from === 'object' ? from?.[key] : undefined) ?? properties[key]?.default;
    return v === undefined || v === null ? '' : summaryValue(v);
  });
}

// A condition as a short text ("nominal", "noise 0.1", "broken 3"): the summary of each field that is
// set, as the Condition schema declares it (x-summary, in the order of x-summary-order). Before the
// schema is loaded (it could not be), the condition's JSON.
export function conditionText(c) {
  if (!c) return 'nominal';
  if (typeof c === 'string') return c;
  if (!conditionSchema) return JSON.stringify(c);
  const parts = [];
  for (const name of conditionSchema['x-summary-order'] || []) {
    const field = conditionSchema.properties[name];
    if (isSet(c[name], field.default)) parts.push(fillSummary(field, c[name], c));
  }
  return parts.length ? parts.join(', ') : 'nominal';
}

export function toast(text, ms = 4000) {
  const el = document.getElementById('toast');
  el.textContent = text;
  el.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { el.hidden = true; }, ms);
}

// Runs an async action and shows its failure (the problem's detail) instead of throwing.
export async function attempt(fn) {
  try { return await fn(); } catch (e) { toast(e.message || String(e)); console.error(e); return undefined; }
}
