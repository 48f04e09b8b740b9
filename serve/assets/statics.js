// The statics view: drag a target posture, get the activations that hold
// it for the chosen aims, the joints' stiffness and damping, the check on
// every backend, or why no activations can (POST …/statics). Also the
// posture picker the limb view shares.

import { View, post, status } from "./api.js";
import { Chart, reach, stick } from "./plot.js";

const $ = (id) => document.getElementById(id);
const fmt = (v, d = 3) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));

// A posture chosen by clicking or dragging in the plane of joints 1 and 2
// (`svg`), the other joints by sliders in `box`; a one-joint limb has a
// slider only. `on.move(angles)` is called while the posture changes,
// `on.done(angles)` when a click or drag ends.
export class PosturePicker {
  constructor(svg, box, info, initial, id, on) {
    this.svg = svg;
    this.info = info;
    this.on = on;
    this.theta = initial.slice();
    this.sliders = [];
    box.replaceChildren();
    const first = info.joints === 1 ? 0 : 2;
    for (let j = first; j < info.joints; j++) {
      const [lo, hi] = this.range(j);
      const label = document.createElement("label");
      label.textContent = `joint ${j + 1} (°) `;
      const input = Object.assign(document.createElement("input"), {
        type: "range", min: lo, max: hi, step: 0.5, value: this.theta[j], id: `${id}-theta-${j}`,
      });
      const out = document.createElement("output");
      out.textContent = fmt(this.theta[j], 1);
      input.addEventListener("input", () => {
        this.theta[j] = Number(input.value);
        out.textContent = fmt(input.value, 1);
        this.draw();
        on.move(this.angles());
      });
      input.addEventListener("change", () => on.done(this.angles()));
      label.append(input, out);
      box.appendChild(label);
    }
    svg.hidden = info.joints === 1;
    if (info.joints > 1) {
      let dragging = false;
      const set = (e) => {
        const p = this.chart.at(e);
        if (!p) return false;
        this.theta[0] = p[0];
        this.theta[1] = p[1];
        this.draw();
        on.move(this.angles());
        return true;
      };
      svg.addEventListener("pointerdown", (e) => {
        dragging = set(e);
        if (dragging) svg.setPointerCapture(e.pointerId);
      });
      svg.addEventListener("pointermove", (e) => {
        if (dragging) set(e);
      });
      svg.addEventListener("pointerup", () => {
        if (dragging) on.done(this.angles());
        dragging = false;
      });
    }
    this.draw();
  }

  // A joint's admissible range (°), kept just inside its ends.
  range(j) {
    const [lo, hi] = this.info.ranges_deg[j];
    const m = 0.01 * (hi - lo);
    return [Math.ceil(lo + m), Math.floor(hi - m)];
  }

  angles() {
    return this.theta.map((t) => Number(t.toFixed(3)));
  }

  draw() {
    if (this.info.joints === 1) return;
    this.chart = new Chart(this.svg, {
      xr: this.range(0), yr: this.range(1), xlabel: "joint 1 θ₁ (°)", ylabel: "joint 2 θ₂ (°)", w: 360, h: 320,
    });
    this.on.decorate?.(this.chart);
    this.chart.dot(this.theta[0], this.theta[1], "cursor", 7);
  }
}

export class StaticsView extends View {
  constructor(select, byName) {
    super(select, byName);
    for (const id of ["statics-effort", "statics-stiff-on", "statics-damp-on", "statics-stiffness", "statics-damping"]) {
      $(id).addEventListener("change", () => this.changed());
    }
  }

  load() {
    const info = this.scenario();
    this.picker = new PosturePicker($("statics-plane"), $("statics-target"), info, info.initial_deg, "statics", {
      move: () => this.changed(),
      done: () => this.changed(),
    });
    this.changed();
  }

  aims() {
    const aims = [];
    if ($("statics-effort").checked) aims.push("effort");
    if ($("statics-stiff-on").checked) aims.push(`stiffness=${Number($("statics-stiffness").value)}`);
    if ($("statics-damp-on").checked) aims.push(`damping=${Number($("statics-damping").value)}`);
    return aims;
  }

  changed() {
    this.drawStick();
    this.ask({ scenario: this.info.name, options: { target_deg: this.picker.angles(), aims: this.aims() } });
  }

  drawStick() {
    const r = reach(this.info);
    const c = new Chart($("statics-stick"), { xr: r, yr: r, xlabel: "x (m)", ylabel: "y (m)", w: 360, h: 360, equal: true });
    c.line(stick(this.info, this.picker.angles()), "stick-start");
    c.dot(0, 0, "pivot", 4);
    this.stickChart = c;
  }

  // The hand's stiffness ellipse at the answer (docs/model.md §10), centred
  // on the hand: the major axis a quarter of the limb's reach, the minor in
  // proportion.
  drawEllipse(hand) {
    const e = hand && hand.ellipse;
    if (!e || !this.stickChart) return;
    const a = 0.25 * reach(this.info)[1];
    const b = (a * e.minor_n_per_m) / e.major_n_per_m;
    const t = (e.orientation_deg * Math.PI) / 180;
    const [x0, y0] = hand.position_m;
    const pts = [];
    for (let i = 0; i <= 64; i++) {
      const u = (i / 64) * 2 * Math.PI;
      const [p, q] = [a * Math.cos(u), b * Math.sin(u)];
      pts.push([x0 + p * Math.cos(t) - q * Math.sin(t), y0 + p * Math.sin(t) + q * Math.cos(t)]);
    }
    this.stickChart.line(pts, "hand-ellipse").id = "statics-hand-ellipse";
  }

  async fetch({ scenario, options }) {
    try {
      const s = await post(scenario, "statics", options);
      status("statics-error", "");
      this.render(s);
    } catch (e) {
      status("statics-error", e.message);
      $("statics-reason").textContent = "";
      $("statics-status").textContent = "no answer";
    }
  }

  render(s) {
    const head = $("statics-status");
    head.dataset.status = s.status;
    const target = s.target_deg.map((a) => fmt(a, 1)).join("°, ");
    if (s.status === "solved") {
      const unique = s.unique ? "the only equilibrium there" : `one of ${s.stable_equilibria} stable equilibria`;
      head.textContent = `solved at (${target}°): λmin(K) = ${fmt(s.stiffness_min_eig, 2)} N·m/rad, ${unique}, ` +
        `${s.returns_from_perturbation ? "returns" : "does not return"} from ±5°, ${fmt(s.solve_us, 0)} µs`;
      const e = s.hand && s.hand.ellipse;
      $("statics-reason").textContent = `least damping ratio ${fmt(s.damping_ratio_min, 3)}` +
        (e ? `; the hand's stiffness ${fmt(e.minor_n_per_m, 1)} to ${fmt(e.major_n_per_m, 1)} N/m, major axis at ${fmt(e.orientation_deg, 1)}°` : "");
      this.drawEllipse(s.hand);
    } else {
      head.textContent = `${s.status.replace("_", " ")} at (${target}°)`;
      $("statics-reason").textContent = `Why: ${s.reason}`;
    }
    // A limb of pairs: aA, aB per joint; any other: each muscle's
    // activation after the joints.
    const pairs = s.activations_a.length === s.joint_stiffness.length;
    const rows = s.joint_stiffness.map((k, j) =>
      `<tr><td>${j + 1}</td>` + (pairs ? `<td>${fmt(s.activations_a[j])}</td><td>${fmt(s.activations_b[j])}</td>` : "") +
      `<td>${fmt(k, 2)}</td><td>${fmt(s.joint_damping[j], 2)}</td><td>${fmt(s.residual_torque[j], 4)}</td></tr>`);
    const muscles = pairs ? [] : s.muscles.map((m, k) =>
      `<tr><td>${m}</td><td colspan="3">a = ${fmt(s.activations[k])}</td></tr>`);
    $("statics-table").innerHTML =
      "<tr><th>joint</th>" + (pairs ? "<th>aA</th><th>aB</th>" : "") +
      "<th>stiffness (N·m/rad)</th><th>damping (N·m·s/rad)</th><th>torque left (N·m)</th></tr>" +
      (s.status === "solved" ? rows.join("") + muscles.join("") : "");
    const ver = Object.entries(s.verified).map(([b, v]) =>
      `<tr><td>${b}</td><td>${v.max_dev_deg === null ? "did not finish" : `${Number(v.max_dev_deg).toExponential(2)}°`}</td></tr>`);
    $("statics-verified").innerHTML = "<tr><th>backend</th><th>largest deviation</th></tr>" + ver.join("");
  }
}
