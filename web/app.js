// Wires the page to the wasm API (web/src) and the server's REST API. No simulation,
// learning or drawing logic lives here: the viewer steps and draws in WebAssembly.

import init, { RobotTrack, Viewer, backend, draw_metric_charts } from "./pkg/mdrl_web.js";

// The policy's backend is chosen at run time. The viewer (simulator, fusion, memory, drawing)
// always runs in the default bundle (web/pkg/, under 5 MB), whose policy is flex on the CPU,
// so the robot moves at once. Where the browser offers a WebGPU adapter, the WebGPU bundle
// (web/pkg-webgpu/, burn's wgpu backend, much larger) loads meanwhile and takes the weights.
// Then both forward passes are timed on the current state, and the faster one acts: for one
// state at a time a GPU's read-back can cost more than flex's whole pass. `?backend=webgpu`
// takes WebGPU whatever the timing; `?backend=cpu` keeps to the CPU.
const backendAsked = new URLSearchParams(location.search).get("backend") ?? "auto";
let webgpuModule = null;

async function webgpuBundle() {
  if (backendAsked === "cpu" || !navigator.gpu) return null;
  try {
    if (!(await navigator.gpu.requestAdapter())) return null;
    // The WebGPU bundle is built only on request (scripts/build_web.sh --webgpu). fetch()
    // resolves against the page's address (/), import() against this module's (/web/), so the
    // address is made from import.meta.url for both.
    const bundleUrl = new URL("./pkg-webgpu/mdrl_web.js", import.meta.url).href;
    const built = await fetch(bundleUrl, { method: "HEAD" });
    if (!built.ok) {
      gpuError = "the WebGPU bundle is not built: bash scripts/serve.sh --webgpu (or scripts/build_web.sh --webgpu) builds it";
      return null;
    }
    const module = await import(bundleUrl);
    await module.default();
    return module;
  } catch (error) {
    gpuError = `the WebGPU bundle did not load: ${error}`;
    return null;
  }
}

const $ = (id) => document.getElementById(id);
const canvases = {
  world: $("world-canvas").getContext("2d"),
  depth: $("depth-canvas").getContext("2d"),
  stack: $("stack-canvas").getContext("2d"),
  charts: $("charts-canvas").getContext("2d"),
  runCharts: $("run-charts-canvas").getContext("2d"),
};

// What the end-to-end test reads. performance.now() counts from the start of navigation, so
// firstMoveMs is the time from opening the page to the robot's first move.
const stats = { firstMoveMs: null, steps: 0, lastStepMs: null, stepMsMean: null, errors: [] };
window.mdrlStats = stats;
window.mdrl = {
  status: () => viewer.status(),
  modelUrl: () => viewerModel,
  robotPoints: () => robotTrack?.len() ?? 0,
  // Where the policy's forward pass runs: "webgpu" or "flex", and why not WebGPU if not.
  backend: () => ({ backend: gpu ? "webgpu" : "flex", asked: backendAsked, times: backendTimes, gpuError }),
  // Over `n` steps on WebGPU, the largest difference between the GPU's outputs and flex's for
  // the same state, relative to 1 + |flex's|.
  compareWithFlex: async (n) => {
    await idle();
    let worst = 0;
    for (let i = 0; i < n; i += 1) {
      const [v, g] = [viewer, gpu];
      const state = v.observe();
      const flex = v.flex_outputs();
      const onGpu = await g.outputs(state);
      if (onGpu.length !== flex.length) return Infinity;
      flex.forEach((f, k) => { worst = Math.max(worst, Math.abs(onGpu[k] - f) / (1 + Math.abs(f))); });
      await stepOnce();
    }
    return worst;
  },
  // Mean milliseconds of `n` policy steps (sense, fuse, stack, forward, drive).
  timeSteps: async (n) => {
    await idle();
    const t0 = performance.now();
    for (let i = 0; i < n; i += 1) await stepOnce();
    return (performance.now() - t0) / n;
  },
};

let viewer = null;
let viewerModel = null;
// The policy on WebGPU (a GpuPolicy of the viewer's weights, in the WebGPU bundle), or null:
// the viewer's own flex.
let gpu = null;
let gpuError = null;
// The last timing of both forward passes: { flexMs, webgpuMs }.
let backendTimes = null;
// Counts the viewers started, so a GPU policy loaded for an older one is dropped.
let viewerGeneration = 0;
// A step on WebGPU awaits its read-back; no second step starts meanwhile.
let stepping = null;
let playing = true;
let stepCredit = 0;
let lastFrame = performance.now();
const worldJson = new Map();

async function getJson(url) {
  const response = await fetch(url);
  const body = await response.json();
  if (!response.ok) throw new Error(`${url}: ${body.error ?? response.status}`);
  return body;
}

function say(text) {
  $("message").textContent = text;
}

async function world(name) {
  if (!worldJson.has(name)) {
    const response = await fetch(`/api/worlds/${encodeURIComponent(name)}`);
    if (!response.ok) throw new Error(`world ${name}: ${response.status}`);
    worldJson.set(name, await response.text());
  }
  return worldJson.get(name);
}

async function weights(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`weights ${url}: ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

async function startViewer() {
  const worldText = await world($("world").value);
  const bytes = await weights($("model").value);
  await idle();
  viewer?.free();
  viewer = new Viewer(worldText, bytes, BigInt($("seed").value || 0));
  gpu?.free();
  gpu = null;
  viewerGeneration += 1;
  attachWebgpu(bytes, viewerGeneration); // in the background: flex acts meanwhile
  viewerModel = $("model").value;
  viewer.set_epsilon(Number($("epsilon").value));
  $("stack-canvas").width = viewer.stack_frames() * 84;
  say("");
}

// Moves the viewer's forward pass to WebGPU where the browser has it: loads the WebGPU bundle
// once, the weights onto the GPU, then hands the policy to the stepping (the reason it could
// not is kept in gpuError and shown in the status).
async function attachWebgpu(bytes, generation) {
  webgpuModule ??= webgpuBundle();
  const module = await webgpuModule;
  if (!module) return;
  try {
    const policy = await module.gpu_policy(bytes);
    await idle();
    if (generation !== viewerGeneration) {
      policy.free();
      return;
    }
    gpuError = null;
    const faster = await webgpuIsFaster(policy);
    if (generation !== viewerGeneration || !(faster || backendAsked === "webgpu")) {
      policy.free();
      return;
    }
    gpu = policy;
  } catch (error) {
    gpuError = String(error);
  }
}

// Times five forward passes of each backend on the viewer's current state (after one on the GPU
// to compile its kernels) and says whether WebGPU was faster.
async function webgpuIsFaster(policy) {
  const state = viewer.observe();
  const flexStart = performance.now();
  for (let i = 0; i < 5; i += 1) viewer.flex_outputs();
  const flexMs = (performance.now() - flexStart) / 5;
  await policy.outputs(state);
  const gpuStart = performance.now();
  for (let i = 0; i < 5; i += 1) await policy.outputs(state);
  backendTimes = { flexMs, webgpuMs: (performance.now() - gpuStart) / 5 };
  return backendTimes.webgpuMs < backendTimes.flexMs;
}

// Waits for a step in flight (on WebGPU) to finish.
async function idle() {
  while (stepping) await stepping;
}

async function fillSelectors() {
  const worlds = await getJson("/api/worlds");
  $("world").replaceChildren(...worlds.map((w) => new Option(`${w.name}: ${w.description}`, w.name)));
  const models = await getJson("/api/models");
  $("model").replaceChildren(
    ...models.map((m) => new Option(
      `${m.name} (${m.header.algorithm}, n = ${m.header.stack_frames}, ${m.header.trained_steps} steps in ${m.header.world})`,
      m.url,
    )),
  );
  if (models.length === 0) throw new Error("no model to watch: train one in the Train tab, or see web/models/README.md");
  // The paper's agent (DQN with n = 8) is what a visitor sees first.
  const first = models.find((m) => m.source === "shipped" && m.header.algorithm === "dqn") ?? models[0];
  $("model").value = first.url;
}

function drawViewer() {
  if (!viewer) return;
  const c = $("world-canvas");
  viewer.draw_world(canvases.world, c.width, c.height);
  viewer.draw_depth(canvases.depth, 3);
  viewer.draw_stack(canvases.stack, 1);
  viewer.draw_charts(canvases.charts, $("charts-canvas").width, $("charts-canvas").height);
  const s = JSON.parse(viewer.status());
  const rows = [
    ["step", s.step],
    ["IR left / centre / right", s.ranges ? s.ranges.map((r) => `${r.toFixed(2)} m`).join(" / ") : "–"],
    ["bumpers left / centre / right", s.bumpers ? s.bumpers.map((b) => (b ? "pressed" : "–")).join(" / ") : "–"],
    ["action", s.action ?? "–"],
    ["policy outputs", s.outputs?.q
      ? `Q left ${s.outputs.q.left.toFixed(2)}, right ${s.outputs.q.right.toFixed(2)}, forward ${s.outputs.q.forward.toFixed(2)}`
      : s.outputs?.actor ? `turn ${s.outputs.actor.turn.toFixed(2)}, gas ${s.outputs.actor.gas.toFixed(2)}` : "–"],
    ["reward", s.reward?.toFixed(3) ?? "–"],
    ["coverage", `${s.coverage.toFixed(1)} %`],
    ["collisions", s.collisions],
    ["policy step", stats.stepMsMean ? `${stats.stepMsMean.toFixed(2)} ms (${backendName()})` : backendName()],
  ];
  $("status").replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    return [dt, dd];
  }));
}

function backendName() {
  const times = backendTimes
    ? ` (one forward pass: WebGPU ${backendTimes.webgpuMs.toFixed(1)} ms, flex ${backendTimes.flexMs.toFixed(1)} ms)` : "";
  if (gpu) return `wgpu on WebGPU for the forward pass, flex for the rest${times}`;
  return gpuError ? `${backend()}; WebGPU not used: ${gpuError}` : `${backend()}${times}`;
}

// One step. On flex it is done when this returns; on WebGPU it returns the promise of the
// step, which reads the forward pass back asynchronously (a browser cannot block on the GPU).
function stepOnce() {
  if (!gpu) {
    const t0 = performance.now();
    stepTaken(t0, () => viewer.step(t0));
    return null;
  }
  const [v, g, t0] = [viewer, gpu, performance.now()];
  stepping = g.outputs(v.observe()).then((outputs) => {
    // The viewer may have been replaced (another world or model) while the GPU worked.
    if (v === viewer) stepTaken(t0, () => v.step_with(outputs, t0));
  }).finally(() => {
    stepping = null;
  });
  return stepping;
}

function stepTaken(t0, step) {
  step();
  const ms = performance.now() - t0;
  stats.steps += 1;
  stats.lastStepMs = ms;
  stats.stepMsMean = stats.stepMsMean === null ? ms : 0.95 * stats.stepMsMean + 0.05 * ms;
  if (stats.firstMoveMs === null) stats.firstMoveMs = performance.now();
}

// Each animation frame runs what the speed asks for, within a time budget, then draws and
// yields to the browser, so the page stays responsive at any speed. Steps on WebGPU run on
// across frames, one read-back at a time, within the same budget.
function frame(now) {
  const elapsed = Math.min(now - lastFrame, 250);
  lastFrame = now;
  if (viewer && playing && !stepping) {
    runDueSteps(elapsed).catch((error) => {
      playing = false;
      $("play").textContent = "Play";
      say(String(error));
    });
  }
  drawViewer();
  requestAnimationFrame(frame);
}

async function runDueSteps(elapsed) {
  const speed = $("speed").value;
  const budgetEnd = performance.now() + 12;
  if (speed === "fastest") {
    // A flex step is done when stepOnce returns (null), so flex steps stay in the frame.
    do {
      const pending = stepOnce();
      if (pending) await pending;
    } while (performance.now() < budgetEnd && playing);
  } else {
    stepCredit += (elapsed / 1000) * Number(speed);
    while (stepCredit >= 1 && performance.now() < budgetEnd && playing) {
      const pending = stepOnce();
      if (pending) await pending;
      stepCredit -= 1;
    }
    stepCredit = Math.min(stepCredit, 1);
  }
}

function on(id, event, handler) {
  $(id).addEventListener(event, async (e) => {
    try {
      await handler(e);
    } catch (error) {
      say(String(error));
    }
  });
}

on("play", "click", () => {
  playing = !playing;
  $("play").textContent = playing ? "Pause" : "Play";
});
on("step", "click", async () => {
  playing = false;
  $("play").textContent = "Play";
  await idle();
  await stepOnce();
});
on("epsilon", "input", () => {
  $("epsilon-value").textContent = Number($("epsilon").value).toFixed(2);
  viewer?.set_epsilon(Number($("epsilon").value));
});
on("clear", "click", () => viewer?.clear_path());
on("restart", "click", startViewer);
on("world", "change", startViewer);
on("model", "change", startViewer);

// ---- the training dashboard ----

let followed = null;
let followedRecords = [];

function trainSay(text) {
  $("train-message").textContent = text;
}

async function fillPresets() {
  const presets = await getJson("/api/presets");
  $("preset").replaceChildren(...presets.map((p) => new Option(p.name, p.name)));
  const show = () => {
    const preset = presets.find((p) => p.name === $("preset").value);
    $("config").value = JSON.stringify({ preset: preset.name, world: "simple", steps: preset.config.steps, seed: 1 }, null, 2);
  };
  $("preset").onchange = show;
  show();
}

async function listRuns() {
  const runs = await getJson("/api/runs");
  $("runs").tBodies[0].replaceChildren(...runs.map((run) => {
    const tr = document.createElement("tr");
    const cells = [run.id, run.status, `${run.step} / ${run.steps}`,
      run.last_metrics ? `${run.last_metrics["charts/coverage"].toFixed(1)} %` : "–"];
    for (const text of cells) {
      const td = document.createElement("td");
      td.textContent = text;
      tr.append(td);
    }
    const actions = document.createElement("td");
    const button = (label, handler) => {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = label;
      b.onclick = () => handler().catch((e) => trainSay(String(e)));
      actions.append(b);
    };
    button("follow", () => follow(run.id));
    if (run.status === "running" || run.status === "queued") button("stop", () => post(`/api/runs/${run.id}/stop`));
    if (["stopped", "failed", "interrupted"].includes(run.status)) button("resume", () => post(`/api/runs/${run.id}/resume`).then(() => follow(run.id)));
    if (run.status === "finished") button("watch", () => watch(run.id));
    tr.append(actions);
    return tr;
  }));
}

async function post(url, body) {
  const response = await fetch(url, body === undefined ? { method: "POST" }
    : { method: "POST", headers: { "content-type": "application/json" }, body });
  const answer = await response.json();
  if (!response.ok) throw new Error(answer.field ? `${answer.field}: ${answer.error}` : answer.error);
  await listRuns();
  return answer;
}

async function follow(id) {
  followed?.close();
  $("followed-title").textContent = `Progress of ${id}`;
  followedRecords = await getJson(`/api/runs/${id}/metrics`);
  draw_metric_charts(canvases.runCharts, JSON.stringify(followedRecords), $("run-charts-canvas").width, $("run-charts-canvas").height);
  followed = new EventSource(`/api/runs/${id}/events`);
  followed.addEventListener("progress", (e) => {
    const p = JSON.parse(e.data);
    const m = p.metrics;
    $("progress").textContent = `step ${p.step} / ${p.steps} · ${p.sps.toFixed(1)} steps/s · ETA ${Math.round(p.eta_s)} s · ε ${p.exploration.toFixed(3)}`
      + (m ? ` · window reward ${m["charts/reward_window"].toFixed(0)} · coverage ${m["charts/coverage"].toFixed(1)} % · collisions/1k ${m["charts/collisions_per_1k"].toFixed(0)}` : "");
    if (m && (followedRecords.length === 0 || followedRecords.at(-1).step < m.step)) {
      followedRecords.push(m);
      draw_metric_charts(canvases.runCharts, JSON.stringify(followedRecords), $("run-charts-canvas").width, $("run-charts-canvas").height);
    }
  });
  followed.addEventListener("status", (e) => {
    const s = JSON.parse(e.data);
    $("progress").dataset.status = s.status;
    if (!["queued", "running"].includes(s.status)) {
      followed.close();
      $("progress").textContent = `${s.status} at step ${s.step}` + (s.error ? `: ${s.error}` : "");
    }
    listRuns().catch((err) => trainSay(String(err)));
  });
}

async function watch(id) {
  await fillSelectors();
  $("model").value = `/api/runs/${id}/weights`;
  showTab("watch");
  await startViewer();
}

on("start-run", "click", async () => {
  const run = await post("/api/runs", $("config").value);
  trainSay(`started ${run.id}`);
  await follow(run.id);
});

// ---- the real robot, through the server's robot bridge ----

let robotTrack = null;
let robotEvents = null;

function showRobot(state) {
  robotTrack ??= new RobotTrack();
  if (state.pose) {
    const r = state.ranges ?? [-1, -1, -1];
    robotTrack.push(state.pose.x, state.pose.y, state.pose.yaw, state.collided, r[0], r[1], r[2]);
  }
  robotTrack.draw($("robot-canvas").getContext("2d"), $("robot-canvas").width, $("robot-canvas").height);
  const rows = [
    ["status", state.status], ["step", state.step],
    ["pose", state.pose ? `${state.pose.x.toFixed(2)} m, ${state.pose.y.toFixed(2)} m, ${state.pose.yaw.toFixed(2)} rad` : "–"],
    ["IR left / centre / right", state.ranges ? state.ranges.map((v) => `${v.toFixed(2)} m`).join(" / ") : "–"],
    ["bumpers", state.bumpers ? JSON.stringify(state.bumpers) : "–"],
    ["battery", state.battery_v ? `${state.battery_v.toFixed(1)} V (${state.charger})` : "–"],
    ["collisions", state.collisions], ["weights", state.weights ?? "–"], ["error", state.error ?? "–"],
  ];
  $("robot-status").replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    return [dt, dd];
  }));
}

function followRobot() {
  robotEvents?.close();
  robotTrack ??= new RobotTrack();
  robotEvents = new EventSource("/api/robot/events");
  robotEvents.addEventListener("state", (e) => showRobot(JSON.parse(e.data)));
  robotEvents.addEventListener("status", () => getJson("/api/robot").then(showRobot, (err) => { $("robot-message").textContent = String(err); }));
}

$("robot-connect").addEventListener("submit", (e) => {
  e.preventDefault();
  const body = JSON.stringify({
    kobuki: $("robot-kobuki").value, ranges: $("robot-ranges").value,
    depth: $("robot-depth").value, weights: $("robot-weights").value,
    ...($("robot-depth-size").value ? { depth_size: $("robot-depth-size").value } : {}),
  });
  robotTrack?.clear();
  post("/api/robot/connect", body).then(followRobot, (err) => { $("robot-message").textContent = String(err); });
});
on("robot-stop", "click", () => post("/api/robot/stop")
  .then(() => getJson("/api/robot"))
  .then(showRobot, (err) => { $("robot-message").textContent = String(err); }));

function showTab(name) {
  for (const tab of ["watch", "train", "robot"]) {
    $(`view-${tab}`).hidden = name !== tab;
    $(`tab-${tab}`).classList.toggle("active", name === tab);
  }
  if (name === "train") listRuns().catch((e) => trainSay(String(e)));
  if (name === "robot") followRobot();
}
on("tab-watch", "click", () => showTab("watch"));
on("tab-train", "click", () => showTab("train"));
on("tab-robot", "click", () => showTab("robot"));

async function main() {
  await init();
  await fillSelectors();
  await startViewer();
  requestAnimationFrame(frame);
  await fillPresets();
}

main().catch((error) => {
  stats.errors.push(String(error));
  say(String(error));
});
