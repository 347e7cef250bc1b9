// Offline checks of rendered manifests (render.mjs or `kubectl kustomize` output), no cluster needed:
//  1. every object against its Kubernetes (or KEDA) JSON schema (kubernetes-models: types,
//     required fields, formats);
//  2. unknown fields (the schemas allow them): every object type-checked by the TypeScript
//     compiler against the models' interfaces, whose excess-property check names the field;
//  3. the project's contracts: container args are options the binary accepts (its --help),
//     probes hit the port --health-listen opens and the right health service (rad-server's:
//     /healthz on its --metrics port), TLS files come from the Secret and workers verify a TLS
//     server with --tls-ca,
//     termination grace covers --drain-seconds, Services/PDBs/ScaledObjects/HPAs select what
//     exists (and one autoscaler per Deployment), token files come from the Secret, autoscaling queries name metrics rad-server
//     really exports, and a GPU overlay really asks for a GPU.
//
//   node validate.mjs --bin BUILD_BIN --metrics SCRAPE.txt NAME=RENDERED.yaml...
// Prints one line per problem ("NAME: kind/name: ..."), exit 1 if any, else 0.
import fs from "node:fs";
import path from "node:path";
import { execFileSync } from "node:child_process";
import { createRequire } from "node:module";
import { parseAllDocuments } from "yaml";
import ts from "typescript";

const require = createRequire(import.meta.url);
const here = path.dirname(new URL(import.meta.url).pathname);

const args = process.argv.slice(2);
let binDir = "";
let metricsText = "";
const inputs = [];
for (let i = 0; i < args.length; ++i) {
  if (args[i] === "--bin") binDir = args[++i];
  else if (args[i] === "--metrics") metricsText = fs.readFileSync(args[++i], "utf8");
  else if (args[i].includes("=")) {
    const [name, file] = args[i].split("=", 2);
    inputs.push({ name, file });
  } else {
    console.error(`validate.mjs: unknown argument ${args[i]}`);
    process.exit(2);
  }
}
if (!binDir || !metricsText || inputs.length === 0) {
  console.error("usage: node validate.mjs --bin BUILD_BIN --metrics SCRAPE.txt NAME=FILE.yaml...");
  process.exit(2);
}

const problems = [];
const report = (set, obj, msg) =>
  problems.push(`${set}: ${obj ? `${obj.kind}/${obj.metadata?.name}: ` : ""}${msg}`);

// apiVersion + kind -> [module of the model, interface name]
function modelOf(apiVersion, kind) {
  if (apiVersion === "keda.sh/v1alpha1")
    return [`@kubernetes-models/keda/keda.sh/v1alpha1/${kind}`, `I${kind}`];
  return [`kubernetes-models/${apiVersion}/${kind}`, `I${kind}`];  // "v1" or "group/version"
}

// The options each binary accepts, from its own --help (the image's entrypoint is
// `rad-server`, `rad-baker serve`, `rad-tracer serve`).
const entrypoints = {
  "rad-server": ["rad-server"],
  "rad-baker": ["rad-baker", "serve"],
  "rad-tracer": ["rad-tracer", "serve"],
};
const optionsOf = {};
for (const [image, [exe, ...sub]] of Object.entries(entrypoints)) {
  const help = execFileSync(path.join(binDir, exe), [...sub, "--help"], { encoding: "utf8" });
  optionsOf[image] = new Set(help.match(/--[a-z][a-z0-9-]*/g) || []);
}
const metricNames = new Set(
  metricsText.split("\n").filter((l) => l && !l.startsWith("#")).map((l) => l.split(/[{ ]/)[0]),
);

const flag = (c, name) => {
  for (const a of c.args || []) {
    if (a === name) return "";
    if (a.startsWith(`${name}=`)) return a.slice(name.length + 1);
  }
  return undefined;
};
const imageRole = (image) => Object.keys(entrypoints).find((r) => image.split("/").pop().split(":")[0] === r);
const matches = (selector, labels) =>
  Object.entries(selector || {}).every(([k, v]) => labels?.[k] === v) && Object.keys(selector || {}).length > 0;

const tsSources = [];
for (const { name: set, file } of inputs) {
  const docs = parseAllDocuments(fs.readFileSync(file, "utf8")).map((d) => {
    if (d.errors.length) report(set, null, `YAML: ${d.errors[0].message}`);
    return d.toJS();
  }).filter(Boolean);
  if (docs.length === 0) report(set, null, "no objects (did rendering fail?)");

  // 1. Schemas. 2. Collect a TypeScript check of each object.
  const imports = [];
  const decls = [];
  for (const [i, obj] of docs.entries()) {
    if (!obj.apiVersion || !obj.kind) {
      report(set, null, `document ${i}: no apiVersion/kind`);
      continue;
    }
    const [mod, iface] = modelOf(obj.apiVersion, obj.kind);
    let Model;
    try {
      Model = require(mod)[obj.kind];
    } catch {
      report(set, obj, `no schema for ${obj.apiVersion} ${obj.kind}`);
      continue;
    }
    // kustomize wraps generated Secret data at 70 columns; the API server's base64 decoder
    // skips those newlines, the schema's "byte" format does not.
    if (obj.kind === "Secret")
      for (const k of Object.keys(obj.data || {})) obj.data[k] = String(obj.data[k]).replace(/\s+/g, "");
    try {
      new Model(obj).validate();
    } catch (e) {
      report(set, obj, `schema: ${e.message}`);
    }
    imports.push(`import type { ${iface} as T${i} } from "${mod}";`);
    decls.push(`// ${obj.kind}/${obj.metadata?.name}\nexport const d${i}: T${i} = ${JSON.stringify(obj, null, 1)};`);
  }
  tsSources.push({ set, text: `${imports.join("\n")}\n${decls.join("\n")}\n` });

  // 3. Contracts.
  const byKind = (k) => docs.filter((d) => d.kind === k);
  const workloads = [...byKind("Deployment"), ...byKind("StatefulSet")];
  const services = byKind("Service");
  const secrets = byKind("Secret");
  for (const w of workloads) {
    const pod = w.spec?.template?.spec || {};
    const podLabels = w.spec?.template?.metadata?.labels || {};
    if (!matches(w.spec?.selector?.matchLabels, podLabels))
      report(set, w, "selector.matchLabels does not match the pod template's labels");
    if (w.kind === "StatefulSet") {
      const gov = services.find((s) => s.metadata.name === w.spec.serviceName);
      if (!gov || gov.spec.clusterIP !== "None")
        report(set, w, `serviceName ${w.spec.serviceName} is not a headless Service here`);
    }
    const volumes = Object.fromEntries(
      [...(pod.volumes || []), ...(w.spec.volumeClaimTemplates || []).map((t) => ({ name: t.metadata.name, claim: t }))].map((v) => [v.name, v]),
    );
    for (const c of pod.containers || []) {
      const role = imageRole(c.image || "");
      if (!role) continue;
      const env = new Set((c.env || []).map((e) => e.name));
      for (const a of c.args || []) {
        const opt = a.split("=")[0];
        if (!optionsOf[role].has(opt)) report(set, w, `${c.name}: ${role} has no option ${opt}`);
        for (const ref of a.matchAll(/\$\(([A-Z_][A-Z0-9_]*)\)/g))
          if (!env.has(ref[1])) report(set, w, `${c.name}: ${a} refers to undefined env ${ref[1]}`);
      }
      const grace = pod.terminationGracePeriodSeconds ?? 30;
      const ports = new Map((c.ports || []).map((p) => [p.containerPort, p.name]));
      const probeCheck = (probe, what, port, service) => {
        if (!probe?.grpc) return report(set, w, `${c.name}: ${what} is not a gRPC health probe`);
        if (probe.grpc.port !== port)
          report(set, w, `${c.name}: ${what} probes port ${probe.grpc.port}, the health service listens on ${port}`);
        if ((probe.grpc.service || "") !== service)
          report(set, w, `${c.name}: ${what} asks for health service "${probe.grpc.service || ""}", expected "${service}"`);
      };
      const portOf = (addr) => Number((addr || "").split(":").pop());
      // rad-server's probes: GET /healthz on the --metrics port (gRPC probes cannot do TLS).
      const httpCheck = (probe, what, port) => {
        if (!probe?.httpGet) return report(set, w, `${c.name}: ${what} is not an HTTP probe of /healthz`);
        const p = probe.httpGet.port;
        const num = typeof p === "string" ? [...ports].find(([, n]) => n === p)?.[0] : p;
        if (num !== port)
          report(set, w, `${c.name}: ${what} probes port ${p}, --metrics listens on ${port}`);
        if (probe.httpGet.path !== "/healthz")
          report(set, w, `${c.name}: ${what} probes ${probe.httpGet.path}, rad-server answers /healthz`);
      };
      if (role === "rad-server") {
        const port = portOf(flag(c, "--listen"));
        if (!ports.has(port)) report(set, w, `${c.name}: --listen port ${port} is not a containerPort`);
        const mport = portOf(flag(c, "--metrics"));
        if (!ports.has(mport)) report(set, w, `${c.name}: --metrics port ${mport} is not a containerPort`);
        for (const p of ["startupProbe", "livenessProbe", "readinessProbe"])
          if (c[p] || p !== "startupProbe") httpCheck(c[p], p, mport);
        const g = Number(flag(c, "--shutdown-grace-seconds") ?? 5);
        if (grace < g + 5) report(set, w, `terminationGracePeriodSeconds ${grace} < --shutdown-grace-seconds ${g} + 5`);
      } else {
        const hl = flag(c, "--health-listen");
        if (!hl) report(set, w, `${c.name}: no --health-listen (the probes need it)`);
        const port = portOf(hl);
        if (!ports.has(port)) report(set, w, `${c.name}: --health-listen port ${port} is not a containerPort`);
        probeCheck(c.livenessProbe, "livenessProbe", port, "");
        probeCheck(c.readinessProbe, "readinessProbe", port, "radiosity.v1.Worker");
        const drain = Number(flag(c, "--drain-seconds") ?? 30);
        if (grace < drain + 10)
          report(set, w, `terminationGracePeriodSeconds ${grace} < --drain-seconds ${drain} + 10: pods are killed before they hand tasks back`);
        const target = flag(c, "--server") || "";
        const [host, p] = target.split(":");
        const svc = services.find((s) => s.metadata.name === host);
        if (!svc || !svc.spec.ports.some((sp) => sp.port === Number(p)))
          report(set, w, `${c.name}: --server ${target} is not a Service port here`);
        if (set.includes("gpu") && role === "rad-baker") {
          const r = c.resources || {};
          if (String(r.limits?.["nvidia.com/gpu"]) !== "1")
            report(set, w, `${c.name}: a GPU baker must limit nvidia.com/gpu to 1`);
          const caps = (c.env || []).find((e) => e.name === "NVIDIA_DRIVER_CAPABILITIES")?.value || "";
          if (!caps.split(",").includes("graphics"))
            report(set, w, `${c.name}: NVIDIA_DRIVER_CAPABILITIES must include graphics (EGL)`);
          if (flag(c, "--gpu") === undefined) report(set, w, `${c.name}: a GPU baker needs --gpu`);
        }
      }
      // Token and TLS files: a file under a mount of a Secret volume that has that key.
      for (const opt of ["--token-file", "--client-token-file", "--worker-token-file",
        "--tls-cert", "--tls-key", "--tls-ca"]) {
        const f = flag(c, opt);
        if (f === undefined) continue;
        const m = (c.volumeMounts || []).find((vm) => f.startsWith(`${vm.mountPath}/`));
        const vol = m && volumes[m.name];
        if (!vol?.secret) {
          report(set, w, `${c.name}: ${opt} ${f} is not in a Secret volume`);
          continue;
        }
        const secret = secrets.find((s) => s.metadata.name === vol.secret.secretName);
        if (!secret) {
          report(set, w, `${c.name}: Secret ${vol.secret.secretName} is not here`);
          continue;
        }
        const rel = f.slice(m.mountPath.length + 1);
        const key = vol.secret.items ? vol.secret.items.find((it) => it.path === rel)?.key : rel;
        if (!key || !(key in (secret.data || {}) || key in (secret.stringData || {})))
          report(set, w, `${c.name}: ${opt} ${f}: no key for it in Secret ${secret.metadata.name}`);
      }
      for (const vm of c.volumeMounts || [])
        if (!volumes[vm.name]) report(set, w, `${c.name}: volumeMount ${vm.name} has no volume`);
    }
  }
  // TLS: workers verify a TLS server (--tls-ca); without TLS every program carrying a token
  // off loopback needs --insecure, or it refuses to start.
  const containers = workloads.flatMap((w) =>
    (w.spec?.template?.spec?.containers || []).map((c) => [w, c, imageRole(c.image || "")]));
  const server = containers.find(([, , r]) => r === "rad-server");
  const serverTls = server && flag(server[1], "--tls-cert") !== undefined;
  for (const [w, c, role] of containers) {
    if (!role) continue;
    if (serverTls && flag(c, "--insecure") !== undefined)
      report(set, w, `${c.name}: --insecure although rad-server serves TLS`);
    if (role === "rad-server") {
      if (!serverTls && flag(c, "--insecure") === undefined)
        report(set, w, `${c.name}: tokens without TLS: needs --tls-cert/--tls-key (or --insecure)`);
      continue;
    }
    if (serverTls && flag(c, "--tls-ca") === undefined)
      report(set, w, `${c.name}: rad-server serves TLS: the worker needs --tls-ca to verify it`);
    if (server && !serverTls && flag(c, "--tls-ca") !== undefined)
      report(set, w, `${c.name}: --tls-ca but rad-server serves no TLS`);
    if (!serverTls && flag(c, "--insecure") === undefined)
      report(set, w, `${c.name}: a token without TLS: needs --tls-ca (or --insecure)`);
  }
  for (const s of services) {
    const pods = workloads.filter((w) => matches(s.spec.selector, w.spec.template.metadata.labels));
    if (pods.length === 0) report(set, s, "selects no pods");
    for (const p of s.spec.ports || []) {
      if (typeof p.targetPort !== "string") continue;
      const named = pods.some((w) => w.spec.template.spec.containers.some((c) => (c.ports || []).some((cp) => cp.name === p.targetPort)));
      if (!named) report(set, s, `targetPort ${p.targetPort} is no container port of the pods it selects`);
    }
  }
  for (const pdb of byKind("PodDisruptionBudget"))
    if (!workloads.some((w) => matches(pdb.spec.selector?.matchLabels, w.spec.template.metadata.labels)))
      report(set, pdb, "selects no workload");
  const autoscaled = new Map();  // Deployment -> what scales it (two autoscalers would fight)
  const scaledBy = (obj, name) => {
    if (autoscaled.has(name))
      report(set, obj, `${name} is already scaled by ${autoscaled.get(name)}: use one autoscaler`);
    autoscaled.set(name, `${obj.kind}/${obj.metadata.name}`);
  };
  const sampleHas = (metric, label, value) =>
    metricsText.split("\n").some((l) => l.startsWith(`${metric}{`) && l.includes(`${label}="${value}"`));
  for (const hpa of byKind("HorizontalPodAutoscaler")) {
    const t = hpa.spec.scaleTargetRef;
    if (!workloads.some((w) => w.kind === t.kind && w.metadata.name === t.name))
      report(set, hpa, `scaleTargetRef ${t.kind}/${t.name} is not here`);
    scaledBy(hpa, t.name);
    for (const m of hpa.spec.metrics || []) {
      if (m.type !== "External") continue;
      const name = m.external.metric.name;
      if (!metricNames.has(name)) report(set, hpa, `external metric ${name}: rad-server does not export it`);
      for (const [k, v] of Object.entries(m.external.metric.selector?.matchLabels || {}))
        if (!sampleHas(name, k, v)) report(set, hpa, `selects ${name}{${k}="${v}"}, which rad-server never exports`);
    }
  }
  for (const so of byKind("ScaledObject")) {
    scaledBy(so, so.spec.scaleTargetRef.name);
    const t = so.spec.scaleTargetRef;
    if (!workloads.some((w) => w.kind === (t.kind || "Deployment") && w.metadata.name === t.name))
      report(set, so, `scaleTargetRef ${t.name} is not a Deployment here`);
    for (const trig of so.spec.triggers || []) {
      const q = trig.metadata?.query || "";
      for (const m of q.match(/\brad_[a-z_]+/g) || [])
        if (!metricNames.has(m)) report(set, so, `query names ${m}, which rad-server does not export`);
      for (const sel of q.matchAll(/(rad_[a-z_]+)\{([^}]*)\}/g))
        for (const lv of sel[2].split(",").map((x) => x.trim()).filter(Boolean)) {
          const [k, v] = lv.split("=");
          if (!sampleHas(sel[1], k, v.replace(/"/g, "")))
            report(set, so, `query selects ${sel[1]}{${lv}}, which rad-server never exports`);
        }
    }
  }
}

// 2. Unknown fields: one TypeScript program, one file per rendered set.
const files = tsSources.map(({ set, text }, i) => {
  const f = path.join(here, `.check-${process.pid}-${i}.ts`);
  fs.writeFileSync(f, text);
  return { f, set };
});
try {
  const program = ts.createProgram(files.map((x) => x.f), {
    noEmit: true,
    strict: true,
    skipLibCheck: true,
    module: ts.ModuleKind.NodeNext,
    moduleResolution: ts.ModuleResolutionKind.NodeNext,
    target: ts.ScriptTarget.ES2022,
    types: [],
  });
  for (const d of ts.getPreEmitDiagnostics(program)) {
    const set = files.find((x) => x.f === d.file?.fileName)?.set || "typescript";
    let where = "";
    if (d.file && d.start !== undefined) {
      // Name the object: the comment line above its declaration.
      const before = d.file.text.slice(0, d.start);
      const m = [...before.matchAll(/^\/\/ (.*)$/gm)].pop();
      if (m) where = `${m[1]}: `;
    }
    problems.push(`${set}: ${where}${ts.flattenDiagnosticMessageText(d.messageText, " ")}`);
  }
} finally {
  for (const { f } of files) fs.rmSync(f, { force: true });
}

for (const p of problems) console.log(p);
console.log(`validate.mjs: ${inputs.map((x) => x.name).join(", ")}: ${problems.length} problem(s)`);
process.exit(problems.length ? 1 : 0);
