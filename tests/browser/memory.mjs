// The ground station's memory over a long run in a real browser (issue 13, part 6): a fresh
// `platform serve` serving the web bundle, Debian's Chromium headless (playwright-core) on the
// live rig, or replaying a recorded session; every SAMPLE_S the renderer's and the whole
// browser's resident memory (from /proc, by the profile folder in their command lines), the JS
// heap (CDP Performance.getMetrics) and the wasm linear memory (window.iacsWasmBytes).
//
// Usage: node memory.mjs [--seconds S] [--replay]   (after scripts/build-web.sh and a build of
// the platform binary). --replay first records a session as long as the run (`platform run`)
// and plays it at 1x through the app's own controls. Prints a table and a last
// `BROWSER_MEMORY key=value` line; fails if the app stops showing telemetry.
import { spawnSync } from "node:child_process";
import { launchChromium, platformBin, startPlatform } from "./common.mjs";
import { mkdirSync, mkdtempSync, readFileSync, readdirSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const argv = process.argv.slice(2);
const seconds = Number(argv[argv.indexOf("--seconds") + 1] ?? 120) || 120;
const replay = argv.includes("--replay");
const SAMPLE_S = Math.min(30, Math.max(5, seconds / 20));
const root = resolve(import.meta.dirname, "../..");
const work = mkdtempSync(join(tmpdir(), "iacs-memory-"));
const sessions = join(work, "sessions");
mkdirSync(sessions, { recursive: true });
const bin = platformBin(root);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let recorded = null;
if (replay) {
  const exp = join(work, "long.toml");
  // The tour's modes once, then RW set-point steps every 20 s for the rest of the run.
  let steps = `[[at]]\nt_s = 0.0\ndo = { command = "set_mode", mode = "rw" }\n`;
  for (let t = 20; t < seconds + 60; t += 20) {
    steps += `[[at]]\nt_s = ${t}.0\ndo = { command = "set_attitude_target", euler_deg = [0.0, 0.0, ${(t / 20) % 2 ? 20 : -20}.0] }\n`;
  }
  writeFileSync(exp, `name = "long"\ndescription = "browser memory: a session to replay"\nduration_s = ${seconds + 60}.0\nseed = 5\n[initial]\neuler_deg = [5.0, -3.0, 0.0]\ngimbal_deg = [90.0, 90.0, 90.0, 90.0]\n${steps}`);
  const rec = spawnSync(bin, ["run", "--quiet", "--experiment", exp, "--out", sessions], { cwd: root, encoding: "utf8" });
  if (rec.status !== 0) throw new Error("platform run failed: " + rec.stderr);
  recorded = readdirSync(sessions).find((f) => f.startsWith("long-") && f.endsWith(".mcap"));
  console.log("recorded", recorded);
}

const { platform, port } = await startPlatform(bin, ["--sessions", sessions, "--token-file", join(work, "token"),
  "--web", process.env.WEB_DIR ?? join(root, "target/web"), "--duration", String(seconds + 300)], root);

// Proportional set size [B] (shared pages split among the processes sharing them, so the sum
// is the memory the browser really holds) of the processes whose command line names `profile`,
// the renderer (the page: JS, wasm, canvas) apart.
function chromiumRss(profile) {
  let renderer = 0, total = 0;
  for (const pid of readdirSync("/proc").filter((d) => /^\d+$/.test(d))) {
    try {
      const cmd = readFileSync(`/proc/${pid}/cmdline`, "utf8");
      if (!cmd.includes(profile)) continue;
      const kb = Number(/Pss:\s+(\d+)/.exec(readFileSync(`/proc/${pid}/smaps_rollup`, "utf8"))?.[1] ?? 0);
      total += kb * 1024;
      if (cmd.includes("--type=renderer")) renderer += kb * 1024;
    } catch { /* the process ended */ }
  }
  return { renderer, total };
}

const profile = mkdtempSync(join(tmpdir(), "iacs-chromium-"));
const browser = await launchChromium(profile);
const mb = (b) => (b / 1e6).toFixed(1);
let failed = false;
try {
  const page = await browser.newPage();
  const cdp = await browser.newCDPSession(page);
  await cdp.send("Performance.enable");
  await page.goto(`http://127.0.0.1:${port}/?gl`);
  await page.waitForFunction(() => window.iacsStarted === true || window.iacsError, null, { timeout: 120000 });
  const state = async () => JSON.parse((await page.evaluate(() => window.iacsState)) ?? "{}");
  const canvas = await page.locator("#iacs_canvas").boundingBox();
  async function click(name) {
    const end = Date.now() + 10000;
    while (Date.now() < end) {
      const r = JSON.parse((await page.evaluate(() => window.iacsWidgets)) ?? "[]").find((w) => w.name === name);
      if (r && r.w > 0) {
        await page.mouse.click(canvas.x + r.x + r.w / 2, canvas.y + r.y + r.h / 2);
        await sleep(300);
        return;
      }
      await sleep(200);
    }
    throw new Error(`widget ${name} not on screen`);
  }
  const end0 = Date.now() + 60000;
  while (Date.now() < end0 && !((await state()).connected && (await state()).live)) await sleep(200);
  if (replay) {
    await sleep(3000);
    await click("replay_list");
    await click(`session_open_${recorded}`);
    await sleep(2000);
    await click("replay_play");
  }
  const rows = [];
  const t0 = Date.now();
  let lastT = null;
  while ((Date.now() - t0) / 1000 < seconds) {
    await sleep(SAMPLE_S * 1000);
    const s = await state();
    const { metrics } = await cdp.send("Performance.getMetrics");
    const heap = metrics.find((m) => m.name === "JSHeapUsedSize")?.value ?? 0;
    const wasm = await page.evaluate(() => window.iacsWasmBytes?.() ?? 0);
    const rss = chromiumRss(profile);
    const t = replay ? s.replay_frame_t_s ?? null : s.live?.t_s ?? null;
    rows.push({ t: (Date.now() - t0) / 1000, renderer: rss.renderer, total: rss.total, heap, wasm, shown: t });
    console.log(`t ${rows.at(-1).t.toFixed(0).padStart(5)} s: renderer ${mb(rss.renderer)} MB, browser ${mb(rss.total)} MB (PSS), JS heap ${mb(heap)} MB, wasm ${mb(wasm)} MB, shown t ${t}`);
    if (!s.connected) throw new Error("the app lost its link: " + JSON.stringify(s).slice(0, 300));
    if (t === null || (lastT !== null && t <= lastT)) throw new Error(`the shown time stopped at ${t} (was ${lastT})`);
    lastT = t;
  }
  const first = rows.find((r) => r.t >= Math.min(60, seconds / 2)) ?? rows[0];
  const last = rows.at(-1);
  const peak = Math.max(...rows.map((r) => r.total));
  console.log(`BROWSER_MEMORY mode=${replay ? "replay" : "live"} seconds=${last.t.toFixed(0)} renderer_start_mb=${mb(first.renderer)} renderer_end_mb=${mb(last.renderer)} total_end_mb=${mb(last.total)} total_peak_mb=${mb(peak)} wasm_end_mb=${mb(last.wasm)} heap_end_mb=${mb(last.heap)} shown_t=${lastT}`);
} catch (e) {
  console.error("FAIL: " + e.message);
  failed = true;
} finally {
  await browser.close();
  platform.kill("SIGTERM");
}
process.exit(failed ? 1 : 0);
