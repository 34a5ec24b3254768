// The station page: reads the bench's state from the JSON API (docs/api.md), follows the live
// feed, and acts through the API. Everything from the bench or typed by an operator is put on
// the page as text (textContent), never as markup.
"use strict";

const $ = (id) => document.getElementById(id);

const station = {
  token: sessionStorage.getItem("bench-token") || "",
  status: null,
  recipes: [],
  run: null, // the live run (status.run), or null
  lastStep: null,
  serialEdited: false,
  shownResult: null,
  plot: null,
  feedAbort: null,
};

// --- small helpers ---

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function setText(id, text) {
  $(id).textContent = text === null || text === undefined || text === "" ? "—" : String(text);
}

function show(id, visible) {
  $(id).classList.toggle("hidden", !visible);
}

function nT(v) {
  return v === null || v === undefined ? "—" : Number(v).toFixed(1);
}

function duration(s) {
  if (s === null || s === undefined || !isFinite(s)) return "—";
  const t = Math.max(0, Math.round(s));
  const h = Math.floor(t / 3600);
  const m = Math.floor((t % 3600) / 60);
  const sec = t % 60;
  const two = (n) => String(n).padStart(2, "0");
  return h > 0 ? `${h}:${two(m)}:${two(sec)}` : `${m}:${two(sec)}`;
}

function localTime(iso) {
  if (!iso) return "—";
  const d = new Date(iso);
  return isNaN(d) ? iso : d.toLocaleString();
}

function age(iso) {
  if (!iso) return "";
  const s = (Date.now() - new Date(iso).getTime()) / 1000;
  return s < 1.5 ? "now" : `${Math.round(s)} s ago`;
}

// --- the API ---

async function askToken() {
  const dialog = $("token-dialog");
  $("token").value = "";
  dialog.showModal();
  await new Promise((resolve) => dialog.addEventListener("close", resolve, { once: true }));
  station.token = $("token").value.trim();
  sessionStorage.setItem("bench-token", station.token);
}

function headers(json) {
  const h = {};
  if (station.token) h.Authorization = "Bearer " + station.token;
  if (json) h["Content-Type"] = "application/json";
  return h;
}

async function api(method, path, body) {
  for (let attempt = 0; attempt < 3; attempt++) {
    const res = await fetch(path, {
      method,
      headers: headers(method !== "GET"),
      body: method === "GET" ? undefined : JSON.stringify(body || {}),
      cache: "no-store",
    });
    if (res.status === 401) {
      await askToken();
      continue;
    }
    const data = await res.json().catch(() => ({ error: `HTTP ${res.status}` }));
    if (!res.ok) {
      const e = new Error(data.error || `HTTP ${res.status}`);
      e.status = res.status;
      throw e;
    }
    return data;
  }
  throw new Error("the station refused the token");
}

// --- the live feed: Server-Sent Events read through fetch, so the token goes in a header ---

async function follow() {
  for (;;) {
    try {
      const controller = new AbortController();
      station.feedAbort = controller;
      const res = await fetch("/api/events", { headers: headers(false), signal: controller.signal, cache: "no-store" });
      if (res.status === 401) {
        await askToken();
        continue;
      }
      if (!res.ok || !res.body) throw new Error(`HTTP ${res.status}`);
      feed(true);
      const reader = res.body.getReader();
      const decoder = new TextDecoder();
      let buffer = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buffer += decoder.decode(value, { stream: true });
        let cut;
        while ((cut = buffer.indexOf("\n\n")) >= 0) {
          const block = buffer.slice(0, cut);
          buffer = buffer.slice(cut + 2);
          let event = "message";
          let data = "";
          for (const line of block.split("\n")) {
            if (line.startsWith("event: ")) event = line.slice(7);
            else if (line.startsWith("data: ")) data += line.slice(6);
          }
          if (data) dispatch(event, JSON.parse(data));
        }
      }
    } catch (e) {
      // Reconnect below: the feed starts again with the whole state.
    }
    feed(false);
    await new Promise((r) => setTimeout(r, 2000));
  }
}

function feed(on) {
  const f = $("feed");
  f.textContent = on ? "live" : "offline";
  f.classList.toggle("off", !on);
}

function dispatch(event, data) {
  switch (event) {
    case "status":
      applyStatus(data);
      break;
    case "bench":
      renderBench(data);
      break;
    case "progress":
      applyProgress(data);
      break;
    case "step":
      applyStep(data);
      break;
    case "sample":
      if (station.run && station.lastStep !== null && data.step === station.lastStep) station.plot.add(data);
      break;
    case "event":
      addEvent(data);
      break;
    case "prompt":
      renderPrompt(data);
      break;
    case "end":
      applyEnd(data);
      break;
  }
}

// --- the bench panel ---

function identityText(id) {
  return id ? `${id.model} ${id.serial} (firmware ${id.firmware})` : "—";
}

function renderBench(b) {
  if (!b) return;
  station.bench = b;
  const sources = { monitor: "watching the idle bench", run: "as the run reads it", none: "" };
  $("bench-source").textContent = sources[b.source] ?? b.source;
  const c = b.coil;
  const m = b.magnetometer;
  setText("coil-identity", identityText(c.identity));
  setText("coil-connection", c.connected ? `connected (${c.uri})` : c.error ? `not connected: ${c.error}` : `— (${c.uri})`);
  $("coil-connection").classList.toggle("bad", !c.connected && !!c.error);
  setText("coil-output", c.output_on === null ? "—" : c.output_on ? "ON" : "off");
  $("coil-output").classList.toggle("on", c.output_on === true);
  setText("coil-interlock", c.interlock_ok === null || c.interlock_ok === undefined ? "—" : c.interlock_ok ? "closed (ok)" : "OPEN");
  $("coil-interlock").classList.toggle("bad", c.interlock_ok === false);
  setText("coil-faults", c.faults === null || c.faults === undefined ? "—" : c.faults.length ? c.faults.join(", ") : "none");
  $("coil-faults").classList.toggle("bad", !!(c.faults && c.faults.length));
  setText("mag-identity", identityText(m.identity));
  setText("mag-connection", m.connected ? `connected (${m.uri})` : m.error ? `not connected: ${m.error}` : `— (${m.uri})`);
  $("mag-connection").classList.toggle("bad", !m.connected && !!m.error);
  const p = b.power;
  setText("dut-power", p.kind === "none" ? "not switched" : p.on === null ? p.kind : `${p.on ? "on" : "OFF"} (${p.kind})`);
  const axes = ["x", "y", "z"];
  axes.forEach((a, i) => {
    setText(`setpoint-${a}`, c.setpoint_nT ? nT(c.setpoint_nT[i]) : "—");
    setText(`readback-${a}`, c.readback_nT ? nT(c.readback_nT[i]) : "—");
    setText(`reading-${a}`, m.reading_nT ? nT(m.reading_nT[i]) : "—");
  });
  $("readback-age").textContent = age(c.readback_at);
  $("reading-age").textContent = m.reading_valid === false ? "invalid" : age(m.reading_at);
  $("bench-note").textContent = b.note || "";
  show("bench-note", !!b.note);
  if (m.identity && !station.serialEdited && !station.run) $("serial").value = m.identity.serial;
  station.sensorSerial = m.identity ? m.identity.serial : station.sensorSerial;
  serialNote();
}

// --- the start panel ---

function selectedRecipe() {
  return station.recipes.find((r) => r.name === $("recipe").value);
}

function renderRecipes() {
  const select = $("recipe");
  const keep = select.value || localStorage.getItem("bench-recipe") || "";
  select.replaceChildren();
  for (const r of station.recipes) select.append(el("option", { value: r.name, text: r.error ? `${r.name} (cannot be run)` : r.name }));
  if (station.recipes.some((r) => r.name === keep)) select.value = keep;
  renderPlan();
}

function renderPlan() {
  const r = selectedRecipe();
  const steps = $("plan-steps");
  steps.replaceChildren();
  $("plan-error").textContent = r && r.error ? r.error : "";
  show("plan-error", !!(r && r.error));
  if (!r || !r.plan) {
    setText("plan-description", "");
    $("plan-summary").textContent = "";
    return;
  }
  const p = r.plan;
  $("plan-description").textContent = p.description || "";
  $("plan-summary").textContent =
    `${p.steps.length} steps, ${p.total_samples} samples, lab time about ${duration(p.lab_time_s)} ` +
    `(sensor ${p.sensor.model} at ${p.sensor.rate_hz} Hz ${p.sensor.format}; model ${p.analysis.model})`;
  for (const s of p.steps)
    steps.append(el("tr", {}, el("td", { text: s.index }), el("td", { text: s.label }), el("td", { text: s.kind }),
      el("td", { text: s.kind === "dwell" ? s.settle_s.toFixed(1) : "" }), el("td", { text: s.kind === "dwell" ? s.samples : "" })));
}

function serialNote() {
  const typed = $("serial").value.trim();
  const note = !station.sensorSerial ? "The sensor has not identified itself yet."
    : typed === station.sensorSerial ? "Matches the serial the sensor reports."
    : `The sensor reports ${station.sensorSerial}.`;
  $("serial-note").textContent = note;
}

async function startClicked(ev) {
  ev.preventDefault();
  show("start-error", false);
  const r = selectedRecipe();
  if (!r || !r.plan) return;
  const serial = $("serial").value.trim();
  const operator = $("operator").value.trim();
  $("confirm-recipe").textContent = r.name;
  $("confirm-time").textContent = `about ${duration(r.plan.lab_time_s)}`;
  $("confirm-serial").textContent = serial;
  $("confirm-operator").textContent = operator;
  const differs = station.sensorSerial && serial !== station.sensorSerial;
  $("confirm-serial-note").textContent = differs ? `The sensor reports the serial ${station.sensorSerial}, not ${serial}: check the label.` : "";
  show("confirm-serial-note", !!differs);
  const dialog = $("confirm-dialog");
  dialog.returnValue = "";
  dialog.showModal();
  await new Promise((resolve) => dialog.addEventListener("close", resolve, { once: true }));
  if (dialog.returnValue !== "start") return;
  localStorage.setItem("bench-operator", operator);
  localStorage.setItem("bench-recipe", r.name);
  $("start-button").disabled = true;
  try {
    const started = await api("POST", "/api/runs", { recipe: r.name, serial, operator });
    station.serialEdited = false;
    await refreshStatus();
    if (started.id) loadEventsOf(started.id);
  } catch (e) {
    $("start-error").textContent = e.message;
    show("start-error", true);
  } finally {
    $("start-button").disabled = false;
  }
}

// --- the live run ---

function applyStatus(s) {
  station.status = s;
  if (s.station) {
    $("station-name").textContent = s.station.name || "";
    document.title = s.station.name ? `Bench station: ${s.station.name}` : "Bench station";
  }
  renderBench(s.instruments);
  setState(s.state);
  if (s.run) applyProgress(Object.assign({ state: s.state }, s.run));
  else setRun(null);
  renderPrompt(s.prompt);
  if (!s.run && s.last_run && s.last_run.id && station.shownResult === null) showResult(s.last_run.id);
}

function setState(state) {
  const badge = $("state-badge");
  badge.textContent = state;
  badge.className = `badge state-${state}`;
  show("start", state === "idle");
}

function setRun(run) {
  const was = station.run;
  station.run = run;
  show("live", !!run);
  if (!run) {
    station.lastStep = null;
    return;
  }
  if (!was || was.id !== run.id) {
    $("events").replaceChildren();
    station.plot.reset("");
    station.lastStep = null;
    if (run.id) loadEventsOf(run.id);
  }
}

function applyProgress(p) {
  if (p.state) setState(p.state);
  if (!p.recipe) {
    setRun(null);
    return;
  }
  setRun(p);
  $("live-title").textContent = p.id ? `Run ${p.id}: ${p.recipe}` : `Starting ${p.recipe}…`;
  $("live-who").textContent = `DUT ${p.serial || "(from the sensor)"} · operator ${p.operator || "—"} · started ${localTime(p.started_at)}`;
  const count = p.step === null || p.step === undefined ? "–" : Math.min(p.step + 1, p.steps);
  $("live-step-count").textContent = `step ${count}/${p.steps}`;
  $("live-step-label").textContent = p.label || "";
  $("live-phase").textContent = p.phase || "";
  $("live-phase").className = `phase phase-${(p.phase || "").replace(/\s+/g, "-")}`;
  $("progress-bar").style.width = `${Math.round((p.fraction || 0) * 1000) / 10}%`;
  $("live-samples").textContent = p.samples_planned ? `${p.samples} / ${p.samples_planned}` : "—";
  $("live-samples-run").textContent = `${p.samples_done} / ${p.samples_total}`;
  station.elapsedBase = { s: p.elapsed_s, at: Date.now() };
  tick();
  $("live-eta").textContent = p.phase === "analysing" ? "analysing" : duration(p.eta_wall_s) +
    (p.sim_speed > 0 ? ` (lab time ${duration(p.eta_s)} at ${p.sim_speed}×)` : "");
  ["x", "y", "z"].forEach((a, i) => {
    setText(`live-setpoint-${a}`, p.setpoint_nT ? nT(p.setpoint_nT[i]) : "—");
    setText(`live-readback-${a}`, p.readback_nT ? nT(p.readback_nT[i]) : "—");
  });
  $("abort-button").disabled = p.state === "stopping" || p.state === "analysing";
  if (p.step !== station.lastStep && p.step !== null && p.step !== undefined) {
    station.lastStep = p.step;
    station.plot.reset(p.kind === "dwell" ? p.label : "");
  }
}

function tick() {
  const b = station.elapsedBase;
  if (!station.run || !b) return;
  $("live-elapsed").textContent = duration(b.s + (Date.now() - b.at) / 1000);
}

function applyStep(s) {
  if (s.state === "started" && s.kind === "dwell" && s.index !== station.lastStep) {
    station.lastStep = s.index;
    station.plot.reset(s.label);
  }
}

function addEvent(e) {
  const list = $("events");
  list.append(el("li", {}, el("span", { class: "muted small", text: new Date(e.at).toLocaleTimeString() }), " ",
    el("strong", { text: e.kind }), " ", el("span", { text: e.message })));
  while (list.children.length > 500) list.firstChild.remove();
  list.scrollTop = list.scrollHeight;
}

async function loadEventsOf(id) {
  try {
    const run = await api("GET", `/api/runs/${id}`);
    if (!station.run || station.run.id !== id) return;
    const list = $("events");
    if (list.children.length === 0) for (const e of run.events) addEvent(e);
  } catch (e) {
    // The feed brings the events from now on.
  }
}

async function abortClicked() {
  if (!station.run || !station.run.id) return;
  const dialog = $("abort-dialog");
  dialog.returnValue = "";
  dialog.showModal();
  await new Promise((resolve) => dialog.addEventListener("close", resolve, { once: true }));
  if (dialog.returnValue !== "abort") return;
  await abortRun();
}

async function abortRun() {
  try {
    await api("POST", `/api/runs/${station.run.id}/abort`, { operator: $("operator").value.trim() || undefined });
  } catch (e) {
    addEvent({ at: new Date().toISOString(), kind: "abort", message: e.message });
  }
}

// --- prompts ---

function renderPrompt(p) {
  const dialog = $("prompt-dialog");
  if (!p) {
    if (dialog.open) dialog.close("answered");
    return;
  }
  $("prompt-message").textContent = p.message;
  $("prompt-since").textContent = `asked at ${localTime(p.since)}`;
  if (!$("prompt-operator").value) $("prompt-operator").value = (station.run && station.run.operator) || $("operator").value;
  show("prompt-error", false);
  if (!dialog.open) {
    $("prompt-note").value = "";
    dialog.showModal();
  }
}

async function promptSubmitted(ev) {
  ev.preventDefault();
  const which = ev.submitter ? ev.submitter.value : "continue";
  if (which === "abort") {
    $("prompt-dialog").close("abort");
    await abortClicked();
    return;
  }
  try {
    await api("POST", "/api/prompt", { answer: $("prompt-note").value.trim() || "done", operator: $("prompt-operator").value.trim() });
    $("prompt-dialog").close("answered");
  } catch (e) {
    $("prompt-error").textContent = e.message;
    show("prompt-error", true);
  }
}

// --- the result ---

async function applyEnd(e) {
  setRun(null);
  if (e.id) await showResult(e.id);
  else {
    show("result", true);
    $("verdict").textContent = "The run did not start";
    $("verdict").className = "verdict failed";
    $("result-reason").textContent = e.reason || "";
  }
  loadHistory();
}

async function showResult(id) {
  let run;
  try {
    run = await api("GET", `/api/runs/${id}`);
  } catch (e) {
    return;
  }
  station.shownResult = id;
  show("result", true);
  const v = $("verdict");
  if (run.status === "completed" && run.passed !== null) {
    v.textContent = run.passed ? "PASS" : "FAIL";
    v.className = `verdict ${run.passed ? "pass" : "fail"}`;
  } else {
    v.textContent = run.status.toUpperCase();
    v.className = "verdict failed";
  }
  $("result-who").textContent = `Run ${run.id}: ${run.recipe} · DUT ${run.serial} · operator ${run.operator || "—"} · ${localTime(run.started_at)}`;
  $("result-reason").textContent = run.reason || "";
  const box = $("result-validation");
  box.replaceChildren();
  if (run.validation) {
    const val = run.validation;
    box.append(el("h3", { text: `Validation (model ${val.model}), limit ${val.limit_per_axis_nT.toFixed(1)} nT per axis` }));
    const tbody = el("tbody");
    for (const x of val.vectors) {
      const f = (a) => `(${a.map((c) => c.toFixed(1)).join(", ")})`;
      tbody.append(el("tr", { class: x.passed ? "" : "failrow" }, el("td", { text: `(${x.true_nT.map((c) => c.toFixed(0)).join(", ")})` }),
        el("td", { text: f(x.measured_nT) }), el("td", { text: f(x.corrected_nT) }), el("td", { text: f(x.error_nT) }),
        el("td", { text: x.error_modulus_nT.toFixed(1) }), el("td", { text: x.passed ? "PASS" : "FAIL" })));
    }
    box.append(el("table", { class: "validation" },
      el("thead", {}, el("tr", {}, ...["true (nT)", "measured (nT)", "corrected (nT)", "error (nT)", "|e| (nT)", ""].map((h) => el("th", { text: h })))),
      tbody));
    box.append(el("p", { text: `max per-axis error ${val.max_axis_error_nT.toFixed(1)} nT, mean |e| ${val.mean_modulus_nT.toFixed(1)} nT, max |e| ${val.max_modulus_nT.toFixed(1)} nT` }));
  }
  const others = (run.models || []).filter((m) => m.validation && (!run.validation || m.model !== run.validation.model));
  $("result-models").textContent = others.length
    ? "Compared: " + others.map((m) => `${m.model} ${m.validation.passed ? "PASS" : "FAIL"} (max ${m.validation.max_axis_error_nT.toFixed(1)} nT)`).join(", ")
    : "";
  const links = $("report-links");
  links.replaceChildren();
  const formats = Object.keys(run.reports || {});
  if (!formats.length) links.textContent = "none (the run has no fit)";
  for (const f of formats) {
    const a = el("a", { href: run.reports[f], target: "_blank", rel: "noopener", id: `report-${f}`, text: f.toUpperCase() });
    // With a token the link cannot carry it: fetch the report, then open what came.
    a.addEventListener("click", async (ev) => {
      if (!station.token) return;
      ev.preventDefault();
      const res = await fetch(run.reports[f], { headers: headers(false) });
      const blob = await res.blob();
      window.open(URL.createObjectURL(blob), "_blank", "noopener");
    });
    links.append(a, " ");
  }
}

// --- history ---

async function loadHistory(serial) {
  const q = serial ? `?serial=${encodeURIComponent(serial)}` : "?limit=30";
  let data;
  try {
    data = await api("GET", `/api/runs${q}`);
  } catch (e) {
    return;
  }
  const rows = $("history-rows");
  rows.replaceChildren();
  for (const r of data.runs) {
    const verdict = r.verdict ? r.verdict.toUpperCase() : "—";
    const tr = el("tr", { class: "clickable", "data-run": r.id }, el("td", { text: r.id }), el("td", { text: localTime(r.started_at) }),
      el("td", { text: r.serial }), el("td", { text: r.recipe }), el("td", { text: r.status }),
      el("td", { class: `v-${r.verdict || "none"}`, text: verdict }), el("td", { text: r.operator || "—" }));
    tr.addEventListener("click", () => showResult(r.id));
    rows.append(tr);
  }
  if (!data.runs.length) rows.append(el("tr", {}, el("td", { colspan: "7", class: "muted", text: serial ? `no runs of ${serial}` : "no runs yet" })));
}

// --- start-up ---

async function refreshStatus() {
  try {
    applyStatus(await api("GET", "/api/status"));
  } catch (e) {
    setState("unreachable");
  }
}

async function init() {
  station.plot = new window.DwellPlot($("plot"));
  $("operator").value = localStorage.getItem("bench-operator") || "";
  $("recipe").addEventListener("change", renderPlan);
  $("serial").addEventListener("input", () => {
    station.serialEdited = true;
    serialNote();
  });
  $("serial-from-sensor").addEventListener("click", () => {
    if (station.sensorSerial) $("serial").value = station.sensorSerial;
    station.serialEdited = false;
    serialNote();
  });
  $("start-form").addEventListener("submit", startClicked);
  $("abort-button").addEventListener("click", abortClicked);
  $("prompt-form").addEventListener("submit", promptSubmitted);
  $("prompt-dialog").addEventListener("cancel", (ev) => ev.preventDefault()); // answered, not dismissed
  $("history-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    loadHistory($("history-serial").value.trim());
  });
  $("history-all").addEventListener("click", () => {
    $("history-serial").value = "";
    loadHistory();
  });
  setInterval(tick, 1000);
  setInterval(() => {
    const b = station.bench;
    if (b) {
      $("readback-age").textContent = age(b.coil.readback_at);
      $("reading-age").textContent = b.magnetometer.reading_valid === false ? "invalid" : age(b.magnetometer.reading_at);
    }
  }, 1000);
  await refreshStatus();
  try {
    station.recipes = (await api("GET", "/api/recipes")).recipes;
  } catch (e) {
    station.recipes = [];
  }
  renderRecipes();
  loadHistory();
  follow();
}

document.addEventListener("DOMContentLoaded", init);
