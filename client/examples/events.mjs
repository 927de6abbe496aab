// Live subscriptions from JavaScript: the /events WebSocket (browser WebSocket API) and
// the same events as Server-Sent Events read with fetch (for clients without sockets).
//
//   node --experimental-websocket client/examples/events.mjs http://127.0.0.1:8000
//   (Node 22+ and browsers have WebSocket built in; the flag is for Node 20.)
//
// Prints:
//   ws-subscribed: holds=false
//   ws-added: <apple IRI>
//   ws-removed: <apple IRI>
//   sse: holds=true ended=true

const base = (process.argv[2] ?? "http://127.0.0.1:8000").replace(/\/$/, "");
const token = process.env.ARTPROF_TOKEN || "";
const headers = { "content-type": "application/json" };
if (token) headers.authorization = `Bearer ${token}`;
const APPLES = "rdfs_individual_of(X, artprof:'Apple')";

async function post(path, body) {
  const r = await fetch(base + path, { method: "POST", headers, body: JSON.stringify(body) });
  if (!r.ok) throw new Error(`${path}: HTTP ${r.status} ${await r.text()}`);
  return r.json();
}

function seeApple(x) {
  const pose = { position: { x, y: 0, z: 0.8 }, orientation: { x: 0, y: 0, z: 0, w: 1 } };
  return post("/detections", {
    header: { stamp: { sec: 1000, nanosec: 0 }, frame_id: "map" },
    detections: [
      {
        results: [{ hypothesis: { class_id: "apple", score: 0.9 } }],
        bbox: { center: pose, size: { x: 0.08, y: 0.08, z: 0.08 } },
      },
    ],
  });
}

// --- WebSocket: subscribe, see an apple appear, then disappear ----------------------
await fetch(base + "/graphs/abox", { method: "DELETE", headers });
const url = base.replace(/^http/, "ws") + "/events" + (token ? `?token=${token}` : "");
const socket = new WebSocket(url);
await new Promise((resolve, reject) => {
  socket.onopen = resolve;
  socket.onerror = () => reject(new Error(`cannot connect to ${url}`));
});
const messages = [];
let wake = null;
socket.onmessage = (frame) => {
  messages.push(JSON.parse(frame.data));
  if (wake) wake();
};
async function nextMessage() {
  while (messages.length === 0) await new Promise((resolve) => (wake = resolve));
  return messages.shift();
}

socket.send(JSON.stringify({ subscribe: { query: APPLES, on: "change" } }));
const subscribed = await nextMessage();
console.log(`ws-subscribed: holds=${subscribed.holds}`);
await seeApple(1.0);
const added = await nextMessage();
console.log(`ws-added: ${added.added.map((s) => s.X).join(" ")}`);
await fetch(base + "/graphs/abox", { method: "DELETE", headers });
const removed = await nextMessage();
console.log(`ws-removed: ${removed.removed.map((s) => s.X).join(" ")}`);
socket.close();

// --- Server-Sent Events: a once subscription on "true", read with fetch --------------
const sub = await post("/subscriptions", { query: APPLES, on: "true", once: true });
const stream = await fetch(`${base}/subscriptions/${sub.subscribed}/events`, { headers });
await seeApple(2.0);
const reader = stream.body.pipeThrough(new TextDecoderStream()).getReader();
let buffered = "";
for (;;) {
  const { value, done } = await reader.read();
  if (done) break;
  buffered += value;
  const data = buffered.split("\n").find((line) => line.startsWith("data: "));
  if (data) {
    const event = JSON.parse(data.slice(6));
    console.log(`sse: holds=${event.holds} ended=${event.ended}`);
    break;
  }
}
await reader.cancel();
