// Studies: one route for many departures × performance factors × grids. The list
// (GET v1/studies), one study with its statistics, progress (polled while queued or running),
// a Cancel button (POST v1/studies/{id}:cancel) and figures (GET v1/studies/{id}/figures/{name}.svg,
// the numbers behind each as .csv), and a form to start one (POST v1/studies) that refuses
// impossible input before sending and shows the server's message when the server refuses.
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
  arrival_by_departure: 'Arrival distribution per departure (ensemble members)',
};

/** The server's own bounds (core/study ValidateStudySpec), checked here before sending. */
const MAX_DEPARTURES = 100000;
const MIN_LADDER_RATIO = 1.1;
const POLL_MS = 2000;
/** While a study runs its figures are refetched at most this often (they change as results come). */
const FIGURE_REFRESH_MS = 15000;

function placeOptions(sel: string): string {
  return PLACES.map((p) => `<option value="${p.id}"${p.id === sel ? ' selected' : ''}>${p.name}</option>`).join('');
}

function isActive(state: string | undefined): boolean {
  return state === 'queued' || state === 'running';
}

interface FormProblems { [field: string]: string }

export class StudiesPage {
  readonly root: HTMLElement;
  private timer: number | undefined;
  private current = '';
  private objectUrls: string[] = [];
  /** The figures shown and what they show (study, state, refresh slot): kept across polls. */
  private figs: { key: string; node: HTMLElement } | undefined;
  private cancelError = '';
  private cancelling = false;
  private generation = 0;

  constructor(root: HTMLElement) {
    this.root = root;
    root.innerHTML = `
      <div class="page studies">
        <div class="page-head"><h2>Studies</h2>
          <span class="muted">one route, many departures × performance factors × grids, with grid-convergence error bars</span>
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
                <div class="field-error" id="st-route-err" role="alert"></div>
                <div class="row2">
                  <label>Depart from <b>(UTC)</b><input id="st-from" type="datetime-local" value="2000-07-01T00:00"></label>
                  <label>Depart to <b>(UTC)</b><input id="st-to" type="datetime-local" value="2000-07-03T00:00"></label>
                </div>
                <div class="field-error" id="st-depart-err" role="alert"></div>
                <div class="row2">
                  <label>Every, h<input id="st-every" type="number" step="any" min="0" value="6"></label>
                  <label>Ladder d_n, nm <span class="unit">(finest first)</span><input id="st-ladder" value="10, 12.5, 15, 17.5, 20"></label>
                </div>
                <div class="field-error" id="st-every-err" role="alert"></div>
                <div class="field-error" id="st-ladder-err" role="alert"></div>
                <label class="block">Performance factors P<input id="st-factors" value="0.8, 0.9, 1.0, 1.1, 1.2"></label>
                <div class="field-error" id="st-factors-err" role="alert"></div>
                <div class="row2">
                  <label>Dataset <select id="st-dataset"><option value="">choose a dataset</option></select></label>
                  <label>Polar <select id="st-polar"><option value="">choose a polar</option></select></label>
                </div>
                <div class="field-error" id="st-dataset-err" role="alert"></div>
                <div class="field-error" id="st-polar-err" role="alert"></div>
                <div class="hint" id="st-plan"></div>
                <div class="form-foot">
                  <button type="submit" class="primary" id="st-submit">Start study</button>
                  <div id="st-status" class="status"></div>
                </div>
                <div id="st-err" class="error-box hidden" role="alert"></div>
              </form>
            </details>
          </div>
          <div id="study-detail" class="panel detail hidden"></div>
        </div>
      </div>`;
    root.querySelector('#studies-refresh')!.addEventListener('click', () => void this.show(this.current || undefined));
    const form = root.querySelector('#study-form') as HTMLFormElement;
    form.addEventListener('submit', (e) => {
      e.preventDefault();
      void this.start();
    });
    form.addEventListener('input', () => this.plan());
    form.addEventListener('change', () => this.plan());
    this.plan();
  }

  private $<T extends HTMLElement = HTMLInputElement>(sel: string): T {
    return this.root.querySelector(sel) as T;
  }

  private error(msg: string): void {
    const box = this.$('#studies-error');
    box.textContent = msg;
    box.classList.toggle('hidden', !msg);
  }

  hide(): void {
    window.clearTimeout(this.timer);
    this.timer = undefined;
    this.generation++;
  }

  async show(id?: string): Promise<void> {
    this.hide();
    const gen = this.generation;
    if ((id ?? '') !== this.current) this.cancelError = '';
    this.current = id ?? '';
    this.root.dataset.studyId = this.current;
    void this.loadLists();
    await this.list();
    const d = this.$('#study-detail');
    if (id) await this.detail(id, gen);
    else {
      d.classList.add('hidden');
      delete d.dataset.state;
    }
  }

  private listsLoaded = false;
  private async loadLists(): Promise<void> {
    if (this.listsLoaded) return;
    const ds = this.$<HTMLSelectElement>('#st-dataset');
    const po = this.$<HTMLSelectElement>('#st-polar');
    try {
      const [d, p] = await Promise.all([
        api<{ datasets?: DatasetInfo[] }>('v1/datasets'),
        api<{ polars?: PolarInfo[] }>('v1/polars'),
      ]);
      const placeholder = (t: string) => el('option', { value: '', text: t });
      ds.replaceChildren(placeholder('choose a dataset'), ...(d.datasets ?? []).map((x) =>
        el('option', { value: x.id, text: x.id, title: x.description })));
      po.replaceChildren(placeholder('choose a polar'), ...(p.polars ?? []).map((x) => el('option', { value: x.id, text: x.id })));
      if ((d.datasets ?? []).some((x) => x.id === 'tahiti-2000-07')) ds.value = 'tahiti-2000-07';
      if ((p.polars ?? []).some((x) => x.id === 'boeck-v2')) po.value = 'boeck-v2';
      this.listsLoaded = true;
      this.root.dataset.listsLoaded = 'true';
      this.plan();
    } catch (e) {
      this.fieldError('dataset', `Could not list datasets or polars: ${describe(e)}`);
    }
  }

  private async list(): Promise<void> {
    const t = this.$<HTMLTableElement>('#studies-table');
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
    const head = ['study', 'departures (UTC)', 'factors P', 'state', 'progress'];
    const tbody = el('tbody');
    for (const s of studies) {
      const p = s.progress ?? {};
      const tr = el('tr', { 'data-id': s.id, 'data-state': p.state, class: s.id === this.current ? 'selected' : undefined },
        el('td', {}, el('div', { class: 'route', text: routeName(s.spec) }),
          el('div', { class: 'sub', text: `created ${utc(s.created)}` })),
        el('td', { text: schedule(s.spec) }),
        el('td', { text: factorList(s.spec?.factors) }),
        el('td', {}, el('span', { class: `badge state-${p.state ?? 'unknown'}`, text: p.state ?? '?' })),
        el('td', {}, progressBar(s)));
      tr.addEventListener('click', () => {
        location.hash = `#/studies/${s.id}`;
      });
      tbody.append(tr);
    }
    if (!studies.length) tbody.append(el('tr', {}, el('td', { colspan: head.length, class: 'muted', text: 'No studies yet: start one below.' })));
    t.replaceChildren(el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))), tbody);
  }

  private async detail(id: string, gen: number): Promise<void> {
    const box = this.$('#study-detail');
    box.classList.remove('hidden');
    let s: Study;
    try {
      s = await api<Study>(`v1/studies/${encodeURIComponent(id)}`);
    } catch (e) {
      if (gen !== this.generation) return;
      box.dataset.state = 'error';
      box.replaceChildren(el('div', { class: 'error-box', text: `Study ${id}: ${describe(e)}` }));
      // A passing network error should not end the polling of a running study.
      this.timer = window.setTimeout(() => void this.show(id), POLL_MS * 2);
      return;
    }
    if (gen !== this.generation || this.current !== id) return;
    const p = s.progress ?? {};
    const state = p.state ?? 'unknown';
    const running = isActive(state);

    const head = el('div', { class: 'detail-head' },
      el('div', {},
        el('h3', {}, `Study ${routeName(s.spec)} `, el('span', { class: `badge state-${state}`, id: 'study-state', text: state })),
        el('div', { class: 'mono muted', text: s.id })));
    if (running) {
      const btn = el('button', { type: 'button', id: 'study-cancel', class: 'danger', text: this.cancelling ? 'Cancelling…' : 'Cancel study',
        disabled: this.cancelling, title: `POST v1/studies/${s.id}:cancel — what is solved stays stored` });
      btn.addEventListener('click', () => void this.cancel(s.id));
      head.append(btn);
    }
    const children: Node[] = [head];
    const spec = s.spec ?? {};
    const facts = el('dl', { class: 'facts compact' });
    const fact = (k: string, v: string) => facts.append(el('dt', { text: k }), el('dd', { text: v }));
    fact('Departures', schedule(spec));
    fact('Factors', factorList(spec.factors));
    fact('Ladder', `${(spec.ladderNm ?? []).join(', ') || '10, 12.5, 15, 17.5, 20'} nm`);
    fact('Data', `${spec.datasetId ?? '?'} · polar ${spec.polarId ?? 'boeck-v2'}`);
    children.push(facts);

    children.push(progressBar(s, true));
    const line = [
      `${int(p.done).toLocaleString('en-GB')} of ${int(p.total).toLocaleString('en-GB')} solves`,
      `${int(p.departuresDone).toLocaleString('en-GB')} of ${int(p.departuresTotal).toLocaleString('en-GB')} departures`,
    ];
    if (p.ratePerSecond !== undefined) line.push(`${num(p.ratePerSecond, 1)} solves/s`);
    if (running) line.push(p.etaSeconds !== undefined ? `about ${duration(p.etaSeconds)} left` : 'ETA after the first result');
    else line.push(`updated ${utc(s.updated)}`);
    children.push(el('p', { class: 'progress-line', id: 'study-progress', text: line.join(' · ') }));
    if (state === 'cancelled') {
      children.push(el('div', { class: 'notice', id: 'study-cancelled',
        text: 'This study was cancelled; what was solved is stored. Start the same spec again to resume it.' }));
    }
    if (s.error) children.push(el('div', { class: 'error-box', text: s.error }));
    if (this.cancelError) children.push(el('div', { class: 'error-box', id: 'study-cancel-error', role: 'alert', text: this.cancelError }));

    const st = s.statistics;
    const g = st?.gci;
    if (g && (g.departures ?? 0) > 0) {
      const dl = el('dl', { class: 'facts', id: 'study-gci' });
      const add = (k: string, v: string, key: string) => dl.append(el('dt', { text: k }), el('dd', { 'data-key': key, text: v }));
      add('Departures with a GCI analysis', String(g.departures ?? 0), 'departures');
      add('Monotone with order p > 1', pct(g.shareMonotoneOrderAbove1, 1), 'shareMonotoneOrderAbove1');
      add('GCI fine, mean', pct(g.meanGciFine), 'meanGciFine');
      add('GCI fine, median', pct(g.medianGciFine), 'medianGciFine');
      add('Mean numerical error', g.meanNumericalErrorHours !== undefined ? `${g.meanNumericalErrorHours.toFixed(2)} h` : '–', 'meanNumericalErrorHours');
      add(`Mean V_t at P = ${num(st?.referenceFactor ?? 1, 2)}`, g.meanHours !== undefined ? `${g.meanHours.toFixed(1)} h` : '–', 'meanHours');
      if (g.cases) {
        const order = ['monotone', 'oscillatory', 'diverging', 'degenerate', 'no_route'];
        const rank = (k: string) => (order.indexOf(k) < 0 ? order.length : order.indexOf(k));
        const cases = Object.entries(g.cases).filter(([, v]) => v > 0).sort((a, b) => rank(a[0]) - rank(b[0]));
        add('Convergence', cases.map(([k, v]) => `${k.replace('_', ' ')} ${v}`).join(', ') || '–', 'cases');
      }
      add('Samples', `${int(st?.samplesPresent).toLocaleString('en-GB')} of ${int(st?.samplesExpected).toLocaleString('en-GB')}` +
        (int(st?.samplesFailed) ? ` (${int(st?.samplesFailed)} failed)` : ''), 'samples');
      children.push(el('h4', { text: running ? 'Grid convergence over departures (so far)' : 'Grid convergence over departures' }), dl);
    }
    const e = st?.errorBars;
    if (e && (e.departures ?? 0) > 0) {
      const dl = el('dl', { class: 'facts', id: 'study-error-bars' });
      const add = (k: string, v: string, key: string) => dl.append(el('dt', { text: k }), el('dd', { 'data-key': key, text: v }));
      const counts = (m?: Record<string, number>) =>
        Object.entries(m ?? {}).filter(([, v]) => v > 0).map(([k, v]) => `${k.replace(/_/g, ' ')} ${v}`).join(', ') || '–';
      const lsq = e.estimator !== 'gci3';
      add('Estimator', lsq ? 'least squares (Eça & Hoekstra)' : "Celik's three-grid GCI (paper)", 'estimator');
      add('Departures with a bar', `${e.departuresWithBar ?? 0} of ${e.departures ?? 0}`, 'departuresWithBar');
      add('U, median', `${pct(e.medianHalfWidthFraction)} of V_t (${num(e.medianHalfWidthHours, 2)} h)`, 'medianHalfWidthFraction');
      add('U, mean', `${pct(e.meanHalfWidthFraction)} of V_t (${num(e.meanHalfWidthHours, 2)} h)`, 'meanHalfWidthFraction');
      add('Classes', counts(e.classes), 'classes');
      if (lsq) add('Fits', counts(e.fits) + (e.fitsWeighted ? ` (${e.fitsWeighted} weighted)` : ''), 'fits');
      add(lsq ? 'Trusted (safety factor 1.25)' : 'Trusted (monotone, 0.5 ≤ p ≤ 4)',
        `${e.departuresTrusted ?? 0}: median U ${pct(e.trustedMedianHalfWidthFraction)}`, 'departuresTrusted');
      const none = Object.entries(e.samplesNoBar ?? {}).filter(([k, v]) => k !== 'none' && v > 0);
      add('Samples without a bar', none.length ? none.map(([k, v]) => `${k.replace(/_/g, ' ')} ${v}`).join(', ') : 'none', 'samplesNoBar');
      children.push(el('h4', { text: running ? 'Error bars over departures (so far)' : 'Error bars over departures' }), dl);
    }
    const ens = st?.ensemble;
    if (ens && (ens.departures ?? []).length) {
      // Departure planning: the ranking by P50 arrival and the budget, side by side.
      const byDeparture = new Map((ens.departures ?? []).map((d) => [d.departure ?? 0, d]));
      const h = (v: number | undefined) => num(v, 2);
      const rows = (ens.byP50 ?? []).slice(0, 10).map((index) => {
        const d = byDeparture.get(index);
        const a = d?.arrival;
        const b = d?.budget;
        return el('tr', { 'data-departure': index },
          el('td', { text: String(d?.rankP50 ?? '') }), el('td', { text: String(d?.rankP90 || '–') }),
          el('td', { text: utc(d?.departureTime) }), el('td', { text: `${a?.arrived ?? 0} of ${a?.members ?? 0}` }),
          el('td', { text: utc(a?.p50Eta) }), el('td', { text: utc(d?.p90Eta) }),
          el('td', { text: h(b?.numericalHours) }), el('td', { text: h(b?.performanceHours) }),
          el('td', { text: h(b?.weatherHours) }), el('td', { text: b?.dominant || '–' }));
      });
      const head = ['P50 rank', 'P90 rank', 'departure', 'arrived', 'P50 arrival', 'P90 arrival',
        'numerical ±h', 'performance ±h', 'weather ±h', 'dominant'];
      const sum = ens.summary;
      children.push(el('h4', { text: `Departure planning over ${(ens.members ?? []).length} members` }),
        el('p', { id: 'study-budget-verdict', text: sum?.verdict ?? '' }),
        el('div', { class: 'table-scroll' }, el('table', { class: 'data', id: 'study-ranking' },
          el('thead', {}, el('tr', {}, ...head.map((t) => el('th', { text: t })))), el('tbody', {}, ...rows))));
    }
    const factors = (st?.factors ?? []).filter((f) => (f.n ?? 0) > 0);
    if (factors.length) {
      const head = ['factor P', 'n', 'mean V_t, h', 'sd, h', 'min, h', 'max, h', 'V_t / V_t(ref)', 'sd', 'mean GCI', 'num. error, h'];
      const rows = factors.map((f) =>
        el('tr', { class: f.factor === st?.referenceFactor ? 'selected' : undefined, 'data-factor': f.factor },
          el('td', { text: num(f.factor, 2) }), el('td', { text: String(f.n ?? 0) }),
          el('td', { text: num(f.meanHours, 1) }), el('td', { text: num(f.sdHours, 2) }),
          el('td', { text: num(f.minHours, 1) }), el('td', { text: num(f.maxHours, 1) }),
          el('td', { text: num(f.nondimMean, 4) }), el('td', { text: num(f.nondimSd, 4) }),
          el('td', { text: pct(f.meanGciFine) }), el('td', { text: num(f.meanNumericalErrorHours, 2) })));
      children.push(el('h4', { text: 'By performance factor' }),
        el('div', { class: 'table-scroll factor-table' }, el('table', { class: 'data', id: 'study-factors' },
          el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))), el('tbody', {}, ...rows))));
    }

    const names = s.figures ?? [];
    if (names.length && int(p.done) > 0) {
      const slot = running ? Math.floor(Date.now() / FIGURE_REFRESH_MS) : 0;
      const key = `${s.id}|${state}|${slot}|${names.join(',')}`;
      if (!this.figs || this.figs.key !== key) {
        for (const u of this.objectUrls) URL.revokeObjectURL(u);
        this.objectUrls = [];
        const node = el('div', { class: 'figures', id: 'study-figures' });
        for (const name of names) {
          const base = `v1/studies/${encodeURIComponent(s.id)}/figures/${encodeURIComponent(name)}`;
          const fig = el('figure', { 'data-name': name }, el('div', { class: 'muted fig-loading', text: 'loading…' }),
            el('figcaption', {}, el('span', { text: FIGURE_TITLES[name] ?? name }),
              el('span', { class: 'fig-links' },
                el('a', { href: `${base}.svg`, target: '_blank', rel: 'noopener', class: 'fig-svg', text: 'SVG' }), ' · ',
                el('a', { href: `${base}.csv`, download: `${s.id.slice(0, 8)}-${name}.csv`, class: 'fig-csv', text: 'CSV' }))));
          node.append(fig);
          void this.figure(s.id, name, fig);
        }
        this.figs = { key, node };
      }
      children.push(el('h4', { text: running ? 'Figures (so far, refreshed every 15 s)' : 'Figures' }), this.figs.node);
    }
    box.dataset.state = state;
    box.dataset.id = s.id;
    box.replaceChildren(...children);
    // The list was read before this study: bring it up to date when its state has moved on.
    const row = this.root.querySelector(`#studies-table tr[data-id="${s.id}"]`) as HTMLElement | null;
    if (!row || row.dataset.state !== state) void this.list();
    if (running) {
      this.timer = window.setTimeout(() => {
        if (this.current === id && gen === this.generation) void this.show(id);
      }, POLL_MS);
    }
  }

  private async cancel(id: string): Promise<void> {
    if (this.cancelling) return;
    this.cancelling = true;
    const btn = this.root.querySelector('#study-cancel') as HTMLButtonElement | null;
    if (btn) {
      btn.disabled = true;
      btn.textContent = 'Cancelling…';
    }
    try {
      // A body (even "{}") so the POST carries a Content-Length.
      await api<Study>(`v1/studies/${encodeURIComponent(id)}:cancel`, { method: 'POST', json: {} });
      this.cancelError = '';
    } catch (e) {
      this.cancelError = `The server did not cancel the study: ${describe(e)}`;
    } finally {
      this.cancelling = false;
    }
    if (this.current === id) await this.show(id);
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

  private fieldError(field: string, message: string, inputs: string[] = []): void {
    const box = this.root.querySelector(`#st-${field}-err`);
    if (box) {
      box.textContent = message;
      box.classList.toggle('shown', !!message);
    }
    for (const i of inputs) this.root.querySelector(`#st-${i}`)?.classList.toggle('invalid', !!message);
  }

  /** Reads the form; returns the spec or the problems, field by field (the server's own rules). */
  private read(): { spec?: StudySpec; problems: FormProblems; departures: number; solves: number } {
    const problems: FormProblems = {};
    const a = placeById(this.$('#st-start').value);
    const b = placeById(this.$('#st-finish').value);
    if (!a || !b) problems.route = 'Choose a start and a finish.';
    else if (a.id === b.id) problems.route = 'The finish must not be the start: choose two different places.';

    const fromRaw = this.$('#st-from').value;
    const toRaw = this.$('#st-to').value;
    const from = localInputToIso(fromRaw);
    const to = localInputToIso(toRaw);
    const everyRaw = this.$('#st-every').value.trim();
    const every = Number(everyRaw);
    let departures = 0;
    if (!everyRaw || !Number.isFinite(every) || every <= 0) problems.every = 'Every must be a number of hours greater than 0.';
    if (!from || !to) problems.depart = `Enter ${!from && !to ? 'both departure bounds' : !from ? '"Depart from"' : '"Depart to"'} (UTC).`;
    else if (to < from) {
      problems.depart = `No departures: "Depart to" (${utc(to)}) is before "Depart from" (${utc(from)}).`;
    } else if (!problems.every) {
      departures = Math.floor((Date.parse(to) - Date.parse(from)) / 3.6e6 / every + 1e-9) + 1;
      if (departures > MAX_DEPARTURES) {
        problems.every = `That is ${departures.toLocaleString('en-GB')} departures; at most ${MAX_DEPARTURES.toLocaleString('en-GB')} are allowed: widen "every".`;
      }
    }

    const list = (s: string) => s.split(/[,;\s]+/).filter(Boolean).map(Number);
    const factorsRaw = this.$('#st-factors').value;
    const factors = list(factorsRaw);
    const badFactor = factorsRaw.split(/[,;\s]+/).filter(Boolean).find((t) => !(Number(t) > 0 && Number(t) <= 10));
    if (!factors.length) problems.factors = 'Enter one or more performance factors, e.g. 0.9, 1, 1.1.';
    else if (badFactor !== undefined) problems.factors = `Factor "${badFactor}" is not allowed: factors must be numbers greater than 0 (and at most 10).`;
    else if (factors.length > 1000) problems.factors = `${factors.length} factors; at most 1000 are allowed.`;
    else {
      const dup = factors.find((f, i) => factors.findIndex((g) => Math.abs(g - f) < 1e-9) !== i);
      if (dup !== undefined) problems.factors = `Factor ${dup} is given twice; give each factor once.`;
    }

    const ladderRaw = this.$('#st-ladder').value;
    const ladder = list(ladderRaw);
    const badSpacing = ladderRaw.split(/[,;\s]+/).filter(Boolean).find((t) => !(Number(t) > 0));
    if (badSpacing !== undefined) problems.ladder = `Spacing "${badSpacing}" is not allowed: every d_n must be a number of nm greater than 0.`;
    else if (ladder.length < 3 || ladder.length > 10) {
      problems.ladder = `The ladder has ${ladder.length} spacing${ladder.length === 1 ? '' : 's'}; it needs 3 to 10, finest first (e.g. 10, 15, 20).`;
    } else {
      for (let i = 1; i < ladder.length && !problems.ladder; i++) {
        if (!(ladder[i] > ladder[i - 1])) {
          problems.ladder = `The ladder must be strictly increasing, finest first: ${ladder[i]} nm follows ${ladder[i - 1]} nm.`;
        } else if (ladder[i] / ladder[i - 1] < MIN_LADDER_RATIO - 1e-12) {
          problems.ladder = `The ratio ${ladder[i]} / ${ladder[i - 1]} = ${(ladder[i] / ladder[i - 1]).toFixed(3)} is below 1.1: ` +
            'neighbouring grids are too alike for a grid convergence analysis.';
        }
      }
    }

    const datasetId = this.$<HTMLSelectElement>('#st-dataset').value;
    const polarId = this.$<HTMLSelectElement>('#st-polar').value;
    if (!datasetId) problems.dataset = this.listsLoaded ? 'Choose a dataset.' : 'Choose a dataset (the list has not loaded yet).';
    if (!polarId) problems.polar = 'Choose a polar.';

    const solves = departures * factors.length * ladder.length;
    if (Object.keys(problems).length) return { problems, departures, solves };
    return {
      problems, departures, solves,
      spec: {
        start: { lat: a!.lat, lon: a!.lon }, finish: { lat: b!.lat, lon: b!.lon }, departFrom: from!, departTo: to!,
        everyHours: every, factors, ladderNm: ladder, datasetId, polarId,
      },
    };
  }

  /** The planned work under the form, as the user types. */
  private plan(): void {
    const r = this.read();
    const f = this.$('#st-factors').value.split(/[,;\s]+/).filter(Boolean).length;
    const g = this.$('#st-ladder').value.split(/[,;\s]+/).filter(Boolean).length;
    this.$('#st-plan').textContent = r.departures > 0 && f > 0 && g > 0
      ? `${r.departures.toLocaleString('en-GB')} departure${r.departures === 1 ? '' : 's'} × ${f} factor${f === 1 ? '' : 's'} × ${g} grids = ` +
        `${r.solves.toLocaleString('en-GB')} solves`
      : '';
  }

  private async start(): Promise<void> {
    const { spec, problems } = this.read();
    const fields: Record<string, string[]> = {
      route: ['start', 'finish'], depart: ['from', 'to'], every: ['every'], ladder: ['ladder'],
      factors: ['factors'], dataset: ['dataset'], polar: ['polar'],
    };
    for (const [field, inputs] of Object.entries(fields)) this.fieldError(field, problems[field] ?? '', inputs);
    const err = this.$('#st-err');
    err.textContent = '';
    err.classList.add('hidden');
    const status = this.$('#st-status');
    const form = this.$('#study-form');
    if (!spec) {
      status.textContent = 'Not sent: correct the fields marked in red.';
      status.className = 'status error';
      form.dataset.state = 'refused';
      (this.root.querySelector('#study-form .invalid') as HTMLElement | null)?.focus();
      return;
    }
    const submit = this.$<HTMLButtonElement>('#st-submit');
    submit.disabled = true;
    status.textContent = 'Starting…';
    status.className = 'status busy';
    form.dataset.state = 'sending';
    try {
      const s = await api<Study>('v1/studies', { method: 'POST', json: spec });
      status.textContent = `Started study ${s.id.slice(0, 8)}…`;
      status.className = 'status ok';
      form.dataset.state = 'started';
      const target = `#/studies/${s.id}`;
      if (location.hash === target) void this.show(s.id);
      else location.hash = target;
    } catch (e) {
      status.textContent = '';
      status.className = 'status';
      form.dataset.state = 'server-refused';
      err.replaceChildren(
        el('div', { class: 'error-code', text: e instanceof ApiError ? `${e.code}${e.status ? ` (HTTP ${e.status})` : ''}` : 'ERROR' }),
        el('div', { id: 'st-err-message', text: e instanceof ApiError ? e.message : String(e) }));
      err.classList.remove('hidden');
    } finally {
      submit.disabled = false;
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

function schedule(spec: StudySpec | undefined): string {
  const a = utc(spec?.departFrom).replace(' UTC', '');
  const b = utc(spec?.departTo).replace(' UTC', '');
  const sameDay = a.slice(0, 10) === b.slice(0, 10);
  return `${a} → ${sameDay ? b.slice(11) : b}, every ${spec?.everyHours ?? 6} h`;
}

function factorList(f: number[] | undefined): string {
  if (!f?.length) return 'default (0.50 to 1.50)';
  if (f.length <= 6) return f.map((x) => num(x, 2)).join(', ');
  return `${f.length} from ${num(Math.min(...f), 2)} to ${num(Math.max(...f), 2)}`;
}

function progressBar(s: Study, big = false): HTMLElement {
  const p = s.progress ?? {};
  const total = int(p.total);
  const done = int(p.done);
  const f = total > 0 ? Math.min(1, done / total) : p.state === 'done' ? 1 : 0;
  const label = big ? `${(f * 100).toFixed(0)} % · ${done.toLocaleString('en-GB')} / ${total.toLocaleString('en-GB')}` : `${(f * 100).toFixed(0)} %`;
  return el('div', { class: `progress ${big ? 'big' : ''} state-${p.state ?? 'unknown'}`, role: 'progressbar',
    id: big ? 'study-progress-bar' : undefined,
    'aria-valuenow': Math.round(f * 100), 'aria-valuemin': 0, 'aria-valuemax': 100,
    'aria-valuetext': `${done} of ${total} solves` },
  el('div', { class: 'bar', style: `width:${(f * 100).toFixed(1)}%` }),
  el('span', { text: label }));
}
