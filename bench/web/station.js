// The station page: reads the bench's state from the JSON API (docs/api.md), follows the live
// feed, and acts through the API. Everything from the bench or typed by an operator is put on
// the page as text (textContent, text.js), never as markup.
"use strict";

const station = {
  token: sessionStorage.getItem("bench-token") || "",
  status: null,
  recipes: [],
  run: null, // the live run (status.run), or null
  lastStep: null,
  serialEdited: false,
  shownResult: null,
  defaultRecipe: null,
  steps: [], // the live run's step list (GET /api/runs/{id} step_list), or []
  stepsRun: null,
  stepsTimer: null,
  plot: null,
  feedAbort: null,
};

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
    case "soak":
      applySoak(data);
      break;
    case "prompt":
      renderPrompt(data);
      break;
    case "end":
      applyEnd(data);
      break;
  }
}

// The chamber during a soak: its air and the DUT against the plateau, and how far the soak is.
function applySoak(k) {
  const c = (t) => `${t.toFixed(1)} °C`;
  const stable = k.phase === "stable" ? ` for ${duration(k.stable_for_s)} of ${duration(k.stable_s)}` : "";
  $("live-chamber").textContent =
    `plateau ${k.plateau}/${k.plateaus} at ${c(k.setpoint_C)}: air ${c(k.air_C)}, DUT ${c(k.dut_C)}; ` +
    `${k.phase}${stable} (soak ${Math.round(100 * k.fraction)} %)`;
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

const PURPOSES = {
  calibration: { group: "Calibrations", word: "calibration", note: "Calibration: a completed run is certified for the serial." },
  check: { group: "Checks (never a calibration, no certificate)", word: "check", note: "Check, not a calibration: it measures and validates, but never stands as the serial's calibration and gets no certificate." },
};

// The recipes by purpose, calibrations first; the picker opens on the station's default (a
// calibration, or the configuration's choice), never on whichever recipe sorts first.
function renderRecipes() {
  const select = $("recipe");
  const keep = select.value || station.defaultRecipe || "";
  select.replaceChildren();
  const groups = new Map();
  for (const r of station.recipes) {
    const purpose = r.plan ? r.plan.purpose : null;
    const label = PURPOSES[purpose] ? PURPOSES[purpose].group : "Cannot be run";
    if (!groups.has(label)) groups.set(label, []);
    const text = r.error ? `${r.name} (cannot be run)` : `${r.name} — ${PURPOSES[purpose] ? PURPOSES[purpose].word : purpose}`;
    groups.get(label).push(el("option", { value: r.name, text }));
  }
  for (const label of [PURPOSES.calibration.group, PURPOSES.check.group, ...groups.keys()]) {
    if (!groups.has(label)) continue;
    select.append(el("optgroup", { label }, ...groups.get(label)));
    groups.delete(label);
  }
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
    $("plan-purpose").textContent = "";
    return;
  }
  const p = r.plan;
  const purpose = PURPOSES[p.purpose];
  $("plan-purpose").textContent = purpose ? purpose.note : `Purpose: ${p.purpose}`;
  $("plan-purpose").className = `purpose ${p.purpose}`;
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
  // Abort sits in the top bar, which stays in view however far the page scrolls.
  show("abort-button", ["starting", "running", "prompt", "stopping", "analysing"].includes(state));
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
    // A new run: nothing of the one before stays on screen, its verdict least of all.
    clearResult();
    $("events").replaceChildren();
    station.plot.reset("");
    station.lastStep = null;
    station.steps = [];
    station.stepsRun = null;
    renderSteps();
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
  $("live-who").textContent = `DUT ${p.serial || "(from the sensor)"} · operator ${p.operator || "—"} · started ${isoTime(p.started_at)} UTC`;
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
  renderSteps();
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
  const row = station.steps.find((x) => x.index === s.index);
  if (row) {
    row.status = s.state === "started" ? "running" : s.state;
    renderSteps();
  }
  // What the step measured comes from the store, once it has the step's readings.
  if (s.state !== "started" && station.run && station.run.id) refreshSteps(station.run.id);
}

// --- the step list (steps.js draws it): every planned step, done, current or next ---

function renderSteps() {
  const list = $("step-list");
  const steps = station.steps;
  const current = station.run && station.run.step !== null && station.run.step !== undefined ? station.run.step : null;
  const keep = list.scrollTop;
  const item = window.StepList.render(list, steps, { current, live: true, run: station.run });
  const done = steps.filter((s) => s.status === "completed").length;
  $("step-tally").textContent = steps.length ? `(${done} of ${steps.length} done)` : "";
  // A new current step is brought into view within the list, without moving the page; else
  // the list stays where the operator scrolled it.
  const at = item ? Number(item.dataset.index) : null;
  if (item && station.stepsScrolledTo !== at) {
    station.stepsScrolledTo = at;
    list.scrollTop = Math.max(0, item.offsetTop - list.clientHeight / 3);
  } else {
    list.scrollTop = keep;
  }
}

function refreshSteps(id) {
  if (station.stepsTimer) return;
  station.stepsTimer = setTimeout(async () => {
    station.stepsTimer = null;
    try {
      const run = await api("GET", `/api/runs/${id}`);
      if (!station.run || station.run.id !== id) return;
      station.steps = run.step_list || [];
      station.stepsRun = id;
      renderSteps();
    } catch (e) {
      // The next step brings it again.
    }
  }, 250);
}

function addEvent(e) {
  const list = $("events");
  list.append(el("li", { "data-kind": e.kind }, el("span", { class: "muted small", text: clockTime(e.at) }), " ",
    el("strong", { text: e.kind }), " ", el("span", { text: e.message })));
  while (list.children.length > 500) list.firstChild.remove();
  list.scrollTop = list.scrollHeight;
}

// The run's events and steps so far, from the store; the feed brings what follows.
async function loadEventsOf(id) {
  try {
    const run = await api("GET", `/api/runs/${id}`);
    if (!station.run || station.run.id !== id) return;
    const list = $("events");
    if (list.children.length === 0) for (const e of run.events) addEvent(e);
    if (station.stepsRun !== id) {
      station.steps = run.step_list || [];
      station.stepsRun = id;
      renderSteps();
    }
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
  $("prompt-since").textContent = `asked at ${isoTime(p.since)} UTC`;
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
    clearResult();
    show("result", true);
    $("verdict").textContent = "The run did not start";
    $("verdict").className = "verdict failed";
    $("result-reason").textContent = e.reason || "";
  }
  loadHistory();
}

function clearResult() {
  station.shownResult = null;
  station.resultWanted = null;
  show("result", false);
  for (const id of ["verdict", "result-who", "result-certificate", "result-reason", "result-models"]) $(id).textContent = "";
  $("verdict").className = "verdict";
  $("result-validation").replaceChildren();
  $("result-steps").replaceChildren();
  $("report-links").replaceChildren();
}

// `chosen`: the operator asked for this run (a click in the history), which may be shown
// beside a run in progress; the result of a run that just ended is not, once another started.
async function showResult(id, chosen) {
  station.resultWanted = id;
  let run;
  try {
    run = await api("GET", `/api/runs/${id}`);
  } catch (e) {
    return;
  }
  if (station.resultWanted !== id || (!chosen && station.run)) return;
  station.shownResult = id;
  show("result", true);
  const v = $("verdict");
  const verdict = verdictOf(run);
  v.textContent = verdict.text;
  v.className = `verdict ${verdict.tone}`;
  $("result-who").textContent = `Run ${run.id}: ${run.recipe} · DUT ${run.serial} · operator ${run.operator || "—"} · started ${isoTime(run.started_at)} UTC`;
  $("result-certificate").textContent = run.certificate ? `Certificate ${run.certificate}`
    : run.purpose === "check" ? "No certificate: a check is never certified"
    : run.status !== "completed" ? "No certificate: only a completed calibration is certified" : "No certificate";
  window.StepList.render($("result-steps"), run.step_list || [], { current: null, live: false, run: null });
  $("result-reason").textContent = run.reason || "";
  const box = $("result-validation");
  box.replaceChildren();
  if (run.validation) {
    const val = run.validation;
    box.append(el("h3", { text: `Validation (model ${val.model}), limit ${val.limit_per_axis_nT.toFixed(1)} nT per axis` }));
    const tbody = el("tbody");
    for (const x of val.vectors) {
      const f = (a) => `(${a.map((c) => c.toFixed(1)).join(", ")})`;
      const d = verdictOf({ decision: x.decision || (x.passed ? "pass" : "fail") });
      tbody.append(el("tr", { class: d.tone === "pass" ? "" : "failrow" }, el("td", { text: `(${x.true_nT.map((c) => c.toFixed(0)).join(", ")})` }),
        el("td", { text: f(x.measured_nT) }), el("td", { text: f(x.corrected_nT) }), el("td", { text: f(x.error_nT) }),
        el("td", { text: x.error_modulus_nT.toFixed(1) }), el("td", { text: d.text })));
    }
    box.append(el("table", { class: "validation" },
      el("thead", {}, el("tr", {}, ...["true (nT)", "measured (nT)", "corrected (nT)", "error (nT)", "|e| (nT)", ""].map((h) => el("th", { text: h })))),
      tbody));
    box.append(el("p", { text: `max per-axis error ${val.max_axis_error_nT.toFixed(1)} nT, mean |e| ${val.mean_modulus_nT.toFixed(1)} nT, max |e| ${val.max_modulus_nT.toFixed(1)} nT` }));
  }
  const others = (run.models || []).filter((m) => m.validation && (!run.validation || m.model !== run.validation.model));
  $("result-models").textContent = others.length
    ? "Compared: " + others.map((m) => `${m.model} ${verdictOf({ decision: m.validation.decision }).text} (max ${m.validation.max_axis_error_nT.toFixed(1)} nT)`).join(", ")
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
    const verdict = r.decision || r.verdict ? verdictOf(r) : { text: "—", tone: "none" };
    const tr = el("tr", { class: "clickable", "data-run": r.id }, el("td", { text: r.id }), el("td", { text: isoTime(r.started_at) }),
      el("td", { text: r.serial }), el("td", { text: r.recipe }), el("td", { text: r.status }),
      el("td", { class: `v-${verdict.tone}`, text: verdict.text }), el("td", { text: r.operator || "—" }));
    tr.addEventListener("click", () => showResult(r.id, true));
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
    const data = await api("GET", "/api/recipes");
    station.recipes = data.recipes;
    station.defaultRecipe = data.default;
  } catch (e) {
    station.recipes = [];
  }
  renderRecipes();
  loadHistory();
  follow();
}

document.addEventListener("DOMContentLoaded", init);
