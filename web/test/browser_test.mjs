// The web UI in a real browser (Debian's chromium, headless, software WebGL) driven by
// playwright-core: run by tests/web_test.sh (here so that it finds web/node_modules) while the job it names bakes.
//   node browser_test.mjs BASE_URL JOB_ID WIDTH HEIGHT OUT_DIR
// Checks: the dashboard shows the job's progress advancing through at least two bake passes
// live (no reload); the walk-through shows live passes that brighten, then the final
// lightmaps; no page logs an error. Writes OUT_DIR/viewer.png (the canvas at the job's
// camera, WIDTH x HEIGHT), dashboard.png, job.png and view_full.png, and prints one JSON line
// of what it saw. Exit 0 when every check passed.
import { writeFileSync } from 'node:fs';
import { chromium } from 'playwright-core';

const [base, job, width, height, out] = process.argv.slice(2);
const W = Number(width), H = Number(height);
const errors = [];
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
const context = await browser.newContext({ viewport: { width: 1100, height: 700 }, deviceScaleFactor: 1 });
function watch(page, name) {
  page.on('pageerror', (e) => errors.push(`${name}: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`${name}: console: ${m.text()}`); });
}
const dash = await context.newPage();
watch(dash, 'dashboard');
await dash.goto(`${base}/`);
await dash.evaluate(() => { window.__sameDocument = true; });
const viewer = await context.newPage();
watch(viewer, 'viewer');
await viewer.setViewportSize({ width: W, height: H });
await viewer.goto(`${base}/jobs/${job}/view`);

// Poll both pages until the job ends and the viewer shows the final lightmaps.
const passes = new Set(), widths = [], livePasses = [];
let state = '', final = false, firstLiveMean = null, dashShot = false;
const t0 = Date.now();
while (Date.now() - t0 < 240000) {
  const row = await dash.evaluate((id) => {
    const tr = document.querySelector(`tr[data-job="${id}"]`);
    if (!tr) return null;
    return { state: tr.dataset.state, pass: Number(tr.dataset.pass), width: parseFloat(tr.querySelector('.fill').style.width) };
  }, job);
  if (row) {
    state = row.state;
    if (row.state === 'running' && row.pass >= 2 && !dashShot) {
      await dash.screenshot({ path: `${out}/dashboard.png` });  // for the README: a bake in progress
      dashShot = true;
    }
    if (row.state === 'running' && row.pass > 0) passes.add(row.pass);
    widths.push(row.width);
  }
  const v = await viewer.evaluate(() => ({ pass: window.radViewer?.pass || 0, final: !!window.radViewer?.final, status: window.radViewer?.status }));
  if (v.pass > 0 && !v.final && !livePasses.includes(v.pass)) {
    livePasses.push(v.pass);
    if (firstLiveMean === null) firstLiveMean = await viewer.evaluate(() => window.radViewer.mean());
  }
  final = v.final;
  if (v.status === 'error') break;
  if (final && (state === 'succeeded' || state === 'failed')) break;
  await new Promise((r) => setTimeout(r, 150));
}
check(state === 'succeeded', `job ended ${state || 'unseen'} on the dashboard`);
check(passes.size >= 2, `dashboard showed ${passes.size} distinct bake passes while running (want >= 2)`);
check(widths.length > 2 && widths[widths.length - 1] > widths[0], 'dashboard progress bar did not advance');
check(widths.every((w, i) => i === 0 || w >= widths[i - 1] - 1e-9), 'dashboard progress bar went backwards');
check(await dash.evaluate(() => window.__sameDocument === true), 'dashboard reloaded');
check(livePasses.length >= 1, 'viewer showed no live pass before the final lightmaps');
check(final, 'viewer never showed the final lightmaps');

const viewerState = await viewer.evaluate(() => ({ ...window.radViewer }));
const finalMean = await viewer.evaluate(() => window.radViewer.mean());
if (firstLiveMean !== null && livePasses[0] <= 3)  // passes 1-3 are visibly darker than the last
  check(finalMean > firstLiveMean * 1.05, `viewer did not brighten: pass 1 mean ${firstLiveMean}, final ${finalMean}`);
const png = await viewer.evaluate(() => window.radViewer.snapshot());
writeFileSync(`${out}/viewer.png`, Buffer.from(png.split(',')[1], 'base64'));

// Pictures for the README: the dashboard (above), the job page and the viewer with its controls.
if (!dashShot) await dash.screenshot({ path: `${out}/dashboard.png` });
const jobPage = await context.newPage();
watch(jobPage, 'job page');
await jobPage.goto(`${base}/jobs/${job}`);
await jobPage.waitForFunction(() => document.querySelectorAll('#passes tr').length > 0 && document.getElementById('image').complete, null, { timeout: 20000 }).catch(() => failures.push('job page: no pass rows or image'));
await jobPage.screenshot({ path: `${out}/job.png`, fullPage: true });
await viewer.setViewportSize({ width: 900, height: 600 });
await viewer.waitForTimeout(300);
await viewer.screenshot({ path: `${out}/view_full.png` });
await browser.close();

check(errors.length === 0, `pages logged errors: ${errors.join(' | ')}`);
check(viewerState.errors.length === 0, `viewer errors: ${viewerState.errors.join(' | ')}`);
console.log(JSON.stringify({ dashboard_passes: [...passes], viewer_live_passes: livePasses, first_live_mean: firstLiveMean, final_mean: finalMean, failures }));
process.exit(failures.length ? 1 : 0);
