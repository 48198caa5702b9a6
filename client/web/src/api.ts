// REST client for wxroute-server. Every URL is relative to the page (v1/...), so the page works
// when wxroute-server serves it at / and behind a proxy. Errors keep the server's
// {"code","message"} so the page can show them as they are.

export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly code: string,
    message: string,
    readonly path: string,
  ) {
    super(message);
  }
  /** The endpoint does not exist on this server (an older build, or a proxy without it). */
  get missingEndpoint(): boolean {
    return this.status === 404 && /no such endpoint/i.test(this.message);
  }
  describe(): string {
    const where = this.status ? `HTTP ${this.status}` : 'network';
    return `${this.code} (${where}): ${this.message}`;
  }
}

const TOKEN_KEY = 'wxroute.token';
export function getToken(): string {
  try {
    return localStorage.getItem(TOKEN_KEY) ?? '';
  } catch {
    return '';
  }
}
export function setToken(t: string): void {
  try {
    if (t) localStorage.setItem(TOKEN_KEY, t);
    else localStorage.removeItem(TOKEN_KEY);
  } catch {
    /* storage unavailable: the token lasts for this page only */
  }
}

export async function api<T>(path: string, init: RequestInit & { json?: unknown } = {}): Promise<T> {
  const headers = new Headers(init.headers);
  let body = init.body;
  if (init.json !== undefined) {
    headers.set('content-type', 'application/json');
    body = JSON.stringify(init.json);
  }
  headers.set('accept', 'application/json');
  const token = getToken();
  if (token) headers.set('authorization', `Bearer ${token}`);
  let res: Response;
  try {
    res = await fetch(path, { ...init, headers, body });
  } catch (e) {
    throw new ApiError(0, 'UNAVAILABLE', `the server could not be reached (${(e as Error).message})`, path);
  }
  const text = await res.text();
  let parsed: unknown = undefined;
  if (text) {
    try {
      parsed = JSON.parse(text);
    } catch {
      parsed = undefined;
    }
  }
  if (!res.ok) {
    const p = parsed as { code?: string; message?: string } | undefined;
    if (p && typeof p.message === 'string') {
      throw new ApiError(res.status, p.code ?? `HTTP_${res.status}`, p.message, path);
    }
    const snippet = text.replace(/<[^>]*>/g, ' ').replace(/\s+/g, ' ').trim().slice(0, 200);
    const msg = res.status === 404 ? `no such endpoint: ${path}` : snippet || res.statusText || 'error';
    throw new ApiError(res.status, `HTTP_${res.status}`, msg, path);
  }
  if (parsed === undefined) {
    throw new ApiError(res.status, 'INTERNAL', `the server's answer to ${path} is not JSON`, path);
  }
  return parsed as T;
}

// ---- Types: protobuf's JSON mapping of proto/wxroute/v1/routing.proto (fields at their
// default value are absent; int64 comes as a string).

export interface LatLon { lat?: number; lon?: number }

export interface FieldInfo {
  kind: string; nlat?: number; nlon?: number; latMin?: number; latMax?: number;
  lonMin?: number; lonMax?: number; steps?: number; begin?: string; end?: string; stepHours?: number;
}
export interface DatasetInfo {
  id: string; description?: string; licence?: string; attribution?: string;
  fields?: FieldInfo[]; sha256?: string[];
  /** An ensemble's member numbers, control (0) first; absent for a deterministic dataset. */
  members?: number[]; memberLabels?: string[];
}
export interface PolarInfo {
  id: string; twaCount?: number; twsCount?: number; maxSpeedKn?: number; sha256?: string; user?: boolean;
}

export interface Waypoint {
  time: string; lat: number; lon: number; headingDeg?: number; cogDeg?: number; sogKn?: number;
  stwKn?: number; twaDeg?: number; twsKn?: number; twdDeg?: number; hsM?: number;
  currentKn?: number; currentTowardsDeg?: number; legNm?: number;
  /** "lattice" (absent: the default), "departure_leg" or "arrival_leg". */
  part?: string;
}
export interface SolveStats {
  ranks?: number; nodesPerRank?: number; arcsInGrid?: string; arcsEvaluated?: string;
  infeasibleArcs?: { noSpeed?: string; noData?: string; land?: string }; solveMs?: number;
}
export interface GridResult { dnNm?: number; voyageHours?: number; stats?: SolveStats }
export interface ErrorBar {
  grids?: GridResult[]; convergence?: string; verdict?: string; order?: number;
  orderPlausible?: boolean; extrapolatedHours?: number; eA?: number; eExt?: number;
  gciFine?: number; gciCoarse?: number; asymptoticRatio?: number; halfWidthHours?: number;
  /** least_squares (Eça & Hoekstra over 4+ grids) or gci3 (Celik, the paper's). */
  estimator?: string; fit?: string; fitWeighted?: boolean; fitOrder?: number;
  safetyFactor?: number; fitStdDevHours?: number;
}
// reason: "on_land" or "enclosed_water" (water closed off from the open sea at this resolution).
export interface MovedPoint { from?: LatLon; to?: LatLon; distanceNm?: number; reason?: string }
export interface LandReport {
  resolution?: string; startMoved?: MovedPoint; finishMoved?: MovedPoint;
  landNodes?: string; blockedArcs?: string;
}
export interface Provenance {
  datasetId?: string; datasetSha256?: string[]; polarId?: string; polarSha256?: string; serverVersion?: string;
}
/** A water path from a harbour out to the lattice (departure) or in from it (arrival). */
export interface Leg { points?: LatLon[]; distanceNm?: number; hours?: number }
/**
 * How the route got round the land: the request's via points as sailed (after snapping), the
 * via points the router added itself (spine; empty when the corridor was open) and the legs.
 */
export interface Passage { via?: LatLon[]; spine?: LatLon[]; departureLeg?: Leg; arrivalLeg?: Leg }
export interface Isochrone { hours?: number; time?: string; points?: LatLon[] }
/** The weather after the end of the data was held (options.holdWeather): from when, for how long. */
export interface HeldWeather { from?: string; hours?: number }
/**
 * The true wind angles the route sails (|TWA| over its legs, both headings of a tacking leg), the
 * TWS met, the polar's own sailable range there, and where the beat/run angles come from.
 */
export interface SailedTwa {
  minDeg?: number; maxDeg?: number; twsMinKn?: number; twsMaxKn?: number;
  polarFromDeg?: number; polarToDeg?: number; anglesSource?: string; anglesNote?: string;
}
export interface SolveRouteResponse {
  noRoute?: { cause?: string; message?: string; lastRank?: number; ranks?: number; position?: LatLon; time?: string };
  reachable?: boolean; departure?: string; eta?: string; voyageHours?: number; distanceNm?: number;
  dnNm?: number; performanceScale?: number; waypoints?: Waypoint[]; errorBar?: ErrorBar;
  stats?: SolveStats; land?: LandReport; provenance?: Provenance; runId?: string; totalMs?: number;
  isochrones?: Isochrone[]; passage?: Passage; heldWeather?: HeldWeather; sailedTwa?: SailedTwa;
}
export interface SolveRouteRequest {
  start: { lat: number; lon: number };
  finish: { lat: number; lon: number };
  departure: string;
  dnNm: number;
  performanceScale: number;
  datasetId: string;
  polarId: string;
  /** Points sailed through in order (0 to 16). */
  via?: { lat: number; lon: number }[];
  isochrones?: { everyHours: number };
  options?: { landResolution?: string; holdWeather?: boolean };
}

export interface WindVector { lat: number; lon: number; speedKn?: number; fromDeg?: number }
export interface WindField { time?: string; vectors?: WindVector[] }

export interface Run {
  id: string; method?: string; transport?: string; received?: string; started?: string;
  finished?: string; peer?: string; requestJson?: string; statusCode?: string; statusMessage?: string;
  routeKey?: string; voyageHours?: number; gciFine?: number; convergence?: string; grids?: number;
  arcs?: string; solveMs?: number; datasetId?: string; datasetSha256?: string; polarId?: string;
  polarSha256?: string; serverVersion?: string;
}
export interface ListRunsResponse { runs?: Run[]; nextPageToken?: string }

export interface StudySpec {
  start?: LatLon; finish?: LatLon; departFrom?: string; departTo?: string; everyHours?: number;
  factors?: number[]; ladderNm?: number[]; datasetId?: string; polarId?: string;
}
export interface StudyProgress {
  done?: string | number; total?: string | number; departuresDone?: string | number;
  departuresTotal?: string | number; ratePerSecond?: number; etaSeconds?: number; state?: string;
}
export interface FactorStatistics {
  factor?: number; n?: number; unreachable?: number; failed?: number; meanHours?: number;
  sdHours?: number; minHours?: number; maxHours?: number; nondimMean?: number; nondimSd?: number;
  nondimN?: number; meanGciFine?: number; meanNumericalErrorHours?: number;
  barN?: number; meanHalfWidthHours?: number; meanHalfWidthFraction?: number;
}
/** The study's own error bars (the route's estimator on every sample), at the reference factor. */
export interface ErrorBarSummary {
  estimator?: string; departures?: number; departuresWithBar?: number;
  classes?: Record<string, number>; fits?: Record<string, number>; fitsWeighted?: number;
  meanHalfWidthHours?: number; medianHalfWidthHours?: number;
  meanHalfWidthFraction?: number; medianHalfWidthFraction?: number;
  departuresTrusted?: number; trustedMeanHalfWidthFraction?: number;
  trustedMedianHalfWidthFraction?: number; trustedMeanHalfWidthHours?: number;
  samplesNoBar?: Record<string, number>;
}
export interface GciSummary {
  departures?: number; shareMonotoneOrderAbove1?: number; cases?: Record<string, number>;
  meanGciFine?: number; medianGciFine?: number; meanNumericalErrorHours?: number; meanHours?: number;
}
export interface StudyStatistics {
  referenceFactor?: number; factors?: FactorStatistics[]; gci?: GciSummary; errorBars?: ErrorBarSummary;
  samplesExpected?: string | number; samplesPresent?: string | number; samplesFailed?: string | number;
  /** An ensemble study's departure planning (docs/ensembles.md, "Departure planning"). */
  ensemble?: EnsembleStudyStatistics;
}
export interface EnsembleDepartureStatistics {
  departure?: number; departureTime?: string; arrival?: ArrivalDistribution; p90Eta?: string;
  rankP50?: number; rankP90?: number; budget?: UncertaintyBudget;
}
export interface EnsembleStudyStatistics {
  members?: number[]; performanceFraction?: number; byP50?: number[]; byP90?: number[];
  departures?: EnsembleDepartureStatistics[]; summary?: UncertaintyBudget;
}
export interface Study {
  id: string; spec?: StudySpec; progress?: StudyProgress; created?: string; updated?: string;
  error?: string; statistics?: StudyStatistics; figures?: string[];
}

// ---- Ensembles (docs/ensembles.md): POST v1/routes:solveEnsemble.

export interface SolveEnsembleRequest {
  route: SolveRouteRequest;
  /** Member numbers to solve (absent: every member), at most 100. */
  members?: number[];
  /** The budget's performance term: P (1 - f) and P (1 + f), f in [0, 0.5]. */
  performanceFraction?: number;
}
export interface NoRoute { cause?: string; message?: string }
export interface EnsembleMemberRoute {
  number?: number; label?: string; reachable?: boolean; voyageHours?: number; eta?: string;
  halfWidthHours?: number; barVerdict?: string; waypoints?: Waypoint[]; noRoute?: NoRoute;
  error?: string; arcsEvaluated?: string;
}
export interface MemberNotArrived { number?: number; reason?: string }
export interface ArrivalDistribution {
  members?: number; arrived?: number; meanHours?: number; sdHours?: number;
  p10Hours?: number; p50Hours?: number; p90Hours?: number; earliestHours?: number; latestHours?: number;
  p50Eta?: string; notArrived?: MemberNotArrived[];
}
export interface UncertaintyBudget {
  numericalHours?: number; performanceHours?: number; performanceFraction?: number; weatherHours?: number;
  /** "numerical", "performance", "weather"; absent when no term could be computed. */
  dominant?: string; verdict?: string; performanceLowHours?: number; performanceHighHours?: number;
  performanceMember?: number;
}
export interface SolveEnsembleResponse {
  datasetId?: string; departure?: string; dnNm?: number; performanceScale?: number;
  members?: EnsembleMemberRoute[]; arrival?: ArrivalDistribution; corridor?: LatLon[];
  corridorGeojson?: string; budget?: UncertaintyBudget; provenance?: Provenance; runId?: string; totalMs?: number;
}
