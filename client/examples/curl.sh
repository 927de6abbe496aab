#!/usr/bin/env bash
# ARTProF over HTTP with nothing but bash, curl and python3 (for JSON; no jq needed).
#
#   ./curl.sh [BASE_URL]          BASE_URL defaults to http://127.0.0.1:8000
#   ARTPROF_TOKEN=secret ./curl.sh   when the server has ARTPROF_API_TOKEN set
#
# Each step prints one line "step: ...". Errors have one body everywhere:
# {"error", "message", "details"} (details has line/column for a syntax error).
set -euo pipefail

BASE="${1:-${ARTPROF_URL:-http://127.0.0.1:8000}}"
AUTH=()  # ${AUTH[@]+...} below: an empty array trips set -u in bash < 4.4 (macOS)
if [[ -n "${ARTPROF_TOKEN:-}" ]]; then
  AUTH=(-H "Authorization: Bearer ${ARTPROF_TOKEN}")
fi

# call METHOD PATH [JSON BODY]: the response body; exits non-zero on an HTTP error.
call() {
  local method=$1 path=$2
  shift 2
  if [[ $# -gt 0 ]]; then
    curl -sS --fail-with-body -X "$method" ${AUTH[@]+"${AUTH[@]}"} \
      -H 'Content-Type: application/json' --data "$1" "$BASE$path"
  else
    curl -sS --fail-with-body -X "$method" ${AUTH[@]+"${AUTH[@]}"} "$BASE$path"
  fi
}

# json EXPR: evaluate a Python expression over the JSON on stdin (bound to `d`).
json() {
  python3 -c 'import json, sys; d = json.load(sys.stdin); print(eval(sys.argv[1]))' "$1"
}

# Health (no token needed).
echo "health: $(call GET /health | json 'd["status"]')"

# One-shot query (json_prolog once / all_solutions): every solution, or up to limit.
call POST /query '{"query": "rdfs_subclass_of(C, artprof:'"'"'Fruit'"'"')", "limit": 10}' \
  | json '"one-shot: " + " ".join(sorted(s["C"].split("#")[1] for s in d["solutions"]))'

# Incremental protocol: open a query, ask for solutions one at a time, finish it.
ID=$(call POST /queries '{"query": "member(X, [a, b, c])", "mode": "incremental"}' | json 'd["id"]')
SOLUTIONS=()
while :; do
  NEXT=$(call POST "/queries/$ID/next")
  [[ $(json 'd["status"]' <<<"$NEXT") == OK ]] || break
  SOLUTIONS+=("$(json 'd["solution"]["X"]' <<<"$NEXT")")
done
FINISHED=$(call DELETE "/queries/$ID" | json 'd["finished"]')
echo "incremental: id=$ID solutions=${SOLUTIONS[*]} finished=$FINISHED"

# A syntax error: HTTP 400 with the error body (curl's --fail-with-body still prints it).
ERROR=$(call POST /query '{"query": "member(X, [a"}' 2>/dev/null || true)
json '"error: {} line={} column={}".format(d["error"], d["details"]["line"], d["details"]["column"])' <<<"$ERROR"

# SPARQL 1.1 protocol: GET with ?query=, results as application/sparql-results+json.
curl -sS --fail-with-body -G ${AUTH[@]+"${AUTH[@]}"} -H 'Accept: application/sparql-results+json' \
  --data-urlencode 'query=PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
SELECT ?c WHERE { ?c rdfs:subClassOf <http://artprof.org/ontology#Fruit> } ORDER BY ?c' \
  "$BASE/sparql" \
  | json '"sparql: " + " ".join(b["c"]["value"].split("#")[1] for b in d["results"]["bindings"])'
