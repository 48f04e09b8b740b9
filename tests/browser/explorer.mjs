// The explorer in a real headless Chromium (Debian's chromium, driven by
// playwright-core over the DevTools protocol): the page loads with no
// console error; moving Fig 4's co-contraction slider past 0.17 turns one
// stable equilibrium into two; a click in Exp 2's posture plane starts an
// animation that ends at one of the six stable postures; dragging an
// Exp 1 statics target to an unreachable posture shows why.
//
// Usage: node tests/browser/explorer.mjs TRILIMB_BINARY SCREENSHOT_DIR
// (scripts/setup-browser.sh installs chromium and playwright-core).
// Bounded: every wait has a time-out, and the server is stopped at the end.

import { spawn } from "node:child_process";
import { mkdirSync } from "node:fs";
import path from "node:path";
import { check, finish, launch, openPage } from "./common.mjs";

const [binary, shots] = process.argv.slice(2);
if (!binary || !shots) {
  console.error("usage: node tests/browser/explorer.mjs TRILIMB_BINARY SCREENSHOT_DIR");
  process.exit(2);
}
mkdirSync(shots, { recursive: true });

// Starts `trilimb serve --port 0` and resolves with its URL (first stdout line).
function startServer() {
  return new Promise((resolve, reject) => {
    const p = spawn(binary, ["serve", "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
    const timer = setTimeout(() => reject(new Error("the server printed no URL in 20 s")), 20000);
    p.stdout.once("data", (d) => {
      clearTimeout(timer);
      resolve({ proc: p, url: String(d).trim() });
    });
    p.once("exit", (code) => reject(new Error(`the server exited with ${code}`)));
  });
}

// Pixel position in the page of data point (x, y) on a posture plane
// (serve/assets/plot.js: viewBox 360 × 320, margins l 58, r 12, t 12, b 40).
async function planePoint(page, selector, xr, yr, x, y) {
  const box = await page.locator(selector).boundingBox();
  const [w, h, l, r, t, b] = [360, 320, 58, 12, 12, 40];
  const px = l + ((x - xr[0]) / (xr[1] - xr[0])) * (w - l - r);
  const py = h - b - ((y - yr[0]) / (yr[1] - yr[0])) * (h - t - b);
  return [box.x + (px / w) * box.width, box.y + (py / h) * box.height];
}

// The posture picker's range of a joint (serve/assets/statics.js).
function pickerRange([lo, hi]) {
  const m = 0.01 * (hi - lo);
  return [Math.ceil(lo + m), Math.floor(hi - m)];
}

const { proc, url } = await startServer();
const browser = await launch(["--disable-quic"]);
try {
  const { page, errors } = await openPage(browser, { width: 1400, height: 1000 });
  const scenarios = await (await fetch(`${url}api/scenarios`)).json();
  const info = (name) => scenarios.find((s) => s.name === name);

  // 1. The page loads.
  await page.goto(url);
  await page.waitForSelector("body[data-ready='1']");
  await page.waitForSelector("#joint-stable-count[data-stable]");
  check("the page loads", true);

  // 2. Fig 4: co-contraction past the branch point at 0.17.
  await page.selectOption("#joint-scenario", "fig4");
  const slider = page.locator("#cocontraction");
  await slider.fill("0.15");
  await page.waitForSelector("#joint-stable-count[data-activation='0.15,0.15']");
  const below = await page.getAttribute("#joint-stable-count", "data-stable");
  check("fig4 at co-contraction 0.15 shows 1 stable equilibrium", below === "1", `shown ${below}`);
  await slider.focus();
  for (let k = 0; k < 5; k++) await page.keyboard.press("ArrowRight");
  await page.waitForSelector("#joint-stable-count[data-activation='0.2,0.2']");
  const above = await page.getAttribute("#joint-stable-count", "data-stable");
  check("moving the slider to 0.20 shows 2 stable equilibria", above === "2", `shown ${above}`);
  // A click on the portrait draws a trajectory.
  const portrait = await page.locator("#joint-portrait").boundingBox();
  await page.mouse.click(portrait.x + portrait.width * 0.45, portrait.y + portrait.height * 0.3);
  await page.waitForSelector("#joint-portrait path.trajectory");
  check("a click on the phase portrait draws a trajectory", true);
  await page.screenshot({ path: path.join(shots, "explorer-joint.png"), fullPage: true });

  // 3. Exp 2 extreme: a click in the posture plane releases the limb.
  await page.click("nav button[data-tab='limb']");
  await page.selectOption("#limb-scenario", "exp2");
  await page.click("#limb-conditions button[data-condition='extreme']");
  await page.waitForSelector("#limb-stable-count[data-stable='6']");
  check("exp2 extreme shows 6 stable postures", true);
  // Every backend, overlaid.
  for (const box of await page.locator("#limb-backends input").all()) await box.check();
  const exp2 = info("exp2");
  const [x, y] = await planePoint(page, "#limb-plane", pickerRange(exp2.ranges_deg[0]),
    pickerRange(exp2.ranges_deg[1]), 110, 220);
  await page.mouse.click(x, y);
  await page.waitForSelector("#limb-result[data-animating='1']", { state: "attached" });
  const clock0 = await page.textContent("#limb-clock");
  await page.waitForTimeout(500);
  const clock1 = await page.textContent("#limb-clock");
  check("a click in the posture plane starts an animation", clock0 !== clock1, `${clock0} → ${clock1}`);
  await page.screenshot({ path: path.join(shots, "explorer-limb-moving.png"), fullPage: true });
  await page.waitForSelector("#limb-result[data-done='1']", { state: "attached", timeout: 60000 });
  const postures = (await page.getAttribute("#limb-result", "data-postures")) ?? "";
  const result = await page.textContent("#limb-result");
  check("the animation ends at one of the six stable postures, on every backend",
    postures.split(",").length === exp2.backends.length && postures.split(",").every((p) => /^[1-6]$/.test(p)),
    `${postures}: ${result}`);
  const gaps = await page.textContent("#limb-gaps");
  check("Newton–Euler's joint gaps are shown", /newton-euler joint gaps: .*(nm|µm)/.test(gaps), gaps);
  await page.screenshot({ path: path.join(shots, "explorer-limb.png"), fullPage: true });

  // 3b. arm9: nine muscles, three of them spanning two joints: a slider per
  // muscle, and its one stable posture.
  await page.selectOption("#limb-scenario", "arm9");
  await page.waitForSelector("#limb-stable-count[data-stable='1']");
  const sliders = await page.locator("#limb-activations input").count();
  check("arm9 shows a slider per muscle and its one stable posture", sliders === 9, `${sliders} sliders`);

  // 4. Exp 1 statics: drag the target to an unreachable posture.
  await page.click("nav button[data-tab='statics']");
  await page.selectOption("#statics-scenario", "exp1");
  await page.waitForSelector("#statics-status[data-status]");
  const exp1 = info("exp1");
  const xr = pickerRange(exp1.ranges_deg[0]);
  const yr = pickerRange(exp1.ranges_deg[1]);
  const from = await planePoint(page, "#statics-plane", xr, yr, 150, 200);
  const to = await planePoint(page, "#statics-plane", xr, yr, 60, 180);
  await page.mouse.move(...from);
  await page.mouse.down();
  await page.waitForSelector("#statics-status[data-status='solved']");
  check("a reachable target is solved", true);
  await page.waitForSelector("#statics-hand-ellipse");
  const ellipse = await page.getAttribute("#statics-hand-ellipse", "d");
  const said = await page.textContent("#statics-reason");
  check("the hand's stiffness ellipse is drawn on the stick figure",
    (ellipse || "").split("L").length > 60 && /N\/m/.test(said), said);
  for (let k = 1; k <= 10; k++) {
    await page.mouse.move(from[0] + ((to[0] - from[0]) * k) / 10, from[1] + ((to[1] - from[1]) * k) / 10);
  }
  await page.mouse.up();
  await page.waitForSelector("#statics-status[data-status='infeasible']");
  const reason = await page.textContent("#statics-reason");
  const visible = await page.isVisible("#statics-reason");
  check("dragging to an unreachable posture shows the reason", visible && /cannot/.test(reason), reason);
  await page.screenshot({ path: path.join(shots, "explorer-statics.png"), fullPage: true });

  check("no console error", errors.length === 0, errors.join(" | "));
} catch (e) {
  check("the browser test ran to its end", false, String(e));
} finally {
  await browser.close();
  proc.kill("SIGINT");
}
finish();
