// The joint view: activations and optima in, the torque balance, the
// equilibria with their eigenvalues, the phase portrait and the
// bifurcation diagram along co-contraction out (POST …/joint).

import { View, post, status } from "./api.js";
import { Chart } from "./plot.js";

const $ = (id) => document.getElementById(id);
const fmt = (v, d = 3) => Number(v).toFixed(d);

function eigen(pairs) {
  return pairs
    .map(([re, im]) => (Math.abs(im) < 1e-12 ? fmt(re, 4) : `${fmt(re, 4)} ± ${fmt(Math.abs(im), 4)}i`))
    .filter((s, k, all) => all.indexOf(s) === k)
    .join(", ");
}

// Splits a branch into runs of one stability, each run sharing its end
// point with the next so the curve stays connected.
function runs(points) {
  const out = [];
  let cur = null;
  for (const p of points) {
    if (!cur || cur.stable !== p.stable) {
      if (cur) cur.points.push([p.level, p.angle_deg]);
      cur = { stable: p.stable, points: [] };
      out.push(cur);
    }
    cur.points.push([p.level, p.angle_deg]);
  }
  return out;
}

export class JointView extends View {
  constructor(select, byName) {
    super(select, byName);
    this.params = {};
    $("cocontraction").addEventListener("input", (e) => {
      $("joint-aA").value = e.target.value;
      $("joint-aB").value = e.target.value;
      this.changed();
    });
    for (const id of ["joint-aA", "joint-aB"]) {
      $(id).addEventListener("input", () => {
        $("cocontraction").value = (Number($("joint-aA").value) + Number($("joint-aB").value)) / 2;
        this.changed();
      });
    }
    $("joint-portrait").addEventListener("click", (e) => this.release(e));
  }

  load() {
    const info = this.scenario();
    const [a, b] = info.conditions[0].activations[0];
    $("joint-aA").value = a;
    $("joint-aB").value = b;
    $("cocontraction").value = (a + b) / 2;
    const box = $("joint-parameters");
    box.replaceChildren();
    this.params = {};
    for (const p of info.parameters) {
      const label = document.createElement("label");
      const name = p.path.replace("muscles.", "").replace(".x0", " optimum x0").replace("theta0", "optimum θ0");
      label.textContent = `${name} (rad) `;
      const input = Object.assign(document.createElement("input"), {
        type: "range", min: p.min, max: p.max, step: 0.01, value: p.value,
      });
      input.dataset.path = p.path;
      const out = document.createElement("output");
      input.addEventListener("input", () => this.changed());
      label.append(input, out);
      box.appendChild(label);
    }
    this.trajectory = null;
    this.changed();
  }

  body() {
    const parameters = {};
    for (const input of $("joint-parameters").querySelectorAll("input")) {
      parameters[input.dataset.path] = Number(input.value);
      input.nextElementSibling.textContent = fmt(input.value, 2);
    }
    const aA = Number($("joint-aA").value);
    const aB = Number($("joint-aB").value);
    $("joint-aA-value").textContent = fmt(aA, 2);
    $("joint-aB-value").textContent = fmt(aB, 2);
    $("cocontraction-value").textContent = fmt($("cocontraction").value, 2);
    return { aA, aB, parameters, omega_max: 0.6 };
  }

  changed() {
    this.trajectory = null;
    this.ask({ scenario: this.info.name, options: this.body() });
  }

  async fetch({ scenario, options }) {
    try {
      const v = await post(scenario, "joint", options);
      status("joint-error", "");
      this.view = v;
      this.options = options;
      this.render(v);
    } catch (e) {
      status("joint-error", e.message);
    }
  }

  render(v) {
    const count = $("joint-stable-count");
    count.textContent = `${v.stable_count} stable`;
    count.dataset.stable = v.stable_count;
    count.dataset.activation = `${v.activation[0]},${v.activation[1]}`;
    const unstable = v.equilibria.length - v.stable_count;
    $("joint-summary").textContent =
      `equilibri${v.stable_count === 1 ? "um" : "a"}, ${unstable} unstable, at aA = ${fmt(v.activation[0], 2)}, aB = ${fmt(v.activation[1], 2)}`;
    this.balance(v);
    this.portrait(v);
    this.bifurcation(v);
    this.table(v);
  }

  balance(v) {
    const t = v.balance_torque;
    const span = Math.max(...t.map(Math.abs).filter(Number.isFinite).sort((a, b) => a - b)
      .slice(0, Math.floor(t.length * 0.9))) || 1;
    const c = new Chart($("joint-balance"), {
      xr: v.range_deg, yr: [-1.1 * span, 1.1 * span], xlabel: "joint angle θ (°)", ylabel: "net torque τ (N·m)",
    });
    c.hline(0, "zero");
    c.line(v.balance_deg.map((x, k) => [x, t[k]]), "curve");
    for (const e of v.equilibria) c.dot(e.angles_deg[0], 0, e.stable ? "stable" : "unstable");
  }

  portrait(v) {
    const w = v.omega_max;
    const c = new Chart($("joint-portrait"), {
      xr: v.range_deg, yr: [-w, w], xlabel: "joint angle θ (°)", ylabel: "ω (rad/s)",
    });
    this.portraitChart = c;
    if (v.nullcline) c.segments(v.nullcline, "nullcline");
    else c.text(v.range_deg[0] + 5, 0.8 * w, "no (θ, ω) phase plane: these muscles have internal state");
    for (const e of v.equilibria) c.dot(e.angles_deg[0], 0, e.stable ? "stable" : "unstable");
    if (this.trajectory) this.drawTrajectory();
  }

  drawTrajectory() {
    const c = this.portraitChart;
    c.line(this.trajectory.points, "trajectory");
    const p0 = this.trajectory.points[0];
    if (p0) c.dot(p0[0], p0[1], "start", 4);
  }

  async release(e) {
    const p = this.portraitChart?.at(e);
    if (!p || !this.options) return;
    try {
      const t = await post(this.info.name, "joint/trajectory", {
        joint: this.options, theta_deg: p[0], omega: p[1],
      });
      status("joint-error", t.status === "finished" ? "" : `the trajectory stopped: ${t.detail}`);
      this.trajectory = t;
      this.portrait(this.view);
    } catch (err) {
      status("joint-error", err.message);
    }
  }

  bifurcation(v) {
    const b = v.bifurcation;
    const c = new Chart($("joint-bifurcation"), {
      xr: [0, 1], yr: v.range_deg,
      xlabel: `co-contraction level (aA, aB) = level · (${fmt(b.direction[0], 2)}, ${fmt(b.direction[1], 2)})`,
      ylabel: "equilibrium θ (°)",
    });
    for (const branch of b.branches) {
      for (const r of runs(branch)) c.line(r.points, r.stable ? "branch-stable" : "branch-unstable");
    }
    for (const p of b.limit_points) {
      c.dot(p.level, p.angle_deg, "special", 4);
      c.text(p.level + 0.01, p.angle_deg + 6, "LP");
    }
    for (const p of b.branch_points) {
      c.dot(p.level, p.angle_deg, "special", 4);
      c.text(p.level + 0.01, p.angle_deg + 6, "BP");
    }
    c.vline(b.level, "current");
    for (const e of v.equilibria) c.dot(b.level, e.angles_deg[0], e.stable ? "stable" : "unstable", 4);
  }

  table(v) {
    const rows = v.equilibria.map((e) =>
      `<tr class="${e.stable ? "is-stable" : "is-unstable"}"><td>${fmt(e.angles_deg[0], 2)}°</td>` +
      `<td>${e.stability.replace("_", " ")}</td><td>${eigen(e.eigenvalues)}</td></tr>`);
    $("joint-equilibria").innerHTML =
      "<tr><th>θ</th><th>stability</th><th>eigenvalues (1/s)</th></tr>" + rows.join("");
  }
}
