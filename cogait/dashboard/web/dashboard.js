// cogait's dashboard: live signals over /ws, commands over /api/command, the e-stop by its own listener first; the
// browser sends the token as the HttpOnly cookie that the start-up URL set, out of this script's reach, so every URL
// here is relative but the listener's (the same host, its own port).
//
// Units: the stream's angles are radians (shown in degrees), its torques N m, its times s and µs; the status's
// parameters and ranges have d in degrees (a and c are unitless) and its gains carry their unit in gain_limits.
"use strict";
const DEG = 180 / Math.PI;
const WINDOW_ROWS = 1000;  // 10 s of the stream's rows (every 10th cycle of the 1 kHz loop)
const STALE_MS = 2000;  // no frame for this long: the page says that what it shows is stale
const ESTOP_ANSWER_MS = 1000;  // an e-stop unanswered for this long is shown as failed (the server confirms in 0.5 s)
const PRIORITY_ORDER = {high: 0, medium: 1, low: 2};
const RESETTABLE = /latched until reset/;  // a fault action's words for a fault that a reset clears
const $ = (id) => document.getElementById(id);

let status = null;  // the latest status, from the stream or a command's answer
let channels = null;  // the stream's column names
const rows = [];
let resetMark = null;  // faults[i] with i < resetMark came before the last reset this page knows of
const clientAlarms = new Map();  // what the page itself must say: the e-stop not confirmed, the stream lost
let lastFrameAt = performance.now();

// -- small helpers -----------------------------------------------------------------------------------------------
const ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"};
function esc(text) { return String(text).replace(/[&<>"']/g, (c) => ESCAPES[c]); }
function fmt(value) { return Number.isFinite(value) ? String(+value.toPrecision(6)) : String(value); }
function setHTML(element, html) { if (element.dataset.html !== html) { element.innerHTML = html; element.dataset.html = html; } }
function say(text, ok) { const m = $("message"); m.textContent = text; m.className = ok ? "ok" : "error"; }

/** Human words for a gain's key: "gains.hip_kp" -> "hip P gain". */
function gainName(key) {
  const words = {kp: "P gain", kd: "D gain"};
  return key.replace(/^gains\./, "").split("_").map((w) => words[w] || w).join(" ");
}

/** What a gait parameter is (eq. 5 of the seed: φ = a·φ_gen(t/c) + d; 1 the hip, 2 the knee), and its unit. */
function paramInfo(name) {
  const what = {a: "amplitude", c: "time stretch", d: "offset"}[name[0]] || name;
  const joint = {1: "hip", 2: "knee"}[name.slice(1)] || "";
  return {text: `${joint} ${what}`.trim(), unit: name[0] === "d" ? "deg" : "1"};
}

// -- commands ------------------------------------------------------------------------------------------------------
/** POST one command: {ok, code, reply} or {ok: false, code, error} (code 0: no answer at all). */
async function post(body) {
  let response;
  try {
    response = await fetch("api/command", {method: "POST", headers: {"Content-Type": "application/json"},
                                           body: JSON.stringify(body), keepalive: body.cmd === "estop"});
  } catch (error) {
    return {ok: false, code: 0, error: `no answer from the server (${error.message || error})`};
  }
  let reply = null;
  try { reply = await response.json(); } catch (error) { reply = null; }
  if (!response.ok) return {ok: false, code: response.status, error: (reply && reply.error) || `error ${response.status}`};
  return {ok: true, code: response.status, reply};
}

async function command(body, what) {
  const answer = await post(body);
  if (!answer.ok) { say(answer.error, false); return null; }
  say(`${what}: done`, true);
  if (body.cmd === "reset") resetMark = answer.reply.faults.length;
  showStatus(answer.reply);
  return answer.reply;
}

async function refreshStatus() {
  try {
    const response = await fetch("api/status", {cache: "no-store"});
    if (response.ok) showStatus(await response.json());
  } catch (error) { /* the stream's watchdog says so */ }
}

// The e-stop: sent on the press itself (pointerdown), not on the release, and on a keyboard's click; no dialog; any
// refusal, network error or slow answer is a high-priority alarm at the top of the page until one is confirmed.
let estopPressedAt = -Infinity;
function estopFailed(text) {
  clientAlarms.set("ESTOP_FAILED", {code: "ESTOP_FAILED", priority: "high", since_s: null,
    text: `EMERGENCY STOP NOT CONFIRMED: ${text}. Use the robot's hardware emergency stop.`});
  $("estop").classList.add("failed");
  say(`emergency stop NOT confirmed: ${text}`, false);
  renderAlarms();
}
/** The e-stop by its listener (a process of its own, which neither a flood of requests nor a busy server delays):
 * {ok} when the loop confirmed it, else {ok: false, error}. A POST without a body or a header of its own is a simple
 * request: no preflight stands before it, and the operator's cookie goes with it (cookies ignore the port). */
async function listenerEstop() {
  const port = status && status.estop_port;
  if (!port) return {ok: false, error: "no e-stop listener"};
  try {
    const response = await fetch(`${location.protocol}//${location.hostname}:${port}/estop`,
                                 {method: "POST", credentials: "include", keepalive: true, cache: "no-store"});
    const reply = await response.json().catch(() => null);
    if (response.ok && reply && reply.confirmed) return {ok: true};
    return {ok: false, error: (reply && reply.error) || `the e-stop listener answered ${response.status}`};
  } catch (error) {
    return {ok: false, error: `no answer from the e-stop listener (${error.message || error})`};
  }
}

// The listener first; where it fails, the dashboard's own route: two paths, either of which stops the loop.
async function sendEstop() {
  const slow = setTimeout(() => estopFailed(`no answer from the server within ${ESTOP_ANSWER_MS / 1000} s`),
                          ESTOP_ANSWER_MS);
  const first = await listenerEstop();
  const answer = first.ok ? {ok: true, reply: null} : await post({cmd: "estop"});
  clearTimeout(slow);
  if (!answer.ok) { estopFailed(`${first.error}; ${answer.error}`); return; }
  clientAlarms.delete("ESTOP_FAILED");
  $("estop").classList.remove("failed");
  say(`emergency stop: the loop confirmed its safe state${first.ok ? "" : ` (by the server: ${first.error})`}`, true);
  if (answer.reply) showStatus(answer.reply); else refreshStatus();
}
$("estop").addEventListener("pointerdown", (event) => {
  if (event.button !== 0) return;
  estopPressedAt = performance.now();
  sendEstop();
});
$("estop").addEventListener("click", () => {  // the release of that press, or Enter / Space on the focused button
  if (performance.now() - estopPressedAt < 1500) return;
  sendEstop();
});

// -- settings fields -------------------------------------------------------------------------------------------------
// A field shows the status's value unless it is being edited (focused, or changed and not yet applied). Apply sends
// only the changed fields; a refusal is said beside its field, and the field goes back to the status's value.
function fieldError(key, text) {
  const spans = [...document.querySelectorAll(".field-error")];
  const span = spans.find((s) => s.dataset.for === key) || spans.find((s) => key.startsWith(`${s.dataset.for}.`));
  if (!span) return;
  if (text) { span.textContent = text; span.dataset.key = key; } else if (!span.dataset.key || span.dataset.key === key) {
    span.textContent = ""; delete span.dataset.key;
  }
}
function sync(input, value) {
  if (input === document.activeElement || input.dataset.dirty) return;
  const text = typeof value === "number" ? fmt(value) : String(value);
  if (input.value !== text) input.value = text;
}
document.addEventListener("input", (event) => {  // an edit: the field is the user's, and its old refusal is over
  const key = event.target.dataset && event.target.dataset.key;
  if (key) { event.target.dataset.dirty = "1"; fieldError(key, ""); }
});

async function applyFields(form) {
  const inputs = [...form.querySelectorAll("[data-key]")].filter((input) => input.dataset.dirty);
  if (inputs.length === 0) { say("nothing changed to apply", true); return; }
  const done = [], refused = [];
  for (const input of inputs) {
    const key = input.dataset.key;
    delete input.dataset.dirty;
    if (input.type === "number" && input.value.trim() === "") {
      const error = `${key}: not a number${input.min !== "" ? `; allowed: [${input.min}, ${input.max}]` : ""}`;
      fieldError(key, error); refused.push(error); continue;
    }
    const value = input.type === "number" ? Number(input.value) : input.value;
    const answer = await post({cmd: "set", key, value});
    if (answer.ok) { fieldError(key, ""); done.push(`${key} = ${value}`); showStatus(answer.reply); }
    else { fieldError(key, answer.error); refused.push(answer.error); }
  }
  if (refused.length) {
    await refreshStatus();  // the refused fields show the value in force again
    say(`${refused.length} refused${done.length ? ` (${done.join(", ")}: done)` : ""}: ${refused.join("; ")}`, false);
  } else {
    say(`set ${done.join(", ")}: done`, true);
  }
}

function buildGains(s) {
  const limits = s.gain_limits || {};
  const keys = Object.keys(s.gains);
  if ($("gains").dataset.keys === keys.join()) return;
  $("gains").dataset.keys = keys.join();
  $("gains").innerHTML = '<table class="fields"><tr><th>gain [unit]</th><th>value</th><th>allowed</th></tr>' +
    keys.map((key) => {
      const lim = limits[key] || {};
      const unit = lim.unit ? ` [${esc(lim.unit)}]` : "";
      const range = lim.low !== undefined ? `${fmt(lim.low)} – ${fmt(lim.high)}` : "";
      const id = `gain-${key.replace(/\W/g, "-")}`;
      return `<tr><td><label for="${id}">${esc(gainName(key))}${unit}</label></td>` +
        `<td><input id="${id}" type="number" step="any" data-key="${esc(key)}"` +
        (lim.low !== undefined ? ` min="${lim.low}" max="${lim.high}"` : "") + "></td>" +
        `<td class="range">${range}</td></tr>` +
        `<tr class="error-row"><td colspan="3"><span class="field-error" data-for="${esc(key)}"></span></td></tr>`;
    }).join("") + "</table>";
}

function buildBounds(s) {
  const names = Object.keys(s.bounds);
  if ($("bounds").dataset.keys === names.join()) return;
  $("bounds").dataset.keys = names.join();
  $("bounds").innerHTML = '<tr><th>parameter</th><th>now</th><th>low</th><th>high</th><th>unit</th></tr>' +
    names.map((name) => {
      const info = paramInfo(name);
      return `<tr><td title="${esc(info.text)}">${esc(name)} <small>${esc(info.text)}</small></td>` +
        `<td class="now" data-param="${esc(name)}">–</td>` +
        `<td><input type="number" step="any" aria-label="${esc(name)} low" data-key="bounds.${esc(name)}.low"></td>` +
        `<td><input type="number" step="any" aria-label="${esc(name)} high" data-key="bounds.${esc(name)}.high"></td>` +
        `<td class="unit">${info.unit === "1" ? "–" : esc(info.unit)}</td></tr>` +
        `<tr class="error-row"><td colspan="5"><span class="field-error" data-for="bounds.${esc(name)}"></span></td></tr>`;
    }).join("");
}

function fillControls(s) {
  buildGains(s);
  buildBounds(s);
  const adaptation = $("adaptation");
  if (adaptation !== document.activeElement) adaptation.checked = s.adaptation.enabled;
  sync($("algorithm"), s.adaptation.algorithm);
  sync($("w"), s.adaptation.w);
  for (const input of $("gains").querySelectorAll("input[data-key]")) sync(input, s.gains[input.dataset.key]);
  for (const input of $("bounds").querySelectorAll("input[data-key]")) {
    const [, name, end] = input.dataset.key.split(".");
    sync(input, s.bounds[name][end === "low" ? 0 : 1]);
  }
  for (const cell of $("bounds").querySelectorAll("td.now")) {
    const value = s.params[cell.dataset.param];
    cell.textContent = value === undefined ? "–" : value.toFixed(cell.dataset.param[0] === "d" ? 2 : 3);
  }
}

// -- alarms and faults -------------------------------------------------------------------------------------------
function alarmsNow(s) {
  const list = s ? s.alarms.map((a) => ({...a})) : [];
  if (s && s.state === "loop_gone") {
    const gone = list.find((a) => a.code === "LOOP_GONE");
    const note = "The loop has ended: every control on this page is disabled.";
    if (gone) gone.text = `${note} ${gone.text.charAt(0).toUpperCase()}${gone.text.slice(1)}`;
    else list.push({code: "LOOP_GONE", priority: "high", text: note, since_s: null});
  }
  const error = s && s.recording && s.recording.error;
  if (error && !list.some((a) => a.code === "RECORDING_FAILED"))
    list.push({code: "RECORDING_FAILED", priority: "medium", text: `the recording failed: ${error}`, since_s: null});
  for (const alarm of clientAlarms.values()) list.push(alarm);
  return list.sort((x, y) => (PRIORITY_ORDER[x.priority] ?? 3) - (PRIORITY_ORDER[y.priority] ?? 3));
}

// Each alarm is one element, kept while its alarm lasts and updated in place: a screen reader announces a new one
// (the banner is an assertive live region), not every alarm again at each status.
function renderAlarms() {
  const banner = $("alarms");
  const list = alarmsNow(status);
  const keep = new Set(list.map((a) => a.code));
  for (const element of [...banner.children]) {
    if (element.classList.contains("no-alarm") ? list.length > 0 : !keep.has(element.dataset.code)) element.remove();
  }
  if (list.length === 0 && !banner.querySelector(".no-alarm")) {
    const none = document.createElement("div");
    none.className = "no-alarm";
    none.textContent = "no active alarm";
    banner.append(none);
  }
  list.forEach((a, i) => {
    let element = [...banner.children].find((e) => e.dataset.code === a.code);
    if (!element) {
      element = document.createElement("div");
      element.dataset.code = a.code;
      element.innerHTML = '<span class="priority"></span><b></b> <span class="text"></span> <span class="since"></span>';
      element.querySelector("b").textContent = a.code;
    }
    const className = `alarm ${a.priority}`;
    if (element.className !== className) element.className = className;
    const parts = {".priority": a.priority, ".text": a.text, ".since": a.since_s != null ? `since ${a.since_s.toFixed(1)} s` : ""};
    for (const [selector, text] of Object.entries(parts)) {
      const part = element.querySelector(selector);
      if (part.textContent !== text) part.textContent = text;
    }
    if (banner.children[i] !== element) banner.insertBefore(element, banner.children[i] || null);
  });
}

/** Which faults an alarm of now stands for: the newest of its code (at its time, where the alarm says one). */
function activeFaults(faults, alarms) {
  const active = new Set();
  for (const alarm of alarms) {
    for (let i = faults.length - 1; i >= 0; i--) {
      const f = faults[i];
      if (f.code === alarm.code && (alarm.since_s == null || Math.abs(f.time_s - alarm.since_s) < 1e-6)) {
        active.add(i);
        break;
      }
    }
  }
  return active;
}

function trackReset(previous, s) {
  if (resetMark === null) {  // a page opened mid-session: a resettable fault that is no alarm now was reset (the
    resetMark = 0;           // server lists a latched fault as an alarm in "estop" and "fault", not yet in "safe_hold")
    if (!["safe_hold", "loop_gone"].includes(s.state)) {
      const active = activeFaults(s.faults, s.alarms);
      for (let i = s.faults.length - 1; i >= 0; i--)
        if (RESETTABLE.test(s.faults[i].action || "") && !active.has(i)) { resetMark = i + 1; break; }
    }
  } else if (previous && previous.state !== "stopped" && s.state === "stopped") {
    resetMark = Math.max(resetMark, s.faults.length);  // only a reset leads back to "stopped"
  }
}

function renderFaults(s) {
  const active = activeFaults(s.faults, s.alarms);
  const items = [];
  for (let i = s.faults.length - 1; i >= 0 && items.length < 30; i--) {
    const f = s.faults[i];
    const kind = active.has(i) ? `active ${f.priority}` : i < resetMark ? "cleared" : "past";
    const tag = active.has(i) ? "active" : i < resetMark ? "cleared by a reset" : "over";
    items.push(`<li class="${esc(kind)}" data-code="${esc(f.code)}" title="${esc(f.action || "")}">` +
      `<span class="when">${f.time_s.toFixed(3)} s</span> <b>${esc(f.code)}</b> <span class="priority">${esc(f.priority)}</span>` +
      ` <span class="tag">${tag}</span><br>${esc(f.detail)}</li>`);
  }
  setHTML($("faults"), items.join("") || '<li class="none">none</li>');
}

// -- the status --------------------------------------------------------------------------------------------------
function showStatus(s) {
  const previous = status;
  // an answer that left the server before the one shown (a slow GET beside the stream) would show the past
  if (previous && s.cycle_count < previous.cycle_count && s.state !== "loop_gone") return;
  status = s;
  trackReset(previous, s);
  const state = $("state");
  state.textContent = s.state.replace(/_/g, " ");
  state.dataset.state = s.state;
  $("cycles").textContent = s.cycle_count;
  $("stride").textContent = s.stride;
  const j = s.period_jitter_us;
  $("jitter").textContent = `${j.p50.toFixed(1)} / ${j.p99.toFixed(1)} / ${j.max.toFixed(0)}`;
  $("execution").textContent = s.execution_us ? s.execution_us.p99.toFixed(0) : "–";
  $("heartbeat").textContent = s.heartbeat_age_ms == null ? "–" : s.heartbeat_age_ms.toFixed(1);
  $("overruns").textContent = s.overruns;
  $("skipped").textContent = s.skipped;
  $("drives").textContent = s.drives_tripped ? "drives cut by their watchdog" : "";
  $("drives").className = s.drives_tripped ? "metric bad" : "metric";
  const r = s.recording;
  $("recording").textContent = !r ? "" : r.error ? `recording FAILED: ${r.error}`
    : `recording: ${r.records} records, ${r.dropped} dropped`;
  $("recording").className = r && r.error ? "metric bad" : "metric";
  renderAlarms();
  renderFaults(s);
  fillControls(s);
  const gone = s.state === "loop_gone";
  document.body.classList.toggle("loop-gone", gone);
  for (const control of document.querySelectorAll("button, input, select")) control.disabled = gone;
  if (!previous || previous.stride !== s.stride) loadStrides();
}

// -- charts ------------------------------------------------------------------------------------------------------
const STRIDE_INCRS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000];
const dash = [6, 4];

// the strides drawn, from the strides themselves (uPlot widens a single point to 0-100 before it asks)
let strideSpan = null;  // [first, last] stride number of api/strides' answer
function strideRange() {
  if (!strideSpan) return [0, 1];
  const [lo, hi] = strideSpan;
  return lo === hi ? [Math.max(0, lo - 1), hi + 1] : [lo, hi];
}

// a flat series (a parameter that did not move) gets a span around it, not uPlot's 0-100
const around = (pad) => (u, lo, hi) => (lo == null ? [0, 1] : lo === hi ? [lo - pad, hi + pad]
                                                                : uPlot.rangeNum(lo, hi, 0.1, true));

function makeChart(id, {x, y, series, height = 170, strides = false, yPad = 1}) {
  const element = $(id);
  const show = (digits) => (u, v) => (v == null ? "–" : v.toFixed(digits));
  const xAxis = {label: x, labelSize: 22};
  if (strides) Object.assign(xAxis, {incrs: STRIDE_INCRS, values: (u, splits) => splits.map((v) => v.toFixed(0))});
  const opts = {
    width: Math.max(200, element.clientWidth), height,
    series: [{label: x, value: strides ? show(0) : show(2)},
             ...series.map((s) => ({label: s.label, stroke: s.color, width: 1.5, dash: s.dash, value: show(s.digits ?? 1),
                                    points: {show: strides, size: 5}}))],
    axes: [xAxis, {label: y, labelSize: 22, size: 62, space: 24}],
    scales: {x: {time: false,
                 range: strides ? strideRange : undefined},
             y: {range: around(yPad)}},
    legend: {live: true},
  };
  const chart = new uPlot(opts, [[], ...series.map(() => [])], element);
  chart.columns = series.map((s) => s.column);
  chart.factor = series.map((s) => s.factor || 1);
  new ResizeObserver(() => {  // follow the container's width (a window resized, the grid reflowed)
    const width = element.clientWidth;
    if (width > 0 && Math.abs(width - chart.width) > 1) chart.setSize({width, height});
  }).observe(element);
  return chart;
}

const RIGHT = "#1f77b4", RIGHT_REF = "#7fb3e0", LEFT = "#d62728", LEFT_REF = "#f19c9d";
function angleSeries(joint) {
  return [{label: `right ${joint}`, column: `right_${joint}_angle`, factor: DEG, color: RIGHT},
          {label: "right ref.", column: `right_${joint}_reference`, factor: DEG, color: RIGHT_REF, dash},
          {label: `left ${joint}`, column: `left_${joint}_angle`, factor: DEG, color: LEFT},
          {label: "left ref.", column: `left_${joint}_reference`, factor: DEG, color: LEFT_REF, dash}];
}
const charts = {
  hip: makeChart("chart-hip", {x: "time [s]", y: "angle [deg]", series: angleSeries("hip")}),
  knee: makeChart("chart-knee", {x: "time [s]", y: "angle [deg]", series: angleSeries("knee")}),
  torque: makeChart("chart-torque", {x: "time [s]", y: "torque [N m]", series: [
    {label: "right hip", column: "right_hip_measured_torque", color: RIGHT},
    {label: "left hip", column: "left_hip_measured_torque", color: LEFT},
    {label: "right knee", column: "right_knee_measured_torque", color: "#2ca02c"},
    {label: "left knee", column: "left_knee_measured_torque", color: "#9467bd"}]}),
  timing: makeChart("chart-timing", {x: "time [s]", y: "time [µs]", height: 140, series: [
    {label: "lateness of the cycle's start", column: "lateness", color: "#444", digits: 0},
    {label: "previous cycle's execution", column: "previous_execution", color: "#e377c2", digits: 0}]}),
  paramsAC: makeChart("chart-params-ac", {x: "stride", y: "a, c [1]", strides: true, yPad: 0.05, series: [
    {label: "a1 hip", column: "a1", color: RIGHT, digits: 3}, {label: "c1 hip", column: "c1", color: "#ff7f0e", digits: 3},
    {label: "a2 knee", column: "a2", color: LEFT, digits: 3}, {label: "c2 knee", column: "c2", color: "#9467bd", digits: 3}]}),
  paramsD: makeChart("chart-params-d", {x: "stride", y: "d [deg]", strides: true, series: [
    {label: "d1 hip", column: "d1", color: "#2ca02c", digits: 2}, {label: "d2 knee", column: "d2", color: "#8c564b", digits: 2}]}),
};
const SIGNAL_CHARTS = [charts.hip, charts.knee, charts.torque, charts.timing];

function redraw() {
  if (!channels || rows.length === 0) return;
  const t = rows.map((r) => r[channels.indexOf("time")]);
  for (const chart of SIGNAL_CHARTS) {
    chart.setData([t, ...chart.columns.map((name, k) => {
      const i = channels.indexOf(name), f = chart.factor[k];
      return i < 0 ? t.map(() => null) : rows.map((r) => r[i] * f);
    })]);
  }
}

// The adapted parameters: every stride so far from api/strides (so a page opened or reloaded mid-session has them
// all), fetched again at each new stride.
let stridesLoading = false, stridesAgain = false;
async function loadStrides() {
  if (stridesLoading) { stridesAgain = true; return; }
  stridesLoading = true;
  try {
    const response = await fetch("api/strides", {cache: "no-store"});
    if (response.ok) {
      const list = (await response.json()).strides;
      const x = list.map((s) => s.stride);
      strideSpan = x.length ? [x[0], x[x.length - 1]] : null;
      for (const chart of [charts.paramsAC, charts.paramsD])
        chart.setData([x, ...chart.columns.map((name) => list.map((s) => s.params[name]))]);
      window.COGAIT_STRIDES = list.length;
    }
  } catch (error) { /* the next stride tries again */ }
  stridesLoading = false;
  if (stridesAgain) { stridesAgain = false; loadStrides(); }
}

// -- the stream --------------------------------------------------------------------------------------------------
function connect() {
  const url = new URL("ws", location.href);
  url.protocol = url.protocol === "https:" ? "wss:" : "ws:";
  const ws = new WebSocket(url);
  ws.onmessage = (event) => {
    lastFrameAt = performance.now();
    const message = JSON.parse(event.data);
    if (message.channels) { channels = message.channels; loadStrides(); return; }
    for (const row of message.rows) rows.push(row);
    if (rows.length > WINDOW_ROWS) rows.splice(0, rows.length - WINDOW_ROWS);
    if (message.status) showStatus(message.status);
    window.COGAIT_FRAMES = (window.COGAIT_FRAMES || 0) + 1;
  };
  ws.onclose = () => setTimeout(connect, 1000);
}

function watchStream() {
  const silent = performance.now() - lastFrameAt;
  const had = clientAlarms.has("NO_DATA");
  if (silent > STALE_MS) {
    clientAlarms.set("NO_DATA", {code: "NO_DATA", priority: "high", since_s: null,
      text: `no data from the server for ${(silent / 1000).toFixed(0)} s: what this page shows is stale, and its ` +
            "commands may not reach the robot"});
  } else clientAlarms.delete("NO_DATA");
  if (had || clientAlarms.has("NO_DATA")) renderAlarms();
}

// -- wiring ------------------------------------------------------------------------------------------------------
$("start").onclick = () => command({cmd: "start"}, "start");
$("stop").onclick = () => command({cmd: "stop"}, "stop");
$("reset").onclick = () => command({cmd: "reset"}, "reset");
$("adaptation").onchange = (e) => command({cmd: "adaptation", enabled: e.target.checked},
                                          `adaptation ${e.target.checked ? "on" : "off"}`);
for (const id of ["adaptation-form", "gains-form", "bounds-form"])
  $(id).addEventListener("submit", (event) => { event.preventDefault(); applyFields(event.currentTarget); });
$("algorithm").addEventListener("change", (e) => { e.target.dataset.dirty = "1"; });

fetch("api/whoami").then((r) => (r.ok ? r.json() : null)).then((who) => {
  if (who && who.role) document.body.dataset.role = who.role;
}).catch(() => {});
window.cogait = {charts, status: () => status};
renderAlarms();
refreshStatus();
setInterval(redraw, 100);
setInterval(watchStream, 500);
connect();
