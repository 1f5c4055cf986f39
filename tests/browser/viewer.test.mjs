// The path viewer (`GET /`) in a real browser: Debian's chromium, headless,
// driven by playwright-core, against a live `pedplan serve`.
//
// Run by `make browser-test` (tests/browser/run.sh starts the server and sets
// PEDPLAN_URL); by hand: `PEDPLAN_URL=http://127.0.0.1:8080/ node --test viewer.test.mjs`.
//
// Clearances are measured on the drawing itself: the points of the drawn
// polylines and the drawn #obstacle circle, both in SVG user units (metres).
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, mkdirSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { chromium } from "playwright-core";

const BASE = process.env.PEDPLAN_URL;
const SCREENSHOT = process.env.PEDPLAN_SCREENSHOT || "viewer.png";
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";

let browser /* a persistent context */, page, profile, trained, cspHeader;
const consoleErrors = [];

// Errors the page is expected to provoke: the API's 422s show up in the
// console as failed loads. Anything else (a script error, a CSP refusal, a
// failed asset load) fails the last test.
const EXPECTED = /Failed to load resource: the server responded with a status of 422/;

before(async () => {
  assert.ok(BASE, "set PEDPLAN_URL to the server's base URL (make browser-test does)");
  profile = mkdtempSync(join(tmpdir(), "pedplan-chromium-"));
  // A fresh user-data-dir each run (playwright passes it as --user-data-dir).
  browser = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
    viewport: { width: 1320, height: 960 },
  });
  page = browser.pages()[0] ?? await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
  page.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));
  const models = await (await fetch(new URL("v1/models", BASE))).json();
  const card = models.models.find((m) => m.id === models.default_model)?.card;
  trained = Boolean(card) && card.training?.config?.kind !== "random-fixture";
  console.log(`# policy model: ${models.default_model} (${trained ? "trained" : "random fixture"})`);
  const response = await page.goto(BASE);
  cspHeader = response.headers()["content-security-policy"];
  await settledAfter(0);
});

after(async () => {
  await browser?.close();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

// ---- helpers ---------------------------------------------------------------

const settled = () => page.evaluate(() => Number(document.body.dataset.settled || 0));

async function settledAfter(n) {
  await page.waitForFunction(
    (n) => Number(document.body.dataset.settled || 0) > n && document.body.dataset.busy === "false",
    n, { timeout: 30_000 });
}

/** Does `action` and waits until the page has redrawn after it. */
async function redraw(action) {
  const before = await settled();
  await action();
  await settledAfter(before);
}

const pointsOf = (id) => page.evaluate((id) => {
  const s = document.getElementById(id).getAttribute("points").trim();
  return s ? s.split(/\s+/).map((p) => p.split(",").map(Number)) : [];
}, id);

/** Smallest distance from the drawn obstacle's circle to the drawn polyline `id` (negative inside). */
const drawnClearance = (id) => page.evaluate((id) => {
  const o = document.getElementById("obstacle");
  const [cx, cy, r] = ["cx", "cy", "r"].map((a) => Number(o.getAttribute(a)));
  const pts = document.getElementById(id).getAttribute("points").trim().split(/\s+/).map((p) => p.split(",").map(Number));
  let best = Infinity;
  for (let i = 1; i < pts.length; i++) {
    const [ax, ay] = pts[i - 1], [bx, by] = pts[i];
    const dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const t = len2 > 0 ? Math.max(0, Math.min(1, ((cx - ax) * dx + (cy - ay) * dy) / len2)) : 0;
    best = Math.min(best, Math.hypot(ax + t * dx - cx, ay + t * dy - cy));
  }
  return best - r;
}, id);

async function setNumber(id, value) {
  await redraw(() => page.fill(`#${id}`, String(value)));
}

// ---- tests -------------------------------------------------------------------

test("the page is served with a strict content security policy", () => {
  assert.match(cspHeader, /default-src 'none'/);
  assert.match(cspHeader, /script-src 'sha256-/);
  assert.match(cspHeader, /connect-src 'self'/);
  assert.doesNotMatch(cspHeader, /unsafe-inline|unsafe-eval/);
});

test("the policy, optimiser and SFM paths are drawn with their reward breakdowns", async () => {
  assert.equal((await pointsOf("path-policy")).length, 12);
  assert.equal((await pointsOf("path-optimizer")).length, 12);
  assert.ok((await pointsOf("path-sfm-trajectory")).length > 12, "the SFM walk is a trajectory of many steps");
  for (const [, y] of await pointsOf("path-policy")) assert.ok(y >= -10 && y <= 12, "path inside the drawn start and goal lines");
  for (const c of ["policy", "optimizer", "sfm"]) {
    const total = await page.textContent(`#breakdown [data-total="${c}"]`);
    assert.ok(Number.isFinite(Number(total)), `${c} total ${total}`);
  }
  assert.equal(await page.locator("#breakdown tbody tr[data-component]").count(), 6);
  assert.ok(await page.isHidden("#errors"));
  for (const id of ["legend-policy", "legend-optimizer", "legend-sfm"]) assert.ok(await page.isVisible(`#${id}`));
});

test("dragging the obstacle moves it and replans", async () => {
  const box = await page.locator("#obstacle").boundingBox();
  const [x0, y0] = [box.x + box.width / 2, box.y + box.height / 2];
  const before = await page.inputValue("#obstacle-x");
  const pathBefore = await page.getAttribute("#path-optimizer", "points");
  await redraw(async () => {
    await page.mouse.move(x0, y0);
    await page.mouse.down();
    await page.mouse.move(x0 + 40, y0 - 30, { steps: 5 });
    await page.mouse.up();
  });
  const x = Number(await page.inputValue("#obstacle-x")), y = Number(await page.inputValue("#obstacle-y"));
  assert.ok(x > Number(before) + 0.5, `obstacle x moved right: ${before} → ${x}`);
  assert.ok(y > 0.3, `obstacle y moved up the corridor: ${y}`);
  assert.equal(Number(await page.getAttribute("#obstacle", "cx")), x);
  assert.notEqual(await page.getAttribute("#path-optimizer", "points"), pathBefore);
});

test("moving the danger slider from 0 to 1 widens the berth around an obstacle on the straight path", async () => {
  await setNumber("start-x", -1);
  await setNumber("goal-x", -1);
  await setNumber("obstacle-x", -1);
  await setNumber("obstacle-y", 0);
  await page.focus("#danger");
  await redraw(() => page.keyboard.press("Home"));
  assert.equal(await page.inputValue("#danger"), "0");
  const policy0 = await drawnClearance("path-policy"), optimizer0 = await drawnClearance("path-optimizer");
  const points0 = await page.getAttribute("#path-policy", "points");
  await redraw(() => page.keyboard.press("End"));
  assert.equal(await page.inputValue("#danger"), "1");
  const policy1 = await drawnClearance("path-policy"), optimizer1 = await drawnClearance("path-optimizer");
  console.log(`# drawn clearance, danger 0 → 1: policy ${policy0.toFixed(3)} → ${policy1.toFixed(3)} m, optimiser ${optimizer0.toFixed(3)} → ${optimizer1.toFixed(3)} m`);
  assert.ok(optimizer1 > optimizer0 + 0.5, "the optimiser steps around a dangerous obstacle");
  if (trained) {
    assert.ok(policy1 > policy0 + 0.1, `the trained policy keeps further away at danger 1 (${policy0} → ${policy1})`);
  } else {
    // A random-weights fixture plans poorly: only check that it replanned.
    assert.notEqual(await page.getAttribute("#path-policy", "points"), points0, "the policy path is redrawn");
    assert.equal((await pointsOf("path-policy")).length, 12);
  }
});

test("an invalid weight is shown to the user with the field it names", async () => {
  await setNumber("w-obstacle", -1);
  assert.ok(await page.isVisible("#errors"));
  const text = await page.textContent("#errors");
  assert.match(text, /\/personality\/weights\/obstacle/);
  assert.match(text, /≥ 0/);
  assert.match(text, /422/);
  assert.equal((await pointsOf("path-optimizer")).length, 0, "no stale path is left drawn");
  assert.match(await page.textContent("#status"), /nothing drawn/);
});

test("a weight outside the policy's trained range is shown while the optimiser's path is still drawn", async () => {
  await setNumber("w-obstacle", 1000);
  const policyError = await page.textContent('#errors [data-source="policy"]');
  assert.match(policyError, /\/personality\/weights\/obstacle/);
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
  assert.equal((await pointsOf("path-policy")).length, 0);
  assert.equal((await pointsOf("path-optimizer")).length, 12);
  assert.ok((await pointsOf("path-sfm-trajectory")).length > 12, "the SFM still comes with the optimiser");
  assert.equal(await page.locator('#breakdown [data-total="optimizer"]').count(), 1);
});

test("the default scene is drawn again and saved as a screenshot, with no unexpected console errors", async () => {
  await redraw(async () => {
    await page.selectOption("#preset", "default");
  });
  await setNumber("start-x", -1);
  await setNumber("goal-x", -2);
  await setNumber("obstacle-x", -1.2);
  await setNumber("obstacle-y", 0);
  await page.focus("#danger");
  await redraw(async () => { for (let i = 0; i < 20; i++) await page.keyboard.press("ArrowLeft"); });
  assert.equal(await page.inputValue("#danger"), "0.8");
  await page.check("#show-sfm-path");
  await page.focus("body");
  assert.ok(await page.isHidden("#errors"), await page.textContent("#errors"));
  assert.equal((await pointsOf("path-sfm")).length, 12);
  mkdirSync(dirname(SCREENSHOT), { recursive: true });
  await page.screenshot({ path: SCREENSHOT });
  console.log(`# screenshot: ${SCREENSHOT}`);
  const unexpected = consoleErrors.filter((e) => !EXPECTED.test(e));
  assert.deepEqual(unexpected, []);
});
