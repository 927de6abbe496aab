// A client no one wrote by hand: the types come from client/openapi.json
// (openapi-typescript -> schema.d.ts), the calls are openapi-fetch's. tsc --strict
// checks every path, parameter and body below against the contract.
//
//   node build/demo.js http://127.0.0.1:8000 [token]
//
// Prints one JSON line per step, for the test (and a reader) to check.

import createClient from "openapi-fetch";
import type { components, paths } from "./schema.js";

type Schemas = components["schemas"];
type Triple = Schemas["TripleIn"];
type Detections = Schemas["Detection3DArray"];

const baseUrl = process.argv[2] ?? "http://127.0.0.1:8000";
const token = process.argv[3];
const api = createClient<paths>({
  baseUrl,
  headers: token ? { Authorization: `Bearer ${token}` } : {},
});

function show(step: string, value: unknown): void {
  console.log(JSON.stringify({ step, ...(value as object) }));
}

// openapi-fetch gives { data } or { error: ErrorBody } (the documented error model).
function must<T>(
  what: string,
  reply: { data?: T; error?: Schemas["ErrorBody"] | unknown; response: Response },
): T {
  if (reply.data === undefined) {
    throw new Error(`${what}: HTTP ${reply.response.status} ${JSON.stringify(reply.error)}`);
  }
  return reply.data;
}

// ------------------------------------------------------------------ the world
// The robot at the origin with a 0.6 m reach; the apple within reach, the plate not.
const OBJECTS = "http://artprof.org/kb/object/";
const ROBOT = "http://artprof.org/kb/robot/youbot1";
const things: Record<string, { label: string; x: number; y: number; z: number; size: number }> = {
  apple_1: { label: "apple", x: 0.4, y: 0.1, z: 0.8, size: 0.08 },
  plate_1: { label: "plate", x: 2.0, y: 1.5, z: 0.75, size: 0.25 },
};
const robot = { x: 0, y: 0 };
let clock = 1_700_000_000;

function detections(): Detections {
  clock += 1;
  return {
    header: { stamp: { sec: clock, nanosec: 0 }, frame_id: "map" },
    detections: Object.entries(things).map(([id, t]) => ({
      id,
      results: [{ hypothesis: { class_id: t.label, score: 0.95 } }],
      bbox: {
        center: { position: { x: t.x, y: t.y, z: t.z } },
        size: { x: t.size, y: t.size, z: t.size },
      },
    })),
  };
}

function double(value: number): Triple["object"] {
  return { value, datatype: "xsd:double" };
}

function facts(): Triple[] {
  return [
    { subject: ROBOT, predicate: "rdf:type", object: "artprof:YouBot" },
    { subject: ROBOT, predicate: "artprof:positionX", object: double(robot.x) },
    { subject: ROBOT, predicate: "artprof:positionY", object: double(robot.y) },
    { subject: ROBOT, predicate: "artprof:armReach", object: double(0.6) },
  ];
}

// ---------------------------------------------------------------------- steps

async function main(): Promise<void> {
  const health = must("health", await api.GET("/health"));
  show("health", { status: health.status, version: health.version });

  // json_prolog's incremental protocol: query, next_solution until none, finish.
  const created = must(
    "createQuery",
    await api.POST("/queries", { body: { query: "member(X, [a, b, c])", mode: "incremental" } }),
  );
  const solutions: unknown[] = [];
  for (;;) {
    const next = must(
      "nextSolution",
      await api.POST("/queries/{query_id}/next", { params: { path: { query_id: created.id } } }),
    );
    if (next.status === "NO_SOLUTION") break;
    solutions.push(next.solution);
  }
  const finished = must(
    "finishQuery",
    await api.DELETE("/queries/{query_id}", { params: { path: { query_id: created.id } } }),
  );
  show("query", { id: created.id, solutions, finished: finished.finished });

  // A documented error: the body is ErrorBody, with line/column of the syntax error.
  const bad = await api.POST("/query", { body: { query: "member(X, [a" } });
  show("error", { http: bad.response.status, ...(bad.error as Schemas["ErrorBody"]) });

  const ingest = must("postDetections", await api.POST("/detections", { body: detections() }));
  show("detections", {
    objects: ingest.objects.map((o) => ({ object: o.object, class: o.class, status: o.status })),
  });
  must("assertTriples", await api.POST("/triples", { body: { triples: facts() } }));

  const plan = must(
    "createPlan",
    await api.POST("/plans", { body: { task: "artprof:TakeAnAppleToPlate" } }),
  );
  const path = { plan_id: plan.id };
  let state = must("nextAction", await api.GET("/plans/{plan_id}/next", { params: { path } }));
  const actions: string[] = [];
  for (let i = 0; i < 20 && !state.done; i++) {
    const action = state.action;
    if (action === undefined || action === null || state.step == null) {
      throw new Error(`a running plan without a step: ${JSON.stringify(state)}`);
    }
    const kind = action.type.split("#").pop() ?? action.type;
    const target = (action.objectActedOn ?? "").replace(OBJECTS, "");
    actions.push(kind + "(" + target + ")");
    // As the scripted world does: every step succeeds; navigating moves the robot
    // next to its target, and the robot reports where it is now.
    const goal = things[target];
    if (kind === "NavigatingTo" && goal !== undefined) {
      robot.x = goal.x - 0.3;
      robot.y = goal.y;
    }
    state = must(
      "reportResult",
      await api.POST("/plans/{plan_id}/actions/{step}/result", {
        params: { path: { plan_id: plan.id, step: state.step } },
        body: { status: "succeeded", facts: facts() },
      }),
    );
  }
  show("plan", { id: plan.id, done: state.done, status: state.status, actions });
}

main().catch((error: unknown) => {
  console.error(error);
  process.exit(1);
});
