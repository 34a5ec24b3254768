// How the station page writes things, for its scripts (loaded first): elements built from
// text, never from markup; numbers, durations and dates; the verdict's words.
"use strict";

const $ = (id) => document.getElementById(id);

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

// Every time on the page as ISO 8601, 24 h, in UTC: what the run log, the reports and the
// certificate write, so the same run shows the same time everywhere.
function isoTime(iso) {
  if (!iso) return "—";
  const d = new Date(iso);
  return isNaN(d) ? iso : d.toISOString().slice(0, 19).replace("T", " ");
}

function clockTime(iso) {
  const t = isoTime(iso);
  return t.length === 19 ? t.slice(11) : t;
}

// The verdict of a run as the API words it ("pass", "fail", "conditional_fail", …): the word
// upper-cased with spaces, and its colour. A run without one says what became of it instead.
function verdictOf(run) {
  const word = run.decision || run.verdict;
  if (word) {
    const w = String(word).toLowerCase();
    const tone = w.includes("conditional") ? "conditional" : w.startsWith("pass") ? "pass" : w.startsWith("fail") ? "fail" : "none";
    return { text: w.replace(/_/g, " ").toUpperCase(), tone };
  }
  if (run.status === "completed") return { text: "NO FIT", tone: "none" };
  return { text: String(run.status || "unknown").replace(/_/g, " ").toUpperCase(), tone: "failed" };
}

function age(iso) {
  if (!iso) return "";
  const s = (Date.now() - new Date(iso).getTime()) / 1000;
  return s < 1.5 ? "now" : `${Math.round(s)} s ago`;
}
