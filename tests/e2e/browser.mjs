// End-to-end test of the page in headless Chromium (Debian's, driven by playwright-core):
// start `mdrl serve` on a free port with a temporary data dir, open the page, and check that
// the robot moves, that its path grows, that switching world and model works, and that a run
// started from the dashboard shows progress and finishes. Then, in a Chromium that offers
// WebGPU (SwiftShader's adapter, through --enable-unsafe-webgpu), that the page moves the
// policy's forward pass to WebGPU and the robot goes on exploring. No error or warning may
// reach the browser console. Saves screenshots, and writes what it measured (first move after
// load, policy step time on flex and on WebGPU, bundle sizes) to OUT/browser-perf.json for
// docs/BENCHMARKS.md.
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

// Debian's headless Chromium, with `gpuFlag` (--disable-gpu, or --enable-unsafe-webgpu for
// SwiftShader's WebGPU adapter).
function launch(gpuFlag) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: ["--no-sandbox", gpuFlag, "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run"],
  });
}

// A page that records every console error and warning, and a wait on something it shows,
// with a deadline that only fails the check.
async function watchedPage(browser, defaultTimeout) {
  const page = await browser.newPage({ viewport: { width: 1180, height: 1100 } });
  const messages = [];
  page.on("console", (m) => {
    if (m.type() === "error" || m.type() === "warning") messages.push(`${m.type()}: ${m.text()}`);
  });
  page.on("pageerror", (e) => messages.push(`pageerror: ${e.message}`));
  const wait = (fn, arg, what, timeout = defaultTimeout) =>
    page.waitForFunction(fn, arg, { timeout }).then(() => true, (e) => { console.log(`  (${what}: ${e.message.split("\n")[0]})`); return false; });
  return { page, messages, wait };
}

// The page in a Chromium with a WebGPU adapter (SwiftShader: WebGPU on the CPU, as this
// machine has no GPU): the forward pass moves to WebGPU and the robot keeps exploring.
async function webgpuPhase() {
  const gpuBrowser = await launch("--enable-unsafe-webgpu");
  try {
    const { page, messages: console_, wait } = await watchedPage(gpuBrowser, 180_000);
    // Left to choose, the page times both forward passes and keeps the faster.
    await page.goto(url);
    const offered = await page.evaluate(async () => !!(navigator.gpu && await navigator.gpu.requestAdapter()));
    check(offered, "this Chromium offers a WebGPU adapter");
    check(await wait(() => window.mdrl?.backend().times || window.mdrl?.backend().gpuError, null, "timing"),
      "the page times the forward pass on WebGPU and on flex");
    const auto = await page.evaluate(() => window.mdrl.backend());
    check(auto.times && (auto.backend === "webgpu") === (auto.times.webgpuMs < auto.times.flexMs),
      `the faster acts (${auto.backend}; WebGPU ${auto.times?.webgpuMs.toFixed(1)} ms, flex ${auto.times?.flexMs.toFixed(1)} ms)`);

    // Asked for WebGPU, the page runs every forward pass there.
    await page.goto(`${url}/?backend=webgpu`);
    const onGpu = await wait(() => window.mdrl?.backend().backend === "webgpu" || window.mdrl?.backend().gpuError,
      null, "WebGPU policy");
    const backend = await page.evaluate(() => window.mdrl.backend());
    check(onGpu && backend.backend === "webgpu", `the policy's forward pass moves to WebGPU${backend.gpuError ? ": " + backend.gpuError : ""}`);
    const readyMs = await page.evaluate(() => performance.now());
    const dqnDiff = await page.evaluate(() => window.mdrl.compareWithFlex(20));
    check(dqnDiff <= 1e-3, `on WebGPU the DQN's Q values equal flex's (largest relative difference ${dqnDiff.toExponential(2)})`);
    const a = await page.evaluate(() => JSON.parse(window.mdrl.status()));
    check(await wait((n) => JSON.parse(window.mdrl.status()).path_points > n + 10, a.path_points, "path on WebGPU"),
      "on WebGPU the robot moves and its path grows");
    const stepMs = await page.evaluate(() => window.mdrl.timeSteps(50));
    check((await page.evaluate(() => window.mdrl.backend())).backend === "webgpu", "the steps timed ran on WebGPU");
    await page.screenshot({ path: join(out, "viewer-webgpu.png") });
    // The other shipped model, the DDPG actor, on WebGPU too.
    const ddpg = await page.$$eval("#model option", (os) => os.map((o) => o.value).find((v) => v.includes("ddpg")));
    await page.selectOption("#model", ddpg);
    check(await wait((v) => window.mdrl.modelUrl() === v && window.mdrl.backend().backend === "webgpu", ddpg, "DDPG on WebGPU"),
      "switching model keeps the forward pass on WebGPU");
    const ddpgDiff = await page.evaluate(() => window.mdrl.compareWithFlex(20));
    check(ddpgDiff <= 1e-3, `on WebGPU the DDPG actor's turn and gas equal flex's (largest relative difference ${ddpgDiff.toExponential(2)})`);
    check(console_.length === 0, `no console errors or warnings on WebGPU${console_.length ? ": " + console_.join(" | ") : ""}`);
    return { webgpu_ready_ms: readyMs, webgpu_step_ms: stepMs, webgpu_max_relative_difference: Math.max(dqnDiff, ddpgDiff),
      forward_pass_ms: auto.times };
  } finally {
    await gpuBrowser.close();
  }
}

const data = mkdtempSync(join(tmpdir(), "mdrl-e2e-"));
const { server, url } = await startServer(data);
const browser = await launch("--disable-gpu");
try {
  const { page, messages: console_, wait: waitFor } = await watchedPage(browser, 60_000);
  const status = () => page.evaluate(() => JSON.parse(window.mdrl.status()));

  // The CPU path, as `?backend=cpu` asks: the page does not look for a WebGPU adapter (in a
  // Chromium without one, looking makes Chromium itself warn "No available adapters.").
  await page.goto(`${url}/?backend=cpu`);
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

  const webgpu = await webgpuPhase();
  const bundle = statSync(join(root, "web", "pkg", "mdrl_web_bg.wasm")).size;
  const webgpuBundle = statSync(join(root, "web", "pkg-webgpu", "mdrl_web_bg.wasm")).size;
  const perf = { first_move_ms: first, policy_step_ms: stepMs, bundle_bytes: bundle,
    webgpu_bundle_bytes: webgpuBundle, ...webgpu, chromium: browser.version() };
  writeFileSync(join(out, "browser-perf.json"), JSON.stringify(perf, null, 2));
  console.log(`measured: first move ${first.toFixed(0)} ms after load, policy step ${stepMs.toFixed(2)} ms, bundle ${(bundle / 1e6).toFixed(2)} MB`);
  console.log(`measured on WebGPU: forward pass there ${webgpu.webgpu_ready_ms?.toFixed(0)} ms after load, policy step ${webgpu.webgpu_step_ms?.toFixed(2)} ms, bundle ${(webgpuBundle / 1e6).toFixed(2)} MB`);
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
