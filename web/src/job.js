// `/jobs/ID`: one job, live over Server-Sent Events: progress, the per-pass plot of residual
// and estimated error against time, hemicube counts, skip decisions, the final image, outputs,
// the submitted spec and a cancel button.
import { api, esc, num, stateName, fmtSeconds, fmtError, jobFraction, progressText } from './common.js';

const id = decodeURIComponent(location.pathname.split('/')[2] || '');
const files = `/api/v1/jobs/${encodeURIComponent(id)}/files/`;
let reportPasses = null;
const workers = new Map();  // id -> WorkerInfo, refreshed every few seconds
async function refreshWorkers() {
  try { for (const w of (await api('workers')).workers || []) workers.set(w.id, w); } catch (e) { /* shown elsewhere */ }
}
refreshWorkers();
setInterval(refreshWorkers, 3000);  // a finished job's passes from report.json (progress has none after a restart)

// Passes in the progress' form: {pass, residual, estimated_error, seconds, ...}.
function passesOf(job) {
  const live = job.progress?.passes || [];
  if (live.length || !reportPasses) return live;
  let t = 0;
  return reportPasses.map((p) => ({
    pass: p.pass, residual: p.residual, estimated_error: p.estimated_error, seconds: (t += p.seconds),
    gathered: p.texels_gathered, interpolated: p.texels_interpolated,
    skipped_converged: p.texels_skipped_converged, rendered: p.hemicubes_rendered,
  }));
}

function drawPlot(passes) {
  const c = document.getElementById('plot');
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  c.width = w * dpr; c.height = h * dpr;
  const g = c.getContext('2d');
  g.scale(dpr, dpr);
  g.clearRect(0, 0, w, h);
  const L = 56, R = 12, T = 12, B = 32;
  g.strokeStyle = '#889'; g.fillStyle = '#ccd'; g.font = '11px sans-serif';
  g.strokeRect(L, T, w - L - R, h - T - B);
  const pts = passes.filter((p) => num(p.seconds) >= 0);
  if (!pts.length) { g.fillText('no pass finished yet', L + 10, T + 20); return; }
  const vals = pts.flatMap((p) => [num(p.residual), num(p.estimated_error)]).filter((v) => v > 0);
  const lo = Math.floor(Math.log10(Math.min(...vals, 1e-3))), hi = Math.ceil(Math.log10(Math.max(...vals, 1e-2)));
  const tmax = Math.max(...pts.map((p) => num(p.seconds)), 1e-3);
  const X = (t) => L + ((w - L - R) * t) / tmax;
  const Y = (v) => T + ((h - T - B) * (hi - Math.log10(Math.max(v, 10 ** lo)))) / Math.max(1, hi - lo);
  for (let e = lo; e <= hi; ++e) {
    g.fillText(`1e${e}`, 8, Y(10 ** e) + 4);
    g.beginPath(); g.moveTo(L, Y(10 ** e)); g.lineTo(w - R, Y(10 ** e)); g.strokeStyle = '#334'; g.stroke();
  }
  g.fillText('0 s', L, h - 10); g.fillText(`${tmax.toFixed(1)} s`, w - R - 40, h - 10);
  const series = [['residual', '#f6a623'], ['estimated_error', '#4fc3f7']];
  for (const [key, colour] of series) {
    g.strokeStyle = colour; g.fillStyle = colour; g.beginPath();
    pts.forEach((p, i) => (i ? g.lineTo(X(num(p.seconds)), Y(num(p[key]))) : g.moveTo(X(num(p.seconds)), Y(num(p[key])))));
    g.stroke();
    for (const p of pts) g.fillRect(X(num(p.seconds)) - 2, Y(num(p[key])) - 2, 4, 4);
  }
  g.fillStyle = '#f6a623'; g.fillText('residual', L + 10, T + 14);
  g.fillStyle = '#4fc3f7'; g.fillText('estimated error', L + 70, T + 14);
}

function render(job) {
  const p = job.progress || {};
  const st = stateName(job.state);
  document.getElementById('title').textContent = `${job.id} — ${job.scene || ''}`;
  document.getElementById('state').innerHTML = `<span class="state ${esc(st)}">${esc(st)}</span>${job.bake_cached ? ' (bake reused)' : ''}${job.error ? ` — ${esc(job.error)}` : ''}`;
  const pct = Math.round(1000 * jobFraction(job)) / 10;
  document.getElementById('fill').style.width = `${pct}%`;
  document.getElementById('progress-text').textContent = `${progressText(job)} · ETA ${st === 'running' ? fmtSeconds(num(p.eta_seconds)) : '–'} · estimated error ${fmtError(p.estimated_error)} · residual ${fmtError(p.residual)} · workers ${num(p.workers)}${job.gl_renderer ? ` · ${job.gl_renderer}` : ''}`;
  const passes = passesOf(job);
  drawPlot(passes);
  document.getElementById('passes').innerHTML = passes.map((q) => `<tr><td>${num(q.pass)}</td><td>${fmtError(q.residual)}</td><td>${fmtError(q.estimated_error)}</td><td>${num(q.seconds).toFixed(2)}</td><td>${num(q.rendered) < 0 ? '?' : num(q.rendered)}</td><td>${num(q.gathered)}</td><td>${num(q.interpolated)}</td><td>${num(q.skipped_converged)}</td></tr>`).join('');
  const ids = p.worker_ids || [];
  document.getElementById('workers').innerHTML = ids.map((w) => {
    const info = workers.get(w);
    return `<li>${esc(w)}${info ? ` <span class="sub">${esc(info.gl_renderer || info.cpu)} on ${esc(info.hostname)}</span>` : ''}</li>`;
  }).join('') || '<li class="sub">none now</li>';
  document.getElementById('skipped').innerHTML = (p.skipped || []).map((s) => `<li>${esc(s)}</li>`).join('') || '<li class="sub">none</li>';
  const outs = job.outputs || [];
  document.getElementById('outputs').innerHTML = outs.map((o) => `<li><a href="${files}${o.name.split('/').map(encodeURIComponent).join('/')}">${esc(o.name)}</a> <span class="sub">${num(o.digest?.size_bytes)} bytes</span></li>`).join('') || '<li class="sub">when the job succeeds</li>';
  const img = document.getElementById('image');
  if (outs.some((o) => o.name === 'image.png') && !img.src) img.src = `${files}image.png`;
  document.getElementById('cancel').disabled = st !== 'queued' && st !== 'running';
  if (st === 'succeeded' && !reportPasses && outs.some((o) => o.name === 'report.json'))
    fetch(`${files}report.json`).then((r) => r.json()).then((r) => { reportPasses = r.passes || []; render(job); }).catch(() => {});
}

document.getElementById('view').href = `/jobs/${encodeURIComponent(id)}/view`;
document.getElementById('cancel').onclick = async () => {
  try { render(await api(`jobs/${encodeURIComponent(id)}/cancel`, { method: 'POST' })); } catch (e) { alert(e.message); }
};
api(`jobs/${encodeURIComponent(id)}/spec`).then((s) => { document.getElementById('spec').textContent = JSON.stringify(s, null, 2); }).catch((e) => { document.getElementById('spec').textContent = e.message; });
api(`jobs/${encodeURIComponent(id)}`).then(render).catch((e) => { document.getElementById('state').textContent = e.message; });
const events = new EventSource(`/api/v1/jobs/${encodeURIComponent(id)}/events`);
events.onmessage = (m) => render(JSON.parse(m.data));
events.addEventListener('end', () => events.close());
window.addEventListener('resize', () => api(`jobs/${encodeURIComponent(id)}`).then(render));
