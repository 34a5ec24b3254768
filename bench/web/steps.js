// The step list of a run: every planned step marked done, current (with its phase and
// samples) or next, and what each dwell measured against its limits (a zero-field session's
// noise, the readback against the dwell's tolerance, a validation's error against its limit
// once the fit has it). Shared by the live run and the result; built with text.js's el(), as
// text.
"use strict";

function fmtVec(v, digits) {
  return v ? v.map((c) => c.toFixed(digits)).join(", ") : "—";
}

// What a step measured against its limits: text, or {text, over} for a figure against a
// limit (over: beyond it). Nothing for a step that measures nothing.
function stepFigures(s, state) {
  if (s.kind !== "dwell") return [];
  const parts = [];
  if (state === "next" || state === "not-run") {
    parts.push(`${s.samples_planned} samples`);
    if (s.role === "validation" && s.limit_per_axis_nT !== null) parts.push(`limit ${s.limit_per_axis_nT.toFixed(0)} nT per axis`);
    return parts;
  }
  if (s.role === "zero_field" && s.noise_nT) parts.push(`noise σ (${fmtVec(s.noise_nT, 1)}) nT`);
  else if (s.mean_nT) parts.push(`mean (${fmtVec(s.mean_nT, 1)}) nT`);
  if (s.role === "validation") {
    const limit = s.limit_per_axis_nT === null ? "—" : s.limit_per_axis_nT.toFixed(0);
    if (s.max_axis_error_nT !== null && s.max_axis_error_nT !== undefined)
      parts.push({ text: `max axis error ${s.max_axis_error_nT.toFixed(1)} nT / limit ${limit} nT`, over: !!s.decision && s.decision !== "pass" });
    else if (state === "done") parts.push(`error against the ${limit} nT limit: after the fit`);
  }
  if (s.readback_error_nT !== null && s.readback_error_nT !== undefined)
    parts.push({ text: `readback off by ${s.readback_error_nT.toFixed(1)} nT / tolerance ${s.field_tolerance_nT.toFixed(1)} nT`, over: s.readback_error_nT > s.field_tolerance_nT });
  return parts;
}

// live: the run is going and `current` is the step in progress; otherwise the run has ended
// and a step it never reached is "not run", not next.
function stepState(s, current, live) {
  if (s.status === "completed") return "done";
  if (s.status === "failed") return "failed";
  if (s.status === "skipped") return "skipped";
  if (!live) return "not-run";
  if (current !== null && s.index === current) return "current";
  if (s.status === "running") return "current";
  return "next";
}

const STEP_MARKS = { done: "done", current: "now", next: "next", failed: "failed", skipped: "skipped", "not-run": "not run" };

function stepItem(s, state, run) {
  const li = el("li", { class: state, "data-index": s.index, "data-state": state },
    el("span", { class: "mark", text: STEP_MARKS[state] || state }),
    el("span", { class: "name", text: `${s.index + 1}. ${s.label}` }));
  const figures = stepFigures(s, state);
  if (state === "current" && run && run.samples_planned)
    figures.unshift(`${run.phase} · ${run.samples} / ${run.samples_planned} samples`);
  else if (state === "current" && run && run.phase) figures.unshift(run.phase);
  if (figures.length) {
    const f = el("span", { class: "figures" });
    figures.forEach((x, i) => {
      if (i) f.append(" · ");
      f.append(typeof x === "string" ? x : el("span", { class: x.over ? "over" : "", text: x.text }));
    });
    li.append(f);
  }
  return li;
}

// Draws `steps` (the step_list of GET /api/runs/{id}) into the list element. `current`: the
// index of the step in progress; `live`: the run is going; `run`: its progress (status.run),
// for the current step's phase and samples. Returns the current step's item, if any.
function renderStepList(list, steps, { current, live, run }) {
  list.replaceChildren();
  let currentItem = null;
  for (const s of steps) {
    const state = stepState(s, current, live);
    const li = stepItem(s, state, run);
    if (state === "current") currentItem = li;
    list.append(li);
  }
  return currentItem;
}

window.StepList = { render: renderStepList };
