// Real-browser end-to-end test of the ground station (issue: "a real-browser end-to-end test in
// CI"): a real `platform serve` serving the web bundle, Debian's Chromium headless driven by
// playwright-core (never a downloaded browser). The page loads, the app connects as operator,
// a real mouse click on the RW-mode button (its rectangle is exported by the app in
// window.iacsWidgets) changes the platform's mode, as a separate viewer connection sees in the
// telemetry. The screenshot must not be blank; it is kept in target/browser-e2e/.
//
// Usage: node e2e.mjs  (after scripts/build-web.sh and a build of the platform binary)
import { chromium } from "playwright-core";
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { PNG } from "pngjs";
import WebSocket from "ws";

const root = resolve(import.meta.dirname, "../..");
const out = join(root, "target/browser-e2e");
mkdirSync(out, { recursive: true });
const work = mkdtempSync(join(tmpdir(), "iacs-browser-"));
const bin = process.env.PLATFORM_BIN ?? join(root, "target/debug/platform");
const token = "browser-e2e-operator-token-0123456789";
writeFileSync(join(work, "token"), token + "\n");

function fail(msg) {
  console.error("FAIL: " + msg);
  process.exitCode = 1;
  throw new Error(msg);
}

const platform = spawn(bin, ["serve", "--bind", "127.0.0.1:0", "--sessions", join(work, "sessions"),
  "--token-file", join(work, "token"), "--web", join(root, "target/web"), "--duration", "170"],
  { cwd: root, stdio: ["ignore", "pipe", "inherit"] });
const port = await new Promise((ok, no) => {
  let buf = "";
  platform.stdout.on("data", (d) => {
    buf += d;
    const m = buf.match(/serving on http:\/\/127\.0\.0\.1:(\d+)/);
    if (m) ok(Number(m[1]));
  });
  platform.on("exit", (c) => no(new Error("platform exited with " + c)));
  setTimeout(() => no(new Error("platform did not start")), 30000);
});
console.log("platform on port", port);

// A viewer that watches the platform's mode.
const viewer = new WebSocket(`ws://127.0.0.1:${port}/ws`);
let mode = null;
viewer.on("message", (data) => {
  const m = JSON.parse(String(data));
  if (m.type === "telemetry") mode = m.frame.mode;
});

const browser = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "iacs-chromium-")), {
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  viewport: { width: 1400, height: 900 },
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader"],
});
let ok = false;
try {
  const page = await browser.newPage();
  page.on("console", (m) => console.log("page:", m.text()));
  const t0 = Date.now();
  await page.goto(`http://127.0.0.1:${port}/?gl&token=${token}`);
  await page.waitForFunction(() => window.iacsStarted === true || window.iacsError, null, { timeout: 120000 });
  const err = await page.evaluate(() => window.iacsError);
  if (err) fail("the app failed to start: " + err);
  console.log(`app started in ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  // Wait until the app is operator with authority and shows the RW button.
  await page.waitForFunction(() => {
    try {
      const w = JSON.parse(window.iacsWidgets ?? "[]");
      return w.some((r) => r.name === "mode_rw") && window.iacsAuthority === true;
    } catch { return false; }
  }, null, { timeout: 60000 });
  const rects = JSON.parse(await page.evaluate(() => window.iacsWidgets));
  const rw = rects.find((r) => r.name === "mode_rw");
  const canvas = await page.locator("#iacs_canvas").boundingBox();
  const x = canvas.x + rw.x + rw.w / 2, y = canvas.y + rw.y + rw.h / 2;
  console.log(`clicking mode_rw at (${x.toFixed(0)}, ${y.toFixed(0)}); platform mode before: ${mode}`);
  if (mode === "rw") fail("platform already in rw mode");
  await page.mouse.click(x, y);
  const end = Date.now() + 20000;
  while (mode !== "rw" && Date.now() < end) await new Promise((r) => setTimeout(r, 100));
  if (mode !== "rw") fail(`platform mode is ${mode} after the click, expected rw`);
  console.log("platform telemetry shows mode rw after the click");
  await new Promise((r) => setTimeout(r, 1500));
  const shot = join(out, "ground-station.png");
  await page.screenshot({ path: shot });
  const png = PNG.sync.read(readFileSync(shot));
  const colors = new Set();
  for (let i = 0; i < png.data.length; i += 4 * 7) colors.add((png.data[i] << 16) | (png.data[i + 1] << 8) | png.data[i + 2]);
  console.log(`screenshot ${shot}: ${png.width}x${png.height}, ${colors.size} distinct colours (sampled)`);
  if (colors.size < 50) fail("the screenshot is blank");
  ok = true;
} finally {
  await browser.close();
  viewer.close();
  platform.kill("SIGTERM");
}
if (ok) console.log("PASS: browser end-to-end");
