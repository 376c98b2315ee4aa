// End-to-end test of the page in headless Chromium (Debian's, driven by playwright-core):
// start `mdrl serve` on a free port with a temporary data dir, open the page, and check that
// the robot moves, that its path grows, that switching world and model works, and that a run
// started from the dashboard shows progress and finishes. No error or warning may reach the
// browser console. Saves a screenshot, and writes what it measured (first move after load,
// policy step time, bundle size) to OUT/browser-perf.json for docs/BENCHMARKS.md.
//
//   node tests/e2e/browser.mjs [--mdrl PATH] [--out DIR]
//
// Every wait is on something the page shows, with a deadline that only fails the test.
import { spawn } from "node:child_process";
import { mkdtempSync, mkdirSync, rmSync, statSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const root = resolve(dirname(fileURLToPath(import.meta.url)), "../..");
const arg = (name, fallback) => {
  const at = process.argv.indexOf(name);
  return at > 0 ? process.argv[at + 1] : fallback;
};
const targetDir = process.env.CARGO_TARGET_DIR ?? join(root, "target");
const mdrl = arg("--mdrl", join(targetDir, "debug", "mdrl"));
const out = resolve(arg("--out", join(root, "target", "e2e")));
mkdirSync(out, { recursive: true });

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures += 1;
}

async function startServer(data) {
  const server = spawn(mdrl, ["serve", "--addr", "127.0.0.1:0", "--data", data, "--site", root], {
    stdio: ["ignore", "pipe", "inherit"],
  });
  const url = await new Promise((ok, fail) => {
    let text = "";
    server.stdout.on("data", (chunk) => {
      text += chunk;
      const m = text.match(/listening on (http:\/\/[^\s/]+)/);
      if (m) ok(m[1]);
    });
    server.on("exit", (code) => fail(new Error(`mdrl serve exited with ${code}`)));
  });
  return { server, url };
}

const data = mkdtempSync(join(tmpdir(), "mdrl-e2e-"));
const { server, url } = await startServer(data);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run"],
});
try {
  const page = await browser.newPage({ viewport: { width: 1180, height: 1100 } });
  const console_ = [];
  page.on("console", (m) => {
    if (m.type() === "error" || m.type() === "warning") console_.push(`${m.type()}: ${m.text()}`);
  });
  page.on("pageerror", (e) => console_.push(`pageerror: ${e.message}`));

  const status = () => page.evaluate(() => JSON.parse(window.mdrl.status()));
  const waitFor = (fn, arg, what, timeout = 60_000) =>
    page.waitForFunction(fn, arg, { timeout }).then(() => true, (e) => { console.log(`  (${what}: ${e.message.split("\n")[0]})`); return false; });

  await page.goto(url);
  check(await waitFor(() => window.mdrlStats?.steps > 5, null, "first steps"), "a trained policy moves after load");
  const first = await page.evaluate(() => window.mdrlStats.firstMoveMs);
  const a = await status();
  check(await waitFor((n) => JSON.parse(window.mdrl.status()).path_points > n + 10, a.path_points, "path"), "the path grows");
  const b = await status();
  check(a.pose.x !== b.pose.x || a.pose.y !== b.pose.y || a.pose.yaw !== b.pose.yaw, "the robot's pose changes");

  // Policy step time, measured in the page over 600 steps (one 500-step window closes, so the
  // charts have a point); then the view for the README.
  const stepMs = await page.evaluate(() => window.mdrl.timeSteps(600));
  await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  await page.screenshot({ path: join(out, "viewer.png") });

  await page.selectOption("#world", "complex");
  check(await waitFor(() => JSON.parse(window.mdrl.status()).world === "complex", null, "world"), "switching world to complex");
  const models = await page.$$eval("#model option", (os) => os.map((o) => o.value));
  check(models.length >= 2, `two or more models to choose from (${models.length})`);
  check(a.policy.algorithm === "dqn", "the page opens on the shipped DQN");
  const current = await page.evaluate(() => window.mdrl.modelUrl());
  const other = models.find((m) => m !== current);
  await page.selectOption("#model", other);
  check(await waitFor((v) => window.mdrl.modelUrl() === v && JSON.parse(window.mdrl.status()).step > 3, other, "model"),
    "switching model");
  check((await status()).policy.algorithm === "ddpg", "the other shipped model is the DDPG");
  await page.screenshot({ path: join(out, "viewer-switched.png") });

  // The dashboard: start a short run, follow it to the end.
  await page.click("#tab-train");
  await page.fill("#config", JSON.stringify({ preset: "dqn-n8", world: "simple", steps: 150, seed: 2,
    learning_starts: 40, metrics_window: 50, checkpoint_every: 50, memory: { replay_capacity: 500 } }));
  await page.click("#start-run");
  check(await waitFor(() => /^step \d+/.test(document.querySelector("#progress").textContent), null, "progress", 120_000),
    "the dashboard shows live progress");
  check(await waitFor(() => document.querySelector("#progress").dataset.status === "finished", null, "finished", 300_000),
    "the run started from the dashboard finishes");
  check(await waitFor(() => document.querySelectorAll("#runs tbody tr").length === 1, null, "runs table"), "the run is listed");
  await page.screenshot({ path: join(out, "dashboard.png") });

  // The real robot's view, with `mdrl emulate` as the robot: connect from the Robot tab and
  // see its odometry path drawn.
  const emulator = spawn(mdrl, ["emulate", "--world", "simple"], { stdio: ["pipe", "pipe", "ignore"] });
  try {
    const ready = await new Promise((ok, fail) => {
      let text = "";
      emulator.stdout.on("data", (chunk) => {
        text += chunk;
        for (const line of text.split("\n")) {
          try {
            const event = JSON.parse(line);
            if (event.event === "ready") ok(event);
          } catch { /* a partial line */ }
        }
      });
      emulator.on("exit", (code) => fail(new Error(`mdrl emulate exited with ${code}`)));
    });
    await page.click("#tab-robot");
    await page.fill("#robot-kobuki", ready.kobuki);
    await page.fill("#robot-ranges", ready.ranges);
    await page.fill("#robot-depth", ready.depth);
    await page.fill("#robot-depth-size", ready.depth_size);
    await page.click("#robot-connect button[type=submit]");
    check(await waitFor(() => window.mdrl.robotPoints() > 3, null, "robot path", 120_000),
      "the real robot's path is drawn from the robot bridge");
    await page.screenshot({ path: join(out, "robot.png") });
    await page.click("#robot-stop");
    check(await waitFor(() => /stopped|disconnected/.test(document.querySelector("#robot-status").textContent), null, "robot stop"),
      "the robot stops from the page");
  } finally {
    emulator.kill("SIGTERM");
  }

  check(console_.length === 0, `no console errors or warnings${console_.length ? ": " + console_.join(" | ") : ""}`);

  const bundle = statSync(join(root, "web", "pkg", "mdrl_web_bg.wasm")).size;
  const perf = { first_move_ms: first, policy_step_ms: stepMs, bundle_bytes: bundle, chromium: browser.version() };
  writeFileSync(join(out, "browser-perf.json"), JSON.stringify(perf, null, 2));
  console.log(`measured: first move ${first.toFixed(0)} ms after load, policy step ${stepMs.toFixed(2)} ms, bundle ${(bundle / 1e6).toFixed(2)} MB`);
} finally {
  await browser.close();
  server.kill("SIGTERM");
  await new Promise((ok) => server.on("exit", ok));
  rmSync(data, { recursive: true, force: true });
}
if (failures > 0) {
  console.log(`${failures} check(s) failed`);
  process.exit(1);
}
console.log(`all browser checks passed; screenshots in ${out}`);
