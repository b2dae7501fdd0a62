// A session opened by URL the way Foxglove opens a remote file: the official TypeScript MCAP
// reader (@mcap/core's McapIndexedReader, with @mcap/support's wasm decompressors, the reading
// stack of Foxglove's "Remote file" source) over HTTP Range requests against a real
// `platform serve`. Foxglove's web app itself cannot be reached from this machine.
//
// Checks: the session list gives the file's URL; the server answers the CORS preflight a page on
// app.foxglove.dev sends, and exposes the headers a ranged read needs; the reader opens the file
// from its summary alone (a small share of the file fetched); every channel is JSON with a JSON
// Schema; a 2-s window in the middle of the session reads back with messages parsed, in time
// order, on every topic the session records at that rate; the bytes fetched stay far below
// the file's size.
//
// Run: node foxglove.mjs (PLATFORM_BIN to pick the binary; default target/debug/platform).
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { mkdirSync, mkdtempSync, statSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { platformBin, recordSession, reporter, startPlatform } from "./common.mjs";

const root = resolve(import.meta.dirname, "../..");
const bin = platformBin(root);
const work = mkdtempSync(join(tmpdir(), "iacs-foxglove-"));
const sessions = join(work, "sessions");
mkdirSync(sessions, { recursive: true });
const { figure, fail, check } = reporter();

// 1. A 120-s batch session (RW, a set-point step), as a researcher would have from `platform run`.
const file = recordSession(bin, root, sessions, join(work, "foxglove.toml"), {
  name: "foxglove", description: "a session opened by URL with the official MCAP reader", duration_s: 120, seed: 5,
  euler_deg: [4, -2, 0], gimbal_deg: [90, 90, 90, 90],
  at: [
    [0, '{ command = "set_mode", mode = "rw" }'],
    [30, '{ command = "set_attitude_target", euler_deg = [0.0, 0.0, 20.0] }'],
  ],
});
const fileBytes = statSync(join(sessions, file)).size;

const { platform, port } = await startPlatform(bin, ["--sessions", sessions, "--duration", "300", "--no-shadow"], root);
const base = `http://127.0.0.1:${port}`;
try {
  // 2. The session list names the file; its URL is what Foxglove is given.
  const list = await (await fetch(`${base}/api/sessions`)).json();
  const entry = (Array.isArray(list) ? list : list.sessions ?? []).find((s) => s.name === file);
  check(entry !== undefined, `/api/sessions lists ${file}`);
  const url = `${base}/sessions/${encodeURIComponent(file)}`;

  // 3. CORS as a page on Foxglove's origin needs it: the preflight for a Range header, and the
  // response headers a script may read.
  const origin = "https://app.foxglove.dev";
  const pre = await fetch(url, { method: "OPTIONS", headers: { Origin: origin,
    "Access-Control-Request-Method": "GET", "Access-Control-Request-Headers": "range" } });
  const allowOrigin = pre.headers.get("access-control-allow-origin");
  const allowHeaders = (pre.headers.get("access-control-allow-headers") ?? "").toLowerCase();
  check(pre.ok && (allowOrigin === "*" || allowOrigin === origin) && allowHeaders.includes("range"),
    `CORS preflight from ${origin} allows a Range request (status ${pre.status}, allow-headers "${allowHeaders}")`);

  // 4. A readable over HTTP Range, counting what it fetches.
  let fetched = 0;
  let requests = 0;
  const head = await fetch(url, { method: "HEAD", headers: { Origin: origin } });
  const size = BigInt(head.headers.get("content-length") ?? "0");
  const exposed = (head.headers.get("access-control-expose-headers") ?? "").toLowerCase();
  check(head.ok && Number(size) === fileBytes, `HEAD gives the file's size (${size} B)`);
  check(head.headers.get("accept-ranges") === "bytes" && exposed.includes("content-range"),
    `ranges accepted and content-range exposed to scripts ("${exposed}")`);
  const readable = {
    size: async () => size,
    read: async (offset, length) => {
      if (length === 0n) return new Uint8Array();
      const end = offset + length - 1n;
      const res = await fetch(url, { headers: { Origin: origin, Range: `bytes=${offset}-${end}` } });
      if (res.status !== 206) fail(`Range bytes=${offset}-${end}: status ${res.status}, not 206`);
      const want = `bytes ${offset}-${end}/${size}`;
      if (res.headers.get("content-range") !== want) fail(`Range bytes=${offset}-${end}: content-range "${res.headers.get("content-range")}", not "${want}"`);
      const body = new Uint8Array(await res.arrayBuffer());
      if (BigInt(body.length) !== length) fail(`Range bytes=${offset}-${end}: ${body.length} B back`);
      fetched += body.length;
      requests += 1;
      return body;
    },
  };

  // 5. Open from the summary, as Foxglove does before it shows anything.
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
  const openFetched = fetched;
  figure(`opened ${file} (${(fileBytes / 1e6).toFixed(2)} MB) from its summary: ${requests} range requests, ${(openFetched / 1e3).toFixed(1)} kB (${(100 * openFetched / fileBytes).toFixed(2)} % of the file)`);
  const channels = [...reader.channelsById.values()];
  const topics = channels.map((c) => c.topic).sort();
  check(channels.length >= 5, `channels in the summary: ${topics.join(", ")}`);
  for (const c of channels) {
    const schema = reader.schemasById.get(c.schemaId);
    if (c.messageEncoding !== "json" || schema?.encoding !== "jsonschema") {
      fail(`${c.topic}: message encoding ${c.messageEncoding}, schema encoding ${schema?.encoding} (Foxglove needs json + jsonschema)`);
    }
    JSON.parse(new TextDecoder().decode(schema.data));
  }
  check(true, "every channel is JSON with a JSON Schema that parses");
  const compressions = new Set(reader.chunkIndexes.map((c) => c.compression));
  check(reader.chunkIndexes.length > 50, `${reader.chunkIndexes.length} chunks indexed, compression ${[...compressions].join(", ")}`);

  // 6. A 2-s window in the middle, as a seek in Foxglove reads it.
  const t0 = reader.statistics.messageStartTime;
  const span = reader.statistics.messageEndTime - t0;
  const start = t0 + span / 2n;
  const end = start + 2_000_000_000n;
  const before = fetched;
  const counts = new Map();
  let last = 0n;
  let ordered = true;
  for await (const m of reader.readMessages({ startTime: start, endTime: end })) {
    const topic = reader.channelsById.get(m.channelId).topic;
    counts.set(topic, (counts.get(topic) ?? 0) + 1);
    if (m.logTime < last) ordered = false;
    last = m.logTime;
    JSON.parse(new TextDecoder().decode(m.data));
  }
  const windowFetched = fetched - before;
  const summary = [...counts].map(([t, n]) => `${t} ${n}`).join(", ");
  figure(`2-s window at ${(Number(start - t0) / 1e9).toFixed(0)} s: ${summary}; ${(windowFetched / 1e3).toFixed(1)} kB fetched`);
  check(ordered, "messages come in log-time order");
  // 200 Hz raw channels, 50 Hz derived ones (recorder.derived_every_ticks = 4): 2 s each.
  for (const [topic, want] of [["/raw/inputs", 400], ["/raw/outputs", 400], ["/telemetry", 100], ["/truth", 100]]) {
    const n = counts.get(topic) ?? 0;
    check(Math.abs(n - want) <= 1, `${topic}: ${n} messages in the window (${want} expected)`);
  }
  check(fetched < fileBytes / 4, `all reads together fetched ${(100 * fetched / fileBytes).toFixed(1)} % of the file`);
} finally {
  platform.kill();
}
