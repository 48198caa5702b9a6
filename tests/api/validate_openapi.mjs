// Real answers of a running wxroute-server against its own OpenAPI document.
//
//   node validate_openapi.mjs BASE_URL REPO_ROOT
//
// Fetches BASE_URL/v1/openapi.json, checks it is an OpenAPI 3.1 document whose schemas compile
// (Ajv, JSON Schema 2020-12, formats checked), then calls every documented operation for real
// (a route solve, a small study, the run log, ...) and validates each answer's body against the
// schema the document gives for its status and media type. Every documented operation must be
// called: a route added to the server and the document without a call here fails the test.
import fs from 'node:fs';
import path from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';

const [base, repo] = process.argv.slice(2);
if (!base || !repo) {
  console.error('usage: node validate_openapi.mjs BASE_URL REPO_ROOT');
  process.exit(2);
}

let failures = 0;
const fail = (what) => {
  failures += 1;
  console.error(`FAIL ${what}`);
};

const docResponse = await fetch(`${base}/v1/openapi.json`);
if (!docResponse.ok) throw new Error(`/v1/openapi.json answered ${docResponse.status}`);
const doc = await docResponse.json();
if (doc.openapi !== '3.1.0') fail(`openapi is ${doc.openapi}, not 3.1.0`);

const ajv = new Ajv2020({ allErrors: true, strict: false });
addFormats(ajv);
ajv.addSchema({ $id: 'openapi.json', components: doc.components });
// Every component schema compiles on its own (a broken $ref or keyword fails here).
for (const name of Object.keys(doc.components.schemas)) {
  try {
    ajv.getSchema(`openapi.json#/components/schemas/${name}`);
  } catch (e) {
    fail(`schema ${name} does not compile: ${e.message}`);
  }
}

const called = new Set();
const validators = new Map();
function validatorFor(schema) {
  const key = JSON.stringify(schema);
  if (!validators.has(key)) {
    const refd = JSON.parse(key.replaceAll('"#/components/', '"openapi.json#/components/'));
    validators.set(key, ajv.compile(refd));
  }
  return validators.get(key);
}

// Calls one documented operation and validates the answer; returns the parsed body (or text).
async function call(method, template, pathValues, { query = '', body, type } = {}) {
  const op = doc.paths?.[template]?.[method];
  if (!op) {
    fail(`${method.toUpperCase()} ${template} is not in the document`);
    return undefined;
  }
  called.add(`${method} ${template}`);
  let url = template;
  for (const [k, v] of Object.entries(pathValues)) url = url.replace(`{${k}}`, encodeURIComponent(v));
  const headers = {};
  let payload;
  if (body !== undefined) {
    headers['Content-Type'] = type ?? 'application/json';
    payload = typeof body === 'string' ? body : JSON.stringify(body);
  }
  const res = await fetch(`${base}${url}${query}`, { method: method.toUpperCase(), headers, body: payload });
  const text = await res.text();
  const what = `${method.toUpperCase()} ${url}${query} -> ${res.status}`;
  const answer = op.responses[String(res.status)] ?? op.responses.default;
  if (!answer) {
    fail(`${what}: status not documented`);
    return undefined;
  }
  const mediaType = (res.headers.get('content-type') ?? '').split(';')[0].trim();
  const content = answer.content?.[mediaType];
  if (!content) {
    fail(`${what}: media type ${mediaType} not documented (${Object.keys(answer.content ?? {})})`);
    return undefined;
  }
  let value = text;
  if (mediaType.endsWith('json')) {
    try {
      value = JSON.parse(text);
    } catch (e) {
      fail(`${what}: not JSON: ${e.message}`);
      return undefined;
    }
  }
  const validate = validatorFor(content.schema);
  if (!validate(value)) {
    fail(`${what}: ${ajv.errorsText(validate.errors, { separator: '\n  ' })}`);
  } else {
    console.log(`ok   ${what} (${mediaType})`);
  }
  return { status: res.status, value };
}

// The documented routes, called with real work.
await call('get', '/healthz', {});
await call('get', '/readyz', {});
await call('get', '/metrics', {});
await call('get', '/v1/openapi.json', {});
await call('get', '/v1/datasets', {});
await call('get', '/v1/polars', {});
const polarText = fs.readFileSync(path.join(repo, 'data/polars/boeck-v2.csv'), 'utf8');
await call('put', '/v1/polars/{id}', { id: 'api-test' }, { body: polarText, type: 'text/plain' });
await call('get', '/v1/datasets/{id}/wind', { id: 'tahiti-2000-07' },
  { query: '?time=2000-07-01T00:00:00Z&bbox=-152,-19,-148,-16&step=1' });
await call('get', '/v1/land', {}, { query: '?bbox=-150,-18,-149,-17&resolution=l' });

const solved = await call('post', '/v1/routes:solve', {}, {
  body: {
    start: { lat: -17.4, lon: -149.6 },
    finish: { lat: -16.3, lon: -146.0 },
    departure: '2000-07-01T00:00:00Z',
    dnNm: 20,
    datasetId: 'tahiti-2000-07',
    isochrones: { everyHours: 6 },
  },
});
if (solved?.status !== 200) fail(`the route solve answered ${solved?.status}`);
// An error answer: the Error schema.
const refused = await call('post', '/v1/routes:solve', {}, { body: { dnNm: -1 } });
if (refused?.status !== 400) fail(`a bad route request answered ${refused?.status}, not 400`);

// An ensemble: every member of the GRIB ensemble the test script adds to the data.
const ensembleRoute = {
  start: { lat: 26.0, lon: -72.0 },
  finish: { lat: 27.0, lon: -71.0 },
  departure: '2017-09-06T18:00:00Z',
  dnNm: 20,
  datasetId: 'ens3-caribbean',
  options: { landResolution: 'off' },
};
const ensemble = await call('post', '/v1/routes:solveEnsemble', {}, {
  body: { route: ensembleRoute, performanceFraction: 0.05 },
});
if (ensemble?.status !== 200) fail(`the ensemble solve answered ${ensemble?.status}`);
if (ensemble?.value?.members?.length !== 3) fail('the ensemble answer does not hold 3 members');
if (!ensemble?.value?.budget?.dominant) fail('the ensemble budget names no dominant term');
const refusedEnsemble = await call('post', '/v1/routes:solveEnsemble', {}, {
  body: { route: ensembleRoute, members: [0, 7] },
});
if (refusedEnsemble?.status !== 400 || !String(refusedEnsemble?.value?.message).includes('no member 7')) {
  fail(`a missing member answered ${refusedEnsemble?.status} ${JSON.stringify(refusedEnsemble?.value)}`);
}

await call('get', '/v1/runs', {}, { query: '?pageSize=5' });
const runId = solved?.value?.runId;
if (!runId) fail('the solve answer has no runId');
await call('get', '/v1/runs/{id}', { id: runId ?? 'none' });
const missing = await call('get', '/v1/runs/{id}', { id: '0123456789abcdef0123456789abcdef' });
if (missing?.status !== 404) fail(`an unknown run answered ${missing?.status}, not 404`);

const started = await call('post', '/v1/studies', {}, {
  body: {
    start: { lat: -17.4, lon: -149.6 },
    finish: { lat: -16.3, lon: -146.0 },
    departFrom: '2000-07-01T00:00:00Z',
    departTo: '2000-07-01T06:00:00Z',
    everyHours: 6,
    factors: [0.9, 1.0, 1.1],
    ladderNm: [20, 25, 30, 35, 40],
    datasetId: 'tahiti-2000-07',
  },
});
const studyId = started?.value?.id;
if (started?.status !== 202 || !studyId) fail(`the study start answered ${started?.status}`);
let study;
for (let i = 0; i < 240 && studyId; i += 1) {
  const res = await fetch(`${base}/v1/studies/${studyId}`);
  study = await res.json();
  if (['done', 'failed', 'cancelled'].includes(study.progress?.state)) break;
  await new Promise((r) => setTimeout(r, 250));
}
if (study?.progress?.state !== 'done') fail(`the study did not finish: ${JSON.stringify(study?.progress)}`);
await call('get', '/v1/studies', {});
await call('get', '/v1/studies/{id}', { id: studyId ?? 'none' });
await call('get', '/v1/studies/{id}', { id: studyId ?? 'none' }, { query: '?view=full' });
await call('get', '/v1/studies/{id}/results', { id: studyId ?? 'none' }, { query: '?pageSize=2' });
const figure = await call('get', '/v1/studies/{id}/figures/{name}.{format}',
  { id: studyId ?? 'none', name: 'vt_vs_dn', format: 'svg' });
if (figure?.status !== 200 || !String(figure?.value).includes('<svg')) fail('the figure is not an SVG');
// Cancelling a finished study: an answer the document describes, whichever it is.
await call('post', '/v1/studies/{id}:cancel', { id: studyId ?? 'none' });

// The validators are not vacuous: a real answer with a field the proto lacks, or a field of the
// wrong type, is rejected.
const solveSchema = doc.paths['/v1/routes:solve'].post.responses['200'].content['application/json'].schema;
if (solved?.value) {
  if (validatorFor(solveSchema)({ ...solved.value, bogusField: 1 })) fail('an unknown field was accepted');
  if (validatorFor(solveSchema)({ ...solved.value, runId: 7 })) fail('a number for a string was accepted');
  if (validatorFor(solveSchema)({ ...solved.value, route: { waypoints: 'x' } })) fail('a string for an array was accepted');
}

for (const [template, methods] of Object.entries(doc.paths)) {
  for (const method of Object.keys(methods)) {
    if (!called.has(`${method} ${template}`)) fail(`${method.toUpperCase()} ${template} is documented but not called here`);
  }
}
console.log(`${called.size} operations called, ${failures} failure(s)`);
process.exit(failures ? 1 : 0);
