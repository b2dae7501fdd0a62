// The operator's journey in a real browser (issue 10, part 5): a fresh `platform serve` serving
// the web bundle, Debian's Chromium headless driven by playwright-core (never a downloaded
// browser), every step a real mouse click or key press on the canvas at the rectangle the app
// exports (window.iacsWidgets); what the app shows is read back from window.iacsState
// (GroundApp::probe) and what the platform does from a separate viewer connection.
//
// The journey: favicon; authenticate with the operator token (typed), request authority; CMG
// from a fresh start (the platform sequences wheel spin-up and gimbal slew by itself), VSCMG,
// RW; a gain change the platform then flies (read back from telemetry `gains`), an invalid gain
// refused with its reason; thrusters through the confirmation dialog; replay of an earlier
// session (recorded first by `platform run`) with play / pause / seek back and forward, each
// checked: position shown vs frame displayed, seek error, plots with recorded data at the new
// position and no line across the jump, no `dropped` from replay pacing; a live interlock trip
// during the replay (a second, scripted operator takes authority and goes quiet: the link-loss
// watchdog sends the live rig to Safe) shown as an alert banner, SAFE NOW acting on the live rig
// during the replay; back to live. Screenshots go to target/browser-e2e/.
//
// Usage: node e2e.mjs  (after scripts/build-web.sh and a build of the platform binary)
import { launchChromium, pageDriver, platformBin, recordSession, reporter, startPlatform } from "./common.mjs";
import { mkdirSync, mkdtempSync, readdirSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import WebSocket from "ws";

const root = resolve(import.meta.dirname, "../..");
const out = join(root, "target/browser-e2e");
mkdirSync(out, { recursive: true });
// Only this run's screenshots stay.
for (const f of readdirSync(out)) if (f.endsWith(".png") || f === "figures.txt") rmSync(join(out, f));
const work = mkdtempSync(join(tmpdir(), "iacs-browser-"));
const sessions = join(work, "sessions");
const bin = platformBin(root);
const token = "browser-e2e-operator-token-0123456789";
writeFileSync(join(work, "token"), token + "\n");
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const t0 = Date.now();
const since = () => ((Date.now() - t0) / 1000).toFixed(1) + " s";
const { figures, figure, fail, check } = reporter();
// A failure that the rest of the journey can go on after (a mode step the platform did not
// reach): the test fails at the end, and every later step is still checked.
const failures = [];
function softFail(msg) {
  console.error("FAIL (going on): " + msg);
  failures.push(msg);
  process.exitCode = 1;
}

// 1. An earlier session to replay: 40 s in RW from a tilt, set-point steps at 12 s and 26 s,
// so the recording moves and a seek lands somewhere recognisable.
mkdirSync(sessions, { recursive: true });
const earlier = recordSession(bin, root, sessions, join(work, "earlier.toml"), {
  name: "earlier", description: "browser e2e: a recorded session to replay", duration_s: 40, seed: 3,
  euler_deg: [8, -4, 0], gimbal_deg: [90, 90, 90, 90],
  at: [
    [0, '{ command = "set_mode", mode = "rw" }'],
    [12, '{ command = "set_attitude_target", euler_deg = [0.0, 0.0, 30.0] }'],
    [26, '{ command = "set_attitude_target", euler_deg = [0.0, 0.0, -20.0] }'],
  ],
});
console.log("recorded", earlier);

// 2. A fresh platform.
const { platform, port } = await startPlatform(bin, ["--sessions", sessions,
  "--token-file", join(work, "token"), "--web", join(root, "target/web"), "--duration", "900"], root);
console.log("platform on port", port);

// A viewer that watches the live rig: the truth the page is checked against.
const viewer = new WebSocket(`ws://127.0.0.1:${port}/ws`);
let live = null;
const modesSeen = [];
viewer.on("message", (data) => {
  const m = JSON.parse(String(data));
  if (m.type === "telemetry" && !m.replay) {
    live = m.frame;
    if (modesSeen.at(-1) !== live.mode) modesSeen.push(live.mode);
  }
});
async function waitLive(pred, secs, what) {
  const end = Date.now() + secs * 1000;
  while (Date.now() < end) {
    if (live && pred(live)) return live;
    await sleep(100);
  }
  throw new Error(`${what}: not seen within ${secs} s (live mode ${live?.mode}, sequence ${JSON.stringify(live?.sequence)})`);
}

const fav = await fetch(`http://127.0.0.1:${port}/favicon.ico`);
check(fav.status === 200 && (fav.headers.get("content-type") ?? "").includes("icon"),
  `/favicon.ico served (${fav.status}, ${fav.headers.get("content-type")})`);

const browser = await launchChromium(mkdtempSync(join(tmpdir(), "iacs-chromium-")));
let ok = false;
let shotNo = 0;
let page = null;
try {
  page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") console.log("page:", m.text()); });
  const d = pageDriver(page, { out, fail, counter: () => ++shotNo });
  const { state, rect, click, typeInto, waitState, shot } = d;
  // Plots drawn now: none blank, none with a line step longer than `maxStep` seconds, every
  // one holding data within `around` seconds before `t`.
  function plotsShow(s, t, around, maxStep) {
    // The model's residual strips are checked on their own (the shadow runs a fraction of a
    // second behind the rig: a window starts when the readings around its start are in).
    const bad = s.plots.filter((p) => p.slug !== "model_residual").filter((p) => p.points < 20 || p.max_step_s > maxStep || p.t_max === null
      || p.t_max < t - 0.5 || p.t_min > t - around);
    return { ok: s.plots.length > 0 && bad.length === 0, bad };
  }

  await page.goto(`http://127.0.0.1:${port}/?gl`);
  await page.waitForFunction(() => window.iacsStarted === true || window.iacsError, null, { timeout: 120000 });
  const err = await page.evaluate(() => window.iacsError);
  if (err) fail("the app failed to start: " + err);
  figure(`app started in ${since()}`);
  const canvas = await d.findCanvas();
  await waitState((s) => s.connected && s.live, 30, "connected with live telemetry");

  // Authenticate with the token typed into the field, then ask for authority.
  await typeInto("token_field", token);
  await click("authenticate");
  await waitState((s) => s.role === "operator", 30, "operator role after Authenticate");
  await click("request_authority");
  await waitState((s) => s.holds_authority, 30, "operator holding command authority");
  check(true, "authenticated by typing the token; authority held");
  await shot("operator");

  // CMG from a fresh start: one click, the platform sequences the rest.
  check(live.mode === "idle", `platform starts in idle (${live.mode})`);
  for (const [mode, button] of [["cmg", "mode_cmg"], ["vscmg", "mode_vscmg"], ["rw", "mode_rw"]]) {
    const rigT = live.t_s, wall = Date.now();
    await click(button);
    // Mid-sequence the page shows the live progress.
    const seq = await waitState((s) => s.live.mode === mode || s.live.sequence.phase !== "none", 20,
      `${mode}: sequence or mode shown`);
    if (seq.live.mode !== mode) {
      await sleep(3000);
      await shot(`${mode}-sequence`);
      const s = await state();
      console.log(`${mode}: sequence shown: ${JSON.stringify(s.live.sequence)}`);
    }
    // Safe on the way (an interlock trip) ends the wait at once.
    let reached = await waitLive((f) => (f.mode === mode && f.sequence.phase === "none") || f.mode === "safe", 120,
      `mode ${mode}`).catch(() => null);
    if (reached && reached.mode !== mode) reached = null;
    if (!reached) {
      softFail(`${mode} not reached from ${modesSeen.at(-2)} (live mode ${live.mode}; modes ${modesSeen.join(" → ")}); clicking it again from ${live.mode}`);
      await shot(`${mode}-not-reached`);
      await click(button);
      reached = await waitLive((f) => f.mode === mode && f.sequence.phase === "none", 120, `mode ${mode} (second try)`);
      const s = await state();
      console.log(`${mode} on the second try; commands: ${JSON.stringify(s.sent.slice(0, 3))}`);
      figure(`${mode.toUpperCase()} reached on a second click from ${modesSeen.at(-2)}`);
      await shot(mode);
      continue;
    }
    figure(`${mode.toUpperCase()} reached ${(reached.t_s - rigT).toFixed(1)} s of rig time after the click ` +
      `(${((Date.now() - wall) / 1000).toFixed(1)} s wall); wheels ${reached.wheel_speed_rad_s.map((w) => (w * 30 / Math.PI).toFixed(0)).join(", ")} rpm`);
    await waitState((s) => s.live.mode === mode, 20, `top bar shows ${mode}`);
    const ack = await waitState((s) => s.sent.find((c) => c.what === `mode ${mode}`)?.status === "completed", 20,
      `set_mode ${mode} completed`);
    check(ack, `set_mode ${mode}: ack completed, shown in My commands`);
    await shot(mode);
  }
  figure(`modes the platform went through: ${modesSeen.join(" → ")}`);

  // Model vs rig: the platform's shadow of the nominal model beside this (nominal) rig.
  const mv = await waitState((s) => s.model && s.model.t_s > 10
    && s.plots.some((p) => p.slug === "model_residual" && p.points > 50), 30, "model vs rig shown");
  const res = mv.plots.find((p) => p.slug === "model_residual");
  const att = mv.plots.find((p) => p.slug === "attitude");
  figure(`model vs rig: "${mv.model.summary}"; residual strips ${res.points} points up to ${res.t_max?.toFixed(1)} s (rig ${mv.live.t_s.toFixed(1)} s); attitude plot ${att.model_points} dashed model points`);
  check(att.model_points > 50 && mv.live.t_s - res.t_max < 2, "the model's residual strips and dashed predictions are drawn, under 2 s behind the rig");
  await shot("model-vs-rig");

  // A gain change the platform flies (RW mode), read back from telemetry.
  await typeInto("gain_gp_x", "5.5");
  await click("gains_send");
  const flown = await waitLive((f) => Math.abs(f.gains.gp[0] - 5.5) < 1e-9, 10, "Gp x 5.5 flown");
  check(!flown.gains_fixed, `gains in force now Gp ${JSON.stringify(flown.gains.gp)} (telemetry)`);
  await waitState((s) => Math.abs(s.live.gains.gp[0] - 5.5) < 1e-9, 20, "gains in force shown as read back");
  // An invalid gain: refused with its reason, nothing sent.
  const sentBefore = (await state()).sent.length;
  await typeInto("gain_gp_x", "12");
  await click("gains_send");
  const refused = await waitState((s) => s.gains_refusal, 20, "invalid gain refused");
  check(refused.gains_refusal.includes("λmax(G_p) = 12") && refused.sent.length === sentBefore,
    `invalid gain refused with the reason "${refused.gains_refusal}", nothing sent`);
  await shot("gains");
  await typeInto("gain_gp_x", "5.5");

  // Thrusters, through the confirmation dialog.
  // Right after typing, a busy page may take a click for the text field's focus: click again
  // when no dialog came (a person would too).
  let dialog = null;
  for (let attempt = 1; attempt <= 3 && !dialog; attempt++) {
    await click("mode_thrusters");
    const end = Date.now() + 8000;
    while (Date.now() < end && !dialog) {
      const s = await state();
      if (s.pending_confirmation) dialog = s;
      else await sleep(200);
    }
    if (!dialog) console.log(`thrusters click ${attempt}: no dialog within 8 s`);
  }
  if (!dialog) fail("thrusters confirmation dialog: not shown after 3 clicks");
  console.log("dialog:", dialog.pending_confirmation);
  check(live.mode !== "thrusters", "nothing happens before confirming");
  await shot("thrusters-confirm");
  await click("confirm");
  await waitLive((f) => f.mode === "thrusters", 30, "thrusters mode");
  const thr = await waitState((s) => s.live.mode === "thrusters" && s.live.gains_fixed, 20, "thrusters gains shown as fixed");
  check(thr.live.gains_fixed, `thrusters mode flies the fixed gains ${JSON.stringify(thr.live.gains.gp)}, shown as fixed`);
  await shot("thrusters");

  // Replay an earlier session, beside the live rig. Fold the gain and set-point sections (by
  // their headers) so the replay controls are on screen.
  // The lower one first: folding it moves nothing above it.
  await d.toggleSections("section_target", "section_gains");
  await click("replay_list");
  await rect(`session_open_${earlier}`);
  const droppedBefore = (await state()).dropped;
  await click(`session_open_${earlier}`);
  const opened = await waitState((s) => s.replaying && s.replay && s.replay_frame_t_s !== null, 20, "replay opened with its first frame");
  check(Math.abs(opened.replay_frame_t_s - opened.replay.t_s) < 0.01,
    `on open the replay views show the recording's frame at ${opened.replay_frame_t_s} s (position ${opened.replay.t_s} s)`);
  check(opened.live.mode === "thrusters", `the top bar still shows the live mode (${opened.live.mode})`);
  await shot("replay-open");
  await click("replay_play");
  await waitState((s) => s.replay.playing, 20, "playing");
  let worst = 0;
  for (let k = 0; k < 15; k++) {
    await sleep(200);
    const s = await state();
    worst = Math.max(worst, Math.abs(s.replay.t_s - s.replay_frame_t_s));
  }
  figure(`while playing: position shown vs frame displayed, worst of 15 samples ${worst.toFixed(3)} s (limit 0.1 s)`);
  check(worst <= 0.1, "the timeline follows the frames");
  const playing = await state();
  check(playing.replay.t_s > 2, `the position moves while playing (${playing.replay.t_s.toFixed(2)} s)`);
  // `platform run` recorded this session without a shadow: the platform recomputes one with its
  // model, and the replay shows it (named so) with the model's dashed lines over the recording.
  const rc = await waitState((s) => s.model && /recomputed for this replay/.test(s.model.summary)
    && s.plots.some((p) => p.slug === "attitude" && p.model_points > 20), 30, "the recomputed shadow in the replay");
  figure(`replay of a batch session: "${rc.model.summary}"; attitude plot ${rc.plots.find((p) => p.slug === "attitude").model_points} dashed model points`);
  check(rc.replaying, "the recomputed shadow is shown in the replay");
  await shot("replay-playing");
  const seeksBefore = (await state()).seeks.length;
  await click("replay_play");
  await waitState((s) => !s.replay.playing, 20, "paused");
  await sleep(800);
  const paused = await state();
  check(paused.seeks.length === seeksBefore, `pause sends no seek (${paused.seeks.length - seeksBefore} sent)`);

  // Seek back, then forward, by dragging the timeline and letting go.
  const timeline = await rect("replay_timeline");
  for (const [label, fx] of [["back", 0.2], ["forward", 0.8]]) {
    const before = await state();
    const from = before.replay.t_s;
    const y = canvas.y + timeline.y + timeline.h / 2;
    const x0 = canvas.x + timeline.x + timeline.w * (from / before.replay.duration_s);
    // Slowly enough that the app (a few frames a second on a software renderer) sees the
    // press, the drag and the release in frames of their own.
    await page.mouse.move(x0, y);
    await sleep(300);
    await page.mouse.down();
    await sleep(300);
    for (let k = 1; k <= 10; k++) {
      await page.mouse.move(x0 + (canvas.x + timeline.x + timeline.w * fx - x0) * k / 10, y);
      await sleep(60);
    }
    await sleep(300);
    await page.mouse.up();
    const s = await waitState((s) => s.seeks.length === before.seeks.length + 1
      && Math.abs(s.replay.t_s - s.seeks.at(-1)) < 1e-9 && s.replay_frame_t_s !== null
      && Math.abs(s.replay_frame_t_s - s.seeks.at(-1)) <= 0.0051, 20, `seek ${label} lands`);
    const asked = s.seeks.at(-1);
    figure(`seek ${label}: from ${from.toFixed(2)} s to ${asked.toFixed(3)} s; position ${s.replay.t_s.toFixed(3)} s, frame shown ${s.replay_frame_t_s.toFixed(3)} s (error ${Math.abs(s.replay_frame_t_s - asked).toFixed(4)} s, limit 1 frame = 0.005 s); one seek sent`);
    check(label === "back" ? asked < from : asked > from, `the seek went ${label}`);
    await sleep(1000);
    const after = await state();
    check(after.seeks.length === before.seeks.length + 1, "exactly one seek for the drag");
    const p = plotsShow(after, asked, Math.min(10, 0.8 * asked), 1.0);
    figure(`after seek ${label}: ${after.plots.map((q) => `${q.slug} ${q.points} pts ${q.t_min?.toFixed(1)}..${q.t_max?.toFixed(1)} s, step ≤ ${q.max_step_s.toFixed(2)} s`).join("; ")}`);
    check(p.ok, `plots show recorded data up to the new position, none blank or bridged (${JSON.stringify(p.bad)})`);
    // The frame at the seek carries the model's predictions over the window before it: the
    // dashed lines reach back as far as the measured ones (the shadow starts 5 s in).
    const att = after.plots.find((q) => q.slug === "attitude");
    const reach = Math.max(att.window[0], 5.5);
    figure(`after seek ${label}: attitude model lines ${att.model_points} points from ${att.model_t_min?.toFixed(2)} s (window from ${att.window[0].toFixed(2)} s, measured from ${att.t_min?.toFixed(2)} s)`);
    check(att.model_points > 20 && att.model_t_min !== null && att.model_t_min <= reach + 1.5,
      `the model lines reach back to the window's start after the seek ${label}`);
    await shot(`replay-seek-${label}`);
  }
  check((await state()).dropped === droppedBefore, "replay pacing reported no dropped frames");

  // A live interlock trip during the replay: a second operator takes authority and goes quiet;
  // the link-loss watchdog sends the live rig to Safe. The page must raise the alert.
  const other = new WebSocket(`ws://127.0.0.1:${port}/ws`);
  await new Promise((r) => other.on("open", r));
  other.send(JSON.stringify({ type: "authenticate", token }));
  await sleep(300);
  other.send(JSON.stringify({ type: "request_authority", take_over: true }));
  const tripped = await waitLive((f) => f.mode === "safe", 20, "watchdog sends the live rig to safe");
  // The trip event and the telemetry frame that carries the new mode are separate messages; the
  // page may show one a frame before the other, so wait for both.
  const alertWall = Date.now();
  const alert = await waitState((s) => s.alerts.some((a) => a.includes("watchdog")) && s.live.mode === "safe", 20,
    "live interlock alert and live mode safe during replay");
  figure(`live interlock during replay: alerts shown ${JSON.stringify(alert.alerts)}; live mode on the top bar ${alert.live.mode} (rig t ${tripped.t_s.toFixed(1)} s); both shown ${((Date.now() - alertWall) / 1000).toFixed(1)} s after the node client saw safe`);
  check(alert.replaying && alert.live.mode === "safe", "the alert and the live mode show while replaying");
  await rect("alert_banner");
  await shot("replay-live-alert");
  other.close();
  // SAFE NOW acts on the live rig during the replay (after taking authority back).
  await click("take_over");
  await waitState((s) => s.holds_authority, 20, "authority taken back");
  await click("safe_now");
  const safe = await waitState((s) => s.sent.find((c) => c.what === "safe")?.status === "completed", 20, "SAFE NOW during replay");
  check(safe.replaying, "SAFE NOW completed on the live rig while replaying");
  await click("alert_ack");
  await waitState((s) => s.alerts.length === 0, 20, "alert acknowledged");

  // Back to live: live plots, no replay.
  await click("replay_close");
  const back = await waitState((s) => !s.replaying && s.plots.length > 0, 20, "back to live");
  const p = plotsShow(back, back.live.t_s, 5, 1.0);
  check(p.ok, `live plots restored up to t ${back.live.t_s.toFixed(1)} s, no line across a gap (${JSON.stringify(p.bad)})`);
  await shot("back-to-live");
  figure(`journey took ${since()} of wall time`);
  ok = true;
} finally {
  if (!ok && page) await page.screenshot({ path: join(out, "failure.png") }).catch(() => {});
  await browser.close();
  viewer.close();
  platform.kill("SIGTERM");
}
writeFileSync(join(out, "figures.txt"), figures.join("\n") + "\n");
if (!ok) process.exitCode = 1;
if (ok && failures.length === 0) console.log("PASS: browser journey");
else if (ok) console.log(`FAIL: the journey went on to the end, but ${failures.length} step(s) failed:\n  ${failures.join("\n  ")}`);
