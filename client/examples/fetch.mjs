// ARTProF over HTTP from Node 20 (or a browser) with plain fetch: no dependencies.
//
//   node fetch.mjs [BASE_URL]          BASE_URL defaults to http://127.0.0.1:8000
//   ARTPROF_TOKEN=secret node fetch.mjs   when the server has ARTPROF_API_TOKEN set
//
// Each step prints one line "step: ...". Errors have one body everywhere:
// {"error", "message", "details"} (details has line/column for a syntax error).

const base = process.argv[2] ?? process.env.ARTPROF_URL ?? "http://127.0.0.1:8000";
const token = process.env.ARTPROF_TOKEN;
const auth = token ? { Authorization: `Bearer ${token}` } : {};

class ApiError extends Error {
  constructor(status, body) {
    super(`HTTP ${status} ${body.error}: ${body.message}`);
    this.status = status;
    this.body = body; // ErrorBody: {error, message, details, status?}
  }
}

// JSON in, JSON out; throws ApiError with the server's error body on a 4xx/5xx.
async function call(method, path, body) {
  const reply = await fetch(base + path, {
    method,
    headers: { ...auth, ...(body === undefined ? {} : { "Content-Type": "application/json" }) },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await reply.json();
  if (!reply.ok) throw new ApiError(reply.status, data);
  return data;
}

const local = (iri) => iri.split(/[#/]/).pop();

// Health (no token needed).
console.log(`health: ${(await call("GET", "/health")).status}`);

// One-shot query (json_prolog once / all_solutions): every solution, or up to limit.
const once = await call("POST", "/query", {
  query: "rdfs_subclass_of(C, artprof:'Fruit')",
  limit: 10,
});
console.log(`one-shot: ${once.solutions.map((s) => local(s.C)).sort().join(" ")}`);

// Incremental protocol: open a query, ask for solutions one at a time, finish it.
const { id } = await call("POST", "/queries", { query: "member(X, [a, b, c])", mode: "incremental" });
const solutions = [];
for (;;) {
  const next = await call("POST", `/queries/${encodeURIComponent(id)}/next`);
  if (next.status !== "OK") break; // NO_SOLUTION: the query has no more
  solutions.push(next.solution.X);
}
const { finished } = await call("DELETE", `/queries/${encodeURIComponent(id)}`);
console.log(`incremental: id=${id} solutions=${solutions.join(" ")} finished=${finished}`);

// A syntax error: HTTP 400 with the error body.
try {
  await call("POST", "/query", { query: "member(X, [a" });
} catch (error) {
  if (!(error instanceof ApiError)) throw error;
  const { line, column } = error.body.details;
  console.log(`error: ${error.body.error} http=${error.status} line=${line} column=${column}`);
}

// SPARQL 1.1 protocol: POST a form, results as application/sparql-results+json.
const sparql = await fetch(`${base}/sparql`, {
  method: "POST",
  headers: { ...auth, Accept: "application/sparql-results+json" },
  body: new URLSearchParams({
    query:
      "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n" +
      "SELECT ?c WHERE { ?c rdfs:subClassOf <http://artprof.org/ontology#Fruit> } ORDER BY ?c",
  }),
});
const results = await sparql.json();
console.log(`sparql: ${results.results.bindings.map((b) => local(b.c.value)).join(" ")}`);

// Perception: one vision_msgs/Detection3DArray (ROS 2 message as JSON).
const ingest = await call("POST", "/detections", {
  header: { stamp: { sec: 1700000000, nanosec: 0 }, frame_id: "map" },
  detections: [
    {
      id: "apple_1",
      results: [{ hypothesis: { class_id: "apple", score: 0.95 } }],
      bbox: {
        center: { position: { x: 0.4, y: 0.1, z: 0.8 } },
        size: { x: 0.08, y: 0.08, z: 0.08 },
      },
    },
  ],
});
const seen = ingest.objects.map((o) => `${local(o.object)}:${local(o.class)}:${o.status}`);
console.log(`detections: ${seen.join(" ")} perceptions=${ingest.perceptions}`);
