// Independent check of a manyeyes report page in a real browser: Debian's chromium, headless,
// driven by playwright-core (not our code). It loads the page from its file with every
// network request refused, and checks that
//   - nothing is logged to the console as an error and no script error is thrown;
//   - nothing outside the file is requested (the page is self-contained);
//   - every plot ([data-plot]) renders as a visible, non-empty element: an SVG with marks, or
//     one saying why it has none (data-empty);
//   - every figure printed from the JSON ([data-field], a JSON pointer) carries the JSON's exact
//     value (data-value) and shows it (rounded to its data-digits).
//   node page-check.mjs PAGE.html REPORT.json [--expect-plots a,b,...] [--json OUT]
// Exit 0 with a JSON summary; 1 with the reasons.
import { chromium } from "playwright-core";
import { readFile, writeFile } from "node:fs/promises";
import { pathToFileURL } from "node:url";
import { isDeepStrictEqual } from "node:util";

const args = process.argv.slice(2);
const [pagePath, reportPath] = args;
const opt = (name, dflt) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : dflt;
};
if (!pagePath || !reportPath) {
  console.error("usage: node page-check.mjs PAGE.html REPORT.json [--expect-plots a,b] [--json OUT]");
  process.exit(2);
}
const expectPlots = opt("--expect-plots", "").split(",").filter(Boolean);
const out = opt("--json", "");
const report = JSON.parse(await readFile(reportPath, "utf8"));

function resolve(doc, pointer) {
  if (pointer === "") return doc;
  let v = doc;
  for (const raw of pointer.slice(1).split("/")) {
    const key = raw.replace(/~1/g, "/").replace(/~0/g, "~");
    if (v === null || typeof v !== "object" || !(key in v)) return undefined;
    v = v[key];
  }
  return v;
}

const problems = [];
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu"],
});
const page = await browser.newPage();
const consoleErrors = [];
const external = [];
page.on("console", (m) => {
  if (m.type() === "error") consoleErrors.push(m.text());
});
page.on("pageerror", (e) => consoleErrors.push(`script error: ${e.message}`));
await page.route("**/*", (route) => {
  const u = route.request().url();
  if (u.startsWith("file:") || u.startsWith("data:")) return route.continue();
  external.push(u);
  return route.abort();
});
const url = pathToFileURL(pagePath).href;
const response = await page.goto(url, { waitUntil: "load" });
if (!response || !response.ok()) problems.push(`the page did not load: ${response?.status()}`);

const plots = await page.$$eval("[data-plot]", (figs) =>
  figs.map((f) => {
    const svg = f.querySelector("svg");
    const box = svg ? svg.getBoundingClientRect() : { width: 0, height: 0 };
    return {
      id: f.dataset.plot,
      empty: f.dataset.empty ?? null,
      width: box.width,
      height: box.height,
      marks: svg ? svg.querySelectorAll(".mark").length : 0,
      visible: svg ? getComputedStyle(svg).visibility !== "hidden" && getComputedStyle(svg).display !== "none" : false,
    };
  }),
);
for (const p of plots) {
  if (!p.visible || !(p.width > 0 && p.height > 0)) problems.push(`plot ${p.id}: not rendered (${p.width}x${p.height})`);
  if (p.marks === 0) problems.push(`plot ${p.id}: no marks drawn`);
}
const ids = new Set(plots.map((p) => p.id));
for (const id of expectPlots) if (!ids.has(id)) problems.push(`plot ${id}: not on the page`);

const fields = await page.$$eval("[data-field]", (els) =>
  els.map((e) => ({ pointer: e.dataset.field, value: e.dataset.value, digits: Number(e.dataset.digits), text: e.textContent })),
);
let checked = 0;
for (const f of fields) {
  const inJson = resolve(report, f.pointer);
  const onPage = JSON.parse(f.value);
  checked++;
  if (!isDeepStrictEqual(inJson === undefined ? null : inJson, onPage)) {
    problems.push(`${f.pointer}: the page carries ${f.value}, the JSON has ${JSON.stringify(inJson)}`);
    continue;
  }
  if (onPage === null) {
    if (f.text !== "—") problems.push(`${f.pointer}: null in the JSON, the page shows "${f.text}"`);
  } else if (typeof onPage === "number") {
    const shown = Number(f.text);
    const tolerance = Number.isInteger(onPage) && !f.text.includes(".") ? 0 : 0.5 * 10 ** -f.digits + 1e-9 * Math.abs(onPage);
    if (!(Math.abs(shown - onPage) <= tolerance)) problems.push(`${f.pointer}: the JSON has ${onPage}, the page shows "${f.text}"`);
  } else if (typeof onPage === "string" || typeof onPage === "boolean") {
    if (f.text !== String(onPage)) problems.push(`${f.pointer}: the JSON has ${JSON.stringify(onPage)}, the page shows "${f.text}"`);
  }
}
await browser.close();
for (const e of consoleErrors) problems.push(`console: ${e}`);
for (const u of external) problems.push(`requested from outside the file: ${u}`);
const summary = { page: pagePath, report: reportPath, plots, fields_checked: checked, console_errors: consoleErrors, external, problems };
const text = JSON.stringify(summary, null, 1);
if (out) await writeFile(out, text);
else console.log(text);
if (problems.length) {
  console.error(problems.join("\n"));
  process.exit(1);
}
