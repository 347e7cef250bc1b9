// `/`: every job (state, stage, pass, progress bar, ETA, estimated error, workers) and the
// connected workers, refreshed every second without reloading the page.
import { api, esc, num, stateName, fmtSeconds, fmtError, jobFraction, progressText } from './common.js';

// The bar never moves back: the fraction of a bake is an estimate that the ETA revises.
const shownFraction = new Map();
function jobRow(j) {
  const p = j.progress || {};
  const f = Math.max(jobFraction(j), shownFraction.get(j.id) || 0);
  shownFraction.set(j.id, f);
  const pct = Math.round(1000 * f) / 10;
  const running = stateName(j.state) === 'running';
  return `<tr data-job="${esc(j.id)}" data-state="${esc(stateName(j.state))}" data-pass="${num(p.passes_done)}">
    <td><a href="/jobs/${esc(j.id)}">${esc(j.id)}</a><div class="sub">${esc(j.scene)}</div></td>
    <td><span class="state ${esc(stateName(j.state))}">${esc(stateName(j.state))}</span>${j.bake_cached ? ' <span class="sub">cached bake</span>' : ''}</td>
    <td class="wide"><div class="bar" title="${pct}%"><div class="fill" style="width:${pct}%"></div></div>
      <div class="sub progress-text">${esc(progressText(j))}${j.error ? ` — ${esc(j.error)}` : ''}</div></td>
    <td>${running ? fmtSeconds(num(p.eta_seconds)) : '–'}</td>
    <td>${fmtError(p.estimated_error)}</td>
    <td>${running ? num(p.workers) : '–'}</td>
    <td><a href="/jobs/${esc(j.id)}/view">view</a></td></tr>`;
}

function workerRow(w) {
  return `<tr><td>${esc(w.id)}</td><td>${esc(String(w.kind || '').replace('WORKER_KIND_', '').toLowerCase())}</td>
    <td>${esc(w.gl_renderer || w.cpu)}</td><td>${esc(w.hostname)}</td><td>${num(w.leased_tasks)}</td>
    <td>${num(w.completed_tasks)}</td><td>${fmtSeconds(num(w.connected_seconds))}</td></tr>`;
}

async function refresh() {
  try {
    const [jobs, workers] = await Promise.all([api('jobs'), api('workers')]);
    const list = (jobs.jobs || []).slice().reverse();
    document.getElementById('jobs').innerHTML = list.length ? list.map(jobRow).join('')
      : '<tr><td colspan="7" class="sub">No jobs yet: <code>rad submit SCENE --server ADDRESS</code></td></tr>';
    const ws = workers.workers || [];
    document.getElementById('workers').innerHTML = ws.length ? ws.map(workerRow).join('')
      : '<tr><td colspan="7" class="sub">No worker connected.</td></tr>';
    document.getElementById('status').textContent = `updated ${new Date().toLocaleTimeString()}`;
  } catch (e) {
    document.getElementById('status').textContent = `error: ${e.message}`;
  }
}

refresh();
setInterval(refresh, 1000);
