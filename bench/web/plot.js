// The live plot of the dwell in progress: the sensor's three axes, each on its own strip and
// scale, against seconds since the dwell's first reading. Drawn by hand on a canvas: three
// polylines and their labels are less than any plotting library would bring, and the page
// must work with no network.
"use strict";

class DwellPlot {
  constructor(canvas) {
    this.canvas = canvas;
    this.samples = [];
    this.title = "";
    this.pending = false;
  }

  reset(title) {
    this.samples = [];
    this.title = title || "";
    this.schedule();
  }

  // {t_s, field_nT: [x, y, z], valid}
  add(sample) {
    this.samples.push(sample);
    if (this.samples.length > 5000) this.samples.shift();
    this.schedule();
  }

  // One redraw per frame, however many samples arrive.
  schedule() {
    if (this.pending) return;
    this.pending = true;
    window.requestAnimationFrame(() => {
      this.pending = false;
      this.draw();
    });
  }

  draw() {
    const c = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    const width = c.clientWidth || c.width;
    const height = c.clientHeight || c.height;
    if (c.width !== Math.round(width * ratio) || c.height !== Math.round(height * ratio)) {
      c.width = Math.round(width * ratio);
      c.height = Math.round(height * ratio);
    }
    const g = c.getContext("2d");
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.clearRect(0, 0, width, height);
    g.font = "12px system-ui, sans-serif";
    const left = 78;
    const right = 12;
    const top = 18;
    const bottom = 22;
    const strip = (height - top - bottom) / 3;
    const colours = ["#c0392b", "#1e8449", "#1f5fa8"];
    const names = ["x", "y", "z"];
    g.fillStyle = "#444";
    g.fillText(this.title, left, 12);
    if (this.samples.length === 0) {
      g.fillStyle = "#888";
      g.fillText(this.title ? "no readings in this dwell yet" : "no dwell in progress", left, top + strip * 1.5);
      return;
    }
    const t0 = this.samples[0].t_s;
    const tEnd = Math.max(this.samples[this.samples.length - 1].t_s - t0, 1);
    const xOf = (t) => left + ((t - t0) / tEnd) * (width - left - right);
    for (let axis = 0; axis < 3; axis++) {
      const y0 = top + axis * strip;
      const values = this.samples.filter((s) => s.valid).map((s) => s.field_nT[axis]);
      let lo = Math.min(...(values.length ? values : [0]));
      let hi = Math.max(...(values.length ? values : [0]));
      // At least 20 nT of range: a quiet sensor's noise shows as noise, not as a wall.
      if (hi - lo < 20) {
        const mid = (hi + lo) / 2;
        lo = mid - 10;
        hi = mid + 10;
      }
      const pad = (hi - lo) * 0.1;
      lo -= pad;
      hi += pad;
      const yOf = (v) => y0 + strip - 4 - ((v - lo) / (hi - lo)) * (strip - 8);
      g.strokeStyle = "#ddd";
      g.strokeRect(left, y0 + 2, width - left - right, strip - 4);
      g.fillStyle = colours[axis];
      g.fillText(names[axis], 6, y0 + strip / 2 + 4);
      g.fillStyle = "#666";
      g.fillText(hi.toFixed(0), 18, y0 + 14);
      g.fillText(lo.toFixed(0), 18, y0 + strip - 6);
      g.strokeStyle = colours[axis];
      g.lineWidth = 1.5;
      g.beginPath();
      let first = true;
      for (const s of this.samples) {
        if (!s.valid) continue;
        const x = xOf(s.t_s);
        const y = yOf(s.field_nT[axis]);
        if (first) g.moveTo(x, y);
        else g.lineTo(x, y);
        first = false;
      }
      g.stroke();
      g.fillStyle = "#d00";
      for (const s of this.samples) {
        if (s.valid) continue;
        g.fillRect(xOf(s.t_s) - 2, y0 + strip / 2 - 2, 4, 4);
      }
    }
    g.fillStyle = "#666";
    g.fillText("0 s", left, height - 6);
    const endText = tEnd.toFixed(1) + " s";
    g.fillText(endText, width - right - g.measureText(endText).width, height - 6);
  }
}

window.DwellPlot = DwellPlot;
