// The route planner: the form (checked here before sending; the server's checks stay the
// authority), the chart, and the answer: ETA and voyage time with the error bar, the verdict in
// words, the convergence plot, the waypoint table, the wind at a chosen time and the isochrones.
// Via points (up to 16, sailed in order) are added by clicking the chart in "via" mode or with
// Shift held, listed with a remove button each, and sent as `via`; the answer's departure and
// arrival legs, via points as sailed and the router's own turning points are drawn and listed.
// When the dataset is an ensemble (DatasetInfo.members) the form offers to route its members
// (all or a selection, and the performance fraction) with v1/routes:solveEnsemble; the answer
// shows every member's route and the corridor on the chart, the arrival histogram with
// P10/P50/P90, the members that did not arrive and why, and the uncertainty budget.
import {
  api, ApiError,
  type DatasetInfo, type EnsembleMemberRoute, type LatLon, type Leg, type MovedPoint, type PolarInfo, type SolveEnsembleRequest, type SolveEnsembleResponse,
  type SolveRouteRequest, type SolveRouteResponse, type WindField,
} from './api';
import { WxMap, type SpeedKey } from './map';
import { PLACES, placeAt, placeById } from './places';
import { alongRoutePlot, arrivalHistogram, clearPlot, convergencePlot } from './plots';
import { el, fmtLatLon, int, isoToLocalInput, localInputToIso, num, pct, utc } from './util';

const $ = <T extends HTMLElement = HTMLElement>(root: ParentNode, sel: string) => root.querySelector(sel) as T;

/** The most via points a request may carry (the server's limit too). */
const MAX_VIA = 16;
/** The most members an ensemble request may list, and the performance fraction's range (the server's). */
const MAX_MEMBERS = 100;
const MAX_FRACTION = 0.5;

const TEMPLATE = `
<div class="planner">
  <aside class="sidebar">
    <form id="route-form" novalidate autocomplete="off">
      <h2>Plan a passage</h2>
      <fieldset class="point" data-point="start">
        <legend><span class="dot start"></span>Start</legend>
        <select id="start-place" aria-label="Start place"></select>
        <div class="row2">
          <label>Lat °<input id="start-lat" type="number" step="any" inputmode="decimal" placeholder="-17.53"></label>
          <label>Lon °<input id="start-lon" type="number" step="any" inputmode="decimal" placeholder="-149.83"></label>
        </div>
        <div class="field-error" id="start-err" role="alert"></div>
      </fieldset>
      <fieldset class="point" data-point="finish">
        <legend><span class="dot finish"></span>Finish</legend>
        <select id="finish-place" aria-label="Finish place"></select>
        <div class="row2">
          <label>Lat °<input id="finish-lat" type="number" step="any" inputmode="decimal" placeholder="-9.80"></label>
          <label>Lon °<input id="finish-lon" type="number" step="any" inputmode="decimal" placeholder="-139.03"></label>
        </div>
        <div class="field-error" id="finish-err" role="alert"></div>
      </fieldset>
      <fieldset class="point" id="via-fieldset">
        <legend><span class="dot via"></span>Via points <span class="muted" id="via-count">(none)</span></legend>
        <ol id="via-list" class="via-list"></ol>
        <div class="hint">Sailed through in order. Choose <b>via point</b> below and click the chart, or
          Shift-click it at any time, to add one (up to ${MAX_VIA}).
          <button type="button" id="via-clear" class="link hidden">remove all</button></div>
        <div class="field-error" id="via-err" role="alert"></div>
      </fieldset>
      <div class="click-mode">
        Map click sets
        <label><input type="radio" name="click" value="start" checked> start</label>
        <label><input type="radio" name="click" value="finish"> finish</label>
        <label><input type="radio" name="click" value="via"> via point</label>
        <button type="button" id="swap" class="link" title="Swap start and finish">⇄ swap</button>
      </div>
      <label class="block">Departure <b>(UTC)</b>
        <input id="departure" type="datetime-local" step="60">
      </label>
      <div class="hint" id="departure-hint"></div>
      <div class="field-error" id="departure-err" role="alert"></div>
      <label class="block">Weather dataset <select id="dataset"></select></label>
      <div class="hint" id="dataset-hint"></div>
      <div class="field-error" id="dataset-err" role="alert"></div>
      <fieldset id="ensemble-fieldset" class="ensemble-box hidden">
        <legend>Ensemble <span class="muted" id="ens-count"></span></legend>
        <label class="check"><input id="ens-on" type="checkbox"> Route the members (an ensemble solve)</label>
        <div class="members" id="ens-members"></div>
        <div class="hint">Members to route: <button type="button" id="ens-all" class="link">all</button> ·
          <button type="button" id="ens-none" class="link">none</button> (up to ${MAX_MEMBERS}).</div>
        <div class="field-error" id="ens-members-err" role="alert"></div>
        <label class="block">Performance fraction f (0 to ${MAX_FRACTION}; 0 leaves the term out)
          <input id="ens-frac" type="number" step="any" min="0" max="${MAX_FRACTION}" value="0.05"></label>
        <div class="hint">The budget's performance term: the control solved at P (1 − f) and P (1 + f).</div>
        <div class="field-error" id="ens-frac-err" role="alert"></div>
      </fieldset>
      <label class="block">Polar <select id="polar"></select></label>
      <div class="field-error" id="polar-err" role="alert"></div>
      <div class="row2">
        <label>d<sub>n</sub>, nm<input id="dn" type="number" step="any" min="0" value="10"></label>
        <label>Performance scale<input id="scale" type="number" step="any" min="0" value="1"></label>
      </div>
      <div class="field-error" id="dn-err" role="alert"></div>
      <div class="field-error" id="scale-err" role="alert"></div>
      <div class="iso-row">
        <label class="check"><input id="iso-on" type="checkbox" checked> Isochrones every</label>
        <input id="iso-every" type="number" step="any" min="0" value="12" aria-label="Isochrone interval, hours"> h
      </div>
      <div class="field-error" id="iso-err" role="alert"></div>
      <details>
        <summary>More options</summary>
        <label class="block">Land avoidance (GSHHG)
          <select id="land-res">
            <option value="">default (i)</option><option value="c">c: crude</option><option value="l">l: low</option>
            <option value="i">i: intermediate</option><option value="h">h: high</option><option value="f">f: full</option>
            <option value="off">off</option>
          </select>
        </label>
        <label class="check"><input id="hold-weather" type="checkbox"> Hold the weather's last step beyond the end of the data</label>
      </details>
      <button id="solve" type="submit" class="primary">Solve route</button>
      <div id="solve-status" class="status" aria-live="polite"></div>
      <div id="solve-error" class="error-box hidden" role="alert"></div>
    </form>
  </aside>
  <section class="main">
    <div id="result-summary" class="summary hidden">
      <div class="card"><div class="k">ETA</div><div class="v" id="eta"></div><div class="s" id="departed"></div></div>
      <div class="card wide"><div class="k">Voyage time (fine grid, error bar = GCI<sub>fine</sub>·V<sub>t</sub>)</div>
        <div class="v" id="voyage"></div><div class="s" id="gci-line"></div></div>
      <div class="card"><div class="k">Distance sailed</div><div class="v" id="distance"></div><div class="s" id="avg-speed"></div></div>
      <div class="card" id="legs-card"><div class="k">Harbour legs</div><div class="v small" id="legs"></div>
        <div class="s" id="via-line"></div></div>
      <div class="card" id="wind-card"><div class="k">Wind angles sailed</div><div class="v small" id="twa-sailed"></div>
        <div class="s" id="twa-polar"></div><div class="s" id="held-line"></div></div>
      <div class="card verdict-card"><div class="k">Convergence</div><div class="v small" id="convergence"></div>
        <div class="s" id="verdict"></div></div>
    </div>
    <div class="map-wrap">
      <div id="map"></div>
      <div class="map-bar">
        <label>Wind at <b>(UTC)</b> <input id="wind-time" type="datetime-local" step="60"></label>
        <input id="wind-hours" type="range" min="0" max="0" step="6" value="0" title="hours after departure" disabled>
        <span id="wind-hours-label" class="muted"></span>
        <button type="button" id="wind-show">Show wind</button>
        <button type="button" id="wind-hide" class="link">hide</button>
        <label>Colour by <select id="speed-key"><option value="sogKn">SOG</option><option value="stwKn">STW</option></select></label>
        <span id="wind-status" class="status"></span>
      </div>
    </div>
    <div id="results" class="results hidden">
      <div class="panels">
        <div class="panel"><h3>Convergence: V<sub>t</sub> against d<sub>n</sub></h3><div id="conv-plot" class="plot"></div>
          <table class="grid-table" id="grid-table"></table></div>
        <div class="panel"><h3>Along the route</h3><div id="along-plot" class="plot"></div>
          <dl class="facts" id="facts"></dl></div>
      </div>
      <div class="panel"><h3>Waypoints <span class="muted" id="wp-count"></span></h3>
        <div class="table-scroll"><table id="waypoints" class="data"></table></div></div>
    </div>
    <div id="ensemble-results" class="results hidden">
      <div class="summary">
        <div class="card"><div class="k">P50 ETA</div><div class="v" id="ens-eta"></div><div class="s" id="ens-departed"></div></div>
        <div class="card"><div class="k">Members arrived</div><div class="v" id="ens-arrived"></div><div class="s" id="ens-spread"></div></div>
        <div class="card wide"><div class="k">Voyage time P10 / P50 / P90</div><div class="v small" id="ens-pcts"></div>
          <div class="s" id="ens-range"></div></div>
        <div class="card verdict-card"><div class="k">Dominant uncertainty</div><div class="v small" id="ens-dominant"></div>
          <div class="s" id="ens-verdict"></div></div>
      </div>
      <div class="panels">
        <div class="panel"><h3>Arrival: members by voyage time</h3><div id="ens-hist" class="plot hist"></div>
          <h4>Did not arrive <span class="muted" id="ens-not-arrived-count"></span></h4>
          <ul id="ens-not-arrived" class="not-arrived"></ul></div>
        <div class="panel"><h3>Uncertainty budget (hours, ±)</h3>
          <table id="budget-table" class="data budget"></table></div>
      </div>
      <div class="panel"><h3>Members <span class="muted" id="ens-member-count"></span></h3>
        <div class="table-scroll"><table id="ens-member-table" class="data"></table></div></div>
    </div>
  </section>
</div>`;

interface Point { lat: number; lon: number }

export class Planner {
  readonly root: HTMLElement;
  private map!: WxMap;
  private datasets: DatasetInfo[] = [];
  private polars: PolarInfo[] = [];
  private last: SolveRouteResponse | null = null;
  private solving: AbortController | null = null;
  private ready: Promise<void> = Promise.resolve();
  private via: Point[] = [];
  /** The dataset whose members the ensemble box lists. */
  private membersOf: string | null = null;

  constructor(root: HTMLElement) {
    this.root = root;
    root.innerHTML = TEMPLATE;
  }

  /** Called once the element is visible (Leaflet needs a size). */
  init(): void {
    this.map = new WxMap($(this.root, '#map'));
    this.map.onClick = (lat, lon, modified) => this.setFromClick(lat, lon, modified);
    $(this.root, '#via-clear').addEventListener('click', () => this.setVia([]));
    $(this.root, '#via-list').addEventListener('click', (e) => {
      const i = (e.target as HTMLElement).closest<HTMLElement>('button[data-remove]')?.dataset.remove;
      if (i !== undefined) this.setVia(this.via.filter((_, k) => k !== Number(i)));
    });
    for (const which of ['start', 'finish'] as const) {
      const sel = $<HTMLSelectElement>(this.root, `#${which}-place`);
      sel.append(el('option', { value: '', text: 'Custom position…' }));
      for (const p of PLACES) sel.append(el('option', { value: p.id, text: p.name }));
      sel.addEventListener('change', () => {
        const p = placeById(sel.value);
        if (p) this.setPoint(which, p.lat, p.lon);
      });
      for (const k of ['lat', 'lon']) {
        $<HTMLInputElement>(this.root, `#${which}-${k}`).addEventListener('input', () => {
          const pt = this.readPoint(which);
          sel.value = pt ? placeAt(pt.lat, pt.lon)?.id ?? '' : '';
          this.updateEnds();
        });
      }
    }
    this.setPoint('start', -17.53, -149.83);
    this.setPoint('finish', -9.8, -139.03);
    $(this.root, '#swap').addEventListener('click', () => {
      const a = this.readPoint('start');
      const b = this.readPoint('finish');
      if (a && b) {
        this.setPoint('start', b.lat, b.lon);
        this.setPoint('finish', a.lat, a.lon);
      }
    });
    $<HTMLFormElement>(this.root, '#route-form').addEventListener('submit', (e) => {
      e.preventDefault();
      void this.solve();
    });
    $(this.root, '#dataset').addEventListener('change', () => this.datasetChanged(true));
    $(this.root, '#ens-on').addEventListener('change', () => this.ensembleModeChanged());
    for (const [id, on] of [['#ens-all', true], ['#ens-none', false]] as const) {
      $(this.root, id).addEventListener('click', () => {
        this.root.querySelectorAll<HTMLInputElement>('#ens-members input').forEach((i) => (i.checked = on));
      });
    }
    $(this.root, '#departure').addEventListener('input', () => this.datasetChanged(false));
    $(this.root, '#speed-key').addEventListener('change', () => {
      this.map.recolour(this.speedKey(), this.last?.land);
    });
    $(this.root, '#wind-show').addEventListener('click', () => void this.showWind());
    $(this.root, '#wind-hide').addEventListener('click', () => {
      this.map.clearWind();
      this.status('#wind-status', '');
    });
    const hours = $<HTMLInputElement>(this.root, '#wind-hours');
    hours.addEventListener('input', () => {
      const dep = this.last?.departure;
      if (!dep) return;
      const t = new Date(new Date(dep).getTime() + Number(hours.value) * 3.6e6).toISOString();
      $<HTMLInputElement>(this.root, '#wind-time').value = isoToLocalInput(t);
      $(this.root, '#wind-hours-label').textContent = `+${hours.value} h`;
    });
    hours.addEventListener('change', () => void this.showWind());
    this.ready = this.loadLists();
  }

  onShow(): void {
    this.map?.invalidate();
  }

  private speedKey(): SpeedKey {
    return $<HTMLSelectElement>(this.root, '#speed-key').value as SpeedKey;
  }

  private status(sel: string, text: string, kind: '' | 'busy' | 'ok' | 'error' = ''): void {
    const s = $(this.root, sel);
    s.textContent = text;
    s.className = `status ${kind}`;
  }

  private async loadLists(): Promise<void> {
    const dsSel = $<HTMLSelectElement>(this.root, '#dataset');
    const poSel = $<HTMLSelectElement>(this.root, '#polar');
    const [ds, po] = await Promise.allSettled([
      api<{ datasets?: DatasetInfo[] }>('v1/datasets'),
      api<{ polars?: PolarInfo[] }>('v1/polars'),
    ]);
    if (ds.status === 'fulfilled') {
      this.datasets = ds.value.datasets ?? [];
      dsSel.replaceChildren(...this.datasets.map((d) => el('option', { value: d.id, text: d.id })));
      if (this.datasets.some((d) => d.id === 'tahiti-2000-07')) dsSel.value = 'tahiti-2000-07';
      this.datasetChanged(true);
    } else {
      dsSel.replaceChildren(el('option', { value: '', text: '(unavailable)' }));
      this.fieldError('dataset', `Could not list datasets: ${describe(ds.reason)}`);
    }
    if (po.status === 'fulfilled') {
      this.polars = po.value.polars ?? [];
      poSel.replaceChildren(
        ...this.polars.map((p) =>
          el('option', { value: p.id, text: `${p.id}${p.user ? ' (user)' : ''} · max ${num(p.maxSpeedKn)} kn` }),
        ),
      );
      if (this.polars.some((p) => p.id === 'boeck-v2')) poSel.value = 'boeck-v2';
    } else {
      poSel.replaceChildren(el('option', { value: '', text: '(unavailable)' }));
      this.fieldError('polar', `Could not list polars: ${describe(po.reason)}`);
    }
    this.root.dataset.listsLoaded = 'true';
  }

  private dataset(): DatasetInfo | undefined {
    const id = $<HTMLSelectElement>(this.root, '#dataset').value;
    return this.datasets.find((d) => d.id === id);
  }

  private datasetChanged(fillDeparture: boolean): void {
    const d = this.dataset();
    const hint = $(this.root, '#dataset-hint');
    const dhint = $(this.root, '#departure-hint');
    if (!d) {
      hint.textContent = '';
      dhint.textContent = '';
      this.showMembers(undefined);
      return;
    }
    this.showMembers(d);
    const wind = d.fields?.find((f) => f.kind === 'wind');
    hint.replaceChildren(
      el('span', { text: d.description ?? '' }),
      el('br'),
      el('span', { class: 'attribution', text: d.attribution ?? '' }),
    );
    const dep = $<HTMLInputElement>(this.root, '#departure');
    if (wind?.begin && fillDeparture && !dep.value) dep.value = isoToLocalInput(wind.begin);
    const sent = dep.value ? localInputToIso(dep.value) : null;
    dhint.textContent = (sent ? `Sent as ${sent}. ` : '') +
      (wind?.begin ? `Wind data ${utc(wind.begin)} to ${utc(wind.end)}${wind.stepHours ? `, every ${wind.stepHours} h` : ''}.` : '');
  }

  /** The ensemble box: shown for a dataset with members, one checkbox each (all checked). */
  private showMembers(d: DatasetInfo | undefined): void {
    const members = d?.members ?? [];
    const box = $(this.root, '#ensemble-fieldset');
    if ((d?.id ?? null) === this.membersOf) return;
    this.membersOf = d?.id ?? null;
    box.classList.toggle('hidden', members.length === 0);
    const on = $<HTMLInputElement>(this.root, '#ens-on');
    on.checked = members.length > 0;
    $(this.root, '#ens-count').textContent = members.length ? `(${members.length} members)` : '';
    $(this.root, '#ens-members').replaceChildren(
      ...members.map((n, i) =>
        el('label', { class: 'check', title: d?.memberLabels?.[i] ?? '' },
          el('input', { type: 'checkbox', 'data-member': String(n), checked: true }),
          ` ${n}${n === 0 ? ' (control)' : ''}`)),
    );
    this.fieldError('ens-members', '');
    this.fieldError('ens-frac', '');
    this.ensembleModeChanged();
  }

  private ensembleOn(): boolean {
    return !$(this.root, '#ensemble-fieldset').classList.contains('hidden') && $<HTMLInputElement>(this.root, '#ens-on').checked;
  }

  private ensembleModeChanged(): void {
    const on = this.ensembleOn();
    $(this.root, '#solve').textContent = on ? 'Solve ensemble' : 'Solve route';
    this.root.querySelectorAll<HTMLInputElement>('#ens-members input, #ens-frac').forEach((i) => (i.disabled = !on));
    this.root.dataset.ensemble = on ? 'true' : 'false';
  }

  /** The members asked for (absent: all) and the fraction, checked here; null with messages. */
  private buildEnsemble(route: SolveRouteRequest): SolveEnsembleRequest | null {
    const all = [...this.root.querySelectorAll<HTMLInputElement>('#ens-members input')];
    const chosen = all.filter((i) => i.checked).map((i) => Number(i.dataset.member));
    let membersErr = '';
    if (!chosen.length) membersErr = 'Choose at least one member to route.';
    else if (chosen.length > MAX_MEMBERS) membersErr = `At most ${MAX_MEMBERS} members per ensemble solve (${chosen.length} chosen).`;
    const fs = $<HTMLInputElement>(this.root, '#ens-frac').value.trim();
    const f = Number(fs);
    const fracErr = fs === '' || !Number.isFinite(f) || f < 0 || f > MAX_FRACTION
      ? `The performance fraction must be a number from 0 to ${MAX_FRACTION}${fs === '' ? '' : ` (got ${fs})`}.` : '';
    this.fieldError('ens-members', membersErr);
    this.fieldError('ens-frac', fracErr);
    if (membersErr || fracErr) return null;
    const req: SolveEnsembleRequest = { route: { ...route }, performanceFraction: f };
    delete req.route.isochrones; // not drawn for an ensemble
    if (chosen.length < all.length) req.members = chosen;
    return req;
  }

  private setPoint(which: 'start' | 'finish', lat: number, lon: number): void {
    $<HTMLInputElement>(this.root, `#${which}-lat`).value = String(lat);
    $<HTMLInputElement>(this.root, `#${which}-lon`).value = String(lon);
    $<HTMLSelectElement>(this.root, `#${which}-place`).value = placeAt(lat, lon)?.id ?? '';
    this.fieldError(which, '');
    this.updateEnds();
  }

  private setFromClick(lat: number, lon: number, modified = false): void {
    const radios = this.root.querySelectorAll<HTMLInputElement>('input[name=click]');
    const mode = [...radios].find((r) => r.checked)?.value;
    if (modified || mode === 'via') {
      this.addVia(lat, lon);
      return;
    }
    const which = mode === 'finish' ? 'finish' : 'start';
    this.setPoint(which, lat, lon);
    for (const r of radios) r.checked = r.value === (which === 'start' ? 'finish' : 'start');
  }

  /** Adds a via point at the end of the list, unless there are MAX_VIA or it repeats the last. */
  private addVia(lat: number, lon: number): void {
    if (this.via.length >= MAX_VIA) {
      this.fieldError('via', `At most ${MAX_VIA} via points; remove one to add another.`);
      return;
    }
    const last = this.via[this.via.length - 1];
    if (last && nmBetween(last, { lat, lon }) < 0.1) {
      this.fieldError('via', `Via ${this.via.length + 1} is within 0.1 nm of via ${this.via.length}: not added.`);
      return;
    }
    this.setVia([...this.via, { lat, lon }]);
  }

  private setVia(points: Point[]): void {
    this.via = points.slice(0, MAX_VIA);
    this.fieldError('via', '');
    const list = $(this.root, '#via-list');
    list.replaceChildren(
      ...this.via.map((p, i) =>
        el('li', { 'data-index': String(i), 'data-lat': String(p.lat), 'data-lon': String(p.lon) },
          el('span', { class: 'via-pos', text: fmtLatLon(p.lat, p.lon) }),
          el('button', { type: 'button', class: 'link via-remove', 'data-remove': String(i), title: `Remove via ${i + 1}`, text: '✕ remove' }))),
    );
    $(this.root, '#via-count').textContent = this.via.length ? `(${this.via.length})` : '(none)';
    $(this.root, '#via-clear').classList.toggle('hidden', this.via.length === 0);
    this.root.dataset.via = String(this.via.length);
    this.map?.setVia(this.via, this.readPoint('start')?.lon);
  }

  private readPoint(which: 'start' | 'finish'): Point | null {
    const lat = $<HTMLInputElement>(this.root, `#${which}-lat`).value.trim();
    const lon = $<HTMLInputElement>(this.root, `#${which}-lon`).value.trim();
    if (lat === '' || lon === '') return null;
    const p = { lat: Number(lat), lon: Number(lon) };
    return Number.isFinite(p.lat) && Number.isFinite(p.lon) ? p : null;
  }

  private updateEnds(): void {
    const ok = (p: Point | null) => (p && Math.abs(p.lat) <= 90 && p.lon >= -180 && p.lon <= 360 ? p : null);
    this.map?.setEnds(ok(this.readPoint('start')), ok(this.readPoint('finish')));
  }

  private fieldError(field: string, message: string): void {
    const e = $(this.root, `#${field}-err`);
    if (!e) return;
    e.textContent = message;
    e.classList.toggle('shown', !!message);
    const inputs = this.root.querySelectorAll<HTMLElement>(
      field === 'start' || field === 'finish' ? `#${field}-lat, #${field}-lon` : `#${field}`,
    );
    inputs.forEach((i) => i.classList.toggle('invalid', !!message));
  }

  /** Checks what can be checked here; returns the request, or null with messages by the fields. */
  private buildRequest(): SolveRouteRequest | null {
    const errors: Record<string, string> = {};
    const point = (which: 'start' | 'finish'): Point | null => {
      const latS = $<HTMLInputElement>(this.root, `#${which}-lat`).value.trim();
      const lonS = $<HTMLInputElement>(this.root, `#${which}-lon`).value.trim();
      const name = which === 'start' ? 'Start' : 'Finish';
      if (latS === '' || lonS === '') {
        errors[which] = `${name}: enter a latitude and a longitude, pick a place, or click the chart.`;
        return null;
      }
      const lat = Number(latS);
      const lon = Number(lonS);
      if (!Number.isFinite(lat) || lat < -90 || lat > 90) {
        errors[which] = `${name} latitude must be from -90 to 90 degrees (got ${latS}).`;
        return null;
      }
      if (!Number.isFinite(lon) || lon < -180 || lon > 360) {
        errors[which] = `${name} longitude must be from -180 to 360 degrees (got ${lonS}).`;
        return null;
      }
      return { lat, lon };
    };
    const start = point('start');
    const finish = point('finish');
    if (start && finish) {
      const same = Math.abs(start.lat - finish.lat) < 1e-9 &&
        (Math.abs(start.lon - finish.lon) < 1e-9 || Math.abs(Math.abs(start.lon - finish.lon) - 360) < 1e-9);
      if (same) errors.finish = 'Finish must not be the start.';
    }
    const depS = $<HTMLInputElement>(this.root, '#departure').value;
    const departure = depS ? localInputToIso(depS) : null;
    if (!depS) errors.departure = 'Enter a departure time (UTC).';
    else if (!departure) errors.departure = `Departure "${depS}" is not a date and time.`;
    const positive = (id: string, label: string): number | null => {
      const s = $<HTMLInputElement>(this.root, `#${id}`).value.trim();
      const v = Number(s);
      if (s === '' || !Number.isFinite(v) || v <= 0) {
        errors[id] = `${label} must be a number greater than 0${s === '' ? '' : ` (got ${s})`}.`;
        return null;
      }
      return v;
    };
    const dn = positive('dn', 'd_n (nm)');
    const scale = positive('scale', 'Performance scale');
    const isoOn = $<HTMLInputElement>(this.root, '#iso-on').checked;
    const every = isoOn ? positive('iso-every', 'Isochrone interval (h)') : null;
    if (isoOn && errors['iso-every']) {
      errors.iso = errors['iso-every'];
      delete errors['iso-every'];
    }
    const datasetId = $<HTMLSelectElement>(this.root, '#dataset').value;
    const polarId = $<HTMLSelectElement>(this.root, '#polar').value;
    if (!datasetId) errors.dataset = 'Choose a weather dataset (the list could not be loaded).';
    if (!polarId) errors.polar = 'Choose a polar (the list could not be loaded).';
    if (this.via.length > MAX_VIA) errors.via = `At most ${MAX_VIA} via points (there are ${this.via.length}).`;
    for (const f of ['start', 'finish', 'departure', 'dataset', 'polar', 'dn', 'scale', 'iso', 'via']) {
      this.fieldError(f, errors[f] ?? '');
    }
    if (Object.keys(errors).length) return null;
    const req: SolveRouteRequest = {
      start: start!, finish: finish!, departure: departure!, dnNm: dn!, performanceScale: scale!,
      datasetId, polarId,
    };
    if (this.via.length) req.via = this.via.map((p) => ({ lat: p.lat, lon: p.lon }));
    if (isoOn && every) req.isochrones = { everyHours: every };
    const land = $<HTMLSelectElement>(this.root, '#land-res').value;
    if (land) req.options = { landResolution: land };
    if ($<HTMLInputElement>(this.root, '#hold-weather').checked) req.options = { ...req.options, holdWeather: true };
    return req;
  }

  /** Fills the form from a logged request (the runs page's "open in planner"). */
  async loadRequest(req: Partial<SolveRouteRequest> & Record<string, unknown>): Promise<void> {
    await this.ready;
    // A logged SolveEnsemble request holds the route in `route`, with its members and fraction.
    const ens = req.route && typeof req.route === 'object' ? (req as unknown as Partial<SolveEnsembleRequest>) : null;
    const r = (ens ? ens.route : req) as Partial<SolveRouteRequest> & Record<string, unknown>;
    if (r.start?.lat !== undefined) this.setPoint('start', r.start.lat, r.start.lon ?? 0);
    if (r.finish?.lat !== undefined) this.setPoint('finish', r.finish.lat, r.finish.lon ?? 0);
    this.setVia((Array.isArray(r.via) ? r.via : []).map((p) => ({ lat: p.lat ?? 0, lon: p.lon ?? 0 })));
    if (typeof r.departure === 'string') $<HTMLInputElement>(this.root, '#departure').value = isoToLocalInput(r.departure);
    if (r.dnNm) $<HTMLInputElement>(this.root, '#dn').value = String(r.dnNm);
    if (r.performanceScale) $<HTMLInputElement>(this.root, '#scale').value = String(r.performanceScale);
    if (r.datasetId && this.datasets.some((d) => d.id === r.datasetId)) $<HTMLSelectElement>(this.root, '#dataset').value = r.datasetId;
    if (r.polarId && this.polars.some((p) => p.id === r.polarId)) $<HTMLSelectElement>(this.root, '#polar').value = r.polarId;
    this.datasetChanged(false);
    if (!$(this.root, '#ensemble-fieldset').classList.contains('hidden')) {
      $<HTMLInputElement>(this.root, '#ens-on').checked = !!ens;
      if (ens) {
        const chosen = Array.isArray(ens.members) && ens.members.length ? new Set(ens.members.map(Number)) : null;
        this.root.querySelectorAll<HTMLInputElement>('#ens-members input').forEach((i) => {
          i.checked = !chosen || chosen.has(Number(i.dataset.member));
        });
        $<HTMLInputElement>(this.root, '#ens-frac').value = String(ens.performanceFraction ?? 0.05);
      }
      this.ensembleModeChanged();
    }
  }

  async solve(): Promise<void> {
    const errBox = $(this.root, '#solve-error');
    errBox.classList.add('hidden');
    errBox.replaceChildren();
    const route = this.buildRequest();
    const ensemble = route && this.ensembleOn() ? this.buildEnsemble(route) : null;
    const req = route && (!this.ensembleOn() || ensemble) ? route : null;
    if (!req) {
      this.status('#solve-status', 'Not sent: correct the fields marked in red.', 'error');
      this.root.dataset.solveState = 'refused';
      return;
    }
    this.solving?.abort();
    const ctl = new AbortController();
    this.solving = ctl;
    const button = $<HTMLButtonElement>(this.root, '#solve');
    button.disabled = true;
    this.root.dataset.solveState = 'solving';
    const t0 = performance.now();
    const path = ensemble ? 'v1/routes:solveEnsemble' : 'v1/routes:solve';
    this.status('#solve-status', ensemble ? `Solving ${ensemble.members?.length ?? 'every'} member${ensemble.members?.length === 1 ? '' : 's'}…` : 'Solving on three grids…', 'busy');
    try {
      if (ensemble) {
        const res = await api<SolveEnsembleResponse>(path, { method: 'POST', json: ensemble, signal: ctl.signal });
        if (ctl.signal.aborted) return;
        this.last = null;
        this.showEnsemble(res);
        const secs = ((performance.now() - t0) / 1000).toFixed(1);
        const a = res.arrival;
        this.status('#solve-status', `Solved ${a?.members ?? 0} members in ${secs} s: ${a?.arrived ?? 0} arrived (run ${res.runId?.slice(0, 8) ?? '?'}).`,
          a?.arrived ? 'ok' : 'error');
        this.root.dataset.solveState = a?.arrived ? 'solved' : 'unreachable';
        return;
      }
      const res = await api<SolveRouteResponse>(path, { method: 'POST', json: req, signal: ctl.signal });
      if (ctl.signal.aborted) return;
      this.last = res;
      this.show(res);
      const secs = ((performance.now() - t0) / 1000).toFixed(1);
      this.status('#solve-status', res.reachable ? `Solved in ${secs} s (run ${res.runId?.slice(0, 8) ?? '?'}).` : (res.noRoute?.message ?? 'No route exists.'),
        res.reachable ? 'ok' : 'error');
      this.root.dataset.solveState = res.reachable ? 'solved' : 'unreachable';
    } catch (e) {
      if (ctl.signal.aborted) return;
      this.root.dataset.solveState = 'error';
      this.status('#solve-status', 'The server refused the request.', 'error');
      const err = e instanceof ApiError ? e : new ApiError(0, 'UNKNOWN', String(e), path);
      errBox.replaceChildren(
        el('div', { class: 'error-code', text: `${err.code}${err.status ? ` · HTTP ${err.status}` : ''}` }),
        el('div', { class: 'error-message', id: 'solve-error-message', text: err.message }),
      );
      errBox.classList.remove('hidden');
    } finally {
      if (this.solving === ctl) this.solving = null;
      button.disabled = false;
    }
  }

  private show(r: SolveRouteResponse): void {
    const wps = r.waypoints ?? [];
    const eb = r.errorBar;
    $(this.root, '#result-summary').classList.remove('hidden');
    $(this.root, '#results').classList.remove('hidden');
    $(this.root, '#ensemble-results').classList.add('hidden');
    const eta = $(this.root, '#eta');
    if (r.reachable && r.eta) eta.replaceChildren(utc(r.eta).replace(' UTC', ' '), el('span', { class: 'unit', text: 'UTC' }));
    else eta.textContent = 'no route';
    $(this.root, '#departed').textContent = `departing ${utc(r.departure)}`;
    const v = r.voyageHours;
    const voyage = $(this.root, '#voyage');
    if (v === undefined) voyage.textContent = 'no route';
    else if (eb?.halfWidthHours !== undefined) voyage.textContent = `${v.toFixed(1)} h ± ${eb.halfWidthHours.toFixed(1)} h`;
    else voyage.textContent = `${v.toFixed(1)} h (no error bar)`;
    const estimatorName = eb?.estimator === 'gci3' ? 'three-grid GCI' : `least squares over ${eb?.grids?.length ?? 0} grids`;
    $(this.root, '#gci-line').textContent = eb
      ? eb.halfWidthHours !== undefined && v
        ? `${estimatorName} · ±${pct(eb.halfWidthHours / v)} · extrapolated ${num(eb.extrapolatedHours, 1)} h · ${(v / 24).toFixed(2)} days`
        : `${estimatorName}: no error bar`
      : 'error bars were not asked for';
    $(this.root, '#distance').textContent = r.distanceNm !== undefined ? `${r.distanceNm.toFixed(0)} nm` : '–';
    $(this.root, '#avg-speed').textContent =
      r.distanceNm !== undefined && v ? `average ${(r.distanceNm / v).toFixed(2)} kn SOG · d_n ${num(r.dnNm, 1)} nm` : '';
    const conv = eb?.convergence ?? '–';
    $(this.root, '#convergence').textContent =
      conv + (eb?.order !== undefined ? `, observed order p = ${eb.order.toFixed(2)}${eb.orderPlausible ? '' : ' (implausible)'}` : '');
    $(this.root, '#verdict').textContent = eb?.verdict ?? 'no convergence analysis (error bars disabled)';
    $(this.root, '.verdict-card').className = `card verdict-card ${conv}`;

    this.map.clearResult();
    this.map.showRoute(wps, this.speedKey(), r.land);
    this.map.showPassage(r.passage, wps[0]?.lon ?? this.readPoint('start')?.lon ?? 0);
    this.map.showIsochrones(r.isochrones ?? [], r.dnNm, r.voyageHours);
    this.map.fitRoute();

    this.legs(r);
    this.windAngles(r);

    const convTarget = $(this.root, '#conv-plot');
    if (eb) convergencePlot(convTarget, eb);
    else clearPlot(convTarget, 'Error bars were disabled: one grid only.');
    alongRoutePlot($(this.root, '#along-plot'), wps);
    this.gridTable(r);
    this.facts(r);
    this.waypointTable(r);

    const hours = $<HTMLInputElement>(this.root, '#wind-hours');
    const wind = this.dataset()?.fields?.find((f) => f.kind === 'wind');
    hours.step = String(wind?.stepHours || 6);
    hours.max = String(Math.ceil((v ?? 0) / Number(hours.step)) * Number(hours.step));
    hours.value = '0';
    hours.disabled = !v;
    $(this.root, '#wind-hours-label').textContent = v ? '+0 h' : '';
    $<HTMLInputElement>(this.root, '#wind-time').value = isoToLocalInput(r.departure);
  }

  /**
   * An ensemble's answer, every number as the answer gives it (rounded for display; the exact
   * value in data-hours): the member routes and the corridor, the P50 ETA and the spread, the
   * histogram, the members that did not arrive, the budget and the member table.
   */
  private showEnsemble(r: SolveEnsembleResponse): void {
    $(this.root, '#result-summary').classList.add('hidden');
    $(this.root, '#results').classList.add('hidden');
    $(this.root, '#ensemble-results').classList.remove('hidden');
    const members = r.members ?? [];
    const a = r.arrival ?? {};
    const b = r.budget ?? {};
    const h = (v: number | undefined, d = 2) => (v === undefined ? 'not reached' : `${v.toFixed(d)} h`);
    // The median member: the arrived member nearest P50 (the lowest number on a tie).
    let median: EnsembleMemberRoute | undefined;
    if (a.p50Hours !== undefined) {
      for (const m of members) {
        if (!m.reachable || m.voyageHours === undefined) continue;
        if (!median || Math.abs(m.voyageHours - a.p50Hours) < Math.abs(median.voyageHours! - a.p50Hours)) median = m;
      }
    }
    const control = b.performanceMember ?? members[0]?.number;

    this.map.clearResult();
    this.map.clearWind();
    this.status('#wind-status', '');
    const ref = this.readPoint('start')?.lon ?? 0;
    this.map.showEnsemble(members, r.corridor ?? [], control, median?.number ?? undefined, ref);
    this.map.setVia([]);
    this.map.fitEnsemble();

    const eta = $(this.root, '#ens-eta');
    if (a.p50Eta) eta.replaceChildren(utc(a.p50Eta).replace(' UTC', ' '), el('span', { class: 'unit', text: 'UTC' }));
    else eta.textContent = 'not reached';
    $(this.root, '#ens-departed').textContent = `departing ${utc(r.departure)} · d_n ${num(r.dnNm, 1)} nm`;
    $(this.root, '#ens-arrived').textContent = `${a.arrived ?? 0} of ${a.members ?? 0}`;
    $(this.root, '#ens-spread').textContent = a.meanHours !== undefined
      ? `mean ${a.meanHours.toFixed(2)} h${a.sdHours !== undefined ? `, sd ${a.sdHours.toFixed(2)} h` : ''}` : 'no member arrived';
    $(this.root, '#ens-pcts').textContent = `${h(a.p10Hours, 1)} / ${h(a.p50Hours, 1)} / ${h(a.p90Hours, 1)}`;
    $(this.root, '#ens-range').textContent = a.earliestHours !== undefined
      ? `earliest ${a.earliestHours.toFixed(2)} h, latest ${a.latestHours?.toFixed(2) ?? '–'} h` : '';
    $(this.root, '#ens-dominant').textContent = b.dominant ? `${b.dominant} dominates` : 'no term could be computed';
    $(this.root, '#ens-verdict').textContent = b.verdict ?? '';

    const hours = members.filter((m) => m.reachable && m.voyageHours !== undefined).map((m) => m.voyageHours!);
    arrivalHistogram($(this.root, '#ens-hist'), hours, { p10: a.p10Hours, p50: a.p50Hours, p90: a.p90Hours });
    const missing = a.notArrived ?? [];
    $(this.root, '#ens-not-arrived-count').textContent = `(${missing.length})`;
    const labelOf = (n: number | undefined) => members.find((m) => (m.number ?? 0) === (n ?? 0))?.label ?? `member ${n ?? 0}`;
    $(this.root, '#ens-not-arrived').replaceChildren(
      ...(missing.length
        ? missing.map((m) => el('li', { 'data-member': String(m.number ?? 0) },
          el('b', { text: `${m.number ?? 0} (${labelOf(m.number)})` }), `: ${m.reason ?? 'no reason given'}`))
        : [el('li', { class: 'muted', text: 'every member arrived' })]),
    );
    this.budgetTable(r);
    this.memberTable(members, control, median?.number);
  }

  private budgetTable(r: SolveEnsembleResponse): void {
    const b = r.budget ?? {};
    const f = b.performanceFraction ?? 0;
    const perf = b.performanceLowHours !== undefined || b.performanceHighHours !== undefined
      ? `P ± ${(f * 100).toFixed(1)} % on member ${b.performanceMember ?? 0} (${num(b.performanceLowHours, 2)} h at P × ${(1 - f).toFixed(3)}, ` +
        `${num(b.performanceHighHours, 2)} h at P × ${(1 + f).toFixed(3)})`
      : f > 0 ? `P ± ${(f * 100).toFixed(1)} %: the control did not arrive at both` : 'not asked for (f = 0)';
    const rows: [string, number | undefined, string][] = [
      ['numerical', b.numericalHours, "median of the arrived members' error bars"],
      ['performance', b.performanceHours, perf],
      ['weather', b.weatherHours, "half the members' P10–P90 range"],
    ];
    const t = $<HTMLTableElement>(this.root, '#budget-table');
    t.replaceChildren(
      el('thead', {}, el('tr', {}, el('th', { text: 'term' }), el('th', { text: '± h' }), el('th', { text: 'from' }))),
      el('tbody', {},
        ...rows.map(([term, v, what]) =>
          el('tr', { 'data-term': term, class: b.dominant === term ? 'dominant' : undefined },
            el('td', { text: term }),
            el('td', { class: 'num', 'data-term': term, 'data-hours': v === undefined ? undefined : String(v), title: v === undefined ? undefined : `${v} h`,
              text: v === undefined ? 'not computed' : v.toFixed(2) }),
            el('td', { text: what }))),
        el('tr', { class: 'verdict-row' },
          el('td', { text: 'dominant' }),
          el('td', { id: 'budget-dominant', 'data-dominant': b.dominant ?? '', text: b.dominant || 'none' }),
          el('td', { text: b.dominant ? 'the largest of the three' : 'no term could be computed' })),
        el('tr', {}, el('td', { id: 'budget-verdict', colspan: 3, class: 'muted', text: b.verdict ?? '' }))),
    );
  }

  private memberTable(members: EnsembleMemberRoute[], control: number | undefined, median: number | undefined): void {
    $(this.root, '#ens-member-count').textContent = `(${members.length})`;
    const t = $<HTMLTableElement>(this.root, '#ens-member-table');
    t.replaceChildren(
      el('thead', {}, el('tr', {}, ...['member', 'label', 'voyage h', 'error bar ± h', 'ETA (UTC)', 'arcs', 'status']
        .map((x) => el('th', { text: x })))),
      el('tbody', {}, ...members.map((m) => {
        const n = m.number ?? 0;
        const role = [n === control ? 'control' : '', n === median ? 'median' : ''].filter(Boolean).join(', ');
        return el('tr', { 'data-member': String(n), class: m.reachable ? undefined : 'bad' },
          el('td', { text: `${n}${role ? ` (${role})` : ''}` }),
          el('td', { text: m.label ?? '' }),
          el('td', { text: num(m.voyageHours, 2) }),
          el('td', { text: m.halfWidthHours !== undefined ? m.halfWidthHours.toFixed(2) : m.barVerdict || '–' }),
          el('td', { text: m.eta ? utc(m.eta).replace(' UTC', '') : '–' }),
          el('td', { text: int(m.arcsEvaluated).toLocaleString('en') }),
          el('td', { text: m.reachable ? 'arrived' : m.error || m.noRoute?.message || 'no route' }));
      })),
    );
  }

  /** The TWA range the route sails against the polar's, and whether the weather was held. */
  private windAngles(r: SolveRouteResponse): void {
    const t = r.sailedTwa;
    const deg = (x: number | undefined) => (x ?? 0).toFixed(0);
    const kn = (x: number | undefined) => (x ?? 0).toFixed(1);
    $(this.root, '#twa-sailed').textContent = t
      ? `TWA ${deg(t.minDeg)}–${deg(t.maxDeg)}° at TWS ${kn(t.twsMinKn)}–${kn(t.twsMaxKn)} kn`
      : 'no route';
    $(this.root, '#twa-polar').textContent = t
      ? `${t.polarFromDeg !== undefined ? `the polar sails ${deg(t.polarFromDeg)}–${deg(t.polarToDeg)}° there` : 'the polar sails nothing there'} · ${t.anglesNote ?? ''}`
      : '';
    const h = r.heldWeather;
    $(this.root, '#held-line').textContent = h
      ? h.from
        ? `weather held after ${utc(h.from)}: ${(h.hours ?? 0).toFixed(1)} h of the route sailed on it`
        : 'weather held (this weather has no end)'
      : 'weather not held';
    $(this.root, '#wind-card').classList.toggle('held', !!h && (h.hours ?? 0) > 0);
  }

  /** The departure and arrival legs' nm and hours, and the via points as sailed. */
  private legs(r: SolveRouteResponse): void {
    const p = r.passage;
    const leg = (id: string, name: string, l: Leg | undefined) =>
      el('div', { id, text: l ? `${name} ${num(l.distanceNm, 1)} nm · ${num(l.hours, 1)} h` : `${name}: none needed` });
    $(this.root, '#legs').replaceChildren(
      leg('leg-departure', 'Out of the harbour', p?.departureLeg),
      leg('leg-arrival', 'Into the harbour', p?.arrivalLeg),
    );
    const via = p?.via?.length ?? 0;
    const spine = p?.spine?.length ?? 0;
    $(this.root, '#via-line').textContent =
      `${via ? `${via} via point${via > 1 ? 's' : ''} sailed` : 'no via points'}` +
      `${spine ? ` · ${spine} turning point${spine > 1 ? 's' : ''} added round land` : ''}`;
  }

  private gridTable(r: SolveRouteResponse): void {
    const t = $<HTMLTableElement>(this.root, '#grid-table');
    const grids = r.errorBar?.grids ?? [];
    t.replaceChildren(
      el('tr', {}, el('th', { text: 'd_n, nm' }), el('th', { text: 'V_t, h' }), el('th', { text: 'ranks × nodes' }),
        el('th', { text: 'arcs evaluated' }), el('th', { text: 'solve, ms' })),
      ...grids.map((g) =>
        el('tr', {},
          el('td', { text: num(g.dnNm, 1) }),
          el('td', { text: g.voyageHours !== undefined ? g.voyageHours.toFixed(2) : 'no route' }),
          el('td', { text: `${g.stats?.ranks ?? '–'} × ${g.stats?.nodesPerRank ?? '–'}` }),
          el('td', { text: int(g.stats?.arcsEvaluated).toLocaleString('en') }),
          el('td', { text: num(g.stats?.solveMs, 1) }))),
    );
  }

  private facts(r: SolveRouteResponse): void {
    const eb = r.errorBar;
    const dl = $(this.root, '#facts');
    const rows: [string, string][] = [];
    if (eb) {
      rows.push(['Estimator', eb.estimator === 'gci3' ? "Celik's three-grid GCI (paper)" : 'least squares (Eça & Hoekstra)']);
      if (eb.fit) {
        rows.push(['Fit', `${eb.fit}${eb.fitWeighted ? ' (weighted)' : ''}, order ${num(eb.fitOrder, 2)}, safety factor ${num(eb.safetyFactor, 2)}, σ ${num(eb.fitStdDevHours, 2)} h`]);
      }
      rows.push(['Observed order p (GCI)', eb.order !== undefined ? eb.order.toFixed(3) : '–']);
      rows.push(['Extrapolated V_ext', eb.extrapolatedHours !== undefined ? `${eb.extrapolatedHours.toFixed(2)} h` : '–']);
      rows.push(['e_a / e_ext', `${pct(eb.eA, 3)} / ${pct(eb.eExt, 3)}`]);
      rows.push(['GCI fine / coarse', `${pct(eb.gciFine)} / ${pct(eb.gciCoarse)}`]);
      rows.push(['Asymptotic ratio', num(eb.asymptoticRatio, 3)]);
    }
    const moved = (m: MovedPoint | undefined) =>
      m ? `moved ${num(m.distanceNm, 2)} nm ${m.reason === 'enclosed_water' ? 'out of enclosed water' : 'off land'} to ${fmtLatLon(m.to?.lat ?? 0, m.to?.lon ?? 0)}` : 'at sea';
    const lg = (l: Leg | undefined) => (l ? `${num(l.distanceNm, 2)} nm, ${num(l.hours, 2)} h, ${l.points?.length ?? 0} points` : 'none');
    if (r.passage) {
      rows.push(['Departure leg / arrival leg', `${lg(r.passage.departureLeg)} / ${lg(r.passage.arrivalLeg)}`]);
      const pts = (l: LatLon[] | undefined) => (l ?? []).map((q) => fmtLatLon(q.lat ?? 0, q.lon ?? 0)).join('; ') || 'none';
      rows.push(['Via points as sailed', pts(r.passage.via)]);
      rows.push(["The router's turning points", pts(r.passage.spine)]);
    }
    if (r.land) {
      rows.push(['Land (GSHHG ' + (r.land.resolution ?? '?') + ')', `start ${moved(r.land.startMoved)}; finish ${moved(r.land.finishMoved)}`]);
      rows.push(['Land nodes / blocked arcs', `${int(r.land.landNodes)} / ${int(r.land.blockedArcs).toLocaleString('en')}`]);
    } else rows.push(['Land avoidance', 'off']);
    const inf = r.stats?.infeasibleArcs;
    if (inf) rows.push(['Infeasible arcs (fine)', `no speed ${int(inf.noSpeed)}, no data ${int(inf.noData)}, land ${int(inf.land)}`]);
    rows.push(['Isochrones', r.isochrones?.length ? `${r.isochrones.length} lines` : 'none']);
    const p = r.provenance;
    if (p) rows.push(['Data', `${p.datasetId ?? '?'} · polar ${p.polarId ?? '?'} · server ${p.serverVersion ?? '?'}`]);
    rows.push(['Run', r.runId ? `<a href="#/runs/${r.runId}">${r.runId}</a> · ${num(r.totalMs, 0)} ms in the core` : '–']);
    const ds = this.datasets.find((d) => d.id === p?.datasetId);
    if (ds?.attribution) rows.push(['Attribution', ds.attribution]);
    dl.replaceChildren();
    for (const [k, v] of rows) {
      dl.append(el('dt', { text: k }));
      const dd = el('dd');
      if (k === 'Run') dd.innerHTML = v;
      else dd.textContent = v;
      dl.append(dd);
    }
  }

  private waypointTable(r: SolveRouteResponse): void {
    const wps = r.waypoints ?? [];
    $(this.root, '#wp-count').textContent = `(${wps.length})`;
    const head = ['time (UTC)', 'part', 'lat', 'lon', 'heading °', 'COG °', 'SOG kn', 'STW kn', 'TWA °', 'TWS kn', 'TWD ° (from)',
      'Hs m', 'current kn', 'towards °', 'leg nm'];
    const t = $<HTMLTableElement>(this.root, '#waypoints');
    const thead = el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h }))));
    const tbody = el('tbody');
    for (const w of wps) {
      tbody.append(
        el('tr', {},
          el('td', { text: utc(w.time).replace(' UTC', '') }),
          el('td', { text: w.part === 'departure_leg' ? 'departure' : w.part === 'arrival_leg' ? 'arrival' : 'lattice' }),
          el('td', { text: w.lat.toFixed(3) }), el('td', { text: w.lon.toFixed(3) }),
          el('td', { text: num(w.headingDeg, 0) }), el('td', { text: num(w.cogDeg, 0) }),
          el('td', { text: num(w.sogKn, 2) }), el('td', { text: num(w.stwKn, 2) }),
          el('td', { text: num(w.twaDeg, 0) }), el('td', { text: num(w.twsKn, 1) }),
          el('td', { text: num(w.twdDeg, 0) }), el('td', { text: num(w.hsM, 2) }),
          el('td', { text: num(w.currentKn, 2) }), el('td', { text: num(w.currentTowardsDeg, 0) }),
          el('td', { text: num(w.legNm, 1) })),
      );
    }
    t.replaceChildren(thead, tbody);
  }

  private async showWind(): Promise<void> {
    const datasetId = $<HTMLSelectElement>(this.root, '#dataset').value;
    const tS = $<HTMLInputElement>(this.root, '#wind-time').value || $<HTMLInputElement>(this.root, '#departure').value;
    const time = tS ? localInputToIso(tS) : null;
    if (!datasetId || !time) {
      this.status('#wind-status', 'Choose a dataset and a time (UTC) for the wind.', 'error');
      return;
    }
    $<HTMLInputElement>(this.root, '#wind-time').value = isoToLocalInput(time);
    const [w, s, e, n] = this.map.bbox(0);
    const area = (e - w) * (n - s);
    const step = Math.max(0.5, Math.ceil(Math.sqrt(area / 500) * 2) / 2 || 1);
    const bbox = [w, s, e, n].map((x) => x.toFixed(2)).join(',');
    this.status('#wind-status', 'loading wind…', 'busy');
    try {
      const f = await api<WindField>(
        `v1/datasets/${encodeURIComponent(datasetId)}/wind?time=${encodeURIComponent(time)}&bbox=${bbox}&step=${step}`,
      );
      const count = this.map.showWind(f);
      this.status('#wind-status', count ? `${count} arrows, ${step}° apart` : 'no wind data in this view at this time', count ? 'ok' : 'error');
    } catch (err) {
      this.map.clearWind();
      this.status('#wind-status', `Wind: ${describe(err)}`, 'error');
    }
  }
}

/** Great-circle distance in nm. */
function nmBetween(a: Point, b: Point): number {
  const r = Math.PI / 180;
  const dLat = (b.lat - a.lat) * r;
  const dLon = (b.lon - a.lon) * r;
  const h = Math.sin(dLat / 2) ** 2 + Math.cos(a.lat * r) * Math.cos(b.lat * r) * Math.sin(dLon / 2) ** 2;
  return 2 * 3440.065 * Math.asin(Math.min(1, Math.sqrt(h)));
}

export function describe(e: unknown): string {
  if (e instanceof ApiError) return e.missingEndpoint || e.status === 404 ? `${e.message} (HTTP 404)` : e.describe();
  return String(e);
}
