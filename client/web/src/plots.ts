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
