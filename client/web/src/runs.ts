// The run log: every request the server received, newest first (GET v1/runs), and one run in
// full (GET v1/runs/{id}).
import { api, type ListRunsResponse, type Run } from './api';
import { describe } from './planner';
import { el, num, pct, utc } from './util';

const STATUS = ['', 'OK', 'INVALID_ARGUMENT', 'OUT_OF_RANGE', 'NOT_FOUND', 'RESOURCE_EXHAUSTED', 'DEADLINE_EXCEEDED',
  'CANCELLED', 'UNAUTHENTICATED', 'INTERNAL', 'UNAVAILABLE'];

export class RunsPage {
  readonly root: HTMLElement;
  private rows: Run[] = [];
  private next = '';
  private onOpenInPlanner: (req: Record<string, unknown>) => void;

  constructor(root: HTMLElement, onOpenInPlanner: (req: Record<string, unknown>) => void) {
    this.root = root;
    this.onOpenInPlanner = onOpenInPlanner;
    root.innerHTML = `
      <div class="page">
        <div class="page-head">
          <h2>Run log</h2>
          <form id="runs-filter" class="inline-form">
            <label>Status <select id="runs-status">${STATUS.map((s) => `<option value="${s}">${s || 'any'}</option>`).join('')}</select></label>
            <label>Route key <input id="runs-route" placeholder="-17.530,-149.830>-9.800,-139.030" size="32"></label>
            <label class="check"><input type="checkbox" id="runs-quiet" checked> hide successful reads (List…, Get…)</label>
            <button type="submit">Filter</button>
            <button type="button" id="runs-refresh" class="link">refresh</button>
          </form>
        </div>
        <div id="runs-error" class="error-box hidden" role="alert"></div>
        <div class="runs-layout">
          <div class="table-scroll"><table class="data clickable" id="runs-table"></table>
            <div class="more"><button type="button" id="runs-more" class="hidden">Load more</button>
            <span id="runs-count" class="muted"></span></div></div>
          <div id="run-detail" class="panel detail hidden"></div>
        </div>
      </div>`;
    root.querySelector('#runs-filter')!.addEventListener('submit', (e) => {
      e.preventDefault();
      void this.load(true);
    });
    root.querySelector('#runs-refresh')!.addEventListener('click', () => void this.load(true));
    root.querySelector('#runs-quiet')!.addEventListener('change', () => this.render());
    root.querySelector('#runs-more')!.addEventListener('click', () => void this.load(false));
  }

  async show(id?: string): Promise<void> {
    await this.load(true);
    if (id) await this.detail(id);
    else this.root.querySelector('#run-detail')!.classList.add('hidden');
  }

  private error(msg: string): void {
    const box = this.root.querySelector('#runs-error')!;
    box.textContent = msg;
    box.classList.toggle('hidden', !msg);
  }

  private async load(reset: boolean): Promise<void> {
    if (reset) {
      this.rows = [];
      this.next = '';
    }
    const q = new URLSearchParams({ pageSize: '50' });
    if (this.next) q.set('pageToken', this.next);
    const status = (this.root.querySelector('#runs-status') as HTMLSelectElement).value;
    const route = (this.root.querySelector('#runs-route') as HTMLInputElement).value.trim();
    if (status) q.set('statusCode', status);
    if (route) q.set('routeKey', route);
    try {
      const r = await api<ListRunsResponse>(`v1/runs?${q}`);
      this.rows.push(...(r.runs ?? []));
      this.next = r.nextPageToken ?? '';
      this.error('');
    } catch (e) {
      this.error(`Could not list runs: ${describe(e)}`);
    }
    this.render();
  }

  private render(): void {
    const t = this.root.querySelector('#runs-table') as HTMLTableElement;
    const head = ['received (UTC)', 'method', 'status', 'route', 'V_t h', 'GCI', 'convergence', 'dataset', 'polar', 'solve ms'];
    const tbody = el('tbody');
    const quiet = (this.root.querySelector('#runs-quiet') as HTMLInputElement).checked;
    const shown = this.rows.filter((r) => !quiet || r.statusCode !== 'OK' || !/^(List|Get)/.test(r.method ?? ''));
    for (const r of shown) {
      const tr = el('tr', { 'data-id': r.id },
        el('td', { text: (r.received ?? '').replace('T', ' ').slice(0, 19) }),
        el('td', { text: `${r.method ?? ''}${r.transport === 'grpc' ? ' (gRPC)' : ''}` }),
        el('td', {}, el('span', { class: `badge ${r.statusCode === 'OK' ? 'ok' : 'bad'}`, text: r.statusCode ?? '' })),
        el('td', { class: 'mono', text: r.routeKey ?? '' }),
        el('td', { text: num(r.voyageHours, 1) }),
        el('td', { text: r.gciFine !== undefined ? pct(r.gciFine) : '–' }),
        el('td', { text: r.convergence ?? '' }),
        el('td', { text: r.datasetId ?? '' }),
        el('td', { text: r.polarId ?? '' }),
        el('td', { text: num(r.solveMs, 1) }));
      tr.title = r.statusMessage ?? '';
      tr.addEventListener('click', () => {
        location.hash = `#/runs/${r.id}`;
      });
      tbody.append(tr);
    }
    t.replaceChildren(el('thead', {}, el('tr', {}, ...head.map((h) => el('th', { text: h })))), tbody);
    this.root.querySelector('#runs-more')!.classList.toggle('hidden', !this.next);
    if (!shown.length) tbody.append(el('tr', {}, el('td', { colspan: head.length, class: 'muted', text: this.rows.length ? 'Only successful reads here: untick "hide" to see them.' : 'No runs.' })));
    this.root.querySelector('#runs-count')!.textContent =
      `${shown.length} shown of ${this.rows.length} loaded${this.next ? ' (more on the server)' : ''}`;
  }

  private async detail(id: string): Promise<void> {
    const box = this.root.querySelector('#run-detail') as HTMLElement;
    box.classList.remove('hidden');
    box.replaceChildren(el('p', { class: 'muted', text: `Loading run ${id}…` }));
    let r: Run;
    try {
      r = await api<Run>(`v1/runs/${encodeURIComponent(id)}`);
    } catch (e) {
      box.replaceChildren(el('div', { class: 'error-box', text: `Run ${id}: ${describe(e)}` }));
      return;
    }
    const dl = el('dl', { class: 'facts' });
    const add = (k: string, v: string | undefined) => {
      if (v === undefined || v === '') return;
      dl.append(el('dt', { text: k }), el('dd', { text: v }));
    };
    add('id', r.id);
    add('method', `${r.method ?? ''} over ${r.transport ?? ''}`);
    add('status', `${r.statusCode ?? ''}${r.statusMessage ? `: ${r.statusMessage}` : ''}`);
    add('received', utc(r.received));
    add('started', r.started && utc(r.started));
    add('finished', r.finished && utc(r.finished));
    add('peer', r.peer);
    add('route', r.routeKey);
    add('voyage time', r.voyageHours !== undefined ? `${r.voyageHours.toFixed(2)} h` : undefined);
    add('GCI fine', r.gciFine !== undefined ? pct(r.gciFine, 3) : undefined);
    add('convergence', r.convergence);
    add('grids / arcs', r.grids ? `${r.grids} / ${Number(r.arcs ?? 0).toLocaleString('en')}` : undefined);
    add('solve', r.solveMs !== undefined ? `${r.solveMs.toFixed(1)} ms` : undefined);
    add('dataset', r.datasetId);
    add('dataset SHA-256', r.datasetSha256);
    add('polar', r.polarId);
    add('polar SHA-256', r.polarSha256);
    add('server', r.serverVersion);
    const children: Node[] = [el('h3', { text: 'Run' }), dl];
    if (r.requestJson) {
      let pretty = r.requestJson;
      let parsed: Record<string, unknown> | null = null;
      try {
        parsed = JSON.parse(r.requestJson);
        pretty = JSON.stringify(parsed, null, 2);
      } catch {
        /* kept as received */
      }
      children.push(el('h4', { text: 'Request as received' }), el('pre', { class: 'json', text: pretty }));
      if (parsed && (r.method === 'SolveRoute' || r.method === 'SolveEnsemble')) {
        const b = el('button', { type: 'button', class: 'primary', text: 'Open in the planner' });
        b.addEventListener('click', () => this.onOpenInPlanner(parsed!));
        children.push(b);
      }
    }
    box.replaceChildren(...children);
  }
}
