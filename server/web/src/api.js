// The daemon's REST API as the pages use it: the bearer token (kept in sessionStorage), JSON requests
// whose failures carry the problem+json body, and the live event stream with a polling fallback.

const TOKEN_KEY = 'tensegrityd.token';

export function token() { return sessionStorage.getItem(TOKEN_KEY) || ''; }
export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value); else sessionStorage.removeItem(TOKEN_KEY);
}

// An API failure: `status`, and the problem details (`problem.errors` lists bad fields).
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem?.detail || problem?.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
  }
}

// Where the API is: the page's own origin (the dashboard is served by the daemon).
export const base = '';

export async function request(method, path, body) {
  const headers = {};
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const res = await fetch(base + path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const type = res.headers.get('Content-Type') || '';
  const payload = type.includes('json') ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, typeof payload === 'object' ? payload : { detail: payload });
  return payload;
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);

// The daemon's OpenAPI document (GET /v1/openapi.json, which needs no token), fetched once per page and
// again only after a failure: the submit form and the condition text are written from its schemas.
let documentPromise = null;
export function apiDocument() {
  documentPromise ??= get('/v1/openapi.json').catch((e) => { documentPromise = null; throw e; });
  return documentPromise;
}

// A URL that downloads with the token (for links: CSV). EventSource and <a> cannot send headers; the
// CSV routes need the header, so downloads go through fetch and a blob.
export async function download(path, filename) {
  const headers = token() ? { Authorization: `Bearer ${token()}` } : {};
  const res = await fetch(base + path, { headers });
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => ({})));
  const url = URL.createObjectURL(await res.blob());
  const a = Object.assign(document.createElement('a'), { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// ---- live events ----------------------------------------------------------------------------------
// One EventSource for the whole page (GET /v1/events; with a token, ?access_token=, the one route that
// takes it). Listeners get (kind, job) for kind "job" or "generation", and ("resync") when events were
// lost or the page fell back to polling: they should then reload what they show.

const listeners = new Set();
let source = null;
let pollTimer = null;
let mode = 'connecting';
const modeListeners = new Set();

export function onJobEvent(fn) { listeners.add(fn); return () => listeners.delete(fn); }
export function onLiveMode(fn) { modeListeners.add(fn); fn(mode); return () => modeListeners.delete(fn); }
export function liveMode() { return mode; }

function setMode(m) {
  mode = m;
  for (const fn of modeListeners) fn(m);
}

function emit(kind, data) {
  for (const fn of [...listeners]) {
    try { fn(kind, data); } catch (e) { console.error(e); }
  }
}

let failures = 0;
export function connectEvents() {
  if (source) source.close();
  clearInterval(pollTimer);
  pollTimer = null;
  const url = base + '/v1/events' + (token() ? `?access_token=${encodeURIComponent(token())}` : '');
  source = new EventSource(url);
  source.onopen = () => { failures = 0; setMode('live'); emit('resync'); };
  for (const kind of ['job', 'generation']) {
    source.addEventListener(kind, (e) => {
      try { emit(kind, JSON.parse(e.data)); } catch (err) { console.error(err); }
    });
  }
  source.addEventListener('resync', () => emit('resync'));
  source.onerror = () => {
    // EventSource retries by itself; after a few failures (503: too many streams, a proxy that buffers,
    // an old token) poll instead, and try the stream again now and then.
    failures += 1;
    if (failures >= 3 || source.readyState === EventSource.CLOSED) startPolling();
  };
}

function startPolling() {
  if (source) { source.close(); source = null; }
  if (pollTimer) return;
  setMode('polling');
  let ticks = 0;
  pollTimer = setInterval(() => {
    emit('resync');
    if (++ticks % 15 === 0) { failures = 0; connectEvents(); }  // every 30 s: the stream again
  }, 2000);
}

// For tests and the login: force the fallback.
export function pollOnly() { failures = 99; startPolling(); }
