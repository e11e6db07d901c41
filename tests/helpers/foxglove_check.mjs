// A Foxglove WebSocket client (@foxglove/ws-protocol, Foxglove's own) against fb-web:
//   node foxglove_check.mjs ws://HOST:PORT TOPIC... [--publish TOPIC=JSON] [--steer JSON]
//        [--statuses N] [--min M]
// Subscribes to each TOPIC, waits for 3 (or M) messages of each (10 s at most), decodes them (JSON; an
// image's data is base64 of a JPEG) and prints one JSON line: per topic the count, schema and the
// last value; with --publish, the statuses the server sent after publishing; with --steer, the
// fb/steer service's response. It also waits for N status messages (the refusals expected).
// "advertised" lists every topic the server advertised, with its schema name.
// Exit 0 when every topic got its messages, 1 otherwise.
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const url = process.argv[2];
const topics = [], publish = [], steer = [];
let statuses = 0, min = 3;
for (let i = 3; i < process.argv.length; ++i) {
  const a = process.argv[i];
  if (a === "--publish") publish.push(process.argv[++i]);
  else if (a === "--steer") steer.push(process.argv[++i]);
  else if (a === "--statuses") statuses = Number(process.argv[++i]);
  else if (a === "--min") min = Number(process.argv[++i]);
  else topics.push(a);
}
const out = { topics: {}, statuses: [], steer: [], capabilities: null, subprotocol: null,
  advertised: {} };
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const byChannel = new Map(), bySub = new Map();
const dec = new TextDecoder();
let done = false;

function finish(code) {
  if (done) return;
  done = true;
  console.log(JSON.stringify(out));
  client.close();
  process.exit(code);
}
function check() {
  if (topics.every((t) => out.topics[t] && out.topics[t].count >= min) &&
      out.steer.length >= steer.length && out.statuses.length >= statuses)
    finish(0);
}
ws.on("open", () => { out.subprotocol = ws.protocol; });
client.on("serverInfo", (i) => { out.capabilities = i.capabilities; });
client.on("status", (s) => { out.statuses.push(s.message); check(); });
client.on("advertise", (chs) => {
  for (const ch of chs) {
    byChannel.set(ch.topic, ch);
    out.advertised[ch.topic] = ch.schemaName;
    if (topics.includes(ch.topic) && !out.topics[ch.topic]) {
      out.topics[ch.topic] = { count: 0, schema: ch.schemaName, encoding: ch.encoding };
      bySub.set(client.subscribe(ch.id), ch.topic);
    }
  }
  if (publish.length && !out.published) {
    out.published = true;
    for (const p of publish) {
      const eq = p.indexOf("=");
      const id = client.advertise({ topic: p.slice(0, eq), encoding: "json", schemaName: "fb.Value" });
      setTimeout(() => client.sendMessage(id, new TextEncoder().encode(p.slice(eq + 1))), 100);
    }
  }
});
client.on("advertiseServices", (services) => {
  for (const s of services)
    if (s.name === "fb/steer")
      steer.forEach((cmd, i) => client.sendServiceCallRequest({
        serviceId: s.id, callId: i + 1, encoding: "json", data: new TextEncoder().encode(cmd) }));
});
client.on("serviceCallResponse", (r) => {
  out.steer.push(JSON.parse(dec.decode(r.data)));
  check();
});
client.on("serviceCallFailure", (f) => { out.steer.push({ failure: f.message }); check(); });
client.on("message", ({ subscriptionId, data }) => {
  const t = bySub.get(subscriptionId);
  const m = JSON.parse(dec.decode(data));
  const r = out.topics[t];
  r.count++;
  if (m.format === "jpeg") {
    const b = Buffer.from(m.data, "base64");
    r.last = { format: m.format, bytes: b.length, jpeg: b[0] === 0xff && b[1] === 0xd8, frame: m.frame };
  } else {
    r.last = m;
  }
  check();
});
client.on("error", (e) => { out.error = String(e); finish(1); });
setTimeout(() => finish(1), 10000);
