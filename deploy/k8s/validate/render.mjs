// Renders a kustomization directory as `kubectl kustomize` does, for the kustomize features
// deploy/k8s uses, so that tests/k8s_test.sh validates the manifests on a machine without a
// kubectl whose kustomize knows components (Debian 12's kubernetes-client is 1.20). Where such
// a kubectl is installed the test renders with both and compares them (--compare), so this
// renderer is checked against the real one.
//
// Supported, and nothing else (any other kustomization field is an error, never ignored):
//   resources (files, several documents each, and directories), components, namespace,
//   labels (pairs; includeSelectors: false; includeTemplates), secretGenerator (files, with a
//   content-hash name suffix and every reference renamed), images (newName, newTag, digest),
//   patches (strategic merge from path or inline, matched by kind and name).
// Manifests are read as kustomize (go-yaml) reads them: `0440` is octal.
//
//   node render.mjs DIR                 prints the rendered objects as YAML documents
//   node render.mjs --compare A.yaml B.yaml
//                                       exit 1 naming each difference (order-free; the
//                                       10-character generator hashes are not compared)
import fs from "node:fs";
import path from "node:path";
import crypto from "node:crypto";
import { parseAllDocuments, stringify } from "yaml";

class RenderError extends Error {}
const fail = (msg) => {
  throw new RenderError(msg);
};

function readDocs(file) {
  let text;
  try {
    text = fs.readFileSync(file, "utf8");
  } catch (e) {
    fail(`${file}: ${e.code === "ENOENT" ? "no such file" : e.message}`);
  }
  return parseAllDocuments(text, { version: "1.1" }).map((d, i) => {
    if (d.errors.length) fail(`${file}: document ${i}: ${d.errors[0].message}`);
    return d.toJS();
  }).filter((o) => o !== null && o !== undefined);
}

const clusterScoped = new Set([
  "Namespace", "ClusterRole", "ClusterRoleBinding", "CustomResourceDefinition", "PersistentVolume",
  "StorageClass", "PriorityClass", "IngressClass", "RuntimeClass", "APIService",
  "MutatingWebhookConfiguration", "ValidatingWebhookConfiguration", "ClusterScaledObject",
  "ClusterTriggerAuthentication",
]);

// Strategic merge: maps merge key by key (null deletes), lists of these fields merge their
// items by the key named (Kubernetes' patchMergeKey), every other list is replaced.
const mergeKeys = {
  containers: "name", initContainers: "name", ephemeralContainers: "name", env: "name",
  volumes: "name", volumeMounts: "mountPath", ports: "containerPort", imagePullSecrets: "name",
  hostAliases: "ip", topologySpreadConstraints: "topologyKey",
};
const isMap = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
function merge(base, patch, where) {
  if (!isMap(base) || !isMap(patch)) return structuredClone(patch);
  const out = structuredClone(base);
  for (const [k, v] of Object.entries(patch)) {
    if (k.startsWith("$")) fail(`${where}: the directive ${k} is not supported`);
    if (v === null) {
      delete out[k];
    } else if (Array.isArray(v) && Array.isArray(out[k]) && mergeKeys[k]) {
      const key = mergeKeys[k];
      const list = out[k];
      for (const item of v) {
        if (!isMap(item) || item[key] === undefined) fail(`${where}: ${k} item without ${key}`);
        const at = list.findIndex((b) => isMap(b) && b[key] === item[key]);
        if (at >= 0) list[at] = merge(list[at], item, `${where}.${k}[${item[key]}]`);
        else list.push(structuredClone(item));
      }
    } else {
      out[k] = k in out ? merge(out[k], v, `${where}.${k}`) : structuredClone(v);
    }
  }
  return out;
}

// Every container list anywhere in an object (pods, templates, jobs' templates).
function forEachContainer(obj, f) {
  if (Array.isArray(obj)) return obj.forEach((o) => forEachContainer(o, f));
  if (!isMap(obj)) return;
  for (const [k, v] of Object.entries(obj)) {
    if (["containers", "initContainers", "ephemeralContainers"].includes(k) && Array.isArray(v))
      v.forEach((c) => isMap(c) && f(c));
    else forEachContainer(v, f);
  }
}

// Secret references in pod specs: volumes, projected volumes, env, envFrom, imagePullSecrets.
function renameSecretRefs(obj, from, to) {
  if (Array.isArray(obj)) return obj.forEach((o) => renameSecretRefs(o, from, to));
  if (!isMap(obj)) return;
  for (const [k, v] of Object.entries(obj)) {
    if (k === "secret" && isMap(v)) {
      if (v.secretName === from) v.secretName = to;
      if (v.name === from) v.name = to;  // projected volume source
    }
    if ((k === "secretKeyRef" || k === "secretRef") && isMap(v) && v.name === from) v.name = to;
    if (k === "imagePullSecrets" && Array.isArray(v))
      v.forEach((s) => isMap(s) && s.name === from && (s.name = to));
    renameSecretRefs(v, from, to);
  }
}

function hashSuffix(secret) {
  const data = Object.fromEntries(Object.keys(secret.data).sort().map((k) => [k, secret.data[k]]));
  const json = JSON.stringify({ data, kind: "Secret", name: secret.metadata.name, type: secret.type });
  const hex = crypto.createHash("sha256").update(json).digest("hex").slice(0, 10);
  return hex.replace(/[013ae]/g, (c) => ({ 0: "g", 1: "h", 3: "k", a: "m", e: "t" })[c]);
}

const known = {
  Kustomization: ["apiVersion", "kind", "namespace", "labels", "resources", "components",
    "secretGenerator", "images", "patches"],
  Component: ["apiVersion", "kind", "resources", "patches", "labels", "images"],
};

// Builds the kustomization in `dir`; a Component works on its parent's `objects`.
function build(dir, component = false, objects = []) {
  const kfile = path.join(dir, "kustomization.yaml");
  const [k] = readDocs(kfile);
  if (!isMap(k)) fail(`${kfile}: empty`);
  const want = component ? "Component" : "Kustomization";
  if (k.kind !== want) fail(`${kfile}: kind ${k.kind}, expected ${want}`);
  for (const f of Object.keys(k))
    if (!known[want].includes(f)) fail(`${kfile}: ${f} is not supported by render.mjs`);
  let out = component ? objects : [];
  for (const r of k.resources || []) {
    const p = path.resolve(dir, r);
    if (fs.existsSync(p) && fs.statSync(p).isDirectory()) out.push(...build(p));
    else out.push(...readDocs(p));
  }
  for (const c of k.components || []) out = build(path.resolve(dir, c), true, out);

  // Generators.
  const generated = [];
  for (const g of k.secretGenerator || []) {
    const data = {};
    for (const spec of g.files || []) {
      const [key, file] = spec.includes("=") ? spec.split("=", 2) : [path.basename(spec), spec];
      const p = path.resolve(dir, file);
      let bytes;
      try {
        bytes = fs.readFileSync(p);
      } catch {
        fail(`${kfile}: secretGenerator ${g.name}: cannot read ${file} (${p})`);
      }
      data[key] = bytes.toString("base64");
    }
    for (const f of Object.keys(g))
      if (!["name", "files", "type"].includes(f)) fail(`${kfile}: secretGenerator.${f} is not supported`);
    const s = { apiVersion: "v1", kind: "Secret", metadata: { name: g.name }, type: g.type || "Opaque", data };
    generated.push(s);
    out.push(s);
  }

  // Transformers: patches, namespace, labels, images; then the generated names get their hash.
  for (const [i, p] of (k.patches || []).entries()) {
    if (p.target) fail(`${kfile}: patches[${i}].target is not supported`);
    const docs = p.path ? readDocs(path.resolve(dir, p.path)) : parseAllDocuments(p.patch || "", { version: "1.1" }).map((d) => d.toJS());
    for (const d of docs) {
      const hits = out.filter((o) => o.kind === d.kind && o.metadata?.name === d.metadata?.name &&
        (!d.metadata?.namespace || o.metadata?.namespace === d.metadata.namespace));
      if (hits.length !== 1)
        fail(`${kfile}: patches[${i}]: ${d.kind}/${d.metadata?.name} matches ${hits.length} objects`);
      const at = out.indexOf(hits[0]);
      out[at] = merge(hits[0], d, `${d.kind}/${d.metadata.name}`);
      const g = generated.indexOf(hits[0]);
      if (g >= 0) generated[g] = out[at];
    }
  }
  if (k.namespace)
    for (const o of out) if (!clusterScoped.has(o.kind)) (o.metadata ||= {}).namespace = k.namespace;
  for (const l of k.labels || []) {
    if (l.includeSelectors) fail(`${kfile}: labels.includeSelectors: true is not supported`);
    for (const o of out) {
      Object.assign(((o.metadata ||= {}).labels ||= {}), l.pairs);
      if (l.includeTemplates && o.spec?.template)
        Object.assign(((o.spec.template.metadata ||= {}).labels ||= {}), l.pairs);
    }
  }
  for (const img of k.images || []) {
    forEachContainer(out, (c) => {
      const m = /^([^@:]+(?::\d+\/[^@:]+)?)(?::([^@]+))?(?:@(.+))?$/.exec(c.image || "");
      if (!m || m[1] !== img.name) return;
      const name = img.newName || m[1];
      c.image = img.digest ? `${name}@${img.digest}` : `${name}:${img.newTag || m[2] || "latest"}`;
      if (!img.digest && !img.newTag && !m[2]) c.image = name;
    });
  }
  for (const s of generated) {
    const from = s.metadata.name;
    const to = `${from}-${hashSuffix(s)}`;
    s.metadata.name = to;
    for (const o of out) if (o !== s) renameSecretRefs(o, from, to);
  }
  return out;
}

const order = ["Namespace", "ResourceQuota", "StorageClass", "CustomResourceDefinition",
  "ServiceAccount", "Role", "ClusterRole", "RoleBinding", "ClusterRoleBinding", "ConfigMap",
  "Secret", "Endpoints", "Service", "LimitRange", "PriorityClass", "PersistentVolume",
  "PersistentVolumeClaim", "Deployment", "StatefulSet", "CronJob", "PodDisruptionBudget"];
const rank = (o) => (order.includes(o.kind) ? order.indexOf(o.kind) : order.length);

// Differences between two renderings: objects keyed by kind/namespace/name, compared field by
// field; generated names (NAME-xxxxxxxxxx) compare by NAME.
function compare(fileA, fileB) {
  const load = (f) => {
    const docs = parseAllDocuments(fs.readFileSync(f, "utf8")).map((d) => d.toJS()).filter(Boolean);
    const gen = new Set(docs.filter((o) => ["Secret", "ConfigMap"].includes(o.kind) &&
      /-[0-9a-z]{10}$/.test(o.metadata?.name || "")).map((o) => o.metadata.name));
    const norm = (v) => Array.isArray(v) ? v.map(norm) : isMap(v)
      ? Object.fromEntries(Object.entries(v).map(([k, x]) => [k, norm(x)]))
      : typeof v === "string" && gen.has(v) ? `${v.slice(0, -11)}-<hash>`
      : typeof v === "string" && /\n/.test(v) && /^[A-Za-z0-9+/=\n]+$/.test(v) ? v.replace(/\n/g, "") : v;
    return new Map(docs.map(norm).map((o) => [`${o.kind}/${o.metadata?.namespace || ""}/${o.metadata?.name}`, o]));
  };
  const a = load(fileA), b = load(fileB);
  const diffs = [];
  for (const [f, m] of [[fileA, a], [fileB, b]]) if (m.size === 0) diffs.push(`${f}: no objects`);
  const walk = (x, y, where) => {
    if (isMap(x) && isMap(y)) {
      for (const k of new Set([...Object.keys(x), ...Object.keys(y)])) walk(x[k], y[k], `${where}.${k}`);
    } else if (Array.isArray(x) && Array.isArray(y)) {
      if (x.length !== y.length) diffs.push(`${where}: ${x.length} items vs ${y.length}`);
      else x.forEach((v, i) => walk(v, y[i], `${where}[${i}]`));
    } else if (x !== y) {
      diffs.push(`${where}: ${JSON.stringify(x)} vs ${JSON.stringify(y)}`);
    }
  };
  for (const key of new Set([...a.keys(), ...b.keys()])) {
    if (!a.has(key) || !b.has(key)) diffs.push(`${key}: only in ${a.has(key) ? fileA : fileB}`);
    else walk(a.get(key), b.get(key), key);
  }
  return diffs;
}

const args = process.argv.slice(2);
try {
  if (args[0] === "--compare" && args.length === 3) {
    const diffs = compare(args[1], args[2]);
    for (const d of diffs) console.log(d);
    process.exit(diffs.length ? 1 : 0);
  }
  if (args.length !== 1) fail("usage: node render.mjs DIR | --compare A.yaml B.yaml");
  const objs = build(path.resolve(args[0]));
  objs.sort((x, y) => rank(x) - rank(y));  // stable: file order within a kind
  process.stdout.write(objs.map((o) => stringify(o, { lineWidth: 0 })).join("---\n"));
} catch (e) {
  if (!(e instanceof RenderError)) throw e;
  console.error(`render.mjs: ${e.message}`);
  process.exit(1);
}
