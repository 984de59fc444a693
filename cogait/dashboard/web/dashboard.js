// cogait's dashboard: live signals over /ws, commands over /api/command; the browser sends the token as the
// HttpOnly cookie that the start-up URL set, out of this script's reach.
"use strict";
const DEG = 180 / Math.PI;
const WINDOW_ROWS = 1000;  // 10 s at the stream's 100 Hz
const $ = (id) => document.getElementById(id);

function say(text, ok) { const m = $("message"); m.textContent = text; m.className = ok ? "ok" : ""; }

async function command(body) {
  const response = await fetch("api/command", {
    method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body)});
  let reply = null;
  try { reply = await response.json(); } catch (error) { reply = {error: `error ${response.status}: not JSON`}; }
  if (!response.ok) { say(reply.error || `error ${response.status}`, false); return null; }
  say(`${body.cmd}${body.key ? " " + body.key : ""}: done`, true);
  showStatus(reply);
  return reply;
}

function chart(id, series, height) {
  const width = Math.max(400, $(id).parentElement.clientWidth - 20);
  const opts = {width, height: height || 180, series: [{}, ...series.map(([label, stroke]) => ({label, stroke}))],
                axes: [{}, {}], scales: {x: {time: false}}};
  return new uPlot(opts, [[], ...series.map(() => [])], $(id));
}

const charts = {
  hip: chart("chart-hip", [["right hip", "#1f77b4"], ["right ref", "#aec7e8"], ["left hip", "#d62728"], ["left ref", "#ff9896"]]),
  knee: chart("chart-knee", [["right knee", "#1f77b4"], ["right ref", "#aec7e8"], ["left knee", "#d62728"], ["left ref", "#ff9896"]]),
  torque: chart("chart-torque", [["right hip", "#1f77b4"], ["left hip", "#d62728"], ["right knee", "#2ca02c"], ["left knee", "#9467bd"]]),
  params: chart("chart-params", [["a1", "#1f77b4"], ["c1", "#ff7f0e"], ["d1 [deg]", "#2ca02c"], ["a2", "#d62728"], ["c2", "#9467bd"], ["d2 [deg]", "#8c564b"]]),
  timing: chart("chart-timing", [["lateness", "#555"]], 120),
};
let channels = null;
const rows = [];
const strides = {x: [], values: [[], [], [], [], [], []]};
let lastStride = -1;

function column(name) { return channels.indexOf(name); }

function redraw() {
  if (!channels || rows.length === 0) return;
  const pick = (name, scale) => { const i = column(name); return rows.map((r) => r[i] * (scale || 1)); };
  const t = pick("time");
  charts.hip.setData([t, pick("right_hip_angle", DEG), pick("right_hip_reference", DEG), pick("left_hip_angle", DEG), pick("left_hip_reference", DEG)]);
  charts.knee.setData([t, pick("right_knee_angle", DEG), pick("right_knee_reference", DEG), pick("left_knee_angle", DEG), pick("left_knee_reference", DEG)]);
  charts.torque.setData([t, pick("right_hip_measured_torque"), pick("left_hip_measured_torque"), pick("right_knee_measured_torque"), pick("left_knee_measured_torque")]);
  charts.timing.setData([t, pick("lateness")]);
}

function fillControls(status) {
  if (fillControls.done) return;
  fillControls.done = true;
  $("adaptation").checked = status.adaptation.enabled;
  $("algorithm").value = status.adaptation.algorithm;
  $("w").value = status.adaptation.w;
  $("gains").innerHTML = Object.entries(status.gains).map(([key, value]) =>
    `<label>${key.replace("gains.", "")} <input type="number" step="any" data-key="${key}" value="${value}"></label>`).join("");
  $("bounds").innerHTML = "<tr><th></th><th>low</th><th>high</th></tr>" + Object.entries(status.bounds).map(([name, [lo, hi]]) =>
    `<tr><td>${name}</td><td><input type="number" step="any" data-key="bounds.${name}.low" value="${+lo.toFixed(4)}"></td>` +
    `<td><input type="number" step="any" data-key="bounds.${name}.high" value="${+hi.toFixed(4)}"></td></tr>`).join("");
}

function showStatus(status) {
  const state = $("state");
  state.textContent = status.state; state.dataset.state = status.state;
  $("cycles").textContent = status.cycle_count;
  $("stride").textContent = status.stride;
  const j = status.period_jitter_us;
  $("jitter").textContent = `${j.p50.toFixed(1)} / ${j.p99.toFixed(1)} / ${j.max.toFixed(0)}`;
  $("overruns").textContent = status.overruns;
  $("recording").textContent = status.recording ? `recording ${status.recording.records} records, ${status.recording.dropped} dropped` : "";
  $("faults").innerHTML = status.faults.slice(-20).reverse().map((f) =>
    `<li class="${f.priority}">${f.time_s.toFixed(3)} s <b>${f.code}</b> (${f.priority}): ${f.detail}</li>`).join("");
  if (status.stride !== lastStride) {
    lastStride = status.stride;
    const p = status.params;
    strides.x.push(status.stride);
    [p.a1, p.c1, p.d1 * DEG, p.a2, p.c2, p.d2 * DEG].forEach((v, i) => strides.values[i].push(v));
    charts.params.setData([strides.x, ...strides.values]);
  }
  fillControls(status);
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${scheme}://${location.host}/ws`);
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.channels) { channels = message.channels; return; }
    for (const row of message.rows) rows.push(row);
    if (rows.length > WINDOW_ROWS) rows.splice(0, rows.length - WINDOW_ROWS);
    if (message.status) showStatus(message.status);
    window.COGAIT_FRAMES = (window.COGAIT_FRAMES || 0) + 1;
  };
  ws.onclose = () => setTimeout(connect, 1000);
}

function numbers(container) {
  return [...$(container).querySelectorAll("input[data-key]")].map((input) => [input.dataset.key, Number(input.value)]);
}

$("start").onclick = () => command({cmd: "start"});
$("stop").onclick = () => command({cmd: "stop"});
$("reset").onclick = () => command({cmd: "reset"});
$("estop").onclick = () => command({cmd: "estop"});
$("adaptation").onchange = (e) => command({cmd: "adaptation", enabled: e.target.checked});
$("apply-adaptation").onclick = async () => {
  if (await command({cmd: "set", key: "adaptation.algorithm", value: $("algorithm").value}))
    await command({cmd: "set", key: "adaptation.w", value: Number($("w").value)});
};
$("apply-gains").onclick = async () => { for (const [key, value] of numbers("gains")) if (!await command({cmd: "set", key, value})) break; };
$("apply-bounds").onclick = async () => { for (const [key, value] of numbers("bounds")) if (!await command({cmd: "set", key, value})) break; };

setInterval(redraw, 100);
connect();
