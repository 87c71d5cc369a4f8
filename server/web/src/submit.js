// The submit form: built from the JobSpec schema of /v1/openapi.json (every default filled in), it sends
// only the fields changed from their defaults, and shows the daemon's 422 `errors[].field` beside the
// fields they name. Beside it, what the job would cost (episodes, physics steps, core and wall time), from
// the daemon's dry run of the spec (POST /v1/jobs?dry_run=true), asked again a moment after each edit.
import { apiDocument, post } from './api.js';
import { duration, fmt, h } from './util.js';

// How long the form waits after an edit before it asks for the estimate again [ms].
const ESTIMATE_DELAY_MS = 400;

function resolve(doc, schema) {
  let s = schema;
  for (let i = 0; s && s.$ref && i < 10; i++) s = s.$ref.replace('#/', '').split('/').reduce((o, k) => o?.[k], doc);
  return s || {};
}

// The algorithm choices of a oneOf with a discriminator on "name": [[name, schema]].
function algorithmChoices(doc, schema) {
  return (schema.oneOf || schema.anyOf || []).map((ref) => {
    const s = resolve(doc, ref);
    const name = s.properties?.name?.const ?? s.properties?.name?.enum?.[0] ?? s.properties?.name?.default ?? s.title;
    return [name, s];
  }).filter(([name]) => name);
}

function valueText(v) {
  if (v === undefined || v === null) return '';
  return typeof v === 'object' ? JSON.stringify(v) : String(v);
}

// One input for a scalar (or array) schema at dotted `path`; records it in `inputs`.
function inputFor(path, schema, inputs, value) {
  const type = Array.isArray(schema.type) ? schema.type.find((t) => t !== 'null') : schema.type;
  const def = value !== undefined ? value : schema.default;
  let input;
  if (schema.enum) {
    input = h('select', { name: path }, schema.enum.map((v) => h('option', { value: valueText(v), selected: valueText(v) === valueText(def) }, valueText(v))));
  } else if (type === 'boolean') {
    input = h('input', { type: 'checkbox', name: path, checked: def === true });
  } else if (type === 'number' || type === 'integer') {
    input = h('input', { type: 'number', name: path, step: type === 'integer' ? 1 : 'any', value: valueText(def), min: schema.minimum, max: schema.maximum });
  } else {
    input = h('input', { type: 'text', name: path, value: valueText(def), placeholder: type === 'array' ? 'JSON array' : '' });
  }
  inputs.push({ path, input, type, schema, initial: inputValue({ input, type }) });
  const hint = [schema.description, schema.minimum !== undefined || schema.maximum !== undefined ? `[${schema.minimum ?? ''}, ${schema.maximum ?? ''}]` : ''].filter(Boolean).join(' ');
  return h('div', { class: 'field', 'data-field': path }, input, hint ? h('span', { class: 'hint' }, hint) : null, h('span', { class: 'field-error' }));
}

function inputValue({ input, type }) {
  if (input.type === 'checkbox') return input.checked;
  const raw = input.value.trim();
  if (raw === '') return undefined;
  if (type === 'number' || type === 'integer') return Number(raw);
  if (type === 'array' || type === 'object') { try { return JSON.parse(raw); } catch { return raw; } }
  return raw;
}

function setPath(obj, path, value) {
  const keys = path.split('.');
  let o = obj;
  for (const k of keys.slice(0, -1)) o = (o[k] ??= {});
  o[keys[keys.length - 1]] = value;
}

// The object form of a schema: itself when it has properties, else its first oneOf/anyOf branch that
// has (the condition is an object or a shorthand string).
function objectSchema(doc, schema, depth = 0) {
  const s = resolve(doc, schema);
  if (s.properties) return s;
  if (depth > 4) return null;
  for (const branch of s.oneOf || s.anyOf || []) {
    const found = objectSchema(doc, branch, depth + 1);
    if (found) return found;
  }
  return null;
}

// The rows of an object schema's properties under `prefix` (nested objects one level deeper); a field's
// default is its own, else its key in the enclosing object's default.
function rows(doc, schema, prefix, inputs, depth = 0, parentDefault = undefined) {
  const out = [];
  for (const [key, raw] of Object.entries(schema.properties || {})) {
    const s = resolve(doc, raw);
    const path = prefix ? `${prefix}.${key}` : key;
    const def = s.default ?? parentDefault?.[key];
    const object = depth < 2 ? objectSchema(doc, s) : null;
    if (object) {
      out.push(h('label', {}, path), h('div', { class: 'field', 'data-field': path },
        h('span', { class: 'hint' }, s.description || object.description || ''), h('span', { class: 'field-error' })));
      out.push(...rows(doc, object, path, inputs, depth + 1, def ?? undefined));
    } else {
      out.push(h('label', { for: path }, path), inputFor(path, s, inputs, def ?? undefined));
    }
  }
  return out;
}

export async function submitPage(main) {
  const doc = await apiDocument();
  const spec = resolve(doc, doc.components.schemas.JobSpec);
  const form = h('form', { class: 'spec', id: 'submit-form', novalidate: true });
  const general = h('div', { class: 'error', id: 'form-errors' });
  const preview = h('pre', { id: 'spec-preview' });
  const estimate = h('div', { id: 'estimate', class: 'muted' }, 'Estimating…');
  let inputs = [];
  const algorithmSchema = resolve(doc, spec.properties.algorithm);
  const choices = algorithmChoices(doc, algorithmSchema);
  const algorithmBox = h('div', { style: 'display:contents' });
  const algorithmSelect = h('select', { name: 'algorithm.name', id: 'algorithm' }, choices.map(([name]) => h('option', { value: name }, name)));

  function build() {
    inputs = [];
    const chosen = choices.find(([name]) => name === algorithmSelect.value)?.[1] || {};
    const algo = { ...chosen, properties: Object.fromEntries(Object.entries(chosen.properties || {}).filter(([k]) => k !== 'name')) };
    algorithmBox.replaceChildren(...rows(doc, algo, 'algorithm', inputs, 1));
    const rest = { properties: Object.fromEntries(Object.entries(spec.properties).filter(([k]) => k !== 'algorithm')) };
    form.replaceChildren(
      h('label', { for: 'algorithm' }, 'algorithm.name'), h('div', { class: 'field', 'data-field': 'algorithm.name' }, algorithmSelect,
        h('span', { class: 'hint' }, algorithmSchema.description || ''), h('span', { class: 'field-error' })),
      algorithmBox, ...rows(doc, rest, '', inputs),
      h('span'), h('div', { class: 'actions' }, h('button', { type: 'submit', class: 'primary', id: 'submit' }, 'Submit job'), general));
    update();
  }
  // The spec sent: the algorithm's name and every field changed from its default.
  function current() {
    const out = { algorithm: { name: algorithmSelect.value } };
    for (const i of inputs) {
      const v = inputValue(i);
      if (v === undefined || JSON.stringify(v) === JSON.stringify(i.initial)) continue;
      setPath(out, i.path, v);
    }
    return out;
  }
  function update() {
    preview.textContent = JSON.stringify(current(), null, 2);
    scheduleEstimate();
  }
  // The dry run of the spec, a moment after the last edit; a reply to an older spec is dropped.
  let estimateTimer = null;
  let estimateAsked = 0;
  function scheduleEstimate() {
    clearTimeout(estimateTimer);
    estimateTimer = setTimeout(showEstimate, ESTIMATE_DELAY_MS);
  }
  async function showEstimate() {
    const asked = ++estimateAsked;
    let reply;
    try {
      reply = await post('/v1/jobs?dry_run=true', current());
    } catch (e) {
      if (asked !== estimateAsked) return;
      const errors = (e.problem?.errors || []).map((x) => `${x.field}: ${x.message}`);
      estimate.className = 'error';
      delete estimate.dataset.episodes;
      estimate.replaceChildren(h('div', {}, 'No estimate: ', e.problem?.detail || e.message), ...errors.map((t) => h('div', {}, t)));
      return;
    }
    if (asked !== estimateAsked) return;
    const x = reply.estimate;
    const bound = x.exact ? '' : 'at most ';
    const reevaluations = x.exact ? x.reevaluation_episodes_max : `${x.reevaluation_episodes_min}–${x.reevaluation_episodes_max}`;
    const row = (label, id, ...text) => [h('dt', {}, label), h('dd', { id }, ...text)];
    estimate.className = '';
    Object.assign(estimate.dataset, { episodes: x.episodes, physicsSteps: x.physics_steps, coreSeconds: x.core_seconds, wallSeconds: x.wall_seconds, slots: x.slots, generations: x.generations });
    estimate.replaceChildren(h('dl', { class: 'estimate' },
      row('generations', 'estimate-generations', fmt(x.generations)),
      row('episodes', 'estimate-episodes', `${bound}${fmt(x.episodes)} (${fmt(x.training_episodes)} training, ${reevaluations} re-evaluation, ${fmt(x.test_episodes)} test)`),
      row('physics steps', 'estimate-steps', `${x.physics_steps.toPrecision(3)} (${fmt(x.steps_per_episode)} per episode; settles ${x.settles_shared ? 'shared' : 'one per seed'})`),
      row('core time', 'estimate-core', `${duration(x.core_seconds)} (${fmt(x.core_seconds / 3600)} core-hours at ${fmt(x.core_s_per_step * 1e6)} µs a step, measured on the daemon)`),
      row('wall time', 'estimate-wall', `${duration(x.wall_seconds)} on ${x.slots} evaluation slot${x.slots === 1 ? '' : 's'}${x.ranks > 1 ? ` (${x.ranks} MPI ranks)` : ''}`)));
  }
  function clearErrors() {
    general.replaceChildren();
    for (const f of form.querySelectorAll('.field')) { f.classList.remove('invalid'); f.querySelector('.field-error').textContent = ''; }
  }
  // Places each error beside its field, or the nearest enclosing one; the rest above the button.
  function showErrors(problem) {
    const left = [];
    for (const e of problem.errors || []) {
      let path = e.field || '';
      let el = null;
      while (path && !(el = form.querySelector(`.field[data-field="${CSS.escape(path)}"]`))) {
        path = path.replace(/(\[[^\]]*\]|\.[^.[]*)$/, '');
        if (!/[.[]/.test(path) && !form.querySelector(`.field[data-field="${CSS.escape(path)}"]`)) { el = null; break; }
      }
      if (el) {
        el.classList.add('invalid');
        const err = el.querySelector('.field-error');
        err.textContent = (err.textContent ? err.textContent + '; ' : '') + (e.field === path ? e.message : `${e.field}: ${e.message}`);
      } else {
        left.push(`${e.field}: ${e.message}`);
      }
    }
    general.replaceChildren(h('div', {}, problem.detail || problem.title || 'Rejected'), ...left.map((t) => h('div', {}, t)));
  }

  algorithmSelect.addEventListener('change', build);
  form.addEventListener('input', update);
  form.addEventListener('change', update);
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors();
    try {
      const job = await post('/v1/jobs', current());
      location.hash = `#/jobs/${job.id}`;
    } catch (e) {
      if (e.problem) showErrors(e.problem); else general.textContent = e.message;
    }
  });
  build();
  main.replaceChildren(h('h1', {}, 'Submit a job'),
    h('p', { class: 'muted' }, 'The fields and their defaults come from the daemon\'s JobSpec schema (/v1/openapi.json); only changed fields are sent.'),
    h('div', { class: 'grid2' }, h('div', { class: 'card' }, form), h('div', { class: 'card sticky' }, h('h2', {}, 'Spec to send'), preview, h('h2', {}, 'What it would cost'), estimate)));
}
