// What both browser tests (explorer.mjs, report.mjs) share: playwright-core
// from .browser/ (scripts/setup-browser.sh), Debian's headless Chromium, a
// page that records its console errors, and the checks' tally.

import { createRequire } from "node:module";
import path from "node:path";

const require = createRequire(import.meta.url);
const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), "../..");
const { chromium } = require(path.join(root, ".browser/node_modules/playwright-core"));

let passed = 0;
let failed = 0;

/// Records one check and prints it.
export function check(name, ok, detail = "") {
  if (ok) passed++;
  else failed++;
  console.log(`${ok ? "ok  " : "FAIL"} ${name}${detail ? `: ${detail}` : ""}`);
}

/// Prints the tally and exits: 0 if every check passed, else 1.
export function finish() {
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed === 0 ? 0 : 1);
}

/// Headless Chromium ($CHROMIUM, else /usr/bin/chromium), with `extraArgs`.
export function launch(extraArgs = []) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: [
      "--headless", "--no-sandbox", "--disable-gpu", ...extraArgs, "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
    ],
    timeout: 60000,
  });
}

/// A page of `viewport` whose console errors and page errors go to `errors`.
export async function openPage(browser, viewport) {
  const page = await browser.newPage({ viewport });
  page.setDefaultTimeout(30000);
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  return { page, errors };
}
