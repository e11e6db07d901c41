// The [guard] browser cases, in headless Chromium (Debian's, through puppeteer-core):
//   node web_attack.mjs cross-origin PAGE_URL FOXGLOVE_PORT   a page of another origin (served
//        here, on another port) opens fb-web's page socket and its Foxglove socket, sends a
//        steering command on each, and reports whether either opened
//   node web_attack.mjs xss PAGE_URL COMPONENT   fb-web's own page with COMPONENT's contract open:
//        reports whether any script the contract carried ran, and the text the page shows
// Prints one JSON line; exit 0 unless the browser could not be driven.
import http from "node:http";
import puppeteer from "puppeteer-core";

const [mode, url, arg] = process.argv.slice(2);
const out = { mode };
let browser, server;

const attacker = (pageUrl, foxPort) => `<!doctype html><script>
const res = { page: "pending", fox: "pending" };
window.res = res;
function tryWs(key, u, proto) {
  let ws;
  try { ws = proto ? new WebSocket(u, proto) : new WebSocket(u); } catch (e) { res[key] = "threw"; return; }
  ws.onopen = () => {
    res[key] = "open";
    ws.send(JSON.stringify({ type: "command", id: 1, verb: "modulate", component: "Stub", params: { gain: 4.75 } }));
    ws.send(JSON.stringify({ op: "callService", serviceId: 1, callId: 1, encoding: "json", data: "" }));
  };
  ws.onerror = () => { if (res[key] === "pending") res[key] = "refused"; };
  ws.onclose = () => { if (res[key] === "pending") res[key] = "refused"; };
}
tryWs("page", ${JSON.stringify(pageUrl.replace(/^http/, "ws").replace(/\/?$/, "/ws"))});
tryWs("fox", "ws://127.0.0.1:${foxPort}/", "foxglove.websocket.v1");
</script>`;

try {
  browser = await puppeteer.launch({
    executablePath: "/usr/bin/chromium", headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"] });
  const page = await browser.newPage();
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  if (mode === "cross-origin") {
    server = http.createServer((req, res) => {
      res.writeHead(200, { "Content-Type": "text/html" });
      res.end(attacker(url, arg));
    });
    await new Promise((r) => server.listen(0, "127.0.0.1", r));
    out.attacker = `http://127.0.0.1:${server.address().port}/`;
    await page.goto(out.attacker, { waitUntil: "load", timeout: 20000 });
    await page.waitForFunction(() => window.res.page !== "pending" && window.res.fox !== "pending",
      { timeout: 20000 });
    Object.assign(out, await page.evaluate(() => window.res));
  } else {
    await page.goto(url, { waitUntil: "load", timeout: 20000 });
    await page.waitForFunction((c) => window.fb.comps && window.fb.comps.components.some((x) => x.name === c),
      { timeout: 20000 }, arg);
    await page.evaluate((c) => document.querySelector(`tr[data-name="${c}"] a.cname`).click(), arg);
    await page.waitForSelector(".contract", { timeout: 5000 });
    await new Promise((r) => setTimeout(r, 500)); // an onerror fires when the broken image fails
    out.pwned = await page.evaluate(() => window.__pwned || 0);
    out.images = await page.evaluate(() => document.querySelectorAll(".contract img").length);
    out.contract_text = await page.evaluate(() => document.querySelector(".contract").textContent);
  }
  out.page_errors = errors;
  console.log(JSON.stringify(out));
  await browser.close();
  if (server) server.close();
  process.exit(0);
} catch (e) {
  out.error = String(e && e.message || e).split("\n")[0];
  console.log(JSON.stringify(out));
  if (browser) await browser.close();
  if (server) server.close();
  process.exit(1);
}
