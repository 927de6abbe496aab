// ARTProF console: plain JavaScript over the server's public API (no build step, no
// libraries, nothing fetched from another host). Every value from the server is put in
// the page as text (DOM nodes, never innerHTML), so a hostile IRI cannot inject markup.
"use strict";

const TOKEN_KEY = "artprof.token";
const HISTORY_KEY = "artprof.history";
const HISTORY_SIZE = 30;
const PROLOG_QUOTE = /[\\']/g;
const LOCAL_NAME = /^[A-Za-z_][A-Za-z0-9_.-]*$/;

let prefixes = {};            // prefix -> namespace, from GET /prefixes
let openQuery = null;         // the id of the open incremental query
let solutionsShown = [];      // rows of the incremental query's table

// ----------------------------------------------------------------- DOM helpers

function $(id) { return document.getElementById(id); }

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") node.className = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value === true ? "" : value);
  }
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

function clear(node, ...children) {
  node.replaceChildren(...children.flat(Infinity).filter((c) => c !== null && c !== undefined && c !== false));
  return node;
}

function showError(node, error) {
  node.hidden = false;
  clear(node, describeError(error));
}

// ----------------------------------------------------------------- API with the token

class ApiError extends Error {
  constructor(status, body) {
    const message = body && typeof body === "object" ? body.message : String(body || "");
    super(message || `HTTP ${status}`);
    this.status = status;
    this.body = body && typeof body === "object" ? body : { message: String(body || "") };
  }
}

let tokenPrompt = null;

function askToken(reason) {
  if (tokenPrompt) return tokenPrompt;
  const dialog = $("token-dialog");
  $("token-error").textContent = reason || "";
  $("token-input").value = "";
  tokenPrompt = new Promise((resolve) => {
    dialog.addEventListener("close", function done() {
      dialog.removeEventListener("close", done);
      const token = $("token-input").value.trim();
      if (token) localStorage.setItem(TOKEN_KEY, token);
      tokenPrompt = null;
      resolve();
    });
  });
  dialog.showModal();
  return tokenPrompt;
}

function authHeaders() {
  const token = localStorage.getItem(TOKEN_KEY);
  return token ? { Authorization: `Bearer ${token}` } : {};
}

async function api(method, path, options = {}) {
  for (;;) {
    const headers = { ...authHeaders(), ...(options.headers || {}) };
    let body;
    if (options.json !== undefined) {
      headers["Content-Type"] = "application/json";
      body = JSON.stringify(options.json);
    }
    const reply = await fetch(path, { method, headers, body });
    if (reply.status === 401) {
      await askToken(headers.Authorization ? "The server refused that token." : "");
      continue;
    }
    if (options.raw) {
      if (!reply.ok) throw new ApiError(reply.status, await reply.text());
      return reply;
    }
    const type = reply.headers.get("content-type") || "";
    const data = type.includes("json") ? await reply.json() : await reply.text();
    if (!reply.ok) throw new ApiError(reply.status, data);
    return data;
  }
}

async function loadPrefixes() {
  try {
    prefixes = (await api("GET", "/prefixes")).prefixes || {};
    $("server-status").textContent = "";
  } catch (error) {
    $("server-status").textContent = `server: ${error.message}`;
  }
}

// ----------------------------------------------------------------- values

function isIri(value) { return typeof value === "string" && /^[a-z][a-z0-9+.-]*:\/\//i.test(value); }

function shorten(iri) {
  let best = null;
  for (const [prefix, namespace] of Object.entries(prefixes)) {
    if (iri.startsWith(namespace) && (!best || namespace.length > best[1].length)) {
      best = [prefix, namespace];
    }
  }
  if (!best) return iri;
  const local = iri.slice(best[1].length);
  // As the CLI shows them (prefix:Local names the same node as prefix:'Local').
  return LOCAL_NAME.test(local) ? `${best[0]}:${local}` : iri;
}

function quoteAtom(iri) { return `'${iri.replace(PROLOG_QUOTE, (c) => "\\" + c)}'`; }

// prefix:local when a prefix fits, else the IRI's last segment (apple_1): the full IRI is
// the link's title, and the link opens it in the knowledge browser.
function displayName(iri) {
  const short = shorten(iri);
  if (short !== iri) return short;
  const tail = iri.replace(/[#/]+$/, "").split(/[#/]/).pop();
  return tail || iri;
}

function iriLink(iri) {
  return el("a", { class: "iri", href: `#browse?iri=${encodeURIComponent(iri)}`, title: iri }, displayName(iri));
}

// A json_prolog value as text or nodes: atoms/IRIs strings, numbers, lists as arrays,
// compounds as {"term": [functor, args...]}; literal(type(T, V)) shows V.
function renderValue(value) {
  if (isIri(value)) return iriLink(value);
  if (Array.isArray(value)) {
    const parts = ["["];
    value.forEach((item, i) => { if (i) parts.push(", "); parts.push(renderValue(item)); });
    parts.push("]");
    return el("span", {}, parts);
  }
  if (value && typeof value === "object" && Array.isArray(value.term)) {
    const [functor, ...args] = value.term;
    if (functor === "literal" && args.length === 1) return renderLiteral(args[0]);
    const parts = [String(functor), "("];
    args.forEach((arg, i) => { if (i) parts.push(", "); parts.push(renderValue(arg)); });
    parts.push(")");
    return el("span", {}, parts);
  }
  if (value && typeof value === "object") return JSON.stringify(value);
  return String(value);
}

function renderLiteral(inner) {
  if (inner && typeof inner === "object" && Array.isArray(inner.term)) {
    const [kind, first, second] = inner.term;
    if (kind === "type") return el("span", { title: String(first) }, String(second));
    if (kind === "lang") return `"${second}"@${first}`;
  }
  return JSON.stringify(inner);
}

function table(columns, rows, cell) {
  return el("table", {},
    el("thead", {}, el("tr", {}, columns.map((c) => el("th", { scope: "col" }, c)))),
    el("tbody", {}, rows.map((row) => el("tr", {}, columns.map((c, i) => cell(row, c, i))))));
}

function solutionTable(solutions) {
  const columns = [];
  for (const solution of solutions) {
    for (const key of Object.keys(solution)) if (!columns.includes(key)) columns.push(key);
  }
  if (!columns.length) return el("p", {}, solutions.length ? "true." : "false.");
  return table(columns, solutions, (row, column) => {
    const value = row[column];
    return el("td", { class: typeof value === "number" ? "num" : null },
      value === undefined ? "" : renderValue(value));
  });
}

// ----------------------------------------------------------------- errors and hints

// An error body {"error", "message", "details"} as a block: the message, where (line and
// column with a caret under the query text), and the server's "did you mean" candidates
// (details.suggestions) when the message does not name them already.
function describeError(error, source) {
  const body = error.body || { message: error.message };
  const message = body.message || error.message;
  const lines = [`${body.error ? body.error + ": " : ""}${message}`];
  const details = body.details || {};
  if (details.line !== undefined && details.column !== undefined) {
    lines.push(`at line ${details.line}, column ${details.column}`);
    const text = (source || "").split("\n")[details.line - 1];
    if (text !== undefined) {
      lines.push("  " + text);
      lines.push("  " + " ".repeat(Math.max(details.column - 1, 0)) + "^");
    }
  }
  const hints = suggestionsOf(details).filter((h) => !message.includes(h));
  if (hints.length) lines.push(`did you mean ${hints.join(" or ")}?`);
  if (!body.error && error.status) lines.unshift(`HTTP ${error.status}`);
  return lines.join("\n");
}

function suggestionsOf(details) {
  return Array.isArray(details && details.suggestions) ? details.suggestions.map(String) : [];
}

// The query console's error box: the error, and for an unknown predicate one button per
// suggestion that puts the suggested name in place of the unknown one and runs again.
function showQueryError(error, source) {
  const box = $("query-error");
  box.hidden = false;
  clear(box, describeError(error, source));
  const details = (error.body && error.body.details) || {};
  const unknown = typeof details.predicate === "string" ? details.predicate.replace(/\/\d+$/, "") : null;
  const hints = suggestionsOf(details).filter((h) => h.replace(/\/\d+$/, "") !== unknown);
  if (!unknown || !hints.length) return;
  box.append(el("div", { class: "row suggestions" }, hints.map((hint) => {
    const name = hint.replace(/\/\d+$/, "");
    return el("button", {
      type: "button",
      title: `replace ${unknown} by ${name} in the query and run it`,
      onclick: () => {
        // the unknown name as a whole word (not inside a longer name or a quoted atom)
        const pattern = new RegExp(`(^|[^A-Za-z0-9_'])${escapeRegExp(unknown)}(?![A-Za-z0-9_'])`, "g");
        $("query-text").value = $("query-text").value.replace(pattern, `$1${name}`);
        updateShareLink();
        runQuery();
      },
    }, `use ${hint}`);
  })));
}

function escapeRegExp(text) {
  return text.replace(/[.*+?^${}()|[\]\\]/g, "\\$&");
}

// A reply's warnings (strings: an IRI the knowledge base never mentions, with the
// nearest that it does); the solutions are shown as they are.
function showWarnings(reply) {
  const box = $("query-warnings");
  const warnings = reply && Array.isArray(reply.warnings) ? reply.warnings : [];
  box.hidden = !warnings.length;
  clear(box, warnings.map((w) => el("div", {}, "warning: ", String(w))));
}

// ----------------------------------------------------------------- query console

function queryInput() {
  return { lang: $("query-lang").value, text: $("query-text").value, limit: Number($("query-limit").value) || 100 };
}

function resetQueryOutput() {
  $("query-error").hidden = true;
  $("query-warnings").hidden = true;
  $("query-summary").textContent = "";
  clear($("query-results"));
}

function remember(lang, text) {
  const history = readHistory().filter((h) => !(h.lang === lang && h.text === text));
  history.unshift({ lang, text });
  localStorage.setItem(HISTORY_KEY, JSON.stringify(history.slice(0, HISTORY_SIZE)));
  renderHistory();
}

function readHistory() {
  try { return JSON.parse(localStorage.getItem(HISTORY_KEY) || "[]"); } catch { return []; }
}

function renderHistory() {
  clear($("history"), readHistory().map((h) => el("li", {
    tabindex: "0",
    title: "put this query back in the editor",
    onclick: () => { $("query-lang").value = h.lang; $("query-text").value = h.text; updateShareLink(); },
  }, `[${h.lang}] ${h.text}`)));
}

function shareUrl(lang, text) {
  const params = new URLSearchParams({ query: text });
  if (lang === "sparql") params.set("lang", "sparql");
  return `${location.pathname}?${params}#query`;
}

function updateShareLink() {
  const { lang, text } = queryInput();
  $("share").href = shareUrl(lang, text);
}

async function runQuery(event) {
  if (event) event.preventDefault();
  await finishIncremental();
  resetQueryOutput();
  const { lang, text, limit } = queryInput();
  if (!text.trim()) return;
  remember(lang, text);
  history.replaceState(null, "", shareUrl(lang, text));
  updateShareLink();
  const started = performance.now();
  try {
    if (lang === "sparql") await runSparql(text);
    else {
      const reply = await api("POST", "/query", { json: { query: text, limit } });
      showWarnings(reply);
      clear($("query-results"), solutionTable(reply.solutions));
      const ms = Math.round(performance.now() - started);
      $("query-summary").textContent = `${reply.solutions.length} solution(s)` +
        (reply.more ? ` (more exist beyond the limit of ${limit})` : "") + ` in ${ms} ms`;
    }
  } catch (error) {
    showQueryError(error, text);
  }
}

async function runSparql(text) {
  const reply = await api("GET", `/sparql?query=${encodeURIComponent(text)}`, {
    headers: { Accept: "application/sparql-results+json, text/turtle;q=0.5" },
  });
  if (typeof reply === "string") {
    clear($("query-results"), el("pre", {}, reply));
    $("query-summary").textContent = "graph (Turtle)";
  } else if (reply.boolean !== undefined) {
    clear($("query-results"), el("p", {}, String(reply.boolean)));
  } else {
    const vars = reply.head.vars;
    const rows = reply.results.bindings;
    clear($("query-results"), table(vars, rows, (row, v) => {
      const b = row[v];
      if (!b) return el("td", {});
      return el("td", { title: b.datatype || null }, b.type === "uri" ? iriLink(b.value) : b.value);
    }));
    $("query-summary").textContent = `${rows.length} row(s)`;
  }
}

function setIncremental(open) {
  $("next").disabled = !open;
  $("next10").disabled = !open;
  $("finish").disabled = !open;
}

async function startIncremental() {
  await finishIncremental();
  resetQueryOutput();
  const { lang, text } = queryInput();
  if (lang !== "prolog") {
    showError($("query-error"), new Error("incremental queries are Prolog only (SPARQL answers whole)"));
    return;
  }
  remember(lang, text);
  history.replaceState(null, "", shareUrl(lang, text));
  try {
    const reply = await api("POST", "/queries", { json: { query: text, mode: "incremental" } });
    showWarnings(reply);
    openQuery = reply.id;
    solutionsShown = [];
    setIncremental(true);
    $("query-summary").textContent = `query ${openQuery} open: ask for the next solution`;
    await nextSolutions(1);
  } catch (error) {
    showQueryError(error, text);
  }
}

async function nextSolutions(n) {
  if (!openQuery) return;
  try {
    const reply = await api("POST", `/queries/${encodeURIComponent(openQuery)}/next${n > 1 ? `?n=${n}` : ""}`);
    showWarnings(reply);
    const got = reply.solutions || (reply.solution ? [reply.solution] : []);
    solutionsShown.push(...got);
    clear($("query-results"), solutionTable(solutionsShown));
    if (reply.status === "NO_SOLUTION" || (n > 1 && got.length < n)) {
      $("query-summary").textContent = `${solutionsShown.length} solution(s); no more`;
      await finishIncremental();  // json_prolog keeps an exhausted query until finished
    } else {
      $("query-summary").textContent = `${solutionsShown.length} solution(s) so far; Next for more`;
    }
  } catch (error) {
    showQueryError(error, queryInput().text);
    openQuery = null;
    setIncremental(false);
  }
}

async function finishIncremental() {
  if (!openQuery) return;
  const id = openQuery;
  openQuery = null;
  setIncremental(false);
  try { await api("DELETE", `/queries/${encodeURIComponent(id)}`); } catch { /* already gone */ }
}

// ----------------------------------------------------------------- knowledge browser

const CLASS_QUERY = `findall(C, (rdf(C, rdf:type, owl:'Class') ; rdf(C, rdf:type, rdfs:'Class') ;
  rdf(C, rdfs:subClassOf, _) ; rdf(_, rdfs:subClassOf, C)), _Cs), sort(_Cs, _Classes),
  member(C, _Classes), aggregate_all(count, rdf(_, rdf:type, C), Own),
  aggregate_all(count, rdfs_individual_of(_, C), All)`;
const PARENT_QUERY = "rdf(C, rdfs:subClassOf, S)";

async function prolog(goal, limit = 10000) {
  return (await api("POST", "/query", { json: { query: goal, limit } })).solutions;
}

let classTree = null;

async function loadClasses() {
  const [classes, parents] = await Promise.all([prolog(CLASS_QUERY), prolog(PARENT_QUERY)]);
  const nodes = new Map();
  for (const row of classes) {
    if (isIri(row.C)) nodes.set(row.C, { iri: row.C, own: row.Own, all: row.All, children: [], parents: [] });
  }
  for (const { C, S } of parents) {
    if (nodes.has(C) && nodes.has(S) && C !== S) {
      nodes.get(S).children.push(nodes.get(C));
      nodes.get(C).parents.push(S);
    }
  }
  const byName = (a, b) => shorten(a.iri).localeCompare(shorten(b.iri));
  for (const node of nodes.values()) node.children.sort(byName);
  classTree = [...nodes.values()].filter((n) => !n.parents.length).sort(byName);
  renderClassTree();
}

function renderClassTree() {
  const filter = $("class-filter").value.trim().toLowerCase();
  const matches = (node) => !filter || shorten(node.iri).toLowerCase().includes(filter) || node.children.some(matches);
  const item = (node, depth, seen) => {
    if (!matches(node) || seen.has(node.iri)) return null;
    const inner = new Set(seen).add(node.iri);
    const kids = node.children.map((c) => item(c, depth + 1, inner)).filter(Boolean);
    const link = el("a", { class: "iri", href: `#browse?iri=${encodeURIComponent(node.iri)}`, title: node.iri }, shorten(node.iri));
    const label = [link, " ", el("small", {}, `(${node.own} / ${node.all})`)];
    if (!kids.length) return el("li", { "data-class": node.iri }, label);
    return el("li", { "data-class": node.iri },
      el("details", { open: depth < 1 || filter ? true : null }, el("summary", {}, label), el("ul", {}, kids)));
  };
  clear($("class-tree"), classTree.map((n) => item(n, 0, new Set())).filter(Boolean));
}

async function showResource(iri) {
  const box = $("browse-detail");
  clear(box, el("p", {}, "loading…"));
  const s = quoteAtom(iri);
  try {
    const [outgoing, incoming, instances] = await Promise.all([
      prolog(`rdf(${s}, P, O)`, 1000),
      prolog(`rdf(S, P, ${s})`, 200),
      prolog(`rdf(I, rdf:type, ${s})`, 200),
    ]);
    const parts = [el("h3", {}, shorten(iri), " ", el("small", { class: "mono" }, iri))];
    parts.push(el("h4", {}, "Properties"),
      outgoing.length ? table(["property", "value"], outgoing, (row, c) =>
        el("td", {}, renderValue(c === "property" ? row.P : row.O))) : el("p", {}, "none"));
    if (instances.length) {
      parts.push(el("h4", {}, `Instances (${instances.length}${instances.length === 200 ? "+" : ""})`),
        el("ul", { id: "instances" }, instances.map((row) => el("li", {}, renderValue(row.I)))));
    }
    parts.push(el("h4", {}, "Linked from"),
      incoming.length ? table(["subject", "property"], incoming, (row, c) =>
        el("td", {}, renderValue(c === "subject" ? row.S : row.P))) : el("p", {}, "nothing"));
    clear(box, parts);
  } catch (error) {
    clear(box, el("p", { class: "error" }, describeError(error)));
  }
}

// ----------------------------------------------------------------- live perception

let feed = null;
let feedRetry = 500;
let lastPerceptions = new Map();

function connectFeed() {
  if (feed && feed.readyState <= 1) return;
  const token = localStorage.getItem(TOKEN_KEY);
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  feed = new WebSocket(`${scheme}://${location.host}/ui/feed/detections${query}`);
  $("feed-status").textContent = "(connecting)";
  feed.onopen = () => { feedRetry = 500; $("feed-status").textContent = "(live)"; };
  feed.onmessage = (event) => renderDetections(JSON.parse(event.data).objects);
  feed.onclose = async (event) => {
    $("feed-status").textContent = "(disconnected; retrying)";
    if (event.code === 4401) await askToken("The detection feed needs the token.");
    setTimeout(connectFeed, feedRetry);
    feedRetry = Math.min(feedRetry * 2, 10000);
  };
}

function fixed(value, digits = 3) { return value === null || value === undefined ? "" : Number(value).toFixed(digits); }

function renderDetections(objects) {
  const now = Date.now() / 1000;
  const fresh = new Map(objects.map((o) => [o.object, o.perception]));
  const rows = objects.map((o) => {
    const changed = lastPerceptions.get(o.object) !== o.perception;
    return el("tr", { class: changed ? "fresh" : null, "data-object": o.object },
      el("td", {}, iriLink(o.object)),
      el("td", {}, o.classes.map((c, i) => [i ? ", " : "", iriLink(c)])),
      el("td", {}, o.label || ""),
      el("td", { class: "num" }, o.position.map((p) => fixed(p)).join(", ")),
      el("td", { class: "num" }, o.size.map((p) => fixed(p)).join(" × ")),
      el("td", { class: "num" }, fixed(o.score, 2)),
      el("td", { class: "num", title: o.timestamp ? new Date(o.timestamp * 1000).toISOString() : "" },
        o.timestamp ? `${Math.max(0, now - o.timestamp).toFixed(1)} s ago` : ""));
  });
  lastPerceptions = fresh;
  const head = ["object", "class", "detector label", "position x, y, z (m)", "size l × w × h (m)", "score", "seen"];
  clear($("detections"), objects.length
    ? el("table", {}, el("thead", {}, el("tr", {}, head.map((h) => el("th", { scope: "col" }, h)))), el("tbody", {}, rows))
    : el("p", {}, "No detections yet: POST /detections or stream to /detections/stream."));
}

// ----------------------------------------------------------------- plans

async function loadPlans() {
  try {
    const { plans } = await api("GET", "/plans");
    plans.sort((a, b) => b.created - a.created);
    clear($("plan-list"), plans.length ? table(["plan", "task", "status", "steps", "created"], plans, (p, c) => {
      if (c === "plan") return el("td", {}, el("a", { href: `#plans?id=${encodeURIComponent(p.id)}`, class: "iri" }, p.id));
      if (c === "task") return el("td", {}, shorten(p.task));
      if (c === "status") return el("td", { class: statusClass(p.status) }, p.status, p.reason ? ` — ${p.reason}` : "");
      if (c === "steps") return el("td", { class: "num" }, p.steps);
      return el("td", {}, new Date(p.created * 1000).toLocaleString());
    }) : el("p", {}, "No plans yet: POST /plans, or run the bridge (artprof-bridge --scene scene1)."));
  } catch (error) {
    clear($("plan-list"), el("p", { class: "error" }, describeError(error)));
  }
}

function statusClass(status) { return status === "succeeded" ? "ok" : status === "failed" ? "failed" : null; }

async function showPlan(id) {
  const box = $("plan-detail");
  clear(box, el("p", {}, "loading…"));
  try {
    const plan = await api("GET", `/plans/${encodeURIComponent(id)}`);
    const head = ["step", "action", "target", "why it is in the plan", "depth", "operator (similarity)", "outcome", "picture"];
    const rows = plan.history.map((h) => el("tr", { "data-step": h.step },
      el("td", { class: "num" }, h.step, h.attempt > 1 ? ` (attempt ${h.attempt})` : ""),
      el("td", {}, shorten(h.action.type), " ", el("small", {}, h.action.name)),
      el("td", {}, h.action.objectActedOn ? renderValue(h.action.objectActedOn) : "",
        h.action.toLocation ? [" → ", renderValue(h.action.toLocation)] : ""),
      el("td", { class: "why" }, h.reason),
      el("td", { class: "num" }, h.depth),
      el("td", {}, h.operator ? [renderValue(h.operator.operator), ` (${h.operator.similarity.toFixed(3)}${h.operator.exact ? ", exact" : ""})`] : "none"),
      el("td", { class: `outcome ${statusClass(h.status)}` }, h.status === "succeeded" ? "ok" : "FAILED", h.outcome_reason ? `: ${h.outcome_reason}` : ""),
      el("td", { class: "picture" }, el("button", { type: "button", onclick: (e) => showPicture(plan.id, h.step, e.target) }, "show"))));
    clear(box,
      el("h3", {}, `Plan ${plan.id}: ${shorten(plan.task)} `, el("span", { class: statusClass(plan.status) }, plan.status)),
      plan.reason ? el("p", {}, plan.reason) : null,
      el("p", {}, `MAXLEN ${plan.maxlen}, retries ${plan.retries}; ${plan.inserted.length} pre-action(s) inserted.`),
      el("h4", {}, "Trace"),
      plan.history.length ? el("div", { class: "scroll" }, el("table", { id: "trace" },
        el("thead", {}, el("tr", {}, head.map((h) => el("th", { scope: "col" }, h)))), el("tbody", {}, rows)))
        : el("p", {}, "No step executed yet."),
      plan.current && !plan.current.done ? el("p", {}, "Next: ", plan.current.action ? shorten(plan.current.action.type) : "", " — ", plan.current.reason) : null);
  } catch (error) {
    clear(box, el("p", { class: "error" }, describeError(error)));
  }
}

async function showPicture(planId, step, button) {
  const cell = button.parentElement;
  try {
    const reply = await api("GET", `/plans/${encodeURIComponent(planId)}/steps/${step}/picture`, { raw: true });
    const url = URL.createObjectURL(await reply.blob());
    clear(cell, el("a", { href: url, target: "_blank", title: "full size" },
      el("img", { class: "step", src: url, alt: `the robot's camera after step ${step}` })));
  } catch (error) {
    clear(cell, el("small", {}, error.status === 404 ? "no picture for this step" : describeError(error)));
  }
}

// ----------------------------------------------------------------- similarity

async function rankOperators(event) {
  if (event) event.preventDefault();
  const object = $("sim-object").value.trim();
  const action = $("sim-action").value.trim();
  $("similarity-error").hidden = true;
  clear($("explanation"));
  try {
    const params = new URLSearchParams({ action, object });
    const ranking = await api("GET", `/operators?${params}`);
    clear($("ranking"), ranking.operators.length ? table(["rank", "operator", "for class", "similarity", "exact", "service"], ranking.operators.map((o, i) => ({ ...o, rank: i + 1 })), (o, c) => {
      if (c === "rank") return el("td", { class: "num" }, o.rank);
      if (c === "operator") return el("td", {}, el("a", { class: "iri", href: "#similarity", onclick: (e) => { e.preventDefault(); explain(ranking.object, o.objectActedOn); } }, shorten(o.operator)));
      if (c === "for class") return el("td", {}, o.objectActedOn ? shorten(o.objectActedOn) : "");
      if (c === "similarity") return el("td", { class: "num" }, o.similarity.toFixed(3));
      if (c === "exact") return el("td", {}, o.exact ? "yes" : "no");
      return el("td", {}, o.serviceName || "");
    }) : el("p", {}, "No operator does this action."));
    const best = ranking.operators[0];
    if (best && best.objectActedOn) await explain(ranking.object, best.objectActedOn);
  } catch (error) {
    showError($("similarity-error"), error);
  }
}

async function explain(a, b) {
  const box = $("explanation");
  try {
    const found = await api("GET", `/similarity?${new URLSearchParams({ a, b })}`);
    clear(box,
      el("h3", {}, `Why: SIM(${shorten(found.a)}, ${shorten(found.b)}) = ${found.similarity.toFixed(3)}`),
      el("p", {}, `Eq. 1: the sum of the feature scores (${found.sum.toFixed(3)}) over k = ${found.k}.`),
      table(["feature", "value for a", "value for b", "deviation d", "score"], found.features, (f, c) => {
        if (c === "feature") return el("td", {}, f.feature);
        if (c === "value for a") return el("td", {}, f.a === null ? "—" : renderValue(f.a));
        if (c === "value for b") return el("td", {}, f.b === null ? "—" : renderValue(f.b));
        if (c === "deviation d") return el("td", { class: "num" }, f.deviation === null ? "" : f.deviation.toFixed(3));
        return el("td", { class: "num" }, f.score.toFixed(3));
      }));
  } catch (error) {
    clear(box, el("p", { class: "error" }, describeError(error)));
  }
}

// ----------------------------------------------------------------- tabs and start

function route() {
  const [tab, query] = (location.hash.slice(1) || "query").split("?");
  const params = new URLSearchParams(query || "");
  const name = document.querySelector(`[data-panel="${tab}"]`) ? tab : "query";
  for (const panel of document.querySelectorAll("[data-panel]")) panel.hidden = panel.dataset.panel !== name;
  for (const link of document.querySelectorAll("nav a[data-tab]")) {
    if (link.dataset.tab === name) link.setAttribute("aria-current", "page"); else link.removeAttribute("aria-current");
  }
  if (name === "browse") {
    if (!classTree) loadClasses().catch((error) => clear($("class-tree"), el("li", { class: "error" }, describeError(error))));
    if (params.get("iri")) showResource(params.get("iri"));
  }
  if (name === "perception") connectFeed();
  if (name === "plans") {
    loadPlans();
    if (params.get("id")) showPlan(params.get("id"));
  }
}

async function start() {
  $("query-form").addEventListener("submit", runQuery);
  $("query-text").addEventListener("input", updateShareLink);
  $("query-text").addEventListener("keydown", (e) => { if (e.key === "Enter" && (e.ctrlKey || e.metaKey)) runQuery(e); });
  $("query-lang").addEventListener("change", updateShareLink);
  $("incremental").addEventListener("click", startIncremental);
  $("next").addEventListener("click", () => nextSolutions(1));
  $("next10").addEventListener("click", () => nextSolutions(10));
  $("finish").addEventListener("click", async () => { await finishIncremental(); $("query-summary").textContent += " (finished)"; });
  $("class-filter").addEventListener("input", () => classTree && renderClassTree());
  $("plans-refresh").addEventListener("click", loadPlans);
  $("similarity-form").addEventListener("submit", rankOperators);
  window.addEventListener("hashchange", route);
  renderHistory();
  await loadPrefixes();
  const params = new URLSearchParams(location.search);
  if (params.get("query")) {
    $("query-text").value = params.get("query");
    $("query-lang").value = params.get("lang") === "sparql" ? "sparql" : "prolog";
    if (!location.hash) history.replaceState(null, "", `${location.search}#query`);
    route();
    await runQuery();
  } else {
    $("query-text").value = "rdfs_subclass_of(X, artprof:'Fruit')";
    route();
  }
  updateShareLink();
  document.body.dataset.ready = "true";
}

document.addEventListener("DOMContentLoaded", start);
