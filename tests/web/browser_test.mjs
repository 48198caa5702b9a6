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
// arrows, the coastlines; the departure and arrival legs drawn apart from the lattice route; via
// points added by clicking the chart (a mode and Shift-click), listed, removed, sent as `via`, and
// the answer's via points as sailed, the router's turning points and the legs' nm and hours
// shown; that impossible input is refused before sending; that a request the
// server refuses shows the server's message; and the runs and studies pages. On the studies page
// it starts a small study through the form (60 solves) and waits until it is done, checks the five
// figures loaded, their CSV links, the per-factor table and the GCI summary against the server's
// numbers; checks that impossible study input is refused next to the field with nothing sent, that
// a study over the server's solve limit shows the server's message, and starts a long study, sees
// its progress polled and cancels it with the button. On the ensemble dataset named by
// WXROUTE_WEB_TEST_ENSEMBLE (run_browser_test.sh adds the three-member GRIB ensemble
// ens3-caribbean; unset: skipped) it checks that the ensemble is offered only there, refuses a bad
// fraction and an empty selection with nothing sent, and solves every member (all arriving),
// every member on a passage the slowest member's wind does not cover (one not arriving, P90 not
// reached) and a selection; each time the test asks the server itself with the page's request
// and checks the page against that answer: one member path per arrived member, the control
// highlighted, the corridor ring, the histogram's bar counts summing to the arrived members,
// P10/P50/P90 at the answer's hours, the members that did not arrive with the reason, the budget
// cells and verdict (screenshot: WXROUTE_ENSEMBLE_SCREENSHOT). Saves a screenshot to WXROUTE_SCREENSHOT and
// one of the studies page to WXROUTE_STUDY_SCREENSHOT (default: files in a temporary directory of
// its own, removed at the end unless a check failed or KEEP_TMP=1). Prints one line per check and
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
const shotsDir = mkdtempSync(path.join(tmpdir(), 'wxroute-web-shots-'));
const screenshot = process.env.WXROUTE_SCREENSHOT || path.join(shotsDir, 'planner.png');
const ensembleShot = process.env.WXROUTE_ENSEMBLE_SCREENSHOT || path.join(shotsDir, 'ensemble.png');
// The ensemble dataset to solve on (run_browser_test.sh adds one and sets this); unset: skipped.
const ensembleDataset = process.env.WXROUTE_WEB_TEST_ENSEMBLE ?? '';
// The far passage's finish: long enough that the slowest member (wind x 0.9) runs out of the 24 h
// of wind (measured 2026-12-17: members 0 and 1 arrive in 21.7 and 19.5 h, member 2 does not).
const ensembleFar = { lat: 27.5, lon: -70.0 };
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
  rmSync(shotsDir, { recursive: true, force: true });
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
let studyPosts = 0; // POST v1/studies (start), not :cancel
const isStudyPost = (r) => r.method() === 'POST' && new URL(r.url()).pathname.endsWith('/v1/studies');
page.on('request', (r) => {
  if (isStudyPost(r)) studyPosts++;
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
  return clickSolve('/v1/routes:solve');
}

/** Clicks Solve and waits for the answer at `endpoint` and the page's state after it. */
async function clickSolve(endpoint) {
  const [response] = await Promise.all([
    page.waitForResponse((r) => r.url().includes(endpoint), { timeout: 150_000 }),
    page.click('#solve'),
  ]);
  const body = await response.json().catch(() => ({}));
  await page.waitForFunction(
    () => ['solved', 'unreachable', 'error'].includes(document.getElementById('page-planner')?.dataset.solveState ?? ''),
    null, { timeout: 30_000 },
  );
  let request = {};
  try {
    request = response.request().postDataJSON() ?? {};
  } catch {
    request = {};
  }
  return { status: response.status(), body, request };
}

const isHarbourPart = (w) => w.part === 'departure_leg' || w.part === 'arrival_leg';

/** Screen position of the point halfway along the drawn route, moved dy pixels up. */
async function routeMidpoint(dy) {
  return page.locator('path.wx-route').first().evaluate((p, up) => {
    const q = p.getPointAtLength(p.getTotalLength() / 2);
    const m = p.getScreenCTM();
    return { x: m.a * q.x + m.c * q.y + m.e, y: m.b * q.x + m.d * q.y + m.f - up };
  }, dy);
}

/** The departure and arrival legs and the via points of an answer, as the page draws them. */
async function checkPassage(label, b) {
  const wps = b.waypoints ?? [];
  const p = b.passage ?? {};
  const fmt = (l) => (l === undefined ? '–' : Number(l).toFixed(1));
  for (const [key, cls, id, name] of [['departureLeg', 'wx-departure-leg', '#leg-departure', 'Out of the harbour'],
    ['arrivalLeg', 'wx-arrival-leg', '#leg-arrival', 'Into the harbour']]) {
    const leg = p[key];
    const drawn = await page.locator(`path.${cls}`).count();
    const pts = drawn ? Number(await page.getAttribute(`path.${cls}`, 'data-points')) : 0;
    const shown = await text(id);
    if (leg && (leg.points ?? []).length >= 2) {
      check(`${label}: the ${key} is drawn as its own dashed path with its nm and hours shown`,
        drawn === 1 && pts === leg.points.length && shown === `${name} ${fmt(leg.distanceNm)} nm · ${fmt(leg.hours)} h`,
        `${pts} points, "${shown}"`, `${drawn} paths of ${pts} points for ${leg.points.length}; page "${shown}"`);
    } else {
      check(`${label}: no ${key} in the answer, none drawn`, drawn === 0 && shown === `${name}: none needed`, `"${shown}"`,
        `${drawn} paths, "${shown}"`);
    }
  }
  const harbourSegs = wps.slice(0, -1).filter(isHarbourPart).length;
  const drawnHarbour = await page.locator('path.wx-harbour-leg').count();
  const drawnLattice = await page.locator('path.wx-leg').count();
  check(`${label}: leg segments (part departure_leg / arrival_leg) are drawn apart from the lattice's`,
    drawnHarbour === harbourSegs && drawnLattice === wps.length - 1 - harbourSegs,
    `${drawnHarbour} leg segments, ${drawnLattice} lattice segments`,
    `page ${drawnHarbour} leg + ${drawnLattice} lattice segments; waypoints: ${harbourSegs} leg, ${wps.length - 1 - harbourSegs} lattice`);
  const sailed = await page.locator('.wx-via-sailed').count();
  const spine = await page.locator('.wx-spine').count();
  check(`${label}: the via points as sailed and the router's turning points are marked`,
    sailed === (p.via ?? []).length && spine === (p.spine ?? []).length,
    `${sailed} via, ${spine} turning points`, `page ${sailed} via, ${spine} spine; server ${(p.via ?? []).length}, ${(p.spine ?? []).length}`);
}

/** The wind angles card: the TWA range sailed, the polar's range there and the held weather. */
async function checkWindAngles(label, b) {
  const t = b.sailedTwa;
  const deg = (x) => (x ?? 0).toFixed(0);
  const kn = (x) => (x ?? 0).toFixed(1);
  const sailed = await text('#twa-sailed');
  const polar = await text('#twa-polar');
  if (check(`${label}: the answer has the TWA range sailed`, !!t && (t.maxDeg ?? 0) >= (t.minDeg ?? 0) && (t.maxDeg ?? 0) > 0,
    JSON.stringify(t), `sailedTwa ${JSON.stringify(t)}`)) {
    const want = `TWA ${deg(t.minDeg)}–${deg(t.maxDeg)}° at TWS ${kn(t.twsMinKn)}–${kn(t.twsMaxKn)} kn`;
    check(`${label}: the page shows the TWA range sailed and the TWS met`, sailed === want, sailed, `page "${sailed}", expected "${want}"`);
    const wantPolar = `the polar sails ${deg(t.polarFromDeg)}–${deg(t.polarToDeg)}° there · ${t.anglesNote}`;
    check(`${label}: the page shows the polar's own range there and where its angles come from`, polar === wantPolar, polar,
      `page "${polar}", expected "${wantPolar}"`);
    // The waypoints as sent agree: every leg's |TWA| (and its second heading's) is within the range.
    const twas = (b.waypoints ?? []).flatMap((w) => [w.twaDeg, w.share1 !== undefined && w.share1 < 1 ? w.twa2Deg : undefined])
      .filter((x) => x !== undefined).map(Math.abs);
    check(`${label}: the range is the waypoints' own`, twas.length > 0 &&
      Math.abs(Math.min(...twas) - (t.minDeg ?? 0)) < 1e-9 && Math.abs(Math.max(...twas) - (t.maxDeg ?? 0)) < 1e-9,
      `${twas.length} angles`, `waypoints ${Math.min(...twas)}-${Math.max(...twas)}, answer ${t.minDeg}-${t.maxDeg}`);
  }
  const held = await text('#held-line');
  const h = b.heldWeather;
  const wantHeld = h
    ? h.from ? `weather held after ${new Date(h.from).toISOString().slice(0, 16).replace('T', ' ')} UTC: ${(h.hours ?? 0).toFixed(1)} h of the route sailed on it`
      : 'weather held (this weather has no end)'
    : 'weather not held';
  check(`${label}: the page says whether the weather was held`, held === wantHeld, held, `page "${held}", expected "${wantHeld}"`);
  return h;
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
  const harbourLegs = await page.locator('path.wx-harbour-leg').count();
  check(`${label}: the route is coloured by speed, one segment per leg, with a legend`,
    legs + harbourLegs === n - 1 && (await page.isVisible('#speed-legend')), `${legs} lattice + ${harbourLegs} harbour-leg segments`);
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
  // Every grid of the ladder is plotted (five with the least squares, not three), and the
  // caption names the estimator and the fit the server used, and lists each grid's V_t.
  const sentGrids = (b.errorBar?.grids ?? []).length;
  const plotted = Number(await page.getAttribute('#conv-plot', 'data-grids'));
  const caption = await text('#conv-caption');
  const gridTexts = (caption.split('Grids: ')[1] ?? '').split(' · ');
  const estimatorShown = await page.getAttribute('#conv-caption', 'data-estimator');
  const fitShown = await page.getAttribute('#conv-caption', 'data-fit');
  const expectWords = b.errorBar?.estimator === 'gci3' ? "Celik's three-grid GCI" : `least squares (Eça & Hoekstra) over ${sentGrids} grids`;
  check(`${label}: the convergence plot shows every grid and names the estimator and fit`,
    sentGrids >= 3 && plotted === sentGrids && gridTexts.length === sentGrids &&
      estimatorShown === (b.errorBar?.estimator ?? '') && fitShown === (b.errorBar?.fit ?? '') &&
      caption.includes(expectWords) && (!b.errorBar?.fit || caption.includes(`${b.errorBar.fit} fit`)) &&
      (b.errorBar?.grids ?? []).every((g) => g.voyageHours === undefined || caption.includes(`${g.voyageHours.toFixed(2)} h`)),
    `${plotted} of ${sentGrids} grids: "${caption}"`, `plotted ${plotted}, sent ${sentGrids}, caption "${caption}"`);
  const rows = await page.locator('#waypoints tbody tr').count();
  check(`${label}: the waypoint table has every waypoint`, rows === n, `${rows} rows`);
  const pa = b.passage ?? {};
  const chained = (pa.via ?? []).length > 0 || (pa.spine ?? []).length > 0 || !!pa.departureLeg || !!pa.arrivalLeg;
  if (skip.has('isochrones')) skipped_(`${label}: isochrones`);
  else if (chained) {
    // The server traces isochrones on a single lattice only (not with via points, legs or a spine).
    const got = await page.locator('path.wx-isochrone').count();
    check(`${label}: a route with via points, legs or a spine has no isochrones, and none are drawn`,
      (b.isochrones ?? []).length === 0 && got === 0, '', `server sent ${(b.isochrones ?? []).length}, page drew ${got}`);
  } else {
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

/** POSTs a JSON body to the server from here (not through the page): the test's own answer. */
async function postJson(pathname, body) {
  const res = await fetch(`${base}${pathname}`, {
    method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(body),
    signal: AbortSignal.timeout(120_000),
  });
  return { status: res.status, body: await res.json().catch(() => ({})) };
}

/** Fills the form for the Caribbean ensemble (26 N 72 W to the finish, 2017-09-06 18Z, land off). */
async function fillEnsemble(dataset, finish) {
  await page.selectOption('#dataset', dataset);
  await page.fill('#start-lat', '26');
  await page.fill('#start-lon', '-72');
  await page.fill('#finish-lat', String(finish.lat));
  await page.fill('#finish-lon', String(finish.lon));
  await page.fill('#departure', '2017-09-06T18:00');
  await page.selectOption('#polar', 'boeck-v2');
  await page.fill('#dn', '10');
  await page.fill('#scale', '1');
  await page.evaluate(() => { const d = document.querySelector('#land-res')?.closest('details'); if (d) d.open = true; });
  await page.selectOption('#land-res', 'off');
  await page.setChecked('#hold-weather', false);
}

/** Clicks Solve in ensemble mode; the page's request, the answer's status and body. */
const solveEnsembleOnPage = () => clickSolve('/v1/routes:solveEnsemble');

/**
 * What the page shows of an ensemble answer, against the answer the test asks for itself with the
 * page's request: the member routes (one path per arrived member), the control highlighted, the
 * corridor ring, the histogram (bar counts summing to the arrived members, P10/P50/P90 lines at
 * the answer's hours), the members that did not arrive with their reasons, and the budget cells.
 */
async function checkEnsemble(label, r) {
  if (!check(`${label}: the page's ensemble request answered 200`, r.status === 200 && Array.isArray(r.body.members),
    `${r.body.members?.length} members`, `HTTP ${r.status} ${JSON.stringify(r.body).slice(0, 300)}`)) return null;
  const own = await postJson('/v1/routes:solveEnsemble', r.request);
  if (!check(`${label}: the test's own request (the page's body) answered 200`, own.status === 200, '',
    `HTTP ${own.status} ${JSON.stringify(own.body).slice(0, 300)}`)) return null;
  const e = own.body;
  const a = e.arrival ?? {};
  const b = e.budget ?? {};
  const arrived = (e.members ?? []).filter((m) => m.reachable).map((m) => m.number ?? 0);
  check(`${label}: the answer's arrived count is its members that arrived`, (a.arrived ?? 0) === arrived.length,
    `${arrived.length} of ${a.members}`, `arrival.arrived ${a.arrived}, reachable members ${arrived.length}`);
  const drawn = await page.locator('path.wx-member').evaluateAll((ps) => ps.map((p) => Number(p.getAttribute('data-member'))));
  check(`${label}: one thin route per arrived member is drawn`,
    drawn.length === arrived.length && [...drawn].sort((x, y) => x - y).join() === arrived.join(),
    `${drawn.length} paths: members ${drawn.join(', ')}`, `paths for members [${drawn.join(', ')}], arrived [${arrived.join(', ')}]`);
  const pointsOk = await page.locator('path.wx-member').evaluateAll((ps) => ps.map((p) => ({
    member: Number(p.getAttribute('data-member')), n: (p.getAttribute('d')?.match(/[ML]/g) ?? []).length })));
  check(`${label}: each member's path has every one of its waypoints`,
    pointsOk.every(({ member, n }) => n === (e.members.find((m) => (m.number ?? 0) === member)?.waypoints ?? []).length),
    JSON.stringify(pointsOk));
  const control = await page.getAttribute('path.wx-member-control', 'data-member').catch(() => null);
  const wantControl = arrived.includes(b.performanceMember ?? 0) ? String(b.performanceMember ?? 0) : null;
  check(`${label}: the control member is highlighted`, control === wantControl, `member ${control}`,
    `highlighted ${control}, control ${wantControl}`);
  // The median member: the arrived one nearest P50 (the lowest number on a tie), dashed over the
  // others unless it is the control.
  let median = null;
  if (a.p50Hours !== undefined) {
    for (const m of e.members ?? []) {
      if (m.reachable && (median === null || Math.abs(m.voyageHours - a.p50Hours) < Math.abs(median.voyageHours - a.p50Hours))) median = m;
    }
  }
  const medianDrawn = await page.locator('path.wx-member-median').evaluateAll((ps) => ps.map((p) => p.getAttribute('data-member')));
  const wantMedian = median && String(median.number ?? 0) !== wantControl ? [String(median.number ?? 0)] : [];
  check(`${label}: the median member is highlighted (unless it is the control)`, JSON.stringify(medianDrawn) === JSON.stringify(wantMedian),
    median ? `member ${median.number ?? 0}${wantMedian.length ? '' : ' (the control)'}` : 'no P50',
    `drawn ${JSON.stringify(medianDrawn)}, expected ${JSON.stringify(wantMedian)}`);
  const corridor = await page.locator('path.wx-corridor').count();
  const ring = e.corridor ?? [];
  const ringDrawn = corridor ? (((await page.getAttribute('path.wx-corridor', 'd')) ?? '').match(/[ML]/g) ?? []).length : 0;
  check(`${label}: the corridor polygon is drawn from the answer's ring`,
    ring.length >= 4 ? corridor === 1 && Number(await page.getAttribute('path.wx-corridor', 'data-points')) === ring.length &&
      ringDrawn >= ring.length - 1 : corridor === 0,
    `${ring.length} ring points, ${ringDrawn} drawn`, `${corridor} corridor paths, ${ringDrawn} points drawn for a ring of ${ring.length}`);
  check(`${label}: the ensemble legend is shown`, await page.isVisible('#ensemble-legend'),
    (await text('#ensemble-legend')).slice(0, 120));
  // The histogram.
  const counts = await page.locator('#ens-hist rect.hist-bar').evaluateAll((rs) => rs.map((x) => Number(x.getAttribute('data-count'))));
  const total = counts.reduce((x, y) => x + y, 0);
  check(`${label}: the histogram's bars hold every arrived member once`, total === arrived.length && counts.length >= 1,
    `bars ${counts.join(', ')}`, `bars ${counts.join(', ')} (total ${total}), arrived ${arrived.length}`);
  const marks = await page.locator('#ens-hist line.hist-pct').evaluateAll((ls) =>
    Object.fromEntries(ls.map((l) => [l.getAttribute('data-p'), l.getAttribute('data-hours')])));
  const wantMarks = Object.fromEntries([['P10', a.p10Hours], ['P50', a.p50Hours], ['P90', a.p90Hours]]
    .filter(([, v]) => v !== undefined).map(([k, v]) => [k, String(v)]));
  check(`${label}: P10/P50/P90 are marked at the answer's hours (absent ones named not reached)`,
    JSON.stringify(marks) === JSON.stringify(wantMarks) &&
      (Object.keys(wantMarks).length === 3 || /not reached/.test(await text('#hist-caption'))),
    JSON.stringify(marks), `page ${JSON.stringify(marks)}, answer ${JSON.stringify(wantMarks)}`);
  const fmtH = (v, d) => (v === undefined ? 'not reached' : `${v.toFixed(d)} h`);
  const pcts = await text('#ens-pcts');
  const wantPcts = `${fmtH(a.p10Hours, 1)} / ${fmtH(a.p50Hours, 1)} / ${fmtH(a.p90Hours, 1)}`;
  check(`${label}: the P10 / P50 / P90 card`, pcts === wantPcts, pcts, `page "${pcts}", expected "${wantPcts}"`);
  const arrivedCard = await text('#ens-arrived');
  check(`${label}: the arrived count card`, arrivedCard === `${a.arrived ?? 0} of ${a.members ?? 0}`, arrivedCard);
  // The members that did not arrive, with the reason.
  const missing = await page.locator('#ens-not-arrived li[data-member]').evaluateAll((ls) =>
    ls.map((l) => ({ number: Number(l.getAttribute('data-member')), text: l.textContent ?? '' })));
  const want = a.notArrived ?? [];
  check(`${label}: the members that did not arrive are listed with the reason`,
    missing.length === want.length && want.every((m, i) => missing[i].number === (m.number ?? 0) && missing[i].text.endsWith(`: ${m.reason}`)),
    missing.length ? missing.map((m) => m.text).join(' | ') : 'none (every member arrived)',
    `page ${JSON.stringify(missing)}, answer ${JSON.stringify(want)}`);
  // The budget: each cell is the answer's number (text to 2 decimals, the exact value in data-hours).
  for (const [term, key] of [['numerical', 'numericalHours'], ['performance', 'performanceHours'], ['weather', 'weatherHours']]) {
    const cell = page.locator(`#budget-table td.num[data-term="${term}"]`);
    const shownText = ((await cell.textContent()) ?? '').trim();
    const exact = await cell.getAttribute('data-hours');
    const v = b[key];
    check(`${label}: the budget's ${term} cell is the answer's`,
      v === undefined ? exact === null && shownText === 'not computed' : exact === String(v) && shownText === v.toFixed(2),
      `${shownText} (${exact})`, `page "${shownText}" data-hours ${exact}, answer ${v}`);
  }
  const dominant = await page.getAttribute('#budget-dominant', 'data-dominant');
  const verdict = await text('#budget-verdict');
  check(`${label}: the budget names the dominant term and gives the verdict as the answer does`,
    dominant === (b.dominant ?? '') && verdict === (b.verdict ?? '') &&
      (!b.dominant || (await page.getAttribute(`#budget-table tr[data-term="${b.dominant}"]`, 'class')) === 'dominant'),
    `${dominant}: "${verdict}"`, `page ${dominant} "${verdict}", answer ${b.dominant} "${b.verdict}"`);
  check(`${label}: the member table lists every member`,
    (await page.locator('#ens-member-table tbody tr').count()) === (e.members ?? []).length, `${(e.members ?? []).length} rows`);
  return e;
}

/** The ensemble part of the planner: offered only for an ensemble dataset, refused input, solves. */
async function ensembles(dataset) {
  await page.selectOption('#dataset', 'tahiti-2000-07');
  check('a deterministic dataset offers no ensemble', !(await page.isVisible('#ensemble-fieldset')) &&
    (await text('#solve')) === 'Solve route');
  const info = await (await fetch(`${base}/v1/datasets`, { signal: AbortSignal.timeout(30_000) })).json();
  const ds = (info.datasets ?? []).find((d) => d.id === dataset);
  if (!check(`the server lists ${dataset} with its members`, (ds?.members ?? []).length >= 2, JSON.stringify(ds?.members),
    `datasets ${JSON.stringify((info.datasets ?? []).map((d) => d.id))}`)) return;
  await fillEnsemble(dataset, { lat: 27, lon: -71 });
  const boxes = await page.locator('#ens-members input[data-member]').evaluateAll((is) => is.map((i) => [Number(i.dataset.member), i.checked]));
  check(`choosing ${dataset} offers the ensemble: every member, all chosen`,
    (await page.isVisible('#ensemble-fieldset')) && (await page.isChecked('#ens-on')) && (await text('#solve')) === 'Solve ensemble' &&
      boxes.map(([n]) => n).join() === ds.members.join() && boxes.every(([, c]) => c),
    JSON.stringify(boxes));
  // Refused before sending.
  const before = solveRequests;
  await page.fill('#ens-frac', '0.7');
  await page.click('#solve');
  const fracErr = await text('#ens-frac-err');
  check('a performance fraction of 0.7 is refused next to the field', /0 to 0\.5/.test(fracErr), fracErr);
  await page.fill('#ens-frac', '0.05');
  await page.click('#ens-none');
  await page.click('#solve');
  const memErr = await text('#ens-members-err');
  check('no member chosen is refused next to the members', /at least one member/.test(memErr), memErr);
  check('nothing was sent for the refused ensemble input', solveRequests === before, `${solveRequests - before} requests`);
  await page.click('#ens-all');

  // Every member, 75 nm inside the members' 24 h of wind.
  const all = await solveEnsembleOnPage();
  check('the ensemble request carries the route, f = 0.05 and no member list (all)',
    all.request?.route?.datasetId === dataset && all.request?.performanceFraction === 0.05 && !('members' in (all.request ?? {})) &&
      all.request?.route?.options?.landResolution === 'off',
    JSON.stringify({ ...all.request, route: undefined }));
  const e1 = await checkEnsemble(`${dataset}, every member`, all);
  if (e1) {
    check(`${dataset}, every member: all ${ds.members.length} arrive on this short passage`, e1.arrival?.arrived === ds.members.length,
      `P50 ${e1.arrival?.p50Hours} h`);
  }
  await page.evaluate(() => document.querySelector('#page-planner .main')?.scrollTo(0, 0));
  await page.waitForTimeout(300);
  await page.screenshot({ path: ensembleShot, fullPage: false });
  ok('ensemble screenshot saved', ensembleShot);

  // Every member on a passage longer than the slowest member's wind: the member that runs out of
  // weather is listed with the reason, the others drawn, P90 not reached.
  await fillEnsemble(dataset, ensembleFar);
  const far = await solveEnsembleOnPage();
  const e2 = await checkEnsemble(`${dataset}, every member, ${ensembleFar.lat} N ${-ensembleFar.lon} W`, far);
  if (e2) {
    check(`${dataset}, the far passage: a member does not arrive, and P90 is not reached`,
      (e2.arrival?.notArrived ?? []).length >= 1 && (e2.arrival?.arrived ?? 0) >= 1 && e2.arrival?.p90Hours === undefined &&
        (await text('#ens-pcts')).endsWith('/ not reached'),
      `${e2.arrival?.arrived} arrived; ${(await text('#ens-pcts'))}`, `arrival ${JSON.stringify(e2.arrival).slice(0, 300)}`);
  }

  // A selection (the control and the last member), sent as `members`.
  await fillEnsemble(dataset, { lat: 27, lon: -71 });
  const last = ds.members[ds.members.length - 1];
  await page.click('#ens-none');
  await page.check('#ens-members input[data-member="0"]');
  await page.check(`#ens-members input[data-member="${last}"]`);
  const sel = await solveEnsembleOnPage();
  check('a selection is sent as `members`', JSON.stringify(sel.request?.members) === JSON.stringify([0, last]),
    JSON.stringify(sel.request?.members));
  const e3 = await checkEnsemble(`${dataset}, members 0 and ${last}`, sel);
  if (e3) {
    check(`${dataset}, members 0 and ${last}: the answer holds those two`,
      (e3.members ?? []).map((m) => m.number ?? 0).join() === `0,${last}`, (e3.members ?? []).map((m) => m.number ?? 0).join());
  }
  await page.click('#ens-all');
  await page.selectOption('#land-res', '');
}

/** Fills the study form (Moorea -> Hiva Oa, ERA-Interim July 2000, Boeck canoe). */
async function fillStudy({ from, to, every, factors = '0.9, 1, 1.1', ladder = '10, 15, 20', dataset = 'tahiti-2000-07' }) {
  await page.selectOption('#st-start', 'moorea');
  await page.selectOption('#st-finish', 'hiva-oa');
  await page.fill('#st-from', from);
  await page.fill('#st-to', to);
  await page.fill('#st-every', String(every));
  await page.fill('#st-factors', factors);
  await page.fill('#st-ladder', ladder);
  await page.selectOption('#st-dataset', { value: dataset });
  await page.selectOption('#st-polar', 'boeck-v2');
}

/** Clicks "Start study"; returns the server's status and JSON answer. */
async function submitStudy() {
  const [response] = await Promise.all([
    page.waitForResponse((r) => isStudyPost(r.request()), { timeout: 30_000 }),
    page.click('#st-submit'),
  ]);
  return { status: response.status(), body: await response.json().catch(() => ({})) };
}

/** GET v1/studies/{id} from the test itself (the server's view, to compare with the page). */
async function serverStudy(id) {
  const r = await page.request.get(`${base}/v1/studies/${id}`, { timeout: 15_000 });
  return r.ok() ? r.json() : {};
}

const FIGURES = ['vt_vs_factor', 'nondim_vs_factor', 'nondim_sd_vs_factor', 'gci_vs_vt', 'vt_vs_dn'];

async function studies() {
  await page.waitForFunction(() => document.getElementById('page-studies')?.dataset.listsLoaded === 'true', null, { timeout: 15_000 });

  // ---- A small study through the form: 4 departures x 3 factors x 5 grids = 60 solves (the
  // default ladder of the default method, so its error bars are the least squares).
  await fillStudy({ from: '2000-07-01T00:00', to: '2000-07-01T18:00', every: 6, ladder: '10, 12.5, 15, 17.5, 20' });
  const plan = await text('#st-plan');
  check('the form shows the planned work before sending', /^4 departures × 3 factors × 5 grids = 60 solves$/.test(plan), plan);
  const small = await submitStudy();
  if (!check('a small study starts through the form (POST v1/studies)', small.status === 202 && /^[0-9a-f]{32}$/.test(small.body.id ?? ''),
    `HTTP ${small.status}, study ${small.body.id}, ${small.body.progress?.total} solves planned`,
    `HTTP ${small.status} ${JSON.stringify(small.body).slice(0, 300)}`)) return;
  const id = small.body.id;
  const t0 = Date.now();
  const done = await page.waitForFunction((sid) => {
    const d = document.getElementById('study-detail');
    return d?.dataset.id === sid && ['done', 'failed', 'cancelled'].includes(d.dataset.state ?? '') ? d.dataset.state : false;
  }, id, { timeout: 60_000, polling: 250 }).then((h) => h.jsonValue()).catch(() => 'timeout (60 s)');
  check('the page opens the study and shows it done (polling, at most 60 s)', done === 'done',
    `"${await text('#study-state')}" after ${((Date.now() - t0) / 1000).toFixed(1)} s; ${await text('#study-progress')}`,
    `state ${done}: ${await text('#study-detail').catch(() => '')}`);
  check('the study is selected in the list with state "done"',
    (await page.getAttribute(`#studies-table tr[data-id="${id}"]`, 'data-state').catch(() => null)) === 'done'
    && (await text(`#studies-table tr[data-id="${id}"] .badge`)) === 'done');
  const sv = await serverStudy(id);
  const prog = await text('#study-progress');
  check('the progress line shows done/total solves and departures', prog.includes(`${sv.progress?.done} of ${sv.progress?.total} solves`)
    && prog.includes(`${sv.progress?.departuresDone} of ${sv.progress?.departuresTotal} departures`), prog);
  const barNow = await page.getAttribute('#study-progress-bar', 'aria-valuenow').catch(() => null);
  check('the progress bar is full', barNow === '100', `${barNow} %: "${await text('#study-progress-bar')}"`);

  // Figures: five images that loaded, each with its CSV next to it.
  const figs = await page.waitForFunction((n) => {
    const imgs = [...document.querySelectorAll('#study-figures figure img')];
    return imgs.length === n && imgs.every((i) => i.complete && i.naturalWidth > 0)
      ? [...document.querySelectorAll('#study-figures figure')].map((f) => ({
        name: f.dataset.name, w: f.querySelector('img')?.naturalWidth ?? 0,
        csv: f.querySelector('a.fig-csv')?.getAttribute('href') ?? '', svg: f.querySelector('a.fig-svg')?.getAttribute('href') ?? '' }))
      : false;
  }, FIGURES.length, { timeout: 20_000, polling: 250 }).then((h) => h.jsonValue()).catch(() => null);
  const shownNames = (figs ?? []).map((f) => f.name);
  check('the five figures are shown as images that loaded (naturalWidth > 0)',
    !!figs && FIGURES.every((n) => shownNames.includes(n)) && figs.every((f) => f.w > 0),
    (figs ?? []).map((f) => `${f.name} ${f.w}px`).join(', '),
    `figures [${shownNames.join(', ')}]; errors: ${(await page.locator('#study-figures .error-box').allTextContents()).join(' | ')}`);
  if (figs) {
    const csvOk = figs.every((f) => f.csv.endsWith(`/figures/${f.name}.csv`) && f.svg.endsWith(`/figures/${f.name}.svg`));
    const r = await page.request.get(new URL(figs[0].csv, `${base}/`).href, { timeout: 15_000 });
    const body = r.ok() ? await r.text() : '';
    check('each figure links its CSV (and SVG), and the CSV link answers', csvOk && r.ok() && body.split('\n')[0].includes(','),
      `${figs[0].csv} -> HTTP ${r.status()}, "${body.split('\n')[0]}"`, `links ${JSON.stringify(figs.map((f) => f.csv))}, HTTP ${r.status()}`);
  }

  // Statistics: the per-factor table and the GCI summary, against the server's numbers.
  const rows = await page.locator('#study-factors tbody tr').count();
  const factorsShown = await page.locator('#study-factors tbody tr td:first-child').allTextContents();
  check('the per-factor table has 3 rows', rows === 3, `factors ${factorsShown.join(', ')}`);
  const g = sv.statistics?.gci ?? {};
  const dd = async (k) => text(`#study-gci dd[data-key="${k}"]`).catch(() => '');
  const summary = {
    departures: await dd('departures'), share: await dd('shareMonotoneOrderAbove1'), mean: await dd('meanGciFine'),
    median: await dd('medianGciFine'), err: await dd('meanNumericalErrorHours'), hours: await dd('meanHours'),
  };
  const pctS = (v) => (v === undefined ? '–' : `${(v * 100).toFixed(2)} %`);
  check('the GCI summary shows (departures, share monotone p > 1, mean/median GCI, numerical error, mean V_t)',
    (await page.isVisible('#study-gci')) && summary.departures === String(g.departures) && summary.mean === pctS(g.meanGciFine)
    && summary.median === pctS(g.medianGciFine) && summary.err === `${g.meanNumericalErrorHours?.toFixed(2)} h`
    && summary.hours === `${g.meanHours?.toFixed(1)} h` && summary.share === `${((g.shareMonotoneOrderAbove1 ?? 0) * 100).toFixed(1)} %`,
    `${summary.departures} departures, monotone ${summary.share}, GCI ${summary.mean} / ${summary.median}, error ${summary.err}, V_t ${summary.hours}`,
    `page ${JSON.stringify(summary)}, server ${JSON.stringify(g)}`);
  // The study's own error bars: the estimator its samples use (five grids: the least squares),
  // how many departures have a bar, the median U, the classes and fits.
  const e = sv.statistics?.errorBars ?? {};
  const ed = async (k) => text(`#study-error-bars dd[data-key="${k}"]`).catch(() => '');
  const bars = { estimator: await ed('estimator'), withBar: await ed('departuresWithBar'), median: await ed('medianHalfWidthFraction'),
    fits: await ed('fits') };
  check('the error-bar summary names the estimator and shows U over departures',
    (await page.isVisible('#study-error-bars')) && e.estimator === 'least_squares' && bars.estimator === 'least squares (Eça & Hoekstra)'
    && Object.entries(e.fits ?? {}).every(([k, v]) => bars.fits.includes(`${k.replace(/_/g, ' ')} ${v}`))
    && bars.withBar === `${e.departuresWithBar ?? 0} of ${e.departures ?? 0}` && bars.median.startsWith(pctS(e.medianHalfWidthFraction)),
    `${bars.estimator}: ${bars.withBar} with a bar, median U ${bars.median}`, `page ${JSON.stringify(bars)}, server ${JSON.stringify(e)}`);

  const studyShot = process.env.WXROUTE_STUDY_SCREENSHOT || path.join(shotsDir, 'studies.png');
  await page.setViewportSize({ width: 1440, height: 1500 });
  await page.evaluate(() => document.querySelector('#page-studies .page')?.scrollTo(0, 0));
  await page.waitForTimeout(300);
  await page.screenshot({ path: studyShot, fullPage: false });
  await page.setViewportSize({ width: 1440, height: 1000 });
  ok('studies screenshot saved', studyShot);

  // ---- Impossible input is refused on the page, next to the field, with nothing sent.
  const posts = studyPosts;
  const refused = async (label, fill, errSel, inputSel, re) => {
    await fillStudy({ from: '2000-07-01T00:00', to: '2000-07-01T18:00', every: 6, ...fill });
    await page.click('#st-submit');
    const msg = await text(errSel);
    const marked = await page.locator(inputSel).evaluate((e) => e.classList.contains('invalid'));
    check(label, (await page.isVisible(errSel)) && re.test(msg) && marked
      && (await page.getAttribute('#study-form', 'data-state')) === 'refused', `"${msg}"`, `"${msg}", field marked: ${marked}`);
  };
  await refused('a ladder 10, 10.5, 20 (ratio 1.05 < 1.1) is refused next to the field', { ladder: '10, 10.5, 20' },
    '#st-ladder-err', '#st-ladder', /below 1\.1/);
  await refused('a ladder that is not strictly increasing (10, 20, 15) is refused', { ladder: '10, 20, 15' },
    '#st-ladder-err', '#st-ladder', /strictly increasing/);
  await refused('no departures ("depart to" before "depart from") is refused', { from: '2000-07-02T00:00', to: '2000-07-01T00:00' },
    '#st-depart-err', '#st-to', /No departures/);
  await refused('a factor <= 0 is refused', { factors: '0.9, 0, 1.1' }, '#st-factors-err', '#st-factors', /greater than 0/);
  await refused('a missing dataset is refused', { dataset: '' }, '#st-dataset-err', '#st-dataset', /Choose a dataset/);
  check('nothing was sent for the refused study input', studyPosts === posts, `${studyPosts - posts} POST v1/studies`);

  // ---- A study the server refuses: more solves than its limit (36001 departures x 9; every is
  // at least a minute, so 0.02 h).
  await fillStudy({ from: '2000-07-01T00:00', to: '2000-07-31T00:00', every: 0.02 });
  const big = await submitStudy();
  await page.waitForSelector('#st-err:not(.hidden)', { timeout: 10_000 }).catch(() => {});
  const serverMsg = await text('#st-err-message').catch(() => '');
  check('the server refuses a study with more solves than its limit', big.status === 400 && /limit/.test(big.body.message ?? ''),
    `HTTP ${big.status} ${big.body.code}`, `HTTP ${big.status} ${JSON.stringify(big.body).slice(0, 200)}`);
  check("the server's message is shown under the form", serverMsg === big.body.message, `"${serverMsg}"`,
    `page "${serverMsg}", server "${big.body.message}"`);

  // ---- A long study (every 3 min over 10 days: about 4800 departures x 9 = 43200 solves), cancelled with
  // the button. The minute of departure varies per run so a rerun against a kept server is a new study.
  const minute = String(new Date().getMinutes()).padStart(2, '0');
  await fillStudy({ from: `2000-07-01T00:${minute}`, to: '2000-07-11T00:00', every: 0.05 });
  const long = await submitStudy();
  if (!check('a long study starts', long.status === 202 && !!long.body.id, `study ${long.body.id}, ${long.body.progress?.total} solves planned`,
    `HTTP ${long.status} ${JSON.stringify(long.body).slice(0, 300)}`)) return;
  const lid = long.body.id;
  const running = await page.waitForFunction((sid) => {
    const d = document.getElementById('study-detail');
    return d?.dataset.id === sid && d.dataset.state && d.dataset.state !== 'error' ? d.dataset.state : false;
  }, lid, { timeout: 15_000, polling: 100 }).then((h) => h.jsonValue()).catch(() => 'timeout');
  const p1 = await text('#study-progress');
  check('while it runs the page shows the progress bar, done/total, rate and ETA, and a Cancel button',
    ['running', 'queued'].includes(running)
    && (p1.match(/of ([\d,]+) solves/)?.[1] ?? '').replace(/,/g, '') === String(long.body.progress?.total) && (await page.isVisible('#study-progress-bar'))
    && (await page.isVisible('#study-cancel')), `${running}: "${p1}"`, `state ${running}: "${p1}"`);
  // Polling: the numbers move without a click (the page polls every 2 s).
  const moved = await page.waitForFunction((before) => {
    const t = document.getElementById('study-progress')?.textContent ?? '';
    return t !== before && /solves\/s/.test(t) && /left/.test(t) ? t : false;
  }, p1, { timeout: 12_000, polling: 200 }).then((h) => h.jsonValue()).catch(() => null);
  check('the progress is polled while the study runs (rate and ETA shown)', !!moved, `"${moved}"`, `still "${p1}" after 12 s`);
  const cancelled = await Promise.all([
    page.waitForResponse((r) => r.url().includes(`/v1/studies/${lid}:cancel`), { timeout: 20_000 }),
    page.click('#study-cancel', { timeout: 10_000 }),
  ]).then(([r]) => r.status()).catch((e) => `no answer: ${e.message.split('\n')[0]}`);
  const after = await page.waitForFunction((sid) => {
    const d = document.getElementById('study-detail');
    return d?.dataset.id === sid && !['running', 'queued', 'error'].includes(d.dataset.state ?? 'running') ? d.dataset.state : false;
  }, lid, { timeout: 20_000, polling: 200 }).then((h) => h.jsonValue()).catch(() => 'timeout');
  const badge = await text('#study-state');
  const ls = await serverStudy(lid);
  check('the Cancel button cancels it (POST :cancel) and the page shows "cancelled"',
    cancelled === 200 && after === 'cancelled' && badge === 'cancelled' && ls.progress?.state === 'cancelled'
    && !(await page.isVisible('#study-cancel')),
    `HTTP ${cancelled}; page "${badge}" at ${await text('#study-progress')}; server "${ls.progress?.state}"`,
    `HTTP ${cancelled}; page state ${after}, badge "${badge}"; server "${ls.progress?.state}"; ${await text('#study-cancel-error').catch(() => '')}`);
  check('the list shows it cancelled too', (await text(`#studies-table tr[data-id="${lid}"] .badge`).catch(() => '')) === 'cancelled');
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

  // ---- The README's case, d_n 10: 218.2 h ± 6.3 h, monotone.
  const r10 = await solve({ dn: 10 });
  const b10 = await checkSolved('Moorea -> Hiva Oa, d_n 10', r10);
  const voyage = await text('#voyage');
  check('d_n 10: the error bar reads "V h ± E h"', /^\d+(\.\d)? h ± ?\d+(\.\d)? h$/.test(voyage), voyage);
  check('d_n 10: the request had no via points', r10.request && !('via' in r10.request), JSON.stringify(r10.request?.via));
  if (b10) await checkPassage('Moorea -> Hiva Oa, d_n 10', b10);
  if (b10) {
    await checkWindAngles('Moorea -> Hiva Oa, d_n 10', b10);
    check('without "hold the weather" the request does not ask for it and the answer has no held weather',
      r10.request?.options?.holdWeather === undefined && b10.heldWeather === undefined, JSON.stringify(r10.request?.options ?? {}));
  }

  // ---- Via points: one by the "via point" click mode, one by Shift-click, one removed again.
  if (b10) {
    await page.check('input[name=click][value=via]');
    const at = await routeMidpoint(60);
    await page.mouse.click(at.x, at.y);
    await page.waitForFunction(() => document.getElementById('page-planner')?.dataset.via === '1', null, { timeout: 5_000 }).catch(() => {});
    const first = { lat: await page.getAttribute('#via-list li', 'data-lat'), lon: await page.getAttribute('#via-list li', 'data-lon') };
    check('a click in "via point" mode adds a via point, listed and marked on the chart',
      (await page.locator('#via-list li').count()) === 1 && (await page.locator('.wx-via').count()) === 1 &&
        (await text('#via-count')) === '(1)' && (await page.isChecked('input[name=click][value=via]')) &&
        (await page.inputValue('#start-place')) === 'moorea',
      `${first.lat}, ${first.lon}; the start did not move`);
    await page.check('input[name=click][value=start]');
    await page.keyboard.down('Shift');
    await page.mouse.click(at.x + 80, at.y + 40);
    await page.keyboard.up('Shift');
    check('a Shift-click adds a second via point whatever the click mode',
      (await page.locator('#via-list li').count()) === 2 && (await page.locator('.wx-via').count()) === 2 &&
        (await page.inputValue('#start-place')) === 'moorea', await text('#via-list'));
    await page.click('#via-list li[data-index="1"] button.via-remove');
    check('the remove button takes a via point off the list and the chart',
      (await page.locator('#via-list li').count()) === 1 && (await page.locator('.wx-via').count()) === 1 &&
        (await page.getAttribute('#via-list li', 'data-lat')) === first.lat, await text('#via-list'));

    const rv = await solve({ dn: 10 });
    const sent = rv.request?.via;
    check('the solve request carries the via point as `via`',
      Array.isArray(sent) && sent.length === 1 && String(sent[0].lat) === first.lat && String(sent[0].lon) === first.lon,
      JSON.stringify(sent), `request via ${JSON.stringify(sent)}, listed ${JSON.stringify(first)}`);
    // A server built before via was in its proto refuses the field by name (protobuf's JSON
    // parser: "via: Cannot find field."); the page must then show that refusal. Any other answer
    // is held to the contract: a route that sails the via point.
    const unknownVia = rv.status === 400 && /\bvia\b.*Cannot find field/.test(rv.body.message ?? '');
    if (unknownVia) {
      console.log('note - this server has no `via` in its SolveRouteRequest: the passage checks use its refusal');
      check("the server's refusal of `via` is shown on the page", (await page.isVisible('#solve-error')) &&
        (await text('#solve-error-message')) === rv.body.message, `"${rv.body.message}"`);
    }
    const bv = unknownVia ? null : await checkSolved('Moorea -> Hiva Oa via a point, d_n 10', rv);
    if (bv) {
      // The server sails the via point: the answer's passage names it (moved only if it was on
      // land), and the route passes through it.
      const pv = bv.passage?.via ?? [];
      const nm = (a, b2) => {
        const r = Math.PI / 180;
        const h = Math.sin(((b2.lat - a.lat) * r) / 2) ** 2 +
          Math.cos(a.lat * r) * Math.cos(b2.lat * r) * Math.sin(((b2.lon - a.lon) * r) / 2) ** 2;
        return 2 * 3440.065 * Math.asin(Math.sqrt(h));
      };
      const q = { lat: Number(first.lat), lon: Number(first.lon) };
      const nearest = Math.min(...bv.waypoints.map((w) => nm(w, q)));
      check('the answer sails the via point (passage.via) and the route passes within 10 nm of it',
        pv.length === 1 && nm({ lat: pv[0].lat ?? 0, lon: pv[0].lon ?? 0 }, q) < 10 && nearest < 10,
        `as sailed ${JSON.stringify(pv[0])}, nearest waypoint ${nearest.toFixed(2)} nm`,
        `passage.via ${JSON.stringify(pv)}, nearest waypoint ${nearest.toFixed(1)} nm`);
      await checkPassage('Moorea -> Hiva Oa via a point, d_n 10', bv);
    }
  }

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
      // The browser writes rotate(271deg) for 271.0: compare the angles, not the strings.
      const want = ((vs[0].fromDeg ?? 0) + 180) % 360;
      const got = Number(/rotate\(([-0-9.e]+)deg\)/.exec(rot)?.[1] ?? NaN);
      check('arrows point where the wind blows to (from + 180°)', Math.abs(got - want) < 0.06,
        `from ${vs[0].fromDeg?.toFixed(1)}° -> ${rot}`);
    }
  }
  await page.evaluate(() => document.querySelector('#page-planner .main')?.scrollTo(0, 0));
  await page.waitForTimeout(400);
  await page.screenshot({ path: screenshot, fullPage: false });
  ok('screenshot saved', screenshot);
  if (await page.isVisible('#via-clear')) {
    await page.click('#via-clear');
    check('"remove all" clears the via points', (await page.locator('#via-list li').count()) === 0 &&
      (await page.locator('.wx-via').count()) === 0);
  }

  // ---- A harbour start typed as coordinates: Papeete's harbour front to Teahupoo. The lattice
  // alone cannot leave the harbour (docs/land.md, "Passages"), so the answer has departure and
  // arrival legs, which the page must draw apart from the lattice route with their nm and hours.
  {
    await page.fill('#start-lat', '-17.535');
    await page.fill('#start-lon', '-149.57');
    await page.fill('#finish-lat', '-17.85');
    await page.fill('#finish-lon', '-149.27');
    await page.fill('#dn', '10');
    const [response] = await Promise.all([
      page.waitForResponse((r) => r.url().includes('/v1/routes:solve'), { timeout: 150_000 }),
      page.click('#solve'),
    ]);
    const hb = await response.json().catch(() => ({}));
    await page.waitForFunction(
      () => ['solved', 'unreachable', 'error'].includes(document.getElementById('page-planner')?.dataset.solveState ?? ''),
      null, { timeout: 30_000 },
    );
    const pa = hb.passage ?? {};
    if (check('Papeete harbour -> Teahupoo (typed coordinates): routed with departure and arrival legs',
      response.status() === 200 && hb.reachable === true &&
        (pa.departureLeg?.points ?? []).length >= 2 && (pa.arrivalLeg?.points ?? []).length >= 2,
      `${hb.voyageHours?.toFixed(2)} h, legs ${pa.departureLeg?.distanceNm?.toFixed(1)} + ${pa.arrivalLeg?.distanceNm?.toFixed(1)} nm`,
      `HTTP ${response.status()} ${JSON.stringify(hb).slice(0, 300)}`)) {
      await checkPassage('Papeete harbour -> Teahupoo, d_n 10', hb);
    }
  }

  // ---- Held weather: leaving two days before the wind data end (2000-07-14), the route sails on
  // the last step after that when the option is on; the page shows from when and for how long.
  {
    await page.evaluate(() => { const d = document.querySelector('#hold-weather')?.closest('details'); if (d) d.open = true; });
    await page.setChecked('#hold-weather', true);
    const rh = await solve({ dn: 20, departure: '2000-07-12T00:00' });
    const bh = rh.body;
    check('"hold the weather" sends options.holdWeather', rh.request?.options?.holdWeather === true,
      JSON.stringify(rh.request?.options ?? {}));
    if (check('leaving 2000-07-12 with the weather held: a route, part of it on held weather',
      rh.status === 200 && bh.reachable === true && (bh.heldWeather?.hours ?? 0) > 0 && !!bh.heldWeather?.from,
      `${bh.voyageHours?.toFixed(1)} h, ${bh.heldWeather?.hours?.toFixed(1)} h held after ${bh.heldWeather?.from}`,
      `HTTP ${rh.status} ${JSON.stringify(bh).slice(0, 300)}`)) {
      await checkWindAngles('held weather', bh);
      check('the wind card is marked as held', (await page.getAttribute('#wind-card', 'class'))?.includes('held'),
        await page.getAttribute('#wind-card', 'class'));
    }
    await page.setChecked('#hold-weather', false);
  }

  // ---- An ensemble dataset (run_browser_test.sh adds one): member routes, corridor, histogram, budget.
  if (skip.has('ensemble') || !ensembleDataset) skipped_('ensemble (no WXROUTE_WEB_TEST_ENSEMBLE)');
  else await ensembles(ensembleDataset);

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
  if (ensembleDataset && !skip.has('ensemble')) {
    // The newest ensemble run (the selection of members 0 and the last) opens in the planner as
    // an ensemble request with that selection.
    const row = page.locator('#runs-table tbody tr[data-id]', { hasText: 'SolveEnsemble' }).first();
    if (check('the runs page lists the ensemble solves', (await row.count()) === 1, await row.getAttribute('data-id').catch(() => ''))) {
      const id = await row.getAttribute('data-id');
      await row.click();
      await page.waitForFunction((rid) => (document.getElementById('run-detail')?.textContent ?? '').includes(rid) &&
        !!document.querySelector('#run-detail pre.json'), id, { timeout: 15_000 });
      await page.click('#run-detail button.primary');
      await page.waitForFunction(() => !document.getElementById('page-planner')?.classList.contains('hidden'), null, { timeout: 10_000 });
      await page.waitForFunction((d) => (document.getElementById('dataset'))?.value === d, ensembleDataset, { timeout: 10_000 }).catch(() => {});
      const boxes = await page.locator('#ens-members input[data-member]').evaluateAll((is) => is.filter((i) => i.checked).map((i) => Number(i.dataset.member)));
      check('an ensemble run opens in the planner as an ensemble with its members',
        (await page.inputValue('#dataset')) === ensembleDataset && (await page.isChecked('#ens-on')) &&
          (await page.inputValue('#ens-frac')) === '0.05' && boxes.length === 2 && boxes[0] === 0 && (await text('#solve')) === 'Solve ensemble',
        `members ${boxes.join(', ')}`, `dataset ${await page.inputValue('#dataset')}, members ${boxes.join(', ')}, f ${await page.inputValue('#ens-frac')}`);
      await page.click('nav a[data-tab=runs]');
    }
  }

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
    if (!err) await studies();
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

if (failed || process.env.KEEP_TMP === '1') console.log(`     screenshots kept in ${shotsDir}`);
else rmSync(shotsDir, { recursive: true, force: true });
console.log(`${passed} passed, ${failed} failed${skipped ? `, ${skipped} skipped` : ''}`);
process.exit(failed ? 1 : 0);
