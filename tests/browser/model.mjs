// Model vs rig in a real browser (issue 14): a fresh `platform serve` whose simulated rig has
// an effect the nominal model lacks (the shipped demo rig, assets/demo-rig.toml: the centre of
// mass three times as far off the pivot), the
// ground station in Debian's Chromium headless, every step a real click on the canvas. The page
// shows the gap on the body rates; the operator opens "Diagnose and apply", diagnoses the live
// rig's last 50 s, reads the result (the centre-of-mass offset named), applies the corrected
// model to the shadow and sees the live residual shrink. Screenshots go to target/browser-model/.
//
// Usage: node model.mjs  (after scripts/build-web.sh and a build of the platform binary)
import { launchChromium, pageDriver, platformBin, reporter, startPlatform } from "./common.mjs";
import { mkdirSync, mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const root = resolve(import.meta.dirname, "../..");
const out = join(root, "target/browser-model");
mkdirSync(out, { recursive: true });
for (const f of readdirSync(out)) if (f.endsWith(".png") || f === "figures.txt") rmSync(join(out, f));
const work = mkdtempSync(join(tmpdir(), "iacs-browser-model-"));
const bin = platformBin(root);
const token = "browser-model-operator-token-0123456789";
writeFileSync(join(work, "token"), token + "\n");
// Shares over 20 s, so the residual after Apply is read within a minute.
writeFileSync(join(work, "shadow.toml"),
  readFileSync(join(root, "assets/shadow.toml"), "utf8").replace("horizon_s = 60.0", "horizon_s = 20.0"));
const t0 = Date.now();
const { figures, figure, fail, check } = reporter();
// Gyro p and q: their mean r² above the noise's 1.
const excess = (m) => m.mean_r2[0] + m.mean_r2[1] - 2;

const { platform, port } = await startPlatform(bin, ["--rig", join(root, "assets/demo-rig.toml"),
  "--shadow-config", join(work, "shadow.toml"), "--sessions", join(work, "sessions"),
  "--token-file", join(work, "token"), "--web", join(root, "target/web"), "--duration", "600"], root);
const browser = await launchChromium(mkdtempSync(join(tmpdir(), "iacs-chromium-")));
let ok = false;
let shotNo = 0;
let page = null;
try {
  page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") console.log("page:", m.text()); });
  const { state, click, typeInto, waitState, shot, findCanvas, toggleSections } = pageDriver(page, { out, fail, counter: () => ++shotNo });
  await page.goto(`http://127.0.0.1:${port}/?gl`);
  await page.waitForFunction(() => window.iacsStarted === true || window.iacsError, null, { timeout: 120000 });
  await findCanvas();
  await typeInto("token_field", token);
  await click("authenticate");
  await waitState((s) => s.role === "operator", 30, "operator role");

  // The gap, live: the summary names a body rate.
  const gap = await waitState((s) => s.model && s.model.gap && s.model.horizon_s > 15, 60, "the gap shown");
  figure(`gap shown: "${gap.model.summary}"`);
  check(/gap in gyro_[pq]/.test(gap.model.summary), "the summary names gyro p or q");
  await shot("gap");

  // Diagnose the live rig's last 50 s, interleaved (the recommended split).
  // Fold the gain and set-point sections (the lower first) so the diagnosis fits on screen.
  await toggleSections("section_target", "section_gains", "section_diagnose");
  await typeInto("diagnose_last_s", "50");
  await waitState((s) => s.live && s.live.t_s > 57, 60, "57 s of rig time");
  await click("diagnose_split_interleaved");
  const wall = Date.now();
  await click("diagnose_start");
  const running = await waitState((s) => s.diagnosis && s.diagnosis.state === "running", 20, "diagnosis running");
  figure(`diagnosis ${running.diagnosis.id} running: ${running.diagnosis.stage}`);
  await shot("diagnosing");
  const done = await waitState((s) => s.diagnosis && s.diagnosis.state !== "running", 120, "diagnosis finished");
  figure(`diagnosis ${done.diagnosis.state} after ${((Date.now() - wall) / 1000).toFixed(1)} s: accepted ${JSON.stringify(done.diagnosis.accepted)}; report ${done.diagnosis.report_url}`);
  check(done.diagnosis.state === "done" && done.diagnosis.accepted.some((a) => a.startsWith("cm_offset")),
    "the diagnosis names the centre-of-mass offset");
  const report = await fetch(`http://127.0.0.1:${port}${done.diagnosis.report_url}`);
  check(report.status === 200, `its report is served (${report.status})`);
  await shot("diagnosis-result");

  // Apply: the shadow runs the corrected model; the residual on new data shrinks.
  const before = (await state()).model;
  await click("diagnosis_apply");
  const after = await waitState((s) => s.model && s.model.revision === 1 && s.model.horizon_s >= 15, 60,
    "the corrected model's residual over 15 s");
  const [b, a] = [excess(before), excess(after.model)];
  figure(`gyro p + q mean r² excess over the noise: ${b.toFixed(2)} before Apply, ${a.toFixed(2)} after (${(100 * (b - a) / b).toFixed(1)} % gone); "${after.model.summary}"`);
  check(b > 5 && b - a >= 0.8 * b, "Apply takes at least 80 % of the excess away");
  await shot("applied");
  figure(`journey took ${((Date.now() - t0) / 1000).toFixed(1)} s of wall time`);
  ok = true;
} finally {
  if (!ok && page) await page.screenshot({ path: join(out, "failure.png") }).catch(() => {});
  await browser.close();
  platform.kill("SIGTERM");
}
writeFileSync(join(out, "figures.txt"), figures.join("\n") + "\n");
if (ok) console.log("PASS: model vs rig journey");
else process.exitCode = 1;
