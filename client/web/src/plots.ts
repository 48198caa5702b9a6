// Plots with uPlot: the convergence plot (V_t on every grid of the ladder against d_n, the
// estimator's extrapolated value at d_n = 0 and its error bar on the fine grid, with a caption
// that names the estimator and the fit) and speeds/wind along the route.
import uPlot from 'uplot';
import type { ErrorBar, GridResult, Waypoint } from './api';
import { hoursBetween } from './util';

const plots = new Map<HTMLElement, uPlot>();

function mount(target: HTMLElement, opts: uPlot.Options, data: uPlot.AlignedData): uPlot {
  plots.get(target)?.destroy();
  target.replaceChildren();
  const u = new uPlot(opts, data, target);
  plots.set(target, u);
  return u;
}

function widthOf(target: HTMLElement): number {
  return Math.max(260, Math.floor(target.clientWidth || target.parentElement?.clientWidth || 420) - 4);
}

export function clearPlot(target: HTMLElement, message: string): void {
  plots.get(target)?.destroy();
  plots.delete(target);
  target.replaceChildren();
  const p = document.createElement('p');
  p.className = 'muted';
  p.textContent = message;
  target.append(p);
}

/** V_t on every grid against d_n, with the estimator's extrapolated value at d_n = 0 and its bar at V1. */
export function convergencePlot(target: HTMLElement, eb: ErrorBar): boolean {
  const grids = (eb.grids ?? []).filter((g) => g.dnNm !== undefined);
  const solved = grids.filter((g) => g.voyageHours !== undefined);
  if (!solved.length) {
    clearPlot(target, 'No grid found a route: nothing to plot.');
    return false;
  }
  const sorted = [...grids].sort((a, b) => (a.dnNm ?? 0) - (b.dnNm ?? 0));
  const ext = eb.extrapolatedHours;
  const xs: number[] = [0, ...sorted.map((g) => g.dnNm ?? 0)];
  const vt: (number | null)[] = [null, ...sorted.map((g) => g.voyageHours ?? null)];
  const fine = sorted[0];
  const extLine: (number | null)[] = xs.map((_, i) => (i === 0 ? ext ?? null : i === 1 ? fine.voyageHours ?? null : null));
  const extPt: (number | null)[] = xs.map((_, i) => (i === 0 ? ext ?? null : null));
  const hw = eb.halfWidthHours;
  const all = [...vt, ...extPt].filter((v): v is number => v !== null);
  if (hw !== undefined && fine.voyageHours !== undefined) all.push(fine.voyageHours - hw, fine.voyageHours + hw);
  const lo = Math.min(...all);
  const hi = Math.max(...all);
  const pad = Math.max(0.5, (hi - lo) * 0.15);
  const errorBarHook = (u: uPlot) => {
    if (hw === undefined || fine.voyageHours === undefined || fine.dnNm === undefined) return;
    const ctx = u.ctx;
    const x = u.valToPos(fine.dnNm, 'x', true);
    const y0 = u.valToPos(fine.voyageHours - hw, 'y', true);
    const y1 = u.valToPos(fine.voyageHours + hw, 'y', true);
    const cap = 6 * devicePixelRatio;
    ctx.save();
    ctx.strokeStyle = '#c0392b';
    ctx.lineWidth = 2 * devicePixelRatio;
    ctx.beginPath();
    ctx.moveTo(x, y0);
    ctx.lineTo(x, y1);
    ctx.moveTo(x - cap, y0);
    ctx.lineTo(x + cap, y0);
    ctx.moveTo(x - cap, y1);
    ctx.lineTo(x + cap, y1);
    ctx.stroke();
    ctx.restore();
  };
  mount(
    target,
    {
      width: widthOf(target),
      height: 240,
      cursor: { drag: { x: false, y: false } },
      legend: { live: false },
      scales: {
        x: { time: false, range: [0, Math.max(...xs) * 1.08] },
        y: { range: [lo - pad, hi + pad] },
      },
      axes: [
        { label: 'd_n, nm', size: 42 },
        { label: 'V_t, h', size: 58, values: (_u, vals) => vals.map((v) => v.toFixed(1)) },
      ],
      series: [
        { label: 'd_n (nm)' },
        {
          label: 'V_t (h)', stroke: '#2c6fbb', width: 2,
          points: { show: true, size: 9, fill: '#2c6fbb' }, spanGaps: true,
          value: (_u, v) => (v === null ? '–' : v.toFixed(2)),
        },
        {
          label: 'to the extrapolation', stroke: '#888', width: 1.5, dash: [5, 4], spanGaps: false,
          points: { show: false }, value: (_u, v) => (v === null ? '–' : v.toFixed(2)),
        },
        {
          label: 'extrapolated at d_n = 0 (h)', stroke: '#c0392b', width: 0,
          points: { show: true, size: 11, fill: '#fff', stroke: '#c0392b', width: 2 },
          value: (_u, v) => (v === null ? '–' : v.toFixed(2)),
        },
      ],
      hooks: { draw: [errorBarHook] },
    },
    [xs, vt, extLine, extPt],
  );
  target.dataset.grids = String(sorted.length);
  target.dataset.solvedGrids = String(solved.length);
  target.append(convergenceCaption(eb, sorted));
  return true;
}

/** The estimator and its fit in words, and every grid's V_t: what the plot draws. */
export function convergenceCaption(eb: ErrorBar, sorted: GridResult[]): HTMLElement {
  const p = document.createElement('p');
  p.className = 'muted small plot-caption';
  p.id = 'conv-caption';
  const parts: string[] = [];
  if (eb.estimator === 'gci3') {
    parts.push("Celik's three-grid GCI");
    if (eb.order !== undefined) parts.push(`observed order ${eb.order.toFixed(2)}`);
  } else {
    parts.push(`least squares (Eça & Hoekstra) over ${sorted.length} grids`);
    if (eb.fit) {
      const order = eb.fitOrder !== undefined ? `, order ${eb.fitOrder.toFixed(2)}` : '';
      parts.push(`${eb.fit} fit${eb.fitWeighted ? ' (weighted)' : ''}${order}`);
    } else {
      parts.push('no fit');
    }
    if (eb.safetyFactor !== undefined) parts.push(`safety factor ${eb.safetyFactor}`);
  }
  parts.push(eb.halfWidthHours !== undefined ? `U = ±${eb.halfWidthHours.toFixed(2)} h` : 'no error bar');
  const grids = sorted
    .map((g) => `${(g.dnNm ?? 0).toFixed(2)} nm: ${g.voyageHours !== undefined ? g.voyageHours.toFixed(2) + ' h' : 'no route'}`)
    .join(' · ');
  p.textContent = `${parts.join(' · ')}. Grids: ${grids}`;
  p.dataset.estimator = eb.estimator ?? '';
  p.dataset.fit = eb.fit ?? '';
  return p;
}

/** SOG, STW and TWS against hours since departure. */
export function alongRoutePlot(target: HTMLElement, wps: Waypoint[]): void {
  if (wps.length < 2) {
    clearPlot(target, 'No route.');
    return;
  }
  const t0 = wps[0].time;
  const xs = wps.map((w) => hoursBetween(t0, w.time));
  const v = (k: keyof Waypoint) => wps.map((w) => (typeof w[k] === 'number' ? (w[k] as number) : null));
  mount(
    target,
    {
      width: widthOf(target),
      height: 240,
      legend: { live: false },
      scales: { x: { time: false }, kn: {} },
      axes: [{ label: 'hours after departure', size: 42 }, { scale: 'kn', label: 'kn', size: 44 }],
      series: [
        { label: 'h' , value: (_u, x) => (x === null ? '–' : x.toFixed(1)) },
        { label: 'SOG kn', stroke: '#2c6fbb', width: 2, scale: 'kn', value: (_u, x) => (x === null ? '–' : x.toFixed(2)) },
        { label: 'STW kn', stroke: '#1a9850', width: 1.5, dash: [4, 3], scale: 'kn', value: (_u, x) => (x === null ? '–' : x.toFixed(2)) },
        { label: 'TWS kn', stroke: '#e67e22', width: 1.5, scale: 'kn', value: (_u, x) => (x === null ? '–' : x.toFixed(1)) },
      ],
    },
    [xs, v('sogKn'), v('stwKn'), v('twsKn')],
  );
}

export function resizePlots(): void {
  for (const [target, u] of plots) {
    if (!target.isConnected) continue;
    u.setSize({ width: widthOf(target), height: u.height });
  }
}

/**
 * The arrival histogram of an ensemble: the arrived members' voyage times in bins (SVG bars, each
 * with its count in data-count) and the answer's P10, P50 and P90 as vertical lines (a percentile
 * the answer does not give, because it needs a member that did not arrive, is named as not
 * reached). Returns the total count in the bars.
 */
export function arrivalHistogram(target: HTMLElement, hours: number[],
  pcts: { p10?: number; p50?: number; p90?: number }): number {
  plots.get(target)?.destroy();
  plots.delete(target);
  target.replaceChildren();
  if (!hours.length) {
    clearPlot(target, 'No member arrived: nothing to plot.');
    target.dataset.total = '0';
    return 0;
  }
  const marks: [string, number][] = [];
  for (const [n, v] of [['P10', pcts.p10], ['P50', pcts.p50], ['P90', pcts.p90]] as [string, number | undefined][]) {
    if (v !== undefined) marks.push([n, v]);
  }
  const values = [...hours, ...marks.map((m) => m[1])];
  let lo = Math.min(...values);
  let hi = Math.max(...values);
  if (hi - lo < 1e-9) {
    lo -= 0.5;
    hi += 0.5;
  }
  // Sturges' rule, at most 20 bins; the last bin holds its right edge.
  const bins = Math.min(20, Math.max(1, Math.ceil(Math.log2(hours.length)) + 1));
  const width = (hi - lo) / bins;
  const counts = new Array<number>(bins).fill(0);
  for (const h of hours) counts[Math.min(bins - 1, Math.max(0, Math.floor((h - lo) / width)))]++;
  const W = 480;
  const H = 200;
  const left = 34;
  const right = 12;
  const top = 36;
  const bottom = 34;
  const x = (h: number) => left + ((h - lo) / (hi - lo)) * (W - left - right);
  const maxC = Math.max(...counts);
  const y = (c: number) => H - bottom - (c / maxC) * (H - top - bottom);
  const ns = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(ns, 'svg');
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
  svg.setAttribute('role', 'img');
  svg.setAttribute('aria-label', 'Arrival histogram: members by voyage time, hours');
  const add = (tag: string, attrs: Record<string, string | number>, text?: string) => {
    const e = document.createElementNS(ns, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (text !== undefined) e.textContent = text;
    svg.append(e);
    return e;
  };
  add('line', { x1: left, y1: H - bottom, x2: W - right, y2: H - bottom, stroke: '#888' });
  counts.forEach((c, i) => {
    const a = lo + i * width;
    const r = add('rect', {
      class: 'hist-bar', x: x(a) + 1, y: y(c), width: Math.max(1, x(a + width) - x(a) - 2), height: H - bottom - y(c),
      'data-count': c, 'data-from': a.toFixed(4), 'data-to': (a + width).toFixed(4),
    });
    const t = document.createElementNS(ns, 'title');
    t.textContent = `${c} member${c === 1 ? '' : 's'}: ${a.toFixed(2)} to ${(a + width).toFixed(2)} h`;
    r.append(t);
    if (c) add('text', { x: (x(a) + x(a + width)) / 2, y: y(c) - 3, 'text-anchor': 'middle' }, String(c));
  });
  for (const [name, v] of marks) {
    add('line', { class: 'hist-pct', 'data-p': name, 'data-hours': String(v), x1: x(v), x2: x(v), y1: name === 'P50' ? 14 : 25, y2: H - bottom });
    add('text', { x: x(v), y: name === 'P50' ? 11 : 22, 'text-anchor': 'middle' }, name);
  }
  for (const v of [lo, (lo + hi) / 2, hi]) add('text', { x: x(v), y: H - bottom + 14, 'text-anchor': 'middle' }, v.toFixed(1));
  add('text', { x: (left + W - right) / 2, y: H - 4, 'text-anchor': 'middle' }, 'voyage time, h');
  add('text', { x: 4, y: 11 }, 'members');
  target.append(svg);
  const missing = (['P10', 'P50', 'P90'] as const).filter((n) => !marks.some((m) => m[0] === n));
  const cap = document.createElement('p');
  cap.className = 'muted small plot-caption';
  cap.id = 'hist-caption';
  cap.textContent = `${hours.length} arrived member${hours.length === 1 ? '' : 's'} in ${bins} bin${bins === 1 ? '' : 's'} of ${width.toFixed(2)} h` +
    marks.map(([n, v]) => ` · ${n} ${v.toFixed(2)} h`).join('') +
    (missing.length ? ` · ${missing.join(', ')} not reached (they need a member that did not arrive)` : '');
  target.append(cap);
  const total = counts.reduce((a, b) => a + b, 0);
  target.dataset.total = String(total);
  target.dataset.bins = String(bins);
  return total;
}
