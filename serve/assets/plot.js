// Small SVG charts: axes with ticks, lines, dots, segments, and the
// inverse map from a click to data coordinates. No library: the explorer
// ships no third-party code.

const NS = "http://www.w3.org/2000/svg";

export function el(name, attrs = {}, parent = null) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function ticks(lo, hi, count = 6) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) {
    out.push(Math.abs(v) < 1e-12 * span ? 0 : v);
  }
  return out;
}

function label(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(1);
  return String(Number(v.toPrecision(4)));
}

// A chart in `svg` (its viewBox is set to w × h) over x ∈ xr, y ∈ yr.
export class Chart {
  constructor(svg, { xr, yr, xlabel = "", ylabel = "", w = 480, h = 300, equal = false }) {
    this.svg = svg;
    this.w = w;
    this.h = h;
    this.m = { l: 58, r: 12, t: 12, b: 40 };
    this.xr = xr;
    this.yr = yr;
    if (equal) this.equalise();
    svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
    svg.replaceChildren();
    this.axes(xlabel, ylabel);
    // Data outside the frame is clipped to it.
    const clip = `${svg.id || "chart"}-clip`;
    const { l, r, t, b } = this.m;
    const defs = el("defs", {}, svg);
    el("rect", { x: l, y: t, width: w - l - r, height: h - t - b },
      el("clipPath", { id: clip }, defs));
    this.layer = el("g", { class: "data", "clip-path": `url(#${clip})` }, svg);
  }

  // Widens one range so that a unit on x is a unit on y (a stick figure).
  equalise() {
    const pw = this.w - this.m.l - this.m.r;
    const ph = this.h - this.m.t - this.m.b;
    const sx = (this.xr[1] - this.xr[0]) / pw;
    const sy = (this.yr[1] - this.yr[0]) / ph;
    if (sx > sy) {
      const c = (this.yr[0] + this.yr[1]) / 2;
      const half = (sx * ph) / 2;
      this.yr = [c - half, c + half];
    } else {
      const c = (this.xr[0] + this.xr[1]) / 2;
      const half = (sy * pw) / 2;
      this.xr = [c - half, c + half];
    }
  }

  sx(x) {
    const { l, r } = this.m;
    return l + ((x - this.xr[0]) / (this.xr[1] - this.xr[0])) * (this.w - l - r);
  }

  sy(y) {
    const { t, b } = this.m;
    return this.h - b - ((y - this.yr[0]) / (this.yr[1] - this.yr[0])) * (this.h - t - b);
  }

  // Data coordinates of a mouse event on the chart, or null outside it.
  at(event) {
    const box = this.svg.getBoundingClientRect();
    const px = ((event.clientX - box.left) / box.width) * this.w;
    const py = ((event.clientY - box.top) / box.height) * this.h;
    const { l, r, t, b } = this.m;
    if (px < l || px > this.w - r || py < t || py > this.h - b) return null;
    return [
      this.xr[0] + ((px - l) / (this.w - l - r)) * (this.xr[1] - this.xr[0]),
      this.yr[0] + ((this.h - b - py) / (this.h - t - b)) * (this.yr[1] - this.yr[0]),
    ];
  }

  axes(xlabel, ylabel) {
    const g = el("g", { class: "axes" }, this.svg);
    const { l, r, t, b } = this.m;
    el("rect", { x: l, y: t, width: this.w - l - r, height: this.h - t - b, class: "frame" }, g);
    for (const v of ticks(...this.xr)) {
      const x = this.sx(v);
      el("line", { x1: x, x2: x, y1: this.h - b, y2: this.h - b + 4 }, g);
      el("text", { x, y: this.h - b + 16, "text-anchor": "middle" }, g).textContent = label(v);
    }
    for (const v of ticks(...this.yr)) {
      const y = this.sy(v);
      el("line", { x1: l - 4, x2: l, y1: y, y2: y }, g);
      el("text", { x: l - 6, y: y + 4, "text-anchor": "end" }, g).textContent = label(v);
    }
    el("text", { x: (l + this.w - r) / 2, y: this.h - 6, "text-anchor": "middle", class: "label" }, g)
      .textContent = xlabel;
    el("text", {
      x: 14, y: (t + this.h - b) / 2, "text-anchor": "middle", class: "label",
      transform: `rotate(-90 14 ${(t + this.h - b) / 2})`,
    }, g).textContent = ylabel;
  }

  // A polyline through [x, y] points; gaps where a point is null.
  line(points, cls, parent = this.layer) {
    let d = "";
    let pen = false;
    for (const p of points) {
      if (!p || !Number.isFinite(p[0]) || !Number.isFinite(p[1])) {
        pen = false;
        continue;
      }
      d += `${pen ? "L" : "M"}${this.sx(p[0]).toFixed(2)},${this.sy(p[1]).toFixed(2)}`;
      pen = true;
    }
    return el("path", { d, class: cls, fill: "none" }, parent);
  }

  segments(segs, cls) {
    let d = "";
    for (const [a, b] of segs) {
      d += `M${this.sx(a[0]).toFixed(2)},${this.sy(a[1]).toFixed(2)}L${this.sx(b[0]).toFixed(2)},${this.sy(b[1]).toFixed(2)}`;
    }
    return el("path", { d, class: cls, fill: "none" }, this.layer);
  }

  dot(x, y, cls, r = 5, parent = this.layer) {
    return el("circle", { cx: this.sx(x), cy: this.sy(y), r, class: cls }, parent);
  }

  hline(y, cls) {
    return this.line([[this.xr[0], y], [this.xr[1], y]], cls);
  }

  vline(x, cls) {
    return this.line([[x, this.yr[0]], [x, this.yr[1]]], cls);
  }

  text(x, y, s, cls = "note") {
    const t = el("text", { x: this.sx(x), y: this.sy(y), class: cls }, this.layer);
    t.textContent = s;
    return t;
  }
}

// The joint positions of a limb at angles θ (°): the base pivot at the
// origin, link 1's proximal end at `proximal_tip_m` along it (docs/model.md §4:
// ψ_i = ψ_{i−1} + θ_i − π, ψ₀ = −π/2).
export function stick(info, anglesDeg) {
  let psi = -Math.PI / 2;
  const pts = [];
  let q = null;
  anglesDeg.forEach((a, k) => {
    psi += (a * Math.PI) / 180 - Math.PI;
    const e = [Math.cos(psi), Math.sin(psi)];
    const L = info.lengths_m[k];
    if (k === 0) {
      const s = info.proximal_tip_m;
      q = [s * e[0], s * e[1]];
      pts.push(q);
    }
    q = [q[0] + L * e[0], q[1] + L * e[1]];
    pts.push(q);
  });
  return pts;
}

// The plot range of a limb's stick figures: its reach around the pivot.
export function reach(info) {
  const r = info.lengths_m.reduce((s, l) => s + l, 0) + Math.abs(info.proximal_tip_m);
  return [-1.05 * r, 1.05 * r];
}
