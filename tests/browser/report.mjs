// The report's page in a real headless Chromium (as tests/browser/explorer.mjs
// drives it): it opens offline with no console error, its first section is
// the summary with its two tables, every table's CSV link names a file
// beside the page, every image loads, and the long tables are folded. It
// saves a screenshot of the page's top (docs/figures/report-top.png is one,
// from the full report).
//
// Usage: node tests/browser/report.mjs REPORT_DIR SCREENSHOT.png
// (scripts/setup-browser.sh installs chromium and playwright-core).

import { existsSync, mkdirSync } from "node:fs";
import path from "node:path";
import { check, finish, launch, openPage } from "./common.mjs";

const [dir, shot] = process.argv.slice(2);
if (!dir || !shot) {
  console.error("usage: node tests/browser/report.mjs REPORT_DIR SCREENSHOT.png");
  process.exit(2);
}
mkdirSync(path.dirname(path.resolve(shot)), { recursive: true });

const browser = await launch();
try {
  const { page, errors } = await openPage(browser, { width: 1280, height: 1100 });
  await page.goto("file://" + path.resolve(dir, "index.html"));
  await page.waitForLoadState("load");

  const first = await page.getAttribute("section >> nth=0", "id");
  check("the first section is the summary", first === "summary", `first: ${first}`);
  const summaryTables = await page.locator("#summary table").count();
  check("the summary has its two tables", summaryTables === 2, `${summaryTables} tables`);
  const grades = await page.locator("#summary .g").count();
  check("the summary grades engines", grades > 0, `${grades} grades`);

  const links = await page.$$eval("a[href$='.csv']", (as) => as.map((a) => a.getAttribute("href")));
  const missing = links.filter((l) => !existsSync(path.join(dir, l)));
  check("every table links its CSV beside the page", links.length > 20 && missing.length === 0,
    `${links.length} links, missing ${missing.join(", ")}`);
  const folded = await page.locator("details > summary").count();
  check("the long tables are folded", folded > 0, `${folded} folded`);

  // The figures load lazily, as a reader scrolls: load them all now.
  await page.$$eval("img", (imgs) => imgs.forEach((i) => { i.loading = "eager"; }));
  await page.waitForFunction(() => [...document.images].every((i) => i.complete), null, { timeout: 30000 });
  const broken = await page.$$eval("img", (imgs) =>
    imgs.filter((i) => !(i.complete && i.naturalWidth > 0)).map((i) => i.getAttribute("src")));
  check("every figure loads", broken.length === 0, broken.join(", "));
  check("no console error", errors.length === 0, errors.join(" | "));

  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: shot, fullPage: false });
} finally {
  await browser.close();
}
finish();
