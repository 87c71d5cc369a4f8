// The dashboard's entry: the token field, the live-update indicator and a hash router over the pages.
import { setToken, token, connectEvents, onLiveMode, ApiError } from './api.js';
import { h, loadConditionSchema } from './util.js';
import { jobsPage, jobPage } from './jobs.js';
import { submitPage } from './submit.js';
import { experimentsPage, experimentPage } from './experiments.js';
import { policiesPage, policyPage } from './policies.js';

const routes = [
  [/^#?\/?(jobs)?$/, (m, s) => jobsPage(m, s), 'jobs'],
  [/^#\/jobs\/(\d+)$/, (m, s, id) => jobPage(m, s, id), 'jobs'],
  [/^#\/submit$/, (m) => submitPage(m), 'submit'],
  [/^#\/experiments$/, (m) => experimentsPage(m), 'experiments'],
  [/^#\/experiments\/(\d+)$/, (m, s, id) => experimentPage(m, s, id), 'experiments'],
  [/^#\/policies$/, (m) => policiesPage(m), 'policies'],
  [/^#\/policies\/(\d+)$/, (m, s, id, q) => policyPage(m, s, id, q), 'policies'],
];

let controller = null;
async function route() {
  controller?.abort();
  controller = new AbortController();
  const main = document.getElementById('main');
  const [path, query = ''] = (location.hash || '#/jobs').split('?');
  const found = routes.find(([re]) => re.test(path));
  for (const a of document.querySelectorAll('nav a[data-nav]')) a.classList.toggle('active', found && a.dataset.nav === found[2]);
  if (!found) { main.replaceChildren(h('h1', {}, 'Not found'), h('p', {}, h('a', { href: '#/jobs' }, 'Jobs'))); return; }
  const match = path.match(found[0]);
  // The lists write conditions from the daemon's schema: loaded before the first page renders (a page
  // that cannot reach the daemon reports that itself).
  const { signal } = controller;
  // Each page draws into a view of its own: once a later route has replaced it, whatever an earlier page
  // still draws after its awaits (a list that loaded late) goes nowhere instead of over the new page.
  const view = h('div', { class: 'view' });
  main.replaceChildren(view);
  await loadConditionSchema().catch((e) => console.error(e));
  if (signal.aborted) return;
  try {
    await found[1](view, signal, match[1], new URLSearchParams(query));
  } catch (e) {
    if (signal.aborted) return;
    const needsToken = e instanceof ApiError && e.status === 401;
    view.replaceChildren(h('h1', {}, needsToken ? 'A token is needed' : 'Something went wrong'),
      h('p', { class: 'error', id: 'page-error' }, needsToken ? 'This daemon needs its token: open the link it logged at start-up (…/#token=…), or enter the token of its token file (data/tensegrity.token by default) above.' : e.message));
  }
}

// The link the daemon logs carries its token in the fragment (#token=...), which browsers never send: it
// goes into the tab's token store, then out of the address bar and the history (replaceState), so that
// it is not bookmarked, shared or left on screen. True when it found one.
function takeTokenFromFragment() {
  const match = /^#token=([^&]*)$/.exec(location.hash);
  if (!match) return false;
  let value = match[1];
  try { value = decodeURIComponent(value); } catch { /* not percent-encoded: as it is */ }
  setToken(value.trim());
  history.replaceState(null, '', location.pathname + location.search);
  return true;
}

function start() {
  takeTokenFromFragment();
  const form = document.getElementById('login');
  const input = document.getElementById('token');
  input.value = token();
  form.addEventListener('submit', (ev) => {
    ev.preventDefault();
    setToken(input.value.trim());
    connectEvents();
    route();
  });
  const live = document.getElementById('live');
  onLiveMode((mode) => {
    live.className = `live ${mode === 'live' ? 'on' : mode}`;
    live.textContent = mode === 'live' ? '● live' : mode === 'polling' ? '● polling' : '● connecting';
  });
  // The link pasted into a tab that shows the dashboard already changes only the fragment.
  window.addEventListener('hashchange', () => {
    if (takeTokenFromFragment()) {
      input.value = token();
      connectEvents();
    }
    route();
  });
  connectEvents();
  route();
}

start();
