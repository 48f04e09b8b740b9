// The explorer's entry: loads the scenario list, fills the selectors and
// switches tabs. Each tab lives in its own module.

import { scenarios } from "./api.js";
import { JointView } from "./joint.js";
import { LimbView } from "./limb.js";
import { StaticsView } from "./statics.js";

function fill(select, list) {
  select.replaceChildren();
  for (const s of list) {
    const o = document.createElement("option");
    o.value = s.name;
    o.textContent = `${s.name}: ${s.title}`;
    select.appendChild(o);
  }
}

async function main() {
  const all = await scenarios();
  const views = {};
  // The joint view sets one joint's pair.
  const joints = all.filter((s) => s.joints === 1 && s.pairs);
  const limbs = all.filter((s) => s.joints > 1);
  const pick = (id, list, preferred) => {
    const sel = document.getElementById(id);
    fill(sel, list);
    if (list.some((s) => s.name === preferred)) sel.value = preferred;
    return sel;
  };
  const byName = (name) => all.find((s) => s.name === name);
  if (joints.length) {
    views.joint = new JointView(pick("joint-scenario", joints, "fig4"), byName);
  }
  if (limbs.length) {
    views.limb = new LimbView(pick("limb-scenario", limbs, "exp2"), byName);
  }
  views.statics = new StaticsView(pick("statics-scenario", all, "exp1"), byName);
  const tabs = document.querySelectorAll("nav button");
  const show = (name) => {
    for (const b of tabs) b.classList.toggle("active", b.dataset.tab === name);
    for (const s of document.querySelectorAll(".tab")) s.hidden = s.id !== `tab-${name}`;
    views[name]?.start();
  };
  for (const b of tabs) {
    b.disabled = !views[b.dataset.tab];
    b.addEventListener("click", () => show(b.dataset.tab));
  }
  const first = location.hash.slice(1);
  show(views[first] ? first : Object.keys(views)[0]);
  document.body.dataset.ready = "1";
}

main().catch((e) => {
  document.body.prepend(Object.assign(document.createElement("p"), {
    className: "error",
    textContent: `The explorer could not start: ${e.message}`,
  }));
});
