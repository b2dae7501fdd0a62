// The live view never lies (issue 25, item 1): a fresh `platform serve`, the ground station in
// Debian's Chromium headless with its CPU throttled through the DevTools protocol
// (Emulation.setCPUThrottlingRate), as on a slow or busy lab PC. A plain WebSocket client in
// this process follows the platform's rig time; every second the page's own account
// (window.iacsState: rig_t_s, the newest rig time drawn; lag_s, its age by the wall clock; stale,
// whether the "behind" warning shows) is compared with it. Passes when at every sample the page
// is within 1 s of the platform or says it is behind, and the warning never shows while the
// page is within 0.5 s. Prints the lag per phase and a last `BROWSER_THROTTLE key=value` line.
//
// Usage: node throttle.mjs [--rate R] [--seconds S]  (after scripts/build-web.sh and a build of
// the platform binary). R: the slow-down (default 20: a 2-core PC busy with a build drew the
// page at ~1 frame/s); S: seconds per throttled phase (default 30).
import WebSocket from "ws";
import { launchChromium, platformBin, reporter, startPlatform } from "./common.mjs";
import { mkdirSync, mkdtempSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const argv = process.argv.slice(2);
const arg = (name, dflt) => (argv.includes(name) ? Number(argv[argv.indexOf(name) + 1]) : dflt);
const rate = arg("--rate", 20);
const seconds = arg("--seconds", 30);
const root = resolve(import.meta.dirname, "../..");
const out = join(root, "target/browser-throttle");
mkdirSync(out, { recursive: true });
const work = mkdtempSync(join(tmpdir(), "iacs-throttle-"));
const bin = platformBin(root);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const { figures, figure, fail, check } = reporter();

const { platform, port } = await startPlatform(bin, ["--sessions", join(work, "sessions"),
  "--token-file", join(work, "token"), "--web", process.env.WEB_DIR ?? join(root, "target/web"),
  "--duration", String(4 * seconds + 200)], root);

// The platform's rig time, as a client that keeps up sees it.
let platformT = null;
const ws = new WebSocket(`ws://127.0.0.1:${port}/ws`);
ws.on("message", (d) => {
  const m = JSON.parse(d.toString());
  if (m.type === "telemetry" && !m.replay) platformT = m.frame.t_s;
  if (m.type === "hello" && m.latest) platformT = m.latest.t_s;
});

const browser = await launchChromium(mkdtempSync(join(tmpdir(), "iacs-chromium-")));
let ok = false;
const rows = [];
try {
  const page = await browser.newPage();
  await page.setViewportSize({ width: 1280, height: 720 });
  page.on("console", (m) => { if (m.type() === "error") console.log("page:", m.text()); });
  await page.goto(`http://127.0.0.1:${port}/?gl`);
  await page.waitForFunction(() => window.iacsStarted === true || window.iacsError, null, { timeout: 120000 });
  const state = async () => JSON.parse((await page.evaluate(() => window.iacsState)) ?? "{}");
  const until = Date.now() + 60000;
  while (Date.now() < until && (await state()).rig_t_s == null) await sleep(200);
  const first = await state();
  if (first.rig_t_s == null) fail(`the page shows no live rig time within 60 s: ${JSON.stringify(first).slice(0, 600)}`);
  const cdp = await page.context().newCDPSession(page);

  // One sample a second: the page's rig time against the platform's, and what the page says.
  async function phase(name, throttle, secs) {
    await cdp.send("Emulation.setCPUThrottlingRate", { rate: throttle });
    const lags = [];
    let falseAlarms = 0;
    const unflagged = [];
    for (let k = 0; k < secs; k++) {
      await sleep(1000);
      // The platform's time first: the page's answer may come late under the throttle, and
      // that delay is the test's, not the page's.
      const now = platformT;
      const s = await state();
      if (s.rig_t_s == null || now == null) continue;
      const behind = now - s.rig_t_s;
      lags.push(behind);
      // A lie: more than 1 s behind and not saying so.
      // A lie: more than 1 s behind and the warning not shown within a second (this sample
      // or the next, issue 25's "or the warning shows within 1 s").
      if (behind > 1.0 && !s.stale) unflagged.push(k);
      // A false alarm: the warning while the page keeps up. The first seconds after the CPU
      // comes back do not count: the page still weighs its slow draws of the last 2 s.
      if (s.stale && behind < 0.5 && s.behind_s < 0.5 && !(name === "recovered" && k < 3)) falseAlarms += 1;
      rows.push({ phase: name, k, platform_t_s: now, page_t_s: s.rig_t_s, behind_s: behind, lag_s: s.lag_s, stale: s.stale });
    }
    if (lags.length < secs / 3) fail(`${name}: only ${lags.length} samples of the page's rig time in ${secs} s`);
    const mine = rows.filter((r) => r.phase === name);
    const lies = unflagged.filter((k) => {
      const next = mine.find((r) => r.k === k + 1);
      return !(next && (next.stale || next.behind_s <= 1.0));
    }).length;
    const max = Math.max(0, ...lags);
    const stale = rows.filter((r) => r.phase === name && r.stale).length;
    figure(`${name} (CPU ÷${throttle}): page behind the platform max ${max.toFixed(2)} s over ${lags.length} samples; warning shown in ${stale}; > 1 s behind unflagged: ${unflagged.length} for one sample, ${lies} for longer`);
    return { max, lies, falseAlarms, stale };
  }

  const calm = await phase("unthrottled", 1, 10);
  const slow = await phase("throttled", rate, seconds);
  await page.screenshot({ path: join(out, "throttled.png") });
  const recover = await phase("recovered", 1, 15);
  await page.screenshot({ path: join(out, "recovered.png") });
  // A hiccup of this busy machine may really hold the page back once: at most 2 in 10.
  check(calm.max < 1.0 && calm.stale <= 2, `unthrottled: within 1 s, the warning in ${calm.stale} of 10 samples`);
  check(slow.lies === 0, "throttled: never more than 1 s behind without the warning within a second");
  check(calm.falseAlarms + slow.falseAlarms + recover.falseAlarms === 0, "no warning while within 0.5 s");
  const last = rows.filter((r) => r.phase === "recovered").slice(-3);
  check(last.every((r) => r.behind_s < 1.0 && !r.stale), "caught up once the CPU is back");
  console.log(`BROWSER_THROTTLE rate=${rate} calm_max_s=${calm.max.toFixed(2)} throttled_max_s=${slow.max.toFixed(2)} throttled_warned=${slow.stale} unflagged=${slow.lies} recovered_max_s=${recover.max.toFixed(2)}`);
  ok = true;
} catch (e) {
  if (process.exitCode !== 1) fail(String(e?.stack ?? e));
} finally {
  writeFileSync(join(out, "samples.json"), JSON.stringify(rows, null, 1));
  writeFileSync(join(out, "figures.txt"), figures.join("\n") + "\n");
  ws.close();
  await browser.close().catch(() => {});
  platform.kill("SIGTERM");
}
process.exit(ok ? 0 : 1);
