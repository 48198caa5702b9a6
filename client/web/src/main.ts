// One page, three tabs by hash route: #/planner, #/runs[/ID], #/studies[/ID].
import 'leaflet/dist/leaflet.css';
import 'uplot/dist/uPlot.min.css';
import './style.css';
import { getToken, setToken } from './api';
import { Planner } from './planner';
import { resizePlots } from './plots';
import { RunsPage } from './runs';
import { StudiesPage } from './studies';

const planner = new Planner(document.getElementById('page-planner')!);
const runs = new RunsPage(document.getElementById('page-runs')!, (req) => {
  history.pushState(null, '', '#/planner');
  route();
  void planner.loadRequest(req);
});
const studies = new StudiesPage(document.getElementById('page-studies')!);
let plannerReady = false;

function route(): void {
  const [, tab = 'planner', id] = location.hash.replace(/^#/, '').split('/');
  const name = ['planner', 'runs', 'studies'].includes(tab) ? tab : 'planner';
  for (const t of ['planner', 'runs', 'studies']) {
    document.getElementById(`page-${t}`)!.classList.toggle('hidden', t !== name);
    document.querySelector(`nav a[data-tab=${t}]`)!.classList.toggle('active', t === name);
  }
  if (name !== 'studies') studies.hide();
  if (name === 'planner') {
    if (!plannerReady) {
      planner.init();
      plannerReady = true;
    }
    planner.onShow();
  } else if (name === 'runs') void runs.show(id ? decodeURIComponent(id) : undefined);
  else void studies.show(id ? decodeURIComponent(id) : undefined);
}

async function health(): Promise<void> {
  const h = document.getElementById('health')!;
  try {
    const r = await fetch('healthz', { cache: 'no-store' });
    const body = (await r.json().catch(() => ({}))) as { status?: string };
    h.textContent = body.status ?? `HTTP ${r.status}`;
    h.className = `health ${r.ok ? 'ok' : 'bad'}`;
  } catch {
    h.textContent = 'unreachable';
    h.className = 'health bad';
  }
}

document.getElementById('token-button')!.addEventListener('click', () => {
  const t = window.prompt('Bearer token (empty: none)', getToken());
  if (t !== null) setToken(t.trim());
});
window.addEventListener('hashchange', route);
window.addEventListener('resize', () => {
  window.clearTimeout((window as unknown as { _rz?: number })._rz);
  (window as unknown as { _rz?: number })._rz = window.setTimeout(resizePlots, 150);
});
route();
void health();
window.setInterval(() => void health(), 30000);
