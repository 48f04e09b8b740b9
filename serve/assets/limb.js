// The limb view: activations per joint in, every equilibrium as a stick
// figure out (POST …/limb/equilibria); a start posture clicked or dragged
// in the posture plane is released on the chosen backends and animated
// (POST …/limb/release), with Newton–Euler's joint gaps.

import { View, post, status } from "./api.js";
import { Chart, reach, stick } from "./plot.js";
import { PosturePicker } from "./statics.js";

const $ = (id) => document.getElementById(id);
const fmt = (v, d = 1) => Number(v).toFixed(d);
// Stable postures, and the backends of a release.
const COLOURS = ["#1f5fbf", "#d9730d", "#2a9d4a", "#8e44ad", "#b8860b", "#c0392b", "#17a2b8", "#6c757d"];
const BACKEND_COLOURS = ["#111111", "#e83e8c", "#20c997", "#fd7e14", "#6610f2"];

// A joint gap in nm or µm, three digits.
function gap(m) {
  return m < 1e-6 ? `${(m * 1e9).toPrecision(3)} nm` : `${(m * 1e6).toPrecision(3)} µm`;
}

// The largest joint-angle difference between two postures (°).
function distance(a, b) {
  return Math.max(...a.map((x, k) => Math.abs(x - b[k])));
}

export class LimbView extends View {
  constructor(select, byName) {
    super(select, byName);
    this.frame = null;
    $("limb-release").addEventListener("click", () => this.release());
  }

  load() {
    const info = this.scenario();
    this.stopAnimation();
    const presets = $("limb-conditions");
    presets.replaceChildren();
    for (const c of info.conditions) {
      const b = Object.assign(document.createElement("button"), { textContent: c.name });
      b.dataset.condition = c.name;
      b.addEventListener("click", () => {
        this.setActivations(c);
        this.changed();
      });
      presets.appendChild(b);
    }
    const box = $("limb-activations");
    box.replaceChildren();
    // A slider per joint's aA and aB on a limb of pairs; per muscle, by
    // name, on a limb whose muscles span joints.
    const slider = (text, id) => {
      const label = document.createElement("label");
      label.textContent = `${text} `;
      const input = Object.assign(document.createElement("input"), {
        type: "range", min: 0, max: 1, step: 0.01, id,
      });
      input.addEventListener("input", () => this.changed());
      label.append(input, document.createElement("output"));
      box.appendChild(label);
    };
    if (info.pairs) {
      info.ranges_deg.forEach((_, j) => {
        for (const m of ["aA", "aB"]) slider(`joint ${j + 1} ${m}`, `limb-${m}-${j}`);
      });
    } else {
      info.muscles.forEach((name, k) => slider(name, `limb-m-${k}`));
    }
    const backends = $("limb-backends");
    backends.querySelectorAll("label").forEach((l) => l.remove());
    info.backends.forEach((name, k) => {
      const label = document.createElement("label");
      const input = Object.assign(document.createElement("input"), { type: "checkbox", checked: k === 0, value: name });
      label.append(input, ` ${name}`);
      backends.appendChild(label);
    });
    $("limb-duration").value = 30;
    this.history = [];
    this.picker = new PosturePicker($("limb-plane"), $("limb-start"), info, info.initial_deg, "limb", {
      move: () => this.drawSticks(),
      done: () => this.release(),
      // Earlier starts, coloured by the stable posture they ended at: a
      // basin map that grows with every release.
      decorate: (chart) => {
        // The stable postures' own (θ₁, θ₂), numbered as in the figure.
        const stable = (this.equilibria?.equilibria || []).filter((e) => e.stable);
        stable.forEach((e, k) => {
          const t = chart.text(e.angles_deg[0], e.angles_deg[1], String(k + 1), "posture-label");
          t.style.fill = COLOURS[k % COLOURS.length];
        });
        for (const h of this.history) {
          const dot = chart.dot(h.start[0], h.start[1], "history", 4);
          dot.style.fill = h.posture >= 0 ? COLOURS[h.posture % COLOURS.length] : "#999";
        }
      },
    });
    this.setActivations(info.conditions[info.conditions.length - 1]);
    this.changed();
  }

  // A condition's activations into the sliders.
  setActivations(condition) {
    if (this.info.pairs) {
      condition.activations.forEach(([a, b], j) => {
        $(`limb-aA-${j}`).value = a;
        $(`limb-aB-${j}`).value = b;
      });
    } else {
      condition.muscle_activations.forEach((a, k) => {
        $(`limb-m-${k}`).value = a;
      });
    }
  }

  // The sliders' activations: [aA, aB] per joint on a limb of pairs, one
  // per muscle otherwise (the request takes either).
  activations() {
    const read = (id) => {
      const input = $(id);
      input.nextElementSibling.textContent = Number(input.value).toFixed(2);
      return Number(input.value);
    };
    if (!this.info.pairs) return this.info.muscles.map((_, k) => read(`limb-m-${k}`));
    return this.info.ranges_deg.map((_, j) => ["aA", "aB"].map((m) => read(`limb-${m}-${j}`)));
  }

  changed() {
    this.equilibria = null;
    this.history = [];
    this.ask({ scenario: this.info.name, options: { activations: this.activations() } });
  }

  async fetch({ scenario, options }) {
    try {
      const v = await post(scenario, "limb/equilibria", options);
      status("limb-error", "");
      this.equilibria = v;
      const count = $("limb-stable-count");
      count.textContent = `${v.stable_count} stable`;
      count.dataset.stable = v.stable_count;
      $("limb-summary").textContent =
        `postures, ${v.equilibria.length - v.stable_count} unstable equilibria (deflated Newton, ${v.starts} starts)`;
      this.drawSticks();
      this.picker.draw();
    } catch (e) {
      status("limb-error", e.message);
    }
  }

  chart() {
    const r = reach(this.info);
    return new Chart($("limb-sticks"), { xr: r, yr: r, xlabel: "x (m)", ylabel: "y (m)", w: 420, h: 420, equal: true });
  }

  drawSticks(frame = null) {
    const c = this.chart();
    const eq = this.equilibria?.equilibria || [];
    // Unstable first, so the stable postures are drawn over them; stable
    // ones are numbered at their tips as the result line names them.
    for (const e of eq.filter((e) => !e.stable)) c.line(stick(this.info, e.angles_deg), "stick-unstable");
    eq.filter((e) => e.stable).forEach((e, k) => {
      const pts = stick(this.info, e.angles_deg);
      c.line(pts, "stick-stable").style.stroke = COLOURS[k % COLOURS.length];
      const tip = pts[pts.length - 1];
      c.text(tip[0] + 0.05, tip[1] + 0.05, String(k + 1), "posture-label").style.fill = COLOURS[k % COLOURS.length];
    });
    c.line(stick(this.info, this.picker.angles()), "stick-start");
    if (frame) {
      for (const [k, run] of frame.entries()) {
        const pts = [stick(this.info, [run.angles[0]])[0], ...run.tips];
        c.line(pts, "stick-moving").style.stroke = BACKEND_COLOURS[k % BACKEND_COLOURS.length];
        for (const p of pts) c.dot(p[0], p[1], "joint", 3);
      }
    }
    c.dot(0, 0, "pivot", 4);
  }

  backends() {
    const names = [...$("limb-backends").querySelectorAll("input:checked")].map((i) => i.value);
    return names.length ? names : [this.info.backends[0]];
  }

  async release() {
    this.stopAnimation();
    $("limb-result").textContent = "";
    const body = {
      activations: this.activations(),
      theta_deg: this.picker.angles(),
      backends: this.backends(),
      duration: Number($("limb-duration").value),
    };
    try {
      const r = await post(this.info.name, "limb/release", body);
      status("limb-error", "");
      this.animate(r);
    } catch (e) {
      status("limb-error", e.message);
    }
  }

  stopAnimation() {
    if (this.frame !== null) cancelAnimationFrame(this.frame);
    this.frame = null;
    const result = $("limb-result");
    if (result) delete result.dataset.done;
  }

  // Plays the runs at 4× real time (a 30-s release in under 8 s).
  animate(r) {
    const speed = 4;
    const t0 = performance.now();
    const end = Math.max(...r.runs.map((run) => run.time[run.time.length - 1] || 0));
    $("limb-result").dataset.animating = "1";
    const step = () => {
      const t = Math.min(((performance.now() - t0) / 1000) * speed, end);
      const frame = r.runs.map((run) => {
        let k = run.time.findIndex((s) => s >= t);
        if (k < 0) k = run.time.length - 1;
        return { angles: run.angles_deg[k], tips: run.tips[k], gaps: run.gaps?.[k], backend: run.backend };
      });
      this.drawSticks(frame);
      $("limb-clock").replaceChildren(`t = ${fmt(t, 1)} s of ${fmt(end, 1)} s (4× real time): `,
        ...r.runs.flatMap((run, k) => {
          const key = Object.assign(document.createElement("span"), { className: "key", textContent: ` ${run.backend} ` });
          key.style.borderColor = BACKEND_COLOURS[k % BACKEND_COLOURS.length];
          return [key];
        }));
      const gaps = frame.filter((f) => f.gaps).map((f) =>
        `${f.backend} joint gaps: ${f.gaps.map(gap).join(", ")}`);
      $("limb-gaps").textContent = gaps.join(" · ");
      if (t < end) {
        this.frame = requestAnimationFrame(step);
      } else {
        this.frame = null;
        this.finish(r);
      }
    };
    this.frame = requestAnimationFrame(step);
  }

  finish(r) {
    const stable = (this.equilibria?.equilibria || []).filter((e) => e.stable);
    // Each run's stable posture (index), or −1 when none is within 2°.
    const ends = r.runs.map((run) => stable.findIndex((e) => distance(e.angles_deg, run.final_deg) < 2));
    const lines = r.runs.map((run, i) => {
      const where = ends[i] >= 0 ? `stable posture ${ends[i] + 1} of ${stable.length}` : "no stable posture within 2°";
      const gapNote = run.max_gap_m !== null ? `, largest joint gap ${gap(run.max_gap_m)}` : "";
      return `${run.backend} (${run.status}, ${(run.wall_s * 1e3).toFixed(0)} ms): ended at (${run.final_deg.map((a) => fmt(a)).join("°, ")}°), ${where}${gapNote}`;
    });
    const result = $("limb-result");
    result.textContent = lines.join(" · ");
    result.dataset.posture = ends[0] >= 0 ? String(ends[0] + 1) : "none";
    result.dataset.postures = ends.map((k) => (k >= 0 ? String(k + 1) : "none")).join(",");
    this.history.push({ start: [r.start_deg[0], r.start_deg[1]], posture: ends[0] });
    this.picker.draw();
    result.dataset.done = "1";
    delete result.dataset.animating;
  }
}
