// Shared by the pages: the JSON API (same origin; the login cookie or nothing on loopback),
// formatting, and escaping. Every request goes to rad-server itself.
export async function api(path, options = {}) {
  const init = { credentials: 'same-origin', ...options };
  if (init.method === 'POST') init.headers = { 'X-Rad-Request': '1', ...(init.headers || {}) };
  const r = await fetch(`/api/v1/${path}`, init);
  if (r.status === 401) {
    location.href = `/login?next=${encodeURIComponent(location.pathname)}`;
    throw new Error('login required');
  }
  if (!r.ok) {
    let msg = `${r.status} ${r.statusText}`;
    try { msg = (await r.json()).error || msg; } catch (e) { /* not JSON */ }
    throw new Error(msg);
  }
  return r.json();
}

// int64 fields arrive as strings (protobuf's JSON mapping); absent fields are 0.
export const num = (v) => (v === undefined || v === null ? 0 : Number(v));

export function esc(s) {
  return String(s ?? '').replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

export const stateName = (s) => String(s || 'JOB_STATE_UNSPECIFIED').replace('JOB_STATE_', '').toLowerCase();

export function fmtSeconds(s) {
  s = num(s);
  if (s < 0) return '–';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  const m = Math.floor(s / 60);
  return m < 60 ? `${m} min ${Math.round(s - 60 * m)} s` : `${Math.floor(m / 60)} h ${m % 60} min`;
}

export function fmtError(e) {
  const pct = 100 * num(e);
  if (!(pct > 0)) return '–';
  return `${pct >= 10 ? pct.toFixed(0) : pct >= 0.01 ? pct.toPrecision(2) : pct.toExponential(1)}%`;
}

// Fraction of the job done, 0..1, from its stage and counts (bake: passes against the
// tolerance's estimate, trace: tiles).
export function jobFraction(job) {
  const p = job.progress || {};
  const st = stateName(job.state);
  if (st === 'succeeded') return 1;
  if (p.stage === 'bake') {
    const max = Math.max(1, num(p.max_passes));
    const done = num(p.passes_done);
    const inPass = num(p.texels_total) > 0 ? num(p.texels_done) / num(p.texels_total) : 0;
    const eta = num(p.eta_seconds);
    let total = max;
    const last = (p.passes || [])[num(p.passes?.length) - 1];
    if (eta >= 0 && last && done > 0) total = Math.min(max, done + Math.max(1, Math.round(eta / (num(last.seconds) / done))));
    return Math.min(0.8, (0.8 * (done + Math.min(inPass, 0.99))) / total);
  }
  if (p.stage === 'trace') return 0.8 + (0.19 * num(p.tiles_done)) / Math.max(1, num(p.tiles_total));
  if (p.stage === 'write') return 0.99;
  return 0;
}

export function progressText(job) {
  const p = job.progress || {};
  if (p.stage === 'bake') return `bake: pass ${num(p.pass)} of at most ${num(p.max_passes)} (${num(p.passes_done)} done)`;
  if (p.stage === 'trace') return `trace: ${num(p.tiles_done)} / ${num(p.tiles_total)} tiles`;
  return p.stage || stateName(job.state);
}
