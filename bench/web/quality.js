// The quality card (docs/quality.md): drafts awaiting approval with their Approve button,
// each check standard's state and charts, the gate, overdue checks. Loaded after station.js,
// whose api() and headers() it uses.
"use strict";

const quality = { param: "B0_x_nT" };

function ruleLine(o) {
  return el("li", { class: "fail" }, o.text);
}

async function approveClicked(run, button) {
  button.disabled = true;
  try {
    const r = await api("POST", `/api/runs/${run}/approve`, {});
    button.replaceWith(el("span", { class: "pass" }, `issued: ${r.certificate}, approved by ${r.approved_by}`));
  } catch (e) {
    button.disabled = false;
    button.after(el("span", { class: "fail small" }, ` ${e.message}`));
  }
}

// The chart arrives as SVG bytes and is shown as an image: the token goes in a header, and
// nothing of it is ever parsed as the page's markup.
async function showChart(serial, holder) {
  holder.replaceChildren(el("span", { class: "muted small" }, "drawing…"));
  const res = await fetch(`/api/quality/chart.svg?serial=${encodeURIComponent(serial)}&param=${quality.param}`,
                          { headers: headers(false), cache: "no-store" });
  if (!res.ok) {
    holder.replaceChildren(el("span", { class: "muted small" }, "no chart yet"));
    return;
  }
  const url = URL.createObjectURL(await res.blob());
  holder.replaceChildren(el("img", { src: url, alt: `control chart of ${serial}`, class: "chart" }));
}

async function loadQuality() {
  let q;
  try {
    q = await api("GET", "/api/quality");
  } catch (e) {
    $("quality-gate").replaceChildren(el("span", { class: "muted" }, `quality: ${e.message}`));
    return;
  }
  const gate = $("quality-gate");
  gate.replaceChildren(
    q.gate.open ? el("strong", { class: "pass" }, "Gate open: calibrations may run")
                : el("strong", { class: "fail" }, "Gate closed: calibrations of other serials are refused"));
  const list = el("ul");
  for (const o of q.gate.out_of_control) list.append(ruleLine(o));
  for (const o of q.gate.overdue) list.append(el("li", { class: "conditional" }, `overdue: ${o}`));
  for (const s of q.gate.never_run) list.append(el("li", { class: "muted" }, `check standard ${s}: never run`));
  if (list.children.length) gate.append(list);

  const drafts = $("quality-drafts");
  drafts.replaceChildren();
  if (!q.drafts.length) drafts.append(el("tr", {}, el("td", { colspan: "4", class: "muted" }, "no draft awaits approval")));
  for (const d of q.drafts) {
    const button = el("button", { type: "button", class: "secondary" }, "Approve");
    button.addEventListener("click", () => approveClicked(d.run, button));
    drafts.append(el("tr", {}, el("td", {}, String(d.run)), el("td", {}, d.serial),
                     el("td", {}, d.certificate + (d.amends ? ` (amends ${d.amends})` : "")),
                     el("td", {}, button)));
  }

  const select = $("quality-param");
  if (!select.options.length) {
    for (const p of q.parameters) select.append(el("option", { value: p }, p));
    select.value = quality.param;
    select.addEventListener("change", () => { quality.param = select.value; loadQuality(); });
  }
  const standards = $("quality-standards");
  standards.replaceChildren();
  if (!q.check_standards.length)
    standards.append(el("p", { class: "muted" }, "No check standards: station.check_standards names none."));
  for (const s of q.check_standards) {
    const state = s.in_control === null ? el("span", { class: "muted" }, "never run")
      : !s.limits_set ? el("span", { class: "muted" }, `${s.runs} runs: limits after 20`)
      : s.in_control ? el("span", { class: "pass" }, "in control") : el("span", { class: "fail" }, "OUT OF CONTROL");
    const holder = el("div", { class: "chart-holder" });
    standards.append(el("div", { class: "standard" }, el("h3", {}, `${s.serial} `, state), holder));
    if (s.runs) showChart(s.serial, holder);
  }
}

document.addEventListener("DOMContentLoaded", () => {
  $("quality-refresh").addEventListener("click", loadQuality);
  loadQuality();
});
