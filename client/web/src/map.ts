// The chart: Leaflet without tiles (none is reachable). The sea is the container's background
// colour, land is the server's GSHHG polygons for the visible box (GET v1/land), and on top the
// isochrones, the wind arrows, the route coloured by boat speed (its departure and arrival legs
// dashed in violet), the via points (the user's, numbered; as sailed; the router's own turning
// points) and the two ends. For an ensemble: every member's route (thin, coloured by its voyage
// time), the control and the median member drawn over them, and the corridor polygon.
import L from 'leaflet';
import { api, ApiError, type EnsembleMemberRoute, type Isochrone, type LandReport, type LatLon, type Passage, type WindField, type Waypoint } from './api';
import { fmtLatLon, num, ramp, utc } from './util';

type Feature = {
  type: 'Feature';
  geometry: { type: string; coordinates: number[][][] | number[][][][] };
  properties?: Record<string, unknown>;
};
type FeatureCollection = { type: 'FeatureCollection'; features: Feature[] };

export type SpeedKey = 'sogKn' | 'stwKn';

/** Shifts lon by whole turns to lie within 180 degrees of ref. */
function near(lon: number, ref: number): number {
  let x = lon;
  while (x - ref > 180) x -= 360;
  while (ref - x > 180) x += 360;
  return x;
}

export function landResolution(zoom: number): 'c' | 'l' | 'i' {
  if (zoom <= 4) return 'c';
  if (zoom <= 6) return 'l';
  return 'i';
}

export class WxMap {
  readonly map: L.Map;
  private land = L.layerGroup();
  private iso = L.layerGroup();
  private wind = L.layerGroup();
  private route = L.layerGroup();
  private ends = L.layerGroup();
  private vias = L.layerGroup();
  private passage = L.layerGroup();
  private ensemble = L.layerGroup();
  private ensembleLegend: HTMLDivElement;
  private notice: HTMLDivElement;
  private legend: HTMLDivElement;
  private windLegend: HTMLDivElement;
  private landCache = new Map<string, FeatureCollection>();
  private landKey = '';
  private landTimer: number | undefined;
  private landSeq = 0;
  private waypoints: Waypoint[] = [];
  /** A click on the chart; `modified` when Shift was held (adds a via point). */
  onClick: ((lat: number, lon: number, modified: boolean) => void) | null = null;
  /** The last land request's outcome, for the page and the test. */
  landState: 'idle' | 'loading' | 'ok' | 'error' = 'idle';

  constructor(container: HTMLElement) {
    this.map = L.map(container, {
      center: [-14.5, -145],
      zoom: 5,
      minZoom: 2,
      maxZoom: 12,
      worldCopyJump: false,
      attributionControl: true,
      zoomSnap: 0.5,
    });
    this.map.attributionControl.setPrefix('Leaflet');
    this.map.attributionControl.addAttribution('Coastlines: GSHHG (LGPL)');
    for (const [name, z] of [['land', 300], ['iso', 420], ['wind', 440], ['route', 460], ['ends', 480]] as const) {
      const p = this.map.createPane(name);
      p.style.zIndex = String(z);
      if (name === 'wind') p.style.pointerEvents = 'none';
    }
    this.land.addTo(this.map);
    this.iso.addTo(this.map);
    this.wind.addTo(this.map);
    this.route.addTo(this.map);
    this.ends.addTo(this.map);
    this.vias.addTo(this.map);
    this.passage.addTo(this.map);
    this.ensemble.addTo(this.map);
    L.control.scale({ imperial: true, metric: false, position: 'bottomleft' }).addTo(this.map);

    const info = new L.Control({ position: 'topright' });
    this.notice = L.DomUtil.create('div', 'map-notice') as HTMLDivElement;
    this.notice.id = 'map-notice';
    info.onAdd = () => this.notice;
    info.addTo(this.map);

    const leg = new L.Control({ position: 'bottomright' });
    this.legend = L.DomUtil.create('div', 'map-legend hidden') as HTMLDivElement;
    this.legend.id = 'speed-legend';
    leg.onAdd = () => this.legend;
    leg.addTo(this.map);

    const wleg = new L.Control({ position: 'bottomright' });
    this.windLegend = L.DomUtil.create('div', 'map-legend hidden') as HTMLDivElement;
    this.windLegend.id = 'wind-legend';
    wleg.onAdd = () => this.windLegend;
    wleg.addTo(this.map);

    const eleg = new L.Control({ position: 'bottomright' });
    this.ensembleLegend = L.DomUtil.create('div', 'map-legend hidden') as HTMLDivElement;
    this.ensembleLegend.id = 'ensemble-legend';
    eleg.onAdd = () => this.ensembleLegend;
    eleg.addTo(this.map);

    const cursor = new L.Control({ position: 'bottomleft' });
    const pos = L.DomUtil.create('div', 'map-cursor hidden');
    cursor.onAdd = () => pos;
    cursor.addTo(this.map);
    this.map.on('mousemove', (e: L.LeafletMouseEvent) => {
      pos.textContent = fmtLatLon(e.latlng.lat, e.latlng.lng, 2);
      pos.classList.remove('hidden');
    });

    this.map.on('click', (e: L.LeafletMouseEvent) => {
      const lon = ((((e.latlng.lng + 180) % 360) + 360) % 360) - 180;
      this.onClick?.(+e.latlng.lat.toFixed(4), +lon.toFixed(4), !!e.originalEvent?.shiftKey);
    });
    this.map.on('moveend', () => this.scheduleLand());
    this.scheduleLand();
  }

  /** W,S,E,N of the view (longitudes from -180, E may pass 180 when the view crosses it). */
  bbox(pad = 0): [number, number, number, number] {
    const b = this.map.getBounds().pad(pad);
    let w = b.getWest();
    let e = b.getEast();
    const s = Math.max(-90, b.getSouth());
    const n = Math.min(90, b.getNorth());
    if (e - w >= 360) {
      w = -180;
      e = 180;
    } else {
      const shift = Math.floor((w + 180) / 360) * 360;
      w -= shift;
      e -= shift;
    }
    return [w, s, e, n];
  }

  private setNotice(text: string, kind: 'info' | 'error' | '' = 'info'): void {
    this.notice.textContent = text;
    this.notice.className = `map-notice ${kind}${text ? '' : ' hidden'}`;
  }

  private scheduleLand(): void {
    window.clearTimeout(this.landTimer);
    this.landTimer = window.setTimeout(() => void this.loadLand(), 150);
  }

  private async loadLand(): Promise<void> {
    const res = landResolution(this.map.getZoom());
    const cell = res === 'c' ? 10 : res === 'l' ? 4 : 2; // round the box outward: fewer requests
    const [w0, s0, e0, n0] = this.bbox(0.1);
    const w = Math.floor(w0 / cell) * cell;
    const e = Math.ceil(e0 / cell) * cell;
    const s = Math.max(-90, Math.floor(s0 / cell) * cell);
    const n = Math.min(90, Math.ceil(n0 / cell) * cell);
    const key = `${w},${s},${e},${n}&resolution=${res}`;
    if (key === this.landKey && this.landState === 'ok') return;
    const seq = ++this.landSeq;
    let fc = this.landCache.get(key);
    if (!fc) {
      this.landState = 'loading';
      try {
        fc = await api<FeatureCollection>(`v1/land?bbox=${key}`);
      } catch (e) {
        if (seq !== this.landSeq) return;
        this.landState = 'error';
        const err = e as ApiError;
        this.setNotice(
          err instanceof ApiError && err.status === 404
            ? `Coastlines unavailable: this server has no v1/land (${err.message})`
            : `Coastlines failed: ${err instanceof ApiError ? err.describe() : String(e)}`,
          'error',
        );
        return;
      }
      this.landCache.set(key, fc);
      if (this.landCache.size > 24) this.landCache.delete(this.landCache.keys().next().value!);
    }
    if (seq !== this.landSeq) return;
    this.landKey = key;
    this.drawLand(fc);
    this.landState = 'ok';
    this.setNotice('', '');
    this.map.getContainer().dataset.landResolution = res;
    this.map.getContainer().dataset.landFeatures = String(fc.features?.length ?? 0);
  }

  private drawLand(fc: FeatureCollection): void {
    this.land.clearLayers();
    const ref = this.map.getCenter().lng;
    const polys: L.LatLngExpression[][][] = [];
    for (const f of fc.features ?? []) {
      const g = f.geometry;
      if (!g) continue;
      const list = (g.type === 'Polygon' ? [g.coordinates] : g.type === 'MultiPolygon' ? g.coordinates : []) as number[][][][];
      for (const rings of list) {
        if (!rings.length || !rings[0].length) continue;
        const shift = near(rings[0][0][0], ref) - rings[0][0][0];
        polys.push(rings.map((ring) => ring.map(([lon, lat]) => [lat, lon + shift] as L.LatLngTuple)));
      }
    }
    if (polys.length) {
      L.polygon(polys as L.LatLngExpression[][][], {
        pane: 'land',
        className: 'wx-land',
        color: '#8a7b5c',
        weight: 0.8,
        fillColor: '#e9e1c9',
        fillOpacity: 1,
        interactive: false,
        smoothFactor: 0.5,
      }).addTo(this.land);
    }
  }

  setEnds(start: { lat: number; lon: number } | null, finish: { lat: number; lon: number } | null): void {
    this.ends.clearLayers();
    const ref = start?.lon ?? finish?.lon ?? this.map.getCenter().lng;
    const mk = (p: { lat: number; lon: number }, cls: string, label: string, color: string) =>
      L.circleMarker([p.lat, near(p.lon, ref)], {
        pane: 'ends', radius: 7, color: '#fff', weight: 2, fillColor: color, fillOpacity: 1, className: cls,
      })
        .bindTooltip(`${label}: ${fmtLatLon(p.lat, p.lon)}`, { direction: 'top', offset: [0, -6] })
        .addTo(this.ends);
    if (start) mk(start, 'wx-start', 'Start', '#1a9850');
    if (finish) mk(finish, 'wx-finish', 'Finish', '#d73027');
  }

  /** The user's via points, numbered in sailing order (before and after solving). */
  setVia(points: { lat: number; lon: number }[], ref?: number): void {
    this.vias.clearLayers();
    const r = ref ?? points[0]?.lon ?? this.map.getCenter().lng;
    points.forEach((p, i) => {
      L.marker([p.lat, near(p.lon, r)], {
        pane: 'ends',
        keyboard: false,
        icon: L.divIcon({ className: 'wx-via', html: `<span>${i + 1}</span>`, iconSize: [18, 18], iconAnchor: [9, 9] }),
      })
        .bindTooltip(`Via ${i + 1}: ${fmtLatLon(p.lat, p.lon)}`, { direction: 'top', offset: [0, -8] })
        .addTo(this.vias);
    });
    this.map.getContainer().dataset.via = String(points.length);
  }

  /**
   * What the router says about the passage: the via points as sailed (a ring where each was
   * moved to), the router's own turning points round land (spine, diamonds) and the departure
   * and arrival legs as whole paths (violet, dashed; their segments are drawn by showRoute too).
   */
  showPassage(p: Passage | undefined, ref: number): void {
    this.passage.clearLayers();
    const c = this.map.getContainer().dataset;
    const ll = (q: LatLon): L.LatLngTuple => [q.lat ?? 0, near(q.lon ?? 0, ref)];
    (p?.via ?? []).forEach((q, i) =>
      L.circleMarker(ll(q), { pane: 'ends', radius: 9, color: '#7b2cbf', weight: 2, fill: false, className: 'wx-via-sailed' })
        .bindTooltip(`Via ${i + 1} as sailed: ${fmtLatLon(q.lat ?? 0, q.lon ?? 0)}`)
        .addTo(this.passage));
    (p?.spine ?? []).forEach((q, i) =>
      L.marker(ll(q), {
        pane: 'ends', keyboard: false,
        icon: L.divIcon({ className: 'wx-spine', html: '', iconSize: [10, 10], iconAnchor: [5, 5] }),
      })
        .bindTooltip(`Turning point ${i + 1} (the router's, round land): ${fmtLatLon(q.lat ?? 0, q.lon ?? 0)}`)
        .addTo(this.passage));
    for (const [leg, cls, label] of [[p?.departureLeg, 'wx-departure-leg', 'Departure leg'], [p?.arrivalLeg, 'wx-arrival-leg', 'Arrival leg']] as const) {
      const pts = (leg?.points ?? []).map(ll);
      if (pts.length < 2) continue;
      const line = L.polyline(pts, {
        pane: 'route', color: '#7b2cbf', weight: 2, opacity: 0.9, dashArray: '2 5', className: cls, smoothFactor: 0,
      })
        .bindTooltip(`${label}: ${num(leg?.distanceNm, 1)} nm, ${num(leg?.hours, 1)} h`, { sticky: true })
        .addTo(this.passage);
      line.getElement()?.setAttribute('data-points', String(pts.length));
    }
    c.passageVia = String(p?.via?.length ?? 0);
    c.passageSpine = String(p?.spine?.length ?? 0);
  }

  /**
   * The route, one segment per leg over a dark full-length path: lattice segments coloured by
   * speed, departure and arrival leg segments (a waypoint's part; a segment is the part of the
   * waypoint it leaves) dashed in violet.
   */
  showRoute(waypoints: Waypoint[], key: SpeedKey, land?: LandReport): void {
    this.waypoints = waypoints;
    this.route.clearLayers();
    if (waypoints.length < 2) {
      this.legend.classList.add('hidden');
      return;
    }
    const pts: L.LatLngTuple[] = [];
    let prev = waypoints[0].lon;
    for (const w of waypoints) {
      prev = near(w.lon, prev);
      pts.push([w.lat, prev]);
    }
    const path = L.polyline(pts, {
      pane: 'route', color: '#14202b', weight: 8, opacity: 0.55, smoothFactor: 0, className: 'wx-route',
      interactive: false,
    }).addTo(this.route);
    path.getElement()?.setAttribute('data-points', String(pts.length));

    const speeds = waypoints.slice(0, -1).map((w) => w[key]).filter((v): v is number => v !== undefined);
    const lo = speeds.length ? Math.floor(Math.min(...speeds)) : 0;
    const hi = speeds.length ? Math.max(lo + 1, Math.ceil(Math.max(...speeds))) : 1;
    for (let i = 0; i + 1 < waypoints.length; i++) {
      const w = waypoints[i];
      const v = w[key];
      const harbour = w.part === 'departure_leg' || w.part === 'arrival_leg';
      const color = v === undefined ? '#888' : ramp((v - lo) / (hi - lo));
      const style: L.PolylineOptions = harbour
        ? { pane: 'route', color, weight: 5, opacity: 1, dashArray: '7 5', className: `wx-harbour-leg ${w.part}` }
        : { pane: 'route', color, weight: 5, opacity: 1, className: 'wx-leg' };
      L.polyline([pts[i], pts[i + 1]], style)
        .bindTooltip(
          `<b>${utc(w.time)}</b>${harbour ? ` · ${w.part === 'departure_leg' ? 'departure' : 'arrival'} leg` : ''}<br>SOG ${num(w.sogKn)} kn · STW ${num(w.stwKn)} kn<br>` +
            `heading ${num(w.headingDeg, 0)}° · COG ${num(w.cogDeg, 0)}°<br>` +
            `TWS ${num(w.twsKn)} kn from ${num(w.twdDeg, 0)}° · TWA ${num(w.twaDeg, 0)}°` +
            (w.hsM !== undefined ? `<br>Hs ${num(w.hsM)} m` : ''),
          { sticky: true },
        )
        .addTo(this.route);
    }
    for (const [m, label] of [[land?.startMoved, 'start'], [land?.finishMoved, 'finish']] as const) {
      if (!m?.from || !m.to) continue;
      const a: L.LatLngTuple = [m.from.lat ?? 0, near(m.from.lon ?? 0, pts[0][1])];
      const b: L.LatLngTuple = [m.to.lat ?? 0, near(m.to.lon ?? 0, pts[0][1])];
      L.polyline([a, b], { pane: 'route', color: '#444', weight: 1.5, dashArray: '3 3' })
        .bindTooltip(`${label} moved ${m.reason === 'enclosed_water' ? 'out of enclosed water' : 'off land'} ${num(m.distanceNm, 2)} nm to the nearest connected water`)
        .addTo(this.route);
    }
    this.legend.classList.remove('hidden');
    const stops = Array.from({ length: 6 }, (_, i) => ramp(i / 5)).join(',');
    this.legend.innerHTML =
      `<div class="legend-title">Boat speed (${key === 'sogKn' ? 'SOG' : 'STW'}), kn</div>` +
      `<div class="legend-bar" style="background:linear-gradient(to right,${stops})"></div>` +
      `<div class="legend-scale"><span>${lo}</span><span>${((lo + hi) / 2).toFixed(1)}</span><span>${hi}</span></div>` +
      (waypoints.some((w) => w.part === 'departure_leg' || w.part === 'arrival_leg')
        ? '<div class="legend-note"><span class="legend-dash"></span> departure / arrival legs (water path to and from the lattice)</div>'
        : '');
  }

  recolour(key: SpeedKey, land?: LandReport): void {
    if (this.waypoints.length) this.showRoute(this.waypoints, key, land);
  }

  fitRoute(): void {
    const layers: L.Layer[] = [];
    this.route.eachLayer((l) => layers.push(l));
    this.ends.eachLayer((l) => layers.push(l));
    this.vias.eachLayer((l) => layers.push(l));
    const group = L.featureGroup(layers);
    const b = group.getBounds();
    if (b.isValid()) this.map.fitBounds(b, { padding: [40, 40], maxZoom: 9 });
  }

  /**
   * Isochrones as dashed lines labelled in hours. Points come one per lattice column in column
   * order; where neighbouring columns reached places far apart (more than 4 d_n: land or the
   * lattice's edge between them) the line is broken rather than drawn straight across.
   * Lines after the ETA are drawn fainter.
   */
  showIsochrones(list: Isochrone[], dnNm = 10, voyageHours?: number): number {
    this.iso.clearLayers();
    const ref = this.waypoints[0]?.lon ?? this.map.getCenter().lng;
    const maxGapNm = 4 * Math.max(1, dnNm);
    const n = list.length;
    let drawn = 0;
    list.forEach((c, i) => {
      const pts = (c.points ?? []).map((p) => [p.lat ?? 0, near(p.lon ?? 0, ref)] as L.LatLngTuple);
      const parts: L.LatLngTuple[][] = [];
      let cur: L.LatLngTuple[] = [];
      for (const p of pts) {
        const q = cur[cur.length - 1];
        if (q) {
          const dLat = p[0] - q[0];
          const dLon = (p[1] - q[1]) * Math.cos((q[0] * Math.PI) / 180);
          if (Math.hypot(dLat, dLon) * 60 > maxGapNm) {
            if (cur.length >= 2) parts.push(cur);
            cur = [];
          }
        }
        cur.push(p);
      }
      if (cur.length >= 2) parts.push(cur);
      if (!parts.length) return;
      drawn++;
      const late = voyageHours !== undefined && (c.hours ?? 0) > voyageHours;
      const line = L.polyline(parts, {
        pane: 'iso', color: '#35507a', weight: 1.3, opacity: late ? 0.3 : 0.85, dashArray: '5 4',
        className: 'wx-isochrone', smoothFactor: 0.5,
      }).addTo(this.iso);
      const label = `${num(c.hours, 0)} h`;
      line.bindTooltip(`${label} after departure (${utc(c.time)})`, { sticky: true });
      const every = n > 16 ? 2 : 1;
      if (!late && (i % every === 0 || i === n - 1)) {
        const longest = parts.reduce((a, b) => (b.length > a.length ? b : a));
        L.tooltip({ permanent: true, direction: 'right', className: 'iso-label', offset: [4, 0], pane: 'iso' })
          .setLatLng(longest[longest.length - 1])
          .setContent(label)
          .addTo(this.iso);
      }
    });
    this.map.getContainer().dataset.isochrones = String(drawn);
    return drawn;
  }

  clearWind(): void {
    this.wind.clearLayers();
    this.windLegend.classList.add('hidden');
  }

  /** Arrows point the way the wind blows TO (fromDeg + 180); length and colour by speed. */
  showWind(field: WindField): number {
    this.wind.clearLayers();
    const ref = this.map.getCenter().lng;
    const vs = field.vectors ?? [];
    for (const v of vs) {
      const speed = v.speedKn ?? 0;
      const to = ((v.fromDeg ?? 0) + 180) % 360;
      const len = Math.round(Math.min(44, 12 + speed * 1.3));
      const color = ramp(Math.min(1, speed / 30));
      const html =
        `<svg width="${len}" height="${len}" viewBox="-10 -10 20 20" style="transform:rotate(${to.toFixed(1)}deg)">` +
        `<line x1="0" y1="8" x2="0" y2="-7" stroke="${color}" stroke-width="${(36 / len).toFixed(2)}" stroke-linecap="round"/>` +
        `<path d="M0,-9 L-3.6,-3 L3.6,-3 Z" fill="${color}"/></svg>`;
      L.marker([v.lat, near(v.lon, ref)], {
        pane: 'wind',
        interactive: false,
        keyboard: false,
        icon: L.divIcon({ className: 'wx-wind-arrow', html, iconSize: [len, len], iconAnchor: [len / 2, len / 2] }),
      }).addTo(this.wind);
    }
    this.windLegend.classList.remove('hidden');
    const stops = Array.from({ length: 6 }, (_, i) => ramp(i / 5)).join(',');
    this.windLegend.innerHTML =
      `<div class="legend-title">Wind ${utc(field.time)}: arrows blow towards, kn</div>` +
      `<div class="legend-bar" style="background:linear-gradient(to right,${stops})"></div>` +
      `<div class="legend-scale"><span>0</span><span>15</span><span>30+</span></div>`;
    return vs.length;
  }

  clearResult(): void {
    this.waypoints = [];
    this.route.clearLayers();
    this.iso.clearLayers();
    this.passage.clearLayers();
    this.legend.classList.add('hidden');
    this.clearEnsemble();
  }

  clearEnsemble(): void {
    this.ensemble.clearLayers();
    this.ensembleLegend.classList.add('hidden');
    const c = this.map.getContainer().dataset;
    delete c.ensembleMembers;
    delete c.corridorPoints;
  }

  /**
   * An ensemble's answer: the corridor (the answer's closed ring) under every arrived member's
   * route, thin and coloured by the member's voyage time on one scale, then the control and the
   * median member (the arrived member nearest P50) drawn thicker over them; a legend says which.
   * Returns the number of member routes drawn.
   */
  showEnsemble(members: EnsembleMemberRoute[], corridor: LatLon[], control: number | undefined,
    median: number | undefined, ref: number): number {
    this.clearEnsemble();
    const ll = (lat: number, lon: number, prev: number): L.LatLngTuple => [lat, near(lon, prev)];
    if (corridor.length >= 4) {
      let prev = ref;
      const ring = corridor.map((q) => {
        const p = ll(q.lat ?? 0, q.lon ?? 0, prev);
        prev = p[1];
        return p;
      });
      const poly = L.polygon(ring, {
        pane: 'iso', color: '#6a3d9a', weight: 1.2, opacity: 0.9, fillColor: '#cab2d6', fillOpacity: 0.35,
        className: 'wx-corridor', interactive: false, smoothFactor: 0, noClip: true,
      }).addTo(this.ensemble);
      poly.getElement()?.setAttribute('data-points', String(ring.length));
    }
    const drawn = members.filter((m) => m.reachable && (m.waypoints ?? []).length >= 2 && m.voyageHours !== undefined);
    const hours = drawn.map((m) => m.voyageHours!);
    const lo = hours.length ? Math.min(...hours) : 0;
    const hi = hours.length ? Math.max(...hours) : 1;
    const colour = (h: number) => ramp(hi > lo ? (h - lo) / (hi - lo) : 0.5);
    const line = (m: EnsembleMemberRoute) => {
      let prev = ref;
      return (m.waypoints ?? []).map((w) => {
        const p = ll(w.lat, w.lon, prev);
        prev = p[1];
        return p;
      });
    };
    const tip = (m: EnsembleMemberRoute, role: string) =>
      `<b>${m.label ?? `member ${m.number ?? 0}`}</b>${role} · ${num(m.voyageHours, 2)} h` +
      (m.halfWidthHours !== undefined ? ` ± ${num(m.halfWidthHours, 2)} h` : '') + `<br>ETA ${utc(m.eta)}`;
    for (const m of drawn) {
      const pl = L.polyline(line(m), {
        pane: 'route', color: colour(m.voyageHours!), weight: 2, opacity: 0.9, smoothFactor: 0, noClip: true, className: 'wx-member',
      })
        .bindTooltip(tip(m, ''), { sticky: true })
        .addTo(this.ensemble);
      pl.getElement()?.setAttribute('data-member', String(m.number ?? 0));
      pl.getElement()?.setAttribute('data-points', String(m.waypoints?.length ?? 0));
    }
    const highlight = (n: number | undefined, cls: string, role: string, dash?: string) => {
      const m = drawn.find((x) => (x.number ?? 0) === n);
      if (!m) return;
      const pl = L.polyline(line(m), {
        pane: 'route', color: '#14202b', weight: 4.5, opacity: 0.95, smoothFactor: 0, noClip: true, className: cls, dashArray: dash,
      })
        .bindTooltip(tip(m, role), { sticky: true })
        .addTo(this.ensemble);
      pl.getElement()?.setAttribute('data-member', String(m.number ?? 0));
    };
    highlight(control, 'wx-member-control', ' (control)');
    if (median !== control) highlight(median, 'wx-member-median', ' (median)', '8 6');
    const c = this.map.getContainer().dataset;
    c.ensembleMembers = String(drawn.length);
    c.corridorPoints = String(corridor.length);
    const stops = Array.from({ length: 6 }, (_, i) => ramp(i / 5)).join(',');
    this.ensembleLegend.innerHTML =
      `<div class="legend-title">Ensemble: ${drawn.length} member route${drawn.length === 1 ? '' : 's'}, coloured by voyage time, h</div>` +
      `<div class="legend-bar" style="background:linear-gradient(to right,${stops})"></div>` +
      `<div class="legend-scale"><span>${num(lo, 1)}</span><span>${num((lo + hi) / 2, 1)}</span><span>${num(hi, 1)}</span></div>` +
      `<div class="legend-note"><span class="legend-line control"></span> control (member ${control ?? '–'})</div>` +
      (median !== undefined && median !== control
        ? `<div class="legend-note"><span class="legend-line median"></span> median member (${median}, nearest P50)</div>`
        : median !== undefined ? '<div class="legend-note">the control is also the median member</div>' : '') +
      (corridor.length >= 4 ? '<div class="legend-note"><span class="legend-swatch corridor"></span> corridor of the arrived routes</div>' : '');
    this.ensembleLegend.classList.remove('hidden');
    return drawn.length;
  }

  fitEnsemble(): void {
    const layers: L.Layer[] = [];
    this.ensemble.eachLayer((l) => layers.push(l));
    this.ends.eachLayer((l) => layers.push(l));
    const b = L.featureGroup(layers).getBounds();
    if (b.isValid()) this.map.fitBounds(b, { padding: [40, 40], maxZoom: 9 });
  }

  invalidate(): void {
    this.map.invalidateSize();
  }
}
