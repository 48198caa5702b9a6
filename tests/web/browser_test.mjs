#!/usr/bin/env node
// Browser test of the web front end (client/web): headless Debian Chromium driven by
// playwright-core (from client/web's lockfile; no browser is downloaded).
//
//   WXROUTE_BASE_URL=http://127.0.0.1:8080 node tests/web/browser_test.mjs
//
// Loads the page from WXROUTE_BASE_URL (wxroute-server --web-dir, or nginx in front of it),
// solves Moorea -> Hiva Oa on ERA-Interim July 2000 with the Boeck canoe, and checks what the
// page shows against the server's own answer: the path drawn as a Leaflet polyline, the ETA, the
// voyage time with its error bar, the verdict, the convergence plot, the isochrones, the wind
// arrows, the coastlines; that impossible input is refused before sending; that a request the
// server refuses shows the server's message; and the runs and studies pages. Saves a screenshot
// to WXROUTE_SCREENSHOT (default: a temp file). Prints one line per check and
// "N passed, N failed" at the end; exits non-zero on any failure.
//
// WXROUTE_CHROMIUM overrides /usr/bin/chromium. WXROUTE_WEB_TEST_SKIP=land,wind,isochrones,studies
// skips those checks (they are reported as skipped), for a server that lacks those endpoints.
import { createRequire } from 'node:module';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const webDir = path.resolve(here, '../../client/web');
const require = createRequire(path.join(webDir, 'package.json'));
const { chromium } = require('playwright-core');

const base = (process.env.WXROUTE_BASE_URL ?? '').replace(/\/+$/, '');
if (!base) {
  console.error('browser_test: set WXROUTE_BASE_URL (run tests/web/run_browser_test.sh SERVER_BINARY)');
  process.exit(2);
}
const executablePath = process.env.WXROUTE_CHROMIUM || '/usr/bin/chromium';
const screenshot = process.env.WXROUTE_SCREENSHOT || path.join(tmpdir(), `wxroute-web-${process.pid}.png`);
const skip = new Set((process.env.WXROUTE_WEB_TEST_SKIP ?? '').split(',').map((s) => s.trim()).filter(Boolean));

let passed = 0;
let failed = 0;
let skipped = 0;
function ok(name, detail = '') {
  passed++;
  console.log(`ok   - ${name}${detail ? `: ${detail}` : ''}`);
}
function fail(name, detail) {
  failed++;
  console.log(`FAIL - ${name}: ${detail}`);
}
function check(name, cond, detail = '', failDetail = detail) {
  if (cond) ok(name, detail);
  else fail(name, failDetail || 'condition false');
  return !!cond;
}
function skipped_(name) {
  skipped++;
  console.log(`skip - ${name} (WXROUTE_WEB_TEST_SKIP)`);
}

// Never hang: the whole run is bounded.
const watchdog = setTimeout(() => {
  console.log('FAIL - watchdog: the browser test took longer than 240 s');
  process.exit(3);
}, 240_000);

const userDataDir = mkdtempSync(path.join(tmpdir(), 'wxroute-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath,
    headless: true,
    timeout: 60_000,
    viewport: { width: 1440, height: 1000 },
    locale: 'en-GB',
    timezoneId: 'Pacific/Tahiti', // not UTC: the page must read its time inputs as UTC anyway
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ],
  });
} catch (e) {
  console.log(`FAIL - launch Chromium (${executablePath}): ${e.message}`);
  rmSync(userDataDir, { recursive: true, force: true });
  process.exit(1);
}

const page = context.pages()[0] ?? (await context.newPage());
page.setDefaultTimeout(30_000);
const pageErrors = [];
page.on('pageerror', (e) => pageErrors.push(e.message));
page.on('console', (m) => {
  if (m.type() === 'error') console.log(`     (browser console: ${m.text()})`);
});
let solveRequests = 0;
page.on('request', (r) => {
  if (r.url().includes('/v1/routes:solve')) solveRequests++;
});

const text = async (sel) => ((await page.locator(sel).first().textContent()) ?? '').trim();

/** Fills the form, clicks Solve, returns the server's JSON answer and HTTP status. */
async function solve({ dn, departure = '2000-07-01T00:00' }) {
  await page.selectOption('#start-place', 'moorea');
  await page.selectOption('#finish-place', 'hiva-oa');
  await page.fill('#departure', departure);
  await page.selectOption('#dataset', 'tahiti-2000-07');
  await page.selectOption('#polar', 'boeck-v2');
  await page.fill('#dn', String(dn));
  await page.fill('#scale', '1');
  await page.setChecked('#iso-on', !skip.has('isochrones'));
  const [response] = await Promise.all([
    page.waitForResponse((r) => r.url().includes('/v1/routes:solve'), { timeout: 150_000 }),
    page.click('#solve'),
  ]);
  const body = await response.json().catch(() => ({}));
  await page.waitForFunction(
    () => ['solved', 'unreachable', 'error'].includes(document.getElementById('page-planner')?.dataset.solveState ?? ''),
    null, { timeout: 30_000 },
  );
  return { status: response.status(), body };
}

/** Checks that the page shows the answer it got. */
async function checkSolved(label, r) {
  const b = r.body;
  if (!check(`${label}: the server answered 200 and reachable`, r.status === 200 && b.reachable === true,
    `${b.waypoints?.length} waypoints, V_t ${b.voyageHours?.toFixed(2)} h`, `HTTP ${r.status} ${JSON.stringify(b).slice(0, 300)}`)) return;
  const n = b.waypoints.length;
  const d = await page.getAttribute('path.wx-route', 'd').catch(() => null);
  const drawn = d ? (d.match(/[ML]/g) ?? []).length : 0;
  check(`${label}: the route is drawn as a Leaflet polyline`, drawn === n && n >= 20,
    `${drawn} points in path.wx-route (waypoints: ${n})`, `path points ${drawn}, waypoints ${n}`);
  const legs = await page.locator('path.wx-leg').count();
  check(`${label}: the route is coloured by speed, one segment per leg, with a legend`,
    legs === n - 1 && (await page.isVisible('#speed-legend')), `${legs} legs`);
  const eta = await text('#eta');
  const expectEta = new Date(b.eta).toISOString().slice(0, 16).replace('T', ' ');
  check(`${label}: the ETA is shown`, eta === `${expectEta} UTC`, eta, `page "${eta}", server ${b.eta}`);
  const voyage = await text('#voyage');
  const hw = b.errorBar?.halfWidthHours;
  const want = hw !== undefined ? `${b.voyageHours.toFixed(1)} h ± ${hw.toFixed(1)} h` : `${b.voyageHours.toFixed(1)} h (no error bar)`;
  check(`${label}: the voyage time${hw !== undefined ? ' with its error bar' : ''} is shown`, voyage === want, voyage,
    `page "${voyage}", expected "${want}"`);
  const verdict = await text('#verdict');
  check(`${label}: the convergence verdict is shown in words`, !!b.errorBar?.verdict && verdict === b.errorBar.verdict,
    `${b.errorBar?.convergence}: "${verdict}"`, `page "${verdict}", server "${b.errorBar?.verdict}"`);
  const plot = await page.locator('#conv-plot canvas').count();
  check(`${label}: the convergence plot is drawn`, plot > 0, `${plot} canvas`);
  const rows = await page.locator('#waypoints tbody tr').count();
  check(`${label}: the waypoint table has every waypoint`, rows === n, `${rows} rows`);
  if (skip.has('isochrones')) skipped_(`${label}: isochrones`);
  else {
    const sent = (b.isochrones ?? []).length;
    const got = await page.locator('path.wx-isochrone').count();
    const labels = await page.locator('.iso-label').allTextContents();
    check(`${label}: the isochrones are drawn and labelled in hours`,
      sent > 0 && got > 0 && got <= sent && labels.length > 0 && labels.every((t) => /^\d+ h$/.test(t.trim())),
      `${got} of ${sent} lines drawn, labels ${labels.slice(0, 4).join(', ')}...`,
      `server sent ${sent} isochrones; page drew ${got}, labels [${labels.join(', ')}]`);
  }
  return b;
}

try {
  // ---- Load.
  const resp = await page.goto(`${base}/`, { waitUntil: 'domcontentloaded', timeout: 30_000 });
  check('the page loads from ' + base, resp && resp.ok(), `HTTP ${resp?.status()}`);
  check('the page is the wxroute front end', (await page.title()).startsWith('wxroute'), await page.title());
  await page.waitForFunction(() => document.getElementById('page-planner')?.dataset.listsLoaded === 'true', null, { timeout: 30_000 });
  const datasets = await page.locator('#dataset option').allTextContents();
  const polars = await page.locator('#polar option').evaluateAll((o) => o.map((x) => x.value));
  check('datasets and polars are listed from the API', datasets.includes('tahiti-2000-07') && polars.includes('boeck-v2'),
    `datasets [${datasets.join(', ')}], polars [${polars.join(', ')}]`);

  if (skip.has('land')) skipped_('coastlines');
  else {
    await page.waitForFunction(() => Number(document.getElementById('map')?.dataset.landFeatures ?? 0) > 0, null, { timeout: 30_000 })
      .catch(() => {});
    const features = await page.getAttribute('#map', 'data-land-features');
    const land = await page.locator('path.wx-land').count();
    check('coastlines are drawn from v1/land', Number(features) > 0 && land > 0,
      `${features} features at resolution ${await page.getAttribute('#map', 'data-land-resolution')}`,
      `no land drawn; notice: "${await text('#map-notice')}"`);
  }

  // ---- A click on the chart sets the start (then the finish).
  const box = await page.locator('#map').boundingBox();
  await page.mouse.click(box.x + box.width * 0.3, box.y + box.height * 0.6);
  const clicked = { lat: await page.inputValue('#start-lat'), lon: await page.inputValue('#start-lon'), place: await page.inputValue('#start-place') };
  check('a click on the chart sets the start', clicked.place === '' && clicked.lat !== '-17.53' && Math.abs(Number(clicked.lat)) <= 90
    && (await page.isChecked('input[name=click][value=finish]')), `${clicked.lat}, ${clicked.lon}; next click sets the finish`);

  // ---- Impossible input is refused before sending.
  const before = solveRequests;
  await page.selectOption('#start-place', 'moorea');
  await page.selectOption('#finish-place', 'hiva-oa');
  await page.fill('#dn', '0');
  await page.click('#solve');
  const dnErr = await text('#dn-err');
  check('d_n = 0 is refused next to the field', (await page.isVisible('#dn-err')) && /greater than 0/.test(dnErr), dnErr);
  await page.fill('#dn', '10');
  await page.fill('#start-lat', '95');
  await page.click('#solve');
  const latErr = await text('#start-err');
  check('a latitude of 95 is refused next to the field', (await page.isVisible('#start-err')) && /-90 to 90/.test(latErr), latErr);
  await page.selectOption('#start-place', 'hiva-oa');
  await page.click('#solve');
  const sameErr = await text('#finish-err');
  check('start == finish is refused', /not be the start/.test(sameErr), sameErr);
  await page.selectOption('#start-place', 'moorea');
  await page.fill('#departure', '');
  await page.click('#solve');
  check('a missing departure is refused', /departure/i.test(await text('#departure-err')), await text('#departure-err'));
  check('nothing was sent for the refused input', solveRequests === before,
    `state "${await page.getAttribute('#page-planner', 'data-solve-state')}", ${solveRequests - before} requests`);

  // ---- A request the server refuses: a departure outside the dataset.
  const bad = await solve({ dn: 10, departure: '1990-01-01T00:00' });
  const shown = await text('#solve-error-message');
  check('the server refuses a departure outside the data (1990-01-01)', bad.status >= 400 && !!bad.body.message,
    `HTTP ${bad.status} ${bad.body.code}`);
  check("the server's message is shown on the page", (await page.isVisible('#solve-error')) && shown === bad.body.message,
    `"${shown}"`, `page "${shown}", server "${bad.body.message}"`);
  check('the error code is shown', (await text('#solve-error .error-code')).startsWith(bad.body.code ?? '?'),
    await text('#solve-error .error-code'));

  // ---- The brief's case: d_n 20.
  const r20 = await solve({ dn: 20 });
  await checkSolved('Moorea -> Hiva Oa, d_n 20', r20);
  check('the error box is gone after a good solve', !(await page.isVisible('#solve-error')));

  // ---- The README's case, d_n 10: 218.3 h ± 4.7 h, monotone.
  const r10 = await solve({ dn: 10 });
  const b10 = await checkSolved('Moorea -> Hiva Oa, d_n 10', r10);
  const voyage = await text('#voyage');
  check('d_n 10: the error bar reads "V h ± E h"', /^\d+(\.\d)? h ± ?\d+(\.\d)? h$/.test(voyage), voyage);

  // ---- Wind at the departure.
  if (skip.has('wind')) skipped_('wind arrows');
  else {
    const [wr] = await Promise.all([
      page.waitForResponse((r) => r.url().includes('/wind?'), { timeout: 30_000 }),
      page.click('#wind-show'),
    ]);
    const wind = await wr.json().catch(() => ({}));
    await page.waitForFunction(() => /arrows|wind/i.test(document.getElementById('wind-status')?.textContent ?? ''), null, { timeout: 10_000 }).catch(() => {});
    const arrows = await page.locator('.wx-wind-arrow').count();
    const vs = wind.vectors ?? [];
    if (check('the wind field is drawn as arrows', wr.status() === 200 && vs.length > 0 && arrows === vs.length,
      `${arrows} arrows for ${wind.time}`, `HTTP ${wr.status()}, ${vs.length} vectors, ${arrows} arrows: ${await text('#wind-status')}`)) {
      const rot = await page.locator('.wx-wind-arrow svg').first().evaluate((s) => s.style.transform);
      const want = (((vs[0].fromDeg ?? 0) + 180) % 360).toFixed(1);
      check('arrows point where the wind blows to (from + 180°)', rot === `rotate(${want}deg)`,
        `from ${vs[0].fromDeg?.toFixed(1)}° -> ${rot}`);
    }
  }
  await page.evaluate(() => document.querySelector('#page-planner .main')?.scrollTo(0, 0));
  await page.waitForTimeout(400);
  await page.screenshot({ path: screenshot, fullPage: false });
  ok('screenshot saved', screenshot);

  // ---- The runs page shows this run.
  await page.click('nav a[data-tab=runs]');
  await page.waitForSelector('#runs-table tbody tr', { timeout: 15_000 });
  const runRow = page.locator(`#runs-table tbody tr[data-id="${b10?.runId}"]`);
  check('the runs page lists the solve', (await runRow.count()) === 1, `run ${b10?.runId}`);
  if ((await runRow.count()) === 1) {
    await runRow.click();
    await page.waitForSelector('#run-detail pre.json', { timeout: 15_000 });
    const detail = await text('#run-detail');
    check('a run opens with its request', detail.includes(b10.runId) && detail.includes('tahiti-2000-07'), 'GET v1/runs/{id}');
  }
  const refused = await page.locator('#runs-table .badge.bad').count();
  check('the refused request is in the run log too', refused >= 1, `${refused} non-OK rows`);

  // ---- The studies page.
  if (skip.has('studies')) skipped_('studies page');
  else {
    await page.click('nav a[data-tab=studies]');
    await page.waitForFunction(() => {
      const t = document.querySelector('#studies-table tbody');
      const e = document.getElementById('studies-error');
      return !!t || (e && !e.classList.contains('hidden'));
    }, null, { timeout: 15_000 });
    const err = (await page.isVisible('#studies-error')) ? await text('#studies-error') : '';
    check('the studies page lists studies from v1/studies', !err, `${await page.locator('#studies-table tbody tr[data-id]').count()} studies`, err);
  }

  check('no uncaught error on the page', pageErrors.length === 0, '', pageErrors.join(' | '));
} catch (e) {
  fail('browser test', e.stack ?? String(e));
  await page.screenshot({ path: screenshot }).catch(() => {});
  console.log(`     screenshot of the failure: ${screenshot}`);
} finally {
  await context.close().catch(() => {});
  rmSync(userDataDir, { recursive: true, force: true });
  clearTimeout(watchdog);
}

console.log(`${passed} passed, ${failed} failed${skipped ? `, ${skipped} skipped` : ''}`);
process.exit(failed ? 1 : 0);
