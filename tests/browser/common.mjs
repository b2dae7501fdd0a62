// What the browser scripts share: a fresh `platform serve` on a free port serving the web
// bundle, and Debian's Chromium headless (never a downloaded browser) with a fresh profile.
import { chromium } from "playwright-core";
import { spawn, spawnSync } from "node:child_process";
import { readFileSync, readdirSync, writeFileSync } from "node:fs";
import { join, resolve } from "node:path";
import { PNG } from "pngjs";

// The platform binary: PLATFORM_BIN, resolved against the folder the command was typed in (the
// scripts start the platform in the repository root, so a relative path would otherwise miss),
// or the debug build.
export function platformBin(root) {
  return process.env.PLATFORM_BIN ? resolve(process.env.PLATFORM_BIN) : join(root, "target/debug/platform");
}

// Starts `bin serve` with `args` (in `cwd`); resolves with the process and the port it printed.
export async function startPlatform(bin, args, cwd) {
  // No demo session (a fresh folder's first recording): the journeys count their own sessions.
  const platform = spawn(bin, ["serve", "--bind", "127.0.0.1:0", "--no-demo-session", ...args], { cwd, stdio: ["ignore", "pipe", "inherit"] });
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
  return { platform, port };
}

// An experiment (docs/experiments.md) written to `file` and flown by `bin run` into `dir`; returns
// the recorded session's file name. `at` lists [t_s, the command as TOML inline table].
export function recordSession(bin, root, dir, file, { name, description, duration_s, seed, euler_deg, gimbal_deg, at }) {
  const list = (v) => `[${v.map((x) => x.toFixed(1)).join(", ")}]`;
  let toml = `name = "${name}"\ndescription = "${description}"\nduration_s = ${duration_s.toFixed(1)}\nseed = ${seed}\n`;
  toml += `[initial]\neuler_deg = ${list(euler_deg)}\ngimbal_deg = ${list(gimbal_deg)}\n`;
  for (const [t, command] of at) toml += `[[at]]\nt_s = ${t.toFixed(1)}\ndo = ${command}\n`;
  writeFileSync(file, toml);
  const before = new Set(readdirSync(dir));
  const run = spawnSync(bin, ["run", "--quiet", "--experiment", file, "--out", dir], { cwd: root, encoding: "utf8" });
  if (run.status !== 0) throw new Error(`platform run ${file} failed: ${run.stderr}`);
  const made = readdirSync(dir).find((f) => !before.has(f) && f.startsWith(name + "-") && f.endsWith(".mcap"));
  if (!made) throw new Error(`platform run ${file} recorded no session in ${dir}`);
  return made;
}

// Chromium headless on the profile folder `profile`, rendering through SwiftShader's WebGL2.
export function launchChromium(profile) {
  return chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1400, height: 900 },
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--enable-unsafe-swiftshader"],
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Drives the ground station on `page` as a person would: real mouse clicks and key presses on
// the canvas at the rectangles the app exports (window.iacsWidgets), what it shows read back
// from window.iacsState (GroundApp::probe). `fail(msg)` throws; screenshots go to `out`,
// numbered by `counter()`.
export function pageDriver(page, { out, fail, counter }) {
  let canvas = null;
  const state = async () => JSON.parse((await page.evaluate(() => window.iacsState)) ?? "{}");
  const rects = async () => JSON.parse((await page.evaluate(() => window.iacsWidgets)) ?? "[]");
  async function findCanvas() {
    canvas = await page.locator("#iacs_canvas").boundingBox();
    return canvas;
  }
  async function rect(name, secs = 10) {
    const end = Date.now() + secs * 1000;
    while (Date.now() < end) {
      const r = (await rects()).find((w) => w.name === name);
      if (r && r.w > 0) return r;
      await sleep(100);
    }
    fail(`widget ${name} not on screen (have: ${(await rects()).map((w) => w.name).join(", ")})`);
  }
  async function click(name, fx = 0.5) {
    // Where the widget is now and still is a moment later (a banner or a progress line
    // appearing moves what is below it).
    let r = await rect(name);
    for (let k = 0; k < 20; k++) {
      await sleep(250);
      const again = await rect(name);
      if (again.x === r.x && again.y === r.y) break;
      r = again;
    }
    if (r.y + r.h / 2 > canvas.height || r.y < 0) fail(`widget ${name} is off screen (y ${r.y}): scrolled out of its panel`);
    await page.mouse.click(canvas.x + r.x + r.w * fx, canvas.y + r.y + r.h / 2);
    await sleep(150);
    // On a busy machine the page may fall behind the rig: a command then asks first ("The
    // screen shows the rig as it was N s ago…"). The operator reads it and confirms; so does
    // the journey, and says so.
    if (name !== "confirm" && name !== "cancel") {
      const behind = (p) => typeof p === "string" && p.startsWith("The screen shows the rig as it was");
      let s = await state();
      // The question comes with the next frame, which a behind page draws late.
      for (let k = 0; k < 20 && s.stale && !behind(s.pending_confirmation); k++) {
        await sleep(100);
        s = await state();
      }
      if (behind(s.pending_confirmation)) {
        console.log(`display behind at ${name}: "${s.pending_confirmation}" -> Confirm`);
        await click("confirm");
      }
    }
  }
  async function typeInto(name, text) {
    await click(name);
    await page.keyboard.press("Control+A");
    await page.keyboard.type(text);
    await sleep(100);
    // The first click after typing only takes the focus back from the page's hidden text
    // input (eframe's text agent) to the canvas: spend it on an empty spot of the left panel.
    await page.mouse.click(canvas.x + 8, canvas.y + canvas.height - 8);
    await sleep(150);
  }
  async function waitState(pred, secs, what) {
    const end = Date.now() + secs * 1000;
    let s = null;
    while (Date.now() < end) {
      s = await state();
      if (pred(s)) return s;
      await sleep(100);
    }
    fail(`${what}: not shown within ${secs} s; page state ${JSON.stringify(s)?.slice(0, 1500)}`);
  }
  async function shot(name) {
    const f = join(out, `${String(counter()).padStart(2, "0")}-${name}.png`);
    await page.screenshot({ path: f });
    const png = PNG.sync.read(readFileSync(f));
    const colors = new Set();
    for (let i = 0; i < png.data.length; i += 4 * 7) colors.add((png.data[i] << 16) | (png.data[i + 1] << 8) | png.data[i + 2]);
    if (colors.size < 50) fail(`screenshot ${f} is blank`);
    console.log(`screenshot ${f}`);
  }
  // Folds (or opens) the left panel's sections by their headers, in the order given: the lower
  // first, so that folding one moves nothing above it.
  async function toggleSections(...names) {
    for (const n of names) {
      await click(n);
      await sleep(700);
    }
  }
  return { state, rects, findCanvas, rect, click, typeInto, waitState, shot, toggleSections };
}

// The figures a journey prints (and keeps for figures.txt) and its checks: `fail` throws and
// sets the exit code; `check` fails unless its condition holds, else prints "ok".
export function reporter() {
  const figures = [];
  const figure = (line) => {
    figures.push(line);
    console.log("FIGURE " + line);
  };
  const fail = (msg) => {
    console.error("FAIL: " + msg);
    process.exitCode = 1;
    throw new Error(msg);
  };
  const check = (cond, msg) => {
    if (!cond) fail(msg);
    console.log("ok: " + msg);
  };
  return { figures, figure, fail, check };
}
