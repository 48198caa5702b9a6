// Offline validation of the Kubernetes manifests in deploy/k8s (no cluster, no network).
//
//   node validate_k8s.mjs DIR        validate DIR's kustomization (its resources, directories
//                                    followed) and every other *.yaml in DIR
//   node validate_k8s.mjs --self-test DIR
//                                    also check that deliberately broken copies are rejected
//
// Three layers, each reported per object:
//  1. schema: the Kubernetes OpenAPI schema of the object's apiVersion/kind, through the
//     kubernetes-models package (types, formats, required fields);
//  2. strict fields: every field must exist in the API (what `kubectl --validate=strict` refuses:
//     a misspelt `readinessProbes` is otherwise silently dropped), from the same package's typed
//     definitions;
//  3. the deployment's own rules: non-root, read-only root file system, no privilege escalation,
//     requests and limits on every container, a Deployment on a SQLite run log (not PostgreSQL,
//     nor $(VAR) from a Secret) with one replica and strategy Recreate, gRPC startup and liveness
//     probes, an HTTP /readyz
//     readiness probe (it checks both transports), a headless
//     Service, an Indexed Job whose --shard COUNT is its completions and whose --store and --out
//     are on a writable volume, and references (Services' selectors and target ports,
//     ConfigMaps, PersistentVolumeClaims) that resolve.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
import { parseAllDocuments } from "yaml";

const require = createRequire(import.meta.url);
const modelsRoot = path.dirname(require.resolve("kubernetes-models/package.json"));
const nodeModules = path.dirname(modelsRoot);

// ---- 1. schema
async function schemaErrors(obj) {
  const { apiVersion, kind } = obj;
  if (typeof apiVersion !== "string" || typeof kind !== "string") {
    return ["apiVersion and kind must be strings"];
  }
  let mod;
  try {
    mod = await import(`kubernetes-models/${apiVersion}/${kind}`);
  } catch {
    return [`unknown apiVersion/kind ${apiVersion} ${kind}`];
  }
  const Model = mod[kind];
  try {
    new Model(obj).validate();
    return [];
  } catch (e) {
    const details = (e.errors || []).map((x) => `${x.instancePath || "/"} ${x.message}`);
    return details.length ? details : [String(e.message || e)];
  }
}

// ---- 2. strict fields, from the .d.ts interfaces (one per file: `export interface IName {`)
const interfaceCache = new Map();
function dtsPath(fromFile, spec) {
  if (spec.startsWith(".")) return path.resolve(path.dirname(fromFile), spec + ".d.ts");
  return path.join(nodeModules, spec + ".d.ts");
}
function loadInterface(file) {
  if (interfaceCache.has(file)) return interfaceCache.get(file);
  let result = null;
  if (fs.existsSync(file)) {
    const text = fs.readFileSync(file, "utf8").replace(/\/\*\*[\s\S]*?\*\//g, "").replace(/^[ \t]*\n/gm, "");
    const imports = new Map();
    for (const m of text.matchAll(/^import \{ (\w+) \} from "([^"]+)";$/gm)) {
      imports.set(m[1], dtsPath(file, m[2]));
    }
    const body = text.match(/^export interface \w+(?: extends \w+)? \{\n([\s\S]*?)\n\}/m);
    if (body) {
      const fields = new Map();
      // One field per chunk: a line `    "name"?: TYPE` and its continuation lines (map types).
      for (const chunk of body[1].split(/\n(?= {4}")/)) {
        const m = chunk.match(/^ {4}"([^"]+)"\??: ([\s\S]*);\s*$/);
        if (m) fields.set(m[1], m[2].replace(/\s+/g, " ").trim());
      }
      result = { fields, imports, file };
    }
  }
  interfaceCache.set(file, result);
  return result;
}
function checkType(type, value, iface, where, errors) {
  if (value === null || value === undefined) return;
  let m;
  if ((m = type.match(/^Array<(.+)>$/))) {
    if (Array.isArray(value)) value.forEach((v, i) => checkType(m[1], v, iface, `${where}[${i}]`, errors));
    return;
  }
  if ((m = type.match(/^\{ \[key: string\]: (.+); \}$/))) {
    if (value && typeof value === "object") {
      for (const [k, v] of Object.entries(value)) checkType(m[1], v, iface, `${where}.${k}`, errors);
    }
    return;
  }
  if (iface.imports.has(type)) checkObject(loadInterface(iface.imports.get(type)), value, where, errors);
}
function checkObject(iface, value, where, errors) {
  if (!iface || !value || typeof value !== "object" || Array.isArray(value)) return;
  for (const [key, v] of Object.entries(value)) {
    if (!iface.fields.has(key)) {
      errors.push(`${where}.${key}: unknown field (known: ${[...iface.fields.keys()].join(", ")})`);
      continue;
    }
    checkType(iface.fields.get(key), v, iface, `${where}.${key}`, errors);
  }
}
function strictErrors(obj) {
  const file = path.join(modelsRoot, obj.apiVersion, `${obj.kind}.d.ts`);
  const iface = loadInterface(file);
  if (!iface) return [`no type definitions for ${obj.apiVersion} ${obj.kind}`];
  const errors = [];
  checkObject(iface, obj, obj.kind, errors);
  return errors;
}

// ---- 3. this deployment's rules
function podSpecOf(obj) {
  if (["Deployment", "StatefulSet", "Job"].includes(obj.kind)) return obj.spec?.template?.spec;
  return undefined;
}
// The server's run log: --db's value (or the ConfigMap's db_path) and whether it is PostgreSQL:
// a postgresql:// URL, or $(VAR) with VAR from a Secret (the URL kept there).
function runLogOf(server, all) {
  const args = (server.args || []).map(String);
  let db = args.find((a) => a.startsWith("--db="))?.slice(5);
  const i = args.indexOf("--db");
  if (db === undefined && i >= 0) db = args[i + 1];
  if (db === undefined) {
    for (const cm of all.filter((o) => o.kind === "ConfigMap")) {
      for (const v of Object.values(cm.data || {})) {
        try { db = JSON.parse(v).db_path ?? db; } catch { /* not JSON */ }
      }
    }
  }
  db = db ?? "";
  const m = db.match(/^\$\((\w+)\)$/);
  const fromSecret = m && (server.env || []).some((e) => e.name === m[1] && e.valueFrom?.secretKeyRef);
  return { db, postgres: /^postgres(ql)?:\/\//.test(db) || !!fromSecret };
}
function ruleErrors(obj, all) {
  const errors = [];
  const pod = podSpecOf(obj);
  if (pod) {
    const psc = pod.securityContext || {};
    if (psc.runAsNonRoot !== true) errors.push("pod securityContext.runAsNonRoot must be true");
    if (!(psc.runAsUser > 0)) errors.push("pod securityContext.runAsUser must be a non-zero uid");
    for (const c of [...(pod.initContainers || []), ...(pod.containers || [])]) {
      const sc = c.securityContext || {};
      if (sc.readOnlyRootFilesystem !== true) errors.push(`${c.name}: readOnlyRootFilesystem must be true`);
      if (sc.allowPrivilegeEscalation !== false) errors.push(`${c.name}: allowPrivilegeEscalation must be false`);
      if (!(sc.capabilities?.drop || []).includes("ALL")) errors.push(`${c.name}: capabilities must drop ALL`);
      for (const k of ["requests", "limits"]) {
        const r = c.resources?.[k] || {};
        if (!r.cpu || !r.memory) errors.push(`${c.name}: resources.${k} needs cpu and memory`);
      }
      for (const vm of c.volumeMounts || []) {
        const claims = (obj.spec?.volumeClaimTemplates || []).map((t) => t.metadata?.name);
        if (!(pod.volumes || []).some((v) => v.name === vm.name) && !claims.includes(vm.name)) {
          errors.push(`${c.name}: volumeMount ${vm.name} has no volume`);
        }
      }
    }
    for (const v of pod.volumes || []) {
      if (v.configMap && !all.some((o) => o.kind === "ConfigMap" && o.metadata?.name === v.configMap.name)) {
        errors.push(`volume ${v.name}: no ConfigMap ${v.configMap.name}`);
      }
      const claim = v.persistentVolumeClaim?.claimName;
      if (claim && !all.some((o) => o.kind === "PersistentVolumeClaim" && o.metadata?.name === claim)) {
        errors.push(`volume ${v.name}: no PersistentVolumeClaim ${claim}`);
      }
    }
  }
  if (obj.kind === "Deployment") {
    const server = (pod?.containers || [])[0] || {};
    // SQLite: one writer per file, WAL shared memory on one host: one pod, never two at once.
    const log = runLogOf(server, all);
    if (!log.postgres) {
      if ((obj.spec?.replicas ?? 1) !== 1) errors.push(`run log ${log.db} is SQLite: replicas must be 1 (PostgreSQL for more)`);
      if (obj.spec?.strategy?.type !== "Recreate") errors.push(`run log ${log.db} is SQLite: strategy must be Recreate (a rolling update runs two pods on it)`);
    }
    for (const p of ["startupProbe", "livenessProbe"]) {
      const port = server[p]?.grpc?.port;
      if (!port) errors.push(`${server.name}: ${p} must be a gRPC probe`);
      else if (!(server.ports || []).some((x) => x.containerPort === port)) errors.push(`${p}: port ${port} is not a container port`);
    }
    // Readiness checks both transports: /readyz on the REST port asks the gRPC side too.
    const ready = server.readinessProbe?.httpGet;
    if (!ready || ready.path !== "/readyz") errors.push(`${server.name}: readinessProbe must be httpGet /readyz (it checks REST and gRPC)`);
    else if (!(server.ports || []).some((x) => x.containerPort === ready.port || x.name === ready.port)) errors.push(`readinessProbe: port ${ready.port} is not a container port`);
  }
  if (obj.kind === "Service") {
    const deployments = all.filter((o) => o.kind === "Deployment" || o.kind === "StatefulSet");
    const sel = obj.spec?.selector || {};
    const target = deployments.find((d) =>
      Object.entries(sel).every(([k, v]) => d.spec?.template?.metadata?.labels?.[k] === v));
    if (!Object.keys(sel).length || !target) errors.push("selector matches no Deployment's or StatefulSet's pods");
    else {
      const ports = (target.spec.template.spec.containers || []).flatMap((c) => c.ports || []);
      for (const p of obj.spec.ports || []) {
        const t = p.targetPort ?? p.port;
        if (!ports.some((x) => x.name === t || x.containerPort === t)) errors.push(`port ${p.name}: targetPort ${t} is no container port`);
      }
    }
  }
  if (obj.kind === "Job") {
    const spec = obj.spec || {};
    if (spec.completionMode !== "Indexed") errors.push("the study Job must be completionMode: Indexed");
    const args = (pod?.containers || [])[0]?.args || [];
    const i = args.indexOf("--shard");
    const m = i >= 0 ? String(args[i + 1]).match(/^\$\((\w+)\)\/(\d+)$/) : null;
    if (!m) errors.push("the study container needs --shard $(VAR)/COUNT");
    else {
      if (Number(m[2]) !== spec.completions) errors.push(`--shard COUNT ${m[2]} != completions ${spec.completions}`);
      const env = ((pod.containers[0].env) || []).find((e) => e.name === m[1]);
      const ref = env?.valueFrom?.fieldRef?.fieldPath;
      if (m[1] !== "JOB_COMPLETION_INDEX" && ref !== "metadata.annotations['batch.kubernetes.io/job-completion-index']") {
        errors.push(`--shard uses $(${m[1]}), which is not the completion index`);
      }
    }
    // The root file system is read-only: the study store and the output folder must be on a
    // writable volume (else wxroute study falls back to ~/.local/share/wxroute/studies.db).
    const mounts = ((pod?.containers || [])[0]?.volumeMounts || []).filter((vm) => !vm.readOnly);
    for (const flag of ["--store", "--out"]) {
      const j = args.indexOf(flag);
      const value = j >= 0 ? String(args[j + 1]) : "";
      if (!value) errors.push(`the study container needs ${flag} (on a writable volume)`);
      else if (!mounts.some((vm) => value.startsWith(vm.mountPath.replace(/\/?$/, "/")))) {
        errors.push(`${flag} ${value} is not on a writable volumeMount (the root file system is read-only)`);
      }
    }
  }
  return errors;
}

function headlessErrors(all) {
  const headless = all.filter((o) => o.kind === "Service" && o.spec?.clusterIP === "None");
  if (!headless.length) return ["no headless Service (clusterIP: None) for client-side load balancing"];
  if (!headless.some((s) => (s.spec.ports || []).some((p) => p.port === 50051))) return ["the headless Service has no port 50051"];
  return [];
}

// ---- reading the files: DIR's kustomization.yaml and the resources it names (files, or
// directories with their own kustomization.yaml, recursively), and DIR's other *.yaml (the Job)
function readManifests(dir) {
  const objects = [];
  const problems = [];
  const seen = new Set();
  const readFile = (file, label) => {
    const real = fs.realpathSync(file);
    if (seen.has(real)) return null;
    seen.add(real);
    let kustomization = null;
    const text = fs.readFileSync(file, "utf8");
    for (const doc of parseAllDocuments(text, { uniqueKeys: true, prettyErrors: true })) {
      if (doc.errors.length) {
        problems.push(`${label}: YAML: ${doc.errors.map((e) => e.message).join("; ")}`);
        continue;
      }
      const obj = doc.toJS();
      if (obj === null) continue;
      if (path.basename(file) === "kustomization.yaml") kustomization = obj;
      else objects.push({ file: label, obj });
    }
    return kustomization;
  };
  const readDir = (d, prefix) => {
    const k = path.join(d, "kustomization.yaml");
    if (!fs.existsSync(k)) {
      problems.push(`${prefix || "."}: no kustomization.yaml`);
      return;
    }
    const kustomization = readFile(k, `${prefix}kustomization.yaml`);
    for (const r of kustomization?.resources || []) {
      const p = path.join(d, r);
      if (!fs.existsSync(p)) problems.push(`${prefix}kustomization.yaml: resource ${r} does not exist`);
      else if (fs.statSync(p).isDirectory()) readDir(p, path.join(prefix, r) + "/");
      else readFile(p, path.join(prefix, r));
    }
  };
  readDir(dir, "");
  const files = fs.readdirSync(dir).filter((f) => /\.ya?ml$/.test(f)).sort();
  for (const f of files) readFile(path.join(dir, f), f);
  return { objects, problems, files };
}

async function validateAll(entries) {
  const all = entries.map((e) => e.obj);
  const failures = [];
  for (const { file, obj } of entries) {
    const name = `${file}: ${obj?.kind} ${obj?.metadata?.name}`;
    if (!obj || typeof obj !== "object") {
      failures.push(`${file}: not an object`);
      continue;
    }
    const errs = [
      ...(await schemaErrors(obj)).map((e) => `schema: ${e}`),
      ...(obj.apiVersion && obj.kind ? strictErrors(obj) : []).map((e) => `strict: ${e}`),
      ...ruleErrors(obj, all).map((e) => `rule: ${e}`),
    ];
    failures.push(...errs.map((e) => `${name}: ${e}`));
  }
  failures.push(...headlessErrors(all).map((e) => `rule: ${e}`));
  return failures;
}

// ---- the broken copies that must be rejected (each by the layer named)
function brokenCopies(entries) {
  const clone = (x) => JSON.parse(JSON.stringify(x));
  const find = (kind) => entries.findIndex((e) => e.obj.kind === kind);
  const cases = [];
  const mutate = (label, kind, expect, fn) => {
    const i = find(kind);
    if (i < 0) throw new Error(`no ${kind} to break`);
    const copy = clone(entries);
    fn(copy[i].obj);
    cases.push({ label, expect, entries: copy });
  };
  mutate("Deployment with replicas: \"2\" (a string)", "Deployment", "schema:", (d) => { d.spec.replicas = "2"; });
  mutate("Deployment with a misspelt readinessProbes", "Deployment", "strict:", (d) => {
    const c = d.spec.template.spec.containers[0];
    c.readinessProbes = c.readinessProbe;
    delete c.readinessProbe;
  });
  mutate("container without a name", "Deployment", "schema:", (d) => { delete d.spec.template.spec.containers[0].name; });
  mutate("gRPC probe with a string port", "Deployment", "schema:", (d) => {
    d.spec.template.spec.containers[0].livenessProbe.grpc.port = "grpc";
  });
  mutate("readiness probe on gRPC only (REST could be dead)", "Deployment", "rule:", (d) => {
    d.spec.template.spec.containers[0].readinessProbe = { grpc: { port: 50051 } };
  });
  mutate("Deployment whose pods may run as root", "Deployment", "rule:", (d) => {
    d.spec.template.spec.securityContext.runAsNonRoot = false;
  });
  mutate("container without limits", "Deployment", "rule:", (d) => { delete d.spec.template.spec.containers[0].resources.limits; });
  mutate("Job whose --shard COUNT differs from completions", "Job", "rule:", (j) => { j.spec.completions = 5; });
  mutate("Job whose --store is on the read-only root", "Job", "rule:", (j) => {
    const a = j.spec.template.spec.containers[0].args;
    a[a.indexOf("--store") + 1] = "/home/wxroute/studies.db";
  });
  mutate("Job without --store", "Job", "rule:", (j) => {
    const a = j.spec.template.spec.containers[0].args;
    a.splice(a.indexOf("--store"), 2);
  });
  mutate("Service selecting no pods", "Service", "rule:", (s) => { s.spec.selector = { app: "nothing" }; });
  mutate("two replicas on a SQLite run log", "Deployment", "rule:", (d) => {
    const a = d.spec.template.spec.containers[0].args;
    a[a.indexOf("--db") + 1] = "/var/lib/wxroute/runs/runs.db";
  });
  mutate("PostgreSQL StatefulSet whose pods may run as root", "StatefulSet", "rule:", (t) => {
    t.spec.template.spec.securityContext.runAsNonRoot = false;
  });
  mutate("PostgreSQL StatefulSet with a misspelt volumeClaimTemplate", "StatefulSet", "strict:", (t) => {
    t.spec.volumeClaimTemplate = t.spec.volumeClaimTemplates;
    delete t.spec.volumeClaimTemplates;
  });
  mutate("unknown kind", "ConfigMap", "schema:", (c) => { c.kind = "ConfigMapp"; });
  return cases;
}

async function main() {
  const args = process.argv.slice(2);
  const selfTest = args[0] === "--self-test";
  const dir = selfTest ? args[1] : args[0];
  if (!dir) {
    console.error("usage: node validate_k8s.mjs [--self-test] DIR");
    process.exit(2);
  }
  const { objects, problems } = readManifests(dir);
  const failures = [...problems, ...(await validateAll(objects))];
  for (const { file, obj } of objects) console.log(`checked ${file}: ${obj.apiVersion} ${obj.kind} ${obj.metadata?.name}`);
  if (failures.length) {
    for (const f of failures) console.error(`FAIL ${f}`);
    process.exit(1);
  }
  console.log(`ok   ${objects.length} objects valid (schema, strict fields, deployment rules)`);
  if (selfTest) {
    let bad = 0;
    for (const c of brokenCopies(objects)) {
      const f = await validateAll(c.entries);
      const hit = f.filter((x) => x.includes(c.expect));
      if (hit.length) console.log(`ok   rejected: ${c.label}: ${hit[0]}`);
      else {
        bad++;
        console.error(`FAIL accepted a broken manifest: ${c.label}${f.length ? ` (only: ${f[0]})` : ""}`);
      }
    }
    if (bad) process.exit(1);
  }
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
