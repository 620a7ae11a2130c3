// Smoke test of the TypeScript client generated from openapi/openapi.json (types by
// openapi-typescript, calls by openapi-fetch), compiled with `tsc --strict` and run against a
// running server: every operation and every representation, each answer read as its
// declared type with no cast.
//
//     node out/typescript_smoke.js http://127.0.0.1:PORT
import { readFileSync } from "node:fs";
import createClient from "openapi-fetch";
import type { components, paths } from "./schema.js";

type Schemas = components["schemas"];
const url = process.argv[2];
const root = process.argv[3];
const client = createClient<paths>({ baseUrl: url });
let parsed = 0;

function check(condition: boolean, what: string): void {
  if (!condition) throw new Error(what);
  parsed += 1;
}

function fixture(name: string): Schemas["MixingRequest"] {
  return JSON.parse(readFileSync(`${root}/fixtures/${name}.request.json`, "utf8"));
}

const health = await client.GET("/healthz");
check(health.data?.status === "ok", "healthz");
const ready = await client.GET("/readyz");
check(ready.data?.status === "ready", "readyz");
const scrape = await client.GET("/metrics", { parseAs: "text" });
check((scrape.data ?? "").includes("mixlogic_cache_hits_total"), "metrics");

const request = fixture("multi_boost_6dof");
const mixed = await client.POST("/v1/mixing", { body: request });
// Every member is there without `?fields=`; the type leaves each but `cache_key` optional,
// as a selection may leave it out.
const result: Schemas["MixingResponse"] | undefined = mixed.data;
check(
  result?.matrix !== undefined && result.matrix.length === result.outputs?.length,
  "mixing",
);
const key = result?.cache_key ?? "";
const roll: number | undefined = result?.diagnostics?.max_demand.roll;
check(roll !== undefined && roll > 0, "max_demand by DOF");
for (const path of ["/v1/mixing/csv", "/v1/mixing/matlab", "/v1/mixing/flixan"] as const) {
  const text = await client.POST(path, { body: request, parseAs: "text" });
  check(typeof text.data === "string" && text.data.length > 0, path);
}
const fetched = await client.GET("/v1/mixing/{cache_key}", { params: { path: { cache_key: key } } });
check(fetched.data?.cache_key === key, "get by key");
for (const path of [
  "/v1/mixing/{cache_key}/csv",
  "/v1/mixing/{cache_key}/matlab",
  "/v1/mixing/{cache_key}/flixan",
] as const) {
  const text = await client.GET(path, { params: { path: { cache_key: key } }, parseAs: "text" });
  check(typeof text.data === "string" && text.data.length > 0, path);
}
// Asking for less: the members named, and `cache_key`; the others are absent.
const slim = await client.POST("/v1/mixing", {
  body: request,
  params: { query: { fields: "matrix,diagnostics" } },
});
check(
  slim.data?.cache_key === key &&
    slim.data.matrix?.length === result?.matrix?.length &&
    slim.data.outputs === undefined,
  "fields",
);
const etag = fetched.response.headers.get("etag") ?? "";
const notModified = await client.GET("/v1/mixing/{cache_key}", {
  params: { path: { cache_key: key }, header: { "If-None-Match": etag } },
});
check(notModified.response.status === 304 && notModified.data === undefined, "304");
const precondition = await client.POST("/v1/mixing", {
  body: request,
  params: { header: { "If-None-Match": etag } },
});
check(precondition.error?.type === "urn:mixlogic:problem:precondition-failed", "412");

const deficient = fixture("multi_boost_6dof");
const vehicle = deficient.vehicle;
check(vehicle !== undefined && vehicle !== null, "the fixture states a vehicle");
if (vehicle) {
  vehicle.engines = (vehicle.engines ?? []).slice(0, 1);
}
deficient.dofs = ["roll", "pitch", "yaw"];
const refused = await client.POST("/v1/mixing", { body: deficient });
const problem = refused.error;
if (problem?.type === "urn:mixlogic:problem:rank-deficient") {
  // Narrowed by the discriminator: the rank diagnostics are typed.
  const rank: number = problem.rank;
  const unreachable: string[] = problem.unreachable;
  check(rank < problem.required_rank && unreachable.length > 0, "rank-deficient members");
} else {
  throw new Error(`expected a rank-deficient problem, got ${JSON.stringify(problem)}`);
}

const base = fixture("shuttle_ascent_3rot");
const demands = [base.dofs.map((_, index) => (index === 0 ? 0.1 : 0))];
const saturation = await client.POST("/v1/saturation", {
  body: { dofs: base.dofs, vehicle: base.vehicle, demands },
});
check(saturation.data?.saturation.length === 1, "saturation");
const allocation = await client.POST("/v1/allocate", {
  body: { dofs: base.dofs, vehicle: base.vehicle, demands, method: "wls" },
});
check(allocation.data?.results.length === 1, "allocate");
// A stated effectiveness matrix instead of a vehicle: a quadrotor, rotor commands 0 to 9600.
const quadrotor: Schemas["EffectivenessDocument"] = {
  matrix: [
    [0.02, -0.02, -0.02, 0.02],
    [0.014, 0.014, -0.014, -0.014],
    [0.061, -0.061, 0.061, -0.061],
    [-0.0004, -0.0004, -0.0004, -0.0004],
  ],
  outputs: [1, 2, 3, 4].map((i) => ({ name: `M${i}`, min: 0, max: 9600, unit: "pprz" })),
};
const rotors = await client.POST("/v1/allocate", {
  body: {
    dofs: ["roll", "pitch", "yaw", "az"],
    effectiveness: quadrotor,
    method: "wls",
    demands: [[1, 0.5, 0, -10]],
  },
});
const rotorCommands: number[] = rotors.data?.results[0]?.commands ?? [];
check(
  rotorCommands.length === 4 && rotorCommands.every((c) => c >= -1e-9 && c <= 9600 + 1e-9),
  "allocate over a stated effectiveness",
);
const whatIf = await client.POST("/v1/mixing/failures", {
  body: { dofs: base.dofs, vehicle: base.vehicle },
});
check((whatIf.data?.cases.length ?? 0) > 0, "failures");

// The README's trajectory: typed patches, the last point refused in place.
const points: Schemas["BatchPoint"][] = [
  { t: 55 },
  { t: 56, patch: { mass: 98000 } },
  { t: 57, patch: { mass: -1 } },
];
const batch: Schemas["BatchRequest"] = { dofs: base.dofs, vehicle: base.vehicle, points };
const document = await client.POST("/v1/mixing/batch", { body: batch });
const refusedPoint = document.data?.results[2]?.error;
check(refusedPoint?.type === "urn:mixlogic:problem:invalid-request", "batch point error");
const leastRoll = document.data?.summary.least_authority.roll?.max_demand;
check(leastRoll !== undefined && leastRoll > 0, "least authority by DOF");
const lines = await client.POST("/v1/mixing/batch/ndjson", { body: batch, parseAs: "text" });
const rows = (lines.data ?? "").trim().split("\n");
const pointLines: Schemas["PointDocument"][] = rows.slice(0, -1).map((line) => JSON.parse(line));
const summaryLine: Schemas["BatchSummaryLine"] = JSON.parse(rows[rows.length - 1] ?? "{}");
check(pointLines.length === 3 && summaryLine.summary.invalid === 1, "ndjson");
const table = await client.POST("/v1/mixing/batch/csv", { body: batch, parseAs: "text" });
const header = (table.data ?? "").split("\n")[0] ?? "";
check(header.startsWith("t,output,") && header.endsWith(",error"), "batch csv");

// Burnout along a trajectory: the engine's rows stay, as zeros, marked off; a point with its
// own failures.
const engines = base.vehicle?.engines ?? [];
const first = engines[0]?.name ?? "";
const burnout = await client.POST("/v1/mixing/batch", {
  body: {
    dofs: base.dofs,
    vehicle: base.vehicle,
    points: [
      { t: 0 },
      { t: 1, patch: { engines: engines.map((e) => (e.name === first ? { ...e, thrust: 0 } : e)) } },
      { t: 2, failures: [{ effector: first, mode: "off" }] },
    ],
  },
  params: { query: { fields: "matrix,outputs" } },
});
const [start, off, failed] = burnout.data?.results ?? [];
check(
  off?.matrix?.length === start?.matrix?.length &&
    (off?.matrix?.[0] ?? [1]).every((value) => value === 0) &&
    off?.outputs?.[0]?.off === true &&
    failed?.outputs?.[0]?.failed === true,
  "engine off and per-point failures",
);
console.log(`typescript client: ${parsed} calls parsed into their declared types`);
