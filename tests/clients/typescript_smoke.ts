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
const result: Schemas["MixingResponse"] | undefined = mixed.data;
check(result !== undefined && result.matrix.length === result.outputs.length, "mixing");
const key = result?.cache_key ?? "";
const roll: number | undefined = result?.diagnostics.max_demand.roll;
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
console.log(`typescript client: ${parsed} calls parsed into their declared types`);
