// Studies: one route for many departures × performance factors × grids. The list
// (GET v1/studies), one study with its statistics, progress (polled while queued or running)
// and figures (GET v1/studies/{id}/figures/{name}.svg), and a form to start one (POST v1/studies).
import { api, ApiError, getToken, type DatasetInfo, type PolarInfo, type Study, type StudySpec } from './api';
import { PLACES, placeById } from './places';
import { describe } from './planner';
import { duration, el, int, localInputToIso, num, pct, utc } from './util';

const FIGURE_TITLES: Record<string, string> = {
  vt_vs_factor: 'Voyage time against performance factor',
  nondim_vs_factor: 'Non-dimensional voyage time against factor',
  nondim_sd_vs_factor: 'Spread of the non-dimensional voyage time',
  gci_vs_vt: 'GCI against voyage time',
  vt_vs_dn: 'Voyage time against d_n',
};

function placeOptions(sel: string): string {
  return PLACES.map((p) => `<option value="${p.id}"${p.id === sel ? ' selected' : ''}>${p.name}</option>`).join('');
}

export class StudiesPage {
  readonly root: HTMLElement;
  private timer: number | undefined;
  private current = '';
  private objectUrls: string[] = [];

  constructor(root: HTMLElement) {
    this.root = root;
    root.innerHTML = `
      <div class="page studies">
        <div class="page-head"><h2>Studies</h2>
          <button type="button" id="studies-refresh" class="link">refresh</button></div>
        <div id="studies-error" class="error-box hidden" role="alert"></div>
        <div class="studies-layout">
          <div>
            <div class="table-scroll"><table class="data clickable" id="studies-table"></table></div>
            <details class="panel" id="study-new" open>
              <summary><b>Start a study</b></summary>
              <form id="study-form" novalidate>
                <div class="row2">
                  <label>Start <select id="st-start">${placeOptions('moorea')}</select></label>
                  <label>Finish <select id="st-finish">${placeOptions('hiva-oa')}</select></label>
                </div>
                <div class="row2">
                  <label>Depart from <b>(UTC)</b><input id="st-from" type="datetime-local" value="2000-07-01T00:00"></label>
                  <label>Depart to <b>(UTC)</b><input id="st-to" type="datetime-local" value="2000-07-03T00:00"></label>
                </div>
                <div class="row2">
                  <label>Every, h<input id="st-every" type="number" step="any" value="6"></label>
                  <label>Ladder d_n, nm<input id="st-ladder" value="10, 15, 20"></label>
                </div>
                <label class="block">Performance factors<input id="st-factors" value="0.8, 0.9, 1.0, 1.1, 1.2"></label>
                <div class="row2">
                  <label>Dataset <select id="st-dataset"></select></label>
                  <label>Polar <select id="st-polar"></select></label>
                </div>
                <div class="field-error" id="st-err" role="alert"></div>
                <button type="submit" class="primary" id="st-submit">Start study</button>
                <div id="st-status" class="status"></div>
              </form>
            </details>
          </div>
          <div id="study-detail" class="panel detail hidden"></div>
        </div>
      </div>`;
    root.querySelector('#studies-refresh')!.addEventListener('click', () => void this.show(this.current || undefined));
    root.querySelector('#study-form')!.addEventListener('submit', (e) => {
      e.preventDefault();
      void this.start();
    });
  }

  private error(msg: string): void {
    const box = this.root.querySelector('#studies-error')!;
    box.textContent = msg;
    box.classList.toggle('hidden', !msg);
  }

  hide(): void {
    window.clearTimeout(this.timer);
    this.timer = undefined;
  }

  async show(id?: string): Promise<void> {
    this.hide();
    this.current = id ?? '';
    void this.loadLists();
    await this.list();
    const d = this.root.querySelector('#study-detail') as HTMLElement;
    if (id) await this.detail(id);
    else d.classList.add('hidden');
  }

  private listsLoaded = false;
  private async loadLists(): Promise<void> {
    if (this.listsLoaded) return;
    const ds = this.root.querySelector('#st-dataset') as HTMLSelectElement;
    const po = this.root.querySelector('#st-polar') as HTMLSelectElement;
    try {
      const [d, p] = await Promise.all([
        api<{ datasets?: DatasetInfo[] }>('v1/datasets'),
        api<{ polars?: PolarInfo[] }>('v1/polars'),
      ]);
      ds.replaceChildren(...(d.datasets ?? []).map((x) => el('option', { value: x.id, text: x.id })));
      po.replaceChildren(...(p.polars ?? []).map((x) => el('option', { value: x.id, text: x.id })));
      if ((d.datasets ?? []).some((x) => x.id === 'tahiti-2000-07')) ds.value = 'tahiti-2000-07';
      if ((p.polars ?? []).some((x) => x.id === 'boeck-v2')) po.value = 'boeck-v2';
      this.listsLoaded = true;
    } catch (e) {
      (this.root.querySelector('#st-err') as HTMLElement).textContent = `Could not list datasets or polars: ${describe(e)}`;
    }
  }

  private async list(): Promise<void> {
    const t = this.root.querySelector('#studies-table') as HTMLTableElement;
    let studies: Study[] = [];
    try {
      studies = (await api<{ studies?: Study[] }>('v1/studies')).studies ?? [];
      this.error('');
    } catch (e) {
      const missing = e instanceof ApiError && e.status === 404;
      this.error(missing ? `Studies are not available on this server: ${describe(e)}` : `Could not list studies: ${describe(e)}`);
      t.replaceChildren();
      return;
    }
    const head = ['created (UTC)', 'route', 'departures', 'factors', 'state', 'progress'];
    const tbody = el('tbody');
    for (const s of studies) {
      const p = s.progress ?? {};
      const tr = el('tr', { 'data-id': s.id, class: s.id === this.current ? 'selected' : undefined },
        el('td', { text: utc(s.created).replace(' UTC', '') }),
        el('td', { text: routeName(s.spec) }),
        el('td', { text: `${utc(s.spec?.departFrom).slice(0, 10)} → ${utc(s.spec?.departTo).slice(0, 10)}, every ${s.spec?.everyHours ?? 6} h` }),
        el('td', { text: (s.spec?.factors ?? []).join(', ') || 'default' }),
        el('td', {}, el('span', { class: `badge state-${p.state ?? 'unknown'}`, text: p.state ?? '?' })),
        el('td', {}, progressBar(s)));
      tr.addEventListener('click', () => {
        location.hash = `#/studies/${s.id}`;
      });
      tbody.append(tr);
    }
    if (!studies.length) tbody.append(el('tr', {}, el('td', { colspan: head.length, class: 'muted', text: 'No studies yet.' })));
    t.replaceChildren(el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))), tbody);
  }

  private async detail(id: string): Promise<void> {
    const box = this.root.querySelector('#study-detail') as HTMLElement;
    box.classList.remove('hidden');
    let s: Study;
    try {
      s = await api<Study>(`v1/studies/${encodeURIComponent(id)}`);
    } catch (e) {
      box.replaceChildren(el('div', { class: 'error-box', text: `Study ${id}: ${describe(e)}` }));
      return;
    }
    if (this.current !== id) return;
    const p = s.progress ?? {};
    const running = p.state === 'queued' || p.state === 'running';
    const children: Node[] = [
      el('h3', { text: `Study ${routeName(s.spec)}` }),
      el('div', { class: 'mono muted', text: s.id }),
      progressBar(s, true),
      el('p', { class: 'muted', text:
        `${int(p.done)} of ${int(p.total)} solves, ${int(p.departuresDone)} of ${int(p.departuresTotal)} departures · ` +
        `${num(p.ratePerSecond, 2)} solves/s · ${running ? `about ${duration(p.etaSeconds)} left` : `updated ${utc(s.updated)}`}` }),
    ];
    if (s.error) children.push(el('div', { class: 'error-box', text: s.error }));
    const st = s.statistics;
    if (st?.gci) {
      const g = st.gci;
      const dl = el('dl', { class: 'facts' });
      const add = (k: string, v: string) => dl.append(el('dt', { text: k }), el('dd', { text: v }));
      add('Departures with a GCI analysis', String(g.departures ?? 0));
      add('Monotone with order p > 1', pct(g.shareMonotoneOrderAbove1, 1));
      add('GCI fine mean / median', `${pct(g.meanGciFine)} / ${pct(g.medianGciFine)}`);
      add('Mean numerical error', g.meanNumericalErrorHours !== undefined ? `${g.meanNumericalErrorHours.toFixed(2)} h` : '–');
      add('Mean V_t (reference factor)', g.meanHours !== undefined ? `${g.meanHours.toFixed(1)} h` : '–');
      if (g.cases) add('Cases', Object.entries(g.cases).map(([k, v]) => `${k} ${v}`).join(', '));
      add('Samples', `${int(st.samplesPresent)} of ${int(st.samplesExpected)} (${int(st.samplesFailed)} failed)`);
      children.push(el('h4', { text: 'Grid convergence over departures' }), dl);
    }
    if (st?.factors?.length) {
      const head = ['factor P', 'n', 'mean V_t h', 'sd h', 'min h', 'max h', 'V_t/V_t(ref)', 'sd', 'mean GCI', 'num. error h'];
      const rows = st.factors.map((f) =>
        el('tr', { class: f.factor === st.referenceFactor ? 'selected' : undefined },
          el('td', { text: num(f.factor, 2) }), el('td', { text: String(f.n ?? 0) }),
          el('td', { text: num(f.meanHours, 1) }), el('td', { text: num(f.sdHours, 2) }),
          el('td', { text: num(f.minHours, 1) }), el('td', { text: num(f.maxHours, 1) }),
          el('td', { text: num(f.nondimMean, 4) }), el('td', { text: num(f.nondimSd, 4) }),
          el('td', { text: pct(f.meanGciFine) }), el('td', { text: num(f.meanNumericalErrorHours, 2) })));
      children.push(el('h4', { text: 'By performance factor' }),
        el('div', { class: 'table-scroll' }, el('table', { class: 'data' },
          el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))), el('tbody', {}, ...rows))));
    }
    const figs = el('div', { class: 'figures' });
    for (const name of s.figures ?? []) {
      const fig = el('figure', {}, el('div', { class: 'muted', text: 'loading…' }),
        el('figcaption', {}, FIGURE_TITLES[name] ?? name, ' ',
          el('a', { href: `v1/studies/${s.id}/figures/${name}.csv`, text: 'CSV' })));
      figs.append(fig);
      void this.figure(s.id, name, fig);
    }
    if ((s.figures ?? []).length) children.push(el('h4', { text: 'Figures' }), figs);
    for (const u of this.objectUrls) URL.revokeObjectURL(u);
    this.objectUrls = [];
    box.replaceChildren(...children);
    if (running) {
      this.timer = window.setTimeout(() => {
        if (this.current === id) void this.show(id);
      }, 2000);
    }
  }

  /** Fetched (not an <img src>) so a bearer token goes along and a failure shows as text. */
  private async figure(id: string, name: string, fig: HTMLElement): Promise<void> {
    const headers: Record<string, string> = {};
    const token = getToken();
    if (token) headers.authorization = `Bearer ${token}`;
    try {
      const res = await fetch(`v1/studies/${encodeURIComponent(id)}/figures/${encodeURIComponent(name)}.svg`, { headers });
      if (!res.ok) throw new Error(`HTTP ${res.status}: ${(await res.text()).slice(0, 200)}`);
      const url = URL.createObjectURL(new Blob([await res.text()], { type: 'image/svg+xml' }));
      this.objectUrls.push(url);
      fig.firstElementChild!.replaceWith(el('img', { src: url, alt: FIGURE_TITLES[name] ?? name }));
    } catch (e) {
      fig.firstElementChild!.replaceWith(el('div', { class: 'error-box', text: `Figure ${name}: ${(e as Error).message}` }));
    }
  }

  private async start(): Promise<void> {
    const $ = (s: string) => this.root.querySelector(s) as HTMLInputElement;
    const err = $('#st-err');
    const a = placeById($('#st-start').value);
    const b = placeById($('#st-finish').value);
    const from = localInputToIso($('#st-from').value);
    const to = localInputToIso($('#st-to').value);
    const every = Number($('#st-every').value);
    const list = (s: string) => s.split(/[,\s]+/).filter(Boolean).map(Number);
    const factors = list($('#st-factors').value);
    const ladder = list($('#st-ladder').value);
    const problems: string[] = [];
    if (!a || !b || a.id === b.id) problems.push('Choose two different places.');
    if (!from || !to) problems.push('Enter both departure bounds (UTC).');
    else if (from > to) problems.push('"Depart from" must not be after "Depart to".');
    if (!(every > 0)) problems.push('Every (h) must be greater than 0.');
    if (!factors.length || factors.some((f) => !(f > 0))) problems.push('Performance factors must all be numbers greater than 0.');
    if (ladder.length < 3 || ladder.some((d) => !(d > 0))) problems.push('The ladder needs three or more spacings greater than 0, finest first.');
    err.textContent = problems.join(' ');
    err.classList.toggle('shown', problems.length > 0);
    if (problems.length) return;
    const spec: StudySpec = {
      start: { lat: a!.lat, lon: a!.lon }, finish: { lat: b!.lat, lon: b!.lon }, departFrom: from!, departTo: to!,
      everyHours: every, factors, ladderNm: ladder, datasetId: $('#st-dataset').value, polarId: $('#st-polar').value,
    };
    const status = $('#st-status');
    status.textContent = 'Starting…';
    try {
      const s = await api<Study>('v1/studies', { method: 'POST', json: spec });
      status.textContent = `Submitted: study ${s.id.slice(0, 8)}.`;
      location.hash = `#/studies/${s.id}`;
    } catch (e) {
      status.textContent = '';
      err.textContent = `The server refused the study: ${describe(e)}`;
      err.classList.add('shown');
    }
  }
}

function routeName(spec: StudySpec | undefined): string {
  const name = (p: { lat?: number; lon?: number } | undefined) => {
    if (!p) return '?';
    const k = PLACES.find((x) => Math.abs(x.lat - (p.lat ?? 0)) < 1e-3 && Math.abs(x.lon - (p.lon ?? 0)) < 1e-3);
    return k ? k.name : `${num(p.lat, 2)}, ${num(p.lon, 2)}`;
  };
  return `${name(spec?.start)} → ${name(spec?.finish)}`;
}

function progressBar(s: Study, big = false): HTMLElement {
  const p = s.progress ?? {};
  const total = int(p.total);
  const done = int(p.done);
  const f = total > 0 ? Math.min(1, done / total) : p.state === 'done' ? 1 : 0;
  return el('div', { class: `progress ${big ? 'big' : ''} state-${p.state ?? 'unknown'}`, role: 'progressbar',
    'aria-valuenow': Math.round(f * 100), 'aria-valuemin': 0, 'aria-valuemax': 100 },
  el('div', { class: 'bar', style: `width:${(f * 100).toFixed(1)}%` }),
  el('span', { text: `${(f * 100).toFixed(0)} % ${p.state ?? ''}` }));
}

