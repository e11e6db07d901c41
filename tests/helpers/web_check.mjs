// Drives fb-web's page in headless Chromium (Debian's, through puppeteer-core):
//   node web_check.mjs URL --shot FILE.png [--modulate COMP:PARAM=VALUE] [--probe NAME]
//        [--plot NAME] [--seconds S] [--log TEXT] [--chromium PATH]
// Loads the page, waits (20 s at most each) for the components with FollowBall active, a camera
// frame with the percept drawn, and points on the plot of --plot; saves a screenshot; changes
// the parameter through the page's own controls (opens the component, types, presses modulate)
// and waits for the reply; then watches --probe for S seconds (its value is the wall time of its
// write, so the page measures write -> receipt). Prints one JSON line; exit 0 unless a wait
// failed (the line then says which). With --log, it also waits for a line of the page's log
// console that holds TEXT, and prints that line (as shown) as "console".
import puppeteer from "puppeteer-core";

const args = process.argv.slice(2);
const url = args[0];
const opt = (k, d) => { const i = args.indexOf(k); return i > 0 ? args[i + 1] : d; };
const shot = opt("--shot"), modulate = opt("--modulate"), probe = opt("--probe");
const plot = opt("--plot", "BallPerception/x"), seconds = Number(opt("--seconds", "3"));
const logText = opt("--log");
const out = { steps: [] };
const errors = [];
let browser, page;

async function step(name, f) {
  try {
    const r = await f();
    out.steps.push(name);
    return r;
  } catch (e) {
    out.failed = name;
    out.error = String(e && e.message || e).split("\n")[0];
    throw e;
  }
}

try {
  browser = await puppeteer.launch({
    executablePath: opt("--chromium", "/usr/bin/chromium"), headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"] });
  page = await browser.newPage();
  await page.setViewport({ width: 1500, height: 1150 });
  page.on("pageerror", (e) => errors.push(String(e)));
  const q = new URLSearchParams({ plot });
  if (probe) q.set("probe", probe);
  const loadedAt = Date.now();
  await step("load", () => page.goto(url + "?" + q, { waitUntil: "load", timeout: 20000 }));
  await step("tree", () => page.waitForFunction(() => {
    const cs = window.fb.comps && window.fb.comps.components;
    const by = (n) => cs && cs.find((c) => c.name === n);
    const heldBy = (n, p) => by(n) && by(n).holders.some((h) => h.component && h.name === p);
    return by("FollowBall") && by("FollowBall").state === "active" &&
      heldBy("BallPerception", "FollowBall") && heldBy("Head", "FollowBall") &&
      document.getElementById("tree").textContent.includes("└─ FollowBall [active");
  }, { timeout: 20000 }));
  await step("camera", () => page.waitForFunction(() => window.fb.frames > 0 && window.fb.overlay,
    { timeout: 20000 }));
  await step("plot", () => page.waitForFunction((n) => {
    const s = window.fb.series.find((x) => x.label === n);
    return s && s.points.length >= 5;
  }, { timeout: 20000 }, plot));
  if (logText) {
    await step("log", () => page.waitForFunction((t) => [...document.querySelectorAll("#console div")]
      .some((d) => d.textContent.includes(t)), { timeout: 20000 }, logText));
    out.console = await page.evaluate((t) => [...document.querySelectorAll("#console div")]
      .map((d) => d.textContent).find((x) => x.includes(t)), logText);
  }
  Object.assign(out, await page.evaluate((n) => ({
    tree: document.getElementById("tree").textContent,
    frames: window.fb.frames, frame: window.fb.lastFrame, overlay: window.fb.overlay,
    plot_points: window.fb.series.find((x) => x.label === n).points.length,
    plot_history: window.fb.series.find((x) => x.label === n).history || 0,
    plot_oldest_ms: window.fb.series.find((x) => x.label === n).points[0][0],
    variables: window.fb.vars.size, percept_text: document.getElementById("percept").textContent,
    components: window.fb.comps.components.map((c) => ({ name: c.name, state: c.state, stats: c.stats })),
  }), plot));
  out.history_ms = loadedAt - out.plot_oldest_ms; // how far before the page the plot reaches
  if (modulate) {
    const [, comp, param, value] = /^([^:]+):([^=]+)=(.*)$/.exec(modulate);
    await step("open-contract", async () => {
      await page.evaluate((c) => document.querySelector(`tr[data-name="${c}"] a.cname`).click(), comp);
      await page.waitForSelector(`input[data-key="${comp}/${param}"]`, { timeout: 20000 });
    });
    await step("modulate", async () => {
      const before = await page.evaluate(() => window.fb.replies.length);
      await page.evaluate((key, v) => {
        const i = document.querySelector(`input[data-key="${key}"]`);
        i.value = v;
        i.dispatchEvent(new Event("input"));
        i.nextElementSibling.click();
      }, `${comp}/${param}`, value);
      await page.waitForFunction((b) => window.fb.replies.length > b, { timeout: 10000 }, before);
      out.reply = await page.evaluate(() => window.fb.replies[window.fb.replies.length - 1]);
      out.log = await page.evaluate(() => document.getElementById("log").textContent);
    });
  }
  if (shot) await step("screenshot", () => page.screenshot({ path: shot, fullPage: true }));
  if (probe) {
    await step("probe", async () => {
      await page.evaluate(() => { window.fb.latency.length = 0; window.fb.split.length = 0; });
      await new Promise((r) => setTimeout(r, seconds * 1000));
      const l = await page.evaluate(() => window.fb.latency.slice());
      const split = await page.evaluate(() => window.fb.split.slice());
      const q = (a, x) => a[Math.min(a.length - 1, Math.floor(x * a.length))];
      l.sort((a, b) => a - b);
      out.latency = { n: l.length, p50_ms: q(l, 0.5), p99_ms: q(l, 0.99), max_ms: l[l.length - 1] };
      // write -> fb-web's read, its read -> its send, its send -> the page's receipt
      ["to_read", "read_to_send", "send_to_page"].forEach((k, i) => {
        const a = split.map((s) => s[i]).sort((x, y) => x - y);
        out.latency[k] = { p50_ms: q(a, 0.5), p99_ms: q(a, 0.99) };
      });
    });
  }
  out.page_errors = errors;
  console.log(JSON.stringify(out));
  await browser.close();
  process.exit(0);
} catch (e) {
  // What the page showed when a wait failed: its errors and the components table as drawn.
  out.page_errors = errors;
  if (page) out.components_html = await page.evaluate(() =>
    (document.getElementById("components") || {}).outerHTML || "").catch((x) => String(x));
  console.log(JSON.stringify(out));
  if (browser) await browser.close();
  process.exit(1);
}
